"""White noise at the floors (the paper's forcing): level, flat spectrum, independence, band limit, keys."""

import math

import numpy as np
import pytest
import scipy.signal

from scenarios.errors import ScenarioError
from scenarios.loads.base import BuildingGeometry, parse_load
from scenarios.loads.white_noise import WhiteNoise

DT = 0.01  # s, the scenario step
DURATION = 900.0  # s: 90001 samples per floor


@pytest.fixture(scope="module")
def b76():
    return BuildingGeometry.benchmark76()


@pytest.fixture(scope="module")
def record(b76):
    sigma = np.linspace(1e4, 3e4, 76)  # N/sqrt(Hz), a different level on every floor
    load = WhiteNoise(intensity=tuple(sigma))
    return sigma, load.generate(b76, duration=DURATION, dt=DT, rng=7)


def test_per_floor_variance_within_3_percent(record):
    sigma, rec = record
    assert rec.force.shape == (90001, 76)
    # std at the step sigma / sqrt(dt) = sqrt(G0 / (2 dt)), G0 = 2 sigma^2 one-sided
    var = np.mean(rec.force**2, axis=0)
    # The sample variance of N = 90001 independent normals has relative std sqrt(2 / N) = 0.47 %; 3 % is
    # 6.4 of those, so none of the 76 floors should come near it unless the level is wrong.
    np.testing.assert_allclose(var / (sigma**2 / DT), 1.0, atol=0.03)
    assert rec.info["one_sided_psd_n2_per_hz"] == pytest.approx((2 * sigma**2).tolist())


def test_psd_is_flat_at_the_one_sided_level(record):
    sigma, rec = record
    f, G = scipy.signal.welch(rec.force, fs=1 / DT, nperseg=1024, axis=0, detrend=False)
    G = G / (2 * sigma**2)  # each floor over its one-sided level G0 = 2 sigma^2: 1 everywhere
    mean_over_floors = G.mean(axis=1)
    # 5-Hz bands (51 bins of 0.098 Hz) over the 76 independent floors, excluding the half-weighted DC and
    # Nyquist bins: each band average has B T x 76 = 5 x 900 x 76 = 3.4e5 degrees of freedom, relative
    # std about 0.3 %; 3 % is 10 of those and still catches a level off by the factor 2 of a one- vs
    # two-sided mix-up or any colouring.
    inner = (f > 0) & (f < 50.0)
    for lo in range(0, 50, 5):
        band = inner & (f >= lo) & (f < lo + 5)
        assert mean_over_floors[band].mean() == pytest.approx(1.0, abs=0.03), f"band {lo}-{lo + 5} Hz"


def test_floors_are_independent(record):
    _, rec = record
    z = rec.force / rec.force.std(axis=0)
    corr = z.T @ z / z.shape[0]
    off = corr[~np.eye(76, dtype=bool)]
    # independent floors: correlation estimates have std 1/sqrt(N) = 0.0033; 0.025 is 7.5 of those
    assert np.max(np.abs(off)) < 0.025
    # and white in time: lag-1 autocorrelation of each floor
    lag1 = np.mean(z[1:] * z[:-1], axis=0)
    assert np.max(np.abs(lag1)) < 0.025


def test_std_key_is_the_std_at_the_step(b76):
    rec = WhiteNoise(std=2e5).generate(b76, duration=300.0, dt=0.02, rng=1)
    # 15001 samples: the sample std has relative std 1 / sqrt(2 N) = 0.58 %; 5 % is 8.6 of those
    np.testing.assert_allclose(rec.force.std(axis=0) / 2e5, 1.0, atol=0.05)
    # and the intensity it stands for: sigma = std sqrt(dt)
    assert rec.info["intensity_n_per_sqrt_hz"][0] == pytest.approx(2e5 * math.sqrt(0.02), rel=1e-12)


