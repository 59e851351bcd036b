"""The FMU-writing toolkit: model descriptions, C stubs, C literals and the checks every exporter shares.

The exporters of this package (:func:`fmu.export.export_plant`, :func:`fmu.devices.export_mr_damper`,
:func:`fmu.table_player.export_table_player`) describe their FMU as a list of :class:`Variable`
(scalar Real / Float64 variables, value reference = position) and write it with these pieces:

- :func:`model_description` -- ``modelDescription.xml`` for FMI 2.0 or 3.0 Co-Simulation: the header,
  the ``CoSimulation`` capabilities, the unit definitions of the units used (from :data:`UNITS`), the
  log categories, the default experiment, the variables and the ``ModelStructure`` (outputs and initial
  unknowns with their dependencies).
- :func:`c_stubs` -- C definitions of every function of the standard that the FMU's own C leaves out
  (read from the ``...TYPE`` typedefs of ``fmi2FunctionTypes.h`` / ``fmi3FunctionTypes.h``): each
  returns an error (0 for non-status functions), and, given a reporter, logs why through the instance.
- :func:`core_sources` -- the C of an FMU built on the core interface ``fmu/c/fmu_core.h`` (the plant and
  the MR damper): the FMI wrapper of the version, the shared lifecycle, the generated ``fmu_model.h``
  naming the model's core header, and the stubs.
- :func:`c_string`, :func:`c_array` -- C literals of user text and of numbers (exact doubles).
- :func:`content_token` -- the GUID / instantiation token from the FMU's content (same content, same FMU).
- :func:`check_fmi_version`, :func:`check_step`, :func:`check_description`, :func:`check_destination` --
  argument checks raising :class:`~fmu.errors.PlantExportError` that name the argument.
"""

from __future__ import annotations

import hashlib
import math
import os
import pathlib
import re
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from typing import Literal
from xml.sax.saxutils import quoteattr

import numpy as np

from .build import fmi_headers_dir
from .errors import PlantExportError

__all__ = [
    "FMIVersion", "UNITS", "Variable", "CORE_WRAPPERS", "model_description", "c_stubs", "core_sources",
    "c_string", "c_array", "content_token", "float64_le", "read_template", "check_fmi_version", "check_step",
    "check_description", "check_destination", "PLANT_LOG_CATEGORIES",
]

FMIVersion = Literal["2.0", "3.0"]

#: Unit definitions (SI base-unit exponents) of every unit an exported FMU may declare.
UNITS = {
    "s": {"s": 1}, "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1}, "W": {"kg": 1, "m": 2, "s": -3},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1}, "N/m": {"kg": 1, "s": -2}, "1/s": {"s": -1},
    "N/(m.V)": {"m": -2, "s": 1, "A": 1}, "N.s/(m.V)": {"m": -2, "s": 2, "A": 1},
}

#: The FMI wrappers of the core interface ``fmu/c/fmu_core.h``, by FMI version.
CORE_WRAPPERS = {"2.0": "plant_fmi2.c", "3.0": "plant_fmi3.c"}

#: Log categories of the FMUs built on the core interface: (name, description).
PLANT_LOG_CATEGORIES = (("logStatusError", "rejected calls and failed steps"),
                        ("logDebug", "debug messages (when logging is on)"))


@dataclass(frozen=True)
class Variable:
    """One scalar Real / Float64 variable of a generated FMU (its value reference is its position).

    ``depends`` (outputs): the inputs it depends on directly, as ``(name, kind)`` with the FMI
    dependency kind (``"constant"``, ``"dependent"``); ``init_depends`` the same for the initial
    unknowns. ``minimum`` and ``start`` are in ``unit``.
    """

    name: str
    causality: str
    variability: str
    initial: str | None = None
    start: float | None = None
    unit: str | None = None
    description: str = ""
    minimum: float | None = None
    depends: tuple[tuple[str, str], ...] | None = None
    init_depends: tuple[tuple[str, str], ...] | None = None


# ---------------------------------------------------------------------------------------------- XML
def _num(x: float) -> str:
    return repr(float(x))


def _unit_definitions(variables: Sequence[Variable]) -> str:
    used = sorted({v.unit for v in variables if v.unit})
    if not used:
        return ""
    rows = []
    for u in used:
        base = " ".join(f'{k}="{e}"' for k, e in UNITS[u].items())
        rows.append(f"    <Unit name={quoteattr(u)}><BaseUnit {base}/></Unit>\n")
    return "  <UnitDefinitions>\n" + "".join(rows) + "  </UnitDefinitions>\n"


