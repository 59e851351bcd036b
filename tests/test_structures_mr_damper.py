"""The MR damper model (structures/mr_damper.py): parameters, loops at Spencer et al.'s test conditions,
integrator convergence, the similarity scaling, the ensemble axis and refused input."""

import dataclasses

import numpy as np
import pytest

from structures import StructureError
from structures.mr_damper import (
    SPENCER_TEST_VOLTAGES_V,
    MRDamper,
    MRDamperParameters,
    harmonic_loops,
    recommended_step,
)

SPENCER = MRDamperParameters.spencer1997()


def test_spencer_parameters_are_table_1_in_si():
    p = SPENCER
    # Table 1 in N, cm, s, V: N/cm and N s/cm x 100, cm^-2 x 1e4, cm x 0.01
    assert (p.c0_a, p.c0_b, p.k0, p.c1_a, p.c1_b, p.k1) == pytest.approx((2100, 350, 4690, 28300, 295, 500))
    assert (p.alpha_a, p.alpha_b, p.x0) == pytest.approx((14000, 69500, 0.143))
    assert (p.gamma, p.beta, p.A, p.n, p.eta) == pytest.approx((3.63e6, 3.63e6, 301, 2, 190))


@pytest.fixture(scope="module")
def loops():
    """The published test: 2.5 Hz, 1.5 cm, 0 / 0.75 / 1.5 / 2.25 V; 360 samples per cycle (1.1 ms)."""
    return harmonic_loops(SPENCER, points_per_cycle=360)


def test_loops_have_the_shape_of_the_published_ones(loops):
    assert loops.voltages.tolist() == list(SPENCER_TEST_VOLTAGES_V)
    # the force grows with the voltage (measured 622, 984, 1340, 1691 N peaks)
    assert np.all(np.diff(loops.peak_force) > 200.0)
    assert 500.0 < loops.peak_force[0] < 800.0 and 1500.0 < loops.peak_force[-1] < 1900.0
    # force-velocity hysteresis: at zero velocity (the stroke ends, where k1 x cancels between the two) the
    # force still opposes the last motion by the same amount on both branches, about the accumulator's
    # -k1 x0 = -71.5 N (measured -72.0 N at 0 V, -71.5 N at the others; 1 N covers the 0 V loop's lag)
    up, down = loops.force_at(v=0.0, branch="up"), loops.force_at(v=0.0, branch="down")
    assert np.all((down - up) / 2 > 100.0)
    np.testing.assert_allclose((down + up) / 2, -SPENCER.k1 * SPENCER.x0, atol=1.0)
    # force-displacement: at mid-stroke the damper resists the motion (+F moving up, -F moving down)
    assert np.all(loops.force_at(x=0.0, branch="up") > 300.0)
    assert np.all(loops.force_at(x=0.0, branch="down") < -300.0)


def test_loops_converge_with_the_internal_step(loops):
    """RK4 at h, h/2 and h/4 at the same samples: differences fall as h^4 and are far below 5 %."""
    # at 2.25 V, the stiffest of the four (the largest alpha)
    finer = [harmonic_loops(SPENCER, points_per_cycle=360, voltages=(2.25,), step=loops.step / k) for k in (2, 4)]
    e1 = np.abs(loops.force[:, -1] - finer[1].force[:, 0]).max()
    e2 = np.abs(finer[0].force - finer[1].force).max()
    peak = loops.peak_force.max()
    # measured e1 / peak = 5.5e-9: a comparison with published loops at 5 % is not limited by the integrator
    assert e1 < 1e-5 * peak
    # fourth order: (h^4 - (h/4)^4) / ((h/2)^4 - (h/4)^4) = 17 (measured 17.7); 8-30 leaves room for
    # round-off and pre-asymptotic terms
    assert 8.0 < e1 / e2 < 30.0


def test_loops_converge_with_the_communication_step(loops):
    """Stroke velocity held over each sample: halving the sample interval moves the loops by O(dt)."""
    fine = harmonic_loops(SPENCER, points_per_cycle=720, voltages=(2.25,), step=loops.step / 2)
    diff = np.abs(fine.force[::2, 0] - loops.force[:, -1]).max() / loops.peak_force.max()
    # measured 2.3 % at 1.1 ms samples (the held velocity lags by half a sample); the bound is the 5 %
    assert diff < 0.05


def test_scaled_damper_is_similar():
    """Forces s_F times for strokes s_x times: the similarity transform of the model (module docstring)."""
    s_f, s_x = 37.0, 12.5
    big = SPENCER.scaled(force=s_f, stroke=s_x)
    h, dt = 5e-5, 5e-4
    t = np.arange(800) * dt
    x = 0.01 * np.sin(2 * np.pi * 2 * t)
    v = 0.01 * 2 * np.pi * 2 * np.cos(2 * np.pi * 2 * t)
    u = np.where(t > 0.2, 1.7, 0.3)
    small = MRDamper(SPENCER, step=h).simulate(x, v, u, dt=dt)
    large = MRDamper(big, step=h).simulate(s_x * x, s_x * v, u, dt=dt)
    # one model in two unit systems: equal up to the rounding of the scaled parameters
    np.testing.assert_allclose(large.force, s_f * small.force, rtol=0, atol=1e-10 * s_f * np.abs(small.force).max())
    np.testing.assert_allclose(large.z, s_x * small.z, rtol=0, atol=1e-10 * s_x * np.abs(small.z).max())


