"""A quantity that changes in time: :class:`Schedule`, piecewise linear between given points.

A load key that accepts a schedule (``mean_speed`` of ``across_wind``) takes either a number (a constant) or
a TOML array of ``[time_s, value]`` pairs::

    mean_speed = [[0, 20], [5400, 30], [10800, 20]]   # m/s at reference_height: a 3-hour storm

The value is linear in time between consecutive points and constant before the first and after the last
point. Times are seconds from the load's start, i.e. master time 0 of the run: the warm-up is included (a run
with a 300 s warm-up sees ``t = 300 s`` of the schedule at the start of its evaluated part). Times are finite,
``>= 0`` and strictly increasing; the values finite (and ``> 0`` where the key says so, e.g. a speed).

The type is not tied to a load kind: :func:`parse_scheduled` is a :func:`scenarios.registry.key` ``parse``
callable for any key that takes "a number or a schedule", and a stationary kind realises a schedule with
:mod:`scenarios.loads.segmented`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError
from ..registry import number

__all__ = ["Schedule", "parse_scheduled", "value_at"]


@dataclass(frozen=True)
class Schedule:
    """Values ``values[i]`` at times ``times[i]`` (s from the load's start), linear in between, constant outside.

    Attributes
    ----------
    times : tuple of float
        Strictly increasing, finite, ``>= 0``, s; at least one.
    values : tuple of float
        Finite values (units of the key that holds the schedule), one per time.

    Raises
    ------
    ScenarioError
        The times or values are not as above (the message names ``Schedule.times`` / ``Schedule.values``).
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        t = tuple(float(x) for x in np.asarray(self.times, dtype=float).reshape(-1))
        v = tuple(float(x) for x in np.asarray(self.values, dtype=float).reshape(-1))
        if not t or len(t) != len(v):
            raise ScenarioError(f"Schedule.values: expected one value per time ({len(t)} times, at least one), "
                                f"received {len(v)}")
        _check_points("Schedule", t, v, unit="")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "values", v)

    @classmethod
    def from_pairs(cls, where: str, value, *, unit: str = "", positive: bool = False) -> Schedule:
        """A schedule from ``[[time_s, value], ...]`` (a TOML array of pairs), or a ScenarioError naming
        ``where``, the expected and the received value; ``positive``: the values must be ``> 0``."""
        form = f"a schedule [[time_s, value_{unit or '-'}], ...] of at least one pair"
        if not isinstance(value, list | tuple) or not value:
            raise ScenarioError(f"{where}: expected {form}, received {value!r}")
        times, values = [], []
        for i, pair in enumerate(value):
            if (not isinstance(pair, list | tuple) or len(pair) != 2
                    or not all(_is_real(x) for x in pair)):
                raise ScenarioError(f"{where}[{i}]: expected a pair [time_s, value] of numbers, received {pair!r}")
            times.append(float(pair[0]))
            values.append(float(pair[1]))
        _check_points(where, times, values, unit=unit, positive=positive)
        return cls(times=tuple(times), values=tuple(values))

    @property
    def pairs(self) -> list[list[float]]:
        """The points as ``[[time_s, value], ...]`` (the TOML form)."""
        return [[t, v] for t, v in zip(self.times, self.values, strict=True)]

    @property
    def is_constant(self) -> bool:
        """True when every value is the same."""
        return min(self.values) == max(self.values)

    def at(self, t):
        """The value at time ``t`` (s from the load's start; a float or an array of any shape, the same shape
        returned)."""
        out = np.interp(np.asarray(t, dtype=float), self.times, self.values)
        return float(out) if np.ndim(out) == 0 else out

    def describe(self, unit: str = "") -> str:
        """``[[0, 20], [5400, 30]] m/s`` (the points, ``%g``, then ``unit``)."""
        text = "[" + ", ".join(f"[{t:g}, {v:g}]" for t, v in zip(self.times, self.values, strict=True)) + "]"
        return f"{text} {unit}".rstrip()


def value_at(value: float | Schedule, t):
    """``value`` at time ``t`` (s): the number itself (broadcast to ``t``'s shape), or the schedule's value."""
    if isinstance(value, Schedule):
        return value.at(t)
    return float(value) if np.ndim(t) == 0 else np.full(np.shape(t), float(value))


def parse_scheduled(where: str, value, meta: dict, context: dict | None = None) -> float | Schedule:
    """A :func:`scenarios.registry.key` ``parse`` callable: a number (checked against the key's bounds, in the
    wind kinds' ``interval`` wording) or a :class:`Schedule` (its values ``> 0`` when the key is ``positive``)."""
    if isinstance(value, list | tuple):
        return Schedule.from_pairs(where, value, unit=meta.get("unit", ""), positive=bool(meta.get("positive")))
    return number(where, value, meta, style="interval")


def _is_real(x) -> bool:
    return isinstance(x, int | float | np.integer | np.floating) and not isinstance(x, bool)


def _check_points(where: str, times, values, *, unit: str, positive: bool = False) -> None:
    unit = f" {unit}" if unit else ""
    for i, (t, v) in enumerate(zip(times, values, strict=True)):
        if not (math.isfinite(t) and t >= 0.0):
            raise ScenarioError(f"{where}[{i}]: expected a finite time >= 0 s, received {t!r}")
        if not math.isfinite(v) or (positive and v <= 0.0):
            raise ScenarioError(f"{where}[{i}]: expected a finite value{' > 0' if positive else ''}{unit}, "
                                f"received {v!r}")
        if i and not t > times[i - 1]:
            raise ScenarioError(f"{where}[{i}]: expected strictly increasing times, received {t!r} s after "
                                f"{times[i - 1]!r} s")
