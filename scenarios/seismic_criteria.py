"""Seismic response criteria: a controlled run against the uncontrolled building under the same ground motion.

Definitions (``x_i`` floor displacement relative to the ground, m; ``a_i`` absolute floor acceleration,
m/s^2; ``h_i`` storey height, m; ``m_i`` floor mass, kg; floor 0 is the ground, ``x_0 = 0``; maxima over
the samples of the run):

* interstorey drift ratio of storey i: ``r_i(t) = (x_i(t) - x_{i-1}(t)) / h_i``;
  **peak drift ratio** ``max_i max_t |r_i|``; **RMS drift ratio** ``max_i sqrt(mean_t r_i^2)`` (the worst
  storey in each case, not necessarily the same storey);
* **peak absolute floor acceleration** ``max_i max_t |a_i|``;
* **base shear** ``V(t) = sum_i m_i a_i(t) + m_d a_d(t)`` (the inertia forces of the floors and, when the
  run has a TMD, of the TMD mass ``m_d`` with its absolute acceleration ``a_d``: the shear the foundation
  carries, equal to the elastic plus damping forces at the base for a structure fixed there);
  **peak base shear** ``max_t |V|``;
* **TMD stroke** (TMD minus its floor, m): peak ``max_t |d|`` and RMS ``sqrt(mean_t d^2)``.

Each of the first four is reported for both runs and as the ratio controlled over uncontrolled.
These are the quantities of the seismic benchmark problems (Ohtori, Christenson, Spencer & Dyke, J. Eng.
Mech. 130 (2004) 366: peak and normed drift ratio, floor acceleration and base shear, each over its
uncontrolled value; recalled, the paper was not read here); here the ratios are of the maxima over
floors, and the RMS stands in for the benchmark's normed (energy) values.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ._checks import check_finite, float_array
from .errors import ScenarioError

__all__ = ["SeismicCriteria", "SeismicResponses", "seismic_criteria", "seismic_responses_from"]


@dataclass(frozen=True, eq=False, kw_only=True)
class SeismicResponses:
    """Time histories of one seismic run, SI units (validated and stored read-only).

    Parameters
    ----------
    displacement : array_like, shape (n_steps, n_floors)
        Floor displacements relative to the ground, m (floor 1 first).
    acceleration : array_like, shape (n_steps, n_floors)
        Absolute floor accelerations, m/s^2.
    stroke : array_like, shape (n_steps,), optional
        TMD stroke (TMD minus its floor), m.
    tmd_acceleration : array_like, shape (n_steps,), optional
        Absolute acceleration of the TMD mass, m/s^2 (for the base shear).

    Raises
    ------
    ScenarioError
        If a shape is not as above or a value is not finite.
    """

    displacement: np.ndarray
    acceleration: np.ndarray
    stroke: np.ndarray | None = None
    tmd_acceleration: np.ndarray | None = None

    def __post_init__(self) -> None:
        x = float_array("displacement", self.displacement)
        if x.ndim != 2 or x.shape[0] < 1 or x.shape[1] < 1:
            raise ScenarioError(f"displacement must have shape (n_steps, n_floors) (m), got {x.shape}")
        a = float_array("acceleration", self.acceleration)
        if a.shape != x.shape:
            raise ScenarioError(f"acceleration must have the displacement's shape {x.shape} (m/s^2), got "
                                f"{a.shape}")
        check_finite("displacement", x, row="step")
        check_finite("acceleration", a, row="step")
        object.__setattr__(self, "displacement", _ro(x))
        object.__setattr__(self, "acceleration", _ro(a))
        for name, unit in (("stroke", "m"), ("tmd_acceleration", "m/s^2")):
            v = getattr(self, name)
            if v is None:
                continue
            v = float_array(name, v)
            if v.shape != (x.shape[0],):
                raise ScenarioError(f"{name} must have shape ({x.shape[0]},) ({unit}), got {v.shape}")
            check_finite(name, v, row="step")
            object.__setattr__(self, name, _ro(v))

    @property
    def n_steps(self) -> int:
        return int(self.displacement.shape[0])

    @property
    def n_floors(self) -> int:
        return int(self.displacement.shape[1])


def _ro(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def seismic_responses_from(resp) -> SeismicResponses:
    """The seismic responses of a :class:`structures.PlantResponse`: outputs ``x_<floor>``, ``a_<floor>``
    (absolute when the plant has the base-acceleration input) and, with a TMD, ``stroke`` and ``a_tmd``."""
    from structures import PlantResponse

    if not isinstance(resp, PlantResponse):
        raise ScenarioError(f"resp must be a structures.PlantResponse, got {type(resp).__name__}")
    plant = resp.plant
    names = [f"x_{f}" for f in plant.floor_names] + [f"a_{f}" for f in plant.floor_names]
    if plant.has_tmd:
        names += ["stroke", "a_tmd"]
    y = resp.select(names)
    n = plant.n_floors
    extra = {"stroke": y[:, 2 * n], "tmd_acceleration": y[:, 2 * n + 1]} if plant.has_tmd else {}
    return SeismicResponses(displacement=y[:, :n], acceleration=y[:, n:2 * n], **extra)


@dataclass(frozen=True)
class SeismicCriteria:
    """Seismic criteria of a controlled run and its uncontrolled reference (see the module docstring).

    Attributes
    ----------
    peak_drift_ratio, rms_drift_ratio : float
        Ratio controlled / uncontrolled of the worst storey's peak and RMS interstorey drift ratio, -.
    peak_acceleration : float
        Ratio of the peak absolute floor accelerations, -.
    peak_base_shear : float
        Ratio of the peak base shears, -.
    peak_stroke, rms_stroke : float or None
        TMD stroke of the controlled run, m (None without a stroke).
    controlled, uncontrolled : dict
        The absolute values of each run: ``peak_drift_ratio`` (-), ``rms_drift_ratio`` (-),
        ``peak_drift_storey`` and ``rms_drift_storey`` (1-based), ``peak_acceleration`` (m/s^2),
        ``peak_acceleration_floor``, ``peak_base_shear`` (N).
    n_steps : int
        Samples evaluated.
    """

    peak_drift_ratio: float
    rms_drift_ratio: float
    peak_acceleration: float
    peak_base_shear: float
    peak_stroke: float | None
    rms_stroke: float | None
    controlled: dict[str, float]
    uncontrolled: dict[str, float]
    n_steps: int

    #: The ratio criteria, in order.
    ratios = ("peak_drift_ratio", "rms_drift_ratio", "peak_acceleration", "peak_base_shear")

    def to_dict(self) -> dict[str, Any]:
        """Plain Python values (JSON-serialisable)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = dict(v) if isinstance(v, dict) else v
        return out

    def __str__(self) -> str:
        c, u = self.controlled, self.uncontrolled
        rows = [
            ("peak interstorey drift ratio", "peak_drift_ratio", "-", 1.0),
            ("RMS interstorey drift ratio", "rms_drift_ratio", "-", 1.0),
            ("peak absolute floor acceleration", "peak_acceleration", "m/s^2", 1.0),
            ("peak base shear", "peak_base_shear", "MN", 1e-6),
        ]
        lines = [f"Seismic criteria ({self.n_steps} samples): controlled / uncontrolled"]
        for text, key, unit, f in rows:
            lines.append(f"  {text:<34}{getattr(self, key):8.4f}   ({c[key] * f:.4g} / {u[key] * f:.4g} "
                         f"{unit})")
        if self.peak_stroke is not None:
            lines.append(f"  TMD stroke: peak {self.peak_stroke:.4g} m, RMS {self.rms_stroke:.4g} m")
        return "\n".join(lines)


