"""A building from a floor table end to end (tests/data/tower20.csv, 20 storeys, along-wind): run with its TMD
on the top floor and on floor 15 through the FMUs; the run's model and TMD are the builders', the criteria
are on its 20 floors, the files say so."""

from __future__ import annotations

import json

import numpy as np
import pytest
from tower20_scenario import builder_tower, tower_scenario

import scenarios as scn
import structures as st
from scenarios.criteria_floors import CriteriaFloors
from scenarios.run import build_building, draw_load


@pytest.fixture(scope="module")
def tower_runs(tmp_path_factory):
    """The tower scenario run with its TMD on the top floor (default) and on floor 15 (one FMU cache: the bare
    building's FMU is exported once)."""
    cache = tmp_path_factory.mktemp("fmu")
    out = {}
    for floor in (20, 15):
        sc = tower_scenario() if floor == 20 else tower_scenario().with_keys({"tmd.floor": 15})
        folder = tmp_path_factory.mktemp(f"tower_{floor}")
        out[floor] = (sc, scn.run_scenario(sc, folder, fmu_cache=cache, figures=floor == 20, rrd=floor == 20), folder)
    return out


@pytest.mark.parametrize("floor", [20, 15])
def test_tower_from_a_floor_table_runs_end_to_end(tower_runs, floor):
    sc, res, folder = tower_runs[floor]
    assert not res.errors and set(res.criteria) == {"passive", "groundhook"}
    ref = builder_tower()
    b = build_building(sc)
    # the model the run exported is the builder's: same frequencies (bit-identical: same builder, same numbers)
    np.testing.assert_array_equal(b.bare_model.frequencies_hz(), ref.frequencies_hz())
    # its TMD is SemiActiveTMD.tuned on the builder's model at that floor, with mass_ratio = 0.02 of the modal mass
    modal = float(ref.modal_masses(1, dof=floor)[0])
    tuned = st.SemiActiveTMD.tuned(ref, mass=0.02 * modal, dof=floor)
    dev = b.model.tmd.device
    assert (dev.mass, dev.stiffness, dev.damping, dev.c_max) == (tuned.mass, tuned.stiffness, tuned.damping,
                                                                   tuned.c_max)
    assert dev.tuning.mass_ratio == pytest.approx(0.02, rel=1e-12)  # mu = (0.02 m_modal) / m_modal, round-off
    assert b.model.tmd.floor_index == floor - 1 and sc.sensor_names[0] == f"x_{floor}"
    # the passive run applied that damping at every step
    np.testing.assert_allclose(res.damping["passive"], tuned.damping, rtol=1e-12)
    # the load had the tower's 20 floors
    assert draw_load(sc, b, 1.0, 0).force.shape[1] == 20
    # the criteria are on its floors: 20-floor tables, the generic floor sets, finite values
    for label, crit in res.criteria.items():
        assert crit.floors == CriteriaFloors.generic(20)
        assert crit.rms_displacement.shape == (20,) and crit.peak_acceleration_uncontrolled.shape == (20,)
        vals = [v for v in crit.criteria.values() if v is not None]
        assert len(vals) == 12 and np.all(np.isfinite(vals)), label
    p = res.criteria["passive"]
    # the passive TMD (2 % of the modal mass, Den Hartog) lowers the RMS displacement of its own floor: the
    # first mode dominates the along-wind response of this tower (measured 0.92 at floor 20 on this seed; the
    # check holds with a wide margin on the deterministic draw of seed 7)
    assert p.rms_displacement[floor - 1] < p.rms_displacement_uncontrolled[floor - 1]
    summary = json.loads((folder / "results.json").read_text())
    assert summary["criteria"]["passive"]["floors"] == list(range(1, 21))
    if floor == 20:
        assert {f.name for f in (folder / "figures").iterdir()} >= {"profiles.png", "time_histories.png"}
        assert (folder / "tower20.rrd").is_file()
        assert "floors 1..20 / uncontrolled floor 20" in (folder / "criteria.txt").read_text()
