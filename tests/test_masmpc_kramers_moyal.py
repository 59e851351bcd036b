"""Tests of the Kramers-Moyal targets, the drift-corrected second moment and the noise estimator."""

import numpy as np
import pytest

from masmpc import IdentificationError, estimate_measurement_noise, kramers_moyal, systems, window_average


@pytest.fixture(scope="module")
def lorenz_paths():
    return systems.lorenz().simulate(n_paths=200, n_steps=1000, dt=1e-3, rng=11)


def test_drift_target_is_the_increment(lorenz_paths):
    x = lorenz_paths[:3, :50]
    t = kramers_moyal(x, 1e-3, lag=5)
    assert t.drift.shape == (3, 45, 3) and t.diffusion.shape == (3, 45, 6) and t.states.shape == (3, 45, 3)
    np.testing.assert_allclose(t.drift[:, 7], (x[:, 12] - x[:, 7]) / 5e-3, rtol=1e-12)
    assert t.pairs == ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def test_drift_correction_removes_the_f2_dt_bias(lorenz_paths):
    """Pooled Lorenz data: the naive dX^2/dt is biased by f^2 dt (true Gamma_ii = 16)."""
    s = systems.lorenz()
    x = lorenz_paths
    naive = kramers_moyal(x, 1e-3, correction="none").diffusion.mean(axis=(0, 1))
    local = kramers_moyal(x, 1e-3).diffusion.mean(axis=(0, 1))
    true_f = s.drift(x[:, :-1])
    model = kramers_moyal(x, 1e-3, drift=true_f).diffusion.mean(axis=(0, 1))
    diag = [0, 3, 5]
    bias = (true_f ** 2).mean(axis=(0, 1)) * 1e-3  # E[f_i^2] dt, about 2-5 here
    # the naive estimate is off by E[f^2] dt (to sampling error, ~0.05 = 16 sqrt(2 / 2e5) ... x a few)
    np.testing.assert_allclose(naive[diag] - 16, bias, atol=0.3)
    assert np.all(naive[diag] > 17.5)
    # both corrected forms are within 2 % of 16 (sampling error of a mean of 2e5 chi-square rows: 0.3 %)
    np.testing.assert_allclose(model[diag], 16, rtol=0.02)
    np.testing.assert_allclose(local[diag], 16, rtol=0.02)
    # off-diagonal entries vanish (independent noises): within 0.2 of 0
    assert np.all(np.abs(model[[1, 2, 4]]) < 0.2)


def test_noise_correction_of_second_moments(lorenz_paths):
    x = lorenz_paths
    s_true = 0.3
    xn = x + np.random.default_rng(0).normal(scale=s_true, size=x.shape)
    est = estimate_measurement_noise(xn)
    # the second-difference estimator recovers s within a few % with 6e5 samples per state
    np.testing.assert_allclose(est.std, s_true, rtol=0.05)
    assert est.detected.all()
    assert not estimate_measurement_noise(x).detected.any()
    # the drift integrated over each window (trapezoid): with the left-point drift f(x_k) T the residual keeps
    # an O(T) part correlated with the noise and Gamma_11 is biased by (J Gamma + Gamma J^T) T / 2 = -1.6
    f = window_average(systems.lorenz().drift(x), 10)
    plain = kramers_moyal(xn, 1e-3, lag=10, drift=f).diffusion.mean(axis=(0, 1))
    corr = kramers_moyal(xn, 1e-3, lag=10, drift=f, noise_std=np.full(3, s_true)).diffusion.mean(axis=(0, 1))
    corr_est = kramers_moyal(xn, 1e-3, lag=10, drift=f, noise_std=est.std).diffusion.mean(axis=(0, 1))
    # 2 s^2 / T = 18 is added by the noise; subtracting it with the true s brings Gamma back to 16 within
    # 5 % (sampling error of the mean ~0.4, i.e. 2.5 %); with the estimated s an error of d in s moves the
    # result by 36 d / s, so the tolerance is 5 % + 36 |s_est - s| / s
    assert plain[0] > 30
    np.testing.assert_allclose(corr[[0, 3, 5]], 16, rtol=0.05)
    tol = 0.8 + 36 * np.abs(est.std - s_true) / s_true
    assert np.all(np.abs(corr_est[[0, 3, 5]] - 16) < tol)


def test_window_average_is_trapezoidal():
    v = np.arange(12.0).reshape(1, 12, 1) ** 2
    w = window_average(v, 3)
    assert w.shape == (1, 9, 1)
    np.testing.assert_allclose(w[0, 2, 0], (v[0, 2, 0] / 2 + v[0, 3, 0] + v[0, 4, 0] + v[0, 5, 0] / 2) / 3)


@pytest.mark.parametrize(
    ("x", "kwargs", "match"),
    [
        (np.ones((10, 3)), {}, r"x: expected an ensemble of shape \(n_paths, n_steps \+ 1, m\)"),
        (np.full((2, 10, 1), np.nan), {}, "x: expected finite values, got nan"),
        (np.ones((2, 10, 1)), {"lag": 0}, r"lag: expected an integer in \[1, n_steps=9\]"),
        (np.ones((2, 10, 1)), {"correction": "both"}, "correction: expected 'drift' or 'none'"),
        (np.ones((2, 10, 1)), {"u": np.ones((2, 9, 1, 1))}, "u: expected an ensemble"),
        (np.ones((2, 10, 1)), {"u": np.ones((2, 8, 1))}, r"u: expected shape \(2, 9, q\)"),
        (np.ones((2, 10, 1)), {"drift": np.ones((2, 3, 1))}, r"drift: expected shape \(2, 9, 1\)"),
    ],
)
def test_kramers_moyal_errors(x, kwargs, match):
    with pytest.raises(IdentificationError, match=match):
        kramers_moyal(x, 1e-3, **kwargs)
