"""Floor 75's accelerometer dies 60 s into a run of the shipped ``benchmark76-accelerometers`` (FMUs + master):
detected within 5 s, ``lq`` goes on with its spare design on floor 50's accelerometer (``training.spare``), and the
rest of the run is at most 2 % worse than passive. ``bench/bench_faults.py --scenario benchmark76-accelerometers
--signal a_75 --spare a_75`` measures five bench draws."""

import numpy as np

from scenarios import load
from scenarios.faults import parse_faults
from scenarios.run import run_scenario


def _rms(a):
    return float(np.sqrt(np.mean(np.asarray(a) ** 2)))


def test_a_dead_floor_75_accelerometer_leaves_lq_on_floor_50s(fmu_cache):
    # bench_faults.py --scenario benchmark76-accelerometers --signal a_75 --spare a_75 (bench draws 170-174): the rest
    # of the run 0.806 +- 0.074 of passive, worst 0.880 (passive after the detection instead: worst 1.044); the
    # must-hold is 1.02 (at most 2 % worse than passive), here on one more draw
    base = load("benchmark76-accelerometers")
    kinds = tuple(k for k in base.controllers if k.label in ("passive", "lq"))
    start = 60.0
    sc = base.replace(seed=24, controllers=kinds, faults=parse_faults([{"kind": "dead", "signal": "a_75",
                                                                        "start": start}]))
    res = run_scenario(sc, None, write=False, fmu_cache=fmu_cache)
    ((t_det, signal, _what, action),) = res.info["lq"]["faults"]["detected"]
    assert signal == "a_75" and 0.0 <= t_det - start <= 5.0
    assert action.startswith("the design on a_50, a_tmd, stroke, stroke_velocity")
    t = res.time
    rest = t >= start
    p, q = res.responses["passive"].displacement[:, 75], res.responses["lq"].displacement[:, 75]
    assert _rms(q[rest]) / _rms(p[rest]) <= 1.02
