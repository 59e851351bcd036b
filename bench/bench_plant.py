"""Benchmark: the structures stepper on the 77-DOF benchmark plant.

900 s of floor forces at 0.01 s (90,000 steps) with a damping command that changes every step.
Prints the wall time and the real-time factor, beside python-control's ``forced_response`` on the
same plant at fixed damping (ZOH-discretised, the same number of steps) as the in-process baseline,
and the modally truncated plant (10 modes).

Run: ``python bench/bench_plant.py``
"""

from __future__ import annotations

import time

import control
import numpy as np

import structures as st

DT = 0.01
DURATION = 900.0


def main() -> None:
    rng = np.random.default_rng(0)
    n = int(round(DURATION / DT))
    model = st.benchmark76.with_tmd()
    plant = model.plant()
    w = 1e5 * rng.standard_normal((n, plant.n_floors))
    c = rng.uniform(plant.c_min, plant.c_max, n)  # a new damping value every step

    t0 = time.perf_counter()
    disc = plant.discretize(DT)
    t_disc = time.perf_counter() - t0
    t0 = time.perf_counter()
    resp = disc.simulate(w, c)
    top = resp["x_76"]
    t_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    everything = resp.outputs
    t_out = time.perf_counter() - t0

    red = model.plant(modes=10).discretize(DT)
    t0 = time.perf_counter()
    red.simulate(w, c)
    t_red = time.perf_counter() - t0

    sysd = control.c2d(plant.to_statespace(), DT, method="zoh")
    u = np.column_stack([w, np.zeros(n)]).T
    t0 = time.perf_counter()
    control.forced_response(sysd, T=np.arange(n) * DT, U=u)
    t_ctrl = time.perf_counter() - t0

    print(f"plant: {plant.n_states} states, {plant.n_floors} force inputs, {len(plant.output_names)} outputs")
    print(f"{n} steps of {DT} s ({DURATION:.0f} s simulated), damping changing every step")
    print(f"  discretisation (expm, once)           {t_disc * 1e3:8.1f} ms")
    print(f"  structures stepper, full 77 DOF       {t_ours:8.2f} s   real-time factor {DURATION / t_ours:7.0f}x"
          "   (states + x_76)")
    print(f"  all {len(plant.output_names)} outputs of that run afterwards  {t_out:8.2f} s")
    print(f"  structures stepper, 10 modes + TMD    {t_red:8.2f} s   real-time factor {DURATION / t_red:7.0f}x")
    print(f"  control.forced_response (fixed c)     {t_ctrl:8.2f} s   real-time factor {DURATION / t_ctrl:7.0f}x")
    print(f"  ratio stepper / forced_response time  {t_ours / t_ctrl:8.2f}")
    print(f"  (RMS roof displacement {top.std():.3e} m; output matrix {everything.shape})")


if __name__ == "__main__":
    main()
