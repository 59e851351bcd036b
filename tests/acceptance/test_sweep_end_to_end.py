"""Sweeps end to end on a local Dask cluster: the rows equal run_scenario case by case (bit for bit), a killed
sweep resumes with only the missing cases, a controller that raises is one row with its error."""

import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from dataclasses import dataclass

import pyarrow.parquet as pq
import pytest
from sweep_testlib import GRID, GRID_ARGS, TINY, stable_rows

from scenarios import ScenarioError
from scenarios.cli import main
from scenarios.controllers import CONTROLLER_KINDS, Built, ControllerKind, PassiveDamping
from scenarios.outputs import LOCK
from scenarios.sweeps.cases import METRICS, case_seed


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("sweep") / "tiny.toml"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def client2():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        yield client


@pytest.fixture(scope="module")
def full(tiny, client2, tmp_path_factory):
    from scenarios.sweeps import sweep

    out = tmp_path_factory.mktemp("full")
    return sweep(tiny, GRID, seeds=2, client=client2, out=out)


_BASELINE = textwrap.dedent("""
    import json, sys
    from scenarios import load, run_scenario
    path, cases, tmp, swept = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3], sys.argv[4]
    out = {}
    for i, (cid, point, seed) in enumerate(cases):
        sc = load(path).with_keys({**point, "seed": seed})
        # the first case exports its own FMUs into tmp/fmu, the others load those the sweep's workers built
        res = run_scenario(sc, tmp, write=False, fmu_cache=None if i == 0 else swept)
        out[cid] = {lab: c.criteria for lab, c in res.criteria.items()}
        out[cid]["roof"] = float((res.responses["passive"].displacement[:, 75] ** 2).mean() ** 0.5)
    print(json.dumps(out))
""")


def test_sweep_equals_run_scenario_case_by_case(tiny, full, tmp_path):
    import dask

    rows = full.rows()
    assert full.ok and full.n_cases == 8 and full.n_run == 8 and len(rows) == 8 * 3
    assert [r["controller"] for r in rows[:3]] == ["uncontrolled", "passive", "groundhook"]
    seeds = {(r["load.mean_speed"], r["tmd.mass"], r["seed_index"]): r["run_seed"] for r in rows}
    assert seeds[(12, 4e5, 0)] == seeds[(18, 5e5, 0)] == case_seed(7, 0) != seeds[(12, 4e5, 1)]
    cases = list({r["case"]: [r["case"], {k: r[k] for k in GRID}, r["run_seed"]] for r in rows}.values())
    # the workers run with Dask's single-threaded BLAS (distributed.nanny.pre-spawn-environ): the FMU export's
    # matrices depend on the BLAS thread count in their last bits, so the baseline runs in the same setting
    env = {**os.environ, **{k: str(v) for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items()}}
    proc = subprocess.run([sys.executable, "-c", _BASELINE, str(tiny), json.dumps(cases), str(tmp_path),
                           str(full.out / "fmu")],
                          env=env, capture_output=True, text=True, timeout=600, check=True)
    ref = json.loads(proc.stdout)
    for r in rows:
        if r["controller"] == "uncontrolled":
            continue
        for j in (f"J{i}" for i in range(1, 13)):
            assert r[j] == ref[r["case"]][r["controller"]][j], (r["case"], r["controller"], j)  # bit for bit
        if r["controller"] == "passive":
            assert math.isclose(r["rms_roof_displacement"], ref[r["case"]]["roof"], rel_tol=1e-12)  # same sum
    assert (full.out / "figures").is_dir() and len(full.summary) > 0 and len(full.paired) > 0


