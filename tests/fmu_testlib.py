"""Small hand-written C FMUs for the fmu tests, built with :func:`fmu.build.build_fmu`.

Each model is a C file in ``tests/fmu_sources/`` written against a shared skeleton
(``fmi2_skeleton.h`` / ``fmi3_skeleton.h``, included as ``skeleton.h``). The variables are declared
once, here, in a :class:`ModelSpec`; from it we generate both ``model_vars.h`` (index macros, start
values) and ``modelDescription.xml``, so the two agree by construction. FMI functions the skeleton
does not implement are generated as stubs returning an error, from the prototypes in fmpy's headers.
"""

from __future__ import annotations

import pathlib
import re
import uuid
from dataclasses import dataclass, field
from xml.sax.saxutils import quoteattr

from fmu.build import build_fmu, fmi_headers_dir

SOURCES = pathlib.Path(__file__).parent / "fmu_sources"

__all__ = ["Var", "ModelSpec", "MODELS", "build_test_fmu", "model_description"]


@dataclass(frozen=True)
class Var:
    name: str
    type: str  # "Real" | "Integer" | "Boolean"
    causality: str  # "parameter" | "input" | "output" | "local"
    start: float | int | bool | None = None
    unit: str | None = None
    depends: tuple[str, ...] = ()  # outputs: inputs they depend on directly


@dataclass(frozen=True)
class ModelSpec:
    name: str
    description: str
    variables: tuple[Var, ...]
    guid: str = field(default_factory=lambda: "{" + str(uuid.uuid4()) + "}")

    def ordered(self) -> list[Var]:
        """Variables in value-reference order: reals, integers, booleans."""
        return [v for t in ("Real", "Integer", "Boolean") for v in self.variables if v.type == t]


def _P(name, start, typ="Real", unit=None):
    return Var(name, typ, "parameter", start, unit)


def _In(name, start=0.0, typ="Real", unit=None):
    return Var(name, typ, "input", start, unit)


def _Out(name, typ="Real", unit=None, depends=()):
    return Var(name, typ, "output", None, unit, depends)


MODELS: dict[str, ModelSpec] = {
    "spring_mass": ModelSpec("spring_mass", "mass-spring-damper, exact ZOH step", (
        _P("m", 2.0, unit="kg"), _P("k", 50.0, unit="N/m"), _P("c", 0.8, unit="N.s/m"),
        _P("x0", 0.1, unit="m"), _P("v0", 0.0, unit="m/s"),
        _In("F", 0.0, unit="N"), _Out("x", unit="m"), _Out("v", unit="m/s"),
    )),
    "pi": ModelSpec("pi", "discrete PI controller, no feedthrough", (
        _P("kp", 20.0), _P("ki", 40.0), _P("r", 0.05, unit="m"), _P("u0", 0.0, unit="N"),
        _In("y", 0.0, unit="m"), _Out("u", unit="N"), Var("integral", "Real", "local"),
    )),
    "gain": ModelSpec("gain", "static gain y = k u", (
        _P("k", 2.0), _In("u", 0.0), _Out("y", depends=("u",)),
    )),
    "counter": ModelSpec("counter", "counts its steps", (
        _P("fail_at", 1e300, unit="s"), _P("scale", 1.0),
        _In("u", 0.0), _Out("t_sum", unit="s"), _Out("t_last", unit="s"), _Out("h_last", unit="s"),
        _Out("y"),
        _P("increment", 1, "Integer"), _In("ui", 0, "Integer"), _Out("n", "Integer"), _Out("yi", "Integer"),
        _P("enabled", True, "Boolean"), _In("ub", False, "Boolean"), _Out("yb", "Boolean"),
    )),
    "wide": ModelSpec("wide", "76 inputs, 240 outputs (transfer benchmark)", (
        *(_In(f"u_{i}", 0.0, unit="N") for i in range(1, 77)),
        *(_Out(f"y_{i}", unit="N") for i in range(1, 241)),
    )),
    "chatter": ModelSpec("chatter", "logs every step, fails at fail_at", (
        _P("fail_at", 1e300, unit="s"), _In("u", 0.0), _Out("y"), _P("tag", 0, "Integer"),
    )),
    "stopper": ModelSpec("stopper", "asks to terminate when its time reaches stop_at", (
        _P("stop_at", 1e300, unit="s"), _In("u", 0.0), _Out("y"), _Out("t_reached", unit="s"),
        _Out("n", "Integer"), _Out("stopped", "Boolean"),
    )),
    "vector_out": ModelSpec("vector_out", "a scalar output and an FMI 3 array output y[3]", (
        _In("u", 0.0), _Out("s", depends=("u",)),
    )),
}

# FMI 3 array variables declared in the model description only (name, dimension start), after the scalars
FMI3_ARRAYS: dict[str, tuple[tuple[str, int], ...]] = {"vector_out": (("y", 3),)}


def _c_value(v: Var) -> str:
    if v.type == "Real":
        return repr(float(v.start if v.start is not None else 0.0))
    return str(int(v.start or 0))


