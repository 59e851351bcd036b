"""Buildings in scenario files (scenarios.buildings): floor tables, matrices files, the [tmd] table, and a
20-storey tower from a floor table run end to end with its TMD on the top floor and on floor 15."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from tower20_scenario import TOWER_SCENARIO, builder_tower, tower20_text, tower_columns, tower_scenario

import scenarios as scn
import structures as st
from scenarios.buildings import Benchmark76, FloorTable, Matrices, parse_building, parse_tmd
from scenarios.criteria_floors import CriteriaFloors
from scenarios.errors import ScenarioError
from scenarios.run import build_building

DATA = Path(__file__).parent / "data"
TOWER = DATA / "tower20.csv"
SHEAR = DATA / "tower20_shear.csv"


# --------------------------------------------------------------------------- floor tables
def test_floor_table_is_the_cantilever_builders_model():
    kind = parse_building({"kind": "floor_table", "file": "tower20.csv", "damping_ratios": [0.02]}, base_dir=DATA)
    assert isinstance(kind, FloorTable) and kind.builder == "cantilever" and kind.n_floors == 20
    ref, got = builder_tower(), kind.model()
    for name in "MKC":  # the same builder on the same numbers: bit-identical
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name))
    np.testing.assert_array_equal(got.frequencies_hz(), ref.frequencies_hz())
    np.testing.assert_allclose(kind.floor_elevations, np.cumsum(tower_columns()[0]), rtol=0, atol=1e-12)
    assert kind.floor_names == tuple(str(i) for i in range(1, 21))
    assert 0.3 < ref.frequencies_hz(1)[0] < 0.6  # a tall-building first mode (0.45 Hz), not a unit mix-up


def test_shear_table_in_tonnes_and_kn_is_the_shear_builders_model_in_si():
    kind = parse_building({"kind": "floor_table", "file": str(SHEAR), "damping_ratios": [0.01, 0.02]})
    assert kind.builder == "shear_building"
    k_si = 1e3 * (2.0e6 - 0.05e6 * np.arange(20))  # kN/m in the file -> N/m
    ref = st.shear_building(np.full(20, 400e3), k_si, damping=st.ModalDamping([0.01, 0.02]))
    for name in "MKC":  # the unit factors are exact powers of ten: equal to round-off of the conversion
        np.testing.assert_allclose(getattr(kind.model(), name), getattr(ref, name), rtol=1e-13, atol=0)
    np.testing.assert_allclose(kind.model().damping_ratios(3), [0.01, 0.02, 0.02], rtol=1e-9)  # eigen round-off


def test_rayleigh_pairs_give_their_ratios_at_their_frequencies():
    f = builder_tower().frequencies_hz(3)
    kind = parse_building({"kind": "floor_table", "file": str(TOWER),
                           "rayleigh": [[float(f[0]), 0.02], [float(f[2]), 0.03]]})
    z = kind.model().damping_ratios(3)
    # C = alpha M + beta K is classical: the modal ratios are exactly alpha / (2 w) + beta w / 2 (eigen round-off)
    np.testing.assert_allclose(z[[0, 2]], [0.02, 0.03], rtol=1e-9)
    assert z[1] < 0.03  # between the two pairs the Rayleigh curve is below the larger ratio


# --------------------------------------------------------------------------- matrices
def _b76_matrices_table(**extra):
    return {"kind": "matrices", "file": str(DATA.parent.parent / "structures" / "data" / "B76_inp.mat"),
            "units": "t-kN-m", "mass_matrix": "M76", "stiffness_matrix": "K76", "damping_matrix": "C76",
            "elevations": [float(z) for z in st.benchmark76.floor_table()["elevation"]], **extra}


def test_benchmark_matrices_file_equals_the_published_benchmark():
    kind = parse_building(_b76_matrices_table())
    assert isinstance(kind, Matrices) and kind.n_floors == 76
    got, ref = kind.model(), st.benchmark76.building("published")
    for name in "MKC":  # the same file and the same unit factors: bit-identical
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name))
    np.testing.assert_array_equal(got.elevations, ref.elevations)
    assert kind.criteria_floors() == CriteriaFloors.generic(76)  # a matrices file is not known as the benchmark
    assert Benchmark76().criteria_floors() == CriteriaFloors.benchmark76()


def test_npz_in_si_with_modal_damping_equals_the_floor_table(tmp_path):
    ref = builder_tower()
    np.savez(tmp_path / "tower.npz", M=ref.M, K=ref.K, z=np.cumsum(tower_columns()[0]))
    kind = parse_building({"kind": "matrices", "file": "tower.npz", "units": "SI", "elevations": "z",
                           "damping_ratios": [0.02], "dof_labels": [f"L{i}" for i in range(1, 21)]},
                          base_dir=tmp_path)
    got = kind.model()
    np.testing.assert_array_equal(got.M, ref.M)
    np.testing.assert_allclose(got.C, ref.C, rtol=0, atol=1e-12 * np.abs(ref.C).max())  # same formula, same M, K
    assert kind.labels[0] == "L1" and kind.floor_names[:2] == ("1", "2")  # the plant's rule for other labels
    assert got.plant().floor_names == kind.floor_names


# --------------------------------------------------------------------------- refusals
def _write(tmp_path, name, text):
    (tmp_path / name).write_text(text)
    return name


BAD_TABLES = [
    ("missing file", None, {"file": "nowhere.csv"}, r"building.file: the file 'nowhere.csv' does not exist"),
    ("unknown column", "storey_height_m,floor_mass_kg,EI_Nm2,colour\n4,1,1,red\n", {},
     r"t.csv: unknown column 'colour'"),
    ("missing column", "storey_height_m,EI_Nm2\n4,1\n", {}, r"t.csv: missing column for the floor_mass \(kg\)"),
    ("typo column", "storey_height_m,floor_mass_kgs,EI_Nm2\n4,1,1\n", {},
     r"unknown column 'floor_mass_kgs' \(did you mean 'floor_mass_kg'\?\)"),
    ("both stiffnesses", "storey_height_m,floor_mass_kg,EI_Nm2,storey_stiffness_N_per_m\n4,1,1,1\n", {},
     r"expected exactly one stiffness column.*got both"),
    ("negative mass", "storey_height_m,floor_mass_kg,EI_Nm2\n4,4e5,3e12\n4,-4e5,3e12\n", {},
     r"t.csv: column 'floor_mass_kg', line 3 \(floor 2\): expected a finite number > 0, got '-4e5'"),
    ("zero stiffness", "storey_height_m,floor_mass_t,storey_stiffness_kN_per_m\n4,400,0\n", {},
     r"column 'storey_stiffness_kN_per_m', line 2 \(floor 1\): expected a finite number > 0, got '0'"),
    ("short row", "storey_height_m,floor_mass_kg,EI_Nm2\n4,4e5,3e12\n4,4e5\n", {},
     r"t.csv: line 3 has 2 fields, expected 3"),
    ("not a number", "storey_height_m,floor_mass_kg,EI_Nm2\n4,heavy,3e12\n", {},
     r"column 'floor_mass_kg', line 2 \(floor 1\): expected a number, got 'heavy'"),
    ("floor order", "floor,storey_height_m,floor_mass_kg,EI_Nm2\n1,4,4e5,3e12\n3,4,4e5,3e12\n", {},
     r"column 'floor', line 3: expected floor 2 .*got '3'"),
    ("header only", "storey_height_m,floor_mass_kg,EI_Nm2\n", {}, r"expected one row per floor after the header"),
    ("no damping", "storey_height_m,floor_mass_kg,EI_Nm2\n4,4e5,3e12\n", {"damping_ratios": None},
     r"building.damping_ratios: a floor table needs its damping"),
]


@pytest.mark.parametrize("text, extra, match", [c[1:] for c in BAD_TABLES], ids=[c[0] for c in BAD_TABLES])
def test_bad_floor_tables_are_refused_naming_file_column_and_value(tmp_path, text, extra, match):
    table = {"kind": "floor_table", "file": "t.csv", "damping_ratios": [0.02]}
    if text is not None:
        _write(tmp_path, "t.csv", text)
    table.update(extra)
    table = {k: v for k, v in table.items() if v is not None}
    with pytest.raises(ScenarioError, match=match):
        parse_building(table, base_dir=tmp_path)


def test_more_damping_ratios_than_modes_are_refused(tmp_path):
    _write(tmp_path, "t.csv", "storey_height_m,floor_mass_kg,EI_Nm2\n4,4e5,3e12\n")
    kind = parse_building({"kind": "floor_table", "file": "t.csv", "damping_ratios": [0.02, 0.03]}, base_dir=tmp_path)
    with pytest.raises(ScenarioError, match=r"building.damping_ratios: expected at most 1 ratios .*got 2"):
        kind.model()


def _npz(tmp_path, **arrays):
    np.savez(tmp_path / "m.npz", **arrays)
    return {"kind": "matrices", "file": "m.npz", "units": "SI", "elevations": [4.0, 8.0]}


M2, K2, C2 = np.diag([1e5, 1e5]), np.array([[2e7, -1e7], [-1e7, 1e7]]), np.zeros((2, 2))

BAD_MATRICES = [
    ("asymmetric K", dict(M=M2, K=K2 + np.array([[0, 1e3], [0, 0]]), C=C2), {},
     r"m.npz: variable 'K' \(building.stiffness_matrix\) is not symmetric: relative asymmetry max\|A - A'\| / "
     r"max\|A\| = 5.000e-05"),
    ("K not positive definite", dict(M=M2, K=np.array([[1e7, -1e7], [-1e7, 1e7]]), C=C2), {},
     r"variable 'K' \(building.stiffness_matrix\) is not positive definite: smallest eigenvalue"),
    ("M not positive definite", dict(M=np.diag([1e5, -1.0]), K=K2, C=C2), {},
     r"variable 'M' \(building.mass_matrix\) is not positive definite"),
    ("K shape", dict(M=M2, K=np.eye(3), C=C2), {}, r"variable 'K' .*expected shape \(2, 2\) like the mass matrix, got "
                                                  r"shape \(3, 3\)"),
    ("M not square", dict(M=np.ones((2, 3)), K=K2, C=C2), {}, r"variable 'M' .*expected a square matrix"),
    ("missing K", dict(M=M2, C=C2), {}, r"m.npz: no variable 'K' \(building.stiffness_matrix\); the file has C, M"),
    ("no damping", dict(M=M2, K=K2), {}, r"no damping: the file has no variable 'C'"),
    ("elevations length", dict(M=M2, K=K2, C=C2), {"elevations": [4.0]}, r"building.elevations: expected 2 "
                                                                         r"elevations .*got 1"),
    ("elevations order", dict(M=M2, K=K2, C=C2), {"elevations": [8.0, 4.0]}, r"increasing .*got 4.0 m at floor 2"),
    ("units", dict(M=M2, K=K2, C=C2), {"units": "imperial"}, r"building.units: expected one of 'SI', 't-kN-m', got "
                                                             r"'imperial'"),
    ("labels", dict(M=M2, K=K2, C=C2), {"dof_labels": ["a"]}, r"building.dof_labels: expected 2 labels"),
    ("C and ratios", dict(M=M2, K=K2, C=C2), {"damping_matrix": "C", "damping_ratios": [0.02]},
     r"building.damping_matrix: give the file's damping matrix or damping_ratios"),
]


@pytest.mark.parametrize("arrays, extra, match", [c[1:] for c in BAD_MATRICES], ids=[c[0] for c in BAD_MATRICES])
def test_bad_matrices_are_refused_naming_file_key_and_value(tmp_path, arrays, extra, match):
    table = {**_npz(tmp_path, **arrays), **extra}
    with pytest.raises(ScenarioError, match=match):
        parse_building(table, base_dir=tmp_path)


def test_missing_matrices_file_and_suffix_are_refused(tmp_path):
    with pytest.raises(ScenarioError, match=r"building.file: the file 'x.npz' does not exist"):
        parse_building({"kind": "matrices", "file": "x.npz", "units": "SI"}, base_dir=tmp_path)
    with pytest.raises(ScenarioError, match=r"building.file: expected a .npz or .mat file, got 'x.csv'"):
        parse_building({"kind": "matrices", "file": "x.csv", "units": "SI"}, base_dir=tmp_path)
    with pytest.raises(ScenarioError, match=r"building.units: required"):
        parse_building({"kind": "matrices", "file": "x.npz"}, base_dir=tmp_path)
    with pytest.raises(ScenarioError, match=r"building.kind: expected one of benchmark76, floor_table, matrices, got "
                                            r"'floor_tabel' \(did you mean 'floor_table'\?\)"):
        parse_building({"kind": "floor_tabel"})


# --------------------------------------------------------------------------- scenarios with a building and a TMD
@pytest.mark.parametrize("edit, match", [
    (("[tmd]\n", "[tmd]\nfloor = 21\n"), r"tmd.floor: expected a floor 1..20 \(the building has 20 floors\), got 21"),
    (("[tmd]\n", "[tmd]\nfloor = 0\n"), r"tmd.floor: expected an integer floor >= 1, got 0"),
    (("mass_ratio = 0.02", ""), r"tmd.mass: required for a building of kind 'floor_table'"),
    (("mass_ratio = 0.02", "mass_ratio = 0.02\nmass = 1e5"), r"tmd.mass_ratio: give tmd.mass \(kg\) or"),
    (("mass_ratio = 0.02", "mass_ratio = 0.02\nc_bounds = [1.5, 3.0]"), r"tmd.c_bounds: expected lo <= 1 <= hi"),
    (("mass_ratio = 0.02", "mass_ratio = 0.02\nc_bounds = [0, 3]\nc_max = 1e5"), r"tmd.c_bounds: give c_bounds"),
    (("mass_ratio = 0.02", "mass_ratio = 0.02\nrule = 'optimal'"), r"tmd.rule: expected 'den_hartog' or 'warburton'"),
    (("mass_ratio = 0.02", "mass_ratio = 0.02\nsize = 3"), r"tmd.size: unknown key"),
    (("width = 30.0", "width = 30.0\ntmd_floor = 15"), r"building.tmd_floor: the TMD is now its own \[tmd\] table: "
                                                       r"use tmd.floor"),
    (("width = 30.0", "width = 30.0\nsource = 'rebuilt'"), r"building.source: unknown key"),
])
def test_bad_tmd_and_building_keys_are_refused(edit, match):
    with pytest.raises(ScenarioError, match=match):
        tower_scenario(TOWER_SCENARIO.replace(*edit))


def test_tmd_defaults_follow_the_building_and_its_floor_names():
    sc = tower_scenario()
    assert sc.tmd_floor == 20 and sc.n_floors == 20 and sc.source is None
    assert sc.sensor_names == ("x_20", "v_20", "x_tmd", "v_tmd")
    moved = sc.with_keys({"tmd.floor": 15})
    assert moved.tmd_floor == 15 and moved.sensor_names == ("x_15", "v_15", "x_tmd", "v_tmd")
    assert moved.replace(tmd_floor=12).sensor_names[0] == "x_12"  # the old field names still replace
    b76 = scn.load("benchmark76-wind")
    assert (b76.tmd_floor, b76.tmd_mass, b76.source) == (76, 500e3, "rebuilt")
    assert b76.replace(source="published").building == Benchmark76("published")
    with pytest.raises(ScenarioError, match=r"building.source: only the benchmark76 kind has a source"):
        sc.replace(source="published")


def test_shipped_benchmark_scenarios_build_the_benchmark_with_its_tmd_as_before():
    b = build_building(scn.load("benchmark76-wind"))
    ref = st.benchmark76.with_tmd("rebuilt")  # 500 t, Den Hartog, floor 76, c in [0, 3 x tuned]
    for name in "MKC":  # the same builder and tuning: bit-identical
        np.testing.assert_array_equal(getattr(b.model, name), getattr(ref, name))
    assert (b.plant.c_min, b.plant.c_max) == (ref.tmd.device.c_min, ref.tmd.device.c_max)
    assert b.criteria_floors == CriteriaFloors.benchmark76() and b.tmd_floor == 76


def test_c_bounds_and_absolute_bounds_scale_the_tuned_damping():
    kind = parse_building({"kind": "floor_table", "file": str(TOWER), "damping_ratios": [0.02]})
    tuned = st.SemiActiveTMD.tuned(kind.model(), mass=3e5, dof=20)
    dev = parse_tmd({"mass": 3e5, "c_bounds": [0.5, 2.0]}).device(kind)
    assert (dev.c_min, dev.damping, dev.c_max) == (0.5 * tuned.damping, tuned.damping, 2.0 * tuned.damping)
    dev = parse_tmd({"mass": 3e5, "c_min": 1e3, "c_max": 1e6}).device(kind)
    assert (dev.c_min, dev.c_max) == (1e3, 1e6)
    with pytest.raises(ScenarioError, match=rf"tmd.c_max: expected the tuned damping {tuned.damping:.6g} N s/m within "
                                            r"\[c_min, c_max\], got \[0, 10\] N s/m"):
        parse_tmd({"mass": 3e5, "c_max": 10.0}).device(kind)
    with pytest.raises(ScenarioError, match=r"tmd.c_min: expected the tuned damping"):
        parse_tmd({"mass": 3e5, "c_min": 1e7}).device(kind)


def test_kinds_listing_names_the_building_kinds_their_keys_and_the_tmd_keys():
    from scenarios.cli import kinds_text

    text = kinds_text()
    for needle in ("floor_table", "matrices", "keys: file, damping_ratios, rayleigh, width, depth", "units",
                   "mass_ratio", "c_bounds"):
        assert needle in text, needle


# --------------------------------------------------------------------------- end to end


def test_plant_fmus_are_named_after_the_building():
    from scenarios.buildings.base import fmu_stem
    from scenarios.run import fmu_cache_key, plant_fmu_names

    assert plant_fmu_names(tower_scenario()) == {"tmd": "tower20_tmd", "bare": "tower20_bare"}  # the floor table's name
    assert plant_fmu_names(scn.load("benchmark76-wind")) == {"tmd": "b76_tmd", "bare": "b76_bare"}
    assert fmu_cache_key(tower_scenario(), "bare")["model"] == "tower20_bare"
    # a C identifier whatever the file is called
    assert fmu_stem("20-storey tower (v2)") == "b_20_storey_tower__v2_"
    assert fmu_stem("x" * 60) == "x" * 40
    with pytest.raises(ScenarioError, match=r"fmu_cache_key: which must be 'tmd' or 'bare', got 'b76_tmd'"):
        fmu_cache_key(tower_scenario(), "b76_tmd")


def test_run_json_records_the_building_file_and_its_digest(tmp_path):
    import hashlib

    from scenarios.outputs import Manifest, read_manifest

    sc = scn.scenario.parse(tower20_text(name="t", duration=2.0, warmup=0.0, tail='[[controllers]]\nkind = "passive"\n'),
                            path=DATA / "t.toml")
    assert sc.input_files() == (DATA / "tower20.csv",)
    scn.run_scenario(sc, tmp_path, figures=False, rrd=False)
    man = read_manifest(tmp_path)
    digest = hashlib.sha256((DATA / "tower20.csv").read_bytes()).hexdigest()
    assert man.complete and man.inputs == ((str(DATA / "tower20.csv"), digest),)
    # the run's plant FMUs carry the building's name
    assert {"fmu/tower20_tmd.fmu", "fmu/tower20_bare.fmu"} <= {n for n, _ in man.files}
    # a manifest written before the field existed still reads (no inputs)
    old = man.to_dict()
    del old["inputs"]
    assert Manifest.from_dict(old).inputs == ()
