"""The along-wind load generator (scenarios/loads/along_wind.py): spectra, line powers, PSD, coherence, loads."""

import math

import numpy as np
import pytest
import scipy.integrate as si
import scipy.signal as ss

from scenarios.errors import ScenarioError
from scenarios.loads.along_wind import (
    AX_POINT,
    AX_TIME,
    WindField,
    WindLoads,
    along_wind_loads,
    benchmark76_loads,
    tributary_heights,
)
from scenarios.loads.spectral import frequency_grid, line_amplitudes, synthesize
from structures import benchmark76

Z6 = np.array([10.0, 50.0, 100.0, 150.0, 200.0, 300.0])  # m
TRIB6 = np.full(6, 4.0)  # m
# A one-hour record of 6 points: 20 Hz sampling, 5 Hz cutoff, lines 1/3600 Hz apart (the default grid).
PERIOD, DT, FCUT = 3600.0, 0.05, 5.0


@pytest.fixture(scope="module", params=["kaimal", "davenport"])
def period_record(request) -> WindLoads:
    wf = WindField(mean_speed=15.0, spectrum=request.param)
    return along_wind_loads(wf, heights=Z6, tributary_heights=TRIB6, duration=PERIOD, dt=DT, rng=7,
                            cutoff_frequency=FCUT)


def _cell_power(wf, z, df, n_cells):
    return np.diff(wf.cumulative_variance(np.arange(n_cells + 1) * df, z), axis=0)


# --------------------------------------------------------------------------- the field's formulas
@pytest.mark.parametrize("spectrum", ["kaimal", "davenport"])
@pytest.mark.parametrize("z", [10.0, 100.0, 306.1])
def test_spectrum_integrates_to_sigma_u(spectrum, z):
    wf = WindField(mean_speed=20.0, spectrum=spectrum)
    g = lambda lf: wf.psd([np.exp(lf)], [z])[0, 0] * np.exp(lf)  # noqa: E731  (df = f dlnf)
    total = si.quad(g, np.log(1e-9), np.log(1e5), limit=400)[0]
    # both spectra integrate to 6 u*^2 = sigma_u^2 analytically; the truncated tails hold < 1e-5
    assert total == pytest.approx(wf.sigma_u**2, rel=1e-4)
    # the closed-form cumulative variance is the integral of the spectrum (quadrature to 1e-8)
    for f in (0.01, 0.3, 5.0):
        part = si.quad(g, np.log(1e-12), np.log(f), limit=400)[0]
        assert wf.cumulative_variance([f], [z])[0, 0] == pytest.approx(part, rel=1e-7)


def test_kaimal_and_davenport_formulas():
    wf = WindField(mean_speed=12.0, reference_height=10.0, profile_exponent=0.2, turbulence_intensity=0.25)
    ustar2 = (0.25 * 12.0) ** 2 / 6.0
    z, f = 40.0, 0.2
    ubar = 12.0 * 4.0**0.2
    x = f * z / ubar
    assert wf.psd([f], [z])[0, 0] == pytest.approx(ustar2 * 200 * x / (1 + 50 * x) ** (5 / 3) / f, rel=1e-13)
    dv = WindField(mean_speed=12.0, spectrum="davenport")
    x = 1200 * f / 12.0
    assert dv.psd([f], [z])[0, 0] == pytest.approx(
        (0.3 * 12) ** 2 / 6 * 4 * x**2 / (1 + x**2) ** (4 / 3) / f, rel=1e-13)
    # two-sided spectrum in rad/s: S(omega) = G(f) / (4 pi), even in omega
    w = 2 * np.pi * f
    assert wf.two_sided_psd([-w, w], [z])[:, 0] == pytest.approx([wf.psd([f], [z])[0, 0] / (4 * np.pi)] * 2)


def test_mean_profile_and_coherence_formulas():
    wf = WindField(mean_speed=10.0, reference_height=10.0, profile_exponent=0.25)
    np.testing.assert_allclose(wf.mean_profile([10.0, 160.0]), [10.0, 20.0], rtol=1e-14)  # 16^0.25 = 2
    gam = wf.coherence([0.1], [10.0, 160.0])[0]
    np.testing.assert_allclose(gam, [[1.0, math.exp(-10 * 0.1 * 150 / 15.0)],
                                     [math.exp(-10 * 0.1 * 150 / 15.0), 1.0]], rtol=1e-14)
    assert wf.sigma_u == pytest.approx(3.0) and wf.friction_velocity == pytest.approx(3.0 / math.sqrt(6))


