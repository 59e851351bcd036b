"""Tests of the spike-and-slab Gibbs sampler on sufficient statistics."""

import numpy as np
import pytest
from scipy.special import gammaln

from masmpc import IdentificationError, SpikeSlabPrior, SufficientStats, log_marginal_likelihood, spike_slab
from masmpc.gibbs import split_rhat


@pytest.fixture(scope="module")
def problem():
    rng = np.random.default_rng(3)
    N, K = 200, 8
    L = rng.normal(size=(N, K)) + 0.3
    theta = np.zeros(K)
    theta[[1, 5]] = [1.5, -0.8]
    y = L @ theta + 0.4 * rng.normal(size=N)
    return L, y


@pytest.mark.parametrize("prior", [SpikeSlabPrior(), SpikeSlabPrior.paper()], ids=["weak", "paper"])
@pytest.mark.parametrize("support", [[], [1], [1, 5], [0, 2, 5, 7]], ids=str)
def test_log_marginal_likelihood_equals_full_form(problem, prior, support):
    L, y = problem
    N, K = L.shape
    v = 2.5
    z = np.zeros(K, dtype=bool)
    z[support] = True
    fast = log_marginal_likelihood(L.T @ L, L.T @ y, y @ y, N, z, v, prior=prior)
    a, b = prior.a_sigma, prior.b_sigma
    Lr = L[:, z]
    h = int(z.sum())
    # the paper's closed form for p(Y | Z, v_s) on the full N x N matrices: D = I - L_r Sigma L_r^T with
    # Sigma = (L_r^T L_r + I / v_s)^-1 (the paper's Sigma_theta / sigma^2), R_0 = I
    if h:
        Sigma = np.linalg.inv(Lr.T @ Lr + np.eye(h) / v)
        D = np.eye(N) - Lr @ Sigma @ Lr.T
        logdet_sigma = np.linalg.slogdet(Sigma)[1]
    else:
        D, logdet_sigma = np.eye(N), 0.0
    paper = (gammaln(a + N / 2) + a * np.log(b) + 0.5 * logdet_sigma - gammaln(a) - N / 2 * np.log(2 * np.pi)
             - h / 2 * np.log(v) - (a + N / 2) * np.log(b + 0.5 * y @ D @ y))
    # the same marginal as a multivariate t: y | sigma^2 ~ N(0, sigma^2 (I + v_s L_r L_r^T))
    C = np.eye(N) + v * Lr @ Lr.T
    student = (gammaln(a + N / 2) - gammaln(a) + a * np.log(b) - N / 2 * np.log(2 * np.pi)
               - 0.5 * np.linalg.slogdet(C)[1] - (a + N / 2) * np.log(b + 0.5 * y @ np.linalg.solve(C, y)))
    # 1e-8 relative is the requirement; rounding of the N x N forms is ~1e-13 relative
    assert fast == pytest.approx(paper, rel=1e-8)
    assert fast == pytest.approx(student, rel=1e-8)


def test_sampler_finds_support_and_coefficients(problem):
    L, y = problem
    st = SufficientStats.from_rows(L, y[:, None])
    res = spike_slab(*st.target(0), rng=0)
    assert np.flatnonzero(res.selected).tolist() == [1, 5]
    # posterior std of each coefficient is ~0.03 here; 4 std
    np.testing.assert_allclose(res.coef_mean[[1, 5]], [1.5, -0.8], atol=0.12)
    assert np.all(res.coef_std[[1, 5]] > 0) and np.all(res.coef_std[[0, 2, 3, 4, 6, 7]] == 0)
    # noise variance 0.16; the posterior mean is within sampling error (~10 %) of it
    assert res.sigma2 == pytest.approx(0.16, rel=0.25)
    assert 0.99 < res.rhat_max < 1.05
    assert res.theta_samples.shape == (1, 1500, 8) and res.z_samples.dtype == bool


def test_sampler_is_reproducible_and_chains(problem):
    L, y = problem
    G, b, yty, n = L.T @ L, L.T @ y, float(y @ y), L.shape[0]
    r1 = spike_slab(G, b, yty, n, rng=42, n_iter=300, burn_in=100)
    r2 = spike_slab(G, b, yty, n, rng=np.random.default_rng(42), n_iter=300, burn_in=100)
    np.testing.assert_array_equal(r1.theta_samples, r2.theta_samples)
    r3 = spike_slab(G, b, yty, n, rng=7, n_iter=300, burn_in=100)
    assert not np.array_equal(r1.theta_samples, r3.theta_samples)
    np.testing.assert_array_equal(r1.selected, r3.selected)
    r4 = spike_slab(G, b, yty, n, rng=1, n_iter=300, burn_in=100, n_chains=3)
    assert r4.theta_samples.shape == (3, 200, 8) and r4.n_chains == 3
    np.testing.assert_array_equal(r4.selected, r1.selected)


