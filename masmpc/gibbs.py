"""Discontinuous spike-and-slab Gibbs sampler on sufficient statistics (paper, section 2.2).

Model (one regression ``y = L theta + eps``, N rows, K candidate terms)::

    eps ~ N(0, sigma^2 I),  theta_k = 0 if Z_k = 0 (Dirac spike),
    theta_r | Z, v_s, sigma^2 ~ N(0, sigma^2 v_s I)        (Gaussian slab on the active terms),
    v_s ~ IG(a_v, b_v),  Z_k ~ Bern(p0),  p0 ~ Beta(a_p, b_p),  sigma^2 ~ IG(a_sigma, b_sigma).

Everything the sampler needs from the data is the sufficient statistics ``G = L^T L`` (K x K),
``b = L^T y``, ``y^T y`` and ``N``. With ``M = G_AA + I / v_s`` on the active set A (h terms) the
marginal likelihood of the paper (``Sigma_theta / sigma^2 = M^-1``, ``y^T D y = y^T y - b_A^T M^-1 b_A``) is::

    log p(y | Z, v_s) = lgamma(a_s + N/2) - lgamma(a_s) + a_s log b_s - N/2 log(2 pi)
                        - h/2 log v_s - 1/2 log|M| - (a_s + N/2) log(b_s + (y^T y - b_A^T M^-1 b_A) / 2)

One sweep (systematic scan over k, then sigma^2, theta, v_s, p0) is a valid blocked Gibbs step:
``Z_k | Z_-k, v_s, p0`` is drawn with theta and sigma^2 integrated out (the paper's Eq. for u_k), then
``sigma^2 | Z, v_s`` (theta integrated out), ``theta_A | sigma^2, Z, v_s``, ``v_s | theta, sigma^2`` and
``p0 | Z``. For all K flips at once the sampler uses the eigendecomposition of the active block, computed once
per support it visits and kept (:class:`masmpc._spike_slab_factor.Support`; the slab variance changes every sweep, the support rarely):
with ``S = diag(sqrt(w_A))`` and ``S G_AA S = Q diag(lam) Q^T``, ``M^-1 = S Q D Q^T S`` with
``D = 1 / (lam + 1/v_s)`` and ``log|M| = sum log(lam + 1/v_s) - sum log w_A``. Adding k changes ``log|M|`` by
``log s_k`` and the quadratic form by ``c_k^2 / s_k`` (Schur complement ``s_k = G_kk + 1/(v_s w_k) - G_kA M^-1
G_Ak``, ``c_k = b_k - G_kA M^-1 b_A``), removing j changes them by ``log (M^-1)_jj`` and
``-(M^-1 b_A)_j^2 / (M^-1)_jj``: at a new slab variance all of them are products with ``D``. The uniforms of a
sweep are drawn first; the scan jumps to the next k whose indicator changes and re-evaluates only then, so a
sweep costs a few vector operations over K plus one evaluation per accepted flip, and nothing in N. A chain
advances a block of sweeps on its support first (h-vector algebra) and evaluates the K gains of the whole block
at once; the sweeps before the first that would flip are kept, exactly as a sweep-by-sweep chain would have
drawn them (``_run_chain``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_triangular
from scipy.special import gammaln
from scipy.special import logit as _logit

from ._spike_slab_factor import Factor, Problem, factor_rows
from .errors import IdentificationError

__all__ = [
    "SpikeSlabPrior",
    "SpikeSlabResult",
    "SufficientStats",
    "greedy_support",
    "log_marginal_likelihood",
    "spike_slab",
    "split_rhat",
]


@dataclass(frozen=True)
class SpikeSlabPrior:
    """Hyperparameters of the spike-and-slab model.

    The defaults are the paper's (section 3: a_p = 0.1, b_p = 1, a_v = b_v = 0.5) except for the noise
    prior: the paper prints ``a_sigma = b_sigma = 1e4``, an inverse gamma with mean and mode about 1 and
    a standard deviation of 0.01, i.e. sigma^2 is pinned near 1 whatever the data say. With few rows that
    under-states the noise and lets spurious terms in. The default here is the weak ``1e-4``; the paper's
    values are ``SpikeSlabPrior.paper()``.
    """

    a_sigma: float = 1e-4
    b_sigma: float = 1e-4
    a_v: float = 0.5
    b_v: float = 0.5
    a_p: float = 0.1
    b_p: float = 1.0

    def __post_init__(self):
        for name in ("a_sigma", "b_sigma", "a_v", "b_v", "a_p", "b_p"):
            v = getattr(self, name)
            if not (isinstance(v, int | float | np.floating) and math.isfinite(v) and v > 0):
                raise IdentificationError(f"prior.{name}: expected a finite number > 0, got {v!r}")

    @classmethod
    def paper(cls) -> SpikeSlabPrior:
        """The hyperparameters exactly as printed in the paper (a_sigma = b_sigma = 1e4)."""
        return cls(a_sigma=1e4, b_sigma=1e4)


@dataclass(frozen=True)
class SufficientStats:
    """Sufficient statistics of one or several regressions sharing a library.

    Parameters
    ----------
    gram : ndarray, shape (K, K)
        ``L^T L``.
    cross : ndarray, shape (K, n_targets)
        ``L^T Y``.
    yty : ndarray, shape (n_targets,)
        ``sum(Y**2, axis=0)``.
    n : int
        Number of rows N.
    """

    gram: np.ndarray
    cross: np.ndarray
    yty: np.ndarray
    n: int

    @classmethod
    def from_rows(cls, lib_rows: np.ndarray, targets: np.ndarray) -> SufficientStats:
        """From a library block ``(N, K)`` and targets ``(N, n_targets)``."""
        L = np.asarray(lib_rows, dtype=float)
        Y = np.asarray(targets, dtype=float)
        return cls(L.T @ L, L.T @ Y, np.einsum("ij,ij->j", Y, Y), int(L.shape[0]))

    def __add__(self, other: SufficientStats) -> SufficientStats:
        return SufficientStats(self.gram + other.gram, self.cross + other.cross, self.yty + other.yty,
                               self.n + other.n)

    def scaled(self, scale: np.ndarray) -> SufficientStats:
        """Statistics of the library with column k divided by ``scale[k]``."""
        s = np.asarray(scale, dtype=float)
        return SufficientStats(self.gram / np.outer(s, s), self.cross / s[:, None], self.yty, self.n)

    def target(self, j: int) -> tuple[np.ndarray, np.ndarray, float, int]:
        """``(G, b, yty, N)`` of target j, the arguments of :func:`spike_slab`."""
        return self.gram, self.cross[:, j], float(self.yty[j]), self.n


def _check_stats(G, b, yty, n):
    G = np.asarray(G, dtype=float)
    b = np.asarray(b, dtype=float)
    if G.ndim != 2 or G.shape[0] != G.shape[1]:
        raise IdentificationError(f"G: expected a square (K, K) array, got shape {G.shape}")
    K = G.shape[0]
    if b.shape != (K,):
        raise IdentificationError(f"b: expected shape ({K},), got {b.shape}")
    if not (np.all(np.isfinite(G)) and np.all(np.isfinite(b)) and np.isfinite(yty)):
        raise IdentificationError("G, b, yty: expected finite values, got NaN or inf")
    if not (isinstance(n, int | float | np.integer | np.floating) and math.isfinite(n) and n >= 1):
        raise IdentificationError(f"n: expected a number of rows >= 1, got {n!r}")
    if yty < 0:
        raise IdentificationError(f"yty: expected y^T y >= 0, got {yty!r}")
    return G, b, float(yty), (int(n) if float(n).is_integer() else float(n))


def _const(prior: SpikeSlabPrior, n: int) -> float:
    a, bs = prior.a_sigma, prior.b_sigma
    return float(gammaln(a + n / 2) - gammaln(a) + a * math.log(bs) - n / 2 * math.log(2 * math.pi))


def _check_weights(slab_weights, K):
    if slab_weights is None:
        return np.ones(K)
    w = np.asarray(slab_weights, dtype=float)
    if w.shape != (K,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise IdentificationError(f"slab_weights: expected {K} finite values > 0, got shape {w.shape}")
    return w


def log_marginal_likelihood(G, b, yty, n, support, v_s, *, prior: SpikeSlabPrior | None = None,
                            slab_weights=None) -> float:
    """``log p(y | Z, v_s)`` of the paper, from sufficient statistics.

    Parameters
    ----------
    G : array_like, shape (K, K)
    b : array_like, shape (K,)
    yty : float
    n : int
        Number of rows N.
    support : array_like of bool, shape (K,), or of int
        Active terms (Z = 1).
    v_s : float
        Slab variance.
    prior : SpikeSlabPrior, optional
    slab_weights : array_like, shape (K,), optional
        Per-term slab variances w_k (``theta_k ~ N(0, sigma^2 v_s w_k)``); default 1.

    Returns
    -------
    float
    """
    prior = SpikeSlabPrior() if prior is None else prior
    G, b, yty, n = _check_stats(G, b, yty, n)
    sup = np.asarray(support)
    A = np.flatnonzero(sup) if sup.dtype == bool else sup.astype(int)
    h = A.size
    w = _check_weights(slab_weights, G.shape[0])
    if h:
        M = G[np.ix_(A, A)] + np.diag(1.0 / (v_s * w[A]))
        R = np.linalg.cholesky(M)
        sol = solve_triangular(R, b[A], lower=True, check_finite=False)
        quad = float(sol @ sol)
        logdet = 2.0 * float(np.log(np.diag(R)).sum())
    else:
        quad, logdet = 0.0, 0.0
    resid = max(yty - quad, 0.0)
    return (_const(prior, n) - h / 2 * math.log(v_s) - 0.5 * float(np.log(w[A]).sum()) - 0.5 * logdet
            - (prior.a_sigma + n / 2) * math.log(prior.b_sigma + 0.5 * resid))




def _greedy_support(P: Problem, v0, p0) -> np.ndarray:
    """Forward selection from the empty model, adding the term that most raises the log posterior.

    The paper starts from Z = 0 and activates components that minimise the least-squares error; plain MSE
    always decreases, so the marginal likelihood with p0 = 0.1, v_s = 10 is used as the stopping rule.
    """
    K = P.diagG.shape[0]
    z = np.zeros(K, dtype=bool)
    log_odds = math.log(p0) - math.log1p(-p0)
    for _ in range(K):
        f = Factor(P, z, v0)
        gain = np.where(z, -np.inf, f.gain + log_odds)
        k = int(np.argmax(gain))
        if not gain[k] > 0:
            break
        z[k] = True
    return z


def _log_sigmoid_sum(p: float, P: Problem) -> float:
    """``sum_k log pi_k`` with ``pi_k = sigmoid(logit p + o_k)``, over the distinct offsets and their counts (in
    plain floats for the handful of the degree penalty, one vector operation when there are many)."""
    logit = math.log(p) - math.log1p(-p)
    if len(P.offset_groups) > 16:
        return float(-np.logaddexp(0.0, -(logit + P.offset)).sum())
    total = 0.0
    for o, count in P.offset_groups:
        t = logit + o
        total += count * (-math.log1p(math.exp(-t)) if t > 0 else t - math.log1p(math.exp(t)))  # stable
    return total


def _p0_step(prop: float, u: float, p0: float, s0: float, h: int, K: int, P: Problem) -> tuple[float, float]:
    """p0 | Z for a support of ``h`` terms from the Beta(a_p + h, b_p + K - h) draw ``prop`` and a uniform ``u``,
    with ``s0 = _log_sigmoid_sum(p0)`` (carried by the chain); returns the new p0 and its sum.

    Without offsets ``prop`` is the draw (the paper's Gibbs step); with per-term prior log-odds offsets that Beta
    is an independence Metropolis-Hastings proposal (exact, usually accepted). ``log P(Z | p) = sum_k log pi_k -
    sum_{k out} (logit p + o_k)`` (as ``log(1 - pi_k) = log(pi_k) - logit(pi_k)``): the excluded terms' offsets
    cancel in the ratio, and the proposal's density ``p^h (1 - p)^(K - h)`` comes off it."""
    prop = min(max(prop, 1e-300), 1 - 1e-16)
    if not P.has_offset:
        return prop, 0.0
    s1 = _log_sigmoid_sum(prop, P)
    lo1, lo0 = math.log(prop) - math.log1p(-prop), math.log(p0) - math.log1p(-p0)
    log_acc = (s1 - s0) - (K - h) * (lo1 - lo0) - h * math.log(prop / p0) - (K - h) * math.log((1 - prop) / (1 - p0))
    return (prop, s1) if u < math.exp(min(log_acc, 0.0)) else (p0, s0)


def greedy_support(G, b, yty, n, *, prior: SpikeSlabPrior | None = None, slab_weights=None,
                   log_prior_odds=None, slab_variance: float = 10.0, p0: float = 0.1) -> np.ndarray:
    """Greedy forward selection on the log posterior (the sampler's default starting support).

    Returns
    -------
    ndarray of bool, shape (K,)
    """
    P = _problem(G, b, yty, n, prior=prior, slab_weights=slab_weights, log_prior_odds=log_prior_odds)
    return _greedy_support(P, slab_variance, p0)


def _problem(G, b, yty, n, *, prior, slab_weights, log_prior_odds) -> Problem:
    """The checked statistics, weights and offsets of one regression (``G`` symmetrised)."""
    prior = SpikeSlabPrior() if prior is None else prior
    G, b, yty, n = _check_stats(G, b, yty, n)
    K = G.shape[0]
    w = _check_weights(slab_weights, K)
    if log_prior_odds is None:
        offset = np.zeros(K)
    else:
        offset = np.asarray(log_prior_odds, dtype=float)
        if offset.shape != (K,) or not np.all(np.isfinite(offset)):
            raise IdentificationError(f"log_prior_odds: expected {K} finite values, got shape {offset.shape}")
    return Problem(0.5 * (G + G.T), b, yty, n, prior, w, offset)


#: Sweeps a chain advances on its current support before checking them for flips at once (doubling from the
#: first to the second after every block without a flip, back to the first after a flip).
_BLOCK = (4, 64)


def _run_chain(P: Problem, z0, n_iter, rng, v0=10.0, p00=0.1):
    """One chain of ``n_iter`` sweeps from support ``z0``: theta, Z, sigma^2, v_s and p0 draws.

    A sweep with no flip changes only (sigma^2, theta, v_s, p0), which on a fixed support of h terms costs
    h-vector algebra; only the flip decisions need all K gains. So the chain runs a block of sweeps on its
    support first, then evaluates the K gains at the block's slab variances in one (T, K) computation
    (:func:`masmpc._spike_slab_factor.factor_rows`) and keeps the sweeps before the first that would flip; that
    sweep is done in full (scan, flips, draws), and the next block starts after it. The kept sweeps are
    exactly the sequential sampler's (each used the same uniforms, normals and gamma variates it would have);
    the variates drawn for the sweeps after a flip are dropped unused, which leaves the chain's law unchanged.
    """
    K = P.diagG.shape[0]
    prior, n, yty = P.prior, P.n, P.yty
    z = z0.copy()
    v, p0 = v0, p00
    theta_s = np.zeros((n_iter, K))
    z_s = np.zeros((n_iter, K), dtype=bool)
    sig_s = np.empty(n_iter)
    v_s = np.empty(n_iter)
    p_s = np.empty(n_iter)
    # the draws of every sweep whose distribution does not depend on the chain's state: the flips' uniforms as
    # logits, sigma^2's gamma variates (its shape is fixed), theta's normals
    lu_all = _logit(rng.random((n_iter, K)))
    gam_sigma = rng.gamma(prior.a_sigma + n / 2, size=n_iter)
    xi_all = rng.standard_normal((n_iter, K))
    s_p0 = _log_sigmoid_sum(p0, P) if P.has_offset else 0.0
    it, block = 0, _BLOCK[0]
    while it < n_iter:
        sup = P.support(z)
        A, h = sup.A, sup.h
        T = min(block, n_iter - it)
        g_v = rng.gamma(prior.a_v + h / 2, size=T)
        props = rng.beta(prior.a_p + h, prior.b_p + K - h, size=T)
        u_mh = rng.random(T)
        vs, ps, ss = np.empty(T + 1), np.empty(T + 1), np.empty(T + 1)
        vs[0], ps[0], ss[0] = v, p0, s_p0
        sig = np.empty(T)
        ths = np.empty((T, h))
        invw_A = P.invw[A]
        for j in range(T):  # the block's sweeps on this support, assuming no flip
            q = 0.0
            if h:
                D = 1.0 / (sup.lam + 1.0 / vs[j])
                DQb = D * sup.Qb
                sig[j] = (prior.b_sigma + 0.5 * max(yty - float(DQb @ sup.Qb), 0.0)) / gam_sigma[it + j]
                th = sup.SQ @ (DQb + math.sqrt(sig[j]) * np.sqrt(D) * xi_all[it + j, :h])
                ths[j] = th
                q = float(th @ (th * invw_A))
            else:
                sig[j] = (prior.b_sigma + 0.5 * max(yty, 0.0)) / gam_sigma[it + j]
            vs[j + 1] = (prior.b_v + q / (2 * sig[j])) / g_v[j]
            ps[j + 1], ss[j + 1] = _p0_step(float(props[j]), float(u_mh[j]), ps[j], ss[j], h, K, P)
        gains = factor_rows(P, sup, vs[:T])[0]
        log_odds = np.log(ps[:T]) - np.log1p(-ps[:T])
        flips = np.flatnonzero(((lu_all[it:it + T] - gains < log_odds[:, None]) != z).any(axis=1))
        keep = T if flips.size == 0 else int(flips[0])
        if keep:
            sl = slice(it, it + keep)
            theta_s[sl, A] = ths[:keep]
            z_s[sl] = z
            sig_s[sl], v_s[sl], p_s[sl] = sig[:keep], vs[1:keep + 1], ps[1:keep + 1]
        it += keep
        v, p0, s_p0 = float(vs[keep]), float(ps[keep]), float(ss[keep])
        if flips.size == 0:
            block = min(2 * block, _BLOCK[1])
            continue
        # sweep ``it`` flips: the scan in full, then the draws on the new support
        block = _BLOCK[0]
        f = Factor(P, z, v)
        # P(Z_k = 1) = 1 / (1 + exp(-logit)); Z_k = 1 iff U_k < P  <=>  logit(U) < logit
        lu = lu_all[it]
        lo = math.log(p0) - math.log1p(-p0)
        k0 = 0
        while k0 < K:
            diff = np.flatnonzero((lu[k0:] - f.gain[k0:] < lo) != z[k0:])
            if diff.size == 0:
                break
            k = k0 + int(diff[0])
            z[k] = not z[k]
            f = Factor(P, z, v)
            k0 = k + 1
        # sigma^2 | Z, v (theta integrated out)
        sigma2 = (prior.b_sigma + 0.5 * max(yty - f.quad, 0.0)) / gam_sigma[it]
        # theta_A | sigma^2, Z, v ~ N(M^-1 b_A, sigma^2 M^-1), into the draws' row (zeros elsewhere)
        A = f.A
        h = A.size
        q = 0.0
        if h:
            th = f.draw_theta(xi_all[it, :h], sigma2)
            theta_s[it, A] = th
            q = float(th @ (th * P.invw[A]))
        # v_s | theta, sigma^2, Z
        v = (prior.b_v + q / (2 * sigma2)) / rng.gamma(prior.a_v + h / 2)
        # p0 | Z
        p0, s_p0 = _p0_step(rng.beta(prior.a_p + h, prior.b_p + K - h), rng.random(), p0, s_p0, h, K, P)
        z_s[it], sig_s[it], v_s[it], p_s[it] = z, sigma2, v, p0
        it += 1
    return theta_s, z_s, sig_s, v_s, p_s


def split_rhat(samples: np.ndarray) -> np.ndarray:
    """Split R-hat (Gelman et al., Bayesian Data Analysis, 3rd ed., section 11.4).

    Parameters
    ----------
    samples : ndarray, shape (n_chains, n_draws, ...)

    Returns
    -------
    ndarray, shape (...)
        1 for a converged chain; NaN where every draw is identical (no variation to judge).
    """
    s = np.asarray(samples, dtype=float)
    if s.ndim < 2 or s.shape[1] < 4:
        raise IdentificationError(f"samples: expected shape (n_chains, n_draws >= 4, ...), got {s.shape}")
    half = s.shape[1] // 2
    parts = np.concatenate([s[:, :half], s[:, half:2 * half]], axis=0)  # (2C, half, ...)
    n = parts.shape[1]
    means = parts.mean(axis=1)
    W = parts.var(axis=1, ddof=1).mean(axis=0)
    B = n * means.var(axis=0, ddof=1)
    var_plus = (n - 1) / n * W + B / n
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.sqrt(var_plus / W)
    return np.where(W > 0, r, np.nan)


@dataclass(frozen=True)
class SpikeSlabResult:
    """Posterior summary of one spike-and-slab regression (coefficients of the library given to it).

    Attributes
    ----------
    pip : ndarray, shape (K,)
        Posterior inclusion probability of every term (mean of Z after burn-in, all chains).
    selected : ndarray of bool, shape (K,)
        ``pip > 0.5``.
    coef_mean, coef_std : ndarray, shape (K,)
        Posterior mean and standard deviation of each selected coefficient given the selected support
        (the median probability model of Barbieri & Berger, Ann. Stat. 32 (2004) 870), in closed form at
        the posterior-mean slab variance; 0 for terms not selected.
    sample_mean, sample_std : ndarray, shape (K,)
        Mean and standard deviation of each selected coefficient over the Gibbs draws that include it
        (averaged over the models visited); 0 for terms not selected.
    sigma2 : float
        Posterior mean of the residual variance.
    slab_variance, p0 : float
        Posterior means of v_s and p0.
    rhat : ndarray, shape (K,)
        Split R-hat of every selected coefficient (NaN for the others).
    rhat_max : float
        Largest R-hat over the selected coefficients (NaN if none).
    log_ml : float
        Log marginal likelihood of the selected support at the posterior-mean slab variance.
    initial_support : ndarray of bool, shape (K,)
    n_chains, n_iter, burn_in : int
    theta_samples : ndarray, shape (n_chains, n_iter - burn_in, K)
    z_samples : ndarray of bool, shape (n_chains, n_iter - burn_in, K)
    """

    pip: np.ndarray
    selected: np.ndarray
    coef_mean: np.ndarray
    coef_std: np.ndarray
    sample_mean: np.ndarray
    sample_std: np.ndarray
    sigma2: float
    slab_variance: float
    p0: float
    rhat: np.ndarray
    rhat_max: float
    log_ml: float
    initial_support: np.ndarray
    n_chains: int
    n_iter: int
    burn_in: int
    theta_samples: np.ndarray
    z_samples: np.ndarray


def spike_slab(G, b, yty, n, *, prior: SpikeSlabPrior | None = None, n_iter: int = 2000,
               burn_in: int = 500, n_chains: int = 1, rng=None, init_support=None,
               slab_weights=None, log_prior_odds=None) -> SpikeSlabResult:
    """Sample the discontinuous spike-and-slab posterior of ``y = L theta + eps`` from sufficient statistics.

    Parameters
    ----------
    G : array_like, shape (K, K)
        ``L^T L``.
    b : array_like, shape (K,)
        ``L^T y``.
    yty : float
        ``y^T y``.
    n : int or float
        Number of rows N of L (a float for an effective number of rows, see ``identify_sde``).
    prior : SpikeSlabPrior, optional
        Default: weak noise prior (``a_sigma = b_sigma = 1e-4``); ``SpikeSlabPrior.paper()`` for the paper's.
    n_iter, burn_in : int
        Chain length and discarded burn-in (paper: 2000 and 500).
    n_chains : int
        Independent chains (the first starts from the greedy support, the others from it with each
        indicator flipped with probability 0.1). R-hat is split R-hat, so it works for one chain too.
    rng : numpy.random.Generator or int, optional
    init_support : array_like of bool, shape (K,), optional
        Starting support; default: greedy forward selection on the marginal likelihood (p0 = 0.1, v_s = 10).
    slab_weights : array_like, shape (K,), optional
        Per-term slab variances ``w_k``: ``theta_k ~ N(0, sigma^2 v_s w_k)`` (default 1, the paper's
        ``R_0 = I``). ``identify_sde`` uses them to put the paper's prior on unscaled coefficients while the
        sampler works on the scaled library.
    log_prior_odds : array_like, shape (K,), optional
        Per-term offsets o_k of the prior log-odds of inclusion: ``P(Z_k = 1 | p0) = sigmoid(logit(p0) + o_k)``
        (default 0, the paper's common Bern(p0)). ``identify_sde`` uses them for its degree penalty.

    Returns
    -------
    SpikeSlabResult
    """
    for name, val, lo in (("n_iter", n_iter, 2), ("burn_in", burn_in, 0), ("n_chains", n_chains, 1)):
        if not (isinstance(val, int | np.integer) and val >= lo):
            raise IdentificationError(f"{name}: expected an integer >= {lo}, got {val!r}")
    if n_iter - burn_in < 4:
        raise IdentificationError(f"burn_in: expected at most n_iter - 4 = {n_iter - 4}, got {burn_in}")
    rng = np.random.default_rng(rng)
    P = _problem(G, b, yty, n, prior=prior, slab_weights=slab_weights, log_prior_odds=log_prior_odds)
    G, b, yty, n, prior, w = P.G, P.b, P.yty, P.n, P.prior, P.w
    K = G.shape[0]
    if init_support is None:
        z0 = _greedy_support(P, 10.0, 0.1)
    else:
        z0 = np.asarray(init_support, dtype=bool)
        if z0.shape != (K,):
            raise IdentificationError(f"init_support: expected shape ({K},), got {z0.shape}")
    chains = rng.spawn(n_chains)
    th, zz, sg, vv, pp = [], [], [], [], []
    for c, crng in enumerate(chains):
        start = z0 if c == 0 else z0 ^ (crng.random(K) < 0.1)
        t, z, s, v, p = _run_chain(P, start, n_iter, crng)
        th.append(t[burn_in:])
        zz.append(z[burn_in:])
        sg.append(s[burn_in:])
        vv.append(v[burn_in:])
        pp.append(p[burn_in:])
    theta = np.stack(th)
    zs = np.stack(zz)
    pip = zs.mean(axis=(0, 1))
    selected = pip > 0.5
    cnt = zs.sum(axis=(0, 1))
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(cnt > 0, theta.sum(axis=(0, 1)) / np.maximum(cnt, 1), 0.0)
        sq = np.where(zs, (theta - mean) ** 2, 0.0).sum(axis=(0, 1))
        std = np.sqrt(sq / np.maximum(cnt - 1, 1))
    v_mean = float(np.mean(vv))
    # Coefficients of the selected (median probability) model, conditional on that support, in closed
    # form at the posterior-mean slab variance: mean M^-1 b_S, covariance E[sigma^2 | y, S] M^-1.
    coef_mean = np.zeros(K)
    coef_std = np.zeros(K)
    S = np.flatnonzero(selected)
    if S.size:
        M = G[np.ix_(S, S)] + np.diag(1.0 / (v_mean * w[S]))
        Minv = np.linalg.inv(M)
        mu = Minv @ b[S]
        resid = max(yty - float(b[S] @ mu), 0.0)
        e_sigma2 = (prior.b_sigma + 0.5 * resid) / (prior.a_sigma + n / 2 - 1) if prior.a_sigma + n / 2 > 1 \
            else float(np.mean(sg))
        coef_mean[S] = mu
        coef_std[S] = np.sqrt(np.maximum(np.diag(Minv), 0.0) * e_sigma2)
    model_avg_mean = np.where(selected, mean, 0.0)
    model_avg_std = np.where(selected, std, 0.0)
    rhat = np.full(K, np.nan)
    if selected.any():
        rhat[selected] = split_rhat(theta[:, :, selected])
    finite = rhat[np.isfinite(rhat)]
    return SpikeSlabResult(
        pip=pip, selected=selected, coef_mean=coef_mean, coef_std=coef_std, sample_mean=model_avg_mean,
        sample_std=model_avg_std, sigma2=float(np.mean(sg)),
        slab_variance=v_mean, p0=float(np.mean(pp)), rhat=rhat,
        rhat_max=float(finite.max()) if finite.size else float("nan"),
        log_ml=log_marginal_likelihood(G, b, yty, n, selected, v_mean, prior=prior, slab_weights=w),
        initial_support=z0, n_chains=int(n_chains), n_iter=int(n_iter), burn_in=int(burn_in),
        theta_samples=theta, z_samples=zs)
