"""The sample-average problem of :class:`masmpc.SMPC` given the rollouts: cost, Gauss-Newton Hessian and
constraints with their exact gradients (internal).

Shapes: states at the control instants ``xs`` (mp + 1, P, m), their sensitivities ``ss`` (mp + 1, P, m, n_dec)
to the flattened plan (``n_dec = mc * q``), the plan (mc, q), the reference (mp + 1, m).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class SampleAverageProblem:
    """Weights and bounds of the SMPC problem (see :class:`masmpc.SMPC` for their meaning).

    Attributes
    ----------
    stage_weights : ndarray, shape (mp + 1, m, m)
        ``Q`` at the instants k = 0..mp - 1 and ``Q_terminal`` at k = mp.
    R_u, R_du : ndarray, shape (q, q)
    A : ndarray, shape (n_c, m)
    x_lo, x_hi : ndarray, shape (n_c,)
        Bounds of ``A E[X_k]`` (``+-inf`` for none).
    first : int
        First instant the decisions can change (``1 + delay``).
    back_off : float
        Standard deviations the state bounds are tightened by.
    du_lo, du_hi : ndarray, shape (q,)
    control_horizon : int
    """

    stage_weights: np.ndarray
    R_u: np.ndarray
    R_du: np.ndarray
    A: np.ndarray
    x_lo: np.ndarray
    x_hi: np.ndarray
    first: int
    back_off: float
    du_lo: np.ndarray
    du_hi: np.ndarray
    control_horizon: int
    difference: np.ndarray = field(init=False, repr=False)
    hess_u: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        mc, q = self.control_horizon, self.R_u.shape[0]
        D = np.eye(mc * q) - np.eye(mc * q, k=-q)
        object.__setattr__(self, "difference", D)
        # the Hessian of the command and increment penalties (exact: they are quadratic), plan units
        object.__setattr__(self, "hess_u", 2.0 * (np.kron(np.eye(mc), self.R_u)
                                                  + D.T @ np.kron(np.eye(mc), self.R_du) @ D))

    def objective(self, xs, ss, plan, ref, last):
        """Sample-average cost and its gradient w.r.t. the flattened plan; ``last`` is the command before it."""
        P = xs.shape[1]
        err = xs - ref[:, None, :]  # (mp + 1, P, m)
        werr = np.einsum("kij,kpj->kpi", self.stage_weights, err)
        cost = float(np.einsum("kpi,kpi->", err, werr)) / P
        grad = 2.0 * np.einsum("kpi,kpin->n", werr, ss) / P
        du = np.diff(np.concatenate([last[None], plan]), axis=0)  # (mc, q)
        cost += float(np.einsum("ij,ni,nj->", self.R_u, plan, plan) + np.einsum("ij,ni,nj->", self.R_du, du, du))
        g_u = 2.0 * plan @ self.R_u
        g_du = 2.0 * du @ self.R_du
        g_u[:-1] -= g_du[1:]
        g_u += g_du
        grad = grad + g_u.reshape(-1)
        return cost, grad

    def gauss_newton(self, ss):
        """Gauss-Newton Hessian of the cost w.r.t. the flattened plan, (n_dec, n_dec): exact for the command
        terms, ``2/P sum_k,p S' Q_k S`` for the tracking terms (their second-order part is dropped)."""
        n = ss.shape[-1]
        P = ss.shape[1]
        ws = np.matmul(self.stage_weights[:, None], ss)  # (mp + 1, P, m, n)
        return (2.0 / P) * (ss.reshape(-1, n).T @ ws.reshape(-1, n)) + self.hess_u

    def state_constraints(self, xs, ss):
        """Values (>= 0 when met) and Jacobians of the finite expectation bounds over k = 1..mp."""
        first = self.first
        P = xs.shape[1]
        y = np.einsum("ci,kpi->kpc", self.A, xs[first:])  # (mp - delay, P, n_c)
        dy = np.einsum("ci,kpin->kpcn", self.A, ss[first:])  # (mp - delay, P, n_c, n_dec)
        mean, dmean = y.mean(axis=1), dy.mean(axis=1)
        if self.back_off > 0 and P > 1:
            # tightened bounds lo <= E[y] - kappa sd(y), E[y] + kappa sd(y) <= hi, with their gradients
            dev = y - mean[:, None]
            sd = np.sqrt(np.einsum("kpc,kpc->kc", dev, dev) / (P - 1))
            dsd = np.einsum("kpc,kpcn->kcn", dev, dy - dmean[:, None]) / ((P - 1) * np.maximum(sd, 1e-300)[..., None])
            lower, dlower = mean - self.back_off * sd, dmean - self.back_off * dsd
            upper, dupper = mean + self.back_off * sd, dmean + self.back_off * dsd
        else:
            lower, dlower, upper, dupper = mean, dmean, mean, dmean
        vals, jacs = [], []
        lo_ok, hi_ok = np.isfinite(self.x_lo), np.isfinite(self.x_hi)
        if lo_ok.any():
            vals.append((lower[:, lo_ok] - self.x_lo[lo_ok]).reshape(-1))
            jacs.append(dlower[:, lo_ok].reshape(-1, dmean.shape[-1]))
        if hi_ok.any():
            vals.append((self.x_hi[hi_ok] - upper[:, hi_ok]).reshape(-1))
            jacs.append(-dupper[:, hi_ok].reshape(-1, dmean.shape[-1]))
        if not vals:
            return np.zeros(0), np.zeros((0, dmean.shape[-1]))
        return np.concatenate(vals), np.concatenate(jacs)

    def increment_constraints(self, plan, last):
        """Linear constraints du_min <= u_i - u_{i-1} <= du_max (u_{-1} = the last command)."""
        mc, q = self.control_horizon, self.R_u.shape[0]
        D = self.difference  # du = D @ plan_flat - [u_last, 0, ...]
        off = np.zeros(mc * q)
        off[:q] = last
        du = D @ plan.reshape(-1) - off
        vals, jacs = [], []
        lo_ok = np.tile(np.isfinite(self.du_lo), mc)
        hi_ok = np.tile(np.isfinite(self.du_hi), mc)
        lo, hi = np.tile(self.du_lo, mc), np.tile(self.du_hi, mc)
        if lo_ok.any():
            vals.append(du[lo_ok] - lo[lo_ok])
            jacs.append(D[lo_ok])
        if hi_ok.any():
            vals.append(hi[hi_ok] - du[hi_ok])
            jacs.append(-D[hi_ok])
        if not vals:
            return np.zeros(0), np.zeros((0, mc * q))
        return np.concatenate(vals), np.concatenate(jacs)