def _log_categories(categories: Sequence[tuple[str, str]]) -> str:
    rows = "".join(f"    <Category name={quoteattr(n)} description={quoteattr(d)}/>\n" for n, d in categories)
    return f"  <LogCategories>\n{rows}  </LogCategories>\n"


def _var_attrs(v: Variable, vr: int) -> str:
    a = f"name={quoteattr(v.name)} valueReference=\"{vr}\""
    if v.description:
        a += f" description={quoteattr(v.description)}"
    a += f' causality="{v.causality}" variability="{v.variability}"'
    if v.initial:
        a += f' initial="{v.initial}"'
    return a


def _type_attrs(v: Variable) -> str:
    a = f" unit={quoteattr(v.unit)}" if v.unit else ""
    if v.minimum is not None:
        a += f' min="{_num(v.minimum)}"'
    if v.start is not None:
        a += f' start="{_num(v.start)}"'
    return a


def _structure(indent: str, tag: str, key: str, outs: Sequence[Variable], ref: dict[str, int],
               initial: bool) -> str:
    """One ``ModelStructure`` row per output: ``<tag key="ref" dependencies=... dependenciesKind=.../>``."""
    rows = []
    for v in outs:
        deps = (v.init_depends if initial else v.depends) or ()
        rows.append(f'{indent}<{tag} {key}="{ref[v.name]}" dependencies="{" ".join(str(ref[n]) for n, _ in deps)}" '
                    f'dependenciesKind="{" ".join(k for _, k in deps)}"/>\n')
    return "".join(rows)


def model_description(
    fmi_version: FMIVersion,
    variables: Sequence[Variable],
    *,
    model_identifier: str,
    model_name: str,
    description: str,
    token: str,
    step: float,
    c_files: Sequence[str],
    generation_tool: str = "masmpc fmu.export",
    fmu_state: bool = True,
    memory_callbacks: bool = True,
    log_categories: Sequence[tuple[str, str]] = PLANT_LOG_CATEGORIES,
    stop_time: float | None = None,
) -> str:
    """The ``modelDescription.xml`` text of a Co-Simulation FMU.

    Parameters
    ----------
    fmi_version : {"2.0", "3.0"}
    variables : sequence of Variable
        In value-reference order.
    model_identifier, model_name, description, token : str
        ``token`` is the FMI 2.0 ``guid`` / FMI 3.0 ``instantiationToken``. All text is XML-escaped.
    step : float
        The default experiment's ``stepSize``, s (FMI 3.0: also ``fixedInternalStepSize``).
    c_files : sequence of str
        The C files listed in FMI 2.0 ``SourceFiles`` (FMI 3.0 lists them in ``buildDescription.xml``).
    generation_tool : str, default "masmpc fmu.export"
    fmu_state : bool, default True
        Whether the FMU can get, set and serialise its state.
    memory_callbacks : bool, default True
        FMI 2.0: whether the FMU uses the importer's memory functions
        (``canNotUseMemoryManagementFunctions`` is its negation).
    log_categories : sequence of (name, description)
    stop_time : float, optional
        The default experiment's ``stopTime``, s.
    """
    ref = {v.name: i for i, v in enumerate(variables)}
    outs = [v for v in variables if v.causality == "output"]
    state = "true" if fmu_state else "false"
    key = "guid" if fmi_version == "2.0" else "instantiationToken"
    extra = ' numberOfEventIndicators="0"' if fmi_version == "2.0" else ""
    head = (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="{fmi_version}" modelName={quoteattr(model_name)} '
        f'{key}="{token}" description={quoteattr(description)} generationTool={quoteattr(generation_tool)} '
        f'variableNamingConvention="flat"{extra}>\n'
    )
    if fmi_version == "2.0":
        index = {v.name: i + 1 for i, v in enumerate(variables)}
        sources = "".join(f"        <File name={quoteattr(f)}/>\n" for f in c_files)
        cosim = (
            f"  <CoSimulation modelIdentifier={quoteattr(model_identifier)} needsExecutionTool=\"false\" "
            'canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" '
            'maxOutputDerivativeOrder="0" canRunAsynchronuously="false" '
            'canBeInstantiatedOnlyOncePerProcess="false" '
            f'canNotUseMemoryManagementFunctions="{"false" if memory_callbacks else "true"}" '
            f'canGetAndSetFMUstate="{state}" canSerializeFMUstate="{state}" providesDirectionalDerivative="false">\n'
            f"    <SourceFiles>\n{sources}    </SourceFiles>\n"
            "  </CoSimulation>\n"
        )
        body = [f"    <ScalarVariable {_var_attrs(v, vr)}><Real{_type_attrs(v)}/></ScalarVariable>\n"
                for vr, v in enumerate(variables)]
        structure = (f"    <Outputs>\n{_structure('      ', 'Unknown', 'index', outs, index, False)}    </Outputs>\n"
                     f"    <InitialUnknowns>\n{_structure('      ', 'Unknown', 'index', outs, index, True)}"
                     "    </InitialUnknowns>\n")
    else:
        cosim = (
            f"  <CoSimulation modelIdentifier={quoteattr(model_identifier)} needsExecutionTool=\"false\" "
            f'canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="{state}" '
            f'canSerializeFMUState="{state}" providesDirectionalDerivative="false" '
            'providesAdjointDerivatives="false" canHandleVariableCommunicationStepSize="true" '
            f'fixedInternalStepSize="{_num(step)}" maxOutputDerivativeOrder="0" '
            'providesIntermediateUpdate="false" canReturnEarlyAfterIntermediateUpdate="false" '
            'hasEventMode="false" providesEvaluateDiscreteStates="false"/>\n'
        )
        body = [f"    <Float64 {_var_attrs(v, vr)}{_type_attrs(v)}/>\n" for vr, v in enumerate(variables)]
        structure = (_structure("    ", "Output", "valueReference", outs, ref, False)
                     + _structure("    ", "InitialUnknown", "valueReference", outs, ref, True))
    stop = f' stopTime="{_num(stop_time)}"' if stop_time is not None else ""
    return (
        head + cosim + _unit_definitions(variables) + _log_categories(log_categories)
        + f'  <DefaultExperiment startTime="0.0"{stop} stepSize="{_num(step)}"/>\n'
        + "  <ModelVariables>\n" + "".join(body) + "  </ModelVariables>\n"
        + "  <ModelStructure>\n" + structure + "  </ModelStructure>\n</fmiModelDescription>\n"
    )


