"""The interface of the building kinds and their registry (:data:`BUILDING_KINDS`).

A building kind is a frozen dataclass derived from :class:`BuildingKind` and registered with :func:`register`
(the generic :class:`scenarios.registry.Registry`); its dataclass fields are its ``[building]`` keys (besides
``kind``), with their units and checks as :func:`scenarios.registry.key` metadata; the ``parse`` callables the
kinds share (:func:`file_key`, :func:`parse_damping_ratios`, :func:`parse_rayleigh`, ...) are below. A kind
reads and checks its files when it is made (a scenario with a bad floor table or matrices file is refused when
it is loaded, before anything is built) and builds the bare structural model (SI units, floor 1 at the bottom)
on demand.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ..criteria_floors import CriteriaFloors
from ..errors import ScenarioError
from ..loads import BuildingGeometry
from ..registry import Kind, Registry, key
from ..registry import number as _checked_number

__all__ = ["BUILDING_KINDS", "MAX_FLOORS", "BuildingKind", "building_kind", "check_floor_count", "floor_names",
           "parse_building", "register"]

#: Most floors a building file may give unless its ``[building]`` table raises ``max_floors``. The plant FMU
#: holds the stepper's dense (2n + 2) x (2n + 2) matrices in its C source: measured on two cores, the export
#: takes 1.4 s at 76 floors, 5.5 s at 300 and 14 s at 500 (a 13 MB FMU), growing as n^2 to n^3 (minutes for
#: 2500 floors); the tallest buildings have about 160 floors, one lateral DOF each.
MAX_FLOORS = 500

_LABEL = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]{0,63}")


def floor_names(labels) -> tuple[str, ...]:
    """The plant's names of the floors with DOF ``labels`` (the rule of :meth:`structures.Plant.from_model`):
    ``floor_<name>`` gives ``<name>``, any other label the floor's 1-based number."""
    return tuple(lab.removeprefix("floor_") if lab.startswith("floor_") else str(k + 1)
                 for k, lab in enumerate(labels))


class BuildingKind(Kind):
    """Base of the building kinds.

    Class attributes
    ----------------
    name : str
        The ``[building] kind`` value.
    keys : tuple of str
        Every key the kind's ``[building]`` table accepts besides ``kind`` (its key fields).
    summary : str
        One line for ``masmpc scenarios --kinds``.
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    section: ClassVar[str] = "building"

    # what every kind provides -------------------------------------------------------------------------
    @property
    def n_floors(self) -> int:
        """Floors (lateral DOFs) of the building."""
        raise NotImplementedError

    @property
    def labels(self) -> tuple[str, ...]:
        """DOF labels of the model, floor 1 first (default ``floor_1``..``floor_n``)."""
        return tuple(f"floor_{i + 1}" for i in range(self.n_floors))

    @property
    def floor_names(self) -> tuple[str, ...]:
        """The plant's floor names (its outputs are ``x_<name>``, ``v_<name>``, ``a_<name>``)."""
        return floor_names(self.labels)

    def model(self):
        """The bare building, a :class:`structures.StructuralModel` (SI units), built once per instance."""
        cached = self.__dict__.get("_model")
        if cached is None:
            cached = self._build()
            object.__setattr__(self, "_model", cached)
        return cached

    def _build(self):
        raise NotImplementedError

    @property
    def floor_elevations(self) -> np.ndarray:
        """Floor elevations above the base, m, shape (n_floors,)."""
        raise NotImplementedError

    def geometry(self) -> BuildingGeometry:
        """What the load generators need (elevations, storey heights, plan size, floor masses)."""
        z = np.asarray(self.floor_elevations, dtype=float)
        m = self.model()
        return BuildingGeometry(elevations=z, storey_heights=np.diff(z, prepend=0.0), width=self.width,
                                depth=self.depth, floor_masses=m.M @ np.ones(m.n_dof))

    def criteria_floors(self) -> CriteriaFloors:
        """The floors of the criteria (:class:`scenarios.criteria_floors.CriteriaFloors`): the generic rule."""
        return CriteriaFloors.generic(self.n_floors)

    @property
    def default_tmd_mass(self) -> float | None:
        """The TMD mass when ``[tmd]`` gives neither ``mass`` nor ``mass_ratio``, kg (None: one is required)."""
        return None

    def cache_key(self) -> dict[str, Any]:
        """What the plant FMUs depend on (JSON-serialisable): the kind, its keys, its files' digests."""
        raise NotImplementedError

    @property
    def fmu_stem(self) -> str:
        """Start of the plant FMUs' model identifiers (``<stem>_tmd``, ``<stem>_bare``): the building file's
        name made a C identifier of at most 40 characters (``_`` for other characters, ``b_`` before a digit),
        or the kind's name for a kind without a file."""
        path = getattr(self, "file", None)
        return fmu_stem(Path(path).stem if path is not None else self.name)

    def describe(self) -> str:
        return f"{self.name}: {self.n_floors} floors"


