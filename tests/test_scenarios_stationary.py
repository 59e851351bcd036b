"""The stationary warm-up of the main job (scenarios.run.warmup_time).

That the building's response has its stationary statistics after it (random-vibration theory over 128
records) is checked in ``tests/acceptance/test_stationary_statistics.py``.
"""

from __future__ import annotations

import numpy as np

import structures as st
from scenarios.run import Building, warmup_time
from scenarios.scenario import load as load_scenario


def test_warmup_is_three_first_mode_decay_times():
    sc = load_scenario("benchmark76-whitenoise")
    bare = st.benchmark76.building()
    b = Building(bare_model=bare, model=None, plant=None, bare_plant=None, geometry=None, tmd_floor=76)
    f1, z1 = bare.frequencies_hz(1)[0], bare.damping_ratios(1)[0]
    assert warmup_time(sc, b) == np.ceil(3 / (z1 * 2 * np.pi * f1)) == 299.0
    assert warmup_time(load_scenario("benchmark76-seismic"), b) == 0.0  # an earthquake starts from rest
