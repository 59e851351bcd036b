"""The model a reference controller is designed on, and the load windows it is fitted to.

A full-knowledge reference (``clipped_lqg``) designs on the true plant by default. An engineer designs on
a finite-element model that differs from the building: ``design_model`` of a ``[[controllers]]`` table is

* a list of zones ``[[first_floor, last_floor, stiffness_factor, mass_factor], ...]``: the building rebuilt
  by its own builder (:func:`structures.cantilever` for the benchmark and a floor table with ``EI``
  columns, :func:`structures.shear_building` for storey stiffnesses) with the stiffness of the storeys below
  the zone's floors (``EI`` of their elements, or their shear stiffness) times ``stiffness_factor`` and the
  mass of those floors (lumped floor mass and distributed mass of the element below) times ``mass_factor``;
  floors numbered as the building's, 1 at the bottom; zones do not overlap; factors > 0; floors outside
  every zone keep their values. The damping is the building's own rule on the new M and K (the same modal
  ratios, or the same Rayleigh pairs);
* or the path of a ``.npz`` file with ``M`` (kg), ``K`` (N/m) and ``C`` (N s/m) of the bare building, SI
  units, one DOF per floor (read by :func:`scenarios.buildings.read_matrices`, as the ``matrices`` building
  kind reads it).

The TMD of the design model is the scenario's, as built (:class:`structures.SemiActiveTMD`: mass, stiffness,
damping and bounds tuned on the true building, since a TMD is tuned on site), attached to the same floor
(:func:`structures.attach_tmd`).

The load windows (:func:`load_windows`) cut a load record into the records the shaping filters are fitted
to: the whole evaluated window, or consecutive windows of ``every`` seconds from its start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import structures as st

from ..errors import ScenarioError

__all__ = ["StoreyZone", "check_design_model", "check_zones_on", "describe_design_model", "design_structure",
           "load_windows", "load_values"]


@dataclass(frozen=True)
class StoreyZone:
    """Floors ``first..last`` (1-based, inclusive) with their storey stiffness times ``stiffness`` and their
    masses times ``mass`` (both factors > 0, unit-free)."""

    first: int
    last: int
    stiffness: float
    mass: float


def _factor(where: str, v) -> float:
    ok = isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool)
    x = float(v) if ok else math.nan
    if not (math.isfinite(x) and x > 0):
        raise ScenarioError(f"{where}: expected a finite factor > 0, got {v!r}")
    return x


def check_design_model(where: str, value) -> tuple[StoreyZone, ...] | str | None:
    """``design_model``'s value checked on its own: None, a file name (str or Path, kept as a str) or a
    non-empty list of zones ``[first_floor, last_floor, stiffness_factor, mass_factor]`` (integer floors >= 1,
    ``first <= last``, factors > 0, no two zones sharing a floor). The floors' range is checked against the
    building by :func:`check_zones_on`.

    Raises
    ------
    ScenarioError
        Naming ``where``, the expected and the received value, in one line.
    """
    if value is None or isinstance(value, str | Path):
        if isinstance(value, str | Path) and not str(value):
            raise ScenarioError(f"{where}: expected a list of zones or the path of a .npz file, got ''")
        return None if value is None else str(value)
    if isinstance(value, StoreyZone):
        value = (value,)
    if not isinstance(value, list | tuple) or not value:
        raise ScenarioError(f"{where}: expected a list of zones [[first_floor, last_floor, stiffness_factor, "
                            f"mass_factor], ...] or the path of a .npz file, got {value!r}")
    zones = []
    for i, z in enumerate(value):
        if isinstance(z, StoreyZone):
            z = (z.first, z.last, z.stiffness, z.mass)
        if not isinstance(z, list | tuple) or len(z) != 4:
            raise ScenarioError(f"{where}[{i}]: expected [first_floor, last_floor, stiffness_factor, mass_factor], "
                                f"got {z!r}")
        for j, name in ((0, "first_floor"), (1, "last_floor")):
            f = z[j]
            if isinstance(f, bool) or not isinstance(f, int | np.integer) or f < 1:
                raise ScenarioError(f"{where}[{i}]: expected an integer {name} >= 1, got {f!r}")
        if z[1] < z[0]:
            raise ScenarioError(f"{where}[{i}]: expected first_floor <= last_floor, got {z[0]} > {z[1]}")
        zones.append(StoreyZone(int(z[0]), int(z[1]), _factor(f"{where}[{i}] stiffness_factor", z[2]),
                                _factor(f"{where}[{i}] mass_factor", z[3])))
    order = sorted(range(len(zones)), key=lambda k: zones[k].first)
    for a, b in zip(order, order[1:], strict=False):
        if zones[b].first <= zones[a].last:
            raise ScenarioError(f"{where}: expected zones that do not overlap, got zone {a} (floors "
                                f"{zones[a].first}..{zones[a].last}) and zone {b} (floors {zones[b].first}.."
                                f"{zones[b].last}) sharing floor {zones[b].first}")
    return tuple(zones)


def _storeys(kind, where: str):
    """The storey data of a building kind built from its storeys: ``(table, builder, damping)`` with the
    table's columns in SI units, the builder's name and ``damping(M, K)`` the kind's damping rule."""
    from ..buildings import Benchmark76, FloorTable
    from ..buildings.base import damping_for

    if isinstance(kind, Benchmark76) and kind.source == "rebuilt":
        t = st.benchmark76.floor_table()
        return t, "cantilever", lambda M, K: st.ModalDamping(t["damping_ratio"])
    if isinstance(kind, FloorTable):
        return kind.table, kind.builder, lambda M, K: damping_for("building", kind.damping_ratios, kind.rayleigh,
                                                                  M, K)
    what = f"kind {kind.name!r}" + (f" with source {kind.source!r}" if isinstance(kind, Benchmark76) else "")
    raise ScenarioError(f"{where}: zones need a building built from its storeys (benchmark76 with source = "
                        f"'rebuilt', or a floor_table), got a building of {what}; give the design model as the "
                        f"path of a .npz file with M, K, C")


