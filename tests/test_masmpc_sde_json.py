"""IdentifiedSDE's sde.json: an exact round trip, and a tampered or unreadable file refused by key."""

import copy
import json
import math

import numpy as np
import pytest
from masmpc_testlib import oscillator_sde as _sde

from masmpc import IdentificationError, IdentifiedSDE, Library

SDE = _sde(noise_std=np.array([0.0, 1e-3]), rhat_max=np.array([1.01, np.nan, 1.2, 1.0, 1.05]),
           sigma2=np.array([1e-3, 2e-3, 3e-3, 4e-3, 5e-3]), timings={"library": 0.1, "sampling": 1.5})
X_PROBE = np.random.default_rng(0).standard_normal((6, 2))
U_PROBE = np.random.default_rng(1).standard_normal((6, 1))


def test_sde_json_round_trip_is_exact(tmp_path):
    path = tmp_path / "sde.json"
    SDE.save(path)
    back = IdentifiedSDE.load(path)
    # the same file again, byte for byte (NaN of rhat_max included), and the same arithmetic to the bit
    assert json.dumps(back.to_dict(), indent=1) == path.read_text()
    np.testing.assert_array_equal(back.drift(X_PROBE, U_PROBE), SDE.drift(X_PROBE, U_PROBE))
    np.testing.assert_array_equal(back.diffusion(X_PROBE, U_PROBE), SDE.diffusion(X_PROBE, U_PROBE))
    assert back.constant_diffusion and str(back) == str(SDE)


def _set(path, value):
    """A mutation: set the item at ``path`` (keys and indices) of the dict to ``value`` (``DELETE`` removes)."""

    def mutate(d):
        *head, last = path
        for k in head:
            d = d[k]
        if value is DELETE:
            del d[last]
        else:
            d[last] = value

    mutate.__name__ = "-".join(str(k) for k in path) + ("-deleted" if value is DELETE else f"={value!r}")
    return mutate


