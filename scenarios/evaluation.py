"""Stage 6 of the run (:mod:`scenarios.run`): the criteria of every controlled run.

J1..J12 of every controlled run against the uncontrolled one (:func:`scenarios.criteria.benchmark_criteria`)
on the building's floors (the benchmark's own sets, or :meth:`scenarios.criteria_floors.CriteriaFloors.generic`),
over the samples both runs recorded, and for ground motions the seismic criteria
(:func:`scenarios.seismic_criteria.seismic_criteria`). A run that failed before the evaluation window has
no criteria.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from .criteria import BenchmarkResponses, benchmark_criteria
from .result import ScenarioResult

__all__ = ["Evaluation", "evaluate"]


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The input of :func:`evaluate`: the runs so far and the building (None before it was built)."""

    result: ScenarioResult
    building: Any = None


def evaluate(ev: Evaluation) -> ScenarioResult:
    """Stage 6: ``ev.result`` with the criteria (and seismic criteria) of its controlled runs; unchanged
    without an uncontrolled run."""
    result, b = ev.result, ev.building
    sc = result.scenario
    ref = result.runs.get("uncontrolled")
    if ref is None or ref.responses is None:
        return result
    runs = dict(result.runs)
    for label, run in result.runs.items():
        if label == "uncontrolled" or run.responses is None:
            continue
        k = min(run.responses.displacement.shape[0], ref.responses.displacement.shape[0])
        if k * sc.dt <= sc.skip + 10 * sc.dt:
            continue  # a run that failed before the evaluation window has no criteria
        resp, unc = _head(run.responses, k), _head(ref.responses, k)
        crit = benchmark_criteria(resp, unc, skip=sc.skip, floors=None if b is None else b.criteria_floors)
        seismic = _seismic(sc, b, resp, unc, run.a_tmd[:k]) if sc.load.seismic else None
        runs[label] = dataclasses.replace(run, criteria=crit, seismic=seismic)
    return dataclasses.replace(result, runs=runs)


def _seismic(sc, b, resp, ref, a_tmd):
    from .seismic_criteria import SeismicResponses, seismic_criteria

    k0 = int(round(sc.skip / sc.dt))
    cut = slice(k0, None)
    ctrl = SeismicResponses(displacement=resp.displacement[cut], acceleration=resp.acceleration[cut],
                            stroke=None if resp.stroke is None else resp.stroke[cut], tmd_acceleration=a_tmd[cut])
    unc = SeismicResponses(displacement=ref.displacement[cut], acceleration=ref.acceleration[cut])
    # the inertia of each floor is its row of the (condensed, consistent) mass matrix times the absolute
    # accelerations: 1' M a = sum_i (M 1)_i a_i, so the "floor masses" of the base shear are M 1
    masses = b.bare_model.M @ np.ones(b.bare_model.n_dof)
    return seismic_criteria(ctrl, unc, storey_heights=b.geometry.storey_heights, floor_masses=masses,
                            tmd_mass=b.model.tmd.device.mass)


def _head(r: BenchmarkResponses, k: int) -> BenchmarkResponses:
    if r.displacement.shape[0] == k:
        return r
    cut = lambda a: None if a is None else a[:k]  # noqa: E731
    return BenchmarkResponses(displacement=r.displacement[:k], acceleration=r.acceleration[:k], stroke=cut(r.stroke),
                              force=cut(r.force), power=cut(r.power), dt=r.dt, n_floors=r.n_floors)
