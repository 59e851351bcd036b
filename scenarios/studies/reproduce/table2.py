"""Table 2 of the seed paper: absolute mean error of prediction and control, MASMPC beside an LSTM-MPC.

:func:`run_table2` identifies the SDE of each seed (:func:`~scenarios.studies.reproduce.common.train`),
predicts Lotka-Volterra and Lorenz uncontrolled against the true system under common noise, controls the
true system with the SMPC on the identified SDE, and runs the paper's LSTM baseline (``masmpc.lstm``: trained
on the same noisy ensemble, its recursive prediction against the same true paths, its MPC on the true system)
on the first ``lstm_seeds`` seeds when PyTorch is installed (:func:`lstm_unavailable` says why not). Rows:
our mean ± std beside the paper's :data:`PAPER_TABLE2`, with the definition of each figure.
"""

from __future__ import annotations

import math

import numpy as np

from masmpc import run_closed_loop

from ...errors import ScenarioError
from .before import BEFORE_SEED, BEFORE_SEEDS, attach_before
from .common import (
    NOISE_PERCENT,
    PREDICTION_PATHS,
    SETUPS,
    TRAIN_DT,
    SystemSetup,
    Training,
    check_noise,
    check_seed,
    check_seeds,
    common_noise_paths,
    control_true_system,
    diffusion_limit_ratio,
    diffusion_ratio,
    ensemble_error,
    out_folder,
    pathwise_error,
    progress_log,
    resolved_row,
    seed_sequences,
    support_score,
    train,
    window_errors,
)
from .table import ExperimentResult, Row

__all__ = ["LSTM_EPOCHS", "LSTM_MISSING", "PAPER_TABLE2", "lstm_unavailable", "run_table2"]

LSTM_MISSING = "the LSTM baseline needs PyTorch: pip install -e '.[lstm]'"
#: Default LSTM epochs: fewer than the paper's 1000, to keep ``masmpc reproduce all`` short (the run times are
#: in docs/decisions.md); ``--lstm-epochs 1000`` trains as the paper does.
LSTM_EPOCHS = 200

#: Table 2 of the paper (absolute mean error): (system, state) -> (MASMPC prediction, MASMPC control,
#: LSTM prediction, LSTM control).
PAPER_TABLE2: dict[tuple[str, str], tuple[float, float, float, float]] = {
    ("lotka_volterra", "prey"): (0.0964, 0.0011, 0.7066, 0.5489),
    ("lotka_volterra", "predator"): (0.0894, 0.0201, 1.1384, 1.2728),
    ("lorenz", "X"): (8.4222, 0.0219, 154.6601, 11.6147),
    ("lorenz", "Y"): (5.6693, 0.0164, 290.3337, 14.6616),
    ("lorenz", "Z"): (0.0181, 0.0102, 0.098881, 0.7981),
}


# --------------------------------------------------------------------------- the LSTM baseline (optional)


def lstm_unavailable() -> str | None:
    """Why the LSTM column cannot be computed (missing PyTorch or module), or None when it can."""
    try:
        import torch  # noqa: F401
    except ImportError:
        return LSTM_MISSING
    try:
        from masmpc import lstm  # noqa: F401
    except ImportError as exc:
        return f"masmpc.lstm is not available ({exc})"
    return None


