"""Loads on the building: each kind produces floor forces or a base acceleration on the scenario's grid.

See :mod:`scenarios.loads.base` for the interface and the registry (:data:`LOAD_KINDS`); the pieces the kinds
share are public modules: :mod:`~scenarios.loads.keys` (the checks of keys and generator arguments),
:mod:`~scenarios.loads.spectral` (the spectral representation), :mod:`~scenarios.loads.wind_field` (the
along-wind field), :mod:`~scenarios.loads.record_files` (reading and resampling records),
:mod:`~scenarios.loads.schedule` (a key value that changes in time) and :mod:`~scenarios.loads.segmented`
(long or non-stationary records as stationary segments, read block by block). A new kind is one
new module of this package (imported with the others). The kinds:

=====================  ======================================================  ==================================
kind                   what                                                    module
=====================  ======================================================  ==================================
``along_wind``         turbulent along-wind drag (Kaimal / Davenport)          :mod:`~scenarios.loads.along_wind`
``across_wind``        vortex-shedding lift, narrow band at ``St U_H / B``     :mod:`~scenarios.loads.across_wind`
``white_noise``        independent white noise at every floor (the paper)      :mod:`~scenarios.loads.white_noise`
``kanai_tajimi``       filtered white-noise ground acceleration, enveloped     :mod:`~scenarios.loads.ground_motion`
``clough_penzien``     the same with the high-pass second filter               :mod:`~scenarios.loads.ground_motion`
``accelerogram``       a recorded ground acceleration (CSV, PEER ``.AT2``)     :mod:`~scenarios.loads.records`
``recorded_forces``    recorded floor forces (CSV, ``.npz``, MATLAB ``.mat``)  :mod:`~scenarios.loads.records`
=====================  ======================================================  ==================================
"""

from ..registry import import_kind_modules

# the shipped kinds, in listing order
# isort: off
from . import along_wind, across_wind, white_noise, ground_motion, records  # noqa: F401
# isort: on
from .base import LOAD_KINDS, BuildingGeometry, LoadKind, LoadRecord, load_kind, parse_load, register

import_kind_modules(__name__, __path__)  # any other module of the package: a new kind is one new module

__all__ = ["LOAD_KINDS", "BuildingGeometry", "LoadKind", "LoadRecord", "load_kind", "parse_load", "register"]
