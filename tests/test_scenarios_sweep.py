"""Sweeps (scenarios.sweeps, ``masmpc sweep``): grid parsing, seeds, statistics, the store, figures, argument
errors. The sweeps run on a Dask cluster (equality with run_scenario, resume, failures) are in
``tests/acceptance/test_sweep_end_to_end.py``."""

import math
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy import stats
from sweep_testlib import TINY

from scenarios import ScenarioError
from scenarios import scenario as scn
from scenarios.cli import main
from scenarios.sweeps.cases import METRICS, case_id, case_seed
from scenarios.sweeps.figures import sweep_figures
from scenarios.sweeps.grid import make_grid, parse_values, parse_vary
from scenarios.sweeps.stats import paired_differences, summarize
from scenarios.sweeps.store import SweepStore


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("sweep") / "tiny.toml"
    path.write_text(TINY)
    return path


# --------------------------------------------------------------------------- grid
def test_values_lists_and_inclusive_ranges():
    assert parse_values("k", "10:40:5") == (10, 15, 20, 25, 30, 35, 40)
    assert parse_values("k", "40:10:-15") == (40, 25, 10)
    assert parse_values("k", "0.1:0.3:0.1") == (0.1, 0.2, 0.3)  # rounded to 12 digits, stop included
    assert parse_values("k", "10,15.5") == (10.0, 15.5)  # a mix of int and float is float
    assert parse_values("k", "rebuilt,published") == ("rebuilt", "published")
    assert parse_values("k", "true,false") == (True, False)
    assert parse_vary("load.mean_speed = 10,20") == ("load.mean_speed", (10, 20))


@pytest.mark.parametrize("vary, match", [
    (["load.mean_sped=10,20"], r"load.mean_sped: unknown key \(did you mean 'mean_speed'\?\)"),
    (["lod.mean_speed=10,20"], r"lod: unknown key \(did you mean 'load'\?\)"),
    (["load.mean_speed=10:40:0"], "expected a range step other than 0"),
    (["load.mean_speed=40:10:5"], "is empty"),
    (["load.mean_speed=10:40"], "expected a range START:STOP:STEP"),
    (["load.mean_speed=fast"], r"vary load.mean_speed='fast': load.mean_speed: expected a finite number"),
    (["tmd.floor=70.5"], "tmd.floor: expected an integer, got 70.5"),
    (["tmd.floor=70,true"], "expected values of one type"),
    (["load.mean_speed=10,10"], "expected distinct values"),
    (["load.mean_speed"], "expected KEY=VALUES"),
    (["load.mean_speed=10", "load.mean_speed=20"], "expected each key once"),
    (["controllers.smpc.horizon=5"], r"expected one of the controller labels \['passive', 'groundhook'\]"),
    (["simulation.duration=4,10", "simulation.skip=4"], r"vary simulation.duration=4, simulation.skip=4: "
                                                         r"simulation.skip: expected less than"),
])
def test_bad_vary_is_an_error_before_anything_runs(tiny, tmp_path, capsys, vary, match):
    sc = scn.load(tiny)
    with pytest.raises(ScenarioError, match=match):
        make_grid(sc, vary)
    out = tmp_path / "out"
    argv = ["sweep", str(tiny), *(a for v in vary for a in ("--vary", v)), "--out", str(out), "--no-progress"]
    assert main(argv) == 2
    assert "masmpc sweep:" in capsys.readouterr().err
    assert not out.exists()  # nothing ran, nothing was written


def test_grid_is_a_full_product_in_order(tiny):
    g = make_grid(scn.load(tiny), {"load.mean_speed": "10:20:5", "tmd.mass": [4e5, 5e5]})
    assert g.keys == ("load.mean_speed", "tmd.mass") and len(g) == 6
    assert g.points[1] == (("load.mean_speed", 10), ("tmd.mass", 5e5))  # the last key fastest
    assert g.value_type("load.mean_speed") == "int" and g.value_type("tmd.mass") == "float"
    assert make_grid(scn.load(tiny), None).points == ((),)


