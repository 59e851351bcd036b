"""The model-agnostic controllers ``lq`` and ``smpc`` (scenarios.controllers.predictive) and their training
and quality gate (scenarios.training), on synthetic records.

The runs on the true plant (FMU + master) and the gate's statistics over many training runs are in
``tests/acceptance/`` (``test_predictive_*.py``, ``test_gate_statistics.py``).
"""

import numpy as np
import pytest
from scipy.linalg import expm

from scenarios.controllers import BuildContext, parse_controller
from scenarios.controllers.predictive import PredictorDamping
from scenarios.errors import ScenarioError
from scenarios.scenario import TrainingSpec
from scenarios.training import SV_WEIGHTS, candidate_orders, predicted_ratios, predictor_data, train_predictor

C_NOM, C_MIN, C_MAX = 69.5e3, 0.0, 208.6e3


class _Bounds:
    """What train_predictor reads of a plant: the damping bounds and the tuned damping (N s/m)."""

    c_nominal, c_min, c_max = C_NOM, C_MIN, C_MAX


def _record(n, rng):
    y = rng.standard_normal((n, 4)) * np.array([0.1, 0.1, 0.5, 0.5])
    c = rng.uniform(C_MIN, C_MAX, size=n)
    return y, c


# --------------------------------------------------------------------------- fast: data and component
def test_predictor_data_is_interval_means():
    rng = np.random.default_rng(0)
    y, c = _record(41, rng)  # 41 steps, every 10: 4 whole intervals, the 41st step is dropped
    ys, us = predictor_data(y, c, c_nominal=C_NOM, sv_weights=SV_WEIGHTS, every=10)
    assert ys.shape == (3, 4) and us.shape == (3, 1)
    # sample k (k = 1..3): outputs averaged over steps 10k-9 .. 10k; the damping of step 10k times the
    # stroke velocity of that averaged sample
    for k in (1, 2, 3):
        np.testing.assert_allclose(ys[k - 1], y[10 * k - 9:10 * k + 1].mean(axis=0), rtol=1e-12)
        np.testing.assert_allclose(us[k - 1, 0], -(c[10 * k] - C_NOM) * (ys[k - 1, 3] - ys[k - 1, 1]), rtol=1e-12)
    with pytest.raises(ScenarioError, match="at least 30 steps"):
        predictor_data(y[:25], c[:25], c_nominal=C_NOM, sv_weights=SV_WEIGHTS, every=10)


def test_candidate_orders_span_the_range_with_at_most_five():
    assert candidate_orders(TrainingSpec(min_order=18, max_order=30)) == (18, 21, 24, 27, 30)
    assert candidate_orders(TrainingSpec(min_order=5, max_order=7)) == (5, 6, 7)
    assert candidate_orders(TrainingSpec(min_order=10, max_order=10)) == (10,)


class _Pred:
    """A stand-in predictor: order 3 at 0.1 s, 4 outputs, 1 input; state = newest-first stacking."""

    n_outputs, order, dt = 4, 3, 0.1

    def state(self, Y, U):
        return np.concatenate([np.asarray(Y)[::-1].ravel(), np.asarray(U)[::-1].ravel()])


def _drive(comp, y, dt, *, repeat_every=7):
    """Feed y (n, 4) at the master steps as the master does, re-evaluating some instants with other inputs."""
    comp.switch_on(0.0, C_NOM)
    comp._setup(0.0, 1e9)
    c = np.zeros(y.shape[0])
    names = ("x_76", "v_76", "x_tmd", "v_tmd")
    for k in range(y.shape[0]):
        if k % repeat_every == 3:  # a first evaluation with wrong inputs, then the right ones
            for i, s in enumerate(names):
                comp.u[s] = 10.0 + y[k, i]
            comp.compute_outputs(k * dt)
        for i, s in enumerate(names):
            comp.u[s] = y[k, i]
        comp.compute_outputs(k * dt)
        c[k] = comp.y["c_cmd"]
    return c


