"""The MR damper in scenario files: ``[damper] kind = "mr"`` (scenarios.damper) wired into every TMD run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from tower20_scenario import tower20_text

import scenarios as scn
from fmu import FMUComponent, Master
from scenarios.cli import main
from scenarios.controllers import PassiveDamping
from scenarios.damper import IdealDamper, MRDamperKind
from scenarios.errors import ScenarioError
from scenarios.fmu_cache import cached_plant_fmu
from scenarios.run import build_building, draw_load, fmu_cache_key
from scenarios.run_master import LoadPlayback, run_seeds
from structures.mr_damper import MRDamper, MRDamperParameters

DATA = Path(__file__).parent / "data"

# the 20-storey floor table with a 2 % TMD on its top floor; no warm-up, so the recording starts with the devices at
# rest (the numpy MR model below is driven from t = 0)
TOWER = tower20_text(name="tower20mr", duration=40.0, warmup=0.0, tail="[training]\nduration = 60.0\n")
DAMPER = """
[damper]
kind = "mr"
design_stroke = 0.1
"""
CONTROLLERS = """
[[controllers]]
kind = "passive"
[[controllers]]
kind = "groundhook"
[[controllers]]
kind = "clipped_lqg"
[[controllers]]
kind = "mr_voltage"
label = "passive_off"
[[controllers]]
kind = "mr_voltage"
label = "passive_on"
voltage = 2.25
"""


def _parse(text: str):
    return scn.scenario.parse(text, path=DATA / "tower20mr.toml")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("fmu_cache")


@pytest.fixture(scope="module")
def mr_run(cache):
    sc = _parse(TOWER + DAMPER + CONTROLLERS)
    return sc, scn.run_scenario(sc, None, write=False, fmu_cache=cache)


@pytest.mark.slow  # three FMU exports and five 40 s runs (one with a 60 s training run): about 6 s on an idle core
def test_mr_scenario_runs_end_to_end(mr_run):
    sc, res = mr_run
    labels = {"passive", "groundhook", "clipped_lqg", "passive_off", "passive_on"}
    assert not res.errors and set(res.criteria) == labels and set(res.device) == labels
    for label, crit in res.criteria.items():
        vals = [v for v in crit.criteria.values() if v is not None]
        assert len(vals) == 12 and np.all(np.isfinite(vals)), label
    b = build_building(sc)
    # the plant of the TMD runs has no viscous damper; the controllers still see the tuned TMD's bounds
    assert (b.fmu_plant.c_min, b.fmu_plant.c_max) == (0.0, 0.0)
    assert b.plant.c_nominal > 0 and b.plant.c_max == pytest.approx(3 * b.plant.c_nominal, rel=1e-12)
    v_max = b.damper.v_max
    dev, resp = res.device, res.responses
    # the clipped-optimal law switches between 0 and full voltage; the voltage runs hold theirs from t = 0
    for label in ("passive", "groundhook", "clipped_lqg"):
        assert set(np.unique(dev[label]["voltage"])) == {0.0, v_max}, label
    assert np.all(dev["passive_on"]["voltage"] == v_max) and np.all(dev["passive_off"]["voltage"] == 0.0)
    # the damping record is the controller's command: the tuned damping for "passive", 0 for the voltage runs
    np.testing.assert_array_equal(res.damping["passive"], b.plant.c_nominal)
    np.testing.assert_array_equal(res.damping["passive_on"], 0.0)
    for label in labels:
        # the criteria's force is the device's and their power the one it dissipates, F x stroke velocity (the
        # plant's -actuator_power: the same product of the same doubles, up to rounding of the sign flip)
        np.testing.assert_array_equal(resp[label].force, dev[label]["device_force"])
        np.testing.assert_allclose(resp[label].power, dev[label]["device_force"] * dev[label]["stroke_velocity"],
                                   rtol=1e-12, atol=0)
        assert np.mean(resp[label].power) > 0, label  # a damper dissipates
    # full voltage holds the TMD back against 0 V (measured 1.6 cm against 4.2 cm RMS stroke; 0.7 leaves a wide
    # margin on this deterministic seed)
    assert np.std(resp["passive_on"].stroke) < 0.7 * np.std(resp["passive_off"].stroke)
    # the MR damper following the tuned damping reduces the top floor's RMS displacement (measured J1 0.79; the
    # ideal tuned TMD gives 0.80 on the same load)
    assert res.criteria["passive"].J1 < 0.9


@pytest.mark.slow  # uses the run of the fixture above
@pytest.mark.parametrize("label", ["passive", "groundhook", "clipped_lqg", "passive_on"])
def test_device_force_equals_the_numpy_mr_model_on_the_recorded_motion(mr_run, label):
    sc, res = mr_run
    b = build_building(sc)
    dev = res.device[label]
    # the MR FMU's semantics (fmu/devices.py): F_k from the state at t_k and x_k, v_k; the step to t_k + dt moves
    # the stroke as x_k + v_k s with u_k held -- MRDamper.simulate on the recorded stroke, velocity and voltage
    # (the first 20 s of the 40 s: the numpy model on Python floats takes 0.7 s for them)
    k = 1000
    model = MRDamper(b.damper.params, step=b.damper.step)
    ref = model.simulate(res.responses[label].stroke[:k], dev["stroke_velocity"][:k], dev["voltage"][:k],
                         dt=sc.dt).force[:, 0]
    f = dev["device_force"][:k]
    # the FMU's C does numpy's arithmetic in the same order (bit-identical in tests/test_fmu_mr_damper.py); 1e-9 of
    # the peak force is the brief's bound
    assert np.abs(f - ref).max() <= 1e-9 * np.abs(ref).max()
    assert np.abs(ref).max() > 100.0  # a real force history (kN range), not zeros


@pytest.mark.slow  # uses the run of the fixture above
def test_mr_fmu_is_cached_and_keyed_apart_from_the_ideal_plant(mr_run, cache):
    sc, _res = mr_run
    ideal = _parse(TOWER + CONTROLLERS.split("[[controllers]]\nkind = \"mr_voltage\"")[0])
    k_mr, k_ideal = fmu_cache_key(sc, "tmd"), fmu_cache_key(ideal, "tmd")
    assert k_mr == {**k_ideal, "damper": "mr"}  # the TMD plant without viscous damper has its own key
    assert fmu_cache_key(sc, "bare") == fmu_cache_key(ideal, "bare")  # the bare building's is shared
    (folder,) = Path(cache).glob("mr_damper-*")
    fmu = folder / "mr_damper.fmu"
    stamp = fmu.stat().st_mtime_ns
    b = build_building(sc)
    assert sc.damper.export(sc, b, None, cache) == {"mr": fmu} and fmu.stat().st_mtime_ns == stamp  # not re-exported
    # the default internal step divides the master's step
    r = sc.dt / b.damper.step
    assert abs(r - round(r)) < 1e-9 * r


@pytest.mark.slow  # one FMU export of the ideal TMD plant and a 40 s run
def test_ideal_damper_runs_are_bit_identical_to_the_plain_wiring(cache):
    plain = _parse(TOWER + CONTROLLERS.split("[[controllers]]\nkind = \"groundhook\"")[0])
    ideal = _parse(TOWER + '[damper]\nkind = "ideal"\n' + CONTROLLERS.split("[[controllers]]\nkind = \"groundhook\"")[0])
    assert ideal.damper == plain.damper == IdealDamper() and ideal == plain.replace(path=ideal.path)
    assert fmu_cache_key(ideal, "tmd") == fmu_cache_key(plain, "tmd") and "damper" not in fmu_cache_key(
        ideal, "tmd")
    res = scn.run_scenario(ideal, None, write=False, fmu_cache=cache)
    assert res.device == {}
    # the run by hand, wired as before the damper kinds: load -> plant, passive damping -> plant.c_cmd
    b = build_building(ideal)
    load = draw_load(ideal, b, ideal.duration, run_seeds(ideal.seed).load)
    m = Master(step=ideal.dt, scheme="jacobi")
    m.add(FMUComponent("plant", cached_plant_fmu(ideal, b.plant, Path(cache), "tmd")))
    m.add(LoadPlayback("load", load))
    m.connect("load.F", "plant.F")
    ctrl = m.add(PassiveDamping("ctrl", b.plant.c_nominal))
    ctrl.switch_on(0.0, b.plant.c_nominal)
    m.connect("ctrl.c_cmd", "plant.c_cmd")
    rec = m.run(stop_time=ideal.duration, record=["plant.x", "plant.damper_force", "plant.damper_power"],
                every=ideal.dt)
    r = res.responses["passive"]
    np.testing.assert_array_equal(r.displacement, rec["plant.x"])  # bit-identical: the same FMU, inputs and steps
    np.testing.assert_array_equal(r.force, rec["plant.damper_force"])
    np.testing.assert_array_equal(r.power, rec["plant.damper_power"])


# --------------------------------------------------------------------------- the [damper] table
def test_damper_table_parses_the_mr_keys():
    sc = _parse(TOWER + """
