"""Model files refused with masmpc's IdentificationError naming the key and the value (issue 22): a
LinearPredictor dict with unknown keys or another version, an IdentifiedSDE file with an absurd library
degree or term powers; and fuzz tests of mutated predictor dicts and sde.json files (a model or an
IdentificationError, nothing else)."""

import json

import numpy as np
import pytest
from masmpc_testlib import oscillator_sde
from parsers_fuzz_testlib import mutated, read_or_refuse

from masmpc import IdentificationError, IdentifiedSDE
from masmpc.predictor import LinearPredictor

PREDICTOR = LinearPredictor(A=[[[0.9, 0.1], [0.0, 0.8]], [[0.05, 0.0], [0.0, 0.02]]],
                            B=[[[0.1], [0.2]], [[0.0], [0.05]]], noise_cov=[[1e-2, 0.0], [0.0, 2e-2]], dt=0.05,
                            output_names=("x", "v"), input_names=("f",), y_scale=[1.0, 2.0], u_scale=[3.0])
SDE = oscillator_sde(noise_std=np.array([0.0, 1e-3]))


@pytest.mark.parametrize(("edit", "match"), [
    ({"gain": 2.0}, r"gain: expected only the keys kind, dt, A, B, noise_cov, version, .*got unknown gain"),
    ({"version": 99}, r"version: expected 1 \(the format this masmpc reads and writes\), got 99"),
    ({"version": True}, r"version: expected 1 .*got True"),
    ({"A": "lots"}, r"A: expected nested lists of numbers, got str lots"),
])
def test_predictor_dicts_with_unknown_keys_or_versions_are_refused(edit, match):
    d = {**PREDICTOR.to_dict(), **edit}
    with pytest.raises(IdentificationError, match=match):
        LinearPredictor.from_dict(d)


@pytest.mark.parametrize(("path", "value", "match"), [
    (("library", "degree"), 10**9, r"library.degree: expected an integer in \[0, 12\], got 1000000000"),
    (("library", "control_degree"), 13, r"library.control_degree: expected an integer in \[0, 12\], got 13"),
    (("library", "terms", 1, "abs_pow"), [10**6, 0], r"library.terms\[1\]: expected a term of total degree at "
                                                     r"most 12, got 1000000 \(abs_pow \[1000000, 0\]"),
])
def test_sde_files_with_absurd_degrees_or_powers_are_refused(tmp_path, path, value, match):
    d = SDE.to_dict()
    node = d
    for k in path[:-1]:
        node = node[k]
    assert path[-1] in node  # the edit replaces a key the file has
    node[path[-1]] = value
    (tmp_path / "sde.json").write_text(json.dumps(d))
    with pytest.raises(IdentificationError, match=match):
        IdentifiedSDE.load(tmp_path / "sde.json")


# --------------------------------------------------------------------------- fuzz
def _fuzz(base: bytes, read, seed: int, n: int) -> dict[str, int]:
    counts = {"model": 0, "error": 0}
    for i in range(n):
        data = mutated(base, seed, i)
        model = read_or_refuse(lambda data=data: read(data), IdentificationError, (seed, i), data.decode("utf-8", "replace"))
        if model is None:
            counts["error"] += 1
            continue
        counts["model"] += 1
    return counts


def _read_predictor(data: bytes):
    try:
        d = json.loads(data)
    except (ValueError, RecursionError):  # not JSON: the caller's (json) error, not the parser's
        raise IdentificationError("not JSON") from None
    return LinearPredictor.from_dict(d)


def _read_sde(tmp_path):
    def read(data: bytes):
        (tmp_path / "sde.json").write_bytes(data)
        return IdentifiedSDE.load(tmp_path / "sde.json")
    return read


def test_fuzzed_predictor_dicts_give_a_predictor_or_an_identification_error():
    counts = _fuzz(json.dumps(PREDICTOR.to_dict(), indent=1).encode(), _read_predictor, seed=22, n=150)
    assert counts["model"] >= 4 and counts["error"] >= 50, counts  # both outcomes (8-21 models over seeds 0-19: half the least)


def test_fuzzed_sde_files_give_a_model_or_an_identification_error(tmp_path):
    counts = _fuzz(json.dumps(SDE.to_dict(), indent=1).encode(), _read_sde(tmp_path), seed=22, n=150)
    assert counts["model"] >= 2 and counts["error"] >= 50, counts  # both outcomes (4-12 models over seeds 0-19: half the least)
