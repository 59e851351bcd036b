"""Stochastic MPC on an identified discrete-time linear predictor, with a bilinear input and output limits.

The model (e.g. :class:`masmpc.varx.LinearPredictor`) is any object with ``dt`` (s), ``n_outputs`` ny,
``n_controls`` nu, ``n_states`` nz and the matrices ``F (nz, nz)``, ``G (nz, nu)``, ``E (nz, ny)``,
``H (ny, nz)`` and ``noise_cov (ny, ny)`` of the innovations form::

    z_{k+1} = F z_k + G u_k + E e_{k+1},    y_k = H z_k,    e ~ N(0, noise_cov),

whose state ``z`` (past measurements and inputs) is known exactly at every instant. At every instant
:meth:`PredictorSMPC.step` solves, over the decisions ``v_k .. v_{k+N-1}`` (N = ``horizon``)::

    min  (1/P) sum_p sum_{j=1..N} || y^p_{k+j} / y_scale ||^2_Q
         + sum_i R_u ||v_i / h||^2 + R_du ||(v_i - v_{i-1}) / h||^2          (h: half-range of the bounds)
    s.t. lo <= v_i <= hi,
         +- E[s' y_{k+j}] + back_off * std[s' y_{k+j}] <= limit    for every (s, limit), j = 1..N,

where the input is ``u_i = v_i * (w' y_i)`` (bilinear, per path, on the predicted outputs) or ``u_i = v_i``,
and the expectation and standard deviation are sample moments over P rollouts. The first decision is
issued (receding horizon).

Prediction with Markov parameters (no state recursion inside the optimiser)::

    y_{k+j} = H F^j z_k  +  sum_{i=0}^{j-1} H F^{j-1-i} G u_{k+i}  +  sum_{i=1}^{j} H F^{j-i} E e_{k+i}.

The free response (one (N ny, nz) matrix times z) and the noise responses of the paths (one fixed lower
block-Toeplitz matrix times the increments, drawn once per instant: common random numbers, antithetic
pairs) do not depend on the decisions. With a bilinear input, the scalar signals ``s_i = w' y_i`` obey,
per path, ``s = a + T diag(v) s`` with ``T`` the strictly lower block-Toeplitz matrix of the Markov
parameters seen through ``w``: one unit-triangular solve with P right-hand sides (the same matrix for all
paths), not a recursion on nz states. Exact derivatives follow from the same factor:
``dY^p/dv = M (I + diag(v) K) diag(S^p)`` with ``K = (I - T diag(v))^{-1} T``, a matrix common to all paths
times a per-path column scaling; so the Gauss-Newton Hessian of the sample-average cost is the Hadamard
product ``(G' Q G) o (S S' / P)``.

For fixed decisions the prediction is affine in the Gaussian increments, so the predicted outputs are
exactly Gaussian: the back-off form of the output limit is then the Gaussian chance constraint
``P(|s' y_{k+j}| > limit) <= 2 (1 - Phi(back_off))`` at each instant (up to the sampling error of the
moments), and smooth in the decisions, unlike a sample quantile of 20 paths. With antithetic pairs the
sample mean of the increments is exactly zero and, the prediction being affine in them, the sample mean of
the outputs equals the exact mean.

Solvers: ``"sqp"`` (default): sequential quadratic programming with the Gauss-Newton Hessian, linearised
output limits in elastic mode (an l-infinity penalty variable, so every subproblem is feasible and an
infeasible limit gives the plan of least violation), a backtracking line search on the exact-penalty merit
function, and small dense QP solvers: a primal active-set method warm-started from the bounds active at the
current plan, with a primal-dual interior-point method as its fallback (:func:`masmpc.sqp.linf_elastic_sqp`,
the SQP/QP core shared with :class:`masmpc.SMPC`). ``"slsqp"``: scipy's SLSQP with the same analytic
gradients (for comparison, ``bench/bench_predictor_smpc.py``). Both warm start from the previous plan
shifted by one step. The prediction and its derivatives are in :mod:`masmpc._predictor_problem`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ._predictor_problem import Instant, MarkovProblem, PlanPrediction
from ._smpc_checks import (
    as_bounds,
    as_float_array,
    as_nonneg,
    as_positive_int,
    model_matrix,
    move_blocks,
    psd_eigh,
)
from .errors import ControlError
from .sqp import Evaluation, Rejected, linf_elastic_sqp

__all__ = ["PredictorSMPC", "PredictorSMPCEvaluation", "PredictorSMPCStep"]

_FEAS_TOL = 1e-6  # constraint tolerance, relative to each limit
_RHO0 = 100.0  # initial exact-penalty weight (the cost is scaled to 1 at the warm start)
_RHO_MAX = 1e7


@dataclass(frozen=True)
class PredictorSMPCStep:
    """The solution of one control instant.

    Attributes
    ----------
    v : ndarray, shape (nu,)
        The decision issued now (``plan[0]``), in the decision's unit (e.g. N s/m).
    plan : ndarray, shape (horizon, nu)
        The optimised decisions ``v_k .. v_{k+N-1}`` (piecewise constant over the move blocks).
    mean, std : ndarray, shape (horizon + 1, ny)
        Sample mean and standard deviation (ddof 1) of the predicted outputs at ``k .. k+N`` under ``plan``
        (row 0: the measured outputs, std 0), in the outputs' units.
    cost : float
        Sample-average cost of ``plan`` (dimensionless: outputs divided by ``y_scale``, decisions by the
        half-range).
    violation : float
        Largest violation of the output limits ``|E[s'y]| + back_off std[s'y] - limit`` over the horizon, in the
        unit of ``s'y`` (e.g. m); 0 when met.
    success : bool
        The output limits hold at ``plan`` (violation within 1e-6 of the limit); False when they cannot be met
        (then ``plan`` is the plan of least violation found).
    converged : bool
        The solver reached its optimality tolerance within ``max_iter`` iterations.
    message : str
    iterations : int
        Solver iterations (SQP: quadratic subproblems; SLSQP: its major iterations).
    n_evaluations : int
        Predictions evaluated (each gives cost, limits and, where needed, their derivatives).
    solve_time : float
        Seconds of wall time of :meth:`PredictorSMPC.step`.
    """

    v: np.ndarray
    plan: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    cost: float
    violation: float
    success: bool
    converged: bool
    message: str
    iterations: int
    n_evaluations: int
    solve_time: float


@dataclass(frozen=True)
class PredictorSMPCEvaluation:
    """Cost, output-limit values and their exact derivatives for given decisions (:meth:`PredictorSMPC.evaluate`).

    Attributes
    ----------
    cost : float
        Sample-average cost (dimensionless).
    gradient : ndarray, shape (n_blocks * nu,)
        d cost / d decisions (per unit of the decisions' unit, e.g. 1 / (N s/m)).
    limits : ndarray, shape (n_limits, 2, horizon)
        ``+E[s'y_{k+j}] + back_off std`` (index 0) and ``-E[s'y_{k+j}] + back_off std`` (index 1), j = 1..N,
        in the unit of ``s'y``; the limit holds where these are ``<= limit``.
    limits_jacobian : ndarray, shape (n_limits, 2, horizon, n_blocks * nu)
        Their derivatives w.r.t. the decisions.
    mean, std : ndarray, shape (horizon + 1, ny)
        Sample moments of the predicted outputs (row 0 measured).
    """

    cost: float
    gradient: np.ndarray
    limits: np.ndarray
    limits_jacobian: np.ndarray
    mean: np.ndarray
    std: np.ndarray


# --------------------------------------------------------------------------- the controller
class PredictorSMPC:
    """Sample-average stochastic MPC on a discrete-time linear predictor (see the module docstring).

    Parameters
    ----------
    model : LinearPredictor or compatible
        ``dt`` (s), ``n_outputs``, ``n_controls``, ``n_states``, ``F``, ``G``, ``E``, ``H``, ``noise_cov``.
    horizon : int
        Prediction horizon N in model steps (e.g. 30 steps of 0.1 s = 3 s).
    control_horizon : int or sequence of int, optional
        Move blocking: an integer ``mc`` gives ``mc`` near-equal blocks of decisions held constant (the
        shorter blocks first), a sequence gives the block lengths (summing to ``horizon``). Default: one
        decision per step.
    n_paths : int
        Rollouts P of the sample average.
    Q : float or array_like, shape (ny,)
        Weights of the scaled outputs ``y / y_scale``.
    R_u, R_du : float or array_like, shape (nu,)
        Weights of the decisions and of their increments, both divided by the half-range of
        ``decision_bounds`` (by 1 where a bound is infinite); the first increment is taken from the last
        decision issued.
    decision_bounds : (lo, hi), optional
        Bounds of each decision (numbers or (nu,) arrays, in the decision's unit; ``+-inf`` allowed; ``lo <= 0
        <= hi`` is not required). Default unbounded.
    bilinear : array_like, shape (ny,) or (nu, ny), optional
        ``w``: the model's input is ``u_i = v_i * (w' y_i)`` on each path's predicted outputs (row r of an
        (nu, ny) array for input r). None: ``u = v``.
    output_limits : sequence of (s, limit), optional
        Limits ``|E[s' y]| + back_off std[s' y] <= limit`` at every predicted instant, ``s`` of shape (ny,),
        ``limit > 0`` in the unit of ``s' y``.
    back_off : float
        Standard deviations of back-off (2: a Gaussian chance constraint of 2.3 % per side and instant).
    y_scale : float or array_like, shape (ny,)
        Output scales (e.g. the training RMS), in the outputs' units; default 1.
    terminal : array_like, shape (nz, nz), optional
        Weight ``T`` of the terminal cost ``z_N' T z_N`` on the predicted state at the end of the horizon, in
        the units of the cost (e.g. ``P - Q_z`` of an LQ design on the same scaled outputs,
        :meth:`masmpc.lq.LQDesign.terminal_weight`: the cost-to-go after the horizon under unconstrained LQ control). Symmetric
        positive semi-definite. Without it a horizon shorter than the structure's period (3 s against the
        benchmark's 6.3 s) is myopic. Default none.
    antithetic : bool
        Pair every path with its negative (P even; an odd last path is drawn plainly).
    solver : {"sqp", "slsqp"}
    qp : {"active-set", "interior-point"}
        Solver of the SQP's quadratic subproblems: a primal active-set method warm-started from the active
        bounds (falling back to the interior-point method if it does not converge), or the interior-point
        method alone.
    max_iter : int
        Solver iterations per step.
    tol : float
        Optimality tolerance on the scaled problem (the cost is scaled to 1 at the warm start).
    rng : numpy.random.Generator or int, optional
        Source of the increments of the rollouts.
    """

    def __init__(self, model, *, horizon: int, control_horizon=None, n_paths: int = 20, Q=1.0, R_u=0.0,
                 R_du=0.0, decision_bounds=None, bilinear=None, output_limits=(), back_off: float = 2.0,
                 y_scale=1.0, terminal=None, antithetic: bool = True, solver: str = "sqp", qp: str = "active-set",
                 max_iter: int = 30, tol: float = 1e-7, rng=None):
        needed = ("dt", "n_outputs", "n_controls", "n_states", "F", "G", "E", "H", "noise_cov")
        missing = [a for a in needed if not hasattr(model, a)]
        if missing:
            raise ControlError(f"model: expected a linear predictor with {', '.join(needed)} (e.g. "
                               f"masmpc.varx.LinearPredictor), got a {type(model).__name__} without "
                               f"{', '.join(missing)}")
        ny = as_positive_int(model.n_outputs, "model.n_outputs")
        nu = as_positive_int(model.n_controls, "model.n_controls")
        nz = as_positive_int(model.n_states, "model.n_states")
        dt = model.dt
        if not (isinstance(dt, int | float | np.integer | np.floating) and math.isfinite(dt) and dt > 0):
            raise ControlError(f"model.dt: expected a finite number > 0 (s), got {dt!r}")
        F = model_matrix(model, "F", (nz, nz))
        G = model_matrix(model, "G", (nz, nu))
        E = model_matrix(model, "E", (nz, ny))
        Hy = model_matrix(model, "H", (ny, nz))
        cov = model_matrix(model, "noise_cov", (ny, ny))
        lam, vec = psd_eigh(cov, "model.noise_cov", rtol=1e-10, atol=1e-14)
        self.model, self.dt, self.ny, self.nu, self.nz = model, float(dt), ny, nu, nz
        N = self.horizon = as_positive_int(horizon, "horizon")
        self.blocks = move_blocks(control_horizon, N)
        self.n_paths = as_positive_int(n_paths, "n_paths")
        self.Q = as_nonneg(Q, "Q", ny)
        self.R_u = as_nonneg(R_u, "R_u", nu)
        self.R_du = as_nonneg(R_du, "R_du", nu)
        self.lo, self.hi = self._decision_bounds(decision_bounds)
        self.y_scale = self._y_scale(y_scale)
        self.W = self._bilinear(bilinear)
        self.S_lim, self.limits = self._output_limits(output_limits)
        if not (isinstance(back_off, int | float | np.integer | np.floating) and not isinstance(back_off, bool)
                and math.isfinite(back_off) and back_off >= 0):
            raise ControlError(f"back_off: expected a finite number >= 0 (standard deviations), got {back_off!r}")
        self.back_off = float(back_off)
        if not isinstance(antithetic, bool | np.bool_):
            raise ControlError(f"antithetic: expected True or False, got {antithetic!r}")
        self.antithetic = bool(antithetic)
        if solver not in ("sqp", "slsqp"):
            raise ControlError(f"solver: expected 'sqp' or 'slsqp', got {solver!r}")
        self.solver = solver
        if qp not in ("active-set", "interior-point"):
            raise ControlError(f"qp: expected 'active-set' or 'interior-point', got {qp!r}")
        self.qp = qp
        self.max_iter = as_positive_int(max_iter, "max_iter")
        if not (isinstance(tol, int | float) and not isinstance(tol, bool) and 0 < tol < 1):
            raise ControlError(f"tol: expected a number in (0, 1), got {tol!r}")
        self.tol = float(tol)
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)

        # ---- everything that does not depend on the measured state
        root = vec * np.sqrt(np.maximum(lam, 0.0))  # root root' = noise_cov
        self._mp = MarkovProblem(F=F, G=G, E=E, H=Hy, root=root, horizon=N, blocks=self.blocks, Q=self.Q,
                                 y_scale=self.y_scale, R_u=self.R_u, R_du=self.R_du, lo=self.lo, hi=self.hi,
                                 W=self.W, S_lim=self.S_lim, limits=self.limits, back_off=self.back_off,
                                 terminal=terminal)
        self.reset()

    # ------------------------------------------------------------------ options
    def _decision_bounds(self, value):
        lo, hi = as_bounds(value, self.nu, "decision_bounds")  # shape, NaN and lo <= hi checks shared with SMPC
        if np.any(lo >= hi) or np.any(lo == np.inf) or np.any(hi == -np.inf):
            raise ControlError(f"decision_bounds: expected lo < hi (a decision with room to move), got "
                               f"lo={lo.tolist()}, hi={hi.tolist()}")
        return lo, hi

    def _y_scale(self, value):
        try:
            arr = np.broadcast_to(np.asarray(value, dtype=float), (self.ny,)).copy()
        except (TypeError, ValueError):
            raise ControlError(f"y_scale: expected a number or {self.ny} numbers > 0, got {value!r}") from None
        if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise ControlError(f"y_scale: expected finite numbers > 0 (the outputs' units), got {arr.tolist()}")
        return arr

    def _bilinear(self, value):
        if value is None:
            return None
        try:
            w = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ControlError(f"bilinear: expected None or an array of shape ({self.ny},) or "
                               f"({self.nu}, {self.ny}), got {value!r}") from None
        if w.shape == (self.ny,) and self.nu == 1:
            w = w[None]
        if w.shape != (self.nu, self.ny) or not np.all(np.isfinite(w)):
            raise ControlError(f"bilinear: expected a finite array of shape ({self.nu}, {self.ny})"
                               + (f" or ({self.ny},)" if self.nu == 1 else "") + f", got shape {w.shape}")
        return w

    def _output_limits(self, value):
        ny = self.ny
        try:
            pairs = list(value)
            if not pairs:
                return np.zeros((0, ny)), np.zeros(0)
            S = np.array([np.asarray(s, dtype=float).reshape(-1) for s, _ in pairs]).reshape(len(pairs), -1)
            L = np.array([float(lim) for _, lim in pairs])
        except (TypeError, ValueError):
            raise ControlError(f"output_limits: expected a sequence of pairs (s of {ny} numbers, limit > 0), "
                               f"got {value!r}") from None
        if S.size == 0:
            return np.zeros((0, ny)), np.zeros(0)
        if S.shape[1] != ny or not np.all(np.isfinite(S)):
            raise ControlError(f"output_limits: expected every s to be {ny} finite numbers, got shape "
                               f"{S.shape[1:]}")
        if not np.all(np.isfinite(L)) or np.any(L <= 0):
            raise ControlError(f"output_limits: expected every limit to be a finite number > 0, got {L.tolist()}")
        return S, L

    # ------------------------------------------------------------------ receding-horizon state
    def reset(self) -> None:
        """Forget the warm start and the last decision (back to 0 clipped into the bounds)."""
        v0 = np.clip(np.zeros(self.nu), self.lo, self.hi)
        self._last = v0
        self._plan = np.tile(v0, (self.horizon, 1))

    def get_state(self) -> dict:
        """Last decision, warm-start plan and generator state (for :meth:`set_state`: undo and redo a step)."""
        return {"last": self._last.copy(), "plan": self._plan.copy(), "rng": self.rng.bit_generator.state}

    def set_state(self, state: dict) -> None:
        """Restore a state returned by :meth:`get_state`."""
        try:
            last, plan = (np.asarray(state[k], dtype=float) for k in ("last", "plan"))
            rng_state = state["rng"]
        except (KeyError, TypeError, ValueError):
            raise ControlError("state: expected a dict returned by PredictorSMPC.get_state") from None
        if last.shape != self._last.shape or plan.shape != self._plan.shape:
            raise ControlError(f"state: expected 'last' of shape {self._last.shape} and 'plan' of shape "
                               f"{self._plan.shape}, got {last.shape} and {plan.shape}")
        try:
            self.rng.bit_generator.state = rng_state
        except (TypeError, ValueError, KeyError):
            raise ControlError("state: 'rng' is not a state of this controller's generator") from None
        self._last, self._plan = last.copy(), plan.copy()

    @property
    def last_decision(self) -> np.ndarray:
        """The last decision issued, shape (nu,)."""
        return self._last.copy()

    # ------------------------------------------------------------------ prediction
    def _state(self, z) -> np.ndarray:
        try:
            z = np.asarray(z, dtype=float)
        except (TypeError, ValueError):
            raise ControlError(f"z: expected {self.nz} numbers (the predictor's state), got {z!r}") from None
        if z.shape != (self.nz,) or not np.all(np.isfinite(z)):
            raise ControlError(f"z: expected {self.nz} finite numbers (the predictor's state), got shape {z.shape}"
                               + ("" if z.shape != (self.nz,) else " with non-finite entries"))
        return z

    def draw_increments(self, rng=None) -> np.ndarray:
        """Standard normal increments (horizon, n_paths, ny) as :meth:`step` draws them (antithetic if asked).

        ``rng`` defaults to the controller's generator (then the draw advances it).
        """
        gen = self.rng if rng is None else (rng if isinstance(rng, np.random.Generator)
                                            else np.random.default_rng(rng))
        N, P, ny = self.horizon, self.n_paths, self.ny
        if not self.antithetic or P < 2:
            return gen.standard_normal((N, P, ny))
        half = gen.standard_normal((N, P // 2, ny))
        parts = [half, -half] + ([gen.standard_normal((N, 1, ny))] if P % 2 else [])
        return np.concatenate(parts, axis=1)

    # ------------------------------------------------------------------ public evaluation
    def evaluate(self, z, decisions, *, increments) -> PredictorSMPCEvaluation:
        """Cost and output limits of given block decisions, with their exact derivatives (no optimisation).

        Parameters
        ----------
        z : array_like, shape (nz,)
            The predictor's state.
        decisions : array_like, shape (n_blocks, nu)
            The value of each move block, in the decision's unit.
        increments : array_like, shape (horizon, n_paths, ny)
            Standard normal increments of the paths (e.g. :meth:`draw_increments`).
        """
        z = self._state(z)
        d = as_float_array(decisions, "decisions")
        if d.shape != (self.blocks.size, self.nu) or not np.all(np.isfinite(d)):
            raise ControlError(f"decisions: expected a finite array of shape ({self.blocks.size}, {self.nu}), "
                               f"got shape {d.shape}")
        xi = as_float_array(increments, "increments")
        if xi.shape != (self.horizon, self.n_paths, self.ny) or not np.all(np.isfinite(xi)):
            raise ControlError(f"increments: expected a finite array of shape ({self.horizon}, {self.n_paths}, "
                               f"{self.ny}), got shape {xi.shape}")
        mp = self._mp
        inst = mp.at(z, xi, self._last)
        x = (d / mp.half).reshape(-1)
        ev = mp.evaluate(x, inst, derivatives=True)
        if not ev.finite:
            raise ControlError("decisions: the prediction diverges (non-finite outputs) under these decisions")
        nl, N = self.limits.size, self.horizon
        scale = np.tile(1.0 / mp.half, self.blocks.size)
        mean, std = mp.moments(inst, ev.Y)
        return PredictorSMPCEvaluation(
            cost=ev.cost, gradient=ev.grad * scale,
            limits=ev.lim.reshape(2, nl, N).transpose(1, 0, 2),
            limits_jacobian=(ev.jac * scale).reshape(2, nl, N, scale.size).transpose(1, 0, 2, 3),
            mean=mean, std=std)

    # ------------------------------------------------------------------ one control instant
    def step(self, z) -> PredictorSMPCStep:
        """Solve the problem at the predictor's state ``z`` (nz,) and issue the first decision."""
        t0 = time.perf_counter()
        z = self._state(z)
        mp = self._mp
        inst = mp.at(z, self.draw_increments(), self._last)
        warm = np.concatenate([self._plan[1:], self._plan[-1:]])
        x_lo, x_hi = mp.x_lo, mp.x_hi
        x0 = np.clip(mp.to_x(warm), x_lo, x_hi)
        first = mp.evaluate(x0, inst, derivatives=True, hessian=self.solver == "sqp")
        if not first.finite:
            raise ControlError(f"model: the prediction diverges (non-finite outputs) from z with the warm-start "
                               f"plan {warm[:, 0].tolist()}")
        scale = max(first.cost, 1e-12)
        solve = self._sqp if self.solver == "sqp" else self._slsqp
        best, converged, message, iterations, n_eval = solve(first, inst, scale)
        plan = (mp.B @ best.x).reshape(self.horizon, self.nu)
        self._plan = plan.copy()
        self._last = plan[0].copy()
        mean, std = mp.moments(inst, best.Y)
        viol = mp.abs_violation(best.lim)
        success = mp.violation(best.lim) <= _FEAS_TOL
        if not success:
            message = f"output limits cannot be met (violation {viol:.3g}); {message}"
        return PredictorSMPCStep(v=plan[0].copy(), plan=plan, mean=mean, std=std, cost=float(best.cost),
                                 violation=viol, success=bool(success), converged=bool(converged),
                                 message=message, iterations=iterations, n_evaluations=n_eval,
                                 solve_time=time.perf_counter() - t0)

    def _sqp(self, first: PlanPrediction, inst: Instant, scale: float):
        """The l-infinity elastic Gauss-Newton SQP of :mod:`masmpc.sqp` on the scaled problem."""
        mp = self._mp

        def scaled(pred: PlanPrediction) -> Evaluation:
            if pred.jac is None:
                return Evaluation(F=pred.cost / scale, g=None, H=None, c=-mp.constraint_values(pred.lim), Jc=None,
                                  record=pred)
            if self.limits.size == 0:
                c, Jc = np.zeros(0), np.zeros((0, pred.x.size))
            else:
                c, Jc = mp.constraint_rows(pred)
            return Evaluation(F=pred.cost / scale, g=pred.grad / scale, H=pred.hess / scale, c=-c, Jc=-Jc,
                              record=pred)

        def full(x):
            return scaled(mp.evaluate(x, inst, derivatives=True, hessian=True))

        def trial(x):
            pred = mp.evaluate(x, inst, derivatives=False)
            if not pred.finite:
                raise Rejected()
            return scaled(pred)

        res = linf_elastic_sqp(full, trial, scaled(first), first.x, mp.x_lo, mp.x_hi, qp=self.qp,
                               max_iter=self.max_iter, tol=self.tol, ctol=_FEAS_TOL, rho0=_RHO0, rho_max=_RHO_MAX)
        return res.evaluation.record, res.converged, res.message, res.n_iter, 1 + res.n_evaluations

    def _slsqp(self, first: PlanPrediction, inst: Instant, scale: float):
        """scipy's SLSQP on the same problem with the same analytic derivatives (for comparison)."""
        mp = self._mp
        x0, x_lo, x_hi = first.x, mp.x_lo, mp.x_hi
        cache = {"key": x0.tobytes(), "pred": first}
        n_eval = [1]

        def get(x) -> PlanPrediction:
            key = x.tobytes()
            if cache["key"] != key:
                e = mp.evaluate(x, inst, derivatives=True)
                n_eval[0] += 1
                if not e.finite:
                    raise _Diverged()
                cache.update(key=key, pred=e)
            return cache["pred"]

        cons = []
        if self.limits.size:
            cons.append({"type": "ineq", "fun": lambda x: -mp.constraint_rows(get(x))[0],
                         "jac": lambda x: -mp.constraint_rows(get(x))[1]})
        bounds = list(zip(np.where(np.isfinite(x_lo), x_lo, None), np.where(np.isfinite(x_hi), x_hi, None),
                          strict=True))
        try:
            res = minimize(lambda x: (get(x).cost / scale, get(x).grad / scale), x0, jac=True,
                           method="SLSQP", bounds=bounds, constraints=cons,
                           options={"maxiter": self.max_iter, "ftol": self.tol})
            x = np.clip(res.x, x_lo, x_hi)
            converged, message, it = bool(res.success), str(res.message), int(res.nit)
        except _Diverged:
            x, converged, message, it = x0, False, "a trial plan made the prediction diverge; kept the warm start", -1
        e = get(x) if it >= 0 else first
        if mp.violation(e.lim) > mp.violation(first.lim) + _FEAS_TOL:
            e = first  # never worse than the warm start on the limits
        return e, converged, message, it, n_eval[0]


class _Diverged(Exception):
    pass