def _run_values(r: SeismicResponses, heights: np.ndarray, masses: np.ndarray, tmd_mass: float | None,
                who: str) -> dict[str, float]:
    x = r.displacement
    drift = np.diff(x, axis=1, prepend=0.0) / heights  # (n_steps, n_floors)
    peak_d = np.max(np.abs(drift), axis=0)
    rms_d = np.sqrt(np.mean(drift**2, axis=0))
    peak_a = np.max(np.abs(r.acceleration), axis=0)
    shear = r.acceleration @ masses
    if tmd_mass is not None and r.tmd_acceleration is not None:
        shear = shear + tmd_mass * r.tmd_acceleration
    elif tmd_mass is not None and r.stroke is not None:
        raise ScenarioError(f"{who}: has a TMD stroke but no tmd_acceleration; the base shear needs it "
                            "(give tmd_acceleration, or tmd_mass=None to leave the TMD out)")
    return {
        "peak_drift_ratio": float(np.max(peak_d)), "peak_drift_storey": int(np.argmax(peak_d)) + 1,
        "rms_drift_ratio": float(np.max(rms_d)), "rms_drift_storey": int(np.argmax(rms_d)) + 1,
        "peak_acceleration": float(np.max(peak_a)), "peak_acceleration_floor": int(np.argmax(peak_a)) + 1,
        "peak_base_shear": float(np.max(np.abs(shear))),
    }


