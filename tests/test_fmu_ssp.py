"""Tests of fmu.ssp: reading a hand-written SSP 1.0 .ssd, and write / read round trips."""

import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from fmu_testlib import build_test_fmu  # noqa: E402

from fmu import FMUComponent, Master, Port, PythonComponent, TopologyError, read_ssp, write_ssd, write_ssp  # noqa: E402

RECORD = ["plant.x", "plant.v", "ctrl.u"]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("ssp_fmus")
    return {"plant": build_test_fmu("spring_mass", d, fmi_version="2.0"),
            "ctrl": build_test_fmu("pi", d, fmi_version="3.0")}


def direct_master(fmus, scheme="gauss-seidel"):
    m = Master(0.01, scheme=scheme, order=["plant", "ctrl"] if scheme == "gauss-seidel" else None)
    m.add(FMUComponent("plant", fmus["plant"], step=0.005, parameters={"k": 40.0, "x0": 0.2}))
    m.add(FMUComponent("ctrl", fmus["ctrl"], parameters={"kp": 10.0}))
    m.connect("plant.x", "ctrl.y")
    m.connect("ctrl.u", "plant.F")
    return m


# Written by hand after the SSP 1.0 standard's layout (SystemStructureDescription > System >
# Elements / Connections, Connectors with ssc types, inline ssv parameter sets, DefaultExperiment).
HAND_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    version="1.0" name="loop" generationTool="hand">
  <ssd:System name="Root" description="spring-mass under PI control">
    <ssd:Elements>
      <ssd:Component name="plant" type="application/x-fmu-sharedlibrary" source="resources/plant.fmu">
        <ssd:Connectors>
          <ssd:Connector name="F" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="x" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="plant_params">
                <ssv:Parameters>
                  <ssv:Parameter name="k"><ssv:Real value="40"/></ssv:Parameter>
                  <ssv:Parameter name="x0"><ssv:Real value="0.2"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="ctrl" source="resources/ctrl%20v3.fmu">
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="resources/ctrl.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="plant" startConnector="x" endElement="ctrl" endConnector="y"/>
      <ssd:Connection startElement="ctrl" startConnector="u" endElement="plant" endConnector="F"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="1"/>
</ssd:SystemStructureDescription>
"""

HAND_SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    version="1.0" name="ctrl_params">
  <ssv:Parameters>
    <ssv:Parameter name="kp"><ssv:Real value="10.0"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""


@pytest.fixture
def hand_dir(fmus, tmp_path):
    (tmp_path / "resources").mkdir()
    shutil.copy(fmus["plant"], tmp_path / "resources" / "plant.fmu")
    shutil.copy(fmus["ctrl"], tmp_path / "resources" / "ctrl v3.fmu")
    (tmp_path / "resources" / "ctrl.ssv").write_text(HAND_SSV)
    (tmp_path / "SystemStructure.ssd").write_text(HAND_SSD)
    return tmp_path


def assert_same(a, b):
    assert a.names == b.names
    np.testing.assert_array_equal(a.time, b.time)
    for k in a.names:
        # same FMUs, parameters, steps and order: bit-identical
        np.testing.assert_array_equal(a[k], b[k])


def test_hand_written_ssd_runs_like_direct_build(fmus, hand_dir):
    m = read_ssp(hand_dir / "SystemStructure.ssd", step=0.01, component_steps={"plant": 0.005})
    assert list(m.components) == ["plant", "ctrl"]
    assert m.components["plant"].parameters == {"k": 40.0, "x0": 0.2}
    assert m.components["ctrl"].parameters == {"kp": 10.0}
    assert [(c.src, c.dst) for c in m.connections] == [("plant.x", "ctrl.y"), ("ctrl.u", "plant.F")]
    assert_same(m.run(1.0, record=RECORD), direct_master(fmus).run(1.0, record=RECORD))


def test_hand_written_ssp_archive(fmus, hand_dir, tmp_path_factory):
    ssp = tmp_path_factory.mktemp("arch") / "loop.ssp"
    with zipfile.ZipFile(ssp, "w") as z:
        for f in hand_dir.rglob("*"):
            if f.is_file():
                z.write(f, f.relative_to(hand_dir).as_posix())
    m = read_ssp(ssp, step=0.01, component_steps={"plant": 0.005})
    assert_same(m.run(1.0, record=RECORD), direct_master(fmus).run(1.0, record=RECORD))


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("kind", ["ssp", "ssd"])
def test_round_trip(fmus, tmp_path, kind, scheme):
    m = direct_master(fmus, scheme)
    path = tmp_path / f"sys.{kind}"
    (write_ssp if kind == "ssp" else write_ssd)(m, path)
    if kind == "ssp":
        assert {"SystemStructure.ssd", "resources/plant.fmu", "resources/ctrl.fmu"} <= set(
            zipfile.ZipFile(path).namelist())
    back = read_ssp(path)  # step, scheme, order and component steps from our annotation
    assert back.step == m.step and back.scheme == scheme and back.order == m.order
    assert back.components["plant"].step == 0.005
    assert_same(back.run(1.0, record=RECORD), m.run(1.0, record=RECORD))


def test_round_trip_of_integer_and_boolean_parameters(tmp_path):
    f = build_test_fmu("counter", tmp_path, fmi_version="3.0")
    m = Master(0.01)
    m.add(FMUComponent("c", f, parameters={"increment": 4, "enabled": False, "scale": 2.5}))
    write_ssd(m, tmp_path / "c.ssd")
    back = read_ssp(tmp_path / "c.ssd")
    assert back.components["c"].parameters == {"increment": 4, "enabled": False, "scale": 2.5}


class Src(PythonComponent):
    outputs = (Port("y"),)


def test_python_component_cannot_be_written(fmus, tmp_path):
    m = Master(0.01)
    m.add(Src("src"))
    with pytest.raises(TopologyError, match="component 'src': .*only FMU components"):
        write_ssd(m, tmp_path / "x.ssd")


@pytest.mark.parametrize("edit, match", [
    (('startElement="plant" ', ""), "system's own connectors are not supported"),
    (('endConnector="y"', 'endConnector="yy"'), r"component 'ctrl': no variable 'yy'"),
    (("ssd:Component name=\"ctrl\"", "ssd:Component name=\"ctrl\" type=\"application/x-ssp-definition\""),
     "is not an FMU"),
])
def test_unsupported_or_bad_ssd(hand_dir, edit, match):
    ssd = hand_dir / "SystemStructure.ssd"
    ssd.write_text(HAND_SSD.replace(*edit))
    with pytest.raises(TopologyError, match=match):
        read_ssp(ssd, step=0.01)


def test_step_required_without_annotation(hand_dir):
    with pytest.raises(TopologyError, match="does not give a macro step"):
        read_ssp(hand_dir / "SystemStructure.ssd")
