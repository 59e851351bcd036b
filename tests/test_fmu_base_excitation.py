"""The exported plant FMU's ground acceleration input a_g (FMI 2.0 and 3.0) against the numpy stepper."""

from __future__ import annotations

import math

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

import structures as st
from fmu import FMUComponent, Master, Port, PythonComponent, export_plant

VERSIONS = ("2.0", "3.0")
DT = 0.01  # s, internal step of the benchmark FMUs


def _export(plant: st.Plant, directory, version: str, step: float) -> dict:
    path = export_plant(plant, directory / f"plant_{version[0]}.fmu", fmi_version=version, step=step)
    return {"path": str(path), "md": fmpy.read_model_description(str(path)), "version": version}


@pytest.fixture(scope="module")
def built(b76_plant, tmp_path_factory) -> dict[str, dict]:
    d = tmp_path_factory.mktemp("b76_ag")
    return {v: _export(b76_plant, d, v, DT) for v in VERSIONS}


@pytest.fixture(params=VERSIONS, ids=lambda v: f"fmi{v[0]}")
def fmu(request, built) -> dict:
    return built[request.param]


@pytest.fixture(scope="module")
def modal(b76_tmd, tmp_path_factory) -> tuple[st.Plant, dict]:
    plant = b76_tmd.plant(modes=10)
    return plant, _export(plant, tmp_path_factory.mktemp("modal_ag"), "3.0", DT)


def _inputs(plant: st.Plant) -> list[str]:
    forces = [f"F_{s}" for s in plant.floor_names]
    return [*forces, "c_cmd", "f_a", "a_g"] if plant.has_tmd else [*forces, "a_g"]


def _run(fmu: dict, plant: st.Plant, w, c, f_a, a_g, outs):
    """fmpy's own master with piecewise-constant inputs; returns its structured result."""
    n = w.shape[0]
    names = _inputs(plant)
    rows = np.repeat(np.arange(n), 2)  # every time point twice: a step signal
    sig = np.zeros(2 * n, dtype=[("time", float)] + [(nm, float) for nm in names])
    sig["time"] = np.repeat(np.arange(n + 1) * DT, 2)[1:-1]
    for j, s in enumerate(plant.floor_names):
        sig[f"F_{s}"] = w[rows, j]
    sig["a_g"] = a_g[rows]
    if plant.has_tmd:
        sig["c_cmd"], sig["f_a"] = c[rows], f_a[rows]
    return fmpy.simulate_fmu(fmu["path"], stop_time=n * DT, output_interval=DT, input=sig, output=outs)


def _records(plant: st.Plant, rng, n: int):
    """Floor forces (N), switching damping (N s/m), active force (N) and ground acceleration (m/s^2)."""
    w = rng.normal(0.0, 2e5, (n, plant.n_floors))
    c = np.where((np.arange(n) // 50) % 2 == 0, plant.c_min, plant.c_max)
    f_a = rng.normal(0.0, 2e4, n) if plant.has_tmd else np.zeros(n)
    a_g = rng.normal(0.0, 1.0, n)  # 1 m/s^2 RMS
    return w, c, f_a, a_g


def _rel(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - b)) / np.max(np.abs(b)))


def _check_against_numpy(fmu: dict, plant: st.Plant, rng, n: int) -> dict[str, float]:
    w, c, f_a, a_g = _records(plant, rng, n)
    resp = plant.discretize(DT).simulate(w, c if plant.has_tmd else 0.0, f_a=f_a, a_g=a_g)
    outs = [f"{k}_{s}" for k in "xva" for s in plant.floor_names]
    outs += ["x_tmd", "a_tmd", "stroke", "damping"] if plant.has_tmd else []
    res = _run(fmu, plant, w, c, f_a, a_g, outs)
    assert res.shape == (n + 1,) and np.allclose(res["time"], resp.time, rtol=0, atol=1e-9)
    # fmpy reads the outputs after doStep, before it sets the next inputs: the direct terms of the
    # outputs at t_k are those of the inputs of step k - 1
    lag = lambda a: np.concatenate([a[:1], a])  # noqa: E731
    ref = plant.outputs(resp.states, lag(w), lag(c) if plant.has_tmd else 0.0, lag(f_a), lag(a_g))
    worst = {k: max(_rel(res[nm], ref[:, plant.output_index(nm)]) for nm in outs if nm.startswith(k + "_"))
             for k in "xva"}
    worst["x_76"] = _rel(res["x_76"], resp["x_76"])
    return worst


