"""The clipped-LQG reference on accelerometers: the feedthrough ``D`` of the damper's force departure into the
sensors (scenarios.controllers.clipped_lqg_design.ClippedLQGDesign.D) and the Kalman filter's measurement
update with it (scenarios.controllers.clipped_lqg.ClippedLQGDamping).

On the benchmark's plant truncated to 4 building modes (a 16-state design with the across-wind load's shaping
filters, built in a quarter of a second), with the test loads of clipped_lqg_testlib; the component is driven
directly (its input ports set and ``compute_outputs`` called at each control instant, as the master does).
"""

import dataclasses
import re

import numpy as np
import pytest
from clipped_lqg_testlib import SENSORS, H, across_wind, white_floors

from scenarios import ScenarioError
from scenarios.controllers.clipped_lqg import (
    ClippedLQGDamping,
    ScheduledClippedLQGDamping,
    design_clipped_lqg,
)

ACCEL = ("a_76", "a_tmd", "stroke_velocity")
NOISE_A = np.array([1e-3, 1e-3, 1e-4])  # m/s^2, m/s^2, m/s: well below the sensors' RMS (0.07, 0.38, 0.37)
DT = 0.1  # s, control interval


def _design(plant, sensors=ACCEL, noise_std=NOISE_A, *, gen=across_wind, seed=1000):
    """A 4-mode design on ``sensors`` fitted to a 600 s sample of ``gen`` (independent of the runs' draws)."""
    return design_clipped_lqg(plant, load_sample=gen(int(600 / H), np.random.default_rng(seed)), dt_load=H,
                              control_dt=DT, sensors=sensors, noise_std=noise_std, modes=4,
                              weights={"x_76": 1.0, "a_75": 1.0})


@pytest.fixture(scope="module")
def accel(b76_plant):
    return _design(b76_plant)


def _without_feedthrough(d):
    """The same design with ``D`` zeroed: the component's update without the feedthrough term."""
    return dataclasses.replace(d, D=np.zeros_like(d.D))


def _drive(comp, y_of, n, *, t_on=None, c_before=None, after=None):
    """Run ``comp`` over ``n`` control instants ``k DT``: ``y_of(k, c_held)`` gives the sensors' values at
    instant k from the damping applied since the last instant (N s/m), ``after(k, c)`` (optional) sees the
    command of the instant. Returns the commands, shape (n,), N s/m."""
    if t_on is not None:
        comp.switch_on(t_on, c_before)
    comp._setup(0.0, 1e9)
    c_held = comp.c_nominal if t_on is None else c_before
    out = np.empty(n)
    for k in range(n):
        for s, v in zip(comp.design.sensors, y_of(k, c_held), strict=True):
            comp.u[s] = float(v)
        comp.compute_outputs(k * DT)
        out[k] = c_held = comp.y["c_cmd"]
        if after is not None:
            after(k, c_held)
    return out


def _closed_loop(d, seed, *, seconds=60.0, skip=20.0):
    """The design's reduced plant under the across-wind test load (draw ``seed``, held over H = DT / 2) with
    the component in the loop, sensors with noise ``NOISE_A``. Returns the RMS error of the estimated stroke
    velocity after ``skip`` s relative to the stroke velocity's RMS, and that RMS (m/s)."""
    red, sub = d.plant, int(round(DT / H))
    step = red.discretize(H).step
    n = int(round(seconds / DT))
    rng = np.random.default_rng(seed)
    w = across_wind(n * sub, rng)
    state = {"x": np.zeros(red.n_states)}
    true_sv = np.empty(n)

    def y_of(k, c_held):
        x = state["x"]
        true_sv[k] = red.h @ x
        return red.outputs(x, w[k * sub], c_held, names=d.sensors) + NOISE_A * rng.standard_normal(3)

    def advance(k, c):  # the plant over the interval under the command of its first instant
        for j in range(sub):
            state["x"] = step(state["x"], w[k * sub + j], c)

    comp = ClippedLQGDamping("ctrl", d)
    _drive(comp, y_of, n, after=advance)
    est_sv = np.array([d.h @ x for x in comp.estimates])
    k0 = int(round(skip / DT))
    rms = float(np.sqrt(np.mean(true_sv[k0:] ** 2)))
    return float(np.sqrt(np.mean((est_sv[k0:] - true_sv[k0:]) ** 2))) / rms, rms


