"""The identifier at the paper's 5 % measurement noise on the paper's data design (issue 23's must-holds).

Draws: ``seed_sequences(31337, 12)`` of the training design of ``masmpc reproduce`` (200 paths of 1 s at 1 kHz
from Table 1's initial state under the random control probe, white noise of 5 % of each state's std), a root that
no tuning used (the noise-aware rows were developed on root 7001; ``bench/bench_identify_noise.py`` prints every
figure below). Table 2's control error: the shipped root 2026, seeds 0-4, as ``masmpc reproduce table2`` runs it.
"""

from __future__ import annotations

import numpy as np
import pytest

from scenarios.studies.reproduce.common import SETUPS, score_identification, seed_sequences
from scenarios.studies.reproduce.table2 import run_table2

ROOT, DRAWS = 31337, 12


@pytest.fixture(scope="module")
def lotka_volterra_draws():
    return [score_identification(SETUPS["lotka_volterra"], ss, 5.0) for ss in seed_sequences(ROOT, DRAWS)]


@pytest.fixture(scope="module")
def lorenz_draws():
    return [score_identification(SETUPS["lorenz"], ss, 5.0) for ss in seed_sequences(ROOT, DRAWS)]


def test_lotka_volterra_support_and_diffusion_at_5_percent(lotka_volterra_draws):
    """Measured: the true drift support (control terms counted) on 12 of 12 draws, worst coefficient error
    0.3-1.5 %, Gamma_ii / true 0.929-1.062 (Cramer-Rao standard error ~5 % for the prey, ~4 % for the predator),
    resolved on every draw; on the fresh root 4242: 12 of 12, 0.3-2.7 %, 0.852-1.139. Before (commit 2774cf6) 0
    of 5 seeds of Table 2 had the true support and Gamma was 0."""
    runs = lotka_volterra_draws
    assert sum(r.fp == 0 and r.fn == 0 for r in runs) >= 11  # the must-hold
    for r in runs:
        # the diffusion within 30 % (6 Cramer-Rao errors), or reported as not identifiable with its limit
        ok = np.abs(r.gamma - 1) < 0.3
        assert np.all(ok | ~r.resolved) and r.limit is not None and np.all(np.isfinite(r.limit))
    # and on these draws it is resolved everywhere (the limit is about 9e-3 of the true Gamma for the prey and
    # 2e-3 for the predator)
    assert all(np.all(r.resolved) for r in runs)


def test_lorenz_support_and_coefficients_at_5_percent(lorenz_draws):
    """Measured: the true support on 12 of 12; every coefficient but eq2's x2 within 2.7 % of the truth; eq2's x2
    (-1, beside 28 x1 and -x1 x3) within 13.4 %: least squares on the true support from the same draw's
    NOISE-FREE states is itself off by 1.2-11.8 % (standard error 6 %), so "within 5 %" cannot hold for it on
    every draw of this design. Ours against that noise-free fit: 2.0-6.5 % (mean 4.9, sd 1.4 over the 12 draws;
    on the fresh root 4242 2.5-8.2 %, mean 5.1, sd 1.5, the others within 2.2 %): the bound 10 % is the mean
    plus 3.4 sd."""
    runs = lorenz_draws
    assert all(r.fp == 0 and r.fn == 0 for r in runs)
    for r in runs:
        assert max(v for k, v in r.errors.items() if k != "eq2:x2") < 0.05
        assert r.vs_clean < 0.10
        # measured 0.978-1.027 (sd 1.3 % over the 36 entries, the Cramer-Rao error ~1.2 %): 0.1 is ~8 of it
        np.testing.assert_allclose(r.gamma, 1.0, atol=0.1)


def test_table2_prey_control_error_below_one_on_every_seed():
    """Table 2 on Lotka-Volterra, the shipped root 2026, 5 seeds: the prey's control error (mean |x - r| after the
    transient, SMPC on the identified SDE controlling the true system) measured 0.17-0.38 per seed; before
    (commit 2774cf6) 7.05 +- 9.95, with the control failing on some seeds."""
    res = run_table2(seeds=5, systems_=("lotka_volterra",), lstm_epochs=1, lstm_control_time=0.2)
    prey = res.row("Lotka-Volterra prey: control error (MASMPC)").values
    assert len(prey) == 5 and all(v < 1.0 for v in prey)  # the must-hold
    # why it holds: the true support on every one of these seeds (measured; before, 2 false and 0.4 missed
    # terms per seed on average)
    for what in ("false-positive", "false-negative"):
        assert res.row(f"Lotka-Volterra: {what} drift terms").values == (0.0,) * 5
