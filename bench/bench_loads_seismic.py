"""Benchmark: generation time of the white-noise, Kanai-Tajimi / Clough-Penzien and recorded load kinds.

Prints, for 900 s at 0.01 s (90,001 samples; best of 3):

1. white noise at the 76 benchmark floors (``scenarios/loads/white_noise.py``), without and with a band
   limit (one FFT pair per floor), beside drawing the same normals alone (the floor of any generator);
2. Kanai-Tajimi and Clough-Penzien ground accelerations (``scenarios/loads/ground_motion.py``: exact
   discretisation run as linear filters), beside the same exact recursion stepped in a Python loop;
3. an accelerogram of 900 s at 0.005 s resampled to 0.01 s (anti-alias low-pass + linear interpolation),
   and 76 floors of recorded forces at 0.1 s upsampled to 0.01 s (``scenarios/loads/records.py``).

Run: ``python bench/bench_loads_seismic.py``
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from _timing import best_of  # noqa: E402

from scenarios.loads.base import BuildingGeometry
from scenarios.loads.ground_motion import CloughPenzien, KanaiTajimi, _sqrt_psd
from scenarios.loads.records import RecordedSeries, resample
from scenarios.loads.white_noise import WhiteNoise

DT = 0.01
DURATION = 900.0
N = int(round(DURATION / DT)) + 1
B76 = BuildingGeometry.benchmark76()


_best = best_of


def _loop_reference(load, n, seed):
    """The same exact recursion z_{k+1} = Phi z_k + L xi_k stepped in Python (the baseline)."""
    A, b, c = load.system()
    m, q = A.shape[0], 2 * math.pi
    vl = np.zeros((2 * m, 2 * m))
    vl[:m, :m], vl[:m, m:], vl[m:, m:] = -A, q * np.outer(b, b), A.T
    E = scipy.linalg.expm(vl * DT)
    phi = E[m:, m:].T
    L = _sqrt_psd(phi @ E[:m, m:])
    gen = np.random.default_rng(seed)
    z = _sqrt_psd(scipy.linalg.solve_continuous_lyapunov(A, -q * np.outer(b, b))) @ gen.standard_normal(m)
    xi = gen.standard_normal((n - 1, m))
    out = np.empty(n)
    for k in range(n):
        out[k] = c @ z
        if k < n - 1:
            z = phi @ z + L @ xi[k]
    return out


def main() -> None:
    print(f"900 s at {DT} s ({N} samples), best of 3")
    print("\n1. white noise at the 76 floors")
    t_draw, _ = _best(lambda: np.random.default_rng(0).standard_normal((N, 76)))
    wn = WhiteNoise(intensity=1e4)
    t_wn, rec = _best(lambda: wn.generate(B76, duration=DURATION, dt=DT, rng=0))
    wn_bl = WhiteNoise(intensity=1e4, cutoff=10.0)
    t_bl, _ = _best(lambda: wn_bl.generate(B76, duration=DURATION, dt=DT, rng=0))
    print(f"   normals alone (baseline)        {t_draw:7.3f} s")
    print(f"   white_noise                     {t_wn:7.3f} s   force {rec.force.shape}")
    print(f"   white_noise, cutoff 10 Hz       {t_bl:7.3f} s")

    print("\n2. filtered white noise, one channel")
    for cls in (KanaiTajimi, CloughPenzien):
        load = cls(pga=0.3 * 9.80665)
        t_gen, _ = _best(lambda load=load: load.generate(B76, duration=DURATION, dt=DT, rng=0))
        t_loop, _ = _best(lambda load=load: _loop_reference(load, N, 0), repeat=1)
        print(f"   {cls.name:<16} filters {t_gen:7.3f} s   Python-loop recursion {t_loop:7.3f} s "
              f"({t_loop / t_gen:5.0f}x)")

    print("\n3. recorded loads, resampling")
    rng = np.random.default_rng(1)
    t_rec = np.arange(int(DURATION / 0.005) + 1) * 0.005
    acc = RecordedSeries(time=t_rec, values=rng.standard_normal((t_rec.size, 1)), source="synthetic")
    t_acc, rs = _best(lambda: resample(acc, dt=DT, n_steps=N))
    print(f"   accelerogram 0.005 s -> 0.01 s  {t_acc:7.3f} s   ({rs.method})")
    t_f = np.arange(int(DURATION / 0.1) + 1) * 0.1
    forces = RecordedSeries(time=t_f, values=rng.standard_normal((t_f.size, 76)), source="synthetic")
    t_up, rs = _best(lambda: resample(forces, dt=DT, n_steps=N))
    print(f"   76 floors 0.1 s -> 0.01 s       {t_up:7.3f} s   ({rs.method})")


if __name__ == "__main__":
    main()
