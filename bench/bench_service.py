"""Learning in service (issue 20): the model-agnostic ``lq`` against the clipped-LQG reference and the passive
TMD, by how it was trained, paired by load draw.

Run ``python bench/bench_service.py training [--seeds N] [--configs probe:600,service:3600:0.5,...]``,
``python bench/bench_service.py change [--train-speed 22] [--hours 2]`` (trained at one wind, deployed at the
scenario's for hours: static ``lq``, ``adaptive_lq``, the matched reference over the last 30 minutes), or
``python bench/bench_service.py storm [--hours 3]`` (20 -> 30 -> 20 m/s: every 10-minute window).

Every case runs :func:`scenarios.run_scenario` (FMUs + master: the true 77-DOF plant) on the shipped
``benchmark76-acrosswind`` with only the training changed, on the **bench stream of seeds**: the scenario
seeds ``numpy.random.SeedSequence(20261224).generate_state(n, dtype=uint32)``, a stream no test and no
tuning of the package uses (the tests use small integers and the shipped 2026). Printed per draw: the RMS
roof displacement (``x_76``) of ``lq`` and of the reference over the passive TMD's on the same draw, their
difference, the quality gate's predicted ratio of the deployed design (its cross-fitted mean; ``fallback``
when it refused) and the training stage's wall time; then per configuration the paired mean of ``lq`` minus
the reference with its 95 % t-interval, the worst draw, the draws worse than passive and the fallbacks.

``--configs``: comma-separated ``source:duration[:dither][@mean_speed]`` (``probe:600`` is the shipped training
of the scenario before issue 20; ``service:3600:0.5`` an hour of service under the passive TMD with a dither of
half the damping half-range; ``...@22`` trained at a mean speed of 22 m/s, deployed at the scenario's 26.8 m/s).
Single-threaded BLAS.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402

from scenarios import load as load_scenario  # noqa: E402
from scenarios.run import run_scenario  # noqa: E402

BENCH_ENTROPY = 20261224  # the bench stream of scenario seeds (no test or tuning uses it)


def bench_seeds(n: int, *, skip: int = 0) -> list[int]:
    """The first ``n`` scenario seeds of the bench stream after ``skip``."""
    return [int(s) for s in np.random.SeedSequence(BENCH_ENTROPY).generate_state(skip + n, dtype=np.uint32)[skip:]]


def interval(x) -> tuple[float, float]:
    """Mean and half-width of the 95 % t-interval of ``x``."""
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return float(x.mean()), float("nan")
    return float(x.mean()), float(stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / np.sqrt(x.size))


def _rms(a) -> float:
    return float(np.sqrt(np.mean(np.asarray(a) ** 2)))


def _config(text: str) -> dict:
    text, _, speed = text.partition("@")
    parts = text.split(":")
    out = {"source": parts[0], "duration": float(parts[1])}
    if speed:
        out["mean_speed"] = float(speed)
    if len(parts) > 2:
        out["dither"] = float(parts[2])
    return out


def gate_score(pm) -> float | None:
    """The gate's mean cross-fitted predicted ratio of the deployed default design (None: refused)."""
    d = pm.default_decision
    if d is None or d.rho is None:
        return None
    return float(np.mean(d.ratios[(d.order, d.rho)]))


def training_case(configs, seeds) -> None:
    base = load_scenario("benchmark76-acrosswind")
    keep = tuple(k for k in base.controllers if k.name in ("passive", "lq", "clipped_lqg"))
    for cfg in configs:
        print(f"\n== training {cfg}", flush=True)
        rows = []
        for seed in seeds:
            sc = base.replace(seed=seed, controllers=keep, training=dataclasses.replace(base.training, **cfg))
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                res = run_scenario(sc, out, write=False)
                wall = time.perf_counter() - t0
            xp = _rms(res.runs["passive"].responses.displacement[:, 75])
            lq = _rms(res.runs["lq"].responses.displacement[:, 75]) / xp
            ref = _rms(res.runs["clipped_lqg"].responses.displacement[:, 75]) / xp
            score = gate_score(res.models["predictor"])
            t_train = res.timings.get("training and identification", float("nan"))
            rows.append((lq, ref, score))
            print(f"   seed {seed:>10d}: lq {lq:.3f}  reference {ref:.3f}  lq - ref {lq - ref:+.3f}  gate "
                  f"{'fallback' if score is None else f'{score:.3f}'}  training {t_train:.0f} s (run {wall:.0f} s)",
                  flush=True)
        d = [lq - ref for lq, ref, _ in rows]
        m, h = interval(d)
        ml, hl = interval([lq for lq, _, _ in rows])
        mr, hr = interval([ref for _, ref, _ in rows])
        print(f"   lq {ml:.3f} +- {hl:.3f}, reference {mr:.3f} +- {hr:.3f}; lq - reference: paired mean {m:+.3f} "
              f"+- {h:.3f} (95 %), worst {max(d):+.3f}; worse than passive on "
              f"{sum(lq > 1.0 for lq, _, _ in rows)} of {len(rows)}; fallbacks "
              f"{sum(s is None for *_, s in rows)}", flush=True)


