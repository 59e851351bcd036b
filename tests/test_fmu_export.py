"""Tests of fmu.export.export_plant: the exported plant FMU against the structures stepper.

The benchmark FMU is built once per FMI version for the module (about 1.5 s of gcc each).
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import pathlib
import shutil
from dataclasses import dataclass

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu

import structures as st
from fmu import PlantExportError, export_plant
from fmu.errors import FMUBuildError

VERSIONS = ("2.0", "3.0")
DT = 0.01  # s, internal step of the benchmark FMU


@dataclass(frozen=True)
class Built:
    """An exported FMU, extracted once."""

    path: str
    version: str
    md: object
    unzipdir: str
    vr: dict

    def instance(self, name: str = "plant") -> Slave:
        return Slave(self, name)


def _build(plant, directory, version, **kw) -> Built:
    path = export_plant(plant, directory / f"plant_{version[0]}.fmu", fmi_version=version, **kw)
    md = fmpy.read_model_description(str(path))
    return Built(str(path), version, md, fmpy.extract(str(path), str(directory / f"x{version[0]}")),
                 {v.name: v.valueReference for v in md.modelVariables})


class Slave:
    """One FMU instance (FMI 2 or 3 behind one small API), with the log messages it sent."""

    def __init__(self, built: Built, name: str) -> None:
        self.version, self.vr, self.messages = built.version, built.vr, []
        args = dict(guid=built.md.guid, unzipDirectory=built.unzipdir, instanceName=name,
                    modelIdentifier=built.md.coSimulation.modelIdentifier)
        if self.version == "2.0":
            self.fmu = FMU2Slave(**args)
            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: self.messages.append(msg.decode()))
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
            addLoggerProxy(ctypes.byref(cb))
            self._cb = cb
            self.fmu.instantiate(callbacks=cb)
        else:
            self.fmu = FMU3Slave(**args)
            self._log = lambda env, status, cat, msg: self.messages.append(msg.decode())
            self.fmu.instantiate(logMessage=self._log)

    def init(self, t0: float = 0.0, **values) -> Slave:
        if self.version == "2.0":
            self.fmu.setupExperiment(startTime=t0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=t0)
        if values:
            self.set(**values)
        self.fmu.exitInitializationMode()
        return self

    def set(self, **values) -> None:
        self.set_many(list(values), list(values.values()))

    def set_many(self, names, values) -> None:
        vrs = [self.vr[n] for n in names]
        (self.fmu.setReal if self.version == "2.0" else self.fmu.setFloat64)(vrs, [float(v) for v in values])

    def get(self, names) -> np.ndarray:
        vrs = [self.vr[n] for n in names]
        return np.array((self.fmu.getReal if self.version == "2.0" else self.fmu.getFloat64)(vrs))

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def get_state(self):
        return self.fmu.getFMUstate() if self.version == "2.0" else self.fmu.getFMUState()

    def set_state(self, s) -> None:
        (self.fmu.setFMUstate if self.version == "2.0" else self.fmu.setFMUState)(s)

    def serialize(self, s) -> bytes:
        return (self.fmu.serializeFMUstate if self.version == "2.0" else self.fmu.serializeFMUState)(s)

    def deserialize(self, data: bytes):
        return (self.fmu.deSerializeFMUstate if self.version == "2.0" else self.fmu.deserializeFMUState)(data)

    def free_state(self, s) -> None:
        (self.fmu.freeFMUstate if self.version == "2.0" else self.fmu.freeFMUState)(s)

    def close(self) -> None:
        self.fmu.freeInstance()


# ------------------------------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def plant(b76_plant) -> st.Plant:
    return b76_plant


@pytest.fixture(scope="module")
def disc(plant):
    return plant.discretize(DT)


@pytest.fixture(scope="module")
def built(plant, tmp_path_factory) -> dict[str, Built]:
    d = tmp_path_factory.mktemp("b76_fmu")
    return {v: _build(plant, d, v, step=DT) for v in VERSIONS}


@pytest.fixture(params=VERSIONS, ids=lambda v: f"fmi{v[0]}")
def fmu(request, built) -> Built:
    return built[request.param]


@pytest.fixture
def slave(fmu):
    s = fmu.instance()
    yield s
    s.close()


def _forces(plant, rng, n):
    return rng.normal(0.0, 2e5, (n, plant.n_floors))


def _floor_outputs(plant) -> list[str]:
    return [f"{k}_{s}" for k in "xva" for s in plant.floor_names]


def _rel(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - b)) / np.max(np.abs(b)))


# ------------------------------------------------------------------------------------------ validation
def test_validates(fmu):
    assert validate_fmu(fmu.path) == []


def test_every_fmi_function_is_exported(fmu):
    import re

    from fmu.build import fmi_headers_dir

    major = fmu.version[0]
    header = (fmi_headers_dir(fmu.version) / f"fmi{major}FunctionTypes.h").read_text()
    names = set(re.findall(rf"\b(fmi{major}[A-Z]\w*)TYPE\s*\(", header))
    lib = ctypes.CDLL(str(next(pathlib.Path(fmu.unzipdir, "binaries").glob("*/plant.so"))))
    assert len(names) > 40
    assert sorted(n for n in names if not hasattr(lib, n)) == []


def test_variables_and_units(fmu, plant):
    v = {x.name: x for x in fmu.md.modelVariables}
    outputs = [x.name for x in fmu.md.modelVariables if x.causality == "output"]
    assert outputs == list(plant.output_names)
    assert [x.name for x in fmu.md.modelVariables if x.causality == "input"] == [
        *(f"F_{s}" for s in plant.floor_names), "c_cmd", "f_a", "a_g"]
    assert all(v[s].causality == "local" for s in plant.state_names)
    assert v["step"].variability == "constant" and float(v["step"].start) == DT
    assert v["c_min"].variability == "tunable" and float(v["c_max"].start) == plant.c_max
    assert float(v["c_cmd"].start) == plant.c_nominal
    units = {"F_1": "N", "c_cmd": "N.s/m", "f_a": "N", "x_1": "m", "v_3": "m/s", "a_76": "m/s2",
             "damping": "N.s/m", "damper_force": "N", "damper_power": "W", "time": "s", "q1": "m", "qd1": "m/s"}
    assert {n: v[n].unit for n in units} == units
    if fmu.version == "3.0":
        assert float(fmu.md.coSimulation.fixedInternalStepSize) == DT


def test_output_dependencies_exact(fmu, plant):
    _, Dl, dl = plant.output_matrices()
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in fmu.md.outputs}
    for i, name in enumerate(plant.linear_output_names):
        expect = [f"F_{plant.floor_names[j]}" for j in np.flatnonzero(Dl[i])]
        expect += ["c_cmd", "f_a"] if dl[i] != 0 else []
        assert deps[name] == sorted(expect), name
    assert deps["x_1"] == [] and deps["v_76"] == [] and deps["stroke"] == []
    assert len(deps["a_1"]) == int(np.count_nonzero(Dl[plant.output_index("a_1")])) + 2
    assert deps["damping"] == deps["damper_force"] == deps["damper_power"] == ["c_cmd"]
    assert deps["actuator_power"] == ["f_a"]
    init = {u.variable.name: sorted(d.name for d in u.dependencies) for u in fmu.md.initialUnknowns}
    assert init["damping"] == ["c_cmd", "c_max", "c_min"] and init["x_1"] == []


# ------------------------------------------------------------------------------------------ accuracy
def test_matches_structures_stepper(fmu, plant, disc, rng):
    """60 s of white-noise wind and active force, damping switching between its bounds every 0.5 s."""
    n = 6000
    w = _forces(plant, rng, n)
    f_a = rng.normal(0.0, 2e4, n)
    t = np.arange(n) * DT
    c = np.where(np.floor(t / 0.5) % 2 == 0, plant.c_min, plant.c_max)
    resp = disc.simulate(w, c, f_a=f_a)

    rows = np.repeat(np.arange(n), 2)  # a piecewise-constant signal: every time point repeated
    names = [*(f"F_{s}" for s in plant.floor_names), "c_cmd", "f_a"]
    sig = np.zeros(2 * n, dtype=[("time", float)] + [(nm, float) for nm in names])
    sig["time"] = np.repeat(np.arange(n + 1) * DT, 2)[1:-1]
    for j, nm in enumerate(names[:-2]):
        sig[nm] = w[rows, j]
    sig["c_cmd"], sig["f_a"] = c[rows], f_a[rows]
    outs = [*_floor_outputs(plant), "damping", "stroke", "damper_force"]
    res = fmpy.simulate_fmu(fmu.path, stop_time=n * DT, output_interval=DT, input=sig, output=outs)
    assert res.shape == (n + 1,) and np.allclose(res["time"], resp.time, rtol=0, atol=1e-9)

    # fmpy samples the outputs after doStep, before it applies the next inputs: the feedthrough
    # of the outputs at t_k is from the inputs of step k - 1.
    lag = lambda a: np.concatenate([a[:1], a])  # noqa: E731
    ref = plant.outputs(resp.states, lag(w), lag(c), lag(f_a))
    worst = {k: max(_rel(res[nm], ref[:, plant.output_index(nm)]) for nm in outs if nm.startswith(k + "_"))
             for k in "xva"}
    assert worst["x"] < 1e-9 and worst["v"] < 1e-9 and worst["a"] < 1e-9, worst
    assert _rel(res["x_76"], resp["x_76"]) < 1e-12
    np.testing.assert_array_equal(res["damping"][1:], c)
    assert _rel(res["damper_force"], ref[:, plant.output_index("damper_force")]) < 1e-9


def test_multiple_communication_step_runs_substeps(fmu, plant, rng):
    w = _forces(plant, rng, 1)[0]
    names = [f"F_{s}" for s in plant.floor_names]
    a, b = fmu.instance("a").init(), fmu.instance("b").init()
    try:
        for s in (a, b):
            s.set_many(names, w)
        a.step(0.0, 5 * DT)
        for k in range(5):
            b.step(k * DT, DT)
        assert _rel(a.get(plant.state_names), b.get(plant.state_names)) < 1e-13
    finally:
        a.close(), b.close()


# ------------------------------------------------------------------------------------------ FMU state
def test_state_save_restore_gives_identical_outputs(slave, plant, rng):
    w = _forces(plant, rng, 110)
    names = [f"F_{s}" for s in plant.floor_names] + ["c_cmd"]
    outs = _floor_outputs(plant) + ["damping", "stroke"]
    slave.init()

    def run(k0, k1):
        rec = []
        for k in range(k0, k1):
            slave.set_many(names, [*w[k], plant.c_max if k % 7 < 3 else plant.c_min])
            slave.step(k * DT, DT)
            rec.append(slave.get(outs))
        return np.array(rec)

    run(0, 10)
    saved = slave.get_state()
    first = run(10, 110)
    data = slave.serialize(saved)
    slave.set_state(saved)
    np.testing.assert_array_equal(run(10, 110), first)
    restored = slave.deserialize(data)
    slave.set_state(restored)
    np.testing.assert_array_equal(run(10, 110), first)
    slave.free_state(saved), slave.free_state(restored)


def test_deserialize_rejects_foreign_bytes(slave):
    slave.init()
    with pytest.raises(FMICallException):
        slave.deserialize(b"\0" * 64)
    assert "bytes, expected" in slave.messages[-1]


def test_two_instances_do_not_interfere(fmu, plant, rng):
    wa, wb = _forces(plant, rng, 50), _forces(plant, rng, 50)
    names = [f"F_{s}" for s in plant.floor_names] + ["c_cmd"]
    a, b, solo = (fmu.instance(nm).init() for nm in ("a", "b", "solo"))
    try:
        for k in range(50):  # interleaved
            a.set_many(names, [*wa[k], plant.c_min])
            b.set_many(names, [*wb[k], plant.c_max])
            a.step(k * DT, DT), b.step(k * DT, DT)
        for k in range(50):
            solo.set_many(names, [*wa[k], plant.c_min])
            solo.step(k * DT, DT)
        outs = _floor_outputs(plant)
        np.testing.assert_array_equal(a.get(outs), solo.get(outs))
        assert _rel(a.get(outs), b.get(outs)) > 0.1
    finally:
        a.close(), b.close(), solo.close()


# ------------------------------------------------------------------------------------------ errors
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", ["F_3", "c_cmd", "f_a"])
def test_non_finite_input_rejected(slave, name, value):
    slave.init()
    slave.step(0.0, DT)
    saved = slave.get_state()
    before = slave.get([name])
    with pytest.raises(FMICallException):
        slave.set(**{name: value})
    assert f"'{name}' must be finite" in slave.messages[-1]
    np.testing.assert_array_equal(slave.get([name]), before)  # nothing stored
    with pytest.raises(FMICallException):  # the error state: no stepping until restored
        slave.step(DT, DT)
    assert "phase 'error'" in slave.messages[-1]
    slave.set_state(saved)
    slave.step(DT, DT)
    slave.free_state(saved)


def test_wrong_phase_rejected(slave):
    with pytest.raises(FMICallException):
        slave.step(0.0, DT)
    assert "called in phase 'instantiated'" in slave.messages[-1]
    slave.fmu.reset()
    slave.init()
    for name, value, why in (("x_1", 1.0, "is not an input or a parameter"), ("q1", 1.0, "is not an input"),
                             ("step", 0.1, "is a constant"), ("time", 1.0, "is not an input")):
        with pytest.raises(FMICallException):
            slave.set(**{name: value})
        assert why in slave.messages[-1], slave.messages[-1]
        slave.fmu.reset()
        slave.init()
    slave.fmu.terminate()
    with pytest.raises(FMICallException):
        slave.step(0.0, DT)
    assert "called in phase 'terminated'" in slave.messages[-1]


def test_unsupported_function_logged(slave):
    slave.init()
    with pytest.raises(FMICallException):
        if slave.version == "2.0":
            slave.fmu.getDirectionalDerivative([slave.vr["x_1"]], [slave.vr["F_1"]], [1.0])
        else:
            slave.fmu.getDirectionalDerivative([slave.vr["x_1"]], [slave.vr["F_1"]], [1.0])
    assert "not supported" in slave.messages[-1]


@pytest.mark.parametrize("h", [0.015, 0.5 * DT, 0.0, -DT, DT * (1 + 1e-6)])
def test_communication_step_not_multiple(slave, h):
    slave.init()
    with pytest.raises(FMICallException):
        slave.step(0.0, h)
    if h > 0:
        assert "not an integer multiple" in slave.messages[-1] and "0.01" in slave.messages[-1]


def test_communication_step_within_tolerance_accepted(slave):
    slave.init()
    slave.step(0.0, 3 * DT * (1 + 1e-12))
    assert slave.get(["time"])[0] == pytest.approx(3 * DT, rel=1e-12)


def test_wrong_communication_point_rejected(slave):
    slave.init()
    with pytest.raises(FMICallException):
        slave.step(1.0, DT)
    assert "differs from the FMU time" in slave.messages[-1]


# ------------------------------------------------------------------------------------------ damping
def test_clipping_reported_in_damping_output(slave, plant):
    slave.init()
    for cmd, applied in ((10 * plant.c_max, plant.c_max), (-5.0, plant.c_min),
                         (0.5 * (plant.c_min + plant.c_max), 0.5 * (plant.c_min + plant.c_max))):
        slave.set(c_cmd=cmd)
        assert slave.get(["damping", "c_cmd"]).tolist() == [applied, cmd]


def test_damping_bounds_are_honoured(fmu, plant, rng):
    """Tunable c_min / c_max: the FMU with new bounds matches the stepper of a plant with those bounds."""
    lo, hi = 0.3 * plant.c_nominal, 1.5 * plant.c_nominal
    w = _forces(plant, rng, 200)
    c = np.where(np.arange(200) % 20 < 10, 0.0, 1e9)  # always clipped to a bound
    s = fmu.instance().init(c_min=lo, c_max=hi)
    try:
        names = [f"F_{f}" for f in plant.floor_names] + ["c_cmd"]
        for k in range(200):
            s.set_many(names, [*w[k], c[k]])
            s.step(k * DT, DT)
        assert s.get(["damping"])[0] == hi
        ref = plant.discretize(DT).simulate(w, np.clip(c, lo, hi))
        assert _rel(s.get(plant.state_names), ref.states[-1]) < 1e-10
        s.set(c_max=lo)  # tunable in step mode, applies from the next step
        assert s.get(["damping"])[0] == lo
    finally:
        s.close()


def test_bad_bounds_rejected(slave, plant):
    slave.init()
    with pytest.raises(FMICallException):
        slave.set(c_min=-1.0)
    assert "'c_min' must be non-negative" in slave.messages[-1]
    slave.fmu.reset()
    slave.init()
    slave.set(c_min=plant.c_max, c_max=plant.c_min)
    with pytest.raises(FMICallException):
        slave.step(0.0, DT)
    assert "bounds are inverted" in slave.messages[-1]


# ------------------------------------------------------------------------------------------ other plants
@pytest.mark.parametrize("version", VERSIONS, ids=lambda v: f"fmi{v[0]}")
def test_modal_plant(version, b76_tmd, tmp_path, rng):
    plant = b76_tmd.plant(modes=10)
    b = _build(plant, tmp_path, version, step=0.02)
    assert validate_fmu(b.path) == []
    w = _forces(plant, rng, 100)
    ref = plant.discretize(0.02).simulate(w, plant.c_max)
    s = b.instance().init(c_cmd=plant.c_max)
    try:
        names = [f"F_{f}" for f in plant.floor_names]
        for k in range(100):
            s.set_many(names, w[k])
            s.step(k * 0.02, 0.02)
        assert _rel(s.get(["x_76", "x_1", "stroke"]), ref.outputs[-1, [plant.output_index(n) for n in
                                                                      ("x_76", "x_1", "stroke")]]) < 1e-10
        assert b.md.modelVariables[-1].unit is None  # modal coordinates: no unit
    finally:
        s.close()


def test_plant_without_tmd(b76, tmp_path, rng):
    plant = b76.plant(modes=4)
    b = _build(plant, tmp_path, "2.0", step=0.05)
    assert validate_fmu(b.path) == []
    assert not {"c_cmd", "f_a", "c_min", "damping"} & set(b.vr)
    w = _forces(plant, rng, 40)
    ref = plant.discretize(0.05).simulate(w, 0.0)
    s = b.instance().init()
    try:
        for k in range(40):
            s.set_many([f"F_{f}" for f in plant.floor_names], w[k])
            s.step(k * 0.05, 0.05)
        assert _rel(s.get(plant.state_names), ref.states[-1]) < 1e-12
    finally:
        s.close()


# ------------------------------------------------------------------------------------------ source FMU
def test_source_fmu_rebuilds_with_fmpy(fmu, plant, tmp_path, rng):
    """The packed sources alone rebuild the binary through fmpy's CMake path (``fmpy compile``)."""
    from fmpy.build import build_platform_binary

    src = tmp_path / "fmu"
    shutil.copytree(fmu.unzipdir, src, ignore=shutil.ignore_patterns("binaries"))
    build_platform_binary(str(src))
    rebuilt = dataclasses.replace(fmu, unzipdir=str(src))
    w = _forces(plant, rng, 20)
    names = [f"F_{f}" for f in plant.floor_names]
    a, b = fmu.instance("orig").init(), rebuilt.instance("rebuilt").init()
    try:
        for k in range(20):
            for s in (a, b):
                s.set_many(names, w[k])
                s.step(k * DT, DT)
        assert _rel(b.get(_floor_outputs(plant)), a.get(_floor_outputs(plant))) < 1e-12
    finally:
        a.close(), b.close()


