"""A sensor-player FMU: recorded measurement noise and a dead time as a standard FMI 2.0 Co-Simulation FMU.

:func:`export_sensor_player` writes the FMU twin of :class:`scenarios.controllers.Sensors`: inputs
``x_1 .. x_n``, outputs ``y_1 .. y_n`` and ``y(t_k) = x(t_{k - delay}) + e_k``, with the noise draws
``e_k`` of a run played from a table, so that a run's closed loop (plant -> sensors -> controller) can be
written as a standard SSP system that other tools run.

- **Variables** (value reference = position): the inputs first, then the outputs. Default names ``x_1 ..
  x_n`` (inputs) and ``y_1 .. y_n`` (outputs), so ``"sensors.x"`` / ``"sensors.y"`` are vector signals of
  :class:`fmu.Master` as with the Python component. With ``names`` output i is ``names[i]`` and input i is
  ``names[i] + "_in"`` (e.g. ``v_76_in -> v_76``). Inputs are Real, continuous, start 0; outputs Real,
  continuous, calculated, output i depending on input i in ``ModelStructure`` (kind ``constant`` for
  ``delay = 0``, where ``y_i = x_i + e_k``; ``dependent`` otherwise, a conservative declaration like the
  Python component's feedthrough: with a dead time the output does not change with the current input).
- **Instants**: k = 0 at initialisation (the start time), k + 1 after each ``doStep`` (whatever its
  length; the table's instants are ``dt`` apart, so run it with communication step ``dt``). Output i at
  instant k is ``(k >= delay ? x_i(k - delay) : 0) + noise[k, i]``: for ``delay = 0`` the current input
  (direct feedthrough), for ``delay >= 1`` the input the FMU held when ``doStep`` was called at instant
  ``k - delay``. A ``doStep`` to an instant beyond the table is an error (``fmi2Error``, logged naming the
  instant and the table's length), as are a non-finite input, setting an output and a step that is not
  finite and > 0.
- **Equal to** :class:`~scenarios.controllers.Sensors` bit for bit when ``noise[k]`` is its draw of instant k
  (``default_rng(seed).standard_normal(n) * noise_std``, one per instant) and the master is Jacobi (the
  scenarios' scheme). The FMU samples its inputs when it steps (FMI's meaning of the inputs set before
  ``doStep(t_k)``: the values at t_k), the Python component at the exchange; under a Gauss-Seidel master
  that feeds the sensors their sources' values of t_{k+1} before their step, a ``delay >= 1`` differs.
- The table is the resource ``resources/noise.f64`` (IEEE-754 float64, little-endian, row-major,
  ``n_instants x n``), read at ``fmi2Instantiate`` through ``fmuResourceLocation``; sizes, delay, ``dt``
  (a C99 hexadecimal float) and the GUID are ``-D`` flags of the generic C ``fmu/c/sensor_player_fmi2.c``
  (listed in the model description's ``description``), as for :mod:`fmu.table_player`. No FMU state.
"""

from __future__ import annotations

import math
import os
import pathlib
from collections.abc import Mapping, Sequence

import numpy as np

from .build import build_fmu, check_model_identifier
from .errors import PlantExportError
from .table_player import SIGNAL_NAME, SIGNAL_UNITS  # the names and units the table player allows
from .writer import (
    Variable,
    c_stubs,
    check_description,
    content_token,
    float64_le,
    model_description,
    read_template,
)

__all__ = ["export_sensor_player", "NOISE_RESOURCE", "INPUT_SUFFIX"]

NOISE_RESOURCE = "resources/noise.f64"  #: where the noise table is inside the FMU
INPUT_SUFFIX = "_in"  #: input i is named ``names[i] + INPUT_SUFFIX`` when ``names`` are given
_MAX_NAME = 64 - len(INPUT_SUFFIX)  # an output name leaves room for its input's suffix in 64 characters
_C_FILE = "sensor_player_fmi2.c"
_STUBS = "sensor_player_stubs.c"


def _names(names, n: int) -> tuple[list[str], list[str]]:
    """(output names, input names)."""
    if names is None:
        return [f"y_{i}" for i in range(1, n + 1)], [f"x_{i}" for i in range(1, n + 1)]
    try:
        outs = None if isinstance(names, str | bytes) else list(names)
    except TypeError:
        outs = None
    ok = outs is not None and len(outs) == n and all(
        isinstance(s, str) and len(s) <= _MAX_NAME and SIGNAL_NAME.fullmatch(s) for s in outs)
    ins = [f"{s}{INPUT_SUFFIX}" for s in outs] if ok else []
    if not ok or len(set(outs + ins)) != 2 * n:
        raise PlantExportError(
            f"names: expected {n} output names (one per column of noise) matching {SIGNAL_NAME.pattern}, at most "
            f"{_MAX_NAME} characters, distinct from each other and from the inputs <name>{INPUT_SUFFIX}, "
            f"got {names!r}")
    return outs, ins


def _model_description(outs: Sequence[str], ins: Sequence[str], units: Mapping[str, str], *, delay: int,
                       model_identifier: str, guid: str, n_instants: int, dt: float, description: str,
                       flags: str) -> str:
    kind = "constant" if delay == 0 else "dependent"
    variables = [Variable(x, "input", "continuous", start=0.0, unit=units.get(y) or None,
                          description=f"measured signal {y} (before noise and dead time)")
                 for x, y in zip(ins, outs, strict=True)]
    variables += [Variable(y, "output", "continuous", "calculated", unit=units.get(y) or None,
                           description=f"sensor reading of {x}: its value {delay} instant(s) before, plus noise",
                           depends=((x, kind),), init_depends=((x, kind),)) for x, y in zip(ins, outs, strict=True)]
    return model_description(
        "2.0", variables, model_identifier=model_identifier, model_name=model_identifier,
        description=(f"{description} ({n_instants} noise draws of {len(outs)} signals, one per instant every "
                     f"{dt!r} s; dead time {delay} instant(s); sources compiled with {flags})"),
        token=guid, step=dt, stop_time=(n_instants - 1) * dt, c_files=[_C_FILE, _STUBS],
        generation_tool="masmpc fmu.sensor_player", fmu_state=False, memory_callbacks=False,
        log_categories=(("logStatusError", "rejected calls"),))


