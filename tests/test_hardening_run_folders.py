"""Run folders after issue 22: nothing deleted that no manifest lists, no symbolic link followed out of the
folder for a write or a delete, only our own temporaries cleaned, one folder object (lock, manifest, SIGTERM)
for every command that writes a folder, listed names read inside the folder only. The SIGTERM of a real
command line process is in ``tests/acceptance/test_hardening_signals.py``."""

import json
import os
import signal
import threading

import pytest
from fmu_testlib import tower_ssp_system
from scenario_testlib import PASSIVE_4S, file_names

from scenarios import ScenarioError
from scenarios import scenario as scn
from scenarios.cli import main
from scenarios.outputs import LOCK, MANIFEST, RunFolder, read_manifest, remove_run
from scenarios.view import find_recording


@pytest.fixture
def sc(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(PASSIVE_4S)
    return scn.load(path)


def _run_with(out, sc, files=()):
    """A finished scenario run's folder listing ``files`` (name -> text)."""
    with RunFolder(out, scenario=sc) as f:
        for name, text in dict(files).items():
            f.write_text(name, text)
    return read_manifest(out)


# --------------------------------------------------------------------------- 1. only what a manifest lists
def test_overwrite_of_a_folder_of_user_files_without_manifest_is_refused_and_deletes_nothing(tmp_path, capsys):
    # the report's case: figures/holiday.png and my.rrd of the user's own, no run.json, --overwrite
    out = tmp_path / "F"
    (out / "figures").mkdir(parents=True)
    (out / "figures" / "holiday.png").write_bytes(b"my holiday")
    (out / "my.rrd").write_bytes(b"my recording")
    scenario = tmp_path / "s.toml"
    scenario.write_text(PASSIVE_4S)
    assert main(["run", str(scenario), "--out", str(out), "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "without a manifest" in err and "move them away" in err
    assert (out / "figures" / "holiday.png").read_bytes() == b"my holiday"
    assert (out / "my.rrd").read_bytes() == b"my recording"
    assert not (out / MANIFEST).exists() and not (out / LOCK).exists()


def test_overwrite_refuses_any_unlisted_file_and_a_run_never_replaces_one(tmp_path, sc):
    out = tmp_path / "F"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ScenarioError, match=r"holds files that no run.json lists \(notes.txt\).*nothing there is "
                                            r"touched"):
        RunFolder(out, scenario=sc, overwrite=True).__enter__()
    (out / "criteria.md").write_text("mine too")
    with RunFolder(out, scenario=sc) as f:  # without --overwrite: written beside the user's files ...
        f.write_text("results.json", "{}")
        with pytest.raises(ScenarioError, match=r"'criteria.md' exists .* no run.json lists it"):
            f.write_text("criteria.md", "ours")  # ... but never over one of them
    assert (out / "notes.txt").read_text() == "mine" and (out / "criteria.md").read_text() == "mine too"


def test_a_symbolic_link_out_of_the_folder_is_never_followed_for_a_delete(tmp_path, sc):
    shared = tmp_path / "shared"
    shared.mkdir()
    (shared / "b76_tmd.fmu").write_bytes(b"someone's FMU")
    out = tmp_path / "F"
    _run_with(out, sc, {"fmu/b76_tmd.fmu": "ours", "results.json": "{}"})
    (out / "fmu" / "b76_tmd.fmu").unlink()
    (out / "fmu").rmdir()
    (out / "fmu").symlink_to(shared, target_is_directory=True)  # F/fmu -> a folder outside
    with pytest.raises(ScenarioError, match=r"'fmu/b76_tmd.fmu' is reached through the symbolic link .*fmu"):
        RunFolder(out, scenario=sc, overwrite=True).__enter__()
    with pytest.raises(ScenarioError, match="symbolic link"):
        remove_run(out)
    assert (shared / "b76_tmd.fmu").read_bytes() == b"someone's FMU"
    assert (out / "results.json").is_file()  # refused before anything was removed


def test_a_symbolic_link_out_of_the_folder_is_never_followed_for_a_write(tmp_path, sc):
    shared = tmp_path / "shared"
    shared.mkdir()
    out = tmp_path / "F"
    out.mkdir()
    (out / "fmu").symlink_to(shared, target_is_directory=True)
    with RunFolder(out, scenario=sc) as f:
        with pytest.raises(ScenarioError, match="symbolic link"):
            f.write_text("fmu/b76_tmd.fmu", "x")
        with pytest.raises(ScenarioError, match="symbolic link"), f.writing_folder("fmu/sub"):
            pass
        with pytest.raises(ScenarioError, match="symbolic link"):
            f.path("fmu")  # a folder others write into (a sweep's FMU cache)
    assert list(shared.iterdir()) == []


def test_only_our_own_temporaries_are_cleaned_up(tmp_path, sc):
    out = tmp_path / "F"
    out.mkdir()
    (out / ".notes.tmp-keep.txt").write_text("a hidden file of the user's")  # the old pattern matched it
    (out / "figures").mkdir()
    (out / "figures" / ".x.tmp-123.png").write_text("not ours either")
    ours = out / f".masmpc-tmp-{os.getpid()}-0123abcd-results.json"
    ours.write_text("{half")
    with RunFolder(out, scenario=sc):
        pass
    assert (out / ".notes.tmp-keep.txt").is_file() and (out / "figures" / ".x.tmp-123.png").is_file()
    assert not ours.exists()  # an interrupted write of ours: removed under the lock
    _run_with(tmp_path / "G", sc, {"a.txt": "x"})
    (tmp_path / "G" / ".notes.tmp-keep.txt").write_text("kept")
    with RunFolder(tmp_path / "G", scenario=sc, overwrite=True):
        pass
    assert (tmp_path / "G" / ".notes.tmp-keep.txt").read_text() == "kept"


# --------------------------------------------------------------------------- 2. one folder object for all
@pytest.mark.parametrize("first, second", [("scenario", "ssp"), ("sweep", "ssp"), ("ssp", "scenario"),
                                           ("reproduce", "sweep"), ("ssp", "ssp")])
def test_a_folder_of_another_command_is_refused_unchanged(tmp_path, sc, first, second):
    from scenarios.outputs import RunIdentity

    def identity(kind):
        return RunIdentity(name=kind, file=None, sha256=kind, hashed="table")

    out = tmp_path / "F"
    with RunFolder(out, kind=first, identity=identity(first)) as f:
        f.write_text("summary.json", "{}")
    before = (out / MANIFEST).read_bytes()
    with pytest.raises(ScenarioError, match=r"holds the .*--overwrite"):
        RunFolder(out, kind=second, identity=identity("other"), resume=True).__enter__()
    assert (out / MANIFEST).read_bytes() == before and not (out / LOCK).exists()


def _in_main_thread():
    return threading.current_thread() is threading.main_thread()


@pytest.mark.skipif(not _in_main_thread(), reason="a signal handler is set in the main thread only")
def test_sigterm_marks_the_manifest_interrupted_and_releases_the_lock(tmp_path, sc):
    from scenarios.outputs import Terminated

    class NotHandled(Exception):
        pass

    def outside(signum, frame):  # this test's own handler: what SIGTERM does outside the folder
        raise NotHandled

    previous = signal.signal(signal.SIGTERM, outside)
    try:
        out = tmp_path / "F"
        with pytest.raises(Terminated), RunFolder(out, scenario=sc) as f:
            f.write_text("criteria.txt", "partial")
            os.kill(os.getpid(), signal.SIGTERM)  # a real signal to this process; its handler runs at once
            raise AssertionError("SIGTERM did not interrupt the block")
        man = read_manifest(out)
        assert man.status == "interrupted" and man.files == (("criteria.txt", 7),) and not (out / LOCK).exists()
        assert signal.getsignal(signal.SIGTERM) is outside  # the previous handler is back
        with pytest.raises(NotHandled):
            os.kill(os.getpid(), signal.SIGTERM)
            raise AssertionError("SIGTERM did not reach the previous handler")
    finally:
        signal.signal(signal.SIGTERM, previous)


# --------------------------------------------------------------------------- SSP runs through the folder
@pytest.fixture(scope="module")
def tower_ssd(tmp_path_factory):
    """tests/data/ssp_tower_quake.ssd beside a three-floor tower with a TMD and a ground motion (about 1 s)."""
    return tower_ssp_system(tmp_path_factory.mktemp("tower"))


def _ssp(ssd, out, *extra):
    return main(["run", str(ssd), "--dt", "0.01", "--out", str(out), "--no-rrd", "--no-figures", *extra])


def test_an_ssp_run_writes_a_manifest_and_refuses_another_runs_folder(tower_ssd, tmp_path, sc, capsys):
    out = tmp_path / "ssp"
    assert _ssp(tower_ssd, out) == 0
    man = read_manifest(out)
    assert man.kind == "ssp" and man.complete and dict(man.files).keys() == {"responses.npz", "summary.json"}
    assert not (out / LOCK).exists()
    assert _ssp(tower_ssd, out) == 2  # the same folder again: refused, needs --overwrite
    assert "holds the SSP run of system 'ssp_tower_quake'" in capsys.readouterr().err
    # the report's case: an SSP run into a scenario run's folder exited 0 and overwrote its files
    run = tmp_path / "run"
    _run_with(run, sc, {"summary.json": "the run's", "figures/profiles.png": "png"})
    before = {n: (run / n).read_bytes() for n in (MANIFEST, "summary.json", "figures/profiles.png")}
    assert _ssp(tower_ssd, run) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds the run of scenario 't'" in err and "--overwrite" in err
    assert {n: (run / n).read_bytes() for n in before} == before
    assert _ssp(tower_ssd, run, "--overwrite") == 0  # only that run's listed files are replaced
    assert read_manifest(run).kind == "ssp" and not (run / "figures").exists()


def test_two_ssp_runs_into_one_folder_at_once_one_is_refused_by_the_lock(tower_ssd, tmp_path, sc, capsys):
    from scenarios.outputs import file_identity

    out = tmp_path / "ssp"
    with RunFolder(out, kind="ssp", identity=file_identity(tower_ssd)):  # the first run, still writing
        assert _ssp(tower_ssd, out) == 2
        assert f"is in use by the run of pid {os.getpid()}" in capsys.readouterr().err
        assert not (out / "summary.json").exists()


def test_an_ssp_run_into_a_sweep_folder_is_refused(tower_ssd, tmp_path, sc, capsys):
    from scenarios.sweeps.store import SweepStore, sweep_folder

    out = tmp_path / "sweep"
    manifest = {"scenario": sc.table, "keys": []}
    with sweep_folder(out, manifest, {}, name="t") as f:
        SweepStore(f, manifest, {})
    before = file_names(out)
    assert _ssp(tower_ssd, out) == 2
    assert "holds the sweep of scenario 't'" in capsys.readouterr().err and file_names(out) == before


# --------------------------------------------------------------------------- 3. listed names stay inside
def test_view_refuses_a_listed_recording_outside_the_folder(tmp_path, sc):
    secret = tmp_path / "secret.rrd"
    secret.write_bytes(b"not yours")
    out = tmp_path / "a" / "b"
    _run_with(out, sc, {"t.rrd": "rrd"})
    man = json.loads((out / MANIFEST).read_text())
    man["files"] = [{"name": "../../secret.rrd", "size": 9}]
    (out / MANIFEST).write_text(json.dumps(man))
    with pytest.raises(ScenarioError, match=r"files: expected a relative file name .*'\.\./\.\./secret\.rrd'"):
        find_recording(out)
    man["files"] = [{"name": "t.rrd", "size": 3}]
    (out / MANIFEST).write_text(json.dumps(man))
    (out / "t.rrd").unlink()
    (out / "t.rrd").symlink_to(secret)  # a listed name that is a link out of the folder
    with pytest.raises(ScenarioError, match=r"'t.rrd' is a symbolic link out of the folder"):
        find_recording(out)


def test_view_cli_refuses_the_traversal_in_one_line(tmp_path, sc, capsys):
    out = tmp_path / "a" / "b"
    _run_with(out, sc, {"t.rrd": "rrd"})
    man = json.loads((out / MANIFEST).read_text())
    man["files"] = [{"name": "../../secret.rrd", "size": 9}]
    (out / MANIFEST).write_text(json.dumps(man))
    assert main(["view", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "../../secret.rrd" in err


@pytest.mark.parametrize("name", ["../victim.txt", "fmu/../../victim.txt", "/etc/passwd"])
def test_overwrite_and_resume_refuse_a_listed_name_outside_the_folder(tmp_path, sc, name):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    out = tmp_path / "F"
    _run_with(out, sc, {"results.json": "{}"})
    man = json.loads((out / MANIFEST).read_text())
    man["files"].append({"name": name, "size": 4})
    (out / MANIFEST).write_text(json.dumps(man))
    before = (out / MANIFEST).read_bytes()
    with pytest.raises(ScenarioError, match="expected a relative file name"):
        RunFolder(out, scenario=sc, overwrite=True).__enter__()
    with pytest.raises(ScenarioError, match="expected a relative file name"):
        RunFolder(out, scenario=sc, resume=True).__enter__()  # the same run continued
    assert victim.read_text() == "keep" and (out / "results.json").is_file()
    assert (out / MANIFEST).read_bytes() == before and not (out / LOCK).exists()


def test_reproduce_refuses_a_folder_with_unlisted_files_of_its_names_before_running(tmp_path):
    from scenarios.reproduce import reproduce

    out = tmp_path / "repro"
    out.mkdir()
    (out / "noise_response.png").write_bytes(b"the user's figure")
    with pytest.raises(ScenarioError, match=r"holds noise_response.png, which no run.json lists"):
        reproduce(["noise"], seeds=1, out=out)
    assert (out / "noise_response.png").read_bytes() == b"the user's figure" and not (out / MANIFEST).exists()
