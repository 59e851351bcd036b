"""Identification of linear stochastic predictors with memory (VARX / ARX innovations form) from data.

:func:`identify_varx` fits the one-step predictor of :class:`masmpc.predictor.LinearPredictor`::

    y_{k+1} = sum_{i<p} A_i y_{k-i} + sum_{i<p} B_i u_{k-i} + e_{k+1}

to measured outputs ``y`` and known inputs ``u`` (``u_k`` held over ``[t_k, t_{k+1})``), by either

* ``method="ridge"``: least squares with a Tikhonov penalty, the order p chosen over a range by a stated
  criterion (held-out one-step error, BIC or AIC), the ridge weight given or chosen on the held-out part;
* ``method="sparse"``: the paper's spike-and-slab prior (:func:`masmpc.gibbs.spike_slab`) on the lagged
  regressors of the largest order, one regression per output on the same sufficient statistics, so that
  which lags and which channels matter is decided by the posterior inclusion probabilities.

Why a VARX: the steady-state Kalman predictor of a linear system driven by white noise and measured with
white noise is an innovations model (Ljung, *System Identification*, 2nd ed., 1999, section 4.3); its
predictor ``y_{k+1|k}`` is a linear filter of the past outputs and inputs whose weights decay like the
powers of ``A - K C``, so a long enough VARX approximates it (high-order ARX models converge to the true
system and noise model as the order grows with the data: Ljung & Wahlberg, Adv. Appl. Prob. 24 (1992) 412).
A coloured load is one more linear filter in the loop: its poles become the predictor's, so the model
"knows" the load and a controller on it anticipates it.

Decisions:

* **Scaling.** Signals are divided by their per-channel RMS before the fit (``scale=True``), so the ridge
  weight is unit-free: the penalty is ``ridge * N * ||theta||^2`` on unit-RMS regressors, i.e. ``ridge`` is
  relative to the regressors' mean square. The returned model is in physical units.
* **Same rows for every order.** All orders are scored on the targets ``y_t, t >= p_max`` (the same
  sample for every candidate, as order-selection criteria assume); everything comes from the sufficient
  statistics of the largest regressor, ``Phi^T Phi``, ``Phi^T Y``, ``Y^T Y`` of the training and the
  held-out parts, and one eigendecomposition per order serves every ridge value.
* **Held-out part.** The last ``validation`` fraction of each record (in time: a random split of rows
  would leak the neighbouring samples of an autocorrelated record). Past windows of the first held-out
  targets reach back into the training part, which is causal and uses no held-out target.
* **Refit.** With ``refit=True`` the chosen order and ridge are refitted on all rows; ``validation_error``
  is always that of the model fitted on the training part alone (an honest held-out figure).
* **Innovations covariance.** The residual covariance with the degrees-of-freedom correction
  ``N / (N - K)`` (K regressors per equation), unbiased for least squares.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from .errors import IdentificationError
from .gibbs import SpikeSlabPrior, spike_slab
from .kramers_moyal import nonfinite_at
from .predictor import LinearPredictor

__all__ = ["LinearPredictor", "PredictionErrors", "VARXFit", "identify_varx", "validate"]

_RIDGE_GRID = tuple(10.0 ** e for e in range(-9, 0))  # ridge="auto": relative Tikhonov weights tried
CHUNK_ROWS = 4096  # regression rows built at a time for long records (peak memory CHUNK_ROWS x K floats)
EXACT_ROWS = 20_000  # records up to this many rows are summed in one product


# --------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class PredictionErrors:
    """Multi-step prediction errors of a predictor on data, normalised by the signals' variance.

    Attributes
    ----------
    horizons : tuple of int
        Prediction horizons h (steps of ``dt``).
    ratio : ndarray, shape (n_horizons, ny)
        ``mean((y_{k+h} - yhat_{k+h|k})^2) / var(y)`` per horizon and output, over every start k (the same
        starts for every horizon); 0 is perfect, 1 is no better than predicting the mean, above 1 worse.
    n_starts : int
        Number of prediction starts pooled.
    output_names : tuple of str
    """

    horizons: tuple[int, ...]
    ratio: np.ndarray
    n_starts: int
    output_names: tuple[str, ...]

    @property
    def mean_ratio(self) -> np.ndarray:
        """Mean over outputs of :attr:`ratio`, shape (n_horizons,)."""
        return self.ratio.mean(axis=1)

    @property
    def worst(self) -> float:
        """Largest ratio over horizons and outputs."""
        return float(self.ratio.max())

    def __str__(self) -> str:
        head = "h     " + " ".join(f"{n:>10s}" for n in self.output_names)
        rows = [f"{h:<5d} " + " ".join(f"{r:10.2e}" for r in row) for h, row in zip(self.horizons, self.ratio,
                                                                                        strict=True)]
        return "\n".join([head, *rows])


@dataclass(frozen=True, eq=False)
class VARXFit:
    """The result of :func:`identify_varx`.

    Attributes
    ----------
    predictor : LinearPredictor
        The identified model (physical units; ``y_scale``/``u_scale`` set to the training RMS).
    order : int
        Its order p (for ``method="sparse"``: the largest active lag + 1).
    method : str
        ``"ridge"`` or ``"sparse"``.
    criterion : str
        The order criterion used (``"validation"``, ``"bic"``, ``"aic"``; ``"sparse"`` for the sampler).
    scores : dict of int to float
        Criterion value per candidate order (lower is better; empty for ``method="sparse"``). For
        ``"validation"``: the held-out one-step mean square error of the scaled outputs, averaged over
        outputs; for BIC/AIC: ``N log det(Sigma) + penalty * n_parameters`` on the training part.
    ridge : float or None
        Relative ridge weight used (None for ``method="sparse"``, whose shrinkage is the slab).
    validation_error : PredictionErrors or None
        Errors on the held-out part of the model fitted on the training part (None without a held-out part).
    n_active : int
        Number of nonzero coefficients in A and B.
    active_lags : tuple of int
        Lags i with a nonzero ``A_i`` or ``B_i``.
    pip : ndarray, shape (ny, K) or None
        Posterior inclusion probability of every lagged regressor (``method="sparse"``), columns ordered by
        lag then channel (outputs then inputs).
    n_rows : int
        Regression rows used for the returned predictor.
    timings : dict
        Seconds spent in ``statistics``, ``selection`` (or ``sampling``) and ``validation``.

    For ``method="ridge"`` the fit keeps what :meth:`sample_predictors` needs: the ridge is the posterior
    mean under a Gaussian prior, so the coefficients' posterior is Gaussian too.
    """

    predictor: LinearPredictor
    order: int
    method: str
    criterion: str
    scores: dict
    ridge: float | None
    validation_error: PredictionErrors | None
    n_active: int
    active_lags: tuple[int, ...]
    pip: np.ndarray | None = None
    n_rows: int = 0
    timings: dict = field(default_factory=dict)
    posterior: dict | None = field(default=None, repr=False, compare=False)

    def sample_predictors(self, n: int, *, rng=None) -> tuple[LinearPredictor, ...]:
        """``n`` predictors drawn from the coefficients' posterior (``method="ridge"``).

        The ridge estimate ``Theta = (G + r N I)^-1 Phi' Y`` (scaled signals, ``G = Phi' Phi`` over the ``N``
        rows fitted on) is the posterior mean under the prior ``theta_j ~ N(0, Sigma_jj / (r N) I)``; the
        posterior of the coefficient matrix is matrix-normal, ``vec(Theta) ~ N(vec(Theta), Sigma (x) (G + r N
        I)^-1)`` with ``Sigma`` the innovations covariance. Each draw keeps the fit's ``noise_cov`` and
        scales. This is the estimation uncertainty of the model class, not its misspecification.

        Parameters
        ----------
        n : int
            Number of draws (>= 1).
        rng : numpy.random.Generator or int, optional

        Returns
        -------
        tuple of LinearPredictor
        """
        post = self.posterior
        if post is None:
            raise IdentificationError(f"sample_predictors: expected a ridge fit, got method={self.method!r}")
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise IdentificationError(f"n: expected an integer >= 1, got {n!r}")
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        L, Theta, root = post["chol"], post["Theta"], post["root"]
        out = []
        for _ in range(int(n)):
            xi = gen.standard_normal(Theta.shape)
            draw = Theta + sla.solve_triangular(L.T, xi, lower=False) @ root.T
            out.append(_predictor(draw, post["p"], post["ny"], post["nu"], post["sy"], post["su"], post["Sigma"],
                                  post["dt"], post["names"]))
        return tuple(out)

    def describe(self) -> str:
        """A short text summary: method, order, shrinkage, size, stability and held-out errors."""
        m = self.predictor
        ridge = "slab" if self.ridge is None else f"{self.ridge:.0e}"
        lines = [f"VARX({self.order}) by {self.method} ({self.criterion}), ridge {ridge}: {m.n_outputs} outputs, "
                 f"{m.n_controls} inputs, {self.n_active} nonzero coefficients on {len(self.active_lags)} lags, "
                 f"nz = {m.n_states}, spectral radius {m.spectral_radius:.4f}, {self.n_rows} rows"]
        if self.validation_error is not None:
            lines += ["held-out prediction error / variance:", str(self.validation_error)]
        return "\n".join(lines)


# --------------------------------------------------------------------------- validation of inputs
def _as_records(name: str, a, n_cols: int | None = None) -> np.ndarray:
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise IdentificationError(f"{name}: expected a numeric array of shape (n, channels) or "
                                  "(n_records, n, channels)") from None
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[2] < 1:
        raise IdentificationError(f"{name}: expected shape (n, channels) or (n_records, n, channels), got "
                                  f"{np.shape(a)}")
    bad = nonfinite_at(arr)
    if bad is not None:
        raise IdentificationError(f"{name}: expected finite values, got NaN or inf (first at index {bad})")
    return arr


def _data(y, u):
    """``y (R, n, ny)`` and ``u (R, n, nu)`` (u padded by one unused sample if given with n - 1 rows)."""
    Y = _as_records("y", y)
    R, n, ny = Y.shape
    if u is None:
        return Y, np.zeros((R, n, 0))
    U = _as_records("u", u)
    if U.shape[0] != R or U.shape[1] not in (n, n - 1):
        raise IdentificationError(f"u: expected shape ({R}, {n} or {n - 1}, nu) to match y of shape "
                                  f"{Y.shape} (u[k] applied over [t_k, t_k+1)), got {U.shape}")
    if U.shape[1] == n - 1:
        U = np.concatenate([U, np.zeros((R, 1, U.shape[2]))], axis=1)
    return Y, U


def _rms(name: str, X: np.ndarray, n_used: int) -> np.ndarray:
    s = np.sqrt(np.mean(X[:, :n_used] ** 2, axis=(0, 1)))
    bad = np.flatnonzero(~(s > 0))
    if bad.size:
        raise IdentificationError(f"{name}: channel {int(bad[0])} is identically zero; expected a varying signal")
    return s


def check_orders(orders) -> tuple[int, ...]:
    try:
        o = sorted({int(p) for p in orders})
        ok = all(float(p) == int(p) for p in orders)
    except (TypeError, ValueError):
        raise IdentificationError(f"orders: expected an iterable of integers >= 1, got {orders!r}") from None
    if not o or not ok or o[0] < 1:
        raise IdentificationError(f"orders: expected a non-empty set of integers >= 1, got {orders!r}")
    return tuple(o)


def _check_fraction(validation) -> float:
    if not (isinstance(validation, int | float | np.floating) and 0 <= validation < 0.9):
        raise IdentificationError(f"validation: expected a held-out fraction in [0, 0.9), got {validation!r}")
    return float(validation)


def check_ridge(ridge):
    if isinstance(ridge, str):
        if ridge != "auto":
            raise IdentificationError(f"ridge: expected a number >= 0 or 'auto', got {ridge!r}")
        return _RIDGE_GRID
    if not (isinstance(ridge, int | float | np.floating) and math.isfinite(ridge) and ridge >= 0):
        raise IdentificationError(f"ridge: expected a number >= 0 or 'auto', got {ridge!r}")
    return (float(ridge),)


# --------------------------------------------------------------------------- regressors
def _lagged(S: np.ndarray, p: int, t0: int, t1: int) -> tuple[np.ndarray, np.ndarray]:
    """Regressors and targets of one record for targets ``t0 <= t < t1``.

    ``S (n, d)`` holds ``[y, u]``; the row of target t is ``[s_{t-1}, s_{t-2}, ..., s_{t-p}]`` flattened
    (lag-major: lag 0 outputs then inputs, lag 1 ...). Returns ``Phi (t1 - t0, p d)``.
    """
    win = np.lib.stride_tricks.sliding_window_view(S[t0 - p:t1 - 1], p, axis=0)  # (t1-t0, d, p), oldest first
    return win[:, :, ::-1].transpose(0, 2, 1).reshape(t1 - t0, -1)


def add_rows(S: np.ndarray, ny: int, p: int, t0: int, t1: int, acc, chunk: int) -> None:
    """Add the statistics of the targets ``t0 <= t < t1`` of ``S (n, d) = [y, u]`` (:func:`_lagged`) to
    ``acc = [G, C, YY]`` in place, ``chunk`` rows at a time (peak memory ``O(chunk p d)``)."""
    for a in range(t0, t1, chunk):
        b = min(a + chunk, t1)
        Phi = _lagged(S, p, a, b)
        Y = S[a:b, :ny]
        acc[0] += Phi.T @ Phi
        acc[1] += Phi.T @ Y
        acc[2] += Y.T @ Y


def _stats(Ss: np.ndarray, ny: int, p: int, bounds) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Sufficient statistics ``(Phi^T Phi, Phi^T Y, Y^T Y, N)`` over records for target ranges ``bounds``.

    A record's rows are summed in one product up to ``EXACT_ROWS`` rows, in chunks of ``CHUNK_ROWS`` above.
    """
    K = p * Ss.shape[2]
    acc = [np.zeros((K, K)), np.zeros((K, ny)), np.zeros((ny, ny))]
    n = 0
    for S, (t0, t1) in zip(Ss, bounds, strict=True):
        if t1 <= t0:
            continue
        add_rows(S, ny, p, t0, t1, acc, t1 - t0 if t1 - t0 <= EXACT_ROWS else CHUNK_ROWS)
        n += t1 - t0
    return acc[0], acc[1], acc[2], n


