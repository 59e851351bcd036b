"""Device FMUs: the MR damper of :mod:`structures.mr_damper` as a standalone Co-Simulation FMU.

:func:`export_mr_damper` writes an FMI 2.0 or 3.0 Co-Simulation FMU (gcc through
:func:`fmu.build.build_fmu`, no Python at run time) of the modified Bouc-Wen model of Spencer et al.
(1997). The C core (``fmu/c/mr_damper_core.c``) implements the core interface of the plant FMU
(``fmu/c/fmu_core.h``) as the plant's core does, so the FMI wrappers and the stubs of
:func:`fmu.writer.core_sources` serve it; the model description comes from :func:`fmu.writer.model_description`.

The generated FMU
-----------------
Variables (value references in this order)
    ``time`` (s); inputs ``x`` (stroke, m), ``v`` (stroke velocity, m/s), ``u`` (command voltage, V,
    clipped to ``[0, u_max]``), all start 0; fixed parameters ``alpha_a`` (N/m), ``alpha_b``
    (N/(m.V)), ``c0_a``, ``c1_a`` (N.s/m), ``c0_b``, ``c1_b`` (N.s/(m.V)), ``k0``, ``k1`` (N/m), ``x0``
    (m), ``gamma``, ``beta`` (m^-n), ``A``, ``n`` (-), ``eta`` (1/s), ``u_max`` (V), start values from
    ``params``; the constant ``step`` (the internal RK4 step, s); the output ``F`` (damper force, N,
    direct feedthrough from ``x`` and ``v``); the states ``y`` (m), ``z`` (m), ``u_f`` (filtered
    command, V) as local variables, all zero at the start.
Semantics
    Those of :meth:`structures.mr_damper.MRDamper.simulate`: ``F`` at a communication point comes from
    the state and the inputs set now; ``doStep`` of ``n`` internal steps (the communication step must
    be an integer multiple of ``step`` to 1e-9) moves the stroke as ``x + v s`` with ``u`` held.
    The same arithmetic in the same order as numpy: the FMU and :class:`~structures.mr_damper.MRDamper`
    agree to rounding (tests/test_fmu_mr_damper.py).
Errors, FMU state
    As the plant FMU's (:mod:`fmu.export`): a rejected call logs its reason and returns an error;
    parameters are checked at ``ExitInitializationMode`` with the rules of
    :class:`~structures.mr_damper.MRDamperParameters`; get / set / serialise of the FMU state.

Coupling to the plant FMU: ``plant.stroke -> mr.x``, ``plant.stroke_velocity -> mr.v`` and
``mr.F -> plant.f_a`` with ``factor = -1`` (the damper resists the stroke: ``-F`` on the TMD), with the
plant's damper bounds ``c_min = c_max = 0`` (see docs/mr_damper.md).
"""

from __future__ import annotations

import os
import pathlib
from dataclasses import fields
from typing import TYPE_CHECKING

from . import writer
from .build import build_fmu, check_model_identifier
from .errors import PlantExportError
from .writer import FMIVersion, Variable

if TYPE_CHECKING:  # pragma: no cover
    from structures.mr_damper import MRDamperParameters

__all__ = ["export_mr_damper", "MR_PARAMETER_UNITS"]

#: FMU unit of each parameter of :class:`structures.mr_damper.MRDamperParameters` (None: no unit declared).
MR_PARAMETER_UNITS = {
    "alpha_a": "N/m", "alpha_b": "N/(m.V)", "c0_a": "N.s/m", "c0_b": "N.s/(m.V)", "c1_a": "N.s/m",
    "c1_b": "N.s/(m.V)", "k0": "N/m", "k1": "N/m", "x0": "m", "gamma": None, "beta": None, "A": None,
    "n": None, "eta": "1/s", "u_max": "V",
}
_DESCRIPTIONS = {
    "alpha_a": "hysteretic stiffness at 0 V", "alpha_b": "slope of alpha with the filtered voltage",
    "c0_a": "viscous damping at large velocity, 0 V", "c0_b": "slope of c0 with the filtered voltage",
    "c1_a": "viscous damping at low velocity, 0 V", "c1_b": "slope of c1 with the filtered voltage",
    "k0": "stiffness at large velocity", "k1": "accumulator stiffness",
    "x0": "initial displacement of the accumulator spring k1", "gamma": "hysteresis shape (m^-n)",
    "beta": "hysteresis shape (m^-n)", "A": "hysteresis scale (-)", "n": "hysteresis exponent (-)",
    "eta": "bandwidth of the command filter", "u_max": "largest command (commands are clipped to [0, u_max])",
}
_CFLAGS = ("-O2", "-Wall", "-std=c99", "-D_POSIX_C_SOURCE=200112L")


