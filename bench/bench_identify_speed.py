"""The SDE identifier against PySINDy's STLSQ on the same data, in the same process (issue 23).

Lorenz with the paper's degree-6 library (99 candidates; 5 duplicated on the data and dropped), 200 paths of
1 s at 1 kHz: ``masmpc.identify_sde`` (drift, diffusion and their posteriors: 3 + 6 spike-and-slab regressions of
2000 Gibbs sweeps) against ``pysindy.SINDy`` with ``STLSQ(threshold=0.5)`` and a degree-6 polynomial library on the
one-step finite differences (drift only). The two run alternately ``--repeats`` times (default 5); printed: each
repetition's wall times and their ratio, the median ratio, and our stages (library evaluation, statistics,
sampling). Single-threaded BLAS (both sides). Run ``python bench/bench_identify_speed.py [--repeats 5]``;
needs ``pip install pysindy`` (a peer, not a dependency).
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

from masmpc import Library, identify_sde, systems  # noqa: E402

DT = 1e-3


def ours(x):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the duplicated columns dropped (|x3| = x3 on these data)
        t0 = time.perf_counter()
        sde = identify_sde(x, DT, library=Library.paper(degree=6), rng=0)
        return time.perf_counter() - t0, sde


def stlsq(x):
    import pysindy as ps

    X = x[:, :-1].reshape(-1, 3)
    Xdot = ((x[:, 1:] - x[:, :-1]) / DT).reshape(-1, 3)
    t0 = time.perf_counter()
    model = ps.SINDy(optimizer=ps.STLSQ(threshold=0.5), feature_library=ps.PolynomialLibrary(degree=6))
    model.fit(X, t=DT, x_dot=Xdot)
    return time.perf_counter() - t0, model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    x = systems.lorenz().simulate(n_paths=200, n_steps=1000, dt=DT, rng=0)
    ratios = []
    for r in range(a.repeats):
        t_ours, sde = ours(x)
        t_sindy, _ = stlsq(x)
        ratios.append(t_ours / t_sindy)
        stages = ", ".join(f"{k} {sde.timings[k]:.2f}" for k in ("library", "statistics", "sampling"))
        print(f"repetition {r + 1}: ours {t_ours:.2f} s ({stages}), STLSQ {t_sindy:.2f} s, ratio {ratios[-1]:.3f}",
              flush=True)
    print(f"median ratio ours / STLSQ over {a.repeats} alternating repetitions: {np.median(ratios):.3f} "
          f"(range {min(ratios):.3f}-{max(ratios):.3f})")
    print(sde)


if __name__ == "__main__":
    main()
