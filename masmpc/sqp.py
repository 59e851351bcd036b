"""The SQP/QP core of the two stochastic MPCs: small dense QPs and Gauss-Newton SQP drivers.

Both controllers (:class:`masmpc.SMPC` on an SDE, :class:`masmpc.PredictorSMPC` on a linear predictor)
minimise a sample-average sum of squares over a few scaled decisions with box bounds and a few smooth
constraints of the ensemble's moments. Their Gauss-Newton Hessian ``J^T W J`` comes for free with the
exact sensitivities of the prediction, so a sequential quadratic programme with that Hessian converges in
a handful of predictions (Nocedal & Wright, *Numerical Optimization*, 2nd ed., 2006, ch. 10.3 and 18).

An evaluation of the scaled problem at a point is an :class:`Evaluation` (cost, gradient, Hessian,
constraints ``c >= 0`` when met and their Jacobian, and the caller's own record of the prediction). Two
globalisations share the line search (:func:`backtrack`) and the evaluation type:

* :func:`gauss_newton_sqp` (``SMPC``): **l1 elastic** subproblems (S l1QP, Fletcher 1985; Nocedal & Wright
  18.5): the linearised constraints get slacks priced at the merit function's penalty ``nu``, so every
  subproblem is feasible and an infeasible problem ends at a least-violation point; backtracking on the l1
  merit ``F + nu sum max(0, -c)``, the penalty raised to twice the largest multiplier whenever the QP asks
  for it; extra linear constraints ``A z >= b`` are hard. Its QP is the dual of the elastic subproblem, a
  QP with bounds only (the l1 price of a constraint caps its multiplier), solved by projected Newton steps
  warm-started from the previous multipliers (:func:`solve_qp`), with :func:`solve_qp_interior` as the
  fallback.
* :func:`linf_elastic_sqp` (``PredictorSMPC``): **l-infinity elastic** subproblems (one penalty variable
  ``t >= 0`` bounds every linearised violation), the penalty multiplied by 10 while the linearised
  constraints could still be met, backtracking on ``F + rho max(0, -c)``. Its QP is a primal active-set
  method warm-started from the bounds active at the current point (:func:`active_set_qp`, Nocedal &
  Wright Alg. 16.3) with a Mehrotra primal-dual interior point (:func:`interior_point_qp`, Alg. 16.4) as
  its fallback or alone.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

__all__ = ["Evaluation", "Rejected", "SQPResult", "active_set_qp", "backtrack", "gauss_newton_sqp",
           "interior_point_qp", "linf_elastic_sqp", "solve_qp", "solve_qp_interior"]

_QP_TOL = 1e-10  # relative residual and complementarity at which the QP stops
_QP_MAX_ITER = 100
_ARMIJO = 1e-4
_MAX_BACKTRACK = 30
_PENALTY0 = 10.0  # initial l1 penalty on the scaled problem (the cost is 1 at the warm start)
_PENALTY_MAX = 1e10


@dataclass(frozen=True)
class Evaluation:
    """One prediction of the scaled problem at a point z (n,).

    Attributes
    ----------
    F : float
        Cost (dimensionless: scaled to about 1 at the warm start).
    g : ndarray, shape (n,), or None
        dF/dz (None for an evaluation of the values only).
    H : ndarray, shape (n, n), or None
        Gauss-Newton Hessian of F.
    c : ndarray, shape (n_c,)
        Nonlinear constraints, ``>= 0`` when met.
    Jc : ndarray, shape (n_c, n), or None
        dc/dz.
    record : object, optional
        The caller's own result of the prediction (e.g. the predicted paths), returned untouched.
    """

    F: float
    g: np.ndarray | None
    H: np.ndarray | None
    c: np.ndarray
    Jc: np.ndarray | None
    record: object = None


@dataclass(frozen=True)
class SQPResult:
    """Outcome of an SQP driver.

    Attributes
    ----------
    z : ndarray, shape (n,)
        The final point.
    evaluation : Evaluation
        Its evaluation.
    success : bool
        Converged with the constraints met (within ``ctol``).
    message : str
    n_iter : int
        Quadratic subproblems solved.
    converged : bool
        The optimality test was met (the constraints may be violated: an infeasible problem).
    n_evaluations : int
        Evaluations the driver asked for, the start's included where the driver made it.
    """

    z: np.ndarray
    evaluation: Evaluation
    success: bool
    message: str
    n_iter: int
    converged: bool = False
    n_evaluations: int = 0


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

    The elastic rows get slacks ``t >= 0`` priced at ``upper``; indifferent to degenerate (linearly
    dependent) active constraints, hence the fallback of :func:`solve_qp`. Same returns as :func:`solve_qp`.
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
    n_eval = 1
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
        zt, et, n_tried = backtrack(evaluate, merit, z, d, lo, hi, m0, pred)
        n_eval += n_tried
        if zt is None:
            message = "line search failed (no decrease of the merit function along the step)"
            break
        z, ev = zt, et
    success = converged and violation(ev, z) <= ctol
    return SQPResult(z=z, evaluation=ev, success=success, message=message, n_iter=it, converged=converged,
                     n_evaluations=n_eval)


def backtrack(trial: Callable[[np.ndarray], Evaluation], merit: Callable[[Evaluation, np.ndarray], float],
              z: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray, m0: float,
              pred: float) -> tuple[np.ndarray | None, Evaluation | None, int]:
    """Armijo backtracking along the step d from z: halve until ``merit <= m0 - 1e-4 alpha pred``.

    Parameters
    ----------
    trial : callable
        z -> :class:`Evaluation` (the values are enough); may raise :class:`Rejected` (the step is halved).
    merit : callable
        (evaluation, z) -> the merit function's value.
    z, d : ndarray, shape (n,)
        Point and step; every trial point is clipped into ``[lo, hi]``.
    m0, pred : float
        The merit at z and the decrease the quadratic model predicts for the full step.

    Returns
    -------
    (z_accepted, evaluation, n_trials)
        ``(None, None, n_trials)`` when no trial of at most 30 was accepted.
    """
    alpha = 1.0
    for k in range(_MAX_BACKTRACK):
        zt = np.clip(z + alpha * d, lo, hi)
        try:
            et = trial(zt)
        except Rejected:
            alpha *= 0.5
            continue
        if merit(et, zt) <= m0 - _ARMIJO * alpha * pred:
            return zt, et, k + 1
        alpha *= 0.5
    return None, None, _MAX_BACKTRACK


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


# --------------------------------------------------------------------------- the l-infinity elastic SQP
def linf_elastic_sqp(evaluate: Callable[[np.ndarray], Evaluation], trial: Callable[[np.ndarray], Evaluation],
                     ev: Evaluation, z: np.ndarray, lo: np.ndarray, hi: np.ndarray, *, qp: str = "active-set",
                     max_iter: int, tol: float, ctol: float = 1e-6, rho0: float = 100.0,
                     rho_max: float = 1e7) -> SQPResult:
    """Minimise F(z) s.t. c(z) >= 0, lo <= z <= hi, from z and its evaluation ``ev`` (l-infinity elastic mode).

    Every subproblem, over ``(d, t)``, is ``min 1/2 d'Hd + g'd + rho t`` s.t. ``-c - Jc d <= t``, ``t >= 0``
    and the box: always feasible, and where the linearised constraints cannot be met its solution is the
    step of least violation. While ``t`` stays positive although the linearised constraints could be met
    (violation above ``ctol``), the penalty ``rho`` is multiplied by 10 (up to ``rho_max``) and the
    subproblem solved again. The step is accepted by :func:`backtrack` on ``F + rho max(0, -c)``.

    Parameters
    ----------
    evaluate : callable
        z -> :class:`Evaluation` with g, H and Jc (at every accepted point).
    trial : callable
        z -> :class:`Evaluation` of the values F and c (the line search); may raise :class:`Rejected`.
    ev : Evaluation
        The full evaluation at z.
    z, lo, hi : ndarray, shape (n,)
        Start (inside the box) and bounds (``+-inf`` allowed).
    qp : {"active-set", "interior-point"}
        :func:`active_set_qp` warm-started from the bounds active at z, falling back to
        :func:`interior_point_qp` if it does not converge; or the interior point alone.
    max_iter : int
    tol : float
        Stop when the predicted decrease of the merit function is at most ``tol`` or the step at most 1e-9.
    ctol : float
        Constraint violation ``max(0, -c)`` accepted as met.
    rho0, rho_max : float
        Initial and largest penalty.

    Returns
    -------
    SQPResult
        ``n_evaluations`` counts the calls of ``evaluate`` and ``trial`` (not the start's).
    """
    n = z.size
    has_c = ev.c.size > 0
    rho = rho0
    n_eval, converged, message, it = 0, False, "iteration limit reached", 0

    def violation(e):
        return float(max(0.0, np.max(-e.c))) if e.c.size else 0.0

    def merit(e, _z):
        return e.F + rho * violation(e)

    while it < max_iter:
        it += 1
        Hm = ev.H
        Hm = Hm + (1e-10 * max(np.trace(Hm) / n, 1e-12)) * np.eye(n)
        g = ev.g
        box_lo, box_hi = lo - z, hi - z
        fin_lo, fin_hi = np.isfinite(box_lo), np.isfinite(box_hi)
        rows = [-np.eye(n)[fin_lo], np.eye(n)[fin_hi]]
        rhs = [-box_lo[fin_lo], box_hi[fin_hi]]
        if has_c:  # the rows c + Jc d <= t in the sign of a violation
            c, Jc = -ev.c, -ev.Jc
            viol0 = float(max(0.0, c.max()))
        else:
            viol0 = 0.0
        at_bound = np.concatenate([box_lo[fin_lo] == 0.0, box_hi[fin_hi] == 0.0])
        while True:
            if has_c:  # variables [d, t]: c + Jc d <= t, t >= 0, penalty rho t
                A = np.vstack([np.hstack([np.vstack(rows), np.zeros((sum(r.shape[0] for r in rows), 1))]),
                               np.hstack([Jc, -np.ones((c.size, 1))]),
                               np.hstack([np.zeros((1, n)), -np.ones((1, 1))])])
                b = np.concatenate(rhs + [-c, [0.0]])
                He = np.zeros((n + 1, n + 1))
                He[:n, :n] = Hm
                He[n, n] = 1e-8 * max(np.trace(Hm) / n, 1e-12)
                start = np.append(np.zeros(n), viol0)
                work = np.concatenate([at_bound, np.zeros(c.size, dtype=bool), [viol0 == 0.0]])
                sol = _primal_qp(qp, He, np.append(g, rho), A, b, start, work)
                d, t = sol[:n], float(max(sol[n], 0.0))
                lin_viol = float(max(0.0, (c + Jc @ d).max()))
                if t > 1e-6 * max(1.0, viol0) and lin_viol > ctol and rho < rho_max:
                    rho *= 10.0  # the linearised constraints may still be met: insist
                    continue
            else:
                A, b = np.vstack(rows), np.concatenate(rhs)
                d = _primal_qp(qp, Hm, g, A, b, np.zeros(n), at_bound)
                lin_viol = 0.0
            break
        pred = -(g @ d + 0.5 * d @ Hm @ d) + rho * (viol0 - lin_viol)
        if pred <= tol or np.abs(d).max() <= 1e-9:
            converged, message = True, "converged"
            break
        zt, et, n_tried = backtrack(trial, merit, z, d, lo, hi, merit(ev, z), pred)
        n_eval += n_tried
        if zt is None:
            converged, message = pred <= 1e3 * tol, "line search found no decrease"
            break
        z = zt
        ev = evaluate(z)
        n_eval += 1
    return SQPResult(z=z, evaluation=ev, success=converged and violation(ev) <= ctol, message=message, n_iter=it,
                     converged=converged, n_evaluations=n_eval)


def _primal_qp(qp: str, Hm, g, A, b, start, work) -> np.ndarray:
    """The subproblem of :func:`linf_elastic_sqp`: the warm-started active set, else the interior point."""
    if qp == "active-set":
        x, ok = active_set_qp(Hm, g, A, b, start, work, max_iter=3 * (g.size + b.size))
        if ok:
            return x
    return interior_point_qp(Hm, g, A, b)[0]


def interior_point_qp(Hm: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, *, tol: float = 1e-9,
                      max_iter: int = 50) -> tuple[np.ndarray, np.ndarray, bool]:
    """min 1/2 x'Hx + g'x s.t. A x <= b, H positive definite: Mehrotra primal-dual interior point.

    Returns the solution, the multipliers (n_rows,) and whether the tolerances were met (Nocedal & Wright
    2006, Algorithm 16.4, with the inequality slacks s = b - A x eliminated in the normal equations).
    """
    n, m = g.size, b.size
    if m == 0:
        return sla.cho_solve(sla.cho_factor(Hm), -g), np.zeros(0), True
    x = np.zeros(n)
    s = np.maximum(b - A @ x, 1.0)
    lam = np.ones(m)
    gscale, bscale = 1.0 + np.abs(g).max(), 1.0 + np.abs(b).max()
    ok = False
    for _ in range(max_iter):
        rd = Hm @ x + g + A.T @ lam
        rp = A @ x + s - b
        mu = float(s @ lam) / m
        if np.abs(rd).max() <= tol * gscale and np.abs(rp).max() <= tol * bscale and mu <= tol * gscale:
            ok = True
            break
        fac = sla.cho_factor(Hm + A.T @ ((lam / s)[:, None] * A))
        dx, ds, dl = _ipm_direction(fac, A, rd, rp, s, lam, s * lam)
        a_aff = _max_step(s, ds, lam, dl)
        mu_aff = float((s + a_aff * ds) @ (lam + a_aff * dl)) / m
        sigma = (mu_aff / mu) ** 3 if mu > 0 else 0.0
        dx, ds, dl = _ipm_direction(fac, A, rd, rp, s, lam, s * lam + ds * dl - sigma * mu)
        alpha = min(1.0, 0.99 * _max_step(s, ds, lam, dl, cap=np.inf))
        x, s, lam = x + alpha * dx, s + alpha * ds, lam + alpha * dl
    return x, lam, ok


def _ipm_direction(fac, A, rd, rp, s, lam, rc):
    """Newton direction (dx, ds, dlam) of the interior-point method for the complementarity residual rc."""
    dx = sla.cho_solve(fac, -rd + A.T @ ((rc - lam * rp) / s))
    ds = -rp - A @ dx
    return dx, ds, -(rc + lam * ds) / s


def _max_step(s, ds, lam, dl, *, cap: float = 1.0) -> float:
    """Largest alpha <= cap with s + alpha ds >= 0 and lam + alpha dl >= 0."""
    alpha = cap
    neg = ds < 0
    if neg.any():
        alpha = min(alpha, float(np.min(-s[neg] / ds[neg])))
    neg = dl < 0
    if neg.any():
        alpha = min(alpha, float(np.min(-lam[neg] / dl[neg])))
    return alpha


def active_set_qp(Hm: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, x: np.ndarray,
                  working: np.ndarray, *, max_iter: int) -> tuple[np.ndarray, bool]:
    """min 1/2 x'Hx + g'x s.t. A x <= b from a feasible x: primal active set (Nocedal & Wright 2006, Alg. 16.3).

    ``working`` (n_rows,) bool marks rows active at ``x`` to start from (linearly independent); warm starts
    from the previous iterate's active bounds make it a few equality-constrained solves. Returns the solution
    and whether it converged within ``max_iter`` iterations.
    """
    n = g.size
    W = working.copy()
    for _ in range(max_iter):
        rows = np.flatnonzero(W)
        q = rows.size
        kkt = np.zeros((n + q, n + q))
        kkt[:n, :n] = Hm
        kkt[:n, n:] = A[rows].T
        kkt[n:, :n] = A[rows]
        try:
            sol = np.linalg.solve(kkt, np.concatenate([-(Hm @ x + g), np.zeros(q)]))
        except np.linalg.LinAlgError:
            return x, False
        p, lam = sol[:n], sol[n:]
        if np.abs(p).max() <= 1e-11 * (1.0 + np.abs(x).max()):
            if q == 0 or lam.min() >= -1e-10 * (1.0 + np.abs(lam).max()):
                return x, True
            W[rows[np.argmin(lam)]] = False
            continue
        Ap = A @ p
        cand = (~W) & (Ap > 1e-14 * (1.0 + np.abs(p).max()))
        alpha, block = 1.0, -1
        if cand.any():
            ratios = np.maximum(b[cand] - A[cand] @ x, 0.0) / Ap[cand]
            j = int(np.argmin(ratios))
            if ratios[j] < 1.0:
                alpha, block = float(ratios[j]), int(np.flatnonzero(cand)[j])
        x = x + alpha * p
        if block >= 0:
            W[block] = True
    return x, False
