"""``kind = "floor_table"``: a building from a CSV table of its storeys (one row per floor, floor 1 first).

The header names each column with its unit (names are not case-sensitive; lines starting with ``#`` are
comments). Every table has

=================================================  ==========================================================
column                                             what
=================================================  ==========================================================
``storey_height_m``                                height of the storey below the floor, m
``floor_mass_kg`` or ``floor_mass_t``              lumped mass of the floor, kg or t
``floor`` (optional)                               the floor number, 1..n in order (checked, else unused)
=================================================  ==========================================================

and one of two stiffness descriptions, which chooses the builder:

- ``EI_Nm2`` or ``EI_kNm2`` (bending stiffness of the storey's element, N m^2 or kN m^2), optionally
  ``mass_per_length_kg_per_m`` or ``mass_per_length_t_per_m`` (distributed mass of the element, default 0):
  the Euler-Bernoulli cantilever of :func:`structures.cantilever` (one element per storey, consistent mass,
  rotations condensed out: the benchmark's own construction);
- ``storey_stiffness_N_per_m`` or ``storey_stiffness_kN_per_m`` (shear stiffness of the storey): the shear
  building of :func:`structures.shear_building` (diagonal M, tridiagonal K).

Damping (one is required): ``damping_ratios = [..]`` (classical modal damping, the last ratio repeated for
the higher modes) or ``rayleigh = [[f1_hz, zeta1], [f2_hz, zeta2]]`` (``C = alpha M + beta K`` with ratio
``zeta_i`` at frequency ``f_i``). ``width`` and ``depth`` (m, default 42 m as the benchmark) are the plan
dimensions the wind loads see. Example::

    [building]
    kind = "floor_table"
    file = "tower20.csv"          # relative to the scenario file
    damping_ratios = [0.02]       # 2 % in every mode
    width = 30.0                  # m
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from fmu.decimal_text import decimal

from .._checks import file_digest
from ..errors import ScenarioError
from ..physical_ranges import RANGES
from ..registry import key
from .base import (
    MAX_FLOORS,
    BuildingKind,
    check_damping,
    check_floor_count,
    damping_for,
    damping_ratios_key,
    file_key,
    max_floors_key,
    plan_key,
    rayleigh_key,
    register,
)

__all__ = ["FloorTable", "read_floor_table"]

#: Accepted columns: name -> (quantity, factor to SI).
_COLUMNS = {
    "storey_height_m": ("storey_height", 1.0),
    "floor_mass_kg": ("floor_mass", 1.0), "floor_mass_t": ("floor_mass", 1e3),
    "ei_nm2": ("EI", 1.0), "ei_knm2": ("EI", 1e3),
    "storey_stiffness_n_per_m": ("storey_stiffness", 1.0), "storey_stiffness_kn_per_m": ("storey_stiffness", 1e3),
    "mass_per_length_kg_per_m": ("mass_per_length", 1.0), "mass_per_length_t_per_m": ("mass_per_length", 1e3),
    "floor": ("floor", 1.0),
}
_UNITS = {"storey_height": "m", "floor_mass": "kg", "EI": "N m^2", "storey_stiffness": "N/m",
          "mass_per_length": "kg/m", "floor": ""}
_SPELLINGS = "storey_height_m, floor_mass_kg | floor_mass_t, and EI_Nm2 | EI_kNm2 (cantilever, optional " \
             "mass_per_length_kg_per_m | mass_per_length_t_per_m) or storey_stiffness_N_per_m | " \
             "storey_stiffness_kN_per_m (shear building); optional floor"



FLOOR_MASS = RANGES["floor_mass"]  # kg

def read_floor_table(path: Path, *, where: str = "building.file", max_floors: int = MAX_FLOORS) -> dict[str, np.ndarray]:
    """The columns of a floor table in SI units (see the module docstring), each shape (n_floors,).

    Returns
    -------
    dict of str to ndarray
        ``storey_height`` (m), ``floor_mass`` (kg) and either ``EI`` (N m^2, with ``mass_per_length``, kg/m)
        or ``storey_stiffness`` (N/m); read-only.

    Raises
    ------
    ScenarioError
        Naming the file, the column, the row and the value: unreadable file, missing, unknown or repeated
        column, a row with another number of fields than the header, a value that is not a decimal number
        (``3_5`` too, which Python's ``float`` reads as 35), a non-positive height, mass or stiffness, a negative
        distributed mass, a ``floor`` column not 1..n, more than ``max_floors`` rows (floors).
    """
    name = f"{where} {path}"
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{name}: cannot read ({getattr(exc, 'strerror', None) or exc})") from None
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ScenarioError(f"{name}: expected a header ({_SPELLINGS}) and one row per floor, got an empty file")
    rows = list(csv.reader(io.StringIO("\n".join(ln for _, ln in lines))))
    header = [h.strip() for h in rows[0]]
    quantities: dict[str, tuple[int, str, float]] = {}
    for j, h in enumerate(header):
        key = h.lower()
        if key not in _COLUMNS:
            import difflib

            close = difflib.get_close_matches(key, list(_COLUMNS), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ScenarioError(f"{name}: unknown column {h!r}{hint}; expected {_SPELLINGS}")
        q, factor = _COLUMNS[key]
        if q in quantities:
            raise ScenarioError(f"{name}: columns {quantities[q][1]!r} and {h!r} both give the {q}; keep one")
        quantities[q] = (j, h, factor)
    for q in ("storey_height", "floor_mass"):
        if q not in quantities:
            raise ScenarioError(f"{name}: missing column for the {q} ({_UNITS[q]}); expected {_SPELLINGS}, got "
                                f"{', '.join(header)}")
    if ("EI" in quantities) == ("storey_stiffness" in quantities):
        got = "both" if "EI" in quantities else "neither"
        raise ScenarioError(f"{name}: expected exactly one stiffness column, EI_Nm2 | EI_kNm2 (cantilever) or "
                            f"storey_stiffness_N_per_m | storey_stiffness_kN_per_m (shear building), got {got}")
    if "mass_per_length" in quantities and "storey_stiffness" in quantities:
        raise ScenarioError(f"{name}: column {quantities['mass_per_length'][1]!r} belongs to the cantilever (EI "
                            f"columns); a shear building has its mass at the floors")
    body = rows[1:]
    if not body:
        raise ScenarioError(f"{name}: expected one row per floor after the header, got none")
    check_floor_count(name, len(body), max_floors)
    out: dict[str, np.ndarray] = {}
    for q, (j, h, factor) in quantities.items():
        vals = np.empty(len(body))
        for r, row in enumerate(body):
            line = lines[r + 1][0]
            if len(row) != len(header):
                raise ScenarioError(f"{name}: line {line} has {len(row)} fields, expected {len(header)} (one per "
                                    f"header column)")
            try:
                v = decimal(row[j])
            except ValueError:
                raise ScenarioError(f"{name}: column {h!r}, line {line} (floor {r + 1}): expected a number, got "
                                    f"{row[j]!r}") from None
            if not np.isfinite(v) or (v < 0 if q == "mass_per_length" else v <= 0):
                bound = ">= 0" if q == "mass_per_length" else "> 0"
                raise ScenarioError(f"{name}: column {h!r}, line {line} (floor {r + 1}): expected a finite number "
                                    f"{bound}, got {row[j]!r}")
            if q == "floor_mass" and v * factor > FLOOR_MASS.high:  # a typo, not a floor (physical_ranges)
                unit = "kg" if factor == 1.0 else "t"
                raise ScenarioError(f"{name}: column {h!r}, line {line} (floor {r + 1}): expected {FLOOR_MASS.what} "
                                    f"in (0, {FLOOR_MASS.high / factor:g}] {unit} ({FLOOR_MASS.why}), got {row[j]!r}")
            vals[r] = v * factor
        out[q] = vals
    if "floor" in out:
        floors = out.pop("floor")
        expect = np.arange(1, len(body) + 1)
        bad = np.flatnonzero(floors != expect)
        if bad.size:
            r = int(bad[0])
            raise ScenarioError(f"{name}: column 'floor', line {lines[r + 1][0]}: expected floor {r + 1} (rows are "
                                f"floors 1..{len(body)}, bottom first), got {body[r][quantities['floor'][0]]!r}")
    z = np.cumsum(out["storey_height"])
    if not np.isfinite(z[-1]):
        raise ScenarioError(f"{name}: the storey heights add up to {z[-1]} m, beyond a float: expected heights of a "
                            "building")
    lost = np.flatnonzero(~(np.diff(z) > 0))
    if lost.size:  # e.g. 5e-324 m: a height the elevation cannot hold (the floors would coincide)
        r = int(lost[0]) + 1
        h = quantities["storey_height"]
        raise ScenarioError(f"{name}: column {h[1]!r}, line {lines[r + 1][0]} (floor {r + 1}): the storey height "
                            f"{body[r][h[0]]!r} is lost in the round-off of the elevation {z[r - 1]:g} m below it")
    if "EI" in out and "mass_per_length" not in out:
        out["mass_per_length"] = np.zeros(len(body))
    for v in out.values():
        v.setflags(write=False)
    return out


@register
@dataclass(frozen=True)
class FloorTable(BuildingKind):
    """A building from a floor table (CSV; see the module docstring).

    Attributes
    ----------
    file : Path
        The CSV file (resolved against the scenario's folder).
    damping_ratios : tuple of float or None
        Modal damping ratios (-), mode 1 first; the last repeated for the higher modes.
    rayleigh : tuple of two (float, float) or None
        ``((f1 (Hz), zeta1 (-)), (f2 (Hz), zeta2 (-)))`` of Rayleigh damping.
    width, depth : float
        Plan dimensions across and along the wind, m.
    """

    name: ClassVar[str] = "floor_table"
    summary: ClassVar[str] = ("a CSV of storey height, floor mass and EI (cantilever) or storey stiffness (shear "
                              "building), columns with units; modal or Rayleigh damping")

    file: Path = key(parse=file_key((".csv",)), required=', the floor table (CSV) of kind = "floor_table"',
                     doc="the floor table (CSV), relative to the scenario file")
    damping_ratios: tuple[float, ...] | None = damping_ratios_key()
    rayleigh: tuple[tuple[float, float], tuple[float, float]] | None = rayleigh_key()
    width: float = plan_key(along=False)
    depth: float = plan_key(along=True)
    max_floors: int = max_floors_key()

    def __post_init__(self) -> None:
        if (self.damping_ratios is None) == (self.rayleigh is None):
            raise ScenarioError("building.damping_ratios: a floor table needs its damping: give damping_ratios = "
                                "[..] (modal) or rayleigh = [[f1_hz, zeta1], [f2_hz, zeta2]], one of them")
        object.__setattr__(self, "_table", read_floor_table(Path(self.file), max_floors=self.max_floors))

    @classmethod
    def from_values(cls, values: dict[str, Any], *, section: str, context: dict[str, Any]) -> FloorTable:
        check_damping(section, values)
        return cls(**values)

    @property
    def table(self) -> dict[str, np.ndarray]:
        """The floor table's columns in SI units (:func:`read_floor_table`)."""
        return self.__dict__["_table"]

    @property
    def builder(self) -> str:
        """``"cantilever"`` (EI columns) or ``"shear_building"`` (storey stiffness)."""
        return "cantilever" if "EI" in self.table else "shear_building"

    @property
    def n_floors(self) -> int:
        return int(self.table["storey_height"].shape[0])

    @property
    def floor_elevations(self) -> np.ndarray:
        return np.cumsum(self.table["storey_height"])

    def _build(self):
        import structures as st

        t = self.table
        src = f"floor table {Path(self.file).name} ({self.builder})"
        if self.builder == "cantilever":
            bare = st.cantilever(t["storey_height"], t["EI"], t["mass_per_length"], t["floor_mass"], source=src)
        else:
            bare = st.shear_building(t["floor_mass"], t["storey_stiffness"], storey_heights=t["storey_height"],
                                     source=src)
        return bare.with_damping(damping_for("building", self.damping_ratios, self.rayleigh, bare.M, bare.K))

    def cache_key(self) -> dict[str, Any]:
        return {"kind": self.name, "file_sha256": file_digest(self.file), "damping_ratios": self.damping_ratios,
                "rayleigh": self.rayleigh}

    def describe(self) -> str:
        return f"floor table {Path(self.file).name}: {self.n_floors} floors, {self.builder}"
