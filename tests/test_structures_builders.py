"""Closed-form checks of the generic builders, damping and TMD rules, and their input validation."""

import math

import numpy as np
import pytest

import structures as st
from structures import StructureError


def test_sdof_frequency():
    m, k = 2.0e5, 8.0e6  # kg, N/m
    model = st.shear_building([m], [k])
    # closed form sqrt(k/m)/(2 pi); eigh is accurate to round-off, 1e-12 leaves ample margin
    assert model.frequencies_hz()[0] == pytest.approx(math.sqrt(k / m) / (2 * math.pi), rel=1e-12)


def test_two_dof_shear_building_frequencies():
    m, k = 1.0e5, 4.0e7
    model = st.shear_building([m, m], [k, k])
    # equal masses and stiffnesses: omega^2 = (k/m) (3 -+ sqrt 5) / 2
    expected = np.sqrt(k / m * np.array([(3 - math.sqrt(5)) / 2, (3 + math.sqrt(5)) / 2])) / (2 * math.pi)
    np.testing.assert_allclose(model.frequencies_hz(), expected, rtol=1e-12)
    K = model.K
    assert K[0, 0] == 2 * k and K[0, 1] == -k and K[1, 1] == k


@pytest.mark.parametrize("n_elements", [1, 3, 10])
def test_cantilever_tip_stiffness_after_condensation(n_elements):
    L, EI = 30.0, 2.5e11  # m, N m^2
    h = np.full(n_elements, L / n_elements)
    model = st.cantilever(h, EI, 0.0 * h, np.ones(n_elements))
    # Cubic Hermite elements are exact for a tip load, and static condensation is exact statically:
    # the tip flexibility is L^3/(3 EI) to round-off.
    flex = np.linalg.inv(model.K)[-1, -1]
    assert 1.0 / flex == pytest.approx(3 * EI / L**3, rel=1e-10)


def test_cantilever_single_element_condensed_values():
    L, EI, mbar = 4.0, 1.0e9, 500.0
    k, m = st.beam_element(L, EI, mbar)
    Kc, Mc = st.guyan_condense(k[2:, 2:], m[2:, 2:], np.array([0]))
    assert Kc[0, 0] == pytest.approx(3 * EI / L**3, rel=1e-12)
    # T = [1, -K_tt^-1 K_tw] = [1, 3/(2L)]: M_c = (156 - 2*22*3/2 + 4*9/4) mbar L / 420 = 99/420 mbar L
    assert Mc[0, 0] == pytest.approx(99.0 / 420.0 * mbar * L, rel=1e-12)


def test_uniform_cantilever_first_frequency_converges_to_beam_theory():
    L, EI, mbar, n = 100.0, 1.0e12, 2.0e4, 40
    model = st.cantilever(np.full(n, L / n), EI, mbar, np.zeros(n))
    # Euler-Bernoulli cantilever: omega_1 = 1.8751^2 sqrt(EI / (mbar L^4)); 40 condensed elements
    # lose a little of the rotary mass, 1e-4 is loose enough for that and tight for any assembly error
    f1 = 1.87510407**2 * math.sqrt(EI / (mbar * L**4)) / (2 * math.pi)
    assert model.frequencies_hz(1)[0] == pytest.approx(f1, rel=1e-4)


def test_modal_damping_reproduces_ratios_last_repeated():
    rng = np.random.default_rng(1)
    m = rng.uniform(1e5, 3e5, 5)
    k = rng.uniform(1e7, 5e7, 5)
    model = st.shear_building(m, k, damping=st.ModalDamping([0.02, 0.03, 0.05]))
    # exact by construction: round-off of eigh only
    np.testing.assert_allclose(model.damping_ratios(), [0.02, 0.03, 0.05, 0.05, 0.05], rtol=1e-10)
    phi = model.mode_shapes()
    offdiag = phi.T @ model.C @ phi - np.diag(np.diag(phi.T @ model.C @ phi))
    assert np.max(np.abs(offdiag)) < 1e-10 * np.max(np.abs(model.C))
    dm = model.damped_modes()
    np.testing.assert_allclose(dm.damping_ratios, [0.02, 0.03, 0.05, 0.05, 0.05], rtol=1e-8)


