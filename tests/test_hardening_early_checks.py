"""Validation that can happen before work happens before work (issue 22, item 7): values that failed a run only
after the FMUs were built (exit 1) are refused with the scenario's checks (exit 2, nothing built, no folder).

Physically absurd values (``scenarios.physical_ranges``): a mean wind speed, a PGA, a TMD or floor mass of 1e300
overflowed inside the run; the bounds refuse them and accept every value up to the bound. ``clipped_lqg modes``
above the building's and a ``--fmu-dir`` that is a file failed the run or every case.
"""

from pathlib import Path

import pytest
from cli_testlib import one_error_line
from scenario_testlib import MINIMAL, write_scenario
from sweep_testlib import TINY

from scenarios.cli import main
from scenarios.errors import ScenarioError
from scenarios.physical_ranges import RANGES
from scenarios.scenario import parse

DATA = Path(__file__).parent / "data"

SEISMIC = """
name = "q"
[load]
kind = "clough_penzien"
{amplitude}
[simulation]
duration = 20.0
warmup = 0.0
[[controllers]]
kind = "passive"
"""

ACROSS = """
name = "a"
[load]
kind = "across_wind"
mean_speed = {speed}
[simulation]
duration = 20.0
warmup = 0.0
[[controllers]]
kind = "passive"
"""




def _heavy_tower(tmp_path: Path, mass: str) -> str:
    """The 20-storey test tower with the floor masses ``mass`` (kg), as a floor-table scenario."""
    rows = (DATA / "tower20.csv").read_text().replace(",400000,", f",{mass},")
    (tmp_path / "tower.csv").write_text(rows)
    return MINIMAL.replace('name = "t"', 'name = "t"\n[building]\nkind = "floor_table"\nfile = "tower.csv"\n'
                                         'damping_ratios = [0.02]\n[tmd]\nmass_ratio = 0.02')


@pytest.mark.parametrize("text, needle", [
    (MINIMAL.replace("mean_speed = 12.0", "mean_speed = 1e300"),
     "load.mean_speed: expected a mean wind speed in (0, 150] m/s (faster than any wind measured"),
    (ACROSS.format(speed="[[0.0, 20.0], [100.0, 1e300]]"), "load.mean_speed: expected a mean wind speed in (0, 150]"),
    (SEISMIC.format(amplitude="pga = 1e300"), "load.pga (or pga_g x 9.80665): expected a peak ground acceleration in "
                                              "(0, 100] m/s^2"),
    (SEISMIC.format(amplitude="pga_g = 1e299"), "load.pga_g: expected a peak ground acceleration in (0, 10] g"),
    (MINIMAL + "[tmd]\nmass = 1e300\n", "tmd.mass: expected a TMD mass in (0, 1e+08] kg"),
    # the training run's wind (clipped_lqg trains on a load sample): it overflowed in the wind field, exit 1
    (MINIMAL.replace('kind = "passive"', 'kind = "clipped_lqg"') + "[training]\nmean_speed = 1e300\n",
     "training.mean_speed: expected a mean wind speed in (0, 150] m/s (faster than any wind measured"),
    (MINIMAL.replace("kind = \"passive\"", "kind = \"clipped_lqg\"\nmodes = 100"),
     "controllers.clipped_lqg.modes: expected at most the building's 76 modes (one per floor), got 100"),
])
def test_a_value_that_failed_the_run_late_exits_2_before_anything_is_built(tmp_path, capsys, nothing_built, text,
                                                                           needle):
    out = tmp_path / "out"
    assert main(["run", str(write_scenario(tmp_path, text)), "--out", str(out)]) == 2
    line = one_error_line(capsys, needle)
    assert "1e+300" in line or "1e+299" in line or "got 100" in line  # the value received
    assert not out.exists()
    with pytest.raises(ScenarioError, match=needle.split(":")[0].replace("(", r"\(").replace(")", r"\)")):
        parse(text)  # code users get the same error from the scenario itself


@pytest.mark.parametrize("column, mass, needle", [
    ("floor_mass_kg", "1e300", "(floor 1): expected a floor mass in (0, 1e+08] kg"),
    # a column in tonnes: the bound in its unit and the number the file gives (not 1e+300 kg)
    ("floor_mass_t", "1e297", "(floor 1): expected a floor mass in (0, 100000] t"),
])
def test_an_absurd_floor_mass_exits_2_naming_the_file_column_and_floor(tmp_path, capsys, nothing_built, column,
                                                                        mass, needle):
    text = _heavy_tower(tmp_path, mass)
    csv_file = tmp_path / "tower.csv"
    csv_file.write_text(csv_file.read_text().replace("floor_mass_kg", column))
    out = tmp_path / "out"
    assert main(["run", str(write_scenario(tmp_path, text)), "--out", str(out)]) == 2
    one_error_line(capsys, f"tower.csv: column {column!r}, line", needle, f"got {mass!r}")
    assert not out.exists()


def test_values_up_to_each_bound_are_accepted(tmp_path):
    # the bounds refuse typos only: the largest sensible value passes, the next representable one above fails
    assert RANGES["mean_speed"].high == 150.0 and RANGES["pga"].high == 100.0
    assert parse(MINIMAL.replace("mean_speed = 12.0", "mean_speed = 150.0")).load.field.mean_speed == 150.0
    with pytest.raises(ScenarioError, match="got 150.1"):
        parse(MINIMAL.replace("mean_speed = 12.0", "mean_speed = 150.1"))
    assert parse(SEISMIC.format(amplitude="pga = 100.0")).load.pga == 100.0
    assert parse(SEISMIC.format(amplitude="pga_g = 10.0")).load.pga == 10.0 * 9.80665  # the kind's own product
    with pytest.raises(ScenarioError, match=r"load.pga_g: .* got 10.01"):
        parse(SEISMIC.format(amplitude="pga_g = 10.01"))
    assert parse(MINIMAL + "[tmd]\nmass = 1e8\n").tmd.mass == 1e8
    assert parse(_heavy_tower(tmp_path, "1e8"), path=tmp_path / "s.toml").building.table["floor_mass"][0] == 1e8
    assert parse(MINIMAL.replace('kind = "passive"', 'kind = "clipped_lqg"') + "[training]\nmean_speed = 150.0\n"
                 ).training.mean_speed == 150.0
    assert parse(MINIMAL.replace("kind = \"passive\"", "kind = \"clipped_lqg\"\nmodes = 76")).controllers[0].modes == 76


def test_an_fmu_dir_that_is_a_file_exits_2_before_any_work(tmp_path, capsys, nothing_built):
    a_file = write_scenario(tmp_path, "not a folder", name="fmus")
    out = tmp_path / "out"
    assert main(["sweep", str(write_scenario(tmp_path, TINY)), "--out", str(out), "--fmu-dir", str(a_file),
                 "--no-progress"]) == 2
    one_error_line(capsys, f"fmu_dir (--fmu-dir): expected a folder for the plant FMUs, got the file {a_file}")
    assert not out.exists()
