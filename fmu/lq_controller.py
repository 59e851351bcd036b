"""Controller FMUs: a clipped LQ damping law on a companion state of sampled measurements, as a standalone
Co-Simulation FMU.

:func:`export_lq_controller` writes an FMI 2.0 or 3.0 Co-Simulation FMU (gcc through :func:`fmu.build.build_fmu`,
no Python at run time) of the law the package's model-agnostic ``lq`` controller runs
(:class:`scenarios.controllers.predictive.PredictorDamping` with the ``lq`` kind's law): the sensor signals
sampled every ``period`` s (each sample the mean of the inputs over the communication points of its interval),
the companion state ``z = [y_k, .., y_{k-p+1}, u_{k-1}, .., u_{k-p+1}]`` of the last ``p`` samples and applied
inputs, the desired force departure ``u* = -K z`` and the damping ``c = clip(c_nominal - u* / sv, c_min,
c_max)`` with the stroke velocity ``sv = w' y_k``; the applied input ``u_k = -(c - c_nominal) sv`` (N) enters the
history. The C core (``fmu/c/lq_controller_core.c``) implements the core interface of the plant FMU
(``fmu/c/fmu_core.h``), so the FMI wrappers and the stubs of :func:`fmu.writer.core_sources` serve it.

The generated FMU
-----------------
Variables (value references in this order)
    ``time`` (s); one input per sensor signal (``names``, in the law's output order, units as given, start 0);
    fixed parameters ``c_nominal``, ``c_min``, ``c_max`` (N.s/m), ``t_on`` (s), ``c_before`` (N.s/m); the
    constant ``period`` (the sample interval, s) as a local variable; the output ``c_cmd`` (damping command,
    N.s/m, direct feedthrough from every input).
Semantics
    Those of the Python component (the module docstring of ``fmu/c/lq_controller_core.c``): samples at
    ``t0 + k period`` (``t0`` the start time; the communication step should divide ``period``), ``c_nominal``
    until ``p`` samples exist, ``c_before`` before ``t_on`` (the history records it), the last sample's
    damping held between samples. The output at a communication point is computed from the inputs set there
    (any number of ``getReal`` calls); ``doStep`` commits the instant.
Resources
    ``resources/design.json``: the gain ``K`` (nz,), the weights ``w`` (ny,), ``order``, the inputs' names and
    units, ``period`` and whatever ``provenance`` the caller gives (for a reader of the FMU; the binary has the
    same doubles compiled in, written exactly).
Errors, FMU state
    As the plant FMU's (:mod:`fmu.export`): a rejected call (a non-finite input, a parameter set after
    initialisation) logs its reason and returns an error; the parameters are checked at
    ``ExitInitializationMode`` (``0 <= c_min <= c_nominal <= c_max``, ``c_before >= 0``); get / set / serialise
    of the FMU state.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import re
from collections.abc import Mapping, Sequence

import numpy as np

from . import writer
from .build import build_fmu, check_model_identifier
from .errors import PlantExportError
from .writer import FMIVersion, Variable

__all__ = ["DESIGN_RESOURCE", "export_lq_controller"]

DESIGN_RESOURCE = "resources/design.json"  #: the design's description inside the FMU
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
_RESERVED = ("time", "c_nominal", "c_min", "c_max", "t_on", "c_before", "period", "c_cmd")
_CFLAGS = ("-O2", "-Wall", "-Wno-unused-function", "-std=c99", "-D_POSIX_C_SOURCE=200112L")


def _number(value, name: str, *, minimum: float | None = None, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise PlantExportError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or (minimum is not None and v < minimum) or (positive and v <= 0):
        bound = " > 0" if positive else "" if minimum is None else f" >= {minimum:g}"
        raise PlantExportError(f"{name}: expected a finite number{bound}, got {value!r}")
    return v


def _variables(names: Sequence[str], units: Mapping[str, str], pars: Mapping[str, float], period: float):
    v = [Variable("time", "independent", "continuous", unit="s", description="simulation time")]
    v += [Variable(n, "input", "continuous", start=0.0, unit=units.get(n), description=f"sensor signal {n}")
          for n in names]
    docs = {"c_nominal": ("N.s/m", "tuned damping: the law's departures are from it"),
            "c_min": ("N.s/m", "smallest damping the device gives"), "c_max": ("N.s/m", "largest damping"),
            "t_on": ("s", "switch-on time: c_before is commanded before it (the history records it)"),
            "c_before": ("N.s/m", "damping commanded before t_on")}
    v += [Variable(k, "parameter", "fixed", "exact", float(pars[k]), docs[k][0], docs[k][1]) for k in docs]
    v.append(Variable("period", "local", "constant", "exact", float(period), "s",
                      "sample interval of the law (communication steps should divide it)"))
    deps = tuple((n, "dependent") for n in names)
    v.append(Variable("c_cmd", "output", "discrete", "calculated", unit="N.s/m",
                      description="damping command (clipped to [c_min, c_max])", depends=deps,
                      init_depends=deps + tuple((k, "dependent") for k in docs)))
    return v


def _hex_array(values) -> str:
    return "{" + ", ".join(float(x).hex() for x in values) + "}"


def _sizes_h(variables: Sequence[Variable], *, ny: int, order: int, K: np.ndarray, w: np.ndarray, period: float,
             pars: Sequence[float], token: str) -> str:
    ref = {v.name: i for i, v in enumerate(variables)}
    lines = [
        "/* Generated by masmpc fmu.lq_controller: sizes, value references, the design and parameter starts. */",
        "#ifndef MASMPC_LQ_CONTROLLER_SIZES_H", "#define MASMPC_LQ_CONTROLLER_SIZES_H",
        f"#define PLANT_GUID {writer.c_string(token)}", f"#define LQ_NY {ny}", f"#define LQ_ORDER {order}",
        f"#define LQ_NZ {K.size}", "#define LQ_NPAR 5", f"#define LQ_NVR {len(variables)}",
        f"#define LQ_PERIOD {float(period).hex()}",
        "#define VR_TIME 0u", f"#define VR_Y0 {ref['time'] + 1}u", f"#define VR_PAR0 {ref['c_nominal']}u",
        f"#define VR_PERIOD {ref['period']}u", f"#define VR_C_CMD {ref['c_cmd']}u",
        f"#define LQ_K {_hex_array(K)}", f"#define LQ_W {_hex_array(w)}", f"#define LQ_PAR_START {_hex_array(pars)}",
        f"static const char *const VAR_NAMES[LQ_NVR] = {{{', '.join(writer.c_string(v.name) for v in variables)}}};",
        "#endif",
    ]
    return "\n".join(lines) + "\n"


def export_lq_controller(
    path: str | os.PathLike,
    *,
    K,
    order: int,
    names: Sequence[str],
    sv_weights,
    c_nominal: float,
    c_min: float,
    c_max: float,
    period: float,
    t_on: float = 0.0,
    c_before: float | None = None,
    units: Mapping[str, str] | None = None,
    fmi_version: FMIVersion = "2.0",
    model_identifier: str = "lq_controller",
    description: str | None = None,
    provenance: Mapping | None = None,
    include_sources: bool = True,
) -> pathlib.Path:
    """Write a Co-Simulation FMU of a clipped LQ damping law (see the module docstring).

    Parameters
    ----------
    path : path-like
        The ``.fmu`` file to write (replaced atomically).
    K : array_like, shape (nz,)
        The gain on the companion state, ``nz = order ny + order - 1``: desired force departure ``u* = -K z``
        (N) (the first ``order ny`` entries on the samples, newest first, the rest on the applied inputs).
    order : int
        ``p``, the samples of memory (>= 1).
    names : sequence of str
        The inputs, one per sampled signal (``ny`` of them, C identifiers, e.g. ``x_76``, ``v_tmd``).
    sv_weights : array_like, shape (ny,)
        ``w``: the stroke velocity is ``w' y`` (m/s).
    c_nominal, c_min, c_max : float
        Tuned damping and the device's bounds, N s/m (start values of the parameters).
    period : float
        Sample interval, s (> 0).
    t_on : float, default 0.0
        Switch-on time, s (start value of the parameter).
    c_before : float, optional
        Damping before ``t_on``, N s/m (default ``c_nominal``).
    units : mapping of str to str, optional
        The inputs' units by name (:data:`fmu.writer.UNITS`' keys, e.g. ``"m"``, ``"m/s"``, ``"m/s2"``).
    fmi_version : {"2.0", "3.0"}, default "2.0"
    model_identifier : str, default "lq_controller"
        C identifier naming the shared library.
    description : str, optional
        ``description`` of the model description (no control characters).
    provenance : mapping, optional
        JSON-serialisable facts about the design (where it came from) written into ``resources/design.json``.
    include_sources : bool, default True
        Also pack the C sources.

    Returns
    -------
    pathlib.Path
        The absolute path of the FMU.

    Raises
    ------
    PlantExportError
        A bad argument (named, with the expected and the received value).
    fmu.errors.FMUBuildError
        ``gcc`` not found, or a compile error.
    """
    writer.check_fmi_version(fmi_version)
    check_model_identifier(model_identifier, error=PlantExportError)
    writer.check_description(description)
    out = writer.check_destination(path)
    names = list(names) if not isinstance(names, str) else [names]
    bad = [n for n in names if not (isinstance(n, str) and _NAME.fullmatch(n)) or n in _RESERVED]
    if not names or bad or len(set(names)) != len(names):
        raise PlantExportError(f"names: expected distinct C identifiers (at most 64 characters) other than "
                               f"{', '.join(_RESERVED)}, got {names!r}")
    ny = len(names)
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 1:
        raise PlantExportError(f"order: expected an integer >= 1, got {order!r}")
    order = int(order)
    nz = order * ny + order - 1
    Karr = np.asarray(K, dtype=float) if np.ndim(K) else np.zeros(0)
    Karr = Karr.reshape(-1) if Karr.ndim == 2 and 1 in Karr.shape else Karr
    if Karr.shape != (nz,):
        raise PlantExportError(f"K: expected shape ({nz},) (order {order} x {ny} signals + {order - 1} inputs), "
                               f"got {np.shape(K)}")
    w = np.asarray(sv_weights, dtype=float)
    if w.shape != (ny,):
        raise PlantExportError(f"sv_weights: expected shape ({ny},), got {w.shape}")
    for what, arr in (("K", Karr), ("sv_weights", w)):
        if not np.all(np.isfinite(arr)):
            raise PlantExportError(f"{what}: expected finite values, got {int(np.sum(~np.isfinite(arr)))} non-finite")
    lo = _number(c_min, "c_min", minimum=0.0)
    hi = _number(c_max, "c_max", minimum=lo)
    cn = _number(c_nominal, "c_nominal", minimum=lo)
    if cn > hi:
        raise PlantExportError(f"c_nominal: expected a damping in [c_min, c_max] = [{lo:g}, {hi:g}] N s/m, got {cn!r}")
    period = _number(period, "period", positive=True)
    t_on = _number(t_on, "t_on")
    cb = cn if c_before is None else _number(c_before, "c_before", minimum=0.0)
    units = dict(units or {})
    for k, u in units.items():
        if k not in names or u not in writer.UNITS:
            raise PlantExportError(f"units: {k!r}: expected an input name with a unit in {sorted(writer.UNITS)}, "
                                   f"got {u!r}")
    pars = {"c_nominal": cn, "c_min": lo, "c_max": hi, "t_on": t_on, "c_before": cb}
    design = {"law": "clipped LQ on the companion state of sampled measurements (masmpc fmu.lq_controller)",
              "order": order, "inputs": names, "units": units, "period_s": period, "K": Karr.tolist(),
              "sv_weights": w.tolist(), "parameters": pars, "provenance": dict(provenance or {})}
    try:
        design_text = json.dumps(design, indent=1, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise PlantExportError(f"provenance: expected JSON-serialisable finite values, got {provenance!r} "
                               f"({exc})") from None
    variables = _variables(names, units, pars, period)
    token = writer.content_token("\0".join(("lq_controller", fmi_version, model_identifier, design_text)).encode())
    sources = writer.core_sources(fmi_version, core_header="lq_controller_core.h",
                                  core_files=("lq_controller_core.h", "lq_controller_core.c"),
                                  stubs_name="lq_controller_stubs.c", tool="fmu.lq_controller",
                                  what="this controller")
    sources["lq_controller_sizes.h"] = _sizes_h(variables, ny=ny, order=order, K=Karr, w=w, period=period,
                                                pars=[pars[k] for k in ("c_nominal", "c_min", "c_max", "t_on",
                                                                        "c_before")], token=token)
    md = writer.model_description(
        fmi_version, variables, model_identifier=model_identifier, model_name=model_identifier,
        description=description if description is not None else
        f"clipped LQ damping law, order {order} on {ny} signals sampled every {period:g} s (masmpc)",
        token=token, step=period, c_files=sorted(n for n in sources if n.endswith(".c")),
        generation_tool="masmpc fmu.lq_controller")
    return build_fmu(out, model_identifier=model_identifier, model_description=md, sources=sources,
                     fmi_version=fmi_version, cflags=_CFLAGS, include_sources=include_sources,
                     resources={DESIGN_RESOURCE.removeprefix("resources/"): design_text})
