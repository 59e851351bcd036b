"""Argument checks shared by the builders: each returns a clean float array or raises StructureError."""

from __future__ import annotations

import numpy as np

from .errors import StructureError

__all__ = ["as_positive_vector", "as_matrix", "as_finite_vector", "clip_damping"]


def as_finite_vector(name: str, value, *, length: int | None = None) -> np.ndarray:
    """Return ``value`` as a 1-D float array, checking that it is finite and of the expected length."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise StructureError(f"{name} must be an array of numbers, got {value!r}") from exc
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise StructureError(f"{name} must be 1-D, got an array of shape {arr.shape}")
    if length is not None and arr.shape[0] != length:
        raise StructureError(f"{name} must have length {length}, got length {arr.shape[0]}")
    if arr.size == 0:
        raise StructureError(f"{name} must not be empty")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise StructureError(f"{name} must be finite, got {float(arr[bad[0]])!r} at index {bad[0]}")
    return arr


def as_positive_vector(
    name: str, value, *, length: int | None = None, allow_zero: bool = False
) -> np.ndarray:
    """Return ``value`` as a 1-D float array of positive (or non-negative) finite entries."""
    arr = as_finite_vector(name, value, length=length)
    bad = np.flatnonzero(arr < 0 if allow_zero else arr <= 0)
    if bad.size:
        expected = "non-negative" if allow_zero else "positive"
        raise StructureError(
            f"{name} must be {expected}, got {float(arr[bad[0]])!r} at index {bad[0]}"
        )
    return arr


def as_matrix(name: str, value, *, shape: tuple[int, int] | None = None) -> np.ndarray:
    """Return ``value`` as a finite 2-D float array of the given shape."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise StructureError(f"{name} must be a matrix of numbers, got {type(value).__name__}") from exc
    if arr.ndim != 2:
        raise StructureError(f"{name} must be 2-D, got an array of shape {arr.shape}")
    if shape is not None and arr.shape != shape:
        raise StructureError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise StructureError(f"{name} must be finite, it contains NaN or inf")
    return arr


def clip_damping(c, c_min: float, c_max: float) -> np.ndarray:
    """The damping applied for command ``c`` (N s/m): clipped to ``[c_min, c_max]``, NaN rejected.

    Returns an array of the shape of ``c`` (0-d for a scalar).
    """
    arr = np.asarray(c, dtype=float)
    if np.any(np.isnan(arr)):
        raise StructureError("damping command c must not be NaN")
    return np.clip(arr, c_min, c_max)
