"""DOF labels: structures.check_dof_label accepts exactly the safe name set; a model refuses any other label
(C code, quotes, control characters, non-strings, repeats) by index, with the label and the allowed set.
Property tests draw arbitrary text (``derandomize=True``: every run tries the same examples)."""

from __future__ import annotations

import string

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from names_testlib import C_INJECTION, is_safe_label, tiny_model

import structures
from structures import StructuralModel, StructureError
from structures.model import LABEL_MAX_LENGTH, LABEL_PATTERN, check_dof_label

_LABEL_INPUTS = st.one_of(
    st.text(), st.text(alphabet=string.printable), st.from_regex(LABEL_PATTERN, fullmatch=True),
    st.integers(), st.none(), st.binary(max_size=8), st.floats(allow_nan=False),
)


@settings(max_examples=400, deadline=None, derandomize=True)
@given(label=_LABEL_INPUTS)
def test_check_dof_label_accepts_exactly_the_safe_set(label):
    if is_safe_label(label):
        assert check_dof_label(label) == label
    else:
        with pytest.raises(StructureError) as exc:
            check_dof_label(label, where="dof_labels[0]")
        msg = str(exc.value)
        assert msg.startswith("dof_labels[0]: ") and repr(label) in msg and LABEL_PATTERN in msg


@settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(a=_LABEL_INPUTS, b=_LABEL_INPUTS)
def test_model_labels_are_refused_at_the_model_or_kept(a, b):
    if is_safe_label(a) and is_safe_label(b) and a != b:
        assert tiny_model((a, b)).dof_labels == (a, b)
    else:
        with pytest.raises(StructureError, match="dof_labels"):
            tiny_model((a, b))


@pytest.mark.parametrize("label", [
    C_INJECTION, 'floor_a"b', "floor_a\\b", "a b", "a\tb", "a\nb", "a\x00b", "é", "floor_\u202e1", "", " a",
    "1abc", "a/b", "a%s", "a" * (LABEL_MAX_LENGTH + 1), 1, np.int64(3), 1.5, None, b"floor_1",
], ids=lambda x: repr(x)[:20])
def test_bad_labels_are_refused_with_the_label_and_the_allowed_set(label):
    with pytest.raises(StructureError) as exc:
        tiny_model((label, "floor_2"))
    msg = str(exc.value)
    assert "dof_labels[0]" in msg and repr(label) in msg and LABEL_PATTERN in msg and "at most 64" in msg


@pytest.mark.parametrize("char", ['"', "\\"])
def test_quote_and_backslash_in_labels_are_refused_with_the_message(char):
    label = f"floor_x{char}y"
    with pytest.raises(StructureError, match=r"dof_labels\[1\]: expected a str of at most 64 characters matching") \
            as exc:
        tiny_model(("floor_1", label))
    assert repr(label) in str(exc.value)


def test_label_carrying_c_code_is_refused_before_any_plant_or_fmu():
    with pytest.raises(StructureError, match=r"got 'a\"; void evil\(void\)\{\}; //'"):
        tiny_model(("floor_1", C_INJECTION))
    # the same through the other builder and the raw constructor
    with pytest.raises(StructureError, match="dof_labels"):
        structures.cantilever(storey_heights=[3.0, 3.0], EI=1e9, mass_per_length=1e3, floor_masses=[1e3, 1e3],
                              labels=("floor_1", C_INJECTION))
    m = tiny_model()
    with pytest.raises(StructureError, match="dof_labels"):
        StructuralModel(m.M, m.C, m.K, ("floor_1", C_INJECTION))


def test_integer_labels_are_refused_at_the_model_not_in_plant():
    m = tiny_model()
    with pytest.raises(StructureError, match=r"dof_labels\[0\].*got 1$"):
        StructuralModel(m.M, m.C, m.K, (1, 2))


def test_a_single_string_is_not_a_sequence_of_labels():
    # tuple("ab") would silently be ("a", "b") for a 2-DOF model
    with pytest.raises(StructureError, match="got the single str 'ab'"):
        tiny_model("ab")


def test_repeated_label_is_named():
    with pytest.raises(StructureError, match="dof_labels must be unique, got 'floor_1' more than once"):
        tiny_model(("floor_1", "floor_1"))
