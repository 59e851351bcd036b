"""Argument normalisers of :class:`masmpc.SMPC`, :class:`masmpc.PredictorSMPC` and :class:`masmpc.LSTMMPC`
(weights, bounds, counts, horizons, model matrices, move blocks, references); each raises ControlError naming
the argument. The module is internal to :mod:`masmpc`; the controllers use the names in ``__all__``."""

from __future__ import annotations

import numpy as np

from .errors import ControlError

__all__ = ["as_bounds", "as_horizons", "as_nonneg", "as_positive_int", "as_reference", "as_room_bounds", "as_weight",
           "as_float_array", "decision_index", "model_matrix", "move_blocks", "psd_eigh"]


def as_float_array(value, name: str, *, error: type[Exception] = ControlError) -> np.ndarray:
    """``value`` as a float array, or ``error`` naming ``name`` when it is not numbers of one shape (numpy's
    own "could not convert" / "inhomogeneous shape" errors never reach the caller)."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name}: expected an array of numbers, got {value!r}") from None


def as_weight(value, n: int, name: str, *, positive: bool = False) -> np.ndarray:
    """A symmetric PSD (PD if ``positive``) weight of shape (n, n) from a scalar, (n,) diagonal or (n, n)."""
    if value is None:
        return np.zeros((n, n))
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ControlError(f"{name}: expected a number, {n} diagonal entries or an ({n}, {n}) matrix, "
                           f"got {value!r}") from None
    if arr.ndim == 0:
        arr = arr * np.eye(n)
    elif arr.shape == (n,):
        arr = np.diag(arr)
    if arr.shape != (n, n) or not np.all(np.isfinite(arr)):
        raise ControlError(f"{name}: expected a finite number, {n} diagonal entries or an ({n}, {n}) matrix, "
                           f"got shape {np.shape(value)}")
    if not np.allclose(arr, arr.T, rtol=1e-10, atol=1e-12 * max(np.abs(arr).max(), 1e-300)):
        raise ControlError(f"{name}: expected a symmetric matrix")
    lam = np.linalg.eigvalsh(0.5 * (arr + arr.T))
    if lam.min() < -1e-12 * max(abs(lam).max(), 1e-300) or (positive and lam.min() <= 0):
        kind = "positive definite" if positive else "positive semi-definite"
        raise ControlError(f"{name}: expected a {kind} weight, got smallest eigenvalue {lam.min():.3g}")
    return 0.5 * (arr + arr.T)


def as_bounds(value, n: int, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of shape (n,) each from None, (lo, hi) scalars or arrays; +-inf allowed."""
    if value is None:
        return np.full(n, -np.inf), np.full(n, np.inf)
    try:
        lo, hi = value
        lo = np.broadcast_to(np.asarray(lo, dtype=float), (n,)).copy()
        hi = np.broadcast_to(np.asarray(hi, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise ControlError(f"{name}: expected a pair (lo, hi) of numbers or arrays of length {n}, "
                           f"got {value!r}") from None
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
        raise ControlError(f"{name}: expected lo <= hi without NaN, got lo={lo.tolist()}, hi={hi.tolist()}")
    return lo, hi


def as_room_bounds(value, n: int, name: str, *, what: str, hint: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`as_bounds` of a decision that must keep room to move: ``lo < hi``, ``lo < inf``, ``hi > -inf``.

    A bound pair with ``lo == hi`` leaves the optimiser nothing to choose (scipy's SLSQP then returns a result
    without ``nit``); it is refused here with the first such index, its values and ``hint`` (what to do).
    """
    lo, hi = as_bounds(value, n, name)
    bad = np.flatnonzero((lo >= hi) | (lo == np.inf) | (hi == -np.inf))
    if bad.size:
        i = int(bad[0])
        raise ControlError(f"{name}: expected lo < hi for every {what} (a decision with room to move), got "
                           f"lo = {float(lo[i])!r}, hi = {float(hi[i])!r} at index {i}; {hint}")
    return lo, hi


def as_positive_int(value, name: str, *, minimum: int = 1) -> int:
    """``value`` as an int if it is an integer (not a bool) ``>= minimum``."""
    if not (isinstance(value, int | np.integer) and not isinstance(value, bool) and value >= minimum):
        raise ControlError(f"{name}: expected an integer >= {minimum}, got {value!r}")
    return int(value)


def as_horizons(horizon, control_horizon) -> tuple[int, int]:
    """The prediction horizon mp and the control horizon mc <= mp (default mp), in control steps."""
    mp = as_positive_int(horizon, "horizon")
    mc = mp if control_horizon is None else as_positive_int(control_horizon, "control_horizon")
    if mc > mp:
        raise ControlError(f"control_horizon: expected at most horizon = {mp}, got {mc}")
    return mp, mc


def decision_index(horizon: int, delay: int, mc: int) -> np.ndarray:
    """The decision acting at each of the ``horizon`` control steps (-1: a command in flight), the last of
    the ``mc`` decisions held to the end."""
    idx = np.minimum(np.arange(horizon) - delay, mc - 1)
    idx[:delay] = -1
    return idx


def model_matrix(model, name: str, shape: tuple[int, int]) -> np.ndarray:
    """``model.<name>`` as a finite float array of the given shape."""
    try:
        arr = np.asarray(getattr(model, name), dtype=float)
    except (TypeError, ValueError):
        raise ControlError(f"model.{name}: expected a numeric array of shape {shape}, got "
                           f"{type(getattr(model, name)).__name__}") from None
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise ControlError(f"model.{name}: expected a finite array of shape {shape}, got shape {arr.shape}"
                           + ("" if arr.shape != shape else " with non-finite entries"))
    return arr


def psd_eigh(arr: np.ndarray, name: str, *, rtol: float, atol: float) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues and vectors of the symmetric part of ``arr``, checked symmetric (``rtol``, ``atol`` times
    its largest entry) and positive semi-definite (smallest eigenvalue >= ``-rtol`` times the largest)."""
    if not np.allclose(arr, arr.T, rtol=rtol, atol=atol * max(np.abs(arr).max(), 1e-300)):
        raise ControlError(f"{name}: expected a symmetric matrix")
    lam, vec = np.linalg.eigh(0.5 * (arr + arr.T))
    if lam.min() < -rtol * max(lam.max(), 1e-300):
        raise ControlError(f"{name}: expected a positive semi-definite matrix, got smallest eigenvalue "
                           f"{lam.min():.3g}")
    return lam, vec


def as_nonneg(value, name: str, n: int) -> np.ndarray:
    """(n,) finite non-negative weights from a number or n entries."""
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise ControlError(f"{name}: expected a number or {n} numbers >= 0, got {value!r}") from None
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ControlError(f"{name}: expected finite numbers >= 0, got {arr.tolist()}")
    return arr


def move_blocks(control_horizon, horizon: int) -> np.ndarray:
    """Lengths of the move blocks (n_blocks,), summing to ``horizon``."""
    if control_horizon is None:
        return np.ones(horizon, dtype=int)
    if isinstance(control_horizon, int | np.integer) and not isinstance(control_horizon, bool):
        mc = int(control_horizon)
        if not 1 <= mc <= horizon:
            raise ControlError(f"control_horizon: expected an integer in [1, horizon = {horizon}], got {mc}")
        # near-equal blocks, the shorter ones first (the first decision is the one issued)
        base, extra = divmod(horizon, mc)
        return np.array([base] * (mc - extra) + [base + 1] * extra, dtype=int)
    try:
        lengths = [int(b) for b in control_horizon]
    except (TypeError, ValueError):
        raise ControlError(f"control_horizon: expected None, an integer or block lengths summing to {horizon}, "
                           f"got {control_horizon!r}") from None
    if (not lengths or any(b < 1 for b in lengths) or sum(lengths) != horizon
            or any(float(b) != float(c) for b, c in zip(lengths, control_horizon, strict=True))):
        raise ControlError(f"control_horizon: expected positive integer block lengths summing to horizon = "
                           f"{horizon}, got {list(control_horizon)!r}")
    return np.array(lengths, dtype=int)


def as_reference(reference, m: int, horizon: int) -> np.ndarray:
    """(horizon + 1, m) reference at the control instants k = 0..horizon from (m,) or (horizon + 1, m)."""
    mp = horizon
    try:
        r = np.asarray(reference, dtype=float)
    except (TypeError, ValueError):
        raise ControlError(f"reference: expected {m} numbers or an array ({mp + 1}, {m}), "
                           f"got {reference!r}") from None
    if r.shape == (m,):
        r = np.broadcast_to(r, (mp + 1, m))
    if r.shape != (mp + 1, m) or not np.all(np.isfinite(r)):
        raise ControlError(f"reference: expected {m} finite values or a finite array ({mp + 1}, {m}) "
                           f"(one row per control instant k = 0..{mp}), got shape {r.shape}")
    return r
