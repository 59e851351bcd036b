"""Fig. 7b of the seed paper: Lotka-Volterra controlled to [100, 20] with a dead time of 0.5 s.

:func:`run_deadtime` identifies the SDE of each seed as Table 2 does and controls the true system from
X(0) = [60, 50] (the set-point study's start, :data:`~scenarios.studies.reproduce.setpoint.SETPOINT_START`)
with the commands acting 0.5 s (5 control intervals) late, beside the same seeds without dead time; the
SMPC knows the dead time (``masmpc.SMPC(delay=...)``). Rows: control error, settling time, failed solves.
"""

from __future__ import annotations

import math

import numpy as np

from .common import (
    NOISE_PERCENT,
    SETUPS,
    check_noise,
    check_seed,
    check_seeds,
    control_true_system,
    out_folder,
    progress_log,
    seed_sequences,
    train,
    window_errors,
)
from .setpoint import SETPOINT_START
from .table import ExperimentResult, Row

__all__ = ["DEADTIME", "run_deadtime"]

DEADTIME = 0.5  # s, the paper's dead time
DEADTIME_TIME, DEADTIME_SETTLE = 40.0, 20.0



def _settling_time(res, reference, band: float = 0.05) -> float:
    """First control instant after which every state stays within ``band`` |r| of the reference, s (the run's
    length when it never settles)."""
    r = np.asarray(reference, dtype=float)
    inside = np.all(np.abs(res.x - r) <= band * np.abs(r), axis=1)
    outside = np.flatnonzero(~inside)
    if outside.size == 0:
        return 0.0
    last = int(outside[-1])
    return float(res.t[last + 1]) if last + 1 < res.t.size else float(res.t[-1])


def run_deadtime(*, seeds: int = 5, out=None, seed: int = 2026, log=None,
                 noise_percent: float = NOISE_PERCENT) -> ExperimentResult:
    """Fig. 7b: Lotka-Volterra controlled to [100, 20] with a dead time of 0.5 s (5 control intervals) between
    command and action, beside the same seeds without dead time."""
    seeds, seed, log, out = check_seeds(seeds), check_seed(seed), progress_log(log), out_folder(out)
    check_noise(noise_percent, "noise_percent")
    setup = SETUPS["lotka_volterra"]
    delay = int(round(DEADTIME / setup.control["dt"]))
    n = int(round(DEADTIME_TIME / setup.control["dt"]))
    runs = {0: [], delay: []}
    for ss in seed_sequences(seed, seeds, "deadtime"):
        tr = train(setup, ss, noise_percent)
        for d in (0, delay):
            g_ctrl, g_plant = (np.random.default_rng(s) for s in
                               np.random.SeedSequence(ss.entropy, spawn_key=ss.spawn_key + (5,)).spawn(2))
            res = control_true_system(setup, tr.sde, x0=np.array(SETPOINT_START),
                                      reference=np.array(setup.reference), n_steps=n, noise_std=tr.noise_std,
                                      ctrl_rng=g_ctrl, plant_rng=g_plant, delay=d)
            err, _ = window_errors(res, setup.reference, DEADTIME_SETTLE)
            settle = _settling_time(res, setup.reference) if res.error is None else math.nan
            runs[d].append(dict(err=err, settle=settle, failed=float(np.sum(~res.success)), closed_loop=res))
        log(f"  deadtime: error {np.round(runs[delay][-1]['err'], 3).tolist()} with {DEADTIME:g} s, "
            f"{np.round(runs[0][-1]['err'], 3).tolist()} without")
    rows = []
    for d, label in ((delay, f"dead time {DEADTIME:g} s"), (0, "no dead time")):
        for i, st in enumerate(setup.states):
            rows.append(Row.from_samples(
                f"{label}: {st} control error", [r["err"][i] for r in runs[d]],
                paper="reaches the reference after initial convergence issues (Fig. 7b, no number)" if d else None,
                definition=f"mean |x_true - r| from {DEADTIME_SETTLE:g} s to {DEADTIME_TIME:g} s, r = [100, 20], "
                           "X(0) = [60, 50]"))
        rows.append(Row.from_samples(f"{label}: settling time (s)", [r["settle"] for r in runs[d]], paper=None,
                                     definition="time after which both states stay within 5 % of the reference "
                                                f"(the run's {DEADTIME_TIME:g} s if never)"))
        rows.append(Row.from_samples(f"{label}: unsuccessful solves", [r["failed"] for r in runs[d]], paper=None,
                                     definition=f"control instants (of {n}) whose optimiser did not converge"))
    figures = []
    if out is not None:
        from .figures import closed_loop_figure

        figures.append(closed_loop_figure(setup, {f"dead time {DEADTIME:g} s": runs[delay][0]["closed_loop"],
                                                  "no dead time": runs[0][0]["closed_loop"]},
                                          out / "deadtime_response.png", title="Dead time (seed 0)"))
    notes = [f"Dead time {DEADTIME:g} s = {delay} control intervals of 0.1 s; the SMPC knows it "
             "(masmpc.SMPC(delay=...): the commands in flight are rolled out first) and run_closed_loop applies "
             "each command that much later. Horizon 10 (Table 1), so only 5 decisions act within it.",
             "Both runs of a seed use the same model, plant noise and controller increments."]
    return ExperimentResult("deadtime", rows, figures=figures, notes=notes, seeds=seeds)