# ------------------------------------------------------------------------------------------ arguments
@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(fmi_version="1.0"), "fmi_version must be '2.0' or '3.0', got '1.0'"),
    (dict(step=0.0), "step must be a positive finite number"),
    (dict(step=-0.01), "step must be a positive finite number"),
    (dict(step=math.nan), "step must be a positive finite number"),
    (dict(step=True), "step must be a positive finite number"),
    (dict(model_identifier="1plant"), "model_identifier must be a C identifier, got '1plant'"),
    (dict(model_identifier="my-plant"), "model_identifier must be a C identifier"),
    (dict(c_nominal=-5.0), "cannot export the plant at step=0.01 s: c_nominal must be non-negative"),
], ids=["version", "step0", "step_neg", "step_nan", "step_bool", "id_digit", "id_dash", "c_nom_neg"])
def test_bad_arguments(plant, tmp_path, kwargs, match):
    with pytest.raises(PlantExportError, match=match):
        export_plant(plant, tmp_path / "p.fmu", **kwargs)
    assert not (tmp_path / "p.fmu").exists()


def test_not_a_plant(tmp_path):
    with pytest.raises(PlantExportError, match="plant must be a structures.Plant, got str"):
        export_plant("plant", tmp_path / "p.fmu")


def test_gcc_missing_is_a_clear_error(b76, tmp_path, monkeypatch):
    real_which = shutil.which
    monkeypatch.setattr(shutil, "which", lambda name, *a, **k: None if name == "gcc" else real_which(name, *a, **k))
    with pytest.raises(FMUBuildError, match="gcc not found on PATH"):
        export_plant(b76.plant(modes=2), tmp_path / "p.fmu")
