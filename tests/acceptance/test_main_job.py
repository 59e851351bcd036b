"""The main job end to end (benchmark76-acrosswind, shortened: every shipped controller, the predictor's training
and gate, the files of a run) and ``masmpc run`` on a scenario file."""

import json

import numpy as np
import pytest
from scenario_testlib import MINIMAL, short_scenario

from scenarios.cli import main
from scenarios.report import read_rrd_entities
from scenarios.run import run_scenario


def test_main_job_end_to_end(tmp_path):
    sc = short_scenario()
    res = run_scenario(sc, tmp_path, log=None)
    assert not res.errors
    labels = {"passive", "groundhook", "lq", "smpc", "clipped_lqg"}
    assert set(res.responses) == labels | {"uncontrolled"} and set(res.criteria) == labels
    n = int(round(20.0 / 0.01)) + 1
    assert all(r.displacement.shape == (n, 76) for r in res.responses.values())
    # the evaluation starts after the warm-up: the building is already moving at t = 0
    assert res.warmup == 30.0 and res.time[0] == pytest.approx(0.0) and res.time[-1] == pytest.approx(20.0)
    assert np.abs(res.responses["uncontrolled"].displacement[0, 75]) > 1e-4
    # the tuned TMD must reduce the roof response of the building it was tuned for: J3 < 1
    assert res.criteria["passive"].J3 < 1.0
    # the commands stay in the damper's range [0, 3 c_opt]
    for label in labels - {"passive"}:
        assert np.all(res.damping[label] >= 0.0) and np.all(res.damping[label] <= 208.6e3)
    assert len(np.unique(res.damping["groundhook"])) == 2
    np.testing.assert_allclose(res.damping["passive"], 69530.857, rtol=1e-6)
    # the predictor was identified and either deployed or replaced by the passive TMD, said so either way
    assert "predictor" in res.models and res.models["predictor"].fit.order in range(10, 21)
    assert "rho" in res.info["lq"] or "fallback" in res.info["lq"]
    # files
    summary = json.loads((tmp_path / "results.json").read_text())
    assert set(summary["criteria"]) == labels and summary["warmup_s"] == 30.0
    assert "J1" in (tmp_path / "criteria.txt").read_text()
    assert (tmp_path / "predictor.json").is_file() and (tmp_path / "fmu" / "b76_tmd.fmu").is_file()
    pngs = sorted(p.name for p in (tmp_path / "figures").glob("*.png"))
    assert pngs == ["criteria.png", "device.png", "profiles.png", "time_histories.png"]
    rows = read_rrd_entities(res.files["rrd"])
    # 0.05 s per recorded sample over 20 s: 401 rows per signal; every run has its displacement table
    for label in labels | {"uncontrolled"}:
        assert rows[f"/runs/{label}/displacement"] == 401
    assert rows["/runs/lq/damping"] == 401 and "/runs/uncontrolled/damping" not in rows


def test_cli_run_writes_results_and_exit_codes(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(MINIMAL)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--duration", "10", "--no-rrd"]) == 0
    out = capsys.readouterr().out
    assert "criteria against the uncontrolled building (evaluated from t = 5 s to 10 s" in out
    assert (tmp_path / "out" / "results.json").is_file() and (tmp_path / "out" / "figures").is_dir()
    assert not (tmp_path / "out" / "t.rrd").exists()
    assert main(["run", "no-such-scenario"]) == 2
    assert "expected a shipped name" in capsys.readouterr().err
