"""The MR damper end to end: a 20-storey tower's scenario with ``[damper] kind = "mr"`` run through its FMUs (five
controllers, one with a training run); the device force equals the numpy MR model on the recorded motion; the
MR FMU is cached apart from the ideal plant; an ideal damper is bit-identical to the plain wiring."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from tower20_scenario import CONTROLLERS, DAMPER, MR_TOWER, parse_tower

import scenarios as scn
from fmu import FMUComponent, Master
from scenarios.controllers import PassiveDamping
from scenarios.damper import IdealDamper
from scenarios.fmu_cache import cached_plant_fmu
from scenarios.run import build_building, draw_load, fmu_cache_key
from scenarios.run_master import LoadPlayback, run_seeds
from structures.mr_damper import MRDamper


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("fmu_cache")


@pytest.fixture(scope="module")
def mr_run(cache):
    sc = parse_tower(MR_TOWER + DAMPER + CONTROLLERS)
    return sc, scn.run_scenario(sc, None, write=False, fmu_cache=cache)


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


def test_mr_fmu_is_cached_and_keyed_apart_from_the_ideal_plant(mr_run, cache):
    sc, _res = mr_run
    ideal = parse_tower(MR_TOWER + CONTROLLERS.split("[[controllers]]\nkind = \"mr_voltage\"")[0])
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


def test_ideal_damper_runs_are_bit_identical_to_the_plain_wiring(cache):
    plain = parse_tower(MR_TOWER + CONTROLLERS.split("[[controllers]]\nkind = \"groundhook\"")[0])
    ideal = parse_tower(MR_TOWER + '[damper]\nkind = "ideal"\n' + CONTROLLERS.split("[[controllers]]\nkind = \"groundhook\"")[0])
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
