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
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import scipy.special as sp

from ..registry import key, key_fields
from .base import BuildingGeometry, LoadKind, LoadRecord, register, time_grid
from .keys import bounds_of, cutoff, generator, interval, vector
from .spectral import frequency_grid, simulate
from .wind_field import WindField, tributary_heights

__all__ = ["AcrossWind"]

_MIN_STEPS = 10
_TAIL = 8.0  # default cutoff f_s (1 + _TAIL beta)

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
    mean_speed : float
        Mean wind speed ``U_ref`` at ``reference_height``, m/s (default 26.8: shedding at 0.94 f1 of the
        benchmark).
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

    Raises
    ------
    ScenarioError
        A field is not finite or out of range (the message names it, the range and the value).
    """

    name: ClassVar[str] = "across_wind"
    key_style: ClassVar[str] = "interval"

    mean_speed: float = key(26.8, unit="m/s", positive=True, doc="U_ref at reference_height")
    reference_height: float = key(10.0, unit="m", positive=True)
    profile_exponent: float = key(0.25, minimum=0.0, below=1.0, doc="power-law exponent alpha")
    strouhal: float = key(0.10, positive=True, below=1.0, doc="f_s = St U_H / B")
    bandwidth: float = key(0.2, positive=True, doc="relative bandwidth beta of the lift spectrum")
    lift_coefficient: float = key(0.12, positive=True, doc="RMS lift coefficient sigma_CL")
    coherence_length: float = key(100.0, unit="m", positive=True, doc="L of exp(-|dz| / L)")
    air_density: float = key(1.225, unit="kg/m^3", positive=True)
    cutoff_frequency: float | None = key(None, unit="Hz", positive=True,
                                         doc="highest simulated frequency (default min(f_s (1 + 8 beta), Nyquist))")

    def __post_init__(self) -> None:
        for f in key_fields(type(self)):
            value = getattr(self, f.name)
            if value is not None:
                object.__setattr__(self, f.name, interval("AcrossWind", f.name, value, **bounds_of(f.metadata)))

    def check_grid(self, *, dt: float, duration: float) -> None:
        """``cutoff_frequency`` at most the Nyquist frequency ``1 / (2 dt)``."""
        if self.cutoff_frequency is not None:
            cutoff(self.cutoff_frequency, dt, "load.cutoff_frequency")

    # ------------------------------------------------------------------ the model
    def mean_profile(self, heights) -> np.ndarray:
        """Mean wind speed ``Ubar(z)``, m/s, shape (n_z,), at heights (m) of shape (n_z,)."""
        wf = WindField(mean_speed=self.mean_speed, reference_height=self.reference_height,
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
        ``frequency_step_hz``, ``cutoff_frequency_hz``.
        """
        duration, dt, n = time_grid(duration, dt, min_steps=_MIN_STEPS)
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
                         rng=generator(rng), what="building.elevations")
        top = int(np.argmax(building.elevations))
        return LoadRecord(kind=self.name, dt=dt, force=force, info={
            "strouhal_frequency_hz": fs,
            "top_mean_speed_m_s": self.top_speed(building),
            "rms_force_top_n": float(self.rms_force(building)[top]),
            "frequency_step_hz": grid.df,
            "cutoff_frequency_hz": grid.cutoff,
        })

    def describe(self) -> str:
        return (f"across_wind: {self.mean_speed:g} m/s at {self.reference_height:g} m (alpha "
                f"{self.profile_exponent:g}), Vickery-Clark lift spectrum at St {self.strouhal:g} U_H / B, "
                f"bandwidth {self.bandwidth:g}, RMS C_L {self.lift_coefficient:g}, coherence "
                f"exp(-dz / {self.coherence_length:g} m)")
