"""Streaming sufficient statistics of the VARX regression, and the ridge fit of :mod:`masmpc.varx` from them.

A training record of hours, or the running record of a deployed controller, is fed to
:class:`VARXStatistics` in chunks of any length. It keeps the normal equations ``Phi' Phi``, ``Phi' Y``,
``Y' Y`` of the regressors of ``max_order`` lags per block of ``block_length`` samples (:class:`Moments`)
and carries the last ``max_order`` samples across calls, so its memory does not grow with the record:
``O(K^2)`` floats per kept block (``K = max_order (ny + nu)`` regressors) and ``O(chunk K)`` while a chunk
of rows is processed (rows are built :data:`masmpc.varx.CHUNK_ROWS` at a time). :func:`fit_varx` is the
ridge method of :func:`masmpc.varx.identify_varx` on such moments: the same scaling, ridge grid, order
selection, refit, innovations covariance and posterior (one shared function,
:func:`masmpc.varx.fit_scaled`).

Rows and blocks
    The row of target ``t`` holds ``s_{t-1}, ..., s_{t-p}`` (``s = [y, u]``, ``p = max_order``, lag-major:
    lag 0 outputs then inputs, lag 1, ...), with ``u_k`` applied over ``[t_k, t_{k+1})``; the first p
    samples of the stream give no rows. A row belongs to the block ``t // block_length`` of its target
    (blocks counted from the stream's first sample; block 0 holds ``block_length - p`` rows, every later
    block ``block_length``). The first rows of a block use regressors from before the block; they are
    kept (no row is lost at a block boundary), so the moments of the blocks ``b .. e`` are those
    :func:`~masmpc.varx.identify_varx` builds from the samples ``b L - p .. (e + 1) L - 1``, whose first p
    samples serve only as regressors (``L = block_length``).

Scaling
    :func:`~masmpc.varx.identify_varx` divides each output by its RMS over the training record's samples and
    each input by its RMS over all but the record's last sample. A :class:`Moments` keeps the per-channel
    sums and sums of squares of its rows' targets ``y_t`` and lag-0 inputs ``u_{t-1}``, and of its *head*:
    the ``p`` outputs ``y_{a-p} .. y_{a-1}`` and ``p - 1`` inputs ``u_{a-p} .. u_{a-2}`` before its first
    target ``a``. Targets plus head are exactly the samples that RMS covers for a contiguous run of blocks.
"""

from __future__ import annotations

import functools
import math
import operator
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from .errors import IdentificationError
from .kramers_moyal import nonfinite_at
from .varx import (
    CHUNK_ROWS,
    PredictionErrors,
    VARXFit,
    add_rows,
    check_orders,
    check_ridge,
    fit_scaled,
    residual_gram,
)

__all__ = ["Moments", "VARXStatistics", "fit_varx"]


