"""Building files refused with a ScenarioError naming the file, the variable or column and the value (issue
22): empty matrices, text elevations, complex matrices, a damping matrix that feeds energy in, more floors
than ``building.max_floors`` (read from the file's headers before anything is unpacked), ``3_5`` in a floor
table; and fuzz tests of mutated ``.npz`` / ``.mat`` files and floor tables (a building kind or a
ScenarioError, nothing else)."""

import re
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from parsers_fuzz_testlib import mutated, read_or_refuse

from scenarios.buildings import FloorTable, Matrices, parse_building
from scenarios.errors import ScenarioError

TOWER20 = (Path(__file__).parent / "data" / "tower20.csv").read_text()
N = 3
M3 = np.diag([2.0e5, 2.0e5, 1.5e5])  # kg
K3 = 1e8 * np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])  # N/m
C3 = 1e-3 * K3 + 0.05 * M3  # Rayleigh: positive definite, N s/m
Z3 = [4.0, 7.5, 11.0]  # m


def _npz(tmp_path, name="b.npz", compressed=False, **arrays):
    path = tmp_path / name
    (np.savez_compressed if compressed else np.savez)(path, **arrays)
    return path


def _parse(path, **extra):
    table = {"kind": "matrices", "file": str(path), "units": "SI", "elevations": "z", **extra}
    return parse_building(table)


def test_the_valid_file_of_these_tests_is_accepted(tmp_path):
    kind = _parse(_npz(tmp_path, M=M3, K=K3, C=C3, z=np.array(Z3)))
    assert isinstance(kind, Matrices) and kind.n_floors == N
    np.testing.assert_array_equal(kind.data["C"], C3)  # read as written, no unit factor in SI


@pytest.mark.parametrize(("arrays", "match"), [
    ({"M": np.zeros((0, 0)), "K": np.zeros((0, 0)), "C": np.zeros((0, 0)), "z": np.zeros(0)},
     r"variable 'M' \(building.mass_matrix\): expected at least 1 floor, got 0"),
    ({"z": np.array(["4", "7.5", "11"])}, r"array 'z' \(building.elevations\): expected numbers, got <U3 values"),
    ({"C": -C3}, r"variable 'C' \(building.damping_matrix\) is not positive semidefinite: smallest eigenvalue "
                 r"-\d"),
    ({"C": C3 - 2.0 * np.eye(N) * C3[0, 0]}, r"is not positive semidefinite"),  # indefinite
    ({"M": M3 + 0j}, r"array 'M' \(building.mass_matrix\): expected real numbers, got complex128 \(largest "
                     r"imaginary part 0\)"),
    ({"C": C3 + 1j * C3}, r"array 'C' \(building.damping_matrix\): expected real numbers, got complex128 "
                          r"\(largest imaginary part \d+\)"),
    ({"K": (K3 > 0)}, r"array 'K' \(building.stiffness_matrix\): expected numbers, got bool"),
    ({"M": np.array([[b"1"] * N] * N)}, r"array 'M' \(building.mass_matrix\): expected numbers, got \|S1"),
    ({"M": np.ones((1, 10**6))}, r"variable 'M' \(building.mass_matrix\): expected a square matrix, got shape "
                                 r"\(1, 1000000\)"),
])
def test_bad_matrices_files_are_refused_naming_file_variable_and_value(tmp_path, arrays, match):
    path = _npz(tmp_path, **{"M": M3, "K": K3, "C": C3, "z": np.array(Z3), **arrays})
    with pytest.raises(ScenarioError, match=rf"building.file {path}: .*{match}"):
        _parse(path)


def test_complex_matrices_in_a_mat_file_are_refused(tmp_path):
    scipy.io.savemat(tmp_path / "b.mat", {"M": M3, "K": K3 * (1 + 1e-3j), "C": C3, "z": Z3})
    with pytest.raises(ScenarioError, match=r"array 'K' .*expected real numbers, got complex128"):
        _parse(tmp_path / "b.mat")


