"""Shared argument checks of the scenarios layer (each error names the argument and what was received)."""

from __future__ import annotations

import functools
import hashlib
import math
import os
from pathlib import Path

import numpy as np

from .errors import ScenarioError

__all__ = ["MAX_ROLLOUT_STEPS", "check_rollouts", "float_array", "check_finite", "readonly", "positive", "non_negative", "available_memory",
           "format_bytes", "did_you_mean", "file_digest", "sha256_file"]


def sha256_file(path) -> str:
    """SHA-256 (hex) of a file's bytes, read in blocks of 1 MiB; read again on every call (see
    :func:`file_digest` for the cached one)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def file_digest(path) -> str:
    """SHA-256 of a file's bytes, read once per (file, modification time, size) in a process: the building
    files' FMU cache keys, the manifest's inputs and the components' wiring record hash the same files."""
    p = Path(path).resolve()
    st = p.stat()
    return _digest(str(p), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=256)
def _digest(path: str, _mtime_ns: int, _size: int) -> str:
    return sha256_file(path)


#: The most rollout steps (horizon x paths) of one SMPC solve: over 300 times the defaults' (15 x 20, 10 x 20).
MAX_ROLLOUT_STEPS = 100_000


def check_rollouts(where: str, horizon: int, n_paths: int) -> None:
    """An SMPC kind's ``horizon`` x ``n_paths`` (the rollout steps of every solve, each control instant) is at most
    :data:`MAX_ROLLOUT_STEPS`, or a ScenarioError naming ``where``, the product and the limit: a run solves
    thousands of times, so a typo there (``horizon = 150000``) makes a run of days or a failed allocation."""
    n = int(horizon) * int(n_paths)
    if n > MAX_ROLLOUT_STEPS:
        raise ScenarioError(f"{where}.horizon: expected horizon x n_paths at most {MAX_ROLLOUT_STEPS:,} rollout steps "
                            f"per solve, got {int(horizon):,} x {int(n_paths):,} = {n:,}")


def did_you_mean(name, choices) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``choices`` to ``name``, or ``""``."""
    import difflib

    close = difflib.get_close_matches(str(name), [str(c) for c in choices], n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def float_array(name: str, value) -> np.ndarray:
    """``value`` as a new float64 array, or a ScenarioError naming ``name``."""
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name} must be an array of numbers, got {type(value).__name__}") from None


def check_finite(name: str, arr: np.ndarray, *, row: str = "sample") -> None:
    """Reject NaN or inf, naming the first bad entry (``row`` i, and the floor for 2-D tables)."""
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        first = tuple(int(i) for i in bad[0])
        where = f"{row} {first[0]}" + (f", floor {first[1] + 1}" if arr.ndim == 2 else "")
        raise ScenarioError(f"{name} must be finite, got {arr[first]} at {where}")


def readonly(arr: np.ndarray) -> np.ndarray:
    """Mark ``arr`` read-only and return it (frozen results hold frozen arrays)."""
    arr.setflags(write=False)
    return arr


def _number(name: str, value, unit: str, ok, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating) or not (
        math.isfinite(value) and ok(value)
    ):
        raise ScenarioError(f"{name} must be a {what} finite number ({unit}), got {value!r}")
    return float(value)


def positive(name: str, value, unit: str) -> float:
    """A finite number > 0."""
    return _number(name, value, unit, lambda v: v > 0, "positive")


def non_negative(name: str, value, unit: str) -> float:
    """A finite number >= 0."""
    return _number(name, value, unit, lambda v: v >= 0, "non-negative")


def available_memory() -> int | None:
    """Memory a new allocation can get without swapping, bytes, or None when the system does not say.

    ``MemAvailable`` of ``/proc/meminfo`` (Linux: free memory plus the page cache the kernel can drop), else
    ``SC_AVPHYS_PAGES * SC_PAGE_SIZE`` (free physical pages only, a lower bound).
    """
    try:
        with open("/proc/meminfo", "rb") as f:
            for line in f:
                if line.startswith(b"MemAvailable:"):
                    return int(line.split()[1]) * 1024  # the file gives kB
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (OSError, ValueError, AttributeError):
        return None


def format_bytes(n: float) -> str:
    """``n`` bytes in binary units (``"5.53 TiB"``)."""
    if abs(n) < 1024:
        return f"{n:.0f} B"
    for unit in ("KiB", "MiB", "GiB", "TiB"):
        n /= 1024
        if abs(n) < 1024:
            return f"{n:.4g} {unit}"
    return f"{n / 1024:.4g} PiB"
