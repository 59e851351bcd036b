"""Recorded loads from files: CSV, PEER NGA AT2, npz and MATLAB readers, their errors, floor forces on the grid."""

from pathlib import Path

import numpy as np
import pytest
import scipy.io

from scenarios.errors import ScenarioError
from scenarios.loads.base import BuildingGeometry, parse_load
from scenarios.loads.records import RecordedForces, read_accelerogram, read_floor_forces
from scenarios.loads.white_noise import STANDARD_GRAVITY

DATA = Path(__file__).parent / "data"
G = STANDARD_GRAVITY
THREE = BuildingGeometry(elevations=np.array([4.0, 7.0, 10.0]), storey_heights=np.array([4.0, 3.0, 3.0]))
FOUR = BuildingGeometry(elevations=np.arange(1.0, 5.0) * 3, storey_heights=np.full(4, 3.0))
# loads_floor_forces.csv: t = 0, 0.1, 0.2, 0.3 s; floors 1..3 in kN
FORCES_KN = np.array([[1.0, 2.0, 3.0], [2.0, 3.0, 5.0], [3.0, 1.0, 4.0], [2.0, 2.0, 0.0]])
AT2_G = np.array([1, 2, -3, 4, 0, -1, 0.5, 0, 1, -2]) * 0.01


# ------------------------------------------------------------------------------------ readers
def test_csv_accelerogram_in_g_and_in_m_s2():
    g = read_accelerogram(DATA / "loads_accelerogram.csv", units="g")
    np.testing.assert_array_equal(g.time, [0.0, 0.01, 0.02, 0.03, 0.04, 0.05])
    np.testing.assert_array_equal(g.values[:, 0], np.array([0.0, 0.1, -0.2, 0.05, 0.0, -0.02]) * G)
    si = read_accelerogram(DATA / "loads_accelerogram.csv", units="m/s2")
    np.testing.assert_array_equal(si.values[:, 0], [0.0, 0.1, -0.2, 0.05, 0.0, -0.02])
    assert g.values.shape == (6, 1)


@pytest.mark.parametrize("name", ["loads_record.AT2", "loads_record_oldformat.AT2"])
def test_peer_at2_both_header_forms(name):
    rec = read_accelerogram(DATA / name)
    np.testing.assert_allclose(rec.time, np.arange(10) * 0.005, rtol=0, atol=1e-18)
    np.testing.assert_array_equal(rec.values[:, 0], AT2_G * G)


def test_floor_forces_csv_npz_mat_agree(tmp_path):
    csv = read_floor_forces(DATA / "loads_floor_forces.csv", units="kN")
    np.testing.assert_array_equal(csv.values, FORCES_KN * 1e3)
    t = np.array([0.0, 0.1, 0.2, 0.3])  # s, as written in the CSV
    np.savez(tmp_path / "f.npz", time=t, force=FORCES_KN)
    scipy.io.savemat(tmp_path / "f.mat", {"time": t, "force": FORCES_KN})  # time saved as (1, 4)
    scipy.io.savemat(tmp_path / "g.mat", {"t_s": t[:, None], "F_kN": FORCES_KN})
    for path, kw in ((tmp_path / "f.npz", {}), (tmp_path / "f.mat", {}),
                     (tmp_path / "g.mat", {"time_variable": "t_s", "force_variable": "F_kN"})):
        rec = read_floor_forces(path, units="kN", **kw)
        np.testing.assert_array_equal(rec.time, csv.time)
        np.testing.assert_array_equal(rec.values, csv.values)
    np.testing.assert_array_equal(read_floor_forces(tmp_path / "f.npz", units="N").values, FORCES_KN)


