"""``masmpc reproduce``: the table writer and the argument errors (Table 2 end to end is in
``tests/acceptance/test_reproduce_table2.py``)."""

from __future__ import annotations

import csv
import math
import sys

import numpy as np
import pytest

from masmpc import systems
from scenarios import ScenarioError
from scenarios.cli import main
from scenarios.reproduce import EXPERIMENTS, ExperimentResult, Row, format_markdown, reproduce, write_result
from scenarios.reproduce import experiments as ex
from scenarios.reproduce.table import CSV_COLUMNS


# --------------------------------------------------------------------------- rows and the table writer
def test_row_from_samples_is_mean_and_sample_std():
    r = Row.from_samples("q", [1.0, 2.0, 4.0], paper=0.5, definition="d")
    assert r.ours_mean == pytest.approx(7 / 3)
    assert r.ours_std == pytest.approx(np.std([1.0, 2.0, 4.0], ddof=1))
    assert r.n_seeds == 3
    one = Row.from_samples("q", [3.0], definition="d")
    assert (one.ours_std, one.ours_cell()) == (0.0, "3 (1 seed)")


def test_a_diverged_seed_is_text_never_nan():
    r = Row.from_samples("q", [1.0, math.nan, 3.0], definition="d")
    assert (r.ours_mean, r.n_seeds) == (2.0, 2)  # over the finite seeds only
    assert r.ours_cell() == "2 ± 1.414 over 2 seeds; not finite (diverged) on 1 of 3"
    assert r.values[0] == 1.0 and math.isnan(r.values[1]) and r.values[2] == 3.0  # every seed's value is kept
    none = Row.from_samples("q", [math.inf], definition="d")
    assert none.ours_mean is None and none.ours_cell() == "not finite on all 1 seeds (diverged)"
    with pytest.raises(ScenarioError, match="ours_mean of 'q': expected a finite number"):
        Row("q", math.nan, 0.0, None, "d")
    with pytest.raises(ScenarioError, match="values of 'q': expected at least one value"):
        Row.from_samples("q", [], definition="d")


def test_markdown_and_csv_hold_ours_beside_the_paper(tmp_path):
    res = ExperimentResult("demo", [Row.from_samples("a|b", [1.0, 3.0], paper=0.0964, definition="x over y"),
                                    Row.text("c", "skipped: no torch", paper="claim", definition="d")],
                           figures=[tmp_path / "demo_x.png"], notes=["chosen  here"], seeds=2, elapsed=1.25)
    md = format_markdown(res)
    assert "| a\\|b | 2 ± 1.414 | 0.0964 | x over y |" in md  # a '|' in a cell is escaped
    assert "| c | skipped: no torch | claim | d |" in md
    assert "Seeds: 2; wall time: 1.2 s" in md and "- chosen here" in md and "(demo_x.png)" in md
    files = write_result(res, tmp_path / "out")
    with open(files["csv"], newline="") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert rows[1][:5] == ["a|b", "2.0", repr(float(np.std([1.0, 3.0], ddof=1))), "", "2"]
    assert rows[2][3] == "skipped: no torch" and rows[2][5] == "claim" and rows[2][7] == ""  # the paper's, no before
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["demo.csv", "demo.md"]  # no temp files left
    assert res.row("c").ours_text == "skipped: no torch"
    with pytest.raises(ScenarioError, match="no row 'zz' in demo"):
        res.row("zz")


def test_a_before_column_holds_the_earlier_version_s_figures(tmp_path):
    # the rows of an earlier version beside ours and the paper's, its origin in the header line
    res = ExperimentResult("demo", [Row("a", 0.5, 0.1, 1.0, "d", n_seeds=5, before="7.5 ± 9.9"),
                                    Row("b", 1.0, 0.0, None, "e", n_seeds=5)], seeds=5, before="commit abc, 5 seeds")
    md = format_markdown(res)
    assert "Before: commit abc, 5 seeds." in md and "| quantity | ours | before | paper | definition |" in md
    assert "| a | 0.5 ± 0.1 | 7.5 ± 9.9 | 1 | d |" in md and "| b | 1 ± 0 | - | - | e |" in md
    with open(write_result(res, tmp_path)["csv"], newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["before"] for r in rows] == ["7.5 ± 9.9", ""]
    with pytest.raises(ScenarioError, match="before of 'a': expected a str or None"):
        Row("a", 0.5, 0.1, None, "d", before=7.5)
    with pytest.raises(ScenarioError, match="before: expected a str"):
        ExperimentResult("demo", [], before=3)


