"""The MR damper FMU (fmu/devices.py): validation, equality with numpy, coupling to a plant FMU."""

import dataclasses

import numpy as np
import pytest
from fmpy.validation import validate_fmu

import structures as st
from fmu import CosimError, FMUComponent, Master, Port, PythonComponent, export_plant
from fmu.devices import export_mr_damper
from fmu.errors import PlantExportError
from scenarios.controllers.mr_command import (
    ClippedOptimalVoltage,
    clipped_optimal_voltage,
    voltage_for_damping,
)
from scenarios.errors import ScenarioError
from structures.mr_damper import MRDamper, MRDamperParameters

STEP = 5e-5  # s, internal RK4 step of the Spencer damper FMU (recommended_step at 0.24 m/s: 4.4e-5)


class Playback(PythonComponent):
    """Plays precomputed records: output ``name`` at t_k is ``values[name][k]``."""

    def __init__(self, name, values, H, units):
        self.values = {k: np.asarray(v, dtype=float) for k, v in values.items()}
        self.H = H
        super().__init__(name, outputs=tuple(Port(k, unit=units[k]) for k in values))

    def initialize(self, t):
        for k, v in self.values.items():
            self.y[k] = v[0]

    def do_step(self, t, h):
        for k, v in self.values.items():
            self.y[k] = v[min(int(round((t + h) / self.H)), len(v) - 1)]


