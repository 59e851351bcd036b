"""Damping controllers and sensors as co-simulation components (scenarios.controllers).

The same components on the benchmark FMU: ``tests/acceptance/test_controllers_fmu.py``.
"""

import numpy as np
import pytest
from controllers_testlib import H, Playback

from fmu import Master
from scenarios import ScenarioError
from scenarios.controllers import GroundhookDamping, PassiveDamping, RandomDampingProbe, Sensors, SMPCDamping


def test_groundhook_switches_on_the_sign_of_the_velocities(rng):
    n = 400
    v = rng.normal(size=(n + 1, 2))
    m = Master(step=H)
    m.add(Playback("meas", ["v_76", "v_tmd"], v))
    m.add(GroundhookDamping("ctrl", c_min=1e3, c_max=9e4))
    m.connect("meas.v_76", "ctrl.v_76")
    m.connect("meas.v_tmd", "ctrl.v_tmd")
    rec = m.run(stop_time=n * H, record=["ctrl.c_cmd"], every=H)
    expected = np.where(v[:, 1] * (v[:, 1] - v[:, 0]) >= 0, 9e4, 1e3)
    # the command of t_k uses the measurements of t_k (direct feedthrough): exact
    np.testing.assert_array_equal(rec["ctrl.c_cmd"], expected)


def test_random_probe_holds_levels_within_bounds_and_repeats_under_a_seed():
    def run(seed):
        m = Master(step=H)
        m.add(RandomDampingProbe("probe", c_min=2e4, c_max=8e4, hold=0.5, seed=seed))
        return m.run(stop_time=5.0, record=["probe.c_cmd"], every=H)["probe.c_cmd"]

    c = run(3)
    assert np.all((c >= 2e4) & (c <= 8e4))
    blocks = c[:500].reshape(10, 50)  # 0.5 s at 0.01 s = 50 samples per level
    assert np.all(blocks == blocks[:, :1]) and len(np.unique(blocks[:, 0])) == 10
    np.testing.assert_array_equal(c, run(3))
    assert not np.array_equal(c, run(4))


def test_a_bounds_only_probe_holds_one_of_the_two_bounds():
    m = Master(step=H)
    m.add(RandomDampingProbe("probe", c_min=2e4, c_max=8e4, hold=0.5, seed=3, bounds_only=True))
    c = m.run(stop_time=20.0, record=["probe.c_cmd"], every=H)["probe.c_cmd"]
    assert set(np.unique(c)) == {2e4, 8e4}
    blocks = c[:2000].reshape(40, 50)  # 0.5 s holds at 0.01 s
    assert np.all(blocks == blocks[:, :1])
    # a fair coin per hold: 40 holds give 20 +- 3.2 at each bound; 8..32 is +-3.8 sigma
    assert 8 <= int(np.sum(blocks[:, 0] == 8e4)) <= 32


def test_sensors_delay_and_noise(rng):
    n = 3000
    x = rng.normal(size=(n + 1, 2))
    m = Master(step=H, scheme="jacobi")  # Gauss-Seidel feeds a sensor with a dead time the next instant's values
    m.add(Playback("src", ["a", "b"], x))
    m.add(Sensors("exact", 2, delay=3))
    m.add(Sensors("noisy", 2, noise_std=[0.1, 0.0], seed=1))
    for s in ("exact", "noisy"):
        m.connect("src.a", f"{s}.x[1]")
        m.connect("src.b", f"{s}.x[2]")
    rec = m.run(stop_time=n * H, record=["exact.y", "noisy.y"], every=H)
    np.testing.assert_array_equal(rec["exact.y"][3:], x[:-3])  # three samples late, exactly
    err = rec["noisy.y"] - x
    assert np.all(err[:, 1] == 0.0)
    # 3001 samples: the std estimate has a relative standard error 1 / sqrt(2 n) = 1.3 %; 3 of them = 3.9 %
    assert err[:, 0].std() == pytest.approx(0.1, rel=0.04)


@pytest.mark.parametrize("make, match", [
    (lambda: PassiveDamping("c", -1.0), "c: expected a finite number >= 0"),
    (lambda: GroundhookDamping("g", c_min=5.0, c_max=1.0), "c_max: expected >= c_min = 5 N s/m"),
    (lambda: GroundhookDamping("g", c_min=0.0, c_max=1.0, floor="v", tmd="v"), "floor, tmd: expected two"),
    (lambda: RandomDampingProbe("p", c_min=0.0, c_max=1.0, hold=0.0), "hold: expected a holding time > 0 s"),
    (lambda: Sensors("s", 0), "n: expected an integer >= 1"),
    (lambda: Sensors("s", 2, noise_std=[1.0, -1.0]), "noise_std: expected 2 finite values >= 0"),
    (lambda: Sensors("s", 2, delay=-1), "delay: expected an integer number of samples >= 0"),
    (lambda: SMPCDamping("m", object(), states=("a",), c_nominal=1.0), "controller: expected a masmpc.SMPC"),
])
def test_bad_arguments(make, match):
    with pytest.raises(ScenarioError, match=match):
        make()
