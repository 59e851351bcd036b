"""Stochastic MPC (masmpc.SMPC) and the closed-loop runner on the paper's sanity systems."""

import math

import numpy as np
import pytest

from masmpc import SMPC, ControlError, IdentifiedSDE, Library, run_closed_loop, systems

LV_REF = np.array([100.0, 20.0])  # a/b, c/d: the paper's set point


def _model(drift: dict, diffusion: dict, names=("x1", "x2"), dt=1e-3):
    """An IdentifiedSDE with given coefficients on Library.polynomial(degree=2) for 2 states, 1 control."""
    lib = Library.polynomial(degree=2).bind(2, 1)
    K = lib.n_terms
    f = np.zeros((2, K))
    for (i, name), v in drift.items():
        f[i, lib.names.index(name)] = v
    pairs = ((0, 0), (0, 1), (1, 1))
    g = np.zeros((3, K))
    for (p, name), v in diffusion.items():
        g[p, lib.names.index(name)] = v
    z = np.zeros_like
    return IdentifiedSDE(library=lib, drift_coef=f, drift_std=z(f), drift_pip=(f != 0) * 1.0, diffusion_coef=g,
                         diffusion_std=z(g), diffusion_pip=(g != 0) * 1.0, pairs=pairs, dt=dt)


# a damped oscillator with the control as a force and a bilinear damping term (like the semi-active TMD)
OSC_DRIFT = {(0, "x2"): 1.0, (1, "x1"): -4.0, (1, "x2"): -0.2, (1, "u1"): 1.0, (1, "x2*u1"): -0.3}
CONST_DIFF = {(0, "1"): 0.01, (2, "1"): 0.04}
STATE_DIFF = {(0, "1"): 0.01, (2, "1"): 0.04, (2, "x1^2"): 0.02, (1, "x1"): 0.005}


def _fd_check(model, *, back_off=0.0, rel=1e-6):
    ctrl = SMPC(model, dt=0.1, horizon=6, control_horizon=4, n_paths=8, Q=[1.0, 0.5], R_u=0.1, R_du=0.2,
                u_bounds=(-2, 2), state_bounds=([-0.3, -np.inf], [np.inf, 0.8]), back_off=back_off, substeps=3,
                rng=0)
    x0 = np.array([0.5, -0.2])
    xi = ctrl._brownian(np.random.default_rng(1), ctrl.horizon * 3, ctrl.n_paths)
    plan = np.array([[0.3], [-0.5], [0.8], [0.1]])
    ref = ctrl._reference([0.0, 0.0])

    def pieces(p):
        xs, ss, _ = ctrl._rollout(x0[None].repeat(8, 0), p, xi, 3)
        cost, grad = ctrl._objective(xs, ss, p, ref)
        cs, cj = ctrl._state_constraints(xs, ss)
        return cost, grad, cs, cj

    cost, grad, cs, cj = pieces(plan)
    eps = 1e-6
    for n in range(plan.size):
        dp = np.zeros(plan.size)
        dp[n] = eps
        c_p, _, cs_p, _ = pieces(plan + dp.reshape(plan.shape))
        c_m, _, cs_m, _ = pieces(plan - dp.reshape(plan.shape))
        # central differences are accurate to ~eps^2 * third derivative + roundoff 1e-16 / eps ~ 1e-9
        assert grad[n] == pytest.approx((c_p - c_m) / (2 * eps), rel=rel, abs=1e-8)
        np.testing.assert_allclose(cj[:, n], (cs_p - cs_m) / (2 * eps), rtol=rel, atol=1e-8)
    assert cs.size == 2 * (ctrl.horizon - ctrl.delay)


def test_gradients_match_finite_differences_constant_diffusion():
    _fd_check(_model(OSC_DRIFT, CONST_DIFF))


