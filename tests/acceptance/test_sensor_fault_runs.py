"""Sensors that fail 60 s into an ``lq`` run on the true plant (FMUs + master): the TMD's displacement sensor dead
(``lq`` trained with ``training.spare = ["x_tmd"]`` goes on with its design on the remaining sensors) and the
roof velocity reading NaN (the clip law needs it: passive). Detected within 5 s; no NaN reaches the plant.
``bench/bench_faults.py`` measures five bench draws of each."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scenario_testlib import C_NOMINAL, GUARDED

from scenarios.faults import parse_faults
from scenarios.run import run_scenario
from scenarios.scenario import parse

SHIPPED = Path(__file__).resolve().parents[2] / "scenarios" / "data" / "benchmark76-acrosswind.toml"
START = 60.0  # s after the warm-up
# The rest of the run from the fault on, over the passive TMD's (bench_faults.py, 5 bench draws):
# - the spare design (dead x_tmd): 0.786 +- 0.053, worst 0.843: 0.95 still fails a spare that gives the gain away;
# - passive after the detection (a NaN on v_76): 0.962 +- 0.084, 0.95-1.035 (two passive TMDs from different states
#   at the fault: the difference decays over the TMD's 20-30 s and its cross term with the load response goes
#   either way): 1.05 bounds that spread; the claim here is the fallback itself (commands, no NaN), below.
SPARE_BOUND, PASSIVE_BOUND = 0.95, 1.05


def _scenario(seed: int, fault: dict, spare: tuple[str, ...]):
    """The shipped scenario (its hour of service training), passive and lq only, the fault."""
    text = SHIPPED.read_text()
    text = text[:text.index("[[controllers]]")] + '[[controllers]]\nkind = "passive"\n[[controllers]]\nkind = "lq"\n'
    sc = parse(text, path=SHIPPED)
    return sc.replace(seed=seed, faults=parse_faults([fault]), training=dataclasses.replace(sc.training, spare=spare))


@pytest.fixture(scope="module", params=[(11, {"kind": "dead", "signal": "x_tmd", "start": START}, ("x_tmd",)),
                                        (12, {"kind": "nan", "signal": "v_76", "start": START}, ())],
                ids=["dead-x_tmd-spare", "nan-v_76-passive"])
def fault_run(request, fmu_cache):
    seed, fault, spare = request.param
    return fault, spare, run_scenario(_scenario(seed, fault, spare), None, write=False, fmu_cache=fmu_cache)


def _ratio(res, mask):
    xp, xl = res.responses["passive"].displacement[:, 75], res.responses["lq"].displacement[:, 75]
    return float(np.sqrt(np.mean(xl[mask] ** 2) / np.mean(xp[mask] ** 2)))


def test_the_fault_is_detected_within_5_s_and_handled(fault_run):
    fault, spare, res = fault_run
    info = res.info["lq"]
    assert "design" in info  # the gate deployed a design: the law ran until the fault
    ((t_det, signal, what, action),) = info["faults"]["detected"]
    assert signal == fault["signal"] and 0.0 <= t_det - START <= 5.0
    t, d = res.time, res.damping["lq"]
    assert _ratio(res, t < START) < 0.98  # the law worked before the fault (a fallback is a real change)
    assert np.all(np.isfinite(d)) and res.errors == {}
    rest = _ratio(res, t >= START)
    if spare:
        assert action.startswith("the design on x_76, v_76, v_tmd") and "order" in info["spares"]["x_tmd"]
        assert rest <= SPARE_BOUND
        assert not np.all(d[t >= t_det + 0.011] == res.damping["passive"][0])  # it keeps controlling
    else:
        assert action.startswith("passive") and what == "non-finite reading nan"
        assert np.all(d[t >= t_det + 0.011] == res.damping["passive"][0]) and rest <= PASSIVE_BOUND


# --------------------------------------------------------------------------- groundhook on a small along-wind run
# the guard in a controller that has no spare: a dead roof velocity and a NaN, 5 s into 12 s (flat_seconds 1 s)


@pytest.fixture(scope="module")
def fault_runs(tmp_path_factory):
    cache = tmp_path_factory.mktemp("fmus")
    out = {}
    for kind in ("dead", "nan"):
        sc = parse(GUARDED + f'[[faults]]\nkind = "{kind}"\nsignal = "v_76"\nstart = 5.0\n')
        out[kind] = run_scenario(sc, None, write=False, fmu_cache=cache)
    out["none"] = run_scenario(parse(GUARDED), None, write=False, fmu_cache=cache)
    return out


def test_a_dead_sensor_is_detected_and_the_rest_of_the_run_is_passive(fault_runs):
    res = fault_runs["dead"]
    (det,) = res.info["groundhook"]["faults"]["detected"]
    # detected flat_seconds (1 s) after the start at 5 s: the sensor's noise keeps a live reading moving
    assert det[0] == pytest.approx(6.0, abs=0.011) and det[1] == "v_76" and det[2].startswith("flat")
    d, t = res.damping["groundhook"], res.time
    passive = res.damping["passive"][0]  # the tuned damping, N s/m
    assert passive == pytest.approx(C_NOMINAL, rel=1e-6) and np.all(d[t >= 6.0 + 0.011] == passive)
    clean = fault_runs["none"]
    assert clean.info["groundhook"].get("faults") is None  # no [[faults]]: nothing reported
    assert np.array_equal(clean.damping["groundhook"][t < 5.0], d[t < 5.0])  # the same run until the fault
    assert not np.all(d[(t > 1.0) & (t < 5.0)] == d[1])  # and the law switched meanwhile


def test_a_nan_never_reaches_the_plant(fault_runs):
    res = fault_runs["nan"]
    (det,) = res.info["groundhook"]["faults"]["detected"]
    assert det[0] == pytest.approx(5.0, abs=1e-9) and det[2] == "non-finite reading nan"
    assert res.errors == {}  # the run completed
    d = res.damping["groundhook"]
    assert np.all(np.isfinite(d)) and np.all(d[res.time >= 5.0] == res.damping["passive"][0])
    assert np.all(np.isfinite(res.responses["groundhook"].displacement))
