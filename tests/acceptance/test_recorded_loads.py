"""Recorded loads through the FMU + master run: a ground accelerogram file (the hand-written CSV of
``tests/data``) and a floor-force record on the 76 floors, each played into the benchmark's plant FMU."""

from pathlib import Path

import numpy as np

from scenarios import scenario as scn
from scenarios.run import run_scenario

DATA = Path(__file__).resolve().parent.parent / "data"


def _scenario(tmp_path: Path, load: str) -> scn.Scenario:
    text = f"""
name = "recorded"
[load]
{load}
[simulation]
duration = 3.0
skip = 0.0
warmup = 0.0
[[controllers]]
kind = "passive"
"""
    path = tmp_path / "s.toml"
    path.write_text(text)
    return scn.load(path)


def test_an_accelerogram_file_shakes_the_building_from_rest(tmp_path, fmu_cache):
    sc = _scenario(tmp_path, f'kind = "accelerogram"\nfile = "{DATA / "loads_accelerogram.csv"}"\nunits = "g"')
    assert sc.load.seismic
    res = run_scenario(sc, tmp_path / "out", figures=False, rrd=False, fmu_cache=fmu_cache)
    assert not res.errors and set(res.criteria) == {"passive"} and "passive" in res.seismic
    x = res.responses["uncontrolled"].displacement
    assert x.shape == (301, 76) and np.all(x[0] == 0.0)  # from rest
    # the 0.05 s pulse (peak 0.2 g) moved every floor, and the run stayed finite after it (padded with zeros)
    assert np.all(np.max(np.abs(x), axis=0) > 0.0) and np.all(np.isfinite(x))


def test_a_floor_force_record_drives_every_floor(tmp_path, fmu_cache):
    t = np.arange(0.0, 2.0001, 0.01)
    forces = 1e5 * np.sin(2 * np.pi * 0.16 * t)[:, None] * np.linspace(0.1, 1.0, 76)  # N, growing up the height
    np.savez(tmp_path / "forces.npz", time=t, force=forces)
    sc = _scenario(tmp_path, f'kind = "recorded_forces"\nfile = "{tmp_path / "forces.npz"}"\nunits = "N"\n'
                             'include_mean = true')
    res = run_scenario(sc, tmp_path / "out", figures=False, rrd=False, fmu_cache=fmu_cache)
    assert not res.errors and set(res.criteria) == {"passive"}
    x = res.responses["uncontrolled"].displacement
    assert x.shape == (301, 76) and np.all(np.isfinite(x))
    assert np.max(np.abs(x[:, 75])) > np.max(np.abs(x[:, 0])) > 0.0  # the roof moves most