def test_a_small_file_of_many_floors_is_refused_before_it_is_unpacked(tmp_path):
    n = 2500  # zeros: refused by the shape in the header, before any value is read
    path = _npz(tmp_path, compressed=True, M=np.zeros((n, n)), K=np.zeros((n, n)), z=np.arange(1.0, n + 1))
    assert path.stat().st_size < 300_000  # 100 MB of float64 once unpacked
    with pytest.raises(ScenarioError, match=r"variable 'M' \(building.mass_matrix\): 2500 floors, expected at most "
                                            r"building.max_floors = 500 .*raise building.max_floors if you mean it"):
        _parse(path)


def test_max_floors_bounds_both_file_kinds_and_raises_the_bound(tmp_path):
    path = _npz(tmp_path, M=M3, K=K3, C=C3, z=np.array(Z3))
    with pytest.raises(ScenarioError, match="3 floors, expected at most building.max_floors = 2"):
        _parse(path, max_floors=2)
    assert _parse(path, max_floors=3).n_floors == 3
    table = tmp_path / "t.csv"
    table.write_text(TOWER20)
    with pytest.raises(ScenarioError, match=rf"{table}: 20 floors, expected at most building.max_floors = 19"):
        parse_building({"kind": "floor_table", "file": str(table), "damping_ratios": [0.02], "max_floors": 19})
    with pytest.raises(ScenarioError, match="building.max_floors: expected a finite number >= 1"):
        parse_building({"kind": "floor_table", "file": str(table), "damping_ratios": [0.02], "max_floors": 0})


@pytest.mark.parametrize("value", ["3_5", "1 000", "\u0661\u0662"])  # float() reads 35, ValueError, 12
def test_floor_table_values_python_reads_but_a_table_does_not_mean_are_refused(tmp_path, value):
    text = TOWER20.splitlines()
    first = next(i for i, line in enumerate(text) if line[:1].isdigit())  # floor 1, after comments and header
    fields = text[first].split(",")
    fields[1] = value  # the storey height
    text[first] = ",".join(fields)
    path = tmp_path / "t.csv"
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(ScenarioError, match=rf"line {first + 1} \(floor 1\): expected a number, got {re.escape(repr(value))}"):
        parse_building({"kind": "floor_table", "file": str(path), "damping_ratios": [0.02]})


# --------------------------------------------------------------------------- fuzz
_VALID = {"M": M3, "K": K3, "C": C3, "z": np.array(Z3)}


def _bad_array(rng):
    """A replacement array: another shape, dtype or content (what a damaged or mistaken file holds)."""
    pick = int(rng.integers(12))
    base = [M3, K3, C3][int(rng.integers(3))]
    return [np.zeros((0, 0)), np.zeros(0), np.array(5.0), base + 1j * rng.normal(size=base.shape) * base.max(),
            np.array([["a"] * N] * N), base > 0, base * np.nan, -base, base[:2], base.T + rng.normal(size=base.shape),
            np.full((N, N), np.inf), np.ones((N, N, 2))][pick]


def _fuzz_arrays(tmp_path, seed: int, n: int) -> dict[str, int]:
    counts = {"building": 0, "error": 0}
    for i in range(n):
        rng = np.random.default_rng([seed, i])
        arrays = dict(_VALID)
        for _ in range(1 + int(rng.integers(2))):
            name = list(arrays)[int(rng.integers(len(arrays)))] if arrays else "M"
            op = int(rng.integers(6))
            if op == 0:
                arrays.pop(name, None)
            elif op == 1:
                arrays[name] = _bad_array(rng)
            elif op == 2:  # one entry changed: asymmetric, negative, huge, zero
                a = np.array(arrays.get(name, M3))
                if a.dtype.kind in "fc" and a.size:
                    a.reshape(-1)[int(rng.integers(a.size))] = float(rng.choice([-1e300, -1.0, 0.0, 1e300, 1e-300]))
                arrays[name] = a
            elif op == 3:
                arrays[f"{name}x"] = arrays.pop(name, M3)  # renamed
            elif op == 4:  # harmless: another array beside them, or a positive scale
                arrays["notes"] = rng.normal(size=int(rng.integers(1, 5)))
            elif name in arrays and np.asarray(arrays[name]).dtype.kind in "fc":
                arrays[name] = arrays[name] * float(rng.uniform(0.5, 2.0))
        suffix = ".mat" if i % 3 == 0 else ".npz"
        path = tmp_path / f"case{suffix}"
        if suffix == ".mat":
            scipy.io.savemat(path, arrays)
        else:
            np.savez(path, **arrays)
        if i % 5 == 4:  # and some byte damage on top
            path.write_bytes(mutated(path.read_bytes(), seed, i)[: 10**6])
        kind = read_or_refuse(lambda path=path: _parse(path), ScenarioError, (seed, i),
                              f"arrays: { {k: (np.asarray(v).shape, np.asarray(v).dtype) for k, v in arrays.items()} }")
        if kind is None:
            counts["error"] += 1
            continue
        assert kind.n_floors >= 1 and np.all(np.linalg.eigvalsh(kind.data["M"]) > 0)
        counts["building"] += 1
    return counts


