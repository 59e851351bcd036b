"""Output folders after the review of issue 22: a file of the user's in the way of one of a command's outputs is
refused when the folder is claimed (before any work), an interrupted ``reproduce`` lists what its experiment
wrote (so the rerun is accepted), a sweep lists its cases in one manifest write and reads each finished case
once, and ``masmpc sweep`` exits 2 only when it was refused before it started."""

import json

import pytest
from scenario_testlib import PASSIVE_4S
from sweep_testlib import TINY

from scenarios import ScenarioError
from scenarios import scenario as scn
from scenarios.cli import main
from scenarios.outputs import LOCK, MANIFEST, RunFolder, RunIdentity, read_manifest
from scenarios.reproduce import EXPERIMENTS, ExperimentResult, Row, reproduce

_IDENT = RunIdentity(name="t", file=None, sha256="ab", hashed="table")


@pytest.fixture
def sc(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(PASSIVE_4S)
    return scn.load(path)


def _sweep(path, sc, *, overwrite=False):
    from scenarios.sweeps.store import SweepStore, sweep_folder

    manifest = {"scenario": sc.table, "keys": ["seed"]}
    folder = sweep_folder(path, manifest, {"seed": "int"}, name="t", overwrite=overwrite)
    return folder, lambda: SweepStore(folder, manifest, {"seed": "int"})


def _snapshot(root):
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in root.rglob("*") if p.is_file()}


# --------------------------------------------------------------------------- a file in the way: refused at the claim
@pytest.mark.parametrize("kind, name", [("sweep", "summary.csv"), ("sweep", "paired.csv"),
                                        ("sweep", "results.parquet/case-x.parquet"), ("ssp", "summary.json"),
                                        ("ssp", "responses.npz")])
def test_a_users_file_in_the_way_of_an_output_is_refused_before_any_work(tmp_path, kind, name):
    out = tmp_path / "F"
    (out / name).parent.mkdir(parents=True)
    (out / name).write_text("the user's")
    with pytest.raises(ScenarioError, match=rf"holds {name}, which no run.json lists and which this command "
                                            "writes.*move them away"):
        RunFolder(out, kind=kind, identity=_IDENT).__enter__()
    assert _snapshot(out) == {name: b"the user's"}  # no manifest, no lock: untouched


def test_a_file_in_the_way_is_refused_on_resume_and_on_overwrite_and_nothing_is_removed(tmp_path, sc):
    out = tmp_path / "F"
    folder, store = _sweep(out, sc)
    with folder:
        store().add("c1", [{"case": "c1", "seed": 1}])
    (out / "summary.csv").write_text("the user's")  # after the sweep: no manifest lists it
    before = _snapshot(out)
    folder, _ = _sweep(out, sc)  # the same sweep continued
    with pytest.raises(ScenarioError, match="holds summary.csv, which no run.json lists"):
        folder.__enter__()
    folder, _ = _sweep(out, sc, overwrite=True)  # the listed files would go, this one not
    with pytest.raises(ScenarioError, match="holds summary.csv, which no run.json lists"):
        folder.__enter__()
    assert _snapshot(out) == before and not (out / LOCK).exists()


def test_files_a_manifest_lists_or_that_match_no_output_are_accepted(tmp_path, sc):
    out = tmp_path / "F"
    out.mkdir()
    (out / "notes.txt").write_text("the user's")  # no output of a sweep: a folder without manifest takes it
    (out / ".summary.csv").write_text("hidden")  # never one of our names
    folder, store = _sweep(out, sc)
    with folder:
        store()
        folder.write_text("summary.csv", "ours")
    folder, _ = _sweep(out, sc)
    with folder:  # summary.csv is listed now: the rerun is accepted
        pass
    assert (out / "notes.txt").read_text() == "the user's" and (out / "summary.csv").read_text() == "ours"


@pytest.mark.parametrize("outputs, match", [("a.csv", "expected a sequence"), (["*/x.png"], "last part"),
                                            (["../x"], "relative file name")])
def test_outputs_must_be_names_inside_the_folder(tmp_path, outputs, match):
    with pytest.raises(ScenarioError, match=f"outputs: .*{match}"):
        RunFolder(tmp_path, kind="ssp", identity=_IDENT, outputs=outputs)


# --------------------------------------------------------------------------- reproduce: interrupted, then rerun
def _experiment(written, *, interrupt):
    """A stand-in of an experiment: writes ``written`` (name -> text) into ``out``, then is interrupted or returns."""
    def run(*, seeds, out, seed, log):
        for name, text in written.items():
            (out / name).write_text(text)
        if interrupt:
            raise KeyboardInterrupt
        return ExperimentResult("noise", [Row.text("q", "x", definition="d")], figures=[out / "noise_errors.png"],
                                seeds=seeds)
    return run


