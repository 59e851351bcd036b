"""The shipped ``benchmark76-accelerometers`` on the true plant (FMUs + master): accelerometers on floors 50 and 75
and on the TMD, the stroke and its velocity, each with its sensor model. ``lq`` (its cost on the measured floor-75
acceleration) beats the passive TMD on the roof displacement and on floor 75's acceleration, and the clipped-LQG
reference runs its Kalman filter on the same readings. ``bench/bench_sensors.py`` measures ten bench draws."""

import numpy as np
import pytest

from scenarios import load
from scenarios.run import run_scenario

SEEDS = (21, 22)
# bench_sensors.py, fresh draws 185-194 (the shipped dither 0.6): lq over passive 0.832 +- 0.036 (roof; standard
# deviation 0.050 over the draws), worst 0.907; 0.834 +- 0.035 on floor 75's acceleration, worst 0.913. Each draw
# below 1 is the must-hold; the mean of two draws has a standard deviation of 0.036, so 0.95 is the bench mean plus
# 3.3 of them.
EACH, MEAN = 1.0, 0.95


@pytest.fixture(scope="module")
def runs(fmu_cache):
    base = load("benchmark76-accelerometers")
    kinds = tuple(k for k in base.controllers if k.label in ("passive", "lq", "clipped_lqg"))
    return [run_scenario(base.replace(seed=s, controllers=kinds), None, write=False, fmu_cache=fmu_cache)
            for s in SEEDS]


def _rms(a):
    return float(np.sqrt(np.mean(np.asarray(a) ** 2)))


def test_lq_on_the_accelerometers_beats_the_passive_tmd(runs):
    x, a = [], []
    for res in runs:
        assert res.errors == {} and "design" in res.info["lq"]  # the gate deployed a design on every draw
        assert res.info["lq"]["design"]["sensors"] == ["a_50", "a_75", "a_tmd", "stroke", "stroke_velocity"]
        p, q = res.responses["passive"], res.responses["lq"]
        x.append(_rms(q.displacement[:, 75]) / _rms(p.displacement[:, 75]))
        a.append(_rms(q.acceleration[:, 74]) / _rms(p.acceleration[:, 74]))
    assert max(x) < EACH and max(a) < EACH, (x, a)
    assert np.mean(x) < MEAN and np.mean(a) < MEAN, (x, a)


def test_the_reference_filters_the_same_readings_and_beats_passive(runs):
    for res in runs:
        p, r = res.responses["passive"], res.responses["clipped_lqg"]
        # bench draws 185-194: 0.805 +- 0.046, worst 0.893; the reference's claim here is that it runs on these
        # readings (accelerations with their feedthrough) and still controls
        assert _rms(r.displacement[:, 75]) / _rms(p.displacement[:, 75]) < EACH

