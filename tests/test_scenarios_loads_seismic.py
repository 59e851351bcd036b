"""Earthquake loads (Kanai-Tajimi, Clough-Penzien, accelerograms) and the seismic criteria."""

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.signal

from scenarios.errors import ScenarioError
from scenarios.loads.base import BuildingGeometry, parse_load
from scenarios.loads.ground_motion import (
    CloughPenzien,
    KanaiTajimi,
    _sqrt_psd,
    _stationary_samples,
    clough_penzien_psd,
    jennings_envelope,
    kanai_tajimi_psd,
    saragoni_hart_envelope,
)
from scenarios.loads.records import Accelerogram, RecordedSeries, resample
from scenarios.loads.white_noise import STANDARD_GRAVITY
from scenarios.seismic_criteria import SeismicCriteria, SeismicResponses, seismic_criteria

DATA = Path(__file__).parent / "data"
DT = 0.01  # s
G = STANDARD_GRAVITY
B76 = BuildingGeometry.benchmark76()
# the earthquake study's setting: CP 15.6 rad/s / 0.6, corner 1.6 rad/s / 0.6, 2 s + 12 s, 0.3 g
STUDY = {"kind": "clough_penzien", "omega_g": 15.6, "zeta_g": 0.6, "omega_f": 1.6, "zeta_f": 0.6,
         "envelope": "jennings", "rise_time": 2.0, "strong_duration": 12.0, "pga_g": 0.3}


# ------------------------------------------------------------------------------------ spectra
def _folded_one_sided(load, f, dt, terms=400):
    """One-sided PSD of the samples at step dt: the analytic G(f) = 4 pi S(2 pi f) folded about Nyquist,
    sum_j G(f + j / dt) over j in Z. G falls as f^-2, so the terms left after j = 400 are ~1/400 of the
    folded part; the folded part is 37 % of CP's lowest 0.1 Hz band, so that band's target is 0.05 % low
    (measured against 20000 terms), the others less."""
    fs = 1.0 / dt
    out = 4 * math.pi * load.psd(2 * math.pi * f)
    j = np.arange(1, terms + 1)[:, None]
    out = out + 4 * math.pi * (load.psd(2 * math.pi * (j * fs + f)) + load.psd(2 * math.pi * (j * fs - f))).sum(0)
    return out


@pytest.mark.parametrize("cls", [KanaiTajimi, CloughPenzien], ids=["kanai_tajimi", "clough_penzien"])
def test_stationary_psd_matches_the_analytic_spectrum_in_every_band_up_to_1_hz(cls):
    load = cls(s0=1.0, envelope="constant")
    T = 20000.0  # s
    rec = load.generate(B76, duration=T, dt=DT, rng=11)
    f, Gs = scipy.signal.welch(rec.ground_acceleration, fs=1 / DT, nperseg=10000, detrend=False)
    target = _folded_one_sided(load, f, DT)
    # Bands of 0.1 Hz (10 whole Welch cells of 1 / 100 s each). The band power of a Gaussian record has
    # relative std 1 / sqrt(B T) = 1 / sqrt(0.1 x 20000) = 2.2 % (measured over 6 seeds: 2.0-2.5 %), so 10 %
    # is 4.5 std in each of the 10 bands. The target is folded (the samples of the continuous process):
    # without folding, CP's lowest band is off by +8 % (measured), since its spectrum vanishes at 0 Hz.
    for lo in np.arange(0.0, 1.0, 0.1):
        band = (f >= lo - 1e-9) & (f < lo + 0.1 - 1e-9)
        assert band.sum() == 10
        ratio = Gs[band].sum() / target[band].sum()
        assert ratio == pytest.approx(1.0, abs=0.10), f"{lo:.1f}-{lo + 0.1:.1f} Hz: {ratio:.3f}"
    # and the variance the record reports for its intensity: int S d omega from the Lyapunov equation
    assert rec.ground_acceleration.std() == pytest.approx(rec.info["stationary_std_m_s2"], rel=0.03)