def test_rayleigh_damping_hits_both_ratios():
    model = st.shear_building([1e5] * 4, [3e7] * 4, damping=st.RayleighDamping((1, 0.02), (3, 0.05)))
    z = model.damping_ratios()
    assert z[0] == pytest.approx(0.02, rel=1e-10) and z[2] == pytest.approx(0.05, rel=1e-10)
    # between the two fitted modes Rayleigh damping dips below the straight line, above them it rises
    assert z[1] < 0.05 and z[3] > 0.05


def test_given_damping_matrix_is_used():
    C = np.array([[3.0, -1.0], [-1.0, 1.0]]) * 1e4
    model = st.shear_building([1e5, 1e5], [1e7, 1e7], damping=C)
    np.testing.assert_array_equal(model.C, C)


def test_den_hartog_on_sdof_split_frequencies():
    M, k = 1.0e6, 4.0e7
    main = st.shear_building([M], [k])
    tmd = st.SemiActiveTMD.tuned(main, mass=0.02 * M, rule="den_hartog")
    mu = 0.02
    f, zeta = 1 / (1 + mu), math.sqrt(3 * mu / (8 * (1 + mu) ** 3))
    ws = math.sqrt(k / M)
    assert tmd.frequency_hz == pytest.approx(f * ws / (2 * math.pi), rel=1e-12)
    assert tmd.damping == pytest.approx(2 * zeta * 0.02 * M * ws, rel=1e-12)
    model = st.attach_tmd(main, tmd)
    # undamped 2-DOF: r^4 - r^2 (1 + f^2 (1 + mu)) + f^2 = 0 with r = omega / omega_s
    b = 1 + f**2 * (1 + mu)
    r2 = np.array([(b - math.sqrt(b * b - 4 * f**2)) / 2, (b + math.sqrt(b * b - 4 * f**2)) / 2])
    np.testing.assert_allclose(model.frequencies_hz(), np.sqrt(r2) * ws / (2 * math.pi), rtol=1e-10)
    # the split modes straddle the main frequency, and the TMD damps both
    dm = model.damped_modes()
    assert dm.frequencies_hz[0] < ws / (2 * math.pi) < dm.frequencies_hz[1]
    assert np.all(dm.damping_ratios > 0.03)


def test_warburton_rule_values():
    f, zeta = st.warburton(0.05)
    assert f == pytest.approx(math.sqrt(1.025) / 1.05, rel=1e-14)
    assert zeta == pytest.approx(math.sqrt(0.05 * (1 + 0.0375) / (4 * 1.05 * 1.025)), rel=1e-14)