# --------------------------------------------------------------------------- shapes and bookkeeping
def test_shapes_one_axis_convention():
    wf = WindField(mean_speed=15.0)
    one = along_wind_loads(wf, heights=[100.0], tributary_heights=[4.0], duration=20.0, dt=0.1, rng=0)
    assert one.speed.shape == one.force.shape == (200, 1)  # never squeezed
    assert one.t.shape == (200,) and one.t[1] == pytest.approx(0.1)
    assert AX_TIME == 0 and AX_POINT == 1 and one.n_steps == 200 and one.n_points == 1
    assert one.cutoff_frequency == 5.0  # default min(10 Hz, Nyquist 5 Hz)
    assert one.units["force"] == "N" and one.units["speed"] == "m/s"
    with pytest.raises(ValueError):  # read-only arrays
        one.speed[0, 0] = 0.0


def test_benchmark76_heights_and_tributaries():
    table = benchmark76.floor_table()
    trib = tributary_heights(table["storey_height"])
    assert trib[0] == pytest.approx(0.5 * (10.0 + 4.5)) and trib[-1] == pytest.approx(0.5 * 4.5)
    # every storey is shared by the floors above and below it except half the first (to the ground)
    assert trib.sum() == pytest.approx(306.1 - 5.0, abs=1e-9)
    loads = benchmark76_loads(WindField(mean_speed=15.0), duration=10.0, dt=0.05, rng=1, cutoff_frequency=2.0,
                              frequency_step=0.05)
    assert loads.speed.shape == (200, 76)
    np.testing.assert_array_equal(loads.heights, table["elevation"])
    np.testing.assert_allclose(loads.tributary_heights, trib)


# --------------------------------------------------------------------------- the grid and the line powers
def test_grid_is_tied_to_the_record_length(period_record):
    r = period_record
    n = int(round(PERIOD / DT))
    grid = frequency_grid(n_samples=n, dt=DT, cutoff=FCUT)
    # df = 1 / (n_fft dt) with n_fft >= n the next fast FFT length: at most 1 / T, resolved by the record
    assert r.frequency_step == pytest.approx(grid.df) and r.frequency_step <= 1 / PERIOD
    assert grid.n_fft >= n and grid.n_fft < 1.01 * n  # fast lengths are dense at this size
    assert r.period == pytest.approx(2 / r.frequency_step) and r.period >= 2 * PERIOD
    np.testing.assert_allclose(grid.frequencies, (np.arange(grid.n_lines) + 0.5) * grid.df, rtol=1e-14)
    assert r.cutoff_frequency == pytest.approx(grid.cutoff) and FCUT - grid.df < grid.cutoff <= FCUT


def test_expected_line_powers_are_the_cell_integrals():
    # E[|A_jl|^2] / 2 = P_jl sum_m L_jm^2 = P_jl: the expected variance in every cell is the exact integral;
    # the sample mean over 4000 independent draws of the amplitudes has a relative standard error
    # 1/sqrt(4000) = 0.016 per line (|xi|^2 is exponential), and the sum over 30 lines 0.003: 5 sigma tolerance.
    wf = WindField(mean_speed=15.0)
    df, n_lines = 0.01, 30
    freqs = (np.arange(n_lines) + 0.5) * df
    cell = _cell_power(wf, Z6, df, n_lines)
    draws = 4000  # 4000 independent copies of the 30 lines in one call (lines are drawn independently)
    a = line_amplitudes(np.tile(cell, (draws, 1)), lambda f: wf.coherence(f, Z6), np.tile(freqs, draws),
                        np.random.default_rng(3)).reshape(draws, n_lines, Z6.size)
    power = (np.abs(a) ** 2 / 2).mean(axis=0)
    np.testing.assert_allclose(power.sum(axis=0) / cell.sum(axis=0), 1.0, atol=0.015)
    # cross power: E[Re A_j conj(A_k)] / 2 = sqrt(P_j P_k) gamma_jk(f_l), the discretised target
    cross = (a[:, :, 2] * a[:, :, 3].conj()).real.mean(axis=0).sum() / 2
    target = (np.sqrt(cell[:, 2] * cell[:, 3]) * wf.coherence(freqs, Z6)[:, 2, 3]).sum()
    assert cross == pytest.approx(target, rel=0.05)  # coherence ~0.6 here: standard error ~0.012 relative


