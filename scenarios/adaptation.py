"""Online adaptation of the clipped LQ on the output-only predictor: the pieces of the ``adaptive_lq`` kind
(:mod:`scenarios.controllers.adaptive`).

* :class:`SampleRing`: the predictor's samples of the last ``window`` seconds (outputs and known input, as
  :func:`scenarios.training.predictor_data` makes them), a fixed-size ring: memory bounded by the window,
  not by the length of the service;
* :class:`InnovationMonitor`: a model's one-step prediction errors ``e_k = y_k - E[y_k | past]`` of the
  :data:`WATCHED` outputs (the floor's), normalised ``NIS_k = e_k' Sigma^-1 e_k`` by the covariance
  ``Sigma`` of its own errors over a reference window (its first ``detect_window`` on watch) and averaged
  over the last ``n`` samples; :func:`nis_threshold` is the bound on that average (chi-square: F against
  an estimated covariance) on the effective sample counts of :func:`nis_inflation`;
* :func:`window_nis` and :func:`cross_fitted_cov`: the same errors over a block of samples, normalised by
  the model's out-of-sample covariance (its half-record models' errors on the other half): the check of a
  candidate model on the latest data before it is swapped in;
* :func:`reidentify`: the job run off the control path (a worker process): the gated
  :class:`scenarios.predictor_model.PredictorModel` from a copy of the ring
  (:func:`scenarios.training.predictor_model_from_samples`: fits, halves, input check, quality gate on the
  halves of the window), the LQ design of the gate's choice (:class:`Design`), and when the gate refuses, the
  verdict on the design in service (:class:`Outcome`).

The false-alarm rate of the thresholds: the mean of ``n`` independent chi-square(m) values is chi-square(n
m) / n, so ``nis_threshold(m, n, alpha)`` is exceeded with probability ``alpha`` per test under the model;
against a covariance estimated from ``r`` samples the mean over ``m`` is F(n m, r m), and
``nis_threshold(m, n, alpha, reference=r)`` its bound. The running mean is tested at every sample: by the
union bound the alarms per hour under an unchanged load and building are at most ``alpha x 3600 /
sample_dt`` (1e-6 at 0.2 s: at most 0.018 an hour). Both assume white errors; the innovations of an
identified model are not exactly white (what that does on the benchmark: ``docs/decisions.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["WATCHED", "Design", "InnovationMonitor", "Outcome", "SampleRing", "cross_fitted_cov", "nis_inflation",
           "nis_threshold", "one_step_errors", "record_seconds", "reidentify", "watched", "window_nis"]


#: The outputs whose innovations are watched: the TMD floor's displacement and velocity (outputs 0 and 1 of
#: ``[x_floor, v_floor, x_tmd, v_tmd]``). The TMD's own outputs carry the part of the damper's force the
#: predictor's input does not model (the bilinear ``dc (sv(t) - sv_k)`` over the hold), whose size the
#: controller itself sets: their errors grow with the commanded departure, so in closed loop their NIS rises
#: without any change of the load or the building. The floor's (its mass is the building's) do not.
WATCHED = (0, 1)
_W = np.array(WATCHED)


class SampleRing:
    """The last ``capacity`` predictor samples ``(y_k, u_k)`` in a fixed ring.

    Parameters
    ----------
    capacity : int
        Samples kept (the window over the sample interval).
    ny : int
        Outputs per sample.
    """

    def __init__(self, capacity: int, ny: int):
        self.capacity = int(capacity)
        self._y = np.zeros((self.capacity, int(ny)))
        self._u = np.zeros(self.capacity)
        self._next = 0  # index of the next write
        self._count = 0

    def __len__(self) -> int:
        return self._count

    def append(self, y, u: float) -> None:
        """Add sample ``y`` (ny,) (m, m/s) with its input ``u`` (N); the oldest falls out when full."""
        self._y[self._next] = y
        self._u[self._next] = u
        self._next = (self._next + 1) % self.capacity
        self._count = min(self._count + 1, self.capacity)

    def arrays(self, last: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the last ``last`` samples (default all), oldest first: ``ys`` (n, ny), ``us`` (n, 1)."""
        n = self._count if last is None else min(int(last), self._count)
        idx = (self._next - n + np.arange(n)) % self.capacity
        return self._y[idx].copy(), self._u[idx][:, None].copy()


