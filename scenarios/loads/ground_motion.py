"""Synthetic earthquake ground accelerations: Kanai-Tajimi and Clough-Penzien filtered white noise.

Filters (bedrock white-noise acceleration ``w`` with two-sided PSD ``S0``, m^2 s^-3 per rad/s, i.e.
``E[w(t) w(t + tau)] = 2 pi S0 delta(tau)``):

* **Kanai-Tajimi** (Kanai 1957; Tajimi 1960): the soil layer as a linear oscillator on the bedrock,
  ``x_g'' + 2 zeta_g omega_g x_g' + omega_g^2 x_g = -w``; the surface acceleration is the layer's absolute
  acceleration ``a_KT = x_g'' + w = -(2 zeta_g omega_g x_g' + omega_g^2 x_g)``, with PSD

      S_KT(omega) = S0 (omega_g^4 + 4 zeta_g^2 omega_g^2 omega^2)
                    / ((omega_g^2 - omega^2)^2 + 4 zeta_g^2 omega_g^2 omega^2).

* **Clough-Penzien** (Clough & Penzien, *Dynamics of Structures*, 1975): a second, high-pass oscillator
  ``x_f'' + 2 zeta_f omega_f x_f' + omega_f^2 x_f = a_KT`` whose acceleration ``a_CP = x_f''`` is the ground
  acceleration; it removes the KT spectrum's non-zero value at omega = 0 (which gives unbounded ground
  velocity and displacement variances):

      S_CP(omega) = S_KT(omega) omega^4 / ((omega_f^2 - omega^2)^2 + 4 zeta_f^2 omega_f^2 omega^2).

The one-sided PSD in Hz is ``G(f) = 4 pi S(2 pi f)``. Defaults: ``omega_g = 15.6`` rad/s, ``zeta_g = 0.6``
(the firm-ground values usually quoted with Tajimi's model), ``omega_f = 1.6`` rad/s, ``zeta_f = 0.6``
(the common choice ``omega_f ~ omega_g / 10``, ``zeta_f = zeta_g``). They are defaults, not site data.

Exact discrete generation. Both filters are one linear system ``z' = A z + b w``, ``a = c z`` (states
``[x_g, x_g', x_f, x_f']``, no feedthrough of ``w``). Sampled at ``t_k = k dt`` it is exactly

    z_{k+1} = Phi z_k + eta_k,  Phi = exp(A dt),  eta_k ~ N(0, Q),  Q = int_0^dt e^{A s} b q b' e^{A' s} ds,

``q = 2 pi S0``, with ``Phi`` and ``Q`` from one matrix exponential (Van Loan, IEEE TAC 23 (1978) 395), and
``z_0`` drawn from the stationary covariance ``P`` (``A P + P A' + b q b' = 0``), so the samples ``a_k``
are those of the stationary continuous process: no discretisation error, no start-up transient. Their
spectrum is therefore the analytic one folded about the Nyquist frequency, ``sum_j G(f + j / dt)``: the
KT spectrum falls only as ``omega^-2``, so at ``dt = 0.01`` s the folded part is 0.2-0.3 % of the KT PSD
from 0 to 2 Hz and 3 % at 10 Hz; under CP's vanishing low-frequency spectrum it is 11 % at 0.1 Hz,
0.8 % at 0.2 Hz (near the benchmark's first mode) and 190 % at 0.05 Hz (computed from the sums).
``eta_k = L xi_k`` with ``L L' = Q`` from an eigenvalue square root (Q is nearly singular at small ``dt``).
The recursion runs as linear filters of the independent normal sequences ``xi`` through
``c (zI - Phi)^-1 L = num(z) / den(z)`` (the moving-average parts per input with ``numpy.convolve``, then
one ``scipy.signal.lfilter`` with the common denominator), not as a Python loop; it equals the state
recursion to 1e-10 of the stationary std (test).

Time envelope ``e(t)`` (key ``envelope``) multiplying the stationary process (a uniformly modulated
process): ``a(t_k) = scale e(t_k) s(t_k)``:

* ``"jennings"`` (Jennings, Housner & Tsai 1968, piecewise): ``(t / t_1)^2`` for ``t < t_1``, 1 up to
  ``t_2 = t_1 + T_strong``, then ``exp(-c (t - t_2))``. Keys ``rise_time`` ``t_1`` (s, default 2),
  ``strong_duration`` ``T_strong`` (s, default 12), ``decay_rate`` ``c`` (1/s, default 0.3: our choice, 5 %
  amplitude 10 s after the strong phase).
* ``"saragoni_hart"`` (Saragoni & Hart 1974, in the parametrisation of Boore, Pure Appl. Geophys. 160
  (2003) 635): ``e = a x^b exp(-c x)``, ``x = t / t_n``, with ``b = -eps ln(eta) / (1 + eps (ln(eps) - 1))``,
  ``c = b / eps``, ``a = (e / eps)^b``: peak 1 at ``t = eps t_n`` and ``e(t_n) = eta``. Keys
  ``envelope_duration`` ``t_n`` (s, default 20), ``peak_fraction`` ``eps`` (default 0.2),
  ``end_amplitude`` ``eta`` (default 0.05; Boore's values).
* ``"constant"``: ``e = 1`` (the stationary process).

Amplitude (exactly one key): ``pga`` (m/s^2) or ``pga_g`` (g = 9.80665 m/s^2) scales the draw so that its
largest ``|a_k|`` equals the target exactly (to round-off); or ``s0`` (m^2 s^-3) gives the white-noise
intensity directly (the stationary variance is then ``int S d omega``). Either way ``info["s0"]`` reports
the intensity of the draw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import scipy.linalg
import scipy.signal

from ..errors import ScenarioError
from ..registry import key
from .base import BuildingGeometry, LoadKind, LoadRecord, register
from .keys import STANDARD_GRAVITY, checked, generator, grid, one_of, scale_to_peak

__all__ = [
    "ENVELOPES",
    "CloughPenzien",
    "KanaiTajimi",
    "clough_penzien_psd",
    "filter_system",
    "jennings_envelope",
    "kanai_tajimi_psd",
    "saragoni_hart_envelope",
]

#: Names of the time envelopes (key ``envelope``).
ENVELOPES = ("jennings", "saragoni_hart", "constant")
_ENVELOPE_KEYS = {
    "jennings": ("rise_time", "strong_duration", "decay_rate"),
    "saragoni_hart": ("envelope_duration", "peak_fraction", "end_amplitude"),
    "constant": (),
}


# ------------------------------------------------------------------------------ spectra, envelopes
def kanai_tajimi_psd(omega, *, omega_g: float, zeta_g: float, s0: float = 1.0) -> np.ndarray:
    """Two-sided Kanai-Tajimi PSD of the ground acceleration, (m/s^2)^2 per rad/s.

    Parameters
    ----------
    omega : array_like
        Circular frequency, rad/s (any shape; the result has the same shape).
    omega_g, zeta_g : float
        Soil filter frequency (rad/s) and damping ratio (-).
    s0 : float
        Two-sided PSD of the bedrock white noise, m^2 s^-3 per rad/s.
    """
    w2 = np.square(np.asarray(omega, dtype=float))
    g2 = omega_g**2
    num = g2**2 + 4.0 * zeta_g**2 * g2 * w2
    return s0 * num / ((g2 - w2) ** 2 + 4.0 * zeta_g**2 * g2 * w2)


def clough_penzien_psd(omega, *, omega_g: float, zeta_g: float, omega_f: float, zeta_f: float,
                       s0: float = 1.0) -> np.ndarray:
    """Two-sided Clough-Penzien PSD, (m/s^2)^2 per rad/s: :func:`kanai_tajimi_psd` times the high-pass
    ``omega^4 / ((omega_f^2 - omega^2)^2 + 4 zeta_f^2 omega_f^2 omega^2)`` (``omega_f`` rad/s,
    ``zeta_f`` -)."""
    w2 = np.square(np.asarray(omega, dtype=float))
    f2 = omega_f**2
    hp = w2**2 / ((f2 - w2) ** 2 + 4.0 * zeta_f**2 * f2 * w2)
    return kanai_tajimi_psd(omega, omega_g=omega_g, zeta_g=zeta_g, s0=s0) * hp


def jennings_envelope(t, *, rise_time: float, strong_duration: float, decay_rate: float) -> np.ndarray:
    """Jennings, Housner & Tsai (1968) envelope: ``(t/t1)^2``, then 1 for ``strong_duration`` s, then
    ``exp(-decay_rate (t - t2))``; ``t`` in s (any shape), ``rise_time`` s, ``decay_rate`` 1/s;
    0 for t < 0."""
    t = np.asarray(t, dtype=float)
    t2 = rise_time + strong_duration
    rise = np.square(np.clip(t, 0.0, None) / rise_time) if rise_time > 0 else np.ones_like(t)
    out = np.where(t < rise_time, rise, np.where(t <= t2, 1.0, np.exp(-decay_rate * (t - t2))))
    return np.where(t < 0.0, 0.0, out)


def saragoni_hart_envelope(t, *, duration: float, peak_fraction: float = 0.2,
                           end_amplitude: float = 0.05) -> np.ndarray:
    """Saragoni-Hart envelope in Boore's (2003) form: peak 1 at ``peak_fraction * duration``, value
    ``end_amplitude`` at ``duration`` (s); ``t`` in s (any shape); 0 for t <= 0."""
    eps, eta = peak_fraction, end_amplitude
    b = -eps * math.log(eta) / (1.0 + eps * (math.log(eps) - 1.0))
    c = b / eps
    a = (math.e / eps) ** b
    x = np.clip(np.asarray(t, dtype=float) / duration, 0.0, None)
    with np.errstate(divide="ignore"):
        return np.where(x > 0, a * np.exp(b * np.log(np.where(x > 0, x, 1.0)) - c * x), 0.0)


def filter_system(*, omega_g: float, zeta_g: float, omega_f: float | None = None,
                  zeta_f: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The filter as ``z' = A z + b w``, ``a = c z`` (Kanai-Tajimi without ``omega_f``, else Clough-Penzien).

    Returns
    -------
    (A, b, c) : ndarrays, shapes (n, n), (n,), (n,)
        ``n = 2`` (states ``x_g`` m, ``x_g'`` m/s) or 4 (plus ``x_f``, ``x_f'``); ``w`` and ``a`` in m/s^2.
    """
    g2, gd = omega_g**2, 2.0 * zeta_g * omega_g
    kt_out = np.array([-g2, -gd])
    if omega_f is None:
        return np.array([[0.0, 1.0], [-g2, -gd]]), np.array([0.0, -1.0]), kt_out
    f2, fd = omega_f**2, 2.0 * zeta_f * omega_f
    A = np.zeros((4, 4))
    A[0, 1] = 1.0
    A[1, :2] = [-g2, -gd]
    A[2, 3] = 1.0
    A[3] = [-g2, -gd, -f2, -fd]  # x_f'' = a_KT - omega_f^2 x_f - 2 zeta_f omega_f x_f'
    return A, np.array([0.0, -1.0, 0.0, 0.0]), A[3].copy()


