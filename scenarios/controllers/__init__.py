"""Controllers as co-simulation components (see :mod:`scenarios.controllers.damping`)."""

from .damping import GroundhookDamping, PassiveDamping, RandomDampingProbe, Sensors, SMPCDamping

__all__ = ["GroundhookDamping", "PassiveDamping", "RandomDampingProbe", "SMPCDamping", "Sensors"]
