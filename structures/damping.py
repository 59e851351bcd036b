"""Damping matrices: classical modal damping, Rayleigh damping, or a given matrix."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ._checks import as_finite_vector, as_matrix
from .errors import StructureError

__all__ = ["ModalDamping", "RayleighDamping", "damping_matrix"]


@dataclass(frozen=True)
class ModalDamping:
    """Classical damping with a ratio per mode: ``C = M Phi diag(2 zeta_i omega_i) Phi' M``.

    Parameters
    ----------
    ratios : sequence of float
        Damping ratio of mode 1, 2, ... (-). When there are fewer ratios than modes the last value is
        repeated for the remaining modes.
    """

    ratios: Sequence[float]

    def __post_init__(self) -> None:
        r = as_finite_vector("ratios", self.ratios)
        if np.any(r < 0):
            raise StructureError(f"ratios must be non-negative, got {r[r < 0][0]!r}")
        object.__setattr__(self, "ratios", tuple(float(v) for v in r))

    def matrix(self, M: np.ndarray, K: np.ndarray) -> np.ndarray:
        """The damping matrix for mass ``M`` (kg) and stiffness ``K`` (N/m), N s/m, shape (n, n)."""
        n = M.shape[0]
        zeta = np.full(n, self.ratios[-1])
        k = min(n, len(self.ratios))
        zeta[:k] = self.ratios[:k]
        w2, phi = sla.eigh(K, M)
        omega = np.sqrt(np.clip(w2, 0.0, None))
        MP = M @ phi
        C = (MP * (2.0 * zeta * omega)) @ MP.T
        return 0.5 * (C + C.T)


@dataclass(frozen=True)
class RayleighDamping:
    """Rayleigh damping ``C = alpha M + beta K`` fitted to two (mode, ratio) pairs.

    Parameters
    ----------
    first, second : tuple (int, float)
        ``(mode number (1-based), damping ratio (-))``; the two modes must differ.
    """

    first: tuple[int, float]
    second: tuple[int, float]

    def __post_init__(self) -> None:
        for name in ("first", "second"):
            pair = getattr(self, name)
            try:
                mode, ratio = pair
            except (TypeError, ValueError):
                raise StructureError(f"{name} must be a (mode, ratio) pair, got {pair!r}") from None
            if isinstance(mode, bool) or not isinstance(mode, int | np.integer) or mode < 1:
                raise StructureError(f"{name}: mode must be a positive integer, got {mode!r}")
            if not np.isfinite(ratio) or ratio < 0:
                raise StructureError(f"{name}: ratio must be finite and non-negative, got {ratio!r}")
        if self.first[0] == self.second[0]:
            raise StructureError(f"the two Rayleigh modes must differ, got mode {self.first[0]} twice")

    def coefficients(self, M: np.ndarray, K: np.ndarray) -> tuple[float, float]:
        """``(alpha (1/s), beta (s))`` of the fit."""
        n = M.shape[0]
        (i, zi), (j, zj) = self.first, self.second
        if max(i, j) > n:
            raise StructureError(f"Rayleigh mode {max(i, j)} does not exist in a model of {n} modes")
        omega = np.sqrt(np.clip(sla.eigh(K, M, eigvals_only=True), 0.0, None))
        wi, wj = omega[i - 1], omega[j - 1]
        A = np.array([[1.0 / (2 * wi), wi / 2], [1.0 / (2 * wj), wj / 2]])
        alpha, beta = np.linalg.solve(A, [zi, zj])
        return float(alpha), float(beta)

    def matrix(self, M: np.ndarray, K: np.ndarray) -> np.ndarray:
        """``alpha M + beta K``, N s/m, shape (n, n)."""
        alpha, beta = self.coefficients(M, K)
        return alpha * M + beta * K


def damping_matrix(damping, M: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Resolve a damping specification to a matrix, N s/m, shape (n, n).

    Parameters
    ----------
    damping : ModalDamping, RayleighDamping, array_like (n, n) or None
        ``None`` gives a zero matrix.
    M, K : ndarray, shape (n, n)
        Mass (kg) and stiffness (N/m).
    """
    n = M.shape[0]
    if damping is None:
        return np.zeros((n, n))
    if isinstance(damping, ModalDamping | RayleighDamping):
        return damping.matrix(M, K)
    return as_matrix("damping", damping, shape=(n, n))