# --------------------------------------------------------------------------- design
def test_a_design_on_accelerometers_keeps_their_feedthrough_and_is_stable(accel, b76_plant):
    d = accel
    assert d.sensors == ACCEL and d.D.shape == (3,) and not d.D.flags.writeable
    # the sensor rows of the plant's dl: the roof's acceleration reacts to the damper's force pair, the TMD's
    # acceleration is the force over its mass (m/s^2 per N), the stroke velocity has none
    _, _, dl = d.plant.output_matrices()
    names = d.plant.linear_output_names
    np.testing.assert_array_equal(d.D, dl[[names.index(s) for s in ACCEL]])
    assert d.D[0] != 0 and d.D[2] == 0
    assert d.D[1] == pytest.approx(1.0 / b76_plant.M[b76_plant.tmd_index, b76_plant.tmd_index], rel=1e-12)
    assert np.max(np.abs(d.eig_regulator)) < 1 and np.max(np.abs(d.eig_estimator)) < 1
    # the measurement covariance of an acceleration as for the others: noise + 1 % of its passive RMS
    np.testing.assert_allclose(np.diag(d.R), NOISE_A**2 + (0.01 * np.array([d.output_rms[s] for s in ACCEL])) ** 2,
                               rtol=1e-12)
    # displacement and velocity sensors: no feedthrough
    assert not np.any(_design(b76_plant, SENSORS, 1e-4).D)


@pytest.mark.parametrize("name", ["a_77", "damper_force", "v_TMD"])
def test_a_sensor_that_is_not_a_linear_output_is_refused_by_name(b76_plant, name):
    with pytest.raises(ScenarioError, match=r"sensors: expected linear outputs of the plant \(.*\), got "
                                            + re.escape(repr(name))):
        design_clipped_lqg(b76_plant, load_sample=white_floors(2000, np.random.default_rng(0)), dt_load=H,
                           control_dt=DT, sensors=("a_76", name), noise_std=1e-3, modes=4)


# --------------------------------------------------------------------------- component
def _replica(designs_at, ys, *, t_on, c_before):
    """The update of the component's docstring in plain numpy: ``designs_at(t)`` the design of instant t, the
    damping of the plant at an instant the held command (``c_before`` before ``t_on``). Returns the
    a-posteriori estimates (n, n_states) and the commands (n,)."""
    d = designs_at(0.0)
    x, held, est, cmd = np.zeros(d.n_states), d.c_nominal, [], []
    for k, y in enumerate(ys):
        t = k * DT
        d = designs_at(t)
        before = t < t_on - 1e-9
        c_plant = c_before if before else held
        y_pred = d.C @ x + d.D * (-(c_plant - d.c_nominal) * (d.h @ x))
        xp = x + d.L @ (y - y_pred)
        sv = d.h @ xp
        c = c_before if before else float(np.clip(d.c_nominal + (d.K @ xp)[0] / sv, d.c_min, d.c_max))
        dc = c - d.c_nominal
        yy = d.Phi @ xp - dc * sv * (d.g0 - d.g1)
        x = yy - dc * (d.h @ yy) / (1 + dc * (d.h @ d.g1)) * d.g1
        held = c
        est.append(xp)
        cmd.append(c)
    return np.array(est), np.array(cmd)


def _signals(d, n, rng):
    """Sensor-like values at the n instants: slow sinusoids at the sensors' passive RMS, and noise."""
    t = np.arange(n)[:, None] * DT
    amp = np.array([d.output_rms[s] for s in d.sensors])
    return amp * (np.sin(2 * np.pi * 0.16 * t + np.arange(len(amp))) + 0.1 * rng.standard_normal(t.shape))


def test_the_update_predicts_the_measurement_with_the_held_damping(accel, rng):
    d, n, t_on, c_before = accel, 40, 1.0, accel.c_min
    ys = _signals(d, n, rng)
    comp = ClippedLQGDamping("ctrl", d)
    c = _drive(comp, lambda k, _c: ys[k], n, t_on=t_on, c_before=c_before)
    est, expect = _replica(lambda t: d, ys, t_on=t_on, c_before=c_before)
    # the same arithmetic up to numpy's summation order: round-off
    np.testing.assert_allclose(np.array(comp.estimates), est, rtol=1e-9, atol=1e-12 * np.abs(est).max())
    np.testing.assert_allclose(c, expect, rtol=1e-9)
    assert np.ptp(c[int(t_on / DT):]) > 0 and np.all(c[:int(t_on / DT)] == c_before)
    # the control: without the feedthrough term the estimates differ by far more than round-off (the damping
    # held before the switch-on, c_min, departs from c_nominal at every instant)
    est0, _ = _replica(lambda t: _without_feedthrough(d), ys, t_on=t_on, c_before=c_before)
    assert np.abs(est0 - est).max() > 1e-3 * np.abs(est).max()


