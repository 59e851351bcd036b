"""The pieces every experiment of the seed paper shares: the systems, training, prediction, control, seeds.

Paper: "Model-agnostic stochastic predictive control using limited and output only measurements" (the
project's seed paper). Its sanity systems with the Table 1 control settings (:data:`SETUPS`), the training
ensemble and the identified SDE of a seed (:func:`train`, cached per system, seed and noise level), the
uncontrolled prediction under common noise (:func:`common_noise_paths`) and its errors, the SMPC on the
identified SDE controlling the TRUE system (:func:`control_true_system`) and its errors, and the checks of
the arguments every ``run_<name>(*, seeds, out, seed, log)`` takes. Every draw comes from
``numpy.random.SeedSequence(seed).spawn(seeds)`` (:func:`seed_sequences`: seed ``s`` is the same whatever the
number of seeds), so adding seeds adds draws. The experiments: :mod:`~scenarios.studies.reproduce.table2`,
:mod:`~scenarios.studies.reproduce.noise`, :mod:`~scenarios.studies.reproduce.setpoint`,
:mod:`~scenarios.studies.reproduce.deadtime` (and :mod:`~scenarios.studies.reproduce.satmd`, which uses the
seed and argument checks only).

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

__all__ = ["NOISE_PERCENT", "PREDICTION_PATHS", "PROBE_HOLD", "SETUPS", "TRAIN_DT", "TRAIN_PATHS", "TRAIN_STEPS",
           "IdentificationScore", "SystemSetup", "Training", "check_noise", "check_seed", "check_seeds",
           "clean_least_squares", "common_noise_paths", "control_true_system", "diffusion_limit_ratio",
           "diffusion_ratio", "ensemble_error", "out_folder", "pathwise_error", "progress_log", "resolved_row", "score_identification",
           "seed_sequences", "support_score", "train", "training_data", "window_errors"]

TRAIN_PATHS, TRAIN_STEPS, TRAIN_DT = 200, 1000, 1e-3  # the paper: 200 ensembles of 1 s at 1000 Hz
PROBE_HOLD = 50  # samples a probe level is held (0.05 s)
PREDICTION_PATHS = 20  # common-noise path pairs of the prediction error
NOISE_PERCENT = 5.0  # the paper's measurement noise, % of each signal's std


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

# --------------------------------------------------------------------------- seeds, arguments and logging


def check_seeds(seeds) -> int:
    """``seeds`` (the number of repetitions) as an int >= 1; a :class:`ScenarioError` naming it otherwise."""
    if isinstance(seeds, bool) or not (isinstance(seeds, int | np.integer) and seeds >= 1):
        raise ScenarioError(f"seeds: expected an integer >= 1, got {seeds!r}")
    return int(seeds)


def check_seed(seed) -> int:
    """``seed`` (the root of every draw) as an int >= 0; a :class:`ScenarioError` naming it otherwise."""
    if isinstance(seed, bool) or not (isinstance(seed, int | np.integer) and seed >= 0):
        raise ScenarioError(f"seed: expected an integer >= 0, got {seed!r}")
    return int(seed)


def seed_sequences(seed: int, seeds: int, experiment: str = "") -> list[np.random.SeedSequence]:
    """Seed ``s`` of an experiment: child ``s`` of ``SeedSequence(seed)``, independent of ``seeds``.

    Every experiment's seed ``s`` trains on the same data (spawn key ``(s, 1)``), so table2, the noise study at
    5 %, setpoint and deadtime share the identified model of a seed; their prediction and control draws have
    keys of their own (``(s, 2)`` .. ``(s, 7)``). ``experiment`` is for the reader.
    """
    return np.random.SeedSequence(seed).spawn(seeds)


def out_folder(out) -> Path | None:
    """The figure folder ``out`` as a :class:`~pathlib.Path`, created; None for None (write no figures).

    Raises :class:`ScenarioError` when ``out`` is a file.
    """
    if out is None:
        return None
    p = Path(out)
    if p.exists() and not p.is_dir():
        raise ScenarioError(f"out: expected a folder, got the file {p}")
    p.mkdir(parents=True, exist_ok=True)
    return p


def progress_log(log) -> Callable[[str], None]:
    """``log`` when it is callable (e.g. ``print``), else a function that drops the progress lines."""
    return log if callable(log) else (lambda _msg: None)


def check_noise(p, name: str) -> float:
    """A measurement noise level ``p`` (% of each state's std, in [0, 100)) as a float; the error names ``name``."""
    if isinstance(p, bool) or not (isinstance(p, int | float | np.floating) and math.isfinite(p) and 0 <= p < 100):
        raise ScenarioError(f"{name}: expected a percentage in [0, 100), got {p!r}")
    return float(p)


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


def training_data(setup: SystemSetup, ss: np.random.SeedSequence,
                  noise_percent: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.random.Generator]:
    """The training ensemble of seed ``ss``: ``(x_clean, x, u, id_rng)``, the true and the measured states
    (200, 1001, m), the control probe (200, 1000, 1) and the generator of the identification."""
    g_probe, g_sim, g_noise, g_id = (np.random.default_rng(s) for s in
                                     np.random.SeedSequence(ss.entropy, spawn_key=ss.spawn_key + (1,)).spawn(4))
    system = setup.system()
    u = systems.random_probe(TRAIN_PATHS, TRAIN_STEPS, 1, amplitude=setup.probe_amplitude, hold=PROBE_HOLD,
                             rng=g_probe)
    x_clean = system.simulate(n_paths=TRAIN_PATHS, n_steps=TRAIN_STEPS, dt=TRAIN_DT, rng=g_sim, u=u)
    x = systems.add_measurement_noise(x_clean, noise_percent, rng=g_noise) if noise_percent else x_clean
    return x_clean, x, u, g_id


def train(setup: SystemSetup, ss: np.random.SeedSequence, noise_percent: float) -> Training:
    """Simulate the paper's training ensemble of seed ``ss`` and identify the SDE.

    The data are drawn afresh at every call (a fraction of a second); the identification (seconds) is cached
    per system, seed and noise level, so the experiments of one ``reproduce all`` share the model of a seed.
    """
    system = setup.system()
    x_clean, x, u, g_id = training_data(setup, ss, noise_percent)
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


def _term_column(name: str, X: np.ndarray, U: np.ndarray) -> np.ndarray:
    """A product term of a true drift (``x1*x3``, ``u1``) on the rows X (N, m), U (N, q)."""
    col = np.ones(X.shape[0])
    for f in name.split("*"):
        if not (f[:1] in ("x", "u") and f[1:].isdigit()):
            raise ScenarioError(f"true drift term {name!r}: expected a product of x<i> and u<k> factors, got {f!r}")
        col = col * (U[:, int(f[1:]) - 1] if f.startswith("u") else X[:, int(f[1:]) - 1])
    return col


def clean_least_squares(system, x_clean: np.ndarray, u: np.ndarray) -> list[dict[str, float]]:
    """Least squares of the one-step Ito targets on the TRUE support of every equation, from noise-free states:
    the maximum-likelihood drift of the clean data, so what the data design itself allows any identifier."""
    m = system.n_states
    X = x_clean[:, :-1].reshape(-1, m)
    U = u.reshape(-1, u.shape[-1])
    Y = ((x_clean[:, 1:] - x_clean[:, :-1]) / TRAIN_DT).reshape(-1, m)
    out = []
    for i, true in enumerate(system.true_drift):
        names = list(true)
        L = np.stack([_term_column(n, X, U) for n in names], axis=1)
        out.append(dict(zip(names, np.linalg.lstsq(L, Y[:, i], rcond=None)[0].tolist(), strict=True)))
    return out


@dataclass(frozen=True)
class IdentificationScore:
    """How one identification of a training draw compares with the truth (:func:`score_identification`).

    Attributes
    ----------
    fp, fn : int
        False and missed drift terms (control terms counted).
    errors : dict
        ``"eq<i>:<term>"`` -> relative error of every true drift coefficient (a missed term 1).
    worst : float
        The largest of ``errors``.
    design : float
        The same for :func:`clean_least_squares` of the draw's noise-free states.
    vs_clean : float
        Largest ``|ours - clean least squares| / |true|``: the error the noise adds.
    gamma : ndarray, shape (m,)
        Identified ``Gamma_ii`` at X(0) over the true ``sigma_i^2``.
    limit : ndarray or None, shape (m,)
        ``IdentifiedSDE.diffusion_limit`` over ``sigma_i^2`` (None for noise-free data).
    resolved : ndarray of bool, shape (m,)
        ``IdentifiedSDE.diffusion_identified``.
    lag : int
        The increment lag the identification chose (steps).
    seconds : float
        Identification wall time, s.
    """

    fp: int
    fn: int
    errors: dict
    worst: float
    design: float
    vs_clean: float
    gamma: np.ndarray
    limit: np.ndarray | None
    resolved: np.ndarray
    lag: int
    seconds: float


def score_identification(setup: SystemSetup, ss: np.random.SeedSequence, noise_percent: float) -> IdentificationScore:
    """Identify training draw ``ss`` at ``noise_percent`` and score it (not cached: for benchmarks and tests)."""
    system = setup.system()
    x_clean, x, u, g_id = training_data(setup, ss, noise_percent)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        t0 = time.perf_counter()
        sde = identify_sde(x, TRAIN_DT, u=u, rng=g_id)
        seconds = time.perf_counter() - t0
    fp, fn, worst = support_score(sde, system)
    ls = clean_least_squares(system, x_clean, u)
    pairs = [(i, k, v) for i, true in enumerate(system.true_drift) for k, v in true.items()]
    errors = {f"eq{i + 1}:{k}": abs(sde.drift_terms[i].get(k, 0.0) - v) / abs(v) for i, k, v in pairs}
    return IdentificationScore(
        fp=fp, fn=fn, errors=errors, worst=worst,
        design=max(abs(ls[i][k] - v) / abs(v) for i, k, v in pairs),
        vs_clean=max(abs(sde.drift_terms[i].get(k, 0.0) - ls[i][k]) / abs(v) for i, k, v in pairs),
        gamma=diffusion_ratio(sde, system), limit=diffusion_limit_ratio(sde, system),
        resolved=sde.diffusion_identified, lag=sde.lag, seconds=seconds)


def diffusion_ratio(sde, system) -> np.ndarray:
    """Identified ``Gamma_ii`` at X(0) (no control) over the true ``sigma_i^2``, shape (m,) (1 is exact)."""
    m = system.n_states
    gam = np.diag(np.asarray(sde.diffusion(system.x0, np.zeros(int(sde.n_controls))), dtype=float).reshape(m, m))
    return gam / system.sigma ** 2


def diffusion_limit_ratio(sde, system) -> np.ndarray | None:
    """``IdentifiedSDE.diffusion_limit`` over the true ``sigma_i^2``, shape (m,); None for noise-free data."""
    if sde.diffusion_limit is None:
        return None
    return np.asarray(sde.diffusion_limit, dtype=float) / system.sigma ** 2


def resolved_row(tag: str, i: int, state: str, values):
    """The table row "Gamma_ii resolved from zero" of state ``i`` (``values``: 1 or 0 per seed)."""
    from .table import Row

    return Row.from_samples(f"{tag}: Gamma_{i + 1}{i + 1} resolved from zero ({state}, fraction of seeds)", values,
                            paper=None, definition="1 when the identified constant Gamma_ii exceeds the smallest "
                                                   "value the noisy data resolve from zero "
                                                   "(IdentifiedSDE.diffusion_identified)")


def support_score(sde, system) -> tuple[int, int, float]:
    """False-positive and false-negative drift terms (the control terms included: ``u1`` in the prey's equation
    is a false term) and the worst relative error of the true coefficients (a missed term counts as 100 %)."""
    fp = fn = 0
    worst = 0.0
    for i, true in enumerate(system.true_drift):
        got = dict(sde.drift_terms[i])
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


def pathwise_error(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """Mean over paths and time of |pred - true| per state, (m,); NaN when a path diverged."""
    return np.abs(pred - true).mean(axis=(0, 1))


def ensemble_error(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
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


def window_errors(res, reference, settle: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean |x - r| and |mean x - r| per state, each shape (m,), over the control stage after ``settle``.

    The true states at the control instants of ``res`` (a ``masmpc.run_closed_loop`` result) from time
    ``settle`` on; NaN when the run ended early.
    """
    m = res.x.shape[1]
    if res.error is not None:
        return np.full(m, np.nan), np.full(m, np.nan)
    keep = res.t >= settle - 1e-12
    r = np.asarray(reference, dtype=float)
    return np.abs(res.x[keep] - r).mean(axis=0), np.abs(res.x[keep].mean(axis=0) - r)

