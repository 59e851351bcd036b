"""scenarios.Scenario built in Python or parsed: the same checks as a file (types, the time grid of a load kind),
and the memory estimate that refuses a run the machine cannot hold."""


import pytest
from scenario_testlib import MINIMAL, PAPER, write_scenario

from scenarios import environment
from scenarios import scenario as scn
from scenarios.errors import ScenarioError


def test_memory_estimate_counts_every_recorded_array(monkeypatch):
    sc = scn.load("benchmark76-acrosswind")
    # 480 s (300 s automatic warm-up bound + 180 s) at 0.01 s: 48,001 rows x (153 uncontrolled + 5 x 158 TMD
    # runs + 76 load forces); the training of 3600 s after the warm-up: its load streamed (two 660 s segments
    # and a 60 s join: 138,000 rows) and the clipped LQG's load sample (the warm-up + 600 s + 3 steps: 90,003
    # rows), 76 forces each; the predictor's record is folded into statistics (nothing at the master's step
    # without paper_smpc); 8 bytes each
    expect = 8 * (48_001 * (153 + 5 * 158 + 76) + (138_000 + 90_003) * 76)
    assert sc.memory_estimate == expect
    seismic = scn.load("benchmark76-seismic")
    assert seismic.warmup is None  # an earthquake starts from rest: no warm-up counted, one load column
    n = round(seismic.duration / seismic.dt) + 1
    assert seismic.memory_estimate > 8 * n * (153 + len(seismic.controllers) * 158 + 1)  # plus its training run
    # the limit is the available memory (check_environment, from load): a small machine refuses the shipped scenario
    # (529,929,976 bytes = 505.4 MiB)
    monkeypatch.setattr(environment, "available_memory", lambda: 100 * 2**20)
    with pytest.raises(ScenarioError, match=r"would keep 505.4 MiB .* the 100 MiB of memory available"):
        scn.load("benchmark76-acrosswind")
    with pytest.raises(ScenarioError, match="would keep"):
        scn.check_environment(sc.replace(seed=1))  # replace() and with_keys() are checked there too
    monkeypatch.setattr(environment, "available_memory", lambda: None)  # not reported: 8 GiB assumed, said so
    # an hour-long training of the predictor streams its load and its record: a 1e6 s one is not refused
    # (simulation.max_steps raised: 1e8 steps are beyond its default, the memory check is what is tested here)
    scn.check_environment(sc.with_keys({"training.duration": 1e6, "simulation.max_steps": 200_000_000}))
    # the SDE's training (paper_smpc) records at the master's step: a 1e6 s one (1e8 rows) is
    paper = scn.parse(PAPER)
    with pytest.raises(ScenarioError, match=r"training.duration: .* 8 GiB \(the system does not report"):
        scn.check_environment(paper.with_keys({"training.duration": 1e6, "simulation.max_steps": 200_000_000}))


def test_scenario_built_in_python_is_checked_like_a_file(tmp_path):
    sc = scn.load(write_scenario(tmp_path, MINIMAL))
    for change, needle in [({"fmi_version": "4.0"}, "simulation.fmi_version: expected one of '2.0', '3.0'"),
                           ({"source": "guessed"}, "building.source: expected one of"),
                           ({"tmd_floor": 3.5}, "tmd.floor: expected an integer floor"),
                           ({"controllers": ()}, "controllers: expected a non-empty tuple"),
                           ({"load": {"kind": "white_noise"}}, "load: expected a load kind"),
                           ({"warmup": "auto"}, "simulation.warmup: expected None"),
                           ({"dt": 0.03}, "simulation.duration: expected a multiple of simulation.dt = 0.03 s")]:
        with pytest.raises(ScenarioError, match=needle):
            sc.replace(**change)
    with pytest.raises(ScenarioError, match="training.duration: expected a multiple of simulation.dt"):
        scn.Scenario(name="x", load=sc.load, controllers=scn.load("benchmark76-acrosswind").controllers,
                     duration=20.0, warmup=0.0, training=scn.TrainingSpec(duration=600.005))


@pytest.mark.parametrize("text, needle", [
    ('name = "t"\nseed = 99999999999999999999\n', "seed: expected a 64-bit integer (TOML), got 99999999999999999999"),
    ('name = "t"\n[load]\nkind = ["along_wind"]\n', "load.kind: expected a string"),
    (MINIMAL + '[[controllers]]\nkind = {a = 1}\n', "controllers[1].kind: expected a string"),
    (MINIMAL.replace("duration = 20.0", "duration = 1e308"), "simulation"),
])
def test_loader_type_defects_are_scenario_errors(text, needle):
    # each a ScenarioError, not a TypeError or OverflowError out of the loader (cases found by the fuzz test)
    with pytest.raises(ScenarioError, match=needle.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        scn.parse(text)


def test_a_load_kind_time_grid_check_runs_at_construction(tmp_path):
    from dataclasses import dataclass

    from scenarios.loads import LOAD_KINDS

    @dataclass(frozen=True)
    class Picky(LOAD_KINDS["white_noise"]):  # a kind whose band needs dt <= 0.005 s
        def check_grid(self, *, dt, duration):
            if dt > 0.005:
                raise ScenarioError(f"load.cutoff: expected at most the Nyquist frequency of dt, got dt = {dt:g} s")

    sc = scn.load(write_scenario(tmp_path, MINIMAL))
    with pytest.raises(ScenarioError, match="load.cutoff: expected at most the Nyquist frequency of dt"):
        sc.replace(load=Picky(intensity=1e5))
    assert sc.replace(load=Picky(intensity=1e5), dt=0.005).dt == 0.005


def test_a_label_is_a_name_and_the_smpc_moves_fit_its_horizon(tmp_path):
    import dataclasses

    sc = scn.load("benchmark76-acrosswind")
    # a scenario built in Python: its labels name files (figures, SSP systems), so "../x" is refused too
    bad = (dataclasses.replace(sc.controllers[0], label="../evil"), *sc.controllers[1:])
    with pytest.raises(ScenarioError, match=r"controllers: expected labels of letters, digits and _, got '../evil'"):
        sc.replace(controllers=bad)
    # more free moves than the horizon has steps: refused before any training run (it used to fall back later)
    with pytest.raises(ScenarioError, match=r"controllers\[3\]\.control_horizon: expected at most horizon = 15, "
                                            r"got 50"):
        sc.with_keys({"controllers.smpc.control_horizon": 50})
    assert sc.with_keys({"controllers.smpc.control_horizon": 15}).controllers[3].control_horizon == 15
