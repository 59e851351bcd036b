"""The clipped-LQG references side by side on the true plant: oracle, full knowledge, design model.

Run ``python bench/bench_reference.py [--draws N] [--skip K] [--zones JSON] [--refit-every S] [--duration S]``
(defaults: 10 draws, the design model 15 % softer in storey stiffness over the upper half, floors 39-76,
``[[39, 76, 0.85, 1.0]]``; the shipped scenario's 180 s). Single-threaded BLAS.

On the shipped ``benchmark76-acrosswind`` (FMUs + master: the true 77-DOF plant, via
:func:`scenarios.run_scenario`) every draw runs the passive TMD and the references of
:class:`scenarios.controllers.kinds.ClippedLQG`:

* ``oracle``: the true model, its load filter fitted to the evaluated run's own load (``load = "evaluation"``);
* ``full_knowledge``: the true model, the filter fitted to the training run's load record (the shipped one);
* ``design_model``: a design model with the ``--zones`` factors (``design_model``), the training load; the TMD
  is the scenario's (tuned on site), the controller runs on the true building;
* with ``--refit-every``: ``oracle_refit``, the oracle re-fitted every that many seconds.

The draws' scenario seeds are the bench stream of ``bench/bench_service.py``
(``numpy.random.SeedSequence(20261224).generate_state(skip + N, uint32)[skip:]``, ``--skip``; no test uses it),
from which the load, training load and sensor streams are spawned. Printed: per draw the RMS roof displacement (``x_76``) of each reference over
the passive TMD's on the same draw, then per reference the paired mean with its 95 % t-interval and the
paired differences between the references.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from bench_controllers import _interval, _rms  # noqa: E402

from scenarios import load as load_scenario  # noqa: E402
from scenarios.controllers import CONTROLLER_KINDS  # noqa: E402
from scenarios.run import run_scenario  # noqa: E402

#: The bench stream of this comparison (no test draws from it).
BENCH_ENTROPY = 20261224
UPPER_HALF_SOFTER = [[39, 76, 0.85, 1.0]]


def draw_seeds(n: int, *, skip: int = 0) -> list[int]:
    """The scenario seeds of ``n`` draws after ``skip``: the bench stream of ``bench_service.py``
    (``SeedSequence(BENCH_ENTROPY).generate_state``), one stream for every controller comparison of the bench."""
    return [int(s) for s in np.random.SeedSequence(BENCH_ENTROPY).generate_state(skip + n, dtype=np.uint32)[skip:]]


def references(zones, refit_every: float | None):
    """The controller kinds of the comparison: passive and the clipped-LQG references, by label."""
    ref = CONTROLLER_KINDS["clipped_lqg"]
    kinds = [CONTROLLER_KINDS["passive"](label="passive"),
             ref(label="oracle", load="evaluation"),
             ref(label="full_knowledge"),
             ref(label="design_model", design_model=zones)]
    if refit_every is not None:
        kinds.append(ref(label="oracle_refit", load="evaluation", refit_every=refit_every))
    return tuple(kinds)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=10)
    ap.add_argument("--skip", type=int, default=0, help="draws of the bench stream to skip")
    ap.add_argument("--zones", default=json.dumps(UPPER_HALF_SOFTER),
                    help="design_model zones as JSON [[first, last, stiffness_factor, mass_factor], ...]")
    ap.add_argument("--refit-every", type=float, default=None, help="s; adds the re-fitted oracle")
    ap.add_argument("--duration", type=float, default=None, help="s of each evaluated run (default the scenario's)")
    a = ap.parse_args()
    base = load_scenario("benchmark76-acrosswind")
    changes = {"controllers": references(json.loads(a.zones), a.refit_every)}
    if a.duration is not None:
        changes["duration"] = a.duration
    labels = [k.label for k in changes["controllers"] if k.label != "passive"]
    print(f"== {base.name}: {base.load.describe()}")
    print(f"   design model zones {a.zones}; refit every {a.refit_every} s; seeds from SeedSequence({BENCH_ENTROPY})")
    ratios: dict[str, list[float]] = {lab: [] for lab in labels}
    with tempfile.TemporaryDirectory() as cache:
        for i, seed in enumerate(draw_seeds(a.draws, skip=a.skip)):
            sc = base.replace(seed=seed, **changes)
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                res = run_scenario(sc, out, write=False, fmu_cache=cache)
                wall = time.perf_counter() - t0
            xp = _rms(res.responses["passive"].displacement[:, 75])
            line = [f"draw {i} (seed {seed}, {wall:.0f} s):"]
            for lab in labels:
                if lab in res.errors or lab not in res.responses:
                    line.append(f"{lab} FAILED ({str(res.errors.get(lab, ''))[:80]})")
                    ratios[lab].append(float("nan"))
                    continue
                ratios[lab].append(_rms(res.responses[lab].displacement[:, 75]) / xp)
                line.append(f"{lab} {ratios[lab][-1]:.3f}")
            if i == 0:
                for lab in labels:
                    info = res.info.get(lab, {})
                    print(f"   {lab}: {info.get('reference')}; {info.get('design_model')}"
                          + (f"; design f1 {info['design_f1_hz']:.4f} Hz" if "design_f1_hz" in info else ""))
            print("   " + " ".join(line), flush=True)
    print(f"   {'reference':<16s} {'x_76 / passive: paired mean +- 95 %':>36s} {'[min, max]':>16s}")
    for lab in labels:
        x = np.asarray(ratios[lab])
        m, h = _interval(x)
        print(f"   {lab:<16s} {m:28.3f} +- {h:5.3f} [{np.min(x):.3f}, {np.max(x):.3f}]")
    print("   paired differences (per draw, then mean +- 95 %):")
    for lab_a, lab_b in (("full_knowledge", "oracle"), ("design_model", "full_knowledge"), ("design_model", "oracle"),
                         *((("oracle_refit", "oracle"),) if a.refit_every is not None else ())):
        d = np.asarray(ratios[lab_a]) - np.asarray(ratios[lab_b])
        m, h = _interval(d)
        print(f"   {lab_a} - {lab_b}: {', '.join(f'{v:+.3f}' for v in d)}; {m:+.3f} +- {h:.3f}")


if __name__ == "__main__":
    main()
