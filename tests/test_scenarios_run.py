"""Scenario files: the shipped ones, defaults, refusals, ``with_keys`` (scenarios.scenario). The main job end to
end and one run per load family are in ``tests/acceptance/`` (``test_main_job.py``, ``test_load_families.py``)."""


import pytest
from scenario_testlib import MINIMAL

from scenarios import ScenarioError
from scenarios import scenario as scn


def test_shipped_scenarios_load_with_their_values():
    assert set(scn.shipped()) >= {"benchmark76-wind", "benchmark76-acrosswind", "benchmark76-whitenoise",
                                  "benchmark76-seismic"}
    sc = scn.load("benchmark76-acrosswind")
    assert sc.labels == ("passive", "groundhook", "lq", "smpc", "clipped_lqg")
    assert sc.load.name == "across_wind"
    assert sc.dt == 0.01 and sc.tmd_mass == 500e3 and sc.warmup is None and sc.skip == 0.0
    assert sc.sensor_names == ("x_76", "v_76", "x_tmd", "v_tmd")
    assert sc.sensors.noise_std == (1e-4,) * 4
    assert sc.needs == ("predictor", "load_sample")
    assert scn.load("benchmark76-seismic").load.seismic
    paper = scn.load("benchmark76-whitenoise").controllers[2]
    assert paper.kind == "paper_smpc" and paper.dt == 0.05 and paper.Q == (1.0, 1.0, 0.0, 0.0)
    assert (sc.training.source, sc.training.duration, sc.training.dither) == ("service", 3600.0, 0.3)
    storm = scn.read("benchmark76-storm")
    assert storm.labels == ("passive", "lq", "adaptive_lq", "oracle") and storm.duration == 10800.0
    assert storm.load.scheduled and storm.load.mean_speed_at(5700.0) == 30.0 and storm.training.mean_speed == 20.0


