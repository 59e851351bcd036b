"""Tests of the paper's sanity systems."""

import numpy as np
import pytest

from masmpc import IdentificationError, systems


def test_lorenz_shapes_and_reproducibility():
    s = systems.lorenz()
    a = s.simulate(n_paths=5, n_steps=20, dt=1e-3, rng=3)
    b = s.simulate(n_paths=5, n_steps=20, dt=1e-3, rng=np.random.default_rng(3))
    assert a.shape == (5, 21, 3)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a[:, 0], np.broadcast_to([-8.0, 8.0, 27.0], (5, 3)))
    assert not np.array_equal(a[0], a[1])  # every path has its own noise


def test_euler_maruyama_step_and_control():
    s = systems.lotka_volterra(sigma=(0.0, 0.0))
    u = np.full((1, 1, 1), 2.0)
    x = s.simulate(n_paths=2, n_steps=1, dt=0.01, rng=0, u=u)
    x0 = np.array([60.0, 50.0])
    f = np.array([0.5 * 60 - 0.025 * 3000, -0.5 * 50 + 0.005 * 3000 + 2.0])
    np.testing.assert_allclose(x[:, 1], np.broadcast_to(x0 + 0.01 * f, (2, 2)), rtol=1e-14)


def test_measurement_noise_level():
    x = systems.lorenz().simulate(n_paths=50, n_steps=500, dt=1e-3, rng=0)
    xn = systems.add_measurement_noise(x, 10.0, rng=1)
    ratio = (xn - x).reshape(-1, 3).std(axis=0) / x.reshape(-1, 3).std(axis=0)
    # 2.5e4 noise samples per state: the std is 10 % within 1 % of itself
    np.testing.assert_allclose(ratio, 0.10, rtol=0.02)


def test_random_probe():
    u = systems.random_probe(3, 120, 2, amplitude=5.0, hold=50, rng=0)
    assert u.shape == (3, 120, 2) and np.all(np.abs(u) <= 5.0)
    assert np.all(u[:, :50] == u[:, :1]) and not np.all(u[:, 50] == u[:, 0])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_paths": 0}, "n_paths: expected an integer >= 1, got 0"),
        ({"dt": -1.0}, "dt: expected a finite number > 0, got -1.0"),
        ({"u": np.ones((2, 10, 1))}, r"u: expected shape \(3 or 1, 5, 1\)"),
        ({"x0": np.ones(3)}, r"x0: expected shape \(2,\) or \(3, 2\)"),
    ],
)
def test_simulate_errors(kwargs, match):
    args = {"n_paths": 3, "n_steps": 5, "dt": 1e-3} | kwargs
    with pytest.raises(IdentificationError, match=match):
        systems.lotka_volterra().simulate(**args)
