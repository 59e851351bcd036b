"""scenarios.outputs: run folders that never mix runs or look complete when they are not (atomic writes, the
manifest, the lock, ``--overwrite``). The end-to-end runs into a folder (a failed run, Ctrl-C) are in
``tests/acceptance/test_run_folder_end_to_end.py``."""

import hashlib
import json
import os
import subprocess
import sys
from datetime import UTC, datetime
from importlib.metadata import version
from pathlib import Path

import pytest
from scenario_testlib import MINIMAL, PASSIVE_4S, file_names, tmp_names, write_scenario

from scenarios import ScenarioError
from scenarios import run as run_module
from scenarios import scenario as scn
from scenarios.outputs import LOCK, MANIFEST, RunFolder, read_manifest, remove_run, scenario_digest


@pytest.fixture
def sc_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(PASSIVE_4S)
    return path


@pytest.fixture
def sc(sc_file):
    return scn.load(sc_file)


# --------------------------------------------------------------------------- atomic writes and the manifest
def test_atomic_writes_leave_no_temporary_files(tmp_path, sc):
    out = tmp_path / "out"
    with RunFolder(out, scenario=sc) as f:
        f.write_text("criteria.txt", "J1 0.5\n")
        with f.writing("sde.json") as tmp:
            assert tmp.parent == out and tmp.name.startswith(".") and not (out / "sde.json").exists()
            tmp.write_text("{}")
        with f.writing_folder("figures") as d:
            assert d.parent == out
            (d / "a.png").write_bytes(b"png")
            (d / "b.png").write_bytes(b"png2")
        assert (out / LOCK).is_file()  # held while the run writes
    assert file_names(out) == {"criteria.txt", "sde.json", "figures", "figures/a.png", "figures/b.png", MANIFEST}
    assert (out / "figures" / "b.png").read_bytes() == b"png2"


def test_a_writer_that_fails_leaves_the_old_file_and_no_temporary(tmp_path, sc):
    out = tmp_path / "out"
    with RunFolder(out, scenario=sc) as f:
        f.write_text("results.json", "old")
        with pytest.raises(RuntimeError, match="disk"), f.writing("results.json") as tmp:
            tmp.write_text("half of the new")
            raise RuntimeError("disk full")
        assert (out / "results.json").read_text() == "old"
        assert tmp_names(out) == []


def test_manifest_contents(tmp_path, sc, sc_file):
    out = tmp_path / "out"
    before = datetime.now(UTC).replace(microsecond=0)
    with RunFolder(out, scenario=sc) as f:
        running = read_manifest(out)
        assert running.status == "running" and running.ended is None  # written at the start
        f.write_text("criteria.txt", "12345")
        f.write_text("sub/x.txt", "ab")
    man = json.loads((out / MANIFEST).read_text())
    assert man["status"] == "complete" and man["format"] == "masmpc-run/1"
    assert man["scenario"] == "t" and man["seed"] == sc.seed and man["package_version"] == version("masmpc")
    # the scenario is exactly its file: the hash is that of the file's bytes
    assert man["scenario_hashed"] == "file"
    assert man["scenario_sha256"] == hashlib.sha256(sc_file.read_bytes()).hexdigest()
    assert man["files"] == [{"name": "criteria.txt", "size": 5}, {"name": "sub/x.txt", "size": 2}]
    started, ended = datetime.fromisoformat(man["started"]), datetime.fromisoformat(man["ended"])
    assert started.utcoffset().total_seconds() == 0 and before <= started <= ended
    assert not (out / LOCK).exists()


def test_scenario_digest_of_overrides_and_of_code(sc):
    changed = sc.replace(duration=2.0)  # a --duration override: the file no longer describes the run
    d = scenario_digest(changed)
    assert d.of == "table" and d != scenario_digest(sc)
    assert scenario_digest(sc.replace(duration=2.0)) == d  # deterministic
    built = scn.parse_table(dict(sc.table))  # built in code: no file
    assert scenario_digest(built).of == "table"


@pytest.mark.parametrize(("exc", "status"), [
    (KeyboardInterrupt(), "interrupted"),
    (RuntimeError("solver\ndiverged"), "failed: RuntimeError: solver diverged"),  # one line
    (ScenarioError("training.window: too short"), "failed: training.window: too short"),
])
def test_status_of_a_run_that_raises(tmp_path, sc, exc, status):
    out = tmp_path / "out"
    with pytest.raises(type(exc)), RunFolder(out, scenario=sc) as f:
        f.write_text("criteria.txt", "partial")
        raise exc
    man = read_manifest(out)
    assert man.status == status and man.ended is not None and not man.complete
    assert man.files == (("criteria.txt", 7),)  # what it wrote stays listed
    assert not (out / LOCK).exists()


def test_fail_marks_the_run_failed(tmp_path, sc):
    with RunFolder(tmp_path, scenario=sc) as f:
        f.fail("run groundhook: damper driver lost")
    assert read_manifest(tmp_path).status == "failed: run groundhook: damper driver lost"


# --------------------------------------------------------------------------- one run per folder
def test_second_run_refuses_then_overwrite_removes_only_the_old_runs_files(tmp_path, sc):
    out = tmp_path / "out"
    with RunFolder(out, scenario=sc) as f:  # a run with an SMPC: its SDE, results, figures
        f.write_text("sde.json", "{}")
        f.write_text("results.json", "{}")
        with f.writing_folder("figures") as d:
            (d / "a.png").write_bytes(b"png")
    (out / "notes.txt").write_text("mine")  # the user's file
    with pytest.raises(ScenarioError, match=r"out: .*out holds the run of scenario 't'.*--overwrite"):
        RunFolder(out, scenario=sc).__enter__()
    assert (out / "sde.json").is_file() and not (out / LOCK).exists()  # refused before anything changed
    with RunFolder(out, scenario=sc, overwrite=True) as f:  # a run without an SMPC
        f.write_text("results.json", '{"new": 1}')
    assert file_names(out) == {"results.json", "notes.txt", MANIFEST}  # no stale sde.json, no old figures
    assert read_manifest(out).files == (("results.json", 10),)