# ---------------------------------------------------------------------------------------------- C stubs
_PROTO = re.compile(r"typedef\s+([\w\s\*]+?)\s*(fmi[23]\w+)TYPE\s*\(([^;]*?)\);", re.S)
_DEFINED = re.compile(r"^[A-Za-z_][\w \t\*]*?\b(fmi[23][A-Z]\w*)\s*\(", re.M)
_MACRO_DEFINED = re.compile(r"^[A-Z][A-Z0-9_]*\((fmi[23][A-Z]\w*),", re.M)  # NO_VARIABLES(fmi2GetInteger, ...)
_WHY = {
    "Derivative": "partial derivatives are not provided",
    "Clock": "this FMU has no clocks", "Interval": "this FMU has no clocks", "Shift": "this FMU has no clocks",
    "InputDerivatives": "canInterpolateInputs is false", "OutputDerivatives": "maxOutputDerivativeOrder is 0",
    "CancelStep": "doStep is synchronous", "Binary": "this FMU has no Binary variables",
    "Status": "this status kind is not provided",
    "VariableDependencies": "dependencies are declared in modelDescription.xml",
}


def _stub_reason(name: str) -> str:
    for key, why in _WHY.items():
        if key in name:
            return why
    return "it belongs to an interface other than Co-Simulation (this FMU is Co-Simulation only)"