def test_generation_equals_the_state_recursion():
    # the filters evaluate z_{k+1} = Phi z_k + L xi_k, a_k = c z_k, z_0 = L_P z0 exactly; compare with that
    # recursion in a Python loop on the same draws. Agreement 1e-10 of the stationary std: round-off of
    # the polynomial form of the filter over 3000 steps (measured 5e-11 over 20000 steps).
    load = CloughPenzien(s0=1.0)
    A, b, c = load.system()
    n, q = 3000, 2 * math.pi
    y = _stationary_samples(A, b, c, dt=DT, n=n, q=q, gen=np.random.default_rng(3))
    m = A.shape[0]
    vl = np.zeros((2 * m, 2 * m))
    vl[:m, :m], vl[:m, m:], vl[m:, m:] = -A, q * np.outer(b, b), A.T
    E = scipy.linalg.expm(vl * DT)
    phi = E[m:, m:].T
    Q = phi @ E[:m, m:]
    P = scipy.linalg.solve_continuous_lyapunov(A, -q * np.outer(b, b))
    gen = np.random.default_rng(3)
    z = _sqrt_psd(P) @ gen.standard_normal(m)
    xi = gen.standard_normal((n - 1, m))
    L = _sqrt_psd(Q)
    ref = np.empty(n)
    for k in range(n):
        ref[k] = c @ z
        if k < n - 1:
            z = phi @ z + L @ xi[k]
    assert np.max(np.abs(y - ref)) < 1e-10 * math.sqrt(c @ P @ c)
    # Van Loan's Q against the integral it stands for by Simpson's rule on 201 points. The difference is the
    # quadrature's: it falls as h^4 (3.8e-6 with 21 points, 3.8e-10 with 201, 1.5e-12 with 801, measured),
    # so 1e-8 at 201 points leaves a factor 25 and would catch any error in the matrix exponential's blocks.
    s = np.linspace(0.0, DT, 201)
    integrand = np.array([scipy.linalg.expm(A * si) @ (q * np.outer(b, b)) @ scipy.linalg.expm(A * si).T for si in s])
    np.testing.assert_allclose(Q, scipy.integrate.simpson(integrand, x=s, axis=0), rtol=1e-8,
                               atol=1e-12 * np.abs(Q).max())


def test_analytic_spectra_closed_forms():
    w = np.array([0.0, 1.0, 15.6, 100.0])
    kt = kanai_tajimi_psd(w, omega_g=15.6, zeta_g=0.6, s0=2.0)
    assert kt[0] == 2.0  # S0 at omega = 0
    assert kt[2] == pytest.approx(2.0 * (1 + 4 * 0.36) / (4 * 0.36), rel=1e-14)  # at omega_g
    cp = clough_penzien_psd(w, omega_g=15.6, zeta_g=0.6, omega_f=1.6, zeta_f=0.6, s0=2.0)
    assert cp[0] == 0.0
    assert cp[1] == pytest.approx(kt[1] / ((1.6**2 - 1) ** 2 + 4 * 0.36 * 1.6**2), rel=1e-14)


# ----------------------------------------------------------------------------- envelope and PGA
def test_envelope_and_pga_scaling_are_exact():
    base = dict(omega_g=15.6, zeta_g=0.6, omega_f=1.6, zeta_f=0.6, s0=1.0)
    t = np.arange(6001) * DT
    stationary = CloughPenzien(**base, envelope="constant").generate(B76, duration=60.0, dt=DT, rng=4)
    modulated = CloughPenzien(**base, envelope="jennings", rise_time=2.0, strong_duration=12.0,
                              decay_rate=0.3).generate(B76, duration=60.0, dt=DT, rng=4)
    env = jennings_envelope(t, rise_time=2.0, strong_duration=12.0, decay_rate=0.3)
    # the same draw times the envelope, sample for sample (one rounding of a product)
    np.testing.assert_allclose(modulated.ground_acceleration, env * stationary.ground_acceleration,
                               rtol=1e-15, atol=0.0)
    scaled = parse_load(STUDY).generate(B76, duration=60.0, dt=DT, rng=4)
    a = scaled.ground_acceleration
    assert np.max(np.abs(a)) == pytest.approx(0.3 * G, rel=4e-16)  # the target PGA, to round-off
    # and the shape is the modulated draw's, only rescaled
    k = 0.3 * G / np.max(np.abs(modulated.ground_acceleration))
    np.testing.assert_allclose(a, k * modulated.ground_acceleration, rtol=4e-16, atol=0.0)
    assert scaled.info["pga_g"] == pytest.approx(0.3, rel=4e-16)
    assert scaled.info["s0"] == pytest.approx(k**2, rel=1e-15)
    assert a.shape == (6001,) and scaled.is_seismic


