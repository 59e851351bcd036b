"""A Gauss-Newton SQP for small sample-average MPC problems, with a dense interior-point QP (internal).

The SMPC's problem is a sum of squares (tracking errors of every path, commands, increments) over a few
decisions with box bounds, linear increment bounds and a few smooth state constraints. Its Gauss-Newton
Hessian ``J^T W J`` comes for free with the forward sensitivities of the rollout, so a sequential quadratic
programme with that Hessian converges in a handful of rollouts where a quasi-Newton method (SLSQP's BFGS)
needs one per iteration to learn the curvature (Nocedal & Wright, *Numerical Optimization*, 2nd ed., 2006,
ch. 10.3 and 18). Details:

* **Elastic QP subproblems** (S l1QP, Fletcher 1985; Nocedal & Wright 18.5): the linearised state
  constraints get slacks priced at the merit function's penalty ``nu``, so every subproblem is feasible and
  an infeasible problem ends at a least-violation point instead of failing.
* **Globalisation**: backtracking on the l1 merit ``F + nu sum max(0, -c)``, the penalty raised to twice the
  largest multiplier whenever the QP asks for it.
* **QP**: the dual of the elastic subproblem is a QP with bounds only (the l1 price of a state constraint
  caps its multiplier), solved by projected Newton steps and warm-started from the previous multipliers
  (:func:`solve_qp`); a few dozen multipliers at most.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

_QP_TOL = 1e-10  # relative residual and complementarity at which the QP stops
_QP_MAX_ITER = 100
_ARMIJO = 1e-4
_MAX_BACKTRACK = 30
_PENALTY0 = 10.0  # initial l1 penalty on the scaled problem (the cost is 1 at the warm start)
_PENALTY_MAX = 1e10


@dataclass(frozen=True)
class Evaluation:
    """One rollout of the scaled problem: cost F, gradient g (n,), Gauss-Newton Hessian H (n, n), nonlinear
    constraints c (n_c,) (>= 0 when met) and their Jacobian (n_c, n)."""

    F: float
    g: np.ndarray
    H: np.ndarray
    c: np.ndarray
    Jc: np.ndarray


@dataclass(frozen=True)
class SQPResult:
    """Outcome of :func:`gauss_newton_sqp`: the final point and evaluation, verdict and counts."""

    z: np.ndarray
    evaluation: Evaluation
    success: bool
    message: str
    n_iter: int


class Rejected(Exception):
    """Raised by an evaluation that cannot be used (e.g. the prediction diverges); the step is shortened."""


def solve_qp(H, g, G, h, upper, *, lam0=None, tol: float = _QP_TOL) -> tuple[np.ndarray, np.ndarray, bool]:
    """``min 1/2 d'Hd + g'd + sum_i upper_i max(0, h_i - G_i d)`` (H positive definite) through its dual.

    Rows with ``upper = inf`` are hard constraints ``G_i d >= h_i``, rows with a finite ``upper`` elastic (an
    l1 penalty at that price). The dual is a bound-constrained QP in the multipliers,
    ``min 1/2 lam' M lam - lam' b  s.t.  0 <= lam <= upper`` with ``M = G H^-1 G'`` and ``b = h + G H^-1 g``
    (its gradient is the primal constraint residual), solved by projected Newton steps on the positive
    multipliers plus the most violated row, with an Armijo search along the projection arc (Bertsekas, SIAM
    J. Control Optim. 20 (1982) 221); warm-started from ``lam0`` it needs one or two steps when the active
    set has not changed.

    Returns
    -------
    d : ndarray, shape (n,)
    lam : ndarray, shape (n_rows,)
    converged : bool
    """
    L = np.linalg.cholesky(H)
    if h.size == 0:
        y = np.linalg.solve(L, -g)
        return np.linalg.solve(L.T, y), np.zeros(0), True
    W = np.linalg.solve(L, G.T)  # (n, r): M = W'W
    v = np.linalg.solve(L, g)
    M = W.T @ W
    b = h + W.T @ v
    r = h.size
    reg = 1e-12 * max(float(np.trace(M)) / r, 1e-300) * np.eye(r)
    lam = np.zeros(r) if lam0 is None else np.clip(lam0, 0.0, upper)
    converged = False
    for _ in range(_QP_MAX_ITER):
        Ml = M @ lam
        grad = Ml - b  # the primal residual G d - h of every row
        scale = tol * (1.0 + float(np.abs(b).max()) + float(np.abs(Ml).max()))
        pos = lam > 0.0
        inner = pos & ~((lam >= upper) & (grad < 0.0))  # positive and free to move
        viol = ~pos & (grad < 0.0)  # at zero, constraint violated: a candidate to enter
        worst = float(-grad[viol].min()) if viol.any() else 0.0
        if max(float(np.abs(grad[inner]).max(initial=0.0)), worst) <= scale:
            converged = True
            break
        # the positive multipliers and the most violated row (one at a time keeps M_FF regular, as in a dual
        # active-set method: Goldfarb & Idnani, Math. Programming 27 (1983) 1)
        free = inner.copy()
        if viol.any():
            free[int(np.argmin(np.where(viol, grad, np.inf)))] = True
        step = np.zeros(r)
        step[free] = np.linalg.solve(M[np.ix_(free, free)] + reg[np.ix_(free, free)], -grad[free])
        f0 = 0.5 * lam @ M @ lam - b @ lam
        t = 1.0
        for _ in range(50):
            new = np.clip(lam + t * step, 0.0, upper)
            if 0.5 * new @ M @ new - b @ new <= f0 + _ARMIJO * grad @ (new - lam):
                break
            t *= 0.5
        if np.array_equal(new, lam):
            break
        lam = new
    d = np.linalg.solve(L.T, W @ lam - v)
    return d, lam, converged


def solve_qp_interior(H, g, G, h, upper, *, tol: float = _QP_TOL) -> tuple[np.ndarray, np.ndarray, bool]:
    """The problem of :func:`solve_qp` by Mehrotra's primal-dual interior point (Nocedal & Wright 16.6).

    The elastic rows get slacks ``t >= 0`` priced at ``upper``; slower than the dual active set but
    indifferent to degenerate (linearly dependent) active constraints. Same returns as :func:`solve_qp`.
    """
    n, r = g.size, h.size
    el = np.flatnonzero(np.isfinite(upper))
    ne = el.size
    T = np.zeros((r, ne))
    T[el, np.arange(ne)] = 1.0
    # y = [d, t]: rows G d + T t >= h, then t >= 0
    Gy = np.vstack([np.hstack([G, T]), np.hstack([np.zeros((ne, n)), np.eye(ne)])])
    hy = np.concatenate([h, np.zeros(ne)])
    Hy = np.zeros((n + ne, n + ne))
    Hy[:n, :n] = H
    cy = np.concatenate([g, upper[el]])
    GT = Gy.T
    R = hy.size
    y = np.zeros(n + ne)
    s = np.maximum(-hy, 1.0)
    lam = np.ones(R)
    data = 1.0 + max(float(np.abs(cy).max()), float(np.abs(hy).max()))
    best, best_err = (y, lam), np.inf
    for _ in range(_QP_MAX_ITER):
        rd = Hy @ y + cy - GT @ lam
        rp = Gy @ y - s - hy
        mu = float(s @ lam) / R
        # near the end the normal equations lose accuracy as lam / s spreads: keep the best iterate
        err = max(mu, float(np.abs(rd).max()), float(np.abs(rp).max())) / (data + float(np.abs(lam).max()))
        if err < best_err:
            best, best_err = (y[:n], lam[:r]), err
        if err <= tol:
            break
        K = Hy + GT @ ((lam / s)[:, None] * Gy)
        lrp = lam * rp
        rc = -s * lam  # affine-scaling direction
        dy = np.linalg.solve(K, GT @ ((rc - lrp) / s) - rd)
        ds = Gy @ dy + rp
        dl = (rc - lam * ds) / s
        a = _step_to_boundary(s, ds, lam, dl, 1.0)
        mu_aff = float((s + a * ds) @ (lam + a * dl)) / R
        rc = (mu_aff / mu) ** 3 * mu - s * lam - ds * dl  # centring and second-order correction
        dy = np.linalg.solve(K, GT @ ((rc - lrp) / s) - rd)
        ds = Gy @ dy + rp
        dl = (rc - lam * ds) / s
        a = _step_to_boundary(s, ds, lam, dl, 0.995)
        y, s, lam = y + a * dy, s + a * ds, lam + a * dl
    return best[0], best[1], bool(best_err <= 1e3 * tol)


def _step_to_boundary(s, ds, lam, dl, frac):
    """Largest step <= 1 keeping s and lam positive, times ``frac``."""
    ratio = min(float(np.min(s / np.maximum(-ds, 1e-300))), float(np.min(lam / np.maximum(-dl, 1e-300))))
    return min(1.0, frac * ratio)


def gauss_newton_sqp(evaluate: Callable[[np.ndarray], Evaluation], z0: np.ndarray, lo: np.ndarray,
                     hi: np.ndarray, A: np.ndarray, b: np.ndarray, *, max_iter: int, tol: float,
                     ctol: float) -> SQPResult:
    """Minimise F(z) s.t. c(z) >= 0, A z >= b, lo <= z <= hi (``+-inf`` bounds allowed).

    Parameters
    ----------
    evaluate : callable
        z -> :class:`Evaluation`; may raise :class:`Rejected` for trial points (the step is shortened).
    z0 : ndarray, shape (n,)
        Start (clipped into the box); its evaluation must succeed.
    lo, hi : ndarray, shape (n,)
    A, b : ndarray, shapes (n_lin, n) and (n_lin,)
        Linear constraints (hard in the subproblems).
    max_iter : int
    tol : float
        Stop when the predicted decrease of the merit function is at most ``tol * max(1, |F|)``.
    ctol : float
        Constraint violation accepted as feasible.
    """
    z = np.clip(z0, lo, hi)
    ev = evaluate(z)
    n = z.size
    nu = _PENALTY0
    box_lo, box_hi = np.isfinite(lo), np.isfinite(hi)
    I_n = np.eye(n)
    lam = None

    def violation(e, zz):
        v_c = float(np.maximum(0.0, -e.c).sum())
        v_l = float(np.maximum(0.0, b - A @ zz).sum()) if b.size else 0.0
        return v_c + v_l

    def merit(e, zz):
        return e.F + nu * violation(e, zz)

    message = f"iteration limit ({max_iter}) reached"
    converged = False
    it = 0
    while it < max_iter:
        it += 1
        d, lam, lam_c, ok = _subproblem(ev, z, lo, hi, box_lo, box_hi, A, b, nu, I_n, lam)
        if ok and lam_c.size and lam_c.max() >= 0.99 * nu and nu < _PENALTY_MAX:
            # the price caps a multiplier: a higher one may buy feasibility of the linearised constraints
            # (Fletcher's S l1QP); keep it only if it does, else the linearisation is infeasible anyway
            d2, lam2, lam_c2, ok2 = _subproblem(ev, z, lo, hi, box_lo, box_hi, A, b, 10.0 * nu, I_n, lam)
            if ok2 and _lin_violation(ev, d2) < 0.9 * _lin_violation(ev, d):
                nu, d, lam, lam_c = 10.0 * nu, d2, lam2, lam_c2
        elif ok and lam_c.size:
            nu = min(max(nu, 2.0 * float(lam_c.max())), _PENALTY_MAX)
        if not ok:
            message = "the QP subproblem did not converge"
            break
        quad = float(ev.g @ d + 0.5 * d @ ev.H @ d)
        lin_c = float(np.maximum(0.0, -(ev.c + ev.Jc @ d)).sum()) if ev.c.size else 0.0
        lin_l = float(np.maximum(0.0, b - A @ (z + d)).sum()) if b.size else 0.0
        m0 = merit(ev, z)
        pred = m0 - (ev.F + quad + nu * (lin_c + lin_l))
        if pred <= tol * max(1.0, abs(ev.F)):
            converged = True
            message = "converged" if violation(ev, z) <= ctol else \
                "converged to a point that violates the constraints (infeasible problem)"
            break
        alpha, accepted = 1.0, False
        for _ in range(_MAX_BACKTRACK):
            zt = np.clip(z + alpha * d, lo, hi)
            try:
                et = evaluate(zt)
            except Rejected:
                alpha *= 0.5
                continue
            if merit(et, zt) <= m0 - _ARMIJO * alpha * pred:
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            message = "line search failed (no decrease of the merit function along the step)"
            break
        z, ev = zt, et
    success = converged and violation(ev, z) <= ctol
    return SQPResult(z=z, evaluation=ev, success=success, message=message, n_iter=it)


def _lin_violation(ev, d) -> float:
    return float(np.maximum(0.0, -(ev.c + ev.Jc @ d)).sum()) if ev.c.size else 0.0


def _subproblem(ev, z, lo, hi, box_lo, box_hi, A, b, nu, I_n, lam0):
    """The elastic QP at z: step d, all multipliers, those of the linearised state constraints, converged."""
    n = z.size
    nc = ev.c.size
    H = ev.H + max(1e-8 * float(np.trace(ev.H)) / n, 1e-12) * I_n  # a floor keeps H positive definite
    rows = [ev.Jc, A, I_n[box_lo], -I_n[box_hi]]
    G = np.vstack(rows)
    h = np.concatenate([-ev.c, b - A @ z, (lo - z)[box_lo], (z - hi)[box_hi]])
    upper = np.full(h.size, np.inf)
    upper[:nc] = nu
    try:
        d, lam, ok = solve_qp(H, ev.g, G, h, upper, lam0=lam0)
    except np.linalg.LinAlgError:
        ok = False
    if not ok:  # a degenerate active set: the interior point does not mind
        d, lam, ok = solve_qp_interior(H, ev.g, G, h, upper)
    return d, lam, lam[:nc], ok
