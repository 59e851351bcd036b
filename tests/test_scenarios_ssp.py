"""SSP both ways: ``masmpc run SCENARIO --ssp`` writes each run as a standard SSP system that runs, read back
by ``fmu.read_ssp``, to the same recording (bit-identical criteria); ``masmpc run system.ssd`` runs a
hand-written system whose parameter bindings (inline and from an ``.ssv``) are applied; the table-player FMU;
refusals by element name."""

import json
import shutil
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scenario_testlib import MINIMAL

from fmu import FMUComponent, Master, PlantExportError, TopologyError, read_ssp
from fmu.ssp import SSD_NS
from fmu.table_player import TABLE_RESOURCE, export_table_player
from scenarios.cli import main
from scenarios.criteria import benchmark_criteria
from scenarios.runs import record_responses
from scenarios.ssp_export import run_ssp

DATA = Path(__file__).parent / "data"
SCENARIO = MINIMAL.replace('kind = "passive"', 'kind = "passive"\n[[controllers]]\nkind = "groundhook"')
C_NOMINAL = 69530.857  # N s/m, the tuned damping of the benchmark's 500 t TMD (test_scenarios_run.py)


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    """``masmpc run s.toml --ssp``: uncontrolled, passive and groundhook, 2 s warm-up + 5 s (about 7 s: the
    tests using it are marked slow, end to end like tests/test_scenarios_run.py's)."""
    root = tmp_path_factory.mktemp("ssp")
    (root / "s.toml").write_text(SCENARIO.replace("warmup = 0.0", "warmup = 2.0"))
    out = root / "out"
    code = main(["run", str(root / "s.toml"), "--out", str(out), "--duration", "5", "--ssp", "--no-figures",
                 "--no-rrd"])
    assert code == 0
    return out


def _rerun(path: Path, *, with_tmd: bool, k0: int, n: int, dt: float):
    m = read_ssp(path)  # step, scheme from the file's annotation
    stop = float(ET.fromstring(zipfile.ZipFile(path).read("SystemStructure.ssd"))
                 .find(f"{{{SSD_NS}}}DefaultExperiment").get("stopTime"))
    record = ["plant.x", "plant.a"] + (["plant.stroke", "plant.damper_force", "plant.damper_power", "plant.damping",
                                        "plant.a_tmd"] if with_tmd else [])
    rec = m.run(stop_time=stop, record=record, every=dt)
    return record_responses(rec, k0, n, dt, with_tmd=with_tmd)[0], stop


@pytest.mark.slow
def test_ssp_systems_run_to_the_scenarios_criteria(cli_run):
    summary = json.loads((cli_run / "results.json").read_text())
    dt, warmup, skip, duration = 0.01, summary["warmup_s"], summary["skip_s"], summary["duration_s"]
    k0, n = int(round(warmup / dt)), int(round(duration / dt)) + 1
    assert sorted(p.name for p in (cli_run / "ssp").iterdir()) == ["groundhook.ssp", "passive.ssp",
                                                                   "uncontrolled.ssp"]
    ref, stop = _rerun(cli_run / "ssp" / "uncontrolled.ssp", with_tmd=False, k0=k0, n=n, dt=dt)
    assert stop == warmup + duration == 7.0
    for label in ("passive", "groundhook"):
        resp, _ = _rerun(cli_run / "ssp" / f"{label}.ssp", with_tmd=True, k0=k0, n=n, dt=dt)
        crit = benchmark_criteria(resp, ref, skip=skip).to_dict()
        # bit-identical: the same FMUs fed the same float64 values (results.json's floats round-trip exactly)
        assert crit == summary["criteria"][label], label
    # the passive TMD reduces the roof response: the comparison is not between two empty runs
    assert summary["criteria"]["passive"]["J3"] < 1.0