def test_lines_in_a_group_share_the_factor_within_the_stated_bound():
    # the along-wind field shares one Cholesky factor over lines within 5 % of a frequency; every line's
    # coherence departs from its own by at most rho / (2 e) = 0.0092 (stated in spectral.line_amplitudes)
    from scenarios.loads.spectral import _group_starts

    wf = WindField(mean_speed=15.0)
    z = benchmark76.floor_table()["elevation"]
    f = (np.arange(9000) + 0.5) / 900.0
    starts = _group_starts(f, 0.05)
    assert 100 < starts.size - 1 < 200  # ~145 factors for 9,000 lines (10 Hz at df = 1/900 Hz)
    worst = 0.0
    for g in range(0, starts.size - 1, 7):
        sl = slice(starts[g], starts[g + 1])
        centre = 0.5 * (f[sl.start] + f[sl.stop - 1])
        assert f[sl.stop - 1] - f[sl.start] <= 0.05 * f[sl.start] + 1e-12
        own = wf.coherence(f[sl][[0, -1]], z)
        shared = wf.coherence([centre], z)
        worst = max(worst, float(np.abs(own - shared).max()))
    assert worst <= 0.05 / (2 * math.e) + 1e-12


# --------------------------------------------------------------------------- PSD and coherence estimates
def test_welch_psd_matches_target_in_bands(period_record):
    r = period_record
    u = r.fluctuation
    nperseg = 2048  # 102.4 s segments, 0.0098 Hz resolution
    f, p = ss.welch(u, fs=1 / DT, nperseg=nperseg, axis=0)
    target = r.field.psd(f[1:], Z6)
    n_seg = (u.shape[0] - nperseg) // (nperseg // 2) + 1  # 69 half-overlapping Hann segments
    for lo, hi in [(0.05, 0.1), (0.1, 0.3), (0.3, 1.0), (1.0, 3.0), (3.0, 4.5)]:
        sel = (f[1:] >= lo) & (f[1:] < hi)
        ratio = p[1:][sel].mean(axis=0) / target[sel].mean(axis=0)
        # Tolerance: for a Gaussian process a Hann/50 %-overlap Welch bin has relative variance ~1.06/K
        # (K segments, Welch 1967); averaging B bins (adjacent Hann bins correlated, ~B/1.5 independent)
        # divides it by B/1.5. 4 standard deviations of that, plus 2 % for leakage at the low band (the
        # Kaimal spectrum falls as f^-5/3 there): 0.2 for the 5-bin band, 0.05-0.1 for the others.
        # (Gaussian random amplitudes: the record scatters as a Gaussian record does.)
        tol = 4 * math.sqrt(1.06 / n_seg / (sel.sum() / 1.5)) + 0.02
        np.testing.assert_allclose(ratio, 1.0, atol=tol, err_msg=f"band {lo}-{hi} Hz")


def test_coherence_matches_target(period_record):
    r = period_record
    u = r.fluctuation
    nperseg = 2048
    n_seg = (u.shape[0] - nperseg) // (nperseg // 2) + 1
    for a, b in [(2, 3), (3, 4)]:  # 100-150 m and 150-200 m
        f, c = ss.coherence(u[:, a], u[:, b], fs=1 / DT, nperseg=nperseg)
        for f0 in (0.02, 0.05, 0.1):
            sel = np.abs(f - f0) <= 0.011  # 3 bins
            g2 = r.field.coherence(f[sel], Z6)[:, a, b] ** 2
            est = c[sel].mean()
            # Magnitude-squared coherence estimate: bias ~(1 - g2)^2 / K and standard deviation
            # ~sqrt(2 g2) (1 - g2) / sqrt(K) per bin (Carter, Knapp & Nuttall 1973), K ~ n_seg / 1.06;
            # 4 standard deviations of one bin (the 3-bin average is tighter) plus the bias:
            # 0.03-0.1 here; measured deviations at most 0.03.
            k = n_seg / 1.06
            tol = 4 * math.sqrt(2 * g2.mean()) * (1 - g2.mean()) / math.sqrt(k) + (1 - g2.mean()) ** 2 / k + 0.01
            assert abs(est - g2.mean()) < tol, (a, b, f0, est, g2.mean())