def test_gradients_match_finite_differences_state_dependent_diffusion():
    model = _model(OSC_DRIFT, STATE_DIFF)
    assert not model.constant_diffusion
    # the diffusion factor's derivative is exact (Cholesky differential), so 1e-6 holds with a wide margin;
    # through the protocol only (a forward difference of step 1e-6) it holds as the noise part is small
    _fd_check(model)
    _fd_check(_ProtocolOnly(model))


# a diffusion that depends on the control too (like the building's Gamma24 with a u1 term)
CONTROL_DIFF = {(0, "1"): 0.01, (2, "1"): 0.04, (2, "u1"): 0.01, (1, "x1*u1"): 0.003, (0, "x2^2"): 0.01}


class _ProtocolOnly:
    """The same model seen only through the SMPC's protocol (no library terms): the generic path."""

    def __init__(self, sde):
        self._sde = sde
        self.n_states, self.n_controls = sde.n_states, sde.n_controls
        self.constant_diffusion = sde.constant_diffusion

    def drift(self, x, u):
        return self._sde.drift(x, u)

    def drift_jacobian(self, x, u):
        return self._sde.drift_jacobian(x, u)

    def diffusion(self, x, u):
        return self._sde.diffusion(x, u)


def test_gradients_match_finite_differences_control_dependent_diffusion():
    model = _model(OSC_DRIFT, CONTROL_DIFF)
    assert not model.constant_diffusion
    # the factor's derivative is analytic (Cholesky differential) for an IdentifiedSDE: the whole gradient
    # is exact, so it meets central differences to their own accuracy (eps^2 times the third derivative
    # plus 1e-16 / eps, ~1e-10; measured 6e-11), here asked to 1e-8
    _fd_check(model, rel=1e-8)


# only Gamma22 varies: the first column of the factor is a constant the rollout takes from its cache
PARTIAL_DIFF = {(0, "1"): 0.01, (1, "1"): 0.002, (2, "1"): 0.04, (2, "u1"): 0.01}


@pytest.mark.parametrize("diffusion", [CONTROL_DIFF, PARTIAL_DIFF], ids=["all-entries", "one-entry"])
def test_term_and_protocol_paths_give_the_same_rollout_and_sensitivities(diffusion):
    from masmpc._rollout import Predictor

    sde = _model(OSC_DRIFT, diffusion)
    fast, generic = Predictor(sde), Predictor(_ProtocolOnly(sde))
    assert fast.terms is not None and generic.terms is None
    rng = np.random.default_rng(4)
    x0 = np.tile([0.5, -0.2], (6, 1))
    xi = rng.standard_normal((12, 6, 2))
    applied = np.array([[0.3], [-0.5], [0.8], [0.1], [0.1], [0.1]])
    idx = np.array([0, 1, 2, 3, 3, 3])
    xs_a, ss_a = fast.rollout(x0, applied, idx, xi, 2, 0.1, 4)
    xs_b, ss_b = generic.rollout(x0, applied, idx, xi, 2, 0.1, 4)
    # the same arithmetic up to the order of floating-point sums
    np.testing.assert_allclose(xs_a, xs_b, rtol=1e-12, atol=1e-14)
    # the generic path differentiates the factor by forward differences of step 1e-6: error ~1e-6 of the
    # noise part of the sensitivities, which is itself ~10 % of them here
    np.testing.assert_allclose(ss_a, ss_b, rtol=0, atol=1e-6 * np.abs(ss_a).max())
    assert np.abs(ss_a - ss_b).max() > 0  # the two really are different computations