def check_zones_on(where: str, spec, kind) -> None:
    """The zones of ``spec`` (from :func:`check_design_model`) against the building kind ``kind``: floors
    1..n_floors and a building built from its storeys; a file exists (its content: :func:`design_structure`)."""
    if spec is None:
        return
    if isinstance(spec, str):
        if not Path(spec).is_file():
            raise ScenarioError(f"{where}: the file {spec!r} does not exist (a relative path is taken from the "
                                f"scenario file's folder)")
        if Path(spec).suffix.lower() != ".npz":
            raise ScenarioError(f"{where}: expected a .npz file with M, K, C (SI units), got {spec!r}")
        return
    n = kind.n_floors
    for i, z in enumerate(spec):
        if z.last > n:
            raise ScenarioError(f"{where}[{i}]: expected floors 1..{n} (the building has {n} floors), got "
                                f"{z.first}..{z.last}")
    _storeys(kind, where)


def _factors(spec: tuple[StoreyZone, ...], n: int) -> tuple[np.ndarray, np.ndarray]:
    fk, fm = np.ones(n), np.ones(n)
    for z in spec:
        fk[z.first - 1:z.last] = z.stiffness
        fm[z.first - 1:z.last] = z.mass
    return fk, fm


def _bare_from_zones(spec, kind, where: str):
    table, builder, damping = _storeys(kind, where)
    check_zones_on(where, spec, kind)
    fk, fm = _factors(spec, kind.n_floors)
    src = f"design model ({len(spec)} zones) of {kind.describe()}"
    h = table["storey_height"]
    if builder == "cantilever":
        bare = st.cantilever(h, table["EI"] * fk, table["mass_per_length"] * fm, table["floor_mass"] * fm,
                             labels=kind.labels, source=src)
    else:
        bare = st.shear_building(table["floor_mass"] * fm, table["storey_stiffness"] * fk, storey_heights=h,
                                 labels=kind.labels, source=src)
    return bare.with_damping(damping(bare.M, bare.K))