[damper]
kind = "mr"
design_stroke = 0.2
force_ratio = 3
scaled = false
v_max = 1.5
step = 1e-4
[damper.parameters]
eta = 100.0
beta = -100.0
""" + CONTROLLERS)
    assert sc.damper == MRDamperKind(design_stroke=0.2, force_ratio=3.0, scaled=False,
                                     parameters=(("eta", 100.0), ("beta", -100.0)), v_max=1.5, step=1e-4)
    base = sc.damper.base_parameters()
    assert (base.eta, base.beta, base.k0) == (100.0, -100.0, MRDamperParameters.spencer1997().k0)
    assert sc.with_keys({"damper.design_stroke": 0.3}).damper.design_stroke == 0.3
    assert _parse(TOWER + CONTROLLERS.split("[[controllers]]\nkind = \"mr_voltage\"")[0]).damper == IdealDamper()
    # built in Python: the same checks
    with pytest.raises(ScenarioError, match=r"damper.design_stroke: expected a finite number > 0 m, got -1"):
        MRDamperKind(design_stroke=-1)
    with pytest.raises(ScenarioError, match=r"damper.step: expected a divisor of simulation.dt = 0.02 s, got 0.003"):
        sc.replace(damper=MRDamperKind(step=3e-3))
    with pytest.raises(ScenarioError, match=r"damper: expected a damper kind .*, got str"):
        sc.replace(damper="mr")


_FILE = r"\(scenario .*tower20mr.toml\)"


@pytest.mark.parametrize("damper, match", [
    ('kind = "magneto"', r"damper.kind: expected one of ideal, mr, got 'magneto'"),
    ('kind = "ideal"\ndesign_stroke = 0.1', r"damper.design_stroke: unknown key; expected one of \(none\) "
                                              r"\(kind 'ideal'\)"),
    ('kind = "mr"\nstroke = 0.1', r"damper.stroke: unknown key \(did you mean 'design_stroke'\?\); expected one of design_stroke, "
                                           r"force_ratio, scaled, parameters, v_max, step \(kind 'mr'\)"),
    ('kind = "mr"\ndesign_stroke = -0.1', r"damper.design_stroke: expected a finite number > 0 m, got -0.1"),
    ('kind = "mr"\nv_max = "high"', r"damper.v_max: expected a finite number > 0 V, got 'high'"),
    ('kind = "mr"\nv_max = 3.0', r"damper.v_max: expected at most the damper's u_max = 2.25 V, got 3.0"),
    ('kind = "mr"\nstep = 3e-3', r"damper.step: expected a divisor of simulation.dt = 0.02 s, got 0.003"),
    ('kind = "mr"\nscaled = 1', r"damper.scaled: expected true or false, got 1"),
    ('kind = "mr"\nparameters = 3', r"damper.parameters: expected a table of name = value \(SI\), got 3"),
    ('kind = "mr"\nparameters = {etta = 3.0}', r"damper.parameters.etta: unknown parameter \(did you mean 'eta'\?\)"),
    ('kind = "mr"\nparameters = {eta = -1.0}', r"damper.parameters.eta = -1.0: not a valid MR damper: "
                                                r"MRDamperParameters.eta must be positive"),
    ('kind = "mr"\nparameters = {eta = true}', r"damper.parameters.eta: expected a finite number \(SI units\), "
                                                r"got True"),
])
def test_bad_damper_keys_are_refused_naming_the_key_and_value(damper, match):
    with pytest.raises(ScenarioError, match=match + ".*" + _FILE):
        _parse(TOWER + "[damper]\n" + damper + "\n" + CONTROLLERS)


def test_controllers_and_connections_the_mr_damper_does_not_support_are_refused():
    with pytest.raises(ScenarioError, match=r"controllers\[1\].kind: the kind 'lq' needs an identified model .* "
                                            r"not supported with \[damper\] kind = 'mr' yet .*got 'lq'.*" + _FILE):
        _parse(TOWER + DAMPER + '[[controllers]]\nkind = "passive"\n[[controllers]]\nkind = "lq"\n')
    with pytest.raises(ScenarioError, match=r"controllers\[0\].kind: 'mr_voltage' commands an MR damper's voltage: "
                                            r"expected \[damper\] kind = 'mr', got 'ideal'.*" + _FILE):
        _parse(TOWER + '[[controllers]]\nkind = "mr_voltage"\n')
    with pytest.raises(ScenarioError, match=r"controllers\[0\].voltage: expected at most the damper's u_max = 2.25 V, "
                                            r"got 3.0"):
        _parse(TOWER + DAMPER + '[[controllers]]\nkind = "mr_voltage"\nvoltage = 3.0\n')
    wiring = '[[components]]\nname = "lag"\nfmu = "lag.fmu"\n[[connections]]\nfrom = "lag.y"\nto = "plant.c_cmd"\n'
    with pytest.raises(ScenarioError, match=r"connections\[0\].to: with \[damper\] kind = 'mr' the MR damper drives "
                                            r"plant.f_a .* got 'plant.c_cmd'.*" + _FILE):
        _parse(TOWER + DAMPER + CONTROLLERS + wiring)
    named = wiring.replace('"lag"', '"law"').replace("lag.y", "law.y").replace("plant.c_cmd", "sensors.x[1]")
    with pytest.raises(ScenarioError, match=r"components\[0\].name: with \[damper\] kind = 'mr' the runs have the "
                                            r"components 'mr' .* got 'law'.*" + _FILE):
        _parse(TOWER + DAMPER + CONTROLLERS + named)


def test_ssp_export_of_an_mr_scenario_is_refused_before_the_run(tmp_path):
    sc = _parse(TOWER + DAMPER + CONTROLLERS)
    with pytest.raises(ScenarioError, match=r"ssp: writing the runs of a scenario with \[damper\] kind = 'mr'"):
        scn.run_scenario(sc, tmp_path / "out", ssp=True)
    assert not (tmp_path / "out").exists()


def test_kinds_listing_names_the_damper_kinds_and_their_keys(capsys):
    assert main(["scenarios", "--kinds"]) == 0
    out = capsys.readouterr().out
    assert "damper kinds ([damper] kind = ..., default ideal):" in out
    assert "keys: design_stroke, force_ratio, scaled, parameters, v_max, step" in out
    assert "mr_voltage" in out and "clipped-optimal" in out
