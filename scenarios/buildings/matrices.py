"""``kind = "matrices"``: a building from its mass and stiffness matrices (``.npz`` or MATLAB ``.mat``).

The file holds M and K (one lateral DOF per floor, floor 1 first) and either C or nothing (then the
scenario gives ``damping_ratios`` or ``rayleigh`` as for a floor table, and the file's C is not read).
``units`` is required: ``"SI"`` (kg, N/m, N s/m) or ``"t-kN-m"`` (t, kN/m, kN s/m: the benchmark's own
``B76_inp.mat``); elevations are always in m. The keys::

    [building]
    kind = "matrices"
    file = "B76_inp.mat"         # relative to the scenario file
    units = "t-kN-m"
    mass_matrix = "M76"          # names of the file's variables (default M, K, C)
    stiffness_matrix = "K76"
    damping_matrix = "C76"
    elevations = [4.5, 9.0, ...] # m, one per floor, or the name of a file variable (default "elevations")
    dof_labels = ["floor_1", ...] # optional, the model's DOF labels
    width = 42.0                 # m, plan dimensions for the wind loads (default 42 m)
    depth = 42.0

Refused (naming the file, the key and the value): a missing file or variable, matrices that are not square,
of different sizes, empty, not real numbers (complex, text, booleans), not finite, not symmetric (the
relative asymmetry is given), M or K not positive definite (a fixed-base building has no rigid-body mode;
the smallest eigenvalue is given), C not positive semidefinite (it would feed energy in), elevations of
another length, not numbers or not increasing, unknown units, more floors than ``max_floors`` (default
:data:`~scenarios.buildings.base.MAX_FLOORS`; the shapes are read from the file's headers, so a small
compressed file of huge matrices is refused before it is unpacked).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from .._checks import file_digest
from ..array_files import array_shapes, load_arrays, real_array
from ..errors import ScenarioError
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
    number,
    parse_dof_labels,
    plan_key,
    rayleigh_key,
    register,
)

__all__ = ["Matrices", "read_matrices"]

#: Factors to SI of (mass, stiffness, damping) by ``units``.
UNITS = {"SI": (1.0, 1.0, 1.0), "t-kN-m": (1e3, 1e3, 1e3)}
#: Relative asymmetry ``max|A - A'| / max|A|`` accepted as round-off (then A is symmetrised).
SYMMETRY_RTOL = 1e-10
#: A damping matrix's smallest eigenvalue may be this fraction of its largest below 0 (round-off of eigvalsh,
#: about n eps for n floors: 1e-13 at 500); below it the matrix feeds energy in.
SEMIDEFINITE_RTOL = 1e-10


def _matrix(name: str, arr: np.ndarray, var: str, key: str) -> np.ndarray:
    """A matrix of the file (its shape already checked from the file's headers), real, finite and symmetric."""
    a = real_array(name, var, arr, key)
    if not np.all(np.isfinite(a)):
        i, j = np.argwhere(~np.isfinite(a))[0]
        raise ScenarioError(f"{name}: variable {var!r} ({key}): expected finite entries, got {a[i, j]} at row "
                            f"{i + 1}, column {j + 1}")
    scale = max(float(np.max(np.abs(a))), np.finfo(float).tiny)
    asym = float(np.max(np.abs(a - a.T))) / scale
    if asym > SYMMETRY_RTOL:
        i, j = np.unravel_index(np.argmax(np.abs(a - a.T)), a.shape)
        raise ScenarioError(f"{name}: variable {var!r} ({key}) is not symmetric: relative asymmetry "
                            f"max|A - A'| / max|A| = {asym:.3e} (at row {i + 1}, column {j + 1}: {a[i, j]:.6g} vs "
                            f"{a[j, i]:.6g}), expected at most {SYMMETRY_RTOL:g}")
    return a  # symmetrised by structures.StructuralModel (as the benchmark's published matrices)


def _definite(name: str, a: np.ndarray, var: str, key: str, unit: str, *, strict: bool) -> None:
    """Positive definite (``strict``: a fixed-base building's M and K have no eigenvalue <= 0) or positive
    semidefinite (a damping matrix dissipates: none below -:data:`SEMIDEFINITE_RTOL` times the largest)."""
    lam = np.linalg.eigvalsh(0.5 * (a + a.T))
    if strict and not lam[0] > 1e-12 * max(abs(lam[-1]), np.finfo(float).tiny):
        raise ScenarioError(f"{name}: variable {var!r} ({key}) is not positive definite: smallest eigenvalue "
                            f"{lam[0]:.6g} {unit} (largest {lam[-1]:.6g}); a fixed-base building has none <= 0")
    if not strict and lam[0] < -SEMIDEFINITE_RTOL * max(abs(lam[-1]), abs(lam[0])):
        raise ScenarioError(f"{name}: variable {var!r} ({key}) is not positive semidefinite: smallest eigenvalue "
                            f"{lam[0]:.6g} {unit} (largest {lam[-1]:.6g}); a negative one feeds energy into the "
                            "building")


def read_matrices(path: Path, *, units: str, mass_matrix: str = "M", stiffness_matrix: str = "K",
                  damping_matrix: str | None = "C", elevations: str | None = None,
                  where: str = "building.file", max_floors: int = MAX_FLOORS) -> dict[str, np.ndarray]:
    """M, K (and C, elevations when named and present) of a matrices file, in SI units.

    Parameters
    ----------
    path : Path
        ``.npz`` or ``.mat`` file.
    units : {"SI", "t-kN-m"}
    mass_matrix, stiffness_matrix, damping_matrix : str
        The file's variable names (``damping_matrix`` None: C not read).
    elevations : str, optional
        Variable with the floor elevations, m (read when present).
    max_floors : int
        Most floors (the mass matrix's size, read from the file's header before anything is loaded).

    Returns
    -------
    dict
        ``M`` (kg), ``K`` (N/m), ``C`` (N s/m, if read), ``elevations`` (m, if read), each (n, n) or (n,).

    Raises
    ------
    ScenarioError
        See the module docstring.
    """
    name = f"{where} {path}"
    if units not in UNITS:
        raise ScenarioError(f"building.units: expected one of {', '.join(map(repr, UNITS))}, got {units!r}")
    fm, fk, fc = UNITS[units]
    shapes = array_shapes(Path(path), name)
    for what, var in (("building.mass_matrix", mass_matrix), ("building.stiffness_matrix", stiffness_matrix)):
        if var not in shapes:
            raise ScenarioError(f"{name}: no variable {var!r} ({what}); the file has "
                                f"{', '.join(sorted(shapes)) or 'none'}")
    m_shape = shapes[mass_matrix]  # from the headers: nothing is unpacked before its size is known
    if len(m_shape) != 2 or m_shape[0] != m_shape[1]:
        raise ScenarioError(f"{name}: variable {mass_matrix!r} (building.mass_matrix): expected a square matrix, got "
                            f"shape {m_shape}")
    n = check_floor_count(f"{name}: variable {mass_matrix!r} (building.mass_matrix)", m_shape[0], max_floors)
    for var, what in ((stiffness_matrix, "building.stiffness_matrix"), (damping_matrix, "building.damping_matrix")):
        if var in shapes and shapes[var] != (n, n):
            raise ScenarioError(f"{name}: variable {var!r} ({what}): expected shape ({n}, {n}) like the mass matrix, "
                                f"got shape {shapes[var]}")
    if elevations in shapes and math.prod(shapes[elevations]) != n:
        raise ScenarioError(f"{name}: variable {elevations!r} (building.elevations): expected {n} elevations (one "
                            f"per floor, m), got shape {shapes[elevations]}")
    wanted = [mass_matrix, stiffness_matrix] + [v for v in (damping_matrix, elevations) if v is not None]
    data = load_arrays(Path(path), name, wanted)
    M = _matrix(name, data[mass_matrix], mass_matrix, "building.mass_matrix") * fm
    K = _matrix(name, data[stiffness_matrix], stiffness_matrix, "building.stiffness_matrix") * fk
    _definite(name, M, mass_matrix, "building.mass_matrix", "kg", strict=True)
    _definite(name, K, stiffness_matrix, "building.stiffness_matrix", "N/m", strict=True)
    out = {"M": M, "K": K}
    if damping_matrix is not None and damping_matrix in data:
        out["C"] = _matrix(name, data[damping_matrix], damping_matrix, "building.damping_matrix") * fc
        _definite(name, out["C"], damping_matrix, "building.damping_matrix", "N s/m", strict=False)
    if elevations is not None and elevations in data:
        out["elevations"] = real_array(name, elevations, data[elevations], "building.elevations").reshape(-1)
    return out


def _check_elevations(where: str, z, n: int) -> tuple[float, ...]:
    z = np.asarray(z, dtype=float).reshape(-1)  # a file's variable is a float array (real_array)
    if z.shape[0] != n:
        raise ScenarioError(f"{where}: expected {n} elevations (one per floor, m), got {z.shape[0]}")
    if not np.all(np.isfinite(z)) or z[0] <= 0 or np.any(np.diff(z) <= 0):
        bad = int(np.flatnonzero(~np.isfinite(z) | (np.diff(z, prepend=0.0) <= 0))[0])
        raise ScenarioError(f"{where}: expected finite elevations increasing from above 0 m, floor 1 first, got "
                            f"{float(z[bad])!r} m at floor {bad + 1}")
    return tuple(float(v) for v in z)


def _units(where: str, value, meta=None, context=None) -> str:
    if value not in UNITS:
        raise ScenarioError(f"{where}: expected one of {', '.join(map(repr, UNITS))}, got {value!r}")
    return value


def _variable(where: str, value, meta=None, context=None) -> str:
    if not isinstance(value, str) or not value:
        raise ScenarioError(f"{where}: expected the name of a variable in the file, got {value!r}")
    return value


def _elevations(where: str, z, meta=None, context=None) -> tuple[float, ...] | str:
    if isinstance(z, str):
        return z
    if isinstance(z, list) and z:
        return tuple(number(f"{where}[{i}]", v, unit="m") for i, v in enumerate(z))
    raise ScenarioError(f"{where}: expected a list of floor elevations (m) or the name of a variable in the file, "
                        f"got {z!r}")


@register
@dataclass(frozen=True)
class Matrices(BuildingKind):
    """A building from a matrices file (see the module docstring).

    Attributes
    ----------
    file : Path
    units : {"SI", "t-kN-m"}
    elevations : tuple of float or str
        Floor elevations, m, or the name of the file's variable holding them.
    mass_matrix, stiffness_matrix, damping_matrix : str
        Variable names in the file.
    damping_ratios, rayleigh :
        Damping instead of the file's C (as :class:`~scenarios.buildings.floor_table.FloorTable`).
    dof_labels : tuple of str or None
        DOF labels (default ``floor_1``..``floor_n``).
    width, depth : float
        Plan dimensions for the wind loads, m.
    """

    name: ClassVar[str] = "matrices"
    summary: ClassVar[str] = ("M, K and C (or modal / Rayleigh damping) from a .npz or MATLAB .mat file, units SI "
                              "or t-kN-m, with the floor elevations")

    file: Path = key(parse=file_key((".npz", ".mat")), required=' for kind = "matrices" (the .npz or .mat file)',
                     doc="the .npz or .mat file")
    units: str = key(parse=_units, required=" for kind = \"matrices\" ('SI' or 't-kN-m')", doc="'SI' or 't-kN-m'")
    elevations: tuple[float, ...] | str = key("elevations", unit="m", parse=_elevations,
                                              doc="floor elevations, or the file's variable holding them")
    mass_matrix: str = key("M", parse=_variable, doc="variable name in the file")
    stiffness_matrix: str = key("K", parse=_variable, doc="variable name in the file")
    damping_matrix: str = key("C", parse=_variable, doc="variable name in the file")
    damping_ratios: tuple[float, ...] | None = damping_ratios_key()
    rayleigh: tuple[tuple[float, float], tuple[float, float]] | None = rayleigh_key()
    dof_labels: tuple[str, ...] | None = key(None, parse=parse_dof_labels, doc="default floor_1..floor_n")
    width: float = plan_key(along=False)
    depth: float = plan_key(along=True)
    max_floors: int = max_floors_key()

    def __post_init__(self) -> None:
        given_damping = self.damping_ratios is not None or self.rayleigh is not None
        d = read_matrices(Path(self.file), units=self.units, mass_matrix=self.mass_matrix,
                          stiffness_matrix=self.stiffness_matrix,
                          damping_matrix=None if given_damping else self.damping_matrix,
                          elevations=self.elevations if isinstance(self.elevations, str) else None,
                          max_floors=self.max_floors)
        n = d["M"].shape[0]
        name = f"building.file {self.file}"
        if not given_damping and "C" not in d:
            raise ScenarioError(f"{name}: no damping: the file has no variable {self.damping_matrix!r} "
                                f"(building.damping_matrix) and neither building.damping_ratios nor building.rayleigh "
                                f"is given")
        if isinstance(self.elevations, str):
            if "elevations" not in d:
                raise ScenarioError(f"building.elevations: the file {self.file} has no variable {self.elevations!r}; "
                                    f"give the floor elevations (m) as a list or name the variable")
            d["elevations"] = np.array(_check_elevations(f"{name}: variable {self.elevations!r} (building."
                                                         f"elevations)", d["elevations"], n))
        else:
            d["elevations"] = np.array(_check_elevations("building.elevations", self.elevations, n))
        if self.dof_labels is not None and len(self.dof_labels) != n:
            raise ScenarioError(f"building.dof_labels: expected {n} labels (one per DOF of {self.file}), got "
                                f"{len(self.dof_labels)}")
        for v in d.values():
            v.setflags(write=False)
        object.__setattr__(self, "_data", d)

    @classmethod
    def from_values(cls, values: dict[str, Any], *, section: str, context: dict[str, Any]) -> Matrices:
        if "damping_matrix" in values and ("damping_ratios" in values or "rayleigh" in values):
            raise ScenarioError(f"{section}.damping_matrix: give the file's damping matrix or damping_ratios / "
                                f"rayleigh, not both")
        check_damping(section, values)
        return cls(**values)

    @property
    def data(self) -> dict[str, np.ndarray]:
        """``M`` (kg), ``K`` (N/m), ``C`` (N s/m, unless the damping is given), ``elevations`` (m)."""
        return self.__dict__["_data"]

    @property
    def n_floors(self) -> int:
        return int(self.data["M"].shape[0])

    @property
    def labels(self) -> tuple[str, ...]:
        return self.dof_labels if self.dof_labels is not None else tuple(f"floor_{i + 1}" for i in range(self.n_floors))

    @property
    def floor_elevations(self) -> np.ndarray:
        return self.data["elevations"]

    def _build(self):
        import structures as st

        d = self.data
        if "C" in d:
            C = d["C"]
        else:
            C = damping_for("building", self.damping_ratios, self.rayleigh, d["M"], d["K"])
            C = st.damping_matrix(C, d["M"], d["K"])
        try:
            return st.StructuralModel(d["M"], C, d["K"], self.labels, d["elevations"], None,
                                      f"matrices {Path(self.file).name} ({self.units})")
        except st.StructureError as exc:
            raise ScenarioError(f"building.file {self.file}: {exc}") from None

    def cache_key(self) -> dict[str, Any]:
        return {"kind": self.name, "file_sha256": file_digest(self.file), "units": self.units,
                "variables": [self.mass_matrix, self.stiffness_matrix, self.damping_matrix],
                "damping_ratios": self.damping_ratios, "rayleigh": self.rayleigh, "dof_labels": self.dof_labels,
                "elevations": list(map(float, self.floor_elevations))}

    def describe(self) -> str:
        return f"matrices {Path(self.file).name} ({self.units}): {self.n_floors} floors"