def model_vars_h(spec: ModelSpec) -> str:
    """The generated C header: counts, index and value-reference macros, start initialisers."""
    lines = [f"/* generated from fmu_testlib.MODELS[{spec.name!r}] */",
             f'#define MODEL_GUID "{spec.guid}"']
    groups = {t: [v for v in spec.variables if v.type == t] for t in ("Real", "Integer", "Boolean")}
    n = {t: len(g) for t, g in groups.items()}
    lines += [f"#define N_REALS {n['Real']}", f"#define N_INTEGERS {n['Integer']}",
              f"#define N_BOOLEANS {n['Boolean']}", f"#define VR_TIME {sum(n.values())}"]
    for t, macro in (("Real", "REAL"), ("Integer", "INTEGER"), ("Boolean", "BOOLEAN")):
        for i, v in enumerate(groups[t]):
            lines.append(f"#define X_{v.name} {i}")
        lines.append(f"#define {macro}_STARTS {{{', '.join([_c_value(v) for v in groups[t]] + ['0'])}}}")
    return "\n".join(lines) + "\n"


def _units(spec: ModelSpec) -> str:
    units = sorted({v.unit for v in spec.variables if v.unit})
    if not units:
        return ""
    return "  <UnitDefinitions>\n" + "".join(f"    <Unit name={quoteattr(u)}/>\n" for u in units) + \
        "  </UnitDefinitions>\n"


def _attrs(v: Var, fmi3: bool) -> str:
    var = {"parameter": "fixed", "input": "continuous", "output": "continuous", "local": "continuous"}[
        v.causality]
    if v.type != "Real" and var == "continuous":
        var = "discrete"
    initial = {"parameter": "exact", "input": None, "output": "calculated", "local": "calculated"}[v.causality]
    a = f"causality={quoteattr(v.causality)} variability={quoteattr(var)}"
    if initial:
        a += f" initial={quoteattr(initial)}"
    if fmi3 and v.unit:
        a += f" unit={quoteattr(v.unit)}"
    return a


def _start(v: Var) -> str:
    if v.start is None:
        return ""
    if v.type == "Boolean":
        return f' start="{"true" if v.start else "false"}"'
    if v.type == "Integer":
        return f' start="{int(v.start)}"'
    return f' start="{float(v.start)!r}"'


def model_description(spec: ModelSpec, fmi_version: str) -> str:
    """``modelDescription.xml`` text for ``spec`` (FMI "2.0" or "3.0")."""
    order = spec.ordered()
    vr = {v.name: i for i, v in enumerate(order)}
    outputs = [v for v in order if v.causality == "output"]
    if fmi_version == "2.0":
        body = []
        for v in order:
            unit = f" unit={quoteattr(v.unit)}" if v.unit else ""
            elem = f"<{v.type}{unit if v.type == 'Real' else ''}{_start(v)}/>"
            body.append(f'    <ScalarVariable name={quoteattr(v.name)} valueReference="{vr[v.name]}" '
                        f'{_attrs(v, False)}>{elem}</ScalarVariable>\n')
        index = {v.name: i + 1 for i, v in enumerate(order)}
        outs = "".join(f'      <Unknown index="{index[v.name]}" '
                       f'dependencies="{" ".join(str(index[d]) for d in v.depends)}"/>\n' for v in outputs)
        inits = "".join(f'      <Unknown index="{index[v.name]}"/>\n' for v in outputs)
        return (
            '<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<fmiModelDescription fmiVersion="2.0" modelName={quoteattr(spec.name)} guid="{spec.guid}" '
            f'description={quoteattr(spec.description)} generationTool="masmpc tests" '
            'variableNamingConvention="flat" numberOfEventIndicators="0">\n'
            f'  <CoSimulation modelIdentifier={quoteattr(spec.name)} canHandleVariableCommunicationStepSize="true" '
            'canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>\n'
            f"{_units(spec)}"
            '  <DefaultExperiment startTime="0.0" stopTime="1.0" stepSize="0.01"/>\n'
            "  <ModelVariables>\n" + "".join(body) + "  </ModelVariables>\n"
            "  <ModelStructure>\n"
            + (f"    <Outputs>\n{outs}    </Outputs>\n" if outputs else "")
            + (f"    <InitialUnknowns>\n{inits}    </InitialUnknowns>\n" if outputs else "")
            + "  </ModelStructure>\n</fmiModelDescription>\n"
        )
    if fmi_version != "3.0":
        raise ValueError(fmi_version)
    tname = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
    body = [f'    <Float64 name="time" valueReference="{len(order)}" causality="independent" '
            'variability="continuous"/>\n']
    for v in order:
        body.append(f'    <{tname[v.type]} name={quoteattr(v.name)} valueReference="{vr[v.name]}" '
                    f'{_attrs(v, True)}{_start(v)}/>\n')
    outs = "".join(f'    <Output valueReference="{vr[v.name]}" '
                   f'dependencies="{" ".join(str(vr[d]) for d in v.depends)}"/>\n' for v in outputs)
    inits = "".join(f'    <InitialUnknown valueReference="{vr[v.name]}"/>\n' for v in outputs)
    for k, (name, size) in enumerate(FMI3_ARRAYS.get(spec.name, ())):
        avr = len(order) + 1 + k
        body.append(f'    <Float64 name={quoteattr(name)} valueReference="{avr}" causality="output" '
                    f'variability="continuous" initial="calculated"><Dimension start="{size}"/></Float64>\n')
        outs += f'    <Output valueReference="{avr}"/>\n'
        inits += f'    <InitialUnknown valueReference="{avr}"/>\n'

    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="3.0" modelName={quoteattr(spec.name)} '
        f'instantiationToken="{spec.guid}" description={quoteattr(spec.description)} '
        'generationTool="masmpc tests" variableNamingConvention="flat">\n'
        f'  <CoSimulation modelIdentifier={quoteattr(spec.name)} canHandleVariableCommunicationStepSize="true" '
        'canGetAndSetFMUState="true" canSerializeFMUState="true"/>\n'
        f"{_units(spec)}"
        '  <DefaultExperiment startTime="0.0" stopTime="1.0" stepSize="0.01"/>\n'
        "  <ModelVariables>\n" + "".join(body) + "  </ModelVariables>\n"
        "  <ModelStructure>\n" + outs + inits + "  </ModelStructure>\n</fmiModelDescription>\n"
    )