# -------------------------------------------------------------------------- floor forces on the grid
def test_recorded_forces_on_the_grid():
    load = parse_load({"kind": "recorded_forces", "file": "loads_floor_forces.csv", "units": "kN"}, base_dir=DATA)
    assert isinstance(load, RecordedForces) and load.file == DATA / "loads_floor_forces.csv"
    rec = load.generate(THREE, duration=0.5, dt=0.05, rng=None)
    mean = FORCES_KN.mean(axis=0) * 1e3
    np.testing.assert_array_equal(rec.mean_force, mean)
    # on the grid points of the record: the record minus its mean; between them: the midpoint (linear)
    # rounding of (1 - w) a + w b with w = 0 or 1 computed from times: 1e-15 of the 5 kN scale
    fluct = FORCES_KN * 1e3 - mean
    np.testing.assert_allclose(rec.force[0:7:2], fluct, rtol=0, atol=5e-12)
    np.testing.assert_allclose(rec.force[1:7:2], 0.5 * (fluct[:-1] + fluct[1:]), rtol=0, atol=5e-12)
    np.testing.assert_array_equal(rec.force[7:], 0.0)  # zero after the record's end
    assert rec.force.shape == (11, 3) and "linear interpolation" in rec.info["resampling"]
    with_mean = parse_load({"kind": "recorded_forces", "file": "loads_floor_forces.csv", "units": "kN",
                            "include_mean": True, "scale": 2.0}, base_dir=DATA)
    full = with_mean.generate(THREE, duration=0.3, dt=0.1, rng=None)
    np.testing.assert_array_equal(full.force, 2e3 * FORCES_KN)  # on the grid: copied, scaled
    assert "fluctuating" not in with_mean.describe()


def test_wrong_floor_count_names_the_file():
    load = parse_load({"kind": "recorded_forces", "file": "loads_floor_forces.csv", "units": "kN"}, base_dir=DATA)
    with pytest.raises(ScenarioError, match=r"load\.file .*loads_floor_forces\.csv: expected 4 force columns "
                                            r"\(one per floor of the building\), got 3"):
        load.generate(FOUR, duration=1.0, dt=0.1, rng=None)


def test_relative_paths_resolve_against_base_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # not the data folder: only base_dir can find the file
    load = parse_load({"kind": "accelerogram", "file": "loads_record.AT2"}, base_dir=DATA)
    assert load.file == DATA / "loads_record.AT2"
    with pytest.raises(ScenarioError, match=r"load\.file loads_record\.AT2: no such file"):
        parse_load({"kind": "accelerogram", "file": "loads_record.AT2"})


# ---------------------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "table, match",
    [
        ({"kind": "accelerogram", "file": "loads_bad_time.csv", "units": "g"},
         r"load\.file .*loads_bad_time\.csv: line 5: time 0\.02 s is not after the previous sample's 0\.03 s"),
        ({"kind": "recorded_forces", "file": "loads_bad_nan.csv", "units": "kN"},
         r"load\.file .*loads_bad_nan\.csv: line 3, column 3: expected a finite number, got 'nan'"),
        ({"kind": "recorded_forces", "file": "loads_bad_row.csv", "units": "kN"},
         r"load\.file .*loads_bad_row\.csv: line 3: expected 4 values like line 2, got 3"),
        ({"kind": "accelerogram", "file": "loads_empty.csv", "units": "g"},
         r"load\.file .*loads_empty\.csv: no data rows \(empty file"),
        ({"kind": "recorded_forces", "file": "loads_header_only.csv", "units": "N"},
         r"load\.file .*loads_header_only\.csv: no data rows"),
        ({"kind": "accelerogram", "file": "loads_bad_npts.AT2"},
         r"load\.file .*loads_bad_npts\.AT2: expected NPTS = 12 values, got 10"),
        ({"kind": "accelerogram", "file": "loads_accelerogram.csv"},
         r"load\.units: required for the CSV accelerogram .*loads_accelerogram\.csv"),
        ({"kind": "accelerogram", "file": "loads_accelerogram.csv", "units": "cm/s2"},
         r"load\.units: expected one of 'm/s2', 'm/s\^2', 'g', got 'cm/s2'"),
        ({"kind": "accelerogram", "file": "loads_record.AT2", "units": "m/s2"},
         r"load\.units: a PEER NGA \.AT2 file is in g, got units = 'm/s2'"),
        ({"kind": "recorded_forces", "file": "loads_floor_forces.csv"}, r"load\.units: required \(\"N\" or \"kN\"\)"),
        ({"kind": "recorded_forces", "file": "loads_floor_forces.csv", "units": "kg"},
         r"load\.units: expected one of 'N', 'kN', got 'kg'"),
        ({"kind": "recorded_forces", "units": "N"}, r"load\.file: required"),
        ({"kind": "recorded_forces", "file": "loads_record.AT2", "units": "N"},
         r"load\.file: expected a \.csv, \.txt, \.npz or \.mat file of floor forces"),
        ({"kind": "accelerogram", "file": "loads_accelerogram.csv", "units": "g", "delay": -1.0},
         r"load\.delay: expected a finite number >= 0 s, got -1\.0"),
        ({"kind": "accelerogram", "file": "loads_accelerogram.csv", "unit": "g"},
         r"load\.unit: unknown key \(did you mean 'units'\?\)"),
    ],
)
def test_bad_files_and_keys(table, match):
    with pytest.raises(ScenarioError, match=match):
        parse_load(table, base_dir=DATA)


