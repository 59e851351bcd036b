"""``masmpc run SCENARIO --ssp`` end to end: each run written as a standard SSP system that runs, read back by
``fmu.read_ssp`` (and by fmpy's own SSP tools), to the same recording; ground motions go out as a_g players."""

import json
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scenario_testlib import C_NOMINAL, MINIMAL

from fmu import FMUComponent, Master, read_ssp
from fmu.ssp import SSD_NS
from fmu.table_player import TABLE_RESOURCE
from scenarios.cli import main
from scenarios.criteria import benchmark_criteria
from scenarios.runs import record_responses

# uncontrolled, passive and groundhook on the minimal along-wind scenario
SCENARIO = MINIMAL.replace('kind = "passive"', 'kind = "passive"\n[[controllers]]\nkind = "groundhook"')


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    """``masmpc run s.toml --ssp``: uncontrolled, passive and groundhook, 2 s warm-up + 5 s."""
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