def _sqrt_psd(S: np.ndarray) -> np.ndarray:
    """``L`` with ``L L' = S`` for a symmetric positive semi-definite ``S`` (eigenvalues clipped at 0)."""
    lam, V = np.linalg.eigh(0.5 * (S + S.T))
    return V * np.sqrt(np.clip(lam, 0.0, None))


def _stationary_samples(A, b, c, *, dt: float, n: int, q: float, gen: np.random.Generator) -> np.ndarray:
    """``n`` samples at step ``dt`` of the stationary output ``c z`` of ``z' = A z + b w`` (intensity q)."""
    m = A.shape[0]
    bqb = q * np.outer(b, b)
    vl = np.zeros((2 * m, 2 * m))
    vl[:m, :m] = -A
    vl[:m, m:] = bqb
    vl[m:, m:] = A.T
    E = scipy.linalg.expm(vl * dt)
    phi = E[m:, m:].T
    Q = phi @ E[:m, m:]
    P = scipy.linalg.solve_continuous_lyapunov(A, -bqb)
    G = np.hstack([_sqrt_psd(Q), _sqrt_psd(P)])  # inputs: process noise (m), initial state (m)
    z0 = gen.standard_normal(m)
    xi = gen.standard_normal((max(n - 1, 0), m))
    # c (zI - Phi)^-1 G_j = num_j(z) / den(z) for each input column j (one common denominator).
    nums = []
    for j in range(2 * m):
        num, den = scipy.signal.ss2tf(phi, G, c[None, :], np.zeros((1, 2 * m)), input=j)
        nums.append(num[0])
    # Sequence index i <-> time index i - 1: the input u_0 = [0, z0] puts z_0 = L_P z0, u_i = [xi_{i-1}, 0]
    # drives z_i. The moving-average parts are applied per input and summed, then one recursive filter
    # runs over the (dense) sum: out_i = c z_{i-1}.
    v = np.zeros(n + 1)
    for j in range(m if n > 1 else 0):
        v[1:] += np.convolve(xi[:, j], nums[j])[:n]
    free = sum(z0[j] * nums[m + j] for j in range(m))
    v[: min(free.size, n + 1)] += free[: n + 1]
    out = scipy.signal.lfilter([1.0], den, v)
    return out[1:]


