"""``lq`` and ``smpc`` on the true plant (plant FMU + master, :func:`scenarios.run.run_scenario`) under white
forces at every floor (the paper's setup) with the shipped scenario's 7200 s probe run, 600 s evaluated.

Under broadband forcing the damper's effect on the building is faint: the gate needs the long probe run to
deploy, and one evaluated draw needs 600 s to tell a 5-10 % gain (docs/decisions.md, tests).
"""

import numpy as np
import pytest
from predictive_testlib import WHITE, ratios, scenario

from scenarios.run import run_scenario

SEEDS = (0, 1, 2)
# a_75 may exceed passive by at most this fraction (see test_lq_and_smpc_on_white_noise_beat_passive)
A75_WHITE = 3e-4
GOLDEN = {  # seed: label: (RMS x_76 ratio, RMS a_75 ratio, peak |stroke| m)
    0: {"lq": (0.8878782294124687, 0.9999386657507395, 0.9717127097507466),
        "smpc": (0.8773137582029302, 0.9998698448524779, 0.9683738078538364)},
    1: {"lq": (0.9169310446723639, 0.9999950637623654, 0.6407174985728451),
        "smpc": (0.9039532753694669, 1.000004788354072, 0.6426660775167737)},
    2: {"lq": (0.8414123460617254, 0.9998990281408092, 0.5638967113709711),
        "smpc": (0.8322772785969923, 0.9998907940046029, 0.5973049728597258)},
}


@pytest.fixture(scope="module")
def white_noise_runs(tmp_path_factory):
    cache = tmp_path_factory.mktemp("fmu")
    out = {}
    for seed in SEEDS:
        ctrls = [{"kind": "lq"}, {"kind": "smpc", "horizon": 15, "control_horizon": 5}]
        res = run_scenario(scenario(WHITE, seed, ctrls, training=7200.0).replace(duration=600.0), None,
                           write=False, fmu_cache=cache)
        assert not res.errors
        out[seed] = res
        print(f"\nseed {seed}: " + "; ".join(f"{lb} {ratios(res, lb)!r}" for lb in ("lq", "smpc") if lb in res.info))
    return out


@pytest.mark.parametrize("seed", SEEDS)
def test_lq_and_smpc_on_white_noise_beat_passive(white_noise_runs, seed):
    """The predictor kinds deployed by the gate (no fallback) and below passive on RMS x_76 on every draw.
    The floor
    acceleration under white floor forces is the forces' direct feedthrough and the modes above the first,
    which a roof TMD cannot touch: a 9-17 % lower roof RMS lowers a_75 by 0.005-0.014 %, so the claim there is
    that the controllers do not make it worse by more than that share (twice the largest change, rounded
    up)."""
    res = white_noise_runs[seed]
    for label in ("lq", "smpc"):
        assert "fallback" not in res.info[label], res.info[label]
        x, a, _ = ratios(res, label)
        assert x < 1.0 and a <= 1.0 + A75_WHITE, (label, x, a, res.info[label])


def test_golden_figures_of_the_fixed_seeds(white_noise_runs):
    """The fixed-seed figures at numerical tolerance (deterministic runs, single-threaded BLAS)."""
    for seed, by_label in GOLDEN.items():
        for label, want in by_label.items():
            np.testing.assert_allclose(ratios(white_noise_runs[seed], label), want, rtol=1e-6,
                                       err_msg=f"seed {seed}, {label}")
