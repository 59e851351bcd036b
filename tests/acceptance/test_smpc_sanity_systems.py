"""The SMPC on identified models of the paper's sanity systems (Table 1): Lotka-Volterra stabilised (with dead
time and a set-point change), Lorenz driven to a fixed point."""

import math
import warnings

import numpy as np
import pytest

from masmpc import SMPC, identify_sde, run_closed_loop, systems

LV_REF = np.array([100.0, 20.0])  # a/b, c/d: the paper's set point
LORENZ_REF = np.array([math.sqrt(72.0), math.sqrt(72.0), 27.0])  # the fixed point (sqrt(b (r - 1)), ., r - 1)


def _identified(system, amplitude):
    """The system identified from 200 x 1 s at 1 kHz with a random control probe (the paper's design)."""
    u = systems.random_probe(200, 1000, 1, amplitude=amplitude, hold=50, rng=5)
    x = system.simulate(n_paths=200, n_steps=1000, dt=1e-3, rng=0, u=u)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # duplicate library columns dropped
        return identify_sde(x, 1e-3, u=u, rng=0)


@pytest.fixture(scope="module")
def lv_identified():
    s = systems.lotka_volterra()
    return s, _identified(s, 20.0)  # probe inside the control bounds


def _lv_controller(sde, **kw):
    # Table 1: Q = diag(1, 1), R = R_u = 0.5, mc = mp = 10, 100 paths, control every 0.1 s; -20 < u < 20, X2 > 10
    return SMPC(sde, dt=0.1, horizon=10, n_paths=100, Q=[1.0, 1.0], R_u=0.5, R_du=0.5, u_bounds=(-20.0, 20.0),
                state_bounds=([-np.inf, 10.0], [np.inf, np.inf]), rng=0, **kw)


def test_lotka_volterra_is_stabilised_by_the_identified_model(lv_identified):
    s, sde = lv_identified
    res = run_closed_loop(s, _lv_controller(sde), x0=s.x0, n_steps=200, reference=LV_REF, substeps=100, rng=1)
    assert res.completed and res.success.all()
    tail = res.x[-50:]  # the last 5 s
    # the plant noise (sigma 0.2) keeps the populations within ~0.3 of the set point once there
    np.testing.assert_allclose(tail.mean(axis=0), LV_REF, rtol=0.01)
    assert np.all(np.abs(res.u) <= 20.0 + 1e-9)
    # uncontrolled, the populations oscillate far from the set point (period ~12.6 s)
    free = s.simulate(n_paths=1, n_steps=20_000, dt=1e-3, rng=1)[0]
    assert np.abs(free[-5000:] - LV_REF).max() > 20
    # the expectation constraint X2 > 10 holds on the predicted means; the true path dips at most by noise
    assert res.x_fine[:, 1].min() > 10.0 - 1.0


def test_lotka_volterra_with_dead_time_and_set_point_change(lv_identified):
    """The paper's Fig. 7 cases: a 0.5 s dead time, and a change of set point."""
    s, sde = lv_identified
    res = run_closed_loop(s, _lv_controller(sde, delay=5), x0=s.x0, n_steps=250, reference=LV_REF,
                          substeps=100, rng=2)
    assert res.completed
    np.testing.assert_array_equal(res.u[5:], res.command[:-5])  # the plant sees each command 5 steps late
    np.testing.assert_allclose(res.x[-50:].mean(axis=0), LV_REF, rtol=0.02)

    # set-point change between two equilibria of the controlled system: X2 = a/b = 20 always, and
    # X1 = (c X2 - u) / (d X2) = 100 - 10 u, so [120, 20] is held by u = -2
    def reference(t):
        return LV_REF if t < 15.0 else np.array([120.0, 20.0])

    res = run_closed_loop(s, _lv_controller(sde), x0=s.x0, n_steps=300, reference=reference, substeps=100,
                          rng=3)
    assert res.completed
    np.testing.assert_allclose(res.x[100:150].mean(axis=0), LV_REF, rtol=0.01)  # 10-15 s
    # the R_u = 0.5 penalty on the holding command leaves an offset of ~0.1 on X1 (analytic: 0.05)
    np.testing.assert_allclose(res.x[-50:].mean(axis=0), [120.0, 20.0], rtol=0.01)
    assert res.u[-50:].mean() == pytest.approx(-2.0, abs=0.2)


def test_lorenz_is_driven_to_a_fixed_point():
    s = systems.lorenz()
    sde = _identified(s, 50.0)
    # Table 1: Q = I, R = R_u = 0.001, mc = mp = 10, 200 paths; -100 < u < 100
    ctrl = SMPC(sde, dt=0.01, horizon=10, n_paths=200, Q=1.0, R_u=1e-3, R_du=1e-3, u_bounds=(-100.0, 100.0),
                rng=0)
    res = run_closed_loop(s, ctrl, x0=s.x0, n_steps=300, reference=LORENZ_REF, substeps=10, rng=1)
    assert res.completed
    # sigma = 4 on every state keeps the controlled state within ~1 of the fixed point
    err = np.abs(res.x[-100:] - LORENZ_REF).mean(axis=0)
    assert np.all(err < 1.5), err
    assert np.all(np.abs(res.u) <= 100.0 + 1e-9)
