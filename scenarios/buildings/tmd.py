"""The ``[tmd]`` table of a scenario: where the semi-active TMD sits, its mass, tuning and damping bounds.

::

    [tmd]
    floor = 76              # the floor it acts on, default the top floor
    mass = 500e3            # kg; or mass_ratio = 0.0133 (see below); default: the building kind's (benchmark:
                            #   500 t), required for the other kinds
    rule = "den_hartog"     # or "warburton" (structures.den_hartog / structures.warburton)
    mode = 1                # the mode it is tuned to
    c_min = 0.0             # N s/m, bounds of the semi-active damping (default 0 and 3 x the tuned damping),
    c_max = 2.1e5           #   or c_bounds = [0.0, 3.0]: the same as multiples of the tuned damping

``mass_ratio`` is the definition of :meth:`structures.SemiActiveTMD.tuned`: the TMD mass over the modal mass
of the tuned mode with the mode shape normalised to 1 at the TMD's floor, so the TMD's
``tuning.mass_ratio`` equals it. The TMD is tuned with that same floor (``dof``) as reference. The tuned
damping must lie within the bounds (else the passive TMD could not be the reference run).

Until version 0.2 these were ``building.tmd_mass``, ``building.tmd_rule`` and ``building.tmd_floor``; those
keys are refused with a message naming the new key.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ScenarioError
from ..registry import check_keys, key, table_keys
from .base import BuildingKind, check_floor, number

__all__ = ["LEGACY_KEYS", "TMDSpec", "legacy_key_error", "parse_tmd"]

_RULES = ("den_hartog", "warburton")
#: The old ``[building]`` keys and the ``[tmd]`` keys that replace them.
LEGACY_KEYS = {"tmd_mass": "tmd.mass", "tmd_rule": "tmd.rule", "tmd_floor": "tmd.floor"}


@dataclass(frozen=True)
class TMDSpec:
    """The scenario's TMD (see the module docstring).

    Attributes
    ----------
    floor : int or None
        Floor it acts on, 1-based; None: the top floor.
    mass : float or None
        TMD mass, kg.
    mass_ratio : float or None
        Mass over the tuned mode's modal mass normalised at ``floor`` (-); at most one of the two.
    rule : {"den_hartog", "warburton"}
    mode : int
        Tuned mode, 1-based.
    c_min, c_max : float or None
        Damping bounds, N s/m (None: 0 and 3 x the tuned damping).
    c_bounds : (float, float) or None
        The bounds as multiples of the tuned damping (instead of ``c_min``, ``c_max``).
    """

    floor: int | None = key(None, minimum=1, doc="the floor it acts on (default the top floor)")
    mass: float | None = key(None, unit="kg", positive=True, doc="default the building kind's (benchmark: 500 t)")
    mass_ratio: float | None = key(None, positive=True, doc="over the tuned mode's modal mass (instead of mass)")
    rule: str = key("den_hartog", choices=_RULES)
    mode: int = key(1, minimum=1, doc="the mode it is tuned to")
    c_min: float | None = key(None, unit="N s/m", minimum=0.0, doc="default 0")
    c_max: float | None = key(None, unit="N s/m", minimum=0.0, doc="default 3 x the tuned damping")
    c_bounds: tuple[float, float] | None = key(None, doc="[lo, hi] multiples of the tuned damping (instead)")

    def __post_init__(self) -> None:
        if self.floor is not None and (isinstance(self.floor, bool) or not isinstance(self.floor, int | np.integer)
                                       or self.floor < 1):
            raise ScenarioError(f"tmd.floor: expected an integer floor >= 1, got {self.floor!r}")
        if self.mass is not None and self.mass_ratio is not None:
            raise ScenarioError("tmd.mass_ratio: give tmd.mass (kg) or tmd.mass_ratio, not both")
        for k, unit in (("mass", "kg"), ("mass_ratio", "")):
            if getattr(self, k) is not None:
                number(f"tmd.{k}", getattr(self, k), unit=unit)
        if self.rule not in _RULES:
            raise ScenarioError(f"tmd.rule: expected one of {', '.join(map(repr, _RULES))}, got {self.rule!r}")
        if isinstance(self.mode, bool) or not isinstance(self.mode, int | np.integer) or self.mode < 1:
            raise ScenarioError(f"tmd.mode: expected an integer mode >= 1, got {self.mode!r}")
        for k in ("c_min", "c_max"):
            if getattr(self, k) is not None:
                number(f"tmd.{k}", getattr(self, k), unit="N s/m", positive=False, minimum=0.0)
        if self.c_bounds is not None:
            if self.c_min is not None or self.c_max is not None:
                raise ScenarioError("tmd.c_bounds: give c_bounds (multiples of the tuned damping) or c_min / c_max "
                                    "(N s/m), not both")
            b = self.c_bounds
            if not (isinstance(b, tuple | list) and len(b) == 2):
                raise ScenarioError(f"tmd.c_bounds: expected [lo, hi] (multiples of the tuned damping), got {b!r}")
            lo = number("tmd.c_bounds[0]", b[0], positive=False, minimum=0.0)
            hi = number("tmd.c_bounds[1]", b[1])
            if not lo <= 1.0 <= hi:
                raise ScenarioError(f"tmd.c_bounds: expected lo <= 1 <= hi (the tuned damping within the bounds), got "
                                    f"{list(b)!r}")
        if self.c_min is not None and self.c_max is not None and self.c_min > self.c_max:
            raise ScenarioError(f"tmd.c_max: expected >= tmd.c_min = {self.c_min:g} N s/m, got {self.c_max:g}")

    def floor_of(self, building: BuildingKind) -> int:
        """The TMD's floor on ``building`` (checked against its floors)."""
        return check_floor("tmd.floor", building.n_floors if self.floor is None else self.floor, building.n_floors)

    def check(self, building: BuildingKind) -> None:
        """What needs the building: the floor range, a mass (kg or ratio) when the kind has no default, the mode."""
        self.floor_of(building)
        if self.mass is None and self.mass_ratio is None and building.default_tmd_mass is None:
            raise ScenarioError(f"tmd.mass: required for a building of kind {building.name!r} (no default TMD): give "
                                f"tmd.mass (kg) or tmd.mass_ratio")
        if self.mode > building.n_floors:
            raise ScenarioError(f"tmd.mode: expected a mode 1..{building.n_floors}, got {self.mode}")

    def mass_on(self, building: BuildingKind) -> float:
        """The TMD mass on ``building``, kg (from ``mass_ratio`` the modal mass is computed)."""
        if self.mass is not None:
            return float(self.mass)
        if self.mass_ratio is not None:
            model = building.model()
            modal = float(model.modal_masses(self.mode, dof=self.floor_of(building))[self.mode - 1])
            return float(self.mass_ratio) * modal
        if building.default_tmd_mass is None:
            self.check(building)
        return float(building.default_tmd_mass)

    def device(self, building: BuildingKind):
        """The tuned :class:`structures.SemiActiveTMD` on ``building`` (bare model ``building.model()``).

        Raises
        ------
        ScenarioError
            The tuned damping outside ``[c_min, c_max]``, or the structures layer refuses the TMD.
        """
        import structures as st

        bare = building.model()
        floor = self.floor_of(building)
        try:
            t = st.SemiActiveTMD.tuned(bare, mass=self.mass_on(building), rule=self.rule, mode=self.mode, dof=floor)
        except st.StructureError as exc:
            raise ScenarioError(f"tmd: cannot tune the TMD on floor {floor}: {exc}") from None
        c = t.damping
        if self.c_bounds is not None:
            c_min, c_max = self.c_bounds[0] * c, self.c_bounds[1] * c
        else:
            c_min = 0.0 if self.c_min is None else float(self.c_min)
            c_max = 3.0 * c if self.c_max is None else float(self.c_max)
        if not c_min <= c <= c_max:
            key = "tmd.c_min" if c_min > c else "tmd.c_max"
            raise ScenarioError(f"{key}: expected the tuned damping {c:.6g} N s/m within [c_min, c_max], got "
                                f"[{c_min:.6g}, {c_max:.6g}] N s/m")
        return st.SemiActiveTMD(t.mass, t.stiffness, c, c_min, c_max, t.tuning)

    def cache_key(self) -> dict[str, Any]:
        return {k: getattr(self, k) if k != "c_bounds" or self.c_bounds is None else list(self.c_bounds)
                for k in _KEYS}


