"""The identifier at the paper's measurement noise, over draws of the paper's data design (issue 23).

Per draw of ``scenarios.studies.reproduce.common.train``'s design (200 paths of 1 s at 1 kHz from Table 1's
initial state under the random control probe, white noise of ``--noise`` % of each state's std): the drift
support (false and missed terms, control terms counted), the worst relative coefficient error against the truth
and against least squares on the true support fitted to the same draw's NOISE-FREE states (the
maximum-likelihood estimate of the clean data: what the design itself allows, so the part of the error the noise
adds), the identified Gamma_ii over the true with ``IdentifiedSDE.diffusion_identified`` and the resolvable limit,
and the wall time. Root seeds: 7001 was used to develop the noise-aware rows (tuning); the acceptance test uses
31337; any other root is fresh.

Run ``python bench/bench_identify_noise.py [--root 31337] [--draws 12] [--noise 5] [--systems lotka_volterra,lorenz]``.
Single-threaded BLAS.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402

import numpy as np  # noqa: E402

from scenarios.studies.reproduce.common import SETUPS, score_identification, seed_sequences  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", type=int, default=31337)
    ap.add_argument("--draws", type=int, default=12)
    ap.add_argument("--noise", type=float, default=5.0)
    ap.add_argument("--systems", default="lotka_volterra,lorenz")
    a = ap.parse_args()
    if a.draws < 1:
        ap.error(f"--draws: expected at least 1, got {a.draws}")
    for key in a.systems.split(","):
        setup = SETUPS[key]
        print(f"== {setup.label} at {a.noise:g} % noise, root {a.root}, {a.draws} draws")
        rows = []
        for d, ss in enumerate(seed_sequences(a.root, a.draws)):
            r = score_identification(setup, ss, a.noise)
            rows.append(r)
            lim = "-" if r.limit is None else np.array2string(r.limit, precision=4)
            worst_name = max(r.errors, key=r.errors.get)
            rest = max((v for k, v in r.errors.items() if k != worst_name), default=0.0)
            print(f"  draw {d:2d}: lag {r.lag}, FP {r.fp} FN {r.fn}, worst coefficient error {100 * r.worst:5.1f} % "
                  f"({worst_name}; the others within {100 * rest:.1f} %; clean least squares {100 * r.design:4.1f} %, "
                  f"ours against it {100 * r.vs_clean:4.1f} %), Gamma/true {np.round(r.gamma, 3).tolist()} resolved "
                  f"{r.resolved.tolist()} limit/true {lim}, {r.seconds:.1f} s", flush=True)
        ok = sum(r.fp == 0 and r.fn == 0 for r in rows)
        g = np.array([r.gamma for r in rows])
        vs = np.array([r.vs_clean for r in rows])
        sd = vs.std(ddof=1) if vs.size > 1 else 0.0
        print(f"  true support on {ok} of {a.draws}; worst error median {100 * np.median([r.worst for r in rows]):.1f} % "
              f"(clean least squares {100 * np.median([r.design for r in rows]):.1f} %); ours against clean least "
              f"squares {100 * vs.mean():.1f} +- {100 * sd:.1f} % (max {100 * vs.max():.1f} %); "
              f"Gamma/true in [{g.min():.3f}, {g.max():.3f}]; median time {np.median([r.seconds for r in rows]):.1f} s")


if __name__ == "__main__":
    main()
