"""Seeded mutations of valid files, for the fuzz tests of the package's file parsers.

One mutator for every text format (SSD/SSV XML, CSV, PEER AT2, JSON): byte flips, inserted bytes, deleted,
duplicated and swapped lines, truncation, and, the most telling, a value (a number, or a quoted attribute or
string) swapped for another: numbers of every scale and sign, non-finite, Python-only spellings (``3_5``,
``0x10``), empty, text. Every case is reproducible from ``(seed, index)`` (:func:`mutated`), which a failing
test prints with the mutated file.
"""

from __future__ import annotations

import re

import numpy as np

#: Replacement values: what a hand-edited or damaged file holds where a number or a name should be.
VALUES = ("nan", "inf", "-inf", "1e400", "-1e400", "1e-300", "5e-324", "0", "-0.0", "-1", "1e9", "1e300", "3_5",
          "0x10", "1j", "", " ", "abc", "true", "True", "2.5", "-7", "1,5", "9223372036854775808",
          "1" + "0" * 40, "\u00e9", "..", "null", "[]", "{}")

_TOKEN = re.compile(rb'"[^"\n]*"|[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?')


def _value(rng: np.random.Generator) -> bytes:
    pick = rng.integers(3)
    if pick == 0:  # a float of any magnitude and sign
        return repr(float(rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-320, 308))).encode()
    if pick == 1:  # a small integer (counts, indices, shapes)
        return str(int(rng.integers(-3, 30))).encode()
    return VALUES[int(rng.integers(len(VALUES)))].encode()


def mutate(data: bytes, rng: np.random.Generator, op: int) -> bytes:
    """``data`` with one mutation ``op`` (0..N_OPS-1) at a random place."""
    if not data:
        return bytes([int(rng.integers(256))])
    lines = data.split(b"\n")
    i = int(rng.integers(len(lines)))
    if op == 0:  # flip one bit of one byte (may leave invalid UTF-8)
        b = bytearray(data)
        j = int(rng.integers(len(b)))
        b[j] ^= 1 << int(rng.integers(8))
        return bytes(b)
    if op == 1:  # a random byte inserted (control characters, quotes, invalid UTF-8)
        b = bytearray(data)
        b.insert(int(rng.integers(len(b) + 1)), int(rng.integers(256)))
        return bytes(b)
    if op == 2:
        del lines[i]
    elif op == 3:
        lines.insert(i, lines[i])
    elif op == 4:
        j = int(rng.integers(len(lines)))
        lines[i], lines[j] = lines[j], lines[i]
    elif op == 5:  # truncate anywhere
        return data[: int(rng.integers(len(data) + 1))]
    else:  # ops 6..9: a number or a quoted value swapped for another (the most telling: four weights)
        tokens = list(_TOKEN.finditer(data))
        if not tokens:
            return mutate(data, rng, 1)
        m = tokens[int(rng.integers(len(tokens)))]
        new = _value(rng)
        if m.group().startswith(b'"'):
            new = b'"' + new.replace(b'"', b"") + b'"'
        return data[: m.start()] + new + data[m.end():]
    return b"\n".join(lines)


N_OPS = 10


def mutated(base: bytes, seed: int, i: int) -> bytes:
    """Case ``i`` of ``seed``: one to three mutations of ``base``, the first of kind ``i % N_OPS`` (every kind
    in every block of ``N_OPS`` cases)."""
    rng = np.random.default_rng([seed, i])
    data = base
    for j in range(1 + int(rng.integers(3))):
        data = mutate(data, rng, i % N_OPS if j == 0 else int(rng.integers(N_OPS)))
    return data


def one_line(message: str) -> bool:
    """Whether an error message is one non-empty line (the house rule for what reaches the command line)."""
    return bool(message.strip()) and "\n" not in message.strip()


def read_or_refuse(read, errors, case, shown: str):
    """``read()``'s value, or None when it raised one of ``errors`` (the package's own) with a message; any other
    exception fails the test, naming ``case`` (its ``(seed, index)``) and showing ``shown`` (the mutated input)."""
    import pytest

    try:
        return read()
    except errors as exc:
        assert str(exc).strip(), f"case {case}: an empty message"
        return None
    except Exception as exc:  # noqa: BLE001 -- the failure the fuzz tests look for
        pytest.fail(f"case {case}: {type(exc).__name__}: {exc}\n--- mutated input ---\n{shown}")