def test_model_validation_messages():
    good = np.eye(2)
    with pytest.raises(StructureError, match="M must be square"):
        st.StructuralModel(np.ones((2, 3)), good, good)
    with pytest.raises(StructureError, match=r"K must have the same size as M, \(2, 2\), got \(3, 3\)"):
        st.StructuralModel(good, good, np.eye(3))
    with pytest.raises(StructureError, match="K must be symmetric"):
        st.StructuralModel(good, good, np.array([[2.0, 1.0], [0.0, 2.0]]))
    with pytest.raises(StructureError, match="M must be positive definite"):
        st.StructuralModel(np.diag([1.0, -1.0]), good, good)
    with pytest.raises(StructureError, match="K must be positive semi-definite"):
        st.StructuralModel(good, good, np.diag([1.0, -1.0]))
    with pytest.raises(StructureError, match="C must be finite"):
        st.StructuralModel(good, np.full((2, 2), np.nan), good)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: st.cantilever([3.0, -1.0], 1e9, 100.0, [1e3, 1e3]),
         r"storey_heights must be positive, got -1.0 at index 1"),
        (lambda: st.cantilever([3.0, 3.0], 1e9, 100.0, [1e3]), "floor_masses must have length 2, got length 1"),
        (lambda: st.cantilever([3.0, 3.0], [1e9, 0.0], 100.0, [1e3, 1e3]), "EI must be positive"),
        (lambda: st.shear_building([1e5, 0.0], [1e7, 1e7]), "storey_masses must be positive, got 0.0"),
        (lambda: st.shear_building([1e5, 1e5], [1e7]), "storey_stiffnesses must have length 2"),
        (lambda: st.shear_building([1e5, np.nan], [1e7, 1e7]), "storey_masses must be finite"),
        (lambda: st.SemiActiveTMD(1e3, 1e4, 10.0, c_min=20.0, c_max=5.0), "c_min must not exceed c_max"),
        (lambda: st.SemiActiveTMD(-1e3, 1e4, 10.0), "mass must be a positive finite number"),
        (lambda: st.SemiActiveTMD(1e3, 1e4, 50.0, c_min=0.0, c_max=20.0), r"damping must lie within"),
        (lambda: st.ModalDamping([0.02, -0.01]), "ratios must be non-negative"),
        (lambda: st.RayleighDamping((1, 0.02), (1, 0.05)), "the two Rayleigh modes must differ"),
        (lambda: st.shear_building([1e5], [1e7]).frequencies_hz(3), "n must be an integer between 1 and 1"),
        (lambda: st.shear_building([1e5], [1e7]).dof_index("roof"), "dof 'roof' is not a DOF label"),
    ],
    ids=["negative-height", "mismatched-lengths", "zero-EI", "zero-mass", "short-stiffness", "nan-mass",
         "cmin-gt-cmax", "negative-tmd-mass", "nominal-outside-bounds", "negative-ratio", "same-mode",
         "too-many-modes", "unknown-dof"],
)
def test_builders_reject_bad_input(call, match):
    with pytest.raises(StructureError, match=match):
        call()


def test_attach_tmd_twice_is_rejected():
    main = st.shear_building([1e6], [4e7])
    tmd = st.SemiActiveTMD.tuned(main, mass=1e4)
    once = st.attach_tmd(main, tmd)
    with pytest.raises(StructureError, match="already has a TMD"):
        st.attach_tmd(once, tmd)
    assert once.without_tmd().n_dof == 1
    np.testing.assert_allclose(once.without_tmd().K, main.K, rtol=1e-14)


def test_damping_command_is_clipped_and_reported():
    tmd = st.SemiActiveTMD(1e3, 1e4, 10.0, c_min=5.0, c_max=20.0)
    np.testing.assert_array_equal(tmd.clip([-1.0, 12.0, 99.0]), [5.0, 12.0, 20.0])
    with pytest.raises(StructureError, match="must not be NaN"):
        tmd.clip(np.nan)


def test_rotary_inertia_lowers_frequencies_and_is_condensed():
    h = np.full(5, 4.0)
    base = st.cantilever(h, 1e11, 1e4, np.full(5, 2e5))
    rot = st.cantilever(h, 1e11, 1e4, np.full(5, 2e5), rotary_inertia=np.full(5, 5e7))
    assert rot.n_dof == 5
    # added inertia can only lower every Rayleigh quotient
    assert np.all(rot.frequencies_hz() < base.frequencies_hz())
    np.testing.assert_array_equal(rot.K, base.K)  # inertia does not touch the condensed stiffness


def test_mode_shape_normalisations(b76):
    top = b76.mode_shapes(3, normalize="top")
    np.testing.assert_allclose(top[-1], 1.0, rtol=1e-14)
    mass = b76.mode_shapes(3)
    np.testing.assert_allclose(mass.T @ b76.M @ mass, np.eye(3), atol=1e-10)
    # top-normalised modal mass phi' M phi equals modal_masses()
    np.testing.assert_allclose(np.einsum("ij,jk,ki->i", top.T, b76.M, top), b76.modal_masses(3), rtol=1e-10)
    # effective masses sum to the total mass over all modes
    assert b76.effective_masses().sum() == pytest.approx(b76.total_mass, rel=1e-9)
