"""The state-file fuzz test of ``tests/test_hardening_state_fuzz.py`` with more cases (issue 22)."""

from test_hardening_state_fuzz import fuzz_manifests, fuzz_sweep_state, sc  # noqa: F401 -- sc: the fixture


def test_fuzzed_manifests_600_cases(tmp_path, sc):  # noqa: F811
    counts = fuzz_manifests(tmp_path, sc, seed=2026, n=600)
    assert counts["read"] >= 30 and counts["error"] >= 300, counts  # about 1 in 6 reads (measured)


def test_fuzzed_sweep_state_300_cases(tmp_path, sc):  # noqa: F811
    counts = fuzz_sweep_state(tmp_path, sc, seed=2026, n=300)
    assert counts["resumed"] >= 5 and counts["error"] >= 200, counts  # about 1 in 14 resumes (measured)
