"""The paper's LSTM baseline: a deterministic MPC on the LSTM predictor of :mod:`masmpc.lstm_model`.

The predictor, its training and the PyTorch extra (``pip install -e '.[lstm]'``; torch is imported only
inside the functions) are in :mod:`masmpc.lstm_model`; its names are importable from here too.

The controller (:class:`LSTMMPC`) solves the SMPC's problem (:class:`masmpc.SMPC`, Eq. 12-13 of the paper)
with the LSTM's recursive prediction instead of the ensemble mean::

    min_U  sum_{k=0}^{mp-1} ||x_k - r_k||^2_Q + ||x_mp - r_mp||^2_Qmp + sum_i ||u_i||^2_Ru + ||du_i||^2_Rdu
           + state_penalty * sum_k ||violation of lo <= x_k <= hi||^2

over ``mc`` commands held over control intervals of ``dt`` (a whole number of model steps). Choices:
bounds on the commands by the parametrisation ``u = centre + half_range * tanh(z)`` (every iterate is
feasible, no projection needed); state bounds as a quadratic exterior penalty (a deterministic prediction
has no chance constraint to tighten); gradients by autograd through the recursive rollout; L-BFGS with a
strong-Wolfe line search (``torch.optim.LBFGS``) on the cost scaled by its warm-start value; warm start from
the previous plan shifted by one step. :class:`LSTMController` adapts it to
:func:`masmpc.run_closed_loop`: it is called at every model step (it needs the window of past states),
keeps its own history of measurements and applied controls and re-solves every ``dt / model.dt`` calls.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ._smpc_checks import (
    as_bounds,
    as_float_array,
    as_horizons,
    as_positive_int,
    as_reference,
    as_room_bounds,
    as_weight,
    decision_index,
)
from .errors import ControlError
from .lstm_model import (
    LSTM_INSTALL_HINT,
    LSTMModel,
    TorchMissingError,
    import_torch,
    lstm_available,
    torch_threads,
    train_lstm,
)

__all__ = ["LSTM_INSTALL_HINT", "LSTMController", "LSTMControllerStep", "LSTMMPC", "LSTMMPCStep", "LSTMModel",
           "TorchMissingError", "lstm_available", "train_lstm"]

_WARM_EDGE = 1e-3  # a warm-start command within this fraction of the half-range of a bound is pulled inside
_RATIO_TOL = 1e-9  # relative tolerance of dt / model.dt being a whole number


# --------------------------------------------------------------------------- the controller
@dataclass(frozen=True)
class LSTMMPCStep:
    """The solution of one control instant of :class:`LSTMMPC`.

    Attributes
    ----------
    u : ndarray, shape (q,)
        The command issued now (it acts after ``delay`` control intervals).
    plan : ndarray, shape (mc, q)
        The optimised commands; ``plan[0] == u``.
    applied : ndarray, shape (mp, q)
        The control over each of the ``mp`` control intervals (commands in flight, then ``plan`` held).
    cost : float
        Cost of ``plan`` on the LSTM's prediction, the k = 0 term included (without the state penalty;
        comparable with :attr:`masmpc.SMPCStep.cost`).
    penalty : float
        The state-bound penalty of ``plan`` (0 when the predicted states meet the bounds).
    predicted : ndarray, shape (mp + 1, m)
        Predicted states at the control instants (row 0 is the measured state).
    success : bool
        False when L-BFGS did not lower the cost below the warm start's (``plan`` is then the warm start).
    message : str
    n_iter, n_evaluations : int
        L-BFGS iterations and rollouts (each with its autograd gradient).
    solve_time : float
        Seconds of wall time of :meth:`LSTMMPC.step`.
    """

    u: np.ndarray
    plan: np.ndarray
    applied: np.ndarray
    cost: float
    penalty: float
    predicted: np.ndarray
    success: bool
    message: str
    n_iter: int
    n_evaluations: int
    solve_time: float


class LSTMMPC:
    """Deterministic MPC on the LSTM's recursive prediction, with the SMPC's cost, horizons and bounds.

    Parameters
    ----------
    model : LSTMModel
        A predictor with ``n_controls >= 1``.
    dt : float
        Control interval (s): a whole number of model steps, commands held over it.
    horizon : int
        Prediction horizon ``mp`` in control intervals (Table 1: 10).
    control_horizon : int, optional
        ``mc <= mp`` decisions; the last one is held to the end of the horizon. Default ``horizon``.
    Q, Q_terminal : array_like
        State weights (a number, ``m`` diagonal entries or an (m, m) PSD matrix); ``Q_terminal`` defaults
        to ``Q``. Units 1 / (units of x)^2.
    R_u, R_du : array_like
        Weights of the commands and of their increments (the first increment from the last command issued).
    u_bounds : (lo, hi)
        Finite bounds of each command (numbers or arrays of length q), ``lo < hi``.
    state_bounds : (lo, hi), optional
        Bounds on the predicted states from the first one a decision can change; ``+-inf`` for one side.
    state_penalty : float
        Weight of the squared violation of ``state_bounds`` (1 / (units of x)^2).
    delay : int
        Dead time in control intervals, ``0 <= delay < horizon``.
    u0 : array_like, shape (q,), optional
        The command before the first step; default 0 clipped into ``u_bounds``.
    max_iter : int
        L-BFGS iterations per step.
    tol : float
        L-BFGS tolerance on the gradient and on the change of the scaled cost (1 at the warm start).
    """

    def __init__(self, model: LSTMModel, *, dt: float, horizon: int = 10, control_horizon: int | None = None,
                 Q=1.0, Q_terminal=None, R_u=0.0, R_du=0.0, u_bounds, state_bounds=None,
                 state_penalty: float = 1e3, delay: int = 0, u0=None, max_iter: int = 30, tol: float = 1e-6):
        self._torch = import_torch()
        if not isinstance(model, LSTMModel):
            raise ControlError(f"model: expected an LSTMModel (masmpc.lstm.train_lstm), got {type(model).__name__}")
        if model.n_controls < 1:
            raise ControlError("model: has no control input (n_controls = 0); train it with u=...")
        m, q = model.n_states, model.n_controls
        if not (isinstance(dt, int | float | np.floating) and math.isfinite(dt) and dt > 0):
            raise ControlError(f"dt: expected a finite number > 0 (s), got {dt!r}")
        ratio = dt / model.dt
        if abs(ratio - round(ratio)) > _RATIO_TOL * max(1.0, ratio) or round(ratio) < 1:
            raise ControlError(f"dt: expected a whole multiple of the model step {model.dt:g} s, got {dt!r}")
        self.model, self.m, self.q, self.dt, self.ratio = model, m, q, float(dt), int(round(ratio))
        self.horizon, mc = as_horizons(horizon, control_horizon)
        self.control_horizon = mc
        self.Q = as_weight(Q, m, "Q")
        self.Q_terminal = self.Q if Q_terminal is None else as_weight(Q_terminal, m, "Q_terminal")
        self.R_u, self.R_du = as_weight(R_u, q, "R_u"), as_weight(R_du, q, "R_du")
        self.u_lo, self.u_hi = as_room_bounds(u_bounds, q, "u_bounds", what="command",
                                            hint="give each command a range")
        if not (np.all(np.isfinite(self.u_lo)) and np.all(np.isfinite(self.u_hi))):
            raise ControlError(f"u_bounds: expected finite bounds (the commands are parametrised by tanh), got "
                               f"lo = {self.u_lo.tolist()}, hi = {self.u_hi.tolist()}")
        self.x_lo, self.x_hi = as_bounds(state_bounds, m, "state_bounds")
        if not (isinstance(state_penalty, int | float) and math.isfinite(state_penalty) and state_penalty >= 0):
            raise ControlError(f"state_penalty: expected a finite number >= 0, got {state_penalty!r}")
        self.state_penalty = float(state_penalty)
        self.delay = as_positive_int(delay, "delay", minimum=0)
        if self.delay >= self.horizon:
            raise ControlError(f"delay: expected fewer than horizon = {self.horizon} control intervals, got "
                               f"{self.delay}")
        self.max_iter = as_positive_int(max_iter, "max_iter")
        if not (isinstance(tol, int | float) and tol > 0):
            raise ControlError(f"tol: expected a number > 0, got {tol!r}")
        self.tol = float(tol)
        if u0 is None:
            self._u0 = np.clip(np.zeros(q), self.u_lo, self.u_hi)
        else:
            self._u0 = as_float_array(u0, "u0").reshape(-1)
            if self._u0.shape != (q,) or not np.all(np.isfinite(self._u0)):
                raise ControlError(f"u0: expected {q} finite values, got {np.asarray(u0).tolist()}")
        self._decision_index = decision_index(self.horizon, self.delay, mc)
        self._centre, self._half = 0.5 * (self.u_lo + self.u_hi), 0.5 * (self.u_hi - self.u_lo)
        self.reset()

    def reset(self) -> None:
        """Forget the commands in flight and the warm start (back to ``u0``)."""
        self._in_flight = np.tile(self._u0, (self.delay, 1))
        self._last = self._u0.copy()
        self._plan = np.tile(self._u0, (self.control_horizon, 1))

    @property
    def last_command(self) -> np.ndarray:
        """The last command issued, shape (q,)."""
        return self._last.copy()

    def _reference(self, reference) -> np.ndarray:
        """(horizon + 1, m) reference at the control instants from (m,) or (horizon + 1, m)."""
        return as_reference(reference, self.m, self.horizon)

    def step(self, x_window, u_window, reference) -> LSTMMPCStep:
        """Solve the problem from a window of past states and issue the first command.

        Parameters
        ----------
        x_window : array_like, shape (window, m)
            The last ``model.window`` states at the model step, the measured state last.
        u_window : array_like, shape (window - 1, q)
            The controls applied between consecutive window states.
        reference : array_like, shape (m,) or (horizon + 1, m)
            Set point, or the reference at the control instants k = 0..horizon.

        Returns
        -------
        LSTMMPCStep
        """
        t0 = time.perf_counter()
        torch, mod = self._torch, self.model
        xw, _, _ = mod.check_windows(x_window, u_window, np.zeros((1, self.q)), None, error=ControlError)
        if xw.ndim != 2:
            raise ControlError(f"x_window: expected one window of shape ({mod.window}, {self.m}), got {xw.shape}")
        uw = np.asarray(u_window, dtype=float).reshape(mod.window - 1, self.q)
        ref = self._reference(reference)
        mc, mp, r = self.control_horizon, self.horizon, self.ratio
        f = torch.float32
        stage = np.concatenate([np.broadcast_to(self.Q, (mp, self.m, self.m)), self.Q_terminal[None]])
        first = 1 + self.delay  # the first predicted state a decision can change
        lo = np.where(np.isfinite(self.x_lo), self.x_lo, -1e30)
        hi = np.where(np.isfinite(self.x_hi), self.x_hi, 1e30)
        with torch_threads(torch, 1):
            norm = mod.norm_tensors(torch)
            T = {k: torch.tensor(np.asarray(v), dtype=f) for k, v in (
                ("x", xw[None]), ("uw", uw[None]), ("ref", ref[1:]), ("W", stage[1:]), ("Ru", self.R_u),
                ("Rdu", self.R_du), ("c", self._centre), ("h", self._half), ("last", self._last),
                ("fl", self._in_flight), ("lo", lo), ("hi", hi))}
            idx = torch.as_tensor(np.maximum(self._decision_index, 0))
            in_flight = torch.as_tensor(self._decision_index < 0)[:, None]
            n_eval = [0]

            def evaluate(z):
                plan = T["c"] + T["h"] * torch.tanh(z)  # (mc, q)
                applied = plan[idx]
                if self.delay:
                    applied = torch.where(in_flight, torch.cat([T["fl"], applied[self.delay:]]), applied)
                fine = applied.repeat_interleave(r, dim=0)[None]  # (1, mp * r, q)
                xs = mod.rollout_tensors(torch, T["x"], torch.cat([T["uw"], fine], dim=1), mp * r, norm)[0]
                xk = xs[r - 1::r]  # (mp, m) at the control instants 1..mp
                err = xk - T["ref"]
                cost = torch.einsum("ki,kij,kj->", err, T["W"], err)
                du = plan - torch.cat([T["last"][None], plan[:-1]])
                cost = cost + torch.einsum("ni,ij,nj->", plan, T["Ru"], plan) + torch.einsum(
                    "ni,ij,nj->", du, T["Rdu"], du)
                viol = torch.relu(T["lo"] - xk[first - 1:]) + torch.relu(xk[first - 1:] - T["hi"])
                pen = self.state_penalty * torch.sum(viol ** 2)
                n_eval[0] += 1
                return cost, pen, plan, xk, applied

            warm = np.concatenate([self._plan[1:], self._plan[-1:]]) if mc > 1 else self._plan.copy()
            s = np.clip((warm - self._centre) / self._half, -1 + _WARM_EDGE, 1 - _WARM_EDGE)
            z = torch.tensor(np.arctanh(s), dtype=f, requires_grad=True)
            with torch.no_grad():
                c0, p0, _, _, _ = evaluate(z)
            scale0 = float(c0 + p0)
            if not math.isfinite(scale0):
                raise ControlError(f"the LSTM's prediction is not finite at the warm start from x = "
                                   f"{xw[-1].tolist()}")
            scale = max(scale0, 1e-12)
            opt = torch.optim.LBFGS([z], lr=1.0, max_iter=self.max_iter, tolerance_grad=self.tol,
                                    tolerance_change=self.tol * 1e-3, history_size=10,
                                    line_search_fn="strong_wolfe")

            def closure():
                opt.zero_grad()
                cost, pen, _, _, _ = evaluate(z)
                total = (cost + pen) / scale
                total.backward()
                return total

            opt.step(closure)
            n_iter = int(opt.state[z].get("n_iter", 0))
            with torch.no_grad():
                cost, pen, plan, xk, applied = evaluate(z)
            total = float(cost + pen)
            success = math.isfinite(total) and total <= scale0
            if success:
                plan_np = plan.double().numpy()
                message = "L-BFGS converged or reached max_iter"
            else:
                plan_np = np.clip(warm, self.u_lo, self.u_hi)
                with torch.no_grad():
                    zw = torch.tensor(np.arctanh(s), dtype=f)
                    cost, pen, _, xk, applied = evaluate(zw)
                message = "L-BFGS did not lower the cost below the warm start's; the warm start is issued"
        u = plan_np[0].copy()
        e0 = xw[-1] - ref[0]
        cost = float(cost) + float(e0 @ stage[0] @ e0)  # the k = 0 term, as in the SMPC's cost
        predicted = np.concatenate([xw[-1:], xk.double().numpy()])
        if self.delay:
            self._in_flight = np.concatenate([self._in_flight[1:], u[None]])
        self._last, self._plan = u.copy(), plan_np.copy()
        return LSTMMPCStep(u=u, plan=plan_np, applied=applied.detach().double().numpy(), cost=cost,
                           penalty=float(pen), predicted=predicted, success=bool(success), message=message,
                           n_iter=n_iter, n_evaluations=n_eval[0], solve_time=time.perf_counter() - t0)


@dataclass(frozen=True)
class LSTMControllerStep:
    """One call of :meth:`LSTMController.step` (one model step).

    Attributes
    ----------
    u : ndarray, shape (q,)
        The command issued now (held between solves).
    cost : float
        The MPC's cost at a solve, NaN between solves.
    success : bool
        The MPC's verdict at a solve, True between solves.
    solved : bool
        Whether the MPC was solved at this call.
    mpc : LSTMMPCStep or None
        The solution at a solve.
    """

    u: np.ndarray
    cost: float
    success: bool
    solved: bool
    mpc: LSTMMPCStep | None


class LSTMController:
    """:class:`LSTMMPC` as a controller of :func:`masmpc.run_closed_loop`, called at every model step.

    ``run_closed_loop`` shows a controller the state at its ``dt`` only; the LSTM needs the window of past
    states at its model step. This adapter therefore has ``dt = model.dt`` (the sensor rate), keeps the last
    ``window`` measurements and the controls applied between them (commands delayed by the dead time, as
    the loop applies them) and solves the MPC every ``mpc.dt / model.dt`` calls, holding the command in
    between: the decisions come at the MPC's control interval. Run the loop with ``n_steps`` in model steps
    and ``substeps`` plant steps per model step (e.g. ``stride`` for a plant at the data's rate).

    Parameters
    ----------
    mpc : LSTMMPC
    history : (x, u), optional
        States (n, m) at the model step before the first measurement and the controls (n, q) applied from
        each of them to the next (the last one leads to the first measurement). Missing history is filled as
        if the plant had rested at the first measured state under ``u0``.
    """

    def __init__(self, mpc: LSTMMPC, *, history=None):
        if not isinstance(mpc, LSTMMPC):
            raise ControlError(f"mpc: expected an LSTMMPC, got {type(mpc).__name__}")
        self.mpc = mpc
        self.dt = mpc.model.dt
        self.delay = mpc.delay * mpc.ratio
        m, q, w = mpc.m, mpc.q, mpc.model.window
        if history is None:
            hx, hu = np.zeros((0, m)), np.zeros((0, q))
        else:
            try:
                hx, hu = (np.asarray(a, dtype=float) for a in history)
            except (TypeError, ValueError):
                raise ControlError("history: expected a pair (x of shape (n, m), u of shape (n, q))") from None
            if hx.ndim != 2 or hx.shape[1] != m or hu.shape != (hx.shape[0], q) or not (
                    np.all(np.isfinite(hx)) and np.all(np.isfinite(hu))):
                raise ControlError(f"history: expected finite x of shape (n, {m}) and u of shape (n, {q}), got "
                                   f"{hx.shape} and {hu.shape}")
        self._hx0, self._hu0, self._w = hx[-(w - 1):] if w > 1 else hx[:0], hu[-(w - 1):] if w > 1 else hu[:0], w
        self.reset()

    def reset(self) -> None:
        """Back to the given history, no command in flight beyond ``u0`` and a fresh MPC."""
        self.mpc.reset()
        self._x = list(self._hx0)
        self._u = list(self._hu0)
        self._queue = [self.mpc.last_command for _ in range(self.delay)]
        self._calls = 0
        self._cmd = self.mpc.last_command

    @property
    def last_command(self) -> np.ndarray:
        return self.mpc.last_command

    def step(self, y, reference) -> LSTMControllerStep:
        """Record the measurement ``y`` (m,), solve every ``mpc.ratio`` calls, return the command."""
        mpc, w = self.mpc, self._w
        y = np.asarray(y, dtype=float).reshape(-1)
        if y.shape != (mpc.m,) or not np.all(np.isfinite(y)):
            raise ControlError(f"y: expected {mpc.m} finite values, got {np.asarray(y).tolist()}")
        self._x.append(y)
        out = None
        if self._calls % mpc.ratio == 0:
            xs, us = np.asarray(self._x[-w:]), np.asarray(self._u[-(w - 1):]).reshape(-1, mpc.q)
            pad = w - xs.shape[0]
            if pad > 0:
                xs = np.concatenate([np.tile(xs[:1], (pad, 1)), xs])
            upad = (w - 1) - us.shape[0]
            if upad > 0:
                us = np.concatenate([np.tile(mpc._u0, (upad, 1)), us])
            out = mpc.step(xs, us, reference)
            self._cmd = out.u.copy()
        self._calls += 1
        self._queue.append(self._cmd.copy())
        self._u.append(self._queue.pop(0))
        self._x, self._u = self._x[-w:], self._u[-w:]
        return LSTMControllerStep(u=self._cmd.copy(), cost=math.nan if out is None else out.cost,
                                  success=True if out is None else out.success, solved=out is not None, mpc=out)
