"""Physically sensible ranges of the scenario values where a value outside can only be a typo.

The kinds check their keys' types and signs when they are parsed; a value of the right type and sign can still
be absurd (``mean_speed = 1e300``), and such a value used to pass every check and fail the run only after the
FMUs were built (an overflow in the load's numerics, exit 1). :func:`check_physical_ranges` refuses it with the
scenario's other checks (:func:`scenarios.scenario_checks.check_values`: before anything is built, ``masmpc run``
exits 2). Each bound is far above anything a study of the benchmark class would ask for (the reasons are in
:data:`RANGES` and ``docs/decisions.md``), so it refuses typos and unit slips only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import ScenarioError

__all__ = ["PhysicalRange", "RANGES", "check_physical_ranges", "check_range"]


@dataclass(frozen=True)
class PhysicalRange:
    """The sensible values ``(0, high]`` of one quantity.

    Attributes
    ----------
    what : str
        The quantity, for messages (``"a wind speed"``).
    high : float
        The largest sensible value, in ``unit``.
    unit : str
    why : str
        Why nothing above ``high`` can be meant (one clause, for messages).
    """

    what: str
    high: float
    unit: str
    why: str


#: The bounds, by quantity.
RANGES = {
    "mean_speed": PhysicalRange("a mean wind speed", 150.0, "m/s",
                                "faster than any wind measured: the highest gust on record is 113 m/s"),
    "pga": PhysicalRange("a peak ground acceleration", 100.0, "m/s^2",
                         "about 10 g: the largest PGA on record is about 4.4 g"),
    "pga_g": PhysicalRange("a peak ground acceleration", 10.0, "g", "the largest PGA on record is about 4.4 g"),
    "tmd_mass": PhysicalRange("a TMD mass", 1e8, "kg",
                              "100,000 t, a hundred times the heaviest TMD built (1,000 t)"),
    "floor_mass": PhysicalRange("a floor mass", 1e8, "kg",
                                "100,000 t, fifty times a floor of the 76-storey benchmark"),
}


def check_range(where: str, value, quantity: str) -> None:
    """``value`` is within the sensible range of ``quantity`` (a key of :data:`RANGES`), or a ScenarioError
    naming ``where``, the value and the range. Non-finite or non-positive values are the kinds' own checks and
    pass here."""
    r = RANGES[quantity]
    v = float(value)
    if math.isfinite(v) and v > r.high:
        raise ScenarioError(f"{where}: expected {r.what} in (0, {r.high:g}] {r.unit} ({r.why}), got {v:g}")


def _mean_speeds(load):
    """The mean wind speed(s) of a wind load kind (a number, a schedule's values), or ()."""
    speed = getattr(load, "mean_speed", None)
    if speed is None and hasattr(load, "field"):
        speed = getattr(load.field, "mean_speed", None)
    if speed is None:
        return ()
    values = getattr(speed, "values", None)  # a Schedule
    return tuple(values) if values is not None else (speed,)


def check_physical_ranges(sc) -> None:
    """The scenario's wind speeds (the load's and the training run's), PGA and TMD mass within :data:`RANGES`.

    Raises
    ------
    ScenarioError
        Naming the key (``load.mean_speed``, ``training.mean_speed``, ``tmd.mass``), the value and the range.
        A floor table's masses are checked against ``RANGES["floor_mass"]`` where the table is read, cell by
        cell (:mod:`scenarios.buildings.floor_table`).
    """
    for v in _mean_speeds(sc.load):
        check_range("load.mean_speed", v, "mean_speed")
    if sc.training.mean_speed is not None:  # the training run's wind (scenarios.training_stage.training_load_kind)
        check_range("training.mean_speed", sc.training.mean_speed, "mean_speed")
    given = (sc.table or {}).get("load", {})
    if isinstance(given, dict) and isinstance(given.get("pga_g"), int | float):  # as the file gave it, in g
        check_range("load.pga_g", given["pga_g"], "pga_g")
    if getattr(sc.load, "pga", None) is not None:  # pga_g is held as pga (m/s^2) once parsed
        check_range("load.pga (or pga_g x 9.80665)", sc.load.pga, "pga")
    if sc.tmd.mass is not None:
        check_range("tmd.mass", sc.tmd.mass, "tmd_mass")
