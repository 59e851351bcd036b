"""Recorded loads refused before any work (issue 22): an AT2 whose step makes the resampling unbounded
(``DT= 1e-9``) or overflow (``DT= 1e-300``), an accelerogram that starts before 0, lies after the run or is
all zero with a target PGA, recorded forces with another column count than the floors or complex values,
``3_5`` in a CSV record: each a ScenarioError when the scenario is made, and ``masmpc run`` exits 2 before
anything is built. Fuzz tests of mutated AT2 and CSV records (a record or a ScenarioError, nothing else)."""

from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from parsers_fuzz_testlib import mutated, read_or_refuse

from scenarios import scenario as scn
from scenarios.cli import main
from scenarios.errors import ScenarioError
from scenarios.loads.base import parse_load
from scenarios.loads.records import read_accelerogram, read_floor_forces

DATA = Path(__file__).parent / "data"
AT2 = (DATA / "loads_record.AT2").read_text()  # NPTS= 10, DT= .0050 SEC
SEISMIC = resources.files("scenarios").joinpath("data", "benchmark76-seismic.toml").read_text()


def _scenario(tmp_path, load: str, *, record: str | None = None, name: str = "rec.AT2") -> Path:
    """The shipped seismic scenario with ``load`` as its [load] table (and ``record`` as the file ``name``)."""
    if record is not None:
        (tmp_path / name).write_text(record)
    head, rest = SEISMIC.split("[load]", 1)
    text = head + "[load]\n" + load + "\n[simulation]" + rest.split("[simulation]", 1)[1]
    path = tmp_path / "s.toml"
    path.write_text(text.replace("duration = 60.0", "duration = 20.0").replace('warmup = "auto"', "warmup = 0.0"))
    return path


def _refused(tmp_path, capsys, path, needle: str) -> None:
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert not out.exists()  # refused before the output folder was made


@pytest.mark.parametrize(("dt", "needle"), [
    ("1e-9", "at 1e-09 s to the step 0.01 s processes 4e+08 samples per channel, expected at most 2000000 "
             "(load.max_samples"),
    ("1e-300", "processes 4e+299 samples per channel, expected at most 2000000"),
])
def test_an_at2_step_far_finer_than_the_scenarios_is_refused_before_work(tmp_path, capsys, nothing_built, dt,
                                                                          needle):
    path = _scenario(tmp_path, 'kind = "accelerogram"\nfile = "rec.AT2"',
                     record=AT2.replace("DT=   .0050 SEC", f"DT= {dt} SEC"))
    with pytest.raises(ScenarioError, match=needle.replace("(", r"\(").replace("+", r"\+")):
        scn.read(path)
    _refused(tmp_path, capsys, path, needle)


def test_max_samples_raises_the_bound(tmp_path):
    (tmp_path / "rec.AT2").write_text(AT2.replace("DT=   .0050 SEC", "DT= 1e-5 SEC"))
    table = {"kind": "accelerogram", "file": str(tmp_path / "rec.AT2")}
    with pytest.raises(ScenarioError, match="expected at most 1000 "):  # 1e-5 s to 0.01 s: ~2e4 samples
        parse_load({**table, "max_samples": 1000}).check_grid(dt=0.01, duration=1.0)
    parse_load({**table, "max_samples": 10**5}).check_grid(dt=0.01, duration=1.0)  # within the raised bound
    with pytest.raises(ScenarioError, match=r"NPTS: 10 samples, expected at most 9 "):
        parse_load({**table, "max_samples": 9})


@pytest.mark.parametrize(("load", "record", "needle"), [
    ('kind = "accelerogram"\nfile = "rec.csv"\nunits = "g"', "-0.5, 0.1\n0.0, 0.2\n0.5, -0.1\n",
     "the record starts at -0.5 s after the delay of 0 s; expected >= 0"),
    ('kind = "accelerogram"\nfile = "rec.AT2"\ndelay = 30.0', AT2,
     "starts (its first nonzero sample) at 30 s, after the run's end at 20 s"),
    ('kind = "accelerogram"\nfile = "rec.AT2"\npga_g = 0.3', "\n".join(AT2.splitlines()[:4] + ["0.0 " * 10]),
     "load.pga: cannot scale: "),
])
def test_an_accelerogram_outside_the_run_is_refused_before_work(tmp_path, capsys, nothing_built, load, record,
                                                                needle):
    name = "rec.csv" if "rec.csv" in load else "rec.AT2"
    path = _scenario(tmp_path, load, record=record, name=name)
    _refused(tmp_path, capsys, path, needle)


def test_recorded_forces_with_another_column_count_are_refused_before_work(tmp_path, capsys, nothing_built):
    path = _scenario(tmp_path, 'kind = "recorded_forces"\nfile = "f.csv"\nunits = "kN"',
                     record=(DATA / "loads_floor_forces.csv").read_text(), name="f.csv")
    _refused(tmp_path, capsys, path, "expected 76 force columns (one per floor of the building), got 3")


