"""The report's case of issue 22 end to end: the benchmark's plant FMU of another TMD copied into a cache slot
is not used; the slot is exported again (``cached_plant_fmu``, the path of every sweep case)."""

import hashlib
import json
import shutil
import zipfile

from scenario_testlib import PASSIVE_4S

from scenarios import scenario as scn
from scenarios.assembly import build_building
from scenarios.fmu_cache import cached_plant_fmu


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _content(path):
    """What the FMU is, without the zip's time stamps: its model description and its matrices."""
    with zipfile.ZipFile(path) as z:
        return z.read("modelDescription.xml"), z.read("sources/plant_data.h")


def test_a_swapped_fmu_of_another_tmd_is_exported_again(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(PASSIVE_4S)
    sc_a = scn.load(path)
    sc_b = sc_a.with_keys({"tmd.mass": 0.8 * sc_a.tmd_mass})  # another TMD: another key, another slot
    cache = tmp_path / "cache"
    fmu_a = cached_plant_fmu(sc_a, build_building(sc_a).fmu_plant, cache, "tmd")
    fmu_b = cached_plant_fmu(sc_b, build_building(sc_b).fmu_plant, cache, "tmd")
    good = _content(fmu_a)
    assert fmu_a != fmu_b and _content(fmu_b)[1] != good[1]  # two valid FMUs of the same model identifier
    shutil.copy(fmu_b, fmu_a)  # B's FMU in A's slot: only the files' presence was checked before
    again = cached_plant_fmu(sc_a, build_building(sc_a).fmu_plant, cache, "tmd")
    assert again == fmu_a and _content(again) == good  # A's FMU exported again, B's not used
    assert json.loads((again.parent / "key.json").read_text())["fmu_sha256"] == _sha(again)
