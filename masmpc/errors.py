"""Exceptions of masmpc: bad input to the identifier or the controller (and the key check of the files it reads).

Both subclass :class:`ValueError`, so ``except ValueError`` keeps working for callers that do not care.
Messages name the argument, what was expected and what was received.
"""

from __future__ import annotations

__all__ = ["ControlError", "IdentificationError", "check_keys"]


class IdentificationError(ValueError):
    """Invalid data or options given to the SDE identifier (library, targets, sampler, ``identify_sde``)."""


class ControlError(ValueError):
    """Invalid input to the stochastic model predictive controller."""


def check_keys(d: dict, keys: tuple[str, ...], where: str, *, optional: tuple[str, ...] = ()) -> None:
    """The keys of a file's dict: all of ``keys``, any of ``optional`` and nothing else, or an IdentificationError
    naming the first missing or unknown one under ``where`` (a prefix such as ``"library."``)."""
    missing = [k for k in keys if k not in d]
    allowed = keys + optional
    unknown = sorted(str(k) for k in d if k not in allowed)
    if missing:
        raise IdentificationError(f"{where}{missing[0]}: missing key (expected all of {', '.join(keys)}; "
                                  f"missing {', '.join(where + k for k in missing)})")
    if unknown:
        raise IdentificationError(f"{where}{unknown[0]}: expected only the keys {', '.join(allowed)}, got unknown "
                                  f"{', '.join(where + k for k in unknown)}")
