"""The LSTM baseline trained (masmpc.lstm, 30 epochs on Lotka-Volterra): the noise floor, batched prediction,
options, the MPC on it and the closed loop. Skipped without PyTorch (``pip install -e '.[lstm]'``)."""

from __future__ import annotations

import numpy as np
import pytest

from masmpc import ControlError, IdentificationError, run_closed_loop, systems
from masmpc.lstm import (
    LSTM_INSTALL_HINT,
    LSTMMPC,
    LSTMController,
    LSTMModel,
    train_lstm,
)

STRIDE = 25  # model step 25 ms: 40 steps per 1 s path, so that a window of 20 fits with 21 targets per path


LV_KW = dict(dt=0.1, horizon=10, Q=[1.0, 1.0], R_u=0.5, R_du=0.5, u_bounds=(-20.0, 20.0))


@pytest.fixture(scope="module")
def lv():
    """30 epochs on the paper's training design (200 paths of 1 s at 1 kHz, a random probe on the predator)."""
    pytest.importorskip("torch", reason=LSTM_INSTALL_HINT)
    system = systems.lotka_volterra()
    u = systems.random_probe(200, 1000, 1, amplitude=20.0, hold=50, rng=5)
    x = system.simulate(n_paths=200, n_steps=1000, dt=1e-3, rng=0, u=u)
    model = train_lstm(x, 1e-3, u=u, epochs=30, stride=STRIDE, rng=0)
    return system, x, u, model


def test_lstm_trained_on_lotka_volterra_reaches_the_noise_floor(lv):
    system, x, _, model = lv
    assert model.dt == pytest.approx(STRIDE * 1e-3)
    assert model.train_loss.shape == model.validation_loss.shape == (30,)
    assert model.validation_loss[-1] < 0.2 * model.validation_loss[0]
    # the irreducible one-step error of Euler-Maruyama data is sigma^2 h per state; divided by the state
    # variance it is the best any predictor can reach. Measured after 30 epochs: 1.14x and 2.7x that floor
    # (1.02x and 1.09x after the paper's 1000 epochs) and 0.5 % / 1.3 % of the persistence error; the bounds
    # keep a margin of ~2-4x for platform differences in float32 training.
    xs = x[:, ::STRIDE]
    floor = system.sigma ** 2 * model.dt / xs.reshape(-1, 2).var(axis=0)
    assert np.all(model.validation_error < 5.0 * floor), (model.validation_error, floor)
    assert np.all(model.validation_error < 0.05 * model.persistence_error)


def test_predict_is_batched_and_round_trips(lv):
    _, x, u, model = lv
    xs, us = x[:2, ::STRIDE], u[:2].reshape(2, 40, STRIDE, 1).mean(axis=2)
    xw, uw, uf = xs[:, :20], us[:, :19], us[:, 19:29]
    both = model.predict(xw, uw, uf)
    assert both.shape == (2, 10, 2)
    one = model.predict(xw[1], uw[1], uf[1])
    assert one.shape == (10, 2)
    np.testing.assert_allclose(one, both[1], rtol=1e-6)  # float32 arithmetic, batch of 1 vs 2
    # one step ahead from true windows is close to the true next state: within 5 noise std of a step
    # (sigma sqrt(h) = 0.032), which the 30-epoch network meets with a margin (error ~1.1-1.6 std)
    assert np.all(np.abs(both[:, 0] - xs[:, 20]) < 5 * 0.2 * np.sqrt(model.dt))
    back = LSTMModel.from_dict(model.to_dict())
    np.testing.assert_array_equal(back.predict(xw, uw, uf), both)
    np.testing.assert_array_equal(back.validation_error, model.validation_error)


def test_bad_options_are_refused(lv):
    _, x, u, model = lv
    with pytest.raises(IdentificationError, match="window"):
        train_lstm(x[:4], 1e-3, u=u[:4], stride=100, epochs=1)  # 10 model steps per path < window 20
    with pytest.raises(IdentificationError, match="u: expected"):
        train_lstm(x[:4], 1e-3, u=u[:3], epochs=1)
    with pytest.raises(ControlError, match="dt: expected a whole multiple"):
        LSTMMPC(model, **{**LV_KW, "dt": 0.03})
    with pytest.raises(ControlError, match="u_bounds: expected finite"):
        LSTMMPC(model, **{**LV_KW, "u_bounds": (-np.inf, 20.0)})
    with pytest.raises(ControlError, match="u_window"):
        LSTMMPC(model, **LV_KW).step(x[0, :500:STRIDE], np.zeros((5, 1)), [100.0, 20.0])


def test_mpc_respects_bounds_and_improves_on_its_warm_start(lv):
    _, x, u, model = lv
    xw = x[0, :500:STRIDE]  # 20 states up to t = 0.475 s
    uw = u[0, :475].reshape(19, STRIDE, 1).mean(axis=1)
    lo, hi = -3.0, 2.0  # tight, asymmetric: the unconstrained optimum (about -9) lies outside
    mpc = LSTMMPC(model, **{**LV_KW, "u_bounds": (lo, hi)}, max_iter=10)
    out = mpc.step(xw, uw, [100.0, 20.0])
    assert out.plan.shape == (10, 1) and out.predicted.shape == (11, 2)
    assert np.all(out.plan >= lo) and np.all(out.plan <= hi)
    assert out.success
    # the cost of the warm start (all zero commands) evaluated on the same prediction is higher
    fine = np.repeat(np.zeros((10, 1)), 4, axis=0)
    pred = model.predict(xw, uw, fine)[3::4]
    err = np.concatenate([xw[-1:], pred]) - [100.0, 20.0]
    assert out.cost < float(np.sum(err ** 2))  # Q = I at k = 0..10; R_u, R_du terms vanish at zero
    assert out.u[0] == pytest.approx(lo, abs=0.05)  # predator to be lowered as fast as allowed


def test_lstm_controller_runs_in_the_closed_loop(lv):
    system, _, _, model = lv
    mpc = LSTMMPC(model, **{**LV_KW, "delay": 1}, max_iter=5)
    ctrl = LSTMController(mpc)
    assert ctrl.dt == pytest.approx(model.dt) and ctrl.delay == 4
    res = run_closed_loop(system, ctrl, x0=system.x0, n_steps=12, reference=np.array([100.0, 20.0]),
                          substeps=STRIDE, rng=1)
    assert res.completed, res.error
    cmd = res.command[:, 0]
    assert np.all(cmd == np.repeat(cmd[::4], 4))  # decisions every 4 model steps (0.1 s), held in between
    assert np.isfinite(res.cost[::4]).all() and np.isnan(res.cost[1::4]).all()
    assert np.all(np.abs(res.u) <= 20.0)
    np.testing.assert_array_equal(res.u[4:], res.command[:-4])  # 0.1 s dead time: 4 model steps
    assert res.plant_dt == pytest.approx(1e-3)