def _lstm_part(setup: SystemSetup, tr: Training, true_paths: np.ndarray, *, epochs: int, ss, log,
               control_time: float) -> dict:
    """The paper's LSTM baseline on one seed: trained on the same (noisy) ensemble, its recursive prediction
    against the same true paths, and the LSTM-MPC on the true system from the same state.

    The LSTM's model step is ``setup.lstm_stride`` training samples, a multiple ``r`` of the prediction step:
    its first window is the first ``window`` samples (every ``r``-th) of each true path and its prediction is
    compared with the true paths from there on, at its own step.
    """
    from masmpc import lstm

    g_train, g_plant = (np.random.default_rng(s) for s in
                        np.random.SeedSequence(ss.entropy, spawn_key=ss.spawn_key + (7,)).spawn(2))
    stride = setup.lstm_stride
    r = int(round(stride * TRAIN_DT / setup.prediction_dt))
    model = lstm.train_lstm(tr.x, TRAIN_DT, u=tr.u, epochs=int(epochs), stride=stride, rng=g_train)
    w, P = model.window, true_paths.shape[0]
    coarse = true_paths[:, ::r]
    h = coarse.shape[1] - w
    with np.errstate(over="ignore", invalid="ignore"):
        pred = model.predict(coarse[:, :w], np.zeros((P, w - 1, 1)), np.zeros((P, h, 1)))
    truth = coarse[:, w:]
    n_end = (coarse.shape[1] - 1) * r  # the last true sample on the LSTM's grid
    kw = {k: v for k, v in setup.control.items() if k != "n_paths"}
    mpc = lstm.LSTMMPC(model, **kw)
    ctrl = lstm.LSTMController(mpc, history=(coarse[0, -w:-1], np.zeros((w - 1, 1))))
    n_ctrl = int(round(control_time / model.dt))
    res = run_closed_loop(setup.system(), ctrl, x0=true_paths[0, n_end], n_steps=n_ctrl,
                          reference=np.array(setup.reference), substeps=stride, measurement_noise=tr.noise_std,
                          rng=g_plant)
    settle = min(setup.settle_time, 0.5 * control_time)
    ctrl_err, ctrl_off = window_errors(res, setup.reference, settle)
    val = float(np.mean(model.validation_error / model.persistence_error))
    log(f"    LSTM: trained in {model.train_time:.1f} s ({epochs} epochs, stride {stride}), one-step validation "
        f"error {np.round(model.validation_error, 5).tolist()} (persistence "
        f"{np.round(model.persistence_error, 5).tolist()}); prediction error "
        f"{np.round(pathwise_error(pred, truth), 4).tolist()}; control error {np.round(ctrl_err, 4).tolist()}"
        + (f" ({res.error})" if res.error else ""))
    return dict(model=model, pred_paths=pred, pred_t=(w + np.arange(h)) * r * setup.prediction_dt, closed_loop=res, pred_path=pathwise_error(pred, truth),
                pred_mean=ensemble_error(pred, truth), ctrl=ctrl_err, offset=ctrl_off,
                validation_error=float(np.mean(model.validation_error)), skill=val,
                train_seconds=float(model.train_time),
                pred_definition=(f"as MASMPC's, the LSTM's recursive prediction (model step "
                                 f"{model.dt:g} s) from the first {w} samples of each true path, compared "
                                 f"from there on"),
                ctrl_definition=(f"mean of |x_true - r| after {settle:g} s of {control_time:g} s of LSTM-MPC "
                                 f"(same horizon, weights and bounds; L-BFGS on autograd gradients) on the "
                                 f"true system"))

# --------------------------------------------------------------------------- table 2