def test_complex_forces_are_refused(tmp_path):
    np.savez(tmp_path / "f.npz", time=np.arange(4) * 0.1, force=np.ones((4, 3)) * (1 + 2j))
    with pytest.raises(ScenarioError, match=r"f\.npz: array 'force' \(force_variable\): expected real numbers, got "
                                            r"complex128 \(largest imaginary part 2\)"):
        read_floor_forces(tmp_path / "f.npz", units="kN")


def test_a_small_npz_of_many_samples_is_refused_before_it_is_unpacked(tmp_path):
    n = 3_000_000  # zeros: refused by the shape in its header, before the values are read
    np.savez_compressed(tmp_path / "f.npz", time=np.zeros(n), force=np.zeros((n, 1)))
    assert (tmp_path / "f.npz").stat().st_size < 200_000
    with pytest.raises(ScenarioError, match=r"array 'time' of shape \(3000000,\): 3000000 samples, expected at "
                                            "most 2000000"):
        read_floor_forces(tmp_path / "f.npz", units="kN")


@pytest.mark.parametrize("value", ["3_5", "\u0661\u0662"])  # float() reads 35 and 12
def test_csv_and_at2_values_python_reads_but_a_record_does_not_mean_are_refused(tmp_path, value):
    (tmp_path / "a.csv").write_text(f"t, a\n0.0, 0.1\n0.01, {value}\n")
    with pytest.raises(ScenarioError, match=rf"a\.csv: line 3: expected numbers, got '{value}'"):
        read_accelerogram(tmp_path / "a.csv", units="g")
    (tmp_path / "a.AT2").write_text(AT2.replace(".2000E-01", value))
    with pytest.raises(ScenarioError, match=rf"a\.AT2: line 5: expected numbers \(acceleration in g\), got "
                                            rf"'{value}'"):
        read_accelerogram(tmp_path / "a.AT2")


# --------------------------------------------------------------------------- fuzz
def _fuzz(tmp_path, base: bytes, name: str, read, seed: int, n: int) -> dict[str, int]:
    counts = {"record": 0, "error": 0}
    path = tmp_path / name
    for i in range(n):
        data = mutated(base, seed, i)
        path.write_bytes(data)
        def record():
            load = parse_load({**read, "file": str(path)})
            load.check_grid(dt=0.01, duration=1.0)
            return load.generate(load_geometry(), duration=1.0, dt=0.01, rng=None)

        rec = read_or_refuse(record, ScenarioError, (seed, i), data.decode("utf-8", "replace"))
        if rec is None:
            counts["error"] += 1
            continue
        values = rec.ground_acceleration if rec.ground_acceleration is not None else rec.force
        assert np.all(np.isfinite(values)), f"case ({seed}, {i})"  # no silent NaN on the grid
        counts["record"] += 1
    return counts


def load_geometry():
    from scenarios.loads.base import BuildingGeometry

    return BuildingGeometry(elevations=np.array([4.0, 7.0, 10.0]), storey_heights=np.array([4.0, 3.0, 3.0]))


FORMATS = {
    "at2": (AT2.encode(), "r.AT2", {"kind": "accelerogram"}),
    "csv": ((DATA / "loads_accelerogram.csv").read_bytes(), "r.csv", {"kind": "accelerogram", "units": "g"}),
    "forces": ((DATA / "loads_floor_forces.csv").read_bytes(), "f.csv", {"kind": "recorded_forces", "units": "kN"}),
}


@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_fuzzed_records_give_a_record_or_a_scenario_error(tmp_path, fmt):
    base, name, read = FORMATS[fmt]
    counts = _fuzz(tmp_path, base, name, read, seed=22, n=100)
    assert counts["record"] >= 5 and counts["error"] >= 30, counts  # both outcomes (measured at this seed)


@pytest.mark.parametrize("npts", ["\u0661\u0660", "1_0"])  # Arabic-Indic "10"; Python's digit separator
def test_an_at2_npts_that_only_python_reads_is_refused(tmp_path, npts):
    """NPTS is ASCII digits: ``int`` (and ``\\d`` in a str pattern) also read Unicode digits and "1_0" as 10."""
    head = next(line for line in AT2.splitlines() if "NPTS" in line)
    old = head[head.index("NPTS"):].split(",")[0]  # "NPTS=   10" as the file writes it
    (tmp_path / "a.AT2").write_text(AT2.replace(old, f"NPTS= {npts}"))
    with pytest.raises(ScenarioError, match=r"a\.AT2: line 4: expected"):
        read_accelerogram(tmp_path / "a.AT2")


def test_forces_beyond_any_load_are_refused_where_they_are_read(tmp_path):
    """1e200 kN is a finite float, but its square (the record's RMS, the resampling filter's sums) is not: refused
    when read, naming the value and its sample, below 1e300 as well as at an overflow."""
    np.savez(tmp_path / "f.npz", time=np.arange(4) * 0.1, force=np.array([[1.0], [1e200], [1.0], [1.0]]))
    with pytest.raises(ScenarioError, match=r"f\.npz: value 1e\+200 kN at sample 2 is beyond 1e\+100 in SI units"):
        read_floor_forces(tmp_path / "f.npz", units="kN")
