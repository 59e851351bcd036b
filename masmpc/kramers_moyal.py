"""Kramers-Moyal regression targets from ensembles of sampled paths (paper, Eq. 4-5 and Appendix A).

For ``dX = f dt + g dB`` sampled every ``dt`` the conditional moments of the increment over a lag of
``L`` steps (``T = L dt``) give, to first order in T::

    E[X(t+T) - X(t) | X(t) = x] / T                    = f(x)
    E[(X(t+T) - X(t) - f T)_i (X(t+T) - X(t) - f T)_j] / T = Gamma_ij(x) = (g g^T)_ij(x)

The naive second moment ``dX_i dX_j / T`` is biased by ``f_i f_j T``; the drift-corrected form subtracts
the drift first and is the default.

Measurement noise. If the measured signal is ``x~_k = x_k + e_k`` with independent ``e_k ~ N(0, s^2)``,
one-step differences are dominated by ``(e_{k+1} - e_k) / dt`` and a library evaluated at ``x~_k`` is
correlated with the target through ``e_k`` (errors in variables). The noise-aware estimate used by
``identify_sde``:

* increments over a lag of L steps, ``(x~_{k+L} - x~_k) / (L dt)``, whose noise variance falls as 1/L^2;
* a library that uses neither end sample of the increment: averaged over its interior samples ``x~_{k+1} ..
  x~_{k+L-1}``, a weak form in the spirit of weak SINDy (Messenger & Bortz, J. Comput. Phys. 443 (2021)
  110525), so its measurement noise is independent of ``e_{k+L} - e_k``; its own noise is removed by
  errors-in-variables corrected (Hermite) evaluation of the terms and of their pairwise products, which makes
  the sufficient statistics unbiased (see ``masmpc._rows.RegressionRows``). Like the trapezoid average of
  noise-free data at lag > 1 (:func:`window_average`), it is correlated with the process noise of the window,
  ``E[phi_bar dW] / T = 1/2 grad(phi) Gamma``, which ``identify_sde`` subtracts;
* the second moments corrected for measurement noise: ``E[(dx~ - f T)_i (dx~ - f T)_j] / T =
  Gamma_ij + 2 s_i^2 delta_ij / T``, so ``2 s_i^2 / T`` is subtracted (Boettcher et al., Phys. Rev. Lett.
  97 (2006) 090603; Lehle, J. Stat. Phys. 152 (2013) 1145; Friedrich et al., Phys. Rep. 506 (2011) 87);
* ``s_i`` estimated from the high-frequency part of the signal (:func:`estimate_measurement_noise`);
* a constant diffusion under measurement noise by the exact Gaussian likelihood of the one-step residual
  increments ``d_k = x~_{k+1} - x~_k - f dt``, whose covariance ``Gamma dt I + s^2 D`` (D the second-difference
  matrix) the discrete sine transform diagonalises (:func:`spectral_diffusion`): it uses every frequency,
  where the lagged second moment uses one, and gives the Fisher information of Gamma under the noise.

Axis convention: ensembles ``(n_paths, n_steps + 1, m)`` of states, ``(n_paths, n_steps, q)`` of controls
(``u[:, k]`` held over step k), targets ``(n_paths, n_rows, m)`` and ``(n_paths, n_rows, n_pairs)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.fft import dst
from scipy.optimize import minimize_scalar

from .errors import IdentificationError

__all__ = [
    "KramersMoyalTargets",
    "MeasurementNoise",
    "SpectralDiffusion",
    "diffusion_pairs",
    "estimate_measurement_noise",
    "kramers_moyal",
    "nonfinite_at",
    "second_moments",
    "spectral_diffusion",
    "window_average",
]


def diffusion_pairs(m: int) -> tuple[tuple[int, int], ...]:
    """Index pairs ``(i, j)`` with ``i <= j`` of the m(m+1)/2 diffusion regressions, row by row."""
    return tuple((i, j) for i in range(m) for j in range(i, m))


@dataclass(frozen=True)
class KramersMoyalTargets:
    """Regression targets at the rows ``k = 0 .. n_rows - 1`` of every path (row k spans steps k..k+lag).

    Attributes
    ----------
    drift : ndarray, shape (n_paths, n_rows, m)
        ``(x_{k+lag} - x_k) / (lag dt)``.
    diffusion : ndarray, shape (n_paths, n_rows, n_pairs)
        Second-moment targets for the pairs in ``pairs``.
    states : ndarray, shape (n_paths, n_rows, m)
        Left points ``x_k`` (the Ito evaluation point of the library).
    controls : ndarray or None, shape (n_paths, n_rows, q)
        ``u_k``.
    pairs : tuple of (int, int)
    lag : int
    dt : float
    correction : str
        ``"drift"`` (drift-corrected) or ``"none"`` (naive).
    """

    drift: np.ndarray
    diffusion: np.ndarray
    states: np.ndarray
    controls: np.ndarray | None
    pairs: tuple[tuple[int, int], ...]
    lag: int
    dt: float
    correction: str


def nonfinite_at(arr: np.ndarray) -> tuple[int, ...] | None:
    """Index tuple (one int per axis of ``arr``, any shape) of its first NaN or inf in C order, None if every
    entry is finite; the ensemble checks here and in :mod:`masmpc.varx` name it in their errors."""
    if np.all(np.isfinite(arr)):
        return None
    return tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])


def _check_ensemble(x, name="x") -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 3:
        raise IdentificationError(f"{name}: expected an ensemble of shape (n_paths, n_steps + 1, m), got "
                                  f"shape {arr.shape}")
    bad = nonfinite_at(arr)
    if bad is not None:
        raise IdentificationError(f"{name}: expected finite values, got {arr[bad]} at index {bad}")
    return arr


def _local_drift_increment(x: np.ndarray, lag: int, half_window: int):
    """Model-free drift over each row from a wider centred difference, and its variance factor.

    ``f_k T ~ L (x_hi - x_lo) / (hi - lo)`` with ``lo = max(k - w, 0)``, ``hi = min(k + L + w, n)``. The
    residual ``dX - f T`` then has noise variance ``Gamma T (1 - L / (hi - lo))``; the factor is returned
    so that the second moment can be divided by it.
    """
    n = x.shape[1] - 1
    k = np.arange(n - lag + 1)
    lo = np.maximum(k - half_window, 0)
    hi = np.minimum(k + lag + half_window, n)
    span = (hi - lo).astype(float)
    fT = (x[:, hi] - x[:, lo]) * (lag / span)[None, :, None]
    factor = 1.0 - lag / span
    return fT, factor


def kramers_moyal(x, dt: float, *, u=None, lag: int = 1, drift=None, correction: str = "drift",
                  noise_std=None, half_window: int = 10) -> KramersMoyalTargets:
    """Drift and diffusion regression targets of an ensemble of paths.

    Parameters
    ----------
    x : array_like, shape (n_paths, n_steps + 1, m)
        Sampled states.
    dt : float
        Sampling interval.
    u : array_like, shape (n_paths, n_steps, q), optional
        Control inputs, ``u[:, k]`` held over ``[t_k, t_{k+1})``.
    lag : int
        Steps per increment (1 = the paper's one-step targets).
    drift : array_like, shape (n_paths, n_rows, m), or callable ``f(x, u)``, optional
        Drift used by the corrected second moment, as the mean drift over each row's window (for lag > 1
        pass the window average, e.g. ``window_average(f(x), lag)``; the left-point ``f(x_k)`` leaves a
        bias ``(J Gamma + Gamma J^T) T / 2`` with J the drift Jacobian). A callable is evaluated at the
        left points. If None,
        a model-free local estimate (a centred difference over ``lag + 2 * half_window`` steps) is used,
        with the residual variance it removes put back.
    correction : {"drift", "none"}
        ``"drift"`` (default): ``((dX - f T)_i (dX - f T)_j) / T``; ``"none"``: the naive
        ``dX_i dX_j / T``, biased by ``f_i f_j T``.
    noise_std : array_like, shape (m,), optional
        Measurement-noise standard deviation per state; ``2 s_i^2 / T`` is subtracted from the diagonal
        second moments.
    half_window : int
        Half width of the local drift estimate.

    Returns
    -------
    KramersMoyalTargets
    """
    x = _check_ensemble(x)
    n_paths, n1, m = x.shape
    n = n1 - 1
    if not (np.isscalar(dt) and np.isfinite(dt) and dt > 0):
        raise IdentificationError(f"dt: expected a finite number > 0, got {dt!r}")
    if not (isinstance(lag, int | np.integer) and 1 <= lag <= n):
        raise IdentificationError(f"lag: expected an integer in [1, n_steps={n}], got {lag!r}")
    if correction not in ("drift", "none"):
        raise IdentificationError(f"correction: expected 'drift' or 'none', got {correction!r}")
    n_rows = n - lag + 1
    if u is not None:
        u = _check_ensemble(u, "u")
        if u.shape[:2] != (n_paths, n):
            raise IdentificationError(f"u: expected shape ({n_paths}, {n}, q) to match x of shape {x.shape}, "
                                      f"got {u.shape}")
    T = lag * dt
    dX = x[:, lag:] - x[:, :n_rows]
    states = x[:, :n_rows]
    controls = None if u is None else u[:, :n_rows]
    factor = None
    if correction == "drift":
        if drift is None:
            fT, factor = _local_drift_increment(x, lag, int(half_window))
        else:
            f = drift(states, controls) if callable(drift) else np.asarray(drift, dtype=float)
            if f.shape != dX.shape:
                raise IdentificationError(f"drift: expected shape {dX.shape}, got {f.shape}")
            fT = f * T
        r = dX - fT
    else:
        r = dX
    pairs = diffusion_pairs(m)
    if factor is None:
        diff = second_moments(r, T, noise_std=noise_std)
    else:
        diff = second_moments(r, T) / factor[None, :, None]
        if noise_std is not None:
            s = _check_noise_std(noise_std, m)
            ii = np.array([p[0] for p in pairs])
            jj = np.array([p[1] for p in pairs])
            corr = np.where(ii == jj, 2 * s[ii] ** 2 / T, 0.0)
            # residual of the local estimate: noise var 2 s^2 (1 + (L/span)^2) instead of 2 s^2
            span_ratio = 1.0 - factor
            diff -= (corr[None, None, :] * (1 + span_ratio[None, :, None] ** 2)) / factor[None, :, None]
    return KramersMoyalTargets(drift=dX / T, diffusion=diff, states=states, controls=controls, pairs=pairs,
                               lag=int(lag), dt=float(dt), correction=correction)


def _check_noise_std(noise_std, m: int) -> np.ndarray:
    s = np.asarray(noise_std, dtype=float).reshape(-1)
    if s.shape != (m,) or not np.all(np.isfinite(s)) or np.any(s < 0):
        raise IdentificationError(f"noise_std: expected {m} finite values >= 0, got {noise_std!r}")
    return s


def second_moments(residual, T: float, *, noise_std=None) -> np.ndarray:
    """Diffusion targets ``r_i r_j / T`` for ``i <= j`` from drift-corrected increments.

    Parameters
    ----------
    residual : ndarray, shape (..., m)
        ``x_{k+L} - x_k - (drift integral over the window)``.
    T : float
        Window length ``L dt``.
    noise_std : array_like, shape (m,), optional
        Measurement-noise std; ``2 s_i^2 / T`` is subtracted from the diagonal targets.

    Returns
    -------
    ndarray, shape (..., m (m + 1) / 2)
    """
    r = np.asarray(residual, dtype=float)
    m = r.shape[-1]
    pairs = diffusion_pairs(m)
    ii = np.array([p[0] for p in pairs])
    jj = np.array([p[1] for p in pairs])
    out = r[..., ii] * r[..., jj] / T
    if noise_std is not None:
        s = _check_noise_std(noise_std, m)
        out -= np.where(ii == jj, 2 * s[ii] ** 2 / T, 0.0)
    return out


def window_average(values: np.ndarray, lag: int) -> np.ndarray:
    """Trapezoidal average over windows of ``lag`` steps along axis 1.

    Parameters
    ----------
    values : ndarray, shape (n_paths, n_steps + 1, ...)
        A function of the state at the sample times (e.g. the library).
    lag : int

    Returns
    -------
    ndarray, shape (n_paths, n_steps - lag + 1, ...)
        ``(v_k / 2 + v_{k+1} + ... + v_{k+lag-1} + v_{k+lag} / 2) / lag``.
    """
    v = np.asarray(values, dtype=float)
    n = v.shape[1] - 1
    n_rows = n - lag + 1
    if lag == 1:
        return 0.5 * (v[:, :-1] + v[:, 1:])
    c = np.cumsum(v, axis=1)
    zero = np.zeros_like(v[:, :1])
    c = np.concatenate([zero, c], axis=1)  # c[:, k] = sum of v[:, :k]
    total = c[:, lag + 1:lag + 1 + n_rows] - c[:, :n_rows]  # sum v_k .. v_{k+lag}
    return (total - 0.5 * (v[:, :n_rows] + v[:, lag:lag + n_rows])) / lag


@dataclass(frozen=True)
class MeasurementNoise:
    """Estimated measurement noise of an ensemble.

    Attributes
    ----------
    std : ndarray, shape (m,)
        Measurement-noise standard deviation per state (0 where not detected).
    std_raw : ndarray, shape (m,)
        The estimate before the significance test (``sqrt(max(var, 0))``).
    process_var_dt : ndarray, shape (m,)
        Estimated ``Gamma_ii dt`` (the process-noise variance of one step).
    process_cov_dt : ndarray, shape (m, m)
        Estimated ``Gamma dt`` (pooled over paths), used by the weak-form drift correction; rows and
        columns of states whose process variance is not significant (3 standard errors) are 0.
    detected : ndarray of bool, shape (m,)
        Whether the noise variance is significantly positive (more than 3 standard errors over paths).
    """

    std: np.ndarray
    std_raw: np.ndarray
    process_var_dt: np.ndarray
    detected: np.ndarray
    process_cov_dt: np.ndarray

    @property
    def any(self) -> bool:
        return bool(self.detected.any())


def estimate_measurement_noise(x) -> MeasurementNoise:
    """Estimate white measurement noise from second differences at lag 1 and 2.

    With ``x~ = x + e``, ``D_L = x~_{k+L} - 2 x~_k + x~_{k-L}`` has variance ``6 s^2 + 2 L Gamma dt`` plus
    terms of order ``(f' dt^2)^2`` (the drift cancels to first order), so ``s^2 = (2 Var D_1 - Var D_2) / 6``
    and ``Gamma dt = (Var D_2 - Var D_1) / 2``. Per-path estimates give a standard error; the noise is
    reported as detected when the mean exceeds three of them.

    Parameters
    ----------
    x : array_like, shape (n_paths, n_steps + 1, m), n_steps >= 4

    Returns
    -------
    MeasurementNoise
    """
    x = _check_ensemble(x)
    if x.shape[1] < 5:
        raise IdentificationError(f"x: expected at least 5 samples per path to estimate measurement noise, "
                                  f"got {x.shape[1]}")
    d1 = x[:, 3:-1] - 2 * x[:, 2:-2] + x[:, 1:-3]
    d2 = x[:, 4:] - 2 * x[:, 2:-2] + x[:, :-4]
    v1 = np.mean(d1 ** 2, axis=1)  # (n_paths, m)
    v2 = np.mean(d2 ** 2, axis=1)
    s2_paths = (2 * v1 - v2) / 6
    s2 = s2_paths.mean(axis=0)
    n_paths = x.shape[0]
    if n_paths > 1:
        sem = s2_paths.std(axis=0, ddof=1) / np.sqrt(n_paths)
    else:
        # one path: standard error from the fourth moment of D_2, a rough but conservative value
        sem = np.sqrt(np.mean(d2 ** 4, axis=1)[0] / d2.shape[1]) / 3
    detected = s2 > 3 * sem
    q_paths = (v2 - v1) / 2
    q = np.maximum(q_paths.mean(axis=0), 0.0)
    q_sem = q_paths.std(axis=0, ddof=1) / np.sqrt(n_paths) if n_paths > 1 else np.full(q.shape, np.inf)
    raw = np.sqrt(np.maximum(s2, 0.0))
    m = x.shape[2]
    f1 = d1.reshape(-1, m)
    f2 = d2.reshape(-1, m)
    cov = (f2.T @ f2 - f1.T @ f1) / (2 * f1.shape[0])
    cov = 0.5 * (cov + cov.T)
    cov[np.diag_indices(m)] = q
    # Under strong measurement noise Gamma dt is a small difference of large variances; keep only the
    # entries whose diagonal is significant (3 standard errors over paths), zero otherwise.
    sig = q > 3 * q_sem
    cov = np.where(np.outer(sig, sig), cov, 0.0)
    return MeasurementNoise(std=np.where(detected, raw, 0.0), std_raw=raw, process_var_dt=q, detected=detected,
                            process_cov_dt=cov)


@dataclass(frozen=True)
class SpectralDiffusion:
    """Constant diffusion and white measurement noise of residual increments (:func:`spectral_diffusion`).

    Attributes
    ----------
    gamma : ndarray, shape (n_series,)
        Maximum-likelihood variance rate ``Gamma`` of each series (state unit^2 / time unit), less the white
        floor it was given, >= 0.
    noise_var : ndarray, shape (n_series,)
        Maximum-likelihood measurement-noise variance ``s^2`` (state unit^2).
    gamma_std : ndarray, shape (n_series,)
        Standard error of ``gamma``: the Cramer-Rao bound from the Fisher information of (Gamma, s^2) at the
        estimate, the smallest standard error any unbiased estimator can have with the drift known.
    gamma_limit : ndarray, shape (n_series,)
        The smallest Gamma these data resolve from zero: the Gamma that is two of its own Cramer-Rao standard
        errors (noise variance as estimated).
    """

    gamma: np.ndarray
    noise_var: np.ndarray
    gamma_std: np.ndarray
    gamma_limit: np.ndarray

    @property
    def resolved(self) -> np.ndarray:
        """Whether each ``gamma`` exceeds ``gamma_limit`` (bool, shape (n_series,))."""
        return self.gamma > self.gamma_limit


def _fisher(g: float, s2: float, dt: float, lam: np.ndarray, n_paths: int) -> np.ndarray:
    """Fisher information of (Gamma, s^2) for ``n_paths`` paths of independent N(0, Gamma dt + s^2 lam_j)."""
    mu2 = (g * dt + s2 * lam) ** 2
    a, b, c = np.sum(dt * dt / mu2), np.sum(dt * lam / mu2), np.sum(lam * lam / mu2)
    return 0.5 * n_paths * np.array([[a, b], [b, c]])


def _gamma_sd(g: float, s2: float, dt: float, lam: np.ndarray, n_paths: int) -> float:
    """Cramer-Rao standard error of Gamma at Gamma = g (the noise variance estimated with it)."""
    return math.sqrt(max(np.linalg.inv(_fisher(g, s2, dt, lam, n_paths))[0, 0], 0.0))


def _detection_limit(s2: float, dt: float, lam: np.ndarray, n_paths: int, floor: float = 0.0) -> float:
    """The smallest Gamma that is two of its own Cramer-Rao standard errors above a white floor:
    ``g = 2 sd(floor + g)``.

    At Gamma -> 0 the lowest frequencies carry almost no noise and the information about Gamma grows without
    bound, so the standard error at 0 says little about how large a Gamma must be to be told from 0; the fixed
    point does (found by bisection on log g; ``g - 2 sd(g)`` changes sign once: sd grows slower than g).
    """
    lo, hi = 1e-12 * s2 * lam[0] / dt, 10.0 * s2 * lam[-1] / dt + floor
    if hi - 2 * _gamma_sd(floor + hi, s2, dt, lam, n_paths) <= 0:
        return hi
    for _ in range(80):
        mid = math.sqrt(lo * hi)
        if mid - 2 * _gamma_sd(floor + mid, s2, dt, lam, n_paths) > 0:
            hi = mid
        else:
            lo = mid
        if hi / lo < 1.001:
            break
    return hi


def spectral_diffusion(residual, dt: float, *, white_floor=None) -> SpectralDiffusion:
    """Constant variance rate and white-noise variance of residual increments, by exact maximum likelihood.

    For ``x~_k = x_k + e_k`` with ``dx = f dt + g dB`` and ``e_k ~ N(0, s^2)`` white, the one-step residuals
    ``d_k = x~_{k+1} - x~_k - f(x_k) dt`` of a path have the covariance ``Gamma dt I + s^2 D``, D tridiagonal
    (2 on the diagonal, -1 beside it). The orthonormal type-I discrete sine transform diagonalises D
    (eigenvalues ``lam_j = 2 - 2 cos(pi j / (n + 1))``), so its coefficients are independent
    ``N(0, Gamma dt + s^2 lam_j)`` and the likelihood is a sum over frequencies. At the low frequencies
    ``Gamma dt`` dominates, at the high ones ``s^2 lam_j``: the estimate separates the two at every noise
    level, and its Fisher information says how well the data can. Assumes a constant Gamma, white noise and a
    known drift: the standard error and the limit are those of that model (Cramer-Rao), not of an estimate
    with the drift identified from the same data; a drift error adds low-frequency power, so Gamma comes out
    high (measured in docs/decisions.md, masmpc).

    Parameters
    ----------
    residual : array_like, shape (n_paths, n_steps, n_series)
        One-step residual increments per path (state unit).
    dt : float
        Sampling interval (time unit).
    white_floor : array_like, shape (n_series,), optional
        A known white part of each series, in the unit of Gamma (state unit^2 / time unit), to be told apart
        from it: the measurement noise entering through the drift, ``dt sum_l E[(df_i/dx_l)^2] s_l^2``
        (``identify_sde``). It is subtracted from the estimate (floored at 0), and the limit is the Gamma that
        is two standard errors above the floor.

    Returns
    -------
    SpectralDiffusion
    """
    d = np.asarray(residual, dtype=float)
    if d.ndim != 3 or d.shape[1] < 4:
        raise IdentificationError(f"residual: expected shape (n_paths, n_steps >= 4, n_series), got {d.shape}")
    bad = nonfinite_at(d)
    if bad is not None:
        raise IdentificationError(f"residual: expected finite values, got {d[bad]} at index {bad}")
    if isinstance(dt, bool) or not (isinstance(dt, int | float | np.floating) and math.isfinite(dt) and dt > 0):
        raise IdentificationError(f"dt: expected a finite number > 0, got {dt!r}")
    n_paths, n, n_series = d.shape
    floor = np.zeros(n_series) if white_floor is None else np.asarray(white_floor, dtype=float).reshape(-1)
    if floor.shape != (n_series,) or not np.all(np.isfinite(floor)) or np.any(floor < 0):
        raise IdentificationError(f"white_floor: expected {n_series} finite values >= 0, got {white_floor!r}")
    power = np.sum(dst(d, type=1, norm="ortho", axis=1) ** 2, axis=0)  # (n, n_series), summed over paths
    lam = 2.0 - 2.0 * np.cos(np.pi * np.arange(1, n + 1) / (n + 1))
    out = np.zeros((4, n_series))
    for i in range(n_series):
        S = power[:, i] / n_paths

        def profile(log_ratio: float, S=S) -> float:
            # Gamma dt = r s^2: for a fixed ratio the noise variance has the closed form mean(S / (r + lam))
            r = math.exp(log_ratio)
            s2 = float(np.mean(S / (r + lam)))
            return float(np.sum(np.log(s2 * (r + lam))))

        lo = math.log(lam[0] * 1e-6)
        best = minimize_scalar(profile, bounds=(lo, math.log(1e3 * lam[-1])), method="bounded",
                               options={"xatol": 1e-8})
        r = math.exp(best.x)
        if profile(lo) <= best.fun:  # the likelihood is largest at Gamma -> 0
            r = 0.0
        s2 = float(np.mean(S / (r + lam)))
        g = r * s2 / dt
        out[:, i] = (max(g - floor[i], 0.0), s2, _gamma_sd(g, s2, dt, lam, n_paths),
                     _detection_limit(s2, dt, lam, n_paths, float(floor[i])))
    return SpectralDiffusion(gamma=out[0], noise_var=out[1], gamma_std=out[2], gamma_limit=out[3])