@pytest.mark.slow
def test_ssp_files_say_what_they_hold(cli_run):
    def ssd(label):
        with zipfile.ZipFile(cli_run / "ssp" / f"{label}.ssp") as z:
            names = set(z.namelist())
            return names, ET.fromstring(z.read("SystemStructure.ssd"))

    manifest = json.loads((cli_run / "run.json").read_text())  # the run's own files: --overwrite removes them
    assert {"ssp/uncontrolled.ssp", "ssp/passive.ssp", "ssp/groundhook.ssp"} <= {f["name"] for f in manifest["files"]}
    names, root = ssd("groundhook")
    assert names == {"SystemStructure.ssd", "resources/plant.fmu", "resources/load.fmu", "resources/command.fmu"}
    notes = [e.text for e in root.iter("{urn:masmpc:cosim}Note")]
    assert any("'groundhook' is a Python component" in t and "not exportable" in t and "open loop" in t
               for t in notes)
    ends = {(c.get("startElement"), c.get("endElement"), c.get("endConnector"))
            for c in root.iter(f"{{{SSD_NS}}}Connection")}
    assert ("command", "plant", "c_cmd") in ends and ("load", "plant", "F_76") in ends and len(ends) == 77
    names, root = ssd("passive")
    assert "resources/command.fmu" not in names  # a constant command: a parameter binding, no player
    bound = {p.get("name"): p[0].get("value") for p in root.iter("{http://ssp-standard.org/SSP1/"
                                                                 "SystemStructureParameterValues}Parameter")}
    assert float(bound["c_cmd"]) == pytest.approx(C_NOMINAL, rel=1e-8)  # C_NOMINAL has 8 digits
    names, root = ssd("uncontrolled")
    assert names == {"SystemStructure.ssd", "resources/plant.fmu", "resources/load.fmu"}
    from fmpy.validation import validate_fmu

    with zipfile.ZipFile(cli_run / "ssp" / "passive.ssp") as z:
        z.extract("resources/load.fmu", cli_run / "extracted")
    assert validate_fmu(str(cli_run / "extracted" / "resources" / "load.fmu")) == []


def test_table_player_is_a_sample_and_hold(tmp_path):
    table = np.arange(12.0).reshape(6, 2) * np.array([1.0, -0.5])
    path = export_table_player(tmp_path / "p.fmu", names=["u_1", "u_2"], table=table, dt=0.1,
                               units={"u_1": "N"})
    with zipfile.ZipFile(path) as z:
        raw = np.frombuffer(z.read(TABLE_RESOURCE), dtype="<f8")
    assert np.array_equal(raw, table.ravel())
    m = Master(step=0.05)
    m.add(FMUComponent("p", path))
    rec = m.run(stop_time=0.8, record=["p.u"], every=0.05)
    # row round(t / 0.1), held after the table's end: t = 0.05 is a tie (to even: row 0); the master's times
    # k * 0.05 land just off the other half-samples (0.15000000000000002 -> row 2, 0.25 -> 2 a tie to even)
    rows = [0, 0, 1, 2, 2, 2, 3, 4, 4, 4, 5, 5, 5, 5, 5, 5, 5]
    np.testing.assert_array_equal(rec["p.u"], table[rows])


@pytest.mark.parametrize("kwargs, match", [
    ({"names": ["a b"]}, r"names: expected distinct output names"),
    ({"names": ["u", "u"], "table": np.zeros((3, 2))}, r"names: expected distinct"),
    ({"table": np.zeros((3, 2))}, r"table: expected shape \(n_samples >= 1, 1\), got \(3, 2\)"),
    ({"table": [[np.nan]]}, r"table: expected finite values, got 1 non-finite"),
    ({"dt": 0.0}, r"dt: expected a sample interval > 0 s, got 0.0"),
    ({"units": {"u": "furlong"}}, r"units: 'u': expected an output name with a unit"),
], ids=["name", "repeated", "shape", "nan", "dt", "unit"])
def test_table_player_refuses_bad_input(tmp_path, kwargs, match):
    args = {"names": ["u"], "table": np.zeros((3, 1)), "dt": 0.1, **kwargs}
    with pytest.raises(PlantExportError, match=match):
        export_table_player(tmp_path / "p.fmu", **args)
    assert not (tmp_path / "p.fmu").exists()


@pytest.fixture(scope="module")
def hand_written(tmp_path_factory):
    """tests/data/ssp_tower_quake.ssd with its .ssv beside the two FMUs it names (about 2 s)."""
    import structures as st
    from fmu import export_plant

    root = tmp_path_factory.mktemp("hand")
    for name in ("ssp_tower_quake.ssd", "ssp_tower_damper.ssv"):
        shutil.copy(DATA / name, root / name)
    export_plant(st.benchmark76.with_tmd().plant(), root / "tower.fmu", step=0.01, model_identifier="tower")
    t = np.arange(0.0, 4.05, 0.01)
    quake = 0.5 * np.sin(2 * np.pi * 0.16 * t) * np.minimum(t, 1.0)  # m/s2, near the first mode (0.16 Hz)
    export_table_player(root / "quake.fmu", names=["a_g"], table=quake[:, None], dt=0.01, units={"a_g": "m/s2"})
    return root


