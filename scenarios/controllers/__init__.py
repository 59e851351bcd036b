"""Controllers as co-simulation components, and the registry of the kinds a scenario can list.

* :mod:`~scenarios.controllers.registry`: :class:`ControllerKind` (a kind's fields are its scenario keys),
  :data:`CONTROLLER_KINDS`, :func:`register`, :class:`BuildContext`, :class:`Built`;
* :mod:`~scenarios.controllers.damping`: the components (passive, groundhook, probe, SMPC on an SDE, sensors);
* :mod:`~scenarios.controllers.kinds`: ``passive``, ``groundhook``, ``paper_smpc``;
* :mod:`~scenarios.controllers.predictive`: ``lq`` and ``smpc`` on the output-only predictor;
* :mod:`~scenarios.controllers.clipped_lqg`: ``clipped_lqg``, the full-knowledge reference.
"""

from . import kinds, predictive  # noqa: F401 -- registers the kinds
from .damping import GroundhookDamping, PassiveDamping, RandomDampingProbe, Sensors, SMPCDamping
from .predictive import PredictorDamping
from .registry import CONTROLLER_KINDS, BuildContext, Built, ControllerKind, parse_controller, register

__all__ = ["CONTROLLER_KINDS", "BuildContext", "Built", "ControllerKind", "GroundhookDamping", "PassiveDamping",
           "PredictorDamping", "RandomDampingProbe", "SMPCDamping", "Sensors", "parse_controller", "register"]