def _bare_from_file(path: str, bare_true, where: str):
    from ..buildings import read_matrices

    d = read_matrices(Path(path), units="SI", damping_matrix="C", where=where)
    n = bare_true.n_dof
    if "C" not in d:
        raise ScenarioError(f"{where} {path}: expected a damping matrix 'C' (N s/m) beside M and K, got none")
    if d["M"].shape[0] != n:
        raise ScenarioError(f"{where} {path}: expected matrices of shape ({n}, {n}) (one DOF per floor), got "
                            f"{d['M'].shape}")
    try:
        return st.StructuralModel(d["M"], d["C"], d["K"], bare_true.dof_labels, bare_true.elevations, None,
                                  f"design model {Path(path).name}")
    except st.StructureError as exc:
        raise ScenarioError(f"{where} {path}: {exc}") from None


def design_structure(spec, *, kind, building, where: str):
    """The design model with the scenario's TMD, a :class:`structures.StructuralModel` (SI units).

    Parameters
    ----------
    spec : tuple of StoreyZone or str
        From :func:`check_design_model` (not None).
    kind : scenarios.buildings.BuildingKind
        The scenario's ``[building]``.
    building : scenarios.assembly.Building
        The scenario's assembled building: its bare model (labels, elevations), its TMD device
        (``building.model.tmd.device``) and floor (``building.tmd_floor``).
    where : str
        The key, for messages (``controllers.<label>.design_model``).

    Returns
    -------
    structures.StructuralModel
        n_floors + 1 DOF; ``.plant()`` is the design plant.
    """
    if kind is None or building is None:
        raise ScenarioError(f"{where}: the build context has no building (BuildContext.building_kind and "
                            f"BuildContext.building are needed for a design model)")
    bare = _bare_from_file(spec, building.bare_model, where) if isinstance(spec, str) else \
        _bare_from_zones(spec, kind, where)
    return st.attach_tmd(bare, building.model.tmd.device, dof=building.tmd_floor)


def describe_design_model(spec) -> str:
    """One line: ``"true model"``, the file's name, or the zones as ``floors a-b: k x0.85, m x1``."""
    if spec is None:
        return "true model"
    if isinstance(spec, str):
        return f"matrices {Path(spec).name}"
    return "; ".join(f"floors {z.first}-{z.last}: stiffness x{z.stiffness:g}, mass x{z.mass:g}" for z in spec)


def load_values(record) -> np.ndarray:
    """The values of a :class:`scenarios.loads.LoadRecord`: floor forces (n, n_floors) N, or the base
    acceleration (n,) m/s^2."""
    return record.ground_acceleration if record.is_seismic else record.force


def load_windows(record, *, start: float, duration: float, every: float | None = None,
                 where: str = "") -> list[np.ndarray]:
    """The load of ``record`` (a :class:`scenarios.loads.LoadRecord`, sample ``k`` at ``k record.dt`` s) over
    ``[start, start + duration)``: one array, or consecutive windows of ``every`` s from ``start``; ``where``
    (e.g. ``controllers.<label>``) starts the keys in messages.

    Returns
    -------
    list of ndarray
        Each (n_window, n_floors) N, or (n_window,) m/s^2 for a ground motion.

    Raises
    ------
    ScenarioError
        The record is shorter than ``start + duration``, or ``every`` does not divide ``duration``.
    """
    values, dt = load_values(record), float(record.dt)
    at = f"{where}." if where else ""
    k0, n = int(round(start / dt)), int(round(duration / dt))
    if k0 + n > values.shape[0]:
        raise ScenarioError(f"{at}load: expected an evaluation load record of at least {start + duration:g} s, "
                            f"got {values.shape[0] * dt:g} s")
    if every is None:
        return [values[k0:k0 + n]]
    m = int(round(every / dt))
    if m < 1 or abs(every / dt - m) > 1e-9 * max(1.0, m) or n % m:
        raise ScenarioError(f"{at}refit_every: expected a divisor of the evaluated {duration:g} s and a multiple "
                            f"of the load's {dt:g} s step, got {every:g} s")
    return [values[k0 + i * m:k0 + (i + 1) * m] for i in range(n // m)]