def _fake_runs(system_states: int, seeds: int = 2, limit=True):
    """Per-seed dicts with every key the table2 rows read (values arbitrary)."""
    z = np.ones(system_states)
    return [dict(pred_path=z, pred_early=z, pred_mean=z, ctrl=z, offset=z, fp=0, fn=0, worst=0.01, gamma=z,
                 resolved=z, limit=z if limit else None, solve_ms=1.0) for _ in range(seeds)]


def test_before_cells_match_the_rows_and_go_only_with_the_same_draws():
    # every recorded cell names a row the experiments produce (a renamed row would silently lose its cell)
    from scenarios.studies.reproduce.before import BEFORE, BEFORE_LABEL, attach_before
    from scenarios.studies.reproduce.common import SETUPS
    from scenarios.studies.reproduce.noise import NOISE_LEVELS, _noise_rows
    from scenarios.studies.reproduce.table2 import _table2_rows

    names = set()
    for setup in SETUPS.values():
        names |= {r.quantity for r in _table2_rows(setup, _fake_runs(len(setup.states)), [], "no torch")}
    assert set(BEFORE["table2"]) <= names
    lv = SETUPS["lotka_volterra"]
    runs = [dict(fp=0, fn=0, worst=0.0, ok=1.0, gamma=np.ones(2), resolved=np.ones(2), pred=np.ones(2),
                 ctrl=np.ones(2), pred_early=np.ones(2)) for _ in range(2)]
    noise_names = {r.quantity for r in _noise_rows(lv, {p: runs for p in NOISE_LEVELS})}
    assert set(BEFORE["noise"]) <= noise_names
    rows = _table2_rows(lv, _fake_runs(2), [], "no torch")
    kept, label = attach_before("table2", rows, comparable=True)
    assert label == BEFORE_LABEL and sum(r.before is not None for r in kept) == sum(
        r.quantity in BEFORE["table2"] for r in rows) > 10
    other, none = attach_before("table2", rows, comparable=False)
    assert none is None and all(r.before is None for r in other)


def test_experiment_result_names_are_file_stems():
    with pytest.raises(ScenarioError, match="name: expected letters, digits and '_'"):
        ExperimentResult("../x", [])


# --------------------------------------------------------------------------- the pieces of the experiments
def test_setpoint_schedule_steps_gradually_to_the_final_set_point():
    # d = 10 steps of 3 s from [60, 50] to [100, 20]; the first partition is already one step on
    np.testing.assert_allclose(ex.setpoint_schedule(0.0), [64.0, 47.0])
    np.testing.assert_allclose(ex.setpoint_schedule(26.9), [96.0, 23.0])
    np.testing.assert_allclose(ex.setpoint_schedule(27.0), [100.0, 20.0])
    np.testing.assert_allclose(ex.setpoint_schedule(1e3), [100.0, 20.0])


def test_common_noise_paths_share_the_brownian_increments():
    lv = systems.lotka_volterra()
    a, b = ex.common_noise_paths([lv, lv], lv.x0, n_steps=200, dt=0.01, n_paths=3, rng=np.random.default_rng(0))
    assert a.shape == (3, 201, 2)
    np.testing.assert_array_equal(a, b)  # the same model under the same increments: the same paths
    quiet = systems.lotka_volterra(sigma=(0.0, 0.0))
    c, d = ex.common_noise_paths([lv, quiet], lv.x0, n_steps=200, dt=0.01, n_paths=3, rng=np.random.default_rng(0))
    np.testing.assert_allclose(d[0], d[2])  # no diffusion: every path is the deterministic one
    # the noisy paths spread about it by about sigma sqrt(t) = 0.2 * sqrt(2 s) ~ 0.28 (plus the dynamics'
    # growth); a spread below 0.01 would mean the increments were lost
    assert 0.01 < np.abs(c[:, -1] - d[:, -1]).max() < 5.0


