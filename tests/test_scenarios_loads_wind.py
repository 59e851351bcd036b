"""The wind load kinds (scenarios/loads/along_wind.py, across_wind.py): PSD, per-record coherence, seeds, keys."""

import math

import numpy as np
import pytest
import scipy.integrate as si
import scipy.signal as ss

from scenarios.errors import ScenarioError
from scenarios.loads.across_wind import AcrossWind
from scenarios.loads.along_wind import AlongWind, WindField, along_wind_loads, tributary_heights
from scenarios.loads.base import LOAD_KINDS, BuildingGeometry, LoadRecord, parse_load
from structures import benchmark76

BLDG = BuildingGeometry.benchmark76()
Z = BLDG.elevations  # m, floor 1 first
TRIB = tributary_heights(BLDG.storey_heights)  # m
PAIRS = ((75, 76), (70, 76), (1, 76))  # floor numbers


def _welch_bands(x, dt, nperseg, bands):
    """Welch PSD of the columns of x and the bin masks of the bands."""
    f, p = ss.welch(x, fs=1 / dt, nperseg=nperseg, axis=0)
    return f, p, [(f >= lo) & (f < hi) for lo, hi in bands]


# --------------------------------------------------------------------------- registry and the model
def test_both_kinds_are_registered_and_parse():
    assert LOAD_KINDS["along_wind"] is AlongWind and LOAD_KINDS["across_wind"] is AcrossWind
    a = parse_load({"kind": "along_wind", "mean_speed": 15.0, "include_mean": True})
    assert isinstance(a, AlongWind) and a.include_mean and a.field == WindField(mean_speed=15.0)
    assert set(AlongWind.keys) == {f for f in WindField.__dataclass_fields__} | {"include_mean"}
    c = parse_load({"kind": "across_wind", "mean_speed": 20.0, "strouhal": 0.12})
    assert c == AcrossWind(mean_speed=20.0, strouhal=0.12)
    assert "across_wind" in c.describe() and "along_wind" in a.describe()


def test_shipped_across_wind_speed_puts_the_shedding_peak_at_094_f1():
    k = AcrossWind()
    f1 = benchmark76.building().frequencies_hz(1)[0]  # 0.160 Hz
    u_h = 26.8 * (306.1 / 10.0) ** 0.25  # the power law at the roof, m/s
    assert k.top_speed(BLDG) == pytest.approx(u_h, rel=1e-12)
    assert k.shedding_frequency(BLDG) == pytest.approx(0.10 * u_h / 42.0, rel=1e-12)  # St U_H / B
    assert k.shedding_frequency(BLDG) / f1 == pytest.approx(0.94, abs=0.005)
    # a sweep of the speed moves the peak through f1 (below, at, above): f_s is proportional to U
    assert AcrossWind(mean_speed=26.8 / 0.94).shedding_frequency(BLDG) == pytest.approx(f1, rel=2e-3)


def test_lift_spectrum_formula_and_its_integral():
    k = AcrossWind(bandwidth=0.5)  # wide enough that the normaliser (1 + erf(2)) / 2 = 0.998 matters
    fs = k.shedding_frequency(BLDG)
    f = np.array([0.5 * fs, fs, 1.3 * fs])
    c = 0.5 * (1 + math.erf(2.0))
    expected = 0.12**2 / (math.sqrt(math.pi) * 0.5 * fs * c) * np.exp(-(((1 - f / fs) / 0.5) ** 2))
    np.testing.assert_allclose(k.lift_psd(f, BLDG), expected, rtol=1e-13)
    total = si.quad(lambda x: k.lift_psd([x], BLDG)[0], 0.0, 20 * fs, limit=200)[0]
    assert total == pytest.approx(0.12**2, rel=1e-9)  # quadrature of a smooth Gaussian: 1e-9
    for x in (0.3 * fs, fs, 2 * fs):  # the closed-form cumulative variance is the integral
        part = si.quad(lambda y: k.lift_psd([y], BLDG)[0], 0.0, x, limit=200)[0]
        assert k.lift_cumulative([x], BLDG)[0] == pytest.approx(part, rel=1e-9)
    # forces: sigma_F = rho Ubar^2 B h sigma_CL / 2; coherence exp(-|dz| / L)
    sig = k.rms_force(BLDG)
    np.testing.assert_allclose(sig, 0.5 * 1.225 * k.mean_profile(Z) ** 2 * 42.0 * TRIB * 0.12, rtol=1e-13)
    np.testing.assert_allclose(k.psd([fs], BLDG)[0], sig**2 * k.lift_psd([fs], BLDG)[0] / 0.12**2, rtol=1e-13)
    assert k.coherence([10.0, 110.0])[0, 1] == pytest.approx(math.exp(-1.0), rel=1e-14)


