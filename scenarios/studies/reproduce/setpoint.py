"""Fig. 7a of the seed paper: the SMPC on the identified Lotka-Volterra SDE tracks a gradually moving set point.

:func:`run_setpoint` identifies the SDE of each seed as Table 2 does and controls the true system from
X(0) = [60, 50] on the schedule :func:`setpoint_schedule` (10 equal steps to [100, 20], each held 3 s),
reporting the tracking error, the relative tracking error and the error after the last step.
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
from .table import ExperimentResult, Row

__all__ = ["SETPOINT_END", "SETPOINT_START", "run_setpoint", "setpoint_schedule"]

SETPOINT_START, SETPOINT_END = (60.0, 50.0), (100.0, 20.0)
SETPOINT_PARTS, SETPOINT_HOLD, SETPOINT_TIME = 10, 3.0, 60.0
SETPOINT_FINAL = 45.0  # s, start of the window of the error after the last set-point step


def setpoint_schedule(t: float) -> np.ndarray:
    """The gradually changing set point: d = 10 equal steps from [60, 50] to [100, 20], each held 3 s.

    ``r(t) = r0 + min(floor(t / 3) + 1, 10) / 10 (r_d - r0)``: the first partition is already a step towards
    [100, 20]; from t = 27 s on the set point is [100, 20]. Returns shape (2,).
    """
    k = min(int(math.floor(t / SETPOINT_HOLD + 1e-9)) + 1, SETPOINT_PARTS)
    a, b = np.array(SETPOINT_START), np.array(SETPOINT_END)
    return a + k / SETPOINT_PARTS * (b - a)


def run_setpoint(*, seeds: int = 5, out=None, seed: int = 2026, log=None,
                 noise_percent: float = NOISE_PERCENT) -> ExperimentResult:
    """Fig. 7a: the SMPC on the identified Lotka-Volterra SDE tracks a set point moving gradually from
    [60, 50] to [100, 20] (:func:`setpoint_schedule`), on the true system from X(0) = [60, 50]."""
    seeds, seed, log, out = check_seeds(seeds), check_seed(seed), progress_log(log), out_folder(out)
    check_noise(noise_percent, "noise_percent")
    setup = SETUPS["lotka_volterra"]
    n = int(round(SETPOINT_TIME / setup.control["dt"]))
    runs = []
    for ss in seed_sequences(seed, seeds, "setpoint"):
        tr = train(setup, ss, noise_percent)
        g_ctrl, g_plant = (np.random.default_rng(s) for s in
                           np.random.SeedSequence(ss.entropy, spawn_key=ss.spawn_key + (4,)).spawn(2))
        res = control_true_system(setup, tr.sde, x0=np.array(SETPOINT_START), reference=setpoint_schedule,
                                  n_steps=n, noise_std=tr.noise_std, ctrl_rng=g_ctrl, plant_rng=g_plant)
        if res.error is None:
            dev = np.abs(res.x[1:] - res.reference)  # state after each interval against the set point it had
            track = dev.mean(axis=0)
            final, _ = window_errors(res, SETPOINT_END, SETPOINT_FINAL)
            rel = (dev / np.abs(res.reference)).mean(axis=0)
        else:
            track = final = rel = np.full(2, np.nan)
        runs.append(dict(track=track, final=final, rel=rel, closed_loop=res))
        log(f"  setpoint: tracking error {np.round(track, 3).tolist()}" + (f" ({res.error})" if res.error else ""))
    rows = []
    for i, st in enumerate(setup.states):
        rows.append(Row.from_samples(f"{st}: tracking error", [r["track"][i] for r in runs],
                                     paper="tracks without difficulty (Fig. 7a, no number)",
                                     definition=f"mean over {SETPOINT_TIME:g} s of |x_true(t_k+1) - r(t_k)|"))
        rows.append(Row.from_samples(f"{st}: relative tracking error", [r["rel"][i] for r in runs], paper=None,
                                     definition="mean of |x_true - r| / |r| over the run (the caption's 'absolute "
                                                "relative error')"))
        rows.append(Row.from_samples(f"{st}: error after the last set-point step", [r["final"][i] for r in runs],
                                     paper=None, definition=f"mean |x_true - [100, 20]| from "
                                                            f"{SETPOINT_FINAL:g} s to {SETPOINT_TIME:g} s (the "
                                                            f"last step is at {(SETPOINT_PARTS - 1) * SETPOINT_HOLD:g} s)"))
    figures = []
    if out is not None:
        from .figures import closed_loop_figure

        figures.append(closed_loop_figure(setup, {"set-point change": runs[0]["closed_loop"]},
                                          out / "setpoint_response.png", title="Set-point change (seed 0)"))
    notes = [f"Schedule (the paper: 'd partitions of gradually increasing set points between [60, 50] and "
             f"[100, 20]', d not given): d = {SETPOINT_PARTS} equal steps, each held {SETPOINT_HOLD:g} s; "
             f"{SETPOINT_TIME:g} s in all, control every 0.1 s, Table 1 weights, X(0) = [60, 50].",
             f"Identified as in table2 ({noise_percent:g} % measurement noise, also on the controller's "
             "measurements).",
             "The intermediate set points are not equilibria of Lotka-Volterra: the prey is steady only at "
             "predator = a/b = 20 and decays at b (x2 - 20) = up to 0.75 /s while the predator is held above "
             "it, and the control acts on the predator only. No controller can hold the prey on this schedule; "
             "the tracking error of the prey measures that, not the identification (figure)."]
    return ExperimentResult("setpoint", rows, figures=figures, notes=notes, seeds=seeds)