def test_generated_evaluator_matches_the_library_on_abs_and_sign_terms():
    from masmpc._rollout import _TermModel

    lib = Library.paper(degree=3, n_states=2, n_controls=1)
    rng = np.random.default_rng(0)
    K = lib.n_terms
    f = rng.normal(size=(2, K)) * (rng.random((2, K)) < 0.5)
    g = rng.normal(size=(3, K)) * (rng.random((3, K)) < 0.3)
    z = np.zeros_like
    sde = IdentifiedSDE(library=lib, drift_coef=f, drift_std=z(f), drift_pip=z(f), diffusion_coef=g,
                        diffusion_std=z(g), diffusion_pip=z(g), pairs=((0, 0), (0, 1), (1, 1)), dt=1e-3)
    X = rng.normal(size=(50, 2)) * 2.0
    U = rng.normal(size=(50, 1))
    tm = _TermModel(sde)
    fv, J, gv, dg = tm.evaluate(X, U, derivatives=True, diffusion=True)
    jx, ju = J[:, :, :2], J[:, :, 2:]
    f_ref, jx_ref, ju_ref = sde.drift_and_jacobian(X, U)
    np.testing.assert_allclose(fv, f_ref, rtol=1e-12, atol=1e-12)  # the same products, other order
    np.testing.assert_allclose(jx, jx_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ju, ju_ref, rtol=1e-12, atol=1e-12)
    phi, px, pu = lib.evaluate_with_jacobian(X, U)
    np.testing.assert_allclose(gv[:, :3], phi @ g.T, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dg[:, :3], np.concatenate([np.matmul(g, px), np.matmul(g, pu)], axis=2),
                               rtol=1e-12, atol=1e-12)


def test_gradients_with_chance_constraint_back_off():
    _fd_check(_model(OSC_DRIFT, CONST_DIFF), back_off=2.0)


def test_linear_quadratic_case_equals_the_batch_least_squares_solution():
    """Linear SDE, quadratic cost, no binding bounds: with antithetic paths the sample mean of the noise is
    exactly zero, so the SAA optimum is the deterministic finite-horizon LQ optimum of the Euler-Maruyama
    mean dynamics, which is a linear least-squares problem we can solve directly."""
    drift = {(0, "x2"): 1.0, (1, "x1"): -4.0, (1, "x2"): -0.2, (1, "u1"): 1.0}
    model = _model(drift, CONST_DIFF)
    dt, mp, n_sub = 0.1, 8, 2
    Q, Qf, Ru, Rdu, u_last = np.diag([1.0, 0.5]), np.diag([3.0, 1.0]), 0.1, 0.05, 0.2
    ctrl = SMPC(model, dt=dt, horizon=mp, n_paths=20, substeps=n_sub, Q=Q, Q_terminal=Qf, R_u=Ru, R_du=Rdu,
                u0=[u_last], tol=1e-12, rng=3)
    x0 = np.array([1.0, -0.5])
    step = ctrl.step(x0, [0.0, 0.0])
    # batch form: X_k = Phi_k x0 + Gam_k U over the control instants
    h = dt / n_sub
    A = np.eye(2) + h * np.array([[0.0, 1.0], [-4.0, -0.2]])
    B = h * np.array([0.0, 1.0])
    rows, rhs = [], []
    Xc = [(x0.copy(), np.zeros((2, mp)))]
    x, G = x0.copy(), np.zeros((2, mp))
    for k in range(mp):
        for _ in range(n_sub):
            x, G = A @ x, A @ G
            G[:, k] += B
        Xc.append((x.copy(), G.copy()))
    for k, (xk, Gk) in enumerate(Xc):
        W = Qf if k == mp else Q
        L = np.linalg.cholesky(W)
        rows.append(L.T @ Gk)
        rhs.append(-L.T @ xk)
    rows.append(math.sqrt(Ru) * np.eye(mp))
    rhs.append(np.zeros(mp))
    D = np.eye(mp) - np.eye(mp, k=-1)
    rows.append(math.sqrt(Rdu) * D)
    e = np.zeros(mp)
    e[0] = u_last
    rhs.append(math.sqrt(Rdu) * e)
    U = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
    # SLSQP stops on the cost: at tol 1e-12 the cost agrees to ~1e-12 relative, and the plan to ~1e-5 in its
    # weakest direction (the last decisions act only on the last few states; measured 1.4e-5 of 2.1)
    np.testing.assert_allclose(step.plan[:, 0], U, atol=5e-5 * np.abs(U).max())
    xi = ctrl._brownian(np.random.default_rng(3), mp * n_sub, 20)  # the draw step() made from rng=3
    xs_ls, ss_ls, _ = ctrl._rollout(np.tile(x0, (20, 1)), U[:, None], xi, n_sub)
    ctrl._last = np.array([u_last])  # step() moved it to the issued command
    cost_ls = ctrl._objective(xs_ls, ss_ls, U[:, None], ctrl._reference([0.0, 0.0]))[0]
    assert step.cost == pytest.approx(cost_ls, rel=1e-9)
    assert step.success and step.u[0] == step.plan[0, 0]
    # the predicted ensemble mean is the deterministic trajectory (antithetic pairs)
    np.testing.assert_allclose(step.mean[-1], Xc[-1][0] + Xc[-1][1] @ step.plan[:, 0], atol=1e-10)


