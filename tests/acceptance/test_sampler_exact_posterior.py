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
    logv = np.linspace(np.log(1e-5), np.log(1e7), 300)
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
    # over v_s and p0 on grids. The control: the same chain run without the offsets misses the penalised case's
    # posterior by 76 of these standard errors (measured), so the bound below can fail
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
    codes = z @ (1 << np.arange(4))  # the support of every sweep as one integer
    for support, p in exact.items():
        hit = (codes == int(np.dot(support, 1 << np.arange(4)))).astype(float)
        # Monte Carlo error of the frequency from the chain itself: batch means over 40 batches of 1000 sweeps
        # (much longer than the chain's autocorrelation: measured 1-10 sweeps)
        batches = hit.reshape(40, -1).mean(axis=1)
        se = batches.std(ddof=1) / np.sqrt(batches.size)
        # 4.5 standard errors: over the 32 frequencies of the two cases a false alarm has probability ~2e-4;
        # supports with a frequency under 1e-3 have too few visits for batch means and are bounded by 0.002
        assert abs(hit.mean() - p) < max(4.5 * se, 0.002), (support, hit.mean(), p, se)
