"""VARX identification on the 77-DOF benchmark with its semi-active TMD: ridge (two criteria) vs sparse.

Data (as a training run of the main job would give them): the benchmark with the 500 t TMD stepped at
0.01 s under a coloured load (a narrow-band lift-like force at every floor: white noise with vertical
coherence exp(-dz / 100 m), through a second-order band-pass at 0.15 Hz = 0.94 f1 with 10 % damping;
scaled so that the roof RMS is 0.1 m) and a random damping probe (levels uniform in [c_min, c_max],
held 0.5 s). Sampled every 0.1 s: outputs y = [x_76, v_76, x_tmd, v_tmd] with 1e-4 white noise
(m, m/s), input ``u_k = -(c_k - c_nom) * sv_k`` (N), ``sv = v_tmd - v_76`` measured. 200 s of warm-up
are dropped, then 300 s train the models (the last 25 % held out for the criteria and the quality
figures) and an independent 300 s continuation tests them.

Printed per method: chosen order, active coefficients and lags, spectral radius, identification time,
held-out and fresh-data prediction error ratios (MSE / variance, per output, at 1, 10 and 30 steps).

``--streaming`` runs the other section instead: the statistics of a long training record (default 6 h at
0.2 s = 108,000 samples of 4 outputs and 1 input, orders 1 .. 30, so K = 150 regressors; a synthetic
record of two lightly damped modes under a coloured load and a random input), accumulated three ways:
the regressor matrix of the whole record at once (what ``identify_varx`` built before its row chunks),
``identify_varx`` in one call, and :class:`masmpc.varx_stats.VARXStatistics` fed one minute at a time
(blocks of 10 minutes, the last 25 % held out) followed by :func:`masmpc.varx_stats.fit_varx`. Printed:
wall time and the tracemalloc peak of each, and the largest coefficient difference of the two fits.

BLAS runs single-threaded (``OPENBLAS_NUM_THREADS=1``): on this shared 2-core machine a threaded
eigendecomposition was 10-20x slower than a single thread.

    python bench/bench_varx.py [--seed 0] [--train 300] [--sparse-iter 600]
    python bench/bench_varx.py --streaming [--hours 6]
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402

import numpy as np  # noqa: E402
from scipy.linalg import cholesky  # noqa: E402
from scipy.signal import bilinear, lfilter  # noqa: E402

import structures as st  # noqa: E402
from masmpc import varx  # noqa: E402
from masmpc.varx import identify_varx, validate  # noqa: E402
from masmpc.varx_stats import VARXStatistics, fit_varx  # noqa: E402

DT_SIM, DT = 0.01, 0.1
SENSORS = ("x_76", "v_76", "x_tmd", "v_tmd")


def coloured_load(n_steps: int, elevations: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Narrow-band floor forces (n_steps, n_floors), unit scale: band-pass at 0.15 Hz, coherence e^(-dz/100)."""
    dz = np.abs(elevations[:, None] - elevations[None, :])
    Lc = cholesky(np.exp(-dz / 100.0), lower=True)
    white = rng.standard_normal((n_steps, elevations.size)) @ Lc.T
    wn, zeta = 2 * np.pi * 0.15, 0.10
    b, a = bilinear([2 * zeta * wn, 0.0], [1.0, 2 * zeta * wn, wn ** 2], fs=1 / DT_SIM)
    return lfilter(b, a, white, axis=0)