def nis_threshold(ny: int, n: float, false_alarm: float, *, reference: float | None = None) -> float:
    """The bound on the mean of ``n`` NIS values of ``ny`` watched outputs exceeded with probability
    ``false_alarm`` under unchanged conditions.

    With a known covariance (``reference`` None) the mean is chi-square(n ny) / n: the ``1 - false_alarm``
    quantile of that. With the covariance estimated from ``reference`` samples
    (:class:`InnovationMonitor`) the mean over ``ny`` is about F(n ny, reference ny): ``ny`` times that
    quantile (both: white errors of a stationary regime; for errors that are not, ``n`` and ``reference``
    are the effective sample counts, :func:`nis_inflation`).
    """
    from scipy.stats import chi2, f

    n, ny = float(n), int(ny)
    if reference is None:
        return float(chi2.isf(float(false_alarm), n * ny)) / n
    return ny * float(f.isf(float(false_alarm), n * ny, float(reference) * ny))


def _one_step(predictor, noise_cov=None):
    """``(A_flat (ny, p ny), B_flat (ny, p nu), inv)`` of ``predictor``: the prediction of ``y_k`` is
    ``A_flat [y_{k-1}; ..; y_{k-p}] + B_flat [u_{k-1}; ..; u_{k-p}]`` (newest first); ``inv`` (m, m) is the
    inverse of the covariance of the :data:`WATCHED` outputs (m of them) in ``noise_cov`` (default the
    predictor's innovation covariance)."""
    A, B = np.asarray(predictor.A), np.asarray(predictor.B)
    p, ny, nu = A.shape[0], A.shape[1], B.shape[2]
    S = np.asarray(predictor.noise_cov if noise_cov is None else noise_cov)[np.ix_(_W, _W)]
    return A.transpose(1, 0, 2).reshape(ny, p * ny), B.transpose(1, 0, 2).reshape(ny, p * nu), _inverse(S)


def _inverse(S: np.ndarray) -> np.ndarray:
    """The inverse of a covariance (m, m), regularised by 1e-12 of its mean variance."""
    m = S.shape[0]
    return np.linalg.pinv(S + 1e-12 * np.trace(S) / m * np.eye(m))


def one_step_errors(predictor, ys: np.ndarray, us: np.ndarray) -> np.ndarray:
    """``predictor``'s one-step prediction errors of the samples ``ys`` (n, ny) with inputs ``us`` (n, nu),
    oldest first: one row per sample with a full past in the block, shape (n - p, ny)."""
    Af, Bf, _inv = _one_step(predictor)
    p = int(predictor.order)
    n = ys.shape[0]
    if n <= p:
        return np.zeros((0, ys.shape[1]))
    rows = np.arange(p, n)[:, None] - np.arange(1, p + 1)[None, :]  # (m, p), newest first
    return ys[p:] - ys[rows].reshape(n - p, -1) @ Af.T - us[rows].reshape(n - p, -1) @ Bf.T


def window_nis(predictor, ys: np.ndarray, us: np.ndarray, noise_cov=None) -> np.ndarray:
    """NIS of the :data:`WATCHED` outputs' :func:`one_step_errors` with covariance ``noise_cov`` (default the
    predictor's), shape (n - p,)."""
    e = one_step_errors(predictor, ys, us)[:, _W]
    inv = _one_step(predictor, noise_cov)[2]
    return np.einsum("ka,ab,kb->k", e, inv, e)


