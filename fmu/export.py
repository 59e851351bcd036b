"""Export a :class:`structures.Plant` as a standalone Co-Simulation FMU (FMI 2.0 or 3.0).

:func:`export_plant` generates C source that implements the FMI API with the plant's stepper
matrices baked in, compiles it with gcc through :func:`fmu.build.build_fmu` and packs a source FMU
(``fmpy compile`` can rebuild it on another platform). The FMU needs no Python at run time.

The generated FMU
-----------------
Internal integrator
    The scheme of :mod:`structures.stepper` (exact zero-order hold at ``c_nominal``, the damper's
    rank-one bilinear term coupled implicitly by Sherman-Morrison), at the fixed internal step
    ``step``. It is stable for any damping in the declared bounds. A ``doStep`` whose
    communication step is an integer multiple ``n`` of ``step`` (to a relative 1e-9) runs ``n``
    substeps with the inputs held; any other step size gives ``fmi2Error`` / ``fmi3Error`` with a
    logged message naming both steps. The step is declared as the constant ``step`` (s), as the
    default experiment's ``stepSize`` and, for FMI 3.0, as ``fixedInternalStepSize``.
Variables (value references in this order)
    ``time`` (s); inputs ``F_<floor>`` (N), ``c_cmd`` (N.s/m, start ``c_nominal``), ``f_a``
    (N) and ``a_g`` (ground acceleration, m/s2, start 0); tunable parameters ``c_min`` and
    ``c_max`` (N.s/m); the constant ``step`` (s); outputs exactly
    :attr:`structures.Plant.output_names` (``damping`` is the applied, clipped damping); the
    states :attr:`structures.Plant.state_names` as local variables (``q*`` in m, ``qd*`` in m/s
    for a plant in physical coordinates; no unit for modal coordinates). A plant without a TMD is
    exported without ``c_cmd``, ``f_a``, ``c_min``, ``c_max`` and the damper outputs (``a_g``
    follows the floor forces there).
Outputs
    Evaluated at the current time from the state and the inputs set now, as
    :meth:`structures.Plant.outputs` does; displacements and velocities are relative to the
    ground, accelerations absolute. Accelerations, ``damping`` and the damper and actuator outputs
    have direct feedthrough. ``ModelStructure`` lists the exact dependencies, from the nonzero
    pattern of :meth:`structures.Plant.output_matrices` and
    :attr:`structures.Plant.ground_feedthrough` (``constant`` for the linear force and ground
    terms, ``dependent`` for the terms through the clipped damping and the powers); the initial
    unknowns also depend on ``c_min`` and ``c_max`` where ``c_cmd`` enters. ``a_g`` reaches the
    absolute accelerations directly only under modal truncation (``1 - T r``, the rigid motion the
    kept modes miss); in physical coordinates its direct term is exactly zero and is not declared.
Parameters ``c_min``, ``c_max``
    Tunable: settable before, during and after initialisation; a new value applies from the next
    ``doStep``. A value that is negative, non-finite or that the internal step cannot carry
    (``1 + (c - c_nominal) h'g1 <= 0``, see :mod:`structures.stepper`) is rejected when set;
    ``c_min > c_max`` is rejected at ``ExitInitializationMode`` and ``doStep``.
Errors
    Every rejected call (NaN or inf value, setting an output, a state or the constant ``step``,
    a call in the wrong phase, a bad communication step, an unknown value reference) stores
    nothing, logs the reason (category ``logStatusError``, always sent to the logger) and returns
    ``fmi2Error`` / ``fmi3Error``. As the standard says, the instance is then in the error state:
    only getters, ``SetFMUState`` (to a state saved before), ``Reset`` and ``FreeInstance`` are
    accepted until it is left.
FMU state
    Get, set, free, serialise and deserialise (time, state vector, inputs, parameters, phase).
    Several instances may live in one process: all mutable data is in the instance.
Names
    No user text reaches the C unchecked. Variable names (from the DOF labels through
    :attr:`structures.Plant.floor_names`) must be unique and in the safe name set of
    :func:`structures.model.check_dof_label`; they reach the C only as the names of the FMU's
    log messages, through an escaper that writes every byte other than plain printable ASCII as an
    octal escape. ``model_identifier`` (a C identifier) names the shared library; ``model_name``
    (the safe name set) and ``description`` (no control characters) go only into the XML, escaped.

Accuracy
    The C follows :meth:`structures.DiscretePlant.simulate` to rounding; the absolute accelerations
    are ill-conditioned sums (terms far larger than the result), so the C sums every matrix row in
    index order in small groups (neighbouring floors cancel within one running sum) and steps in
    increment form ``x + ((Phi - I) x + u)``. The agreement figures are in ``docs/decisions.md``
    (fmu) and asserted by ``tests/test_fmu_export.py`` and ``tests/test_fmu_base_excitation.py``.

The C is split into a core shared by both FMI versions (``plant_core.c`` on the core interface
``fmu_core.h`` with the lifecycle, variable checks and FMU state of ``fmu_lifecycle.inc``: variables,
stepper), a thin wrapper per version (``plant_fmi2.c`` / ``plant_fmi3.c`` with
``fmu_state_calls.inc``), generated stubs for the remaining functions of the standard
(``plant_stubs.c``, they log and return an error) and the generated ``fmu_model.h`` (the core the
wrapper serves), ``plant_sizes.h`` and ``plant_data.h``; :func:`fmu.writer.core_sources` assembles
them and :func:`fmu.writer.model_description` writes the model description.
"""

