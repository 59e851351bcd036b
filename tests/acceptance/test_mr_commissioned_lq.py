"""``lq`` through the MR damper on the true plant (plant FMU + MR damper FMU + master): its predictor on the damper's
measured force, trained for an hour in service after a commissioning run at the damping bounds, never worse than the
tuned damping through the clipped-optimal law by more than the measured spread of its passed designs. ``bench/bench_mr_controllers.py`` measures ten bench draws."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from scenarios import load
from scenarios.controllers import CONTROLLER_KINDS
from scenarios.run import run_scenario
from scenarios.training_spec import TrainingSpec

REPO = Path(__file__).resolve().parents[2]

SEEDS = (31, 32)
# bench_mr_controllers.py, fresh draws 175-184: lq over the tuned law 0.988 +- 0.011, worst 1.000 (the gate refused on
# 5, the tuned law then runs: exactly 1). The designs it passed on draws 160-169 and 175-184 gave 0.896-1.000 and on
# the shipped seed 1.024 (the gate's predicted ratio is optimistic by +0.057 on average over those 12, standard
# deviation 0.05). Without the commissioning passed designs lost 1.080 and 1.144 (draws 162, 165). So each draw's
# bound is 1.05: the worst measured pass plus half that deviation, below what the ideal range's designs lost.
EACH = 1.05


@pytest.fixture(scope="module")
def runs(fmu_cache):
    base = load(REPO / "docs" / "benchmark76-mr.toml")
    kinds = (*[k for k in base.controllers if k.label in ("passive", "passive_off")], CONTROLLER_KINDS["lq"](label="lq"))
    training = TrainingSpec(source="service", duration=3600.0, dither=0.3, probe_hold=0.5, commissioning=120.0)
    return [run_scenario(base.replace(seed=s, controllers=kinds, training=training,
                                      damper=dataclasses.replace(base.damper, identified=True)),
                         None, write=False, fmu_cache=fmu_cache) for s in SEEDS]


def _ratio(res, label):
    x = res.responses[label].displacement[:, 75]
    p = res.responses["passive"].displacement[:, 75]
    return float(np.sqrt(np.mean(x**2)) / np.sqrt(np.mean(p**2)))


def test_lq_through_the_commissioned_mr_damper_is_never_worse_than_the_tuned_law(runs):
    lq = [_ratio(res, "lq") for res in runs]
    print(f"\nlq through the commissioned MR damper over the tuned law, seeds {SEEDS}: {lq}; "
          f"{[res.info['lq'].get('gate', '')[:40] for res in runs]}")
    assert all(res.errors == {} for res in runs)
    assert max(lq) <= EACH, lq
    # the control: the bound is one a damper setting breaks (passive-off over the tuned law, bench draws 160-169 and
    # 175-184: 0.955-1.376, above 1.05 on 17 of 20)
    off = [_ratio(res, "passive_off") for res in runs]
    print(f"passive-off over the tuned law: {off}")
    assert max(off) > EACH, off