def _table2_seed(setup: SystemSetup, ss, noise_percent: float, log) -> dict:
    tr = train(setup, ss, noise_percent)
    system = setup.system()
    g_pred, g_ctrl, g_plant = (np.random.default_rng(s) for s in
                               np.random.SeedSequence(ss.entropy, spawn_key=ss.spawn_key + (2,)).spawn(3))
    n_pred = int(round(setup.prediction_time / setup.prediction_dt))
    true_p, id_p = common_noise_paths([system, tr.sde], system.x0, n_steps=n_pred, dt=setup.prediction_dt,
                                      n_paths=PREDICTION_PATHS, rng=g_pred)
    x_start = true_p[0, -1]
    n_ctrl = int(round(setup.control_time / setup.control["dt"]))
    res = control_true_system(setup, tr.sde, x0=x_start, reference=np.array(setup.reference), n_steps=n_ctrl,
                              noise_std=tr.noise_std, ctrl_rng=g_ctrl, plant_rng=g_plant)
    ctrl_err, ctrl_off = window_errors(res, setup.reference, setup.settle_time)
    fp, fn, worst = support_score(tr.sde, system)
    log(f"    {setup.label}: identified in {tr.seconds:.1f} s (FP {fp}, FN {fn}, worst coefficient error "
        f"{100 * worst:.1f} %); prediction error {np.round(pathwise_error(id_p, true_p), 4).tolist()}; "
        f"control error {np.round(ctrl_err, 4).tolist()}" + (f" ({res.error})" if res.error else ""))
    early = max(2, n_pred // 10 + 1)
    return dict(training=tr, true_paths=true_p, id_paths=id_p, closed_loop=res,
                pred_path=pathwise_error(id_p, true_p), pred_mean=ensemble_error(id_p, true_p),
                pred_early=pathwise_error(id_p[:, :early], true_p[:, :early]),
                ctrl=ctrl_err, offset=ctrl_off, fp=fp, fn=fn, worst=worst, gamma=diffusion_ratio(tr.sde, system),
                resolved=tr.sde.diffusion_identified.astype(float), limit=diffusion_limit_ratio(tr.sde, system),
                solve_ms=1e3 * float(np.median(res.solve_time)) if res.solve_time.size else math.nan)


def run_table2(*, seeds: int = 5, out=None, seed: int = 2026, log=None, noise_percent: float = NOISE_PERCENT,
               lstm_epochs: int = LSTM_EPOCHS, lstm_seeds: int = 1, lstm_control_time: float | None = None,
               systems_: tuple[str, ...] = ("lotka_volterra", "lorenz")) -> ExperimentResult:
    """Table 2: absolute mean error of prediction and of control, MASMPC (and the LSTM-MPC) beside the paper.

    Parameters
    ----------
    seeds : int
        Independent repetitions (training data, identification, prediction noise, control noise).
    out : path-like, optional
        Folder for the figures ``table2_<system>.png``; None writes none.
    seed : int
        Root of every draw.
    log : callable, optional
        Progress lines.
    noise_percent : float
        Measurement noise on the training data and the controller's measurements, % of each state's std.
    lstm_epochs : int
        Training epochs of the LSTM baseline (the paper: 1000; default :data:`LSTM_EPOCHS`, stated in the notes).
    lstm_seeds : int
        The LSTM baseline runs on the first ``lstm_seeds`` seeds only (its training and MPC cost minutes each).
    lstm_control_time : float, optional
        Length of the LSTM-MPC control stage (default ``SystemSetup.lstm_control_time``).
    systems_ : tuple of str
        Which of :data:`SETUPS` to run.

    Returns
    -------
    ExperimentResult
    """
    seeds, seed, log, out = check_seeds(seeds), check_seed(seed), progress_log(log), out_folder(out)
    check_noise(noise_percent, "noise_percent")
    if isinstance(lstm_epochs, bool) or not (isinstance(lstm_epochs, int | np.integer) and lstm_epochs >= 1):
        raise ScenarioError(f"lstm_epochs: expected an integer >= 1, got {lstm_epochs!r}")
    unknown = [s for s in systems_ if s not in SETUPS]
    if unknown or not systems_:
        raise ScenarioError(f"systems_: expected names among {', '.join(SETUPS)}, got {list(systems_)!r}")
    if isinstance(lstm_seeds, bool) or not (isinstance(lstm_seeds, int | np.integer) and lstm_seeds >= 1):
        raise ScenarioError(f"lstm_seeds: expected an integer >= 1, got {lstm_seeds!r}")
    if lstm_control_time is not None and not (isinstance(lstm_control_time, int | float) and
                                              math.isfinite(lstm_control_time) and lstm_control_time > 0):
        raise ScenarioError(f"lstm_control_time: expected a finite number > 0 (s), got {lstm_control_time!r}")
    n_lstm = min(int(lstm_seeds), seeds)
    lstm_reason = lstm_unavailable()
    rows, notes, figures = [], [], []
    per_system = {}
    for key in systems_:
        setup = SETUPS[key]
        log(f"  table2 {setup.label}: {seeds} seed(s)")
        runs = [_table2_seed(setup, ss, noise_percent, log) for ss in seed_sequences(seed, seeds, "table2")]
        lstm_runs = []
        if lstm_reason is None:
            ctime = setup.lstm_control_time if lstm_control_time is None else float(lstm_control_time)
            try:
                lstm_runs = [_lstm_part(setup, r["training"], r["true_paths"], epochs=int(lstm_epochs), ss=ss,
                                        log=log, control_time=ctime)
                             for r, ss in zip(runs[:n_lstm], seed_sequences(seed, n_lstm, "table2"), strict=True)]
            except ImportError as exc:  # PyTorch went missing between the check and the training
                lstm_reason = f"the LSTM baseline could not run: {exc}"
        per_system[key] = (runs, lstm_runs)
        rows += _table2_rows(setup, runs, lstm_runs, lstm_reason)
        if out is not None:
            from .figures import table2_figure

            figures.append(table2_figure(setup, runs[0], lstm_runs[0] if lstm_runs else None,
                                         out / f"table2_{key}.png"))
    notes += _table2_notes(noise_percent, lstm_reason, lstm_epochs, lstm_control_time, n_lstm, seeds)
    same_draws = seed == BEFORE_SEED and seeds == BEFORE_SEEDS and noise_percent == NOISE_PERCENT
    rows, before = attach_before("table2", rows, comparable=same_draws)
    return ExperimentResult("table2", rows, figures=figures, notes=notes, seeds=seeds, before=before)


def _pred_definition(setup: SystemSetup) -> str:
    return (f"mean over {PREDICTION_PATHS} paths and {setup.prediction_time:g} s (step {setup.prediction_dt:g}) "
            f"of |x_identified - x_true|, both from X(0) of Table 1, uncontrolled, driven by the same Brownian "
            f"increments")


def _table2_rows(setup, runs, lstm_runs, lstm_reason) -> list[Row]:
    rows = []
    ctrl_def = (f"mean over the control stage after {setup.settle_time:g} s (of {setup.control_time:g} s, "
                f"control every {setup.control['dt']:g} s) of |x_true - r|, SMPC on the identified SDE "
                f"controlling the true system")
    for i, st in enumerate(setup.states):
        paper = PAPER_TABLE2[(setup.key, st)]
        name = f"{setup.label} {st}"
        rows.append(Row.from_samples(f"{name}: prediction error (MASMPC)", [r["pred_path"][i] for r in runs],
                                     paper=paper[0], definition=_pred_definition(setup)))
        rows.append(Row.from_samples(
            f"{name}: prediction error over the first {setup.prediction_time / 10:g} s (MASMPC)",
            [r["pred_early"][i] for r in runs], paper=None,
            definition="the same over the first tenth of the window (how fast the paths part)"))
        rows.append(Row.from_samples(
            f"{name}: prediction error of the ensemble mean (MASMPC)", [r["pred_mean"][i] for r in runs],
            paper=paper[0], definition=f"mean over {setup.prediction_time:g} s of |E x_identified - E x_true| "
                                       f"(means over the {PREDICTION_PATHS} paths; the paper's Table 2 may mean "
                                       "this)"))
        rows.append(Row.from_samples(f"{name}: control error (MASMPC)", [r["ctrl"][i] for r in runs],
                                     paper=paper[1], definition=ctrl_def))
        rows.append(Row.from_samples(
            f"{name}: control offset (MASMPC)", [r["offset"][i] for r in runs], paper=paper[1],
            definition="|time mean of x_true - r| over the same window (the bias left by the control; the "
                       "paper's Table 2 may mean this)"))
        if lstm_runs:
            rows.append(Row.from_samples(f"{name}: prediction error (LSTM)",
                                         [r["pred_path"][i] for r in lstm_runs], paper=paper[2],
                                         definition=lstm_runs[0].get("pred_definition", _pred_definition(setup))))
            rows.append(Row.from_samples(f"{name}: control error (LSTM)", [r["ctrl"][i] for r in lstm_runs],
                                         paper=paper[3],
                                         definition=lstm_runs[0].get("ctrl_definition", ctrl_def)))
        else:
            for what, p in (("prediction", paper[2]), ("control", paper[3])):
                rows.append(Row.text(f"{name}: {what} error (LSTM)", f"skipped: {lstm_reason}", paper=p,
                                     definition="the LSTM-MPC baseline (masmpc.lstm)"))
    rows.append(Row.from_samples(f"{setup.label}: false-positive drift terms", [r["fp"] for r in runs],
                                 paper=None, definition="terms selected (PIP > 0.5) that the true drift does not "
                                                        "have, over all equations, control terms included (u1 in "
                                                        "an equation it does not enter counts)"))
    rows.append(Row.from_samples(f"{setup.label}: false-negative drift terms", [r["fn"] for r in runs],
                                 paper=None, definition="true drift terms not selected"))
    rows.append(Row.from_samples(f"{setup.label}: worst coefficient error", [r["worst"] for r in runs],
                                 paper=None, definition="largest |theta - theta_true| / |theta_true| over the true "
                                                        "drift terms (a missed term counts 1)"))
    for i, st in enumerate(setup.states):
        rows.append(Row.from_samples(f"{setup.label}: identified Gamma_{i + 1}{i + 1} over the true ({st})",
                                     [r["gamma"][i] for r in runs], paper=None,
                                     definition="identified diffusion Gamma_ii at X(0) over sigma_i^2 (1 is exact)"))
        if all(r["limit"] is not None for r in runs):  # noisy training data on every seed
            rows.append(resolved_row(setup.label, i, st, [r["resolved"][i] for r in runs]))
            rows.append(Row.from_samples(
                f"{setup.label}: smallest resolvable Gamma_{i + 1}{i + 1} over the true ({st})",
                [r["limit"][i] for r in runs], paper=None,
                definition="IdentifiedSDE.diffusion_limit (the Gamma_ii that is two of its own Cramer-Rao "
                           "standard errors under the measurement noise, drift known) over sigma_i^2"))
    rows.append(Row.from_samples(f"{setup.label}: SMPC solve time (ms)", [r["solve_ms"] for r in runs],
                                 paper=None, definition="median wall time of one control instant, ms"))
    if lstm_runs:
        rows.append(Row.from_samples(f"{setup.label}: LSTM one-step validation error",
                                     [r["validation_error"] for r in lstm_runs], paper=None,
                                     definition="one-step MSE on held-out training paths over the state "
                                                "variance, mean over the states (shows the baseline is trained)"))
        rows.append(Row.from_samples(f"{setup.label}: LSTM validation error over persistence",
                                     [r["skill"] for r in lstm_runs], paper=None,
                                     definition="the same over that of x_(k+1) = x_k (below 1: it learned the "
                                                "dynamics; the floor is set by the process and measurement noise)"))
        rows.append(Row.from_samples(f"{setup.label}: LSTM training time (s)",
                                     [r["train_seconds"] for r in lstm_runs], paper=None,
                                     definition="wall time of train_lstm, s"))
    return rows


def _table2_notes(noise_percent, lstm_reason, lstm_epochs, lstm_control_time, n_lstm, seeds) -> list[str]:
    notes = [
        "Training: 200 paths of 1 s at 1 kHz from X(0) of Table 1 under a random piecewise-constant control probe "
        "(held 0.05 s; uniform in +-20 for Lotka-Volterra, +-50 for Lorenz: the paper does not say how the control "
        f"was excited). Measurement noise {noise_percent:g} % of each state's std on the training data and on what "
        "the controller measures (the paper: 5 % for all demonstrations).",
        "Prediction error: the paper compares 'with respect to the original predictions made using EM scheme' "
        "without saying whether the noise is shared; we report the pathwise error under common Brownian "
        "increments and the error of the ensemble mean, both beside the paper's value.",
        "Control error: the paper measures 'the distance between the reference and control stage'; we report "
        "the mean |x - r| after the transient and the offset |mean x - r|. The control runs on the TRUE system "
        "(the authors' code closes the loop on the identified model, which the paper's numbers may reflect).",
        "Lorenz control interval 0.01 s (the paper gives none for Lorenz; Lotka-Volterra's is 0.1 s); plant "
        "step 1e-3 s for both.",
    ]
    if lstm_reason is not None:
        notes.append(f"LSTM column skipped: {lstm_reason}.")
    else:
        notes.append("LSTM baseline (masmpc.lstm): window 20, 10 hidden states, Adam, learning rate 1e-3 (the "
                     "paper), trained on the same noisy ensemble at the prediction step; its MPC has the SMPC's "
                     "horizon, weights and bounds on its deterministic recursive prediction.")
        if lstm_epochs != 1000:
            notes.append(f"LSTM trained for {lstm_epochs} epochs (the paper: 1000) to save time; its one-step "
                         "validation error (row 'LSTM one-step validation error', over that of persistence in "
                         "the log) shows how far it is trained.")
        if n_lstm < seeds:
            notes.append(f"LSTM columns over the first {n_lstm} of {seeds} seeds (its training and MPC take "
                         "minutes per seed).")
        times = ", ".join(f"{s.label} {s.lstm_control_time if lstm_control_time is None else lstm_control_time:g} s"
                          for s in SETUPS.values())
        notes.append(f"LSTM-MPC control stage: {times} (L-BFGS solves of ~0.1-1.5 s each); model steps "
                     + ", ".join(f"{s.label} {s.lstm_stride * TRAIN_DT:g} s" for s in SETUPS.values()) + ".")
    return notes

