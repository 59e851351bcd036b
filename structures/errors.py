"""Exceptions of the structures package."""

__all__ = ["StructureError"]


class StructureError(ValueError):
    """A structural model, builder argument or plant input is invalid.

    The message names the argument or matrix, what was expected and what was received.
    """
