"""PredictorSMPC per-solve cost on a realistic predictor: VARX(40) of the 76-storey benchmark with its TMD.

Data: the 77-DOF plant (``structures.benchmark76.with_tmd()``) stepped at 0.01 s for 300 s under coloured
floor forces (first-order low-pass white noise, 2 s time constant, fully coherent over height) and a random
damping probe (levels uniform in [c_min, c_max], held 0.5 s); sensors [x_76, v_76, x_tmd, v_tmd] sampled
every 0.1 s with 1e-4 white noise; known input ``u_k = -(c_k - c_nom) (v_tmd - v_76)_k`` (N). A VARX of order
40 (nz = 199) is fitted by ``masmpc.varx.identify_varx`` on the first 240 s. The controller solves at 100
consecutive instants of the last 60 s (the states of the recorded probe run: open loop, warm starts shifted
as in closed loop) with a 3 s horizon (30 steps), 20 antithetic paths, the bilinear damper input, the
decision bounds and a stroke limit of 1.5 times the training RMS stroke with 2 standard deviations of back-off.

Figures: median and 95th percentile of the wall time per solve, iterations, evaluations, the cost relative
to the default solver and the share of solves that met the limit, for the Gauss-Newton SQP (active-set QP,
default), the same SQP with the interior-point QP, and scipy's SLSQP with the same analytic gradients, all
in this process on the same states and increments. BLAS runs single-threaded here (``OPENBLAS_NUM_THREADS=1``
unless set): on a shared 2-core machine OpenBLAS threads on 30 x 30 matrices cost more than they give.

Run: ``python bench/bench_predictor_smpc.py``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time  # noqa: E402

import numpy as np  # noqa: E402

import structures as st  # noqa: E402
from masmpc.predictor_smpc import PredictorSMPC  # noqa: E402
from masmpc.varx import identify_varx  # noqa: E402

DT_SIM, DT = 0.01, 0.1
T_TOTAL, T_TRAIN = 300.0, 240.0
ORDER, HORIZON, N_PATHS, N_SOLVES = 40, 30, 20, 100


def simulate(seed: int = 0):
    rng = np.random.default_rng(seed)
    plant = st.benchmark76.with_tmd().plant()
    disc = plant.discretize(DT_SIM)
    n = int(round(T_TOTAL / DT_SIM))
    a = np.exp(-DT_SIM / 2.0)  # low-pass of 2 s
    white = rng.standard_normal(n) * np.sqrt(1 - a * a)
    g = np.empty(n)
    acc = 0.0
    for k in range(n):
        acc = a * acc + white[k]
        g[k] = acc
    w = 2e4 * g[:, None] * np.ones((1, 76))  # N per floor
    hold = int(round(0.5 / DT_SIM))
    levels = rng.uniform(plant.c_min, plant.c_max, n // hold + 1)
    c = np.repeat(levels, hold)[:n]
    resp = disc.simulate(w, c)
    every = int(round(DT / DT_SIM))
    y = np.column_stack([resp[name] for name in ("x_76", "v_76", "x_tmd", "v_tmd")])[:-1:every]
    y = y + 1e-4 * rng.standard_normal(y.shape)
    cs = c[::every]
    u = (-(cs - plant.c_nominal) * (y[:, 3] - y[:, 1]))[:, None]
    return plant, y, u


def main() -> None:
    t0 = time.perf_counter()
    plant, y, u = simulate()
    n_train = int(round(T_TRAIN / DT))
    t1 = time.perf_counter()
    fit = identify_varx(y[:n_train], u[:n_train], DT, orders=[ORDER])
    pred = fit.predictor
    t2 = time.perf_counter()
    print(f"data: {y.shape[0]} samples at {DT} s ({t1 - t0:.1f} s); VARX({fit.order}) nz = {pred.n_states} "
          f"fitted in {t2 - t1:.1f} s, spectral radius {pred.spectral_radius:.4f}")
    rms = np.sqrt(np.mean(y[:n_train] ** 2, axis=0))
    stroke = y[:n_train, 2] - y[:n_train, 0]
    limit = 1.5 * float(np.sqrt(np.mean(stroke**2)))
    c_nom = plant.c_nominal
    options = dict(horizon=HORIZON, n_paths=N_PATHS, Q=[1.0, 0.0, 0.0, 0.0], R_u=0.01, R_du=0.01,
                   decision_bounds=(plant.c_min - c_nom, plant.c_max - c_nom), bilinear=[0.0, 1.0, 0.0, -1.0],
                   output_limits=[([-1.0, 0.0, 1.0, 0.0], limit)], back_off=2.0, y_scale=rms)
    print(f"problem: horizon {HORIZON} x {DT} s, {N_PATHS} paths, decisions in [{plant.c_min - c_nom:.0f}, "
          f"{plant.c_max - c_nom:.0f}] N s/m, stroke limit {limit:.3f} m (1.5 x training RMS), back-off 2")
    p = pred.order
    instants = range(n_train, n_train + N_SOLVES)
    states = [pred.state(y[k - p + 1:k + 1], u[k - p + 1:k]) for k in instants]
    variants = {"sqp (active-set QP)": dict(solver="sqp"),
                "sqp (interior-point QP)": dict(solver="sqp", qp="interior-point"),
                "slsqp (analytic gradients)": dict(solver="slsqp", max_iter=100)}
    results = {}
    for name, extra in variants.items():
        ctrl = PredictorSMPC(pred, **options, **extra, rng=0)
        ctrl.step(states[0])  # first call: imports and caches out of the timing
        ctrl.reset()
        ctrl.rng = np.random.default_rng(0)
        steps = [ctrl.step(z) for z in states]
        results[name] = steps
    ref = np.array([s.cost for s in results["sqp (active-set QP)"]])
    print(f"{'solver':28s} {'median ms':>9s} {'p95 ms':>8s} {'iter':>5s} {'evals':>6s} {'cost/sqp':>9s} "
          f"{'limit met':>9s} {'converged':>9s}")
    for name, steps in results.items():
        times = np.array([s.solve_time for s in steps]) * 1e3
        cost = np.array([s.cost for s in steps])
        print(f"{name:28s} {np.median(times):9.2f} {np.percentile(times, 95):8.2f} "
              f"{np.mean([s.iterations for s in steps]):5.1f} {np.mean([s.n_evaluations for s in steps]):6.1f} "
              f"{np.median(cost / ref):9.4f} {np.mean([s.success for s in steps]):9.2f} "
              f"{np.mean([s.converged for s in steps]):9.2f}")
    base = np.median([s.solve_time for s in results["slsqp (analytic gradients)"]])
    mine = np.median([s.solve_time for s in results["sqp (active-set QP)"]])
    at_bound = np.mean([np.isclose(s.v[0], options["decision_bounds"][1]) or
                        np.isclose(s.v[0], options["decision_bounds"][0]) for s in results["sqp (active-set QP)"]])
    print(f"speed-up of the default over SLSQP (median): {base / mine:.2f}x; first decision at a bound in "
          f"{100 * at_bound:.0f} % of the solves")


if __name__ == "__main__":
    main()
