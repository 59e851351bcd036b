"""SSP 1.0 system structure files: read a system built elsewhere, write the ones we build.

Reading (:func:`read_ssp`) supports one flat ``<ssd:System>`` of FMU components
(``type="application/x-fmu-sharedlibrary"``, the default), their ``<ssd:Connection>`` elements
(``startElement``/``startConnector`` -> ``endElement``/``endConnector``) and parameter bindings
given inline (``<ssd:ParameterValues><ssv:ParameterSet>``) or as ``.ssv`` files, with an optional
``prefix``. A connection's ``<ssc:LinearTransformation factor= offset=>`` (SSP 1.0: target =
factor * source + offset; defaults 1 and 0) is applied by the master (Real connectors); its graphical
``ssd:ConnectionGeometry`` and ``ssc:Annotations`` are ignored. Parameter bindings on the
``ssd:System`` apply to the components: every parameter name (after the binding's ``prefix``) must be
``<component>.<variable>``, and the value overrides the component's own binding (the binding nearer
the root wins). Anything else is refused by name with a :class:`TopologyError`, never ignored: the
other transformations (``ssc:BooleanMappingTransformation``, ``ssc:IntegerMappingTransformation``,
``ssc:EnumerationMappingTransformation``), connections to the system's own connectors, system
parameters that name no component, nested systems, signal dictionaries, parameter mappings and
unknown children of the system or of a connection. A ``source`` is resolved relative to the ``.ssd``
(for a ``.ssp``: the archive root, extracted to a temporary directory that lives as long as the
returned master).

Writing (:func:`write_ssd`, :func:`write_ssp`): FMU components only (a PythonComponent has no SSP
representation); every scalar connection becomes one ``<ssd:Connection>`` (with its
``ssc:LinearTransformation`` when it has a factor or an offset); the FMU parameters are
written inline; the macro step, scheme, order and component steps, which SSP 1.0 cannot express, go
into an ``<ssc:Annotation type="org.masmpc.cosim">`` (in the root's ``ssd:Annotations``, as the SSP 1.0
schema wants; files with the older root ``ssc:Annotations`` are still read) that :func:`read_ssp` uses when
``step`` is not given. Optionally a ``stop_time`` becomes the standard ``ssd:DefaultExperiment`` and
``notes`` become ``<masmpc:Note>`` texts of the annotation.
"""

from __future__ import annotations

import math
import os
import pathlib
import re
import shutil
import tempfile
import urllib.parse
import weakref
import xml.etree.ElementTree as ET
import zipfile
import zlib
from collections.abc import Mapping, Sequence
from typing import Any

from .decimal_text import decimal
from .errors import TopologyError
from .fmu_component import FMUComponent
from .master import Master

__all__ = ["MAX_SSP_UNPACKED_BYTES", "read_ssp", "ssd_root", "write_ssd", "write_ssp", "SSD_NS", "SSC_NS", "SSV_NS"]

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
MASMPC_NS = "urn:masmpc:cosim"
_ANNOTATION = "org.masmpc.cosim"
_FMU_TYPE = "application/x-fmu-sharedlibrary"


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def _resolve_source(base: pathlib.Path, source: str) -> pathlib.Path:
    parsed = urllib.parse.urlparse(source)
    if parsed.scheme == "file":
        return pathlib.Path(urllib.parse.unquote(parsed.path))
    if parsed.scheme and len(parsed.scheme) > 1:
        raise TopologyError(f"component source {source!r}: only relative paths and file: URIs are supported")
    return (base / urllib.parse.unquote(source)).resolve()


_INTEGER = re.compile(r"[+-]?[0-9]+")  # xs:int, as SSV writes it (no "3_5", no "1e3", no spaces inside)
_INT32 = (-2**31, 2**31 - 1)
_BOOLEANS = {"true": True, "1": True, "false": False, "0": False}  # xs:boolean, exactly


def _double(text: str) -> float:
    """``text`` read as an xs:double (NaN if it is not one: :func:`fmu.decimal_text.decimal`, not Python's ``float``,
    which also reads ``"3_5"`` as 35 and Unicode digits)."""
    try:
        return decimal(text)
    except ValueError:
        return math.nan