#: Registered building kinds by scenario name.
BUILDING_KINDS = Registry("building", section="building", default="benchmark76")

#: Class decorator: make a building kind a frozen dataclass and add it to :data:`BUILDING_KINDS`.
register = BUILDING_KINDS.register


def building_kind(name) -> type[BuildingKind]:
    """The registered kind ``name``, or a ScenarioError listing the kinds."""
    return BUILDING_KINDS.lookup(name)


def parse_building(table: dict[str, Any], *, section: str = "building", base_dir: Path | None = None) -> BuildingKind:
    """A ``[building]`` table -> its validated kind (``kind`` defaults to ``"benchmark76"``); ``base_dir``
    resolves relative files (the scenario file's folder)."""
    return BUILDING_KINDS.parse(table, section=section, context={"base_dir": base_dir})


# --------------------------------------------------------------------------- helpers shared by the kinds
def fmu_stem(text: str) -> str:
    """``text`` as the start of a C identifier: ASCII letters, digits and ``_``, at most 40 characters."""
    stem = re.sub(r"[^A-Za-z0-9_]", "_", str(text))[:40] or "building"
    return f"b_{stem}"[:40] if stem[0].isdigit() else stem


def number(where: str, value, *, unit: str = "", minimum: float | None = None, positive: bool = True) -> float:
    """A finite number (> 0 with ``positive``, >= ``minimum``), or a ScenarioError naming ``where``."""
    return _checked_number(where, value, {"unit": unit, "minimum": minimum, "positive": positive})


def resolve_file(where: str, value, base_dir: Path | None, suffixes: tuple[str, ...]) -> Path:
    """The existing file ``value`` (relative to the scenario's folder ``base_dir``) with one of ``suffixes``."""
    if not isinstance(value, str | Path) or not str(value):
        raise ScenarioError(f"{where}: expected a file name ({' or '.join(suffixes)}), got {value!r}")
    path = Path(value)
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if path.suffix.lower() not in suffixes:
        raise ScenarioError(f"{where}: expected a {' or '.join(suffixes)} file, got {str(value)!r}")
    if not path.is_file():
        rel = "" if base_dir is None else f" (relative to the scenario's folder {base_dir})"
        raise ScenarioError(f"{where}: the file {str(value)!r} does not exist{rel}; looked for {path}")
    return path


def file_key(suffixes: tuple[str, ...]):
    """A ``parse`` callable for a file key: :func:`resolve_file` against ``context["base_dir"]``."""
    def parse(where, value, meta=None, context=None) -> Path:
        return resolve_file(where, value, (context or {}).get("base_dir"), suffixes)
    return parse


def parse_damping_ratios(where: str, v, meta=None, context=None) -> tuple[float, ...]:
    """``damping_ratios = [..]``: modal damping ratios in [0, 1) (-), mode 1 first (a number: one mode)."""
    if isinstance(v, int | float) and not isinstance(v, bool):
        v = [v]
    if not isinstance(v, list | tuple) or not v:
        raise ScenarioError(f"{where}: expected a list of modal damping ratios (-), got {v!r}")
    out = tuple(number(f"{where}[{i}]", z, positive=False, minimum=0.0) for i, z in enumerate(v))
    if any(z >= 1 for z in out):
        raise ScenarioError(f"{where}: expected ratios below 1 (critical), got {v!r}")
    return out


def parse_rayleigh(where: str, v, meta=None, context=None) -> tuple[tuple[float, float], tuple[float, float]]:
    """``rayleigh = [[f1_hz, zeta1], [f2_hz, zeta2]]`` at two different frequencies."""
    if not (isinstance(v, list | tuple) and len(v) == 2 and all(isinstance(p, list | tuple) and len(p) == 2
                                                               for p in v)):
        raise ScenarioError(f"{where}: expected [[f1_hz, zeta1], [f2_hz, zeta2]], got {v!r}")
    pairs = tuple((number(f"{where}[{i}][0]", p[0], unit="Hz"),
                   number(f"{where}[{i}][1]", p[1], positive=False, minimum=0.0))
                  for i, p in enumerate(v))
    if pairs[0][0] == pairs[1][0]:
        raise ScenarioError(f"{where}: expected two different frequencies, got {pairs[0][0]:g} Hz twice")
    return pairs