def test_bad_arrays(tmp_path):
    t = np.array([0.0, 0.1, 0.2, 0.3])  # s, as written in the CSV
    cases = {
        "transposed.mat": ({"time": t, "force": FORCES_KN.T.copy()},
                           r"transposed\.mat: array 'force': expected shape \(4, n_floors\), got \(3, 4\) \(transpose it"),
        "nan.npz": ({"time": t, "force": np.where(FORCES_KN == 5.0, np.nan, FORCES_KN)},
                    r"nan\.npz: array 'force': expected finite values, got nan at index \(1, 2\)"),
        "backwards.npz": ({"time": t[::-1].copy(), "force": FORCES_KN},
                          r"backwards\.npz: array 'time' index 1: time 0\.2 s is not after the previous sample's 0\.3 s"),
        "names.npz": ({"t": t, "force": FORCES_KN}, r"names\.npz: no array 'time' \(time_variable\); the file holds force, t"),
        "empty.npz": ({"time": np.zeros(0), "force": np.zeros((0, 3))}, r"empty\.npz: empty arrays"),
    }
    for name, (arrays, match) in cases.items():
        path = tmp_path / name
        if name.endswith(".mat"):
            scipy.io.savemat(path, arrays)
        else:
            np.savez(path, **arrays)
        with pytest.raises(ScenarioError, match=match):
            read_floor_forces(path, units="N")
    (tmp_path / "blank.npz").write_bytes(b"")
    with pytest.raises(ScenarioError, match=r"blank\.npz: not a readable \.npz file"):
        read_floor_forces(tmp_path / "blank.npz", units="N")
    (tmp_path / "zero.AT2").write_text("")
    with pytest.raises(ScenarioError, match=r"zero\.AT2: empty file \(expected a PEER NGA \.AT2 record\)"):
        read_accelerogram(tmp_path / "zero.AT2")
    (tmp_path / "velocity.AT2").write_text("PEER\nX\nVELOCITY TIME SERIES IN UNITS OF CM/SEC\nNPTS= 2, DT= .01 SEC\n1 2\n")
    with pytest.raises(ScenarioError, match=r"velocity\.AT2: line 3: expected an acceleration time series in units of g"):
        read_accelerogram(tmp_path / "velocity.AT2")
    (tmp_path / "bad.AT2").write_text("PEER\nX\nACCELERATION IN UNITS OF G\nNPTS= 3, DT= .01 SEC\n1 2\n3 x\n")
    with pytest.raises(ScenarioError, match=r"bad\.AT2: line 6: expected numbers \(acceleration in g\), got 'x'"):
        read_accelerogram(tmp_path / "bad.AT2")
