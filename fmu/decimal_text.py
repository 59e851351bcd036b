"""Numbers in text files (SSV values and SSD attributes, CSV floor tables and records, AT2 accelerograms) read
as decimal numbers only.

Python's ``float`` also reads ``"3_5"`` as 35 (the digit separators of Python source), ``" 1e3 "`` with
spaces inside a field and a few other spellings no spreadsheet writes; :func:`decimal` reads what a data file
means by a number (digits with an optional sign, point and exponent; ``nan`` and ``inf`` are read, for the
callers' finiteness checks to name) and raises ``ValueError`` like ``float`` for anything else.
"""

from __future__ import annotations

import re

__all__ = ["decimal"]

_DECIMAL = re.compile(r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|infinity|nan)", re.IGNORECASE)


def decimal(text: str) -> float:
    """``text`` (surrounding blanks stripped) as a float if it is a decimal number, else ``ValueError``."""
    s = text.strip()
    if not _DECIMAL.fullmatch(s):
        raise ValueError(f"not a decimal number: {text!r}")
    return float(s)