def test_for_tmd_covers_the_tuned_damper_force():
    # the benchmark's 500 t Den Hartog TMD damping (69.53 kN s/m, rounded) and a 0.5 m design stroke; 0.5 Hz instead of
    # the benchmark's 0.158 Hz keeps the run short (the claim holds at any frequency)
    c, stroke, f = 69.5e3, 0.5, 0.5
    p = MRDamperParameters.for_tmd(damping=c, stroke=stroke, frequency_hz=f)
    tuned_peak = c * 2 * np.pi * f * stroke
    L = harmonic_loops(p, amplitude=stroke, frequency_hz=f, voltages=(0.0, p.u_max))
    # full voltage: force_ratio (2) times the tuned peak; same similar motion and step up to rounding of the step
    assert L.peak_force[1] == pytest.approx(2.0 * tuned_peak, rel=1e-6)
    # zero voltage: below the tuned force, so the range brackets it (measured 0.45 of it)
    assert L.peak_force[0] < tuned_peak


def test_ensemble_equals_dampers_one_by_one():
    """Above 8 dampers the ensemble runs as numpy arrays; each member equals its own single run."""
    n, dt = 10, 1e-3
    rng = np.random.default_rng(3)
    t = np.arange(150) * dt
    amp = rng.uniform(0.002, 0.015, n)
    x = amp * np.sin(2 * np.pi * 2.5 * t)[:, None]
    v = amp * 2 * np.pi * 2.5 * np.cos(2 * np.pi * 2.5 * t)[:, None]
    u = np.broadcast_to(rng.uniform(0.0, 2.25, n), (t.size, n))
    model = MRDamper(SPENCER, step=5e-5)
    ens = model.simulate(x, v, u, dt=dt)
    assert ens.force.shape == (150, n)
    for j in (0, 7, 9):
        one = model.simulate(x[:, j], v[:, j], u[:, j], dt=dt)
        assert one.force.shape == (150, 1)  # never squeezed
        # same IEEE operations in the same order on floats and on arrays
        np.testing.assert_allclose(one.force[:, 0], ens.force[:, j], rtol=1e-13, atol=1e-9)


def test_advance_is_simulate_step_by_step():
    model = MRDamper(SPENCER, step=5e-5)
    x, v, u = np.linspace(0, 0.01, 50), np.full(50, 0.1), np.full(50, 2.0)
    res = model.simulate(x, v, u, dt=1e-3)
    s = model.initial_state()
    for k in range(49):
        s = model.advance(s, x[k], v[k], u[k], 1e-3)
    assert float(model.force(s, x[49], v[49])[0]) == pytest.approx(float(res.force[49, 0]), rel=1e-14)


def test_recommended_step_keeps_rk4_stable():
    h = recommended_step(SPENCER, velocity=0.2356, stroke=0.015)
    assert 3e-5 < h < 6e-5  # 1.2 / lambda_bound, lambda about 2.4e4 1/s at 2.25 V and 0.24 m/s


@pytest.mark.parametrize(("change", "match"), [
    ({"eta": 0.0}, "MRDamperParameters.eta must be positive, got 0.0"),
    ({"n": 0.5}, "MRDamperParameters.n must be >= 1, got 0.5"),
    ({"c1_a": float("nan")}, "MRDamperParameters.c1_a must be a finite number, got nan"),
    ({"c0_b": -1e6}, "c0 = c0_a \\+ c0_b u must be positive on \\[0, u_max\\]"),
    ({"gamma": 0.0, "beta": 0.0}, "gamma \\+ beta must be positive"),
])
def test_bad_parameters_are_refused(change, match):
    with pytest.raises(StructureError, match=match):
        dataclasses.replace(SPENCER, **change)


def test_bad_simulation_input_is_refused():
    model = MRDamper(SPENCER, step=5e-5)
    with pytest.raises(StructureError, match="not an integer multiple of the internal step"):
        model.simulate(np.zeros(3), np.zeros(3), np.zeros(3), dt=7e-5)
    with pytest.raises(StructureError, match="v must be finite, got nan at index \\(1, 0\\)"):
        model.simulate(np.zeros(3), [0.0, np.nan, 0.0], np.zeros(3), dt=1e-4)
    with pytest.raises(StructureError, match="must broadcast to one shape"):
        model.simulate(np.zeros(3), np.zeros(4), np.zeros(3), dt=1e-4)
    with pytest.raises(StructureError, match="scaled: stroke must be a positive finite factor, got 0"):
        SPENCER.scaled(force=2.0, stroke=0)
    with pytest.raises(StructureError, match="step must be a positive finite number of seconds"):
        MRDamper(SPENCER, step=-1.0)
    with pytest.raises(StructureError, match="harmonic_loops: points_per_cycle must be an integer >= 8, got 4"):
        harmonic_loops(SPENCER, points_per_cycle=4)