def test_interrupted_sweep_resumes_with_only_the_missing_cases(tiny, full, client2, tmp_path):
    from scenarios.sweeps import sweep

    out = tmp_path / "killed"
    parts = out / "results.parquet"
    cmd = [sys.executable, "-m", "scenarios.cli", "sweep", str(tiny), *GRID_ARGS, "--seeds", "2", "--workers", "1",
           "--out", str(out), "--fmu-dir", str(full.out / "fmu"), "--no-progress", "--no-figures"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:
            if parts.is_dir() and len(list(parts.glob("case-*.parquet"))) >= 2:
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the driver and its cluster's processes (its own session)
        proc.wait(timeout=60)
    done = len(list(parts.glob("case-*.parquet")))
    assert 2 <= done < 8, f"{done} cases finished before the kill"
    # kill -9 leaves the sweep's lock: reported with its pid, never broken silently (issue 22); removed as the
    # message says, the same call resumes
    with pytest.raises(ScenarioError, match=rf"stale lock of the run of pid \d+.*remove .*{LOCK}"):
        sweep(tiny, GRID, seeds=2, client=client2, out=out, fmu_dir=full.out / "fmu")
    (out / LOCK).unlink()
    again = sweep(tiny, GRID, seeds=2, client=client2, out=out, fmu_dir=full.out / "fmu")
    assert again.n_resumed == done and again.n_run == 8 - done and again.ok
    assert stable_rows(again.rows()) == stable_rows(full.rows())
    on_disk = pq.read_table(parts).to_pylist()
    assert len(on_disk) == 24 and sorted(r["case"] for r in on_disk) == sorted(r["case"] for r in full.rows())
    csv_lines = (out / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + 24  # rewritten in grid order, no duplicate or cut line
    assert sweep(tiny, GRID, seeds=2, client=client2, out=out).n_run == 0  # nothing left to do


class _Exploding(PassiveDamping):
    def command(self, t):
        if t >= 7.0:  # 2 s after the switch-on at the end of the 5 s warm-up
            raise RuntimeError("boom")
        return self.c


@dataclass(frozen=True)
class _Explode(ControllerKind):
    name = "explode"
    summary = "raises 2 s into the run (a test kind)"

    def build(self, ctx):
        return Built(_Exploding("ctrl", ctx.plant.c_nominal))


@dataclass(frozen=True)
class _Broken(ControllerKind):
    name = "broken"
    summary = "cannot be built (a test kind)"

    def build(self, ctx):
        raise RuntimeError("no design")


def test_a_controller_that_raises_is_one_row_with_its_error(tiny, tmp_path, monkeypatch, capsys):
    from distributed import Client, LocalCluster

    from scenarios.sweeps import sweep

    monkeypatch.setitem(CONTROLLER_KINDS, "explode", _Explode)
    monkeypatch.setitem(CONTROLLER_KINDS, "broken", _Broken)
    path = tmp_path / "explode.toml"
    path.write_text(TINY + '[[controllers]]\nkind = "explode"\n[[controllers]]\nkind = "broken"\n')
    out, fmus = tmp_path / "out", tmp_path / "fmu"
    # worker threads in this process see the test's controller kind
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        res = sweep(path, None, seeds=1, client=client, out=out, fmu_dir=fmus)  # exported here
        rows = {r["controller"]: r for r in res.rows()}
        assert list(rows) == ["uncontrolled", "passive", "groundhook", "explode", "broken"]
        assert "boom" in rows["explode"]["error"] and rows["explode"]["J1"] is None  # raised mid-run
        assert "no design" in rows["broken"]["error"] and rows["broken"]["J3"] is None  # raised at build
        for label in ("passive", "groundhook"):
            assert rows[label]["error"] is None
            assert all(rows[label][m] is not None for m in METRICS)
        assert rows["uncontrolled"]["error"] is None and rows["uncontrolled"]["rms_roof_displacement"] > 0
        assert res.failed == (rows["explode"]["case"],) and not res.ok and res.complete
        j1 = {r["controller"]: r for r in res.summary.to_pylist() if r["metric"] == "J1"}
        assert j1["explode"]["n"] == 0 and j1["explode"]["n_failed"] == 1 and j1["passive"]["n"] == 1
        again = sweep(path, None, seeds=1, client=client, out=out, fmu_dir=fmus)
        assert again.n_run == 0 and again.failed == res.failed  # a failure is a result: not rerun ...
        # a scheduler address: the workers may not share this machine's files, so each exports the FMUs
        # into its own temporary folder (here the test's, for the in-process worker)
        monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
        argv = ["sweep", str(path), "--scheduler", cluster.scheduler_address, "--out", str(out), "--retry-failed",
                "--no-progress"]
        assert main(argv) == 1  # ... unless asked; it fails again: exit code 1
        assert "1 run now" in capsys.readouterr().out
        assert len(list(tmp_path.glob("masmpc-fmu-cache-*/b76_tmd-*/b76_tmd.fmu"))) == 1