def test_envelope_shapes():
    # Jennings: (t/2)^2 up to 2 s, 1 up to 14 s, then exp(-0.3 (t - 14))
    e = jennings_envelope(np.array([-1.0, 0.0, 1.0, 2.0, 10.0, 14.0, 24.0]), rise_time=2.0,
                          strong_duration=12.0, decay_rate=0.3)
    np.testing.assert_allclose(e, [0.0, 0.0, 0.25, 1.0, 1.0, 1.0, math.exp(-3.0)], rtol=1e-15)
    # Saragoni-Hart (Boore 2003): 1 at eps t_n, eta at t_n, and 1 is its maximum
    t = np.linspace(0.0, 40.0, 40001)
    s = saragoni_hart_envelope(t, duration=20.0, peak_fraction=0.2, end_amplitude=0.05)
    assert s[0] == 0.0
    assert saragoni_hart_envelope(4.0, duration=20.0) == pytest.approx(1.0, rel=1e-14)
    assert saragoni_hart_envelope(20.0, duration=20.0) == pytest.approx(0.05, rel=1e-13)
    assert t[np.argmax(s)] == pytest.approx(4.0, abs=1e-3) and s.max() <= 1.0 + 1e-15


def test_same_seed_same_record_other_seed_other():
    load = parse_load(STUDY)
    a = load.generate(B76, duration=30.0, dt=DT, rng=1).ground_acceleration
    b = load.generate(B76, duration=30.0, dt=DT, rng=np.random.default_rng(1)).ground_acceleration
    c = load.generate(B76, duration=30.0, dt=DT, rng=2).ground_acceleration
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_kanai_tajimi_table_and_describe():
    load = parse_load({"kind": "kanai_tajimi", "pga": 2.0, "envelope": "saragoni_hart", "envelope_duration": 15.0})
    assert isinstance(load, KanaiTajimi) and load.envelope_duration == 15.0 and load.omega_g == 15.6
    rec = load.generate(B76, duration=20.0, dt=DT, rng=0)
    assert np.max(np.abs(rec.ground_acceleration)) == pytest.approx(2.0, rel=4e-16)
    assert "Saragoni-Hart" in load.describe() and "kanai-tajimi" in load.describe()
    assert "omega_f" in parse_load(STUDY).describe()


@pytest.mark.parametrize(
    "table, match",
    [
        ({"kind": "kanai_tajimi"}, r"load: one of pga, pga_g, s0 is required"),
        ({"kind": "kanai_tajimi", "pga": 1.0, "s0": 1.0}, r"load: give one of pga, pga_g, s0"),
        ({"kind": "kanai_tajimi", "pga_g": -0.3}, r"load\.pga_g: expected a finite number > 0 g, got -0\.3"),
        ({"kind": "kanai_tajimi", "pga": 1.0, "omega_f": 1.6}, r"load\.omega_f: unknown key"),
        ({"kind": "clough_penzien", "pga": 1.0, "zeta_f": 0.0}, r"load\.zeta_f: expected a finite number > 0"),
        ({"kind": "clough_penzien", "pga": 1.0, "envelope": "boore"}, r"load\.envelope: expected one of"),
        ({"kind": "clough_penzien", "pga": 1.0, "envelope": "saragoni_hart", "rise_time": 2.0},
         r"load\.rise_time: applies to envelope 'jennings', got envelope 'saragoni_hart'"),
        ({"kind": "clough_penzien", "pga": 1.0, "peak_fraction": 0.2},
         r"load\.peak_fraction: applies to envelope 'saragoni_hart'"),
        ({"kind": "clough_penzien", "pga": 1.0, "envelope": "saragoni_hart", "end_amplitude": 1.5},
         r"load\.end_amplitude: expected a number in \(0, 1\), got 1\.5"),
    ],
)
def test_bad_ground_motion_tables(table, match):
    with pytest.raises(ScenarioError, match=match):
        parse_load(table)


# ---------------------------------------------------------------------------------- accelerogram
def test_accelerogram_on_the_grid_is_copied_and_padded():
    load = parse_load({"kind": "accelerogram", "file": "loads_accelerogram.csv", "units": "g"}, base_dir=DATA)
    rec = load.generate(B76, duration=0.1, dt=DT)
    expected = np.array([0.0, 0.1, -0.2, 0.05, 0.0, -0.02, 0, 0, 0, 0, 0]) * G
    np.testing.assert_array_equal(rec.ground_acceleration, expected)  # no interpolation: exact
    assert rec.info["resampling"] == "on the grid as recorded" and not rec.info["truncated"]
    delayed = Accelerogram(file=DATA / "loads_accelerogram.csv", units="g", delay=0.03).generate(
        B76, duration=0.1, dt=DT)
    np.testing.assert_array_equal(delayed.ground_acceleration[3:9], expected[:6])
    np.testing.assert_array_equal(delayed.ground_acceleration[:3], 0.0)