def residual_gram(G, C, YY, Theta):
    """Residual sum of squares matrix ``(Y - Phi Theta)^T (Y - Phi Theta)`` from statistics."""
    CT = C.T @ Theta
    return YY - CT - CT.T + Theta.T @ G @ Theta


def _predictor(Theta: np.ndarray, p: int, ny: int, nu: int, sy, su, Sigma_s, dt, names) -> LinearPredictor:
    """Physical-unit predictor from scaled lag-major coefficients ``Theta (p (ny + nu), ny)``."""
    d = ny + nu
    T = Theta.reshape(p, d, ny)  # [lag, regressor channel, output]
    A = T[:, :ny, :].transpose(0, 2, 1) * sy[None, :, None] / sy[None, None, :]
    B = T[:, ny:, :].transpose(0, 2, 1) * sy[None, :, None] / su[None, None, :] if nu else np.zeros((p, ny, 0))
    return LinearPredictor(A=A, B=B, noise_cov=Sigma_s * np.outer(sy, sy), dt=dt, output_names=names[0],
                           input_names=names[1], y_scale=sy, u_scale=su if nu else None)


def _trim(Theta: np.ndarray, p: int, d: int) -> tuple[np.ndarray, int, tuple[int, ...]]:
    """Drop trailing lags whose coefficients are all zero."""
    T = Theta.reshape(p, d, -1)
    lags = tuple(int(i) for i in np.flatnonzero(np.any(T != 0, axis=(1, 2))))
    q = (lags[-1] + 1) if lags else 1
    return T[:q].reshape(q * d, -1), q, lags


