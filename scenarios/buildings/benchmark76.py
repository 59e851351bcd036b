"""``kind = "benchmark76"`` (the default): the 76-storey wind-excited benchmark building.

Yang, Agrawal, Samali and Wu, J. Eng. Mech. 130(4), 2004; the model of :func:`structures.benchmark76.building`
(``source = "rebuilt"`` from its floor table, or ``"published"``: the matrices of ``B76_inp.mat``), 306.1 m,
42 m x 42 m, and the benchmark's own criteria floors (:meth:`scenarios.criteria_floors.CriteriaFloors.benchmark76`).
Without a ``[tmd]`` mass the TMD is the benchmark's 500 t.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..criteria_floors import CriteriaFloors
from ..errors import ScenarioError
from ..loads import BuildingGeometry
from ..registry import key
from .base import BuildingKind, register

__all__ = ["Benchmark76"]

_SOURCES = ("rebuilt", "published")


def _source(where: str, value, meta=None, context=None) -> str:
    if value not in _SOURCES:
        raise ScenarioError(f"{where}: expected 'rebuilt' or 'published', got {value!r}")
    return value


@register
@dataclass(frozen=True)
class Benchmark76(BuildingKind):
    """The 76-storey benchmark building.

    Attributes
    ----------
    source : {"rebuilt", "published"}
        ``"rebuilt"``: the cantilever from the benchmark's floor table with its modal damping;
        ``"published"``: the published matrices (equal to round-off).
    """

    name: ClassVar[str] = "benchmark76"
    summary: ClassVar[str] = "the 76-storey wind-excited benchmark (Yang et al. 2004), 306 m, 42 m x 42 m"

    source: str = key("rebuilt", parse=_source, doc="rebuilt | published")

    def __post_init__(self) -> None:
        if self.source not in _SOURCES:
            raise ScenarioError(f"building.source: expected one of {', '.join(map(repr, _SOURCES))}, got "
                                f"{self.source!r}")

    @property
    def fmu_stem(self) -> str:
        """``b76``: the plant FMUs are ``b76_tmd`` and ``b76_bare``."""
        return "b76"

    @property
    def n_floors(self) -> int:
        return 76

    def _build(self):
        import structures as st

        return st.benchmark76.building(self.source)

    @property
    def floor_elevations(self) -> np.ndarray:
        import structures as st

        return np.asarray(st.benchmark76.floor_table()["elevation"], dtype=float)

    def geometry(self) -> BuildingGeometry:
        return BuildingGeometry.benchmark76()

    def criteria_floors(self) -> CriteriaFloors:
        return CriteriaFloors.benchmark76()

    @property
    def default_tmd_mass(self) -> float:
        import structures as st

        return float(st.benchmark76.TMD_MASS)

    def cache_key(self) -> dict[str, Any]:
        return {"source": self.source}  # the key of the FMU cache before building kinds existed

    def describe(self) -> str:
        return f"benchmark76 ({self.source})"
