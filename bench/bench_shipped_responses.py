"""The shipped scenarios' responses: uncontrolled and passive-TMD RMS roof displacement and floor-75 acceleration.

Run ``python bench/bench_shipped_responses.py [seed ...]`` (default seed: each scenario's own). For every shipped
scenario, ``run_scenario`` with the passive TMD only (the full FMU + master path, the scenario's warm-up and
duration), then one line per scenario and seed: RMS x_76 (m) and a_75 (m/s^2) of the uncontrolled building
and of the passive TMD, their ratios, and the peak and RMS TMD stroke (m). Single-threaded BLAS.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from scenarios import load, run_scenario, shipped  # noqa: E402


def _rms(a):
    return float(np.sqrt(np.mean(np.square(a))))


def main():
    seeds = [int(a) for a in sys.argv[1:]] or [None]
    print(f"{'scenario':<24s} {'seed':>5s} {'x76 unc':>9s} {'x76 pas':>9s} {'ratio':>6s} {'a75 unc':>9s} "
          f"{'a75 pas':>9s} {'ratio':>6s} {'stroke rms':>10s} {'peak':>6s} {'wall':>6s}")
    for name in shipped():
        sc = load(name)
        passive = tuple(c for c in sc.controllers if c.kind == "passive")
        for seed in seeds:
            s = sc.replace(controllers=passive, **({} if seed is None else {"seed": seed}))
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                res = run_scenario(s, out, write=False)
                wall = time.perf_counter() - t0
            u, p = res.responses["uncontrolled"], res.responses["passive"]
            xu, xp = _rms(u.displacement[:, 75]), _rms(p.displacement[:, 75])
            au, ap = _rms(u.acceleration[:, 74]), _rms(p.acceleration[:, 74])
            print(f"{name:<24s} {s.seed:5d} {xu:9.4f} {xp:9.4f} {xp / xu:6.3f} {au:9.4f} {ap:9.4f} {ap / au:6.3f} "
                  f"{_rms(p.stroke):10.3f} {np.max(np.abs(p.stroke)):6.2f} {wall:5.1f}s")


if __name__ == "__main__":
    main()