DELETE = object()
K = SDE.library.n_terms
CONST = SDE.library.names.index("1")
TAMPERED = [
    (_set(("drift_coef", 0, 1), math.nan), r"drift_coef: expected finite values, got nan at index \(0, 1\)"),
    (_set(("diffusion_coef", 2, 3), math.inf), r"diffusion_coef: expected finite values, got inf at index \(2, 3\)"),
    (_set(("drift_std", 1, 0), -0.5), r"drift_std: expected finite values >= 0, got -0\.5 at index \(1, 0\)"),
    (_set(("diffusion_pip", 0, 0), 1.5), r"diffusion_pip: expected values in \[0, 1\], got 1\.5"),
    # noise_std = [0, 1e-3] and dt = 1e-3: the estimate of Gamma11 is >= 0, that of Gamma22 >= -2e-3
    (_set(("diffusion_coef", 0, CONST), -1e-12), r"diffusion_coef: expected the constant variance rate Gamma11 >= "
                                                 r"-2 noise_std\^2 / \(lag dt\) = 0 \(0 without measurement noise\), "
                                                 r"got -1e-12 \(pair \(0, 0\)\)"),
    (_set(("diffusion_coef", 2, CONST), -0.04), r"Gamma22 >= -2 noise_std\^2 / \(lag dt\) = -0\.002 .*got -0\.04"),
    (_set(("dt",), -0.01), r"dt: expected a finite number > 0 \(the sampling interval\), got -0\.01"),
    (_set(("dt",), 0), r"dt: expected a finite number > 0"),
    (_set(("dt",), math.nan), r"dt: expected a finite number > 0"),
    (_set(("dt",), "0.001"), r"dt: expected a number, got '0\.001'"),
    (_set(("dt",), True), r"dt: expected a number, got True"),
    (_set(("lag",), 1.5), r"lag: expected an integer, got 1\.5"),
    (_set(("lag",), 0), r"lag: expected an integer >= 1, got 0"),
    (_set(("noise_std", 1), -1e-3), r"noise_std: expected finite values >= 0, got -0\.001 at index 1"),
    (_set(("rhat_max",), [1.0, 1.0]), r"rhat_max: expected a list of 5"),
    (_set(("sigma2", 0), math.inf), r"sigma2: expected finite values >= 0, got inf at index 0"),
    (_set(("drift_coef",), [[0.0] * K]), rf"drift_coef: expected a list of 2 \(the array has shape \(2, {K}\)\), "
                                         r"got a list of 1"),
    (_set(("drift_coef", 1), [0.0]), rf"drift_coef\[1\]: expected a list of {K}"),
    (_set(("drift_coef", 0, 2), "1.0"), r"drift_coef\[0\]\[2\]: expected a number, got '1\.0'"),
    (_set(("drift_coef", 0, 2), None), r"drift_coef\[0\]\[2\]: expected a number, got None"),
    (_set(("drift_pip", 0, 2), True), r"drift_pip\[0\]\[2\]: expected a number, got True"),
    (_set(("diffusion_std",), {"a": 1}), r"diffusion_std: expected a list of 3 .*got an object"),
    (_set(("dt",), DELETE), r"dt: missing key \(expected all of format, version"),
    (_set(("library", "terms"), DELETE), r"library\.terms: missing key"),
    (_set(("library", "terms", 2, "u_pow"), DELETE), r"library\.terms\[2\]\.u_pow: missing key"),
    (_set(("extra",), 1), r"extra: expected only the keys format, .*got unknown extra"),
    (_set(("version",), 2), r"version: expected 1, got 2"),
    (_set(("format",), "other"), r"format: expected 'masmpc\.IdentifiedSDE', got 'other'"),
    (_set(("library",), []), r"library: expected an object \(Library\.to_dict\), got \[\]"),
    (_set(("library", "n_states"), "2"), r"library\.n_states: expected an integer >= 1, got '2'"),
    (_set(("library", "n_controls"), 2), r"library\.terms\[0\]\.u_pow: expected a list of 2 integers >= 0"),
    (_set(("library", "normalize"), 1), r"library\.normalize: expected true or false, got 1"),
    (_set(("library", "families"), ["nope"]), r"library\.families: unknown term family 'nope'"),
    (_set(("library", "terms"), []), r"library\.terms: expected a non-empty list of terms"),
    (_set(("library", "terms", 1, "abs_pow"), [1]), r"library\.terms\[1\]\.abs_pow: expected a list of 2 integers"),
    (_set(("library", "terms", 1, "abs_pow"), [-1, 0]), r"library\.terms\[1\]\.abs_pow: .*got \[-1, 0\]"),
    (_set(("library", "terms", 1, "sgn_pow"), [2, 0]), r"library\.terms\[1\]\.sgn_pow: expected a list of 2 0 or 1"),
    (_set(("library", "terms", 1, "name"), 7), r"library\.terms\[1\]\.name: expected a str, got 7"),
    (_set(("library", "terms", 1), "x1"), r"library\.terms\[1\]: expected an object \(Term\.to_dict\)"),
    (_set(("pairs",), [[0, 0], [0, 1], [0, 1]]), r"pairs: expected distinct pairs"),
    (_set(("pairs",), [[0, 0], [1, 0], [1, 1]]), r"pairs: expected \(i, j\) with 0 <= i <= j < 2, got \(1, 0\)"),
    (_set(("pairs",), [[0, 0], [0, 0.5], [1, 1]]), r"pairs\[1\]: expected an integer >= 0, got 0\.5"),
    (_set(("pairs",), [[0, 0], [0, 1]]), r"diffusion_coef: expected a list of 2"),
    (_set(("dropped_terms",), [1]), r"dropped_terms: expected a list of term names \(str\), got \[1\]"),
    (_set(("timings",), {"library": "fast"}), r"timings: expected an object of seconds \(numbers\)"),
]


@pytest.mark.parametrize(("mutate", "match"), TAMPERED, ids=[m.__name__ for m, _ in TAMPERED])
def test_tampered_sde_json_is_refused_by_key(tmp_path, mutate, match):
    d = copy.deepcopy(SDE.to_dict())
    mutate(d)
    path = tmp_path / "sde.json"
    path.write_text(json.dumps(d))  # json writes NaN / Infinity as Python reads them back
    with pytest.raises(IdentificationError, match=match):
        IdentifiedSDE.load(path)


