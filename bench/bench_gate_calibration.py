"""The quality gate's calibration (issue 20): its predicted ratio against the achieved one, false refusals, false
passes.

Run ``python bench/bench_gate_calibration.py [--seeds 20] [--duration 900] [--training service:3600:0.5]``.

On the shipped ``benchmark76-acrosswind`` (FMUs + master, the true plant), for every seed of the bench stream
(:func:`bench_service.bench_seeds`: no test or tuning uses it) the scenario's training is run with the gate's
threshold at 0 (``training.gate = 0``), so the best design is deployed whenever it is predicted to beat passive
at all, and its evaluated run (``--duration`` s after the warm-up: longer than the scenario's 180 s so that the
achieved ratio is precise to about 1 %) gives the achieved RMS ratio of the roof displacement to the passive
TMD's on the same draw. Printed: per draw the gate's predicted ratio (the cross-fitted mean of the deployed
design) and the achieved one; the mean and spread of achieved minus predicted, their correlation; and at the
shipped threshold ``1 - gate`` (gate 0.01): the false refusals (refused, would have won: achieved < 1) and the
false passes (passed, lost: achieved > 1).
"""

from __future__ import annotations

import os
import sys

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import tempfile  # noqa: E402

import numpy as np  # noqa: E402
from bench_service import _config, _rms, bench_seeds, gate_score, interval  # noqa: E402

from scenarios import load as load_scenario  # noqa: E402
from scenarios.run import run_scenario  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--skip", type=int, default=100, help="seeds of the bench stream to skip (default: after "
                                                          "the comparison benches' first 100)")
    ap.add_argument("--duration", type=float, default=900.0)
    ap.add_argument("--training", default=None, help="source:duration[:dither][@speed] (default: the scenario's)")
    ap.add_argument("--threshold", type=float, default=0.01, help="the gate value judged (shipped 0.01)")
    a = ap.parse_args()
    base = load_scenario("benchmark76-acrosswind")
    tr = dataclasses.replace(base.training, **(_config(a.training) if a.training else {}), gate=0.0)
    keep = tuple(k for k in base.controllers if k.name in ("passive", "lq"))
    print(f"training: {tr}\nevaluated runs: {a.duration:g} s")
    rows = []
    for seed in bench_seeds(a.seeds, skip=a.skip):
        sc = base.replace(seed=seed, controllers=keep, training=tr, duration=a.duration)
        with tempfile.TemporaryDirectory() as out:
            res = run_scenario(sc, out, write=False)
        xp = _rms(res.runs["passive"].responses.displacement[:, 75])
        achieved = _rms(res.runs["lq"].responses.displacement[:, 75]) / xp
        score = gate_score(res.models["predictor"])
        rows.append((score, achieved))
        print(f"   seed {seed:>10d}: predicted {'refused' if score is None else f'{score:.3f}'}  achieved "
              f"{achieved:.3f}", flush=True)
    ok = [(s, x) for s, x in rows if s is not None]
    diff = [x - s for s, x in ok]
    m, h = interval(diff)
    r = float(np.corrcoef([s for s, _ in ok], [x for _, x in ok])[0, 1]) if len(ok) > 2 else float("nan")
    cut = 1.0 - a.threshold
    passed = [(s, x) for s, x in ok if s < cut]
    refused = [(s, x) for s, x in rows if s is None or s >= cut]
    print(f"achieved - predicted: mean {m:+.3f} +- {h:.3f} (95 %), sd {np.std(diff, ddof=1):.3f}, range "
          f"[{min(diff):+.3f}, {max(diff):+.3f}]; correlation {r:.2f} over {len(ok)} deployed draws")
    print(f"at the threshold {cut:g}: passed {len(passed)}, refused {len(refused)}; false passes (achieved > 1) "
          f"{sum(x > 1.0 for _, x in passed)}; false refusals (achieved < 1) {sum(x < 1.0 for _, x in refused)}")


if __name__ == "__main__":
    main()
