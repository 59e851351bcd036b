"""Recorded loads from files: ground accelerograms and floor forces, resampled to the scenario's step.

Kinds (the files, their reading and the resampling: :mod:`scenarios.loads.record_files`, whose names this
module also exports, their old import path):

* ``accelerogram``: a recorded ground acceleration (m/s^2 inside), CSV or PEER NGA ``.AT2``; key ``units``
  = ``"m/s2"`` or ``"g"`` is required for CSV (``"m/s^2"`` is accepted for ``"m/s2"``; ``.AT2`` is in g).
  Optional ``scale`` (factor) or target ``pga`` (m/s^2) / ``pga_g`` (g), applied after resampling so that
  the PGA the plant sees is exact.
* ``recorded_forces``: floor forces (N inside), one column per floor, floor 1 first, CSV, ``.npz`` or
  ``.mat`` (array names ``time_variable`` / ``force_variable``). Key ``units`` = ``"N"`` or ``"kN"`` is
  required; optional ``scale``. The column count is checked against the building's floor count when the
  load is generated. ``include_mean`` (default false, as for the wind kinds): the record's time mean per
  floor goes to ``LoadRecord.mean_force`` and ``force`` is the fluctuating part; true applies the record as
  it is.

Both kinds take ``delay`` (s, default 0): the record's time axis is shifted by it. Relative file paths
resolve against the scenario file's folder (``base_dir`` of :func:`scenarios.loads.parse_load`), else
against the working folder.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ..errors import ScenarioError
from ..registry import key
from .base import BuildingGeometry, LoadKind, LoadRecord, register
from .keys import STANDARD_GRAVITY, checked, grid, parse_path, scale_to_peak
from .record_files import (
    ACCELERATION_UNITS,
    FORCE_UNITS,
    MAX_RECORD_SAMPLES,
    RecordedSeries,
    Resampled,
    check_on_grid,
    read_accelerogram,
    read_floor_forces,
    resample,
)

__all__ = [
    "Accelerogram",
    "RecordedForces",
    "RecordedSeries",
    "Resampled",
    "read_accelerogram",
    "read_floor_forces",
    "resample",
]


def _array_name(where: str, value, meta=None, context=None) -> str:
    if not isinstance(value, str) or not value:
        raise ScenarioError(f"{where}: expected an array name (string), got {value!r}")
    return value


def _units(choices: tuple[str, ...]):
    """A ``parse`` callable for ``units``: a string, then one of ``choices``."""
    def parse(where: str, value, meta=None, context=None) -> str:
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: expected a string, got {value!r}")
        if value not in choices:
            raise ScenarioError(f"{where}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
        return value
    return parse


def _reraise(section: str, key: str, err: ScenarioError) -> ScenarioError:
    """Prefix a reader's error with the scenario key it belongs to (``load.file`` / ``load.units``)."""
    msg = str(err)
    if msg.startswith(("load.", "load:")):
        return ScenarioError(section + msg[len("load"):])
    if msg.startswith("units:") or msg.startswith("file:"):
        k, rest = msg.split(":", 1)
        return ScenarioError(f"{section}.{k}:{rest}")
    return ScenarioError(f"{section}.{key} {msg}")


@dataclass(frozen=True, kw_only=True, eq=False)
class _Recorded(LoadKind):
    """What both recorded kinds share: the file, its units, a scale factor and a delay (their keys, checks and
    the reading of the file, :meth:`read`)."""

    file: Path = key(parse=parse_path, required=" (path of the record, relative to the scenario file)",
                     doc="the record, relative to the scenario file")
    units: str | None = key(None)
    scale: float | None = key(None, positive=True, doc="factor applied to the record")
    delay: float = key(0.0, unit="s", minimum=0.0, doc="time of the record's t = 0 on the scenario clock")
    max_samples: int = key(MAX_RECORD_SAMPLES, minimum=1, doc=f"most samples per channel read or resampled "
                                                              f"(default {MAX_RECORD_SAMPLES})")
    series: RecordedSeries = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "file", Path(self.file))
        self._check()
        if self.scale is not None:
            checked("load", "scale", self.scale, unit="")
        checked("load", "delay", self.delay, unit="s", strict=False)
        object.__setattr__(self, "series", self.read())

    def _check(self) -> None:
        """The kind's own checks, before the file is read."""

    def check_grid(self, *, dt: float, duration: float) -> None:
        """The record on the run's grid, without resampling it: it starts at or after t = 0 once delayed, its
        resampling stays within ``max_samples``, and some of it falls within the run (else the run has no load)."""
        check_on_grid(self.series, dt=float(dt), delay=self.delay, max_samples=self.max_samples)
        t = np.asarray(self.series.time) + self.delay
        nonzero = np.flatnonzero(np.any(self.series.values != 0, axis=1))
        if nonzero.size == 0 or t[nonzero[0]] > duration:
            first = None if nonzero.size == 0 else float(t[nonzero[0]])
            why = ("is zero everywhere" if first is None else
                   f"starts (its first nonzero sample) at {first:g} s, after the run's end at {duration:g} s")
            what = "load.pga: cannot scale: " if getattr(self, "pga", None) is not None else "load.file "
            raise ScenarioError(f"{what}{self.series.source} {why} after the delay of {self.delay:g} s; expected a "
                                "record that loads the building during the run")

    def read(self) -> RecordedSeries:
        """The record of :attr:`file` (SI units)."""
        raise NotImplementedError

    @classmethod
    def from_values(cls, values: dict[str, Any], *, section: str, context: dict[str, Any]):
        cls._check_values(values, section)
        try:
            return cls(**values)
        except ScenarioError as err:
            raise _reraise(section, "file", err) from None

    @classmethod
    def _check_values(cls, values: dict[str, Any], section: str) -> None:
        """Checks between the kind's keys (``values`` may be changed in place)."""

