"""The spike-and-slab sampler's chain against the exact posterior over supports (a statistical test).

The block sampler (``masmpc.gibbs._run_chain``: sweeps advanced on a support, the flips of a block checked at once)
must leave the posterior unchanged. On 4 terms the posterior of every support is computable: the marginal
likelihood integrated over the slab variance and p0 on grids.
"""

import numpy as np
import pytest
from scipy.special import gammaln

from masmpc import SpikeSlabPrior, log_marginal_likelihood, spike_slab


def _exact_support_posterior(G, b, yty, n, prior, offsets):
    """P(Z | y) of every support of K terms, the slab variance and p0 integrated out on grids."""
    import itertools

    K = G.shape[0]
    logv = np.linspace(np.log(1e-5), np.log(1e7), 400)
    v = np.exp(logv)
    # IG(a_v, b_v) density of v, times v for the log grid
    log_pv = prior.a_v * np.log(prior.b_v) - gammaln(prior.a_v) - (prior.a_v + 1) * logv - prior.b_v / v + logv
    # p0 on a grid of its logit t (Beta(0.1, 1) piles its mass near 0): dp0 = p0 (1 - p0) dt
    logit = np.linspace(-120.0, 30.0, 6001)
    log_p0, log_q0 = -np.logaddexp(0.0, -logit), -np.logaddexp(0.0, logit)
    log_pp = ((prior.a_p - 1) * log_p0 + (prior.b_p - 1) * log_q0 + gammaln(prior.a_p + prior.b_p)
              - gammaln(prior.a_p) - gammaln(prior.b_p) + log_p0 + log_q0)
    out = {}
    for z in itertools.product([False, True], repeat=K):
        z = np.array(z)
        lml = np.array([log_marginal_likelihood(G, b, yty, n, z, vi, prior=prior) for vi in v])
        a = np.logaddexp.reduce(lml + log_pv) + np.log(logv[1] - logv[0])
        t = logit[:, None] + offsets[None, :]
        log_pz = np.where(z, -np.logaddexp(0.0, -t), -np.logaddexp(0.0, t)).sum(axis=1)
        out[tuple(z)] = a + np.logaddexp.reduce(log_pz + log_pp) + np.log(logit[1] - logit[0])
    top = max(out.values())
    tot = sum(np.exp(x - top) for x in out.values())
    return {z: float(np.exp(x - top) / tot) for z, x in out.items()}


@pytest.mark.parametrize("offsets", [np.zeros(4), np.array([0.0, -2.0, -2.0, -4.0])], ids=["paper", "penalised"])
def test_chain_visits_supports_at_their_exact_posterior_probabilities(offsets):
    # the block sampler (sweeps advanced on a support, flips checked for the block at once) must leave the
    # posterior unchanged: on 4 terms, two of them nearly collinear so that the chain flips often, the
    # frequency of every support over 40 000 sweeps matches P(Z | y) from the marginal likelihood integrated
    # over v_s and p0 on grids
    rng = np.random.default_rng(7)
    N = 60
    x = rng.normal(size=N)
    L = np.column_stack([x, x + 0.15 * rng.normal(size=N), rng.normal(size=N), np.ones(N)])
    y = 0.5 * x + rng.normal(size=N)
    G, bb, yty = L.T @ L, L.T @ y, float(y @ y)
    prior = SpikeSlabPrior()
    exact = _exact_support_posterior(G, bb, yty, N, prior, offsets)
    res = spike_slab(G, bb, yty, N, prior=prior, n_iter=40_500, burn_in=500, rng=11, log_prior_odds=offsets)
    z = res.z_samples[0]
    flips = int(np.sum(np.any(z[1:] != z[:-1], axis=1)))
    assert flips > 2000  # the test exercises the flip sweeps, not only the blocks
    keys, counts = np.unique(z, axis=0, return_counts=True)
    freq = {tuple(k): c / z.shape[0] for k, c in zip(keys, counts, strict=True)}
    # Monte Carlo error of a frequency from 40 000 correlated sweeps: with an integrated autocorrelation time
    # of at most ~20 sweeps here, sd <= sqrt(p (1 - p) 20 / 40 000); the bound is 5 of those plus 0.005
    for support, p in exact.items():
        sd = np.sqrt(p * (1 - p) * 20 / z.shape[0])
        assert abs(freq.get(support, 0.0) - p) < 5 * sd + 0.005, (support, freq.get(support, 0.0), p)
