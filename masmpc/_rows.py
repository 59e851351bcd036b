"""Rows of the drift and diffusion regressions of :func:`masmpc.identify_sde` and their statistics.

The Kramers-Moyal rows for clean data (one-step Ito, or trapezoid-averaged windows), the noise-aware
"noisy" rows for data with measurement noise (window averages of the library over the interior samples of
each increment, with errors-in-variables corrected sufficient statistics), the lag choice, the likelihood
calibration of overlapping windows, the positive-definite floor of a corrected Gram matrix, the one-step
residual increments of a drift and the removal of duplicate library columns.
Internal to :mod:`masmpc` (the module is private; :mod:`masmpc.identify` uses the names in ``__all__``).
"""

from __future__ import annotations

import math
import time

import numpy as np

from .errors import IdentificationError
from .gibbs import greedy_support
from .library import Library

__all__ = ["RegressionRows", "choose_lag", "duplicate_columns", "hac_inflation", "pilot_drift", "project_gram",
           "residual_increments", "row_inflation"]

_ROWS_PER_CHUNK_TIMES_K = 4_000_000  # about 32 MB of library per chunk
#: The noisy rows' Gram correction is summed over every r-th sample, weighted by r (unbiased; its product terms
#: are the costly part of a noisy identification: 1119 of them for Lorenz's 103 terms). Measured:
#: docs/decisions.md, masmpc ("Measurement noise").
_CORRECTION_STRIDE = 4
#: The longest lag is this fraction of a path (so a path holds at least ten disjoint windows).
_MAX_LAG_FRACTION = 10