def cross_fitted_cov(halves, ys: np.ndarray, us: np.ndarray) -> np.ndarray:
    """The out-of-sample innovation covariance of a model of the record ``ys`` (n, ny), ``us`` (n, nu): the
    one-step errors of each half-record model (``halves``: fitted on the first and on the second half) on
    the other half, pooled, shape (ny, ny)."""
    n = ys.shape[0]
    e = np.concatenate([one_step_errors(halves[0], ys[n // 2:], us[n // 2:]),
                        one_step_errors(halves[1], ys[:n // 2], us[:n // 2])])
    return e.T @ e / max(1, e.shape[0])


def nis_inflation(nis: np.ndarray, n: int, ny: int = len(WATCHED)) -> float:
    """How many times the relative variance of the mean of ``n`` consecutive values of the NIS series ``nis``
    exceeds that of white chi-square(ny) values, ``2 / (ny n)`` (at least 1): ``var(NIS) / mean(NIS)^2 x ny / 2
    x (1 + 2 sum_k (1 - k/n) r_k)`` over the lags k < n (at most a quarter of the series), ``r_k`` the series'
    autocorrelation (relative: the monitor normalises by its own reference, whatever the scale of the
    covariance ``nis`` was computed with). ``n`` over it is the effective number of independent samples of a
    mean of ``n``: the innovations of an identified model are neither white nor Gaussian (their size follows
    the load's envelope)."""
    x = np.asarray(nis, dtype=float)
    mean = float(np.mean(x)) if x.size else 0.0
    x = x - mean
    var = float(x @ x) / max(1, x.size)
    if x.size < 8 or var <= 0.0 or mean <= 0.0:
        return 1.0
    lags = min(int(n), x.size // 4)
    r = np.array([float(x[:-k] @ x[k:]) / (x.size * var) for k in range(1, lags)])
    tau = 1.0 + 2.0 * float(np.sum((1.0 - np.arange(1, lags) / int(n)) * r)) if lags > 1 else 1.0
    return max(1.0, var / mean**2 * ny / 2.0 * tau)


class InnovationMonitor:
    """The running mean of a model's NIS over the last ``n`` samples, against its own reference window.

    The watched errors of the first ``reference`` samples after the model was put on watch (deployed, or
    identified while none is) give their covariance ``Sigma_ref``: the regime the model works in (a
    deployed design's own closed loop, whose errors are larger than the open-loop data's it was fitted on,
    see ``docs/decisions.md``). From then on each sample's ``NIS_k = e_k' Sigma_ref^-1 e_k`` enters the
    running mean (the reference samples' own values first, so the mean is defined at once); under
    unchanged conditions its mean over ``n`` samples over ``m`` is distributed about as F(m n, m reference)
    (:func:`nis_threshold`) for white errors; :attr:`inflation` is :func:`nis_inflation` of the reference
    window's NIS (their scatter in the model's regime).

    Parameters
    ----------
    predictor : masmpc.varx.LinearPredictor
        The watched model (order p, ny outputs, one input).
    n : int
        Samples averaged.
    reference : int
        Samples of the reference window.
    """

    def __init__(self, predictor, n: int, *, reference: int):
        self.order = int(predictor.order)
        self._Af, self._Bf, _inv = _one_step(predictor)
        self._ref = np.zeros((int(reference), len(WATCHED)))
        self._n_ref = 0
        self._inv = None
        self.inflation = 1.0  # nis_inflation of the reference window (once it is complete)
        self._vals = np.zeros(int(n))
        self._next, self._count, self._sum = 0, 0, 0.0

    @property
    def calibrated(self) -> bool:
        """Whether the reference window is complete (the mean is tested from then on)."""
        return self._inv is not None

    def _push(self, v: float) -> None:
        self._sum += v - self._vals[self._next]
        self._vals[self._next] = v
        self._next = (self._next + 1) % self._vals.size
        self._count = min(self._count + 1, self._vals.size)

    def update(self, y_past: np.ndarray, u_past: np.ndarray, y: np.ndarray) -> float:
        """Add the sample ``y`` (ny,) predicted from ``y_past`` (p, ny) and ``u_past`` (p,) (oldest first,
        ending at the previous sample); returns the running mean NIS (NaN until it is defined)."""
        e = (y - self._Af @ y_past[::-1].ravel() - self._Bf @ u_past[::-1])[_W]
        if self._inv is None:
            self._ref[self._n_ref] = e
            self._n_ref += 1
            if self._n_ref == self._ref.shape[0]:
                self._inv = _inverse(self._ref.T @ self._ref / self._n_ref)
                nis = np.einsum("ka,ab,kb->k", self._ref, self._inv, self._ref)
                self.inflation = nis_inflation(nis, self._vals.size)
                for v in nis[-self._vals.size:]:
                    self._push(float(v))
            return self.mean
        self._push(float(e @ self._inv @ e))
        return self.mean

    @property
    def mean(self) -> float:
        """The mean NIS over the last ``n`` samples (NaN until there are ``n``)."""
        if self._count < self._vals.size:
            return math.nan
        self._sum = float(np.sum(self._vals)) if self._next == 0 else self._sum  # bound the round-off drift
        return self._sum / self._vals.size


@dataclass(frozen=True, eq=False)
class Design:
    """A clipped LQ design on an identified predictor.

    Attributes
    ----------
    predictor : masmpc.varx.LinearPredictor
        The model of the design's order (identified on the whole window).
    K : ndarray, shape (nz,)
        The gain: desired force departure ``u* = -K z`` (N) on the predictor's companion state.
    order : int
    rho : float
        The force weight the gate chose.
    predicted : float
        The gate's mean cross-fitted predicted RMS ratio to passive of the design.
    noise_cov : ndarray, shape (ny, ny)
        The covariance its innovations are normalised by in service: :func:`cross_fitted_cov` of its order on
        the data it was identified on (the in-sample covariance of the fit understates the errors on new
        data, by the estimation error of a window of minutes).
    inflation : float
        :func:`nis_inflation` of its NIS on that data over ``detect`` samples: the detector's sample counts
        are divided by it.
    seconds : float
        The record its model was identified on (:func:`record_seconds`), s: the weight of its evidence against
        a later window's verdict (:func:`reidentify`).
    """

    predictor: object
    K: np.ndarray
    order: int
    rho: float
    predicted: float
    noise_cov: np.ndarray
    inflation: float = 1.0
    seconds: float = 0.0


def record_seconds(fit) -> float:
    """The record a :class:`masmpc.varx.VARXFit` was identified on, s: its regression rows and the order's
    samples of past before the first, times ``dt`` (the same for every order of one record)."""
    return float(fit.n_rows + fit.predictor.order) * float(fit.predictor.dt)


@dataclass(frozen=True, eq=False)
class Outcome:
    """The result of a re-identification (:func:`reidentify`).

    Attributes
    ----------
    design : Design or None
        The gate's design, None when the gate refused.
    reason : str
        The gate's verdict (or the failure).
    keep : bool
        When the gate refused: whether the design in service still passes its check on the recent data.
    seconds : float
        Wall time of the job, s.
    watch : (LinearPredictor, ndarray, float) or None
        The identified model of the gate's order (its smallest candidate when it refused), its
        :func:`cross_fitted_cov` and :func:`nis_inflation`: whose innovations are watched while no design is
        deployed, so that a change is detected also then (None when the identification failed).
    """

    design: Design | None
    reason: str
    keep: bool = False
    seconds: float = 0.0
    watch: tuple | None = None


def watched(predictor, halves, ys: np.ndarray, us: np.ndarray, detect: int) -> tuple:
    """``(predictor, cross-fitted covariance, inflation)`` of a model of the record ``ys``, ``us`` for the
    detector (:func:`cross_fitted_cov`, :func:`nis_inflation` over ``detect`` samples)."""
    cov = cross_fitted_cov(halves, ys, us)
    return predictor, cov, nis_inflation(window_nis(predictor, ys, us, cov), detect)


def reidentify(ys: np.ndarray, us: np.ndarray, *, spec, c_nominal: float, c_min: float, c_max: float,
               sensors, Q, rho: float, current: Design | None, detect: int, entry: float | None = None,
               keep_below: float | None = None, changed: bool = False, full: float | None = None) -> Outcome:
    """The re-identification job (module docstring): the gated model from the samples ``ys`` (n, ny),
    ``us`` (n, 1) (:func:`scenarios.training.predictor_model_from_samples` with ``spec``), the gate of the LQ
    kind with output weights ``Q`` and force weight ``rho``, and its design.

    A new design is put in service only when its cross-fitted score is also below ``1 - entry`` (default
    ``spec.gate``): the gate's prediction is optimistic on the mean (``docs/decisions.md``, the gate's
    calibration), so a design must promise more than the bare 1 %. When the gate passes a design and another
    is in service, the one in service is predicted on the new window's half-models of every order and kept
    when it is predicted at least as good as the new design's cross-fitted score (a design of a longer or
    steadier record is not given up for a worse one). When the gate refuses (or passes a design above the
    entry bar) and a design is in service, that design is predicted on the new window's half-models of every
    order, both halves (:func:`scenarios.gate.predicted_ratios`: models that were not fitted on the data it
    was designed on). On a routine refit it is kept while its mean predicted ratio to passive is below
    ``keep_below`` (default ``1 - spec.gate``): a window recorded under the design's own closed loop sees the
    damper only through the dither and can judge the design in service pessimistically, so such a verdict
    withdraws it only when it is predicted to lose. After a detected change (``changed``: the reassessment
    the change launched) the conditions the design was made in no longer hold, and it re-qualifies as a new
    design would (kept only while predicted below ``1 - entry``), unless its model was identified on a longer
    record than the window's (``Design.seconds``: the training's hour against a window of at most
    ``window`` s): a shorter record overrules a longer one only at ``keep_below``. A window shorter than the
    record of the design in service, or than ``full`` (the longest window, s) if that is shorter, neither
    replaces nor withdraws it (its half-models are of minutes: a reassessment launched soon after the start
    of service judges an hour's design on them otherwise). When the known input is not informative on
    the window (the gate's step 0) no model of the damper's effect can judge it: it is kept, and its
    innovations stay watched. A failure of the identification is returned as a refusal (``keep``: as for an
    uninformative input)."""
    import time

    from .controllers.predictive import LQ
    from .gate import predicted_ratios
    from .training import predictor_model_from_samples

    start = time.perf_counter()
    try:
        seconds = ys.shape[0] * float(spec.sample_dt)
        if current is not None and full is not None and seconds < min(current.seconds, float(full)) - 1e-6:
            # nothing to identify: the verdict is known before the fit (its model would not be watched either,
            # a design stays in service)
            return Outcome(None, f"the window ({seconds:g} s) is shorter than the record of the design in service "
                                 f"({min(current.seconds, float(full)):g} s): it neither replaces nor withdraws it",
                           keep=True, seconds=time.perf_counter() - start)
        pm = predictor_model_from_samples(ys, us, spec=spec, c_nominal=c_nominal, c_min=c_min, c_max=c_max,
                                          sensors=tuple(sensors), log=lambda _m: None)
        watch = watched(pm.predictor, pm.halves[pm.order], ys, us, detect)
        kind = LQ(label="gate", Q=tuple(Q), rho=float(rho))
        decision = pm.default_decision if kind == LQ(label="gate") else pm.gate_lq(kind)
        evals = [m for q in sorted(pm.halves) for m in pm.halves[q]]
        score = math.inf if decision.rho is None else float(np.mean(decision.ratios[(decision.order, decision.rho)]))
        bar = 1.0 - (pm.gate if entry is None else float(entry))
        reason = decision.reason
        if decision.rho is not None and not score < bar:
            reason = f"{reason}; a design must be predicted below {bar:.3f} to be put in service"
        r = math.nan
        if current is not None and pm.informative[0]:  # the design in service on the new half-models
            r = float(np.mean(predicted_ratios(evals, [(current.order, current.K)], pm)[:, 0]))
        if decision.rho is not None and score < bar:
            if current is not None and r <= score:  # the better of the two on the same models
                return Outcome(None, f"{reason}; the design in service (order {current.order}, rho {current.rho:g}) "
                                     f"predicted {r:.3f} on the new half-models, at least as good: kept", keep=True,
                               seconds=time.perf_counter() - start, watch=watch)
            K = np.asarray(kind.design(pm, decision.rho, order=decision.order).K)[0]
            _pred, cov, inflation = watched(pm.predictor_of(decision.order), pm.halves[decision.order], ys, us,
                                            detect)
            design = Design(pm.predictor_of(decision.order), K, decision.order, decision.rho, score, cov, inflation,
                            record_seconds(pm.fits[decision.order]))
            return Outcome(design, reason, seconds=time.perf_counter() - start, watch=watch)
        if current is None or not pm.informative[0]:
            return Outcome(None, reason, keep=current is not None, seconds=time.perf_counter() - start, watch=watch)
        # after a change the design re-qualifies at the entry bar, unless its own record is the longer one
        requalify = changed and not current.seconds > record_seconds(pm.fit)
        keep = r < (bar if requalify else 1.0 - pm.gate if keep_below is None else float(keep_below))
        verdict = (f"the design in service (order {current.order}, rho {current.rho:g}) predicted {r:.3f} on the "
                   f"new half-models: {'kept' if keep else 'withdrawn'}")
        return Outcome(None, f"{reason}; {verdict}", keep=keep, seconds=time.perf_counter() - start, watch=watch)
    except Exception as exc:  # noqa: BLE001 -- a failed identification refuses, it does not stop the run
        return Outcome(None, f"identification failed: {type(exc).__name__}: {exc}", keep=current is not None,
                       seconds=time.perf_counter() - start)
