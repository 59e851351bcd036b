"""Master overhead per component step on a trivial FMU, beside fmpy.simulate_fmu.

Builds the tests' ``counter`` FMU (FMI 2.0; each doStep adds a few numbers) with gcc and times
100,000 steps:

- raw: a bare ctypes loop over fmi2DoStep, loop only (the FMU's own cost plus ctypes),
- master, one macro step per component step, recording nothing / one signal every step,
- master, 100 sub-steps per macro step (multi-rate inner loop),
- master, two connected FMUs (gain -> counter) with the exchange every step,
- fmpy.simulate_fmu with output_interval = step (records its outputs every step),
- plant-sized transfer: a Python vector source (76) -> the ``wide`` FMU (76 inputs, 240 outputs),
  recording all 240 outputs every macro step (10,000 macro steps).

Run: ``.venv/bin/python bench/bench_master.py [n_steps]``.
"""

from __future__ import annotations

import pathlib
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import fmpy  # noqa: E402
from fmu_testlib import build_test_fmu  # noqa: E402

from fmu import FMUComponent, Master, Port, PythonComponent  # noqa: E402


class _Source(PythonComponent):
    outputs = (Port("F", size=76, unit="N"),)

    def do_step(self, t, h):
        self.y["F"] = t


def _best(fn, repeat=3):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        inner = fn()  # a function may return the time (float) of its hot loop alone
        best = min(best, inner if isinstance(inner, float) else time.perf_counter() - t0)
    return best


def main(n: int = 100_000) -> None:
    h = 1e-3
    T = n * h
    with tempfile.TemporaryDirectory() as d:
        counter = build_test_fmu("counter", pathlib.Path(d), fmi_version="2.0")
        gain = build_test_fmu("gain", pathlib.Path(d), fmi_version="2.0")
        wide = build_test_fmu("wide", pathlib.Path(d), fmi_version="2.0")

        def raw():
            from fmpy import read_model_description
            from fmpy.fmi2 import FMU2Slave

            md = read_model_description(str(counter))
            unzip = fmpy.extract(str(counter))
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="counter", instanceName="c")
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            do, inst = fmu.dll.fmi2DoStep, fmu.component
            t0 = time.perf_counter()
            for k in range(n):
                do(inst, k * h, h, 1)
            loop = time.perf_counter() - t0
            fmu.terminate()
            fmu.freeInstance()
            fmu.freeLibrary()
            import shutil

            shutil.rmtree(unzip, ignore_errors=True)
            return loop

        def master(record, sub=1, pair=False):
            m = Master(h * sub, scheme="gauss-seidel")
            m.add(FMUComponent("c", counter, step=h))
            if pair:
                m.add(FMUComponent("g", gain, step=h))
                m.connect("g.y", "c.u")
            return lambda: m.run(T, record=record)

        def simulate():
            fmpy.simulate_fmu(str(counter), stop_time=T, output_interval=h)

        rows = [
            ("raw ctypes fmi2DoStep loop (loop only)", _best(raw), n),
            ("master, 1 FMU, no recording", _best(master([])), n),
            ("master, 1 FMU, record 1 signal every step", _best(master(["c.n"])), n),
            ("master, 1 FMU, 100 sub-steps per macro step", _best(master([], sub=100)), n),
            ("master, 2 FMUs connected (gain -> counter)", _best(master(["c.y"], pair=True)), 2 * n),
            ("fmpy.simulate_fmu, output_interval = step", _best(simulate, repeat=1), n),
        ]

        def wide_run():
            m = Master(0.01)
            m.add(_Source("wind"))
            m.add(FMUComponent("plant", wide))
            m.connect("wind.F", "plant.u")
            m.run(100.0, record=["plant.y"])

        t_wide = _best(wide_run)
    base = rows[0][1] / n
    ref = rows[-1][1] / n
    print(f"{n} steps of h = {h:g} s on the 'counter' test FMU (FMI 2.0), best of 3 (simulate_fmu: 1 run)")
    print("master and simulate_fmu times include instantiation, initialisation and teardown")
    print(f"{'case':48s} {'total s':>9s} {'us/comp step':>13s} {'overhead us':>12s} {'vs simulate_fmu':>16s}")
    for name, t, steps in rows:
        per = t / steps
        print(f"{name:48s} {t:9.3f} {1e6 * per:13.2f} {1e6 * (per - base):12.2f} {per / ref:15.3f}x")
    print(f"plant-sized transfer (76 in, 240 out, all 240 recorded), 10000 macro steps: {t_wide:.3f} s, "
          f"{1e6 * t_wide / 10000:.1f} us per macro step (Python source + FMU + exchange + recording)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100_000)
