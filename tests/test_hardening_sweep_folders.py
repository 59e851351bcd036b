"""Sweep folders after issue 22: a ``--scheduler`` that is not an address is refused in one line before
anything is written; resuming a folder whose sweep.json or a listed case file is garbage is refused in one
line naming the file (exit 2), and the folder is left as it was."""

import json
import re

import pytest
from sweep_testlib import TINY

from scenarios import scenario as scn
from scenarios.cli import main
from scenarios.outputs import LOCK, MANIFEST


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


@pytest.mark.parametrize("address", ["nope", "http://host:8786", "tcp://", "tcp://host:99999", "inproc://", ""])
def test_a_scheduler_that_is_not_an_address_is_refused_and_leaves_nothing(tiny, tmp_path, capsys, address):
    out = tmp_path / "F"
    assert main(["sweep", str(tiny), "--scheduler", address, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "scheduler: expected a Dask scheduler address" in err and repr(address) in err
    assert not out.exists()  # refused before the folder was made


def _finished_sweep(tiny, out):
    """A sweep folder as ``masmpc sweep tiny.toml --out out`` leaves it (one draw, no varied key)."""
    from scenarios.sweeps.store import SweepStore, sweep_folder

    sc = scn.load(tiny)
    manifest = {"scenario": sc.table, "path": str(sc.path), "keys": [], "values": {}, "seeds": 1}
    with sweep_folder(out, manifest, {}, name=sc.name) as f:
        SweepStore(f, manifest, {})
        f.write_text("results.parquet/case-abc.parquet", "PAR1 a case file cut short")
    return f


@pytest.mark.parametrize("victim, garbage, match", [
    ("sweep.json", "{not json", r"sweep.json: expected the sweep's record \(a JSON object"),
    ("sweep.json", "[1, 2]", r"sweep.json: expected the sweep's record .*a JSON list"),
    ("results.parquet/case-abc.parquet", None, r"case-abc.parquet: expected a finished case's Parquet file"),
])
def test_resuming_a_sweep_with_garbage_is_refused_in_one_line(tiny, tmp_path, capsys, victim, garbage, match):
    out = tmp_path / "F"
    _finished_sweep(tiny, out)
    if garbage is not None:
        (out / victim).write_text(garbage)
        (out / "results.parquet" / "case-abc.parquet").unlink()  # only the one garbage file
        man = json.loads((out / MANIFEST).read_text())
        man["files"] = [f for f in man["files"] if "case-" not in f["name"]]
        (out / MANIFEST).write_text(json.dumps(man))
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert main(["sweep", str(tiny), "--out", str(out), "--no-progress", "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert re.search(match, err), err
    assert "--overwrite" in err  # says how to proceed
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before and not (out / LOCK).exists()