def test_accelerogram_pga_and_scale():
    pga = parse_load({"kind": "accelerogram", "file": "loads_record.AT2", "pga": 1.5}, base_dir=DATA)
    a = pga.generate(B76, duration=0.2, dt=0.005).ground_acceleration
    assert np.max(np.abs(a)) == pytest.approx(1.5, rel=4e-16)
    scaled = parse_load({"kind": "accelerogram", "file": "loads_record.AT2", "scale": 2.0}, base_dir=DATA)
    b = scaled.generate(B76, duration=0.2, dt=0.005).ground_acceleration
    np.testing.assert_array_equal(b[:10], 2.0 * np.array([1, 2, -3, 4, 0, -1, 0.5, 0, 1, -2]) * 0.01 * G)
    with pytest.raises(ScenarioError, match=r"load: give scale or pga \(pga_g\), not both"):
        parse_load({"kind": "accelerogram", "file": "loads_record.AT2", "scale": 2.0, "pga_g": 0.1},
                   base_dir=DATA)


def test_upsampling_is_linear_interpolation():
    t = np.arange(5) * 0.02
    v = np.array([0.0, 1.0, -1.0, 0.5, 0.0])[:, None]
    rs = resample(RecordedSeries(time=t, values=v, source="x"), dt=0.01, n_steps=12)
    expected = [0.0, 0.5, 1.0, 0.0, -1.0, -0.25, 0.5, 0.25, 0.0, 0.0, 0.0, 0.0]
    np.testing.assert_allclose(rs.values[:, 0], expected, rtol=0, atol=1e-15)
    assert "linear interpolation" in rs.method


def test_downsampling_low_passes_before_interpolating():
    # 1 kHz record: a 2 Hz wave (kept) plus a 70 Hz wave that a 0.01 s grid (Nyquist 50 Hz) would fold to
    # 30 Hz. The anti-alias filter (Butterworth 8 at 40 Hz, forward-backward) keeps 2 Hz to 1e-12 of
    # its amplitude and takes 70 Hz down by 1 / (1 + (70/40)^16) = 1.3e-4.
    t = np.arange(20001) * 1e-3
    slow, fast = np.sin(2 * np.pi * 2.0 * t), np.sin(2 * np.pi * 70.0 * t)
    rs = resample(RecordedSeries(time=t, values=(slow + fast)[:, None], source="x"), dt=DT, n_steps=2001)
    tk = np.arange(2001) * DT
    inner = (tk > 2.0) & (tk < 18.0)  # away from the ends, where the zero padding's step is filtered
    err = rs.values[inner, 0] - np.sin(2 * np.pi * 2.0 * tk[inner])
    # what remains: linear interpolation of the 2 Hz wave between 1 ms samples (max error
    # (2 pi 2)^2 (1e-3)^2 / 8 = 2e-5) plus the residue of the 70 Hz wave (1.3e-4)
    assert np.max(np.abs(err)) < 3e-4
    naive = np.interp(tk, t, slow + fast)  # without the filter the fold is the full 70 Hz amplitude
    assert np.max(np.abs(naive[inner] - np.sin(2 * np.pi * 2.0 * tk[inner]))) > 0.5
    assert "anti-alias" in rs.method


# ---------------------------------------------------------------------------------- criteria
def _runs():
    """Hand-made 3-floor runs: controlled = half the uncontrolled motion, with a TMD."""
    x_u = np.array([[0.01, 0.03, 0.06], [-0.02, -0.05, -0.07], [0.0, 0.01, 0.01]])  # m
    a_u = np.array([[1.0, 2.0, 3.0], [-2.0, -1.0, -4.0], [0.5, 0.5, 0.5]])  # m/s^2
    unc = SeismicResponses(displacement=x_u, acceleration=a_u)
    con = SeismicResponses(displacement=0.5 * x_u, acceleration=0.5 * a_u, stroke=np.array([0.1, -0.3, 0.2]),
                           tmd_acceleration=np.array([10.0, -20.0, 0.0]))
    return con, unc