# --------------------------------------------------------------------------- the synthesis itself
def test_fft_synthesis_equals_the_direct_sum_of_harmonics():
    wf = WindField(mean_speed=15.0)
    z = np.array([20.0, 60.0, 120.0])
    fcut, dt, dur, seed = 2.0, 0.05, 30.0, 11
    r = along_wind_loads(wf, heights=z, tributary_heights=[4.0] * 3, duration=dur, dt=dt, rng=seed,
                         cutoff_frequency=fcut)
    grid = frequency_grid(n_samples=r.n_steps, dt=dt, cutoff=fcut)
    cell = _cell_power(wf, z, grid.df, grid.n_lines)
    # the generator's only draw: xi (2, N, n); one Cholesky factor per line here (group_width 0): the
    # along-wind field shares factors over groups of lines, so its record differs in that only
    amp = line_amplitudes(cell, lambda f: wf.coherence(f, z), grid.frequencies, np.random.default_rng(seed))
    xi = np.random.default_rng(seed).standard_normal((2, grid.n_lines, z.size))
    xi = (xi[0] + 1j * xi[1]) / math.sqrt(2)
    L = np.linalg.cholesky(wf.coherence(grid.frequencies, z))
    np.testing.assert_allclose(amp, np.sqrt(2 * cell) * np.einsum("ljm,lm->lj", L, xi), rtol=1e-13)
    t = r.t
    direct = np.zeros((t.size, z.size))
    for l, f_l in enumerate(grid.frequencies):  # u_j = Re sum_l A_jl exp(2 pi i f_l t)
        direct += (amp[l][None, :] * np.exp(2j * np.pi * f_l * t)[:, None]).real
    # one FFT of length n_fft in double precision: round-off of order 1e-14 of the signal
    np.testing.assert_allclose(synthesize(amp, grid, t.size), direct, rtol=0, atol=1e-11 * wf.sigma_u)
    # and the record is that field with the factors shared over groups of lines: close, not equal
    diff = np.abs(r.fluctuation - direct).max()
    assert 0 < diff < 0.1 * np.abs(direct).max()


def test_reproducible_with_seed_and_generator():
    wf = WindField(mean_speed=15.0)
    kw = dict(heights=Z6, tributary_heights=TRIB6, duration=60.0, dt=0.1)
    a = along_wind_loads(wf, rng=5, **kw)
    b = along_wind_loads(wf, rng=np.random.default_rng(5), **kw)
    c = along_wind_loads(wf, rng=6, **kw)
    np.testing.assert_array_equal(a.speed, b.speed)
    np.testing.assert_array_equal(a.force, b.force)
    assert np.abs(a.speed - c.speed).max() > 0.1 * wf.sigma_u
    # a Generator is advanced, so two draws from it differ
    g = np.random.default_rng(5)
    assert not np.array_equal(along_wind_loads(wf, rng=g, **kw).speed, along_wind_loads(wf, rng=g, **kw).speed)


def test_forces_follow_the_drag_formula():
    wf = WindField(mean_speed=15.0, air_density=1.2, drag_coefficient=1.25, width=40.0)
    kw = dict(heights=Z6, tributary_heights=[3.0, 4.0, 4.0, 4.0, 5.0, 2.0], duration=60.0, dt=0.1, rng=3)
    r = along_wind_loads(wf, **kw)
    k = 0.5 * 1.2 * 1.25 * 40.0 * np.array(kw["tributary_heights"])
    np.testing.assert_allclose(r.force, k * r.speed * np.abs(r.speed), rtol=1e-13)
    np.testing.assert_allclose(r.mean_force, k * wf.mean_profile(Z6) ** 2, rtol=1e-13)
    lin = along_wind_loads(wf, linearised=True, **kw)
    np.testing.assert_array_equal(lin.speed, r.speed)  # the same field
    ubar = wf.mean_profile(Z6)
    np.testing.assert_allclose(lin.force, k * (ubar**2 + 2 * ubar * lin.fluctuation), rtol=1e-13)
    assert lin.linearised and not r.linearised
    # the quadratic drag differs from the linearised one by k u^2 >= 0
    np.testing.assert_allclose(r.force - lin.force, k * r.fluctuation**2, rtol=1e-9, atol=1e-6)


