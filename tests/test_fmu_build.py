"""Tests of fmu.build: packing, validation with fmpy, error reporting."""

import sys
import tempfile
import zipfile
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from fmpy.validation import validate_fmu  # noqa: E402
from fmu_testlib import MODELS, build_test_fmu, model_description  # noqa: E402

from fmu import build as fmu_build  # noqa: E402
from fmu.build import build_fmu, fmi_headers_dir  # noqa: E402
from fmu.errors import CosimError, FMUBuildError  # noqa: E402


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    d = tmp_path_factory.mktemp("build")
    return {v: build_test_fmu("counter", d, fmi_version=v) for v in ("2.0", "3.0")}


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_built_fmu_validates(built, version):
    assert validate_fmu(str(built[version])) == []


@pytest.mark.parametrize("version, binary", [("2.0", "binaries/linux64/counter.so"),
                                             ("3.0", "binaries/x86_64-linux/counter.so")])
def test_archive_layout(built, version, binary):
    names = set(zipfile.ZipFile(built[version]).namelist())
    assert {"modelDescription.xml", binary, "sources/counter.c", "sources/skeleton.h"} <= names
    assert ("sources/buildDescription.xml" in names) == (version == "3.0")


def test_default_build_description_lists_c_files(built):
    text = zipfile.ZipFile(built["3.0"]).read("sources/buildDescription.xml").decode()
    assert '<SourceFile name="counter.c"/>' in text and '<SourceFile name="stubs.c"/>' in text
    assert 'modelIdentifier="counter"' in text


def test_only_fmi_functions_exported(built, tmp_path):
    # -fvisibility=hidden: the skeleton's static helpers and the model's functions stay private.
    import ctypes

    zipfile.ZipFile(built["2.0"]).extract("binaries/linux64/counter.so", tmp_path)
    lib = ctypes.CDLL(str(tmp_path / "binaries/linux64/counter.so"))
    assert hasattr(lib, "fmi2DoStep")
    assert not hasattr(lib, "model_step") and not hasattr(lib, "logmsg")


def test_headers_dir_has_both_versions():
    assert (fmi_headers_dir("2.0") / "fmi2Functions.h").is_file()
    assert (fmi_headers_dir("3.0") / "fmi3Functions.h").is_file()
    with pytest.raises(FMUBuildError, match="'2.0' or '3.0'"):
        fmi_headers_dir("1.0")


def _args(tmp_path, **over):
    kw = dict(model_identifier="gain", model_description=model_description(MODELS["gain"], "2.0"),
              sources={"gain.c": "int x;\n"}, fmi_version="2.0")
    kw.update(over)
    return tmp_path / "out.fmu", kw


def test_missing_gcc_is_reported(tmp_path, monkeypatch):
    monkeypatch.setattr(fmu_build.shutil, "which", lambda name: None)
    path, kw = _args(tmp_path)
    with pytest.raises(FMUBuildError, match="gcc not found on PATH"):
        build_fmu(path, **kw)
    assert not path.exists()


def test_compile_error_carries_gcc_stderr_and_cleans_up(tmp_path, monkeypatch):
    made = []
    real = tempfile.TemporaryDirectory

    def spy(*a, **k):
        t = real(*a, **k)
        made.append(Path(t.name))
        return t

    monkeypatch.setattr(fmu_build.tempfile, "TemporaryDirectory", spy)
    path, kw = _args(tmp_path, sources={"gain.c": "int f(void) { return undeclared_symbol; }\n"})
    with pytest.raises(FMUBuildError, match="undeclared_symbol") as info:
        build_fmu(path, **kw)
    assert isinstance(info.value, CosimError)
    assert made and not any(p.exists() for p in made)  # temp build dir removed on failure
    assert not path.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("over, match", [
    ({"sources": {"../evil.c": ""}}, "relative path"),
    ({"sources": {"a.h": ""}}, "at least one .c"),
    ({"model_identifier": "bad-name"}, "C identifier"),
    ({"build_description": "<x/>"}, "FMI 3.0 file"),
    ({"fmi_version": "1.0"}, "'2.0' or '3.0'"),
])
def test_bad_arguments(tmp_path, over, match):
    path, kw = _args(tmp_path, **over)
    with pytest.raises(FMUBuildError, match=match):
        build_fmu(path, **kw)


@pytest.mark.parametrize("bad", ["1plant", "my-plant", "plänt", "a" * 65, 3, None])
def test_every_exporter_refuses_a_model_identifier_that_is_not_a_c_identifier(bad, tmp_path):
    # the identifier names the shared library, the C symbols' prefix and the XML's modelIdentifier: one check
    # (fmu.build.check_model_identifier) for build_fmu and the three exporters, before anything is compiled
    from fmu.build import build_fmu
    from fmu.devices import export_mr_damper
    from fmu.errors import FMUBuildError, PlantExportError
    from fmu.table_player import export_table_player

    with pytest.raises(FMUBuildError, match="model_identifier must be a C identifier"):
        build_fmu(tmp_path / "a.fmu", model_identifier=bad, model_description="", sources={"a.c": ""}, fmi_version="2.0")
    with pytest.raises(PlantExportError, match="model_identifier must be a C identifier"):
        export_mr_damper(tmp_path / "b.fmu", model_identifier=bad)
    with pytest.raises(PlantExportError, match="model_identifier must be a C identifier"):
        export_table_player(tmp_path / "c.fmu", table=[[0.0]], names=["y"], dt=0.01, model_identifier=bad)


def test_the_table_player_refuses_a_description_with_control_characters(tmp_path):
    from fmu.errors import PlantExportError
    from fmu.table_player import export_table_player

    with pytest.raises(PlantExportError, match="description must not contain control characters"):
        export_table_player(tmp_path / "c.fmu", table=[[0.0]], names=["y"], dt=0.01, description="bad\x01text")