def _controllers(tables) -> tuple:
    from scenarios.controllers import parse_controller

    return tuple(parse_controller(i, t, n_sensors=4) for i, t in enumerate(tables))


def _windows(res, labels, *, start: float, every: float, reference: str = "passive") -> dict:
    """RMS roof displacement over ``reference``'s per window of ``every`` s from ``start`` (s after the
    warm-up), by label: an array per label."""
    sc = res.scenario
    k0, n = int(round(start / sc.dt)), int(round(every / sc.dt))
    xp = res.runs[reference].responses.displacement[k0:, 75]
    m = xp.shape[0] // n
    rp = np.sqrt(np.mean(xp[:m * n].reshape(m, n) ** 2, axis=1))
    out = {}
    for lab in labels:
        x = res.runs[lab].responses.displacement[k0:k0 + m * n, 75]
        out[lab] = np.sqrt(np.mean(x.reshape(m, n) ** 2, axis=1)) / rp
    return out


def _service_run(sc, labels, *, last: float):
    """Run ``sc``; per label the RMS ratio to passive over the last ``last`` s and per 10-minute window, the wall
    time and the adaptive controller's events but launches."""
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        res = run_scenario(sc, out, write=False)
        wall = time.perf_counter() - t0
    tail = _windows(res, labels, start=sc.duration - last, every=last)
    per10 = _windows(res, labels, start=0.0, every=600.0)
    events = [e for e in res.info.get("adaptive_lq", {}).get("adaptation", []) if e[1] != "launch"]
    return {lab: float(tail[lab][0]) for lab in labels}, per10, wall, events  # the runs' records (GB) dropped


DETAIL = False  # --detail: each event's reason


def _print_events(events) -> None:
    if DETAIL:
        for t, what, detail in events:
            print(f"      {t:7.0f} s {what}: {detail}", flush=True)
    else:
        print("      events: " + "; ".join(f"{t:.0f} s {what}" for t, what, _d in events), flush=True)


def change_case(seeds, *, train_speed: float, hours: float, adaptive: dict | None = None) -> None:
    """Trained at ``train_speed`` m/s for an hour of service, deployed at the scenario's 26.8 m/s for ``hours``:
    the static ``lq``, ``adaptive_lq`` started from the same training, and the matched reference (the clipped
    LQG with its load filter fitted to the evaluated run's own load: the oracle)."""
    base = load_scenario("benchmark76-acrosswind")
    tr = dataclasses.replace(base.training, mean_speed=train_speed)
    ctrls = _controllers([{"kind": "passive"}, {"kind": "lq"}, {"kind": "adaptive_lq", "initial": "training",
                                                                 **(adaptive or {})},
                          {"kind": "clipped_lqg", "label": "oracle", "load": "evaluation"}])
    labels = ("lq", "adaptive_lq", "oracle")
    print(f"\n== trained at {train_speed:g} m/s, deployed at {base.load.mean_speed:g} m/s for {hours:g} h", flush=True)
    gaps = []
    for seed in seeds:
        sc = base.replace(seed=seed, controllers=ctrls, training=tr, duration=3600.0 * hours)
        tail, per10, wall, events = _service_run(sc, labels, last=1800.0)
        gaps.append(tail["adaptive_lq"] - tail["oracle"])
        print(f"   seed {seed:>10d}: last 30 min " + "  ".join(f"{lab} {tail[lab]:.3f}" for lab in labels)
              + f"  adaptive - oracle {gaps[-1]:+.3f}; run {wall:.0f} s", flush=True)
        print("      per 10 min adaptive_lq " + " ".join(f"{x:.3f}" for x in per10["adaptive_lq"])
              + "\n      per 10 min lq          " + " ".join(f"{x:.3f}" for x in per10["lq"]), flush=True)
        _print_events(events)
    m, h = interval(gaps)
    print(f"   adaptive_lq - oracle over the last 30 min: paired mean {m:+.3f} +- {h:.3f} (95 %), worst {max(gaps):+.3f}")