@pytest.fixture(scope="module", params=["2.0", "3.0"])
def spencer_fmu(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("mr") / f"mr{request.param[0]}.fmu"
    return export_mr_damper(path, fmi_version=request.param, step=STEP)


def test_fmu_validates(spencer_fmu):
    assert validate_fmu(str(spencer_fmu)) == []


def _drive(n, H):
    """A stroke of two harmonics and a command that switches between 0, 1.3 and 2.5 V (clipped to 2.25)."""
    t = np.arange(n + 1) * H
    w1, w2 = 2 * np.pi * 2.5, 2 * np.pi * 6.1
    x = 0.012 * np.sin(w1 * t) + 0.002 * np.sin(w2 * t + 0.3)
    v = 0.012 * w1 * np.cos(w1 * t) + 0.002 * w2 * np.cos(w2 * t + 0.3)
    u = np.array([0.0, 1.3, 2.5, -0.5])[(np.arange(n + 1) // 100) % 4]
    return x, v, u


def test_fmu_force_equals_numpy(spencer_fmu):
    H, n = 1e-3, 800  # 20 internal steps per communication step, 0.8 s
    x, v, u = _drive(n, H)
    m = Master(step=H, scheme="jacobi")
    m.add(FMUComponent("mr", spencer_fmu))
    m.add(Playback("src", {"x": x, "v": v, "u": u}, H, {"x": "m", "v": "m/s", "u": "V"}))
    for s in "xvu":
        m.connect(f"src.{s}", f"mr.{s}")
    rec = m.run(stop_time=n * H, record=["mr.F", "mr.z", "mr.u_f"])
    ref = MRDamper(MRDamperParameters.spencer1997(), step=STEP).simulate(x, v, u, dt=H)
    scale = np.abs(ref.force).max()
    # the same arithmetic in the same order in C and numpy: measured bit-identical (0.0)
    assert np.abs(rec["mr.F"] - ref.force[:, 0]).max() <= 1e-9 * scale
    assert np.abs(rec["mr.z"] - ref.z[:, 0]).max() <= 1e-9 * np.abs(ref.z).max()
    assert rec["mr.u_f"].max() <= 2.25 + 1e-12  # the 2.5 V command is clipped to u_max
    assert scale > 500.0  # the drive reaches the damper's working range (N)


def test_fmu_parameters_are_its_start_values_and_can_be_set(tmp_path):
    big = MRDamperParameters.spencer1997().scaled(force=100.0, stroke=10.0)
    path = export_mr_damper(tmp_path / "big.fmu", params=big, step=STEP)  # similar motion: the same step
    H, n = 1e-3, 300
    x, v, u = _drive(n, H)
    x, v = 10 * x, 10 * v
    m = Master(step=H, scheme="jacobi")  # the damper steps from t_k with the inputs of t_k, as simulate
    m.add(FMUComponent("mr", path, parameters={"u_max": 1.5}))
    m.add(Playback("src", {"x": x, "v": v, "u": u}, H, {"x": "m", "v": "m/s", "u": "V"}))
    for s in "xvu":
        m.connect(f"src.{s}", f"mr.{s}")
    rec = m.run(stop_time=n * H, record=["mr.F"])
    ref = MRDamper(dataclasses.replace(big, u_max=1.5), step=STEP).simulate(x, v, u, dt=H)
    # same arithmetic as numpy (see above); 1e-9 is the bound
    assert np.abs(rec["mr.F"] - ref.force[:, 0]).max() <= 1e-9 * np.abs(ref.force).max()


def test_fmu_state_save_restore_and_serialisation(spencer_fmu, tmp_path):
    """Get / set / serialise of the FMU state (the core's PlantState through the plant's wrappers)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(spencer_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    v2 = md.fmiVersion == "2.0"
    cls = FMU2Slave if v2 else FMU3Slave
    token = md.guid if v2 else md.instantiationToken
    slave = cls(guid=token, unzipDirectory=extract(str(spencer_fmu), unzipdir=str(tmp_path / "x")),
                modelIdentifier=md.coSimulation.modelIdentifier)
    slave.instantiate()
    try:
        if v2:
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
        else:
            slave.enterInitializationMode(startTime=0.0)
        slave.exitInitializationMode()
        set_ = slave.setReal if v2 else slave.setFloat64
        get_ = slave.getReal if v2 else slave.getFloat64
        x, v, u = _drive(60, 1e-3)

        def run(k0, k1):
            out = []
            for k in range(k0, k1):
                set_([vr["x"], vr["v"], vr["u"]], [x[k], v[k], u[k]])
                out.append(get_([vr["F"]])[0])
                slave.doStep(k * 1e-3, 1e-3)
            return np.array(out)

        run(0, 20)
        saved = slave.getFMUstate() if v2 else slave.getFMUState()
        first = run(20, 60)
        data = (slave.serializeFMUstate if v2 else slave.serializeFMUState)(saved)
        (slave.setFMUstate if v2 else slave.setFMUState)(saved)
        np.testing.assert_array_equal(run(20, 60), first)  # the state is all the FMU remembers
        restored = (slave.deSerializeFMUstate if v2 else slave.deserializeFMUState)(data)
        (slave.setFMUstate if v2 else slave.setFMUState)(restored)
        np.testing.assert_array_equal(run(20, 60), first)
    finally:
        slave.freeInstance()


def test_fmu_refuses_a_step_that_is_not_a_multiple(spencer_fmu):
    m = Master(step=1.23e-4)
    m.add(FMUComponent("mr", spencer_fmu))
    with pytest.raises(CosimError, match="not an integer multiple of the FMU's internal step"):
        m.run(stop_time=10 * 1.23e-4)


def test_fmu_refuses_bad_parameters_at_initialisation(spencer_fmu):
    m = Master(step=1e-3)
    m.add(FMUComponent("mr", spencer_fmu, parameters={"eta": -1.0}))  # checked when initialisation ends
    with pytest.raises(CosimError, match="'eta' must be positive"):
        m.run(stop_time=1e-2)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"step": 0.0}, "step must be a positive finite number of seconds, got 0.0"),
    ({"fmi_version": "1.0"}, "fmi_version must be '2.0' or '3.0', got '1.0'"),
    ({"params": {"eta": 190.0}}, "params must be structures.mr_damper.MRDamperParameters, got dict"),
    ({"model_identifier": "mr-damper"}, "model_identifier must be a C identifier"),
])
def test_export_refuses_bad_arguments(tmp_path, kwargs, match):
    with pytest.raises(PlantExportError, match=match):
        export_mr_damper(tmp_path / "x.fmu", **kwargs)


# ---------------------------------------------------------------------------------------------- coupling
H_PLANT = 0.01  # s, macro step and the plant FMU's internal step
MR_STEP = 5e-5  # s, 200 RK4 steps per macro step (recommended_step for the run below: 1.7e-4 s)


@pytest.fixture(scope="module")
def mr_building(tmp_path_factory):
    """A 5-storey shear building with a TMD whose semi-active damper is replaced by an MR damper."""
    bare = st.shear_building(np.full(5, 2e5), np.full(5, 2e8), damping=st.ModalDamping([0.01] * 5))
    tuned = st.SemiActiveTMD.tuned(bare, mass=2e4)
    passive_free = dataclasses.replace(tuned, damping=0.0, c_min=0.0, c_max=0.0)  # the MR damper is the damper
    plant = st.attach_tmd(bare, passive_free).plant()
    params = MRDamperParameters.for_tmd(damping=tuned.damping, stroke=0.05,
                                        frequency_hz=tuned.tuning.frequency_hz)
    d = tmp_path_factory.mktemp("cosim")
    return {
        "plant": plant, "params": params, "bare": bare, "tuned": tuned,
        "plant_fmu": export_plant(plant, d / "plant5.fmu", step=H_PLANT, model_identifier="plant5"),
        "mr_fmu": export_mr_damper(d / "mr.fmu", params=params, step=MR_STEP),
    }


def _coupled(mr_building, w, volts):
    n = w.shape[0] - 1
    m = Master(step=H_PLANT, scheme="jacobi")
    m.add(FMUComponent("plant", mr_building["plant_fmu"]))
    m.add(FMUComponent("mr", mr_building["mr_fmu"]))
    m.add(Playback("wind", {"F_5": w[:, 0]}, H_PLANT, {"F_5": "N"}))
    m.add(Playback("cmd", {"u": np.full(n + 1, volts)}, H_PLANT, {"u": "V"}))
    m.connect("wind.F_5", "plant.F_5")
    m.connect("cmd.u", "mr.u")
    m.connect("plant.stroke", "mr.x")
    m.connect("plant.stroke_velocity", "mr.v")
    m.connect("mr.F", "plant.f_a", factor=-1.0)  # the damper resists the stroke: -F on the TMD
    return m.run(stop_time=n * H_PLANT, record=["plant.x_5", "plant.stroke", "plant.stroke_velocity", "mr.F",
                                               "plant.f_a"])


def _numpy_coupled(mr_building, w, volts):
    """The same co-simulation written out: plant and damper step from t_k with the exchange of t_k."""
    plant = mr_building["plant"]
    disc = plant.discretize(H_PLANT)
    mr = MRDamper(mr_building["params"], step=MR_STEP)
    i_s, i_v = plant.output_names.index("stroke"), plant.output_names.index("stroke_velocity")
    x = np.zeros(plant.n_states)
    s = mr.initial_state()
    wf = np.zeros((w.shape[0], plant.n_floors))
    wf[:, -1] = w[:, 0]
    strokes = np.empty(w.shape[0])
    for k in range(w.shape[0]):
        y = plant.outputs(x, wf[k], 0.0)
        sk, vk = y[i_s], y[i_v]
        f = float(mr.force(s, sk, vk)[0])
        strokes[k] = sk
        x = disc.step(x, wf[k], 0.0, f_a=-f)
        s = mr.advance(s, sk, vk, volts, H_PLANT)
    return strokes


def test_plant_and_mr_damper_fmus_coupled_by_the_master(mr_building):
    n = 300  # 3 s
    rng = np.random.default_rng(7)
    w = 1.5e5 * rng.standard_normal((n + 1, 1))  # white force on the top floor, N: strokes of a few mm
    rec = _coupled(mr_building, w, 1.0)
    np.testing.assert_array_equal(rec["plant.f_a"], -rec["mr.F"])  # the force went back with its sign
    ref = _numpy_coupled(mr_building, w, 1.0)
    # plant FMU = numpy stepper to 1e-13 (fmu/export.py), MR FMU = numpy to rounding; a stable loop
    assert np.abs(rec["plant.stroke"] - ref).max() <= 1e-9 * np.abs(ref).max()
    # the device dissipates: mean power F * stroke velocity is positive
    assert np.mean(rec["mr.F"] * rec["plant.stroke_velocity"]) > 0
    # a higher voltage (more yield force) holds the TMD back: smaller stroke
    # (measured 2.4 mm against 6.4 mm RMS: the 1 V yield force locks the TMD more often than 0 V does)
    off = _coupled(mr_building, w, 0.0)
    assert np.std(rec["plant.stroke"]) < 0.7 * np.std(off["plant.stroke"])


# ---------------------------------------------------------------------------------------------- command law
@pytest.mark.parametrize(("f_c", "f", "v"), [
    (2.0, 1.0, 2.25),    # desired force larger, same direction: raise the voltage
    (1.0, 2.0, 0.0),     # the damper already pushes harder than desired: let it decay
    (-2.0, -1.0, 2.25),  # the same in the other direction
    (2.0, -1.0, 0.0),    # the damper pushes the wrong way: no voltage
    (0.0, 0.0, 0.0),     # H(0) = 0
    (1.0, 1.0, 0.0),
])
def test_clipped_optimal_voltage_follows_dyke_1996(f_c, f, v):
    assert clipped_optimal_voltage(f_c, f, 2.25) == v


def test_clipped_optimal_voltage_broadcasts_and_maps_damping():
    got = clipped_optimal_voltage(np.array([[2.0], [-3.0]]), np.array([1.0, -1.0, 3.0]), 1.5)
    np.testing.assert_array_equal(got, [[1.5, 0.0, 0.0], [0.0, 1.5, 0.0]])
    # a damping command asks for the dashpot force c * sv
    np.testing.assert_array_equal(voltage_for_damping(1000.0, [0.1, 0.1, -0.1], [50.0, 150.0, -50.0], 2.0),
                                  [2.0, 0.0, 2.0])


@pytest.mark.parametrize(("args", "match"), [
    ((1.0, np.nan, 2.25), "f_measured: expected finite values, got nan"),
    ((1.0, 1.0, -1.0), "v_max: expected a finite voltage >= 0 V, got -1.0"),
    ((np.zeros(2), np.zeros(3), 1.0), "f_desired, f_measured: shapes \\(2,\\) and \\(3,\\) do not broadcast"),
])
def test_clipped_optimal_voltage_refuses_bad_input(args, match):
    with pytest.raises(ScenarioError, match=match):
        clipped_optimal_voltage(*args)


def test_voltage_for_damping_refuses_negative_damping():
    with pytest.raises(ScenarioError, match="c_cmd: expected damping >= 0 N s/m, got -5.0"):
        voltage_for_damping(-5.0, 0.1, 1.0, 2.25)


def test_clipped_optimal_mr_damper_follows_a_tuned_damping_command(mr_building):
    """Damping controller -> clipped-optimal law -> MR FMU -> plant FMU, against the ideal tuned TMD."""
    n = 1000  # 10 s
    bare_plant = mr_building["plant"]
    tuned = mr_building["tuned"]
    # a white top-floor force that gives strokes of the damper's design amplitude (4.6 cm RMS)
    w = 1e6 * np.random.default_rng(7).standard_normal(n + 1)
    m = Master(step=H_PLANT, scheme="jacobi")
    m.add(FMUComponent("plant", mr_building["plant_fmu"]))
    m.add(FMUComponent("mr", mr_building["mr_fmu"]))
    m.add(Playback("wind", {"F_5": w}, H_PLANT, {"F_5": "N"}))
    m.add(Playback("ctrl", {"c_cmd": np.full(n + 1, tuned.damping)}, H_PLANT, {"c_cmd": "N.s/m"}))
    m.add(ClippedOptimalVoltage("law", v_max=mr_building["params"].u_max))
    for src, dst in (("wind.F_5", "plant.F_5"), ("plant.stroke", "mr.x"), ("plant.stroke_velocity", "mr.v"),
                     ("ctrl.c_cmd", "law.c_cmd"), ("plant.stroke_velocity", "law.stroke_velocity"),
                     ("mr.F", "law.F"), ("law.u", "mr.u")):
        m.connect(src, dst)
    m.connect("mr.F", "plant.f_a", factor=-1.0)
    rec = m.run(stop_time=n * H_PLANT, record=["plant.x_5", "law.u"])
    assert set(np.unique(rec["law.u"])) == {0.0, mr_building["params"].u_max}  # the law switches
    ideal = st.attach_tmd(mr_building["bare"], tuned).plant().discretize(H_PLANT)
    wf = np.zeros((n + 1, bare_plant.n_floors))
    wf[:, -1] = w
    ref = ideal.simulate(wf, np.full(n + 1, tuned.damping))
    skip = slice(300, None)
    rms = np.std(rec["plant.x_5"][skip])
    ratio = rms / np.std(ref["x_5"][skip])
    # RMS top displacement over the ideal tuned TMD's on the same force: measured 1.05 with the law; a constant
    # 0 V gave 1.07, 0.5 V 1.02, 1 V 1.04, full voltage 1.33 (it locks the TMD). 0.9-1.2 bounds a working law.
    assert 0.9 < ratio < 1.2
    full = _coupled(mr_building, w[:, None], mr_building["params"].u_max)
    assert rms < 0.9 * np.std(full["plant.x_5"][skip])