def export_sensor_player(path: str | os.PathLike, *, noise, delay: int, dt: float,
                         names: Sequence[str] | None = None, units: Mapping[str, str] | None = None,
                         model_identifier: str = "sensors",
                         description: str = "sensors: recorded measurement noise and a dead time") -> pathlib.Path:
    """Write an FMI 2.0 Co-Simulation FMU whose outputs are its inputs ``delay`` instants before plus ``noise``.

    Output i at instant k (0 at initialisation, + 1 per ``doStep``) is ``x_i(k - delay) + noise[k, i]``, and
    ``noise[k, i]`` alone while ``k < delay``: :class:`scenarios.controllers.Sensors` with its noise draws played
    back (see the module notes for the exact semantics and the variables).

    Parameters
    ----------
    path : path-like
        The ``.fmu`` to write (replaced atomically).
    noise : array_like, shape (n_instants, n)
        The noise draws (finite), row k added at instant k, in the signals' units. A run can have at most
        ``n_instants`` instants (``n_instants - 1`` steps).
    delay : int
        Dead time in instants (communication steps), ``0 <= delay <= n_instants``.
    dt : float
        Interval of the instants, s (> 0): the default experiment's step.
    names : sequence of str, optional
        Output names, one per signal (``[A-Za-z_][A-Za-z0-9_.[]]*``, at most 61 characters); input i is then
        ``names[i] + "_in"``. Default: outputs ``y_1 .. y_n``, inputs ``x_1 .. x_n``.
    units : mapping of str to str, optional
        Unit of a signal by output name (``"N"``, ``"m/s2"``, ``"N.s/m"``, ``"m"``, ``"m/s"``, ``"s"``); its
        input has the same unit.
    model_identifier : str
        C identifier naming the shared library.
    description : str
        What the sensors are (goes into the model description).

    Returns
    -------
    pathlib.Path
        The FMU, absolute.

    Raises
    ------
    PlantExportError
        Bad noise (not 2-D, no row or column, a non-finite value), delay, dt, names, units, model identifier or
        description; raised before anything is compiled.
    fmu.errors.FMUBuildError
        gcc missing or failing.
    """
    try:
        data = np.asarray(noise, dtype=float)
    except (TypeError, ValueError):
        raise PlantExportError(f"noise: expected an array of numbers of shape (n_instants, n), got "
                               f"{type(noise).__name__}") from None
    if data.ndim != 2 or data.shape[0] < 1 or data.shape[1] < 1:
        raise PlantExportError(f"noise: expected shape (n_instants >= 1, n >= 1), got {data.shape}")
    if not np.all(np.isfinite(data)):
        raise PlantExportError(f"noise: expected finite values, got {int(np.sum(~np.isfinite(data)))} non-finite")
    n_instants, n = data.shape
    if isinstance(delay, bool) or not isinstance(delay, int | np.integer) or not 0 <= delay <= n_instants:
        raise PlantExportError(f"delay: expected an integer number of instants 0 <= delay <= {n_instants} (the "
                               f"noise table's length), got {delay!r}")
    delay = int(delay)
    if isinstance(dt, bool) or not isinstance(dt, int | float | np.floating) or not (math.isfinite(dt) and dt > 0):
        raise PlantExportError(f"dt: expected a sample interval > 0 s, got {dt!r}")
    dt = float(dt)
    outs, ins = _names(names, n)
    check_model_identifier(model_identifier, error=PlantExportError)
    check_description(description)
    units = dict(units or {})
    for k, u in units.items():
        if k not in outs or u not in SIGNAL_UNITS:
            raise PlantExportError(f"units: {k!r}: expected an output name with a unit in {sorted(SIGNAL_UNITS)}, "
                                   f"got {u!r}")
    # the GUID follows the content: the same noise, delay, names and step give the same FMU (reproducible SSPs)
    guid = content_token(repr((outs, ins, sorted(units.items()), delay, dt, model_identifier, description)).encode()
                         + data.tobytes(), version=None)
    defines = (f"-DSP_N={n}", f"-DSP_N_INSTANTS={n_instants}L", f"-DSP_DELAY={delay}L", f"-DSP_DT={dt.hex()}")
    flags = " ".join((f'-DSP_GUID="\\"{guid}\\""', *defines))
    cflags = ("-O2", "-Wall", "-std=c99", "-D_POSIX_C_SOURCE=200112L", f'-DSP_GUID="{guid}"', *defines)
    c_text = read_template(_C_FILE)
    sources = {_C_FILE: c_text, "resource_table.inc": read_template("resource_table.inc"), _STUBS: c_stubs(
        "2.0", c_text, comment="Generated by masmpc fmu.sensor_player: FMI 2.0 functions the sensor player does "
                               "not provide.")}
    md = _model_description(outs, ins, units, delay=delay, model_identifier=model_identifier, guid=guid,
                            n_instants=n_instants, dt=dt, description=description, flags=flags)
    return build_fmu(pathlib.Path(path), model_identifier=model_identifier, model_description=md, sources=sources,
                     fmi_version="2.0", cflags=cflags, resources={NOISE_RESOURCE.removeprefix("resources/"): float64_le(data)})
