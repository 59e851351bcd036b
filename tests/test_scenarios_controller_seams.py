"""The public seams of the controllers and the gate: scenarios.gate, DampingController, the split clipped LQG.
(No import circle: tests/test_package_structure.py checks the whole tree.)"""


import numpy as np

from fmu import Master, Port, PythonComponent
from scenarios.controllers import DampingController

H = 0.01  # s


def test_old_import_paths_name_the_same_objects():
    from scenarios import gate, training
    from scenarios.controllers import clipped_lqg, clipped_lqg_design, damping

    for name in ("GateDecision", "predicted_ratios", "input_informative", "gate_window"):
        assert getattr(training, name) is getattr(gate, name)
    assert damping.DampingController is DampingController
    for name in ("ClippedLQGDesign", "design_clipped_lqg", "reduce_plant"):
        assert getattr(clipped_lqg, name) is getattr(clipped_lqg_design, name)


class _Counting(DampingController):
    """Commands the input ``x`` every 0.05 s (held in between) and counts its calls."""

    period = 0.05

    def __init__(self):
        super().__init__("ctrl", inputs=(Port("x"),))

    def reset(self, t):
        self.calls, self.seen, self._held = [], [], 0.0

    def observe(self, t):
        self.seen.append(t)

    def command(self, t):
        self.calls.append(t)
        if self.on_grid(t):
            self._held = float(self.u["x"])
        return self._held


class _Ramp(PythonComponent):
    outputs = (Port("x"),)

    def initialize(self, t):
        self.y["x"] = 1.0

    def do_step(self, t, h):
        self.y["x"] = 1.0 + (t + h)


def test_damping_controller_switches_on_and_commands_once_per_instant():
    m = Master(step=H)
    m.add(_Ramp("src"))
    ctrl = _Counting()
    ctrl.switch_on(0.1, 5.0)
    m.add(ctrl)
    m.connect("src.x", "ctrl.x")
    c = m.run(stop_time=0.3, record=["ctrl.c_cmd"], every=H)["ctrl.c_cmd"]
    t = np.round(np.arange(c.size) * H, 10)
    assert ctrl.c_before == 5.0
    np.testing.assert_array_equal(c[t < 0.1 - 1e-9], 5.0)  # the passive damping until the switch-on
    assert len(ctrl.calls) == len(set(ctrl.calls))  # once per instant
    on = t >= 0.1 - 1e-9
    held = 1.0 + np.floor(t[on] / 0.05 + 1e-9) * 0.05  # the input of the last sampling instant
    np.testing.assert_allclose(c[on], held, rtol=1e-12)
    assert ctrl.seen and max(ctrl.seen) < 0.1  # observed before the switch-on only