def _variables(params: MRDamperParameters, step: float) -> list[Variable]:
    names = [f.name for f in fields(params)]
    v = [Variable("time", "independent", "continuous", unit="s", description="simulation time"),
         Variable("x", "input", "continuous", start=0.0, unit="m", description="stroke of the damper"),
         Variable("v", "input", "continuous", start=0.0, unit="m/s", description="stroke velocity"),
         Variable("u", "input", "continuous", start=0.0, unit="V", description="command voltage")]
    v += [Variable(n, "parameter", "fixed", "exact", float(getattr(params, n)), MR_PARAMETER_UNITS[n],
               _DESCRIPTIONS[n]) for n in names]
    v.append(Variable("step", "local", "constant", "exact", float(step), "s",
                  "internal RK4 step; communication steps must be integer multiples of it"))
    deps = (("x", "dependent"), ("v", "dependent"))
    v.append(Variable("F", "output", "continuous", "calculated", unit="N",
                  description="damper force (resisting the stroke: -F acts on the body whose motion is +x)",
                  depends=deps, init_depends=deps + tuple((n, "dependent") for n in names)))
    v += [Variable("y", "local", "continuous", "calculated", unit="m", description="internal displacement"),
          Variable("z", "local", "continuous", "calculated", unit="m", description="evolutionary variable"),
          Variable("u_f", "local", "continuous", "calculated", unit="V", description="filtered command")]
    return v


def _sizes_h(variables: list[Variable], params: MRDamperParameters, step: float, token: str) -> str:
    ref = {v.name: i for i, v in enumerate(variables)}
    names = [f.name for f in fields(params)]
    starts = ", ".join(repr(float(getattr(params, n))) for n in names)
    lines = [
        "/* Generated by masmpc fmu.devices: value references, internal step and parameter start values. */",
        "#ifndef MASMPC_MR_DAMPER_SIZES_H", "#define MASMPC_MR_DAMPER_SIZES_H",
        f"#define PLANT_GUID {writer.c_string(token)}", f"#define MR_NPAR {len(names)}",
        f"#define MR_NVR {len(variables)}", f"#define MR_STEP {step!r}",
        *(f"#define VR_{k} {ref[n]}u" for k, n in (("TIME", "time"), ("X", "x"), ("V", "v"), ("U", "u"),
                                                    ("PAR0", names[0]), ("STEP", "step"), ("F", "F"),
                                                    ("Y", "y"), ("Z", "z"), ("UF", "u_f"))),
        f"#define MR_PAR_START {{{starts}}}",
        f"static const char *const VAR_NAMES[MR_NVR] = {{{', '.join(writer.c_string(v.name) for v in variables)}}};",
        "#endif",
    ]
    return "\n".join(lines) + "\n"


def export_mr_damper(
    path: str | os.PathLike,
    *,
    params: MRDamperParameters | None = None,
    fmi_version: FMIVersion = "2.0",
    step: float = 5e-5,
    model_identifier: str = "mr_damper",
    description: str | None = None,
    include_sources: bool = True,
) -> pathlib.Path:
    """Write a Co-Simulation FMU of the MR damper model (see the module docstring).

    Parameters
    ----------
    path : path-like
        The ``.fmu`` file to write (replaced atomically).
    params : structures.mr_damper.MRDamperParameters, optional
        Start values of the FMU's parameters (default the Spencer et al. 1997 set).
    fmi_version : {"2.0", "3.0"}, default "2.0"
    step : float, default 5e-5
        Internal RK4 step, s (see :func:`structures.mr_damper.recommended_step`; 5e-5 s suits the
        Spencer damper up to its tested 0.24 m/s). Communication steps must be integer multiples.
    model_identifier : str, default "mr_damper"
        C identifier naming the shared library.
    description : str, optional
        ``description`` of the model description (no control characters).
    include_sources : bool, default True
        Also pack the C sources.

    Returns
    -------
    pathlib.Path
        The absolute path of the FMU.

    Raises
    ------
    PlantExportError
        Bad arguments (``params`` not MRDamperParameters, unknown ``fmi_version``, ``step`` not a
        positive finite number, ``model_identifier`` not a C identifier, a bad ``description`` or
        ``path``).
    fmu.errors.FMUBuildError
        ``gcc`` not found, or a compile error.
    """
    from structures.mr_damper import MRDamperParameters

    if params is None:
        params = MRDamperParameters.spencer1997()
    if not isinstance(params, MRDamperParameters):
        raise PlantExportError(f"params must be structures.mr_damper.MRDamperParameters, got {type(params).__name__}")
    writer.check_fmi_version(fmi_version)
    step = writer.check_step(step)
    check_model_identifier(model_identifier, error=PlantExportError)
    writer.check_description(description)
    out = writer.check_destination(path)
    variables = _variables(params, step)
    token = writer.content_token(
        "\0".join(("mr_damper", fmi_version, model_identifier, repr(params), repr(step))).encode())
    sources = writer.core_sources(fmi_version, core_header="mr_damper_core.h",
                                  core_files=("mr_damper_core.h", "mr_damper_core.c"),
                                  stubs_name="mr_damper_stubs.c", tool="fmu.devices", what="this MR damper")
    sources["mr_damper_sizes.h"] = _sizes_h(variables, params, step, token)
    md = writer.model_description(
        fmi_version, variables, model_identifier=model_identifier, model_name=model_identifier,
        description=description if description is not None else
        f"MR damper, modified Bouc-Wen model of Spencer et al. (1997); RK4 internal step {step:g} s",
        token=token, step=step, c_files=sorted(n for n in sources if n.endswith(".c")))
    return build_fmu(out, model_identifier=model_identifier, model_description=md, sources=sources,
                     fmi_version=fmi_version, cflags=_CFLAGS, include_sources=include_sources)
