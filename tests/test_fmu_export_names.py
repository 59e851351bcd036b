"""fmu.export writes no user text into C, XML or paths unchecked: names reach C only through its
octal-escaping C-string writer, model names stay in the safe set, descriptions with control characters are
refused, and a destination that cannot be written is named. The property tests draw arbitrary unicode
(``st.text()``): the outcome is the package's own error or a valid name; every ``settings`` has
``derandomize=True`` (examples drawn from a seed derived from the test, no example database), so each run
tries the same examples. The real FMUs built from arbitrary names are in
``tests/acceptance/test_fmu_export_names_build.py``; DOF labels are in ``test_structures_labels.py``,
scenario names in ``test_scenarios_names.py``.
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
import subprocess

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from names_testlib import C_INJECTION, bad_description_char, is_safe_label, tiny_model

import structures
from fmu.errors import PlantExportError
from fmu.export import _check_model_name, export_plant
from fmu.writer import c_string, check_description
from structures import StructuralModel, StructureError
from structures.model import LABEL_PATTERN


def _decode_c_literal(lit: str) -> bytes:
    """The bytes a C compiler makes of a literal that uses only plain characters and ``\\ooo`` escapes."""
    assert lit[0] == lit[-1] == '"'
    body, out, i = lit[1:-1], bytearray(), 0
    while i < len(body):
        if body[i] == "\\":
            digits = body[i + 1:i + 4]
            assert len(digits) == 3 and set(digits) <= set("01234567"), body
            out.append(int(digits, 8))
            i += 4
        else:
            out.append(ord(body[i]))
            i += 1
    return bytes(out)


# ------------------------------------------------------------------------------------------ DOF labels


# ------------------------------------------------------------------------------------------ C strings
@settings(max_examples=500, deadline=None, derandomize=True)
@given(text=st.text())
def test_c_string_round_trips_and_holds_only_plain_ascii(text):
    if "\x00" in text:
        with pytest.raises(PlantExportError, match="NUL"):
            c_string(text)
        return
    lit = c_string(text)
    inner = lit[1:-1]
    assert all(0x20 <= ord(c) < 0x7F for c in lit)  # printable ASCII only: no raw newline or unicode
    assert '"' not in inner and "?" not in inner  # no early end of the literal, no trigraph
    assert _decode_c_literal(lit) == text.encode("utf-8")


def test_c_string_refuses_lone_surrogates():
    with pytest.raises(PlantExportError, match="valid UTF-8"):
        c_string("a\ud800b")


def test_c_strings_compile_to_their_bytes_with_gcc(tmp_path):
    # The real compiler decodes the escaper's literals to the UTF-8 bytes (one gcc run, -Wall -Werror).
    rng = np.random.default_rng(11)
    pool = list('"\\?\'%/*<>&\t\n\r\x01\x7f') + ["??/", "??=", "*/", "é", "€", "😀", "\u202e", "a", "7", " "]
    texts = [C_INJECTION, "??/\n", "\\0", "end\\"] + [
        "".join(rng.choice(pool, size=int(rng.integers(1, 12)))) for _ in range(40)]
    rows = ",\n".join(f"    {{{c_string(t)}, {len(t.encode())}}}" for t in texts)
    src = tmp_path / "s.c"
    src.write_text(
        "#include <stdio.h>\n"
        "struct item { const char *s; size_t n; };\n"
        f"static const struct item ITEMS[] = {{\n{rows}\n}};\n"
        "int main(void) {\n"
        "    for (size_t i = 0; i < sizeof ITEMS / sizeof ITEMS[0]; i++) {\n"
        "        fwrite(ITEMS[i].s, 1, ITEMS[i].n, stdout); fputc(0, stdout);\n"
        "    }\n    return 0;\n}\n")
    exe = tmp_path / "s"
    cc = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-o", str(exe), str(src)],
                        capture_output=True, text=True, check=False)
    assert cc.returncode == 0, cc.stderr
    out = subprocess.run([str(exe)], capture_output=True, check=True).stdout
    assert out.split(b"\x00")[:-1] == [t.encode() for t in texts]


# ------------------------------------------------------------------------------------------ model names, descriptions
@settings(max_examples=400, deadline=None, derandomize=True)
@given(name=st.one_of(st.text(), st.from_regex(LABEL_PATTERN, fullmatch=True), st.integers()))
def test_model_name_validator(name):
    if is_safe_label(name):
        _check_model_name(name)
    else:
        with pytest.raises(PlantExportError, match="model_name must be a str of at most 64 characters") as exc:
            _check_model_name(name)
        assert repr(name) in str(exc.value)


@settings(max_examples=500, deadline=None, derandomize=True)
@given(text=st.one_of(st.text(), st.text(alphabet=st.characters(min_codepoint=0, max_codepoint=0xFFFF))))
def test_description_validator(text):
    bad = [i for i, c in enumerate(text) if bad_description_char(c)]
    if not bad:
        check_description(text)
    else:
        with pytest.raises(PlantExportError, match="description must not contain control characters") as exc:
            check_description(text)
        assert f"U+{ord(text[bad[0]]):04X} at index {bad[0]}" in str(exc.value)


@pytest.mark.parametrize("kwargs, match", [
    (dict(model_name='a"b'), r"model_name must be .*got 'a\"b'"),
    (dict(model_name="../x"), r"model_name must be .*got '../x'"),
    (dict(model_name=""), r"model_name must be .*got ''"),
    (dict(model_identifier="a" * 65), "model_identifier must be a C identifier"),
    (dict(model_identifier="plänt"), "model_identifier must be a C identifier"),
    (dict(description="line\nbreak"), r"got U\+000A at index 4"),
    (dict(description="\x85"), r"got U\+0085 at index 0"),
    (dict(description=3), "description must be a str, got int"),
], ids=["name_quote", "name_path", "name_empty", "id_long", "id_unicode", "desc_newline", "desc_c1", "desc_int"])
def test_export_refuses_bad_names_before_compiling(tmp_path, kwargs, match):
    with pytest.raises(PlantExportError, match=match):
        export_plant(tiny_model().plant(), tmp_path / "p.fmu", **kwargs)
    assert list(tmp_path.iterdir()) == []  # refused before anything was written


def test_export_refuses_a_tampered_floor_name():
    # Defence in depth: a Plant built around the model's checks still cannot put C into the FMU.
    plant = dataclasses.replace(tiny_model().plant(), floor_names=(C_INJECTION, "2"))
    with pytest.raises(PlantExportError, match=r"variable name 'F_a\"; void evil.*is not in the safe name set"):
        export_plant(plant, "never-written.fmu")


def _tmd_model(labels=None) -> StructuralModel:
    """A 1-storey shear building (100 t, 10 MN/m) with a tuned 1 t TMD."""
    bldg = structures.shear_building([1e5], [1e7], **({} if labels is None else {"labels": labels}))
    return structures.attach_tmd(bldg, structures.SemiActiveTMD.tuned(bldg, mass=1e3))


@pytest.mark.parametrize("labels, tmd, floor_names, name", [
    (("floor_2", "b"), False, ("2", "2"), "F_2"),  # "b" is not floor_<s>: named by its position, 2
    (("floor_tmd",), True, ("tmd",), "x_tmd"),     # floor "tmd" collides with the TMD's own outputs
])
def test_export_refuses_repeated_variable_names(labels, tmd, floor_names, name):
    model = _tmd_model(labels) if tmd else tiny_model(labels)
    # the plant refuses the clash first, naming the label (structures.plant, commit e44db3c) ...
    with pytest.raises(StructureError, match=rf"dof_labels: floor \d \({labels[-1]!r}\) gets the output name"):
        model.plant()
    # ... and the exporter still refuses it in a plant built around that check (defence in depth)
    plant = dataclasses.replace((_tmd_model() if tmd else tiny_model()).plant(), floor_names=floor_names)
    with pytest.raises(PlantExportError, match=f"variable name '{name}' occurs twice"):
        export_plant(plant, "never-written.fmu")


def test_export_to_a_place_that_is_not_a_folder_names_the_destination(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    dest = blocker / "sub" / "p.fmu"
    with pytest.raises(PlantExportError, match=f"cannot write the FMU to {dest}: {blocker} is not a folder"):
        export_plant(tiny_model().plant(), dest)
    with pytest.raises(PlantExportError, match="it is a folder"):
        export_plant(tiny_model().plant(), tmp_path)


def test_export_to_a_read_only_place_names_the_destination_not_a_temp_file(tmp_path):
    # As root, permission bits do not stop writes, so use /proc (no regular files can be created there);
    # otherwise a folder without write permission.
    if os.geteuid() == 0:
        dest = pathlib.Path("/proc") / f"masmpc-{os.getpid()}.fmu"
    else:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        dest = ro / "p.fmu"
    with pytest.raises(PlantExportError, match=f"path: cannot write the FMU to {dest}") as exc:
        export_plant(tiny_model().plant(), dest)
    assert ".tmp" not in str(exc.value)