def test_bounds_and_expectation_constraints_are_met():
    model = _model(OSC_DRIFT, CONST_DIFF)
    kw = dict(dt=0.1, horizon=10, n_paths=40, Q=[10.0, 1.0], R_u=1e-3, u_bounds=(-0.5, 1.5), du_bounds=(-0.4, 0.4),
              rng=0)
    step = SMPC(model, state_bounds=([-np.inf, -0.15], [np.inf, np.inf]), **kw).step([0.3, 0.0], [0.0, 0.0])
    assert step.success, step.message
    assert np.all(step.plan >= -0.5 - 1e-9) and np.all(step.plan <= 1.5 + 1e-9)
    du = np.diff(np.concatenate([[[0.0]], step.plan]), axis=0)
    assert np.all(np.abs(du) <= 0.4 + 1e-7)  # SLSQP's constraint tolerance
    # the predicted mean velocity respects its lower bound (the unconstrained optimum goes to -0.74)
    assert step.mean[1:, 1].min() >= -0.15 - 1e-6 and step.max_violation <= 1e-6
    free = SMPC(model, dt=0.1, horizon=10, n_paths=40, Q=[10.0, 1.0], R_u=1e-3, rng=0).step([0.3, 0.0], [0, 0])
    assert free.mean[1:, 1].min() < -0.5
    # -0.1 cannot be met (the increment bound lets u rise by only 0.4 per step): reported, not hidden
    bad = SMPC(model, state_bounds=([-np.inf, -0.1], [np.inf, np.inf]), **kw).step([0.3, 0.0], [0.0, 0.0])
    assert not bad.success and bad.max_violation > 0.01
    # the least violation: the fastest rise (0.4, 0.8) still lets E[v] reach -0.1165 at k = 2 (the plan
    # does that); the QP solves to ~1e-10, so 1e-7 is ample
    np.testing.assert_allclose(bad.plan[:2, 0], [0.4, 0.8], atol=1e-7)
    assert bad.max_violation == pytest.approx(-0.1 - bad.mean[2, 1], abs=1e-9)
    assert np.all(np.abs(np.diff(np.concatenate([[[0.0]], bad.plan]), axis=0)) <= 0.4 + 1e-7)


def test_back_off_tightens_the_constraint():
    model = _model(OSC_DRIFT, {(0, "1"): 0.01, (2, "1"): 1.0})
    kw = dict(dt=0.1, horizon=10, n_paths=200, Q=[10.0, 1.0], R_u=1e-3, rng=0,
              state_bounds=([-np.inf, -0.15], [np.inf, np.inf]))
    plain = SMPC(model, **kw).step([1.0, 0.0], [0.0, 0.0])
    tight = SMPC(model, back_off=2.0, **kw).step([1.0, 0.0], [0.0, 0.0])
    # with 2 std of back-off the mean stays about 2 std above the bound
    k = int(np.argmin(tight.mean[1:, 1])) + 1
    assert tight.mean[k, 1] - 2.0 * tight.std[k, 1] >= -0.15 - 1e-6
    assert tight.mean[1:, 1].min() > plain.mean[1:, 1].min() + 0.05