@register
@dataclass(frozen=True, kw_only=True, eq=False)
class Accelerogram(_Recorded):
    """A recorded ground acceleration (CSV or PEER NGA ``.AT2``), resampled to the step (module docstring).

    Parameters
    ----------
    file : str or Path
        The record (read and checked on construction).
    units : {"m/s2", "g"}, optional
        Units of a CSV record (required there).
    scale : float, optional
        Factor applied to the record (not with ``pga``).
    pga : float, optional
        Target peak ground acceleration on the scenario grid, m/s^2 (``pga_g`` in g in a scenario table).
    delay : float
        Time of the record's t = 0 on the scenario clock, s (default 0).

    Raises
    ------
    ScenarioError
        From the reader (file and line named), or for both ``scale`` and ``pga``.
    """

    name: ClassVar[str] = "accelerogram"
    seismic: ClassVar[bool] = True

    units: str | None = key(None, parse=_units(tuple(ACCELERATION_UNITS)), doc="of a CSV record (required there)")
    pga: float | None = key(None, unit="m/s^2", positive=True, doc="target PGA on the scenario grid")
    pga_g: float | None = key(None, unit="g", positive=True, doc="the target PGA in g (instead of pga)")

    def _check(self) -> None:
        if self.pga_g is not None:  # the target in m/s^2 (the kind holds pga only)
            if self.pga is not None:
                raise ScenarioError("load: give pga (m/s^2) or pga_g (g), not both")
            object.__setattr__(self, "pga", checked("load", "pga_g", self.pga_g, unit="g") * STANDARD_GRAVITY)
            object.__setattr__(self, "pga_g", None)
        if self.scale is not None and self.pga is not None:
            raise ScenarioError("load: give scale or pga (pga_g), not both")
        if self.pga is not None:
            checked("load", "pga", self.pga, unit="m/s^2")

    def read(self) -> RecordedSeries:
        return read_accelerogram(self.file, units=self.units, max_samples=self.max_samples)

    @classmethod
    def _check_values(cls, values: dict[str, Any], section: str) -> None:
        if "pga" in values and "pga_g" in values:
            raise ScenarioError(f"{section}: give pga (m/s^2) or pga_g (g), not both")
        if "scale" in values and ("pga" in values or "pga_g" in values):
            raise ScenarioError(f"{section}: give scale or pga (pga_g), not both")

    def generate(self, building: BuildingGeometry, *, duration: float, dt: float,
                 rng: np.random.Generator | None = None) -> LoadRecord:
        """The record on ``t_k = k dt`` (m/s^2), zero-padded; ``rng`` is ignored.

        ``info``: ``pga_m_s2``, ``pga_g``, ``record_pga_m_s2`` (of the file), ``scale``, ``record_dt_s``,
        ``record_duration_s``, ``resampling``, ``truncated``, ``file``.
        """
        n = grid(duration, dt)
        rs = resample(self.series, dt=float(dt), n_steps=n, delay=self.delay, max_samples=self.max_samples)
        acc = rs.values[:, 0].copy()
        scale = 1.0 if self.scale is None else self.scale
        if self.pga is not None:
            scale = scale_to_peak(acc, self.pga, f"{self.series.source} is zero on the {duration:g} s grid")
        acc *= scale
        pga = float(np.max(np.abs(acc)))
        info = {
            "pga_m_s2": pga, "pga_g": pga / STANDARD_GRAVITY,
            "record_pga_m_s2": float(np.max(np.abs(self.series.values))), "scale": scale,
            "record_dt_s": float(np.median(np.diff(self.series.time))),
            "record_duration_s": self.series.duration, "resampling": rs.method, "truncated": rs.truncated,
            "file": self.series.source,
        }
        return LoadRecord(kind=self.name, dt=float(dt), ground_acceleration=acc, info=info)

    def describe(self) -> str:
        amp = (f", scaled to PGA {self.pga:.4g} m/s^2" if self.pga is not None else
               f", scaled by {self.scale:g}" if self.scale is not None else "")
        return (f"accelerogram {self.file.name}: {self.series.time.size} samples over "
                f"{self.series.duration:g} s{amp}" + (f", delayed {self.delay:g} s" if self.delay else ""))


