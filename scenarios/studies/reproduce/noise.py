"""Fig. 6 of the seed paper: Lotka-Volterra identified from data with 1 to 20 % measurement noise.

:func:`run_noise` repeats the training, prediction and control of Table 2
(:mod:`~scenarios.studies.reproduce.table2`) on Lotka-Volterra at each noise level of :data:`NOISE_LEVELS`
(and 0 %, our noise-free reference) and reports the support found, the coefficient and diffusion errors, the
relative prediction error against the noiseless true response and the control error on the true system.
"""

from __future__ import annotations

import numpy as np

from ...errors import ScenarioError
from .before import BEFORE_SEED, BEFORE_SEEDS, attach_before
from .common import (
    PREDICTION_PATHS,
    SETUPS,
    check_noise,
    check_seed,
    check_seeds,
    common_noise_paths,
    control_true_system,
    diffusion_ratio,
    out_folder,
    progress_log,
    resolved_row,
    seed_sequences,
    support_score,
    train,
    window_errors,
)
from .table import ExperimentResult, Row

__all__ = ["NOISE_LEVELS", "run_noise"]

NOISE_LEVELS = (0.0, 1.0, 5.0, 10.0, 15.0, 20.0)  # Fig. 6 (1-20 %) and noise-free as our reference

def _relative_error(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """Mean |pred - true| over paths and time, over the mean |true|, per state."""
    return np.abs(pred - true).mean(axis=(0, 1)) / np.abs(true).mean(axis=(0, 1))


def _noise_rows(setup, results: dict) -> list[Row]:
    """The table's rows from the runs of every noise level (``results``: level -> one dict per seed)."""
    rows = []
    for p, runs in results.items():
        claim_pred = "correct up to 15 % (claimed)" if p <= 15 else "degraded above 15 % (claimed)"
        tag = f"LV {p:g} % noise"
        rows.append(Row.from_samples(f"{tag}: true support found (fraction of seeds)", [r["ok"] for r in runs],
                                     paper=claim_pred if p else None,
                                     definition="1 when the selected drift terms (control terms included) are "
                                                "exactly the true ones"))
        rows.append(Row.from_samples(f"{tag}: false-positive drift terms", [r["fp"] for r in runs], paper=None,
                                     definition="selected terms not in the true drift, over both equations, control terms "
                                                "included"))
        rows.append(Row.from_samples(f"{tag}: false-negative drift terms", [r["fn"] for r in runs], paper=None,
                                     definition="true drift terms not selected"))
        rows.append(Row.from_samples(f"{tag}: worst coefficient error", [r["worst"] for r in runs], paper=None,
                                     definition="largest relative error of the true drift coefficients (missed = 1)"))
        for i, st in enumerate(setup.states):
            rows.append(Row.from_samples(
                f"{tag}: identified Gamma_{i + 1}{i + 1} over the true ({st})", [r["gamma"][i] for r in runs],
                paper=None, definition="identified diffusion at X(0) over sigma_i^2 = 0.04 (1 is exact; the "
                                       "pathwise prediction error grows with its error)"))
            if p:
                rows.append(resolved_row(tag, i, st, [r["resolved"][i] for r in runs]))
            rows.append(Row.from_samples(
                f"{tag}: relative prediction error {st}", [r["pred"][i] for r in runs],
                paper=claim_pred if p else None,
                definition=f"mean |x_identified - x_true| / mean |x_true| over {PREDICTION_PATHS} common-noise "
                           f"paths and {setup.prediction_time:g} s against the noiseless true response"))
            rows.append(Row.from_samples(
                f"{tag}: relative prediction error {st}, first {setup.prediction_time / 10:g} s",
                [r["pred_early"][i] for r in runs], paper=claim_pred if p else None,
                definition="the same over the first tenth of the window (before phase errors accumulate)"))
            rows.append(Row.from_samples(
                f"{tag}: control error {st}", [r["ctrl"][i] for r in runs],
                paper="controlled at every level (claimed)" if p else None,
                definition=f"mean |x_true - r| after {setup.settle_time:g} s of {setup.control_time:g} s of SMPC "
                           f"on the true system, measurements with the same noise"))
    return rows


def run_noise(*, seeds: int = 5, out=None, seed: int = 2026, log=None,
              levels: tuple[float, ...] = NOISE_LEVELS) -> ExperimentResult:
    """Fig. 6: Lotka-Volterra identified from data with 1, 5, 10, 15, 20 % measurement noise (and 0 %).

    For each level and seed: the support found (false positives and negatives), the worst coefficient error,
    the relative prediction error against the noiseless true response and the control error on the true
    system (the controller measures with the same noise). The paper claims correct discovery and prediction up
    to 15 % and correct control at every level.

    Parameters
    ----------
    seeds, out, seed, log
        As :func:`run_table2`; figure ``noise_errors.png``.
    levels : tuple of float
        Noise levels, % of each state's std.
    """
    seeds, seed, log, out = check_seeds(seeds), check_seed(seed), progress_log(log), out_folder(out)
    if not levels:
        raise ScenarioError("levels: expected at least one noise level, got none")
    levels = tuple(check_noise(p, "levels") for p in levels)
    setup = SETUPS["lotka_volterra"]
    system = setup.system()
    results = {}
    for p in levels:
        runs = []
        for ss in seed_sequences(seed, seeds, "noise"):
            tr = train(setup, ss, p)
            g_pred, g_ctrl, g_plant = (np.random.default_rng(s) for s in np.random.SeedSequence(
                ss.entropy, spawn_key=ss.spawn_key + (3,)).spawn(3))
            n_pred = int(round(setup.prediction_time / setup.prediction_dt))
            true_p, id_p = common_noise_paths([system, tr.sde], system.x0, n_steps=n_pred,
                                              dt=setup.prediction_dt, n_paths=PREDICTION_PATHS, rng=g_pred)
            n_ctrl = int(round(setup.control_time / setup.control["dt"]))
            res = control_true_system(setup, tr.sde, x0=true_p[0, -1], reference=np.array(setup.reference),
                                      n_steps=n_ctrl, noise_std=tr.noise_std, ctrl_rng=g_ctrl, plant_rng=g_plant)
            fp, fn, worst = support_score(tr.sde, system)
            ctrl_err, _ = window_errors(res, setup.reference, setup.settle_time)
            early = n_pred // 10 + 1
            runs.append(dict(fp=fp, fn=fn, worst=worst, ok=float(fp == 0 and fn == 0),
                             gamma=diffusion_ratio(tr.sde, system), resolved=tr.sde.diffusion_identified.astype(float),
                             pred=_relative_error(id_p, true_p), ctrl=ctrl_err,
                             pred_early=_relative_error(id_p[:, :early], true_p[:, :early]),
                             paths=(true_p, id_p) if not runs else None, closed_loop=res if not runs else None))
        log(f"  noise {p:g} %: FP {np.mean([r['fp'] for r in runs]):.1f}, FN {np.mean([r['fn'] for r in runs]):.1f}, "
            f"true support on {int(sum(r['ok'] for r in runs))} of {seeds} seeds, relative prediction error "
            f"{np.round(np.mean([r['pred'] for r in runs], axis=0), 4).tolist()}")
        results[p] = runs
    rows = _noise_rows(setup, results)
    figures = []
    if out is not None:
        from .figures import noise_figure

        figures.append(noise_figure(setup, results, out / "noise_errors.png"))
    notes = ["Noise: white Gaussian, std = p % of each state's std over the training ensemble "
             "(masmpc.systems.add_measurement_noise), as in the paper; 0 % is our noise-free reference.",
             "Same training design, prediction and control as table2 (Lotka-Volterra only: the paper's Fig. 6).",
             "The identifier detects white measurement noise and then uses lagged increments with "
             "errors-in-variables corrected statistics (docs/architecture.md).",
             "The identified diffusion under noise is the spectral likelihood of the one-step residuals "
             "(masmpc.kramers_moyal.spectral_diffusion); the rows 'resolved from zero' say whether it exceeds the "
             "smallest value these data resolve (IdentifiedSDE.diffusion_limit)."]
    rows, before = attach_before("noise", rows, comparable=seed == BEFORE_SEED and seeds == BEFORE_SEEDS)
    return ExperimentResult("noise", rows, figures=figures, notes=notes, seeds=seeds, before=before)