def test_benchmark_field_generates_at_full_length():
    # 900 s at 0.01 s on the 76 floors: the field of a whole training run (its generation time is a figure in
    # docs/decisions.md, not a claim of the suite)
    loads = benchmark76_loads(WindField(mean_speed=15.0), duration=900.0, dt=0.01, rng=0)
    assert loads.speed.shape == (90_000, 76) and np.all(np.isfinite(loads.speed))


# --------------------------------------------------------------------------- bad inputs
_OK = dict(heights=Z6, tributary_heights=TRIB6, duration=60.0, dt=0.1, rng=0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(mean_speed=-3.0), r"WindField.mean_speed: expected a finite number in \(0, inf\) m/s, received -3.0"),
    (dict(mean_speed=float("nan")), r"WindField.mean_speed: .* received nan"),
    (dict(mean_speed=True), r"WindField.mean_speed: .* received True"),
    (dict(mean_speed=15.0, spectrum="vonkarman"),
     r"WindField.spectrum: expected one of \('kaimal', 'davenport'\), received 'vonkarman'"),
    (dict(mean_speed=15.0, profile_exponent=1.5), r"WindField.profile_exponent: expected .*\[0, 1\).*received 1.5"),
    (dict(mean_speed=15.0, turbulence_intensity=0.0), r"WindField.turbulence_intensity: .* received 0.0"),
    (dict(mean_speed=15.0, reference_height=float("inf")), r"WindField.reference_height: .* received inf"),
    (dict(mean_speed=15.0, coherence_decay=-10.0), r"WindField.coherence_decay: .* received -10.0"),
    (dict(mean_speed=15.0, air_density="1.2"), r"WindField.air_density: .* received '1.2'"),
    (dict(mean_speed=15.0, drag_coefficient=0.0), r"WindField.drag_coefficient"),
    (dict(mean_speed=15.0, width=-42.0), r"WindField.width: .* m, received -42.0"),
], ids=lambda v: str(v)[:40])
def test_bad_field(kwargs, match):
    with pytest.raises(ScenarioError, match=match):
        WindField(**kwargs)


@pytest.mark.parametrize("change, match", [
    (dict(dt=0.0), r"dt: expected a finite number in \(0, inf\) s, received 0.0"),
    (dict(dt=-0.1), r"dt: .* received -0.1"),
    (dict(dt=float("nan")), r"dt: .* received nan"),
    (dict(duration=0.5), r"duration: expected at least 10 time steps \(1 s at dt = 0.1 s\), received 0.5 s"),
    (dict(duration=-1.0), r"duration: .* received -1.0"),
    (dict(tributary_heights=TRIB6[:5]), r"tributary_heights: expected length 6 \(one per height\), received length 5"),
    (dict(heights=[10.0, float("nan")], tributary_heights=[1.0, 1.0]),
     r"heights: expected finite positive values \(m\), received nan at index 1"),
    (dict(heights=[10.0, -5.0], tributary_heights=[1.0, 1.0]), r"heights: .* received -5.0 at index 1"),
    (dict(heights=[[10.0, 20.0]], tributary_heights=[1.0, 1.0]), r"heights: expected a non-empty 1-D array"),
    (dict(heights=[10.0, 10.0], tributary_heights=[1.0, 1.0]), r"heights: expected distinct heights"),
    (dict(cutoff_frequency=6.0), r"cutoff_frequency: expected at most the Nyquist frequency .* = 5 Hz, received 6.0"),
    (dict(frequency_step=0.2), r"frequency_step: expected at most 1 / record length = 0.0166667 Hz .* received 0.2"),
    (dict(frequency_step=0.0), r"frequency_step: expected a finite number in \(0, inf\) Hz, received 0.0"),
    (dict(rng=1.5), r"rng: expected a numpy.random.Generator or a non-negative int seed, received 1.5"),
    (dict(rng=None), r"rng: .* received None"),
    (dict(linearised="yes"), r"linearised: expected a bool, received 'yes'"),
], ids=lambda v: str(v)[:40])
def test_bad_generator_input(change, match):
    with pytest.raises(ScenarioError, match=match):
        along_wind_loads(WindField(mean_speed=15.0), **{**_OK, **change})


def test_field_must_be_a_windfield():
    with pytest.raises(ScenarioError, match=r"field: expected a WindField, received dict"):
        along_wind_loads({"mean_speed": 15.0}, **_OK)
    assert issubclass(ScenarioError, ValueError)
