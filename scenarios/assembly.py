"""Stage 1 of the run (:mod:`scenarios.run`): the scenario's building and plant assembled.

:func:`assemble` builds the scenario's building kind (:mod:`scenarios.buildings`) bare and with its
semi-active TMD (``[tmd]``, tuned on the bare model), resolves the ``[damper]`` device and sets the warm-up
(:func:`warmup_time`): an :class:`Assembly`, the input of the plant FMUs' stage
(:func:`scenarios.fmu_cache.export_fmus`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import structures as st

from .criteria_floors import CriteriaFloors
from .loads import BuildingGeometry

__all__ = ["Assembly", "Building", "assemble", "build_building", "warmup_time"]


@dataclass(frozen=True, eq=False)
class Building:
    """The scenario's structures: the bare building, the building with its TMD, their plants.

    Attributes
    ----------
    bare_model, model : structures.StructuralModel
        The building without and with its TMD (SI units).
    plant, bare_plant : structures.Plant
    geometry : BuildingGeometry
        What the loads see (elevations, storey heights, plan size, floor masses).
    tmd_floor : int
        Floor the TMD acts on, 1-based.
    criteria_floors : CriteriaFloors or None
        The floors of the criteria (None: the benchmark's).
    elevations : ndarray, shape (n_floors,) or None
        Floor elevations, m (None: the benchmark's), for the figures.
    damper : scenarios.damper.MRDevice or None
        The resolved device of ``[damper]``; None: the ideal dashpot.
    """

    bare_model: Any
    model: Any
    plant: Any
    bare_plant: Any
    geometry: BuildingGeometry
    tmd_floor: int
    criteria_floors: CriteriaFloors | None = None
    elevations: np.ndarray | None = None
    damper: Any = None

    @property
    def fmu_plant(self):
        """The plant exported for the TMD runs (the MR damper's: the TMD without viscous damping)."""
        return self.plant if self.damper is None else self.damper.plant


def build_building(sc) -> Building:
    """The scenario's building kind built, bare and with its ``[tmd]`` tuned on the bare model
    (:meth:`scenarios.buildings.TMDSpec.device`: :meth:`structures.SemiActiveTMD.tuned` with the TMD floor as
    the modal reference) and attached to its floor."""
    kind = sc.building
    bare_model = kind.model()
    tmd = sc.tmd.device(kind)
    model = st.attach_tmd(bare_model, tmd, dof=sc.tmd_floor)
    b = Building(bare_model=bare_model, model=model, plant=model.plant(), bare_plant=bare_model.plant(),
                 geometry=kind.geometry(), tmd_floor=sc.tmd_floor, criteria_floors=kind.criteria_floors(),
                 elevations=np.asarray(kind.floor_elevations, dtype=float))
    return sc.damper.adapt_building(sc, b)  # [damper] (scenarios.damper): the MR device resolved


def warmup_time(sc, building: Building) -> float:
    """The scenario's warm-up, s: ``simulation.warmup`` or three first-mode decay times of the bare building
    (``3 / (zeta_1 omega_1)``, rounded up to a whole second) and 0 for ground motions."""
    if sc.warmup is not None:
        return float(sc.warmup)
    if sc.load.seismic:
        return 0.0
    f1 = float(building.bare_model.frequencies_hz(1)[0])
    z1 = float(building.bare_model.damping_ratios(1)[0])
    return float(np.ceil(3.0 / (z1 * 2 * np.pi * f1)))


@dataclass(frozen=True, eq=False)
class Assembly:
    """The output of :func:`assemble`.

    Attributes
    ----------
    scenario : Scenario
    building : Building
    warmup : float
        Seconds of load every run plays before t = 0 (:func:`warmup_time`).
    """

    scenario: Any
    building: Building
    warmup: float

    @property
    def n_samples(self) -> int:
        """Samples of each evaluated run from t = 0 (``duration / dt + 1``)."""
        return int(round(self.scenario.duration / self.scenario.dt)) + 1

    @property
    def k0(self) -> int:
        """Index of t = 0 in a run's recording (the warm-up's steps)."""
        return int(round(self.warmup / self.scenario.dt))

    @property
    def stop_time(self) -> float:
        """End of each evaluated run, s from the start of its warm-up."""
        return self.warmup + self.scenario.duration


def assemble(sc, *, building: Building | None = None) -> Assembly:
    """Stage 1: the building and plant of ``sc`` (:func:`build_building`, or ``building`` when the caller has
    built it already) and its warm-up (:func:`warmup_time`)."""
    building = build_building(sc) if building is None else building
    return Assembly(scenario=sc, building=building, warmup=warmup_time(sc, building))