def check_damping(section: str, values: dict[str, Any]) -> None:
    """At most one of ``damping_ratios`` and ``rayleigh`` given."""
    if "damping_ratios" in values and "rayleigh" in values:
        raise ScenarioError(f"{section}.rayleigh: give damping_ratios or rayleigh, not both")


# The key fields the file-based kinds share (each call a new field): damping (modal or Rayleigh), plan size.
def damping_ratios_key():
    return key(None, parse=parse_damping_ratios, doc="modal damping ratios, mode 1 first (the last repeated)")


def rayleigh_key():
    return key(None, parse=parse_rayleigh, doc="[[f1_hz, zeta1], [f2_hz, zeta2]] (instead of damping_ratios)")


def plan_key(along: bool):
    return key(42.0, unit="m", positive=True, doc=f"plan dimension {'along' if along else 'across'} the wind")


def max_floors_key():
    return key(MAX_FLOORS, minimum=1, doc=f"most floors the file may give (default {MAX_FLOORS}: bounds the FMU export)")


def check_floor_count(where: str, n: int, max_floors: int) -> int:
    """``n`` floors, 1..``max_floors``, or a ScenarioError naming ``where`` (the file), the count and the bound."""
    if n < 1:
        raise ScenarioError(f"{where}: expected at least 1 floor, got {n}")
    if n > max_floors:
        raise ScenarioError(f"{where}: {n} floors, expected at most building.max_floors = {max_floors} (the plant "
                            f"FMU's size and export time grow as floors^2 or faster: 14 s at 500 floors); raise "
                            "building.max_floors if you mean it")
    return n


def parse_dof_labels(where: str, value, meta=None, context=None) -> tuple[str, ...]:
    """A ``parse`` callable: :func:`check_dof_labels`."""
    return check_dof_labels(where, value)


def rayleigh_coefficients(pairs) -> tuple[float, float]:
    """``(alpha (1/s), beta (s))`` of ``C = alpha M + beta K`` with ratio ``zeta_i`` at ``f_i`` (Hz):
    ``zeta(omega) = alpha / (2 omega) + beta omega / 2`` (Chopra, Dynamics of Structures, section 11.4)."""
    (f1, z1), (f2, z2) = pairs
    w1, w2 = 2 * math.pi * f1, 2 * math.pi * f2
    alpha, beta = np.linalg.solve([[1 / (2 * w1), w1 / 2], [1 / (2 * w2), w2 / 2]], [z1, z2])
    return float(alpha), float(beta)


def damping_for(section: str, damping_ratios, rayleigh, M: np.ndarray, K: np.ndarray):
    """The damping argument of the builders (``ModalDamping`` or a Rayleigh matrix), N s/m."""
    import structures as st

    if damping_ratios is not None:
        if len(damping_ratios) > M.shape[0]:
            raise ScenarioError(f"{section}.damping_ratios: expected at most {M.shape[0]} ratios (one per mode), got "
                                f"{len(damping_ratios)}")
        return st.ModalDamping(damping_ratios)
    alpha, beta = rayleigh_coefficients(rayleigh)
    if alpha < 0 or beta < 0:
        raise ScenarioError(f"{section}.rayleigh: the pairs give alpha = {alpha:.4g} 1/s, beta = {beta:.4g} s; expected "
                            f"both >= 0 (a negative one makes some modes' damping negative)")
    return alpha * M + beta * K


def check_floor(where: str, floor, n_floors: int) -> int:
    """A floor number 1..n_floors, or a ScenarioError naming ``where``."""
    if isinstance(floor, bool) or not isinstance(floor, int | np.integer):
        raise ScenarioError(f"{where}: expected an integer floor 1..{n_floors}, got {floor!r}")
    if not 1 <= floor <= n_floors:
        raise ScenarioError(f"{where}: expected a floor 1..{n_floors} (the building has {n_floors} floors), got "
                            f"{floor}")
    return int(floor)


def check_dof_labels(where: str, value) -> tuple[str, ...]:
    """Distinct DOF labels in the safe set of :func:`structures.model.check_dof_label`."""
    if not isinstance(value, list) or not value:
        raise ScenarioError(f"{where}: expected a list of DOF labels, got {value!r}")
    for i, lab in enumerate(value):
        if not isinstance(lab, str) or not _LABEL.fullmatch(lab):
            raise ScenarioError(f"{where}[{i}]: expected a label of letters, digits, '_', '.', '-' (starting with a "
                                f"letter or '_', at most 64 characters), got {lab!r}")
    dup = [lab for i, lab in enumerate(value) if lab in value[:i]]
    if dup:
        raise ScenarioError(f"{where}: expected distinct labels, got {dup[0]!r} twice")
    return tuple(value)
