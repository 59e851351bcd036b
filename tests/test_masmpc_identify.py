"""identify_sde and Library on small inputs: Hermite evaluation unbiased under Gaussian noise, the diffusion
projected to PSD, the argument errors. The identification of the paper's sanity systems (Lotka-Volterra,
Lorenz) is in ``tests/acceptance/test_identify_sanity_systems.py``."""


import numpy as np
import pytest

from masmpc import IdentificationError, IdentifiedSDE, Library, identify_sde

DT = 1e-3  # s


def test_hermite_evaluation_is_unbiased_under_gaussian_noise():
    """Library.evaluate_unbiased: E[H(x + e)] = phi(x) for monomials and their pairwise products."""
    lib = Library.paper(degree=3).bind(2)
    x = np.array([3.0, -2.0])
    s2 = np.array([0.25, 0.09])
    rng = np.random.default_rng(0)
    y = x + rng.normal(size=(400_000, 2)) * np.sqrt(s2)
    exact = lib.evaluate(x[None])[0]
    poly = [i for i, t in enumerate(lib.terms)
            if all(o == e % 2 for e, o in zip(t.abs_pow, t.sgn_pow, strict=True))]
    got = lib.evaluate_unbiased(y, None, s2).mean(axis=0)
    plain = lib.evaluate(y).mean(axis=0)
    # Monte-Carlo error of the mean of x1^3 (the widest term) is ~0.03: 0.1 is 3 of them; the plain
    # evaluation is off by 3 s1^2 x1 = 2.25 for x1^3 and s1^2 = 0.25 for x1^2
    np.testing.assert_allclose(got[poly], exact[poly], atol=0.1)
    assert abs(plain[lib.names.index("x1^3")] - 27.0) > 2.0
    # |x1| and x1*|x1| far from the kink (|x1| = 6 s1): the sign of y is right, so the correction applies
    k = lib.names.index("x1*|x1|")
    assert got[k] == pytest.approx(9.0, abs=0.1)
    # products: each pair of terms maps to the term of their product
    plib, index = lib.products()
    phi = lib.evaluate(y[:5])
    prod = plib.evaluate(y[:5])
    for j, k in [(1, 2), (3, 4), (5, 9), (14, 17)]:
        np.testing.assert_allclose(prod[:, index[j, k]], phi[:, j] * phi[:, k], rtol=1e-12)
    assert np.array_equal(index, index.T)


def test_diffusion_is_projected_to_psd():
    lib = Library.polynomial(degree=1, n_states=2)
    K = lib.n_terms
    zeros = np.zeros((2, K))
    g = np.zeros((3, K))
    g[:, 0] = [1.0, 2.0, 1.0]  # [[1, 2], [2, 1]] has eigenvalues 3 and -1
    sde = IdentifiedSDE(library=lib, drift_coef=zeros, drift_std=zeros, drift_pip=zeros, diffusion_coef=g,
                        diffusion_std=g * 0, diffusion_pip=g * 0, pairs=((0, 0), (0, 1), (1, 1)), dt=DT)
    G = sde.diffusion(np.zeros((5, 2)))
    np.testing.assert_allclose(np.linalg.eigvalsh(G[0]), [0.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(G[0], [[1.5, 1.5], [1.5, 1.5]])


X_OK = np.cumsum(np.random.default_rng(0).normal(size=(3, 40, 2)), axis=1)


@pytest.mark.parametrize(
    ("x", "kwargs", "match"),
    [
        (X_OK[0], {}, r"x: expected shape \(n_paths, n_steps \+ 1, m\), got \(40, 2\)"),
        (np.where(np.arange(40)[None, :, None] == 5, np.nan, X_OK), {}, r"x: expected finite values, got 6 NaN"),
        (np.where(np.arange(40)[None, :, None] == 5, np.inf, X_OK), {}, "x: expected finite values"),
        (X_OK[:, :2], {}, "x: too few samples"),
        (np.concatenate([X_OK[..., :1], np.ones((3, 40, 1))], axis=2), {}, "x: state 2 is constant"),
        (X_OK, {"dt": 0.0}, "dt: expected a finite number > 0, got 0.0"),
        (X_OK, {"u": np.ones((3, 40, 1))}, r"u: expected shape \(3, 39, q\)"),
        (X_OK, {"u": np.ones((3, 39, 1))}, "u: control 1 is constant"),
        (X_OK, {"u": np.full((3, 39, 1), np.nan)}, "u: expected finite values"),
        (X_OK, {"library": "poly"}, "library: expected a masmpc.Library"),
        (X_OK[:1, :30], {"library": Library.paper(degree=6)}, r"library: 36 terms but only 29 rows"),
        (X_OK, {"library": Library.polynomial(degree=2, n_states=3)}, "library: built for 3 states"),
        (X_OK, {"lag": 100}, r"lag: expected an integer in \[1, n_steps / 2 = 19\]"),
        (X_OK, {"measurement_noise": [0.1]}, "measurement_noise: expected 2 finite values"),
        # a given noise level on paths of 4 samples (too short to estimate the noise): an error, not a TypeError
        (X_OK[:, :4], {"measurement_noise": [0.1, 0.1]}, "x: noisy data need at least 5 samples per path"),
        (X_OK, {"degree_penalty": -1.0}, "degree_penalty: expected a finite number >= 0"),
    ],
)
def test_identify_errors(x, kwargs, match):
    args = {"dt": DT} | kwargs
    dt = args.pop("dt")
    with pytest.raises(IdentificationError, match=match):
        identify_sde(x, dt, **args)
