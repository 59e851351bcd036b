"""The paper's SATMD example (``masmpc reproduce satmd``): both weight conventions, passive, lq, smpc, clipped LQG."""

from __future__ import annotations

import pytest

from scenarios.errors import ScenarioError
from scenarios.reproduce.satmd import PAPER_WEIGHT, damping_half_range, run_satmd, satmd_scenario


def test_scenario_carries_both_weight_conventions():
    h = 0.5 * 208.6e3  # N s/m, a stand-in half-range: the conversion must use whatever it is given
    sc = satmd_scenario(seed=3, half_range=h, unweighted=True)
    by = {c.label: c for c in sc.controllers}
    assert list(by) == ["passive", "paper_units", "paper_scaled", "paper_unweighted", "lq", "smpc", "clipped_lqg"]
    # paper_smpc's cost is R_key (u / h)^2; the paper's 0.1 u^2 (u in N s/m) is R_key = 0.1 h^2 exactly
    assert by["paper_units"].R_u == pytest.approx(PAPER_WEIGHT * h**2, rel=1e-15)
    assert by["paper_units"].R_du == pytest.approx(PAPER_WEIGHT * h**2, rel=1e-15)
    assert by["paper_scaled"].R_u == PAPER_WEIGHT and by["paper_unweighted"].R_u == 0.0
    p = by["paper_units"]
    assert (p.dt, p.horizon, p.n_paths, tuple(p.Q)) == (0.01, 10, 100, (1.0, 1.0, 0.0, 0.0))  # Table 1
    assert sc.seed == 3


def test_half_range_is_that_of_the_benchmark_tmd():
    # the package's bounds [0, 3 c_opt] with Den Hartog's 69.53 kN s/m: h = 1.5 c_opt (4 digits as printed)
    assert damping_half_range(satmd_scenario(half_range=1.0)) == pytest.approx(1.5 * 69.53e3, rel=2e-4)


@pytest.mark.parametrize("kwargs, match", [
    ({"seeds": 0}, "seeds: expected an integer >= 1"),
    ({"duration": -1.0}, "duration: expected a length in s > 0"),
    ({"training": float("nan")}, "training: expected a length in s > 0"),
    ({"n_paths": 1}, "n_paths: expected an integer >= 2"),
    ({"others": ("lq", "groundhook")}, "others: expected controller kinds among lq, smpc, clipped_lqg"),
])
def test_bad_arguments_are_refused(kwargs, match):
    with pytest.raises(ScenarioError, match=match):
        run_satmd(**kwargs)
