"""A roof sensor that dies, and one that reads NaN, 60 s into an ``lq`` run on the true plant (FMUs + master):
detected within 5 s, the rest of the run within 2 % of the passive TMD, no NaN reaching the plant (two draws;
``bench/bench_faults.py`` measures five on the bench stream)."""

from pathlib import Path

import numpy as np
import pytest

from scenarios.faults import parse_faults
from scenarios.run import run_scenario
from scenarios.scenario import parse

SHIPPED = Path(__file__).resolve().parents[2] / "scenarios" / "data" / "benchmark76-acrosswind.toml"
START = 60.0  # s after the warm-up
# The rest of the run from the fault on is passive after the detection (1 s for a flat reading, at once for a
# NaN): what is left over passive is the law's last second and the TMD's transient from the last command. On the
# bench (bench_faults.py, 5 draws) it was 1.000-1.00x; 1.02 is the bound.
REST_BOUND = 1.02


def _scenario(seed: int, fault: dict):
    """The shipped scenario (its hour of service training), passive and lq only, the fault."""
    text = SHIPPED.read_text()
    text = text[:text.index("[[controllers]]")] + '[[controllers]]\nkind = "passive"\n[[controllers]]\nkind = "lq"\n'
    sc = parse(text, path=SHIPPED)
    return sc.replace(seed=seed, faults=parse_faults([fault]))


@pytest.fixture(scope="module", params=[(11, {"kind": "dead", "signal": "x_76", "start": START}),
                                        (12, {"kind": "nan", "signal": "v_76", "start": START})],
                ids=["dead-x_76", "nan-v_76"])
def fault_run(request, fmu_cache):
    seed, fault = request.param
    return fault, run_scenario(_scenario(seed, fault), None, write=False, fmu_cache=fmu_cache)


def test_the_fault_is_detected_within_5_s_and_the_rest_is_passive(fault_run):
    fault, res = fault_run
    info = res.info["lq"]
    assert "design" in info  # the gate deployed a design: the law ran until the fault
    (det,) = info["faults"]["detected"]
    assert det[1] == fault["signal"] and 0.0 <= det[0] - START <= 5.0
    t = res.time
    xp, xl = res.responses["passive"].displacement[:, 75], res.responses["lq"].displacement[:, 75]
    rest = np.sqrt(np.mean(xl[t >= START] ** 2) / np.mean(xp[t >= START] ** 2))
    before = np.sqrt(np.mean(xl[t < START] ** 2) / np.mean(xp[t < START] ** 2))
    assert rest <= REST_BOUND
    assert before < 0.98  # the law did work before the fault (so passive afterwards is a real fallback)
    d = res.damping["lq"]
    assert np.all(np.isfinite(d)) and np.all(d[t >= det[0] + 0.011] == res.damping["passive"][0])
    assert res.errors == {}
