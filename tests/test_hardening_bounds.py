"""Every size is bounded before work starts (issue 22, item 5): a sweep's cases (grid points x load draws) and a
run's master steps, with the limit in the message and a way to raise it.

Each refused input exits 2 through the command line's ``main`` before anything is built (``nothing_built``) and
before the output folder is made; the grid is refused from its counts, before a point is tried on the scenario.
"""

import pytest
from cli_testlib import one_error_line
from scenario_testlib import MINIMAL, PAPER, write_scenario
from sweep_testlib import TINY
from tower20_scenario import DAMPER, MR_TOWER, parse_tower

from scenarios import scenario as scn
from scenarios.cli import main
from scenarios.errors import ScenarioError
from scenarios.scenario import parse
from scenarios.studies.sweeps import engine
from scenarios.studies.sweeps.grid import MAX_CASES, check_case_count, make_grid, parse_values


@pytest.fixture
def no_point_tried(monkeypatch):
    """Trying a grid point on the scenario, or checking its environment (the old code did so before it made the
    cases of a billion draws), fails the test: a size that must be refused from its counts."""
    def refuse(*_a, **_k):
        raise AssertionError("a grid point was tried: the size was not refused first")

    monkeypatch.setattr(scn.Scenario, "with_keys", refuse)
    monkeypatch.setattr(engine, "check_environment", refuse)


@pytest.mark.parametrize("args, needle", [
    # a range of a billion values: counted, never made (the old code built the list, then tried every value)
    (["--vary", "load.mean_speed=1:1e9:1"], "the range '1:1e9:1' has 1,000,000,000 values; expected at most 10,000"),
    # a 1000 x 1000 grid: refused from the product before a million points are tried
    (["--vary", "load.mean_speed=1:1000:1", "--vary", "tmd.mass=1:1000:1"],
     "sweep: 1,000,000 cases (1,000 x 1,000 grid points x 1 load draws); expected at most 10,000"),
    # a billion draws of one point
    (["--seeds", "1000000000"], "sweep: 1,000,000,000 cases (1 grid point x 1,000,000,000 load draws)"),
    # the product of the grid and the draws
    (["--vary", "load.mean_speed=10:19:1", "--seeds", "1001"], "sweep: 10,010 cases (10 grid points x 1,001"),
    (["--vary", "load.mean_speed=10,11", "--max-cases", "1"], "sweep: 2 cases (2 grid points x 1 load draws); "
                                                              "expected at most 1"),
])
def test_an_unbounded_sweep_exits_2_before_any_work(tmp_path, capsys, nothing_built, no_point_tried, args, needle):
    out = tmp_path / "out"
    assert main(["sweep", str(write_scenario(tmp_path, TINY)), "--out", str(out), "--no-progress", *args]) == 2
    line = one_error_line(capsys, needle)
    assert "--max-cases" in line  # the message says how to raise the limit
    assert not out.exists()  # refused before the results folder was made


def test_max_cases_must_be_a_positive_count(tmp_path, capsys, nothing_built):
    assert main(["sweep", str(write_scenario(tmp_path, TINY)), "--max-cases", "0"]) == 2
    one_error_line(capsys, "--max-cases must be at least 1, got 0")


def test_the_case_limit_is_exact_and_can_be_raised(tmp_path):
    sc = scn.read(write_scenario(tmp_path, TINY))
    # 3 speeds x 5 draws = 15 cases: refused at 14, accepted at 15 (the limit is inclusive)
    with pytest.raises(ScenarioError, match=r"sweep: 15 cases \(3 grid points x 5 load draws\); expected at most 14"):
        make_grid(sc, ["load.mean_speed=10:12:1"], n_seeds=5, max_cases=14)
    assert len(make_grid(sc, ["load.mean_speed=10:12:1"], n_seeds=5, max_cases=15)) == 3
    # a Python sequence is counted before its values are normalised (a range object is never listed)
    with pytest.raises(ScenarioError, match="sweep: 1,000,000 cases"):
        make_grid(sc, {"load.mean_speed": range(10**6)})
    # a range of exactly the limit is accepted; one value more is refused
    assert len(parse_values("v", f"1:{MAX_CASES}:1")) == MAX_CASES
    with pytest.raises(ScenarioError, match=f"has {MAX_CASES + 1:,} values"):
        parse_values("v", f"0:{MAX_CASES}:1")
    # a stop between two steps: 0, 1, 2, 3 are 4 values, within a limit of 4 (it was refused as "has 4 values;
    # expected at most 4", the fractional count 4.5 compared with the limit)
    assert parse_values("v", "0:3.5:1", max_cases=4) == (0.0, 1.0, 2.0, 3.0)
    with pytest.raises(ScenarioError, match="has 4 values; expected at most 3"):
        parse_values("v", "0:3.5:1", max_cases=3)
    assert check_case_count([100, 100], 1) == MAX_CASES
    for bad in (0, -1, 1.5, True, None):
        with pytest.raises(ScenarioError, match="max_cases"):
            check_case_count([1], 1, bad)


