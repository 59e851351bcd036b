"""One support of the spike-and-slab sampler (:mod:`masmpc.gibbs`) at one slab variance.

:class:`Problem` holds a regression's sufficient statistics and prior, :class:`Support` the eigendecomposition
of a support's active block (computed once per support a chain visits), :class:`Factor` the log marginal
likelihood of the support and of every single flip at a slab variance (the module docstring of
:mod:`masmpc.gibbs` gives the algebra).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Factor", "Problem", "Support", "factor_rows"]


@dataclass
class Problem:
    """Sufficient statistics of one regression (``G`` symmetric, (K, K); ``b`` (K,); ``yty``; ``n`` rows) and its
    prior, with the per-term slab weights ``w`` (K,) and prior log-odds offsets (K,)."""

    G: np.ndarray
    b: np.ndarray
    yty: float
    n: int
    prior: Any  # a masmpc.gibbs.SpikeSlabPrior (its module imports this one)
    w: np.ndarray
    offset: np.ndarray

    def __post_init__(self) -> None:
        # derived once: the chain asks for them every sweep
        self.diagG = np.diag(self.G).copy()
        self.logw, self.invw = np.log(self.w), 1.0 / self.w
        self.has_offset = bool(np.any(self.offset != 0))
        self.off_hw = self.offset - 0.5 * self.logw  # each term's prior offset less half its log weight
        self.c = self.prior.a_sigma + self.n / 2
        self.two_bs = 2.0 * self.prior.b_sigma
        values, counts = np.unique(self.offset, return_counts=True)  # p0's Metropolis step sums over these
        self.offset_groups = tuple(zip(values.tolist(), counts.tolist(), strict=True))
        self.supports: dict[bytes, Support] = {}

    def support(self, z) -> Support:
        """The slab-variance-free part of support ``z``'s factor, computed once per support visited."""
        key = z.tobytes()
        sup = self.supports.get(key)
        if sup is None:
            if len(self.supports) >= _MAX_SUPPORTS:  # a chain that wanders: keep the memory bounded
                self.supports.clear()
            sup = self.supports[key] = Support(self, z)
        return sup


#: Supports whose eigendecomposition a chain keeps (a few k x K arrays each); a chain revisits few of them.
_MAX_SUPPORTS = 4096


class Support:
    """Eigendecomposition of the active block of one support, for every slab variance.

    With ``S = diag(sqrt(w_A))`` and ``S G_AA S = Q diag(lam) Q^T``, the block of the slab variance ``v``,
    ``M = G_AA + diag(1 / (v w_A)) = S^-1 (S G_AA S + I / v) S^-1``, has ``M^-1 = S Q D Q^T S`` with
    ``D = 1 / (lam + 1 / v)`` and ``log det M = sum log(lam + 1 / v) - sum log w_A``: every quantity of
    :class:`Factor` is then a few products with ``D`` (``P = Q^T S G_A:`` gives the terms to add,
    ``SQ = S Q`` the terms to remove, ``Qb = Q^T S b_A`` the fit).
    """

    __slots__ = ("A", "h", "lam", "P", "P2", "SQ", "SQ2", "Qb", "logw_A", "ow_A")

    def __init__(self, prob: Problem, z):
        A = np.flatnonzero(z)
        self.A, self.h = A, A.size
        self.logw_A = float(prob.logw[A].sum())
        self.ow_A = prob.offset[A] - 0.5 * prob.logw[A]  # each active term's prior offset less half its log weight
        if self.h:
            sw = np.exp(0.5 * prob.logw[A])
            lam, Q = np.linalg.eigh(prob.G[A[:, None], A] * np.outer(sw, sw))
            self.lam = lam
            self.SQ = sw[:, None] * Q
            self.SQ2 = self.SQ * self.SQ
            self.P = self.SQ.T @ prob.G[A]
            self.P2 = self.P * self.P
            self.Qb = self.SQ.T @ prob.b[A]


