"""fmu.ssp on content beyond connections: linear transformations applied and written back, system parameter
bindings, and content we cannot apply refused by name (our own small C test FMUs)."""

import numpy as np
import pytest

from fmu import FMUComponent, Master, TopologyError
from fmu.ssp import SSC_NS, SSD_NS, read_ssp, write_ssd


def _binding(params: dict[str, float]) -> str:
    items = "".join(f'<ssv:Parameter name="{k}"><ssv:Real value="{v!r}"/></ssv:Parameter>' for k, v in params.items())
    return ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
            f'<ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>{items}</ssv:Parameters></ssv:ParameterSet>'
            '</ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')


def _ssd(tmp_path, c_fmus, *, connection_body="", system_extra="", counter_params=None):
    """gain (k = 2, u = 1.5) -> counter (y = scale u), FMI 2; the .ssd beside copies of the FMUs."""
    for name in ("gain", "counter"):
        (tmp_path / f"{name}.fmu").write_bytes(c_fmus[name, "2.0"].read_bytes())
    text = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="{SSD_NS}" xmlns:ssc="{SSC_NS}"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="t">
  <ssd:System name="root">
    <ssd:Elements>
      <ssd:Component name="g" source="gain.fmu">{_binding({"k": 2.0, "u": 1.5})}</ssd:Component>
      <ssd:Component name="c" source="counter.fmu">{_binding(counter_params or {})}</ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="g" startConnector="y" endElement="c" endConnector="u">{connection_body}
      </ssd:Connection>
    </ssd:Connections>
    {system_extra}
  </ssd:System>
</ssd:SystemStructureDescription>
"""
    path = tmp_path / "system.ssd"
    path.write_text(text)
    return path


def test_ssp_linear_transformation_is_applied_and_written_back(tmp_path, c_fmus):
    body = ('<ssc:LinearTransformation factor="3" offset="0.5"/>'
            '<ssd:ConnectionGeometry pointsX="1 2" pointsY="1 2"/>')
    m = read_ssp(_ssd(tmp_path, c_fmus, connection_body=body), step=0.01)
    assert (m.connections[0].factor, m.connections[0].offset) == (3.0, 0.5)
    rec = m.run(0.03, record=["g.y", "c.u", "c.y"])
    # exact: 2 * 1.5 = 3, 3 * 3 + 0.5 = 9.5 in binary floating point
    assert np.all(rec["g.y"] == 3.0) and np.all(rec["c.u"] == 9.5)  # the input is recorded as fed
    assert np.all(rec["c.y"][1:] == 9.5)
    write_ssd(m, tmp_path / "again.ssd")
    again = read_ssp(tmp_path / "again.ssd")
    assert (again.connections[0].factor, again.connections[0].offset) == (3.0, 0.5)


@pytest.mark.parametrize("element", [
    '<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>'
    '</ssc:BooleanMappingTransformation>',
    '<ssc:IntegerMappingTransformation><ssc:MapEntry source="1" target="2"/></ssc:IntegerMappingTransformation>',
    '<ssc:EnumerationMappingTransformation><ssc:MapEntry source="a" target="b"/>'
    '</ssc:EnumerationMappingTransformation>',
    '<ssd:Unknown/>',
])
def test_ssp_other_connection_children_are_refused_by_name(tmp_path, c_fmus, element):
    name = element[1:].split(">", 1)[0].split(" ", 1)[0].rstrip("/")
    with pytest.raises(TopologyError, match=rf"connection g\.y -> c\.u: <{name}> is not supported"):
        read_ssp(_ssd(tmp_path, c_fmus, connection_body=element), step=0.01)


def test_ssp_system_parameter_bindings_override_the_components(tmp_path, c_fmus):
    path = _ssd(tmp_path, c_fmus, counter_params={"scale": 2.0}, system_extra=_binding({"c.scale": 4.0}))
    rec = read_ssp(path, step=0.01).run(0.02, record=["c.y"])
    assert rec["c.y"][-1] == 12.0  # 4 * (2 * 1.5), exact; the component's own scale = 2 would give 6


@pytest.mark.parametrize(("extra", "match"), [
    (_binding({"scale": 4.0}), r"parameter binding 'scale' does not name '<component>.<variable>'"),
    (_binding({"x.scale": 4.0}), r"parameter binding 'x.scale' does not name"),
    ("<ssd:SignalDictionaries/>", r"signal dictionaries \(ssd:SignalDictionaries\) are not supported"),
    ("<ssd:Mystery/>", r"<ssd:Mystery> in ssd:System 'root' is not supported"),
])
def test_ssp_system_content_we_cannot_apply_is_refused(tmp_path, c_fmus, extra, match):
    with pytest.raises(TopologyError, match=match):
        read_ssp(_ssd(tmp_path, c_fmus, system_extra=extra), step=0.01)


def test_transformation_on_a_non_real_connection_is_refused(c_fmus):
    m = Master(0.01)
    m.add(FMUComponent("a", c_fmus["counter", "2.0"]))
    m.add(FMUComponent("b", c_fmus["counter", "2.0"]))
    with pytest.raises(TopologyError, match=r"needs Real channels; 'a.n' is Integer"):
        m.connect("a.n", "b.ui", factor=2.0)
    with pytest.raises(TopologyError, match=r"offset must be a finite number, got nan"):
        m.connect("a.y", "b.u", offset=float("nan"))
