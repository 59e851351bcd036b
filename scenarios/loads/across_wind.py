"""Across-wind (lift) loads from vortex shedding on a square tall building: the load kind ``across_wind``.

Model (SI units; ``f`` in Hz):

* mean wind: the power law of the along-wind field, ``Ubar(z) = U_ref (z / z_ref)^alpha``
  (:class:`~scenarios.loads.along_wind.WindField`), ``U_H = Ubar(H)`` at the top ``H`` of the building;
* floor force: ``F_j(t) = q_j B h_j C_L(z_j, t)`` with the local mean dynamic pressure
  ``q_j = rho Ubar(z_j)^2 / 2`` (Pa), the building width ``B`` (m; the side the vortices shed from), the
  tributary height ``h_j`` (m) and a zero-mean stationary Gaussian lift coefficient ``C_L`` of RMS
  ``sigma_CL`` (``lift_coefficient``) at every height;
* spectrum: the narrow-band form of Vickery & Clark (J. Struct. Div. ASCE 98 (1972) 1), in which the lift
  spectrum is a Gaussian in frequency about the Strouhal frequency ``f_s = St U_H / B`` with relative
  bandwidth ``beta`` (``bandwidth``):

      f G_L(f) / sigma_CL^2 = (f / f_s) / (sqrt(pi) beta c) exp(-((1 - f / f_s) / beta)^2),

  ``c = (1 + erf(1 / beta)) / 2`` (so that ``int_0^inf G_L df = sigma_CL^2`` exactly; ``c = 1`` to 1e-12 at
  ``beta <= 0.18``); the variance below ``f`` is
  ``sigma_CL^2 (erf(1 / beta) - erf((1 - f / f_s) / beta)) / (2 c)``, so every cell's power is exact;
* vertical coherence: ``gamma(dz) = exp(-|dz| / L)`` (``coherence_length`` L, m), real and independent of
  frequency (one Cholesky factor for all lines), so ``G_F,jk = sigma_Fj sigma_Fk gamma_jk G_L / sigma_CL^2``
  with ``sigma_Fj = q_j B h_j sigma_CL``.

Simulated with the spectral representation of :mod:`scenarios.loads.spectral` (random Gaussian amplitudes,
lines spaced ``<= 1 / T``). Lines up to ``f_s (1 + 8 beta)`` by default: above it the Gaussian holds
``erfc(8) / 2 < 1e-28`` of the variance.

A mean speed that changes in time: ``mean_speed`` is a number or a schedule (:class:`~scenarios.loads.schedule.
Schedule`: ``[[time_s, m/s], ...]``, piecewise linear, times from the load's start, i.e. master time 0, the
warm-up included). A schedule, or a constant speed over more than
:data:`~scenarios.loads.segmented.STREAMED_ABOVE` s, is realised as stationary segments of ``segment`` s
(each the stationary model above at the schedule's speed at the segment's centre: its ``q_j``, ``f_s`` and
spectrum) joined by equal-power cross-fades over ``join`` s, computed block by block
(:mod:`scenarios.loads.segmented`); a shorter record at a constant speed is drawn at once.

Defaults: ``St = 0.10`` (a square section in turbulent boundary-layer flow; about 0.12 in smooth flow),
``beta = 0.2``, ``sigma_CL = 0.12``, ``L = 100 m`` (about 2.4 widths), ``rho = 1.225 kg/m^3`` and
``U_ref = 26.8 m/s`` at 10 m with ``alpha = 0.25``: ``U_H = 63.0 m/s`` at the benchmark's 306.1 m and
``f_s = 0.150 Hz = 0.94 f1`` (``f1 = 0.160 Hz``), the setting in which a tuned mass damper matters most.

What could not be verified here: the Vickery-Clark formula is written from memory of its common
restatements, not checked against the 1972 paper; ``beta``, ``sigma_CL`` and ``L`` are typical values, not
fitted to wind-tunnel data of a square building (e.g. Liang et al., J. Wind Eng. Ind. Aerodyn. 90 (2002)
1757, or the NatHaz aerodynamic loads database, whose coefficients were not available); the
benchmark's own across-wind loads (wind-tunnel records of the University of Sydney) are not public, so the
responses this load gives are **not calibrated** against the benchmark's published uncontrolled responses
(Yang et al., J. Eng. Mech. 130 (2004) 404). The response is linear in ``lift_coefficient``; the responses
under the defaults are in ``docs/decisions.md`` ("scenarios: loads").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np
import scipy.fft
import scipy.special as sp

from ..errors import ScenarioError
from ..registry import key, key_fields
from .base import BuildingGeometry, LoadKind, LoadRecord, register, time_grid
from .keys import bounds_of, cutoff, generator, interval, vector
from .schedule import Schedule, parse_scheduled, value_at
from .segmented import (
    SEGMENT_CHUNK_ELEMENTS,
    STREAMED_ABOVE,
    SegmentLayout,
    StreamedLoadRecord,
    spawned_seeds,
)
from .spectral import CHUNK_ELEMENTS, frequency_grid, line_amplitudes, simulate
from .wind_field import WindField, tributary_heights

__all__ = ["AcrossWind"]

_MIN_STEPS = 10
_TAIL = 8.0  # default cutoff f_s (1 + _TAIL beta)


def _check_join(owner: str, segment: float, join: float) -> None:
    """``join <= segment / 2`` (every segment keeps a stationary middle), or a ScenarioError naming ``owner.join``."""
    if join > 0.5 * segment:
        raise ScenarioError(f"{owner}.join: expected at most segment / 2 = {0.5 * segment:g} s, received {join!r} s")


def _erf_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``erf(a) - erf(b)`` without cancellation in the tails (``erfc`` differences there)."""
    a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    pos = (a >= 0) & (b >= 0)
    neg = (a <= 0) & (b <= 0)
    return np.where(pos, sp.erfc(b) - sp.erfc(a), np.where(neg, sp.erfc(-a) - sp.erfc(-b), sp.erf(a) - sp.erf(b)))


