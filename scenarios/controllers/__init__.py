"""Controllers as co-simulation components, and the registry of the kinds a scenario can list.

* :mod:`~scenarios.controllers.registry`: :class:`ControllerKind` (a kind's fields are its scenario keys),
  :data:`CONTROLLER_KINDS`, :func:`register`, :class:`BuildContext`, :class:`Built`;
* :mod:`~scenarios.controllers.damping`: :class:`DampingController`, the base of the damping components, and the
  components (passive, groundhook, probe, SMPC on an SDE, sensors);
* :mod:`~scenarios.controllers.kinds`: ``passive``, ``groundhook``, ``paper_smpc``;
* :mod:`~scenarios.controllers.predictive`: ``lq`` and ``smpc`` on the output-only predictor;
* :mod:`~scenarios.controllers.clipped_lqg_design`, :mod:`~scenarios.controllers.clipped_lqg`: the design of
  ``clipped_lqg``, the full-knowledge reference, and its component;
* :mod:`~scenarios.controllers.fmu_kind`: ``fmu``, an external FMU as the controller;
* :mod:`~scenarios.controllers.mr_voltage`: ``mr_voltage``, an MR damper at a constant voltage.
"""

from ..registry import import_kind_modules
from . import fmu_kind, kinds, mr_voltage, predictive  # noqa: F401 -- the shipped kinds, in listing order
from .clipped_lqg import ClippedLQGDamping
from .clipped_lqg_design import ClippedLQGDesign, design_clipped_lqg, reduce_plant
from .damping import (
    DampingController,
    GroundhookDamping,
    PassiveDamping,
    RandomDampingProbe,
    Sensors,
    SMPCDamping,
)
from .predictive import PredictorDamping
from .registry import CONTROLLER_KINDS, BuildContext, Built, ControllerKind, parse_controller, register
from .shaping import ComponentFit, LoadShaping, fit_load_shaping

import_kind_modules(__name__, __path__)  # any other module of the package: a new kind is one new module

__all__ = ["CONTROLLER_KINDS", "BuildContext", "Built", "ClippedLQGDamping", "ClippedLQGDesign", "ComponentFit",
           "ControllerKind", "DampingController", "GroundhookDamping", "LoadShaping", "PassiveDamping", "PredictorDamping",
           "RandomDampingProbe", "SMPCDamping", "Sensors", "design_clipped_lqg", "fit_load_shaping", "parse_controller",
           "reduce_plant", "register"]