def test_seismic_criteria_against_hand_computation():
    con, unc = _runs()
    h = np.array([4.0, 3.0, 3.0])
    m = np.array([2e5, 2e5, 1e5])
    crit = seismic_criteria(con, unc, storey_heights=h, floor_masses=m, tmd_mass=1e4)
    u = crit.uncontrolled
    # drifts of the uncontrolled run: storey 1 x1/4, storey 2 (x2-x1)/3, storey 3 (x3-x2)/3
    #   t0: 0.0025, 0.00667, 0.01;  t1: -0.005, -0.01, -0.00667;  t2: 0, 0.00333, 0
    assert u["peak_drift_ratio"] == pytest.approx(0.01, rel=1e-14)
    assert u["peak_drift_storey"] in (2, 3)  # 0.01 on storey 3 at t0 and storey 2 at t1
    rms = [math.sqrt((0.0025**2 + 0.005**2) / 3), math.sqrt((0.02**2 + 0.03**2 + 0.01**2) / 27),
           math.sqrt((0.03**2 + 0.02**2) / 27)]
    assert u["rms_drift_ratio"] == pytest.approx(max(rms), rel=1e-14) and u["rms_drift_storey"] == 2
    assert u["peak_acceleration"] == 4.0 and u["peak_acceleration_floor"] == 3
    # base shear: uncontrolled (no TMD acceleration) sum m a = [9e5, -1e6, 2.5e5] N -> 1e6;
    # controlled half of it plus the TMD's 1e4 a_d: [4.5e5 + 1e5, -5e5 - 2e5, 1.25e5] -> 7e5
    assert u["peak_base_shear"] == pytest.approx(1e6, rel=1e-14)
    assert crit.controlled["peak_base_shear"] == pytest.approx(7e5, rel=1e-14)
    assert crit.peak_base_shear == pytest.approx(0.7, rel=1e-14)
    # the linear quantities are halved exactly
    for k in ("peak_drift_ratio", "rms_drift_ratio", "peak_acceleration"):
        assert getattr(crit, k) == pytest.approx(0.5, rel=1e-14)
    assert crit.peak_stroke == 0.3
    assert crit.rms_stroke == pytest.approx(math.sqrt((0.01 + 0.09 + 0.04) / 3), rel=1e-14)
    d = crit.to_dict()
    assert d["peak_base_shear"] == crit.peak_base_shear and d["uncontrolled"]["peak_acceleration"] == 4.0
    text = str(crit)
    assert "peak base shear" in text and "0.7000" in text and "TMD stroke" in text
    assert isinstance(crit, SeismicCriteria) and crit.n_steps == 3


def test_seismic_criteria_errors():
    con, unc = _runs()
    h, m = np.ones(3), np.ones(3)
    with pytest.raises(ScenarioError, match=r"storey_heights must have shape \(3,\)"):
        seismic_criteria(con, unc, storey_heights=np.ones(2), floor_masses=m)
    with pytest.raises(ScenarioError, match=r"floor_masses must be positive and finite \(kg\), got -1\.0 at floor 2"):
        seismic_criteria(con, unc, storey_heights=h, floor_masses=[1.0, -1.0, 1.0])
    with pytest.raises(ScenarioError, match=r"controlled: has a TMD stroke but no tmd_acceleration"):
        seismic_criteria(SeismicResponses(displacement=con.displacement, acceleration=con.acceleration,
                                          stroke=con.stroke), unc, storey_heights=h, floor_masses=m, tmd_mass=1.0)
    with pytest.raises(ScenarioError, match=r"acceleration must have the displacement's shape \(3, 3\)"):
        SeismicResponses(displacement=np.zeros((3, 3)), acceleration=np.zeros((3, 2)))
    with pytest.raises(ScenarioError, match=r"displacement must be finite, got nan at step 1, floor 2"):
        SeismicResponses(displacement=[[0, 0], [0, np.nan]], acceleration=np.zeros((2, 2)))
    with pytest.raises(ScenarioError, match=r"uncontrolled peak_drift_ratio is 0\.0: cannot normalise"):
        z = SeismicResponses(displacement=np.zeros((3, 3)), acceleration=np.zeros((3, 3)))
        seismic_criteria(con, z, storey_heights=h, floor_masses=m)


def test_seismic_responses_from_a_plant_response(b76_plant):
    rng = np.random.default_rng(0)
    disc = b76_plant.discretize(DT)
    resp = disc.simulate(1e5 * rng.standard_normal((50, 76)), b76_plant.c_nominal)
    from scenarios.seismic_criteria import seismic_responses_from

    r = seismic_responses_from(resp)
    assert r.displacement.shape == (51, 76) and r.n_floors == 76
    # select() of many outputs and resp[name] of one evaluate the output matrices in a different order;
    # accelerations are sums of terms ~2e6 times the result (docs/architecture.md), so the two agree to
    # ~1e-10 relative, not bit for bit; 1e-8 of each signal's peak still tells one floor from another
    for got, name in ((r.displacement[:, 75], "x_76"), (r.acceleration[:, 74], "a_75"), (r.stroke, "stroke"),
                      (r.tmd_acceleration, "a_tmd")):
        ref = resp[name]
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8 * np.max(np.abs(ref)), err_msg=name)
    with pytest.raises(ScenarioError, match=r"resp must be a structures\.PlantResponse, got dict"):
        seismic_responses_from({})
