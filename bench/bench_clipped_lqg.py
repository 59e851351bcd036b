"""Cost of the clipped-LQG reference: design, per control step, and a true-plant run, beside the passive TMD.

- design: :func:`design_clipped_lqg` on the benchmark plant (8 modes + TMD) from a 600 s across-wind-like
  load sample at 0.05 s (the load fit, Riccati equations, Van Loan discretisation);
- per control step: a master run of 20,000 steps of 0.01 s where every step is a control instant
  (measurements played back, no plant), minus the same run with a constant command reading the same four
  inputs through the same base class (the framework's cost): the controller's own cost;
  and the component's update alone (filter, clipped rule, time update), its inputs from a dict;
- a true-plant run: 450 s (300 s warm-up + 150 s) of the benchmark FMU at a 0.05 s exchange, clipped LQG
  against the passive TMD on the same load, wall-clock seconds and the real-time factor.

Run: ``.venv/bin/python bench/bench_clipped_lqg.py``.
"""

from __future__ import annotations

import pathlib
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from test_scenarios_clipped_lqg import SENSORS, WARM, H, T, _run, across_wind  # noqa: E402

import structures as st  # noqa: E402
from fmu import Master, Port, PythonComponent, export_plant  # noqa: E402
from scenarios.controllers.clipped_lqg import ClippedLQGDamping, design_clipped_lqg  # noqa: E402
from scenarios.controllers.damping import DampingController, PassiveDamping  # noqa: E402


class _Meas(PythonComponent):
    outputs = tuple(Port(s) for s in SENSORS)

    def __init__(self, name, y):
        self.vals = y
        super().__init__(name)

    def initialize(self, t):
        self._write(0)

    def _write(self, k):
        row = self.vals[min(k, len(self.vals) - 1)]
        for j, s in enumerate(SENSORS):
            self.y[s] = row[j]

    def do_step(self, t, h):
        self._write(int(round((t + h) / 0.01)))


class _Constant(DampingController):
    """The baseline: the same four input ports and base class, a constant command."""

    def __init__(self, name, c):
        self.c = c
        super().__init__(name, inputs=tuple(Port(s) for s in SENSORS))

    def command(self, t):
        return self.c


def _best(fn, repeat=3):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    plant = st.benchmark76.with_tmd().plant()
    sample = across_wind(int(600 / H), np.random.default_rng(1000))
    kw = dict(load_sample=sample, dt_load=H, sensors=SENSORS, noise_std=1e-4)
    t_design = _best(lambda: design_clipped_lqg(plant, control_dt=0.1, **kw))
    print(f"design (8 modes + TMD, 600 s load sample): {t_design:.2f} s")

    d01 = design_clipped_lqg(plant, control_dt=0.01, **kw)  # every master step is a control instant
    n = 20_000
    y = 0.1 * np.sin(np.arange(n + 1)[:, None] * 0.01 + np.arange(4)[None, :])

    def master_run(make):
        m = Master(step=0.01)
        m.add(_Meas("meas", y))
        ctrl = m.add(make())
        for p in ctrl.inputs:
            m.connect(f"meas.{p.name}", f"ctrl.{p.name}")
        m.run(stop_time=n * 0.01, record=["ctrl.c_cmd"])  # a read output: computed every step

    t_lqg = _best(lambda: master_run(lambda: ClippedLQGDamping("ctrl", d01)))
    t_c = _best(lambda: master_run(lambda: _Constant("ctrl", plant.c_nominal)))
    print(f"per control step through the master: clipped LQG {t_lqg / n * 1e6:.1f} us, constant command on the "
          f"same inputs {t_c / n * 1e6:.1f} us (same process); the LQG's own cost {(t_lqg - t_c) / n * 1e6:.1f} us")

    ctrl = ClippedLQGDamping("ctrl", d01)

    def arithmetic():  # the component's own update with its inputs in a plain dict (no master)
        ctrl.reset(0.0)
        for k in range(n):
            ctrl.u = dict(zip(SENSORS, y[k], strict=True))
            ctrl._update(k * 0.01, None)

    t_ar = _best(arithmetic)
    print(f"bare update ({d01.n_states} states, numpy, inputs from a dict): {t_ar / n * 1e6:.1f} us")

    with tempfile.TemporaryDirectory() as tmp:
        fmu = export_plant(plant, pathlib.Path(tmp) / "b76.fmu", step=0.01, model_identifier="b76bench")
        force = across_wind(int((WARM + T) / H) + 2, np.random.default_rng(1))
        des = design_clipped_lqg(plant, control_dt=0.1, **kw)
        t0 = time.perf_counter()
        _run(fmu, PassiveDamping("ctrl", plant.c_nominal), force, plant.c_nominal)
        t_p = time.perf_counter() - t0
        t0 = time.perf_counter()
        _run(fmu, ClippedLQGDamping("ctrl", des), force, plant.c_nominal)
        t_l = time.perf_counter() - t0
        span = WARM + T
        print(f"true-plant run of {span:g} s (FMU at 0.01 s inside, exchange every {H:g} s, control every 0.1 s): "
              f"passive {t_p:.2f} s ({span / t_p:.0f}x real time), clipped LQG {t_l:.2f} s ({span / t_l:.0f}x)")


if __name__ == "__main__":
    main()
