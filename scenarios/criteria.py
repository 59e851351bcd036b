"""Evaluation criteria J1..J12 of the wind-excited 76-storey benchmark building.

Yang, Agrawal, Samali & Wu, "Benchmark problem for response control of wind-excited tall buildings",
J. Eng. Mech. 130(4), 437-446, 2004. The criteria compare a controlled run with the uncontrolled
building under the same wind record. ``sigma`` is an RMS value, ``hat`` a peak value (largest absolute
value), both over the evaluated window (after ``skip``) and both about zero (not about the mean: the
benchmark's across-wind load has zero mean). Subscript ``o`` is the uncontrolled building; ``a_i`` is the
absolute acceleration of floor i, ``x_i`` its displacement, ``d`` the device stroke (TMD minus floor)
and ``p`` the control power.

The criteria (A, A', X, X' are floor sets; units in brackets)::

    J1   max_{i in A}   sigma_a_i / sigma_a_75,o     A  = {1, 30, 50, 55, 60, 65, 70, 75}   [-]
    J2   mean_{i in A'} sigma_a_i / sigma_a_i,o      A' = {50, 55, 60, 65, 70, 75}          [-]
    J3   max_{i in X}   sigma_x_i / sigma_x_76,o     X  = A + {76}                          [-]
    J4   mean_{i in X'} sigma_x_i / sigma_x_i,o      X' = A' + {76}                         [-]
    J5   sigma_d / sigma_x_76,o                      RMS stroke / uncontrolled RMS roof     [-]
    J6   sigma_p = sqrt(mean(p^2))                   RMS control power                      [W]
    J7   J1 with peaks in place of RMS values                                               [-]
    J8   J2 with peaks                                                                      [-]
    J9   J3 with peaks                                                                      [-]
    J10  J4 with peaks                                                                      [-]
    J11  hat_d / hat_x_76,o                          peak stroke / uncontrolled peak roof   [-]
    J12  hat_p = max |p|                             peak control power                     [W]

The acceleration criteria leave out floor 76 (the roof, which carries the device); the displacement
criteria include it and are normalised by it. J1, J3, J7 and J9 normalise the worst
evaluated floor by one reference floor of the uncontrolled building; J2, J4, J8 and J10 average
floor-by-floor ratios. The paper reports J6 and J12 in kW (recalled); here they are in W like everything else.

Other buildings: the criteria keep their formulas, the floor sets follow the building
(:class:`scenarios.criteria_floors.CriteriaFloors`: the benchmark's sets above, or the generic rule).

The benchmark's RMS constraints: :mod:`scenarios.constraints`.

Provenance (what was checked, and what was not)
-----------------------------------------------
- The paper's abstract (stored copies of the JEM 2004 paper and of its conference version, e.g.
  scribd.com/document/421118141 and scribd.com/document/728477897) confirms the setting only: "either
  an active tuned mass damper or an active mass driver can be installed on the top floor" and "Control
  constraints and evaluation criteria are presented for the design problem". The section defining the
  criteria could not be read in any stored source, nor could the benchmark's MATLAB evaluation files.
- The formulas, floor sets and limits above are therefore the team's recollection of the paper
  (the structure reliable, the index sets worth a second check) and agree with the
  implementer's own independent recollection: J1 over floors 1, 30, 50-75 in steps of 5 normalised
  by the uncontrolled floor 75; J2 averaging the six floors 50-75; J3/J4 the same for displacements
  with floor 76 added and J3 normalised by floor 76; J5 the stroke over the uncontrolled roof
  displacement; J6 the RMS of ``stroke velocity x control force``; J7-J12 the peak versions.
- Choice where recollections could differ: J3 (and J9) is taken as the worst of the nine displacement
  floors over the uncontrolled roof, not the roof alone. For this cantilever the roof has the largest
  displacement in any realistic run, and then the two readings give the same number.
- Not verified either: the limits 100 kN and 30 cm (they are keyword options of
  :func:`scenarios.constraints.check_constraints`), and the paper's uncontrolled RMS values (about 9 cm/s^2 at floor 75 and
  10 cm at floor 76, NOTES), which are not used here: the uncontrolled run is always an input.

Control power for this package's semi-active TMD (:func:`responses_from`): ``device="actuator"`` takes
the active force ``f_a`` and its power ``f_a x stroke velocity`` (the benchmark's active sample
controller; zero for a purely semi-active run, which draws no actuator power); ``device="damper"``
takes the semi-active damper's force ``c x stroke velocity`` and the power it dissipates,
``c x stroke velocity^2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ._checks import check_finite
from ._checks import float_array as _as_float_array
from ._checks import positive as _positive_number
from ._checks import readonly as _readonly
from .criteria_floors import (
    ACCELERATION_FLOORS,
    ACCELERATION_MEAN_FLOORS,
    DISPLACEMENT_FLOORS,
    DISPLACEMENT_MEAN_FLOORS,
    N_FLOORS,
    CriteriaFloors,
)
from .errors import ScenarioError

__all__ = [
    "ACCELERATION_FLOORS",
    "ACCELERATION_MEAN_FLOORS",
    "BenchmarkCriteria",
    "BenchmarkResponses",
    "CriteriaFloors",
    "DISPLACEMENT_FLOORS",
    "DISPLACEMENT_MEAN_FLOORS",
    "N_FLOORS",
    "benchmark_criteria",
    "responses_from",
]

# ---------------------------------------------------------------------------------------- checks




def _floor_table(name: str, value, unit: str, n_steps: int | None, n_floors: int = N_FLOORS) -> np.ndarray:
    arr = _as_float_array(name, value)
    rows = "n_steps" if n_steps is None else str(n_steps)
    if arr.ndim != 2 or arr.shape[1] != n_floors or arr.shape[0] < 1 or (
        n_steps is not None and arr.shape[0] != n_steps
    ):
        raise ScenarioError(
            f"{name} must have shape ({rows}, {n_floors}) ({unit}, one column per floor), got {arr.shape}"
        )
    check_finite(name, arr, row="step")
    arr.setflags(write=False)
    return arr


def _series(name: str, value, unit: str, n_steps: int) -> np.ndarray | None:
    if value is None:
        return None
    arr = _as_float_array(name, value)
    if arr.shape != (n_steps,):
        raise ScenarioError(f"{name} must have shape ({n_steps},) ({unit}), got {arr.shape}")
    check_finite(name, arr, row="step")
    arr.setflags(write=False)
    return arr




# ---------------------------------------------------------------------------------------- inputs
@dataclass(frozen=True, eq=False, kw_only=True)
class BenchmarkResponses:
    """Time histories of one run of the 76-storey building, in SI units.

    Build one from a simulation with :func:`responses_from`, or directly from arrays (validated and
    stored read-only).

    Parameters
    ----------
    displacement : array_like, shape (n_steps, n_floors)
        Floor displacements ``x_1..x_n``, m; column ``i - 1`` is floor ``i``.
    acceleration : array_like, shape (n_steps, n_floors)
        Absolute floor accelerations ``a_1..a_n``, m/s^2.
    stroke : array_like, shape (n_steps,), optional
        Device stroke (TMD or active mass minus floor), m. None for a run without a device.
    force : array_like, shape (n_steps,), optional
        Control force of the device, N (for :func:`scenarios.constraints.check_constraints`).
    power : array_like, shape (n_steps,), optional
        Control power, W (J6, J12).
    dt : float, optional
        Sample interval, s (needed for ``skip`` in seconds).
    n_floors : int
        Floors of the building, 76 (the benchmark) by default.

    Raises
    ------
    ScenarioError
        If a shape is not as above, a value is not finite, or ``dt`` is not a positive number.
    """

    displacement: np.ndarray
    acceleration: np.ndarray
    stroke: np.ndarray | None = None
    force: np.ndarray | None = None
    power: np.ndarray | None = None
    dt: float | None = None
    n_floors: int = N_FLOORS

    def __post_init__(self) -> None:
        nf = self.n_floors
        if isinstance(nf, bool) or not isinstance(nf, int | np.integer) or nf < 1:
            raise ScenarioError(f"n_floors must be an integer >= 1, got {nf!r}")
        x = _floor_table("displacement", self.displacement, "m", None, int(nf))
        n = x.shape[0]
        a = _floor_table("acceleration", self.acceleration, "m/s^2", n, int(nf))
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("displacement", x)
        set_("acceleration", a)
        set_("stroke", _series("stroke", self.stroke, "m", n))
        set_("force", _series("force", self.force, "N", n))
        set_("power", _series("power", self.power, "W", n))
        if self.dt is not None:
            set_("dt", _positive_number("dt", self.dt, "s"))

    @property
    def n_steps(self) -> int:
        """Number of samples."""
        return self.displacement.shape[0]


def responses_from(resp, *, device: Literal["actuator", "damper"] = "actuator") -> BenchmarkResponses:
    """The benchmark responses of a :class:`structures.PlantResponse` of the 76-storey building.

    Reads the outputs ``x_1..x_76`` and ``a_1..a_76`` at all ``n_steps + 1`` output times and, when
    the plant has a TMD, ``stroke`` and the device's force and power.

    Parameters
    ----------
    resp : structures.PlantResponse
        A simulation of ``structures.benchmark76.building()`` or ``with_tmd()`` (or their plants with
        modal truncation: the outputs are the same).
    device : {"actuator", "damper"}
        Whose force and power the criteria see: ``"actuator"`` the active force ``f_a`` (N) and
        ``actuator_power = f_a x stroke_velocity`` (W); ``"damper"`` the semi-active damper's
        ``damper_force`` (N) and ``damper_power`` (W, dissipated).

    Returns
    -------
    BenchmarkResponses
        With ``stroke``, ``force`` and ``power`` None when the plant has no TMD; ``dt`` from
        ``resp.time``.

    Raises
    ------
    ScenarioError
        If ``resp`` is not a PlantResponse of a 76-floor plant, or ``device`` is unknown.
    """
    from structures import PlantResponse

    if not isinstance(resp, PlantResponse):
        raise ScenarioError(f"resp must be a structures.PlantResponse, got {type(resp).__name__}")
    if device not in ("actuator", "damper"):
        raise ScenarioError(f"device must be 'actuator' or 'damper', got {device!r}")
    plant = resp.plant
    floors = tuple(str(i) for i in range(1, N_FLOORS + 1))
    if plant.n_floors != N_FLOORS or not set(floors) <= set(plant.floor_names):
        raise ScenarioError(
            f"resp must come from a plant with floors 1..{N_FLOORS} (the benchmark building), got "
            f"{plant.n_floors} floors named {plant.floor_names[0]!r}..{plant.floor_names[-1]!r}"
        )
    names = [f"x_{f}" for f in floors] + [f"a_{f}" for f in floors]
    extra: dict[str, Any] = {}
    if plant.has_tmd:
        names += ["stroke"] + (["actuator_power"] if device == "actuator" else ["damper_force", "damper_power"])
    y = resp.select(names)
    if plant.has_tmd:
        extra["stroke"] = y[:, 2 * N_FLOORS]
        if device == "actuator":
            fa = np.asarray(resp.active_force, dtype=float)
            extra["force"] = np.concatenate([fa, fa[-1:]])  # outputs at t_N use the last inputs
            extra["power"] = y[:, 2 * N_FLOORS + 1]
        else:
            extra["force"] = y[:, 2 * N_FLOORS + 1]
            extra["power"] = y[:, 2 * N_FLOORS + 2]
    t = np.asarray(resp.time, dtype=float)
    dt = float(t[1] - t[0]) if t.size > 1 else None
    return BenchmarkResponses(
        displacement=y[:, :N_FLOORS], acceleration=y[:, N_FLOORS:2 * N_FLOORS], dt=dt, **extra
    )


# ---------------------------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class BenchmarkCriteria:
    """The criteria J1..J12 and the per-floor tables they come from (see the module docstring).

    Attributes
    ----------
    J1 .. J12 : float or None
        The criteria; J6 and J12 in W, the others dimensionless. J5 and J11 are None when the
        controlled run has no stroke, J6 and J12 when it has no power.
    rms_acceleration, rms_acceleration_uncontrolled : ndarray, shape (76,)
        RMS absolute acceleration per floor (index ``floor - 1``), m/s^2.
    peak_acceleration, peak_acceleration_uncontrolled : ndarray, shape (76,)
        Peak absolute acceleration per floor, m/s^2.
    rms_displacement, rms_displacement_uncontrolled : ndarray, shape (76,)
        RMS displacement per floor, m.
    peak_displacement, peak_displacement_uncontrolled : ndarray, shape (76,)
        Peak displacement per floor, m.
    rms_stroke, peak_stroke : float or None
        Of the controlled run, m.
    rms_force, peak_force : float or None
        Control force of the controlled run, N.
    rms_power, peak_power : float or None
        Control power of the controlled run, W (equal to J6 and J12).
    n_steps : int
        Samples evaluated (after the skip).
    skip_steps : int
        Samples removed at the start.
    floors : CriteriaFloors
        The floor sets used (the benchmark's by default).
    """

    J1: float
    J2: float
    J3: float
    J4: float
    J5: float | None
    J6: float | None
    J7: float
    J8: float
    J9: float
    J10: float
    J11: float | None
    J12: float | None
    rms_acceleration: np.ndarray = field(repr=False)
    rms_acceleration_uncontrolled: np.ndarray = field(repr=False)
    peak_acceleration: np.ndarray = field(repr=False)
    peak_acceleration_uncontrolled: np.ndarray = field(repr=False)
    rms_displacement: np.ndarray = field(repr=False)
    rms_displacement_uncontrolled: np.ndarray = field(repr=False)
    peak_displacement: np.ndarray = field(repr=False)
    peak_displacement_uncontrolled: np.ndarray = field(repr=False)
    rms_stroke: float | None
    peak_stroke: float | None
    rms_force: float | None
    peak_force: float | None
    rms_power: float | None
    peak_power: float | None
    n_steps: int
    skip_steps: int
    floors: CriteriaFloors = field(default_factory=CriteriaFloors.benchmark76, repr=False)

    #: Names of the criteria, in order.
    names = tuple(f"J{i}" for i in range(1, 13))
    #: Names of the per-floor tables (each shape (76,)).
    tables = (
        "rms_acceleration", "rms_acceleration_uncontrolled", "peak_acceleration",
        "peak_acceleration_uncontrolled", "rms_displacement", "rms_displacement_uncontrolled",
        "peak_displacement", "peak_displacement_uncontrolled",
    )

    @property
    def criteria(self) -> dict[str, float | None]:
        """``{"J1": ..., ..., "J12": ...}``."""
        return {k: getattr(self, k) for k in self.names}

    def to_dict(self) -> dict[str, Any]:
        """Plain Python values (JSON-serialisable): the criteria, the device statistics, the run
        sizes, ``floors`` (1..76) and each per-floor table as a list indexed like ``floors``."""
        out: dict[str, Any] = dict(self.criteria)
        for k in ("rms_stroke", "peak_stroke", "rms_force", "peak_force", "rms_power", "peak_power",
                  "n_steps", "skip_steps"):
            out[k] = getattr(self, k)
        out["floors"] = list(range(1, self.floors.n_floors + 1))
        for k in self.tables:
            out[k] = getattr(self, k).tolist()
        return out

    def __str__(self) -> str:
        lines = [
            f"Benchmark criteria (Yang et al. 2004): {self.n_steps} samples evaluated, "
            f"{self.skip_steps} skipped"
        ]
        descriptions = self.floors.descriptions()
        for k in self.names:
            unit, text = descriptions[k]
            v = getattr(self, k)
            if v is None:
                val = "     n/a"
            elif unit == "W":
                val = f"{v / 1e3:8.3f} kW"
            else:
                val = f"{v:8.4f}"
            lines.append(f"  {k:<4}{val:<12} {text}")
        dev = []
        if self.rms_stroke is not None:
            dev.append(f"stroke RMS {self.rms_stroke:.4g} m, peak {self.peak_stroke:.4g} m")
        if self.rms_force is not None:
            dev.append(f"force RMS {self.rms_force / 1e3:.4g} kN, peak {self.peak_force / 1e3:.4g} kN")
        if dev:
            lines.append("  device: " + "; ".join(dev))
        lines.append(
            "  floor   RMS a [m/s2] (uncontrolled)   peak a [m/s2] (uncontrolled)"
            "   RMS x [m] (uncontrolled)   peak x [m] (uncontrolled)"
        )
        for f in self.floors.listed:
            i = f - 1
            lines.append(
                f"  {f:>5}   {self.rms_acceleration[i]:10.4g} ({self.rms_acceleration_uncontrolled[i]:10.4g})"
                f"   {self.peak_acceleration[i]:11.4g} ({self.peak_acceleration_uncontrolled[i]:10.4g})"
                f"   {self.rms_displacement[i]:9.4g} ({self.rms_displacement_uncontrolled[i]:9.4g})"
                f"   {self.peak_displacement[i]:9.4g} ({self.peak_displacement_uncontrolled[i]:9.4g})"
            )
        return "\n".join(lines)


def _skip_steps(skip: float, skip_steps: int, dt: float | None) -> int:
    if isinstance(skip_steps, bool) or not isinstance(skip_steps, int | np.integer) or skip_steps < 0:
        raise ScenarioError(f"skip_steps must be a non-negative integer, got {skip_steps!r}")
    if isinstance(skip, bool) or not isinstance(skip, int | float | np.integer | np.floating) or not (
        math.isfinite(skip) and skip >= 0
    ):
        raise ScenarioError(f"skip must be a non-negative number of seconds, got {skip!r}")
    if skip == 0:
        return int(skip_steps)
    if skip_steps:
        raise ScenarioError(
            f"give skip (s) or skip_steps (samples), not both: got skip={skip!r}, skip_steps={skip_steps!r}"
        )
    if dt is None:
        raise ScenarioError(
            f"skip={skip!r} s needs the sample interval: expected dt on both responses, got dt=None "
            "(use skip_steps, or set dt)"
        )
    return int(math.ceil(skip / dt - 1e-9))


def _rms(a: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(np.square(a), axis=0))


def _peak(a: np.ndarray) -> np.ndarray:
    return np.max(np.abs(a), axis=0)


def _check_denominators(stat: str, kind: str, unit: str, values: np.ndarray, floors, uses: str) -> None:
    for f in floors:
        v = values[f - 1]
        if not v > 0:
            raise ScenarioError(
                f"uncontrolled {stat} {kind} of floor {f} must be positive ({uses} divide by it), "
                f"got {v} {unit}"
            )


def benchmark_criteria(
    controlled: BenchmarkResponses,
    uncontrolled: BenchmarkResponses,
    *,
    skip: float = 0.0,
    skip_steps: int = 0,
    floors: CriteriaFloors | None = None,
) -> BenchmarkCriteria:
    """The benchmark's criteria J1..J12 of a controlled run against the uncontrolled building.

    Parameters
    ----------
    controlled : BenchmarkResponses
        The run with control (e.g. ``responses_from(plant_with_tmd_response)``).
    uncontrolled : BenchmarkResponses
        The building without control devices under the same wind record: same number of samples
        and, when both give one, the same ``dt``. Its stroke, force and power are not used.

    Other Parameters
    ----------------
    skip : float
        Seconds to drop at the start of both runs (runs start from rest; the first mode of the
        bare building takes about 100 s to settle at 1 % damping). Needs ``dt``; rounded up to whole
        samples.
    skip_steps : int
        Samples to drop instead (give one of ``skip`` and ``skip_steps``).
    floors : CriteriaFloors, optional
        The floor sets; default the benchmark's (:meth:`CriteriaFloors.benchmark76`). Its ``n_floors`` must
        be the responses' ``n_floors``.

    Returns
    -------
    BenchmarkCriteria
        The formulas, floor sets and units are in the module docstring.

    Raises
    ------
    ScenarioError
        If an argument is not a BenchmarkResponses, the runs differ in length or ``dt``, the skip
        is invalid or leaves no sample, or an uncontrolled RMS or peak value that a criterion
        divides by is zero.
    """
    for name, r in (("controlled", controlled), ("uncontrolled", uncontrolled)):
        if not isinstance(r, BenchmarkResponses):
            raise ScenarioError(
                f"{name} must be a BenchmarkResponses (see responses_from), got {type(r).__name__}"
            )
    if uncontrolled.n_steps != controlled.n_steps:
        raise ScenarioError(
            "uncontrolled must have as many samples as controlled (the same wind record): "
            f"expected {controlled.n_steps}, got {uncontrolled.n_steps}"
        )
    dts = [r.dt for r in (controlled, uncontrolled) if r.dt is not None]
    if len(dts) == 2 and not math.isclose(dts[0], dts[1], rel_tol=1e-9):
        raise ScenarioError(f"uncontrolled must have the dt of controlled: expected {dts[0]} s, got {dts[1]} s")
    dt = dts[0] if len(dts) == 2 else None
    fl = CriteriaFloors.benchmark76() if floors is None else floors
    if not isinstance(fl, CriteriaFloors):
        raise ScenarioError(f"floors must be a CriteriaFloors, got {type(fl).__name__}")
    for name, r in (("controlled", controlled), ("uncontrolled", uncontrolled)):
        if r.n_floors != fl.n_floors:
            raise ScenarioError(f"{name} must have the {fl.n_floors} floors of floors.n_floors, got {r.n_floors}")
    k = _skip_steps(skip, skip_steps, dt)
    n = controlled.n_steps - k
    if n < 1:
        raise ScenarioError(
            f"the skip must leave at least one sample: expected fewer than {controlled.n_steps} "
            f"skipped samples, got {k}"
        )
    c, u = controlled, uncontrolled
    a_c, a_u = c.acceleration[k:], u.acceleration[k:]
    x_c, x_u = c.displacement[k:], u.displacement[k:]
    rms_a_c, rms_a_u, pk_a_c, pk_a_u = _rms(a_c), _rms(a_u), _peak(a_c), _peak(a_u)
    rms_x_c, rms_x_u, pk_x_c, pk_x_u = _rms(x_c), _rms(x_u), _peak(x_c), _peak(x_u)

    ref_a, ref_x = fl.acceleration_reference, fl.displacement_reference
    acc_den, disp_den = sorted({ref_a, *fl.acceleration_mean}), sorted({ref_x, *fl.displacement_mean})
    _check_denominators("RMS", "acceleration", "m/s^2", rms_a_u, acc_den, "J1, J2")
    _check_denominators("peak", "acceleration", "m/s^2", pk_a_u, acc_den, "J7, J8")
    _check_denominators("RMS", "displacement", "m", rms_x_u, disp_den, "J3, J4, J5")
    _check_denominators("peak", "displacement", "m", pk_x_u, disp_den, "J9, J10, J11")

    idx = lambda floors: np.asarray(floors) - 1  # noqa: E731
    worst = lambda ctrl, floors, unc, ref: float(np.max(ctrl[idx(floors)]) / unc[ref - 1])  # noqa: E731
    mean_ratio = lambda ctrl, unc, floors: float(np.mean(ctrl[idx(floors)] / unc[idx(floors)]))  # noqa: E731

    def device(series):
        if series is None:
            return None, None
        s = series[k:]
        return float(_rms(s)), float(_peak(s))

    rms_d, pk_d = device(c.stroke)
    rms_f, pk_f = device(c.force)
    rms_p, pk_p = device(c.power)
    return BenchmarkCriteria(
        J1=worst(rms_a_c, fl.acceleration, rms_a_u, ref_a),
        J2=mean_ratio(rms_a_c, rms_a_u, fl.acceleration_mean),
        J3=worst(rms_x_c, fl.displacement, rms_x_u, ref_x),
        J4=mean_ratio(rms_x_c, rms_x_u, fl.displacement_mean),
        J5=None if rms_d is None else rms_d / float(rms_x_u[ref_x - 1]),
        J6=rms_p,
        J7=worst(pk_a_c, fl.acceleration, pk_a_u, ref_a),
        J8=mean_ratio(pk_a_c, pk_a_u, fl.acceleration_mean),
        J9=worst(pk_x_c, fl.displacement, pk_x_u, ref_x),
        J10=mean_ratio(pk_x_c, pk_x_u, fl.displacement_mean),
        J11=None if pk_d is None else pk_d / float(pk_x_u[ref_x - 1]),
        J12=pk_p,
        rms_acceleration=_readonly(rms_a_c), rms_acceleration_uncontrolled=_readonly(rms_a_u),
        peak_acceleration=_readonly(pk_a_c), peak_acceleration_uncontrolled=_readonly(pk_a_u),
        rms_displacement=_readonly(rms_x_c), rms_displacement_uncontrolled=_readonly(rms_x_u),
        peak_displacement=_readonly(pk_x_c), peak_displacement_uncontrolled=_readonly(pk_x_u),
        rms_stroke=rms_d, peak_stroke=pk_d, rms_force=rms_f, peak_force=pk_f,
        rms_power=rms_p, peak_power=pk_p, n_steps=n, skip_steps=k, floors=fl,
    )
