"""``[[faults]]``: sensor faults injected into a scenario's runs, and the guard that detects them in the controller.

::

    [[faults]]
    kind = "dead"        # the signal reads 0 from `start` on (a flat line: a broken cable, a dead sensor)
    signal = "x_76"      # one of the scenario's measured signals (x_<floor>, v_<floor>, x_tmd, v_tmd)
    start = 60.0         # s after the warm-up (the evaluated run's t = 0)

    [[faults]]
    kind = "drift"       # also "stuck" (holds its value at `start`), "nan" (reads NaN)
    signal = "v_tmd"
    start = 30.0
    rate = 1e-3          # signal units per second added from `start` on (m/s per s here)

Each kind is a registry entry (:data:`FAULT_KINDS`, the generic :class:`scenarios.registry.Registry`) whose
dataclass fields are its keys; :meth:`FaultKind.apply` turns the sensor's reading into the faulty one. The
faults act in every controlled run at the sensors' output (:class:`scenarios.controllers.damping.Sensors`:
after the noise and the dead time), so every controller reads the same faulty signals.

The guard (:class:`SensorGuard`, in every damping controller from its switch-on,
:class:`scenarios.controllers.damping.DampingController`) detects from the data alone, at every master step:

* a **non-finite** reading (NaN, inf) at once: it never reaches the law, let alone the plant;
* a **flat** signal (dead or stuck): the same value, bit for bit, for ``flat_seconds`` (a live sensor with noise
  or a moving structure never repeats a float64 reading over seconds; the threshold is the scenario's
  ``[sensors] flat_seconds``, 1 s by default);

and from then on the controller goes on without that signal when it can (``lq`` with a design on the remaining
sensors, ``training.spare``), else commands its safe damping (the passive TMD's tuned value) for the rest of
the run; every detection (time, signal, what, what was done) is in the run's info (``faults``). A drift keeps the signal alive and
is not detected by the guard (what detects it, the model's innovations, is :mod:`scenarios.adaptation`'s,
watched by ``adaptive_lq`` only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from .errors import ScenarioError
from .registry import Kind, Registry, check_keys, key

__all__ = ["FAULT_KINDS", "FaultKind", "SensorGuard", "check_faults", "parse_faults"]

#: Registered fault kinds by scenario name (``kind`` is required).
FAULT_KINDS = Registry("fault", section="faults")


@dataclass(frozen=True)
class FaultKind(Kind):
    """Base of the fault kinds: which signal, from when (s after the warm-up), and :meth:`apply`."""

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    section: ClassVar[str] = "faults"
    signal: str = key("", required=" (the measured signal: x_<floor>, v_<floor>, x_tmd or v_tmd)",
                      doc="the measured signal it hits")
    start: float = key(0.0, unit="s", minimum=0.0, doc="when, after the warm-up")

    def apply(self, value: float, at_start: float, since: float) -> float:
        """The faulty reading from the sound one ``value``, the sound reading at the fault's start ``at_start``
        and the time since the start ``since`` (s)."""
        raise NotImplementedError

    def describe(self) -> str:
        return f"{self.name} {self.signal} from {self.start:g} s"


def register(cls):
    """Class decorator: a fault kind in :data:`FAULT_KINDS`."""
    return FAULT_KINDS.register(cls)


@register
class DeadSensor(FaultKind):
    """The signal reads 0 (a flat line at zero)."""

    name = "dead"
    summary = "the signal reads 0 from start on"

    def apply(self, value, at_start, since):
        return 0.0


@register
class StuckSensor(FaultKind):
    """The signal holds its reading at the fault's start."""

    name = "stuck"
    summary = "the signal holds its value at start"

    def apply(self, value, at_start, since):
        return at_start


@register
class NaNSensor(FaultKind):
    """The signal reads NaN (a failed conversion, a lost packet written as NaN)."""

    name = "nan"
    summary = "the signal reads NaN from start on"

    def apply(self, value, at_start, since):
        return math.nan


@register
class DriftingSensor(FaultKind):
    """The signal drifts: ``rate x (t - start)`` added to the sound reading."""

    name = "drift"
    summary = "rate x (t - start) added to the signal"
    rate: float = key(0.0, unit="signal units/s", required=" (signal units per second)", doc="the drift rate")

    def apply(self, value, at_start, since):
        return value + self.rate * since