# --------------------------------------------------------------------------- PSD over a long draw
def test_along_wind_psd_matches_the_target_within_10_percent_in_every_band_to_1_hz():
    # 20 h at 0.25 s of the field at floors 1, 38, 76 (the same joint law as those floors of the 76-floor
    # field: Gaussian amplitudes). A band of width W of a record of length T carries ~W T independent
    # spectral samples, each exponential (relative std 1), so the band mean has a relative standard
    # deviation 1 / sqrt(W T): 1.9 % for the narrowest band here (0.04 Hz x 72,000 s), so 10 % is > 5
    # standard deviations; the bands start at 0.01 Hz, 5 Welch bins (0.002 Hz) from 0, where the Hann
    # window's smoothing of the f^-5/3 slope is below 1 % (measured: all bands within 3 %).
    wf = WindField(mean_speed=15.0)
    floors = [0, 37, 75]
    dt, T = 0.25, 72_000.0
    r = along_wind_loads(wf, heights=Z[floors], tributary_heights=TRIB[floors], duration=T, dt=dt, rng=21,
                         cutoff_frequency=2.0)
    bands = [(0.01, 0.05), (0.05, 0.1), (0.1, 0.2), (0.2, 0.5), (0.5, 1.0)]
    f, p, masks = _welch_bands(r.fluctuation, dt, 2048, bands)
    target = wf.psd(np.maximum(f, 1e-9), Z[floors])
    for (lo, hi), sel in zip(bands, masks, strict=True):
        ratio = p[sel].mean(axis=0) / target[sel].mean(axis=0)
        np.testing.assert_allclose(ratio, 1.0, atol=0.10, err_msg=f"band {lo}-{hi} Hz")


def test_across_wind_psd_matches_the_target_within_10_percent_in_every_band_to_1_hz():
    # 80 h at 0.5 s (Nyquist 1 Hz) of the shipped across-wind load on three floors of the benchmark's
    # elevations (a floor's law does not depend on which other floors are simulated: Gaussian amplitudes).
    # Where the target holds power (6 bands of 0.03 Hz around f_s = 0.150 Hz, each >= 0.2 % of the
    # variance) the band mean is compared with the target: relative std 1 / sqrt(0.03 Hz x 288,000 s) =
    # 1.1 %, so 10 % is 9 std (with a 20 h draw it was only 4.6 std and the worst of 18 band ratios reached
    # 9 % on one of 3 seeds). Elsewhere up to 1 Hz the target holds < 1e-4 of the variance (the Gaussian
    # lift spectrum's tails) and a relative comparison means nothing: there the band's power must be
    # < 1e-3 of the total.
    k = AcrossWind()
    floors = [0, 37, 75]
    three = BuildingGeometry(elevations=Z[floors], storey_heights=BLDG.storey_heights[floors])
    dt, T = 0.5, 288_000.0
    x = k.generate(three, duration=T, dt=dt, rng=5).force
    assert k.shedding_frequency(three) == k.shedding_frequency(BLDG)  # same top, same width
    edges = np.arange(0.06, 0.2401, 0.03)
    bands = list(zip(edges[:-1], edges[1:], strict=True))
    f, p, masks = _welch_bands(x, dt, 1024, bands + [(0.0, 0.06), (0.24, 0.5), (0.5, 1.0)])
    target = k.psd(f, three)
    total = k.rms_force(three) ** 2
    df = f[1] - f[0]
    for (lo, hi), sel in zip(bands, masks[: len(bands)], strict=True):
        assert np.all(target[sel].sum(axis=0) * df > 2e-3 * total)  # a band with power
        ratio = p[sel].mean(axis=0) / target[sel].mean(axis=0)
        np.testing.assert_allclose(ratio, 1.0, atol=0.10, err_msg=f"band {lo:.2f}-{hi:.2f} Hz")
    for sel in masks[len(bands):]:
        assert np.all(target[sel].sum(axis=0) * df < 1e-4 * total)
        assert np.all(p[sel].sum(axis=0) * df < 1e-3 * total)
    # the record's variance is sigma_F^2: relative std 1 / sqrt(B_eq T) = 0.7 %, with the Gaussian
    # spectrum's equivalent bandwidth B_eq = sigma^4 / int G^2 = sqrt(2 pi) beta f_s = 0.075 Hz: 4 std
    np.testing.assert_allclose(x.var(axis=0) / total, 1.0, atol=0.03)