# --------------------------------------------------------------------------- held-out errors
def validate(predictor: LinearPredictor, y, u=None, *, horizons=(1, 10, 30)) -> PredictionErrors:
    """Multi-step prediction errors of ``predictor`` on data, normalised by the variance of each output.

    For every start k with a full past window (``k >= p - 1``) and ``k + max(horizons) <= n - 1``, the
    mean prediction ``yhat_{k+h|k}`` from the measured past and the known inputs ``u_k .. u_{k+h-1}`` is
    compared with ``y_{k+h}`` (all starts at once, vectorised).

    Parameters
    ----------
    predictor : LinearPredictor
    y : array_like, shape (n, ny) or (n_records, n, ny)
        Measured outputs (in the predictor's units).
    u : array_like, shape (n, nu) or (n_records, n, nu), optional
        Known inputs (``n - 1`` rows also accepted); required when the predictor has inputs.
    horizons : sequence of int
        Steps ahead.

    Returns
    -------
    PredictionErrors
    """
    if not isinstance(predictor, LinearPredictor):
        raise IdentificationError(f"predictor: expected a LinearPredictor, got {type(predictor).__name__}")
    try:
        hs = tuple(int(h) for h in horizons)
    except (TypeError, ValueError):
        raise IdentificationError(f"horizons: expected a sequence of integers >= 1, got {horizons!r}") from None
    if not hs or min(hs) < 1:
        raise IdentificationError(f"horizons: expected a non-empty sequence of integers >= 1, got {horizons!r}")
    p, ny, nu = predictor.order, predictor.n_outputs, predictor.n_controls
    if nu and u is None:
        raise IdentificationError(f"u: the predictor has {nu} inputs; expected u of shape (n, {nu})")
    Y, U = _data(y, u if nu else None)
    if Y.shape[2] != ny or U.shape[2] != nu:
        raise IdentificationError(f"y, u: expected {ny} outputs and {nu} inputs, got {Y.shape[2]} and "
                                  f"{U.shape[2]}")
    hmax = max(hs)
    n = Y.shape[1]
    k0, k1 = p - 1, n - 1 - hmax  # starts k0 .. k1 inclusive
    if k1 < k0:
        raise IdentificationError(f"y: expected at least p + max(horizons) = {p + hmax} samples per record, "
                                  f"got {n}")
    errs = np.zeros((len(hs), ny))
    cnt = 0
    for Yr, Ur in zip(Y, U, strict=True):
        ks = np.arange(k0, k1 + 1)
        y_win = np.lib.stride_tricks.sliding_window_view(Yr, p, axis=0)[ks - p + 1].transpose(0, 2, 1)
        if nu:
            u_all = np.lib.stride_tricks.sliding_window_view(Ur, p - 1 + hmax, axis=0)[ks - p + 1]
            u_all = u_all.transpose(0, 2, 1)
        else:
            u_all = np.zeros((1, p - 1 + hmax, 0))
        pred = predictor._rollout(y_win, u_all, None)  # (n_starts, hmax, ny)
        for a, h in enumerate(hs):
            errs[a] += np.sum((Yr[ks + h] - pred[:, h - 1]) ** 2, axis=0)
        cnt += ks.size
    var = Y.reshape(-1, ny).var(axis=0)
    var = np.where(var > 0, var, 1.0)
    return PredictionErrors(horizons=hs, ratio=errs / cnt / var, n_starts=int(cnt),
                            output_names=predictor.output_names)