def test_predictor_damping_forms_the_samples_the_predictor_was_trained_on():
    rng = np.random.default_rng(1)
    n, dt = 100, 0.01  # samples at steps 0, 10, .., 90: the law last runs at sample 9
    y = rng.standard_normal((n, 4))
    seen = []

    def law(z, y_now):
        seen.append(z.copy())
        return C_NOM + 1e4 * float(np.sin(len(seen)))  # varying commands, clipped by the component

    comp = PredictorDamping("ctrl", _Pred(), law, sensors=("x_76", "v_76", "x_tmd", "v_tmd"), c_nominal=C_NOM,
                            c_min=C_MIN, c_max=C_MAX, sv_weights=SV_WEIGHTS)
    c = _drive(comp, y, dt)
    # the commands change at samples only and equal what training would record as the applied damping
    assert np.all(c[1:][np.arange(1, n) % 10 != 0] == c[:-1][np.arange(1, n) % 10 != 0])
    ys, us = predictor_data(y, c, c_nominal=C_NOM, sv_weights=SV_WEIGHTS, every=10)
    # the last state the law saw (sample 9): outputs of samples 9, 8, 7 (interval means; sample k averages
    # steps 10k-9..10k) and inputs of intervals 8, 7: the same arithmetic as predictor_data, to rounding
    z = seen[-1]
    np.testing.assert_allclose(z[:12], np.concatenate([ys[8], ys[7], ys[6]]), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(z[12:], [us[7, 0], us[6, 0]], rtol=1e-12)


# --------------------------------------------------------------------------- fast: the gate
def test_gate_refuses_a_model_whose_input_has_no_effect():
    """Outputs of a stable process that the damping does not influence: the input does not improve the held-out
    predictions, so no design is tried and the passive TMD is deployed (the cross-fitted closed-loop predictions
    alone were fooled by this record: 0.62-0.91 predicted on its half-models)."""
    rng = np.random.default_rng(3)
    n, dt = 40000, 0.01  # 400 s
    y = np.zeros((n, 4))
    for j, (f, zeta, amp) in enumerate([(0.15, 0.03, 0.1), (0.16, 0.04, 0.5)]):
        w = 2 * np.pi * f  # two independent lightly damped oscillators driven by white noise, exact steps
        Ad = expm(np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]]) * dt)
        x = np.zeros(2)
        e = rng.standard_normal(n) * amp * np.sqrt(dt)
        for k in range(n):
            x = Ad @ x
            x[1] += e[k]
            y[k, 2 * j:2 * j + 2] = x
    c = np.repeat(rng.uniform(C_MIN, C_MAX, size=n // 50 + 1), 50)[:n]
    spec = TrainingSpec(duration=400.0, sample_dt=0.2, min_order=20, max_order=20)
    pm = train_predictor(y, c, dt=0.01, spec=spec, plant=_Bounds(), sensors=("x_76", "v_76", "x_tmd", "v_tmd"),
                         rng=0, log=lambda _m: None)
    assert not pm.deploy and pm.default_decision.rho is None
    assert "the known input does not improve the held-out predictions" in pm.reason
    kind = parse_controller(0, {"kind": "lq"}, n_sensors=4)
    ctx = BuildContext(plant=_Bounds(), sensors=("x_76", "v_76", "x_tmd", "v_tmd"), noise_std=(0.0,) * 4, dt=0.01,
                       models={"predictor": pm})
    built = kind.build(ctx)
    assert built.info["deployed"] == "passive" and "does not improve" in built.info["fallback"]


def test_predicted_ratios_of_gains_equal_the_same_laws_one_by_one():
    """The gate evaluates every gain design at once on the longest order's companion state (zero-padded
    gains); the same gains given as laws go through the per-design path: equal to round-off."""
    rng = np.random.default_rng(5)
    n = 6000
    y = rng.standard_normal((n, 4)) * [0.1, 0.2, 0.3, 0.4]
    c = np.repeat(rng.uniform(C_MIN, C_MAX, size=n // 50 + 1), 50)[:n]
    spec = TrainingSpec(duration=60.0, sample_dt=0.02, min_order=3, max_order=5)
    pm = train_predictor(y, c, dt=0.01, spec=spec, plant=_Bounds(), sensors=("x_76", "v_76", "x_tmd", "v_tmd"),
                         rng=0, log=lambda _m: None)
    designs, laws = [], []
    for p in (3, 5):
        K = rng.standard_normal(4 * p + (p - 1)) * 1e3
        designs.append((p, K))

        def factory(S, K=K):
            def law(z):
                sv = z[:, :4] @ pm.sv_weights
                with np.errstate(divide="ignore", invalid="ignore"):
                    return np.where(np.abs(sv) > 1e-12, (z @ K) / sv, 0.0)
            return law
        laws.append((p, factory))
    models = [pm.predictor_of(3), pm.predictor_of(5)]
    a = predicted_ratios(models, designs, pm, seed=1, n_starts=4)
    b = predicted_ratios(models, laws, pm, seed=1, n_starts=4)
    assert np.all(np.isfinite(a)) and not np.allclose(a, 1.0)  # the designs act
    np.testing.assert_allclose(a, b, rtol=1e-12)  # same arithmetic up to summation order
