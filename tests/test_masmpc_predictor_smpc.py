"""PredictorSMPC: stochastic MPC on a discrete-time linear predictor with a bilinear input and output limits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
import scipy.linalg as sla

from masmpc.errors import ControlError
from masmpc.predictor_smpc import PredictorSMPC

W_DAMPER = [0.0, 1.0, 0.0, -1.0]  # u = v (v_main - v_tmd): a damping departure v on the pair
STROKE = [-1.0, 0.0, 1.0, 0.0]  # x_tmd - x_main


@dataclass(frozen=True)
class _Model:
    """A model of the predictor protocol (physical state, H = I); units m, m/s, N, kg."""

    F: np.ndarray
    G: np.ndarray
    E: np.ndarray
    H: np.ndarray
    noise_cov: np.ndarray
    dt: float

    @property
    def n_outputs(self) -> int:
        return self.H.shape[0]

    @property
    def n_controls(self) -> int:
        return self.G.shape[1]

    @property
    def n_states(self) -> int:
        return self.F.shape[0]


def _tmd_model(dt: float = 0.1) -> _Model:
    """Main mass 1 kg at 0.5 Hz, 1 % damping, with a 5 % TMD (Den Hartog frequency, 10 % damping); the input
    is a force pair on the damper (+ on the TMD); ZOH at dt (s); noise force on the main mass."""
    m1, m2 = 1.0, 0.05
    w1 = 2 * np.pi * 0.5
    k1, c1 = m1 * w1**2, 2 * 0.01 * m1 * w1
    w2 = w1 / (1 + m2 / m1)
    k2, c2 = m2 * w2**2, 2 * 0.1 * m2 * w2
    A = np.array([[0, 1, 0, 0], [-(k1 + k2) / m1, -(c1 + c2) / m1, k2 / m1, c2 / m1], [0, 0, 0, 1],
                  [k2 / m2, c2 / m2, -k2 / m2, -c2 / m2]])
    aug = np.zeros((5, 5))
    aug[:4, :4], aug[:4, 4] = A, [0, -1 / m1, 0, 1 / m2]
    ex = sla.expm(aug * dt)
    bw = np.array([0.0, 1.0, 0.0, 0.0])
    cov = 0.05**2 * dt * np.outer(bw, bw) + 1e-8 * np.eye(4)
    return _Model(F=ex[:4, :4], G=ex[:4, 4:], E=np.eye(4), H=np.eye(4), noise_cov=cov, dt=dt)


MODEL = _tmd_model()
Z0 = np.array([0.05, 0.0, 0.0, 1.0])  # TMD moving fast: the stroke grows over the next second
BASE = dict(horizon=20, n_paths=20, Q=[1.0, 0.0, 0.0, 0.0], R_u=0.01, decision_bounds=(-0.05, 0.3),
            bilinear=W_DAMPER, rng=0)


def _central_differences(ctrl, z, d, xi, h=1e-6):
    n = d.size
    grad = np.zeros(n)
    jac = np.zeros(ctrl.evaluate(z, d, increments=xi).limits.shape + (n,))
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        plus = ctrl.evaluate(z, d + e.reshape(d.shape), increments=xi)
        minus = ctrl.evaluate(z, d - e.reshape(d.shape), increments=xi)
        grad[i] = (plus.cost - minus.cost) / (2 * h)
        jac[..., i] = (plus.limits - minus.limits) / (2 * h)
    return grad, jac


@pytest.mark.parametrize("options", [
    dict(),
    dict(control_horizon=7),
    dict(bilinear=None, decision_bounds=(-2.0, 2.0), R_du=0.3),
    dict(terminal=np.diag([3.0, 0.5, 0.2, 0.1]) + 0.05),
    dict(terminal=np.diag([3.0, 0.5, 0.2, 0.1]), bilinear=None, decision_bounds=(-2.0, 2.0), control_horizon=4),
], ids=["bilinear", "move-blocking", "linear-input", "terminal-bilinear", "terminal-linear"])
def test_gradients_equal_central_differences(options):
    ctrl = PredictorSMPC(MODEL, **{**BASE, **options, "output_limits": [(STROKE, 0.2), ([0, 1, 0, 0], 1.0)],
                                   "R_du": options.get("R_du", 0.05)})
    rng = np.random.default_rng(3)
    xi = ctrl.draw_increments(rng)
    lo, hi = ctrl.lo, ctrl.hi
    d = rng.uniform(lo, hi, (ctrl.blocks.size, 1))
    ev = ctrl.evaluate(Z0, d, increments=xi)
    grad, jac = _central_differences(ctrl, Z0, d, xi)
    # central differences at h = 1e-6 on O(1) decisions: truncation ~h^2, round-off ~1e-16 / 1e-6 -> 1e-9
    # relative; 1e-6 leaves margin for the square root of the spread
    assert np.abs(ev.gradient - grad).max() <= 1e-6 * np.abs(grad).max()
    assert np.abs(ev.limits_jacobian - jac).max() <= 1e-6 * np.abs(jac).max()


def test_plan_equals_batch_least_squares_lq():
    N = 15
    q = np.array([1.0, 0.2, 0.0, 0.5])
    y_scale = np.array([0.1, 0.5, 1.0, 2.0])
    ctrl = PredictorSMPC(MODEL, horizon=N, n_paths=10, Q=q, R_u=0.3, R_du=0.7, y_scale=y_scale, rng=1)
    last = 0.4
    ctrl.set_state({**ctrl.get_state(), "last": np.array([last])})
    z = np.array([0.05, -0.1, 0.2, 0.3])
    step = ctrl.step(z)
    # reference by direct simulation of the model: free response and the responses to unit inputs
    def sim(u):
        x, out = z.copy(), []
        for k in range(N):
            x = MODEL.F @ x + MODEL.G[:, 0] * u[k]
            out.append(MODEL.H @ x)
        return np.array(out)
    free = sim(np.zeros(N))
    resp = np.stack([sim(np.eye(N)[i]) - free for i in range(N)], axis=-1)  # (N, ny, N)
    wy = np.sqrt(q) / y_scale
    D = np.eye(N) - np.eye(N, k=-1)
    A = np.vstack([(wy[None, :, None] * resp).reshape(N * 4, N), np.sqrt(0.3) * np.eye(N), np.sqrt(0.7) * D])
    b = np.concatenate([-(wy * free).reshape(-1), np.zeros(N), np.sqrt(0.7) * np.eye(N)[0] * last])
    v_ls = np.linalg.lstsq(A, b, rcond=None)[0]
    # antithetic pairs make the sample mean of the noise exactly zero, so the sample-average problem is the
    # deterministic LQ one plus a constant; one Gauss-Newton step solves it exactly (round-off ~1e-12)
    assert step.success and step.converged
    np.testing.assert_allclose(step.plan[:, 0], v_ls, rtol=0, atol=1e-9 * np.abs(v_ls).max())
    np.testing.assert_allclose(step.mean[1:], free + resp @ v_ls, rtol=0, atol=1e-10)


def test_terminal_lq_cost_to_go_gives_the_infinite_horizon_lq_move():
    """Principle of optimality: a finite horizon closed by the exact LQ cost-to-go (P - Q_z, the output cost
    of the last stage being counted by the horizon) gives the infinite-horizon LQ move, at any horizon."""
    q, r = np.array([1.0, 0.0, 0.3, 0.0]), 0.02
    Qz = MODEL.H.T @ np.diag(q) @ MODEL.H
    P = sla.solve_discrete_are(MODEL.F, MODEL.G, Qz, np.array([[r]]))
    K = np.linalg.solve(r + MODEL.G.T @ P @ MODEL.G, MODEL.G.T @ P @ MODEL.F)
    z = np.array([0.05, -0.1, 0.2, 0.3])
    for N in (1, 5, 20):
        ctrl = PredictorSMPC(MODEL, horizon=N, n_paths=10, Q=q, R_u=r, terminal=P - Qz, rng=2)
        step = ctrl.step(z)
        # antithetic paths: the sample problem is the deterministic one plus a constant; one Gauss-Newton
        # step solves it (round-off ~1e-12 of the move)
        np.testing.assert_allclose(step.v, -K @ z, rtol=1e-8, atol=0)
    short = PredictorSMPC(MODEL, horizon=5, n_paths=10, Q=q, R_u=r, rng=2).step(z)
    assert abs(short.v[0] - (-K @ z)[0]) > 1e-3 * abs((-K @ z)[0])  # without it the 5-step move differs


@pytest.mark.parametrize("solver", ["sqp", "slsqp"])
def test_decision_bounds_respected(solver):
    ctrl = PredictorSMPC(MODEL, **{**BASE, "decision_bounds": (-0.02, 0.05), "R_u": 0.0}, solver=solver)
    step = ctrl.step(Z0)
    assert step.success
    assert step.plan.min() >= -0.02 and step.plan.max() <= 0.05
    # the bounds bind: without them the plan departs further (checked with wide bounds)
    wide = PredictorSMPC(MODEL, **{**BASE, "decision_bounds": (-0.05, 3.0), "R_u": 0.0}, solver=solver).step(Z0)
    assert wide.plan.max() > 0.05


def _stroke_metric(ctrl_options, plan, limit=1.0):
    """max_j |E[stroke_j]| + 2 std[stroke_j] of a plan, on the increments the controller's first step draws."""
    probe = PredictorSMPC(MODEL, **{**ctrl_options, "output_limits": [(STROKE, limit)]})
    return float(probe.evaluate(Z0, plan, increments=probe.draw_increments()).limits.max())


