"""Benchmark: the wind load kinds (scenarios/loads/along_wind.py, across_wind.py) on the 76-storey benchmark.

Prints

1. generation time of 900 s at 0.01 s on the 76 floors for ``along_wind`` (15 m/s at 10 m) and
   ``across_wind`` (the defaults), best of 3 in one process;
2. per-record coherence, the issue's check (8 seeds of 600 s at 0.1 s, Welch nperseg 1024): the mean of the
   per-record magnitude-squared coherence of floors (1, 76) at 0.5 Hz, (75, 76) at 2 Hz and (70, 76) at
   1 Hz (+- 0.05 Hz), for the current generator and for the previous double-indexed one (Deodatis 1996,
   df = 0.005 Hz, cell-integrated powers, factor at the cell midpoint; re-implemented here as the baseline),
   against the target plus the estimator's bias ``(1 - gamma^2)^2 / K_eff``;
3. responses of the bare benchmark (``building().plant()``, 1 % damping) and of the benchmark with the
   passive 500 t TMD (``with_tmd().plant()`` at ``c_nominal``) at 0.01 s, after a 300 s warm-up of the same
   load (the bare building's decay time 1 / (zeta omega_1) is 100 s), over 900 s: RMS roof displacement
   x_76, RMS floor-75 acceleration a_75 and RMS TMD stroke, for the shipped across-wind load, the along-wind
   load (fluctuating drag) and a sweep of the across-wind mean speed that moves the shedding peak through
   f1 (0.8, 0.94, 1.0, 1.2 f1);
4. streamed records (:mod:`scenarios.loads.segmented`) on the 76 floors at 0.01 s: a 6-hour record at the
   shipped constant speed and the storm schedule ``[[0, 20], [5400, 30], [10800, 20]]`` (3 h), each drawn
   and played through :class:`scenarios.run_master.LoadPlayback` (its ``do_step`` stepped, no master): wall
   time, the tracemalloc peak (numpy's arrays are traced), beside the size of the whole record, and the
   time to draw the segments alone (every piece read once, no playback).

Run: ``python bench/bench_loads_wind.py``  (about 2 minutes on one core, and about 2 more for section 4);
``python bench/bench_loads_wind.py streamed``: section 4 only.
"""

from __future__ import annotations

import math
import sys
import time
import tracemalloc

import numpy as np
import scipy.fft
import scipy.signal as ss
from _timing import best_of  # noqa: E402

import structures as st
from scenarios.loads.across_wind import AcrossWind
from scenarios.loads.along_wind import AlongWind, WindField, along_wind_loads, tributary_heights
from scenarios.loads.base import BuildingGeometry
from scenarios.loads.schedule import Schedule
from scenarios.run_master import LoadPlayback

BLDG = BuildingGeometry.benchmark76()
DT, DURATION, WARMUP = 0.01, 900.0, 300.0
ALONG = AlongWind(field=WindField(mean_speed=15.0))
ACROSS = AcrossWind()


_best = best_of


def _double_indexed(wf: WindField, z, *, n_steps, dt, df=0.005, f_cut=2.5, rng):
    """The previous generator: Deodatis' double-indexed lines l df + m df / n, one phase per line shared by all
    points, fixed amplitudes sqrt(2 P_jl) L_jm((l + 1/2) df). Evaluated by one inverse DFT over the period
    n / df (an integer number of steps at the dt used here)."""
    n = z.size
    n_cells = int(round(f_cut / df))
    period_steps = int(round(n / (df * dt)))
    cell = np.diff(wf.cumulative_variance(np.arange(n_cells + 1) * df, z), axis=0)  # (N, n)
    L = np.linalg.cholesky(wf.coherence((np.arange(n_cells) + 0.5) * df, z))  # (N, j, m)
    phase = np.exp(1j * rng.uniform(0, 2 * np.pi, size=(n_cells, n)))  # (l, m)
    amp = np.sqrt(2 * cell)[:, :, None] * L * phase[:, None, :]  # (l, j, m)
    out = np.empty((n_steps, n))
    for j in range(n):
        c = np.zeros(period_steps, dtype=complex)
        c[1:n_cells * n + 1] = amp[:, j, :].reshape(-1)  # line k = l n + m, m = 1..n
        out[:, j] = scipy.fft.ifft(c, norm="forward")[:n_steps].real
    return out