def test_reproducible_under_a_seed():
    model = _model(OSC_DRIFT, STATE_DIFF)
    a = SMPC(model, dt=0.1, horizon=5, n_paths=10, u_bounds=(-1, 1), rng=7)
    b = SMPC(model, dt=0.1, horizon=5, n_paths=10, u_bounds=(-1, 1), rng=np.random.default_rng(7))
    for _ in range(3):
        sa, sb = a.step([0.4, 0.1], [0, 0]), b.step([0.4, 0.1], [0, 0])
        np.testing.assert_array_equal(sa.plan, sb.plan)


@pytest.mark.parametrize("kwargs, match", [
    ({"dt": 0.0}, "dt: expected a finite number > 0"),
    ({"horizon": 0}, "horizon: expected an integer >= 1"),
    ({"control_horizon": 12}, "control_horizon: expected at most horizon = 10"),
    ({"Q": [1.0, 2.0, 3.0]}, "Q: expected"),
    ({"Q": [[1.0, 2.0], [2.0, 1.0]]}, "Q: expected a positive semi-definite weight"),
    ({"R_u": -1.0}, "R_u: expected a positive semi-definite weight"),
    ({"u_bounds": (1.0, -1.0)}, "u_bounds: expected lo <= hi"),
    ({"delay": 10}, "delay: expected fewer than horizon = 10"),
    ({"back_off": -1}, "back_off: expected a finite number >= 0"),
    ({"substeps": 0}, "substeps: expected 'auto' or an integer >= 1"),
    ({"state_matrix": np.ones((2, 3))}, r"state_matrix: expected a finite array of shape \(n_c, 2\)"),
])
def test_bad_arguments_are_rejected(kwargs, match):
    args = {"dt": 0.1, **kwargs}
    with pytest.raises(ControlError, match=match):
        SMPC(_model(OSC_DRIFT, CONST_DIFF), **args)


def test_bad_step_inputs_and_models_are_rejected():
    ctrl = SMPC(_model(OSC_DRIFT, CONST_DIFF), dt=0.1)
    with pytest.raises(ControlError, match=r"x: expected finite values of shape \(2,\)"):
        ctrl.step([np.nan, 0.0], [0, 0])
    with pytest.raises(ControlError, match=r"reference: expected 2 finite values or a finite array \(11, 2\)"):
        ctrl.step([0.0, 0.0], [0, 0, 0])
    with pytest.raises(ControlError, match="model: expected an SDE model with .* without .*drift_jacobian"):
        SMPC(object(), dt=0.1)
    lib = Library.polynomial(degree=1).bind(2, 0)
    z = np.zeros((2, lib.n_terms))
    no_u = IdentifiedSDE(library=lib, drift_coef=z, drift_std=z, drift_pip=z, diffusion_coef=np.zeros((3, 3)),
                         diffusion_std=np.zeros((3, 3)), diffusion_pip=np.zeros((3, 3)),
                         pairs=((0, 0), (0, 1), (1, 1)), dt=1e-3)
    with pytest.raises(ControlError, match="model: has no control input"):
        SMPC(no_u, dt=0.1)


def test_diverging_prediction_is_a_control_error():
    model = _model({(0, "x1^2"): 5.0, (1, "u1"): 1.0}, CONST_DIFF)  # finite-time blow-up
    ctrl = SMPC(model, dt=1.0, substeps=50, horizon=5)
    with pytest.raises(ControlError, match="model: the predicted paths diverge"):
        ctrl.step([10.0, 0.0], [0, 0])


# --------------------------------------------------------------------------- the closed loop
def test_closed_loop_keeps_the_results_of_a_failing_controller():
    s = systems.lotka_volterra()

    class Flaky:
        dt, delay = 0.1, 0
        calls = 0

        def step(self, x, reference):
            Flaky.calls += 1
            if Flaky.calls == 4:
                raise ControlError("solver exploded")
            return type("Out", (), {"u": np.array([1.0]), "cost": 0.0, "success": True})()

    res = run_closed_loop(s, Flaky(), x0=s.x0, n_steps=10, reference=LV_REF, substeps=10, rng=0)
    assert not res.completed and "control step 3" in res.error and "solver exploded" in res.error
    assert res.x.shape == (4, 2) and res.u.shape == (3, 1) and res.x_fine.shape == (31, 2)


