"""One FMU + master run per load family, each through run_scenario with the plant FMUs (white noise with the
paper's SMPC, an earthquake, along-wind with a failing controller, along-wind under FMI 3), sharing one
plant-FMU cache."""

import json

import numpy as np
import pytest
from scenario_testlib import short_scenario

from scenarios import scenario as scn
from scenarios.run import run_scenario


def test_paper_smpc_identifies_the_tmd_equation(tmp_path, fmu_cache):
    sc = short_scenario("benchmark76-whitenoise")
    sc = sc.replace(controllers=tuple(c for c in sc.controllers if c.kind == "paper_smpc"))
    res = run_scenario(sc, tmp_path, write=False, fmu_cache=fmu_cache)
    assert not res.errors
    # the SMPC's SDE has the TMD's physics in its 4th equation: k/m = 491.97 kN/m / 500 t = 0.9839 1/s^2
    f4 = res.sde.drift_terms[3]
    assert f4["x1"] == pytest.approx(0.9839, rel=0.05) and f4["x3"] == pytest.approx(-0.9839, rel=0.05)
    assert f4["x4*u1"] == pytest.approx(-1 / 500e3, rel=0.05)  # the damping departure acting on the TMD
    assert np.all(res.damping["paper_smpc"] >= 0.0) and np.all(res.damping["paper_smpc"] <= 208.6e3)
    # the paper's weights are now on the damping scaled by its half-range; R_u = 0 is the old behaviour exactly
    assert res.info["paper_smpc"]["R_u_physical"] == 0.0 and res.info["paper_smpc"]["R_du_physical"] == 0.0


def test_seismic_scenario_reports_seismic_criteria(tmp_path, fmu_cache):
    sc = scn.load("benchmark76-seismic")
    sc = sc.replace(duration=20.0, controllers=sc.controllers[:2])
    res = run_scenario(sc, tmp_path, figures=False, rrd=False, fmu_cache=fmu_cache)
    assert not res.errors and res.warmup == 0.0
    # an earthquake from rest: the building starts at rest
    assert np.all(res.responses["uncontrolled"].displacement[0] == 0.0)
    s = res.seismic["passive"]
    d = s.to_dict()
    assert d and all(np.isfinite(v) for v in d.values() if isinstance(v, float))
    assert "seismic" in json.loads((tmp_path / "results.json").read_text())


def test_a_failing_controller_keeps_what_was_recorded(tmp_path, monkeypatch, fmu_cache):
    from scenarios import controllers

    def explode(self, t):
        if t > 38.0:  # master time: 30 s of warm-up (passive, the law is not called), then 8 s
            raise RuntimeError("damper driver lost")
        return self.c_max

    monkeypatch.setattr(controllers.GroundhookDamping, "command", explode)
    sc = short_scenario("benchmark76-wind", controllers=scn.load("benchmark76-wind").controllers[:2])
    res = run_scenario(sc, tmp_path, figures=False, rrd=False, fmu_cache=fmu_cache)
    assert set(res.errors) == {"groundhook"} and "damper driver lost" in res.errors["groundhook"]
    # the run stopped near t = 8 s and keeps its samples up to there; the passive run is complete
    k = res.responses["groundhook"].displacement.shape[0]
    assert 790 <= k <= 802
    assert res.responses["passive"].displacement.shape[0] == 2001
    assert "groundhook" in res.criteria  # 8 s > skip of 5 s: evaluated on what exists
    assert "run groundhook failed" in (tmp_path / "criteria.txt").read_text()


def test_fmi3_fmus_give_the_same_runs_as_fmi2(tmp_path, fmu_cache):
    sc = scn.load("benchmark76-wind")
    sc = sc.replace(duration=5.0, skip=1.0, warmup=2.0, controllers=sc.controllers[:2])
    r2 = run_scenario(sc, tmp_path / "fmi2", figures=False, rrd=False, fmu_cache=fmu_cache)
    r3 = run_scenario(sc.replace(fmi_version="3.0"), tmp_path / "fmi3", figures=False, rrd=False,
                      fmu_cache=fmu_cache)
    for label in ("uncontrolled", "passive", "groundhook"):
        x2, x3 = r2.responses[label].displacement, r3.responses[label].displacement
        # one generated C core behind both FMI wrappers: identical arithmetic
        np.testing.assert_array_equal(x2, x3)
