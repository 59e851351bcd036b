"""The paper's experiments on Lotka-Volterra and Lorenz, re-measured on the true systems (issue 13).

Paper: "Model-agnostic stochastic predictive control using limited and output only measurements" (the
project's seed paper): Table 1 (system and control parameters), Table 2 (absolute
mean error of prediction and control, MASMPC against an LSTM-based MPC), the noise study (Fig. 6), the set-point
change and dead-time cases (Fig. 7). Every experiment is ``run_<name>(*, seeds, out, seed, log) ->
ExperimentResult``; every draw comes from ``numpy.random.SeedSequence(seed).spawn(seeds)`` (seed ``s`` is the
same whatever the number of seeds), so adding seeds adds draws.

Common design (the paper's, where it states it; our choice, stated in each table's notes, where it does not):

- Training: 200 paths of 1 s at 1 kHz from the Table 1 initial state (the paper), under a random
  piecewise-constant control probe held 50 samples (0.05 s), uniform in +-20 (Lotka-Volterra, the control
  bound) or +-50 (Lorenz, half the bound): the paper does not say how the control was excited, and without
  excitation no identifier can learn how it enters. White measurement noise of 5 % of each signal's standard
  deviation (the paper: "for all the demonstrations ... 5 % of the standard deviation of the signal") on the
  training data and on what the controller measures.
- Prediction (the paper: "with respect to the original predictions made using EM scheme"): the identified
  SDE and the true system integrated by Euler-Maruyama from the Table 1 initial state, uncontrolled, with the
  *same* Brownian increments (common noise), 20 path pairs, over 130 s (Lotka-Volterra: the paper's 100 s of
  validation and 30 s of long-term prediction) or 30 s (Lorenz), steps of 0.01 s and 0.002 s.
- Control: the SMPC (Table 1 weights and horizons, the paper's bounds) on the identified SDE controls the TRUE
  system (``masmpc.run_closed_loop``), starting from the true state at the end of the prediction window.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from masmpc import SMPC, identify_sde, run_closed_loop, systems

from ...errors import ScenarioError
from .table import ExperimentResult, Row

__all__ = ["LSTM_EPOCHS", "NOISE_LEVELS", "PAPER_TABLE2", "SETUPS", "SystemSetup", "run_deadtime", "run_noise",
           "run_setpoint", "run_table2", "setpoint_schedule"]

TRAIN_PATHS, TRAIN_STEPS, TRAIN_DT = 200, 1000, 1e-3  # the paper: 200 ensembles of 1 s at 1000 Hz
PROBE_HOLD = 50  # samples a probe level is held (0.05 s)
PREDICTION_PATHS = 20  # common-noise path pairs of the prediction error
NOISE_PERCENT = 5.0  # the paper's measurement noise, % of each signal's std
NOISE_LEVELS = (0.0, 1.0, 5.0, 10.0, 15.0, 20.0)  # Fig. 6 (1-20 %) and noise-free as our reference
LSTM_MISSING = "the LSTM baseline needs PyTorch: pip install -e '.[lstm]'"
#: Default LSTM epochs: the paper trains 1000, which takes ~12 min (Lotka-Volterra) and ~4 min (Lorenz) per seed
#: on one core here; 200 keep ``masmpc reproduce all --seeds 5`` under 30 min (say --lstm-epochs 1000).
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


@dataclass(frozen=True)
class SystemSetup:
    """One of the paper's sanity systems with its Table 1 control settings.

    Attributes
    ----------
    key, label : str
        ``masmpc.systems`` factory name and the printed name.
    states : tuple of str
        State names as in Table 2.
    probe_amplitude : float
        Half-range of the training control probe (the system's control unit).
    control : dict
        Keyword arguments of :class:`masmpc.SMPC` (Table 1 and the paper's bounds; ``dt`` the control interval).
    reference : tuple of float
        The set point (LV: ``a/b, c/d = 100, 20``; Lorenz: ``sqrt(72), sqrt(72), 27``).
    substeps : int
        Plant Euler-Maruyama steps per control interval (plant step 1e-3 for both).
    prediction_time, prediction_dt : float
        Prediction window and its Euler-Maruyama step (time unit of the system).
    control_time, settle_time : float
        Length of the control stage and the part of it left out of the control error (the transient).
    lstm_stride : int
        Training samples per LSTM model step (a multiple of the prediction step that divides the control
        interval; 1 s paths hold 1000 / stride model steps, of which 20 make a window).
    lstm_control_time : float
        Length of the LSTM-MPC control stage (shorter than the SMPC's where its solves are slow).
    """

    key: str
    label: str
    states: tuple[str, ...]
    probe_amplitude: float
    control: dict = field(repr=False)
    reference: tuple[float, ...]
    substeps: int
    prediction_time: float
    prediction_dt: float
    control_time: float
    settle_time: float
    lstm_stride: int
    lstm_control_time: float

    def system(self):
        return getattr(systems, self.key)()


SETUPS: dict[str, SystemSetup] = {
    "lotka_volterra": SystemSetup(
        key="lotka_volterra", label="Lotka-Volterra", states=("prey", "predator"), probe_amplitude=20.0,
        control=dict(dt=0.1, horizon=10, control_horizon=10, n_paths=100, Q=[1.0, 1.0], R_u=0.5, R_du=0.5,
                     u_bounds=(-20.0, 20.0), state_bounds=([-np.inf, 10.0], [np.inf, np.inf])),
        reference=(100.0, 20.0), substeps=100, prediction_time=130.0, prediction_dt=0.01, control_time=30.0,
        settle_time=10.0, lstm_stride=20, lstm_control_time=15.0),
    "lorenz": SystemSetup(
        key="lorenz", label="Lorenz", states=("X", "Y", "Z"), probe_amplitude=50.0,
        control=dict(dt=0.01, horizon=10, control_horizon=10, n_paths=200, Q=[1.0, 1.0, 1.0], R_u=1e-3,
                     R_du=1e-3, u_bounds=(-100.0, 100.0)),
        reference=(math.sqrt(72.0), math.sqrt(72.0), 27.0), substeps=10, prediction_time=30.0,
        prediction_dt=0.002, control_time=5.0, settle_time=1.0, lstm_stride=10, lstm_control_time=5.0),
}

# --------------------------------------------------------------------------- seeds and logging


def _check_seeds(seeds) -> int:
    if isinstance(seeds, bool) or not (isinstance(seeds, int | np.integer) and seeds >= 1):
        raise ScenarioError(f"seeds: expected an integer >= 1, got {seeds!r}")
    return int(seeds)


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not (isinstance(seed, int | np.integer) and seed >= 0):
        raise ScenarioError(f"seed: expected an integer >= 0, got {seed!r}")
    return int(seed)


def _seed_sequences(seed: int, seeds: int, experiment: str = "") -> list[np.random.SeedSequence]:
    """Seed ``s`` of an experiment: child ``s`` of ``SeedSequence(seed)``, independent of ``seeds``.

    Every experiment's seed ``s`` trains on the same data (spawn key ``(s, 1)``), so table2, the noise study at
    5 %, setpoint and deadtime share the identified model of a seed; their prediction and control draws have
    keys of their own (``(s, 2)`` .. ``(s, 7)``). ``experiment`` is for the reader.
    """
    return np.random.SeedSequence(seed).spawn(seeds)


def _out(out) -> Path | None:
    if out is None:
        return None
    p = Path(out)
    if p.exists() and not p.is_dir():
        raise ScenarioError(f"out: expected a folder, got the file {p}")
    p.mkdir(parents=True, exist_ok=True)
    return p


def _logger(log) -> Callable[[str], None]:
    return log if callable(log) else (lambda _msg: None)


# --------------------------------------------------------------------------- training


@dataclass(frozen=True)
class Training:
    """The training ensemble of one seed and the SDE identified from it.

    Attributes
    ----------
    x_clean, x : ndarray, shape (200, 1001, m)
        True states and what was measured (with the measurement noise).
    u : ndarray, shape (200, 1000, 1)
        The control probe.
    sde : masmpc.IdentifiedSDE
    noise_std : ndarray, shape (m,)
        Standard deviation of the measurement noise per state (the system's state unit).
    seconds : float
        Identification wall time, s.
    """

    x_clean: np.ndarray
    x: np.ndarray
    u: np.ndarray
    sde: object
    noise_std: np.ndarray
    seconds: float


_SDE_CACHE: dict[tuple, tuple[object, float]] = {}  # (system, seed, noise) -> (identified SDE, seconds)


def train(setup: SystemSetup, ss: np.random.SeedSequence, noise_percent: float) -> Training:
    """Simulate the paper's training ensemble of seed ``ss`` and identify the SDE.

    The data are drawn afresh at every call (a fraction of a second); the identification (seconds) is cached
    per system, seed and noise level, so the experiments of one ``reproduce all`` share the model of a seed.
    """
    g_probe, g_sim, g_noise, g_id = (np.random.default_rng(s) for s in
                                     np.random.SeedSequence(ss.entropy, spawn_key=ss.spawn_key + (1,)).spawn(4))
    system = setup.system()
    u = systems.random_probe(TRAIN_PATHS, TRAIN_STEPS, 1, amplitude=setup.probe_amplitude, hold=PROBE_HOLD,
                             rng=g_probe)
    x_clean = system.simulate(n_paths=TRAIN_PATHS, n_steps=TRAIN_STEPS, dt=TRAIN_DT, rng=g_sim, u=u)
    x = systems.add_measurement_noise(x_clean, noise_percent, rng=g_noise) if noise_percent else x_clean
    noise_std = noise_percent / 100.0 * x_clean.reshape(-1, system.n_states).std(axis=0)
    key = (setup.key, ss.entropy, ss.spawn_key, float(noise_percent))
    if key not in _SDE_CACHE:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # duplicate library columns dropped (|x| = x on LV)
            sde = identify_sde(x, TRAIN_DT, u=u, rng=g_id)
        if len(_SDE_CACHE) >= 256:
            _SDE_CACHE.clear()
        _SDE_CACHE[key] = (sde, time.perf_counter() - t0)
    sde, seconds = _SDE_CACHE[key]
    return Training(x_clean=x_clean, x=x, u=u, sde=sde, noise_std=noise_std, seconds=seconds)


def diffusion_ratio(sde, system) -> np.ndarray:
    """Identified ``Gamma_ii`` at X(0) (no control) over the true ``sigma_i^2``, shape (m,) (1 is exact)."""
    m = system.n_states
    gam = np.diag(np.asarray(sde.diffusion(system.x0, np.zeros(int(sde.n_controls))), dtype=float).reshape(m, m))
    return gam / system.sigma ** 2


def support_score(sde, system) -> tuple[int, int, float]:
    """False-positive and false-negative drift terms (control terms excluded) and the worst relative error of
    the true coefficients (a missed term counts as 100 %)."""
    fp = fn = 0
    worst = 0.0
    for i, true in enumerate(system.true_drift):
        true = {k: v for k, v in true.items() if "u" not in k}
        got = {k: v for k, v in sde.drift_terms[i].items() if "u" not in k}
        fp += len(set(got) - set(true))
        fn += len(set(true) - set(got))
        for k, v in true.items():
            worst = max(worst, abs(got.get(k, 0.0) - v) / abs(v))
    return fp, fn, worst


# --------------------------------------------------------------------------- prediction with common noise


def _noise_factor(model, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """A square root of the diffusion covariance, (P, m, m), from its eigen-decomposition (PSD clipped at 0)."""
    G = np.asarray(model.diffusion(x, u), dtype=float)
    w, V = np.linalg.eigh(G)
    return V * np.sqrt(np.clip(w, 0.0, None))[..., None, :]


def common_noise_paths(models, x0, *, n_steps: int, dt: float, n_paths: int, rng) -> list[np.ndarray]:
    """Euler-Maruyama paths of several SDE models driven by the same Brownian increments, uncontrolled.

    Parameters
    ----------
    models : sequence of SDE models with ``drift(x, u)``, ``diffusion(x, u)``, ``n_states``, ``n_controls``
    x0 : array_like, shape (m,)
    n_steps, n_paths : int
    dt : float
        Step (the models' time unit).
    rng : numpy.random.Generator

    Returns
    -------
    list of ndarray, each shape (n_paths, n_steps + 1, m)
        A path that leaves the finite numbers is NaN from there on (reported as diverged, never averaged).
    """
    m = int(models[0].n_states)
    xs = [np.empty((n_paths, n_steps + 1, m)) for _ in models]
    cur = [np.broadcast_to(np.asarray(x0, dtype=float), (n_paths, m)).copy() for _ in models]
    const = [bool(getattr(mod, "constant_diffusion", False)) for mod in models]
    zeros = [np.zeros((n_paths, int(mod.n_controls))) for mod in models]
    factors = [_noise_factor(mod, cur[i], zeros[i]) if const[i] else None for i, mod in enumerate(models)]
    sq = math.sqrt(dt)
    for i in range(len(models)):
        xs[i][:, 0] = cur[i]
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n_steps):
            dW = rng.standard_normal((n_paths, m)) * sq
            for i, mod in enumerate(models):
                S = factors[i] if const[i] else _noise_factor(mod, cur[i], zeros[i])
                cur[i] = cur[i] + mod.drift(cur[i], zeros[i]) * dt + np.einsum("pij,pj->pi", S, dW)
                bad = ~np.all(np.isfinite(cur[i]), axis=1)
                if bad.any():
                    cur[i][bad] = np.nan
                xs[i][:, k + 1] = cur[i]
    return xs


def _pathwise_error(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """Mean over paths and time of |pred - true| per state, (m,); NaN when a path diverged."""
    return np.abs(pred - true).mean(axis=(0, 1))


def _ensemble_error(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """Mean over time of |E pred - E true| (means over the paths) per state, (m,)."""
    return np.abs(pred.mean(axis=0) - true.mean(axis=0)).mean(axis=0)


# --------------------------------------------------------------------------- control on the true system


def _controller(setup: SystemSetup, model, rng, **changes) -> SMPC:
    kw = dict(setup.control)
    kw.update(changes)
    return SMPC(model, rng=rng, **kw)


def control_true_system(setup: SystemSetup, model, *, x0, reference, n_steps: int, noise_std, ctrl_rng,
                        plant_rng, **changes):
    """The SMPC on ``model`` controlling the TRUE system from ``x0`` (``masmpc.run_closed_loop``)."""
    ctrl = _controller(setup, model, ctrl_rng, **changes)
    return run_closed_loop(setup.system(), ctrl, x0=x0, n_steps=n_steps, reference=reference,
                           substeps=setup.substeps, measurement_noise=noise_std, rng=plant_rng)


def _window_errors(res, reference, settle: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean |x - r| and |mean x - r| per state over the control stage after ``settle`` (true states at the
    control instants); NaN when the run ended early."""
    m = res.x.shape[1]
    if res.error is not None:
        return np.full(m, np.nan), np.full(m, np.nan)
    keep = res.t >= settle - 1e-12
    r = np.asarray(reference, dtype=float)
    return np.abs(res.x[keep] - r).mean(axis=0), np.abs(res.x[keep].mean(axis=0) - r)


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
    ctrl_err, ctrl_off = _window_errors(res, setup.reference, settle)
    val = float(np.mean(model.validation_error / model.persistence_error))
    log(f"    LSTM: trained in {model.train_time:.1f} s ({epochs} epochs, stride {stride}), one-step validation "
        f"error {np.round(model.validation_error, 5).tolist()} (persistence "
        f"{np.round(model.persistence_error, 5).tolist()}); prediction error "
        f"{np.round(_pathwise_error(pred, truth), 4).tolist()}; control error {np.round(ctrl_err, 4).tolist()}"
        + (f" ({res.error})" if res.error else ""))
    return dict(model=model, pred_paths=pred, pred_t=(w + np.arange(h)) * r * setup.prediction_dt, closed_loop=res, pred_path=_pathwise_error(pred, truth),
                pred_mean=_ensemble_error(pred, truth), ctrl=ctrl_err, offset=ctrl_off,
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
    ctrl_err, ctrl_off = _window_errors(res, setup.reference, setup.settle_time)
    fp, fn, worst = support_score(tr.sde, system)
    log(f"    {setup.label}: identified in {tr.seconds:.1f} s (FP {fp}, FN {fn}, worst coefficient error "
        f"{100 * worst:.1f} %); prediction error {np.round(_pathwise_error(id_p, true_p), 4).tolist()}; "
        f"control error {np.round(ctrl_err, 4).tolist()}" + (f" ({res.error})" if res.error else ""))
    early = max(2, n_pred // 10 + 1)
    return dict(training=tr, true_paths=true_p, id_paths=id_p, closed_loop=res,
                pred_path=_pathwise_error(id_p, true_p), pred_mean=_ensemble_error(id_p, true_p),
                pred_early=_pathwise_error(id_p[:, :early], true_p[:, :early]),
                ctrl=ctrl_err, offset=ctrl_off, fp=fp, fn=fn, worst=worst, gamma=diffusion_ratio(tr.sde, system),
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
    seeds, seed, log, out = _check_seeds(seeds), _check_seed(seed), _logger(log), _out(out)
    _check_noise(noise_percent, "noise_percent")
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
        runs = [_table2_seed(setup, ss, noise_percent, log) for ss in _seed_sequences(seed, seeds, "table2")]
        lstm_runs = []
        if lstm_reason is None:
            ctime = setup.lstm_control_time if lstm_control_time is None else float(lstm_control_time)
            try:
                lstm_runs = [_lstm_part(setup, r["training"], r["true_paths"], epochs=int(lstm_epochs), ss=ss,
                                        log=log, control_time=ctime)
                             for r, ss in zip(runs[:n_lstm], _seed_sequences(seed, n_lstm, "table2"), strict=True)]
            except ImportError as exc:  # PyTorch went missing between the check and the training
                lstm_reason = f"the LSTM baseline could not run: {exc}"
        per_system[key] = (runs, lstm_runs)
        rows += _table2_rows(setup, runs, lstm_runs, lstm_reason)
        if out is not None:
            from .figures import table2_figure

            figures.append(table2_figure(setup, runs[0], lstm_runs[0] if lstm_runs else None,
                                         out / f"table2_{key}.png"))
    notes += _table2_notes(noise_percent, lstm_reason, lstm_epochs, lstm_control_time, n_lstm, seeds)
    return ExperimentResult("table2", rows, figures=figures, notes=notes, seeds=seeds)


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
                                                        "have, control terms excluded, over all equations"))
    rows.append(Row.from_samples(f"{setup.label}: false-negative drift terms", [r["fn"] for r in runs],
                                 paper=None, definition="true drift terms not selected"))
    rows.append(Row.from_samples(f"{setup.label}: worst coefficient error", [r["worst"] for r in runs],
                                 paper=None, definition="largest |theta - theta_true| / |theta_true| over the true "
                                                        "drift terms (a missed term counts 1)"))
    for i, st in enumerate(setup.states):
        rows.append(Row.from_samples(f"{setup.label}: identified Gamma_{i + 1}{i + 1} over the true ({st})",
                                     [r["gamma"][i] for r in runs], paper=None,
                                     definition="identified diffusion Gamma_ii at X(0) over sigma_i^2 (1 is exact)"))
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


def _check_noise(p, name: str) -> float:
    if isinstance(p, bool) or not (isinstance(p, int | float | np.floating) and math.isfinite(p) and 0 <= p < 100):
        raise ScenarioError(f"{name}: expected a percentage in [0, 100), got {p!r}")
    return float(p)


# --------------------------------------------------------------------------- noise study (Fig. 6)


def _relative_error(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """Mean |pred - true| over paths and time, over the mean |true|, per state."""
    return np.abs(pred - true).mean(axis=(0, 1)) / np.abs(true).mean(axis=(0, 1))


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
    seeds, seed, log, out = _check_seeds(seeds), _check_seed(seed), _logger(log), _out(out)
    if not levels:
        raise ScenarioError("levels: expected at least one noise level, got none")
    levels = tuple(_check_noise(p, "levels") for p in levels)
    setup = SETUPS["lotka_volterra"]
    system = setup.system()
    results = {}
    for p in levels:
        runs = []
        for ss in _seed_sequences(seed, seeds, "noise"):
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
            ctrl_err, _ = _window_errors(res, setup.reference, setup.settle_time)
            early = n_pred // 10 + 1
            runs.append(dict(fp=fp, fn=fn, worst=worst, ok=float(fp == 0 and fn == 0),
                             gamma=diffusion_ratio(tr.sde, system),
                             pred=_relative_error(id_p, true_p), ctrl=ctrl_err,
                             pred_early=_relative_error(id_p[:, :early], true_p[:, :early]),
                             paths=(true_p, id_p) if not runs else None, closed_loop=res if not runs else None))
        log(f"  noise {p:g} %: FP {np.mean([r['fp'] for r in runs]):.1f}, FN {np.mean([r['fn'] for r in runs]):.1f}, "
            f"true support on {int(sum(r['ok'] for r in runs))} of {seeds} seeds, relative prediction error "
            f"{np.round(np.mean([r['pred'] for r in runs], axis=0), 4).tolist()}")
        results[p] = runs
    rows = []
    for p, runs in results.items():
        claim_pred = "correct up to 15 % (claimed)" if p <= 15 else "degraded above 15 % (claimed)"
        tag = f"LV {p:g} % noise"
        rows.append(Row.from_samples(f"{tag}: true support found (fraction of seeds)", [r["ok"] for r in runs],
                                     paper=claim_pred if p else None,
                                     definition="1 when the selected drift terms (control terms excluded) are "
                                                "exactly the true ones"))
        rows.append(Row.from_samples(f"{tag}: false-positive drift terms", [r["fp"] for r in runs], paper=None,
                                     definition="selected terms not in the true drift, over both equations"))
        rows.append(Row.from_samples(f"{tag}: false-negative drift terms", [r["fn"] for r in runs], paper=None,
                                     definition="true drift terms not selected"))
        rows.append(Row.from_samples(f"{tag}: worst coefficient error", [r["worst"] for r in runs], paper=None,
                                     definition="largest relative error of the true drift coefficients (missed = 1)"))
        for i, st in enumerate(setup.states):
            rows.append(Row.from_samples(
                f"{tag}: identified Gamma_{i + 1}{i + 1} over the true ({st})", [r["gamma"][i] for r in runs],
                paper=None, definition="identified diffusion at X(0) over sigma_i^2 = 0.04 (1 is exact; the "
                                       "pathwise prediction error grows with its error)"))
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
    figures = []
    if out is not None:
        from .figures import noise_figure

        figures.append(noise_figure(setup, results, out / "noise_errors.png"))
    notes = ["Noise: white Gaussian, std = p % of each state's std over the training ensemble "
             "(masmpc.systems.add_measurement_noise), as in the paper; 0 % is our noise-free reference.",
             "Same training design, prediction and control as table2 (Lotka-Volterra only: the paper's Fig. 6).",
             "The identifier detects white measurement noise and then uses lagged increments with "
             "errors-in-variables corrected statistics (docs/architecture.md).",
             "Measured (seed 2026, 5 seeds): at 5 % and above the identified Lotka-Volterra diffusion is 0 on "
             "every seed (the noise-corrected second moments go negative and are clipped: 5 % of the prey's std "
             "is ~0.4, twice the process sigma of 0.2 per sqrt(s)), so the pathwise prediction error compares a "
             "deterministic model with the stochastic truth; see the rows 'identified Gamma'."]
    return ExperimentResult("noise", rows, figures=figures, notes=notes, seeds=seeds)


# --------------------------------------------------------------------------- set point and dead time (Fig. 7)

SETPOINT_START, SETPOINT_END = (60.0, 50.0), (100.0, 20.0)
SETPOINT_PARTS, SETPOINT_HOLD, SETPOINT_TIME = 10, 3.0, 60.0
SETPOINT_FINAL = 45.0  # s, start of the window of the error after the last set-point step
DEADTIME = 0.5  # s, the paper's dead time
DEADTIME_TIME, DEADTIME_SETTLE = 40.0, 20.0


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
    seeds, seed, log, out = _check_seeds(seeds), _check_seed(seed), _logger(log), _out(out)
    _check_noise(noise_percent, "noise_percent")
    setup = SETUPS["lotka_volterra"]
    n = int(round(SETPOINT_TIME / setup.control["dt"]))
    runs = []
    for ss in _seed_sequences(seed, seeds, "setpoint"):
        tr = train(setup, ss, noise_percent)
        g_ctrl, g_plant = (np.random.default_rng(s) for s in
                           np.random.SeedSequence(ss.entropy, spawn_key=ss.spawn_key + (4,)).spawn(2))
        res = control_true_system(setup, tr.sde, x0=np.array(SETPOINT_START), reference=setpoint_schedule,
                                  n_steps=n, noise_std=tr.noise_std, ctrl_rng=g_ctrl, plant_rng=g_plant)
        if res.error is None:
            dev = np.abs(res.x[1:] - res.reference)  # state after each interval against the set point it had
            track = dev.mean(axis=0)
            final, _ = _window_errors(res, SETPOINT_END, SETPOINT_FINAL)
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
    seeds, seed, log, out = _check_seeds(seeds), _check_seed(seed), _logger(log), _out(out)
    _check_noise(noise_percent, "noise_percent")
    setup = SETUPS["lotka_volterra"]
    delay = int(round(DEADTIME / setup.control["dt"]))
    n = int(round(DEADTIME_TIME / setup.control["dt"]))
    runs = {0: [], delay: []}
    for ss in _seed_sequences(seed, seeds, "deadtime"):
        tr = train(setup, ss, noise_percent)
        for d in (0, delay):
            g_ctrl, g_plant = (np.random.default_rng(s) for s in
                               np.random.SeedSequence(ss.entropy, spawn_key=ss.spawn_key + (5,)).spawn(2))
            res = control_true_system(setup, tr.sde, x0=np.array(SETPOINT_START),
                                      reference=np.array(setup.reference), n_steps=n, noise_std=tr.noise_std,
                                      ctrl_rng=g_ctrl, plant_rng=g_plant, delay=d)
            err, _ = _window_errors(res, setup.reference, DEADTIME_SETTLE)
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