_PROTO = re.compile(r"typedef\s+([\w\s\*]+?)\s*(fmi[23]\w+)TYPE\s*\(([^;]*?)\);", re.S)
_DEFINED = re.compile(r"^[\w][\w\s\*]*?\b(fmi[23][A-Z]\w*)\s*\(", re.M)


def stubs_c(fmi_version: str, skeleton_text: str) -> str:
    """C definitions, returning an error status, of every FMI function the skeleton leaves out."""
    major = fmi_version[0]
    header = (fmi_headers_dir(fmi_version) / f"fmi{major}FunctionTypes.h").read_text()
    defined = set(_DEFINED.findall(skeleton_text))
    out = [f'#include "fmi{major}Functions.h"\n']
    for ret, name, args in _PROTO.findall(header):
        if name in defined:
            continue
        ret = " ".join(ret.split())
        if ret.endswith("Status"):
            body = f"return fmi{major}Error;"
        elif ret == "void":
            body = "return;"
        else:
            body = "return 0;"
        out.append(f"{ret} {name}({' '.join(args.split())}) {{ {body} }}\n")
    return "".join(out)


def build_test_fmu(name: str, directory: pathlib.Path, *, fmi_version: str = "2.0") -> pathlib.Path:
    """Build ``MODELS[name]`` as an FMI ``fmi_version`` Co-Simulation FMU in ``directory``."""
    spec = MODELS[name]
    skeleton = (SOURCES / f"fmi{fmi_version[0]}_skeleton.h").read_text()
    sources = {
        f"{name}.c": (SOURCES / f"{name}.c").read_text(),
        "skeleton.h": skeleton,
        "model_vars.h": model_vars_h(spec),
        "fmi_major.h": f"#define FMI_MAJOR {fmi_version[0]}\n",
        # a model file may define FMI functions itself (stopper.c): no stubs for those
        "stubs.c": stubs_c(fmi_version, skeleton + (SOURCES / f"{name}.c").read_text()),
    }
    path = pathlib.Path(directory) / f"{name}_fmi{fmi_version[0]}.fmu"
    return build_fmu(path, model_identifier=name, model_description=model_description(spec, fmi_version),
                     sources=sources, fmi_version=fmi_version, cflags=("-O2", "-Wall", "-Werror"))


def tower_ssp_system(root: pathlib.Path) -> pathlib.Path:
    """``tests/data/ssp_tower_quake.ssd`` (and its parameter set) in ``root`` beside the FMUs it names: a
    three-floor tower with a semi-active TMD and a ground-motion player (about 1 s to export). Returns the SSD."""
    import shutil

    import numpy as np

    import structures as st
    from fmu import export_plant
    from fmu.table_player import export_table_player

    data = pathlib.Path(__file__).resolve().parent / "data"
    for name in ("ssp_tower_quake.ssd", "ssp_tower_damper.ssv"):
        shutil.copy(data / name, root / name)
    model = st.shear_building([1e5] * 3, [2e8] * 3, damping=st.ModalDamping([0.02] * 3))
    model = st.attach_tmd(model, st.SemiActiveTMD(3e3, 3e3 * (2 * np.pi) ** 2, 1e4, c_min=0.0, c_max=2e5))
    export_plant(model.plant(), root / "tower.fmu", step=0.01, model_identifier="tower")
    t = np.arange(0.0, 4.05, 0.01)
    export_table_player(root / "quake.fmu", names=["a_g"], table=(0.5 * np.sin(t))[:, None], dt=0.01,
                        units={"a_g": "m/s2"})
    return root / "ssp_tower_quake.ssd"