def test_support_score_counts_false_terms_and_missed_ones():
    lv = systems.lotka_volterra()

    class Fake:
        drift_terms = ({"x1": 0.55, "x1*x2": -0.025, "1": 0.3}, {"x2": -0.5, "u1": 1.0})

    fp, fn, worst = ex.support_score(Fake(), lv)
    assert (fp, fn) == (1, 1)  # "1" is spurious, "x1*x2" of equation 2 is missed
    assert worst == pytest.approx(1.0)  # a missed term counts as 100 %


def test_diffusion_ratio_is_one_for_the_true_model():
    lv = systems.lotka_volterra()
    np.testing.assert_allclose(ex.diffusion_ratio(lv, lv), [1.0, 1.0], rtol=1e-12)  # Gamma = sigma^2 exactly
    wide = systems.lotka_volterra(sigma=(0.4, 0.2))
    np.testing.assert_allclose(ex.diffusion_ratio(wide, lv), [4.0, 1.0], rtol=1e-12)


def test_lstm_reason_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "torch", None)  # `import torch` raises ImportError
    assert ex.lstm_unavailable() == "the LSTM baseline needs PyTorch: pip install -e '.[lstm]'"


def test_satmd_missing_is_a_scenario_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "scenarios.studies.reproduce.satmd", None)
    with pytest.raises(ScenarioError, match="'satmd' is not available"):
        EXPERIMENTS["satmd"](seeds=1, out=None, seed=0, log=None)


def test_reproduce_refuses_unknown_names_and_options(tmp_path):
    with pytest.raises(ScenarioError, match="experiment: expected one of table2, noise"):
        reproduce(["table3"], seeds=1, out=tmp_path)
    with pytest.raises(ScenarioError, match="options: expected experiment names"):
        reproduce(["noise"], seeds=1, out=tmp_path, options={"nois": {}})
    for kwargs, match in (({"seeds": 0}, "seeds: expected an integer >= 1, got 0"),
                          ({"seed": -1}, "seed: expected an integer >= 0, got -1"),
                          ({"noise_percent": 100.0}, r"noise_percent: expected a percentage in \[0, 100\)"),
                          ({"lstm_epochs": 0}, "lstm_epochs: expected an integer >= 1"),
                          ({"systems_": ("vdp",)}, "systems_: expected names among")):
        with pytest.raises(ScenarioError, match=match):
            ex.run_table2(**kwargs)
    with pytest.raises(ScenarioError, match="levels: expected a percentage"):
        ex.run_noise(levels=(5.0, -1.0))


@pytest.mark.parametrize("argv, message", [
    (["reproduce", "table3"], "experiment: unknown experiment 'table3'; expected one or more of table2"),
    (["reproduce", "all", "noise"], "experiment: 'all' with other names"),
    (["reproduce", "noise", "--seeds", "0"], "--seeds: expected an integer >= 1, got 0"),
    (["reproduce", "table2", "--lstm-epochs", "0"], "--lstm-epochs: expected an integer >= 1, got 0"),
    (["reproduce", "table2", "--lstm-control-time", "inf"], "--lstm-control-time: expected a finite number > 0"),
    (["reproduce", "--seeds", "two"], "argument --seeds: invalid int value: 'two'"),
], ids=["unknown", "all-and-more", "seeds", "epochs", "control-time", "not-an-int"])
def test_cli_argument_errors_are_one_line_and_exit_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("masmpc reproduce: error: ") and message in err


def test_cli_out_must_be_a_folder(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("")
    assert main(["reproduce", "noise", "--out", str(f)]) == 2
    assert "--out: expected a folder, got the file" in capsys.readouterr().err


# --------------------------------------------------------------------------- table 2 end to end
