"""Benchmark of ``masmpc sweep`` (issue 10): a sweep of 8 cases of a 60 s scenario on Dask.

Prints, in one process:

1. the baseline: the 8 cases one by one through :func:`scenarios.run_scenario` (FMUs from a cache exported
   first, as the sweep's workers use them), total and per case;
2. the one-off costs of a LocalCluster: start-up and the workers' first imports;
3. the sweep on a warm LocalCluster of 1 worker and of 2 workers: wall time, the speed-up 1 -> 2 workers
   (aim: >= 1.7x on 2 cores) and the overhead per case against the baseline (aim: < 5 %);
4. with ``--paired``: the paired J1 / J3 differences against the passive TMD over ``--seeds`` draws for
   every controller of every shipped scenario (``--paired-duration`` s per run).

BLAS runs single-threaded here (set before numpy is imported), as in Dask's workers, so baseline and
workers do the same arithmetic. The machine's load average is printed: on a shared machine the speed-up
measures the cores this process got, not the engine.

Usage::

    python bench/bench_sweep.py                        # benchmark76-wind, 60 s, 8 cases
    python bench/bench_sweep.py --controllers passive,groundhook --duration 60
    python bench/bench_sweep.py --paired --seeds 5 --paired-duration 60 --skip-timing --out paired/
                                                       # resumable: the same command runs what is missing
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402


def _scenario(name: str, duration: float, controllers: str | None):
    from scenarios import load
    from scenarios.scenario import parse_table

    sc = load(name)
    table = dict(sc.table)
    if controllers:
        keep = controllers.split(",")
        table["controllers"] = [c for c in table["controllers"] if c.get("label", c["kind"]) in keep]
        sc = parse_table(table, path=sc.path)
    return sc.with_keys({"simulation.duration": duration, "simulation.skip": min(sc.skip, 0.5 * duration)})


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def timing(args) -> None:
    from distributed import Client, LocalCluster

    from scenarios import run_scenario
    from scenarios.sweeps import sweep
    from scenarios.sweeps.cases import case_seed
    from scenarios.sweeps.engine import prepare_fmus

    sc = _scenario(args.scenario, args.duration, args.controllers)
    n = args.cases
    print(f"scenario {sc.name}: {sc.duration:g} s runs, controllers {', '.join(sc.labels)}; {n} cases "
          f"(draws of one grid point); load average {_load()}")
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        cache = Path(tmp) / "fmu"
        err = prepare_fmus(sc.table, None if sc.path is None else str(sc.path), (), str(cache))
        assert err is None, err
        t0 = time.perf_counter()
        per = []
        for i in range(n):
            t = time.perf_counter()
            run_scenario(sc.with_keys({"seed": case_seed(sc.seed, i)}), Path(tmp) / "direct", write=False,
                         fmu_cache=cache)
            per.append(time.perf_counter() - t)
        base = time.perf_counter() - t0
        print(f"baseline run_scenario one by one: {base:.1f} s, {base / n:.2f} s per case "
              f"(min {min(per):.2f}, max {max(per):.2f}); load average {_load()}")
        walls = {}
        for k in (1, 2):
            t = time.perf_counter()
            with LocalCluster(n_workers=k, threads_per_worker=1, processes=True, dashboard_address=":0") as cl, \
                    Client(cl) as client:
                t_up = time.perf_counter() - t
                t = time.perf_counter()
                client.run(lambda: __import__("scenarios.sweeps.cases"))
                t_imp = time.perf_counter() - t
                t = time.perf_counter()
                res = sweep(sc, None, seeds=n, client=client, out=Path(tmp) / f"sweep{k}", fmu_dir=cache,
                            figures=False)
                walls[k] = time.perf_counter() - t
            assert res.ok, (res.failed, res.lost)
            over = (walls[k] - base) / n if k == 1 else None
            print(f"sweep, {k} worker(s): {walls[k]:.1f} s ({n / walls[k] * 60:.1f} cases/min); cluster start-up "
                  f"{t_up:.1f} s, first imports {t_imp:.1f} s (one-off); load average {_load()}")
            if over is not None:
                print(f"  overhead per case against run_scenario: {over:+.2f} s ({100 * over / (base / n):+.1f} %)")
                on_worker = sum({r["case"]: r["case_wall_time"] for r in res.rows()}.values())
                engine = (walls[k] - on_worker) / n
                print(f"  of which the engine (sweep wall time - the cases' time on the worker): {engine:+.3f} s per "
                      f"case ({100 * engine / (on_worker / n):+.1f} % of a case); a case on the worker "
                      f"{on_worker / n:.2f} s against {base / n:.2f} s here")
        print(f"speed-up 1 -> 2 workers: {walls[1] / walls[2]:.2f}x (aim >= 1.7x on 2 free cores)")


def paired(args) -> None:
    from scenarios import shipped
    from scenarios.sweeps import sweep

    print(f"paired differences against the passive TMD, {args.seeds} draws, {args.paired_duration:g} s runs "
          f"(mean difference and 95 % t interval; negative = better than the passive TMD)")
    names = args.scenarios.split(",") if args.scenarios else shipped()
    for name in names:
        sc = _scenario(name, args.paired_duration, None)
        out = Path(args.out) / name if args.out else None
        t = time.perf_counter()
        res = sweep(sc, None, seeds=args.seeds, out=out, workers=args.workers, figures=out is not None)
        print(f"\n{name} ({time.perf_counter() - t:.0f} s, {len(res.failed)} failed cases)")
        fallbacks: dict[str, int] = {}
        for r in res.rows():
            if r["fallback"] is not None:
                fallbacks[r["controller"]] = fallbacks.get(r["controller"], 0) + 1
        for r in res.paired.to_pylist():
            if r["metric"] in ("J1", "J3") and r["controller"] != "uncontrolled":
                ci = "-" if r["ci_low"] is None else f"[{r['ci_low']:+.4f}, {r['ci_high']:+.4f}]"
                fb = fallbacks.get(r["controller"], 0)
                note = f"; quality gate: passive TMD deployed in {fb} of {res.n_seeds} draws" if fb else ""
                print(f"  {r['controller']:<12s} {r['metric']}  {r['mean_difference']:+.4f}  {ci}  n={r['n']}  "
                      f"(passive {r['mean_reference']:.4f}{note})")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="benchmark76-wind")
    p.add_argument("--duration", type=float, default=60.0, help="s per run (default 60)")
    p.add_argument("--cases", type=int, default=8)
    p.add_argument("--controllers", help="comma-separated labels to keep (default all of the scenario)")
    p.add_argument("--skip-timing", action="store_true")
    p.add_argument("--paired", action="store_true", help="paired differences on every shipped scenario")
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--paired-duration", type=float, default=60.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--scenarios", help="comma-separated scenarios for --paired (default every shipped one)")
    p.add_argument("--out", help="keep the paired sweeps' folders here (resumable)")
    args = p.parse_args()
    if not args.skip_timing:
        timing(args)
    if args.paired:
        paired(args)


if __name__ == "__main__":
    main()