def _sums(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return X.sum(axis=0), np.einsum("ij,ij->j", X, X)


@dataclass(frozen=True, eq=False)
class Moments:
    """Sufficient statistics of the VARX rows of targets ``start <= t < stop`` (unscaled, physical units).

    Attributes
    ----------
    G : ndarray, shape (K, K)
        ``Phi' Phi`` of the lagged regressors, ``K = max_order (n_outputs + n_inputs)``, lag-major.
    C : ndarray, shape (K, ny)
        ``Phi' Y``.
    YY : ndarray, shape (ny, ny)
        ``Y' Y`` of the targets.
    N : int
        Number of rows (targets).
    y_sum, y_sq : ndarray, shape (ny,)
        Per-channel sum and sum of squares of the targets ``y_t`` (units of y and their squares).
    u_sum, u_sq : ndarray, shape (nu,)
        The same of the rows' lag-0 inputs ``u_{t-1}``.
    head_y_sum, head_y_sq : ndarray, shape (ny,)
        The same of the ``max_order`` outputs before the first target of each run (see the module notes).
    head_u_sum, head_u_sq : ndarray, shape (nu,)
        The same of the ``max_order - 1`` inputs before the lag-0 input of each run's first target.
    n_runs : int
        Number of contiguous runs of rows summed (one per head).
    start, stop : int
        First target and one past the last, counted in samples from the stream's first sample.
    max_order, n_outputs, n_inputs : int

    ``a + b`` sums two blocks of the same layout; when one starts where the other stops they form one run
    (the later one's head is the earlier one's tail and is not counted twice), otherwise their heads add.
    """

    G: np.ndarray
    C: np.ndarray
    YY: np.ndarray
    N: int
    y_sum: np.ndarray
    y_sq: np.ndarray
    u_sum: np.ndarray
    u_sq: np.ndarray
    head_y_sum: np.ndarray
    head_y_sq: np.ndarray
    head_u_sum: np.ndarray
    head_u_sq: np.ndarray
    n_runs: int
    start: int
    stop: int
    max_order: int
    n_outputs: int
    n_inputs: int

    def __add__(self, other: Moments) -> Moments:
        if not isinstance(other, Moments):
            return NotImplemented
        if (other.max_order, other.n_outputs, other.n_inputs) != (self.max_order, self.n_outputs, self.n_inputs):
            raise IdentificationError(
                f"Moments: expected the same max_order, n_outputs, n_inputs ({self.max_order}, {self.n_outputs}, "
                f"{self.n_inputs}), got ({other.max_order}, {other.n_outputs}, {other.n_inputs})")
        a, b = (self, other) if self.start <= other.start else (other, self)
        joined = a.stop == b.start
        heads = {f: getattr(a, f) if joined else getattr(a, f) + getattr(b, f)
                 for f in ("head_y_sum", "head_y_sq", "head_u_sum", "head_u_sq")}
        return Moments(G=a.G + b.G, C=a.C + b.C, YY=a.YY + b.YY, N=a.N + b.N, y_sum=a.y_sum + b.y_sum,
                       y_sq=a.y_sq + b.y_sq, u_sum=a.u_sum + b.u_sum, u_sq=a.u_sq + b.u_sq, **heads,
                       n_runs=a.n_runs + b.n_runs - int(joined), start=a.start, stop=max(a.stop, b.stop),
                       max_order=a.max_order, n_outputs=a.n_outputs, n_inputs=a.n_inputs)

    def select(self, outputs) -> Moments:
        """The moments of the regression on the outputs ``outputs`` alone (indices into ``0 .. ny - 1``, in the
        order given) and every input: the rows and columns of those channels at every lag (the sub-regression's
        normal equations are a part of the whole one's)."""
        idx = [operator.index(i) for i in outputs]
        ny, nu = self.n_outputs, self.n_inputs
        if not idx or len(set(idx)) != len(idx) or not all(0 <= i < ny for i in idx):
            raise IdentificationError(f"outputs: expected distinct indices of the {ny} outputs, got {list(outputs)!r}")
        w = ny + nu
        cols = np.array([lag * w + c for lag in range(self.max_order) for c in (*idx, *range(ny, w))])
        o = np.array(idx)
        return Moments(G=self.G[np.ix_(cols, cols)], C=self.C[np.ix_(cols, o)], YY=self.YY[np.ix_(o, o)], N=self.N,
                       y_sum=self.y_sum[o], y_sq=self.y_sq[o], u_sum=self.u_sum, u_sq=self.u_sq,
                       head_y_sum=self.head_y_sum[o], head_y_sq=self.head_y_sq[o], head_u_sum=self.head_u_sum,
                       head_u_sq=self.head_u_sq, n_runs=self.n_runs, start=self.start, stop=self.stop,
                       max_order=self.max_order, n_outputs=len(idx), n_inputs=nu)

    @property
    def y_rms(self) -> np.ndarray:
        """RMS of each output over the targets and heads, shape (ny,) (the scale identify_varx uses)."""
        return np.sqrt((self.y_sq + self.head_y_sq) / (self.N + self.n_runs * self.max_order))

    @property
    def u_rms(self) -> np.ndarray:
        """RMS of each input over the lag-0 inputs and heads, shape (nu,)."""
        return np.sqrt((self.u_sq + self.head_u_sq) / (self.N + self.n_runs * (self.max_order - 1)))

    @property
    def y_var(self) -> np.ndarray:
        """Variance (about the mean) of each output over the targets, shape (ny,)."""
        mean = self.y_sum / self.N
        return np.maximum(self.y_sq / self.N - mean ** 2, 0.0)


def _count(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise IdentificationError(f"{name}: expected an integer >= {low}, got {value!r}")
    return int(value)


class VARXStatistics:
    """The VARX sufficient statistics of a stream, per block of samples (see the module notes).

    Parameters
    ----------
    n_outputs : int
        Output channels ny (>= 1).
    n_inputs : int
        Known input channels nu (>= 0).
    max_order : int
        Lags p of the regressors (>= 1); every order up to it can be fitted from the moments.
    block_length : int
        Samples per block (> max_order); a row belongs to the block of its target.
    keep_blocks : int, optional
        Keep at most this many most recent completed blocks (a moving window; older blocks are dropped);
        None keeps all.
    """

    def __init__(self, *, n_outputs: int, n_inputs: int, max_order: int, block_length: int,
                 keep_blocks: int | None = None):
        self._ny = _count("n_outputs", n_outputs, 1)
        self._nu = _count("n_inputs", n_inputs, 0)
        self._p = _count("max_order", max_order, 1)
        self._L = _count("block_length", block_length, self._p + 1)
        self._keep = None if keep_blocks is None else _count("keep_blocks", keep_blocks, 1)
        self._tail = np.zeros((0, self._ny + self._nu))
        self._n = 0
        self._done: deque[Moments] = deque(maxlen=self._keep)
        self._n_done = 0
        self._cur: dict | None = None

    n_outputs = property(lambda self: self._ny, doc="Output channels ny.")
    n_inputs = property(lambda self: self._nu, doc="Input channels nu.")
    max_order = property(lambda self: self._p, doc="Lags of the regressors.")
    block_length = property(lambda self: self._L, doc="Samples per block.")
    keep_blocks = property(lambda self: self._keep, doc="Most recent completed blocks kept (None: all).")
    n_samples = property(lambda self: self._n, doc="Samples received since the start.")
    n_blocks = property(lambda self: self._n_done, doc="Blocks completed since the start (kept or dropped).")

    @property
    def blocks(self) -> tuple[Moments, ...]:
        """The kept completed blocks, oldest first (their indices: :attr:`block_indices`)."""
        return tuple(self._done)

    @property
    def block_indices(self) -> range:
        """Indices of the kept completed blocks (block b holds the targets ``b L <= t < (b + 1) L``)."""
        return range(self._n_done - len(self._done), self._n_done)

    def _chunk(self, name: str, a, width: int) -> np.ndarray:
        try:
            arr = np.asarray(a, dtype=float)
        except (TypeError, ValueError):
            raise IdentificationError(f"{name}: expected a numeric array of shape (n, {width})") from None
        if arr.ndim != 2 or arr.shape[1] != width:
            raise IdentificationError(f"{name}: expected shape (n, {width}) (the channel count is fixed at "
                                      f"construction and may not change between updates), got {arr.shape}")
        bad = nonfinite_at(arr)
        if bad is not None:
            raise IdentificationError(f"{name}: expected finite values, got NaN or inf at sample {self._n + bad[0]} "
                                      f"of the stream (row {bad[0]} of this chunk, channel {bad[1]})")
        return arr

    def update(self, y, u=None) -> None:
        """Add the samples ``y (n, ny)``, ``u (n, nu)`` (``u[k]`` applied over ``[t_k, t_{k+1})``; None when
        ``n_inputs == 0``) that follow the samples of the previous calls; any n >= 0.

        Each call costs a fixed few tens of array operations besides its ``O(n K^2)`` products: buffer
        the samples and feed them in chunks (seconds to minutes of them), off the control path.

        Raises
        ------
        IdentificationError
            On a shape that does not match the channel counts, u missing or of another length, or NaN/inf
            (named by its index in the stream). Nothing is added then.
        """
        Y = self._chunk("y", y, self._ny)
        if self._nu and u is None:
            raise IdentificationError(f"u: expected shape ({Y.shape[0]}, {self._nu}) (n_inputs = {self._nu}), got None")
        U = self._chunk("u", np.zeros((Y.shape[0], 0)) if u is None else u, self._nu)
        if U.shape[0] != Y.shape[0]:
            raise IdentificationError(f"u: expected {Y.shape[0]} rows to match y of shape {Y.shape}, got {U.shape}")
        n, p, L = Y.shape[0], self._p, self._L
        if n == 0:
            return
        S = np.concatenate([self._tail, np.concatenate([Y, U], axis=1)])
        base = self._n - self._tail.shape[0]  # stream index of S[0]
        t, end = max(self._n, p), self._n + n
        while t < end:
            stop = min(end, (t // L + 1) * L)
            self._add(S, t - base, stop - base, t)
            t = stop
            if t % L == 0:
                self._close(t)
        self._tail = S[-p:].copy()
        self._n = end

    def _add(self, S: np.ndarray, a: int, b: int, t: int) -> None:
        """Rows of the local targets ``a <= i < b`` of S (the first at stream index t) into the open block."""
        ny, p = self._ny, self._p
        if self._cur is None:
            K = p * (ny + self._nu)
            hy, hu = _sums(S[a - p:a, :ny]), _sums(S[a - p:a - 1, ny:])
            self._cur = {"acc": [np.zeros((K, K)), np.zeros((K, ny)), np.zeros((ny, ny))], "N": 0, "start": t,
                         "y": [np.zeros(ny), np.zeros(ny)], "u": [np.zeros(self._nu), np.zeros(self._nu)],
                         "head": (*hy, *hu)}
        cur = self._cur
        add_rows(S, ny, p, a, b, cur["acc"], CHUNK_ROWS)
        for key, X in (("y", S[a:b, :ny]), ("u", S[a - 1:b - 1, ny:])):
            s, q = _sums(X)
            cur[key][0] += s
            cur[key][1] += q
        cur["N"] += b - a

    def _moments(self, stop: int) -> Moments:
        """The open block as Moments (read-only copies: a kept block is shared by every selection)."""
        cur = self._cur
        arrays = [*cur["acc"], *cur["y"], *cur["u"], *cur["head"]]
        for i, x in enumerate(arrays):
            arrays[i] = x.copy()
            arrays[i].flags.writeable = False
        G, C, YY, ys, yq, us, uq, hys, hyq, hus, huq = arrays
        return Moments(G=G, C=C, YY=YY, N=cur["N"], y_sum=ys, y_sq=yq, u_sum=us, u_sq=uq, head_y_sum=hys,
                       head_y_sq=hyq, head_u_sum=hus, head_u_sq=huq, n_runs=1, start=cur["start"], stop=stop,
                       max_order=self._p, n_outputs=self._ny, n_inputs=self._nu)

    def _close(self, stop: int) -> None:
        self._done.append(self._moments(stop))
        self._n_done += 1
        self._cur = None

    def moments(self, blocks=None, *, include_current: bool = False) -> Moments:
        """The sum of the selected blocks' moments.

        Parameters
        ----------
        blocks : slice or sequence of int, optional
            Indices of completed blocks, as in ``range(n_blocks)[blocks]`` (negative counts from the last
            completed block; ``slice(-4, None)`` is the last four); None: every kept completed block.
            Every selected block must still be kept.
        include_current : bool
            Add the rows of the current, incomplete block.

        Returns
        -------
        Moments
        """
        everything = range(self._n_done)
        try:
            if blocks is None:
                idx = list(self.block_indices)
            elif isinstance(blocks, slice):
                idx = list(everything[blocks])
            else:
                idx = [everything[operator.index(i)] for i in blocks]
        except (TypeError, IndexError):
            raise IdentificationError(f"blocks: expected a slice or a sequence of integer indices of the "
                                      f"{self._n_done} completed blocks, got {blocks!r}") from None
        kept = self.block_indices
        gone = sorted({i for i in idx if i not in kept})
        if gone:
            raise IdentificationError(f"blocks: expected kept blocks ({kept.start} .. {kept.stop - 1}, keep_blocks = "
                                      f"{self._keep}), got dropped block(s) {gone}")
        parts = [self._done[i - kept.start] for i in sorted(set(idx))]
        if include_current and self._cur is not None:
            parts.append(self._moments(self._n))
        if not parts:
            raise IdentificationError(f"blocks: expected a selection with rows, got {blocks!r} with "
                                      f"include_current={include_current} ({self._n_done} blocks completed, "
                                      f"{self._n} samples received)")
        return functools.reduce(operator.add, parts)


def _scaled(m: Moments, cols: np.ndarray, w: np.ndarray, sy: np.ndarray):
    """``(D G D, D C / sy, YY / sy sy', N)`` of the columns ``cols``, ``D = diag(w)``."""
    G = m.G[np.ix_(cols, cols)] * w[:, None] * w[None, :]
    return G, m.C[cols] * w[:, None] / sy[None, :], m.YY / np.outer(sy, sy), m.N


def fit_varx(train: Moments, validation: Moments | None = None, *, dt: float, orders=None, ridge="auto",
             criterion: str = "validation", refit: bool = True, use_inputs: bool = True, output_names=None,
             input_names=None) -> VARXFit:
    """The ridge VARX fit of :func:`masmpc.varx.identify_varx` from moments.

    The signals are scaled by the training RMS (:attr:`Moments.y_rms`, :attr:`Moments.u_rms`; applied to
    the moments as ``D G D``); with ``validation`` the ridge (``"auto"``) and the order (``criterion=
    "validation"``) are chosen on its rows, and ``refit`` refits the choice on both. Equals
    ``identify_varx(y, u, dt, orders=orders, validation=f, ridge=ridge, criterion=criterion)`` when
    ``train`` and ``validation`` are the moments of the rows it uses (``max(orders) == max_order``; the
    held-out fraction f makes its training part end where ``validation`` starts), up to rounding.

    Parameters
    ----------
    train : Moments
    validation : Moments, optional
        Held-out rows (needed by ``criterion="validation"`` and ``ridge="auto"``).
    dt : float
        Sampling interval, s.
    orders : iterable of int, optional
        Candidate orders, each <= ``train.max_order`` (default 1 .. max_order); all are scored on the same
        rows, those of ``max_order`` lags.
    ridge, criterion, refit, output_names, input_names
        As in :func:`~masmpc.varx.identify_varx`.
    use_inputs : bool
        False: the output-only model (the input columns of every lag dropped), equal to
        ``identify_varx(y, None, ...)`` on the same rows.

    Returns
    -------
    VARXFit
        ``validation_error``: the held-out one-step mean square error of the model fitted on ``train``,
        over the variance of the held-out targets (horizon 1 only); None without ``validation``.
    """
    t_start = time.perf_counter()
    for name, m in (("train", train), ("validation", validation)):
        if not (isinstance(m, Moments) or (m is None and name == "validation")):
            raise IdentificationError(f"{name}: expected Moments, got {type(m).__name__}")
    p, ny = train.max_order, train.n_outputs
    if validation is not None and (validation.max_order, validation.n_outputs, validation.n_inputs) != (
            p, ny, train.n_inputs):
        raise IdentificationError(f"validation: expected moments of max_order {p}, {ny} outputs, {train.n_inputs} "
                                  f"inputs like train, got {validation.max_order}, {validation.n_outputs}, "
                                  f"{validation.n_inputs}")
    if criterion not in ("validation", "bic", "aic"):
        raise IdentificationError(f"criterion: expected 'validation', 'bic' or 'aic', got {criterion!r}")
    if not (isinstance(dt, int | float | np.integer | np.floating) and math.isfinite(dt) and dt > 0):
        raise IdentificationError(f"dt: expected a finite number > 0 (s), got {dt!r}")
    ords = check_orders(range(1, p + 1) if orders is None else orders)
    if ords[-1] > p:
        raise IdentificationError(f"orders: expected orders <= the moments' max_order {p}, got {ords[-1]}")
    ridges = check_ridge(ridge)
    if validation is None and (criterion == "validation" or len(ridges) > 1):
        raise IdentificationError(f"validation: criterion={criterion!r} with ridge={ridge!r} needs held-out "
                                  "moments, got None")
    nu = train.n_inputs if use_inputs else 0
    d_all, d = ny + train.n_inputs, ny + nu
    K = ords[-1] * d
    if train.N < 2 * K + 10:
        raise IdentificationError(f"train: expected at least {2 * K + 10} rows for orders up to {ords[-1]} ({K} "
                                  f"regressors per equation), got {train.N}")
    if validation is not None and validation.N < 10:
        raise IdentificationError(f"validation: expected at least 10 rows, got {validation.N}")
    sy, su = train.y_rms, train.u_rms[:nu]
    for name, s in (("y", sy), ("u", su)):
        bad = np.flatnonzero(~(s > 0))
        if bad.size:
            raise IdentificationError(f"{name}: channel {int(bad[0])} is identically zero; expected a varying signal")
    cols = (np.arange(ords[-1])[:, None] * d_all + np.arange(d)[None, :]).ravel()
    w = np.tile(1.0 / np.concatenate([sy, su]), ords[-1])
    st_t = _scaled(train, cols, w, sy)
    st_v = None if validation is None else _scaled(validation, cols, w, sy)
    timings = {"statistics": time.perf_counter() - t_start}

    def held_out(train_model, q, Theta_t, k):
        Gv, Cv, YYv, Nv = st_v
        mse = np.diag(residual_gram(Gv[:k, :k], Cv[:k], YYv, Theta_t)) / Nv * sy ** 2
        var = validation.y_var
        var = np.where(var > 0, var, 1.0)
        return PredictionErrors(horizons=(1,), ratio=(mse / var)[None], n_starts=int(Nv),
                                output_names=train_model.output_names)

    return fit_scaled(st_t, st_v, ords=ords, ny=ny, nu=nu, method="ridge", criterion=criterion, ridges=ridges,
                      refit=refit, sy=sy, su=su, dt=float(dt), names=(output_names, input_names if nu else None),
                      held_out=held_out, timings=timings)
