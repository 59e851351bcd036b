"""The pieces every load kind shares: value checks of ``[load]`` keys and of generator arguments.

Each check raises a :class:`~scenarios.ScenarioError` naming the key (``section.key``), what was expected and
what was received. Two wordings exist, as the kinds have them: ``got`` (white noise, earthquakes, records) and
the interval form ``expected a finite number in (0, inf) m/s, received 0.0`` of the wind kinds
(:func:`interval`). The ``parse_*`` functions are :func:`scenarios.registry.key` ``parse`` callables
``(where, value, meta, context)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..registry import number

__all__ = ["STANDARD_GRAVITY", "bounds_of", "checked", "interval", "one_of", "parse_numbers", "parse_path", "generator",
           "grid", "vector", "cutoff", "scale_to_peak", "DEFAULT_CUTOFF", "n_samples", "time_grid"]

#: Standard gravity, m/s^2 (CGPM 1901), for accelerations given in g.
STANDARD_GRAVITY = 9.80665
#: Default highest simulated frequency of the wind kinds, Hz.
DEFAULT_CUTOFF = 10.0


def _where(section: str, key: str) -> str:
    return f"{section}.{key}" if section else key


def checked(section: str, key: str, value, *, unit: str, strict: bool = True) -> float:
    """``value`` as a finite float ``> 0`` (``>= 0`` if not ``strict``), or a ScenarioError (``got`` wording)."""
    meta = {"unit": unit, "positive": strict, "minimum": None if strict else 0.0}
    return number(_where(section, key), value, meta, style="bounded")


def interval(owner: str, name: str, value, *, unit: str, lower: float = 0.0, strict: bool = True,
             upper: float | None = None) -> float:
    """``value`` as a finite float in ``(lower, upper)`` (``[lower, ...)`` if not ``strict``), the wind kinds'
    wording."""
    meta = {"unit": unit, "positive": strict and lower == 0.0, "minimum": None if strict and lower == 0.0 else lower,
            "below": upper}
    return number(_where(owner, name), value, meta, style="interval")


def bounds_of(meta) -> dict:
    """The :func:`interval` bounds of a key field's metadata (``unit``, ``positive``, ``minimum``, ``below``)."""
    return {"unit": meta.get("unit", ""), "strict": bool(meta.get("positive")), "upper": meta.get("below")}


def one_of(section: str, table: dict, keys: tuple[str, ...], *, required: bool) -> str | None:
    """The one key of ``keys`` present in ``table`` (None if none and not ``required``)."""
    given = [k for k in keys if k in table]
    if len(given) > 1:
        raise ScenarioError(f"{section}: give one of {', '.join(keys)}, got {', '.join(given)}")
    if not given and required:
        raise ScenarioError(f"{section}: one of {', '.join(keys)} is required")
    return given[0] if given else None


def parse_numbers(where: str, value, meta: dict, context: dict | None = None) -> tuple[float, ...]:
    """One positive number or a non-empty list of them (unit ``meta["unit"]``), as a tuple."""
    unit = meta.get("unit", "")
    strict = {"unit": unit, "positive": True}
    if isinstance(value, list | tuple | np.ndarray):
        if len(value) == 0:
            raise ScenarioError(f"{where}: expected a number or a non-empty list ({unit}), got []")
        return tuple(number(f"{where}[{i}]", v, strict, style="bounded") for i, v in enumerate(value))
    return (number(where, value, strict, style="bounded"),)


def parse_path(where: str, value, meta: dict | None = None, context: dict | None = None) -> Path:
    """A file path key: a non-empty string, relative paths against ``context["base_dir"]`` (else the working
    folder)."""
    if not isinstance(value, str | Path) or not str(value):
        raise ScenarioError(f"{where}: expected a file path (string), got {value!r}")
    base_dir = (context or {}).get("base_dir")
    p = Path(value).expanduser()
    if not p.is_absolute() and base_dir is not None:
        p = Path(base_dir) / p
    return p


def generator(rng) -> np.random.Generator:
    """``rng`` itself, or a new generator seeded with the non-negative int ``rng``."""
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, int | np.integer) and not isinstance(rng, bool) and rng >= 0:
        return np.random.default_rng(int(rng))
    raise ScenarioError(f"rng: expected a numpy.random.Generator or a non-negative int seed, received {rng!r}")


def grid(duration, dt) -> int:
    """Number of samples ``round(duration / dt) + 1`` of ``t_k = k dt``, the arguments validated."""
    checked("", "duration", duration, unit="s", strict=False)
    checked("", "dt", dt, unit="s")
    return n_samples(float(duration), float(dt))


def vector(name: str, value, *, unit: str, length: int | None = None) -> np.ndarray:
    """``value`` as a read-only 1-D array of finite positive floats (``length`` entries if given)."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name}: expected a 1-D array of positive numbers ({unit}), "
                            f"received {value!r}") from None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1 or arr.size == 0:
        raise ScenarioError(f"{name}: expected a non-empty 1-D array ({unit}), received shape {arr.shape}")
    if length is not None and arr.size != length:
        raise ScenarioError(f"{name}: expected length {length} (one per height), received length {arr.size}")
    bad = np.flatnonzero(~np.isfinite(arr) | (arr <= 0))
    if bad.size:
        raise ScenarioError(f"{name}: expected finite positive values ({unit}), received "
                            f"{float(arr[bad[0]])!r} at index {bad[0]}")
    arr.setflags(write=False)
    return arr


def cutoff(value, dt: float, where: str) -> float:
    """The cutoff frequency, Hz: ``value`` checked against Nyquist ``1 / (2 dt)``, or ``min(10 Hz, Nyquist)``."""
    nyquist = 0.5 / dt
    if value is None:
        return min(DEFAULT_CUTOFF, nyquist)
    f_cut = interval("", where, value, unit="Hz")
    if f_cut > nyquist * (1.0 + 1e-12):
        raise ScenarioError(f"{where}: expected at most the Nyquist frequency 1/(2 dt) = {nyquist:g} Hz, "
                            f"received {f_cut!r} Hz")
    return f_cut


def scale_to_peak(acc: np.ndarray, pga: float, why: str) -> float:
    """The factor that makes ``max |acc|`` equal ``pga`` (m/s^2); a ScenarioError ``load.pga: <why>; cannot
    scale`` when ``acc`` is zero."""
    peak = float(np.max(np.abs(acc)))
    if not peak > 0.0:
        raise ScenarioError(f"load.pga: {why}; cannot scale")
    return pga / peak


def n_samples(duration: float, dt: float) -> int:
    """``round(duration / dt) + 1`` samples on ``t_k = k dt``."""
    return int(round(duration / dt)) + 1


def time_grid(duration, dt, *, min_steps: int = 10) -> tuple[float, float, int]:
    """Validated ``(duration, dt, n_samples)`` of a generator's time grid (each a finite number > 0 s, at
    least ``min_steps`` samples), or a ScenarioError naming the argument."""
    duration, dt = (interval("", name, v, unit="s") for name, v in (("duration", duration), ("dt", dt)))
    n = n_samples(duration, dt)
    if n < min_steps:
        raise ScenarioError(f"duration: expected at least {min_steps} time steps at dt = {dt:g} s, received "
                            f"{duration!r} s")
    return duration, dt, n