# ------------------------------------------------------------------------------------ the kinds
@dataclass(frozen=True, kw_only=True)
class _FilteredNoise(LoadKind):
    """Shared part of :class:`KanaiTajimi` and :class:`CloughPenzien` (see the module docstring)."""

    seismic: ClassVar[bool] = True
    _filter_keys: ClassVar[tuple[str, ...]] = ("omega_g", "zeta_g")

    omega_g: float = key(15.6, unit="rad/s", positive=True, doc="soil filter frequency")
    zeta_g: float = key(0.6, positive=True, doc="soil filter damping ratio")
    pga: float | None = key(None, unit="m/s^2", positive=True, doc="target peak ground acceleration")
    pga_g: float | None = key(None, unit="g", positive=True, doc="the target PGA in g (instead of pga)")
    s0: float | None = key(None, unit="m^2/s^3", positive=True, doc="bedrock white-noise intensity (instead)")
    envelope: str = key("jennings", choices=ENVELOPES)
    rise_time: float = key(2.0, unit="s", minimum=0.0, doc="jennings")
    strong_duration: float = key(12.0, unit="s", minimum=0.0, doc="jennings")
    decay_rate: float = key(0.3, unit="1/s", minimum=0.0, doc="jennings")
    envelope_duration: float = key(20.0, unit="s", positive=True, doc="saragoni_hart")
    peak_fraction: float = key(0.2, positive=True, doc="saragoni_hart, in (0, 1)")
    end_amplitude: float = key(0.05, positive=True, doc="saragoni_hart, in (0, 1)")

    def __post_init__(self) -> None:
        s = "load"
        for k in self._filter_keys:
            object.__setattr__(self, k, checked(s, k, getattr(self, k), unit="rad/s" if "omega" in k else ""))
        amplitude = {k: getattr(self, k) for k in ("pga", "pga_g", "s0") if getattr(self, k) is not None}
        name = one_of(s, amplitude, ("pga", "pga_g", "s0"), required=True)
        unit = {"pga": "m/s^2", "pga_g": "g", "s0": "m^2/s^3"}[name]
        object.__setattr__(self, name, checked(s, name, amplitude[name], unit=unit))
        if name == "pga_g":  # the target in m/s^2 (the record of the kind holds pga only)
            object.__setattr__(self, "pga", self.pga_g * STANDARD_GRAVITY)
            object.__setattr__(self, "pga_g", None)
        if self.envelope not in ENVELOPES:
            raise ScenarioError(f"{s}.envelope: expected one of {', '.join(map(repr, ENVELOPES))}, got "
                                f"{self.envelope!r}")
        for k, unit, strict in (("rise_time", "s", False), ("strong_duration", "s", False),
                                ("decay_rate", "1/s", False), ("envelope_duration", "s", True)):
            object.__setattr__(self, k, checked(s, k, getattr(self, k), unit=unit, strict=strict))
        for k in ("peak_fraction", "end_amplitude"):
            v = checked(s, k, getattr(self, k), unit="")
            if v >= 1.0:
                raise ScenarioError(f"{s}.{k}: expected a number in (0, 1), got {v!r}")
            object.__setattr__(self, k, v)

    @classmethod
    def check_given(cls, table: dict[str, Any], *, section: str) -> None:
        """One amplitude key; the envelope keys only of the chosen envelope (a bad envelope is its key's error)."""
        one_of(section, table, ("pga", "pga_g", "s0"), required=True)
        env = table.get("envelope", "jennings")
        for other, keys in _ENVELOPE_KEYS.items():
            for k in keys:
                if k in table and other != env and env in ENVELOPES:
                    raise ScenarioError(f"{section}.{k}: applies to envelope {other!r}, got envelope {env!r}")

    @classmethod
    def from_values(cls, values: dict[str, Any], *, section: str, context: dict[str, Any]) -> _FilteredNoise:
        try:
            return cls(**values)
        except ScenarioError as err:
            raise ScenarioError(str(err).replace("load.", f"{section}.", 1)) from None

    # -- parts
    def system(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The filter's ``(A, b, c)`` (see :func:`filter_system`)."""
        return filter_system(omega_g=self.omega_g, zeta_g=self.zeta_g)

    def psd(self, omega, *, s0: float = 1.0) -> np.ndarray:
        """Two-sided PSD of the stationary process, (m/s^2)^2 per rad/s, at ``omega`` (rad/s)."""
        return kanai_tajimi_psd(omega, omega_g=self.omega_g, zeta_g=self.zeta_g, s0=s0)

    def envelope_at(self, t) -> np.ndarray:
        """The time envelope at ``t`` (s), same shape as ``t``, dimensionless."""
        t = np.asarray(t, dtype=float)
        if self.envelope == "jennings":
            return jennings_envelope(t, rise_time=self.rise_time, strong_duration=self.strong_duration,
                                     decay_rate=self.decay_rate)
        if self.envelope == "saragoni_hart":
            return saragoni_hart_envelope(t, duration=self.envelope_duration,
                                          peak_fraction=self.peak_fraction, end_amplitude=self.end_amplitude)
        return np.ones_like(t)

    def generate(self, building: BuildingGeometry, *, duration: float, dt: float,
                 rng: np.random.Generator) -> LoadRecord:
        """Ground acceleration ``(n_steps,)``, m/s^2, on ``t_k = k dt`` (see the module docstring).

        ``info``: ``pga_m_s2``, ``pga_g``, ``s0`` (m^2/s^3, the draw's white-noise intensity),
        ``stationary_std_m_s2`` (of the unmodulated process at that intensity), ``arias_intensity_m_s``
        (``pi / (2 g) int a^2 dt``), ``significant_duration_s`` (5-95 % of the Arias intensity), ``envelope``.
        """
        n = grid(duration, dt)
        gen = generator(rng)
        A, b, c = self.system()
        raw = _stationary_samples(A, b, c, dt=float(dt), n=n, q=2.0 * math.pi, gen=gen)  # S0 = 1
        acc = self.envelope_at(np.arange(n) * dt) * raw
        if self.pga is not None:
            scale = scale_to_peak(acc, self.pga, f"the envelope is zero over the {duration:g} s record")
        else:
            scale = math.sqrt(self.s0)
        acc *= scale
        s0 = scale**2
        P = scipy.linalg.solve_continuous_lyapunov(A, -2.0 * math.pi * s0 * np.outer(b, b))
        energy = np.cumsum(acc**2) * dt
        arias = math.pi / (2.0 * STANDARD_GRAVITY) * float(energy[-1])
        if energy[-1] > 0:
            t5, t95 = np.searchsorted(energy, [0.05 * energy[-1], 0.95 * energy[-1]]) * dt
        else:
            t5 = t95 = 0.0
        pga = float(np.max(np.abs(acc)))
        info = {
            "pga_m_s2": pga,
            "pga_g": pga / STANDARD_GRAVITY,
            "s0": s0,
            "stationary_std_m_s2": float(np.sqrt(c @ P @ c)),
            "arias_intensity_m_s": arias,
            "significant_duration_s": float(t95 - t5),
            "envelope": self.envelope,
        }
        return LoadRecord(kind=self.name, dt=float(dt), ground_acceleration=acc, info=info)

    def _filter_text(self) -> str:
        return f"omega_g {self.omega_g:g} rad/s, zeta_g {self.zeta_g:g}"

    def training_variant(self) -> _FilteredNoise:
        """The stationary process of the same spectrum and amplitude (``envelope = "constant"``): a training
        run needs a stationary record as long as the training asks, not one earthquake."""
        import dataclasses

        return dataclasses.replace(self, envelope="constant")

    def describe(self) -> str:
        amp = f"PGA {self.pga:.4g} m/s^2 ({self.pga / STANDARD_GRAVITY:.3g} g)" if self.pga is not None else (
            f"S0 {self.s0:.4g} m^2/s^3")
        if self.envelope == "jennings":
            env = (f"Jennings envelope: {self.rise_time:g} s rise, {self.strong_duration:g} s strong, "
                   f"decay {self.decay_rate:g}/s")
        elif self.envelope == "saragoni_hart":
            env = (f"Saragoni-Hart envelope: t_n {self.envelope_duration:g} s, peak at "
                   f"{self.peak_fraction:g} t_n, "
                   f"{self.end_amplitude:g} at t_n")
        else:
            env = "stationary (no envelope)"
        return f"{self.name.replace('_', '-')} ground motion: {self._filter_text()}; {env}; {amp}"


@register
@dataclass(frozen=True, kw_only=True)
class KanaiTajimi(_FilteredNoise):
    """Kanai-Tajimi filtered white noise with a time envelope, scaled to a PGA (module docstring).

    Parameters
    ----------
    omega_g : float
        Soil filter frequency, rad/s (default 15.6).
    zeta_g : float
        Soil filter damping ratio, - (default 0.6).
    pga : float, optional
        Target peak ground acceleration, m/s^2 (scenario keys ``pga`` or ``pga_g`` in g).
    s0 : float, optional
        Bedrock white-noise intensity (two-sided PSD per rad/s), m^2/s^3 (instead of ``pga``).
    envelope : {"jennings", "saragoni_hart", "constant"}
        Time envelope; its parameters ``rise_time`` (s), ``strong_duration`` (s), ``decay_rate`` (1/s) or
        ``envelope_duration`` (s), ``peak_fraction`` (-), ``end_amplitude`` (-).

    Raises
    ------
    ScenarioError
        If a parameter is not a positive number, none or both of ``pga`` and ``s0`` are given, or an
        envelope key does not belong to the chosen envelope (in a scenario table).
    """

    name: ClassVar[str] = "kanai_tajimi"


@register
@dataclass(frozen=True, kw_only=True)
class CloughPenzien(_FilteredNoise):
    """Clough-Penzien filtered white noise (Kanai-Tajimi plus a high-pass oscillator), module docstring.

    Parameters
    ----------
    omega_f : float
        High-pass filter frequency, rad/s (default 1.6).
    zeta_f : float
        High-pass filter damping ratio, - (default 0.6).

    The other parameters are those of :class:`KanaiTajimi`.
    """

    name: ClassVar[str] = "clough_penzien"
    _filter_keys: ClassVar[tuple[str, ...]] = ("omega_g", "zeta_g", "omega_f", "zeta_f")

    omega_f: float = key(1.6, unit="rad/s", positive=True, doc="high-pass filter frequency")
    zeta_f: float = key(0.6, positive=True, doc="high-pass filter damping ratio")

    def system(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return filter_system(omega_g=self.omega_g, zeta_g=self.zeta_g, omega_f=self.omega_f,
                             zeta_f=self.zeta_f)

    def psd(self, omega, *, s0: float = 1.0) -> np.ndarray:
        return clough_penzien_psd(omega, omega_g=self.omega_g, zeta_g=self.zeta_g, omega_f=self.omega_f,
                                  zeta_f=self.zeta_f, s0=s0)

    def _filter_text(self) -> str:
        return f"{super()._filter_text()}, omega_f {self.omega_f:g} rad/s, zeta_f {self.zeta_f:g}"
