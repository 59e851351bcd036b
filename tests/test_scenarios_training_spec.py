"""The ``[training]`` table: the probe or the building in service with a bounded dither, the training wind."""

from __future__ import annotations

import pytest
from scenario_testlib import MINIMAL, PAPER

from scenarios import scenario as scn
from scenarios.errors import ScenarioError
from scenarios.training_stage import training_levels, training_load_kind


class _Plant:
    c_min, c_max, c_nominal = 0.0, 2.0e5, 7.0e4  # N s/m


def _training(extra: str):
    return scn.parse(PAPER.replace("[training]\n", "[training]\n" + extra + "\n")).training


def test_the_probe_spans_the_damping_bounds_and_the_dither_its_fraction_of_the_half_range():
    assert training_levels(_training(""), _Plant()) == (0.0, 2.0e5)
    lo, hi = training_levels(_training('source = "service"\ndither = 0.5'), _Plant())
    assert (lo, hi) == (7.0e4 - 0.5e5, 7.0e4 + 0.5e5)  # c_nominal +- 0.5 x (c_max - c_min) / 2
    # a dither reaching below c_min is clipped to the bounds
    assert training_levels(_training('source = "service"\ndither = 1.0'), _Plant()) == (0.0, 7.0e4 + 1.0e5)


@pytest.mark.parametrize("extra, match", [
    ('source = "services"', r"training\.source.*'probe'.*'service'"),
    ("dither = 1.5", r"training\.dither: expected a fraction of the damping half-range in \[0, 1\], got 1\.5"),
    ("dither = -0.1", r"training\.dither"),
    ("mean_speed = 22.0", r"training\.mean_speed: expected a wind load with a mean speed, got load kind 'white_noise'"),
    ("mean_speed = 0.0", r"training\.mean_speed"),
])
def test_bad_training_keys_name_the_key(extra, match):
    with pytest.raises(ScenarioError, match=match):
        _training(extra)


def test_a_service_training_of_the_predictor_needs_a_dither():
    text = MINIMAL.replace('kind = "passive"', 'kind = "lq"') + '\n[training]\nsource = "service"\ndither = 0.0\n'
    with pytest.raises(ScenarioError, match=r"training\.dither: expected > 0 with source = 'service'"):
        scn.parse(text)
    scn.parse(text.replace("dither = 0.0", "dither = 0.1"))  # the control: a dither is accepted


def test_the_training_wind_replaces_the_loads_mean_speed_only_for_the_training_run():
    sc = scn.parse(MINIMAL + "\n[training]\nmean_speed = 9.0\n")
    assert sc.load.field.mean_speed == 12.0
    assert training_load_kind(sc).field.mean_speed == 9.0