def test_hand_written_ssd_parameter_bindings_are_applied(hand_written):
    ssd = hand_written / "ssp_tower_quake.ssd"
    res = run_ssp(ssd, step=0.01)
    assert res.plant == "tower" and res.signals["x"].shape == (401, 76) and res.time[-1] == pytest.approx(4.0)
    # the system's binding from the .ssv (20 kN s/m) wins over the component's inline 100 kN s/m
    np.testing.assert_array_equal(res.signals["damping"], 20000.0)
    # without the system binding the inline bound holds, above the tuned damping: the TMD runs at c_nominal
    text = ssd.read_text()
    start = text.index("    <ssd:ParameterBindings>\n      <ssd:ParameterBinding type=")
    end = text.index("</ssd:ParameterBindings>", start) + len("</ssd:ParameterBindings>")
    (hand_written / "inline_only.ssd").write_text(text[:start] + text[end:])
    base = run_ssp(hand_written / "inline_only.ssd", step=0.01)
    np.testing.assert_allclose(base.signals["damping"], C_NOMINAL, rtol=1e-8)  # C_NOMINAL has 8 digits
    # the parameter visibly changes the response: less damping, a larger TMD stroke
    assert np.max(np.abs(res.signals["stroke"])) > 1.05 * np.max(np.abs(base.signals["stroke"]))