def test_stroke_limit_met_where_feasible():
    free = PredictorSMPC(MODEL, **BASE).step(Z0)
    assert _stroke_metric(BASE, free.plan) > 0.3  # the unconstrained plan exceeds the limit below
    ctrl = PredictorSMPC(MODEL, **BASE, output_limits=[(STROKE, 0.2)])
    step = ctrl.step(Z0)
    assert step.success and step.violation == 0.0
    # the SQP's constraint tolerance is 1e-6 of the limit
    assert _stroke_metric(BASE, step.plan) <= 0.2 * (1 + 1e-6)
    assert step.cost > free.cost  # meeting the limit costs roof motion


@pytest.mark.parametrize("solver", ["sqp", "slsqp"])
def test_infeasible_limit_gives_success_false_with_violation(solver):
    ctrl = PredictorSMPC(MODEL, **BASE, output_limits=[(STROKE, 0.01)], solver=solver)
    step = ctrl.step(Z0)
    assert not step.success
    # the predicted stroke one step ahead is about 0.02 m whatever the decisions (measured): the limit of
    # 0.01 m is violated by about 0.01 m at least, and by less than the passive plan's 0.31 m
    assert 0.005 < step.violation < 0.3
    assert np.isfinite(step.plan).all() and "cannot be met" in step.message


