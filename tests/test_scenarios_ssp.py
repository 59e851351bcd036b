"""SSP in: ``masmpc run system.ssd`` runs a hand-written system whose parameter bindings (inline and from an
``.ssv``) are applied; the table-player FMU; refusals by element name. SSP out (``masmpc run SCENARIO
--ssp``) end to end is in ``tests/acceptance/test_ssp_export_end_to_end.py``."""

import json
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scenario_testlib import C_NOMINAL

from fmu import FMUComponent, Master, PlantExportError, TopologyError
from fmu.table_player import TABLE_RESOURCE, export_table_player
from scenarios.cli import main
from scenarios.ssp_export import run_ssp

DATA = Path(__file__).parent / "data"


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


def _validate(root, xsd: str) -> None:
    """Validate against the SSP 1.0 schema fmpy ships (fmpy.ssp.ssd.validate_tree raises with the problems)."""
    from fmpy.ssp.ssd import validate_tree

    validate_tree(root, xsd)


def test_hand_written_files_follow_the_ssp_schema():
    from lxml import etree

    _validate(etree.parse(str(DATA / "ssp_tower_quake.ssd")).getroot(), "SystemStructureDescription.xsd")
    _validate(etree.parse(str(DATA / "ssp_tower_damper.ssv")).getroot(), "SystemStructureParameterValues.xsd")
