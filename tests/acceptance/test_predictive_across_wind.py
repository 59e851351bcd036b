"""``lq`` and ``smpc`` on the true plant (plant FMU + master, :func:`scenarios.run.run_scenario`) under the
shipped across-wind load, trained on a 600 s probe run: each deployed by the quality gate and below passive,
and the SMPC's stroke limit. The shipped scenario's own training (an hour of service) is in
``test_lq_service_training.py``.

The gate's statistics over many independent training runs are in ``test_gate_statistics.py`` (numpy plant).
"""

import numpy as np
import pytest
from predictive_testlib import ACROSS, STROKE_LIMIT, ratios, scenario

from scenarios.run import run_scenario

SEEDS = (0, 1, 2)
GOLDEN = {  # seed: label: (RMS x_76 ratio, RMS a_75 ratio, peak |stroke| m); since issue 20 from the streamed
    # record's route (scenarios.predictor_identification)
    0: {"lq": (0.8094737012487916, 0.7838453009681139, 0.7215797591119317),
        "smpc": (0.8476190746644777, 0.8193421899617142, 0.6011722892281766)},
    1: {"lq": (0.8329651689457377, 0.8343982298597096, 0.5290613612418998),
        "smpc": (0.827216183280896, 0.8279618856792431, 0.5724415412121006)},
    2: {"lq": (0.8788285057196699, 0.8750852354692926, 0.8008053542563814),
        "smpc": (0.9011459470994064, 0.8916796597103038, 0.6021059539796464)},
}


@pytest.fixture(scope="module")
def across_wind_runs(tmp_path_factory):
    """Three independent training runs on the across-wind load, each with lq and smpc with a stroke limit."""
    cache = tmp_path_factory.mktemp("fmu")  # the plant FMUs are the same for every seed: exported once
    out = {}
    for seed in SEEDS:
        ctrls = [{"kind": "lq"}, {"kind": "smpc", "horizon": 15, "control_horizon": 5, "stroke_limit": STROKE_LIMIT}]
        res = run_scenario(scenario(ACROSS, seed, ctrls), None, write=False, fmu_cache=cache)
        assert not res.errors
        out[seed] = res
        print(f"\nseed {seed}: " + "; ".join(f"{lb} {ratios(res, lb)!r}" for lb in ("lq", "smpc")))
    return out


@pytest.mark.parametrize("seed", SEEDS)
def test_lq_and_smpc_beat_passive_across_wind(across_wind_runs, seed):
    res = across_wind_runs[seed]
    for label in ("lq", "smpc"):
        assert "fallback" not in res.info[label], res.info[label]
        x, a, _ = ratios(res, label)
        assert x < 1.0 and a < 1.0, (label, x, a)


def test_smpc_meets_its_stroke_limit_where_lq_exceeds_it(across_wind_runs):
    peaks = {seed: (ratios(res, "lq")[2], ratios(res, "smpc")[2]) for seed, res in across_wind_runs.items()}
    # the limit binds: the clipped LQ (which knows no stroke limit) passes it on at least one draw
    assert any(lq > STROKE_LIMIT for lq, _ in peaks.values()), peaks
    # the limit is on the predicted mean plus one standard deviation at every instant of the horizon; the
    # realised peak may pass it by what the prediction error adds within one sample: 2 % of the limit
    assert all(smpc <= 1.02 * STROKE_LIMIT for _, smpc in peaks.values()), peaks


def test_golden_figures_of_the_fixed_seeds(across_wind_runs):
    """The fixed-seed figures at numerical tolerance (a change here is a change of arithmetic, not
    necessarily of the claims above): deterministic runs, single-threaded BLAS."""
    for seed, by_label in GOLDEN.items():
        for label, want in by_label.items():
            np.testing.assert_allclose(ratios(across_wind_runs[seed], label), want, rtol=1e-6,
                                       err_msg=f"seed {seed}, {label}")