def test_cli_runs_a_hand_written_ssd(hand_written, capsys):
    ssd, out = hand_written / "ssp_tower_quake.ssd", hand_written / "out"
    assert main(["run", str(ssd), "--dt", "0.01", "--out", str(out), "--no-rrd"]) == 0
    stdout = capsys.readouterr().out
    assert "plant 'tower' with 76 floors, 4 s at 0.01 s" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["plant"] == "tower" and len(summary["peak_displacement_m"]) == 76
    assert sorted(p.name for p in (out / "figures").glob("*.png")) == ["device.png", "profiles.png",
                                                                      "time_histories.png"]
    # no macro step in a file without our annotation: refused, exit 2, one line
    assert main(["run", str(ssd), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "ssp_tower_quake.ssd does not give a macro step" in err and err.count("\n") == 1
    assert main(["run", str(ssd), "--dt", "0.01", "--seed", "3"]) == 2
    assert "--seed: not for an SSP system" in capsys.readouterr().err
    assert main(["run", str(ssd), "--dt", "0.01", "--out", "/proc/self"]) == 2  # not even root writes there
    assert "--out: cannot write to /proc/self" in capsys.readouterr().err
    assert main(["run", str(hand_written / "missing.ssp"), "--out", str(out)]) == 2
    assert "system: expected an .ssp or .ssd file" in capsys.readouterr().err


@pytest.mark.parametrize("edit, match", [
    (('<ssd:ParameterBinding>', '<ssd:ParameterBinding><ssd:ParameterMapping/>'),
     r"component 'tower': parameter mappings \(ssd:ParameterMapping\) are not supported"),
    (('endConnector="a_g"/>', 'endConnector="a_g"><ssc:BooleanMappingTransformation/></ssd:Connection>'),
     r"connection quake.a_g -> tower.a_g: <ssc:BooleanMappingTransformation> is not supported"),
    (('type="application/x-ssp-parameter-set" source', 'type="text/csv" source'),
     r"ssd:ParameterBinding type 'text/csv' is not supported"),
    (('endConnector="a_g"', 'endConnector="a_gg"'), r"no variable 'a_gg'"),
    (('source="quake.fmu"', 'source="nowhere.fmu"'), r"FMU file not found: .*nowhere.fmu"),
    (('source="ssp_tower_damper.ssv"', 'source="missing.ssv"'),
     r"ssd:System 'root': parameter set 'missing.ssv' .* cannot be read"),
    (('source="ssp_tower_damper.ssv"', 'source="ssp_tower_quake.ssd"'),
     r"parameter set 'ssp_tower_quake.ssd': root element must be ssv:ParameterSet"),
], ids=["mapping", "transformation", "binding-type", "variable", "fmu", "ssv-missing", "ssv-not-a-set"])
def test_unsupported_or_wrong_ssd_content_is_refused_by_name(hand_written, capsys, edit, match):
    bad = hand_written / "bad.ssd"
    text = (DATA / "ssp_tower_quake.ssd").read_text()
    assert edit[0] in text
    bad.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(TopologyError, match=match):
        run_ssp(bad, step=0.01)
    assert main(["run", str(bad), "--dt", "0.01", "--out", str(hand_written / "bad_out")]) == 2
    assert "masmpc run: error:" in capsys.readouterr().err



@pytest.mark.slow
def test_ground_motion_runs_are_written_as_a_g_players(cli_run, tmp_path):
    """A seismic load goes out as an ``a_g`` player; the SSP runs like the scenario's own master (its Python
    load player), bit for bit, for the bare building and for a constant command bound to ``plant.c_cmd``
    (no FMU export: the fixture's FMUs)."""
    from scenarios.loads import LoadRecord
    from scenarios.run_master import LoadPlayback
    from scenarios.ssp_export import write_run_systems

    dt, n = 0.01, 302
    load = LoadRecord(kind="white_noise", dt=dt,
                      ground_acceleration=np.random.default_rng(7).normal(0.0, 0.5, n))  # m/s2
    fmus = {"bare": cli_run / "fmu" / "b76_bare.fmu", "tmd": cli_run / "fmu" / "b76_tmd.fmu"}
    paths = write_run_systems(tmp_path, fmus=fmus, load=load, dt=dt, stop_time=3.0,
                              runs={"bare": None, "stiff": 1.5e5})
    for label, key, params in (("bare", "bare", None), ("stiff", "tmd", {"c_cmd": 1.5e5})):
        own = Master(step=dt, scheme="jacobi")  # as scenarios.run_master.scenario_master, with the command bound
        own.add(FMUComponent("plant", fmus[key], parameters=params))
        own.add(LoadPlayback("load", load))
        own.connect("load.a_g", "plant.a_g")
        record = ["plant.x", "plant.a"] + (["plant.damping"] if params else [])
        ref = own.run(stop_time=3.0, record=record, every=dt)
        rec = read_ssp(paths[label]).run(stop_time=3.0, record=record, every=dt)
        for name in record:
            np.testing.assert_array_equal(rec[name], ref[name])
        assert np.max(np.abs(ref["plant.a"])) > 0.1  # m/s2: the building moved
    np.testing.assert_array_equal(rec["plant.damping"], 1.5e5)  # the binding reached the plant


def _validate(root, xsd: str) -> None:
    """Validate against the SSP 1.0 schema fmpy ships (fmpy.ssp.ssd.validate_tree raises with the problems)."""
    from fmpy.ssp.ssd import validate_tree

    validate_tree(root, xsd)


def test_hand_written_files_follow_the_ssp_schema():
    from lxml import etree

    _validate(etree.parse(str(DATA / "ssp_tower_quake.ssd")).getroot(), "SystemStructureDescription.xsd")
    _validate(etree.parse(str(DATA / "ssp_tower_damper.ssv")).getroot(), "SystemStructureParameterValues.xsd")


@pytest.mark.slow
def test_another_ssp_tool_loads_and_runs_the_written_systems(cli_run):
    """fmpy's own SSP reader validates each file against the SSP 1.0 XSD, and its SSP simulator runs one: the
    load it passes to the plant is the table row of the step's end (sample and hold), for every floor."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd

    for label in ("uncontrolled", "passive", "groundhook"):
        read_ssd(str(cli_run / "ssp" / f"{label}.ssp"), validate=True)  # raises on a schema violation
    path = cli_run / "ssp" / "groundhook.ssp"
    res = simulate_ssp(str(path), stop_time=1.0, step_size=0.01)
    with zipfile.ZipFile(path) as z, zipfile.ZipFile(z.open("resources/load.fmu")) as load:
        table = np.frombuffer(load.read(TABLE_RESOURCE), dtype="<f8").reshape(-1, 76)
    k = np.arange(res.shape[0])
    got = np.column_stack([res[f"plant.F_{i}"] for i in range(1, 77)])
    np.testing.assert_array_equal(got, table[k + 1])  # fmpy records after each step: the values at t_(k+1)
    assert res.shape[0] >= 100 and np.max(np.abs(got)) > 100.0  # N: a real wind load, not zeros