@register
@dataclass(frozen=True)
class AcrossWind(LoadKind):
    """Load kind ``across_wind``: narrow-band vortex-shedding lift on the floors (module docstring).

    Parameters
    ----------
    mean_speed : float or Schedule
        Mean wind speed ``U_ref`` at ``reference_height``, m/s (default 26.8: shedding at 0.94 f1 of the
        benchmark), or a :class:`~scenarios.loads.schedule.Schedule` of it (times in s from the load's start,
        master time 0: the warm-up is included).
    reference_height : float
        Height ``z_ref`` of ``mean_speed``, m (default 10).
    profile_exponent : float
        Power-law exponent ``alpha`` of the mean profile, in [0, 1) (default 0.25).
    strouhal : float
        Strouhal number ``St`` of the section, in (0, 1) (default 0.10): ``f_s = St U_H / B``.
    bandwidth : float
        Relative bandwidth ``beta`` of the lift spectrum, > 0 (default 0.2).
    lift_coefficient : float
        RMS lift coefficient ``sigma_CL``, > 0 (default 0.12).
    coherence_length : float
        Decay length ``L`` of the vertical coherence ``exp(-|dz| / L)``, m (default 100).
    air_density : float
        ``rho``, kg/m^3 (default 1.225).
    cutoff_frequency : float or None
        Highest simulated frequency, Hz; default ``min(f_s (1 + 8 beta), 1 / (2 dt))``; at most the Nyquist
        frequency.
    segment : float
        Length of the stationary segments of a scheduled or long record, s (default 600; at least 10 steps).
    join : float
        Length of the equal-power cross-fade between segments, s, in ``[0, segment / 2]`` (default 60).

    Raises
    ------
    ScenarioError
        A field is not finite or out of range (the message names it, the range and the value).
    """

    name: ClassVar[str] = "across_wind"
    key_style: ClassVar[str] = "interval"

    mean_speed: float | Schedule = key(26.8, unit="m/s", positive=True, parse=parse_scheduled,
                                       doc="U_ref at reference_height, or a schedule [[time_s, m/s], ...] from "
                                           "the load's start (master time 0, warm-up included), piecewise linear")
    reference_height: float = key(10.0, unit="m", positive=True)
    profile_exponent: float = key(0.25, minimum=0.0, below=1.0, doc="power-law exponent alpha")
    strouhal: float = key(0.10, positive=True, below=1.0, doc="f_s = St U_H / B")
    bandwidth: float = key(0.2, positive=True, doc="relative bandwidth beta of the lift spectrum")
    lift_coefficient: float = key(0.12, positive=True, doc="RMS lift coefficient sigma_CL")
    coherence_length: float = key(100.0, unit="m", positive=True, doc="L of exp(-|dz| / L)")
    air_density: float = key(1.225, unit="kg/m^3", positive=True)
    cutoff_frequency: float | None = key(None, unit="Hz", positive=True,
                                         doc="highest simulated frequency (default min(f_s (1 + 8 beta), Nyquist))")
    segment: float = key(600.0, unit="s", positive=True,
                         doc=f"stationary segments of a scheduled record or one over {STREAMED_ABOVE:g} s")
    join: float = key(60.0, unit="s", minimum=0.0, doc="equal-power cross-fade between segments, <= segment / 2")

    def __post_init__(self) -> None:
        for f in key_fields(type(self)):
            value = getattr(self, f.name)
            if isinstance(value, Schedule):
                Schedule.from_pairs(f"AcrossWind.{f.name}", value.pairs, unit="m/s", positive=True)
            elif value is not None:
                object.__setattr__(self, f.name, interval("AcrossWind", f.name, value, **bounds_of(f.metadata)))
        _check_join("AcrossWind", self.segment, self.join)

    @classmethod
    def from_values(cls, values: dict[str, Any], *, section: str, context: dict[str, Any]) -> AcrossWind:
        """The kind from its checked keys, ``join <= segment / 2`` checked (named ``<section>.join``)."""
        _check_join(section, values.get("segment", 600.0), values.get("join", 60.0))
        return cls(**values)

    def check_grid(self, *, dt: float, duration: float) -> None:
        """``cutoff_frequency`` at most the Nyquist frequency ``1 / (2 dt)``; a segmented record's segments at
        least 10 steps."""
        if self.cutoff_frequency is not None:
            cutoff(self.cutoff_frequency, dt, "load.cutoff_frequency")
        if self.segmented(duration):
            SegmentLayout.of(n_samples=2, dt=dt, segment=self.segment, join=self.join)

    # ------------------------------------------------------------------ changing mean speed
    @property
    def scheduled(self) -> bool:
        """True when ``mean_speed`` is a schedule."""
        return isinstance(self.mean_speed, Schedule)

    def segmented(self, duration: float) -> bool:
        """Whether a record of ``duration`` s is generated as segments: a schedule, or longer than
        :data:`~scenarios.loads.segmented.STREAMED_ABOVE`."""
        return self.scheduled or duration > STREAMED_ABOVE

    def mean_speed_at(self, t):
        """The mean speed ``U_ref`` at ``reference_height`` at time ``t`` (s from the load's start; float or
        array), m/s: the schedule's value (the realised record takes it at each segment's centre)."""
        return value_at(self.mean_speed, t)

    def at(self, t: float) -> AcrossWind:
        """The stationary kind at time ``t`` s: ``mean_speed`` the schedule's value there."""
        return self if not self.scheduled else replace(self, mean_speed=float(self.mean_speed.at(float(t))))

    def held_samples(self, *, duration: float, dt: float) -> float:
        """All samples of a record drawn at once; a segmented one's bound
        (:attr:`~scenarios.loads.segmented.SegmentLayout.held_rows`)."""
        every = duration / dt + 1
        if not self.segmented(duration):
            return every
        lay = SegmentLayout.of(n_samples=int(round(duration / dt)) + 1, dt=dt, segment=self.segment, join=self.join)
        return float(min(every, lay.held_rows))

    def _speed(self) -> float:
        if self.scheduled:
            raise ScenarioError(f"AcrossWind.mean_speed: expected a constant speed for the stationary model "
                                f"(spectrum, shedding frequency, forces), received the schedule "
                                f"{self.mean_speed.describe('m/s')}; use at(t) for the model at time t")
        return self.mean_speed

    # ------------------------------------------------------------------ the model
    def mean_profile(self, heights) -> np.ndarray:
        """Mean wind speed ``Ubar(z)``, m/s, shape (n_z,), at heights (m) of shape (n_z,)."""
        wf = WindField(mean_speed=self._speed(), reference_height=self.reference_height,
                       profile_exponent=self.profile_exponent)
        return wf.mean_profile(heights)

    def top_speed(self, building: BuildingGeometry) -> float:
        """``U_H``: the mean speed at the top of ``building``, m/s."""
        return float(self.mean_profile([float(np.max(building.elevations))])[0])

    def shedding_frequency(self, building: BuildingGeometry) -> float:
        """Strouhal frequency ``f_s = St U_H / B``, Hz."""
        return self.strouhal * self.top_speed(building) / float(building.width)

    def rms_force(self, building: BuildingGeometry) -> np.ndarray:
        """``sigma_Fj = rho Ubar(z_j)^2 B h_j sigma_CL / 2``, N, shape (n_floors,)."""
        z = vector("building.elevations", building.elevations, unit="m")
        h = tributary_heights(building.storey_heights)
        return 0.5 * self.air_density * self.mean_profile(z) ** 2 * float(building.width) * h \
            * self.lift_coefficient

    def _normaliser(self) -> float:
        return 0.5 * (1.0 + math.erf(1.0 / self.bandwidth))

    def lift_psd(self, frequency, building: BuildingGeometry) -> np.ndarray:
        """One-sided spectrum of the lift coefficient ``G_L(f)``, 1/Hz, shape (n_f,) for ``frequency`` (Hz)."""
        f = np.asarray(frequency, dtype=float).reshape(-1)
        fs, beta = self.shedding_frequency(building), self.bandwidth
        return (self.lift_coefficient**2 / (math.sqrt(math.pi) * beta * fs * self._normaliser())
                * np.exp(-(((1.0 - f / fs) / beta) ** 2)))

    def lift_cumulative(self, frequency, building: BuildingGeometry) -> np.ndarray:
        """Variance of ``C_L`` below ``f``, ``int_0^f G_L``, dimensionless, shape (n_f,); ``f >= 0`` (Hz)."""
        f = np.asarray(frequency, dtype=float).reshape(-1)
        fs, beta = self.shedding_frequency(building), self.bandwidth
        return (self.lift_coefficient**2 * _erf_diff(1.0 / beta, (1.0 - f / fs) / beta)
                / (2.0 * self._normaliser()))

    def psd(self, frequency, building: BuildingGeometry) -> np.ndarray:
        """One-sided auto-spectra of the floor forces ``G_Fj(f)``, N^2/Hz, shape (n_f, n_floors)."""
        s = self.rms_force(building) / self.lift_coefficient
        return self.lift_psd(frequency, building)[:, None] * s[None, :] ** 2

    def coherence(self, heights) -> np.ndarray:
        """Vertical coherence ``exp(-|z_j - z_k| / L)``, shape (n_z, n_z), at heights (m) of shape (n_z,)."""
        z = vector("heights", heights, unit="m")
        return np.exp(-np.abs(z[:, None] - z[None, :]) / self.coherence_length)

    # ------------------------------------------------------------------ the load
    def generate(self, building: BuildingGeometry, *, duration: float, dt: float,
                 rng: np.random.Generator | int) -> LoadRecord:
        """Lift forces on the floors, N, shape (round(duration / dt) + 1, n_floors), zero mean.

        ``info``: ``strouhal_frequency_hz``, ``top_mean_speed_m_s``, ``rms_force_top_n``,
        ``frequency_step_hz``, ``cutoff_frequency_hz``. A scheduled record, or one over
        :data:`~scenarios.loads.segmented.STREAMED_ABOVE` s, is a
        :class:`~scenarios.loads.segmented.StreamedLoadRecord` (:meth:`_segmented`).
        """
        duration, dt, n = time_grid(duration, dt, min_steps=_MIN_STEPS)
        if self.segmented(duration):
            return self._segmented(building, n=n, dt=dt, rng=generator(rng))
        force, info = self._stationary(building, n=n, dt=dt, rng=generator(rng))
        return LoadRecord(kind=self.name, dt=dt, force=force, info=info)

    def _stationary(self, building: BuildingGeometry, *, n: int, dt: float, rng: np.random.Generator,
                    chunk_elements: int = CHUNK_ELEMENTS) -> tuple[np.ndarray, dict[str, float]]:
        """A stationary record of ``n`` samples at ``dt`` (N, shape (n, n_floors)) and its ``info``."""
        fs = self.shedding_frequency(building)
        if self.cutoff_frequency is None:
            f_cut = min(fs * (1.0 + _TAIL * self.bandwidth), 0.5 / dt)
        else:
            f_cut = cutoff(self.cutoff_frequency, dt, "load.cutoff_frequency")
        grid = frequency_grid(n_samples=n, dt=dt, cutoff=f_cut)
        cell = np.diff(self.lift_cumulative(grid.edges, building))  # (N,): variance of C_L per line
        sigma = self.rms_force(building) / self.lift_coefficient  # N per unit lift coefficient
        force = simulate(line_variance=cell[:, None] * sigma[None, :] ** 2,
                         coherence=self.coherence(building.elevations), grid=grid, n_samples=n,
                         rng=rng, what="building.elevations", chunk_elements=chunk_elements)
        top = int(np.argmax(building.elevations))
        return force, {
            "strouhal_frequency_hz": fs,
            "top_mean_speed_m_s": self.top_speed(building),
            "rms_force_top_n": float(self.rms_force(building)[top]),
            "frequency_step_hz": grid.df,
            "cutoff_frequency_hz": grid.cutoff,
        }

    def _segmented(self, building: BuildingGeometry, *, n: int, dt: float,
                   rng: np.random.Generator) -> StreamedLoadRecord:
        """The record as stationary segments at the schedule's speed at their centres (module docstring).

        ``info``: ``segment_s``, ``join_s``, per segment ``segment_start_s``, ``segment_stop_s`` (nominal
        spans), ``segment_mean_speed_m_s`` (``U_ref``), ``segment_top_mean_speed_m_s``,
        ``segment_strouhal_frequency_hz``, ``segment_rms_force_top_n``, and ``frequency_step_hz`` (the
        coarsest segment's); at a constant speed also ``strouhal_frequency_hz``, ``top_mean_speed_m_s`` and
        ``rms_force_top_n``.
        """
        lay = SegmentLayout.of(n_samples=n, dt=dt, segment=self.segment, join=self.join)
        kinds = [self.at(lay.centre_time(i)) for i in range(lay.n_segments)]
        # what a segment's draw would refuse, refused now (the segments are drawn later, by their reader)
        if self.cutoff_frequency is not None:
            cutoff(self.cutoff_frequency, dt, "load.cutoff_frequency")
        line_amplitudes(np.ones((1, building.n_floors)), self.coherence(building.elevations), np.ones(1),
                        np.random.default_rng(0), what="building.elevations")
        top = int(np.argmax(building.elevations))
        table = lay.segment_table()
        info: dict[str, Any] = {
            "segment_s": lay.segment_steps * dt, "join_s": lay.join_steps * dt,
            "segment_start_s": tuple(a for a, _b, _c in table), "segment_stop_s": tuple(b for _a, b, _c in table),
            "segment_mean_speed_m_s": tuple(k.mean_speed for k in kinds),
            "segment_top_mean_speed_m_s": tuple(k.top_speed(building) for k in kinds),
            "segment_strouhal_frequency_hz": tuple(k.shedding_frequency(building) for k in kinds),
            "segment_rms_force_top_n": tuple(float(k.rms_force(building)[top]) for k in kinds),
            "frequency_step_hz": max(1.0 / (scipy.fft.next_fast_len(b - a, real=False) * dt)
                                     for a, b in (lay.drawn(i) for i in range(lay.n_segments))),
        }
        if not self.scheduled:
            info.update(strouhal_frequency_hz=info["segment_strouhal_frequency_hz"][0],
                        top_mean_speed_m_s=info["segment_top_mean_speed_m_s"][0],
                        rms_force_top_n=info["segment_rms_force_top_n"][0])

        def draw(i: int, seg_rng: np.random.Generator) -> np.ndarray:
            a, b = lay.drawn(i)
            return kinds[i]._stationary(building, n=b - a, dt=dt, rng=seg_rng,
                                        chunk_elements=SEGMENT_CHUNK_ELEMENTS)[0]

        return StreamedLoadRecord(kind=self.name, layout=lay, draw=draw, children=spawned_seeds(rng, lay.n_segments),
                                  n_columns=building.n_floors, info=info)

    def describe(self) -> str:
        if self.scheduled:
            return (f"across_wind: schedule {self.mean_speed.describe('m/s')} at {self.reference_height:g} m "
                    f"(time from the load's start, warm-up included; stationary segments of {self.segment:g} s at "
                    f"the speed of their centres, equal-power joins over {self.join:g} s; alpha "
                    f"{self.profile_exponent:g}), Vickery-Clark lift spectrum at St {self.strouhal:g} U_H / B, "
                    f"bandwidth {self.bandwidth:g}, RMS C_L {self.lift_coefficient:g}, coherence "
                    f"exp(-dz / {self.coherence_length:g} m)")
        return (f"across_wind: {self.mean_speed:g} m/s at {self.reference_height:g} m (alpha "
                f"{self.profile_exponent:g}), Vickery-Clark lift spectrum at St {self.strouhal:g} U_H / B, "
                f"bandwidth {self.bandwidth:g}, RMS C_L {self.lift_coefficient:g}, coherence "
                f"exp(-dz / {self.coherence_length:g} m)")