def test_solvers_agree():
    opts = {**BASE, "output_limits": [(STROKE, 0.2)]}
    sqp = PredictorSMPC(MODEL, **opts).step(Z0)
    slsqp = PredictorSMPC(MODEL, **opts, solver="slsqp").step(Z0)
    ipm = PredictorSMPC(MODEL, **opts, qp="interior-point").step(Z0)
    # the same convex-looking problem: costs agree to the solvers' tolerances (1e-7 scaled, SLSQP ftol 1e-7)
    assert abs(sqp.cost - slsqp.cost) <= 1e-4 * sqp.cost
    assert abs(sqp.cost - ipm.cost) <= 1e-6 * sqp.cost


def test_reproducible_and_state_round_trip():
    opts = {**BASE, "output_limits": [(STROKE, 0.25)], "rng": 7}
    a, b = PredictorSMPC(MODEL, **opts), PredictorSMPC(MODEL, **opts)
    za = Z0
    for _ in range(3):
        sa, sb = a.step(za), b.step(za)
        np.testing.assert_array_equal(sa.plan, sb.plan)
        za = MODEL.F @ za + MODEL.G[:, 0] * sa.v[0] * (W_DAMPER @ za)
    state = a.get_state()
    first = a.step(za)
    a.step(za + 0.01)  # moves the warm start, last decision and generator
    a.set_state(state)
    again = a.step(za)
    np.testing.assert_array_equal(first.plan, again.plan)
    np.testing.assert_array_equal(first.std, again.std)
    a.reset()
    assert a.last_decision[0] == 0.0
    with pytest.raises(ControlError, match="state"):
        a.set_state({"last": [0.0]})


