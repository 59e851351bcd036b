"""Oracles of the name-safety tests, written independently of the implementation's regular expressions
(character sets, not regexes), and the tiny model they label."""

import string

import structures
from structures import StructuralModel

_FIRST = set(string.ascii_letters + "_")
_REST = set(string.ascii_letters + string.digits + "_.-")
_SAFE_STEM_FIRST = set(string.ascii_letters + string.digits)
_SAFE_STEM_REST = set(string.ascii_letters + string.digits + "._-")
C_INJECTION = 'a"; void evil(void){}; //'


def is_safe_label(x) -> bool:
    return (isinstance(x, str) and 1 <= len(x) <= 64 and x[0] in _FIRST and all(c in _REST for c in x))


def bad_description_char(c: str) -> bool:
    o = ord(c)
    return o <= 0x1F or 0x7F <= o <= 0x9F or 0xD800 <= o <= 0xDFFF or o in (0xFFFE, 0xFFFF)


def is_safe_stem(x: str) -> bool:
    return 1 <= len(x) <= 100 and x[0] in _SAFE_STEM_FIRST and all(c in _SAFE_STEM_REST for c in x)


def tiny_model(labels=("floor_1", "floor_2")) -> StructuralModel:
    """A tiny 2-DOF shear building (1 t floors, 100 kN/m storeys, 2 % Rayleigh damping)."""
    return structures.shear_building([1e3, 1e3], [1e5, 1e5], labels=labels,
                                     damping=structures.RayleighDamping((1, 0.02), (2, 0.02)))