def _ssv_value(tag: str, text: str | None, name: str, where: str):
    """The value of one ``<ssv:Real|Integer|Enumeration|Boolean|String value=...>`` or a TopologyError
    naming ``where`` (the file), the parameter, the element and the text."""
    if tag not in ("Real", "Integer", "Enumeration", "Boolean", "String"):
        raise TopologyError(f"{where}: parameter {name!r}: SSV type {tag} is not supported (Real, Integer, "
                            "Enumeration, Boolean or String)")
    if text is None:
        raise TopologyError(f"{where}: parameter {name!r}: <ssv:{tag}> has no value attribute")
    if tag == "String":
        return text
    s = text.strip()
    if tag == "Real":
        value = _double(s)
        if not math.isfinite(value):
            raise TopologyError(f"{where}: parameter {name!r}: <ssv:Real value={text!r}>: expected a finite "
                                "number")
        return value
    if tag == "Boolean":
        if s.lower() not in _BOOLEANS:
            raise TopologyError(f"{where}: parameter {name!r}: <ssv:Boolean value={text!r}>: expected true, "
                                "false, 1 or 0")
        return _BOOLEANS[s.lower()]
    if not _INTEGER.fullmatch(s) or not _INT32[0] <= int(s) <= _INT32[1]:
        raise TopologyError(f"{where}: parameter {name!r}: <ssv:{tag} value={text!r}>: expected an integer "
                            f"in [{_INT32[0]}, {_INT32[1]}]")
    return int(s)