# ------------------------------------------------------------------------------------------ description
def test_validates_and_declares_the_ground_input(fmu, b76_plant):
    assert validate_fmu(fmu["path"]) == []
    v = {x.name: x for x in fmu["md"].modelVariables}
    assert [x.name for x in fmu["md"].modelVariables if x.causality == "input"] == _inputs(b76_plant)
    a_g = v["a_g"]
    assert (a_g.causality, a_g.variability, a_g.unit, float(a_g.start)) == ("input", "continuous", "m/s2", 0.0)


def test_ground_dependencies_are_exact(fmu, modal):
    # physical coordinates: M^-1 (M 1) = 1, the ground term of the absolute accelerations is exactly zero
    assert all("a_g" not in [d.name for d in u.dependencies] for u in fmu["md"].outputs)
    plant, mfmu = modal
    deps = {u.variable.name: dict(zip([d.name for d in u.dependencies], u.dependenciesKind, strict=True))
            for u in mfmu["md"].outputs}
    on_ground = sorted(nm for nm, d in deps.items() if "a_g" in d)
    # under truncation every absolute acceleration keeps (1 - T r) a_g; nothing else sees a_g directly
    assert on_ground == sorted(nm for nm in plant.output_names if nm.startswith("a_")
                               and plant.ground_feedthrough[plant.output_index(nm)] != 0.0)
    assert len(on_ground) >= 76 and "a_76" in on_ground and "x_76" not in on_ground
    assert deps["a_76"]["a_g"] == "constant"


# ------------------------------------------------------------------------------------------ accuracy
# Absolute accelerations are a state function here (physical coordinates: no direct ground term),
# an ill-conditioned one: against an extended-precision (np.longdouble) run of the same matrices, the
# 1 m/s^2 white-noise ground acceleration leaves numpy 1.8e-9 and the FMU 1.3e-9 off (wind forces
# alone: 2.4e-10 and 1.9e-10), so the two differ by up to 3.0e-9 (measured). The test_fmu_export.py
# tolerances hold for displacements and velocities (1e-9, roof 1e-12); accelerations get 1e-8.
ACC_TOL = 1e-8


def test_matches_numpy_under_ground_acceleration(fmu, b76_plant, rng):
    """10 s of ground acceleration with floor forces, active force and damping switching every 0.5 s."""
    worst = _check_against_numpy(fmu, b76_plant, rng, 1000)
    # one scheme in two implementations (measured x 6e-14, v 9e-13, roof 3e-14, a 2.6e-9)
    assert worst["x"] < 1e-9 and worst["v"] < 1e-9 and worst["a"] < ACC_TOL, worst
    assert worst["x_76"] < 1e-12, worst


def test_modal_plant_matches_numpy_with_ground_feedthrough(modal, rng):
    plant, mfmu = modal
    assert validate_fmu(mfmu["path"]) == []
    worst = _check_against_numpy(mfmu, plant, rng, 500)
    # as above; the truncated plant is well conditioned (no 1765 Hz modes), so round-off is smaller
    assert max(worst.values()) < 1e-9, worst


# one FMI version in the fast set (the C core is shared; each build of the 76-DOF FMU takes ~2 s of gcc)
@pytest.mark.parametrize("version", ["2.0", "3.0"],
                         ids=lambda v: f"fmi{v[0]}")
def test_plant_without_tmd_takes_the_ground_acceleration(version, b76, tmp_path, rng):
    plant = b76.plant()
    bare = _export(plant, tmp_path, version, DT)
    assert validate_fmu(bare["path"]) == []
    assert [x.name for x in bare["md"].modelVariables if x.causality == "input"] == _inputs(plant)
    worst = _check_against_numpy(bare, plant, rng, 500)
    # as above (measured x 6e-14, v 4e-13, roof 1e-14, a 3.0e-9)
    assert worst["x"] < 1e-9 and worst["v"] < 1e-9 and worst["a"] < ACC_TOL, worst
    assert worst["x_76"] < 1e-12, worst