def make_data(seed: int, warmup: float, train: float, test: float):
    rng = np.random.default_rng(seed)
    model = st.benchmark76.with_tmd()
    plant = model.plant()
    disc = plant.discretize(DT_SIM)
    n = int(round((warmup + train + test) / DT_SIM))
    elev = np.asarray(model.elevations[:76], dtype=float)
    w = coloured_load(n, elev, rng)
    hold = int(round(0.5 / DT_SIM))
    levels = rng.uniform(plant.c_min, plant.c_max, n // hold + 1)
    c = np.repeat(levels, hold)[:n]
    t0 = time.perf_counter()
    resp = disc.simulate(w, c)
    t_sim = time.perf_counter() - t0
    Y = resp.select(SENSORS)  # (n + 1, 4); linear in w for a given damping history: rescale exactly
    scale = 0.1 / Y[int(warmup / DT_SIM):, 0].std()
    every = int(round(DT / DT_SIM))
    Ys = Y[:-1:every] * scale
    cs = resp.damping[::every]
    Ym = Ys + 1e-4 * rng.standard_normal(Ys.shape)
    sv = Ym[:, 3] - Ym[:, 1]
    u = (-(cs - plant.c_nominal) * sv)[:, None]
    k0, k1 = int(warmup / DT), int((warmup + train) / DT)
    return (Ym[k0:k1], u[k0:k1]), (Ym[k1:], u[k1:]), t_sim


def long_record(n: int, dt: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Outputs (n, 4) = [x1, v1, x2, v2] of two modes (0.16 and 0.45 Hz, 2 % damping, displacement m and
    velocity m/s) under a first-order coloured load (time constant 5 s) and a white input held over each
    ``dt`` (s), with 1 % measurement noise; inputs (n, 1)."""
    from scipy.linalg import expm

    w = 2 * np.pi * np.array([0.16, 0.45])
    A = np.zeros((5, 5))
    for i in range(2):
        A[2 * i, 2 * i + 1] = 1.0
        A[2 * i + 1, 2 * i:2 * i + 2] = -w[i] ** 2, -2 * 0.02 * w[i]
        A[2 * i + 1, 4] = 1.0
    A[4, 4] = -1 / 5.0
    Bu = np.array([[0.0], [0.5], [0.0], [-0.3], [0.0]])
    M = expm(np.block([[A, Bu], [np.zeros((1, 6))]]) * dt)
    Ad, Bd = M[:5, :5], M[:5, 5:]
    u = rng.standard_normal((n, 1))
    load = rng.standard_normal(n) * np.sqrt(2 / 5.0 * dt)
    x = np.zeros(5)
    X = np.empty((n, 4))
    for k in range(n):
        X[k] = x[:4]
        x = Ad @ x + Bd[:, 0] * u[k, 0]
        x[4] += load[k]
    return X + 0.01 * X.std(axis=0) * rng.standard_normal(X.shape), u


def _traced(fn):
    """``fn()`` with its wall time (s) and tracemalloc peak (bytes)."""
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        out = fn()
        t = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return out, t, peak


def streaming(hours: float, seed: int) -> None:
    dt, p, block, minute = 0.2, 30, 3000, 300
    n = int(round(hours * 3600 / dt)) // block * block
    y, u = long_record(n, dt, np.random.default_rng(seed))
    S = np.concatenate([y, u], axis=1)
    K = p * S.shape[1]
    print(f"record: {n} samples ({n * dt / 3600:.2f} h at {dt} s), 4 outputs + 1 input, orders 1 .. {p} "
          f"(K = {K}); Phi of the whole record: {n * K * 8 / 1e6:.0f} MB")

    def at_once():
        Phi = varx._lagged(S, p, p, n)
        return Phi.T @ Phi, Phi.T @ S[p:, :4]

    def stream():
        st = VARXStatistics(n_outputs=4, n_inputs=1, max_order=p, block_length=block)
        for i in range(0, n, minute):
            st.update(y[i:i + minute], u[i:i + minute])
        return st

    n_val = max(n // block // 4, 1) * block  # the last quarter, in whole blocks
    orders = range(1, p + 1)
    _, t_phi, m_phi = _traced(at_once)
    one, t_one, m_one = _traced(lambda: identify_varx(y, u, dt, orders=orders, validation=n_val / n))
    st, t_st, m_st = _traced(stream)
    n_tr_blocks = (n - n_val) // block
    fit, t_fit, m_fit = _traced(lambda: fit_varx(st.moments(slice(0, n_tr_blocks)),
                                                 st.moments(slice(n_tr_blocks, None)), dt=dt, orders=orders))
    print(f"\n{'route':44s} {'time s':>8s} {'peak MB':>8s}")
    print(f"{'Phi of the whole record, Phi^T Phi, Phi^T Y':44s} {t_phi:8.2f} {m_phi / 1e6:8.1f}")
    print(f"{'identify_varx, one call (statistics chunked)':44s} {t_one:8.2f} {m_one / 1e6:8.1f}")
    print(f"{'  of which statistics / selection / valid.':44s} {one.timings['statistics']:8.2f} "
          f"{one.timings['selection']:8.2f} {one.timings['validation']:8.2f}")
    print(f"{'VARXStatistics.update, 1-min chunks':44s} {t_st:8.2f} {m_st / 1e6:8.1f}")
    print(f"{'  per 1-min chunk (ms)':44s} {1e3 * t_st / (n // minute):8.2f}")
    print(f"{'fit_varx from the moments':44s} {t_fit:8.2f} {m_fit / 1e6:8.1f}")
    diff = np.max(np.abs(fit.predictor.A - one.predictor.A)) / np.max(np.abs(one.predictor.A))
    print(f"\norder {one.order} / {fit.order}, ridge {one.ridge:.0e} / {fit.ridge:.0e} (one call / streaming); "
          f"largest A difference relative to max |A|: {diff:.1e}; {st.n_blocks} blocks of "
          f"{K * K * 8 / 1e3:.0f} kB")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--train", type=float, default=300.0, help="training record, s")
    ap.add_argument("--max-order", type=int, default=40)
    ap.add_argument("--sparse-iter", type=int, default=600)
    ap.add_argument("--streaming", action="store_true", help="run the streaming-statistics section instead")
    ap.add_argument("--hours", type=float, default=6.0, help="record of the streaming section, h")
    args = ap.parse_args()
    if args.streaming:
        streaming(args.hours, args.seed)
        return
    (y, u), (yt, ut), t_sim = make_data(args.seed, 200.0, args.train, 300.0)
    print(f"data: {y.shape[0]} training samples, {yt.shape[0]} test samples at {DT} s "
          f"(simulation {t_sim:.2f} s); u RMS {np.sqrt(np.mean(u ** 2)) / 1e3:.1f} kN")
    orders = range(1, args.max_order + 1)
    runs = [
        ("ridge/validation", dict(method="ridge", criterion="validation")),
        ("ridge/bic", dict(method="ridge", criterion="bic")),
        ("sparse", dict(method="sparse", n_iter=args.sparse_iter, burn_in=args.sparse_iter // 3, rng=0)),
    ]
    hs = (1, 10, 30)
    rows = []
    for name, kw in runs:
        t0 = time.perf_counter()
        fit = identify_varx(y, u, DT, orders=orders, **kw)
        t_fit = time.perf_counter() - t0
        test = validate(fit.predictor, yt, ut, horizons=hs)
        rows.append((name, fit, t_fit, test))
    print(f"\n{'method':18s} {'order':>5s} {'ridge':>7s} {'active':>7s} {'lags':>5s} {'rho':>7s} {'time s':>7s}")
    for name, fit, t_fit, _ in rows:
        r = "-" if fit.ridge is None else f"{fit.ridge:.0e}"
        print(f"{name:18s} {fit.order:5d} {r:>7s} {fit.n_active:7d} {len(fit.active_lags):5d} "
              f"{fit.predictor.spectral_radius:7.4f} {t_fit:7.2f}")
    for label, pick in (("held-out part of the training run (model fitted on the rest)",
                         lambda row: row[1].validation_error),
                        ("fresh 300 s continuation (returned model)", lambda row: row[3])):
        print(f"\nprediction error ratio MSE / var, {label}:")
        print(f"{'method':18s} {'h':>3s} " + " ".join(f"{s:>8s}" for s in SENSORS) + f" {'mean':>8s}")
        for row in rows:
            e = pick(row)
            for a, h in enumerate(e.horizons):
                print(f"{row[0]:18s} {h:3d} " + " ".join(f"{v:8.1e}" for v in e.ratio[a])
                      + f" {e.mean_ratio[a]:8.1e}")
    ridge_fit = rows[0][1]
    sp_fit = rows[2][1]
    print(f"\nsparse keeps {sp_fit.n_active} of {args.max_order * 5 * 4} candidate coefficients "
          f"(ridge/validation uses {ridge_fit.n_active}); sparse / ridge identification time "
          f"{rows[2][2] / rows[0][2]:.1f}x")


if __name__ == "__main__":
    main()
