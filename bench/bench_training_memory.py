"""Memory and wall time of a long training run (issue 20): the shipped across-wind scenario's training of
``--hours`` of service, through the FMU and the master, in a fresh process per length.

Run ``python bench/bench_training_memory.py [--hours 0.1667,1,6]``. For each length a child process runs stages
1-4 of :func:`scenarios.run_scenario` (the building, the plant FMUs into a temporary cache, the load, the
training run and the predictor's identification and gate) and prints its peak resident memory
(``ru_maxrss``), the training stage's wall time and the real-time factor. The difference between two lengths is
what the training record costs: the load is streamed by segments and the predictor's record is folded into
VARX statistics of a fixed size (:mod:`scenarios.training_record`), so it should not grow with the length.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

_CHILD = r"""
import json, resource, sys, tempfile, time, dataclasses
from scenarios import load as load_scenario
from scenarios.assembly import assemble
from scenarios.fmu_cache import FMURequest, export_fmus
from scenarios.run_master import draw_scenario_load
from scenarios.training_stage import train_models

hours = float(sys.argv[1])
base = load_scenario("benchmark76-acrosswind")
keep = tuple(k for k in base.controllers if k.name == "lq")
sc = base.replace(controllers=keep, training=dataclasses.replace(base.training, duration=3600.0 * hours))
with tempfile.TemporaryDirectory() as d:
    a = assemble(sc)
    plant = export_fmus(FMURequest(a, cache=d))
    loaded = draw_scenario_load(plant)
    t0 = time.perf_counter()
    trained = train_models(loaded)
    wall = time.perf_counter() - t0
pm = trained.models["predictor"]
print(json.dumps({"hours": hours, "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "training_s": wall, "simulated_s": a.warmup + sc.training.duration,
                  "gate": pm.reason[:60]}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", default="0.1667,1,6")
    a = ap.parse_args()
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    for h in a.hours.split(","):
        out = subprocess.run([sys.executable, "-c", _CHILD, h], capture_output=True, text=True, env=env, check=False)
        if out.returncode:
            print(f"{h} h: FAILED\n{out.stderr[-2000:]}")
            continue
        r = json.loads(out.stdout.strip().splitlines()[-1])
        print(f"{r['hours']:g} h of training: peak RSS {r['peak_rss_mb']:.0f} MB, training stage {r['training_s']:.1f} s "
              f"for {r['simulated_s']:.0f} s simulated (real-time factor {r['simulated_s'] / r['training_s']:.0f}); "
              f"gate: {r['gate']}", flush=True)


if __name__ == "__main__":
    main()