def test_minimal_scenario_gets_the_defaults(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(MINIMAL)
    sc = scn.load(path)
    assert sc.path == path and sc.source == "rebuilt" and sc.tmd_rule == "den_hartog" and sc.tmd_floor == 76
    assert sc.controllers[0].c is None  # passive at the tuned damping
    short = sc.replace(duration=10.0)
    assert short.duration == 10.0 and sc.duration == 20.0
    with pytest.raises(ScenarioError, match="simulation.skip: expected less than simulation.duration = 4 s"):
        sc.replace(duration=4.0)
    moved = sc.replace(tmd_floor=70)
    assert moved.sensor_names == ("x_70", "v_70", "x_tmd", "v_tmd")


@pytest.mark.parametrize("edit, match", [
    (("mean_speed = 12.0", "mean_speed = -1.0"), "mean_speed"),
    (("mean_speed = 12.0", "mean_sped = 12.0"), r"load.mean_sped: unknown key \(did you mean 'mean_speed'\?\)"),
    (('kind = "along_wind"', 'kind = "along-wind"'), r"load.kind: expected one of .* \(did you mean 'along_wind'\?\)"),
    (('kind = "passive"', 'kind = "lqr"'), r"controllers\[0\].kind: expected one of passive, groundhook, .*lq"),
    (('kind = "passive"', 'kind = "passive"\nc = -5.0'), r"controllers\[0\].c: expected a finite number >= 0"),
    (('kind = "passive"', 'kind = "groundhook"\nhorizon = 3'), r"controllers\[0\].horizon: unknown key"),
    (("skip = 5.0", "skip = 30.0"), "simulation.skip: expected less than simulation.duration = 20 s"),
    (('name = "t"', "name = 3"), "name: expected a non-empty string"),
    (("duration = 20.0", "duration = 'long'"), "simulation.duration: expected a number in s"),
    (("duration = 20.0", "duration = 20.005"), "simulation.duration: expected a multiple of simulation.dt"),
    (("warmup = 0.0", "warmup = 'long'"), "simulation.warmup: expected 'auto' or a number of seconds"),
    (('[[controllers]]\nkind = "passive"', ""), r"controllers: expected at least one \[\[controllers\]\] table"),
    (('kind = "passive"', 'kind = "passive"\n[[controllers]]\nkind = "passive"'), "labels must be distinct"),
    (('kind = "passive"', 'kind = "paper_smpc"\ndt = 0.015'), r"controllers.paper_smpc.dt: expected a multiple "
                                                             r"of simulation.dt = 0.01 s"),
    (('name = "t"', 'name = "t"\n[sensors]\nnoise_std = [1, 2]'), "sensors.noise_std: expected a number or 4"),
    (('name = "t"', 'name = "t"\n[building]\nsource = "paper"'), "building.source: expected 'rebuilt' or"),
    (('name = "t"', 'name = "t"\n[tmd]\nfloor = 80'), r"tmd.floor: expected a floor 1..76 \(the building has 76"),
    (('name = "t"', 'name = "t"\n[building]\ntmd_floor = 80'), r"building.tmd_floor: the TMD is now its own \[tmd\] "
                                                               r"table: use tmd.floor"),
    (('name = "t"', 'name = "t"\n[building]\ntmd_mass = 4e5'), r"building.tmd_mass: .* use tmd.mass"),
    (('name = "t"', 'name = "t"\ncolour = 1'), "colour: unknown key"),
    (("mean_speed = 12.0", "mean_speed = [12.0"), "not valid TOML"),
    (("[load]", "[wind]"), r"wind: the \[wind\] table is now \[load\]"),
    (('kind = "passive"', 'kind = "lq"\n[training]\nduration = 30.0'), "training.duration: expected at least"),
])
def test_bad_scenarios_are_rejected(edit, match):
    with pytest.raises(ScenarioError, match=match):
        scn.parse(MINIMAL.replace(*edit))


def test_unknown_scenario_name_suggests_a_shipped_one():
    with pytest.raises(ScenarioError, match=r"did you mean 'benchmark76-wind'"):
        scn.load("benchmark76-wnd")


def test_with_keys_edits_the_scenario_table_like_a_file():
    sc = scn.load("benchmark76-acrosswind")
    s2 = sc.with_keys({"load.mean_speed": 20.0, "controllers.smpc.horizon": 40, "seed": 3,
                       "tmd.mass": 400e3})
    assert (s2.load.mean_speed, s2.controllers[3].horizon, s2.seed, s2.tmd_mass) == (20.0, 40, 3, 400e3)
    assert sc.load.mean_speed == 26.8  # the original is unchanged
    # replace() keeps the table in step for fields with a key
    assert sc.replace(duration=30.0).with_keys({"seed": 1}).duration == 30.0
    with pytest.raises(ScenarioError, match=r"controllers.nope.x: expected one of the controller labels"):
        sc.with_keys({"controllers.nope.x": 1})
    with pytest.raises(ScenarioError, match=r"load.mean_sped: unknown key \(did you mean 'mean_speed'\?\)"):
        sc.with_keys({"load.mean_sped": 1.0})
    with pytest.raises(ScenarioError, match="has no table"):
        sc.replace(controllers=sc.controllers[:1]).with_keys({"seed": 1})


def test_non_utf8_scenario_file_is_a_scenario_error(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_bytes(b'name = "\xff"\n')
    with pytest.raises(ScenarioError, match="expected UTF-8 text"):
        scn.load(path)


def test_run_scenario_without_a_folder_names_what_it_needs():
    from scenarios.run import run_scenario

    sc = scn.parse(MINIMAL)
    with pytest.raises(ScenarioError, match=r"out_dir: expected a folder for the run's FMUs \(or write=False with an "
                                            r"fmu_cache folder\), got None"):
        run_scenario(sc, None, write=False)
    with pytest.raises(ScenarioError, match="out_dir: expected a folder for the run's files"):
        run_scenario(sc, None)