def test_diverging_prediction_raises():
    big = _Model(F=10.0 * np.eye(4), G=MODEL.G, E=np.eye(4), H=np.eye(4), noise_cov=MODEL.noise_cov, dt=0.1)
    ctrl = PredictorSMPC(big, **BASE)
    with pytest.raises(ControlError, match="diverges"):
        ctrl.step(np.full(4, 1e300))
    huge = _Model(F=1e40 * np.eye(4), G=MODEL.G, E=np.eye(4), H=np.eye(4), noise_cov=MODEL.noise_cov, dt=0.1)
    with pytest.raises(ControlError, match="diverges"):
        PredictorSMPC(huge, **BASE)


def _bad_model(**changes):
    fields = dict(F=MODEL.F, G=MODEL.G, E=MODEL.E, H=MODEL.H, noise_cov=MODEL.noise_cov, dt=MODEL.dt)
    return _Model(**{**fields, **changes})


@pytest.mark.parametrize("model, options, match", [
    (object(), {}, "model: expected a linear predictor"),
    (_bad_model(dt=-0.1), {}, "model.dt"),
    (_bad_model(noise_cov=-np.eye(4)), {}, "model.noise_cov: expected a positive semi-definite"),
    (_bad_model(F=np.full((4, 4), np.nan)), {}, "model.F: expected a finite array"),
    (MODEL, {"horizon": 0}, "horizon: expected an integer >= 1"),
    (MODEL, {"control_horizon": 30}, "control_horizon"),
    (MODEL, {"control_horizon": [5, 5]}, "control_horizon: expected positive integer block lengths"),
    (MODEL, {"n_paths": 0}, "n_paths"),
    (MODEL, {"Q": [1.0, -1.0, 0.0, 0.0]}, "Q: expected finite numbers >= 0"),
    (MODEL, {"R_u": [1.0, 2.0]}, "R_u"),
    (MODEL, {"decision_bounds": (1.0, 0.0)}, "decision_bounds: expected lo <= hi"),
    (MODEL, {"decision_bounds": (0.5, 0.5)}, "decision_bounds: expected lo < hi"),
    (MODEL, {"bilinear": [1.0, 2.0]}, "bilinear: expected a finite array of shape"),
    (MODEL, {"output_limits": [(STROKE, -1.0)]}, "output_limits: expected every limit"),
    (MODEL, {"output_limits": [([1.0, 0.0], 1.0)]}, "output_limits: expected every s"),
    (MODEL, {"back_off": -1.0}, "back_off"),
    (MODEL, {"y_scale": 0.0}, "y_scale"),
    (MODEL, {"solver": "ipopt"}, "solver"),
    (MODEL, {"qp": "simplex"}, "qp"),
    (MODEL, {"tol": 0.0}, "tol"),
    (MODEL, {"terminal": np.eye(3)}, r"terminal: expected a finite \(4, 4\) array"),
    (MODEL, {"terminal": "big"}, r"terminal: expected a finite \(4, 4\) array"),
    (MODEL, {"terminal": np.triu(np.ones((4, 4)))}, "terminal: expected a symmetric"),
    (MODEL, {"terminal": -np.eye(4)}, "terminal: expected a positive semi-definite"),
], ids=lambda x: x if isinstance(x, str) else None)
def test_bad_arguments(model, options, match):
    with pytest.raises(ControlError, match=match):
        PredictorSMPC(model, **{**BASE, **options})


def test_bad_state_and_decisions():
    ctrl = PredictorSMPC(MODEL, **BASE)
    with pytest.raises(ControlError, match=r"z: expected 4 finite numbers"):
        ctrl.step(np.zeros(3))
    with pytest.raises(ControlError, match=r"z: expected 4 finite numbers"):
        ctrl.step(np.array([0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(ControlError, match=r"decisions: expected a finite array of shape \(20, 1\)"):
        ctrl.evaluate(Z0, np.zeros(20), increments=ctrl.draw_increments())
    with pytest.raises(ControlError, match=r"increments: expected a finite array of shape \(20, 20, 4\)"):
        ctrl.evaluate(Z0, np.zeros((20, 1)), increments=np.zeros((20, 4)))
    # not numbers, or ragged: the argument named, not numpy's own conversion error
    with pytest.raises(ControlError, match=r"decisions: expected an array of numbers, got 'abc'"):
        ctrl.evaluate(Z0, "abc", increments=ctrl.draw_increments())
    with pytest.raises(ControlError, match=r"increments: expected an array of numbers"):
        ctrl.evaluate(Z0, np.zeros((20, 1)), increments=[[0.0], [0.0, 1.0]])
