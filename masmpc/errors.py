"""Exceptions of masmpc: bad input to the identifier or the controller.

Both subclass :class:`ValueError`, so ``except ValueError`` keeps working for callers that do not care.
Messages name the argument, what was expected and what was received.
"""

from __future__ import annotations

__all__ = ["ControlError", "IdentificationError"]


class IdentificationError(ValueError):
    """Invalid data or options given to the SDE identifier (library, targets, sampler, ``identify_sde``)."""


class ControlError(ValueError):
    """Invalid input to the stochastic model predictive controller."""