def test_a_folder_of_a_run_without_manifest_is_refused_and_never_cleared(tmp_path, sc):
    out = tmp_path / "old"
    (out / "fmu").mkdir(parents=True)
    names = ("criteria.txt", "sde.json", "t.rrd", "fmu/b76_tmd.fmu", "data.csv")
    for name in names:
        (out / name).write_text("x")
    for overwrite in (False, True):  # no manifest lists them: not ours to remove, even with --overwrite
        with pytest.raises(ScenarioError, match=r"files of an earlier run without a manifest \(criteria.txt.*"
                                                r"move them away"):
            RunFolder(out, scenario=sc, overwrite=overwrite).__enter__()
    assert file_names(out) == {*names, "fmu"} and not (out / LOCK).exists()


def test_overwrite_never_removes_outside_the_folder(tmp_path, sc):
    out = tmp_path / "out"
    with RunFolder(out, scenario=sc) as f:
        f.write_text("results.json", "{}")
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    man = json.loads((out / MANIFEST).read_text())
    man["files"].append({"name": "../victim.txt", "size": 4})  # a tampered manifest
    (out / MANIFEST).write_text(json.dumps(man))
    with pytest.raises(ScenarioError, match=r"files: expected a relative file name .*'\.\./victim\.txt'"):
        remove_run(out)
    assert victim.read_text() == "keep"


@pytest.mark.parametrize("name", ["../x.txt", os.path.join(os.sep, "x.txt"), ".hidden", "a/../../b", "", "run.json"])
def test_file_names_must_stay_in_the_folder(tmp_path, sc, name):
    with RunFolder(tmp_path, scenario=sc) as f, pytest.raises(ScenarioError, match="name"):
        f.write_text(name, "x")


def _sweep(path, sc, *, overwrite=False, name="t"):
    from scenarios.sweeps.store import SweepStore, sweep_folder

    manifest = {"scenario": {**sc.table, "name": name}, "keys": ["seed"]}
    folder = sweep_folder(path, manifest, {"seed": "int"}, name=name, overwrite=overwrite)
    return folder, lambda: SweepStore(folder, manifest, {"seed": "int"})


def test_a_sweep_folder_is_not_a_run_folder(tmp_path, sc):
    sweep_dir, run_dir = tmp_path / "sweep", tmp_path / "run"
    folder, store = _sweep(sweep_dir, sc)
    with folder:
        store()
    with pytest.raises(ScenarioError, match=r"holds the sweep of scenario 't'.*--overwrite"):
        RunFolder(sweep_dir, scenario=sc).__enter__()
    with RunFolder(run_dir, scenario=sc) as f:
        f.write_text("results.json", "{}")
    folder, store = _sweep(run_dir, sc)
    with pytest.raises(ScenarioError, match=r"holds the run of scenario 't'.*--overwrite"):
        folder.__enter__()
    folder, store = _sweep(run_dir, sc, overwrite=True)
    with folder:
        store()
    assert not (run_dir / "results.json").exists() and (run_dir / "sweep.json").is_file()
    assert read_manifest(run_dir).kind == "sweep"


def test_sweep_overwrite_starts_afresh(tmp_path, sc):
    folder, store = _sweep(tmp_path, sc)
    with folder:
        store().add("c1", [{"case": "c1", "seed": 1}])
    folder, store = _sweep(tmp_path, sc, name="u")
    with pytest.raises(ScenarioError, match="another scenario.*--overwrite"):
        folder.__enter__()
    folder, store = _sweep(tmp_path, sc, name="u", overwrite=True)
    with folder:
        assert store().finished() == {} and not (tmp_path / "results.csv").exists()
    assert json.loads((tmp_path / "sweep.json").read_text())["scenario"]["name"] == "u"


# --------------------------------------------------------------------------- the lock
def test_a_locked_folder_is_refused(tmp_path, sc):
    with RunFolder(tmp_path, scenario=sc), pytest.raises(ScenarioError, match=rf"in use by the run of pid "
                                                                                rf"{os.getpid()}"):
        RunFolder(tmp_path, scenario=sc).__enter__()
    assert not (tmp_path / LOCK).exists()  # released by its owner only


def test_a_stale_lock_names_its_pid_and_how_to_remove_it(tmp_path, sc):
    import socket

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # its pid is free now (reuse within the test is practically impossible)
    (tmp_path / LOCK).write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname(), "started": "x"}))
    with pytest.raises(ScenarioError, match=rf"stale lock of the run of pid {dead.pid}.*remove .*\.masmpc\.lock"):
        RunFolder(tmp_path, scenario=sc).__enter__()
    assert (tmp_path / LOCK).is_file()  # reported, never removed silently


# --------------------------------------------------------------------------- through run_scenario and the CLI


# an existing folder in which no file can be created, even by root (permission bits do not stop root)
UNWRITABLE = Path("/proc/self")


@pytest.mark.skipif(not UNWRITABLE.is_dir(), reason="needs /proc")
def test_run_scenario_into_an_unwritable_folder_is_refused_before_anything_is_built(tmp_path, nothing_built):
    sc = scn.load(write_scenario(tmp_path, MINIMAL))
    with pytest.raises(ScenarioError, match=f"out: cannot create the lock {UNWRITABLE}/.masmpc.lock"):
        run_module.run_scenario(sc, UNWRITABLE)