def seismic_criteria(controlled: SeismicResponses, uncontrolled: SeismicResponses, *, storey_heights,
                     floor_masses, tmd_mass: float | None = None) -> SeismicCriteria:
    """Seismic criteria of ``controlled`` against ``uncontrolled`` (module docstring).

    Parameters
    ----------
    controlled, uncontrolled : SeismicResponses
        The two runs under the same ground motion (same floors and samples).
    storey_heights : array_like, shape (n_floors,)
        Storey heights, m (floor i minus floor i - 1; the first from the ground).
    floor_masses : array_like, shape (n_floors,)
        Floor masses, kg.
    tmd_mass : float, optional
        TMD mass, kg: its inertia force ``tmd_mass * tmd_acceleration`` joins the base shear of every run
        that has ``tmd_acceleration``.

    Returns
    -------
    SeismicCriteria

    Raises
    ------
    ScenarioError
        If the runs differ in shape, a height or mass is not positive and finite, a ratio's denominator is
        zero, or a run with a stroke lacks the TMD acceleration while ``tmd_mass`` is given.
    """
    for name, r in (("controlled", controlled), ("uncontrolled", uncontrolled)):
        if not isinstance(r, SeismicResponses):
            raise ScenarioError(f"{name} must be a SeismicResponses, got {type(r).__name__}")
    if controlled.displacement.shape != uncontrolled.displacement.shape:
        raise ScenarioError(f"controlled and uncontrolled must have the same (n_steps, n_floors), got "
                            f"{controlled.displacement.shape} and {uncontrolled.displacement.shape}")
    nf = controlled.n_floors
    vecs = {}
    for name, value, unit in (("storey_heights", storey_heights, "m"), ("floor_masses", floor_masses, "kg")):
        v = float_array(name, value)
        if v.shape != (nf,):
            raise ScenarioError(f"{name} must have shape ({nf},) ({unit}, one per floor), got {v.shape}")
        if not np.all(np.isfinite(v) & (v > 0)):
            i = int(np.flatnonzero(~(np.isfinite(v) & (v > 0)))[0])
            raise ScenarioError(f"{name} must be positive and finite ({unit}), got {float(v[i])!r} at floor "
                                f"{i + 1}")
        vecs[name] = v
    if tmd_mass is not None:
        real = int | float | np.integer | np.floating
        number = not isinstance(tmd_mass, bool) and isinstance(tmd_mass, real)
        if not number or not (np.isfinite(tmd_mass) and tmd_mass > 0):
            raise ScenarioError(f"tmd_mass must be a positive finite number (kg) or None, got {tmd_mass!r}")
        tmd_mass = float(tmd_mass)
    c = _run_values(controlled, vecs["storey_heights"], vecs["floor_masses"], tmd_mass, "controlled")
    u = _run_values(uncontrolled, vecs["storey_heights"], vecs["floor_masses"], tmd_mass, "uncontrolled")
    ratios = {}
    for k in SeismicCriteria.ratios:
        if not u[k] > 0:
            raise ScenarioError(f"uncontrolled {k} is {u[k]!r}: cannot normalise (is the ground motion "
                                "zero?)")
        ratios[k] = c[k] / u[k]
    d = controlled.stroke
    return SeismicCriteria(
        **ratios,
        peak_stroke=None if d is None else float(np.max(np.abs(d))),
        rms_stroke=None if d is None else float(np.sqrt(np.mean(d**2))),
        controlled=c, uncontrolled=u, n_steps=controlled.n_steps,
    )