def parse_faults(value, *, path=None) -> tuple[FaultKind, ...]:
    """The ``[[faults]]`` array -> its kinds, in order (unknown kinds and keys refused, ``faults[i].key`` named)."""
    where = f" (scenario {path})" if path is not None else ""
    if not isinstance(value, list):
        raise ScenarioError(f"faults: expected an array of tables [[faults]], got {value!r}{where}")
    out = []
    for i, t in enumerate(value):
        section = f"faults[{i}]"
        if not isinstance(t, dict):
            raise ScenarioError(f"{section}: expected a table with kind, signal and start, got {t!r}{where}")
        if "kind" not in t:
            raise ScenarioError(f"{section}.kind: required, one of {', '.join(FAULT_KINDS.names())}{where}")
        try:
            cls = FAULT_KINDS.lookup(t["kind"], key=f"{section}.kind")
            rest = {k: v for k, v in t.items() if k != "kind"}
            check_keys(section, rest, cls.keys)
            out.append(Registry.build(cls, rest, section=section))
        except ScenarioError as exc:
            raise ScenarioError(f"{exc}{where}") from None
    return tuple(out)


def check_faults(sc) -> None:
    """The faults fit the scenario: each names a measured signal, starts within the run, and no signal has two
    (called by ``Scenario.__post_init__``)."""
    where = f" (scenario {sc.path})" if getattr(sc, "path", None) is not None else ""
    seen: set[str] = set()
    for i, f in enumerate(sc.faults):
        if not isinstance(f, FaultKind):
            raise ScenarioError(f"faults[{i}]: expected a fault kind (scenarios.faults.parse_faults), got "
                                f"{type(f).__name__}{where}")
        if f.signal not in sc.sensor_names:
            raise ScenarioError(f"faults[{i}].signal: expected one of the measured signals "
                                f"{', '.join(sc.sensor_names)}, got {f.signal!r}{where}")
        if not f.start < sc.duration:
            raise ScenarioError(f"faults[{i}].start: expected less than simulation.duration = {sc.duration:g} s, got "
                                f"{f.start:g}{where}")
        if f.signal in seen:
            raise ScenarioError(f"faults[{i}].signal: expected at most one fault per signal, got a second on "
                                f"{f.signal!r}{where}")
        seen.add(f.signal)


@dataclass
class SensorGuard:
    """The detector of the module docstring on a controller's ``names`` inputs: :meth:`check` once per master
    instant from the switch-on returns each new detection ``(t, signal, what)``; the controller then goes on
    without that signal (:meth:`ignore`: it is no longer watched) or falls back to its safe damping.

    Parameters
    ----------
    names : tuple of str
        The inputs watched.
    flat_steps : int
        Master steps of an unchanged reading that make a flat signal (``flat_seconds / dt``).
    """

    names: tuple[str, ...]
    flat_steps: int

    def __post_init__(self):
        self.reset()

    def reset(self) -> None:
        self._last = [math.nan] * len(self.names)
        self._same = [0] * len(self.names)
        self._t_last = None
        self._ignored: set[int] = set()
        self.detections: list[tuple[float, str, str]] = []

    def ignore(self, signal: str) -> None:
        """Stop watching ``signal`` (the controller goes on without it)."""
        self._ignored.add(self.names.index(signal))

    def check(self, t: float, values) -> tuple[float, str, str] | None:
        """Look at the readings ``values`` (one per name) of instant ``t`` (s); returns a new detection (also
        appended to :attr:`detections`), else None. A detected signal is not reported again."""
        new = t != self._t_last
        self._t_last = t
        found = None
        for i, v in enumerate(values):
            if i in self._ignored:
                continue
            v = float(v)
            if not math.isfinite(v):
                found = (t, self.names[i], f"non-finite reading {v!r}")
            else:
                if new:
                    self._same[i] = self._same[i] + 1 if v == self._last[i] else 0
                self._last[i] = v  # the same instant again: its latest reading
                if new and self._same[i] >= self.flat_steps:
                    found = (t, self.names[i], f"flat: the same reading {v!r} for {self._same[i]} steps")
            if found is not None:
                self._ignored.add(i)
                self.detections.append(found)
                return found
        return None
