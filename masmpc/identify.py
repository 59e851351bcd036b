"""Sparse Bayesian identification of ``dX = f(X, u) dt + g(X, u) dB`` from measured states (Algorithm 1).

:func:`identify_sde` builds the library, accumulates the sufficient statistics of the Kramers-Moyal
regressions in chunks of paths (memory O(K^2) plus one chunk, plus the library rows of every chunk when they
fit in 256 MB, for the second pass), runs the spike-and-slab sampler for the m
drift components and the m(m+1)/2 entries of the diffusion covariance, and returns an
:class:`IdentifiedSDE`.

Rows are pooled over paths and time steps (every sample is a row) rather than averaged over the
ensemble at each time step, which keeps the information of every path.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, replace

import numpy as np

from ._rows import (
    RegressionRows,
    choose_lag,
    duplicate_columns,
    hac_inflation,
    pilot_drift,
    project_gram,
    residual_increments,
    row_inflation,
)
from .errors import IdentificationError
from .gibbs import SpikeSlabPrior, SufficientStats, spike_slab
from .kramers_moyal import diffusion_pairs, estimate_measurement_noise, second_moments, spectral_diffusion
from .library import CONTROL_FAMILIES, Library
from .sde import IdentifiedSDE

__all__ = ["IdentifiedSDE", "identify_sde"]


#: Under measurement noise a diagonal diffusion entry keeps the regression's state-dependent terms only when one
#: of them has at least this inclusion probability; else it is the spectral likelihood's constant (why:
#: docs/decisions.md, masmpc, "the diffusion by the spectral likelihood").
_STRONG_PIP = 0.95
#: Library rows up to this size (bytes) are kept from the drift pass for the diffusion pass instead of being
#: evaluated again (the paper's Lorenz design: 200 x 1000 rows x 94 terms = 150 MB, 0.1 s saved).
_KEEP_ROWS_BYTES = 256 * 2 ** 20


# --------------------------------------------------------------------------- validation
def _validate(x, dt, u):
    try:
        x = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise IdentificationError("x: expected a numeric array of shape (n_paths, n_steps + 1, m)") from None
    if x.ndim != 3:
        raise IdentificationError(f"x: expected shape (n_paths, n_steps + 1, m), got {x.shape}")
    n_paths, n1, m = x.shape
    if n_paths < 1 or m < 1 or n1 < 3:
        raise IdentificationError(f"x: too few samples; expected at least 1 path of 3 samples and 1 state, "
                                  f"got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        bad = np.argwhere(~np.isfinite(x))
        raise IdentificationError(f"x: expected finite values, got {bad.shape[0]} NaN or inf entries (first "
                                  f"at index {tuple(int(i) for i in bad[0])})")
    if not (isinstance(dt, int | float | np.floating | np.integer) and math.isfinite(dt) and dt > 0):
        raise IdentificationError(f"dt: expected a finite number > 0, got {dt!r}")
    flat = x.reshape(-1, m)
    spread = flat.max(axis=0) - flat.min(axis=0)
    const = np.flatnonzero(spread <= 1e-12 * np.maximum(np.abs(flat).max(axis=0), 1e-300))
    if const.size:
        raise IdentificationError(f"x: state {int(const[0]) + 1} is constant (value {flat[0, const[0]]:g}); "
                                  "expected a varying signal")
    if u is not None:
        try:
            u = np.asarray(u, dtype=float)
        except (TypeError, ValueError):
            raise IdentificationError("u: expected a numeric array of shape (n_paths, n_steps, q)") from None
        if u.ndim != 3 or u.shape[:2] != (n_paths, n1 - 1):
            raise IdentificationError(f"u: expected shape ({n_paths}, {n1 - 1}, q) to match x of shape "
                                      f"{x.shape}, got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise IdentificationError("u: expected finite values, got NaN or inf")
        fu = u.reshape(-1, u.shape[-1])
        cu = np.flatnonzero(fu.max(axis=0) - fu.min(axis=0) == 0)
        if cu.size:
            raise IdentificationError(f"u: control {int(cu[0]) + 1} is constant (value {fu[0, cu[0]]:g}); a "
                                      "constant input cannot be told apart from the constant term, expected a "
                                      "varying probe (or u=None)")
    return x, float(dt), u


@dataclass(frozen=True)
class _ConstantGamma:
    """A constant diffusion from the spectral likelihood: ``gamma`` (m, m); the standard errors ``std`` and the
    resolvable limits ``limit`` of its diagonal, (m,)."""

    gamma: np.ndarray
    std: np.ndarray
    limit: np.ndarray


def _spectral_gamma(residual: np.ndarray, jj: np.ndarray, noise_var: np.ndarray, dt: float) -> _ConstantGamma:
    """Constant Gamma from one-step residuals (:func:`masmpc._rows.residual_increments`): the spectral likelihood
    of each state's residual and of each pair's sum (``Gamma_ii + Gamma_jj + 2 Gamma_ij``; the measurement noise
    of different states independent), less the white floor the noise adds through the drift, ``dt sum_l
    E[(df_i/dx_l)^2] s_l^2`` per series (from ``jj``, the mean of ``(df_i/dx_l) (df_j/dx_l)``)."""
    m = residual.shape[-1]
    pairs = [(i, j) for i in range(m) for j in range(i + 1, m)]
    series = residual if not pairs else np.concatenate(
        [residual] + [residual[..., i:i + 1] + residual[..., j:j + 1] for i, j in pairs], axis=-1)
    floor = dt * np.array([jj[i, i] @ noise_var for i in range(m)]
                          + [(jj[i, i] + jj[j, j] + 2 * jj[i, j]) @ noise_var for i, j in pairs])
    spec = spectral_diffusion(series, dt, white_floor=floor)
    g = spec.gamma
    gam = np.diag(g[:m])
    for p, (i, j) in enumerate(pairs):
        gam[i, j] = gam[j, i] = 0.5 * (g[m + p] - g[i] - g[j])
    return _ConstantGamma(gamma=gam, std=spec.gamma_std[:m], limit=spec.gamma_limit[:m])


# --------------------------------------------------------------------------- the identifier
def identify_sde(x, dt, u=None, library: Library | None = None, *, prior: SpikeSlabPrior | None = None,
                 n_iter: int = 2000, burn_in: int = 500, n_chains: int = 1, rng=None,
                 measurement_noise="auto", lag="auto", degree_penalty: float = 2.0) -> IdentifiedSDE:
    """Identify drift and diffusion of an SDE from an ensemble of measured states (Algorithm 1).

    Parameters
    ----------
    x : array_like, shape (n_paths, n_steps + 1, m)
        Measured states, sampled every ``dt``.
    dt : float
        Sampling interval.
    u : array_like, shape (n_paths, n_steps, q), optional
        Control inputs held over each step. The library's control families (``u_k``, ``x_i u_k``) are added
        automatically, so the identifier learns how the control enters.
    library : Library, optional
        Candidate functions; default ``Library.paper(degree=6)`` (1, monomials to degree 6, sgn(x), |x|,
        x_i |x_j|). An unbound library is bound to the data's dimensions.
    prior : SpikeSlabPrior, optional
        Default: weak noise prior (``1e-4``); ``SpikeSlabPrior.paper()`` for the paper's ``1e4``.
    n_iter, burn_in, n_chains : int
        Gibbs chain length, burn-in and number of chains per regression.
    rng : numpy.random.Generator or int, optional
        Seed; each regression gets its own child generator.
    measurement_noise : "auto", None or array_like of shape (m,)
        ``"auto"``: estimate white measurement noise (:func:`masmpc.kramers_moyal.estimate_measurement_noise`)
        and, if detected, use the noise-aware targets; ``None``: assume noise-free data; an array: the known
        noise standard deviation per state.
    lag : "auto" or int
        Increment lag in steps. ``"auto"``: 1 (the paper's one-step Ito targets) for noise-free data, else
        chosen from the estimated noise levels (see ``choose_lag``; at least 2). Noisy data use lagged
        increments against errors-in-variables corrected statistics of the library averaged over each
        increment's interior samples (Hermite-corrected terms, see ``RegressionRows`` and
        :meth:`Library.evaluate_unbiased`), and a constant diffusion from the spectral likelihood of the
        one-step residuals (:func:`masmpc.kramers_moyal.spectral_diffusion`, with its resolvable limit in
        ``IdentifiedSDE.diffusion_limit``); noise-free data with ``lag > 1`` the trapezoid-averaged library
        with the Ito correction (see :mod:`masmpc.kramers_moyal`). Windowed rows overlap; their likelihood
        is calibrated by a Newey-West ratio (see ``hac_inflation``).
    degree_penalty : float
        Prior log-odds penalty (nats) per degree above 1 of a term, a term with a kink (an ``|x_i|`` or
        ``sgn(x_i)`` factor that is not a plain power) counted one degree more: ``P(Z_k = 1) = sigmoid(logit(p0)
        - degree_penalty * (max(deg_k - 1, 0) + kinked_k))``. Not in the paper. Training data from one initial state cover
        a thin tube around one trajectory, on which pairs of degree-3 monomials fit the Lotka-Volterra drift
        as well as the true ``x1, x1*x2`` (log marginal likelihoods within 1-3 nats either way, depending on
        the noise draw); the penalty breaks such ties in favour of the lower-degree model, and a kinked term's
        extra degree those between ``|x3|`` and ``x3`` where x3 seldom crosses 0. 0 gives the paper's common
        Bern(p0) prior.

    Returns
    -------
    IdentifiedSDE

    Raises
    ------
    IdentificationError
        NaN or inf in the data, too few samples, a constant signal, mismatched shapes, an unknown term
        family, a library wider than the number of rows, or a lag below 2 for noisy data.
    """
    t_start = time.perf_counter()
    x, dt, u = _validate(x, dt, u)
    n_paths, n1, m = x.shape
    n_steps = n1 - 1
    q = 0 if u is None else u.shape[-1]
    lib = Library.paper() if library is None else library
    if not isinstance(lib, Library):
        raise IdentificationError(f"library: expected a masmpc.Library, got {type(lib).__name__}")
    if lib.bound and q and lib.n_controls == 0:
        raise IdentificationError(f"library: bound without control terms but u has {q} inputs; pass an unbound "
                                  "library or one built with n_controls")
    lib = lib.bind(m, q)
    if q and not any(f in CONTROL_FAMILIES for f in lib.families) and lib.families != ("custom",):
        lib = Library(families=lib.families + CONTROL_FAMILIES, degree=lib.degree,
                      control_degree=lib.control_degree, normalize=lib.normalize, n_states=m, n_controls=q)
    # measurement noise and lag
    if isinstance(measurement_noise, str):
        if measurement_noise != "auto":
            raise IdentificationError(f"measurement_noise: expected 'auto', None or {m} standard deviations, "
                                      f"got {measurement_noise!r}")
        noise = estimate_measurement_noise(x) if n1 >= 5 else None
        noise_std = np.zeros(m) if noise is None else noise.std
    elif measurement_noise is None:
        noise, noise_std = (estimate_measurement_noise(x) if n1 >= 5 else None), np.zeros(m)
    else:
        noise_std = np.asarray(measurement_noise, dtype=float).reshape(-1)
        if noise_std.shape != (m,) or not np.all(np.isfinite(noise_std)) or np.any(noise_std < 0):
            raise IdentificationError(f"measurement_noise: expected {m} finite values >= 0, got "
                                      f"{measurement_noise!r}")
        noise = estimate_measurement_noise(x) if n1 >= 5 else None
    noisy = bool(np.any(noise_std > 0))
    if isinstance(lag, str):
        if lag != "auto":
            raise IdentificationError(f"lag: expected 'auto' or an integer >= 1, got {lag!r}")
        if noisy and noise is not None:
            lag_ = choose_lag(x, noise_std)
        else:
            lag_ = 2 if noisy else 1  # a given noise level on paths too short to estimate one
    else:
        if not (isinstance(lag, int | np.integer) and 1 <= lag <= n_steps // 2):
            raise IdentificationError(f"lag: expected an integer in [1, n_steps / 2 = {n_steps // 2}], got {lag!r}")
        lag_ = int(lag)
    if noisy and n_steps < 4:
        raise IdentificationError(f"x: noisy data need at least 5 samples per path (the window rows and the "
                                  f"spectral diffusion), got {n1}")
    if noisy and lag_ < 2:
        raise IdentificationError(f"lag: noisy data need a lag >= 2 (the window average uses the samples inside "
                                  f"each increment), got {lag_}")
    weak = noisy or lag_ > 1
    mode = "noisy" if noisy else ("weak" if lag_ > 1 else "ito")
    rows = RegressionRows(lib, x, u, dt, lag_, mode, noise_std ** 2)
    n_rows = rows.n_rows
    N = n_paths * n_rows
    K = lib.n_terms
    if K >= N:
        raise IdentificationError(f"library: {K} terms but only {N} rows of data (n_paths * (n_steps - lag + 1)); "
                                  "expected fewer terms than rows: lower the degree or give more data")
    T = lag_ * dt

    # ---- pass 1: Gram matrix and drift statistics
    t0 = time.perf_counter()
    gram = np.zeros((K, K))
    cross = np.zeros((K, m))
    yty = np.zeros(m)
    jac_sum = np.zeros((K, m))
    gamma_hat = noise.process_cov_dt / dt if noise is not None else np.zeros((m, m))
    # the library rows are kept for the diffusion pass when they fit in _KEEP_ROWS_BYTES (else evaluated again)
    kept: list[np.ndarray] | None = [] if N * K * 8 <= _KEEP_ROWS_BYTES else None
    for sl in rows.chunks():
        Lr = rows.library_rows(sl).reshape(-1, K)
        if kept is not None:
            kept.append(Lr)
        y = rows.targets(sl).reshape(-1, m)
        gram += rows.gram(sl, Lr)
        cross += Lr.T @ y
        yty += np.einsum("ij,ij->j", y, y)
        if weak:
            jac_sum += rows.jacobian_sum(sl)
    t_stats = time.perf_counter() - t0
    keep, dropped = duplicate_columns(gram, lib.names)
    if dropped:
        warnings.warn(f"identify_sde: {len(dropped)} library terms vanish on the data or duplicate an earlier "
                      f"term and were dropped: {', '.join(dropped)}", UserWarning, stacklevel=2)
    if keep.size >= N:
        raise IdentificationError(f"library: {keep.size} independent terms but only {N} rows of data")
    g_keep = gram[np.ix_(keep, keep)]
    if mode == "noisy":
        g_keep = project_gram(g_keep)
    # The sampler always works on columns scaled to unit RMS (for conditioning: degree-6 monomials of
    # states ~ 50 span 20 orders of magnitude). Without normalisation the slab prior is the paper's
    # N(0, sigma^2 v_s I) on the unscaled coefficients, i.e. weights scale^2 on the scaled ones.
    scale = np.sqrt(np.diag(g_keep) / N)
    scale = np.where(scale > 0, scale, 1.0)
    weights = np.ones(keep.size) if lib.normalize else scale ** 2
    if not (isinstance(degree_penalty, int | float | np.floating) and math.isfinite(degree_penalty)
            and degree_penalty >= 0):
        raise IdentificationError(f"degree_penalty: expected a finite number >= 0, got {degree_penalty!r}")
    offsets = -float(degree_penalty) * (np.maximum(lib.degrees[keep] - 1, 0) + lib.kinked[keep]).astype(float)

    def drift_stats_of(cross_):
        shared = SufficientStats(g_keep, cross_[keep], yty, N).scaled(scale)
        return [SufficientStats(shared.gram, shared.cross[:, i:i + 1], shared.yty[i:i + 1], N) for i in range(m)]

    def theta_of(pilot) -> np.ndarray:
        """Unscaled drift coefficients (K, m) of a pilot_drift result."""
        th = np.zeros((K, m))
        for i, (S, t) in enumerate(pilot):
            th[keep[S], i] = t / scale[S]
        return th

    # Weak-form bias: the window-averaged library contains states after t_k, correlated with the process
    # noise of the increment: E[phi_bar (dX - int f dt)] / T = 1/2 grad(phi) Gamma to leading order (for any
    # lag), subtracted from the cross products. Gamma: from the lag-1/lag-2 second differences on clean
    # data; under measurement noise (where those are a small difference of large variances) from the
    # spectral likelihood of the residuals of a pilot drift (greedy support, least squares).
    gamma_w = gamma_hat
    t0 = time.perf_counter()
    if mode == "noisy":
        pilot = pilot_drift(drift_stats_of(cross), prior=prior, weights=weights, offsets=offsets)
        gamma_w = _spectral_gamma(*residual_increments(lib, x, u, dt, theta_of(pilot), noise_std ** 2),
                                  noise_std ** 2, dt).gamma
        # the overlapping windows' likelihood calibration by this Gamma, not the second differences' one
        if noise is not None:
            noise = replace(noise, process_var_dt=np.diag(gamma_w) * dt)
    if weak:
        cross = cross - 0.5 * jac_sum @ gamma_w
    drift_stats = drift_stats_of(cross)
    t_stats += time.perf_counter() - t0

    pairs = diffusion_pairs(m)
    P = len(pairs)
    root = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    child = root.spawn(m + P)
    coef = np.zeros((m + P, K))
    std = np.zeros((m + P, K))
    pip = np.zeros((m + P, K))
    rhat = np.full(m + P, np.nan)
    sigma2 = np.zeros(m + P)
    opts = {"prior": prior, "n_iter": n_iter, "burn_in": burn_in, "n_chains": n_chains}
    t_sampling = 0.0

    def run(j, stats, col, r, rho):
        nonlocal t_sampling
        ts = time.perf_counter()
        G_, b_, yty_, n_ = stats.target(col)
        res = spike_slab(G_ / rho, b_ / rho, yty_ / rho, n_ / rho, rng=r, slab_weights=weights,
                         log_prior_odds=offsets, **opts)
        t_sampling += time.perf_counter() - ts
        coef[j, keep] = res.coef_mean / scale
        std[j, keep] = res.coef_std / scale
        pip[j, keep] = res.pip
        rhat[j] = res.rhat_max
        sigma2[j] = res.sigma2

    rho_f, rho_g = row_inflation(noise, noise_std, lag_, dt, weak, pairs)
    if weak:
        t0 = time.perf_counter()
        pilot = pilot_drift(drift_stats, prior=prior, weights=weights, offsets=offsets)
        rho_f = hac_inflation(rows, drift_stats, pilot, keep, scale, lag_)
        t_stats += time.perf_counter() - t0
    for i in range(m):
        run(i, drift_stats[i], 0, child[i], rho_f[i])

    # ---- pass 2: diffusion statistics with the identified drift removed
    t0 = time.perf_counter()
    cross_g = np.zeros((K, P))
    yty_g = np.zeros(P)
    theta_f = coef[:m].T  # (K, m)
    for c, sl in enumerate(rows.chunks()):
        Lr = rows.library_rows(sl).reshape(-1, K) if kept is None else kept[c]
        inc = rows.increments(sl)
        fhat = (Lr @ theta_f).reshape(inc.shape)
        yg = second_moments(inc - T * fhat, T, noise_std=noise_std if noisy else None).reshape(-1, P)
        cross_g += Lr.T @ yg
        yty_g += np.einsum("ij,ij->j", yg, yg)
    t_stats += time.perf_counter() - t0
    stats_g = SufficientStats(g_keep, cross_g[keep], yty_g, N).scaled(scale)
    for p in range(P):
        run(m + p, stats_g, p, child[m + p], rho_g[p])

    # ---- under measurement noise: the constant diffusion by the spectral likelihood
    # The second moments at lag L carry the noise as 2 s^2 / T, which can bury Gamma (Lotka-Volterra at 5 %:
    # 8 against 0.04); the likelihood of the one-step residuals uses every frequency. A diagonal entry whose
    # regression kept no state-dependent term with a PIP of at least _STRONG_PIP gets that estimate, its
    # Cramer-Rao standard error and PIP 1 (the likelihood selects nothing; R-hat and sigma2 stay those of the
    # regression): under the noise the diagonal regressions' own selections are weak evidence.
    limit = None
    if noisy:
        t0 = time.perf_counter()
        spec = _spectral_gamma(*residual_increments(lib, x, u, dt, coef[:m].T, noise_std ** 2), noise_std ** 2, dt)
        limit = spec.limit
        const = lib.constant_index
        for p, (i, j) in enumerate(pairs):
            strong = np.flatnonzero((coef[m + p] != 0) & (pip[m + p] >= _STRONG_PIP))
            if i == j and const is not None and all(int(k) == const for k in strong):
                coef[m + p], std[m + p], pip[m + p] = 0.0, 0.0, 0.0
                coef[m + p, const], std[m + p, const], pip[m + p, const] = spec.gamma[i, i], spec.std[i], 1.0
        t_stats += time.perf_counter() - t0

    t_lib = rows.t_library
    timings = {"library": t_lib, "statistics": t_stats - t_lib, "sampling": t_sampling,
               "total": time.perf_counter() - t_start}
    return IdentifiedSDE(library=lib, drift_coef=coef[:m], drift_std=std[:m], drift_pip=pip[:m],
                         diffusion_coef=coef[m:], diffusion_std=std[m:], diffusion_pip=pip[m:], pairs=pairs,
                         dt=dt, lag=lag_, noise_std=noise_std, dropped_terms=tuple(dropped), rhat_max=rhat,
                         diffusion_limit=limit,
                         sigma2=sigma2, timings=timings)