def factor_rows(P: Problem, sup: Support, v: np.ndarray):
    """The flip gains of support ``sup`` at every slab variance of ``v``: the algebra of :class:`Factor` with the
    slab variance along the first axis.

    Parameters
    ----------
    P : Problem
    sup : Support
        The support's eigendecomposition (h active terms).
    v : ndarray, shape (T,)
        Slab variances.

    Returns
    -------
    gain : ndarray, shape (T, K)
        Log-odds of every flip less ``logit(p0)`` (see :class:`Factor`).
    quad : ndarray, shape (T,)
        ``b_A^T M^-1 b_A``.
    D : ndarray, shape (T, h)
        ``1 / (lam + 1 / v)``, the eigenvalues of ``S^-1 M^-1 S^-1`` in the basis ``Q``.
    mu : ndarray, shape (T, h)
        ``M^-1 b_A``, the active coefficients' conditional mean (original coordinates).
    lml : ndarray, shape (T,)
        Log marginal likelihood of the support, less the constant its differences cancel.
    """
    A, h = sup.A, sup.h
    c, two_bs = P.c, P.two_bs
    iv = 1.0 / v
    logv = np.log(v)
    ridge = P.invw[None, :] * iv[:, None]  # 1 / (v_s w_k)
    lw = sup.logw_A  # log|W_A| for the prior covariance v_s W_A of the active block
    # log(b_sigma + r / 2) = log(2 b_sigma + r) - log 2: the -c log 2 cancels in every difference below
    if h:
        t = sup.lam[None, :] + iv[:, None]
        D = 1.0 / t
        DQb = D * sup.Qb
        quad = DQb @ sup.Qb
        logdet = np.log(t).sum(axis=1) - lw
        # candidates to add: the Schur complement s_k of each and its fit
        s = P.diagG + ridge - D @ sup.P2
        np.maximum(s, 1e-12 * ridge, out=s)
        cc = P.b - DQb @ sup.P
        r_add = (P.yty - quad)[:, None] - cc * cc / s
    else:
        D = np.zeros((v.size, 0))
        quad, logdet = np.zeros(v.size), np.zeros(v.size)
        s = P.diagG + ridge
        r_add = P.yty - P.b * P.b / s
    log_r = np.log(two_bs + np.maximum(P.yty - quad, 0.0))
    lml = -h / 2 * logv - 0.5 * lw - 0.5 * logdet - c * (log_r - math.log(2.0))
    # lml with term k added less lml, plus the offset
    np.maximum(r_add, 0.0, out=r_add)
    r_add += two_bs
    gain = (-0.5 * logv + c * log_r)[:, None] + P.off_hw - 0.5 * np.log(s) - c * np.log(r_add)
    if h:
        # candidates to remove: diag(M^-1) and M^-1 b_A; lml less lml with term a removed, plus the offset
        minv_diag = D @ sup.SQ2.T
        mu = DQb @ sup.SQ.T
        r_rem = np.maximum((P.yty - quad)[:, None] + mu * mu / minv_diag, 0.0)
        r_rem += two_bs
        gain[:, A] = ((-0.5 * logv - c * log_r)[:, None] + sup.ow_A + 0.5 * np.log(minv_diag)
                      + c * np.log(r_rem))
    else:
        mu = D
    return gain, quad, D, mu, lml


class Factor:
    """The active block at one slab variance and the log marginal likelihood of every single flip.

    ``gain[k]``: the log-odds of ``Z_k = 1`` against ``Z_k = 0``, the other indicators as they are, less
    ``logit(p0)``: the log marginal likelihood with term k in less that with it out, plus its prior offset.
    """

    __slots__ = ("A", "sup", "D", "mu", "quad", "lml", "gain")

    def __init__(self, P: Problem, z, v):
        sup = P.support(z)
        gain, quad, D, mu, lml = factor_rows(P, sup, np.array([float(v)]))
        self.A, self.sup, self.D, self.mu = sup.A, sup, D[0], mu[0]
        self.quad, self.lml, self.gain = float(quad[0]), float(lml[0]), gain[0]

    def draw_theta(self, xi: np.ndarray, sigma2: float) -> np.ndarray:
        """theta_A ~ N(M^-1 b_A, sigma^2 M^-1): ``mu + sigma S Q sqrt(D) xi`` for standard normal ``xi`` (h,)."""
        return self.mu + math.sqrt(sigma2) * (self.sup.SQ @ (np.sqrt(self.D) * xi))