def test_get_and_set_state_redo_a_step_identically():
    ctrl = SMPC(_model(OSC_DRIFT, CONST_DIFF), dt=0.1, horizon=5, n_paths=10, u_bounds=(-1, 1), delay=2, rng=5)
    first = ctrl.step([0.4, 0.1], [0, 0])
    saved = ctrl.get_state()
    a = ctrl.step([0.3, 0.2], [0, 0])
    ctrl.set_state(saved)
    b = ctrl.step([0.3, 0.2], [0, 0])
    np.testing.assert_array_equal(a.plan, b.plan)
    np.testing.assert_array_equal(ctrl.get_state()["in_flight"], [first.u, a.u])  # the two commands in flight
    with pytest.raises(ControlError, match="state: expected a dict returned by SMPC.get_state"):
        ctrl.set_state({"last": 1})


# --------------------------------------------------------------------------- the QP of the SQP
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_active_set_qp_meets_kkt_and_agrees_with_the_interior_point(seed):
    from masmpc.sqp import active_set_qp, interior_point_qp

    rng = np.random.default_rng(seed)
    n = 6
    B = rng.normal(size=(n, n))
    H = B @ B.T + 0.1 * np.eye(n)
    g = rng.normal(size=n) * 5
    # the subproblem of the l-infinity elastic SQP over x = [d, t], rows A x <= b: box rows (lo and hi of
    # every variable: dependent pairs), a few general rows met at d = 0, two elastic rows that cannot both
    # hold (a d >= 1 - t and -a d >= 1 - t), t >= 0, the violation t priced at 4
    a = rng.normal(size=n)
    Ad = np.vstack([np.eye(n), -np.eye(n), -rng.normal(size=(3, n))])
    A = np.vstack([np.hstack([Ad, np.zeros((2 * n + 3, 1))]), np.append(-a, -1.0), np.append(a, -1.0),
                   np.append(np.zeros(n), -1.0)])
    b = np.concatenate([np.ones(2 * n), np.abs(rng.normal(size=3)) + 0.1, [-1.0, -1.0, 0.0]])
    He = np.zeros((n + 1, n + 1))
    He[:n, :n] = H
    He[n, n] = 1e-8
    ge = np.append(g, 4.0)
    start = np.append(np.zeros(n), 1.0)  # feasible: both elastic rows active
    x, ok = active_set_qp(He, ge, A, b, start, np.zeros(b.size, dtype=bool), max_iter=3 * (n + 1 + b.size))
    x_ip, lam_ip, ok_ip = interior_point_qp(He, ge, A, b)
    assert ok and ok_ip
    res = b - A @ x
    # KKT to the solver tolerance: feasible, multipliers of the active rows >= 0 with stationarity,
    # complementarity of the interior point's multipliers
    assert res.min() >= -1e-10
    act = res <= 1e-9
    lam_act = np.linalg.lstsq(A[act].T, -(He @ x + ge), rcond=None)[0]
    np.testing.assert_allclose(He @ x + ge + A[act].T @ lam_act, 0.0, atol=1e-8)
    assert lam_act.min() >= -1e-8
    np.testing.assert_allclose(He @ x_ip + ge + A.T @ lam_ip, 0.0, atol=1e-7)
    assert lam_ip.min() >= 0 and np.abs(lam_ip * (b - A @ x_ip)).max() <= 1e-7
    assert x[n] > 0.5  # the elastic rows cannot both hold: a positive violation
    # the interior point stops at mu ~ 1e-9: the same minimiser to ~1e-6
    np.testing.assert_allclose(x, x_ip, atol=1e-6)
