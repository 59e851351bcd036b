"""``lq`` trained as the shipped across-wind scenario is (an hour of service under the passive TMD with a
dither of 0.3 of the damping half-range) on the true plant (plant FMU + master,
:func:`scenarios.run.run_scenario`): deployed, below passive and near the full-knowledge reference.

The claim "within 0.02 of the reference on the paired mean" rests on ``bench/bench_service.py training``
(10 draws of the bench stream that nothing was chosen on: +0.009 +- 0.024); here a bound from that spread
on 3 fixed draws guards it.
"""

import numpy as np
import pytest
from predictive_testlib import ACROSS, ratios, scenario

from scenarios.run import run_scenario

SEEDS = (0, 1, 2)
# lq minus the reference (RMS x_76 over passive), measured on 10 draws of the bench stream with 180 s runs:
# paired mean +0.009, standard deviation 0.034 per draw
GAP_MEAN, GAP_SD = 0.009, 0.034
GOLDEN = {  # seed: label: (RMS x_76 ratio, RMS a_75 ratio, peak |stroke| m)
    0: {"lq": (0.8354244862205623, 0.8165926750161202, 0.7762345898314359),
        "clipped_lqg": (0.8577555374259568, 0.8590164544274365, 0.8678302177416063)},
    1: {"lq": (0.8125282317066885, 0.8155192672269358, 0.7479340433549382),
        "clipped_lqg": (0.813525251402108, 0.805077799639781, 0.7398451071037303)},
    2: {"lq": (0.8486811562032455, 0.8577873043202668, 1.1702030849774026),
        "clipped_lqg": (0.8767034547589014, 0.872543181815647, 1.0518478618373595)},
}


@pytest.fixture(scope="module")
def service_runs(tmp_path_factory):
    cache = tmp_path_factory.mktemp("fmu")  # the plant FMUs are the same for every seed: exported once
    out = {}
    for seed in SEEDS:
        res = run_scenario(scenario(ACROSS, seed, [{"kind": "lq"}, {"kind": "clipped_lqg"}], service=True), None,
                           write=False, fmu_cache=cache)
        assert not res.errors
        out[seed] = res
        print(f"\nseed {seed}: " + "; ".join(f"{lb} {ratios(res, lb)!r}" for lb in ("lq", "clipped_lqg")))
    return out


@pytest.mark.parametrize("seed", SEEDS)
def test_lq_trained_in_service_is_deployed_and_beats_passive(service_runs, seed):
    res = service_runs[seed]
    assert "fallback" not in res.info["lq"], res.info["lq"]
    x, a, _ = ratios(res, "lq")
    assert x < 1.0 and a < 1.0, (x, a)


def test_lq_trained_in_service_is_near_the_full_knowledge_reference(service_runs):
    gaps = [ratios(res, "lq")[0] - ratios(res, "clipped_lqg")[0] for res in service_runs.values()]
    # the mean of 3 draws: at most the measured mean plus 3 standard deviations of a 3-draw mean (0.068); the
    # 600 s probe of the previous default (+0.065 on the draws, +0.075 with 3600 s of probe on the
    # bench's) would come near it, a controller that lost its model would not pass
    assert np.mean(gaps) <= GAP_MEAN + 3 * GAP_SD / np.sqrt(len(gaps)), gaps


def test_golden_figures_of_the_fixed_seeds(service_runs):
    """The fixed-seed figures at numerical tolerance (deterministic runs, single-threaded BLAS)."""
    for seed, by_label in GOLDEN.items():
        for label, want in by_label.items():
            np.testing.assert_allclose(ratios(service_runs[seed], label), want, rtol=1e-6, err_msg=f"seed {seed}, {label}")
