"""Fuzz test of the state files a command reads back from its folder (issue 22): mutated ``run.json``,
``sweep.json`` and case files give a manifest, a resumed sweep or a ScenarioError naming the file, nothing
else; and a mutated manifest never makes ``--overwrite`` remove a file outside the folder or one it does not
list. Seeded: every case is reproducible from its (seed, index), printed on a failure. The default set runs
a few dozen cases; ``tests/acceptance/test_hardening_state_fuzz_many.py`` runs more."""

import json

import numpy as np
import pytest
from scenario_testlib import PASSIVE_4S

from scenarios import ScenarioError
from scenarios import scenario as scn
from scenarios.outputs import MANIFEST, RunFolder, read_manifest


def _value(rng):
    """A random JSON value: numbers of every scale and sign, strings (names out of the folder), containers."""
    return [None, True, -1, 0, 2**70, 1e308, -0.0, "", "x", "../outside.txt", "/etc/passwd", "a/../../b",
            ".hidden", "run.json", [], [1, "a"], {}, {"name": 3}, {"name": "../x", "size": "big"},
            "\x00", "figures/../../x.png", {"name": "ok.txt", "size": None}][int(rng.integers(22))]


def _mutate_json(obj, rng):
    """``obj`` with one random edit: a value replaced, a key deleted or added, a list entry replaced."""
    obj = json.loads(json.dumps(obj))
    holders = []

    def walk(o):
        if isinstance(o, dict):
            holders.append(o)
            for v in o.values():
                walk(v)
        elif isinstance(o, list):
            holders.append(o)
            for v in o:
                walk(v)

    walk(obj)
    h = holders[int(rng.integers(len(holders)))]
    if isinstance(h, dict) and h:
        key = list(h)[int(rng.integers(len(h)))]
        if rng.random() < 0.2:
            del h[key]
        else:
            h[key] = _value(rng)
    elif isinstance(h, list) and h:
        h[int(rng.integers(len(h)))] = _value(rng)
    elif isinstance(h, list):
        h.append(_value(rng))
    return obj


def _mutate_bytes(data: bytes, rng) -> bytes:
    pick = int(rng.integers(3))
    if pick == 0:  # truncated
        return data[: int(rng.integers(len(data) + 1))]
    b = bytearray(data)
    for _ in range(int(rng.integers(1, 8))):  # flipped bytes
        b[int(rng.integers(len(b)))] = int(rng.integers(256))
    return bytes(b) if pick == 1 else bytes(b) + bytes(rng.integers(0, 256, 16, dtype=np.uint8))


@pytest.fixture
def sc(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(PASSIVE_4S)
    return scn.load(path)


def fuzz_manifests(tmp_path, sc, *, seed: int, n: int) -> dict:
    """Mutated manifests of a finished run: read, refused, overwritten; counts of each outcome."""
    rng = np.random.default_rng(seed)
    outside = tmp_path / "outside.txt"
    outside.write_text("keep")
    counts = {"read": 0, "error": 0}
    for i in range(n):
        out = tmp_path / f"case{i}"
        with RunFolder(out, scenario=sc) as f:
            f.write_text("results.json", "{}")
            f.write_text("figures/a.png", "png")
        (out / "mine.txt").write_text("the user's")
        good = (out / MANIFEST).read_bytes()
        data = (json.dumps(_mutate_json(json.loads(good), rng)).encode() if rng.random() < 0.7
                else _mutate_bytes(good, rng))
        (out / MANIFEST).write_bytes(data)
        try:
            man = read_manifest(out)
            counts["read"] += 1
            assert man is not None
            man.describe()  # what a refusal prints
            with pytest.raises(ScenarioError):  # another run's folder (or a bad one): refused without --overwrite
                RunFolder(out, scenario=sc.replace(seed=sc.seed + 1)).__enter__()
            try:
                with RunFolder(out, scenario=sc, overwrite=True):
                    pass
            except ScenarioError:
                pass
        except ScenarioError as exc:
            assert str(exc), f"case ({seed}, {i}): an empty message"
            counts["error"] += 1
        except Exception as exc:  # noqa: BLE001 -- the failure this test looks for
            pytest.fail(f"case ({seed}, {i}): {type(exc).__name__}: {exc}\n--- mutated run.json ---\n"
                        f"{data.decode('utf-8', 'replace')}")
        assert outside.read_text() == "keep", f"case ({seed}, {i})"  # never outside the folder
        assert (out / "mine.txt").read_text() == "the user's", f"case ({seed}, {i})"  # never an unlisted file
    return counts


def fuzz_sweep_state(tmp_path, sc, *, seed: int, n: int) -> dict:
    """Mutated sweep.json and case files of a sweep folder: resumed or refused by check_resume, nothing else."""
    import pyarrow as pa

    from scenarios.sweeps.store import SweepStore, sweep_folder

    rng = np.random.default_rng(seed)
    manifest = {"scenario": sc.table, "keys": ["seed"], "values": {"seed": [1]}, "seeds": 1}
    types = {"seed": "int"}
    counts = {"resumed": 0, "error": 0}
    for i in range(n):
        out = tmp_path / f"sweep{i}"
        with sweep_folder(out, manifest, types, name="t") as f:
            store = SweepStore(f, manifest, types)
            store.add("c1", [{"case": "c1", "seed": 1, "controller": "passive", "J1": 0.5}])
        victim = out / ("sweep.json" if rng.random() < 0.5 else "results.parquet/case-c1.parquet")
        data = victim.read_bytes()
        if victim.name == "sweep.json" and rng.random() < 0.6:
            data = json.dumps(_mutate_json(json.loads(data), rng)).encode()
        else:
            data = _mutate_bytes(data, rng)
        victim.write_bytes(data)
        try:
            with sweep_folder(out, manifest, types, name="t") as f:
                rows = SweepStore(f, manifest, types).finished()
            assert set(rows) <= {"c1"}
            pa.Table.from_pylist(rows.get("c1", []), schema=store.schema)  # the rows fit the schema
            counts["resumed"] += 1
        except ScenarioError as exc:
            assert str(exc) and (victim.name in str(exc) or "sweep" in str(exc)), f"case ({seed}, {i}): {exc}"
            counts["error"] += 1
        except Exception as exc:  # noqa: BLE001 -- the failure this test looks for
            pytest.fail(f"case ({seed}, {i}): {victim.name}: {type(exc).__name__}: {exc}")
    return counts


def test_fuzzed_manifests_give_a_manifest_or_a_scenario_error(tmp_path, sc):
    counts = fuzz_manifests(tmp_path, sc, seed=22, n=25)
    # both outcomes must occur, else the mutator is too weak or too strong (over 900 cases about 1 in 6
    # mutated manifests still reads)
    assert counts["read"] >= 1 and counts["error"] >= 10, counts


def test_fuzzed_sweep_state_resumes_or_is_refused(tmp_path, sc):
    counts = fuzz_sweep_state(tmp_path, sc, seed=22, n=15)
    # over 450 cases about 1 in 14 mutated folders still resumes (a flipped byte in a JSON string, say); every
    # other outcome already failed inside fuzz_sweep_state, so only the refusals are left to count
    assert counts["error"] >= 8, counts