# --------------------------------------------------------------------------- per-record coherence
# Records of 900 s (the longest scenario) at 0.1 s; Welch with 1024-sample (102.4 s) Hann segments at 50 %
# overlap: K = 16 segments, 0.0098 Hz bins. For K independent segments the magnitude-squared coherence
# estimate has E[gamma_hat^2] ~ gamma^2 + (1 - gamma^2)^2 / K to first order (Carter, Knapp & Nuttall,
# IEEE Trans. Audio Electroacoust. 21 (1973) 337; 1 / K at zero coherence); the overlapping Hann segments
# are worth K_eff = K / (1 + 2 c^2 (K - 1) / K) independent ones, c = 1/6 the correlation of Hann windows
# offset by half their length (Welch 1967), K_eff = 15.2. Averaged over 16 seeds (the issue asks for at
# least 8; with 8 the standard deviation of the band mean is up to 0.028 in the lowest band, so 0.05 would
# be < 2 std) the band means scatter by at most 0.013 (measured over 32 seeds: 0.009 / sqrt(16 / 32)),
# so 0.05 is > 3.5 standard deviations. Shorter segments (512) would bias the lowest bin upwards by
# 0.05 (the spectral window averages the coherence over 0.04 Hz where it falls fast).
COH_DT, COH_T, COH_NPERSEG, COH_SEEDS = 0.1, 900.0, 1024, 16


def _k_eff(n_samples):
    k = (n_samples - COH_NPERSEG) // (COH_NPERSEG // 2) + 1
    return k / (1 + 2 * (1 / 6) ** 2 * (k - 1) / k)


def _mean_msc(records):
    out = {}
    for i, j in PAIRS:
        cs = [ss.coherence(x[:, i - 1], x[:, j - 1], fs=1 / COH_DT, nperseg=COH_NPERSEG) for x in records]
        out[(i, j)] = np.mean([c for _, c in cs], axis=0)
    return cs[0][0], out


def _check_coherence(freq, msc, target, k_eff, bands):
    for (i, j), est in msc.items():
        g2 = target(freq, i, j)
        expected = g2 + (1 - g2) ** 2 / k_eff
        for lo, hi in bands:
            sel = (freq >= lo) & (freq < hi)
            assert abs(est[sel].mean() - expected[sel].mean()) < 0.05, (i, j, lo, hi, est[sel].mean(),
                                                                      expected[sel].mean())


def test_along_wind_per_record_coherence_is_the_target_plus_the_estimator_bias():
    wf = WindField(mean_speed=15.0)
    recs = [along_wind_loads(wf, heights=Z, tributary_heights=TRIB, duration=COH_T, dt=COH_DT, rng=100 + s,
                             cutoff_frequency=2.5).fluctuation for s in range(COH_SEEDS)]
    freq, msc = _mean_msc(recs)

    def target(f, i, j):
        return wf.coherence(np.maximum(f, 1e-9), Z[[i - 1, j - 1]])[:, 0, 1] ** 2

    bands = [(0.02, 0.1), (0.1, 0.2), (0.2, 0.5), (0.5, 1.0), (1.0, 2.0)]
    _check_coherence(freq, msc, target, _k_eff(recs[0].shape[0]), bands)
    # the old generator's failure: floors 1-76 at 0.5 Hz 0.25 per record (target 0, bias 0.066 here)
    sel = (freq >= 0.4) & (freq < 0.6)
    assert msc[(1, 76)][sel].mean() < 0.1


def test_across_wind_per_record_coherence_is_the_target_plus_the_estimator_bias():
    # The lift force has power only about f_s (0.09-0.21 Hz holds 95 % of it, f_s (1 +- 2 beta)); outside
    # that band the records carry only leakage and round-off, whose coherence says nothing about the model,
    # so the coherence (exp(-|dz| / L), independent of frequency) is checked from 0.09 to 0.21 Hz.
    k = AcrossWind()
    recs = [k.generate(BLDG, duration=COH_T, dt=COH_DT, rng=200 + s).force for s in range(COH_SEEDS)]
    freq, msc = _mean_msc(recs)

    def target(f, i, j):
        return np.full(f.shape, k.coherence(Z[[i - 1, j - 1]])[0, 1] ** 2)

    _check_coherence(freq, msc, target, _k_eff(recs[0].shape[0]), [(0.09, 0.15), (0.15, 0.21)])


# --------------------------------------------------------------------------- records, seeds and keys
@pytest.mark.parametrize("kind", [AlongWind(field=WindField(mean_speed=15.0)), AcrossWind()],
                         ids=["along", "across"])
def test_same_seed_same_record_other_seed_other_record(kind):
    a = kind.generate(BLDG, duration=60.0, dt=0.1, rng=3)
    b = kind.generate(BLDG, duration=60.0, dt=0.1, rng=np.random.default_rng(3))
    c = kind.generate(BLDG, duration=60.0, dt=0.1, rng=4)
    assert isinstance(a, LoadRecord) and a.kind == kind.name and a.force.shape == (601, 76)  # round(T/dt)+1
    np.testing.assert_array_equal(a.force, b.force)
    scale = a.force.std()
    assert np.abs(a.force - c.force).max() > 0.5 * scale
    assert not a.force.flags.writeable