def _fuzz_tables(tmp_path, seed: int, n: int) -> dict[str, int]:
    base = TOWER20.encode()
    counts = {"building": 0, "error": 0}
    for i in range(n):
        data = mutated(base, seed, i)
        path = tmp_path / "t.csv"
        path.write_bytes(data)
        kind = read_or_refuse(lambda path=path: parse_building({"kind": "floor_table", "file": str(path), "damping_ratios": [0.02]}),
                              ScenarioError, (seed, i), data.decode("utf-8", "replace"))
        if kind is None:
            counts["error"] += 1
            continue
        assert isinstance(kind, FloorTable) and np.all(np.diff(kind.floor_elevations) > 0)
        counts["building"] += 1
    return counts


def test_fuzzed_matrices_files_give_a_building_or_a_scenario_error(tmp_path):
    counts = _fuzz_arrays(tmp_path, seed=22, n=60)
    # both outcomes must occur (at this seed about 1 in 6 mutated files still loads: a dropped or renamed C
    # with no damping given fails, a changed diagonal entry of C may keep it semidefinite)
    assert counts["building"] >= 3 and counts["error"] >= 30, counts


def test_fuzzed_floor_tables_give_a_building_or_a_scenario_error(tmp_path):
    counts = _fuzz_tables(tmp_path, seed=22, n=120)
    assert counts["building"] >= 4 and counts["error"] >= 40, counts  # both outcomes (8-25 tables over seeds 0-19: half the least)


def test_storey_heights_that_overflow_the_elevation_are_refused(tmp_path):
    """Every storey 1e308 m: each height is a finite number, their sum is not (inf - inf is NaN, which a check
    of the elevations' differences alone let through)."""
    text = TOWER20.splitlines()
    for i, line in enumerate(text):
        if line[:1].isdigit():
            fields = line.split(",")
            fields[1] = "1e308"
            text[i] = ",".join(fields)
    path = tmp_path / "t.csv"
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(ScenarioError, match=r"the storey heights add up to inf m, beyond a float"):
        parse_building({"kind": "floor_table", "file": str(path), "damping_ratios": [0.02]})


def test_an_npz_of_an_unsupported_compression_is_named_as_an_npz(tmp_path):
    """zipfile raises NotImplementedError for a compression method it lacks (deflate64, method 9): the message
    says the .npz is unreadable, not that it is a MATLAB v7.3 file."""
    import struct

    path = _npz(tmp_path, M=M3, K=K3, C=C3, z=np.array(Z3))
    data = bytearray(path.read_bytes())
    for sig, offset in ((b"PK\x03\x04", 8), (b"PK\x01\x02", 10)):  # local headers and central directory entries
        at = data.find(sig)
        while at >= 0:
            struct.pack_into("<H", data, at + offset, 9)
            at = data.find(sig, at + 4)
    path.write_bytes(bytes(data))
    with pytest.raises(ScenarioError, match=r"not a readable \.npz file \(NotImplementedError"):
        _parse(path)
