"""The model-agnostic ``lq`` through the MR damper against the MR damper's references, on paired draws.

Run ``python bench/bench_mr_controllers.py [--draws N] [--skip K] [--scenario PATH] [--commissioning S]``
(defaults: 10 draws after skipping 160 of the bench stream, the draws the commissioning was tuned on; ``--skip 175``
gives the validation's; ``docs/benchmark76-mr.toml`` with an hour of service training, 120 s of commissioning at
the damping bounds and an ``lq`` row). Single-threaded BLAS.

Every draw runs, through :func:`scenarios.run_scenario` (plant FMU + MR damper FMU + master), the tuned law
(``passive``: the tuned damping through the clipped-optimal law), passive-off (0 V), passive-on (full voltage),
the full-knowledge ``clipped_lqg`` and ``lq`` (its known input the damper's measured force, ``[damper]
identified = true``, in the range the commissioning measured). Printed: per draw
the RMS roof displacement (``x_76``) of each over the tuned law's on the same draw, then the paired means with
their 95 % t-intervals and the draws on which ``lq`` is worse than the tuned law.

The draws' scenario seeds are the bench stream of ``bench/bench_service.py``
(``numpy.random.SeedSequence(20261224).generate_state(skip + N, uint32)[skip:]``; no test uses it).
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import re  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from bench_controllers import _interval, _rms  # noqa: E402
from bench_reference import draw_seeds  # noqa: E402

from scenarios import load as load_scenario  # noqa: E402
from scenarios.controllers import CONTROLLER_KINDS  # noqa: E402
from scenarios.run import run_scenario  # noqa: E402
from scenarios.training_spec import TrainingSpec  # noqa: E402

ROOF = 75
DEFAULT = Path(__file__).resolve().parents[1] / "docs" / "benchmark76-mr.toml"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=10)
    ap.add_argument("--skip", type=int, default=160, help="draws of the bench stream to skip")
    ap.add_argument("--scenario", default=str(DEFAULT))
    ap.add_argument("--commissioning", type=float, default=120.0,
                    help="s of commissioning at the damping bounds before the training")
    a = ap.parse_args()
    base = load_scenario(a.scenario)
    keep = [k for k in base.controllers if k.label in ("passive", "clipped_lqg", "passive_off", "passive_on")]
    kinds = (*keep, CONTROLLER_KINDS["lq"](label="lq"))
    training = TrainingSpec(source="service", duration=3600.0, dither=0.3, probe_hold=0.5,
                            commissioning=a.commissioning)
    labels = [k.label for k in kinds if k.label != "passive"]
    ratios: dict[str, list[float]] = {lab: [] for lab in labels}
    what = f", {a.commissioning:g} s of commissioning" if a.commissioning else ""
    print(f"== {base.name} with lq (an hour of service, dither 0.3{what}): draws {a.skip}..{a.skip + a.draws - 1}")
    with tempfile.TemporaryDirectory() as cache:
        for i, seed in enumerate(draw_seeds(a.draws, skip=a.skip)):
            sc = base.replace(seed=seed, controllers=kinds, training=training,
                              damper=dataclasses.replace(base.damper, identified=True))
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                res = run_scenario(sc, out, write=False, fmu_cache=cache)
                wall = time.perf_counter() - t0
            xp = _rms(res.responses["passive"].displacement[:, ROOF])
            cells = []
            for lab in labels:
                if lab in res.errors or lab not in res.responses:
                    ratios[lab].append(float("nan"))
                    cells.append(f"{lab} FAILED")
                    continue
                ratios[lab].append(_rms(res.responses[lab].displacement[:, ROOF]) / xp)
                cells.append(f"{lab} {ratios[lab][-1]:.3f}")
            reason = str(res.info.get("lq", {}).get("gate", ""))
            hit = re.search(r"predicted ratio to passive over \d+ half-models ([0-9.]+)", reason)
            gate = f"predicted {hit.group(1)}" if hit else "refused"
            print(f"   draw {a.skip + i} (seed {seed}, {wall:.0f} s): " + "; ".join(cells) + f" [lq gate: {gate}]",
                  flush=True)
    print(f"   {'controller':<12s} {'x_76 / tuned law: paired mean +- 95 %':>40s} {'[min, max]':>16s} worse")
    for lab in labels:
        x = np.asarray(ratios[lab])
        m, h = _interval(x)
        print(f"   {lab:<12s} {m:30.3f} +- {h:5.3f} [{np.nanmin(x):.3f}, {np.nanmax(x):.3f}] {int(np.sum(x > 1.0)):3d}")
    for ref in ("passive_on", "passive_off", "clipped_lqg"):
        d = np.asarray(ratios["lq"]) - np.asarray(ratios[ref])
        m, h = _interval(d)
        print(f"   lq - {ref}: {', '.join(f'{v:+.3f}' for v in d)}; {m:+.3f} +- {h:.3f}")


if __name__ == "__main__":
    main()
