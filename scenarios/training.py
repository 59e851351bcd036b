"""Training runs and identification: the models the controllers need, and the quality gate.

A training run is the plant with its TMD under a random damping probe (levels uniform in the damping
bounds, held ``probe_hold``), on its own draw of the scenario's load, after the same stationary warm-up as
every run. Its sensor record gives

* ``"sde"`` (:func:`train_sde`): the paper's SDE of the four sensors, :func:`masmpc.identify_sde` on
  windows of the record with the damping departure as the control (for ``paper_smpc``);
* ``"predictor"`` (:func:`train_predictor`): the output-only linear predictor with memory,
  :func:`masmpc.varx.identify_varx` on the sensors sampled every ``sample_dt`` with the damper force's
  departure ``u_k = -(c_k - c_nominal) sv_k`` as the known input (for ``lq`` and ``smpc``), the order chosen
  by the scenario's criterion over ``[min_order, max_order]``.

Quality gate (never worse than passive because of a bad fit). A model identified from one probe run can be
wrong in ways its own statistics do not show (a study found spectral radii that did not tell the bad fits
apart), and a controller evaluated on the model it was designed on always looks good. So the predictor is
also fitted, at the chosen order, on each half of the training record: the two half-models differ from the
full-record model about as much as the full-record model differs from the truth (each half has half the
data), and they did not see the other half. A controller designed on the full model is simulated in closed
loop, with its clipping and the bilinear damper force, on each half-model, against a passive run of the
same model on the same innovation draws. For ``lq`` the gate walks a ladder of force weights
``rho x (0.1, 1, 10, 100)`` and deploys the one whose worst predicted ratio to passive over the two
half-models is lowest, provided that worst ratio is below ``1 - gate`` (``training.gate``, default 0.01:
a predicted gain of at least 1 % on both halves); when none passes, the passive TMD is deployed and the
run's report says why. The ``smpc`` kind deploys when the default ``lq`` passes.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from masmpc import ControlError

from .errors import ScenarioError

__all__ = ["PredictorModel", "GateDecision", "train_sde", "train_predictor", "predictor_data"]

_GATE_STEPS = 3000  # closed-loop simulation length on each model, predictor steps (300 s at 0.1 s)
_GATE_PATHS = 2
_RHO_LADDER = (0.1, 1.0, 10.0, 100.0)


@dataclass(frozen=True)
class GateDecision:
    """The quality gate's verdict for one controller.

    Attributes
    ----------
    rho : float or None
        The force weight deployed (None: fall back to the passive TMD).
    reason : str
        Why, with the predicted ratios to passive on every model.
    ratios : dict of float to tuple of float
        Per tried ``rho``, the predicted RMS ratio (controlled / passive) on the full and the half models.
    """

    rho: float | None
    reason: str
    ratios: dict[float, tuple[float, ...]] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class PredictorModel:
    """The identified output-only predictor of a scenario and what the controllers need with it.

    Attributes
    ----------
    fit : masmpc.varx.VARXFit
        The identification result on the whole training record (order chosen by the criterion).
    halves : tuple of masmpc.varx.LinearPredictor
        The same order fitted on each half of the record (for the quality gate).
    y_scale : ndarray, shape (ny,)
        RMS of each output over the training record (m, m/s): the weights' scale.
    u_scale : float
        Force scale, N: ``(c_max - c_min) / 2 * RMS(sv)``.
    sv_weights, stroke_weights : ndarray, shape (ny,)
        ``sv = sv_weights' y`` (m/s) and ``stroke = stroke_weights' y`` (m).
    c_nominal, c_min, c_max : float
        Damping, N s/m.
    gate : float
        Predicted gain (fraction) the deployed controller must show on both half-models.
    deploy : bool
        Whether a clipped LQ with the default weights passes the gate (the ``smpc`` kind's condition).
    reason : str
    """

    fit: Any
    halves: tuple[Any, ...]
    y_scale: np.ndarray
    u_scale: float
    sv_weights: np.ndarray
    stroke_weights: np.ndarray
    c_nominal: float
    c_min: float
    c_max: float
    gate: float
    deploy: bool = True
    reason: str = ""
    default_decision: GateDecision | None = None

    @property
    def predictor(self):
        return self.fit.predictor

    def gate_lq(self, kind, ctx=None) -> GateDecision:
        """Walk the ``rho`` ladder of an ``lq`` kind (see the module docstring)."""
        ratios: dict[float, tuple[float, ...]] = {}
        models = (self.predictor, *self.halves)
        passive = [_closed_loop_rms(m, None, self, seed=i) for i, m in enumerate(models)]
        best, best_worst = None, np.inf
        for mult in _RHO_LADDER:
            rho = kind.rho * mult
            try:
                K = np.asarray(kind.design(self, rho).K)[0]
            except ControlError:  # no stabilising LQ at this weight: the gate rejects it
                ratios[rho] = (np.inf,) * len(models)
                continue
            r = tuple(_closed_loop_rms(m, K, self, seed=i) / passive[i] for i, m in enumerate(models))
            ratios[rho] = r
            worst = max(r[1:])
            if worst < best_worst:
                best, best_worst = rho, worst
        txt = "; ".join(f"rho {k:g}: " + ", ".join(f"{x:.3f}" for x in v) for k, v in ratios.items())
        if best is not None and best_worst < 1.0 - self.gate:
            return GateDecision(best, f"rho {best:g} (worst half-model ratio to passive {best_worst:.3f}; full, "
                                      f"halves per rho: {txt})", ratios)
        return GateDecision(None, f"no force weight is predicted to beat passive by {100 * self.gate:g} % on both "
                                  f"half-models (full, halves per rho: {txt})", ratios)


def _closed_loop_rms(model, K, pm: PredictorModel, *, seed: int) -> float:
    """RMS of the scaled roof displacement (the first output over its scale) of ``model`` under the clipped
    LQ ``K`` (None: passive), with the bilinear damper force; innovations from a fixed generator."""
    rng = np.random.default_rng(1000 + seed)
    nz, ny = model.n_states, model.n_outputs
    F, G, E, H = model.F, model.G, model.E, model.H
    chol = np.linalg.cholesky(model.noise_cov + 1e-300 * np.eye(ny))
    n_paths = _GATE_PATHS
    z = np.zeros((n_paths, nz))
    w = pm.sv_weights
    dc_lo, dc_hi = pm.c_min - pm.c_nominal, pm.c_max - pm.c_nominal
    burn = min(500, _GATE_STEPS // 3)
    acc, cnt = 0.0, 0
    e_all = rng.standard_normal((_GATE_STEPS, n_paths, ny)) @ chol.T
    for k in range(_GATE_STEPS):
        y = z @ H.T
        if K is None:
            u = np.zeros(n_paths)
        else:
            sv = y @ w
            u_star = -(z @ K)
            with np.errstate(divide="ignore", invalid="ignore"):
                dc = np.where(np.abs(sv) > 1e-12, -u_star / sv, 0.0)
            dc = np.clip(dc, dc_lo, dc_hi)
            u = -dc * sv
        z = z @ F.T + np.outer(u, G[:, 0]) + e_all[k] @ E.T
        if not np.all(np.isfinite(z)) or np.max(np.abs(z)) > 1e12:
            return np.inf
        if k >= burn:
            acc += float(np.sum((y[:, 0] / pm.y_scale[0]) ** 2))
            cnt += n_paths
    return float(np.sqrt(acc / cnt))


def predictor_data(y: np.ndarray, c: np.ndarray, *, c_nominal: float, sv_weights: np.ndarray,
                   every: int) -> tuple[np.ndarray, np.ndarray]:
    """Samples every ``every`` steps of the sensors ``y`` (n, ny) and the applied damping ``c`` (n,) -> the
    predictor's outputs (m, ny) and known inputs (m, 1), ``u_k = -(c_k - c_nominal) sv_k`` (N)."""
    ys = np.asarray(y)[::every]
    cs = np.asarray(c)[::every]
    u = -(cs - c_nominal) * (ys @ sv_weights)
    return ys, u[:, None]


def train_predictor(y: np.ndarray, c: np.ndarray, *, dt: float, spec, plant, sensors, rng, log) -> PredictorModel:
    """Identify the output-only predictor from a training record (see the module docstring).

    Parameters
    ----------
    y : ndarray, shape (n, 4)
        Sensor record at the master step ``dt`` (s), after the warm-up.
    c : ndarray, shape (n,)
        Applied damping, N s/m, same instants.
    spec : scenarios.TrainingSpec
    plant : structures.Plant
        Only its damping bounds and ``c_nominal`` are used (the controller stays model-agnostic).
    sensors : tuple of str
        Names of the outputs.
    """
    from masmpc.varx import identify_varx

    every = int(round(spec.sample_dt / dt))
    sv_w = np.array([0.0, -1.0, 0.0, 1.0])  # v_tmd - v_floor
    st_w = np.array([-1.0, 0.0, 1.0, 0.0])  # x_tmd - x_floor
    ys, us = predictor_data(y, c, c_nominal=plant.c_nominal, sv_weights=sv_w, every=every)
    orders = range(spec.min_order, spec.max_order + 1, max(1, (spec.max_order - spec.min_order) // 10))
    fit = identify_varx(ys, us, spec.sample_dt, orders=orders, criterion=spec.criterion,
                        validation=spec.validation)
    order = fit.order
    n = ys.shape[0]
    halves = []
    for part in (slice(0, n // 2), slice(n // 2, n)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            h = identify_varx(ys[part], us[part], spec.sample_dt, orders=[order], criterion=spec.criterion,
                              validation=spec.validation)
        halves.append(h.predictor)
    y_scale = np.sqrt(np.mean(ys**2, axis=0))
    if not np.all(y_scale > 0):
        raise ScenarioError(f"training: a sensor signal is identically zero ({dict(zip(sensors, y_scale, strict=True))})")
    sv_rms = float(np.sqrt(np.mean((ys @ sv_w) ** 2)))
    u_scale = 0.5 * (plant.c_max - plant.c_min) * sv_rms
    pm = PredictorModel(fit=fit, halves=tuple(halves), y_scale=y_scale, u_scale=u_scale, sv_weights=sv_w,
                        stroke_weights=st_w, c_nominal=plant.c_nominal, c_min=plant.c_min, c_max=plant.c_max,
                        gate=spec.gate)
    from .controllers.predictive import LQ

    decision = pm.gate_lq(LQ(label="gate"))
    pm = PredictorModel(**{**pm.__dict__, "deploy": decision.rho is not None, "reason": decision.reason,
                           "default_decision": decision})
    log(f"  predictor: order {order} ({spec.criterion}) at {spec.sample_dt:g} s, {n} samples; gate: "
        f"{decision.reason}")
    return pm


def train_sde(y: np.ndarray, c: np.ndarray, *, dt: float, spec, c_nominal: float, rng, log):
    """The paper's SDE of the four sensors from a training record (``y`` (n, 4), ``c`` (n,) N s/m)."""
    from masmpc import identify_sde
    from masmpc.library import Library

    L = int(round(spec.window / dt))
    first = int(round(spec.skip / dt))
    n_win = (y.shape[0] - 1 - first) // L
    if n_win < 2:
        raise ScenarioError(f"training.duration: expected room for 2 windows of {spec.window:g} s after "
                            f"{spec.skip:g} s, got {y.shape[0] * dt:g} s of record")
    idx = first + np.arange(n_win)[:, None] * L + np.arange(L + 1)[None, :]
    x = y[idx]  # (n_windows, L + 1, 4): consecutive windows share their end sample
    u = (c[idx[:, :-1]] - c_nominal)[..., None]  # damping departure held over each step, N s/m
    log(f"  training (sde): {n_win} windows of {spec.window:g} s")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # duplicate library columns are dropped
        return identify_sde(x, dt, u=u, library=Library.polynomial(degree=1), rng=rng)
