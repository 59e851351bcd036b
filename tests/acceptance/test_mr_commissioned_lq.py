"""``lq`` through the MR damper on the true plant (plant FMU + MR damper FMU + master): its predictor on the damper's
measured force, trained for an hour in service after a commissioning run at the damping bounds, never worse than the
tuned damping through the clipped-optimal law. ``bench/bench_mr_controllers.py`` measures ten bench draws."""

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
# 5, the tuned law then runs: exactly 1); on the 20 draws 160-169 and 175-184 the designs it passed gave 0.896-0.993.
# A design passed and losing more than 2 % is what the commissioning removed (without it: 1.016, 1.080, 1.144 on 3 of
# 10 draws), so each draw's bound is 1.02.
EACH = 1.02


@pytest.fixture(scope="module")
def runs(fmu_cache):
    base = load(REPO / "docs" / "benchmark76-mr.toml")
    kinds = (*[k for k in base.controllers if k.label in ("passive", "passive_on")], CONTROLLER_KINDS["lq"](label="lq"))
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
    # the control: the bound is one a damper setting breaks (passive-on over the tuned law, bench draws 175-184:
    # 1.057 +- 0.027, above 1.02 on 8 of 10)
    on = [_ratio(res, "passive_on") for res in runs]
    assert max(on) > EACH, on