def _coherence_check():
    z, trib = BLDG.elevations, tributary_heights(BLDG.storey_heights)
    wf = ALONG.field
    dt, T, nperseg, seeds = 0.1, 600.0, 1024, 8
    n_steps = int(round(T / dt))
    k = (n_steps - nperseg) // (nperseg // 2) + 1
    k_eff = k / (1 + 2 * (1 / 6) ** 2 * (k - 1) / k)
    checks = (((1, 76), 0.5), ((75, 76), 2.0), ((70, 76), 1.0))
    res = {"current": {c: [] for c in checks}, "double-indexed": {c: [] for c in checks}}
    for s in range(seeds):
        recs = {
            "current": along_wind_loads(wf, heights=z, tributary_heights=trib, duration=T, dt=dt, rng=s,
                                        cutoff_frequency=2.5).fluctuation,
            "double-indexed": _double_indexed(wf, z, n_steps=n_steps, dt=dt, rng=np.random.default_rng(s)),
        }
        for name, u in recs.items():
            for (i, j), f0 in checks:
                f, c = ss.coherence(u[:, i - 1], u[:, j - 1], fs=1 / dt, nperseg=nperseg)
                sel = np.abs(f - f0) <= 0.05
                res[name][((i, j), f0)].append(c[sel].mean())
    print(f"2. per-record coherence, {seeds} seeds x {T:.0f} s at {dt} s, Welch nperseg {nperseg} (K = {k}, "
          f"K_eff = {k_eff:.1f}), +- 0.05 Hz")
    for (i, j), f0 in checks:
        g2 = wf.coherence(np.array([f0]), z[[i - 1, j - 1]])[0, 0, 1] ** 2
        exp = g2 + (1 - g2) ** 2 / k_eff
        cur = np.mean(res["current"][((i, j), f0)])
        old = np.mean(res["double-indexed"][((i, j), f0)])
        print(f"   floors {i:2d}-{j}, {f0:3.1f} Hz: current {cur:.3f}, double-indexed {old:.3f}; target {g2:.3f} "
              f"+ bias -> {exp:.3f}")


def _responses(bare, tmd, force):
    """RMS x_76 (m), a_75 (m/s^2) and TMD stroke (m) after the warm-up, bare and with the passive TMD."""
    skip = int(round(WARMUP / DT))
    rb = bare.simulate(force, 0.0)
    rt = tmd.simulate(force, tmd.plant.c_nominal)

    def rms(r, name):
        return float(np.sqrt(np.mean(np.asarray(r[name])[skip:] ** 2)))

    return (rms(rb, "x_76"), rms(rb, "a_75")), (rms(rt, "x_76"), rms(rt, "a_75"), rms(rt, "stroke"))


def _played(kind, duration):
    """Draw ``kind`` over ``duration`` s and step a LoadPlayback through it: (wall s, tracemalloc peak bytes,
    the record, a checksum of the played roof force)."""
    tracemalloc.start()
    t0 = time.perf_counter()
    rec = kind.generate(BLDG, duration=duration, dt=DT, rng=11)
    play = LoadPlayback("load", rec)
    play._setup(0.0, duration)
    play.initialize(0.0)
    total = 0.0
    for k in range(rec.n_steps - 1):
        play.do_step(k * DT, DT)
        total += play.y["F"][-1] ** 2
    wall = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return wall, peak, rec, math.sqrt(total / (rec.n_steps - 1))