def test_an_interrupted_reproduce_lists_what_its_experiment_wrote_and_the_rerun_is_accepted(tmp_path, monkeypatch):
    out = tmp_path / "R"
    written = {"noise_errors.png": "a figure", "noise_seeds.csv": "a per-seed table"}
    monkeypatch.setitem(EXPERIMENTS, "noise", _experiment(written, interrupt=True))
    with pytest.raises(KeyboardInterrupt):
        reproduce(["noise"], seeds=1, out=out)
    man = read_manifest(out)
    assert man.status == "interrupted" and {n for n, _ in man.files} == set(written)
    monkeypatch.setitem(EXPERIMENTS, "noise", _experiment(written, interrupt=False))
    reproduce(["noise"], seeds=1, out=out)  # before the fix: refused (noise_errors.png listed by no run.json)
    man = read_manifest(out)
    assert man.status == "complete"
    assert {n for n, _ in man.files} == {*written, "noise.csv", "noise.md"}


def test_reproduce_refuses_any_unlisted_file_of_its_names_before_running(tmp_path, monkeypatch):
    out = tmp_path / "R"
    out.mkdir()
    (out / "satmd_seeds.csv").write_text("the user's")  # not a figure: refused all the same
    ran = []
    monkeypatch.setitem(EXPERIMENTS, "satmd", lambda **kw: ran.append(kw))
    with pytest.raises(ScenarioError, match="holds satmd_seeds.csv, which no run.json lists"):
        reproduce(["satmd"], seeds=1, out=out)
    assert not ran and _snapshot(out) == {"satmd_seeds.csv": b"the user's"}


# --------------------------------------------------------------------------- the manifest's cost per file
def test_listed_ahead_files_cost_no_manifest_write_and_unwritten_ones_are_dropped(tmp_path, monkeypatch):
    from scenarios import outputs

    calls = []
    real = outputs.package_version
    monkeypatch.setattr(outputs, "package_version", lambda: calls.append(1) or real())
    with RunFolder(tmp_path / "F", kind="sweep", identity=_IDENT) as f:
        names = [f"results.parquet/case-{i}.parquet" for i in range(5)]
        f.expect(names)
        listed = (f.root / MANIFEST).read_bytes()
        for name in names[:3]:
            f.write_text(name, "x")
        assert (f.root / MANIFEST).read_bytes() == listed  # the writes did not rewrite it
        assert {d["name"] for d in json.loads(listed)["files"]} == set(names)  # a superset before the renames
    assert {n for n, _ in read_manifest(tmp_path / "F").files} == set(names[:3])
    assert len(calls) == 1  # the version is read once per folder, not per manifest write


def test_a_case_listed_but_never_written_is_run_again_not_refused(tmp_path, sc):
    out = tmp_path / "F"
    folder, store = _sweep(out, sc)
    with folder:
        s = store()
        s.add("c1", [{"case": "c1", "seed": 1}])
        s.expect(["c2"])  # listed, then a kill -9 before its file is renamed into place
        man = folder.manifest
    (out / MANIFEST).write_text(json.dumps(man.to_dict()))  # the manifest as the kill left it
    assert "results.parquet/case-c2.parquet" in {n for n, _ in read_manifest(out).files}
    folder, store = _sweep(out, sc)
    with folder:
        assert list(store().finished()) == ["c1"]


def test_resume_reads_each_finished_case_once(tmp_path, sc, monkeypatch):
    from scenarios.studies.sweeps import store as store_module

    out = tmp_path / "F"
    folder, store = _sweep(out, sc)
    with folder:
        s = store()
        for c in ("c1", "c2", "c3"):
            s.add(c, [{"case": c, "seed": 1}])
    reads = []
    real = store_module._read_case
    monkeypatch.setattr(store_module, "_read_case", lambda root, name, sch: reads.append(name) or real(root, name, sch))
    folder, store = _sweep(out, sc)
    with folder:
        rows = store().finished()
    assert sorted(rows) == ["c1", "c2", "c3"] and rows["c2"][0]["case"] == "c2"
    assert sorted(reads) == [f"results.parquet/case-{c}.parquet" for c in ("c1", "c2", "c3")]  # once each


# --------------------------------------------------------------------------- masmpc sweep: refused 2, started 1
def test_sweep_cli_exits_1_for_an_error_after_it_started_and_2_when_refused(tmp_path, capsys, monkeypatch):
    from scenarios.studies.sweeps import engine

    tiny = tmp_path / "tiny.toml"
    tiny.write_text(TINY)

    def broken(*args, **kwargs):
        raise ScenarioError("cluster: a failure after the start")

    monkeypatch.setattr(engine, "_execute", broken)
    out = tmp_path / "F"
    assert main(["sweep", str(tiny), "--out", str(out), "--no-progress", "--workers", "1"]) == 1
    assert "cluster: a failure after the start" in capsys.readouterr().err
    assert read_manifest(out).status == "failed: cluster: a failure after the start"
    (out / "paired.csv").write_text("the user's")  # now refused when the folder is claimed
    before = _snapshot(out)
    assert main(["sweep", str(tiny), "--out", str(out), "--no-progress", "--workers", "1"]) == 2
    assert "holds paired.csv, which no run.json lists" in capsys.readouterr().err
    assert _snapshot(out) == before