def storm_case(seeds, *, low: float, high: float, hours: float, adaptive: dict | None = None) -> None:
    """A storm: the mean speed from ``low`` up to ``high`` and back over ``hours`` (piecewise linear, the warm-up
    at ``low``); ``adaptive_lq`` trained for an hour of service at ``low``, the static ``lq`` of the same
    training, and the clipped LQG re-fitted to each 10-minute window's own load (the oracle)."""
    from scenarios.loads import parse_load

    base = load_scenario("benchmark76-acrosswind")
    w = 300.0  # s: the warm-up (the shipped automatic one is 299 s; a round value keeps the schedule readable)
    T = 3600.0 * hours
    table = dict(base.table["load"], mean_speed=[[0.0, low], [w, low], [w + T / 2, high], [w + T, low]])
    load = parse_load(table)
    tr = dataclasses.replace(base.training, mean_speed=low)
    ctrls = _controllers([{"kind": "passive"}, {"kind": "lq"}, {"kind": "adaptive_lq", "initial": "training",
                                                                 **(adaptive or {})},
                          {"kind": "clipped_lqg", "label": "oracle", "load": "evaluation", "refit_every": 600.0}])
    labels = ("lq", "adaptive_lq", "oracle")
    print(f"\n== storm {low:g} -> {high:g} -> {low:g} m/s over {hours:g} h", flush=True)
    gaps, worst = [], []
    for seed in seeds:
        sc = base.replace(seed=seed, controllers=ctrls, training=tr, duration=T, warmup=w, load=load)
        tail, per10, wall, events = _service_run(sc, labels, last=T)
        gaps.append(tail["adaptive_lq"] - tail["oracle"])
        worst.append(float(np.max(per10["adaptive_lq"])))
        print(f"   seed {seed:>10d}: storm mean " + "  ".join(f"{lab} {tail[lab]:.3f}" for lab in labels)
              + f"  adaptive - oracle {gaps[-1]:+.3f}; worst 10-min window of adaptive_lq {worst[-1]:.3f}; "
              f"run {wall:.0f} s", flush=True)
        for lab in labels:
            print(f"      per 10 min {lab:<12s}" + " ".join(f"{x:.3f}" for x in per10[lab]), flush=True)
        _print_events(events)
    m, h = interval(gaps)
    print(f"   adaptive_lq - oracle over the storm: paired mean {m:+.3f} +- {h:.3f} (95 %); worst 10-minute window "
          f"of adaptive_lq over passive {max(worst):.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", choices=("training", "change", "storm"))
    ap.add_argument("--train-speed", type=float, default=22.0, help="change: the training's mean speed, m/s")
    ap.add_argument("--hours", type=float, default=None, help="change: 2 h of service; storm: 3 h")
    ap.add_argument("--adaptive", default="", help="change, storm: adaptive_lq keys, e.g. gate=0.1,min_data=1200")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--skip", type=int, default=0, help="seeds of the bench stream to skip")
    ap.add_argument("--configs", default="probe:600,probe:1800,probe:3600")
    ap.add_argument("--detail", action="store_true", help="change, storm: print each event's reason")
    a = ap.parse_args()
    global DETAIL
    DETAIL = a.detail
    seeds = bench_seeds(a.seeds, skip=a.skip)
    print(f"bench stream seeds: {seeds}")
    if a.case == "training":
        training_case([_config(c) for c in a.configs.split(",")], seeds)
    keys = {k: (v if v.isalpha() else float(v)) for k, v in (kv.split("=") for kv in a.adaptive.split(",") if kv)}
    if keys:
        print(f"adaptive_lq keys: {keys}")
    if a.case == "change":
        change_case(seeds, train_speed=a.train_speed, hours=a.hours or 2.0, adaptive=keys)
    elif a.case == "storm":
        storm_case(seeds, low=20.0, high=30.0, hours=a.hours or 3.0, adaptive=keys)


if __name__ == "__main__":
    main()
