"""The 76-storey benchmark: rebuilt model against the published matrices and published modal data."""

import numpy as np
import pytest

import structures as st
from structures import benchmark76


def _rel(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


def test_rebuilt_equals_published(b76):
    pub = benchmark76.building("published")
    # Built exactly as the data README says, the matrices agree to round-off (measured ~5e-15);
    # the issue asks for 1e-10.
    for name in ("M", "K", "C"):
        assert _rel(getattr(b76, name), getattr(pub, name)) < 1e-10, name


def test_published_matrices_are_si(b76):
    # floor 1 lumped mass is 4060 t; the condensed diagonal entry is 7272 t (beam mass added)
    assert b76.M[0, 0] == pytest.approx(7272.00818242e3, rel=1e-9)


def test_first_five_frequencies(b76):
    f = b76.frequencies_hz(5)
    np.testing.assert_allclose(f, [0.160, 0.765, 1.992, 3.790, 6.395], rtol=1e-3)  # issue: 0.1 %


def test_damping_ratios_first_five(b76):
    np.testing.assert_allclose(b76.damping_ratios(5), 0.01, atol=1e-4)
    # the published C is classical: the damped modes give the same ratios
    np.testing.assert_allclose(b76.damped_modes(5).damping_ratios, 0.01, atol=1e-4)


def test_heights_and_masses(b76):
    t = benchmark76.floor_table()
    assert t["storey_height"].sum() == pytest.approx(306.1, abs=1e-9)
    assert b76.elevations[-1] == pytest.approx(306.1, abs=1e-9)
    # documented discrepancy: r' M r is about 2.109e5 t, not the 153,000 t of the benchmark text
    assert b76.total_mass == pytest.approx(210_862.71e3, rel=1e-6)
    assert b76.modal_masses(1)[0] == pytest.approx(37_660.78e3, rel=1e-6)


def test_modal_table_matches_published(b76):
    import csv
    from importlib import resources

    with resources.files("structures").joinpath("data", "modes.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    f_pub = np.array([float(r["f_Hz"]) for r in rows[:10]])
    eff_pub = np.array([float(r["effective_mass"]) for r in rows[:10]]) * 1e3
    np.testing.assert_allclose(b76.frequencies_hz(10), f_pub, rtol=1e-5)  # table printed to 6 digits
    np.testing.assert_allclose(b76.effective_masses(10), eff_pub, rtol=1e-6)


def test_benchmark_tmd_den_hartog(b76):
    tmd = benchmark76.tmd(b76)
    assert tmd.mass == 500e3
    # NOTES: Den Hartog 0.1579 Hz, 7.0 %, k = 492.0 kN/m, c = 69.5 kN s/m (printed to 3-4 digits)
    assert tmd.frequency_hz == pytest.approx(0.1579, abs=5e-5)
    assert tmd.tuning.damping_ratio == pytest.approx(0.0692, abs=5e-4)
    assert tmd.stiffness == pytest.approx(492.0e3, rel=5e-4)
    assert tmd.damping == pytest.approx(69.5e3, rel=1e-3)
    assert (tmd.c_min, tmd.c_max) == (0.0, pytest.approx(3 * tmd.damping, rel=1e-12))
    w = benchmark76.tmd(b76, rule="warburton")
    assert w.frequency_hz == pytest.approx(0.1584, abs=5e-5)
    assert w.damping == pytest.approx(57.1e3, rel=1e-3)


def test_with_tmd_split_modes(b76_tmd):
    assert b76_tmd.n_dof == 77 and b76_tmd.dof_labels[-1] == "tmd"
    dm = b76_tmd.damped_modes(2)
    # NOTES: 0.1513 Hz (4.0 %) and 0.1669 Hz (4.1 %), printed to 4 and 2 digits
    np.testing.assert_allclose(dm.frequencies_hz, [0.1513, 0.1669], atol=1e-4)
    np.testing.assert_allclose(dm.damping_ratios, [0.040, 0.041], atol=1e-3)


def test_bad_source():
    with pytest.raises(st.StructureError, match="source must be 'rebuilt' or 'published', got 'paper'"):
        benchmark76.building("paper")
