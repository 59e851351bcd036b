"""End to end: the exported benchmark FMU run by the master with Python components, against numpy."""

import numpy as np
import pytest

from fmu import FMUComponent, Master, Port, PythonComponent, export_plant

H = 0.01  # s, macro step = the FMU's internal step


class Playback(PythonComponent):
    """Plays a precomputed record: the output at t_k is ``values[k]``."""

    def __init__(self, name, port, values):
        self.values = np.asarray(values, dtype=float)
        size = None if self.values.ndim == 1 else self.values.shape[1]
        super().__init__(name, outputs=(Port(port, size=size),))
        self.port = port

    def initialize(self, t):
        self.y[self.port] = self.values[0]

    def do_step(self, t, h):
        k = min(int(round((t + h) / H)), len(self.values) - 1)
        self.y[self.port] = self.values[k]


@pytest.fixture(scope="module")
def b76_fmu(tmp_path_factory, b76_plant):
    return export_plant(b76_plant, tmp_path_factory.mktemp("fmu") / "b76.fmu", step=H,
                        model_identifier="b76")


def test_master_runs_exported_benchmark_like_numpy(b76_fmu, b76_plant, rng):
    n = 2000  # 20 s
    w = 1e5 * rng.standard_normal((n + 1, 76))
    c = np.where((np.arange(n + 1) // 50) % 2 == 0, b76_plant.c_max, b76_plant.c_min)
    m = Master(step=H, scheme="jacobi")  # Jacobi: the plant steps from t_k with the inputs of t_k
    m.add(FMUComponent("plant", b76_fmu))
    m.add(Playback("wind", "F", w))
    m.add(Playback("ctrl", "c_cmd", c))
    m.connect("wind.F", "plant.F")
    m.connect("ctrl.c_cmd", "plant.c_cmd")
    rec = m.run(stop_time=n * H, record=["plant.x_76", "plant.a_75", "plant.damping", "plant.x"], every=H)
    ref = b76_plant.discretize(H).simulate(w[:n], c[:n])
    np.testing.assert_allclose(rec.time, ref.time, rtol=0, atol=1e-12)
    for name, tol in (("x_76", 1e-11), ("a_75", 1e-9), ("damping", 0.0)):
        got = rec[f"plant.{name}"][:n]
        exp = ref[name][:n]
        # displacements: two implementations of one exact scheme (measured 4.5e-14 on this draw);
        # accelerations cancel terms 2e6 times their size (measured 9.8e-11 here; the 1e-9)
        assert np.max(np.abs(got - exp)) <= tol * np.max(np.abs(exp)), name
    assert rec["plant.x"].shape == (n + 1, 76)  # the vector signal x_1..x_76
