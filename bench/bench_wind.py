"""Benchmark: the along-wind load generator (scenarios/loads/along_wind.py) on the 76 benchmark floors.

Prints

1. the generation time of the 76-floor field, 900 s at 0.01 s (90,000 steps), with the defaults
   (lines 1/T apart, cutoff 10 Hz), and with one Cholesky factor per line (no grouping) as the baseline;
2. accuracy of 900 s records estimated as a user would (5 seeds): Welch PSD over the target in bands at
   three floors and for a generalised force, the magnitude-squared coherence of floors 50 and 60, and the
   records' standard deviations.

The old double-indexed scheme, the per-record coherence and the across-wind load: ``bench/bench_loads_wind.py``.

Run: ``python bench/bench_wind.py``
"""

from __future__ import annotations

import numpy as np
import scipy.signal as ss
from _timing import best_of  # noqa: E402

import scenarios.loads.along_wind as aw
from scenarios.loads.along_wind import WindField, benchmark76_loads
from structures import benchmark76

DT = 0.01
DURATION = 900.0
FCUT = 10.0  # the module's default at dt = 0.01 s
SEED = 2026
FIELD = WindField(mean_speed=15.0)  # 15 m/s at 10 m -> 35.3 m/s at the roof; defaults otherwise
FLOORS = (1, 38, 76)
N_RECORDS = 5
COH_FREQS = (0.02, 0.05, 0.1, 0.2)


_best = best_of


def main() -> None:
    table = benchmark76.floor_table()
    z = table["elevation"]
    n = z.size
    n_steps = int(round(DURATION / DT))

    # ------------------------------------------------------------------ 1. generation time
    t_ours, loads = _best(lambda: benchmark76_loads(FIELD, duration=DURATION, dt=DT, rng=SEED))
    grouped = aw._GROUP_WIDTH
    try:
        aw._GROUP_WIDTH = 0.0  # baseline: one Cholesky factor per line
        t_line, _ = _best(lambda: benchmark76_loads(FIELD, duration=DURATION, dt=DT, rng=SEED), repeat=1)
    finally:
        aw._GROUP_WIDTH = grouped
    n_lines = int(round(loads.cutoff_frequency / loads.frequency_step))
    print(f"field: {n} floors, {DURATION:.0f} s at dt = {DT} s ({n_steps} steps), cutoff {FCUT:g} Hz,"
          f" U(10 m) = {FIELD.mean_speed} m/s, U(roof) = {loads.mean_speed[-1]:.1f} m/s, {FIELD.spectrum}")
    print("1. generation (best of 3, one process)")
    print(f"   df = {loads.frequency_step:.6f} Hz: {n_lines} lines, one factor per 5 % of frequency   "
          f"{t_ours:7.2f} s ({DURATION / t_ours:.0f}x real time)")
    print(f"   baseline, one Cholesky factor per line ({n_lines} factors)          {t_line:7.2f} s "
          f"(ratio {t_line / t_ours:.1f}x)")

    # ------------------------------------------------------------------ 2. estimates from records
    nperseg = 4096  # 41 s segments, 0.024 Hz resolution, 43 half-overlapping segments
    cols = [fl - 1 for fl in FLOORS]
    shape = z / z[-1]  # a first-mode-like weighting: generalised force sum_i (z_i / H) u_i
    bands = ((0.05, 0.1), (0.1, 0.3), (0.3, 1.0), (1.0, 3.0), (3.0, 9.0))
    psd_r, gen_r, coh_r, sd_r = [], [], [], []
    for seed in range(N_RECORDS):
        u = (loads if seed == 0 else benchmark76_loads(FIELD, duration=DURATION, dt=DT, rng=SEED + seed)).fluctuation
        f, p = ss.welch(u[:, cols], fs=1 / DT, nperseg=nperseg, axis=0)
        _, pg = ss.welch(u @ shape, fs=1 / DT, nperseg=nperseg)
        target = FIELD.psd(f[1:], z[cols])
        psd_row, gen_row = [], []
        for lo, hi in bands:
            sel = (f[1:] >= lo) & (f[1:] < hi)
            psd_row.append(p[1:][sel].mean(axis=0) / target[sel].mean(axis=0))
            g = np.einsum("i,fij,j->f", shape, FIELD.cross_psd(f[1:][sel], z), shape)
            gen_row.append(pg[1:][sel].mean() / g.mean())
        psd_r.append(psd_row)
        gen_r.append(gen_row)
        fc, c = ss.coherence(u[:, 49], u[:, 59], fs=1 / DT, nperseg=nperseg)
        coh_row = []
        for f0 in COH_FREQS:
            sel = (np.abs(fc - f0) <= 0.0125) & (fc > 0)
            coh_row.append((c[sel].mean(), (FIELD.coherence(fc[sel], z[[49, 59]])[:, 0, 1] ** 2).mean()))
        coh_r.append(coh_row)
        sd_r.append(u.std(axis=0) / np.sqrt(FIELD.cumulative_variance([FCUT], z)[0]))
    psd_r, gen_r, coh_r, sd_r = map(np.array, (psd_r, gen_r, coh_r, sd_r))
    print(f"2. {N_RECORDS} records of {DURATION:.0f} s (seeds {SEED}..{SEED + N_RECORDS - 1}), Welch nperseg {nperseg}:"
          f" band-mean PSD / target, mean +- sd over records")
    print(f"    band (Hz)      floors {FLOORS}                                 generalised force sum (z_i/H) u_i")
    for k, (lo, hi) in enumerate(bands):
        fl = "  ".join(f"{m:.3f}+-{s_:.3f}" for m, s_ in zip(psd_r[:, k].mean(0), psd_r[:, k].std(0), strict=True))
        print(f"    {lo:4.2f}-{hi:4.2f}     {fl}      {gen_r[:, k].mean():.3f}+-{gen_r[:, k].std():.3f}")
    print("   magnitude-squared coherence, floors 50-60 (39 m apart), mean over records (target):")
    print("    " + "  ".join(f"{f0:4.2f} Hz {coh_r[:, k, 0].mean():.3f} ({coh_r[0, k, 1]:.3f})"
                            for k, f0 in enumerate(COH_FREQS)))
    print(f"   record std / sqrt(int_0^fu G df), mean over records: floor 1 {sd_r[:, 0].mean():.3f},"
          f" floor 38 {sd_r[:, 37].mean():.3f}, floor 76 {sd_r[:, 75].mean():.3f} (a {DURATION:.0f} s window of"
          f" a {loads.period:.0f} s period: turbulence slower than the record shows as drift)")
    print(f"   mean force: floor 1 {loads.mean_force[0] / 1e3:.1f} kN, roof {loads.mean_force[-1] / 1e3:.1f} kN;"
          f" total mean drag {loads.mean_force.sum() / 1e6:.2f} MN, RMS of the total drag fluctuation"
          f" {loads.force.sum(axis=1).std() / 1e6:.2f} MN (seed {SEED})")


if __name__ == "__main__":
    main()
