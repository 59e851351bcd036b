"""DiscretePlant.step refuses non-finite input and wrong shapes by name, and keeps its arithmetic."""

import numpy as np
import pytest

from structures import StructureError


@pytest.fixture(scope="module")
def disc(b76_tmd):
    # 4 modes + TMD keeps the plant small (10 states); the checks do not depend on its size
    return b76_tmd.plant(modes=4).discretize(0.01)


def _args(disc, **bad):
    n, nw = disc.n_states, disc.Gamma_w.shape[1]
    args = {"x": np.full(n, 1e-3), "w": np.full(nw, 1e3), "c": 1e5, "f_a": 0.0, "a_g": 0.0}
    for key, (index, value) in bad.items():
        arr = np.array(args[key], dtype=float)
        if arr.ndim == 0:
            arr = np.asarray(value, dtype=float)
        else:
            arr[index] = value
        args[key] = arr
    return args


@pytest.mark.parametrize(("bad", "match"), [
    ({"x": (5, np.nan)}, r"x must be a finite state, got nan at index 5"),
    ({"x": (0, -np.inf)}, r"x must be a finite state, got -inf at index 0"),
    ({"w": (10, np.inf)}, r"w must be a finite floor force \(N\), got inf at index 10"),
    ({"w": (75, np.nan)}, r"w must be a finite floor force \(N\), got nan at index 75"),
    ({"c": (None, np.inf)}, r"c must be a finite damping command \(N s/m\), got inf$"),
    ({"c": (None, np.nan)}, r"c must be a finite damping command \(N s/m\), got nan$"),
    ({"f_a": (None, np.nan)}, r"f_a must be a finite active force \(N\), got nan$"),
    ({"a_g": (None, -np.inf)}, r"a_g must be a finite ground acceleration \(m/s\^2\), got -inf$"),
], ids=["x-nan", "x-inf", "w-inf", "w-nan", "c-inf", "c-nan", "f_a-nan", "a_g-inf"])
@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # inf * 0 on the way to the error
def test_step_rejects_non_finite_input_like_simulate(disc, bad, match):
    with pytest.raises(StructureError, match=match):
        disc.step(**_args(disc, **bad))


def test_step_rejects_non_finite_input_in_a_batch(disc):
    n = disc.n_states
    x = np.zeros((3, n))
    x[2, 4] = np.nan
    with pytest.raises(StructureError, match=r"x must be a finite state, got nan at index \(2, 4\)"):
        disc.step(x, np.zeros((3, 76)), 1e5)
    with pytest.raises(StructureError, match=r"c must be a finite damping command \(N s/m\), got inf at index 1"):
        disc.step(np.zeros((3, n)), np.zeros((3, 76)), np.array([1e4, np.inf, 1e4]))
    # simulate refuses the same command (step does not clip a non-finite one to c_max either)
    with pytest.raises(StructureError, match="c must be finite, got inf at index 1"):
        disc.simulate(np.zeros((3, 76)), np.array([1e4, np.inf, 1e4]))


@pytest.mark.parametrize(("x", "w", "match"), [
    (np.zeros(9), np.zeros(76), r"x must have shape \(\.\.\., 10\), got \(9,\)"),
    (np.zeros(10), np.zeros(75), r"w must have shape \(\.\.\., 76\), got \(75,\)"),
    (np.zeros((2, 10)), np.zeros((3, 76)), r"leading axes must broadcast, got shapes \(2, 10\), \(3, 76\)"),
    (0.0, np.zeros(76), r"x must have shape \(\.\.\., 10\), got \(\)"),
], ids=["x-length", "w-length", "leading", "scalar-x"])
def test_step_rejects_wrong_shapes(disc, x, w, match):
    with pytest.raises(StructureError, match=match):
        disc.step(x, w, 1e5)


def test_step_overflow_is_not_silent(disc):
    x = np.full(disc.n_states, 1e307)
    with np.errstate(over="ignore", invalid="ignore"), \
            pytest.raises(StructureError, match=r"x: finite inputs gave a non-finite state .*overflow"):
        disc.step(x, np.zeros(76), 1e5)


def test_step_results_unchanged_by_the_checks(disc):
    rng = np.random.default_rng(3)
    x = 1e-3 * rng.standard_normal(disc.n_states)
    w = 1e4 * rng.standard_normal(76)
    plant = disc.plant
    ref = disc._advance(x, w, np.clip(np.asarray(7e4), plant.c_min, plant.c_max), np.asarray(12.0),
                        np.asarray(0.3))
    # a command as float, numpy scalar or 0-d array: the same arithmetic, to the bit
    for c in (7e4, np.float64(7e4), np.asarray(7e4), 70000):
        np.testing.assert_array_equal(disc.step(x, w, c, 12.0, 0.3), ref)
    # a finite command outside the bounds is still clipped
    np.testing.assert_array_equal(disc.step(x, w, 1e12), disc.step(x, w, plant.c_max))
    np.testing.assert_array_equal(disc.step(x, w, -5.0), disc.step(x, w, plant.c_min))