def test_along_wind_record_mean_force_and_width():
    kind = AlongWind(field=WindField(mean_speed=15.0))
    fluct = kind.generate(BLDG, duration=30.0, dt=0.1, rng=1)
    full = AlongWind(field=WindField(mean_speed=15.0), include_mean=True).generate(BLDG, duration=30.0, dt=0.1,
                                                                                   rng=1)
    k = 0.5 * 1.225 * 1.3 * 42.0 * TRIB
    np.testing.assert_allclose(fluct.mean_force, k * WindField(mean_speed=15.0).mean_profile(Z) ** 2, rtol=1e-13)
    np.testing.assert_allclose(full.force, fluct.force + fluct.mean_force, rtol=1e-12, atol=1e-6)
    # the drag acts on the building's width unless the scenario gives one
    narrow = BuildingGeometry(elevations=Z, storey_heights=BLDG.storey_heights, width=21.0)
    half = kind.generate(narrow, duration=30.0, dt=0.1, rng=1)
    np.testing.assert_allclose(half.force, 0.5 * fluct.force, rtol=1e-12)
    own = parse_load({"kind": "along_wind", "mean_speed": 15.0, "width": 42.0})
    np.testing.assert_allclose(own.generate(narrow, duration=30.0, dt=0.1, rng=1).force, fluct.force, rtol=1e-12)
    assert fluct.info["top_mean_speed_m_s"] == pytest.approx(15.0 * 30.61**0.25, rel=1e-12)


@pytest.mark.parametrize("table, match", [
    ({"kind": "across_wind", "mean_speed": -1.0},
     r"load.mean_speed: expected a finite number in \(0, inf\) m/s, received -1.0"),
    ({"kind": "across_wind", "strouhal": 1.5}, r"load.strouhal: expected a finite number in \(0, 1\), received 1.5"),
    ({"kind": "across_wind", "bandwidth": 0.0}, r"load.bandwidth: expected .*\(0, inf\).*received 0.0"),
    ({"kind": "across_wind", "lift_coefficient": "0.1"}, r"load.lift_coefficient: .* received '0.1'"),
    ({"kind": "across_wind", "coherence_length": float("nan")}, r"load.coherence_length: .* m, received nan"),
    ({"kind": "across_wind", "air_density": True}, r"load.air_density: .* kg/m\^3, received True"),
    ({"kind": "across_wind", "profile_exponent": 1.0}, r"load.profile_exponent: expected .*\[0, 1\).*received 1.0"),
    ({"kind": "across_wind", "mean_sped": 20.0}, r"load.mean_sped: unknown key \(did you mean 'mean_speed'\?\)"),
    ({"kind": "along_wind"}, r"load.mean_speed: required"),
    ({"kind": "along_wind", "mean_speed": 0.0}, r"load.mean_speed: expected a finite number in \(0, inf\) m/s, "
                                               r"received 0.0"),
    ({"kind": "along_wind", "mean_speed": 15.0, "spectrum": "vonkarman"},
     r"load.spectrum: expected one of kaimal, davenport, received 'vonkarman'"),
    ({"kind": "along_wind", "mean_speed": 15.0, "include_mean": "yes"},
     r"load.include_mean: expected true or false, received 'yes'"),
    ({"kind": "along_wind", "mean_speed": 15.0, "turbulence_intensity": 1.5},
     r"load.turbulence_intensity: expected a finite number in \(0, 1\), received 1.5"),
    ({"kind": "along_wind", "mean_speed": 15.0, "drag": 1.3}, r"load.drag: unknown key"),
], ids=lambda v: str(v)[:50])
def test_bad_keys_name_the_key_expected_and_received(table, match):
    with pytest.raises(ScenarioError, match=match):
        parse_load(table)


def test_bad_generation_arguments():
    k = AcrossWind(cutoff_frequency=2.0)
    with pytest.raises(ScenarioError, match=r"load.cutoff_frequency: expected at most the Nyquist frequency "
                                            r"1/\(2 dt\) = 1 Hz, received 2.0 Hz"):
        k.generate(BLDG, duration=60.0, dt=0.5, rng=0)
    with pytest.raises(ScenarioError, match=r"dt: expected a finite number in \(0, inf\) s, received -0.1"):
        AcrossWind().generate(BLDG, duration=60.0, dt=-0.1, rng=0)
    with pytest.raises(ScenarioError, match=r"rng: expected a numpy.random.Generator or a non-negative int seed"):
        AcrossWind().generate(BLDG, duration=60.0, dt=0.1, rng="seed")
    with pytest.raises(ScenarioError, match=r"AcrossWind.bandwidth: .* received -0.2"):
        AcrossWind(bandwidth=-0.2)
