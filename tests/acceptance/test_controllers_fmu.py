"""Damping controllers (scenarios.controllers) driving the exported benchmark FMU in the master."""

import numpy as np
import pytest
from controllers_testlib import H, Playback

from fmu import FMUComponent, Master, export_plant
from masmpc import SMPC, IdentifiedSDE, Library
from scenarios.controllers import GroundhookDamping, SMPCDamping


@pytest.fixture(scope="module")
def b76_fmu(tmp_path_factory, b76_plant):
    return export_plant(b76_plant, tmp_path_factory.mktemp("fmu") / "b76.fmu", step=H, model_identifier="b76c")


def _wind(n, rng):
    h = np.linspace(3.0, 4.5, 76)  # a load growing with height, N
    g = np.convolve(rng.standard_normal(n + 50), np.ones(50) / 50, mode="valid")[: n + 1]
    return 3e5 * np.outer(g, h / h.mean())


def test_groundhook_on_the_benchmark_fmu_matches_a_numpy_closed_loop(b76_fmu, b76_plant, rng):
    n = 3000  # 30 s
    w = _wind(n, rng)
    m = Master(step=H, scheme="jacobi")
    m.add(FMUComponent("plant", b76_fmu))
    m.add(Playback("wind", [f"F_{i}" for i in range(1, 77)], w))
    m.add(GroundhookDamping("ctrl", c_min=b76_plant.c_min, c_max=b76_plant.c_max))
    for i in range(1, 77):
        m.connect(f"wind.F_{i}", f"plant.F_{i}")
    m.connect("plant.v_76", "ctrl.v_76")
    m.connect("plant.v_tmd", "ctrl.v_tmd")
    m.connect("ctrl.c_cmd", "plant.c_cmd")
    rec = m.run(stop_time=n * H, record=["plant.x_76", "plant.damping", "ctrl.c_cmd"], every=H)
    # the same loop with the numpy stepper: command from the state at t_k, held over the step
    disc = b76_plant.discretize(H)
    x = np.zeros(b76_plant.n_states)
    xs, cs = [], []
    for k in range(n):
        v76, vt = b76_plant.outputs(x, w[k], 0.0, names=["v_76", "v_tmd"])
        c = b76_plant.c_max if vt * (vt - v76) >= 0 else b76_plant.c_min
        xs.append(b76_plant.outputs(x, w[k], c, names=["x_76"])[0])
        cs.append(c)
        x = disc.step(x, w[k], c)
    cs = np.array(cs)
    assert 0.2 < np.mean(cs == b76_plant.c_max) < 0.8  # it does switch
    np.testing.assert_array_equal(rec["ctrl.c_cmd"][:n], cs)
    # two implementations of one exact step (as in test_fmu_plant_cosim): 1e-11 of the largest value
    np.testing.assert_allclose(rec["plant.x_76"][:n], xs, rtol=0, atol=1e-11 * np.abs(xs).max())


def _linear_tmd_sde():
    """A 4-state SDE of [x_76, v_76, x_tmd, v_tmd]: the TMD equation with its physics (500 t, 491.97 kN/m,
    the control as the damping departure in N s/m), the roof as an uncoupled first mode. Only for the
    wiring test below: without the TMD's reaction on the roof the optimal command is not meaningful."""
    lib = Library.polynomial(degree=1).bind(4, 1)
    names = lib.names
    f = np.zeros((4, lib.n_terms))
    mt, kt, wb = 5e5, 4.9197e5, 2 * np.pi * 0.16
    f[0, names.index("x2")] = 1.0
    f[1, names.index("x1")], f[1, names.index("x2")] = -wb ** 2, -2 * 0.01 * wb
    f[2, names.index("x4")] = 1.0
    f[3, names.index("x1")], f[3, names.index("x3")] = kt / mt, -kt / mt
    f[3, names.index("x2*u1")], f[3, names.index("x4*u1")] = 1 / mt, -1 / mt
    f[3, names.index("x2")], f[3, names.index("x4")] = 69.5e3 / mt, -69.5e3 / mt
    g = np.zeros((10, lib.n_terms))
    g[4, names.index("1")] = 1e-4  # Gamma_22
    z = np.zeros_like
    return IdentifiedSDE(library=lib, drift_coef=f, drift_std=z(f), drift_pip=(f != 0) * 1.0, diffusion_coef=g,
                         diffusion_std=z(g), diffusion_pip=(g != 0) * 1.0,
                         pairs=tuple((i, j) for i in range(4) for j in range(i, 4)), dt=1e-3)


def test_smpc_damping_drives_the_fmu_within_the_bounds(b76_fmu, b76_plant, rng):
    n = 200  # 2 s: the wiring and the command law, not the control quality
    w = _wind(n, rng)
    lo, hi = b76_plant.c_min - b76_plant.c_nominal, b76_plant.c_max - b76_plant.c_nominal
    smpc = SMPC(_linear_tmd_sde(), dt=H, horizon=5, n_paths=10, Q=[1.0, 1.0, 0.0, 0.0], u_bounds=(lo, hi), rng=0)
    ctrl = SMPCDamping("ctrl", smpc, states=("x_76", "v_76", "x_tmd", "v_tmd"), c_nominal=b76_plant.c_nominal)
    m = Master(step=H)
    m.add(FMUComponent("plant", b76_fmu))
    m.add(Playback("wind", [f"F_{i}" for i in range(1, 77)], w))
    m.add(ctrl)
    for i in range(1, 77):
        m.connect(f"wind.F_{i}", f"plant.F_{i}")
    for s in ("x_76", "v_76", "x_tmd", "v_tmd"):
        m.connect(f"plant.{s}", f"ctrl.{s}")
    m.connect("ctrl.c_cmd", "plant.c_cmd")
    rec = m.run(stop_time=n * H, record=["ctrl.c_cmd", "plant.damping"], every=H)
    c = rec["ctrl.c_cmd"][:n]
    # one SMPC solve per instant, and the command is c_nominal + u of that solve
    assert len(ctrl.steps) == n + 1
    np.testing.assert_allclose(c, [b76_plant.c_nominal + s.u[0] for s in ctrl.steps[:n]], rtol=1e-12)
    assert np.all(c >= b76_plant.c_min - 1e-6) and np.all(c <= b76_plant.c_max + 1e-6)
    np.testing.assert_allclose(rec["plant.damping"][:n], c, rtol=1e-12)