@pytest.mark.parametrize(("content", "match"), [
    (b"\xff\xfe not utf-8", r"path: expected a UTF-8 JSON file"),
    (b'{"format": ', r"path: expected a UTF-8 JSON file"),
    (b"[1, 2]", r"sde: expected a JSON object written by IdentifiedSDE\.save, got a list"),
], ids=["bytes", "truncated", "list"])
def test_unreadable_sde_json_is_refused(tmp_path, content, match):
    path = tmp_path / "sde.json"
    path.write_bytes(content)
    with pytest.raises(IdentificationError, match=match):
        IdentifiedSDE.load(path)


def test_negative_constant_variance_within_the_noise_correction_loads():
    # a state without process noise (a displacement) can get an estimate slightly below 0 once the noise
    # correction 2 s^2 / T is on: a valid model, which must load and round-trip
    d = SDE.to_dict()
    d["diffusion_coef"][2][CONST] = -1e-3  # bound -2e-3
    back = IdentifiedSDE.from_dict(d)
    assert back.diffusion_coef[2, CONST] == -1e-3
    assert json.dumps(IdentifiedSDE.from_dict(back.to_dict()).to_dict()) == json.dumps(d)


@pytest.mark.parametrize("measurement_noise", ["auto", [0.05, 0.0]], ids=["auto", "overestimated"])
def test_identified_model_with_noise_correction_passes_the_checks(tmp_path, measurement_noise):
    # the checks refuse no estimate: the oscillator's x1 has no process noise (true Gamma11 = 0), measured
    # with noise 1e-3, even with a noise_std 50 times too large. Its Gamma11 comes from the spectral likelihood,
    # which estimates the noise itself: >= 0 by construction, and near 0 (measured 2.0e-6, from the drift's
    # error, against Gamma22 = 0.039)
    from masmpc import identify_sde

    rng = np.random.default_rng(0)
    dt, n = 0.01, 3000
    x = np.zeros((4, n + 1, 2))
    for k in range(n):
        x[:, k + 1, 0] = x[:, k, 0] + x[:, k, 1] * dt
        x[:, k + 1, 1] = x[:, k, 1] + (-4 * x[:, k, 0] - 0.2 * x[:, k, 1]) * dt + 0.2 * math.sqrt(dt) * \
            rng.standard_normal(4)
    y = x + 1e-3 * rng.standard_normal(x.shape)
    sde = identify_sde(y, dt, library=Library.polynomial(degree=1), rng=1, n_iter=300, burn_in=100,
                       measurement_noise=measurement_noise)
    assert sde.constant_diffusion
    one = sde.library.names.index("1")
    assert 0 <= sde.diffusion_coef[0, one] < 1e-3 * sde.diffusion_coef[2, one]
    sde.save(tmp_path / "sde.json")
    back = IdentifiedSDE.load(tmp_path / "sde.json")
    assert json.dumps(back.to_dict(), indent=1) == (tmp_path / "sde.json").read_text()


def test_constant_term_is_found_by_its_powers_not_its_name():
    # a renamed term cannot make a state-dependent diffusion pass for a constant one (which the SMPC would
    # factor once at x = 0: here Gamma = 0 there, i.e. no noise at all)
    sde = _sde(diffusion_term="x1")
    assert not sde.constant_diffusion
    d = sde.to_dict()
    d["library"]["terms"][1]["name"], d["library"]["terms"][0]["name"] = "1", "c"
    back = IdentifiedSDE.from_dict(d)
    assert not back.constant_diffusion
    np.testing.assert_array_equal(back.diffusion(X_PROBE, U_PROBE), sde.diffusion(X_PROBE, U_PROBE))


def test_direct_construction_checks_the_same_values():
    with pytest.raises(IdentificationError, match=r"dt: expected a finite number > 0"):
        IdentifiedSDE(**{**_fields(SDE), "dt": -1e-3})
    with pytest.raises(IdentificationError, match=r"drift_coef: expected finite values, got nan"):
        IdentifiedSDE(**{**_fields(SDE), "drift_coef": np.full((2, K), np.nan)})


def _fields(sde):
    return {k: getattr(sde, k) for k in ("library", "drift_coef", "drift_std", "drift_pip", "diffusion_coef",
                                         "diffusion_std", "diffusion_pip", "pairs", "dt", "lag")}
