"""Rows of the drift and diffusion regressions of :func:`masmpc.identify_sde` and their statistics.

The Kramers-Moyal rows for clean data (one-step Ito, or trapezoid-averaged windows), the noise-aware
"corrected" rows for data with measurement noise (causal state prediction and errors-in-variables
corrected sufficient statistics), the lag choice, the likelihood calibration of overlapping windows, the
positive-definite projection of a corrected Gram matrix and the removal of duplicate library columns.
Internal to :mod:`masmpc` (the module is private; :mod:`masmpc.identify` uses the names in ``__all__``).
"""

from __future__ import annotations

import math
import time

import numpy as np

from .gibbs import greedy_support
from .library import Library

__all__ = ["RegressionRows", "choose_lag", "duplicate_columns", "hac_inflation", "project_gram",
           "row_inflation"]

_ROWS_PER_CHUNK_TIMES_K = 4_000_000  # about 32 MB of library per chunk
#: Samples of the causal state prediction of the noise-aware ("corrected") rows, per step of lag. Wider
#: windows lower the regressor noise (s^2 sum w^2 ~ 9 s^2 / W) but raise the extrapolation error (how the
#: value was chosen: docs/decisions.md, masmpc).
_SMOOTHER_WIDTH = 3.75


def choose_lag(x: np.ndarray, noise_std: np.ndarray) -> int:
    """Lag for noisy data.

    L0 is the number of steps over which the drift moves a state by the measurement noise ``s_i / sqrt(2)``
    (the largest over the states, clipped to [2, n_steps / 20]; the drift displacement per step is
    estimated from increments over n_steps / 20 steps, whose noise part is small). The corrected rows
    remove the regressor noise, so longer lags pay (target noise ``2 s^2 / T^2``) as long as the process
    noise accrued between the predicting samples and the window centre, about ``Gamma_ii L dt``, an
    errors-in-variables part the Hermite correction does not remove, stays below the measurement noise.
    The lag is ``4 L0`` if ``s_i^2 / (2 Gamma_ii dt) >= 4 L0`` for every state with an upper bound of
    ``Gamma_ii dt`` (:func:`_process_var_upper`), else L0; at most ``n_steps / (2 (1 + _SMOOTHER_WIDTH))``
    so that half of every path remains for rows (the factor 4: docs/decisions.md, masmpc).
    """
    n_steps = x.shape[1] - 1
    M = max(n_steps // 20, 2)
    per_step = np.sqrt(np.mean((x[:, M:] - x[:, :-M]) ** 2, axis=(0, 1))) / M
    ratio = noise_std / np.sqrt(2.0) / np.maximum(per_step, 1e-300)
    lag = int(min(max(int(round(float(np.max(ratio)))), 2), M))
    if np.all(noise_std ** 2 >= 2 * 4 * lag * _process_var_upper(x)):
        lag *= 4
    return int(max(1, min(lag, n_steps // int(math.ceil(2 * (1 + _SMOOTHER_WIDTH))))))


def _process_var_upper(x: np.ndarray, lag: int = 10) -> np.ndarray:
    """Upper bound (mean + 3 standard errors over paths) of ``Gamma_ii dt`` per state, robust to white
    measurement noise: second differences ``D_L = x~_{k+L} - 2 x~_k + x~_{k-L}`` have variance
    ``6 s^2 + 2 L Gamma dt`` plus drift-curvature terms of order ``(x'' (L dt)^2)^2``, so
    ``(Var D_L - Var D_1) / (2 (L - 1))`` estimates ``Gamma dt`` (lag 10 instead of 2 as in
    :func:`estimate_measurement_noise`, so that the process part is not swamped by the noise part).
    Infinite for a single path or too short paths (no standard error: no lag extension)."""
    n_paths, n1, m = x.shape
    if n_paths < 2 or n1 <= 2 * lag + 2:
        return np.full(m, np.inf)
    d1 = x[:, lag + 1:n1 - lag + 1] - 2 * x[:, lag:n1 - lag] + x[:, lag - 1:n1 - lag - 1]
    dl = x[:, 2 * lag:] - 2 * x[:, lag:n1 - lag] + x[:, :n1 - 2 * lag]
    g = (np.mean(dl ** 2, axis=1) - np.mean(d1 ** 2, axis=1)) / (2 * (lag - 1))  # (n_paths, m)
    return np.maximum(g.mean(axis=0) + 3 * g.std(axis=0, ddof=1) / math.sqrt(n_paths), 0.0)


def row_inflation(noise, noise_std, lag: int, dt: float, weak: bool, pairs):
    """Variance inflation of the overlapping windowed rows, per drift and diffusion regression.

    With lag L every increment overlaps L - 1 others. The process-noise part of the drift residual
    (variance Gamma_ii / T) is then correlated over L rows (long-run variance factor L); the
    measurement-noise part (2 s_i^2 / T^2) telescopes (factor ~0 at the low frequencies of the library)
    and is counted with factor 1. Products of residuals: factors 2L/3 (process), 3/2 (measurement), 1
    (cross). Dividing the sufficient statistics by the factor (clipped to [1, L]) makes the Gaussian
    likelihood count effectively independent rows, so correlated residuals do not pass for evidence.
    """
    m = noise_std.shape[0]
    if not weak or lag == 1 or noise is None:
        return np.ones(m), np.ones(len(pairs))
    T = lag * dt
    gam = np.maximum(noise.process_var_dt / dt, 1e-300)
    vp = gam / T
    vm = 2 * noise_std ** 2 / T ** 2
    rho_f = np.clip((vp * lag + vm) / (vp + vm), 1.0, lag)
    rho_g = []
    for i, j in pairs:
        ap, am = math.sqrt(gam[i] * gam[j]), 2 * noise_std[i] * noise_std[j] / T
        tot = (ap + am) ** 2
        rho_g.append(float(np.clip((ap ** 2 * 2 * lag / 3 + am ** 2 * 1.5 + 2 * ap * am) / tot, 1.0, lag)))
    return rho_f, np.asarray(rho_g)


def hac_inflation(rows, x, drift_stats, keep, scale, weights, offsets, prior, lag, T):
    """Calibrate the likelihood of windowed (overlapping, noisy) drift rows, per equation.

    The Gaussian likelihood treats rows as independent, but windowed residuals are correlated: the
    process noise over L overlapping rows (too confident by up to L), the measurement noise
    ``(e_{k+L} - e_k)`` telescopes along a path (too cautious for slowly varying terms). For a pilot
    support (greedy forward selection) the least-squares coefficients get a heteroscedasticity and
    autocorrelation consistent (Newey-West, Bartlett weights over 2L rows) covariance along each path; the
    ratio rho of its variances to the independent-rows ones (geometric mean over the pilot terms, clipped
    to [1/50, L]) divides the sufficient statistics, so the posterior spread matches the sandwich one
    (Newey & West, Econometrica 55 (1987) 703; the same idea as tempered or "effective sample size"
    likelihoods).
    """
    m = len(drift_stats)
    n_paths = x.shape[0]
    supports, thetas, ginv = [], [], []
    for st in drift_stats:
        G, b, yty, n = st.target(0)
        z = greedy_support(G, b, yty, n, prior=prior, slab_weights=weights, log_prior_odds=offsets)
        S = np.flatnonzero(z)
        supports.append(S)
        if S.size:
            Gs = G[np.ix_(S, S)]
            thetas.append(np.linalg.solve(Gs, b[S]))
            ginv.append(np.linalg.inv(Gs))
        else:
            thetas.append(np.zeros(0))
            ginv.append(np.zeros((0, 0)))
    union = np.unique(np.concatenate([s for s in supports] + [np.zeros(0, dtype=int)])).astype(int)
    if union.size == 0:
        return np.ones(m)
    sub = RegressionRows(rows.library.select(keep[union]), rows.x, rows.u, rows.dt, rows.lag, rows.mode,
                         rows.measurement_var)
    pos = {int(k): j for j, k in enumerate(union)}
    bw = 2 * lag
    hac = [np.zeros((s.size, s.size)) for s in supports]
    iid = [np.zeros((s.size, s.size)) for s in supports]
    for sl in sub.chunks():
        Phi = sub.library_rows(sl) / scale[union]  # (c, n_rows, |union|), scaled columns
        y3 = sub.targets(sl)
        for i, S in enumerate(supports):
            if S.size == 0:
                continue
            cols = [pos[int(k)] for k in S]
            P = Phi[..., cols]
            r = y3[..., i] - P @ thetas[i]
            sc = P * r[..., None]  # scores (c, n_rows, h)
            iid[i] += np.einsum("pk,pkh,pkg->hg", r ** 2, P, P) / 1.0
            acc = np.einsum("pkh,pkg->hg", sc, sc)
            for ell in range(1, bw + 1):
                w = 1.0 - ell / (bw + 1)
                c_ = np.einsum("pkh,pkg->hg", sc[:, :-ell], sc[:, ell:])
                acc += w * (c_ + c_.T)
            hac[i] += acc
    rho = np.ones(m)
    for i, S in enumerate(supports):
        if S.size == 0:
            continue
        v_hac = np.diag(ginv[i] @ hac[i] @ ginv[i])
        v_iid = np.diag(ginv[i] @ iid[i] @ ginv[i])
        ratio = v_hac / np.maximum(v_iid, 1e-300)
        rho[i] = float(np.clip(np.exp(np.mean(np.log(np.maximum(ratio, 1e-300)))), 1.0 / 50, lag))
    del n_paths
    return rho


# --------------------------------------------------------------------------- rows
class RegressionRows:
    """Library rows and drift targets of chunks of paths.

    Row k has the target ``(x_{k+L} - x_k) / (L dt)`` and, by ``mode``:

    * ``"ito"``: the library at ``x_k`` (the paper's one-step Kramers-Moyal form for L = 1);
    * ``"weak"``: the library averaged over the window with the trapezoidal rule (see
      :mod:`masmpc.kramers_moyal`; needs the 1/2 grad(phi) Gamma correction);
    * ``"corrected"`` (noisy data): errors-in-variables corrected statistics at a causally predicted state.
      The state at the window centre ``k + L/2`` is predicted by a least-squares quadratic in time fitted to
      the ``W = _SMOOTHER_WIDTH * L`` samples ``x~_{k-W} .. x~_{k-1}`` before the window, ``x^ = sum_j w_j
      x~_{k-j}``. It uses no sample of the increment, so its noise is independent of the target noise
      ``e_{k+L} - e_k`` and (Ito) of the process noise of the window. Its own measurement noise, Gaussian
      with variance ``s^2 sum_j w_j^2``, is removed by evaluating every term with scaled Hermite
      polynomials (:meth:`Library.evaluate_unbiased`) and the Gram matrix from the products of pairs of
      terms evaluated the same way (``phi_j phi_k`` is itself a term), which gives unbiased sufficient
      statistics ``sum phi phi^T`` and ``sum phi y`` at any regressor-noise level: the corrected score /
      corrected least squares of measurement-error models (Fuller, Measurement Error Models, 1987, ch. 3;
      Stefanski, Biometrika 76 (1989) 583; Nakamura, Biometrika 77 (1990) 127). Plain evaluation at
      noisy states instead attenuates exactly the small cross-path differences that tell candidate
      supports apart when all paths start from one state. The corrected Gram matrix is made positive
      definite by :func:`project_gram`. The control is averaged over the window (it is exact). Costs: an
      O((W dt)^3) extrapolation error and rows starting at k = W.
    """

    def __init__(self, library: Library, x, u, dt, lag, mode: str, noise_var=None):
        self.library, self.x, self.u, self.dt, self.lag, self.mode = library, x, u, dt, lag, mode
        self.weak = mode == "weak"
        n = x.shape[1] - 1
        self.products = None
        self.first = 0
        self.measurement_var = noise_var
        if mode == "corrected":
            self.first = _smoother_width(lag)
            self.offsets, self.weights = _causal_smoother(lag, self.first)
            self.noise_var = np.asarray(noise_var, dtype=float) * float(self.weights @ self.weights)
            self.products = library.products()
        self.n_rows = n - lag + 1 - self.first
        self.t_library = 0.0
        self.path_sums = None

    def _predicted_inputs(self, sl):
        """Causally predicted states at the window centres and window-mean controls of the rows."""
        x = self.x[sl]
        L, nr, k0 = self.lag, self.n_rows, self.first
        xh = np.zeros((x.shape[0], nr, x.shape[2]))
        for o_, w_ in zip(self.offsets, self.weights, strict=True):
            xh += w_ * x[:, k0 + o_:k0 + o_ + nr]
        uc = None
        if self.u is not None:
            k = np.arange(k0, k0 + nr)
            cu = np.concatenate([np.zeros_like(self.u[sl][:, :1]), np.cumsum(self.u[sl], axis=1)], axis=1)
            uc = (cu[:, k + L] - cu[:, k]) / L
        return xh, uc

    def gram(self, sl, rows: np.ndarray | None = None) -> np.ndarray:
        """Sum over the rows of the chunk of ``phi phi^T``, shape (K, K).

        ``rows``: the chunk's :meth:`library_rows` when the caller has them (not evaluated again). In
        ``"corrected"`` mode the unbiased estimate from the product terms; their per-path sums are kept
        in ``path_sums`` (n_chunk, n_products) for :func:`project_gram`.
        """
        if self.mode != "corrected":
            Lr = (self.library_rows(sl) if rows is None else rows).reshape(-1, self.library.n_terms)
            return Lr.T @ Lr
        t0 = time.perf_counter()
        plib, index = self.products
        xh, uc = self._predicted_inputs(sl)
        self.path_sums = plib.evaluate_unbiased(xh, uc, self.noise_var).sum(axis=1)
        self.t_library += time.perf_counter() - t0
        return self.path_sums.sum(axis=0)[index]

    def targets(self, sl) -> np.ndarray:
        """Drift targets ``(x_{k+L} - x_k) / T`` of the rows, shape (n_chunk, n_rows, m)."""
        k0, L, nr = self.first, self.lag, self.n_rows
        x = self.x[sl]
        return (x[:, k0 + L:k0 + L + nr] - x[:, k0:k0 + nr]) / (L * self.dt)

    def increments(self, sl) -> np.ndarray:
        """``x_{k+L} - x_k`` of the rows, shape (n_chunk, n_rows, m)."""
        return self.targets(sl) * (self.lag * self.dt)

    def chunks(self):
        n_paths, n1, _ = self.x.shape
        K = self.library.n_terms if self.products is None else max(self.library.n_terms,
                                                                       self.products[0].n_terms)
        per = max(1, int(_ROWS_PER_CHUNK_TIMES_K // (n1 * K * (2 if self.u is not None else 1))))
        for s in range(0, n_paths, per):
            yield slice(s, min(s + per, n_paths))

    def jacobian_sum(self, sl, stride: int = 5) -> np.ndarray:
        """Sum over the rows of the chunk of d phi / dx at the window centres, shape (K, m).

        Evaluated on every ``stride``-th row and scaled up (the sum is smooth along the paths).
        """
        t0 = time.perf_counter()
        n = self.x.shape[1] - 1
        n_rows = n - self.lag + 1
        idx = np.arange(0, n_rows, stride)
        centre = idx + self.lag // 2
        xs = self.x[sl][:, centre]
        us = None if self.u is None else self.u[sl][:, np.minimum(centre, n - 1)]
        jx, _ = self.library.jacobian(xs, us)
        out = jx.sum(axis=(0, 1))
        # d sgn(x_i) / dx_i = 2 delta(x_i) is 0 almost everywhere but not in expectation: paths that cross
        # x_i = 0 inside a window make sgn correlated with the noise. Kernel estimate of the delta
        # (Gaussian, Silverman bandwidth) for terms with a bare sgn(x_i) factor: 2 K_h(x_i) phi sgn(x_i).
        e, o, _ = self.library._arrays()
        bare = (e == 0) & (o == 1)
        if bare.any():
            phi = self.library.evaluate(xs, us).reshape(-1, len(self.library.terms))
            xf = xs.reshape(-1, xs.shape[-1])
            for i in np.flatnonzero(bare.any(axis=0)):
                sd = float(self.x[..., i].std())
                h = 1.06 * sd * self.x[..., i].size ** -0.2
                kern = np.exp(-0.5 * (xf[:, i] / h) ** 2) / (h * math.sqrt(2 * math.pi))
                ks = bare[:, i]
                out[ks, i] += 2 * (kern * np.sign(xf[:, i])) @ phi[:, ks]
        out *= n_rows / idx.size
        self.t_library += time.perf_counter() - t0
        return out

    def library_rows(self, sl) -> np.ndarray:
        """(n_chunk, n_rows, K)."""
        t0 = time.perf_counter()
        x = self.x[sl]
        u = None if self.u is None else self.u[sl]
        n = x.shape[1] - 1
        L = self.lag
        if self.mode == "corrected":
            xh, uc = self._predicted_inputs(sl)
            out = self.library.evaluate_unbiased(xh, uc, self.noise_var)
        elif not self.weak:
            out = self.library.evaluate(x[:, :n - L + 1], None if u is None else u[:, :n - L + 1])
        else:
            if u is None:
                nodes = self.library.evaluate(x, None)
                A = 0.5 * (nodes[:, :-1] + nodes[:, 1:])
            else:
                A = 0.5 * (self.library.evaluate(x[:, :-1], u) + self.library.evaluate(x[:, 1:], u))
            c = np.cumsum(A, axis=1)
            n_rows = n - L + 1
            out = c[:, L - 1:L - 1 + n_rows].copy()
            out[:, 1:] -= c[:, :n_rows - 1]
            out /= L
        self.t_library += time.perf_counter() - t0
        return out


def _smoother_width(lag: int) -> int:
    """Samples W of the causal prediction for lag L (see ``_SMOOTHER_WIDTH``)."""
    return int(round(_SMOOTHER_WIDTH * lag))


def _causal_smoother(lag: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Offsets ``-W .. -1`` (relative to row k) and weights of the least-squares quadratic in time through
    those samples, evaluated at the window centre ``k + L/2``."""
    off = np.arange(-width, 0)
    tau = (off - lag / 2) / (width + lag / 2)
    X = np.stack([tau ** p for p in range(3)], axis=1)
    w = np.linalg.solve(X.T @ X, X.T)[0]  # row of the hat matrix at tau = 0 (the centre)
    return off, w


def project_gram(gram: np.ndarray, per_path: np.ndarray, n_se: float = 3.0, floor: float = 1e-12):
    """Positive definite Gram matrix from the errors-in-variables corrected one.

    The corrected Gram matrix is unbiased but not positive definite by construction: in directions the
    library barely resolves on the data its sampling error can exceed its value, and a support spanning
    such a direction would get a spuriously good fit. The eigenvalues of its unit-diagonal form are
    raised to at least ``n_se`` standard errors, estimated from the spread of the per-path contributions
    (paths are independent; ``per_path`` has shape (n_paths, K, K)), and to ``floor`` times the largest.
    This shrinks the fit in unresolvable directions only, like a ridge there.
    """
    d = np.sqrt(np.maximum(np.diag(gram), 1e-300))
    lam, vec = np.linalg.eigh(gram / np.outer(d, d))
    P = per_path.shape[0]
    se = np.zeros_like(lam)
    if P > 1:
        q = np.einsum("ik,pij,jk->pk", vec, per_path / np.outer(d, d), vec, optimize=True)
        se = q.std(axis=0, ddof=1) * math.sqrt(P)
    lam = np.maximum(lam, np.maximum(n_se * se, floor * lam.max()))
    return (vec * lam) @ vec.T * np.outer(d, d)


def duplicate_columns(gram: np.ndarray, names, tol: float = 1e-9):
    """Columns that vanish on the data or duplicate an earlier kept column (|correlation| > 1 - tol)."""
    d = np.sqrt(np.maximum(np.diag(gram), 0.0))
    keep: list[int] = []
    drop: list[int] = []
    for j in range(gram.shape[0]):
        if d[j] <= 1e-300 * max(d.max(), 1.0):
            drop.append(j)
            continue
        if keep:
            k = np.asarray(keep)
            corr = np.abs(gram[k, j]) / (d[k] * d[j])
            if np.any(corr > 1 - tol):
                drop.append(j)
                continue
        keep.append(j)
    return np.asarray(keep, dtype=int), [names[j] for j in drop]