def c_stubs(fmi_version: FMIVersion, c_text: str, *, comment: str, include: str | None = None,
            report: str | None = None, instance_type: str = "PlantInstance") -> str:
    """C definitions of every FMI function of the standard that ``c_text`` does not define.

    A function counts as defined when ``c_text`` has a definition of it at the start of a line, or a
    macro call at the start of a line whose first argument is its name (``NO_VARIABLES(fmi2GetInteger, ...)``).

    Parameters
    ----------
    fmi_version : {"2.0", "3.0"}
    c_text : str
        The FMU's own C (all its ``.c`` text).
    comment : str
        The first line of the generated file (a C comment without the ``/* */``).
    include : str, optional
        A header included after ``fmiXFunctions.h`` (the one declaring ``report``).
    report : str, optional
        A C function ``int report(instance_type *, const char *function, const char *why)``: a stub
        returning a status, given an instance, calls it with the reason before returning the error.
    instance_type : str, default "PlantInstance"
    """
    major = fmi_version[0]
    header = (fmi_headers_dir(fmi_version) / f"fmi{major}FunctionTypes.h").read_text()
    defined = set(_DEFINED.findall(c_text)) | set(_MACRO_DEFINED.findall(c_text))
    out = [f"/* {comment} */\n", f'#include "fmi{major}Functions.h"\n'
           + (f'#include "{include}"\n' if include else "") + "\n"]
    for ret, name, args in _PROTO.findall(header):
        if name in defined:
            continue
        ret = " ".join(ret.split())
        params = [" ".join(a.split()) for a in args.split(",") if a.strip() and a.strip() != "void"]
        # an unnamed parameter (fmi2Byte[] in fmi2SerializeFMUstateTYPE) gets a name
        params = [p.replace("[]", f" a{i}[]") if len(re.findall(r"\w+", p)) == 1 else p
                  for i, p in enumerate(params)]
        names = [re.search(r"(\w+)\s*(?:\[\s*\])?$", p).group(1) for p in params]
        voids = "".join(f"(void){n}; " for n in names)
        first_type = params[0].rsplit(names[0], 1)[0].strip() if params else ""
        if report and ret.endswith("Status") and first_type in ("fmi2Component", "fmi3Instance"):
            body = (f"{voids}if (!{names[0]}) return fmi{major}Error;\n"
                    f'    {report}(({instance_type} *){names[0]}, "{name}", "{_stub_reason(name)}");\n'
                    f"    return fmi{major}Error;")
        elif ret.endswith("Status"):
            body = f"{voids}return fmi{major}Error;"
        else:
            body = f"{voids}return 0;"
        out.append(f"{ret} {name}({', '.join(params) or 'void'}) {{\n    {body}\n}}\n\n")
    return "".join(out)


def read_template(name: str) -> str:
    """The text of the C file ``fmu/c/<name>``."""
    return resources.files("fmu").joinpath("c", name).read_text()


def core_sources(fmi_version: FMIVersion, *, core_header: str, core_files: Sequence[str], stubs_name: str,
                 tool: str, what: str) -> dict[str, str]:
    """The C sources of an FMU on the core interface ``fmu/c/fmu_core.h``, file name -> text.

    The FMI wrapper of ``fmi_version`` (:data:`CORE_WRAPPERS`) with its ``fmu_state_calls.inc``,
    ``fmu_core.h``, ``fmu_lifecycle.inc``, the model's ``core_files`` (read from ``fmu/c``), a
    generated ``fmu_model.h`` that includes ``core_header`` (the wrappers include it) and the stubs ``stubs_name`` of the functions the
    wrapper leaves out (they report through ``plant_unsupported``). The caller adds its generated
    headers (sizes, data).

    Parameters
    ----------
    fmi_version : {"2.0", "3.0"}
    core_header : str
        The model core's header, e.g. ``"plant_core.h"``.
    core_files : sequence of str
        The model core's files in ``fmu/c`` (its header included).
    stubs_name : str
        File name of the generated stubs, e.g. ``"plant_stubs.c"``.
    tool, what : str
        The generating module (``"fmu.export"``) and what the FMU is (``"this plant"``), for the
        stubs' comment.
    """
    wrapper = read_template(CORE_WRAPPERS[fmi_version])
    shared = ("fmu_core.h", "fmu_lifecycle.inc", "fmu_state_calls.inc")
    sources = {name: read_template(name) for name in (*shared, *core_files)}
    sources["fmu_model.h"] = (f"/* Generated by masmpc {tool}: the model core the FMI wrapper serves. */\n"
                              f'#include "{core_header}"\n')
    sources[CORE_WRAPPERS[fmi_version]] = wrapper
    sources[stubs_name] = c_stubs(fmi_version, wrapper, include="fmu_core.h", report="plant_unsupported",
                                  comment=f"Generated by masmpc {tool}: FMI {fmi_version} functions {what} "
                                          "does not provide.")
    return sources


# ---------------------------------------------------------------------------------------------- C literals
#: Characters written into a C string literal as themselves: printable ASCII without ``"``, ``\\`` and
#: ``?`` (``??/`` is a trigraph under ``-std=c99``). Every other byte of the UTF-8 text is an octal escape.
_C_PLAIN = frozenset(chr(c) for c in range(0x20, 0x7F)) - {'"', "\\", "?"}


