"""The SQP/QP core of the two stochastic MPCs: one Gauss-Newton SQP and its small dense QPs.

Both controllers (:class:`masmpc.SMPC` on an SDE, :class:`masmpc.PredictorSMPC` on a linear predictor)
minimise a sample-average sum of squares over a few scaled decisions with box bounds and a few smooth
constraints of the ensemble's moments. Their Gauss-Newton Hessian ``J^T W J`` comes for free with the
exact sensitivities of the prediction, so a sequential quadratic programme with that Hessian converges in
a handful of predictions (Nocedal & Wright, *Numerical Optimization*, 2nd ed., 2006, ch. 10.3 and 18).

An evaluation of the scaled problem at a point is an :class:`Evaluation` (cost, gradient, Hessian,
constraints ``c >= 0`` when met and their Jacobian, and the caller's own record of the prediction).
:func:`linf_elastic_sqp` is the SQP of both controllers:

* **l-infinity elastic** subproblems (Nocedal & Wright 18.5 with one penalty variable): one ``t >= 0``
  bounds every linearised violation and is priced at the penalty ``rho``, so every subproblem is feasible
  and an infeasible problem ends at the point of least largest violation; the penalty is multiplied by 10
  while the linearised constraints could still be met;
* optional **hard linear rows** ``A_lin z >= b_lin`` (``SMPC``'s increment bounds), never traded against
  ``c``, from a start that meets them;
* an Armijo line search (:func:`backtrack`) on the exact-penalty merit ``F + rho max(0, -c)``.

Its QP is a primal active-set method warm-started from the bounds active at the current point
(:func:`active_set_qp`, Nocedal & Wright Alg. 16.3) with a Mehrotra primal-dual interior point
(:func:`interior_point_qp`, Alg. 16.4) as its fallback or alone (``qp="interior-point"``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

__all__ = ["Evaluation", "Rejected", "SQPResult", "active_set_qp", "backtrack", "interior_point_qp",
           "linf_elastic_sqp"]

_ARMIJO = 1e-4
_MAX_BACKTRACK = 30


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


# --------------------------------------------------------------------------- the l-infinity elastic SQP
def linf_elastic_sqp(evaluate: Callable[[np.ndarray], Evaluation], trial: Callable[[np.ndarray], Evaluation],
                     ev: Evaluation, z: np.ndarray, lo: np.ndarray, hi: np.ndarray, *, qp: str = "active-set",
                     max_iter: int, tol: float, ctol: float = 1e-6, rho0: float = 100.0,
                     rho_max: float = 1e7, A_lin: np.ndarray | None = None,
                     b_lin: np.ndarray | None = None) -> SQPResult:
    """Minimise F(z) s.t. c(z) >= 0, A_lin z >= b_lin, lo <= z <= hi, from z and its evaluation ``ev``.

    Every subproblem, over ``(d, t)``, is ``min 1/2 d'Hd + g'd + rho t`` s.t. ``-c - Jc d <= t``, ``t >= 0``
    the box and the hard linear rows ``A_lin (z + d) >= b_lin`` (l-infinity elastic mode): feasible whenever
    the box and the linear rows are, and where the linearised constraints cannot be met its solution is the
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
    A_lin, b_lin : ndarray, shapes (n_lin, n) and (n_lin,), optional
        Linear constraints, hard in every subproblem (never traded against ``c``); the start z must meet them
        (every step then keeps them: the line search moves along a segment of their feasible set).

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
        at_bound = [box_lo[fin_lo] == 0.0, box_hi[fin_hi] == 0.0]
        if b_lin is not None and b_lin.size:  # -A_lin d <= A_lin z - b_lin, not in the starting working set
            rows.append(-A_lin)
            rhs.append(np.maximum(A_lin @ z - b_lin, 0.0))
            at_bound.append(np.zeros(b_lin.size, dtype=bool))
        at_bound = np.concatenate(at_bound)
        if has_c:  # the rows c + Jc d <= t in the sign of a violation
            c, Jc = -ev.c, -ev.Jc
            viol0 = float(max(0.0, c.max()))
        else:
            viol0 = 0.0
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
