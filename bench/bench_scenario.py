"""Benchmark of the main job: stage timings of the shipped scenario and the master's cost per run.

Run ``python bench/bench_scenario.py [duration_s]`` (default: the scenario's 180 s). Single-threaded BLAS.
Prints:

1. wall time of each stage of ``run_scenario`` on a shipped scenario (default ``benchmark76-acrosswind``;
   ``python bench/bench_scenario.py [duration_s] [scenario]``) and its real-time factor;
2. the passive run through FMU + master beside the same run with the numpy stepper in this process (the
   ratio is the price of the standard co-simulation path).
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from scenarios import load, run_scenario  # noqa: E402
from scenarios.run import build_building, draw_load  # noqa: E402


def main():
    sc = load(sys.argv[2] if len(sys.argv) > 2 else "benchmark76-acrosswind")
    if len(sys.argv) > 1:
        sc = sc.replace(duration=float(sys.argv[1]), skip=min(sc.skip, 0.5 * float(sys.argv[1])))
    print(f"== 1. run_scenario({sc.name!r}), {sc.duration:g} s per run at {sc.dt:g} s (after the warm-up)")
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        res = run_scenario(sc, out)
        wall = time.perf_counter() - t0
    for stage, sec in res.timings.items():
        rt = f"{(res.warmup + sc.duration) / sec:8.0f}x real time" if stage.startswith("run ") else ""
        print(f"   {stage:<30s} {sec:7.2f} s  {rt}")
    print(f"   {'total (with writing files)':<30s} {wall:7.2f} s")
    print("\n== 2. passive run: FMU + master vs numpy stepper (same load, same process)")
    b = build_building(sc)
    plant = b.plant
    w = draw_load(sc, b, res.warmup + sc.duration, 0).force
    n = int(round((res.warmup + sc.duration) / sc.dt))
    disc = plant.discretize(sc.dt)
    t0 = time.perf_counter()
    resp = disc.simulate(w[:n], plant.c_nominal)
    resp.select([f"x_{i}" for i in range(1, 77)] + [f"a_{i}" for i in range(1, 77)])
    t_np = time.perf_counter() - t0
    t_master = res.timings["run passive"]
    T = res.warmup + sc.duration
    print(f"   numpy stepper {t_np:6.2f} s ({T / t_np:6.0f}x real time)   FMU + master {t_master:6.2f} s "
          f"({T / t_master:6.0f}x)   ratio {t_master / t_np:5.1f}x")
    print("\n   " + ", ".join(f"{k} J1 {c.J1:.4f} J3 {c.J3:.4f}" for k, c in res.criteria.items())
          + f"; {np.mean([r.displacement.shape[0] for r in res.responses.values()]):.0f} samples per run")


if __name__ == "__main__":
    main()
