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

BLAS runs single-threaded (``OPENBLAS_NUM_THREADS=1``): on this shared 2-core machine a threaded
eigendecomposition was 10-20x slower than a single thread.

    python bench/bench_varx.py [--seed 0] [--train 300] [--sparse-iter 600]
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.linalg import cholesky  # noqa: E402
from scipy.signal import bilinear, lfilter  # noqa: E402

import structures as st  # noqa: E402
from masmpc.varx import identify_varx, validate  # noqa: E402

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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--train", type=float, default=300.0, help="training record, s")
    ap.add_argument("--max-order", type=int, default=40)
    ap.add_argument("--sparse-iter", type=int, default=600)
    args = ap.parse_args()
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
