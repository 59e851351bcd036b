"""The quality gate over many independent training runs (scenarios.training), on the cheapest plant that
shows it: the numpy DiscretePlant of the first 10 modes and the TMD in the master, the shipped across-wind
load, the package's own training, gate and ``lq`` component (tests/numpy_loop_testlib.py).

The gate's must-hold: the deployed controller is never more than 2 % worse than the passive TMD on RMS roof
displacement, and better on at least 3 draws in 4 (a fallback to the passive TMD counts as not better). One
candidate order (18 at 0.2 s: 3.6 s of memory, the shipped range's shortest) instead of the shipped five
(18-30): the gate's steps (input check, designs on each half, cross-fitted predictions, mean score against
``1 - gate``) are the same, and its 40 LQ designs of up to 149 states, most of a training's cost, become 8
of 89. The figures measured and the configuration where the claim does not hold: docs/decisions.md, tests.
"""

import numpy as np
import pytest
from numpy_loop_testlib import DT, run_draw
from predictive_testlib import ACROSS

import structures as st
from scenarios.loads import parse_load
from scenarios.scenario import TrainingSpec

SEEDS = range(16)
SPEC = TrainingSpec(duration=600.0, sample_dt=0.2, min_order=18, max_order=18)
# RMS x_76 ratios to passive per seed (1.0: the gate fell back to the passive TMD); since issue 20 from the
# streamed record's route (scenarios.predictor_identification): within 5e-4 of the former figures
GOLDEN = [0.91983562, 0.8389527, 0.87804317, 0.86442869, 0.82711658, 0.84460089, 0.99843037, 0.86076061, 1.0,
          0.90100505, 0.86185461, 0.91571663, 0.96886536, 0.93818217, 0.80763171, 0.92536701]


@pytest.fixture(scope="module")
def draws():
    disc = st.benchmark76.with_tmd().plant(modes=10).discretize(DT)
    kind = parse_load(ACROSS)
    out = [run_draw(disc, kind, seed, SPEC) for seed in SEEDS]
    print("\nRMS x_76 ratios to passive:", repr(_x(out)))
    return out


def _x(draws):
    return np.array([d.ratio_x76 for d in draws])


def test_the_gate_never_deploys_a_design_worse_than_passive(draws):
    # measured on the 16 draws: the deployed designs 0.81-0.998 of passive (mean 0.890, std 0.054); 1.02 is
    # the claim, 2.4 standard deviations above the mean (24 draws: the same range, none above 0.998)
    x = _x(draws)
    assert np.all(x <= 1.02), x


def test_the_gate_deploys_a_better_design_on_most_draws(draws):
    # measured: 15 of 16 deployed and better (1 fallback; over 24 draws 22, 2 fallbacks); the claim's rate,
    # 3 in 4, is 12 of 16: for a rate of 15 / 16 the count of better draws scatters by sqrt(16 p (1 - p)) =
    # 0.97, so 12 is 3 standard deviations below what was measured
    better = [d.model.deploy and d.ratio_x76 < 1.0 for d in draws]
    assert sum(better) >= 12, _x(draws)


def test_a_fallback_deploys_the_passive_tmd(draws):
    refused = [d for d in draws if not d.model.deploy]
    assert refused, "no draw fell back: the passive deployment was not exercised"  # seed 8 falls back today
    for d in refused:  # the same damping as the passive reference: the same run up to round-off of two steppers
        assert d.info["deployed"] == "passive" and d.ratio_x76 == pytest.approx(1.0, abs=1e-12)


def test_golden_figures_of_the_fixed_seeds(draws):
    """The fixed-seed ratios at numerical tolerance (deterministic runs, single-threaded BLAS): a change here is
    a change of arithmetic, not necessarily of the claims above."""
    np.testing.assert_allclose(_x(draws), GOLDEN, rtol=1e-6)