from __future__ import annotations

import math
import os
import pathlib
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .build import build_fmu, check_model_identifier
from .errors import PlantExportError
from .writer import (
    FMIVersion,
    Variable,
    c_array,
    c_string,
    check_description,
    check_destination,
    check_fmi_version,
    check_step,
    content_token,
    core_sources,
    model_description,
)

if TYPE_CHECKING:  # pragma: no cover
    from structures import DiscretePlant, Plant

__all__ = ["export_plant"]

_CORE_FILES = ("plant_core.h", "plant_core.c")
_CFLAGS = ("-O3", "-Wall", "-std=c99", "-D_POSIX_C_SOURCE=200112L")
_MAX_NAME = 64  # longest model identifier, model name or variable name, characters


# ---------------------------------------------------------------------------------------------- variables
def _output_dependencies(plant: Plant) -> list[tuple[tuple[str, str], ...]]:
    """Per output: the inputs it depends on directly, with the FMI dependency kind.

    From ``y_lin = Cl x + Dl w + dl (f_a - c h'x) + dg a_g`` (``c`` the clipped command, ``dg``
    the ground feedthrough) and the damper outputs ``damping = c``, ``damper_force = c sv``,
    ``damper_power = c sv^2``, ``actuator_power = f_a sv``.
    """
    _, Dl, dl = plant.output_matrices()
    dg = plant.ground_feedthrough
    forces = [f"F_{s}" for s in plant.floor_names]
    deps = []
    for i in range(Dl.shape[0]):
        d = [(forces[j], "constant") for j in np.flatnonzero(Dl[i])]
        if plant.has_tmd and dl[i] != 0.0:
            d += [("c_cmd", "dependent"), ("f_a", "constant")]
        if dg[i] != 0.0:
            d.append(("a_g", "constant"))
        deps.append(tuple(d))
    if plant.has_tmd:
        on_c = (("c_cmd", "dependent"),)
        deps += [on_c, on_c, on_c, (("f_a", "dependent"),)]
    return deps


def _variables(plant: Plant, disc: DiscretePlant) -> list[Variable]:
    """All variables in value-reference order."""
    v = [Variable("time", "independent", "continuous", unit="s", description="simulation time")]
    v += [Variable(f"F_{s}", "input", "continuous", start=0.0, unit="N", description=f"wind force on floor {s}")
          for s in plant.floor_names]
    if plant.has_tmd:
        v += [
            Variable("c_cmd", "input", "continuous", start=float(disc.c_nominal), unit="N.s/m",
                 description="damping command of the semi-active damper (clipped to [c_min, c_max])"),
            Variable("f_a", "input", "continuous", start=0.0, unit="N",
                 description="active force between TMD and floor (+ pushes the TMD in +x)"),
        ]
    v.append(Variable("a_g", "input", "continuous", start=0.0, unit="m/s2",
                  description="ground (base) acceleration; displacements and velocities are relative to the "
                              "ground, accelerations absolute"))
    if plant.has_tmd:
        v += [
            Variable("c_min", "parameter", "tunable", "exact", float(plant.c_min), "N.s/m",
                 "lower damping bound", minimum=0.0),
            Variable("c_max", "parameter", "tunable", "exact", float(plant.c_max), "N.s/m",
                 "upper damping bound", minimum=0.0),
        ]
    v.append(Variable("step", "local", "constant", "exact", float(disc.dt), "s",
                  "internal step; communication steps must be integer multiples of it"))
    for name, dep in zip(plant.output_names, _output_dependencies(plant), strict=True):
        init = dep + ((("c_min", "dependent"), ("c_max", "dependent"))
                      if any(d == "c_cmd" for d, _ in dep) else ())
        v.append(Variable(name, "output", "continuous", "calculated", unit=plant.output_unit(name),
                      description=_output_description(name), depends=dep, init_depends=init))
    physical = plant.modes is None
    for k, name in enumerate(plant.state_names):
        unit = ("m" if k < plant.n_q else "m/s") if physical else None
        v.append(Variable(name, "local", "continuous", "calculated", unit=unit,
                      description="state (generalised coordinate or its rate)"))
    return v


