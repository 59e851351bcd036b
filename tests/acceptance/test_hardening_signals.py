"""SIGTERM to a real ``masmpc run`` process (issue 22): like Ctrl-C, the manifest says ``interrupted``, the
lock is released, the exit code is 143, one line on stderr; for a scenario run and for an SSP system run. And a
sweep whose scheduler cannot be reached is refused before its folder exists."""

import json
import signal
import subprocess
import sys
import time

import pytest
from fmu_testlib import tower_ssp_system
from scenario_testlib import PASSIVE_4S, tmp_names

from scenarios.outputs import LOCK, read_manifest


def _start(cmd, cwd):
    # a test run in the background inherits SIGINT ignored; SIGTERM is what this test sends
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd,
                            preexec_fn=lambda: signal.signal(signal.SIGTERM, signal.SIG_DFL))


def _terminate(proc, ready):
    """Wait until ``ready(line)`` for a line of its stdout, send SIGTERM, return (exit code, stderr)."""
    try:
        for line in proc.stdout:
            if ready(line):
                break
        proc.send_signal(signal.SIGTERM)
        rc = proc.wait(timeout=120)  # a guard against a hang only
    finally:
        if proc.poll() is None:
            proc.kill()
    return rc, proc.stderr.read()


def test_sigterm_stops_a_scenario_run_marks_it_interrupted_and_exits_143(tmp_path):
    sc_file = tmp_path / "s.toml"
    sc_file.write_text(PASSIVE_4S)
    out = tmp_path / "out"
    proc = _start([sys.executable, "-u", "-m", "scenarios.cli", "run", str(sc_file), "--out", str(out),
                   "--duration", "600", "--no-figures", "--no-rrd"], tmp_path)
    rc, err = _terminate(proc, lambda line: "uncontrolled:" in line)  # the passive run (600 s) has started
    assert rc == 143, err
    assert err.count("\n") == 1 and "terminated (SIGTERM)" in err and "Traceback" not in err
    man = read_manifest(out)
    assert man.status == "interrupted" and not (out / LOCK).exists() and tmp_names(out) == []
    assert json.loads((out / "results.json").read_text())["incomplete"].startswith("interrupted")


@pytest.fixture
def tower_ssd(tmp_path):
    return tower_ssp_system(tmp_path)


def test_sigterm_stops_an_ssp_run_marks_it_interrupted_and_exits_143(tower_ssd, tmp_path):
    out = tmp_path / "out"
    proc = _start([sys.executable, "-u", "-m", "scenarios.cli", "run", str(tower_ssd), "--dt", "0.01",
                   "--duration", "100000", "--out", str(out), "--no-figures", "--no-rrd"], tmp_path)
    def running(line):
        # the system is read (that line), then the folder is taken before the master runs: wait for its
        # manifest, so that the signal reaches the run (a guard of 60 s against a hang, not a timing claim)
        if not line.startswith("system ssp_tower_quake.ssd"):
            return False
        deadline = time.monotonic() + 60
        while not (out / "run.json").is_file() and time.monotonic() < deadline:
            time.sleep(0.05)
        return True

    rc, err = _terminate(proc, running)
    assert rc == 143, err
    assert "terminated (SIGTERM)" in err and "Traceback" not in err
    man = read_manifest(out)
    assert man.kind == "ssp" and man.status == "interrupted" and not (out / LOCK).exists()


def test_an_unreachable_scheduler_is_refused_before_anything_is_written(tmp_path, monkeypatch, capsys):
    import socket

    from scenarios.cli import main
    from scenarios.studies.sweeps import engine

    with socket.socket() as s:  # a port nobody listens on (bound, then closed)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setattr(engine, "CONNECT_TIMEOUT", 2.0)  # the wait for the connection, shortened for the test
    sc_file = tmp_path / "s.toml"
    sc_file.write_text(PASSIVE_4S)
    out = tmp_path / "F"
    assert main(["sweep", str(sc_file), "--scheduler", f"tcp://127.0.0.1:{port}", "--out", str(out),
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "scheduler: cannot reach the Dask scheduler" in err
    assert not out.exists()
