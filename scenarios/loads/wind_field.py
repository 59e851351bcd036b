"""Stationary along-wind turbulence and its drag on the floors of a tall building (the field of ``along_wind``).

The along-wind speed at height ``z`` is ``U(z, t) = Ubar(z) + u(z, t)``, with

* **mean profile** (power law): ``Ubar(z) = U_ref (z / z_ref)^alpha``;
* **turbulence**: a zero-mean stationary Gaussian field ``u`` with one-sided auto-spectrum ``G(f, z)``
  (m^2/s^2 per Hz, ``int_0^inf G df = sigma_u^2``) and the real Davenport coherence between two heights

      gamma(f, z_j, z_k) = exp(-C_z f |z_j - z_k| / Ubar_jk),   Ubar_jk = (Ubar(z_j) + Ubar(z_k)) / 2,

  so the cross-spectrum is ``G_jk = sqrt(G_j G_k) gamma_jk``. The two-sided spectrum in circular frequency
  is ``S(omega) = G(omega / 2 pi) / (4 pi)`` (per rad/s, on ``-inf < omega < inf``), so that
  ``int_{-inf}^{inf} S d omega = int_0^inf G df``.

Spectra (``f`` in Hz, friction velocity ``u*``, both integrate to ``sigma_u^2 = 6 u*^2`` exactly):

* ``"kaimal"`` (Kaimal et al. 1972, in the form of Simiu & Scanlan, *Wind Effects on Structures*):
  ``f G(f, z) / u*^2 = 200 x / (1 + 50 x)^(5/3)``, ``x = f z / Ubar(z)``;
* ``"davenport"`` (Davenport 1961): ``f G(f) / u*^2 = 4 x^2 / (1 + x^2)^(4/3)``, ``x = 1200 f / Ubar(10 m)``
  (height-independent).

The turbulence is specified by its intensity at the reference height, ``sigma_u = I_ref U_ref``, and
``u* = sigma_u / sqrt(6)`` is constant with height (the surface-layer assumption of both spectra), so the
intensity falls with height as ``I(z) = I_ref (z / z_ref)^(-alpha)``. The defaults (``alpha = 0.25``,
``I_ref = 0.30`` at ``z_ref = 10 m``) are the mean-hourly exponent and the 10 m turbulence intensity of
ASCE 7 exposure B (urban and suburban terrain; the terrain exposure constants ``alpha-bar = 1/4.0``,
``c = 0.30`` of ASCE 7-10 Table 26.9-1, recalled, not checked against the standard here); the coherence
decay ``C_z = 10`` is Davenport's value, used in Deodatis (1996)'s wind example.

Loads (quasi-steady drag on the windward face of width ``B`` and tributary height ``h_i``):
``F_i = 0.5 rho C_D B h_i (Ubar_i + u_i) |Ubar_i + u_i|``, or linearised
``F_i = 0.5 rho C_D B h_i (Ubar_i^2 + 2 Ubar_i u_i)``. ``C_D = 1.3`` is the windward plus leeward wall
pressure coefficient of a square prism (0.8 + 0.5).

Simulation: the spectral representation of :mod:`scenarios.loads.spectral` with random (Gaussian)
amplitudes on lines ``(l + 1/2) df`` spaced ``df = 1 / (n_fft dt) <= 1 / T`` by the record length ``T``:

    u_j(t) = Re sum_l sqrt(2 P_jl) sum_{m <= j} L_jm(f_l) xi_ml exp(2 pi i f_l t),

where ``P_jl`` is the exact integral of ``G_j`` over the cell ``[l df, (l + 1) df]``
(:meth:`WindField.cumulative_variance`, closed forms for both spectra, so the expected variance of every
point in every band of whole cells is the target's, and the cell ``[0, df]`` gets the spectrum's finite
low-frequency power exactly), ``L(f_l)`` the Cholesky factor of the coherence at the line (one per line)
and ``xi`` independent standard complex Gaussians. Each record is a window of an exactly Gaussian field
whose lines the record resolves: its Welch spectra and coherences scatter and are biased as those of a
record of a Gaussian process (Carter, Knapp & Nuttall 1973); see :mod:`scenarios.loads.spectral`.

Implementation notes:

* Only lines up to the cutoff (default 10 Hz, above the benchmark's first five modes, 0.16-6.4 Hz) are
  generated. Above 10 Hz the Kaimal spectrum holds ``(1 + 500 z / Ubar)^(-2/3)`` of the variance: 2.1 % at
  10 m (``Ubar`` 15 m/s), 0.4 % at 306 m (35 m/s).
* Variance below ``df`` (about 1 / T): the lowest line carries the power of ``[0, df]``, a slow
  oscillation of period ``2 / df``; a record of length ``T`` sees it as a slow drift. Over a record of one
  hour or less the Kaimal roof spectrum has 10-15 % of its variance below ``1 / T``: that is how real
  records behave (the hourly mean absorbs it), so the variance *about the record's own mean* is less than
  ``sigma_u^2`` by that part.
* Cost: lines within 5 % of a frequency share one Cholesky factor of the coherence (``_GROUP_WIDTH``), and
  one inverse FFT per point; the times are in ``docs/decisions.md`` ("scenarios: loads").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as _dc_field
from typing import Literal

import numpy as np

from ..errors import ScenarioError
from ..registry import key, key_fields
from .keys import bounds_of, cutoff, generator, interval, vector
from .spectral import frequency_grid, simulate

__all__ = [
    "SPECTRA",
    "WindField",
    "WindLoads",
    "along_wind_loads",
    "benchmark76_loads",
    "simulate_wind_loads",
    "tributary_heights",
    "AX_TIME",
    "AX_POINT",
]

#: Names of the turbulence spectra of :class:`WindField`.
SPECTRA = ("kaimal", "davenport")
#: Axis of time and axis of the points (floors) in ``WindLoads.speed`` and ``WindLoads.force``.
AX_TIME = 0
AX_POINT = 1

_MIN_STEPS = 10
#: Lines within 5 % of a frequency share one Cholesky factor of the coherence (error <= 0.009, see
#: scenarios.loads.spectral.line_amplitudes): 9,000 lines to 10 Hz at df = 1/900 Hz need about 200 factors.
_GROUP_WIDTH = 0.05



@dataclass(frozen=True)
class WindField:
    """Wind climate at the site: mean profile, turbulence spectrum, coherence and drag (SI units).

    Parameters
    ----------
    mean_speed : float
        Mean (hourly) wind speed ``U_ref`` at ``reference_height``, m/s.
    reference_height : float
        Height ``z_ref`` of ``mean_speed`` and ``turbulence_intensity``, m (default 10).
    profile_exponent : float
        Power-law exponent ``alpha`` of ``Ubar(z) = U_ref (z / z_ref)^alpha``, in [0, 1) (default 0.25,
        ASCE 7 exposure B, mean hourly).
    turbulence_intensity : float
        ``sigma_u / U_ref`` at the reference height, in (0, 1) (default 0.30, ASCE 7 exposure B at 10 m).
        ``sigma_u`` is the same at every height.
    spectrum : {"kaimal", "davenport"}
        One-sided along-wind spectrum (formulas in the module docstring).
    coherence_decay : float
        Davenport decay coefficient ``C_z`` of ``exp(-C_z f |dz| / Ubar_jk)``, dimensionless (default 10).
    air_density : float
        ``rho``, kg/m^3 (default 1.225).
    drag_coefficient : float
        Along-wind drag coefficient ``C_D`` of the section, dimensionless (default 1.3).
    width : float
        Building width ``B`` normal to the wind, m (default 42, the benchmark).

    Raises
    ------
    ScenarioError
        A field is not finite, out of range, or ``spectrum`` is not one of :data:`SPECTRA`.
    """

    mean_speed: float = key(unit="m/s", positive=True, required=" (mean wind speed at the reference height, m/s)",
                            doc="U_ref at reference_height")
    reference_height: float = key(10.0, unit="m", positive=True)
    profile_exponent: float = key(0.25, minimum=0.0, below=1.0, doc="power-law exponent alpha")
    turbulence_intensity: float = key(0.30, positive=True, below=1.0, doc="sigma_u / U_ref at reference_height")
    spectrum: Literal["kaimal", "davenport"] = key("kaimal", choices=("kaimal", "davenport"))
    coherence_decay: float = key(10.0, positive=True, doc="Davenport C_z")
    air_density: float = key(1.225, unit="kg/m^3", positive=True)
    drag_coefficient: float = key(1.3, positive=True, doc="C_D")
    width: float = key(42.0, unit="m", positive=True, doc="face width (default: the building's)")

    def __post_init__(self) -> None:
        own = "WindField"
        for f in key_fields(WindField):
            if f.name != "spectrum":
                object.__setattr__(self, f.name, interval(own, f.name, getattr(self, f.name), **bounds_of(f.metadata)))
        if not isinstance(self.spectrum, str) or self.spectrum not in SPECTRA:
            raise ScenarioError(f"{own}.spectrum: expected one of {SPECTRA}, received {self.spectrum!r}")

    # ------------------------------------------------------------------ derived scalars
    @property
    def sigma_u(self) -> float:
        """Standard deviation of the along-wind turbulence, m/s (``I_ref U_ref``, every height)."""
        return self.turbulence_intensity * self.mean_speed

    @property
    def friction_velocity(self) -> float:
        """``u* = sigma_u / sqrt(6)``, m/s."""
        return self.sigma_u / math.sqrt(6.0)

    # ------------------------------------------------------------------ profiles and spectra
    def mean_profile(self, heights) -> np.ndarray:
        """Mean wind speed ``Ubar(z)``, m/s, shape (n_z,), for heights (m) of shape (n_z,)."""
        z = vector("heights", heights, unit="m")
        return self.mean_speed * (z / self.reference_height) ** self.profile_exponent

    def psd(self, frequency, heights) -> np.ndarray:
        """One-sided auto-spectrum ``G(f, z)`` of the turbulence, m^2/s^2 per Hz.

        Parameters
        ----------
        frequency : array_like, shape (n_f,)
            Frequencies, Hz (positive).
        heights : array_like, shape (n_z,)
            Heights, m.

        Returns
        -------
        ndarray, shape (n_f, n_z)
        """
        f = vector("frequency", frequency, unit="Hz")[:, None]
        ustar2 = self.friction_velocity**2
        if self.spectrum == "kaimal":
            z = vector("heights", heights, unit="m")
            scale = z / self.mean_profile(z)  # z / Ubar(z), s
            return ustar2 * 200.0 * scale / (1.0 + 50.0 * f * scale) ** (5.0 / 3.0)
        n_z = vector("heights", heights, unit="m").size
        u10 = self.mean_speed * (10.0 / self.reference_height) ** self.profile_exponent
        x = 1200.0 * f / u10
        g = ustar2 * 4.0 * x**2 / (f * (1.0 + x**2) ** (4.0 / 3.0))
        return np.broadcast_to(g, (g.shape[0], n_z)).copy()

    def cumulative_variance(self, frequency, heights) -> np.ndarray:
        """Variance of the turbulence below ``f``, ``int_0^f G df'``, m^2/s^2, shape (n_f, n_z).

        Closed forms: ``6 u*^2 (1 - (1 + 50 f z / Ubar)^(-2/3))`` (Kaimal) and
        ``6 u*^2 (1 - (1 + x^2)^(-1/3))`` with ``x = 1200 f / Ubar(10 m)`` (Davenport); both tend to
        ``sigma_u^2``. ``frequency`` (Hz, shape (n_f,)) may include 0.
        """
        f = np.array(frequency, dtype=float).reshape(-1)
        if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f < 0):
            raise ScenarioError(f"frequency: expected finite non-negative values (Hz), received {frequency!r}")
        z = vector("heights", heights, unit="m")
        total = 6.0 * self.friction_velocity**2
        if self.spectrum == "kaimal":
            scale = z / self.mean_profile(z)
            return total * (1.0 - (1.0 + 50.0 * f[:, None] * scale) ** (-2.0 / 3.0))
        u10 = self.mean_speed * (10.0 / self.reference_height) ** self.profile_exponent
        x = 1200.0 * f[:, None] / u10
        return np.broadcast_to(total * (1.0 - (1.0 + x**2) ** (-1.0 / 3.0)), (f.size, z.size)).copy()

    def two_sided_psd(self, omega, heights) -> np.ndarray:
        """Two-sided spectrum ``S(omega) = G(|omega| / 2 pi) / (4 pi)``, m^2/s^2 per rad/s, shape (n_w, n_z).

        ``omega`` (rad/s, shape (n_w,), non-zero) may be negative.
        """
        w = np.abs(np.asarray(omega, dtype=float).reshape(-1))
        return self.psd(w / (2.0 * np.pi), heights) / (4.0 * np.pi)

    def coherence(self, frequency, heights) -> np.ndarray:
        """Davenport coherence ``exp(-C_z f |z_j - z_k| / Ubar_jk)``, shape (n_f, n_z, n_z), dimensionless.

        ``frequency`` (Hz, shape (n_f,)) must be positive; ``Ubar_jk`` is the mean of the two mean speeds.
        """
        f = vector("frequency", frequency, unit="Hz")
        z = vector("heights", heights, unit="m")
        ub = self.mean_profile(z)
        a = self.coherence_decay * np.abs(z[:, None] - z[None, :]) / (0.5 * (ub[:, None] + ub[None, :]))
        return np.exp(-f[:, None, None] * a[None, :, :])

    def cross_psd(self, frequency, heights) -> np.ndarray:
        """One-sided cross-spectral matrix ``sqrt(G_j G_k) gamma_jk``, m^2/s^2 per Hz, shape (n_f, n_z, n_z)."""
        g = np.sqrt(self.psd(frequency, heights))
        return g[:, :, None] * g[:, None, :] * self.coherence(frequency, heights)



# --------------------------------------------------------------------------- the result
@dataclass(frozen=True, eq=False)
class WindLoads:
    """Simulated along-wind speeds and floor forces; every array is read-only.

    Attributes
    ----------
    t : ndarray, shape (n_steps,)
        Time, s, from 0 at step ``dt``.
    speed : ndarray, shape (n_steps, n_points)
        Total along-wind speed ``Ubar_i + u_i(t)``, m/s.
    force : ndarray, shape (n_steps, n_points)
        Along-wind drag force on each point's tributary area, N.
    mean_speed : ndarray, shape (n_points,)
        ``Ubar_i``, m/s.
    heights, tributary_heights : ndarray, shape (n_points,)
        Heights of the points and the tributary heights of their loaded areas, m.
    field : WindField
        The wind field simulated.
    dt : float
        Time step, s.
    cutoff_frequency : float
        Highest simulated frequency, Hz.
    frequency_step : float
        Spacing ``df`` of the field's lines, Hz (at most ``1 / (n_steps dt)``).
    period : float
        Period ``2 / df`` of the simulated field, s (at least twice the record).
    linearised : bool
        Whether ``force`` is the linearised drag.
    """

    t: np.ndarray
    speed: np.ndarray
    force: np.ndarray
    mean_speed: np.ndarray
    heights: np.ndarray
    tributary_heights: np.ndarray
    field: WindField
    dt: float
    cutoff_frequency: float
    frequency_step: float
    period: float
    linearised: bool
    units: dict[str, str] = _dc_field(
        default_factory=lambda: {"t": "s", "speed": "m/s", "force": "N", "mean_speed": "m/s",
                                 "heights": "m", "tributary_heights": "m"})

    def __post_init__(self) -> None:
        for name in ("t", "speed", "force", "mean_speed", "heights", "tributary_heights"):
            getattr(self, name).setflags(write=False)

    @property
    def n_steps(self) -> int:
        return self.t.shape[0]

    @property
    def n_points(self) -> int:
        return self.speed.shape[AX_POINT]

    @property
    def fluctuation(self) -> np.ndarray:
        """Turbulence ``u_i(t) = speed - mean_speed``, m/s, shape (n_steps, n_points)."""
        return self.speed - self.mean_speed

    @property
    def mean_force(self) -> np.ndarray:
        """Drag of the mean wind ``0.5 rho C_D B h_i Ubar_i^2``, N, shape (n_points,)."""
        return _drag_factor(self.field, self.tributary_heights) * self.mean_speed**2


def _drag_factor(wf: WindField, trib: np.ndarray) -> np.ndarray:
    return 0.5 * wf.air_density * wf.drag_coefficient * wf.width * trib



# --------------------------------------------------------------------------- synthesis
def simulate_wind_loads(field: WindField, z: np.ndarray, trib: np.ndarray, *, n_steps: int, dt: float, f_cut: float,
                frequency_step: float | None, rng: np.random.Generator, linearised: bool) -> WindLoads:
    """The field and its drag on validated arguments: heights ``z`` and tributary heights ``trib`` (m, shape
    (n_points,)), ``n_steps`` samples at ``k dt`` (s), lines up to ``f_cut`` (Hz); as :func:`along_wind_loads`."""
    grid = frequency_grid(n_samples=n_steps, dt=dt, cutoff=f_cut, frequency_step=frequency_step)
    # variance of each point in each cell [l df, (l + 1) df], shape (N, n): exact integrals of the spectrum
    cell = np.diff(field.cumulative_variance(grid.edges, z), axis=0)
    u = simulate(line_variance=cell, coherence=lambda f: field.coherence(f, z), grid=grid, n_samples=n_steps,
                 rng=rng, group_width=_GROUP_WIDTH, what="heights")
    ubar = field.mean_profile(z)
    force = (ubar**2 + 2.0 * ubar * u) if linearised else None
    speed = u
    speed += ubar  # in place (55 MB for the benchmark); the turbulence is WindLoads.fluctuation
    if force is None:
        force = speed * np.abs(speed)
    force *= _drag_factor(field, trib)
    return WindLoads(
        t=np.arange(n_steps) * dt, speed=speed, force=force, mean_speed=np.array(ubar),
        heights=z, tributary_heights=trib, field=field, dt=dt, cutoff_frequency=grid.cutoff,
        frequency_step=grid.df, period=grid.period, linearised=linearised,
    )


def along_wind_loads(
    field: WindField,
    *,
    heights,
    tributary_heights,
    duration: float,
    dt: float,
    rng: np.random.Generator | int,
    cutoff_frequency: float | None = None,
    frequency_step: float | None = None,
    linearised: bool = False,
) -> WindLoads:
    """Simulate stationary along-wind speeds and drag forces at ``n_points`` heights.

    Parameters
    ----------
    field : WindField
        Wind climate and drag data.
    heights : array_like, shape (n_points,)
        Heights of the loaded points (floors), m; positive and distinct.
    tributary_heights : array_like, shape (n_points,)
        Height of the facade strip loaded at each point, m (see :func:`tributary_heights`).
    duration : float
        Length of the record, s; ``n_steps = floor(duration / dt)`` samples at ``t = 0, dt, ...``
        (at least 10).
    dt : float
        Time step, s.
    rng : numpy.random.Generator or int
        Source of the random amplitudes (an int is a seed for ``numpy.random.default_rng``).

    Other Parameters
    ----------------
    cutoff_frequency : float, optional
        Highest simulated frequency, Hz; default ``min(10 Hz, 1 / (2 dt))``; at most the Nyquist
        frequency ``1 / (2 dt)``. The lines cover ``[0, floor(cutoff / df) df]``.
    frequency_step : float, optional
        Largest line spacing ``df``, Hz, at most ``1 / (n_steps dt)`` (the default): the spacing used is
        ``1 / (n_fft dt)`` for a fast FFT length ``n_fft >= n_steps`` (``WindLoads.frequency_step``).
    linearised : bool
        Linearised drag ``0.5 rho C_D B h (Ubar^2 + 2 Ubar u)`` instead of
        ``0.5 rho C_D B h (Ubar + u) |Ubar + u|``.

    Returns
    -------
    WindLoads
        ``t`` (n_steps,), ``speed`` and ``force`` (n_steps, n_points), never squeezed.

    Raises
    ------
    ScenarioError
        A bad argument (the message names it, what was expected and what was received).

    Notes
    -----
    Cost: one Cholesky factor of the ``n_points x n_points`` coherence per line up to the cutoff
    (``cutoff / df``, about ``cutoff * duration`` lines) and one inverse FFT of length ``>= n_steps`` per
    point (``bench/bench_loads_wind.py`` times it).

    Examples
    --------
    >>> import numpy as np
    >>> wf = WindField(mean_speed=15.0)
    >>> loads = along_wind_loads(wf, heights=[50.0, 100.0], tributary_heights=[4.0, 4.0],
    ...                          duration=60.0, dt=0.1, rng=1)
    >>> loads.speed.shape, loads.force.shape
    ((600, 2), (600, 2))
    """
    if not isinstance(field, WindField):
        raise ScenarioError(f"field: expected a WindField, received {type(field).__name__}")
    z = vector("heights", heights, unit="m")
    if np.unique(z).size != z.size:
        raise ScenarioError(f"heights: expected distinct heights, received {z.size - np.unique(z).size} "
                            "repeated")
    trib = vector("tributary_heights", tributary_heights, unit="m", length=z.size)
    dt = interval("", "dt", dt, unit="s")
    duration = interval("", "duration", duration, unit="s")
    n_steps = int(math.floor(duration / dt * (1.0 + 1e-12)))
    if n_steps < _MIN_STEPS:
        raise ScenarioError(f"duration: expected at least {_MIN_STEPS} time steps ({_MIN_STEPS * dt:g} s "
                            f"at dt = {dt:g} s), received {duration!r} s")
    f_cut = cutoff(cutoff_frequency, dt, "cutoff_frequency")
    if frequency_step is not None:
        frequency_step = interval("", "frequency_step", frequency_step, unit="Hz")
    if not isinstance(linearised, bool):
        raise ScenarioError(f"linearised: expected a bool, received {linearised!r}")
    return simulate_wind_loads(field, z, trib, n_steps=n_steps, dt=dt, f_cut=f_cut, frequency_step=frequency_step,
                       rng=generator(rng), linearised=linearised)



# --------------------------------------------------------------------------- the benchmark building
def tributary_heights(storey_heights) -> np.ndarray:
    """Tributary height of each floor, m: half the storey below plus half the storey above (the roof: half
    its storey).

    Parameters
    ----------
    storey_heights : array_like, shape (n_floors,)
        Height of the storey below each floor, m, from the ground up.

    Returns
    -------
    ndarray, shape (n_floors,)
    """
    s = vector("storey_heights", storey_heights, unit="m")
    above = np.concatenate([s[1:], [0.0]])
    return 0.5 * (s + above)


def benchmark76_loads(field: WindField, **options) -> WindLoads:
    """Along-wind loads on the 76 floors of the benchmark building (heights from
    ``structures.benchmark76.floor_table()``, floor 1 first); ``options`` (``duration``, ``dt``, ``rng``,
    ``cutoff_frequency``, ``frequency_step``, ``linearised``) as :func:`along_wind_loads`.

    ``field.width`` should be the benchmark's 42 m (the default).
    """
    from structures.benchmark76 import floor_table

    table = floor_table()
    return along_wind_loads(field, heights=table["elevation"],
                            tributary_heights=tributary_heights(table["storey_height"]), **options)
