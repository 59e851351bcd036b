"""Semi-active tuned mass damper: parameters, classical tuning rules and attachment to a model."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ._checks import clip_damping
from .errors import StructureError
from .model import StructuralModel

__all__ = ["TMDTuning", "SemiActiveTMD", "AttachedTMD", "attach_tmd", "den_hartog", "warburton"]

TuningRule = Literal["den_hartog", "warburton"]


def den_hartog(mass_ratio: float) -> tuple[float, float]:
    """Den Hartog's optimum for a harmonically forced undamped main mass.

    Returns ``(frequency ratio f = omega_d / omega_s, damping ratio zeta = c / (2 m_d omega_s))``:
    ``f = 1 / (1 + mu)``, ``zeta = sqrt(3 mu / (8 (1 + mu)^3))``. As in Den Hartog (Mechanical
    Vibrations, 1956: ``c_c = 2 m Omega_n``) the damping ratio is referred to the main structure's
    frequency omega_s, so ``c = 2 zeta m_d omega_s``.
    """
    mu = _check_mass_ratio(mass_ratio)
    return 1.0 / (1.0 + mu), math.sqrt(3.0 * mu / (8.0 * (1.0 + mu) ** 3))


def warburton(mass_ratio: float) -> tuple[float, float]:
    """Warburton's optimum for a main mass under white-noise force (minimum displacement variance).

    Returns ``(f, zeta)`` with ``f = sqrt(1 + mu/2) / (1 + mu)`` and
    ``zeta = sqrt(mu (1 + 3 mu / 4) / (4 (1 + mu) (1 + mu / 2)))`` (Warburton, Earthquake Eng. Struct.
    Dyn. 10, 1982). Warburton refers the damping ratio to the absorber's own frequency omega_d, so
    ``c = 2 zeta m_d omega_d`` (unlike :func:`den_hartog`).
    """
    mu = _check_mass_ratio(mass_ratio)
    f = math.sqrt(1.0 + mu / 2.0) / (1.0 + mu)
    zeta = math.sqrt(mu * (1.0 + 0.75 * mu) / (4.0 * (1.0 + mu) * (1.0 + mu / 2.0)))
    return f, zeta


def _check_mass_ratio(mu: float) -> float:
    if not np.isfinite(mu) or mu <= 0:
        raise StructureError(f"mass_ratio must be positive and finite, got {mu!r}")
    return float(mu)


@dataclass(frozen=True)
class TMDTuning:
    """How a TMD was tuned.

    Attributes
    ----------
    rule : str
        ``"den_hartog"`` or ``"warburton"``.
    mode : int
        Tuned mode (1-based).
    modal_mass : float
        Modal mass of that mode normalised to 1 at the attachment floor, kg.
    mass_ratio : float
        TMD mass over the modal mass, -.
    structure_frequency_hz : float
        Frequency of the tuned mode, Hz.
    frequency_hz : float
        TMD frequency ``sqrt(k / m) / (2 pi)``, Hz.
    damping_ratio : float
        The rule's optimum damping ratio, -: ``c / (2 m omega_s)`` for Den Hartog,
        ``c / (2 m omega_d)`` for Warburton (each rule's own convention).
    """

    rule: str
    mode: int
    modal_mass: float
    mass_ratio: float
    structure_frequency_hz: float
    frequency_hz: float
    damping_ratio: float


@dataclass(frozen=True)
class SemiActiveTMD:
    """A TMD whose damping coefficient varies in time within ``[c_min, c_max]``.

    Parameters
    ----------
    mass : float
        TMD mass, kg.
    stiffness : float
        TMD spring stiffness, N/m.
    damping : float
        Nominal (passive) damping coefficient, N s/m; must lie within the bounds.
    c_min, c_max : float
        Bounds of the damping command, N s/m, ``0 <= c_min <= c_max``.
    tuning : TMDTuning, optional
        Record of the tuning rule when built by :meth:`tuned`.

    Raises
    ------
    StructureError
        On non-positive mass or stiffness, ``c_min > c_max``, negative bounds or a nominal damping
        outside the bounds.
    """

    mass: float
    stiffness: float
    damping: float
    c_min: float = 0.0
    c_max: float = math.inf
    tuning: TMDTuning | None = None

    def __post_init__(self) -> None:
        for name in ("mass", "stiffness"):
            v = getattr(self, name)
            if not isinstance(v, int | float | np.floating | np.integer) or not np.isfinite(v) or v <= 0:
                raise StructureError(f"{name} must be a positive finite number, got {v!r}")
        for name in ("damping", "c_min", "c_max"):
            v = getattr(self, name)
            if not isinstance(v, int | float | np.floating | np.integer) or np.isnan(v) or v < 0:
                raise StructureError(f"{name} must be a non-negative number (N s/m), got {v!r}")
        if not np.isfinite(self.damping) or not np.isfinite(self.c_min):
            raise StructureError("damping and c_min must be finite")
        if self.c_min > self.c_max:
            raise StructureError(
                f"c_min must not exceed c_max, got c_min={self.c_min!r} > c_max={self.c_max!r} N s/m"
            )
        if not self.c_min <= self.damping <= self.c_max:
            raise StructureError(
                f"damping must lie within [c_min, c_max] = [{self.c_min!r}, {self.c_max!r}] N s/m, "
                f"got {self.damping!r}"
            )
        for name in ("mass", "stiffness", "damping", "c_min", "c_max"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def frequency_hz(self) -> float:
        """``sqrt(k / m) / (2 pi)``, Hz."""
        return math.sqrt(self.stiffness / self.mass) / (2 * math.pi)

    def clip(self, c):
        """Clip a damping command to ``[c_min, c_max]``; NaN raises :class:`StructureError`.

        Parameters
        ----------
        c : float or array_like
            Command, N s/m.

        Returns
        -------
        float or ndarray
            The damping actually applied, N s/m, same shape as ``c``.
        """
        out = clip_damping(c, self.c_min, self.c_max)
        return float(out) if out.ndim == 0 else out

    @classmethod
    def tuned(
        cls,
        model: StructuralModel,
        *,
        mass: float,
        rule: TuningRule = "den_hartog",
        mode: int = 1,
        dof: int | str | None = None,
        c_min: float = 0.0,
        c_max: float | None = None,
        c_max_factor: float = 3.0,
    ) -> SemiActiveTMD:
        """A TMD tuned to one mode of ``model`` by a classical rule.

        The mass ratio is ``mass`` over the mode's modal mass with the shape normalised to 1 at the
        attachment floor ``dof`` (the roof by default); the structure is treated as that SDOF.

        Parameters
        ----------
        model : StructuralModel
            The building without the TMD.
        mass : float
            TMD mass, kg.
        rule : {"den_hartog", "warburton"}
            Den Hartog (harmonic force) or Warburton (white-noise force) optimum.
        mode : int
            Mode to tune to, 1-based.
        dof : int or str, optional
            Attachment floor (1-based number or label), default the top DOF.
        c_min : float
            Lower bound of the semi-active damping, N s/m.
        c_max : float, optional
            Upper bound, N s/m; default ``c_max_factor`` times the tuned optimum.
        c_max_factor : float
            Used when ``c_max`` is not given.
        """
        if model.tmd is not None:
            raise StructureError("tune the TMD on the building without a TMD attached")
        rules = {"den_hartog": den_hartog, "warburton": warburton}
        if rule not in rules:
            raise StructureError(f"rule must be one of {sorted(rules)}, got {rule!r}")
        if not isinstance(mass, int | float | np.floating) or not np.isfinite(mass) or mass <= 0:
            raise StructureError(f"mass must be a positive finite number (kg), got {mass!r}")
        ref = model.n_dof if dof is None else dof
        modal_mass = float(model.modal_masses(mode, dof=ref)[mode - 1])
        omega_s = float(model.modal.omega[mode - 1])
        mu = mass / modal_mass
        f, zeta = rules[rule](mu)
        omega_d = f * omega_s
        k = mass * omega_d**2
        # each rule's own reference frequency for the damping ratio (see den_hartog, warburton)
        c = 2.0 * zeta * mass * (omega_s if rule == "den_hartog" else omega_d)
        if c_max is None:
            if not np.isfinite(c_max_factor) or c_max_factor < 1:
                raise StructureError(f"c_max_factor must be at least 1, got {c_max_factor!r}")
            c_max = c_max_factor * c
        tuning = TMDTuning(rule, mode, modal_mass, mu, omega_s / (2 * math.pi), omega_d / (2 * math.pi), zeta)
        return cls(mass, k, c, c_min, c_max, tuning)


@dataclass(frozen=True)
class AttachedTMD:
    """A TMD attached to a model: the device, the floor it acts on and its own DOF (0-based indices)."""

    device: SemiActiveTMD
    floor_index: int
    dof_index: int

    def direction_vector(self, n_dof: int) -> np.ndarray:
        """``e`` with ``e' q = q_tmd - q_floor`` (the stroke), shape (n_dof,)."""
        e = np.zeros(n_dof)
        e[self.dof_index] = 1.0
        e[self.floor_index] = -1.0
        return e


def attach_tmd(model: StructuralModel, tmd: SemiActiveTMD, *, dof: int | str | None = None) -> StructuralModel:
    """Add a TMD DOF (the last one) coupled by a spring and a damper to floor ``dof``.

    The returned model's C holds the TMD's nominal damping; its ``tmd`` field records the device.

    Parameters
    ----------
    model : StructuralModel
        Building without a TMD, n DOF.
    tmd : SemiActiveTMD
    dof : int or str, optional
        Floor (1-based number or label), default the top DOF.

    Returns
    -------
    StructuralModel
        n + 1 DOF, labels ending with ``"tmd"``.
    """
    if model.tmd is not None:
        raise StructureError("model already has a TMD attached; only one semi-active TMD is supported")
    if not isinstance(tmd, SemiActiveTMD):
        raise StructureError(f"tmd must be a SemiActiveTMD, got {type(tmd).__name__}")
    f = model.n_dof - 1 if dof is None else model.dof_index(dof)
    n = model.n_dof + 1
    attached = AttachedTMD(tmd, f, n - 1)
    e = attached.direction_vector(n)

    def grow(A: np.ndarray, value: float) -> np.ndarray:
        out = np.zeros((n, n))
        out[: n - 1, : n - 1] = A
        return out + value * np.outer(e, e)

    M = np.zeros((n, n))
    M[: n - 1, : n - 1] = model.M
    M[n - 1, n - 1] = tmd.mass
    elev = None
    if model.elevations is not None:
        elev = np.append(model.elevations, model.elevations[f])
    return StructuralModel(
        M, grow(model.C, tmd.damping), grow(model.K, tmd.stiffness),
        (*model.dof_labels, "tmd"), elev, attached, model.source + " + TMD",
    )
