"""Independent Gaussian white noise at the floors: the paper's forcing of the 76-storey benchmark.

The paper (section "A practical example: control of 76 DOF slender structure") forces the building and its
semi-active TMD with Brownian motions at the floors,

    M X'' + C X' + K X = G dB/dt,      G = diag(sigma_1, ..., sigma_76, 0),

with independent standard Brownian motions ``B_i`` and a diagonal force intensity ``G`` (no noise on the
TMD's own row). ``sigma_i`` is a diffusion coefficient: ``sigma_i dB_i`` is an impulse, N s, with variance
``sigma_i^2 dt``, so ``sigma_i`` has the unit N s^(1/2) = N/sqrt(Hz).

Intensity keys (exactly one):

* ``intensity`` (primary), ``sigma_i`` in N/sqrt(Hz): one value for every floor or one per floor. It is
  independent of the step. The force ``sigma_i dB_i/dt`` is white with two-sided PSD ``sigma_i^2`` N^2/Hz
  (``sigma_i^2 / (2 pi)`` per rad/s) and one-sided PSD ``G0_i = 2 sigma_i^2`` N^2/Hz.
* ``std``, N: the standard deviation of the floor force at the scenario step ``dt``; converted to
  ``sigma_i = std_i sqrt(dt)``.

Discretisation: the force is held constant over each step (the stepper's zero-order hold),
``F_i(t_k) = sigma_i dB_i,k / dt`` with ``dB_i,k ~ N(0, dt)`` independent, so each step's impulse
``F_i dt`` is exactly the Brownian increment ``sigma_i dB_i,k`` and a ZOH step is the paper's
Euler-Maruyama step in the force. The sampled force then has

    std_i = sigma_i / sqrt(dt) = sqrt(G0_i / (2 dt)),

and a flat one-sided PSD ``G0_i`` from 0 to the Nyquist frequency ``1 / (2 dt)``.

Optional band limit ``cutoff`` (Hz, below Nyquist). Argument for it: white noise at the floors has a white
part in the absolute floor accelerations (``M^-1 F`` has variance ``sigma^2 / (m^2 dt)``), so acceleration
criteria of a white-noise run grow like ``dt^-1/2`` and mean nothing unless the step is stated. With a
cutoff the Fourier coefficients above ``cutoff`` are set to zero (an ideal low-pass applied with one FFT
over a draw of the next fast FFT length ``>= n_steps``, of which the first ``n_steps`` samples are kept: a
window of a stationary periodic process, so there is no filter transient);
the PSD below the cutoff keeps the level ``G0_i`` and the variance becomes ``G0_i cutoff``. Then results
converge as ``dt -> 0``. Without ``cutoff`` (the default) the record is the paper's white noise at the step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import scipy.fft

from ..errors import ScenarioError
from ..registry import key
from .base import BuildingGeometry, LoadKind, LoadRecord, register
from .keys import STANDARD_GRAVITY, checked, generator, grid, one_of, parse_numbers

__all__ = ["WhiteNoise", "STANDARD_GRAVITY"]


# ------------------------------------------------------------------------------------ the kind
@register
@dataclass(frozen=True, kw_only=True)
class WhiteNoise(LoadKind):
    """Independent zero-mean Gaussian white-noise forces at the floors (see the module docstring).

    Parameters
    ----------
    intensity : float or tuple of float, optional
        Diffusion coefficient ``sigma_i`` of each floor's force, N/sqrt(Hz) (= N s^(1/2)): one value for all
        floors or one per floor (floor 1 first). One-sided PSD ``2 sigma_i^2`` N^2/Hz.
    std : float or tuple of float, optional
        Standard deviation of each floor's force at the scenario step, N (exactly one of ``intensity`` and
        ``std``).
    cutoff : float, optional
        Band limit, Hz: Fourier coefficients above it are removed (ideal low-pass, same PSD level below).

    Raises
    ------
    ScenarioError
        If neither or both of ``intensity`` and ``std`` are given, or a value is not a positive number.
    """

    name: ClassVar[str] = "white_noise"
    seismic: ClassVar[bool] = False

    intensity: float | tuple[float, ...] | None = key(None, unit="N/sqrt(Hz)", parse=parse_numbers,
                                                      doc="diffusion coefficient per floor (one, or one per floor)")
    std: float | tuple[float, ...] | None = key(None, unit="N", parse=parse_numbers,
                                                doc="force std at the step (instead of intensity)")
    cutoff: float | None = key(None, unit="Hz", positive=True, doc="band limit (ideal low-pass), below Nyquist")

    def __post_init__(self) -> None:
        table = {k: getattr(self, k) for k in ("intensity", "std") if getattr(self, k) is not None}
        name = one_of("load", table, ("intensity", "std"), required=True)
        unit = "N/sqrt(Hz)" if name == "intensity" else "N"
        object.__setattr__(self, name, parse_numbers(f"load.{name}", table[name], {"unit": unit}))
        if self.cutoff is not None:
            object.__setattr__(self, "cutoff", checked("load", "cutoff", self.cutoff, unit="Hz"))

    @classmethod
    def check_given(cls, table: dict[str, Any], *, section: str) -> None:
        one_of(section, table, ("intensity", "std"), required=True)

    def sigma(self, n_floors: int, dt: float) -> np.ndarray:
        """Diffusion coefficient per floor, N/sqrt(Hz), shape (n_floors,), at the step ``dt`` (s)."""
        name = "intensity" if self.intensity is not None else "std"
        values = np.asarray(getattr(self, name), dtype=float)
        if values.shape[0] not in (1, n_floors):
            raise ScenarioError(
                f"load.{name}: expected one value or {n_floors} (one per floor), got {values.shape[0]} values"
            )
        values = np.broadcast_to(values, (n_floors,))
        return values * math.sqrt(dt) if name == "std" else values.copy()

    def check_grid(self, *, dt: float, duration: float) -> None:
        """``cutoff`` below the Nyquist frequency ``1 / (2 dt)``."""
        nyquist = 0.5 / dt
        if self.cutoff is not None and self.cutoff >= nyquist:
            raise ScenarioError(f"load.cutoff: expected a band limit below the Nyquist frequency {nyquist:g} Hz of "
                                f"dt = {dt:g} s, got {self.cutoff:g} Hz")

    def generate(self, building: BuildingGeometry, *, duration: float, dt: float,
                 rng: np.random.Generator) -> LoadRecord:
        """Floor forces ``(n_steps, n_floors)``, N, on ``t_k = k dt`` (see the module docstring).

        Raises
        ------
        ScenarioError
            If the intensity list does not match the floor count, or ``cutoff`` is not below Nyquist.
        """
        n = grid(duration, dt)
        gen = generator(rng)
        nf = building.n_floors
        sigma = self.sigma(nf, dt)
        self.check_grid(dt=dt, duration=duration)
        n_draw = n if self.cutoff is None else scipy.fft.next_fast_len(n, real=True)
        force = gen.standard_normal((n_draw, nf))
        force *= sigma / math.sqrt(dt)
        if self.cutoff is not None:
            spec = scipy.fft.rfft(force, axis=0)
            spec[scipy.fft.rfftfreq(n_draw, dt) > self.cutoff] = 0.0
            force = scipy.fft.irfft(spec, n_draw, axis=0)[:n]
        info = {
            "intensity_n_per_sqrt_hz": sigma.tolist(),
            "one_sided_psd_n2_per_hz": (2.0 * sigma**2).tolist(),
            "std_n": np.sqrt(np.mean(force**2, axis=0)).tolist(),
            "cutoff_hz": self.cutoff,
        }
        return LoadRecord(kind=self.name, dt=float(dt), force=force, info=info)

    def describe(self) -> str:
        name = "intensity" if self.intensity is not None else "std"
        vals = getattr(self, name)
        unit = "N/sqrt(Hz)" if name == "intensity" else "N at the step"
        level = f"{vals[0]:.4g} {unit} at every floor" if len(vals) == 1 else (
            f"{min(vals):.4g}..{max(vals):.4g} {unit} over {len(vals)} floors")
        band = "no band limit" if self.cutoff is None else f"low-passed at {self.cutoff:g} Hz"
        return f"white noise at the floors: {name} {level}, {band}"
