"""Buildings a scenario can name in ``[building]``: each kind builds the bare structural model (SI units).

See :mod:`scenarios.buildings.base` for the interface and the registry (:data:`BUILDING_KINDS`). The kinds:

=================  =====================================================================  ==========================
kind               what                                                                   module
=================  =====================================================================  ==========================
``benchmark76``    the 76-storey benchmark (default; ``source`` = rebuilt | published)     :mod:`~.benchmark76`
``floor_table``    a CSV of storeys: height, mass, EI (cantilever) or storey stiffness     :mod:`~.floor_table`
``matrices``       M, K (C) from ``.npz`` / ``.mat``, units SI or t-kN-m, elevations       :mod:`~.matrices`
=================  =====================================================================  ==========================
"""

from ..registry import import_kind_modules
from . import benchmark76, floor_table, matrices  # noqa: F401 -- the shipped kinds, in listing order
from .base import BUILDING_KINDS, BuildingKind, building_kind, floor_names, parse_building, register
from .benchmark76 import Benchmark76
from .floor_table import FloorTable, read_floor_table
from .matrices import Matrices, read_matrices
from .tmd import TMDSpec, parse_tmd

import_kind_modules(__name__, __path__)  # any other module of the package: a new kind is one new module

__all__ = ["BUILDING_KINDS", "Benchmark76", "BuildingKind", "FloorTable", "Matrices", "building_kind",
           "floor_names", "parse_building", "parse_tmd", "read_floor_table", "read_matrices", "register", "TMDSpec"]
