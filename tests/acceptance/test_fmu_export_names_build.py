"""Arbitrary labels, model names and descriptions (hypothesis, a 2-DOF model) give the package's own error or a
real FMU that fmpy validates and whose C compiles with ``-Wall -Werror``. Every ``settings`` has
``derandomize=True``: each run tries the same examples; ``deadline=None``: FMU builds and gcc take well
over hypothesis' 200 ms default on a loaded machine."""

from __future__ import annotations

import itertools
import subprocess
import zipfile

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from names_testlib import bad_description_char, is_safe_label, tiny_model

from fmu.build import fmi_headers_dir
from fmu.errors import PlantExportError
from fmu.export import export_plant
from structures import StructureError
from structures.model import LABEL_PATTERN


def _check_fmu(path, fmi_version: str, tmp_path) -> None:
    """fmpy validates the FMU and its shipped C compiles with -Wall -Werror (syntax only)."""
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(path)) == []
    src = tmp_path / f"src-{path.stem}"
    with zipfile.ZipFile(path) as z:
        members = [n for n in z.namelist() if n.startswith("sources/")]
        z.extractall(src, members)
    c_files = sorted(str(p) for p in (src / "sources").glob("*.c"))
    cc = subprocess.run(["gcc", "-std=c99", "-D_POSIX_C_SOURCE=200112L", "-Wall", "-Werror", "-fsyntax-only",
                         f"-I{src / 'sources'}", f"-I{fmi_headers_dir(fmi_version)}", *c_files],
                        capture_output=True, text=True, check=False)
    assert cc.returncode == 0, cc.stderr


_COUNTER = itertools.count()  # file names: tmp_path is shared by the examples of one test


# Each example that passes the checks builds an FMU (about 0.6 s); 15 examples per test keep both under 30 s.
_FMU_SETTINGS = settings(max_examples=15, deadline=None, derandomize=True,
                         suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@_FMU_SETTINGS
@given(suffix=st.one_of(st.text(max_size=20), st.from_regex(r"[A-Za-z0-9_.\-]{1,12}", fullmatch=True)),
       model_name=st.one_of(st.none(), st.text(max_size=10), st.from_regex(LABEL_PATTERN, fullmatch=True)),
       fmi_version=st.sampled_from(["2.0", "3.0"]))
def test_labels_and_model_names_give_an_error_or_a_valid_fmu(tmp_path, suffix, model_name, fmi_version):
    from fmpy import read_model_description

    label = "floor_" + suffix  # a floor_<s> label: <s> reaches the FMU's variable names and its C
    try:
        model = tiny_model((label, "floor_zz"))
    except StructureError as exc:
        assert not is_safe_label(label) and repr(label) in str(exc)
        return
    assert is_safe_label(label)
    path = tmp_path / f"p{next(_COUNTER)}.fmu"
    try:
        export_plant(model.plant(), path, fmi_version=fmi_version, model_name=model_name)
    except PlantExportError as exc:
        assert model_name is not None and not is_safe_label(model_name) and "model_name" in str(exc)
        return
    assert model_name is None or is_safe_label(model_name)
    _check_fmu(path, fmi_version, tmp_path)
    md = read_model_description(str(path))
    assert {f"F_{suffix}", f"x_{suffix}", "F_zz"} <= {v.name for v in md.modelVariables}
    assert md.modelName == (model_name or "plant")


@_FMU_SETTINGS
@given(description=st.text(max_size=40), fmi_version=st.sampled_from(["2.0", "3.0"]))
def test_descriptions_give_an_error_or_a_valid_fmu(tmp_path, description, fmi_version):
    from fmpy import read_model_description

    path = tmp_path / f"d{next(_COUNTER)}.fmu"
    try:
        export_plant(tiny_model().plant(), path, fmi_version=fmi_version, description=description)
    except PlantExportError as exc:
        assert any(bad_description_char(c) for c in description) and "description" in str(exc)
        return
    assert not any(bad_description_char(c) for c in description)
    _check_fmu(path, fmi_version, tmp_path)
    assert read_model_description(str(path)).description == description


def test_unicode_description_and_dotted_labels_validate(tmp_path):
    # The examples that matter most, always run: XML metacharacters, quotes and non-BMP unicode.
    desc = 'plant <&> "quoted" \'single\' é € 😀 \u202e ]]> --'
    model = tiny_model(("floor_a.b-c", "floor_B_2"))
    for v in ("2.0", "3.0"):
        path = export_plant(model.plant(), tmp_path / f"u{v}.fmu", fmi_version=v, description=desc,
                            model_name="my.model-1")
        _check_fmu(path, v, tmp_path)