#: The ``[tmd]`` keys: the fields of :class:`TMDSpec`.
_KEYS = table_keys(TMDSpec)


def parse_tmd(table: dict[str, Any], *, section: str = "tmd") -> TMDSpec:
    """A ``[tmd]`` table -> :class:`TMDSpec` (unknown keys refused)."""
    if not isinstance(table, dict):
        raise ScenarioError(f"{section}: expected a table, got {type(table).__name__}")
    check_keys(section, table, _KEYS)
    args: dict[str, Any] = {}
    for k in ("floor", "mode"):
        if k in table:
            v = table[k]
            if isinstance(v, bool) or not isinstance(v, int):
                raise ScenarioError(f"{section}.{k}: expected an integer, got {v!r}")
            args[k] = v
    for k, unit in (("mass", "kg"), ("mass_ratio", "")):
        if k in table:
            args[k] = number(f"{section}.{k}", table[k], unit=unit)
    if "rule" in table:
        if table["rule"] not in _RULES:
            raise ScenarioError(f"{section}.rule: expected 'den_hartog' or 'warburton', got {table['rule']!r}")
        args["rule"] = table["rule"]
    for k in ("c_min", "c_max"):
        if k in table:
            args[k] = number(f"{section}.{k}", table[k], unit="N s/m", positive=False, minimum=0.0)
    if "c_bounds" in table:
        b = table["c_bounds"]
        if not (isinstance(b, list) and len(b) == 2):
            raise ScenarioError(f"{section}.c_bounds: expected [lo, hi] (multiples of the tuned damping), got {b!r}")
        args["c_bounds"] = (number(f"{section}.c_bounds[0]", b[0], positive=False, minimum=0.0),
                            number(f"{section}.c_bounds[1]", b[1]))
    if "mass_ratio" in args and not args["mass_ratio"] < 1:
        raise ScenarioError(f"{section}.mass_ratio: expected a fraction of the modal mass below 1, got "
                            f"{table['mass_ratio']!r}")
    return TMDSpec(**args)


def legacy_key_error(key: str, where: str = "") -> ScenarioError:
    """The error for an old ``building.tmd_*`` key."""
    new = LEGACY_KEYS[key]
    return ScenarioError(f"building.{key}: the TMD is now its own [tmd] table: use {new} (the same value"
                         f"{', kg' if key == 'tmd_mass' else ''}){where}")