# --------------------------------------------------------------------------- master steps of a run
@pytest.mark.parametrize("args, needle", [
    # 1e7 s at 0.01 s: a billion steps (the memory check depends on the host; this bound does not)
    (["--duration", "1e7"], "simulation.duration: the run would take 1,000,000,000 master steps ((warm-up 0 s + "
                            "1e+07 s) / simulation.dt = 0.01 s); expected at most simulation.max_steps = 10,000,000"),
    (["--dt", "1e-6"], "simulation.duration: the run would take 20,000,000 master steps"),
])
def test_a_run_of_too_many_master_steps_exits_2_before_anything_is_built(tmp_path, capsys, nothing_built, args,
                                                                         needle):
    out = tmp_path / "out"
    assert main(["run", str(write_scenario(tmp_path, MINIMAL)), "--out", str(out), *args]) == 2
    one_error_line(capsys, needle, "raise simulation.max_steps")
    assert not out.exists()


def test_the_training_run_is_bounded_too_and_the_limit_is_a_key():
    long_training = PAPER.replace("duration = 60.0", "duration = 2e5")  # 2e5 s at 0.01 s: 2e7 steps
    with pytest.raises(ScenarioError, match=r"training.duration: the run would take 20,000,000 master steps"):
        parse(long_training)
    raised = parse(long_training.replace("warmup = 0.0", "warmup = 0.0\nmax_steps = 20_000_000"))
    assert raised.max_steps == 20_000_000  # the study that means it says so
    # the evaluated run: 2000 steps, refused at 1999, accepted at 2000
    with pytest.raises(ScenarioError, match="2,000 master steps"):
        parse(MINIMAL.replace("warmup = 0.0", "warmup = 0.0\nmax_steps = 1999"))
    assert parse(MINIMAL.replace("warmup = 0.0", "warmup = 0.0\nmax_steps = 2000")).max_steps == 2000
    # an automatic warm-up is counted as its 300 s bound: (300 + 20) / 0.01 = 32,000 steps
    with pytest.raises(ScenarioError, match=r"32,000 master steps \(\(warm-up 300 s"):
        parse(MINIMAL.replace("warmup = 0.0", 'warmup = "auto"\nmax_steps = 31999'))
    for bad, what in (("0", "expected a finite number >= 1"), ("1.5", "expected an integer")):
        with pytest.raises(ScenarioError, match=f"simulation.max_steps: {what}"):
            parse(MINIMAL.replace("warmup = 0.0", f"warmup = 0.0\nmax_steps = {bad}"))


def test_the_commissioning_run_is_bounded_too():
    # lq through the MR damper commissions the device before its training: 1e9 s of it at 0.02 s is 5e10 steps
    lq = '[[controllers]]\nkind = "passive"\n[[controllers]]\nkind = "lq"\n'
    text = (MR_TOWER.replace("[training]\nduration = 60.0\n", "[training]\nduration = 600.0\ncommissioning = 1e9\n")
            + DAMPER + "identified = true\n" + lq)
    with pytest.raises(ScenarioError, match=r"training.commissioning: the run would take 50,000,000,000 master steps "
                                            r"\(\(warm-up 0 s \+ 1e\+09 s\) / simulation.dt = 0.02 s\)"):
        parse_tower(text)
    # the bound counts its warm-up too and is inclusive: (0 + 200,000 s) / 0.02 s = 1e7 steps is accepted
    assert parse_tower(text.replace("commissioning = 1e9", "commissioning = 2e5")).training.commissioning == 2e5
    with pytest.raises(ScenarioError, match="training.commissioning: the run would take 10,000,050 master steps"):
        parse_tower(text.replace("commissioning = 1e9", "commissioning = 200001.0"))


def test_shipped_scenarios_are_within_the_default_step_bound():
    # the default leaves room above the longest shipped run (the 3-hour storm: 1.11 million steps)
    for name in scn.shipped():
        sc = scn.read(name)
        assert sc.max_steps == 10_000_000
    storm = scn.read("benchmark76-storm")
    assert (300.0 + storm.duration) / storm.dt < storm.max_steps / 9


# --------------------------------------------------------------------------- rollouts of an SMPC solve
@pytest.mark.parametrize("text, needle", [
    (MINIMAL.replace('kind = "passive"', 'kind = "smpc"\nhorizon = 150000'),
     "controllers[0].horizon: expected horizon x n_paths at most 100,000 rollout steps per solve, got 150,000 x 20 "
     "= 3,000,000"),
    (PAPER.replace("dt = 0.05", "dt = 0.05\nn_paths = 100000"), "got 10 x 100,000 = 1,000,000"),
])
def test_an_smpc_of_too_many_rollout_steps_per_solve_exits_2(tmp_path, capsys, nothing_built, text, needle):
    # each of the thousands of solves of a run rolls horizon x n_paths steps: the typo made a run of days
    out = tmp_path / "out"
    assert main(["run", str(write_scenario(tmp_path, text)), "--out", str(out)]) == 2
    one_error_line(capsys, needle)
    assert not out.exists()
    # the bound is inclusive: 5000 x 20 = 100,000 rollout steps per solve is accepted
    assert parse(MINIMAL.replace('kind = "passive"', 'kind = "smpc"\nhorizon = 5000')).controllers[0].horizon == 5000
