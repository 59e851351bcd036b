"""Sample-based stochastic model predictive control on an SDE (section 2.3 and Algorithm 2 of the paper).

At every control instant :meth:`SMPC.step` solves the sample-average problem of the paper's Eq. (12)-(13)::

    min_U  E[ ||X_mp - r||^2_Qmp + sum_{k=0}^{mp-1} ||X_k - r||^2_Q ] + sum_i ||u_i||^2_Ru + ||du_i||^2_Rdu
    s.t.   lo <= A E[X_k] <= hi  (k = 1..mp),   u_min <= u_i <= u_max,   du_min <= du_i <= du_max

over the control sequence ``U = (u_0 .. u_{mc-1})`` (held at ``u_{mc-1}`` up to the prediction horizon
``mp``), where the expectations are averages over ``n_paths`` Euler-Maruyama rollouts of the model (Eq. 11)
from the measured state, and returns the first command (the receding-horizon law, Eq. 10).

Decisions:

* **Common random numbers.** The Brownian increments of the rollouts are drawn once per control instant
  (from the controller's generator) and held fixed while the optimiser works, so the sample-average
  objective is a smooth deterministic function of U (sample average approximation; Shapiro, Dentcheva &
  Ruszczynski, *Lectures on Stochastic Programming*, 2009, ch. 5).
* **Exact gradients.** The rollouts carry forward sensitivities ``S = dX/dU`` (tangent-linear Euler-Maruyama
  with the model's analytic drift Jacobians), vectorised over paths, so the cost and every constraint come
  with their exact gradients from one rollout (:mod:`masmpc._rollout`). An :class:`masmpc.IdentifiedSDE` is
  evaluated there by a numpy function generated from its selected terms (drift, Jacobians, diffusion
  entries and their derivatives in one call); a state- or control-dependent diffusion enters through the
  exact tangent of its Cholesky factor. Other models are called through the protocol, their factor
  differentiated by forward differences (one ``diffusion`` call per Euler step for all perturbations).
* **Gauss-Newton SQP** (default ``solver="sqp"``, :func:`masmpc.sqp.linf_elastic_sqp`, the SQP of
  :class:`masmpc.PredictorSMPC` too). The cost is a sum of squares, so ``J^T W J`` from the same
  sensitivities is its Gauss-Newton Hessian; an SQP with it, l-infinity elastic QP subproblems on the state
  constraints (an infeasible problem ends at the point of least largest violation), the increment bounds as
  hard linear rows and the command bounds as the box, and an exact-penalty line search needs a handful of
  rollouts per solve, where a quasi-Newton method learns the curvature from one rollout per iteration. The
  increment bounds are met from the start: a warm start that breaks them is first projected onto them and
  the command bounds; only where the two admit no plan at all (a ``u0`` outside ``u_bounds``) do the
  increment rows join the elastic constraints. SLSQP (scipy) on the same exact gradients stays available as
  ``solver="slsqp"`` (the comparison with CasADi + IPOPT: ``bench/bench_smpc_casadi.py``).
* **Dead time.** With ``delay = d`` control steps a command takes effect ``d`` steps after it is issued. The
  controller keeps the ``d`` commands in flight, rolls them out first and optimises only what it can
  still change; the first decision is the command issued now.
* **Scaling.** Decisions are scaled by the half-range of their bounds and the cost by its value at the
  warm start, which keeps the optimiser's tolerances meaningful for states of any magnitude.

The model is anything with ``n_states``, ``n_controls``, ``drift(x, u)``, ``drift_jacobian(x, u)`` and
``diffusion(x, u)`` of the shapes of :class:`masmpc.IdentifiedSDE` (an identified model, or the true one
of :mod:`masmpc.systems` for comparison); ``constant_diffusion = True`` lets the controller factor the
diffusion once.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ._rollout import Predictor
from ._smpc_checks import (
    as_bounds,
    as_horizons,
    as_positive_int,
    as_reference,
    as_room_bounds,
    as_weight,
    decision_index,
)
from ._smpc_problem import SampleAverageProblem
from .errors import ControlError
from .sqp import Evaluation, Rejected, interior_point_qp, linf_elastic_sqp

__all__ = ["SMPC", "SMPCStep"]

_SUBSTEP_STIFFNESS = 0.2  # "auto" substeps: h * spectral radius of df/dx <= this at the measured state
_FEASIBLE = 1e-7  # constraint violation (units of A X, resp. of u) counted as met
SOLVERS = ("sqp", "slsqp")


@dataclass(frozen=True)
class SMPCStep:
    """The solution of one control instant.

    Attributes
    ----------
    u : ndarray, shape (q,)
        The command issued now (it acts after ``delay`` control steps).
    plan : ndarray, shape (mc, q)
        The optimised decision sequence; ``plan[0] == u``.
    applied : ndarray, shape (mp, q)
        The control the rollouts applied at each of the ``mp`` steps (commands in flight, then ``plan`` held
        at its last value).
    cost : float
        Sample-average cost of ``plan``.
    mean, std : ndarray, shape (mp + 1, m)
        Ensemble mean and standard deviation of the predicted states at the control instants (row 0 is the
        measured state).
    max_violation : float
        Largest violation of the expectation constraints ``lo <= A E[X_k] <= hi`` (0 when met), in the units
        of ``A X``.
    success : bool
        The optimiser's verdict (False: ``plan`` is the best iterate found, see ``message``).
    message : str
    n_iter, n_evaluations : int
        Optimiser iterations and rollouts (each rollout gives cost, constraints and their gradients).
    substeps : int
        Euler-Maruyama steps per control step used for the prediction.
    solve_time : float
        Seconds of wall time of :meth:`SMPC.step`.
    """

    u: np.ndarray
    plan: np.ndarray
    applied: np.ndarray
    cost: float
    mean: np.ndarray
    std: np.ndarray
    max_violation: float
    success: bool
    message: str
    n_iter: int
    n_evaluations: int
    substeps: int
    solve_time: float


@dataclass(frozen=True)
class _PlanRollout:
    """One rollout of a plan inside :meth:`SMPC.step` (gradients w.r.t. the scaled decisions z, n = mc q).

    Attributes: ``plan`` (mc, q); ``xs`` (mp + 1, P, m) states at the control instants; ``cost``; ``grad``
    (n,); ``hess`` (n, n) Gauss-Newton Hessian (None for SLSQP); ``cs`` (n_c,) state constraints (>= 0 when
    met) and ``cj`` (n_c, n) their Jacobian; ``applied`` (mp, q) the controls of the rollout.
    """

    plan: np.ndarray
    xs: np.ndarray
    cost: float
    grad: np.ndarray
    hess: np.ndarray | None
    cs: np.ndarray
    cj: np.ndarray
    applied: np.ndarray


# --------------------------------------------------------------------------- the controller
class SMPC:
    """Stochastic MPC on an SDE model by sample-average Euler-Maruyama rollouts (Algorithm 2).

    Parameters
    ----------
    model : IdentifiedSDE or compatible
        Prediction model with ``n_controls >= 1`` (see the module docstring for the protocol).
    dt : float
        Control interval (s, or the model's time unit); commands are held over it.
    horizon : int
        Prediction horizon ``mp`` in control steps (Table 1: 10).
    control_horizon : int, optional
        ``mc <= mp`` decision steps; the last one is held to the end of the horizon. Default ``horizon``.
    n_paths : int
        Rollouts per evaluation (Table 1: 100 or 200).
    substeps : int or "auto"
        Euler-Maruyama steps per control interval. ``"auto"``: the fewest with ``h * rho(df/dx) <= 0.2`` at
        the measured state (re-evaluated at every step, at most 1000).
    Q, Q_terminal : array_like
        State weights: a number, ``m`` diagonal entries or an (m, m) PSD matrix. ``Q_terminal`` defaults to
        ``Q``.
    R_u, R_du : array_like
        Weights of the commands and of their increments (the first increment is taken from the last command
        issued): a number, ``q`` entries or a (q, q) PSD matrix.
    u_bounds, du_bounds : (lo, hi), optional
        Bounds of each command and of each increment, numbers or arrays of length q (``+-inf`` allowed);
        ``lo < hi`` for every entry (a command or increment fixed by ``lo == hi`` is refused: it leaves no
        decision, as :class:`masmpc.PredictorSMPC` refuses its ``decision_bounds``).
    state_bounds : (lo, hi), optional
        Bounds on ``A E[X_k]`` for k = delay + 1..mp (the states the decisions can change), the paper's
        expectation constraints (Eq. 13a); arrays of the length of ``A``'s rows, ``+-inf`` for a one-sided
        bound.
    state_matrix : array_like, shape (n_c, m), optional
        ``A`` of the state bounds; default the identity.
    back_off : float
        Tightens every state bound by this many ensemble standard deviations (``E[y] - kappa sd(y) >= lo``),
        a Gaussian approximation of the chance constraint ``P(y >= lo) >= Phi(kappa)``; 0 (default) gives the
        paper's expectation constraints.
    antithetic : bool
        Pair every Brownian path with its negative (antithetic variates): the sample mean of the increments is
        exactly 0, so the linear part of the dynamics is averaged without sampling error.
    delay : int
        Dead time in control steps (``0 <= delay < horizon``).
    u0 : array_like, shape (q,), optional
        The command before the first step (for the first increment and the commands in flight); default 0
        clipped into ``u_bounds``.
    max_iter : int
        Optimiser iterations per step.
    tol : float
        Optimiser tolerance on the scaled problem (the cost is 1 at the warm start): the SQP stops when the
        predicted decrease of its merit function is below it, SLSQP when the decrease of the cost is.
    solver : {"sqp", "slsqp"}
        ``"sqp"`` (default): a Gauss-Newton SQP on the sum-of-squares structure of the problem (its Hessian
        comes from the rollout's sensitivities), with l-infinity elastic QP subproblems solved by a
        warm-started active-set method (:func:`masmpc.sqp.linf_elastic_sqp`, shared with
        :class:`masmpc.PredictorSMPC`).
        ``"slsqp"``: scipy's SLSQP (quasi-Newton) on the same exact gradients.
    rng : numpy.random.Generator or int, optional
        Source of the rollouts' Brownian increments.
    """

    def __init__(self, model, *, dt: float, horizon: int = 10, control_horizon: int | None = None,
                 n_paths: int = 100, substeps="auto", Q=1.0, Q_terminal=None, R_u=0.0, R_du=0.0,
                 u_bounds=None, du_bounds=None, state_bounds=None, state_matrix=None, delay: int = 0,
                 back_off: float = 0.0, antithetic: bool = True, u0=None, max_iter: int = 100,
                 tol: float = 1e-6, solver: str = "sqp", rng=None):
        needed = ("n_states", "n_controls", "drift", "drift_jacobian", "diffusion")
        missing = [a for a in needed if not hasattr(model, a)]
        if missing:
            raise ControlError(f"model: expected an SDE model with {', '.join(needed)} (e.g. masmpc.IdentifiedSDE), "
                               f"got a {type(model).__name__} without {', '.join(missing)}")
        m, q = int(model.n_states), int(model.n_controls)
        if q < 1:
            raise ControlError("model: has no control input (n_controls = 0); identify it with u=... so that "
                               "the controller can learn how the control enters")
        if not (isinstance(dt, int | float | np.floating | np.integer) and math.isfinite(dt) and dt > 0):
            raise ControlError(f"dt: expected a finite number > 0, got {dt!r}")
        self.model, self.m, self.q, self.dt = model, m, q, float(dt)
        self.horizon, mc = as_horizons(horizon, control_horizon)
        self.control_horizon = mc
        self.n_paths = as_positive_int(n_paths, "n_paths")
        if not (substeps == "auto" or (isinstance(substeps, int | np.integer) and 1 <= substeps)):
            raise ControlError(f"substeps: expected 'auto' or an integer >= 1, got {substeps!r}")
        self.substeps = substeps
        self.Q = as_weight(Q, m, "Q")
        self.Q_terminal = self.Q if Q_terminal is None else as_weight(Q_terminal, m, "Q_terminal")
        # weight of each control instant k = 0..mp in the cost: Q, and Q_terminal at the end of the horizon
        self._stage_weights = np.concatenate([np.broadcast_to(self.Q, (self.horizon, m, m)), self.Q_terminal[None]])
        self.R_u = as_weight(R_u, q, "R_u")
        self.R_du = as_weight(R_du, q, "R_du")
        self.u_lo, self.u_hi = as_room_bounds(
            u_bounds, q, "u_bounds", what="command",
            hint="a command held at one value is no decision: leave it out of the model's inputs (identify the "
                 "model with it as part of the plant) or give it a range")
        self.du_lo, self.du_hi = as_room_bounds(
            du_bounds, q, "du_bounds", what="increment",
            hint="fixed increments leave every command decided by u0 alone: give them a range")
        A = np.eye(m) if state_matrix is None else np.asarray(state_matrix, dtype=float)
        if A.ndim != 2 or A.shape[1] != m or not np.all(np.isfinite(A)):
            raise ControlError(f"state_matrix: expected a finite array of shape (n_c, {m}), got shape {A.shape}")
        self.A = A
        self.x_lo, self.x_hi = as_bounds(state_bounds, A.shape[0], "state_bounds")
        self.delay = as_positive_int(delay, "delay", minimum=0)
        if self.delay >= self.horizon:
            raise ControlError(f"delay: expected fewer than horizon = {self.horizon} control steps, got "
                               f"{self.delay} (the commands would act after the prediction ends)")
        if not (isinstance(back_off, int | float | np.floating) and math.isfinite(back_off) and back_off >= 0):
            raise ControlError(f"back_off: expected a finite number >= 0 (standard deviations), got {back_off!r}")
        self.back_off = float(back_off)
        if not isinstance(antithetic, bool | np.bool_):
            raise ControlError(f"antithetic: expected True or False, got {antithetic!r}")
        self.antithetic = bool(antithetic)
        self.max_iter = as_positive_int(max_iter, "max_iter")
        if not (isinstance(tol, int | float) and tol > 0):
            raise ControlError(f"tol: expected a number > 0, got {tol!r}")
        self.tol = float(tol)
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self._u0 = self._initial_command(u0)
        if solver not in SOLVERS:
            raise ControlError(f"solver: expected one of {', '.join(SOLVERS)}, got {solver!r}")
        self.solver = solver
        self._predictor = Predictor(model)
        self._const_diffusion = self._predictor.constant_diffusion
        self._noise_factor_const = self._predictor.noise_factor_const
        self._decision_index = decision_index(self.horizon, self.delay, mc)
        self._problem = SampleAverageProblem(
            stage_weights=self._stage_weights, R_u=self.R_u, R_du=self.R_du, A=self.A, x_lo=self.x_lo,
            x_hi=self.x_hi, first=1 + self.delay, back_off=self.back_off, du_lo=self.du_lo, du_hi=self.du_hi,
            control_horizon=mc)
        span = self.u_hi - self.u_lo
        self._u_scale = np.where(np.isfinite(span) & (span > 0), 0.5 * span, 1.0)
        both = np.isfinite(self.u_lo) & np.isfinite(self.u_hi)
        self._u_centre = 0.5 * (np.where(both, self.u_lo, 0.0) + np.where(both, self.u_hi, 0.0))
        self.reset()

    # ------------------------------------------------------------------ state of the receding horizon
    def _initial_command(self, u0) -> np.ndarray:
        if u0 is None:
            return np.clip(np.zeros(self.q), self.u_lo, self.u_hi)
        u0 = np.asarray(u0, dtype=float).reshape(-1)
        if u0.shape != (self.q,) or not np.all(np.isfinite(u0)):
            raise ControlError(f"u0: expected {self.q} finite values, got {u0.tolist()}")
        return u0

    def reset(self) -> None:
        """Forget the commands in flight and the warm start (back to ``u0``)."""
        self._in_flight = np.tile(self._u0, (self.delay, 1))  # (delay, q): issued, not yet acting
        self._last = self._u0.copy()  # last command issued
        self._plan = np.tile(self._u0, (self.control_horizon, 1))

    def get_state(self) -> dict:
        """The receding-horizon state (commands in flight, last command, warm start, generator state).

        With :meth:`set_state` a step can be undone and redone identically (a co-simulation master may
        evaluate an instant twice, like FMI's get/set FMU state).
        """
        return {"in_flight": self._in_flight.copy(), "last": self._last.copy(), "plan": self._plan.copy(),
                "rng": self.rng.bit_generator.state}

    def set_state(self, state: dict) -> None:
        """Restore a state returned by :meth:`get_state`."""
        try:
            in_flight, last, plan = (np.asarray(state[k], dtype=float) for k in ("in_flight", "last", "plan"))
            rng_state = state["rng"]
        except (KeyError, TypeError):
            raise ControlError("state: expected a dict returned by SMPC.get_state") from None
        if in_flight.shape != self._in_flight.shape or last.shape != self._last.shape or plan.shape != self._plan.shape:
            raise ControlError("state: shapes do not match this controller (delay, q or control_horizon differ)")
        self._in_flight, self._last, self._plan = in_flight.copy(), last.copy(), plan.copy()
        self.rng.bit_generator.state = rng_state

    @property
    def last_command(self) -> np.ndarray:
        """The last command issued, shape (q,)."""
        return self._last.copy()

    # ------------------------------------------------------------------ model pieces
    def _auto_substeps(self, x0: np.ndarray) -> int:
        if self.substeps != "auto":
            return int(self.substeps)
        jx, _ = self._predictor.drift_jacobian(x0[None], self._last[None])
        rho = float(np.max(np.abs(np.linalg.eigvals(np.asarray(jx)[0]))))
        if not math.isfinite(rho):
            raise ControlError(f"x: the model's drift Jacobian is not finite at the measured state {x0.tolist()}")
        return int(min(1000, max(1, math.ceil(self.dt * rho / _SUBSTEP_STIFFNESS))))

    # ------------------------------------------------------------------ rollout with sensitivities
    def _applied(self, plan: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Controls at the mp steps (mp, q) and the decision index acting at each step (-1: in flight)."""
        idx = self._decision_index
        applied = plan[np.maximum(idx, 0)]
        if self.delay:
            applied[:self.delay] = self._in_flight
        return applied, idx

    def _rollout(self, x0, plan, xi, n_sub, *, gradients: bool = True):
        """States at the control instants (mp + 1, P, m), their sensitivities (mp + 1, P, m, mc * q) (None
        without ``gradients``) and the applied controls (mp, q).

        ``xi`` are the increments (n, P, m) from :meth:`_brownian`: for a constant diffusion already the noise
        terms ``G xi``, else standard normal (the factor is then evaluated along the paths).
        """
        applied, idx = self._applied(plan)
        xs, ss = self._predictor.rollout(x0, applied, idx, xi, n_sub, self.dt, self.control_horizon * self.q,
                                         gradients=gradients)
        return xs, ss, applied

    # ------------------------------------------------------------------ the optimisation problem
    def _reference(self, reference) -> np.ndarray:
        """(horizon + 1, m) reference at the control instants from (m,) or (horizon + 1, m)."""
        return as_reference(reference, self.m, self.horizon)

    def _objective(self, xs, ss, plan, ref):
        """Sample-average cost and its gradient w.r.t. the flattened plan (from the last command issued)."""
        return self._problem.objective(xs, ss, plan, ref, self._last)

    def _gauss_newton(self, ss):
        return self._problem.gauss_newton(ss)

    def _state_constraints(self, xs, ss):
        return self._problem.state_constraints(xs, ss)

    def _increment_constraints(self, plan):
        return self._problem.increment_constraints(plan, self._last)

    # ------------------------------------------------------------------ one control instant
    def step(self, x, reference) -> SMPCStep:
        """Solve the problem at the measured state and issue the first command.

        Parameters
        ----------
        x : array_like, shape (m,) or (n_paths, m)
            Measured state, or an ensemble of state estimates (one per rollout).
        reference : array_like, shape (m,) or (horizon + 1, m)
            Set point, or the reference at the control instants k = 0..horizon.

        Returns
        -------
        SMPCStep
        """
        t0 = time.perf_counter()
        m, q, P = self.m, self.q, self.n_paths
        try:
            x = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            raise ControlError(f"x: expected {m} numbers, got {x!r}") from None
        if x.shape not in ((m,), (P, m)) or not np.all(np.isfinite(x)):
            raise ControlError(f"x: expected finite values of shape ({m},) or ({P}, {m}), got "
                               f"{x.tolist() if x.size <= 8 else x.shape}")
        ref = self._reference(reference)
        x0 = np.broadcast_to(x, (P, m)).copy()
        n_sub = self._auto_substeps(x0.mean(axis=0))
        xi = self._brownian(self.rng, self.horizon * n_sub, P)
        # warm start: the previous plan shifted by one step, clipped into the bounds
        warm = np.concatenate([self._plan[1:], self._plan[-1:]]) if self.control_horizon > 1 else self._plan
        warm = np.clip(warm, self.u_lo, self.u_hi)
        mc = self.control_horizon
        us = np.tile(self._u_scale, mc)
        sqp = self.solver == "sqp"
        cache: dict = {"key": None, "rollout": None}  # the last plan evaluated (the optimisers ask twice)
        n_eval = [0]

        def to_plan(z):
            return (z.reshape(mc, q) * self._u_scale + self._u_centre)

        def evaluate(z) -> _PlanRollout:
            key = z.tobytes()
            if cache["key"] != key:
                plan = to_plan(z)
                with np.errstate(over="ignore", invalid="ignore"):  # divergence is detected just below
                    xs, ss, applied = self._rollout(x0, plan, xi, n_sub)
                n_eval[0] += 1
                if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ss))):
                    raise _Diverged(plan)
                cost, grad = self._objective(xs, ss, plan, ref)
                cs, cj = self._state_constraints(xs, ss)
                hess = us[:, None] * self._gauss_newton(ss) * us[None, :] if sqp else None
                cache["key"] = key
                cache["rollout"] = _PlanRollout(plan=plan, xs=xs, cost=cost, grad=grad * us, hess=hess, cs=cs,
                                                cj=cj * us, applied=applied)
                remember(cache["rollout"])
            return cache["rollout"]

        best: dict = {}  # the best iterate: "score", "rollout" and "viol"

        def remember(r: _PlanRollout):
            # best iterate: feasible with the least cost; else meeting the increment bounds (the actuator's
            # rate limit) with the least state-constraint violation (then the least cost)
            viol = float(max(0.0, -r.cs.min())) if r.cs.size else 0.0
            inc = self._increment_constraints(r.plan)[0]
            inc_viol = float(max(0.0, -inc.min())) if inc.size else 0.0
            score = (viol > _FEASIBLE or inc_viol > _FEASIBLE, inc_viol > _FEASIBLE,
                     viol if viol > _FEASIBLE else 0.0, r.cost)
            if score < best.get("score", (True, True, np.inf, np.inf)):
                best.update(score=score, rollout=r, viol=viol)

        z0 = ((warm - self._u_centre) / self._u_scale).reshape(-1)
        try:
            first = evaluate(z0)
        except _Diverged:
            raise ControlError(f"model: the predicted paths diverge (NaN or inf) from x = {x0[0].tolist()} with "
                               f"the warm-start controls {warm.tolist()}; check the model or shorten dt") from None
        scale = max(first.cost, 1e-12)
        lo = np.tile((self.u_lo - self._u_centre) / self._u_scale, mc)
        hi = np.tile((self.u_hi - self._u_centre) / self._u_scale, mc)
        inc_vals, inc_jac = self._increment_constraints(to_plan(z0))
        A_inc = inc_jac * us  # the increment bounds are linear in z: vals(z) = A z - b
        b_inc = A_inc @ z0 - inc_vals
        if sqp:
            success, message, n_iter = self._solve_sqp(evaluate, z0, lo, hi, A_inc, b_inc, scale)
        else:
            success, message, n_iter = self._solve_slsqp(evaluate, z0, lo, hi, A_inc, b_inc, scale)
        kept = best["rollout"]
        plan = kept.plan.copy()
        xs = kept.xs
        self._plan = plan.copy()
        u = plan[0].copy()
        self._issue(u)
        return SMPCStep(u=u, plan=plan, applied=kept.applied, cost=float(kept.cost),
                        mean=xs.mean(axis=1), std=xs.std(axis=1, ddof=1) if P > 1 else np.zeros((self.horizon + 1, m)),
                        max_violation=float(best["viol"]), success=success, message=message, n_iter=n_iter,
                        n_evaluations=n_eval[0], substeps=n_sub, solve_time=time.perf_counter() - t0)

    def _solve_sqp(self, evaluate, z0, lo, hi, A_inc, b_inc, scale):
        """The Gauss-Newton SQP of :func:`masmpc.sqp.linf_elastic_sqp` on the scaled problem: (success, message,
        iterations). The increment bounds are its hard linear rows, from a start that meets them (the warm
        start, else its projection onto the increment and command bounds); where these bounds admit no plan
        (a ``u0`` outside ``u_bounds``), the increment rows join the elastic constraints instead."""
        start = _meet_linear(z0, lo, hi, A_inc, b_inc)
        hard = start is not None

        def scaled(z):
            try:
                c = evaluate(z)
            except _Diverged:
                raise Rejected() from None
            cs, cj = c.cs, c.cj
            if not hard and b_inc.size:
                cs, cj = np.concatenate([cs, A_inc @ z - b_inc]), np.vstack([cj, A_inc])
            return Evaluation(F=c.cost / scale, g=c.grad / scale, H=c.hess / scale, c=cs, Jc=cj)

        z = z0 if start is None else start
        try:
            first = scaled(z)
        except Rejected:  # only a projected start can diverge (z0's rollout succeeded): start from z0
            z, hard = z0, False
            first = scaled(z0)
        res = linf_elastic_sqp(scaled, scaled, first, z, lo, hi, max_iter=self.max_iter, tol=self.tol,
                               ctol=_FEASIBLE, A_lin=A_inc if hard else None, b_lin=b_inc if hard else None)
        message = res.message
        if res.converged and not res.success:
            message = "converged to a point that violates the constraints (infeasible problem)"
        return res.success, message, res.n_iter

    def _solve_slsqp(self, evaluate, z0, lo, hi, A_inc, b_inc, scale):
        """scipy's SLSQP on the scaled problem: (success, message, iterations)."""

        def fun(z):
            c = evaluate(z)
            return c.cost / scale, c.grad / scale

        constraints = []
        if self.x_lo.size and (np.isfinite(self.x_lo).any() or np.isfinite(self.x_hi).any()):
            constraints.append({"type": "ineq", "fun": lambda z: evaluate(z).cs,
                                "jac": lambda z: evaluate(z).cj})
        if b_inc.size:
            constraints.append({"type": "ineq", "fun": lambda z: A_inc @ z - b_inc, "jac": lambda z: A_inc})
        bounds = list(zip(np.where(np.isfinite(lo), lo, None), np.where(np.isfinite(hi), hi, None), strict=True))
        try:
            res = minimize(fun, z0, jac=True, method="SLSQP", bounds=bounds, constraints=constraints,
                           options={"maxiter": self.max_iter, "ftol": self.tol})
            evaluate(np.clip(res.x, lo, hi))
            return bool(res.success), str(res.message), int(res.nit)
        except _Diverged as exc:
            return False, f"a trial plan {exc.plan.tolist()} made the prediction diverge; kept the best plan " \
                          "found before", -1

    def _brownian(self, gen: np.random.Generator, n: int, P: int) -> np.ndarray:
        """Increments (n, P, m) for :meth:`_rollout`, drawn once per control instant: standard normal, antithetic
        pairs if asked (an odd last path is drawn plainly), times the diffusion factor if it is constant."""
        if not self.antithetic or P < 2:
            xi = gen.standard_normal((n, P, self.m))
        else:
            half = gen.standard_normal((n, P // 2, self.m))
            parts = [half, -half]
            if P % 2:
                parts.append(gen.standard_normal((n, 1, self.m)))
            xi = np.concatenate(parts, axis=1)
        return xi @ self._noise_factor_const.T if self._const_diffusion else xi

    def _issue(self, u: np.ndarray) -> None:
        if self.delay:
            self._in_flight = np.concatenate([self._in_flight[1:], u[None]])
        self._last = u.copy()

    def predict(self, x, plan, *, n_paths: int | None = None, rng=None) -> np.ndarray:
        """Roll the model out under a given plan (no optimisation); states at the control instants.

        Parameters
        ----------
        x : array_like, shape (m,)
        plan : array_like, shape (control_horizon, q)
        n_paths : int, optional
            Default the controller's.
        rng : numpy.random.Generator or int, optional

        Returns
        -------
        ndarray, shape (n_paths, horizon + 1, m)
        """
        P = self.n_paths if n_paths is None else as_positive_int(n_paths, "n_paths")
        x = np.asarray(x, dtype=float)
        plan = np.asarray(plan, dtype=float)
        if x.shape != (self.m,) or plan.shape != (self.control_horizon, self.q):
            raise ControlError(f"x, plan: expected shapes ({self.m},) and ({self.control_horizon}, {self.q}), got "
                               f"{x.shape} and {plan.shape}")
        n_sub = self._auto_substeps(x)
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        xi = self._brownian(gen, self.horizon * n_sub, P)
        xs, _, _ = self._rollout(np.broadcast_to(x, (P, self.m)).copy(), plan, xi, n_sub, gradients=False)
        return np.swapaxes(xs, 0, 1)


class _Diverged(Exception):
    def __init__(self, plan):
        super().__init__("diverged")
        self.plan = plan


def _meet_linear(z0, lo, hi, A, b):
    """z0 if it meets ``A z >= b`` (within 1e-12 of the data), else the nearest point meeting ``A z >= b`` and
    ``lo <= z <= hi`` (a QP by :func:`masmpc.sqp.interior_point_qp`); None where that set is empty."""
    if b.size == 0 or np.all(A @ z0 - b >= -1e-12 * (1.0 + np.abs(b).max())):
        return z0
    n = z0.size
    fin_lo, fin_hi = np.isfinite(lo), np.isfinite(hi)
    rows = np.vstack([-np.eye(n)[fin_lo], np.eye(n)[fin_hi], -A])
    rhs = np.concatenate([-lo[fin_lo], hi[fin_hi], -b])
    x, _, ok = interior_point_qp(np.eye(n), -z0, rows, rhs)
    if not ok:
        return None
    x = np.clip(x, lo, hi)
    return x if np.all(A @ x - b >= -1e-9 * (1.0 + np.abs(b).max())) else None