def test_split_rhat_detects_disagreeing_chains():
    rng = np.random.default_rng(0)
    good = rng.normal(size=(2, 1000, 3))
    bad = good + np.array([0.0, 3.0])[:, None, None]
    # for independent draws R-hat is 1 within ~1 / sqrt(n); shifted chains give R-hat >> 1
    assert np.all(np.abs(split_rhat(good) - 1) < 0.02)
    assert np.all(split_rhat(bad) > 1.5)


def test_weighted_slab_and_prior_odds_are_consistent(problem):
    """Slab weights w equal the paper's prior on columns scaled by 1/sqrt(w)."""
    L, y = problem
    N, K = L.shape
    w = np.linspace(0.5, 3.0, K)
    z = np.zeros(K, dtype=bool)
    z[[1, 5]] = True
    Ls = L * np.sqrt(w)
    direct = log_marginal_likelihood(Ls.T @ Ls, Ls.T @ y, y @ y, N, z, 2.0)
    weighted = log_marginal_likelihood(L.T @ L, L.T @ y, y @ y, N, z, 2.0, slab_weights=w)
    # theta_k ~ N(0, s2 v w_k) on L is theta'_k ~ N(0, s2 v) on L sqrt(w); the Jacobian |W|^1/2 cancels
    assert weighted == pytest.approx(direct, rel=1e-10)
    res = spike_slab(L.T @ L, L.T @ y, float(y @ y), N, rng=0, n_iter=300, burn_in=100,
                     log_prior_odds=np.full(K, -1000.0))
    # a prior log-odds of -1000 per term outweighs the evidence (a few hundred nats here): nothing is kept
    assert not res.selected.any()


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((np.ones((3, 2)), np.ones(3), 1.0, 10), {}, r"G: expected a square \(K, K\) array"),
        ((np.eye(3), np.ones(2), 1.0, 10), {}, r"b: expected shape \(3,\)"),
        ((np.eye(3) * np.nan, np.ones(3), 1.0, 10), {}, "G, b, yty: expected finite values"),
        ((np.eye(3), np.ones(3), 1.0, 0), {}, "n: expected a number of rows >= 1"),
        ((np.eye(3), np.ones(3), 1.0, 10), {"n_iter": 10, "burn_in": 8}, "burn_in: expected at most"),
        ((np.eye(3), np.ones(3), 1.0, 10), {"slab_weights": -np.ones(3)}, "slab_weights: expected 3 finite"),
    ],
)
def test_sampler_errors(args, kwargs, match):
    with pytest.raises(IdentificationError, match=match):
        spike_slab(*args, **kwargs)


def test_prior_validation():
    with pytest.raises(IdentificationError, match=r"prior.a_sigma: expected a finite number > 0, got -1"):
        SpikeSlabPrior(a_sigma=-1)
    assert SpikeSlabPrior.paper().a_sigma == 1e4 and SpikeSlabPrior().a_sigma == 1e-4


def test_every_flip_gain_is_the_difference_of_two_marginal_likelihoods():
    """The sampler's per-sweep factor (an eigendecomposition cached per support, reused at every slab variance)
    gives, for each term k, log p(y | Z with k in) - log p(y | Z with k out) + its prior offset: checked against
    log_marginal_likelihood's own Cholesky evaluation of the two supports, at several supports, weights and
    slab variances, the same support revisited at another variance (the cache)."""
    from masmpc import _spike_slab_factor as gibbs

    rng = np.random.default_rng(5)
    n, K = 400, 12
    L = rng.normal(size=(n, K)) * rng.uniform(0.5, 3.0, K)
    y = L[:, :3] @ np.array([1.0, -2.0, 0.5]) + rng.normal(size=n)
    G, b, yty = L.T @ L, L.T @ y, float(y @ y)
    w, offset = rng.uniform(0.3, 3.0, K), rng.normal(size=K)
    prior = SpikeSlabPrior()
    P = gibbs.Problem(G, b, yty, n, prior, w, offset)
    supports = [np.zeros(K, bool), np.arange(K) < 3, rng.random(K) < 0.5, np.arange(K) < 3]
    consts = []
    for z, v in zip(supports, (10.0, 0.7, 40.0, 3.0), strict=True):
        f = gibbs.Factor(P, z, v)
        for k in range(K):
            zi, zo = z.copy(), z.copy()
            zi[k], zo[k] = True, False
            want = (log_marginal_likelihood(G, b, yty, n, zi, v, prior=prior, slab_weights=w)
                    - log_marginal_likelihood(G, b, yty, n, zo, v, prior=prior, slab_weights=w) + offset[k])
            # two evaluations of log-likelihoods of order 1e3 that differ by O(1): 1e-9 absolute is ~1e-12 relative
            assert abs(f.gain[k] - want) < 1e-9, (k, f.gain[k], want)
        # the factor's own lml leaves out the constant of the noise prior: the same for every support and v
        consts.append(log_marginal_likelihood(G, b, yty, n, z, v, prior=prior, slab_weights=w) - f.lml)
    assert np.ptp(consts) < 1e-9
