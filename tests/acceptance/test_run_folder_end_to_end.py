"""A run's output folder end to end: a failed run, the refusal, --overwrite, and Ctrl-C (SIGINT) in the CLI."""

import json
import signal
import subprocess
import sys

import pytest
from scenario_testlib import PASSIVE_4S, file_names, tmp_names

from scenarios import ScenarioError
from scenarios import scenario as scn
from scenarios.outputs import LOCK, MANIFEST, read_manifest


@pytest.fixture
def sc_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(PASSIVE_4S)
    return path


@pytest.fixture
def sc(sc_file):
    return scn.load(sc_file)


def test_run_scenario_failure_then_refusal_then_overwrite(tmp_path, sc, monkeypatch):
    from scenarios import result_files
    from scenarios import run as run_mod

    cache, out = tmp_path / "cache", tmp_path / "out"

    def broken_rrd(*args, **kwargs):
        raise RuntimeError("rerun SDK missing")

    monkeypatch.setattr(result_files, "write_rrd", broken_rrd)
    with pytest.raises(RuntimeError, match="rerun SDK missing"):
        run_mod.run_scenario(sc, out, fmu_cache=cache)
    man = read_manifest(out)
    assert man.status == "failed: RuntimeError: rerun SDK missing"
    assert (out / "criteria.txt").read_text().startswith("INCOMPLETE: the run was failed: RuntimeError")
    assert json.loads((out / "results.json").read_text())["incomplete"].startswith("failed")
    assert {n for n, _ in man.files} >= {"criteria.txt", "results.json", "figures/time_histories.png"}
    assert tmp_names(out) == [] and not (out / LOCK).exists()
    monkeypatch.undo()

    with pytest.raises(ScenarioError, match="--overwrite"):
        run_mod.run_scenario(sc, out, fmu_cache=cache)
    res = run_mod.run_scenario(sc, out, fmu_cache=cache, overwrite=True, figures=False, rrd=False)
    assert read_manifest(out).status == "complete" and "passive" in res.criteria
    assert file_names(out) == {"criteria.txt", "results.json", MANIFEST}  # the failed run's figures are gone

    from scenarios import controllers

    def explode(self, t):
        if t > 2.0:
            raise RuntimeError("damper driver lost")
        return self.c

    monkeypatch.setattr(controllers.PassiveDamping, "command", explode)
    res = run_mod.run_scenario(sc, out, fmu_cache=cache, overwrite=True, figures=False, rrd=False)
    assert set(res.errors) == {"passive"}  # a run that failed: its results written, the manifest says so
    assert read_manifest(out).status.startswith("failed: run passive: ") and "damper driver lost" in \
        read_manifest(out).status


def test_sigint_stops_the_run_marks_it_interrupted_and_exits_130(tmp_path, sc_file):
    from scenarios.cli import main

    out = tmp_path / "out"
    cmd = [sys.executable, "-u", "-m", "scenarios.cli", "run", str(sc_file), "--out", str(out), "--duration",
           "600", "--no-figures", "--no-rrd"]
    # a test run launched in the background inherits SIGINT ignored, and so would the child: restore the default
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        for line in proc.stdout:
            if "uncontrolled:" in line:  # the uncontrolled run is finished, the passive run started (600 s of
                break  # simulated time: seconds of work, while the signal follows within milliseconds)
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=120)  # a guard against a hang only (the passive run alone is far longer)
    finally:
        if proc.poll() is None:
            proc.kill()
    err = proc.stderr.read()
    assert rc == 130, err
    # the signal stopped the passive run part-way: the finished uncontrolled run is timed, the passive run has no
    # criteria (it never finished; its stage's time up to the signal is recorded too) -- what "stops the run"
    # means without a wall clock; how fast it stops is a figure, not a claim here
    summary = json.loads((out / "results.json").read_text())
    assert "run uncontrolled" in summary["timings_s"] and "passive" not in summary["criteria"]
    assert summary["incomplete"].startswith("interrupted")
    assert "interrupted" in err and "Traceback" not in err
    man = read_manifest(out)
    assert man.status == "interrupted" and not (out / LOCK).exists() and tmp_names(out) == []
    listed = {n for n, _ in man.files}
    assert {"fmu/b76_tmd.fmu", "fmu/b76_bare.fmu", "criteria.txt", "results.json"} <= listed
    assert (out / "criteria.txt").read_text().startswith("INCOMPLETE: the run was interrupted")
    assert main(["run", str(sc_file), "--out", str(out), "--duration", "2"]) == 2  # refused: not --overwrite
