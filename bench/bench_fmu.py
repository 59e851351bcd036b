"""Benchmark: the exported 77-DOF plant FMU (FMI 2.0) stepped by fmpy, beside the numpy stepper.

900 s of white-noise floor forces at 0.01 s (90,000 communication steps, one internal step each)
with a damping command that changes every step. Timed, in one process:

- ``structures`` stepper (``DiscretePlant.simulate``, numpy): the in-process baseline;
- ``fmpy.simulate_fmu`` with the inputs sampled at the communication points and four recorded
  outputs (``--event-table``: the inputs as a table with repeated time points instead);
- a hand loop on ``fmpy.fmi2.FMU2Slave``: ``setReal`` (77 inputs), ``doStep``, ``getReal``
  (3 outputs) per step, through fmpy's Python methods and through the raw ctypes functions with
  preallocated arrays;
- the C stepper alone: one ``doStep`` of 900 s (90,000 internal steps, inputs held), i.e. the cost
  without any Python per step.

Prints wall times, real-time factors (simulated / wall time) and their ratio to the numpy stepper,
and checks that the hand loop reproduces the numpy stepper.

Run: ``python bench/bench_fmu.py [--duration 900] [--event-table]``
"""

from __future__ import annotations

import argparse
import ctypes
import tempfile
import time
from pathlib import Path

import fmpy
import numpy as np
from fmpy.fmi2 import FMU2Slave

import structures as st
from fmu.export import export_plant

DT = 0.01
OUTPUTS = ("x_76", "a_75", "stroke")


def _slave(path: Path, unzipdir: str) -> tuple[FMU2Slave, dict[str, int]]:
    md = fmpy.read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def _line(label: str, seconds: float, duration: float, base: float) -> str:
    return (f"  {label:52s} {seconds:8.2f} s   real-time factor {duration / seconds:8.0f}x   "
            f"time / numpy {seconds / base:6.2f}")


def main(duration: float = 900.0, *, event_table: bool = False) -> None:
    rng = np.random.default_rng(0)
    n = int(round(duration / DT))
    plant = st.benchmark76.with_tmd().plant()
    w = 1e5 * rng.standard_normal((n, plant.n_floors))
    c = rng.uniform(plant.c_min, plant.c_max, n)
    inputs = [*plant.input_names[:-2], "c_cmd"]  # no active force: f_a stays at its start value 0
    u = np.column_stack([w, c])

    with tempfile.TemporaryDirectory(prefix="bench_fmu_") as tmp:
        t0 = time.perf_counter()
        path = export_plant(plant, Path(tmp, "b76.fmu"), fmi_version="2.0", step=DT)
        t_export = time.perf_counter() - t0
        unzipdir = fmpy.extract(str(path), str(Path(tmp, "x")))

        disc = plant.discretize(DT)
        t0 = time.perf_counter()
        ref = disc.simulate(w, c)
        t_np = time.perf_counter() - t0

        # Inputs sampled at the communication points: fmpy applies the value at t_k for the step
        # from t_k. (A table with every time point repeated, the usual way to write steps, gives
        # the same inputs but fmpy 0.3.32's Input.nextEvent scans all events in Python at every
        # step: quadratic, 257 s for these 90,000 steps here. --event-table times that variant.)
        if event_table:
            rows = np.repeat(np.arange(n), 2)
            times = np.repeat(np.arange(n + 1) * DT, 2)[1:-1]
        else:
            rows, times = np.arange(n), np.arange(n) * DT
        sig = np.zeros(rows.size, dtype=[("time", float)] + [(name, float) for name in [*inputs, "f_a"]])
        sig["time"] = times
        for j, name in enumerate(inputs):
            sig[name] = u[rows, j]
        t0 = time.perf_counter()
        res = fmpy.simulate_fmu(str(path), stop_time=n * DT, output_interval=DT, input=sig,
                                output=[*OUTPUTS, "damping"])
        t_sim = time.perf_counter() - t0

        fmu, vr = _slave(path, unzipdir)
        vin, vout = [vr[name] for name in inputs], [vr[name] for name in OUTPUTS]
        rec = np.empty((n, len(OUTPUTS)))
        t0 = time.perf_counter()
        for k in range(n):
            fmu.setReal(vin, u[k].tolist())
            fmu.doStep(currentCommunicationPoint=k * DT, communicationStepSize=DT)
            rec[k] = fmu.getReal(vout)
        t_loop = time.perf_counter() - t0
        fmu.freeInstance()

        fmu, _ = _slave(path, unzipdir)
        cin, cout = (ctypes.c_uint * len(vin))(*vin), (ctypes.c_uint * len(vout))(*vout)
        obuf = (ctypes.c_double * len(vout))()
        set_real, do_step, get_real, comp = fmu.fmi2SetReal, fmu.fmi2DoStep, fmu.fmi2GetReal, fmu.component
        rows_c = [(ctypes.c_double * len(vin))(*row) for row in u]  # prepared outside the timing
        t0 = time.perf_counter()
        for k in range(n):
            set_real(comp, cin, len(vin), rows_c[k])
            do_step(comp, k * DT, DT, 1)
            get_real(comp, cout, len(vout), obuf)
        t_raw = time.perf_counter() - t0
        fmu.freeInstance()

        fmu, _ = _slave(path, unzipdir)
        fmu.setReal(vin, u[0].tolist())
        t0 = time.perf_counter()
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=n * DT)
        t_c = time.perf_counter() - t0
        fmu.freeInstance()

    ref_out = plant.outputs(ref.states[1:], w, c)  # the hand loop reads outputs with the step's inputs
    err = max(float(np.max(np.abs(rec[:, i] - ref_out[:, plant.output_index(name)]))
                    / np.max(np.abs(ref_out[:, plant.output_index(name)]))) for i, name in enumerate(OUTPUTS))
    err_sim = float(np.max(np.abs(res["x_76"] - ref["x_76"])) / np.max(np.abs(ref["x_76"])))

    print(f"plant: {plant.n_states} states, {plant.n_floors} force inputs + c_cmd, FMI 2.0 FMU, internal step {DT} s")
    print(f"{n} communication steps of {DT} s ({duration:.0f} s simulated), damping changing every step")
    print(f"  {'export_plant (generate C, gcc, zip)':52s} {t_export:8.2f} s")
    print(_line("structures stepper (numpy, in process)", t_np, duration, t_np))
    table = "repeated-time table" if event_table else "input samples"
    print(_line(f"fmpy.simulate_fmu ({table}, 4 outputs)", t_sim, duration, t_np))
    print(_line("FMU2Slave loop: setReal/doStep/getReal", t_loop, duration, t_np))
    print(_line("same loop on raw ctypes, arrays prepared", t_raw, duration, t_np))
    print(_line("C stepper alone: one doStep of all steps", t_c, duration, t_np))
    print(f"  per step: FMU2Slave loop {t_loop / n * 1e6:.1f} us, raw ctypes {t_raw / n * 1e6:.1f} us, "
          f"C stepper {t_c / n * 1e6:.2f} us, numpy {t_np / n * 1e6:.1f} us")
    print(f"  max relative difference FMU vs numpy: hand loop {err:.2e} ({', '.join(OUTPUTS)}), "
          f"simulate_fmu x_76 {err_sim:.2e}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=900.0, help="simulated time, s (default 900)")
    parser.add_argument("--event-table", action="store_true",
                        help="give simulate_fmu the inputs as a table with repeated time points")
    args = parser.parse_args()
    main(args.duration, event_table=args.event_table)