def test_band_limit_keeps_the_level_below_the_cutoff(b76):
    sigma, fc = 1e4, 5.0
    rec = WhiteNoise(intensity=sigma, cutoff=fc).generate(b76, duration=600.0, dt=DT, rng=3)
    var = np.mean(rec.force**2, axis=0)
    # variance G0 fc = 2 sigma^2 fc; 60001 samples of a process with 2 fc T = 6000 degrees of freedom:
    # relative std 1.8 % per floor, 1 % bound on the floor average (0.2 % std) and 8 % per floor
    assert var.mean() / (2 * sigma**2 * fc) == pytest.approx(1.0, abs=0.01)
    np.testing.assert_allclose(var / (2 * sigma**2 * fc), 1.0, atol=0.08)
    f, G = scipy.signal.welch(rec.force, fs=1 / DT, nperseg=1024, axis=0, detrend=False)
    G = G.mean(axis=1) / (2 * sigma**2)
    # in band (away from the Hann window's 2-bin edge): flat within 3 % (as in the flat-PSD test, with
    # 76 x 600 x 4 dof); well above the cutoff only window leakage, below 1e-3 of the level
    assert G[(f > 0.2) & (f < fc - 0.3)].mean() == pytest.approx(1.0, abs=0.03)
    assert np.max(G[f > fc + 1.0]) < 1e-3


def test_same_seed_same_record_other_seed_other(b76):
    load = WhiteNoise(intensity=1e4)
    a = load.generate(b76, duration=10.0, dt=DT, rng=5).force
    b = load.generate(b76, duration=10.0, dt=DT, rng=np.random.default_rng(5)).force
    c = load.generate(b76, duration=10.0, dt=DT, rng=6).force
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert a.shape == (1001, 76)


def test_scenario_table(b76):
    load = parse_load({"kind": "white_noise", "intensity": [1e4] * 76, "cutoff": 20.0})
    assert isinstance(load, WhiteNoise) and load.cutoff == 20.0 and len(load.intensity) == 76
    assert "white noise" in load.describe()
    rec = load.generate(b76, duration=1.0, dt=DT, rng=0)
    assert rec.kind == "white_noise" and not rec.is_seismic and rec.force.shape == (101, 76)


@pytest.mark.parametrize(
    "table, match",
    [
        ({}, r"load: one of intensity, std is required"),
        ({"intensity": 1e4, "std": 1e5}, r"load: give one of intensity, std, got intensity, std"),
        ({"intensity": -1.0}, r"load\.intensity: expected a finite number > 0 N/sqrt\(Hz\), got -1\.0"),
        ({"intensity": [1e4, "x"]}, r"load\.intensity\[1\]: expected a finite number > 0"),
        ({"intensity": []}, r"load\.intensity: expected a number or a non-empty list"),
        ({"std": 1e5, "cutoff": 0}, r"load\.cutoff: expected a finite number > 0 Hz, got 0"),
        ({"std": 1e5, "cuttoff": 1.0}, r"load\.cuttoff: unknown key \(did you mean 'cutoff'\?\)"),
    ],
)
def test_bad_tables(table, match):
    with pytest.raises(ScenarioError, match=match):
        parse_load({"kind": "white_noise", **table})


def test_bad_generation_arguments(b76):
    with pytest.raises(ScenarioError, match=r"load\.intensity: expected one value or 76 \(one per floor\), got 3"):
        WhiteNoise(intensity=(1.0, 2.0, 3.0)).generate(b76, duration=1.0, dt=DT, rng=0)
    with pytest.raises(ScenarioError, match=r"load\.cutoff: expected a band limit below the Nyquist frequency 50 Hz"):
        WhiteNoise(intensity=1.0, cutoff=60.0).generate(b76, duration=1.0, dt=DT, rng=0)
    with pytest.raises(ScenarioError, match=r"rng: expected a numpy.random.Generator"):
        WhiteNoise(intensity=1.0).generate(b76, duration=1.0, dt=DT, rng="seed")