# --------------------------------------------------------------------------- the identifier
def identify_varx(y, u, dt, *, orders=range(1, 41), criterion: str = "validation", validation: float = 0.25,
                  ridge="auto", scale: bool = True, method: str = "ridge", refit: bool = True,
                  horizons=(1, 10, 30), output_names=None, input_names=None,
                  prior: SpikeSlabPrior | None = None, n_iter: int = 600, burn_in: int = 200, rng=None
                  ) -> VARXFit:
    """Identify a VARX one-step predictor (innovations form) from measured outputs and known inputs.

    Parameters
    ----------
    y : array_like, shape (n, ny) or (n_records, n, ny)
        Measured outputs sampled every ``dt`` (departures from the operating point: the model has no
        constant term).
    u : array_like, shape (n, nu) or (n_records, n, nu), or None
        Known inputs, ``u[k]`` applied over ``[t_k, t_{k+1})`` (``n - 1`` rows accepted); None for an
        output-only model.
    dt : float
        Sampling interval, s.
    orders : iterable of int
        Candidate orders p (number of lags); the largest also sets the rows used for scoring. For
        ``method="sparse"`` only its largest value matters (the sampler chooses among all its lags).
    criterion : {"validation", "bic", "aic"}
        Order criterion: held-out one-step error (needs ``validation > 0``), or BIC / AIC on the training
        part, ``N log det(Sigma) + {log N, 2} ny K`` with K = p (ny + nu) regressors per equation.
    validation : float
        Held-out fraction at the end of each record (0 allowed for BIC/AIC with a numeric ridge).
    ridge : float or "auto"
        Relative Tikhonov weight on scaled signals (see the module notes); ``"auto"`` picks it per order
        from ``1e-9 .. 1e-1`` on the held-out one-step error.
    scale : bool
        Divide each channel by its training RMS before the fit (makes ``ridge`` and the sparse prior
        unit-free); the model is returned in physical units either way.
    method : {"ridge", "sparse"}
        Ridge least squares with order selection, or the spike-and-slab sampler on all lags of
        ``max(orders)``.
    refit : bool
        Refit the chosen model on all rows (training and held-out) before returning it.
    horizons : sequence of int
        Horizons of :attr:`VARXFit.validation_error`.
    output_names, input_names : sequence of str, optional
    prior : SpikeSlabPrior, optional
        Prior of the sparse method (default: the package's weak-noise default).
    n_iter, burn_in : int
        Gibbs chain length and burn-in per output (sparse method).
    rng : numpy.random.Generator or int, optional
        Seed of the sparse method (the ridge method is deterministic).

    Returns
    -------
    VARXFit

    Raises
    ------
    IdentificationError
        On bad shapes, non-finite data, a zero channel, too few samples for the largest order, or bad options.
    """
    t_start = time.perf_counter()
    if criterion not in ("validation", "bic", "aic"):
        raise IdentificationError(f"criterion: expected 'validation', 'bic' or 'aic', got {criterion!r}")
    if method not in ("ridge", "sparse"):
        raise IdentificationError(f"method: expected 'ridge' or 'sparse', got {method!r}")
    if not (isinstance(dt, int | float | np.integer | np.floating) and math.isfinite(dt) and dt > 0):
        raise IdentificationError(f"dt: expected a finite number > 0 (s), got {dt!r}")
    ords = check_orders(orders)
    frac = _check_fraction(validation)
    ridges = check_ridge(ridge)
    if frac == 0 and (criterion == "validation" or len(ridges) > 1):
        raise IdentificationError(f"validation: criterion={criterion!r} with ridge={ridge!r} needs a held-out "
                                  "fraction > 0, got 0")
    Y, U = _data(y, u)
    R, n, ny = Y.shape
    nu = U.shape[2]
    d = ny + nu
    pmax = ords[-1]
    n_train = int(round((1 - frac) * n))
    K = pmax * d
    n_rows_train = R * (n_train - pmax)
    if n_rows_train < 2 * K + 10:
        raise IdentificationError(f"y: expected enough samples for orders up to {pmax} ({K} regressors per "
                                  f"equation need at least {2 * K + 10} training rows), got {max(n_rows_train, 0)} "
                                  f"(n = {n} per record, {R} records, validation = {frac})")
    if frac > 0 and n - max(n_train, pmax) < 10:
        raise IdentificationError(f"validation: the held-out part has {n - max(n_train, pmax)} rows; expected "
                                  "at least 10")
    names = (output_names, input_names)
    sy = _rms("y", Y, n_train) if scale else np.ones(ny)
    su = (_rms("u", U, n_train - 1) if scale else np.ones(nu)) if nu else np.ones(0)
    Ss = np.concatenate([Y / sy, U / su if nu else U], axis=2)
    train = [(pmax, n_train)] * R
    held = [(max(n_train, pmax), n)] * R
    st_t = _stats(Ss, ny, pmax, train)
    st_v = _stats(Ss, ny, pmax, held) if frac > 0 else None
    timings = {"statistics": time.perf_counter() - t_start}

    def held_out(train_model, qt, Theta_t, k):
        start = max(n_train - qt, 0)  # past window of the first held-out target reaches into training
        return validate(train_model, Y[:, start:], U[:, start:] if nu else None, horizons=horizons)

    return fit_scaled(st_t, st_v, ords=ords, ny=ny, nu=nu,
                      method=method, criterion=criterion, ridges=ridges, refit=refit, sy=sy, su=su, dt=float(dt),
                      names=names, held_out=held_out, timings=timings, sparse=(prior, n_iter, burn_in, rng))