def choose_lag(x: np.ndarray, noise_std: np.ndarray) -> int:
    """Lag for noisy data.

    L0 is the number of steps over which the drift moves a state by the measurement noise ``s_i / sqrt(2)``
    (the largest over the states, clipped to [2, n_steps / 20]; the drift displacement per step is
    estimated from increments over n_steps / 20 steps, whose noise part is small). The noisy rows remove
    the regressor noise, so longer lags pay (target noise ``2 s^2 / T^2``) while the process noise over a
    window, ``Gamma_ii L dt``, stays below the measurement noise (it enters the window average of the
    library and is removed only to first order, by the ``grad(phi) Gamma / 2`` correction). The lag is
    ``4 L0`` if ``s_i^2 / (2 Gamma_ii dt) >= 4 L0`` for every state with an upper bound of ``Gamma_ii dt``
    (:func:`_process_var_upper`), else L0; at most ``n_steps / _MAX_LAG_FRACTION`` (the factor 4:
    docs/decisions.md, masmpc).
    """
    n_steps = x.shape[1] - 1
    M = max(n_steps // 20, 2)
    per_step = np.sqrt(np.mean((x[:, M:] - x[:, :-M]) ** 2, axis=(0, 1))) / M
    ratio = noise_std / np.sqrt(2.0) / np.maximum(per_step, 1e-300)
    lag = int(min(max(int(round(float(np.max(ratio)))), 2), M))
    if np.all(noise_std ** 2 >= 2 * 4 * lag * _process_var_upper(x)):
        lag *= 4
    return int(max(2, min(lag, n_steps // _MAX_LAG_FRACTION)))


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


def hac_inflation(rows, drift_stats, pilot, keep, scale, lag):
    """Calibrate the likelihood of windowed (overlapping, noisy) drift rows, per equation.

    The Gaussian likelihood treats rows as independent, but windowed residuals are correlated: the
    process noise over L overlapping rows (too confident by up to L), the measurement noise
    ``(e_{k+L} - e_k)`` telescopes along a path (too cautious for slowly varying terms). For the pilot
    drift ``pilot`` (:func:`pilot_drift` of ``drift_stats``: a greedy support and its least-squares
    coefficients per equation) the coefficients get a heteroscedasticity and autocorrelation consistent
    (Newey-West, Bartlett weights over 2L rows) covariance along each path; the
    ratio rho of its variances to the independent-rows ones (geometric mean over the pilot terms, clipped
    to [1/50, L]) divides the sufficient statistics, so the posterior spread matches the sandwich one
    (Newey & West, Econometrica 55 (1987) 703; the same idea as tempered or "effective sample size"
    likelihoods).
    """
    m = len(drift_stats)
    supports, thetas, ginv = [], [], []
    for st, (S, theta) in zip(drift_stats, pilot, strict=True):
        supports.append(S)
        thetas.append(theta)
        ginv.append(np.linalg.inv(st.target(0)[0][np.ix_(S, S)]) if S.size else np.zeros((0, 0)))
    union = np.unique(np.concatenate(supports + [np.zeros(0, dtype=int)])).astype(int)
    if union.size == 0:
        return np.ones(m)
    sub = RegressionRows(rows.library.select(keep[union]), rows.x, rows.u, rows.dt, rows.lag, rows.mode,
                         rows.noise_var)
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
            iid[i] += np.einsum("pk,pkh,pkg->hg", r ** 2, P, P)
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
    return rho


# --------------------------------------------------------------------------- rows
class RegressionRows:
    """Library rows and drift targets of chunks of paths.

    Row k has the target ``(x_{k+L} - x_k) / (L dt)`` and, by ``mode``:

    * ``"ito"``: the library at ``x_k`` (the paper's one-step Kramers-Moyal form for L = 1);
    * ``"weak"``: the library averaged over the window with the trapezoidal rule (see
      :mod:`masmpc.kramers_moyal`; needs the 1/2 grad(phi) Gamma correction);
    * ``"noisy"`` (data with measurement noise, L >= 2): the library averaged over the interior samples
      ``x~_{k+1} .. x~_{k+L-1}`` of the window. The average of ``f`` over them equals the increment's mean
      drift up to ``-f'' L dt^2 / 12`` (L times the trapezoid's quadrature error: relative ``T dt / (12
      tau^2)`` for a drift that changes on a time scale tau, 3e-6 for Lotka-Volterra at L = 36), and it uses
      neither end sample, so its
      measurement noise is independent of the target noise ``e_{k+L} - e_k`` (a weak form in the spirit of
      weak SINDy, Messenger & Bortz, J. Comput. Phys. 443 (2021) 110525). Its own noise is removed by
      evaluating every term with scaled Hermite polynomials (:meth:`Library.evaluate_unbiased`), and the
      Gram matrix is corrected at the samples two terms share, from the products of pairs of terms
      evaluated the same way (``phi_j phi_k`` is itself a term): unbiased sufficient statistics ``sum phi
      phi^T`` and ``sum phi y`` at any regressor-noise level, the corrected score / corrected least squares
      of measurement-error models (Fuller, Measurement Error Models, 1987, ch. 3; Stefanski, Biometrika 76
      (1989) 583; Nakamura, Biometrika 77 (1990) 127). Like the trapezoid, the average contains states
      after ``t_k``, correlated with the process noise of the increment: ``identify_sde`` subtracts the
      ``1/2 grad(phi) Gamma`` it causes. Pure control terms are the exact window means (u is known);
      mixed terms take at sample j the mean of ``u_{j-1}`` and ``u_j``.
    """

    def __init__(self, library: Library, x, u, dt, lag, mode: str, noise_var=None):
        self.library, self.x, self.u, self.dt, self.lag, self.mode = library, x, u, dt, lag, mode
        self.weak = mode in ("weak", "noisy")
        n = x.shape[1] - 1
        self.products = None
        self.noise_var = None if noise_var is None else np.asarray(noise_var, dtype=float)
        if mode == "noisy":
            if lag < 2:
                raise IdentificationError(f"lag: the noisy rows need lag >= 2, got {lag}")
            self.products = library.products()
        self.n_rows = n - lag + 1
        self.t_library = 0.0
        self._nodes = None  # (chunk start, stop, H): the noisy mode's node values of the chunk last evaluated
        self._bandwidth = None  # per state, of the sgn terms' kernel in jacobian_sum

    def _node_controls(self, sl):
        """The control at the interior samples 1 .. n - 1: the mean of the steps on either side."""
        return None if self.u is None else 0.5 * (self.u[sl][:, :-1] + self.u[sl][:, 1:])

    def _node_values(self, sl) -> np.ndarray:
        """The Hermite-corrected library at the interior samples 1 .. n - 1 of the chunk, (c, n - 1, K); kept for
        the chunk last asked (``library_rows`` and ``gram`` both need it)."""
        key = (sl.start, sl.stop)
        if self._nodes is None or self._nodes[0] != key:
            H = self.library.evaluate_unbiased(self.x[sl][:, 1:-1], self._node_controls(sl), self.noise_var)
            self._nodes = (key, H)
        return self._nodes[1]

    def _window_counts(self) -> np.ndarray:
        """How many rows have sample j (1 .. n - 1) inside their window, shape (n - 1,)."""
        n, L = self.x.shape[1] - 1, self.lag
        j = np.arange(1, n)
        return (np.minimum(j - 1, n - L) - np.maximum(j - L + 1, 0) + 1).clip(min=0).astype(float)

    def gram(self, sl, rows: np.ndarray | None = None) -> np.ndarray:
        """Sum over the rows of the chunk of ``phi phi^T``, shape (K, K).

        ``rows``: the chunk's :meth:`library_rows` when the caller has them (not evaluated again). In
        ``"noisy"`` mode the product of two window averages holds ``w^2 sum_j H_a(x~_j) H_b(x~_j)`` from the
        samples they share, whose expectation exceeds ``phi_a phi_b`` there by the noise; that part is
        replaced by the unbiased product term ``H_ab(x~_j)``.
        """
        K = self.library.n_terms
        Lr = (self.library_rows(sl) if rows is None else rows).reshape(-1, K)
        G = Lr.T @ Lr
        if self.mode != "noisy":
            return G
        t0 = time.perf_counter()
        r = _CORRECTION_STRIDE
        x = self.x[sl][:, 1:-1:r]
        uj = self._node_controls(sl)
        uj = None if uj is None else uj[:, ::r]
        c = np.tile(self._window_counts()[::r] * (r / float(self.lag - 1) ** 2), x.shape[0])
        H = self._node_values(sl)[:, ::r].reshape(-1, K)
        plib, index = self.products
        Hp = plib.evaluate_unbiased(x, uj, self.noise_var).reshape(-1, plib.n_terms)
        G -= (H * c[:, None]).T @ H - (c @ Hp)[index]
        self.t_library += time.perf_counter() - t0
        return G

    def targets(self, sl) -> np.ndarray:
        """Drift targets ``(x_{k+L} - x_k) / T`` of the rows, shape (n_chunk, n_rows, m)."""
        L, nr = self.lag, self.n_rows
        x = self.x[sl]
        return (x[:, L:L + nr] - x[:, :nr]) / (L * self.dt)

    def increments(self, sl) -> np.ndarray:
        """``x_{k+L} - x_k`` of the rows, shape (n_chunk, n_rows, m)."""
        return self.targets(sl) * (self.lag * self.dt)

    def chunks(self):
        n_paths, n1, _ = self.x.shape
        # the noisy Gram correction evaluates the product terms on every _CORRECTION_STRIDE-th sample
        K = self.library.n_terms if self.products is None else max(
            self.library.n_terms, self.products[0].n_terms // _CORRECTION_STRIDE)
        per = max(1, int(_ROWS_PER_CHUNK_TIMES_K // (n1 * K * (2 if self.u is not None else 1))))
        for s in range(0, n_paths, per):
            yield slice(s, min(s + per, n_paths))

    def jacobian_sum(self, sl, stride: int = 20) -> np.ndarray:
        """Sum over the rows of the chunk of d phi / dx at the window centres, shape (K, m).

        Evaluated on every ``stride``-th row and scaled up (the sum is smooth along the paths). On noisy data
        at the measured states, without a Hermite correction (``E[3 x~^2] = 3 x^2 + 3 s^2``): the error is
        of order ``s^2 Gamma`` in the ``grad(phi) Gamma / 2`` correction it serves, second order.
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
            if self._bandwidth is None:  # Silverman's, from every sample of the state (once, not per chunk)
                self._bandwidth = 1.06 * self.x.reshape(-1, self.x.shape[-1]).std(axis=0) * \
                    (self.x.size // self.x.shape[-1]) ** -0.2
            for i in np.flatnonzero(bare.any(axis=0)):
                h = float(self._bandwidth[i])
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
        n_rows = n - L + 1
        if self.mode == "noisy":
            H = self._node_values(sl)
            c = np.concatenate([np.zeros_like(H[:, :1]), np.cumsum(H, axis=1)], axis=1)
            out = (c[:, L - 1:L - 1 + n_rows] - c[:, :n_rows]) / (L - 1)  # samples k+1 .. k+L-1
            if u is not None:
                e, o, cp = self.library._arrays()
                pure = np.flatnonzero(~(e.any(axis=1) | o.any(axis=1)) & cp.any(axis=1))
                if pure.size:
                    uu = np.prod(u[:, :, None, :] ** cp[pure][None, None], axis=-1)  # (c, n, n_pure)
                    cu = np.concatenate([np.zeros_like(uu[:, :1]), np.cumsum(uu, axis=1)], axis=1)
                    out[..., pure] = (cu[:, L:L + n_rows] - cu[:, :n_rows]) / L
        elif not self.weak:
            out = self.library.evaluate(x[:, :n - L + 1], None if u is None else u[:, :n - L + 1])
        else:
            if u is None:
                nodes = self.library.evaluate(x, None)
                A = 0.5 * (nodes[:, :-1] + nodes[:, 1:])
            else:
                A = 0.5 * (self.library.evaluate(x[:, :-1], u) + self.library.evaluate(x[:, 1:], u))
            c = np.cumsum(A, axis=1)
            out = c[:, L - 1:L - 1 + n_rows].copy()
            out[:, 1:] -= c[:, :n_rows - 1]
            out /= L
        self.t_library += time.perf_counter() - t0
        return out


def residual_increments(library: Library, x, u, dt: float, theta: np.ndarray, noise_var: np.ndarray,
                        stride: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """One-step residuals ``x~_{k+1} - x~_k - f(x~_k, u_k) dt`` of the drift ``f = phi theta``, and what the
    measurement noise adds to them through ``f``.

    The library is evaluated at the measured states with the Hermite correction (``noise_var``, the noise
    variance per state), so ``E f(x~) = f(x)`` for polynomial terms: a plain evaluation would leave a smooth
    bias (``3 s^2 x`` for ``x^3``), low-frequency power that the spectral likelihood reads as diffusion. What
    remains is ``dt grad(f) e_k``, white: the second result is the mean over the samples (every ``stride``-th)
    of ``(df_i/dx_l) (df_j/dx_l)``, shape (m, m, m), from which the white floor of a series is computed.

    Returns
    -------
    residual : ndarray, shape (n_paths, n_steps, m)
    jj : ndarray, shape (m, m, m)
    """
    n_paths, n1, m = x.shape
    K = library.n_terms
    out = np.empty((n_paths, n1 - 1, m))
    jj = np.zeros((m, m, m))
    count = 0
    per = max(1, int(_ROWS_PER_CHUNK_TIMES_K // (n1 * K)))
    for s in range(0, n_paths, per):
        sl = slice(s, min(s + per, n_paths))
        xs = x[sl]
        us = None if u is None else u[sl]
        f = library.evaluate_unbiased(xs[:, :-1], us, noise_var) @ theta
        out[sl] = xs[:, 1:] - xs[:, :-1] - f * dt
        jx, _ = library.jacobian(xs[:, :-1:stride], None if us is None else us[:, ::stride])
        J = np.einsum("...kl,ki->...il", jx, theta).reshape(-1, m, m)  # df_i / dx_l
        jj += np.einsum("nil,njl->ijl", J, J)
        count += J.shape[0]
    return out, jj / max(count, 1)


def pilot_drift(stats, *, prior, weights, offsets) -> list[tuple[np.ndarray, np.ndarray]]:
    """A quick drift per equation: greedy forward selection on the marginal likelihood, then least squares.

    ``stats``: one :class:`~masmpc.gibbs.SufficientStats` per equation (scaled columns). Returns, per
    equation, the selected columns and their least-squares coefficients on the scaled columns.
    """
    out = []
    for st in stats:
        G, b, yty, n = st.target(0)
        S = np.flatnonzero(greedy_support(G, b, yty, n, prior=prior, slab_weights=weights, log_prior_odds=offsets))
        out.append((S, np.linalg.solve(G[np.ix_(S, S)], b[S]) if S.size else np.zeros(0)))
    return out


def project_gram(gram: np.ndarray, floor: float = 1e-12) -> np.ndarray:
    """The corrected Gram matrix with the eigenvalues of its unit-diagonal form raised to ``floor`` times the
    largest.

    The errors-in-variables corrected Gram matrix is unbiased but not positive definite by construction;
    the correction of the noisy rows is a ``1 / (L - 1)`` share of the noise power, so this floor only
    guards the Cholesky and eigen factorisations. (A floor at three standard errors of the per-path spread,
    used with the earlier causal rows, shrank the directions a few far-travelling paths span and let
    spurious terms in: docs/decisions.md, masmpc.)
    """
    d = np.sqrt(np.maximum(np.diag(gram), 1e-300))
    lam, vec = np.linalg.eigh(gram / np.outer(d, d))
    lam = np.maximum(lam, floor * lam.max())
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