def test_case_seeds_are_spawned_and_do_not_depend_on_the_number_of_draws():
    children = np.random.SeedSequence(2026).spawn(5)
    for i, child in enumerate(children):
        assert case_seed(2026, i) == int(child.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
    assert len({case_seed(2026, i) for i in range(50)}) == 50
    assert case_seed(2026, 0) != case_seed(2027, 0)
    point = (("load.mean_speed", 10), ("tmd.mass", 5e5))
    assert case_id(point, 3) == case_id((("load.mean_speed", 10.0), ("tmd.mass", 500000)), 3)
    assert case_id(point, 3) == case_id(tuple(reversed(point)), 3)  # keyed by the point, not its order
    assert case_id(point, 3) != case_id(point, 4)


# --------------------------------------------------------------------------- statistics
def _fixed_rows():
    rng = np.random.default_rng(5)
    rows = []
    for speed in (10, 20):
        for s in range(6):
            base = 0.8 + 0.1 * rng.standard_normal()  # shared by the controllers of a draw (paired)
            for label, shift in (("passive", 0.0), ("groundhook", 0.03)):
                r = {"load.mean_speed": speed, "controller": label, "run_seed": 100 + s, "error": None}
                r.update({m: None for m in METRICS})
                r["J1"] = base + shift + 0.01 * rng.standard_normal()
                r["J3"] = 0.5 * base + 0.002 * rng.standard_normal()
                rows.append(r)
    rows[-1]["error"] = "boom"  # the last groundhook draw at 20 m/s failed: out of both tables
    rows[-1]["J1"] = None
    return rows


def test_summary_interval_is_the_t_interval_of_the_draws():
    rows = _fixed_rows()
    summary = summarize(rows, ["load.mean_speed"])
    assert {(r["metric"]) for r in summary} == {"J1", "J3"}  # metrics no row has are left out
    for r in summary:
        x = [q[r["metric"]] for q in rows if q["load.mean_speed"] == r["load.mean_speed"]
             and q["controller"] == r["controller"] and q["error"] is None]
        lo, hi = stats.t.interval(0.95, len(x) - 1, loc=np.mean(x), scale=stats.sem(x))
        assert r["n"] == len(x) and r["n"] in (5, 6)
        assert r["n_failed"] == (1 if (r["load.mean_speed"], r["controller"]) == (20, "groundhook") else 0)
        # the same formula through other code paths: agreement to rounding (1e-12 of values ~1)
        assert math.isclose(r["mean"], np.mean(x), rel_tol=1e-12)
        assert math.isclose(r["std"], np.std(x, ddof=1), rel_tol=1e-12)
        assert math.isclose(r["ci_low"], lo, rel_tol=1e-12) and math.isclose(r["ci_high"], hi, rel_tol=1e-12)
    one = summarize([rows[0]], ["load.mean_speed"])
    assert one[0]["n"] == 1 and one[0]["std"] is None and one[0]["ci_low"] is None  # undefined, not NaN


def test_paired_difference_is_the_paired_t_interval():
    rows = _fixed_rows()
    paired = paired_differences(rows, ["load.mean_speed"], reference="passive")
    assert {r["controller"] for r in paired} == {"groundhook"}
    for r in paired:
        def draws(label, r=r):
            return {q["run_seed"]: q[r["metric"]] for q in rows if q["controller"] == label
                    and q["load.mean_speed"] == r["load.mean_speed"] and q["error"] is None}
        g, p = draws("groundhook"), draws("passive")
        common = sorted(set(g) & set(p))
        x, y = np.array([g[s] for s in common]), np.array([p[s] for s in common])
        test = stats.ttest_rel(x, y)
        ci = test.confidence_interval(0.95)
        assert r["n"] == len(common)
        assert math.isclose(r["mean_difference"], np.mean(x - y), rel_tol=1e-12)
        assert math.isclose(r["ci_low"], ci.low, rel_tol=1e-10) and math.isclose(r["ci_high"], ci.high, rel_tol=1e-10)
        assert math.isclose(r["p_value"], test.pvalue, rel_tol=1e-8)  # p from the t distribution's tail
    # pairing matters: the J1 shift of 0.03 is resolved paired (draw spread 0.1 cancels), not unpaired
    j1 = next(r for r in paired if r["metric"] == "J1" and r["load.mean_speed"] == 10)
    assert 0 < j1["ci_low"] < 0.03 < j1["ci_high"] and j1["ci_high"] - j1["ci_low"] < 0.05
    unpaired = summarize(rows, ["load.mean_speed"])
    pas = next(r for r in unpaired if r["metric"] == "J1" and r["controller"] == "passive" and
               r["load.mean_speed"] == 10)
    assert pas["ci_high"] - pas["ci_low"] > 2 * (j1["ci_high"] - j1["ci_low"])


def _store(path, table, keys, types):
    from scenarios.sweeps.store import sweep_folder

    manifest = {"scenario": table, "keys": keys}
    folder = sweep_folder(path, manifest, types, name="tiny")
    return folder, lambda: SweepStore(folder, manifest, types)


def test_store_refuses_a_folder_of_another_sweep(tiny, tmp_path):
    table = scn.load(tiny).table
    folder, store = _store(tmp_path, table, ["load.mean_speed"], {"load.mean_speed": "int"})
    with folder:
        store()
    for t, keys in ((table, ["seed"]), ({**table, "seed": 8}, ["load.mean_speed"])):
        folder, _ = _store(tmp_path, t, keys, {k: "int" for k in keys})
        with pytest.raises(ScenarioError, match="holds the sweep of scenario 'tiny'.*another scenario or other "
                                                "settings.*--overwrite"):
            folder.__enter__()


def test_store_records_cases_atomically(tiny, tmp_path):
    folder, store = _store(tmp_path, scn.load(tiny).table, ["load.mean_speed"], {"load.mean_speed": "int"})
    with folder:
        store = store()
        row = {"case": "abc", "load.mean_speed": 10, "seed_index": 0, "run_seed": 1, "controller": "passive",
               "J1": 0.5, "error": None}
        store.add("abc", [row])
        (store.parts / ".case-def.parquet.123.tmp").write_bytes(b"PAR1 cut by a kill")  # an unfinished write
        with open(store.csv, "a") as fh:
            fh.write("def,20,0,2,pass")  # a line cut by a kill
        assert list(store.finished()) == ["abc"]
        assert pq.read_table(store.parts).to_pylist()[0]["J1"] == 0.5  # pyarrow skips the hidden file
        store.rewrite_csv(store.finished()["abc"])
        lines = store.csv.read_text().splitlines()
        assert len(lines) == 2 and lines[1].startswith("abc,10,0,1,passive,,0.5,")


def test_figures_are_figure_objects_with_bands(tiny):
    grid = make_grid(scn.load(tiny), {"load.mean_speed": [10, 20]})
    rows = _fixed_rows()
    figs = sweep_figures(summarize(rows, grid.keys), paired_differences(rows, grid.keys), grid)
    assert list(figs) == ["J1_J3_vs_load.mean_speed"]
    fig = figs["J1_J3_vs_load.mean_speed"]
    assert type(fig).__name__ == "Figure" and len(fig.axes) == 4  # J1, J3; their paired differences
    top = fig.axes[0]
    assert [ln.get_label() for ln in top.get_lines()] == ["passive", "groundhook"]
    assert len(top.collections) == 2  # one band per controller
    assert "matplotlib.pyplot" not in sys.modules or not sys.modules["matplotlib.pyplot"].get_fignums()




@pytest.mark.parametrize("kwargs, match", [
    ({"seeds": 0}, "seeds: expected a number of draws >= 1, got 0"),
    ({"seeds": [3, 3]}, "seeds: expected distinct seeds"),
    ({"seeds": [1, 2], "vary": {"seed": [1, 2]}}, "explicit seeds and a varied 'seed' key exclude each other"),
    ({"workers": 0}, "workers: expected a number of worker processes >= 1, got 0"),
    ({"workers": 2, "scheduler": "tcp://127.0.0.1:1"}, "workers and scheduler: expected at most one of"),
    ({"reference": 3}, "reference: expected a run label"),
])
def test_bad_sweep_arguments_raise_before_anything_runs(tiny, tmp_path, kwargs, match):
    from scenarios.sweeps import sweep

    with pytest.raises(ScenarioError, match=match):
        sweep(tiny, kwargs.pop("vary", None), out=tmp_path / "out", **kwargs)
    assert not (tmp_path / "out").exists()
