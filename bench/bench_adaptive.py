"""``adaptive_lq`` in service: a long run of the shipped across-wind building (FMU + master) against passive.

Run ``python bench/bench_adaptive.py [--hours H] [--draws N] [--worker process|thread|inline]`` (defaults: 2 h
of service, 1 draw, the process worker). Single-threaded BLAS. Each draw is the shipped
``benchmark76-acrosswind`` with ``passive`` and ``adaptive_lq`` (its defaults: no training run, 1800 s window,
re-identification every 600 s from 600 s of service on, 60 s latency) over ``H`` hours after the warm-up; the
scenario seeds come from ``numpy.random.SeedSequence(20261224)`` (a stream no test or other bench uses).
It prints, per draw,

1. the RMS roof displacement (``x_76``) ratio adaptive / passive over the last 30 minutes and per 10-minute
   window;
2. the adaptation's events (launches, swaps with the gate's order, rho and predicted ratio, refusals, changes);
3. the wall time of the adaptive run and its real-time factor (simulated s per wall s), and the passive run's;

and once, the per-sample cost of the control law (state, clipped LQ law, innovation monitor) on an order-30
design (the largest shipped candidate), timed in this process.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from scenarios import load as load_scenario  # noqa: E402
from scenarios.controllers import parse_controller  # noqa: E402
from scenarios.run import run_scenario  # noqa: E402

BENCH_STREAM = 20261224  # numpy.random.SeedSequence entropy of this bench's scenario seeds


def _rms(a):
    return float(np.sqrt(np.mean(np.asarray(a) ** 2)))


def law_cost(n_calls: int = 2000) -> float:
    """Seconds per sample of the ``adaptive_lq`` component's work with an order-30 design deployed: the
    companion state, the clipped LQ law and the innovation monitor's update (random stable model, random
    history: the arithmetic does not depend on the values)."""
    from masmpc.varx import LinearPredictor
    from scenarios.adaptation import Design
    from scenarios.controllers.adaptive import AdaptiveDamping

    g = np.random.default_rng(0)
    p, ny = 30, 4
    pred = LinearPredictor(A=0.01 * g.standard_normal((p, ny, ny)), B=g.standard_normal((p, ny, 1)),
                           noise_cov=np.eye(ny), dt=0.2)
    kind = parse_controller(1, {"kind": "adaptive_lq", "worker": "inline"}, n_sensors=4)
    d = Design(pred, g.standard_normal(pred.n_states), p, 0.003, 0.9, np.eye(ny))
    comp = AdaptiveDamping("ctrl", sensors=("x_76", "v_76", "x_tmd", "v_tmd"), c_nominal=1.0, c_min=0.0,
                           c_max=3.0, spec=kind.training_spec(), kind=kind, rng=0, initial=d)
    comp.reset(0.0)
    comp._Y = [g.standard_normal(ny) for _ in range(p + 1)]
    comp._U = list(g.standard_normal(p + 1))
    y = g.standard_normal(ny)
    t0 = time.perf_counter()
    for _ in range(n_calls):
        comp._monitor.update(np.asarray(comp._Y[-p - 1:-1]), np.asarray(comp._U[-p - 1:-1]), comp._Y[-1])
        comp._law(y)
    return (time.perf_counter() - t0) / n_calls


def service(seed: int, hours: float, worker: str) -> None:
    base = load_scenario("benchmark76-acrosswind")
    kinds = (parse_controller(0, {"kind": "passive"}, n_sensors=4),
             parse_controller(1, {"kind": "adaptive_lq", "worker": worker}, n_sensors=4))
    sc = base.replace(seed=seed, duration=3600.0 * hours, controllers=kinds)
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        res = run_scenario(sc, out, write=False)
        wall = time.perf_counter() - t0
    x_p = res.responses["passive"].displacement[:, 75]
    x_a = res.responses["adaptive_lq"].displacement[:, 75]
    n10 = int(round(600.0 / sc.dt))
    last = int(round(1800.0 / sc.dt))
    print(f"\n== seed {seed}: {hours:g} h of service, {res.scenario.load.describe()}")
    print(f"RMS x_76 adaptive / passive, last 30 min: {_rms(x_a[-last:]) / _rms(x_p[-last:]):.3f}; "
          f"whole run {_rms(x_a) / _rms(x_p):.3f}")
    ratios = [_rms(x_a[k:k + n10]) / _rms(x_p[k:k + n10]) for k in range(0, x_p.size - n10 + 1, n10)]
    print("per 10 min:", " ".join(f"{r:.3f}" for r in ratios))
    info = res.info["adaptive_lq"]
    for t, what, detail in info.get("adaptation", []):
        print(f"  {t:8.1f} s  {what:8s} {detail}")
    sim = res.warmup + sc.duration
    for label in ("passive", "adaptive_lq"):
        w = res.timings.get(f"run {label}", float("nan"))
        print(f"run {label}: {w:.1f} s wall for {sim:g} s simulated (real-time factor {sim / w:.0f})")
    print(f"whole scenario: {wall:.1f} s wall")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=2.0)
    ap.add_argument("--draws", type=int, default=1)
    ap.add_argument("--worker", default="process", choices=("process", "thread", "inline"))
    a = ap.parse_args()
    print(f"control law + innovation monitor, order 30: {law_cost() * 1e6:.1f} us per sample")
    seeds = np.random.SeedSequence(BENCH_STREAM).generate_state(a.draws)
    for s in seeds:
        service(int(s), a.hours, a.worker)


if __name__ == "__main__":
    main()
