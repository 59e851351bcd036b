"""The deployed ``lq`` as an FMU, end to end: ``masmpc run ... --ssp`` writes its run as a closed loop (plant FMU
+ sensor FMU + controller FMU) that ``fmu.read_ssp`` runs to the run's criteria, and ``masmpc export-controller
RUN_DIR`` writes the controller that fmpy runs on the recorded sensor signals to the Python component's
commands (FMI 2.0 and 3.0)."""

import json
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from controllers_testlib import Playback
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from fmu import Master, read_ssp
from fmu.ssp import SSD_NS
from scenarios.cli import main
from scenarios.controller_export import run_designs
from scenarios.criteria import benchmark_criteria
from scenarios.runs import record_responses

SHIPPED = Path(__file__).resolve().parents[2] / "scenarios" / "data" / "benchmark76-acrosswind.toml"
DT = 0.01


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """The shipped across-wind scenario with passive and lq only, 20 minutes of service training (its seed
    deploys a design: the fixture checks it), 20 s evaluated, written with --ssp."""
    root = tmp_path_factory.mktemp("ctrl_fmu")
    text = SHIPPED.read_text()
    text = text[:text.index("[[controllers]]")] + '[[controllers]]\nkind = "passive"\n[[controllers]]\nkind = "lq"\n'
    text = text.replace("duration = 3600.0", "duration = 1200.0")
    (root / "s.toml").write_text(text)
    out = root / "out"
    assert main(["run", str(root / "s.toml"), "--out", str(out), "--duration", "20", "--ssp", "--no-figures",
                 "--no-rrd"]) == 0
    assert "design" in json.loads((out / "results.json").read_text())["controllers"]["lq"]  # not a fallback
    return out


def _rerun(path: Path, record):
    m = read_ssp(path)  # step, scheme from the file's annotation
    stop = float(ET.fromstring(zipfile.ZipFile(path).read("SystemStructure.ssd"))
                 .find(f"{{{SSD_NS}}}DefaultExperiment").get("stopTime"))
    return m.run(stop_time=stop, record=record, every=DT)


@pytest.fixture(scope="module")
def closed_loop(run_dir):
    """The lq run's SSP read back and run: its recording (plant, sensors' outputs, the controller's command)."""
    sensors = run_designs(run_dir)["lq"].sensors
    record = ["plant.x", "plant.a", "plant.stroke", "plant.damper_force", "plant.damper_power", "plant.damping",
              "plant.a_tmd", "controller.c_cmd", *(f"sensors.{s}" for s in sensors)]
    return _rerun(run_dir / "ssp" / "lq.ssp", record)


def test_the_ssp_closed_loop_gives_the_runs_criteria(run_dir, closed_loop):
    summary = json.loads((run_dir / "results.json").read_text())
    k0, n = int(round(summary["warmup_s"] / DT)), int(round(summary["duration_s"] / DT)) + 1
    ref = record_responses(_rerun(run_dir / "ssp" / "uncontrolled.ssp", ["plant.x", "plant.a"]), k0, n, DT,
                           with_tmd=False)[0]
    resp = record_responses(closed_loop, k0, n, DT, with_tmd=True)[0]
    crit = benchmark_criteria(resp, ref, skip=summary["skip_s"]).to_dict()
    # bit-identical: the same plant FMU, the sensors' very noise draws and the controller's same doubles (the
    # FMU sums K z exactly, as the Python law's math.fsum); results.json's floats round-trip exactly
    assert crit == summary["criteria"]["lq"]
    assert summary["criteria"]["lq"]["J3"] < summary["criteria"]["passive"]["J3"]  # the law acts: not passive
    with zipfile.ZipFile(run_dir / "ssp" / "lq.ssp") as z:
        assert {"resources/controller.fmu", "resources/sensors.fmu"} <= set(z.namelist())
        assert "resources/command.fmu" not in z.namelist()  # no replay
    c = np.asarray(closed_loop["controller.c_cmd"])
    assert np.ptp(c[k0:]) > 0.5 * np.ptp(c)  > 0 # it switches over the run (a feedback law, not a constant)


def _python_commands(design, signals):
    """The lq component of ``design`` (the Python one the run ran) on ``signals`` (n, ny) at every master step."""
    comp = design.component("py")

    m = Master(step=DT, scheme="jacobi")
    m.add(Playback("src", design.sensors, signals, dt=DT))
    m.add(comp)
    for s in design.sensors:
        m.connect(f"src.{s}", f"py.{s}")
    return np.asarray(m.run(stop_time=(len(signals) - 1) * DT, record=["py.c_cmd"])["py.c_cmd"])


def _fmpy_commands(path: Path, version: str, names, signals):
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = tempfile.mkdtemp()
    zipfile.ZipFile(path).extractall(unzip)
    cls, token = (FMU2Slave, md.guid) if version == "2.0" else (FMU3Slave, md.instantiationToken)
    s = cls(guid=token, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="c")
    s.instantiate()
    if version == "2.0":
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        set_, get = s.setReal, s.getReal
    else:
        s.enterInitializationMode(startTime=0.0)
        set_, get = s.setFloat64, s.getFloat64
    s.exitInitializationMode()
    ins, out = [vr[n] for n in names], []
    for k, row in enumerate(signals):
        set_(ins, [float(x) for x in row])
        out.append(get([vr["c_cmd"]])[0])
        if k < len(signals) - 1:
            s.doStep(currentCommunicationPoint=k * DT, communicationStepSize=DT)
    s.terminate()
    s.freeInstance()
    return np.array(out)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_export_controller_runs_under_fmpy_to_the_python_commands(run_dir, closed_loop, tmp_path, version, capsys):
    fmu = tmp_path / f"lq_{version}.fmu"
    assert main(["export-controller", str(run_dir), "--fmi-version", version, "--out", str(fmu)]) == 0
    assert "order" in capsys.readouterr().out
    assert validate_fmu(str(fmu)) == []
    design = run_designs(run_dir)["lq"]
    signals = np.column_stack([closed_loop[f"sensors.{s}"] for s in design.sensors])  # what the controller read
    py = _python_commands(design, signals)
    got = _fmpy_commands(fmu, version, design.sensors, signals)
    # the same doubles (exact sum of K z in both); the must-hold asks 1e-12 of the command
    assert np.array_equal(got, py)
    assert np.array_equal(py, np.asarray(closed_loop["controller.c_cmd"]))  # and the SSP's controller's
    assert np.ptp(py) > 0.5 * (design.c_max - design.c_min)  # over most of the range: a real law


def test_export_controller_errors(run_dir, tmp_path, capsys):
    assert main(["export-controller", str(tmp_path)]) == 2
    assert "RUN_DIR: expected a run's folder with results.json" in capsys.readouterr().err
    assert main(["export-controller", str(run_dir), "--label", "passive"]) == 2
    assert "--label: expected one of lq, got 'passive'" in capsys.readouterr().err
    bad = tmp_path / "bad"
    bad.mkdir()
    summary = json.loads((run_dir / "results.json").read_text())
    summary["controllers"]["lq"]["design"]["order"] = 0
    (bad / "results.json").write_text(json.dumps(summary))
    assert main(["export-controller", str(bad)]) == 2
    assert "controllers.lq.design.order: expected an integer >= 1, got 0" in capsys.readouterr().err