def test_both_implementations_are_near_extended_precision(built, b76_plant, rng):
    """Backs ACC_TOL: numpy and the FMU against the same stepper run in np.longdouble (80-bit)."""
    plant, n = b76_plant, 500
    w, c, f_a, a_g = _records(plant, rng, n)
    disc = plant.discretize(DT)
    L = np.longdouble
    Phi, Gw, g0, g1, h, Gg = (np.asarray(a, dtype=L) for a in (disc.Phi, disc.Gamma_w, disc.g0, disc.g1,
                                                                 disc.h, disc.Gamma_g))
    cl = np.clip(c, plant.c_min, plant.c_max)
    X = np.zeros((n + 1, plant.n_states), dtype=L)
    for k in range(n):  # the scheme of structures/stepper.py, written out
        dc = L(cl[k]) - L(disc.c_nominal)
        y = Phi @ X[k] + Gw @ w[k].astype(L) + g0 * L(f_a[k]) + Gg * L(a_g[k]) - (g0 - g1) * dc * (h @ X[k])
        X[k + 1] = y - g1 * dc * (h @ y) / (1 + dc * L(disc.hg1))
    acc = [nm for nm in plant.output_names if nm.startswith("a_")]
    Cl, Dl, dl = (m.astype(L)[[plant.output_index(nm) for nm in acc]] for m in plant.output_matrices())

    def exact(shift):
        """The accelerations in extended precision with the inputs of step k - shift at t_k."""
        pick = lambda a: a[np.clip(np.arange(n + 1) - shift, 0, n - 1)].astype(L)  # noqa: E731
        pair = pick(f_a) - pick(cl) * (X @ h)  # physical coordinates: no direct ground term
        return (X @ Cl.T + pick(w) @ Dl.T + pair[:, None] * dl).astype(float)

    ours = disc.simulate(w, c, f_a=f_a, a_g=a_g).select(acc)
    res = _run(built["2.0"], plant, w, c, f_a, a_g, acc)  # fmpy: the inputs of step k - 1 at t_k
    theirs = np.column_stack([res[nm] for nm in acc])
    # measured here 5.6e-10 (numpy) and 8.1e-10 (FMU); 1.8e-9 and 1.3e-9 on another draw of 1000
    # steps; 5e-9 bounds both, half ACC_TOL
    assert _rel(ours, exact(0)) < 5e-9 and _rel(theirs, exact(1)) < 5e-9


# ------------------------------------------------------------------------------------------ errors
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_ground_acceleration_rejected(fmu, value, tmp_path):
    messages = []
    unzipdir = fmpy.extract(fmu["path"], unzipdir=str(tmp_path / "x"))
    inst = fmpy.instantiate_fmu(unzipdir, fmu["md"], logger=lambda *args: messages.append(args[-1].decode()))
    vr = {v.name: v.valueReference for v in fmu["md"].modelVariables}["a_g"]
    set_, get = (inst.setReal, inst.getReal) if fmu["version"] == "2.0" else (inst.setFloat64, inst.getFloat64)
    try:
        if fmu["version"] == "2.0":
            inst.setupExperiment(startTime=0.0)
            inst.enterInitializationMode()
        else:
            inst.enterInitializationMode(startTime=0.0)
        inst.exitInitializationMode()
        set_([vr], [0.25])
        with pytest.raises(FMICallException):
            set_([vr], [value])
        assert "'a_g' must be finite" in messages[-1]
        assert get([vr]) == [0.25]  # nothing stored
    finally:
        inst.freeInstance()


# ------------------------------------------------------------------------------------------ master
class Accelerogram(PythonComponent):
    """Plays a ground-acceleration record (m/s^2): the output at t_k is ``values[k]``."""

    outputs = (Port("a_g", unit="m/s2"),)

    def __init__(self, name, values):
        super().__init__(name)
        self.values = np.asarray(values, dtype=float)

    def initialize(self, t):
        self.y["a_g"] = self.values[0]

    def do_step(self, t, h):
        self.y["a_g"] = self.values[min(int(round((t + h) / DT)), len(self.values) - 1)]


def test_master_feeds_the_ground_acceleration(built, b76_plant, rng):
    n = 300  # 3 s
    a_g = rng.normal(0.0, 1.0, n + 1)
    m = Master(step=DT, scheme="jacobi")  # Jacobi: the plant steps from t_k with the inputs of t_k
    m.add(FMUComponent("plant", built["2.0"]["path"]))
    m.add(Accelerogram("quake", a_g))
    m.connect("quake.a_g", "plant.a_g")
    rec = m.run(stop_time=n * DT, record=["plant.x_76", "plant.a_76"], every=DT)
    ref = b76_plant.discretize(DT).simulate(np.zeros((n, 76)), b76_plant.c_nominal, a_g=a_g[:n])
    # displacements: the tolerance of tests/test_fmu_plant_cosim.py; accelerations: ACC_TOL
    assert _rel(rec["plant.x_76"][:n], ref["x_76"][:n]) < 1e-11
    assert _rel(rec["plant.a_76"][:n], ref["a_76"][:n]) < ACC_TOL
