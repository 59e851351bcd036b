"""The FMU cache trusts an FMU by its content (issue 22): key.json records the SHA-256 of the FMU as exported
and every use hashes the file again; a valid FMU of another model swapped into a slot is exported again, never
used. Real FMUs: the small C test FMUs, exported into the slot by copying (atomically, as export_plant does)."""

import hashlib
import json
import os
import shutil

import pytest

from scenarios import ScenarioError
from scenarios.fmu_cache import cached_fmu

KEY = {"model": "gain", "tmd_mass": 4e5, "dt": 0.01}


@pytest.fixture
def exporter(c_fmus):
    """An export of the gain FMU into a slot, counting its calls."""
    calls = []

    def export(path):
        tmp = path.with_name(".exporting.fmu")
        shutil.copy(c_fmus["gain", "2.0"], tmp)
        os.replace(tmp, path)
        calls.append(path)
        return path

    export.calls = calls
    return export


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_key_json_records_the_digest_and_a_good_slot_is_reused(tmp_path, exporter, c_fmus):
    path = cached_fmu(tmp_path, "gain", KEY, exporter)
    stamp = json.loads((path.parent / "key.json").read_text())
    assert stamp == {"key": KEY, "fmu_sha256": _sha(c_fmus["gain", "2.0"])}
    assert cached_fmu(tmp_path, "gain", KEY, exporter) == path and len(exporter.calls) == 1  # trusted: reused


def test_a_valid_fmu_of_another_model_swapped_into_the_slot_is_exported_again(tmp_path, exporter, c_fmus):
    path = cached_fmu(tmp_path, "gain", KEY, exporter)
    shutil.copy(c_fmus["chatter", "2.0"], path)  # a valid FMU, not the one the key describes
    mtime = os.stat(path).st_mtime_ns
    os.utime(path, ns=(mtime, mtime))  # even with the old time stamp: the bytes decide
    assert cached_fmu(tmp_path, "gain", KEY, exporter) == path
    assert len(exporter.calls) == 2 and _sha(path) == _sha(c_fmus["gain", "2.0"])  # the right FMU again


@pytest.mark.parametrize("stamp", [json.dumps(KEY, sort_keys=True),  # key.json of a version without digests
                                   "{not json", json.dumps({"key": {**KEY, "dt": 0.02}, "fmu_sha256": "0" * 64})])
def test_a_stamp_without_the_fmus_digest_is_not_trusted(tmp_path, exporter, stamp):
    path = cached_fmu(tmp_path, "gain", KEY, exporter)
    (path.parent / "key.json").write_text(stamp)
    cached_fmu(tmp_path, "gain", KEY, exporter)
    assert len(exporter.calls) == 2 and json.loads((path.parent / "key.json").read_text())["key"] == KEY


def test_a_slot_that_is_a_symbolic_link_is_refused(tmp_path, exporter, c_fmus):
    path = cached_fmu(tmp_path, "gain", KEY, exporter)
    path.unlink()
    path.symlink_to(c_fmus["chatter", "2.0"])
    with pytest.raises(ScenarioError, match=r"fmu_cache: .*gain.fmu is a symbolic link"):
        cached_fmu(tmp_path, "gain", KEY, exporter)