def _streamed() -> None:
    storm = AcrossWind(mean_speed=Schedule(times=(0.0, 5400.0, 10800.0), values=(20.0, 30.0, 20.0)))
    print(f"4. streamed records, {BLDG.n_floors} floors at {DT} s, drawn and played through LoadPlayback (one "
          "process, tracemalloc on)")
    for label, kind, duration in (("6 h at 26.8 m/s", ACROSS, 6 * 3600.0), ("storm 20-30-20 m/s, 3 h", storm,
                                                                             3 * 3600.0)):
        wall, peak, rec, rms_top = _played(kind, duration)
        whole = rec.n_steps * rec.n_columns * 8
        t0 = time.perf_counter()
        again = kind.generate(BLDG, duration=duration, dt=DT, rng=11)
        for i in range(again.layout.n_segments):
            again.block(*again.layout.piece(i))
        draw = time.perf_counter() - t0
        speeds = rec.info["segment_mean_speed_m_s"]
        print(f"   {label:24s} {rec.layout.n_segments:3d} segments: draw + play {wall:6.1f} s (draw alone "
              f"{draw:5.1f} s), peak {peak / 2**20:6.1f} MiB (whole record {whole / 2**20:7.1f} MiB, bound "
              f"held_rows {rec.layout.held_rows * rec.n_columns * 8 / 2**20:5.1f} MiB); RMS roof force "
              f"{rms_top / 1e3:.1f} kN; U_ref per segment {min(speeds):.2f} .. {max(speeds):.2f} m/s")


def main() -> None:
    if sys.argv[1:] == ["streamed"]:
        _streamed()
        return
    # ------------------------------------------------------------------ 1. generation time
    print(f"1. generation, {BLDG.n_floors} floors, {DURATION:.0f} s at {DT} s (best of 3, one process)")
    for kind in (ALONG, ACROSS):
        t, rec = _best(lambda k=kind: k.generate(BLDG, duration=DURATION, dt=DT, rng=1))
        info = ", ".join(f"{k} {v:.4g}" for k, v in rec.info.items())
        print(f"   {kind.name:12s} {t:6.2f} s   ({info})")

    # ------------------------------------------------------------------ 2. coherence
    _coherence_check()

    # ------------------------------------------------------------------ 3. responses
    bare = st.benchmark76.building().plant().discretize(DT)
    tmd = st.benchmark76.with_tmd().plant().discretize(DT)
    f1 = st.benchmark76.building().frequencies_hz(1)[0]
    print(f"3. responses after a {WARMUP:.0f} s warm-up, {DURATION:.0f} s at {DT} s (seed 7); f1 = {f1:.4f} Hz")
    print("   load                                 f_s/f1   bare x_76 (m)  a_75 (m/s^2)   TMD x_76 (m)  a_75 "
          "(m/s^2)  stroke (m)   ratio x, a")
    cases = [("across_wind (shipped)", ACROSS), ("along_wind 15 m/s, fluctuating", ALONG)]
    for ratio in (0.8, 1.0, 1.2):
        speed = ratio * f1 / ACROSS.shedding_frequency(BLDG) * ACROSS.mean_speed
        cases.append((f"across_wind {speed:.1f} m/s", AcrossWind(mean_speed=speed)))
    for label, kind in cases:
        rec = kind.generate(BLDG, duration=WARMUP + DURATION, dt=DT, rng=7)
        (xb, ab), (xt, at, stroke) = _responses(bare, tmd, np.asarray(rec.force))
        fr = kind.shedding_frequency(BLDG) / f1 if isinstance(kind, AcrossWind) else math.nan
        print(f"   {label:36s} {fr:6.3f}   {xb:12.4f}  {ab:12.4f}   {xt:12.4f}  {at:12.4f}  {stroke:10.4f}"
              f"   {xt / xb:.3f}, {at / ab:.3f}")
    print("   (not calibrated: the benchmark's wind-tunnel across-wind loads are not public)")

    # ------------------------------------------------------------------ 4. streamed records
    _streamed()


if __name__ == "__main__":
    main()