def c_string(text: str) -> str:
    """``text`` as a C string literal (with the quotes) that the compiler turns back into its UTF-8 bytes.

    Printable ASCII other than ``"``, ``\\`` and ``?`` is kept; every other byte (quotes, backslashes,
    question marks, control characters, the UTF-8 bytes of non-ASCII text) becomes a three-digit octal
    escape ``\\ooo``, which, unlike a hex escape, never runs on into the next character. A NUL in
    ``text`` would end the C string early and is refused.

    Raises
    ------
    PlantExportError
        If ``text`` is not a str, contains NUL or cannot be encoded as UTF-8 (a lone surrogate).
    """
    if not isinstance(text, str):
        raise PlantExportError(f"a C string must be made from a str, got {type(text).__name__}")
    if "\0" in text:
        raise PlantExportError(f"a C string cannot hold NUL characters, got {text!r}")
    try:
        data = text.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise PlantExportError(f"a C string must be valid UTF-8 text, got {text!r} ({exc.reason})") from None
    body = "".join(chr(b) if chr(b) in _C_PLAIN else f"\\{b:03o}" for b in data)
    return f'"{body}"'


def c_array(ctype: str, name: str, values, *, size: str) -> str:
    """A ``static const`` C array ``name[size + 1]``; padded with one zero so that empty arrays stay valid C.

    Doubles are written with ``repr`` (the shortest text that reads back as the same double).
    """
    vals = list(values)
    if ctype == "double":
        text = ",".join(repr(float(x)) for x in vals)
    else:
        text = ",".join(str(int(x)) for x in vals)
    pad = "0" if ctype != "double" else "0.0"
    text = f"{text},{pad}" if text else pad
    return f"static const {ctype} {name}[{size} + 1] = {{{text}}};\n"


def float64_le(values) -> bytes:
    """``values`` as IEEE-754 float64, little-endian, row-major (the resource tables the generated C reads)."""
    return np.ascontiguousarray(np.asarray(values, dtype="<f8")).tobytes()


def content_token(data: bytes, *, version: int | None = 4) -> str:
    """A GUID ``{xxxxxxxx-...}`` from the first 16 bytes of the SHA-256 of ``data``.

    ``version`` sets the RFC 4122 version bits (None: the raw digest bytes).
    """
    digest = hashlib.sha256(data).digest()
    return "{" + str(uuid.UUID(bytes=digest[:16], version=version)) + "}"


# ---------------------------------------------------------------------------------------------- checks
def check_fmi_version(fmi_version: object) -> None:
    """``fmi_version`` is ``"2.0"`` or ``"3.0"``, else :class:`~fmu.errors.PlantExportError`."""
    if fmi_version not in CORE_WRAPPERS:
        raise PlantExportError(f"fmi_version must be '2.0' or '3.0', got {fmi_version!r}")


def check_step(step: object) -> float:
    """``step`` (s) as a float if it is a positive finite number, else :class:`~fmu.errors.PlantExportError`."""
    if isinstance(step, bool) or not isinstance(step, int | float | np.floating) or not math.isfinite(step) \
            or step <= 0:
        raise PlantExportError(f"step must be a positive finite number of seconds, got {step!r}")
    return float(step)


#: Characters a description may not hold: C0 controls U+0000-U+001F (tab and newline too), DEL and C1 controls
#: U+007F-U+009F, the UTF-16 surrogates U+D800-U+DFFF (not encodable) and U+FFFE, U+FFFF (not XML 1.0 characters).
_BAD_TEXT = re.compile("[\x00-\x1f\x7f-\x9f\ud800-\udfff\ufffe\uffff]")


def check_description(description: object) -> None:
    """``description`` is None or a str without control characters (U+0000-U+001F, U+007F-U+009F),
    surrogates and U+FFFE, U+FFFF, else :class:`~fmu.errors.PlantExportError` naming the first one."""
    if description is None:
        return
    if not isinstance(description, str):
        raise PlantExportError(f"description must be a str, got {type(description).__name__}")
    bad = _BAD_TEXT.search(description)
    if bad:
        raise PlantExportError(
            f"description must not contain control characters (U+0000-U+001F, U+007F-U+009F), surrogates or "
            f"U+FFFE/U+FFFF, got U+{ord(bad.group()):04X} at index {bad.start()} of {description!r}")


def check_destination(path: object) -> pathlib.Path:
    """The absolute FMU path, refused before anything is compiled if it cannot be written."""
    try:
        out = pathlib.Path(path).absolute()  # type: ignore[arg-type]
    except TypeError:
        raise PlantExportError(f"path must be a file path, got {type(path).__name__}") from None
    if out.is_dir():
        raise PlantExportError(f"path: cannot write the FMU to {out}: it is a folder (give a .fmu file name)")
    folder = out.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise PlantExportError(f"path: cannot write the FMU to {out}: {folder} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise PlantExportError(f"path: cannot write the FMU to {out}: the folder {folder} is not writable")
    return out