def test_a_scheduled_reference_uses_the_feedthrough_of_each_design(b76_plant, rng):
    # white-floor designs: no shaping states, so the estimate carries over a switch unchanged; the two differ
    # in their sensor noise, hence in L and in the correction L D
    designs = [_design(b76_plant, noise_std=NOISE_A * f, gen=white_floors) for f in (1.0, 10.0)]
    assert designs[0].load.white and not np.allclose(designs[0].L @ designs[0].D, designs[1].L @ designs[1].D)
    n, t_on, every = 30, 0.5, 1.0
    ys = _signals(designs[0], n, rng)
    comp = ScheduledClippedLQGDamping("ctrl", designs, every=every)
    c = _drive(comp, lambda k, _c: ys[k], n, t_on=t_on, c_before=designs[0].c_max)
    est, expect = _replica(lambda t: designs[int(t >= t_on + every - 1e-9)], ys, t_on=t_on,
                           c_before=designs[0].c_max)
    assert comp.switches == [(pytest.approx(t_on + every), 1)]
    np.testing.assert_allclose(np.array(comp.estimates), est, rtol=1e-9, atol=1e-12 * np.abs(est).max())
    np.testing.assert_allclose(c, expect, rtol=1e-9)


def test_the_filter_with_feedthrough_tracks_the_stroke_velocity_and_without_it_does_not(accel):
    """The reduced plant itself (the design's model, no truncated modes) in closed loop with the component
    under the across-wind test load: 60 s from rest, the first 20 s skipped.

    Measured on draws 1-3 (and 4): the estimate error of the stroke velocity is 0.04-0.09 % of its RMS with
    the feedthrough term (the floor forces' direct term in a_76 and the load's departure from its fitted
    shaping model are what remain), 6.6-7.1 % with D set to zero in the update (the damper's force departure,
    up to (c_max - c_nominal) sv, read as TMD motion: the filter trusts the accelerations, whose covariance
    is 1 % of their RMS). The bounds leave a factor 5 above the worst error with the term and 2 below the best
    error without it.
    """
    for seed in (1, 2, 3):
        err, rms = _closed_loop(accel, seed)
        err0, _ = _closed_loop(_without_feedthrough(accel), seed)
        assert rms > 0.1, (seed, rms)  # the TMD moves (a stroke velocity of 0.29-0.58 m/s RMS measured)
        assert err < 5e-3, (seed, err)
        assert err0 > 3e-2 and err0 > 10 * err, (seed, err, err0)


def test_the_steady_state_filter_is_filterpys_kalman_filter_run_to_convergence(accel):
    # filterpy's KalmanFilter (the field's reference implementation of the recursions) on the design's discrete
    # model: F = Phi, B = g0, Q = Qd, H = C, R = R. Its covariance recursion does not depend on the data, so
    # run to convergence its prior covariance and gain are the design's DARE solution P and gain L.
    from filterpy.kalman import KalmanFilter

    d = accel
    n, m = d.Phi.shape[0], d.C.shape[0]
    kf = KalmanFilter(dim_x=n, dim_z=m, dim_u=1)
    kf.F, kf.B, kf.Q, kf.H, kf.R = np.array(d.Phi), np.array(d.g0)[:, None], np.array(d.Qd), np.array(d.C), np.array(d.R)
    kf.P = np.array(d.P) * 10.0  # any start: the recursion forgets it
    radius = float(np.max(np.abs(d.eig_estimator)))
    # the Riccati recursion's error decays as (Phi - Phi L C)^k on both sides, radius^(2k): the start is forgotten
    assert radius ** (2 * 3000) < 1e-12
    for _ in range(3000):
        kf.predict(u=np.zeros(1))
        kf.update(np.zeros(m))
    # 1e-7 of the largest entry: the rounding of 3000 recursions and of the DARE solver (the iteration from 10 P
    # itself converges to 1e-12 relative; a wrong R, Q or a missing feedthrough changes P by percents)
    np.testing.assert_allclose(kf.P_prior, d.P, atol=1e-7 * np.abs(d.P).max())
    np.testing.assert_allclose(kf.K, d.L, atol=1e-7 * np.abs(d.L).max())
    # the component's measurement update with the feedthrough is filterpy's on the readings less D u: two instants
    # before the switch-on (the plant held at c_max since the first), the second's a-posteriori estimate against
    # filterpy's update from the component's prior x with the residual z - D u, u = -(c_max - c_nominal) h'x
    ys = _signals(d, 2, np.random.default_rng(3))
    comp = ClippedLQGDamping("ctrl", d)
    priors = []
    _drive(comp, lambda k, _c: ys[k], 2, t_on=1.0, c_before=d.c_max, after=lambda k, _c: priors.append(comp._x.copy()))
    x = priors[0]
    u = -(d.c_max - d.c_nominal) * float(d.h @ x)
    kf.predict(u=np.zeros(1))  # back to the prior covariance (the gain of the update is the steady one)
    kf.x = x.copy()
    kf.update(ys[1] - np.array(d.D) * u)
    step = kf.x - x
    # filterpy's gain equals the design's to 1e-7 (asserted above): the estimates agree to that part of the
    # correction; the feedthrough's part L D u is far above it (without it the update would fail this bound)
    assert np.abs(d.L @ (np.array(d.D) * u)).max() > 1e-3 * np.abs(step).max()
    np.testing.assert_allclose(comp.estimates[1], kf.x, rtol=0, atol=1e-6 * np.abs(step).max())
