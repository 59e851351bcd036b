"""``lq`` through the MR damper on the 20-storey test tower (tests/data/tower20.csv): the commissioning run's range,
drawn from the run's own commissioning stream, is the range its predictor is identified, designed and gated in and
the range its deployed command stays in. Moved from the unit set (tests/test_scenarios_mr.py: a run of several
seconds); the commissioning itself is tested there."""

from __future__ import annotations

import numpy as np
import pytest
from tower20_scenario import DAMPER, MR_TOWER, parse_tower

import scenarios as scn
from scenarios import training_stage
from scenarios.run_master import run_seeds

TRAINING = ('[training]\nduration = 120.0\nsource = "service"\ndither = 0.3\ncommissioning = 60.0\n'
            'min_order = 2\nmax_order = 4\n')
TEXT = (MR_TOWER.replace("[training]\nduration = 60.0\n", TRAINING) + DAMPER + "identified = true\n"
        + '[[controllers]]\nkind = "passive"\n[[controllers]]\nkind = "lq"\n')


@pytest.fixture(scope="module")
def lq_run(fmu_cache):
    """The scenario, its result, its log lines and the commissioning calls of its run: ``(args, kwargs, bounds)``,
    recorded by a wrapper around :func:`scenarios.commissioning.commission` (no second commissioning run)."""
    sc = parse_tower(TEXT)
    calls, lines = [], []
    commission = training_stage.commission

    def recorded(*args, **kwargs):
        bounds = commission(*args, **kwargs)
        calls.append((args, kwargs, bounds))
        return bounds

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(training_stage, "commission", recorded)
        res = scn.run_scenario(sc, None, write=False, fmu_cache=fmu_cache, log=lines.append)
    return sc, res, lines, calls


def test_lq_through_the_mr_damper_trains_designs_and_commands_in_the_commissioned_range(lq_run):
    sc, res, lines, calls = lq_run
    ((args, kwargs, band),) = calls  # one commissioning run, before the training
    plant = args[1].building.plant  # commission(sc, assembly, fmus, ...)
    # drawn from the run's own commissioning stream, for training.commissioning seconds
    stream = run_seeds(sc.seed).commissioning
    assert (kwargs["seed"].entropy, kwargs["seed"].spawn_key) == (stream.entropy, stream.spawn_key)
    assert kwargs["seconds"] == 60.0 and band.measured
    # the model's range is the commissioning run's, not the TMD's bounds
    pm = res.models["predictor"]
    assert (pm.c_min, pm.c_max) == (band.c_min, band.c_max) != (plant.c_min, plant.c_max)
    assert any("commissioning: 60 s of random holds" in line for line in lines)
    # the deployed command (a design, or the tuned damping when the gate refuses) stays in that range, which the
    # report states either way
    assert res.info["lq"]["damping_range"] == [band.c_min, band.c_max]
    c = np.asarray(res.runs["lq"].damping)
    assert np.all((c >= band.c_min) & (c <= band.c_max))