def _parameter_set(elem: ET.Element, prefix: str, where: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for p in elem.iter(_q(SSV_NS, "Parameter")):
        if not p.get("name"):
            raise TopologyError(f"{where}: an ssv:Parameter without a name (attribute name)")
        name = prefix + p.get("name")
        values = [child for child in p if child.tag.split("}", 1)[-1] != "Annotations"]
        if len(values) != 1:
            raise TopologyError(f"{where}: parameter {name!r}: expected one value element (ssv:Real, "
                                f"ssv:Integer, ...), got {len(values)}")
        out[name] = _ssv_value(values[0].tag.split("}", 1)[-1], values[0].get("value"), name, where)
    return out


def _tag(elem: ET.Element) -> str:
    """``prefix:Name`` of an element in one of the SSP namespaces (for messages), else its tag."""
    ns, _, local = elem.tag[1:].partition("}") if elem.tag.startswith("{") else ("", "", elem.tag)
    prefix = {SSD_NS: "ssd", SSC_NS: "ssc", SSV_NS: "ssv", MASMPC_NS: "masmpc"}.get(ns)
    return f"{prefix}:{local}" if prefix else elem.tag


def _bindings(comp: ET.Element, base: pathlib.Path, what: str) -> dict[str, Any]:
    params: dict[str, Any] = {}
    for b in comp.findall(f"{_q(SSD_NS, 'ParameterBindings')}/{_q(SSD_NS, 'ParameterBinding')}"):
        if b.find(_q(SSD_NS, "ParameterMapping")) is not None:
            raise TopologyError(f"{what}: parameter mappings (ssd:ParameterMapping) are not supported")
        kind = b.get("type", "application/x-ssp-parameter-set")
        if kind != "application/x-ssp-parameter-set":
            raise TopologyError(f"{what}: ssd:ParameterBinding type {kind!r} is not supported (only SSV parameter "
                                "sets, application/x-ssp-parameter-set)")
        prefix = b.get("prefix", "")
        src = b.get("source")
        if src:
            ssv = _resolve_source(base, src)
            try:
                root = ET.parse(ssv).getroot()
            except (OSError, *_XML_ERRORS) as exc:
                raise TopologyError(f"{what}: parameter set {src!r} ({ssv}) cannot be read: {exc}") from None
            if root.tag != _q(SSV_NS, "ParameterSet"):
                raise TopologyError(f"{what}: parameter set {src!r}: root element must be ssv:ParameterSet in "
                                    f"namespace {SSV_NS}, got {root.tag}")
            params.update(_parameter_set(root, prefix, f"{what}: parameter set {src!r}"))
        values = b.find(_q(SSD_NS, "ParameterValues"))
        if values is not None:
            params.update(_parameter_set(values, prefix, what))
    return params


#: What parsing bad XML raises: malformed text, bytes invalid in its encoding, an encoding Python does not know
#: (LookupError) or cannot read (ValueError: "multi-byte encodings are not supported").
_XML_ERRORS = (ET.ParseError, UnicodeError, LookupError, ValueError)


_SYSTEM_CHILDREN = {"Connectors", "Elements", "Connections", "ParameterBindings", "Annotations",
                    "SystemGeometry", "GraphicalElements"}
_IGNORED_CONNECTION_CHILDREN = {"ConnectionGeometry", "Annotations"}  # drawing and tool data


def _check_system(system: ET.Element, ssd_name: str) -> None:
    for child in system:
        local = child.tag.split("}", 1)[-1]
        if local == "SignalDictionaries":
            raise TopologyError(f"{ssd_name}: signal dictionaries (ssd:SignalDictionaries) are not supported")
        if local not in _SYSTEM_CHILDREN or not child.tag.startswith(f"{{{SSD_NS}}}"):
            raise TopologyError(f"{ssd_name}: <{_tag(child)}> in ssd:System {system.get('name')!r} is not "
                                "supported")


def _system_bindings(system: ET.Element, base: pathlib.Path, names: set[str],
                     ssd_name: str) -> dict[str, dict[str, Any]]:
    """Parameter bindings of the system itself, by component: ``"comp.var"`` -> ``{comp: {var: value}}``."""
    out: dict[str, dict[str, Any]] = {}
    for name, value in _bindings(system, base, f"{ssd_name}: ssd:System {system.get('name')!r}").items():
        comp, dot, var = name.partition(".")
        if not dot or not var or comp not in names:
            raise TopologyError(
                f"ssd:System {system.get('name')!r}: parameter binding {name!r} does not name "
                f"'<component>.<variable>' of a component of the system ({', '.join(sorted(names)) or 'none'}); "
                "parameters of the system's own connectors are not supported")
        out.setdefault(comp, {})[var] = value
    return out


def _float_attr(elem: ET.Element, key: str, default: float, where: str) -> float:
    text = elem.get(key)
    if text is None:
        return default
    value = _double(text)
    if not math.isfinite(value):
        raise TopologyError(f"{where}: {_tag(elem)} {key}={text!r} is not a finite number")
    return value


def _transformation(conn: ET.Element, label: str) -> tuple[float, float]:
    """(factor, offset) of a connection: its ssc:LinearTransformation, else (1, 0); refuses anything else."""
    factor, offset = 1.0, 0.0
    for child in conn:
        local = child.tag.split("}", 1)[-1]
        if local in _IGNORED_CONNECTION_CHILDREN:
            continue
        if child.tag == _q(SSC_NS, "LinearTransformation"):
            factor = _float_attr(child, "factor", 1.0, f"connection {label}")
            offset = _float_attr(child, "offset", 0.0, f"connection {label}")
            continue
        raise TopologyError(f"connection {label}: <{_tag(child)}> is not supported (of the SSP transformations "
                            "only ssc:LinearTransformation is applied)")
    return factor, offset


def _annotation(root: ET.Element) -> ET.Element | None:
    for a in root.iter(_q(SSC_NS, "Annotation")):
        if a.get("type") == _ANNOTATION:
            return a.find(_q(MASMPC_NS, "Cosim"))
    return None


#: Most bytes an ``.ssp`` archive may unpack to (its members' declared sizes, checked before extracting): an
#: exported system of the benchmark is about 1 MB, a 400-floor plant FMU about 10 MB (C sources included).
MAX_SSP_UNPACKED_BYTES = 2 * 1024**3

#: What reading a damaged zip raises: a bad CRC or header, a truncated member, a bad deflate stream.
_ZIP_ERRORS = (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, ValueError, NotImplementedError)


def _extract(path: pathlib.Path, into: str) -> None:
    """Unpack the archive ``path`` into ``into``: a TopologyError for a corrupt archive (a member's CRC, a
    truncated file) or one that unpacks to more than :data:`MAX_SSP_UNPACKED_BYTES`."""
    try:
        with zipfile.ZipFile(path) as z:
            total = sum(info.file_size for info in z.infolist())
            if total > MAX_SSP_UNPACKED_BYTES:
                raise TopologyError(f"{path}: the archive unpacks to {total} bytes, expected at most "
                                    f"{MAX_SSP_UNPACKED_BYTES} (fmu.ssp.MAX_SSP_UNPACKED_BYTES)")
            z.extractall(into)
    except _ZIP_ERRORS as exc:
        raise TopologyError(f"{path}: not a readable SSP archive (a corrupt zip member: {exc})") from None


def _parse_xml(file: pathlib.Path, archive: pathlib.Path | None = None) -> ET.Element:
    """The root element of the XML ``file`` (of ``archive``, for the message), or a TopologyError."""
    where = f"{archive}: {file.name}" if archive else str(file)
    try:
        return ET.parse(file).getroot()
    except OSError as exc:
        raise TopologyError(f"{where}: cannot be read ({exc})") from None
    except _XML_ERRORS as exc:
        raise TopologyError(f"{where}: not well-formed XML ({exc})") from None


def ssd_root(path: str | os.PathLike) -> ET.Element:
    """The root element of the ``SystemStructure.ssd`` of an ``.ssp`` archive, or of an ``.ssd`` file.

    Raises
    ------
    TopologyError
        A corrupt archive, one without ``SystemStructure.ssd``, XML that is not well-formed.
    """
    path = pathlib.Path(path)
    if not zipfile.is_zipfile(path):
        return _parse_xml(path)
    try:
        with zipfile.ZipFile(path) as z:
            info = z.getinfo("SystemStructure.ssd")
            if info.file_size > MAX_SSP_UNPACKED_BYTES:
                raise TopologyError(f"{path}: SystemStructure.ssd unpacks to {info.file_size} bytes, expected at "
                                    f"most {MAX_SSP_UNPACKED_BYTES} (fmu.ssp.MAX_SSP_UNPACKED_BYTES)")
            data = z.read(info)
    except KeyError:
        raise TopologyError(f"{path} has no SystemStructure.ssd at its root") from None
    except _ZIP_ERRORS as exc:
        raise TopologyError(f"{path}: not a readable SSP archive (a corrupt zip member: {exc})") from None
    try:
        return ET.fromstring(data)
    except _XML_ERRORS as exc:
        raise TopologyError(f"{path}: SystemStructure.ssd: not well-formed XML ({exc})") from None


def read_ssp(path: str | os.PathLike, *, step: float | None = None, scheme: str | None = None,
             component_steps: Mapping[str, float] | None = None):
    """Build a :class:`fmu.Master` from an SSP 1.0 ``.ssp`` archive or ``.ssd`` file.

    Parameters
    ----------
    path : path-like
        ``.ssp`` (a zip holding ``SystemStructure.ssd``) or ``.ssd``.
    step : float, optional
        Macro step, s. Default: the one in our annotation; required if the file has none.
    scheme : {"gauss-seidel", "jacobi"}, optional
        Default: the annotation's, else ``"gauss-seidel"``.
    component_steps : mapping of str to float, optional
        Own steps by component name, s; override the annotation's.

    Returns
    -------
    fmu.Master

    Raises
    ------
    TopologyError
        Unsupported SSP content, a missing FMU, no step, or any connection error.
    """
    path = pathlib.Path(path)
    tmp = None
    if zipfile.is_zipfile(path):
        tmp = tempfile.mkdtemp(prefix="masmpc_ssp_")
        try:
            _extract(path, tmp)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        ssd = pathlib.Path(tmp, "SystemStructure.ssd")
        if not ssd.is_file():
            shutil.rmtree(tmp, ignore_errors=True)
            raise TopologyError(f"{path} has no SystemStructure.ssd at its root")
    else:
        ssd = path
    try:
        root = _parse_xml(ssd, path if tmp else None)
        if root.tag != _q(SSD_NS, "SystemStructureDescription"):
            raise TopologyError(f"{ssd.name}: root element must be ssd:SystemStructureDescription in "
                                f"namespace {SSD_NS}, got {root.tag}")
        system = root.find(_q(SSD_NS, "System"))
        if system is None:
            raise TopologyError(f"{ssd.name}: no ssd:System element")
        ann = _annotation(root)
        steps = {}
        order = None
        if ann is not None:
            where = f"{ssd.name}: annotation {_ANNOTATION}"
            if step is None and ann.get("step"):
                step = _float_attr(ann, "step", 0.0, where)
            scheme = scheme or ann.get("scheme")
            for c in ann.findall(_q(MASMPC_NS, "Component")):
                if c.get("step"):
                    steps[c.get("name")] = _float_attr(c, "step", 0.0, f"{where}: component {c.get('name')!r}")
            order = ann.get("order", "").split() or None
        steps.update(component_steps or {})
        if step is None:
            raise TopologyError(f"{ssd.name} does not give a macro step: pass step=")
        master = Master(step, scheme=scheme or "gauss-seidel", order=order)
        _check_system(system, ssd.name)
        elements = system.find(_q(SSD_NS, "Elements"))
        base = ssd.parent
        names = {el.get("name") for el in ([] if elements is None else list(elements))}
        from_system = _system_bindings(system, base, names, ssd.name)
        for el in ([] if elements is None else list(elements)):
            tag = el.tag.split("}", 1)[-1]
            if tag != "Component":
                raise TopologyError(f"{ssd.name}: element <{tag} name={el.get('name')!r}> is not supported "
                                    "(only a flat system of FMU components)")
            name = el.get("name")
            if el.get("type", _FMU_TYPE) != _FMU_TYPE:
                raise TopologyError(f"component '{name}': type {el.get('type')!r} is not an FMU", component=name)
            src = _resolve_source(base, el.get("source", ""))
            params = {**_bindings(el, base, f"{ssd.name}: component '{name}'"), **from_system.get(name, {})}  # the system's binding wins
            master.add(FMUComponent(name, src, step=steps.get(name), parameters=params))
        conns = system.find(_q(SSD_NS, "Connections"))
        for c in ([] if conns is None else conns.findall(_q(SSD_NS, "Connection"))):
            se, sc, ee, ec = (c.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector"))
            label = f"{se or '<system>'}.{sc} -> {ee or '<system>'}.{ec}"
            if not se or not ee:
                raise TopologyError(f"connection {label}: connections to the system's own connectors are not "
                                    "supported")
            factor, offset = _transformation(c, label)
            master.connect(f"{se}.{sc}", f"{ee}.{ec}", factor=factor, offset=offset)
    except BaseException:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)
        raise
    if tmp:
        weakref.finalize(master, shutil.rmtree, tmp, True)
    return master


def _type_elem(typ: str) -> str:
    return {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"}.get(typ, "Real")


def _ssd_tree(master, sources: Mapping[str, str], name: str, stop_time: float | None = None,
              notes: Sequence[str] = ()) -> ET.ElementTree:
    ET.register_namespace("ssd", SSD_NS)
    ET.register_namespace("ssc", SSC_NS)
    ET.register_namespace("ssv", SSV_NS)
    ET.register_namespace("masmpc", MASMPC_NS)
    root = ET.Element(_q(SSD_NS, "SystemStructureDescription"), {"version": "1.0", "name": name})
    system = ET.SubElement(root, _q(SSD_NS, "System"), {"name": "root"})
    elements = ET.SubElement(system, _q(SSD_NS, "Elements"))
    used: dict[str, list[str]] = {}
    for con in master.connections:
        used.setdefault(con.src_component, []).extend(con.src_channels)
        used.setdefault(con.dst_component, []).extend(con.dst_channels)
    for comp in master.components.values():
        if not isinstance(comp, FMUComponent):
            raise TopologyError(f"it is a {type(comp).__name__}; only FMU components can be written to SSP",
                                component=comp.name)
        el = ET.SubElement(elements, _q(SSD_NS, "Component"),
                           {"name": comp.name, "type": _FMU_TYPE, "source": sources[comp.name]})
        chans = list(dict.fromkeys(used.get(comp.name, [])))
        if chans:
            cons = ET.SubElement(el, _q(SSD_NS, "Connectors"))
            for ch in chans:
                info = comp.channels[ch]
                c = ET.SubElement(cons, _q(SSD_NS, "Connector"), {"name": ch, "kind": info.causality})
                ET.SubElement(c, _q(SSC_NS, _type_elem(info.type)))
        if comp.parameters:
            pb = ET.SubElement(ET.SubElement(el, _q(SSD_NS, "ParameterBindings")), _q(SSD_NS, "ParameterBinding"))
            ps = ET.SubElement(ET.SubElement(pb, _q(SSD_NS, "ParameterValues")), _q(SSV_NS, "ParameterSet"),
                               {"version": "1.0", "name": f"{comp.name}_parameters"})
            params = ET.SubElement(ps, _q(SSV_NS, "Parameters"))
            for k, v in comp.parameters.items():
                v = v[0] if isinstance(v, tuple) else v
                p = ET.SubElement(params, _q(SSV_NS, "Parameter"), {"name": k})
                typ = comp.channels[k].type
                if typ == "Boolean":
                    ET.SubElement(p, _q(SSV_NS, "Boolean"), {"value": "true" if v else "false"})
                elif typ == "Integer":
                    ET.SubElement(p, _q(SSV_NS, "Integer"), {"value": str(int(v))})
                elif typ == "Real":
                    ET.SubElement(p, _q(SSV_NS, "Real"), {"value": repr(float(v))})
                else:
                    ET.SubElement(p, _q(SSV_NS, "String"), {"value": str(v)})
    connections = ET.SubElement(system, _q(SSD_NS, "Connections"))
    for con in master.connections:
        for a, b in zip(con.src_channels, con.dst_channels, strict=True):
            c = ET.SubElement(connections, _q(SSD_NS, "Connection"),
                              {"startElement": con.src_component, "startConnector": a,
                               "endElement": con.dst_component, "endConnector": b})
            if con.transformed:
                ET.SubElement(c, _q(SSC_NS, "LinearTransformation"),
                              {"factor": repr(con.factor), "offset": repr(con.offset)})
    if stop_time is not None:  # the standard's own element (other tools read it); startTime is always 0
        ET.SubElement(root, _q(SSD_NS, "DefaultExperiment"), {"startTime": "0.0", "stopTime": repr(float(stop_time))})
    anns = ET.SubElement(root, _q(SSD_NS, "Annotations"))  # SSP 1.0 XSD: ssd:Annotations holding ssc:Annotation
    ann = ET.SubElement(anns, _q(SSC_NS, "Annotation"), {"type": _ANNOTATION})
    attrs = {"step": repr(master.step), "scheme": master.scheme}
    if master.order is not None:
        attrs["order"] = " ".join(master.order)
    cosim = ET.SubElement(ann, _q(MASMPC_NS, "Cosim"), attrs)
    for comp in master.components.values():
        if comp.step is not None:
            ET.SubElement(cosim, _q(MASMPC_NS, "Component"), {"name": comp.name, "step": repr(comp.step)})
    for text in notes:  # what a reader should know (e.g. a part of the run that is not in the system)
        ET.SubElement(cosim, _q(MASMPC_NS, "Note")).text = text
    ET.indent(root)
    return ET.ElementTree(root)


def write_ssd(master, path: str | os.PathLike, *, name: str = "system", stop_time: float | None = None,
              notes: Sequence[str] = ()) -> None:
    """Write ``master`` as an ``.ssd``; FMU sources are paths relative to the file's directory.

    ``stop_time`` (s) becomes the standard ``<ssd:DefaultExperiment startTime="0.0" stopTime=...>``;
    ``notes`` become ``<masmpc:Note>`` texts in our annotation (:func:`read_ssp` ignores both).
    """
    path = pathlib.Path(path).absolute()
    sources = {}
    for comp in master.components.values():
        p = getattr(comp, "path", None)
        if p is not None:
            sources[comp.name] = urllib.parse.quote(os.path.relpath(p, path.parent).replace(os.sep, "/"))
    _ssd_tree(master, sources, name, stop_time, notes).write(path, xml_declaration=True, encoding="UTF-8")


def write_ssp(master, path: str | os.PathLike, *, name: str = "system", stop_time: float | None = None,
              notes: Sequence[str] = ()) -> None:
    """Write ``master`` as an ``.ssp`` archive: ``SystemStructure.ssd`` + ``resources/<component>.fmu``
    (``stop_time`` and ``notes`` as :func:`write_ssd`)."""
    path = pathlib.Path(path).absolute()
    sources = {c.name: f"resources/{c.name}.fmu" for c in master.components.values()}
    tree = _ssd_tree(master, sources, name, stop_time, notes)
    with tempfile.TemporaryDirectory(prefix="masmpc_ssp_") as tmp:
        ssd = pathlib.Path(tmp, "SystemStructure.ssd")
        tree.write(ssd, xml_declaration=True, encoding="UTF-8")
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
            z.write(ssd, "SystemStructure.ssd")
            for comp in master.components.values():
                z.write(comp.path, sources[comp.name])
