"""Loads on the building: each kind produces floor forces or a base acceleration on the scenario's grid.

See :mod:`scenarios.loads.base` for the interface and the registry (:data:`LOAD_KINDS`).
"""

from .base import LOAD_KINDS, BuildingGeometry, LoadKind, LoadRecord, load_kind, parse_load, register

__all__ = ["LOAD_KINDS", "BuildingGeometry", "LoadKind", "LoadRecord", "load_kind", "parse_load", "register"]