def fit_scaled(train, held, *, ords, ny, nu, method, criterion, ridges, refit, sy, su, dt, names, held_out,
               timings, sparse=(None, 600, 200, None)) -> VARXFit:
    """Everything of :func:`identify_varx` after its statistics: selection, refit, Sigma, posterior, trim.

    ``train``, ``held``: ``(G, C, YY, N)`` of the signals divided by ``sy (ny,)``, ``su (nu,)`` (``held``
    None without a held-out part), regressors of ``max(ords)`` lags of ``ny + nu`` channels, lag-major (order
    p uses the leading ``p (ny + nu)`` columns). ``held_out(train_model, q, Theta_t, k)``: the held-out
    :class:`PredictionErrors` of the training-part model (trimmed to q lags; ``Theta_t`` its scaled
    coefficients on the first k columns). ``sparse``: ``(prior, n_iter, burn_in, rng)``.
    """
    Gt, Ct, YYt, Nt = train
    Gv, Cv, YYv, Nv = held if held is not None else (None, None, None, 0)
    d = ny + nu
    K = ords[-1] * d
    t0 = time.perf_counter()
    if method == "ridge":
        best, scores, ridge_used = None, {}, {}
        vvar = np.diag(YYv) / Nv if Nv else None
        for p in ords:
            k = p * d
            lam, V = np.linalg.eigh(Gt[:k, :k])
            VC = V.T @ Ct[:k]
            cand = []
            for r in ridges:
                Theta = V @ (VC / (np.maximum(lam, 0.0) + r * Nt)[:, None])
                vs = float(np.mean(np.diag(residual_gram(Gv[:k, :k], Cv[:k], YYv, Theta)) / Nv / vvar)) if Nv else 0.0
                cand.append((vs, r, Theta))
            vs, r, Theta = min(cand, key=lambda c: c[0])
            ridge_used[p] = r
            if criterion == "validation":
                scores[p] = vs
            else:
                Sig = residual_gram(Gt[:k, :k], Ct[:k], YYt, Theta) / Nt
                sign, logdet = np.linalg.slogdet(Sig)
                pen = math.log(Nt) if criterion == "bic" else 2.0
                scores[p] = float(Nt * logdet + pen * ny * k) if sign > 0 else math.inf
            if best is None or scores[p] < scores[best[0]]:
                best = (p, Theta)
        p, Theta_t = best
        r = ridge_used[p]
        k = p * d
        timings["selection"] = time.perf_counter() - t0

        fitted_on = (Gt[:k, :k], Ct[:k], YYt, Nt)
        Theta = Theta_t
        if refit and Nv:
            fitted_on = (Gt[:k, :k] + Gv[:k, :k], Ct[:k] + Cv[:k], YYt + YYv, Nt + Nv)
            Theta = np.linalg.solve(fitted_on[0] + r * fitted_on[3] * np.eye(k), fitted_on[1])
        pip, ridge_out, crit_out, score_out = None, float(r), criterion, scores
    else:
        prior, n_iter, burn_in, rng = sparse
        pri = SpikeSlabPrior() if prior is None else prior
        child = np.random.default_rng(rng).spawn(ny)
        Theta_t = np.zeros((K, ny))
        pip = np.zeros((ny, K))
        v_s = np.zeros(ny)
        for j in range(ny):
            res = spike_slab(Gt, Ct[:, j], float(YYt[j, j]), Nt, prior=pri, n_iter=n_iter, burn_in=burn_in,
                             rng=child[j])
            Theta_t[:, j] = res.coef_mean
            pip[j] = res.pip
            v_s[j] = res.slab_variance
        timings["sampling"] = time.perf_counter() - t0
        Theta = Theta_t
        fitted_on = (Gt, Ct, YYt, Nt)
        if refit and Nv:
            fitted_on = (Gt + Gv, Ct + Cv, YYt + YYv, Nt + Nv)
            Theta = np.zeros((K, ny))
            for j in range(ny):
                S = np.flatnonzero(Theta_t[:, j] != 0)
                if S.size:
                    M = fitted_on[0][np.ix_(S, S)] + np.eye(S.size) / v_s[j]
                    Theta[S, j] = np.linalg.solve(M, fitted_on[1][S, j])
        p, k = ords[-1], K
        ridge_out, crit_out, score_out = None, "sparse", {}

    # innovations covariance (scaled) with the dof correction, from the rows the model was fitted on
    G_f, C_f, YY_f, N_f = fitted_on
    k_eff = k if method == "ridge" else max(int(np.max(np.sum(Theta != 0, axis=0))), 0)
    Sigma = residual_gram(G_f, C_f, YY_f, Theta) / max(N_f - k_eff, 1)
    Sigma = 0.5 * (Sigma + Sigma.T)

    Theta_q, q, lags = _trim(Theta, p, d)
    model = _predictor(Theta_q, q, ny, nu, sy, su, Sigma, dt, names)
    posterior = None
    if method == "ridge" and q == p:
        lam_s, vec_s = np.linalg.eigh(Sigma)
        try:
            chol = np.linalg.cholesky(G_f + r * N_f * np.eye(k))
        except np.linalg.LinAlgError:  # a singular Gram matrix without ridge: no proper posterior
            chol = None
        if chol is not None:
            posterior = {"chol": chol, "Theta": Theta, "root": vec_s * np.sqrt(np.maximum(lam_s, 0.0)),
                         "Sigma": Sigma, "p": p, "ny": ny, "nu": nu, "sy": sy, "su": su, "dt": dt,
                         "names": names}
    t0, verr = time.perf_counter(), None
    if held is not None:
        Theta_tq, qt, _ = _trim(Theta_t, p, d)
        Sig_t = residual_gram(Gt[:k, :k], Ct[:k], YYt, Theta_t) / max(Nt - k_eff, 1)
        train_model = _predictor(Theta_tq, qt, ny, nu, sy, su, 0.5 * (Sig_t + Sig_t.T), dt, names)
        verr = held_out(train_model, qt, Theta_t, k)
    timings["validation"] = time.perf_counter() - t0
    return VARXFit(predictor=model, order=q, method=method, criterion=crit_out, scores=score_out,
                   ridge=ridge_out, validation_error=verr, n_active=int(np.count_nonzero(Theta_q)),
                   active_lags=lags, pip=pip, n_rows=int(N_f), timings=timings, posterior=posterior)
