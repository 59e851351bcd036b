"""The plant, its outputs and the co-simulation stepper against independent references."""

import control
import numpy as np
import pytest

import structures as st
from structures import StructureError

DT = 0.01  # s, the co-simulation step


def _rel_max(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


def _wind_like(rng, n_steps, n_floors):
    """White-noise floor forces of about 100 kN RMS (N)."""
    return 1e5 * rng.standard_normal((n_steps, n_floors))


def test_fixed_damping_matches_control_forced_response(b76_plant, rng):
    n = 6000  # 60 s at 0.01 s
    w = _wind_like(rng, n, 76)
    for c in (b76_plant.c_nominal, b76_plant.c_max):
        disc = b76_plant.discretize(DT, c_nominal=c)
        ours = disc.simulate(w, c)
        sysd = control.c2d(b76_plant.to_statespace(c), DT, method="zoh")
        u = np.column_stack([w, np.zeros((n, 2))])  # inputs F_1..F_76, f_a, a_g
        ref = control.forced_response(sysd, T=np.arange(n) * DT, U=u.T)
        names = list(sysd.output_labels)
        for floor in range(1, 77):
            for kind in ("x", "v"):
                name = f"{kind}_{floor}"
                # exact ZOH both sides: the differences are round-off of two expm evaluations;
                # the issue asks 1e-8 relative (max abs difference over max abs value)
                got = ours[name][:n]
                exp = ref.outputs[names.index(name)]
                assert _rel_max(got, exp) < 1e-8, (c, name)
        got = ours["a_76"][:n]
        assert _rel_max(got, ref.outputs[names.index("a_76")]) < 1e-8


def _exact_switching(plant, w, c_series, seg):
    """Exact reference for a command constant over segments of ``seg`` steps: one ZOH per value."""
    steppers = {c: plant.discretize(DT, c_nominal=c) for c in np.unique(c_series)}
    x = np.zeros(plant.n_states)
    top = []
    for start in range(0, len(c_series), seg):
        c = c_series[start]
        r = steppers[c].simulate(w[start:start + seg], c, x0=x)
        x = r.states[-1]
        top.append(r["x_76"][:-1])
    return np.concatenate(top)


def _switching_command(plant, n_steps, seg):
    return np.where((np.arange(n_steps) // seg) % 2 == 0, plant.c_max, plant.c_min)


def test_switching_damping_against_exact_piecewise_reference(b76_plant, rng):
    n, seg = 6000, 50  # 60 s, switching between the bounds every 0.5 s
    w = _wind_like(rng, n, 76)
    c = _switching_command(b76_plant, n, seg)
    ours = b76_plant.discretize(DT).simulate(w, c)["x_76"][:-1]
    ref = _exact_switching(b76_plant, w, c, seg)
    err = np.sqrt(np.mean((ours - ref) ** 2)) / np.sqrt(np.mean(ref**2))
    # second-order scheme at 0.01 s on a 6.6 s mode: measured 3.4e-5 on this draw; the bound is 1e-4
    assert err < 1e-4


def test_switching_damping_against_100x_smaller_steps(b76_plant, rng):
    n, seg = 2000, 50  # 20 s (40 switches); the reference takes 200,000 steps
    w = _wind_like(rng, n, 76)
    c = _switching_command(b76_plant, n, seg)
    ours = b76_plant.discretize(DT).simulate(w, c)["x_76"]
    fine = b76_plant.discretize(DT / 100).simulate(np.repeat(w, 100, axis=0), np.repeat(c, 100))
    ref = fine["x_76"][::100]
    err = np.sqrt(np.mean((ours - ref) ** 2)) / np.sqrt(np.mean(ref**2))
    assert err < 1e-4  # the bound; measured 2.4e-5 on this draw


def test_clipped_damping_is_reported(b76_plant, rng):
    disc = b76_plant.discretize(DT)
    c = np.array([-5.0, 1e9, 1e4, 1e4])
    r = disc.simulate(_wind_like(rng, 4, 76), c)
    np.testing.assert_array_equal(r.damping, [0.0, b76_plant.c_max, 1e4, 1e4])
    np.testing.assert_array_equal(r["damping"][:4], r.damping)
    with pytest.raises(StructureError, match="c must be finite, got nan at index 1"):
        disc.simulate(_wind_like(rng, 4, 76), np.array([1.0, np.nan, 1.0, 1.0]))


def test_ensemble_step_equals_single_steps(b76_plant, rng):
    disc = b76_plant.discretize(DT)
    x = rng.standard_normal((5, b76_plant.n_states)) * 1e-3
    w = _wind_like(rng, 5, 76)
    c = np.array([0.0, 1e4, 5e4, 1e5, 2e5])
    batch = disc.step(x, w, c)
    for i in range(5):
        # identical arithmetic up to BLAS summation order
        np.testing.assert_allclose(batch[i], disc.step(x[i], w[i], c[i]), rtol=1e-12, atol=1e-18)
    # step() and simulate() are the same scheme
    r = disc.simulate(w[:1], c[:1], x0=x[0])
    np.testing.assert_allclose(r.states[1], batch[0], rtol=1e-12, atol=1e-18)


def test_outputs_agree_with_statespace(b76_plant, rng):
    c = 1.2e5
    ss = b76_plant.to_statespace(c)
    x = rng.standard_normal(b76_plant.n_states) * 1e-2
    w = _wind_like(rng, 1, 76)[0]
    fa = 3.0e3
    y_ss = ss.C @ x + ss.D @ np.concatenate([w, [fa, 0.0]])  # inputs F_1..F_76, f_a, a_g
    y = b76_plant.outputs(x, w, c, fa)
    for name in ("x_5", "v_76", "a_76", "a_30", "x_tmd", "a_tmd", "stroke", "stroke_velocity", "damper_force"):
        got = y[b76_plant.output_index(name)]
        exp = y_ss[list(ss.output_labels).index(name)]
        assert got == pytest.approx(exp, rel=1e-10, abs=1e-14), name
    sv = y[b76_plant.output_index("stroke_velocity")]
    assert y[b76_plant.output_index("damper_power")] == pytest.approx(c * sv * sv, rel=1e-12)
    assert y[b76_plant.output_index("actuator_power")] == pytest.approx(fa * sv, rel=1e-12)


def test_static_response_equals_k_inverse(b76_tmd, b76_plant):
    ss = b76_plant.to_statespace()
    f = np.zeros(78)  # inputs F_1..F_76, f_a, a_g
    f[75] = 1.0e6  # 1 MN on the roof
    q = np.linalg.solve(b76_tmd.K, np.append(f[:76], 0.0))
    dc = control.dcgain(ss)
    labels = list(ss.output_labels)
    x76 = dc[labels.index("x_76"), :] @ f
    # two different solves of one ill-conditioned system (cond(K) = 6.9e8): round-off up to cond(K) eps = 1.5e-7
    # relative; 1e-7 keeps the claim (the static response is K^-1 f) and admits the BLAS's last bits
    assert x76 == pytest.approx(q[75], rel=1e-7)
    assert dc[labels.index("a_76"), :] @ f == pytest.approx(0.0, abs=1e-9)


def test_modal_truncation_keeps_the_low_modes(b76_tmd, rng):
    full = b76_tmd.plant()
    red = b76_tmd.plant(modes=10)
    assert red.n_states == 22
    n = 4000
    w = _wind_like(rng, n, 76)
    a = full.discretize(DT).simulate(w, full.c_nominal)["x_76"]
    b = red.discretize(DT).simulate(w, red.c_nominal)["x_76"]
    err = np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(a**2))
    # the first 10 modes carry 96.5 % of the effective mass (modes.csv) and nearly all the roof
    # displacement: measured 5.1e-4 relative RMS on this draw; 2e-3 leaves 4x for other draws
    assert err < 2e-3
    assert red.output_names == full.output_names


def test_plant_input_validation(b76_plant):
    disc = b76_plant.discretize(DT)
    with pytest.raises(StructureError, match=r"w must have shape \(n_steps, 76\), got \(10, 75\)"):
        disc.simulate(np.zeros((10, 75)), 0.0)
    with pytest.raises(StructureError, match="w must be finite"):
        disc.simulate(np.full((10, 76), np.inf), 0.0)
    with pytest.raises(StructureError, match="dt must be a positive finite number"):
        b76_plant.discretize(-0.01)
    with pytest.raises(StructureError, match="modes must be an integer between 1 and 76"):
        b76_plant.__class__.from_model(st.benchmark76.with_tmd(), modes=0)
    with pytest.raises(StructureError, match="'x_99' is not an output"):
        b76_plant.output_index("x_99")


def test_statespace_names(b76_plant):
    ss = b76_plant.to_statespace()
    assert ss.ninputs == 78 and ss.input_labels[0] == "F_1" and ss.input_labels[-2:] == ["f_a", "a_g"]
    assert "x_76" in ss.output_labels and "stroke" in ss.output_labels
    assert ss.nstates == 154
    # the plant is stable at both bounds of the damping
    for c in (b76_plant.c_min, b76_plant.c_max):
        assert np.max(np.linalg.eigvals(b76_plant.A(c)).real) < 0


def test_clashing_floor_output_names_are_refused():
    """A label ``floor_<s>`` names the floor ``<s>``, any other label its position: ``("floor_2", "b")`` would
    give two ``x_2`` outputs, and ``output_index`` would silently pick the first."""
    m = st.shear_building([1e3, 1e3], [1e6, 1e6], labels=("floor_2", "b"))
    with pytest.raises(StructureError, match=r"floor 2 \('b'\) gets the output name '2'"):
        m.plant()
    assert st.shear_building([1e3, 1e3], [1e6, 1e6], labels=("floor_1", "floor_2")).plant().floor_names == ("1", "2")