def _output_description(name: str) -> str:
    fixed = {
        "x_tmd": "TMD displacement", "v_tmd": "TMD velocity", "a_tmd": "TMD absolute acceleration",
        "stroke": "TMD stroke (TMD minus floor)", "stroke_velocity": "stroke rate",
        "damping": "applied damping (clipped command)", "damper_force": "damper force",
        "damper_power": "power dissipated by the damper", "actuator_power": "power of the active force",
    }
    if name in fixed:
        return fixed[name]
    kind, floor = name.split("_", 1)
    return {"x": "displacement", "v": "velocity", "a": "absolute acceleration"}[kind] + f" of floor {floor}"


def _csr(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row pointers, column indices and values of the nonzeros of ``A`` (row by row)."""
    rows, cols = np.nonzero(A)
    ptr = np.zeros(A.shape[0] + 1, dtype=int)
    np.add.at(ptr, rows + 1, 1)
    return np.cumsum(ptr), cols, A[rows, cols]


def _sizes_h(plant: Plant, disc: DiscretePlant, variables: Sequence[Variable], token: str) -> str:
    ref = {v.name: i for i, v in enumerate(variables)}
    nvr = len(variables)
    absent = f"({nvr + 1}u)"  # never a valid value reference
    vr = lambda name: f"{ref[name]}u" if name in ref else absent  # noqa: E731
    n_lin = len(plant.linear_output_names)
    first_out = ref[plant.output_names[0]]
    c_min = float(plant.c_min) if plant.has_tmd else 0.0
    c_max = float(plant.c_max) if plant.has_tmd else 0.0
    lines = [
        "/* Generated by masmpc fmu.export: sizes, value references and constants of the plant. */",
        "#ifndef MASMPC_PLANT_SIZES_H", "#define MASMPC_PLANT_SIZES_H",
        f"#define PLANT_GUID {c_string(token)}",
        f"#define PLANT_NX {plant.n_states}", f"#define PLANT_NW {plant.n_floors}",
        f"#define PLANT_NLIN {n_lin}", f"#define PLANT_NEXTRA {len(plant.output_names) - n_lin}",
        f"#define PLANT_NVR {nvr}",
        f"#define VR_TIME {vr('time')}", f"#define VR_F0 {vr('F_' + plant.floor_names[0])}",
        f"#define VR_C_CMD {vr('c_cmd')}", f"#define VR_F_A {vr('f_a')}", f"#define VR_A_G {vr('a_g')}",
        f"#define VR_C_MIN {vr('c_min')}", f"#define VR_C_MAX {vr('c_max')}", f"#define VR_STEP {vr('step')}",
        f"#define VR_Y0 {first_out}u", f"#define VR_E0 {first_out + n_lin}u",
        f"#define VR_X0 {vr(plant.state_names[0])}",
        f"#define PLANT_STEP {disc.dt!r}", f"#define PLANT_C_NOMINAL {float(disc.c_nominal)!r}",
        f"#define PLANT_HG1 {float(disc.hg1)!r}", f"#define PLANT_C_MIN0 {c_min!r}",
        f"#define PLANT_C_MAX0 {c_max!r}", f"#define PLANT_C_CMD0 {float(disc.c_nominal)!r}",
        "#endif",
    ]
    return "\n".join(lines) + "\n"


def _data_h(plant: Plant, disc: DiscretePlant, variables: Sequence[Variable]) -> str:
    Cl, Dl, dl = plant.output_matrices()
    h_idx = np.flatnonzero(disc.h)
    cl, dw = _csr(Cl), _csr(Dl)
    names = ",".join(c_string(v.name) for v in variables)
    parts = [
        "/* Generated by masmpc fmu.export: the plant's stepper and output matrices (included by\n"
        " * plant_core.c only). PHI_M = Phi - I and GAMMA = Gamma_w are column-major\n * (PHI_M[j*NX + i] = Phi[i][j] - (i == j)); Cl and Dl are stored by rows (CSR); GG = Gamma_g and\n"
        " * DL_AG (the ground feedthrough of the linear outputs) are the ground acceleration's. */\n",
        f"#define H_NNZ {h_idx.size}\n", f"#define CL_NNZ {cl[1].size}\n", f"#define DL_NNZ {dw[1].size}\n",
        c_array("double", "PHI_M", (disc.Phi - np.eye(disc.n_states)).T.ravel(), size="PLANT_NX * PLANT_NX"),
        c_array("double", "GAMMA", disc.Gamma_w.T.ravel(), size="PLANT_NX * PLANT_NW"),
        c_array("double", "G0", disc.g0, size="PLANT_NX"),
        c_array("double", "G1", disc.g1, size="PLANT_NX"),
        c_array("double", "GD", disc.g0 - disc.g1, size="PLANT_NX"),
        c_array("int", "H_IDX", h_idx, size="H_NNZ"),
        c_array("double", "H_VAL", disc.h[h_idx], size="H_NNZ"),
        c_array("int", "CL_PTR", cl[0], size="PLANT_NLIN + 1"),
        c_array("int", "CL_IDX", cl[1], size="CL_NNZ"),
        c_array("double", "CL_VAL", cl[2], size="CL_NNZ"),
        c_array("int", "DL_PTR", dw[0], size="PLANT_NLIN + 1"),
        c_array("int", "DL_IDX", dw[1], size="DL_NNZ"),
        c_array("double", "DL_VAL", dw[2], size="DL_NNZ"),
        c_array("double", "DL_FORCE", dl, size="PLANT_NLIN"),
        c_array("double", "GG", disc.Gamma_g, size="PLANT_NX"),
        c_array("double", "DL_AG", plant.ground_feedthrough, size="PLANT_NLIN"),
        f"static const char *const VAR_NAMES[PLANT_NVR] = {{{names}}};\n",
    ]
    return "".join(parts)


# ---------------------------------------------------------------------------------------------- API
def _check_arguments(plant: object, fmi_version: str, step: object, model_identifier: object) -> float:
    from structures import Plant

    if not isinstance(plant, Plant):
        raise PlantExportError(f"plant must be a structures.Plant, got {type(plant).__name__}")
    check_fmi_version(fmi_version)
    step = check_step(step)
    check_model_identifier(model_identifier, error=PlantExportError)
    if plant.has_tmd and not (math.isfinite(plant.c_min) and math.isfinite(plant.c_max)):
        raise PlantExportError(
            f"the damping bounds must be finite to be exported, got c_min={plant.c_min}, c_max={plant.c_max}")
    return step


def _check_model_name(model_name: object) -> None:
    from structures.model import LABEL_PATTERN, is_safe_name

    if model_name is not None and not is_safe_name(model_name):
        raise PlantExportError(
            f"model_name must be a str of at most {_MAX_NAME} characters matching {LABEL_PATTERN} (an ASCII letter "
            f"or '_', then ASCII letters, digits, '_', '.' or '-'; importers use it in file names), "
            f"got {model_name!r}")


def _check_variable_names(variables: Sequence[Variable]) -> None:
    """Every variable name in the safe name set and unique (they reach the XML and the C)."""
    from structures.model import LABEL_PATTERN, is_safe_name

    seen: set[str] = set()
    for v in variables:
        if not is_safe_name(v.name):
            raise PlantExportError(f"variable name {v.name!r} is not in the safe name set ({LABEL_PATTERN}, at most "
                                   f"{_MAX_NAME} characters); check the plant's floor_names")
        if v.name in seen:
            raise PlantExportError(
                f"variable name {v.name!r} occurs twice: two floors map to one name (a DOF label 'floor_<s>' "
                f"gives floor name <s>, any other label its 1-based position) or a floor is named like a TMD "
                f"output; rename the DOF labels")
        seen.add(v.name)


def _discretize(plant: Plant, step: float, c_nominal: float | None) -> DiscretePlant:
    from structures import StructureError

    if not plant.has_tmd and c_nominal not in (None, 0, 0.0):
        raise PlantExportError(f"c_nominal must be None for a plant without a TMD, got {c_nominal!r}")
    try:
        return plant.discretize(step, c_nominal=c_nominal)
    except StructureError as exc:
        raise PlantExportError(f"cannot export the plant at step={step} s: {exc}") from exc


def _default_description(plant: Plant, disc: DiscretePlant) -> str:
    kind = f"{plant.modes} building modes" if plant.modes is not None else f"{plant.n_q} DOF"
    tmd = f", semi-active TMD (c in [{plant.c_min:g}, {plant.c_max:g}] N.s/m)" if plant.has_tmd else ""
    return (f"structural plant, {kind}, {plant.n_states} states{tmd}; internal step {disc.dt:g} s "
            f"(exact ZOH at c_nominal = {disc.c_nominal:g} N.s/m, implicit damper coupling)")


def export_plant(
    plant: Plant,
    path: str | os.PathLike,
    *,
    fmi_version: FMIVersion = "2.0",
    step: float = 0.01,
    c_nominal: float | None = None,
    model_identifier: str = "plant",
    model_name: str | None = None,
    description: str | None = None,
    include_sources: bool = True,
) -> pathlib.Path:
    """Write a Co-Simulation FMU of ``plant`` that runs without Python.

    Parameters
    ----------
    plant : structures.Plant
        The plant (physical or modally truncated; with or without a TMD). A plant without a TMD
        has only the floor-force inputs and the linear outputs.
    path : path-like
        The ``.fmu`` file to write (replaced atomically if it exists).
    fmi_version : {"2.0", "3.0"}, default "2.0"
    step : float, default 0.01
        Internal step of the FMU's stepper, s. Communication steps must be integer multiples.
    c_nominal : float, optional
        Damping at which the step is exact, N s/m (default the TMD's nominal damping).
    model_identifier : str, default "plant"
        C identifier (``[A-Za-z_][A-Za-z0-9_]*``, at most 64 characters) naming the shared library and
        the model.
    model_name : str, optional
        ``modelName`` of the model description (default ``model_identifier``): at most 64 characters
        matching ``[A-Za-z_][A-Za-z0-9_.-]*`` (the DOF labels' safe set; importers use it in file names).
    description : str, optional
        ``description`` of the model description: any unicode text (escaped in the XML) except the
        control characters U+0000-U+001F (tab and newline included) and U+007F-U+009F, the surrogates
        U+D800-U+DFFF and U+FFFE, U+FFFF. Default: a summary of the plant.
    include_sources : bool, default True
        Also pack the C sources (a source FMU that ``fmpy compile`` can rebuild).

    Returns
    -------
    pathlib.Path
        The absolute path of the FMU.

    Raises
    ------
    PlantExportError
        Bad arguments (unknown ``fmi_version``, ``step`` not positive, ``model_identifier`` not a
        C identifier, infinite damping bounds, bounds the step cannot carry around ``c_nominal``), a
        ``model_name`` outside the safe name set, a ``description`` with control characters, variable
        names outside the safe set or repeated (from the DOF labels), or a ``path`` that cannot be
        written (the message names ``path``, not a temporary file).
    fmu.errors.FMUBuildError
        ``gcc`` not found on PATH, or a compile error.

    Examples
    --------
    >>> import structures as st
    >>> from fmu.export import export_plant
    >>> plant = st.benchmark76.with_tmd().plant(modes=4)
    >>> export_plant(plant, tmp / "b76.fmu", fmi_version="3.0", step=0.01).name  # doctest: +SKIP
    'b76.fmu'
    """
    step = _check_arguments(plant, fmi_version, step, model_identifier)
    _check_model_name(model_name)
    check_description(description)
    out = check_destination(path)
    disc = _discretize(plant, step, c_nominal)
    variables = _variables(plant, disc)
    _check_variable_names(variables)
    data_h = _data_h(plant, disc, variables)
    token = content_token("\0".join((fmi_version, model_identifier, data_h)).encode())
    sources = core_sources(fmi_version, core_header="plant_core.h", core_files=_CORE_FILES,
                           stubs_name="plant_stubs.c", tool="fmu.export", what="this plant")
    sources |= {"plant_sizes.h": _sizes_h(plant, disc, variables, token), "plant_data.h": data_h}
    md = model_description(
        fmi_version, variables, model_identifier=model_identifier, model_name=model_name or model_identifier,
        description=description if description is not None else _default_description(plant, disc),
        token=token, step=step, c_files=sorted(n for n in sources if n.endswith(".c")),
    )
    try:
        return build_fmu(out, model_identifier=model_identifier, model_description=md, sources=sources,
                         fmi_version=fmi_version, cflags=_CFLAGS, include_sources=include_sources)
    except OSError as exc:
        if not _concerns(exc, out):
            raise
        raise PlantExportError(f"path: cannot write the FMU to {out}: {exc.strerror or exc}") from exc


def _concerns(exc: OSError, out: pathlib.Path) -> bool:
    """True if ``exc`` is about writing ``out``: the file, its temporary sibling or a folder above it."""
    if exc.filename is None:
        return False
    where = pathlib.Path(os.fsdecode(exc.filename)).absolute()
    return where == out or where.parent == out.parent or where in out.parents