@register
@dataclass(frozen=True, kw_only=True, eq=False)
class RecordedForces(_Recorded):
    """Recorded floor forces (CSV, ``.npz``, ``.mat``), resampled to the step (module docstring).

    Parameters
    ----------
    file : str or Path
        The record (read and checked on construction; the floor count when generated).
    units : {"N", "kN"}
        Units of the forces in the file (required).
    scale : float, optional
        Factor applied to the forces.
    delay : float
        Time of the record's t = 0 on the scenario clock, s (default 0).
    include_mean : bool
        Apply the record with its time mean (true) or only its fluctuating part (false, the default; the
        mean goes to ``LoadRecord.mean_force``).
    time_variable, force_variable : str
        Array names in ``.npz`` / ``.mat`` files.

    Raises
    ------
    ScenarioError
        From the reader (file and line or array named).
    """

    name: ClassVar[str] = "recorded_forces"
    seismic: ClassVar[bool] = False

    units: str | None = key(None, parse=_units(tuple(FORCE_UNITS)), doc="of the forces in the file (required)")
    include_mean: bool = key(False, doc="apply the record with its time mean")
    time_variable: str = key("time", parse=_array_name, doc="array name in .npz / .mat files")
    force_variable: str = key("force", parse=_array_name, doc="array name in .npz / .mat files")

    def _check(self) -> None:
        if not isinstance(self.include_mean, bool):
            raise ScenarioError(f"load.include_mean: expected true or false, got {self.include_mean!r}")

    def check_building(self, *, n_floors: int) -> None:
        """One force column per floor of the building (checked when the scenario is made and when generated)."""
        if self.series.n_channels != n_floors:
            raise ScenarioError(f"load.file {self.series.source}: expected {n_floors} force columns (one per floor "
                                f"of the building), got {self.series.n_channels}")

    def read(self) -> RecordedSeries:
        return read_floor_forces(self.file, units=self.units, time_variable=self.time_variable,
                                 force_variable=self.force_variable, max_samples=self.max_samples)

    @classmethod
    def _check_values(cls, values: dict[str, Any], section: str) -> None:
        if "units" not in values:
            raise ScenarioError(f"{section}.units: required (\"N\" or \"kN\") for {values['file']}")

    def generate(self, building: BuildingGeometry, *, duration: float, dt: float,
                 rng: np.random.Generator | None = None) -> LoadRecord:
        """The forces on ``t_k = k dt``, shape (n_steps, n_floors), N, zero-padded; ``rng`` is ignored.

        Raises
        ------
        ScenarioError
            If the record's column count is not the building's floor count.
        """
        n = grid(duration, dt)
        self.check_building(n_floors=building.n_floors)
        scale = 1.0 if self.scale is None else self.scale
        mean = np.mean(self.series.values, axis=0) * scale
        series = self.series
        if not self.include_mean:
            fluct = series.values - np.mean(series.values, axis=0)
            series = RecordedSeries(time=np.array(series.time), values=fluct, source=series.source)
        rs = resample(series, dt=float(dt), n_steps=n, delay=self.delay, max_samples=self.max_samples)
        force = rs.values * scale
        info = {
            "rms_force_n": np.sqrt(np.mean(force**2, axis=0)).tolist(), "scale": scale,
            "record_dt_s": float(np.median(np.diff(self.series.time))),
            "record_duration_s": self.series.duration, "resampling": rs.method, "truncated": rs.truncated,
            "include_mean": self.include_mean, "file": self.series.source,
        }
        return LoadRecord(kind=self.name, dt=float(dt), force=force, mean_force=mean, info=info)

    def describe(self) -> str:
        return (f"recorded floor forces {self.file.name}: {self.series.n_channels} floors, "
                f"{self.series.time.size} samples over {self.series.duration:g} s"
                + (f", scaled by {self.scale:g}" if self.scale is not None else "")
                + ("" if self.include_mean else ", fluctuating part"))
