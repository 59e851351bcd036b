"""The noise-aware parts of the identifier: the spectral likelihood of the diffusion and its Cramer-Rao limit, the
window rows' corrected Gram matrix, the kink penalty, and what IdentifiedSDE says when the data cannot resolve
a diffusion."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.fft import dst

from masmpc import IdentificationError, IdentifiedSDE, Library, identify_sde
from masmpc._rows import RegressionRows
from masmpc.kramers_moyal import spectral_diffusion

DT = 1e-3


def _residuals(gamma, s, n_paths, n, rng):
    """One-step residuals of Brownian increments (variance rate gamma) under white noise of std s, (P, n, m)."""
    gamma, s = np.asarray(gamma, dtype=float), np.asarray(s, dtype=float)
    w = rng.standard_normal((n_paths, n, gamma.size)) * np.sqrt(gamma * DT)
    e = rng.standard_normal((n_paths, n + 1, gamma.size)) * s
    return w + e[:, 1:] - e[:, :-1]


def test_the_sine_transform_diagonalises_the_residual_covariance():
    # the estimator rests on this: Cov(d) = Gamma dt I + s^2 D, D = tridiag(-1, 2, -1), is diagonal in the
    # orthonormal type-I DST with eigenvalues Gamma dt + s^2 (2 - 2 cos(pi j / (n + 1)))
    n, g, s2 = 12, 3.0, 0.2
    D = 2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
    C = g * DT * np.eye(n) + s2 * D
    S = dst(np.eye(n), type=1, norm="ortho", axis=0)
    lam = 2 - 2 * np.cos(np.pi * np.arange(1, n + 1) / (n + 1))
    np.testing.assert_allclose(S @ C @ S.T, np.diag(g * DT + s2 * lam), atol=1e-13)


def test_spectral_estimate_recovers_gamma_and_noise_under_strong_noise():
    # Lotka-Volterra's regime: Gamma = 0.04 under noise 0.39, where the lag-L second moment carries 2 s^2 / T = 8;
    # and Lorenz's, Gamma = 16 under noise 0.4
    rng = np.random.default_rng(3)
    res = spectral_diffusion(_residuals([0.04, 16.0], [0.39, 0.4], 200, 1000, rng), DT)
    # within 4 of its own standard errors (a fixed draw: |z| < 4 fails with probability 6e-5 per entry)
    assert np.all(np.abs(res.gamma - [0.04, 16.0]) < 4 * res.gamma_std)
    np.testing.assert_allclose(np.sqrt(res.noise_var), [0.39, 0.4], rtol=0.01)  # 2e5 samples: ~0.2 % error
    # the Cramer-Rao standard error of LV's 0.04: about 5 % (the Fisher sum: ~2 per path over 200 paths)
    assert 0.03 < res.gamma_std[0] / 0.04 < 0.08
    assert np.all(res.resolved) and np.all(res.gamma_limit < 0.01 * res.gamma)


def test_spectral_standard_error_is_calibrated_over_draws():
    # the Cramer-Rao standard error is the estimator's spread (the MLE is efficient here): over 40 draws the
    # z-scores have a standard deviation near 1 (its sampling error at 40 draws: ~0.11; bounds at 3 of it)
    rng = np.random.default_rng(5)
    z = []
    for _ in range(40):
        r = spectral_diffusion(_residuals([0.04], [0.3], 40, 400, rng), DT)
        z.append((r.gamma[0] - 0.04) / r.gamma_std[0])
    assert 0.67 < np.std(z) < 1.33 and abs(np.mean(z)) < 3 / math.sqrt(40)


def test_no_process_noise_is_reported_unresolved():
    # pure white noise: the likelihood is largest at (or near) Gamma = 0, below what the data resolve
    rng = np.random.default_rng(8)
    res = spectral_diffusion(_residuals([0.0], [0.5], 100, 500, rng), DT)
    assert res.gamma[0] >= 0 and not res.resolved[0]
    assert res.gamma_limit[0] > 0


@pytest.mark.parametrize("bad, match", [
    (np.zeros((2, 3, 1)), r"residual: expected shape \(n_paths, n_steps >= 4, n_series\)"),
    (np.full((2, 8, 1), np.nan), "residual: expected finite values"),
])
def test_spectral_errors_name_the_argument(bad, match):
    with pytest.raises(IdentificationError, match=match):
        spectral_diffusion(bad, DT)
    with pytest.raises(IdentificationError, match="dt: expected a finite number > 0"):
        spectral_diffusion(np.zeros((2, 8, 1)), 0.0)


def test_noisy_window_gram_is_unbiased():
    # the corrected Gram matrix of the window rows, averaged over noise draws, is the clean one: the shared-sample
    # part of a product of two window averages is replaced by the unbiased product term
    rng = np.random.default_rng(2)
    lib = Library.polynomial(degree=3).bind(2)
    n = 60
    t = np.linspace(0, 1, n + 1)
    x = np.stack([np.stack([2 + np.sin(3 * t + p), 1 + 0.5 * np.cos(2 * t + p)], axis=-1)
                  for p in rng.uniform(0, 6, 30)])
    s = np.array([0.3, 0.2])
    clean = RegressionRows(lib, x, None, DT, 5, "noisy", np.zeros(2)).gram(slice(None))
    draws = [RegressionRows(lib, x + rng.standard_normal(x.shape) * s, None, DT, 5, "noisy", s ** 2).gram(slice(None))
             for _ in range(300)]
    plain = [RegressionRows(lib, x + rng.standard_normal(x.shape) * s, None, DT, 5, "noisy", np.zeros(2))
             .gram(slice(None)) for _ in range(50)]
    mean, se = np.mean(draws, axis=0), np.std(draws, axis=0) / math.sqrt(len(draws))
    d = np.diag(clean)
    # unbiased: within 4 standard errors of the mean over the draws (entry by entry), where the uncorrected
    # Gram is biased by many of them on the diagonal (the noise power s^2 / (L - 1) per sample)
    assert np.all(np.abs(mean - clean) <= 4 * se + 1e-9 * np.sqrt(np.outer(d, d)))
    bias_plain = np.diag(np.mean(plain, axis=0) - clean)[1:]  # the constant term has no noise
    assert np.max(bias_plain / np.diag(se)[1:]) > 20


def test_kinked_terms_carry_one_degree_more_in_the_prior():
    lib = Library.paper(degree=2).bind(2)
    names = lib.names
    kinked = dict(zip(names, lib.kinked, strict=True))
    assert not kinked["x1"] and not kinked["x1*x2"] and not kinked["x1^2"]
    assert kinked["|x1|"] and kinked["sgn(x2)"] and kinked["x1*|x2|"]


def _noisy_oscillator(gamma2, noise, seed=0, n_paths=40, n=2000, dt=0.01):
    rng = np.random.default_rng(seed)
    x = np.zeros((n_paths, n + 1, 2))
    for k in range(n):
        x[:, k + 1, 0] = x[:, k, 0] + x[:, k, 1] * dt
        x[:, k + 1, 1] = x[:, k, 1] + (-4 * x[:, k, 0] - 0.4 * x[:, k, 1]) * dt + math.sqrt(gamma2 * dt) * \
            rng.standard_normal(n_paths)
    return x + noise * rng.standard_normal(x.shape), dt


def test_identified_model_reports_its_diffusion_limit_and_round_trips(tmp_path):
    y, dt = _noisy_oscillator(0.04, 0.02)
    sde = identify_sde(y, dt, library=Library.polynomial(degree=1), rng=1, n_iter=400, burn_in=100)
    assert sde.diffusion_limit is not None and sde.diffusion_limit.shape == (2,)
    one = sde.library.names.index("1")
    # Gamma22 from the spectral likelihood: within 30 % of 0.04 (its Cramer-Rao error here ~3 %)
    assert abs(sde.diffusion_coef[2, one] / 0.04 - 1) < 0.3 and sde.diffusion_identified[1]
    assert "resolved: these data resolve Gamma22 from 0 above" in str(sde)
    sde.save(tmp_path / "sde.json")
    back = IdentifiedSDE.load(tmp_path / "sde.json")
    np.testing.assert_array_equal(back.diffusion_limit, sde.diffusion_limit)
    # a file of an earlier version (no diffusion_limit key) still loads, without a limit
    d = sde.to_dict()
    del d["diffusion_limit"]
    assert IdentifiedSDE.from_dict(d).diffusion_limit is None
    # a diffusion below its limit is printed as not identifiable, not as a bare 0
    d = sde.to_dict()
    d["diffusion_limit"] = [1.0, 1.0]
    low = IdentifiedSDE.from_dict(d)
    assert not low.diffusion_identified[1] and "NOT IDENTIFIABLE from these data" in str(low)
    with pytest.raises(IdentificationError, match="diffusion_limit"):
        IdentifiedSDE.from_dict({**sde.to_dict(), "diffusion_limit": [-1.0, 0.0]})


def test_a_diffusion_the_noisy_data_cannot_resolve_is_reported_so():
    # an Ornstein-Uhlenbeck state without process noise (Gamma = 0) under white noise 0.1: the drift's response
    # to the noise (dt (df/dx)^2 s^2 = 1e-4, white) is taken off the spectral estimate, which is then inside its
    # limit (measured 2.1e-5 +- 2.6e-5 against a limit of 6.4e-5) and printed as not identifiable; with Gamma =
    # 0.01 the same data design resolves it (0.0099 +- 0.0006, limit 6.3e-5)
    rng = np.random.default_rng(0)
    P, n, dt = 20, 1000, 0.01
    for gamma, resolved in ((0.0, False), (0.01, True)):
        x = np.zeros((P, n + 1, 1))
        x[:, 0, 0] = rng.normal(size=P)
        for k in range(n):
            x[:, k + 1, 0] = x[:, k, 0] * (1 - dt) + math.sqrt(gamma * dt) * rng.normal(size=P)
        y = x + 0.1 * rng.normal(size=x.shape)
        sde = identify_sde(y, dt, library=Library.polynomial(degree=3), rng=1, n_iter=600, burn_in=200)
        assert bool(sde.diffusion_identified[0]) is resolved
        assert ("NOT IDENTIFIABLE" in str(sde)) is not resolved
    # within 4 Cramer-Rao errors of 0.01 (a fixed draw)
    one = sde.library.constant_index
    assert abs(sde.diffusion_coef[0, one] - 0.01) < 4 * sde.diffusion_std[0, one]


def test_white_floor_is_checked_and_taken_off():
    rng = np.random.default_rng(4)
    d = _residuals([0.04], [0.3], 50, 400, rng)
    plain, floored = spectral_diffusion(d, DT), spectral_diffusion(d, DT, white_floor=[0.01])
    np.testing.assert_allclose(floored.gamma, np.maximum(plain.gamma - 0.01, 0.0), rtol=1e-12)
    assert floored.gamma_limit[0] > plain.gamma_limit[0]  # a floor makes a Gamma harder to tell from 0
    with pytest.raises(IdentificationError, match="white_floor: expected 1 finite values >= 0"):
        spectral_diffusion(d, DT, white_floor=[-1.0])
