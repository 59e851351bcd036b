"""Shared fixtures: the benchmark models are built once per session, the C test FMUs on first use."""

import numpy as np
import pytest

import fmu
import scenarios.fmu_cache
import structures
import structures as st


@pytest.fixture(scope="session")
def b76() -> st.StructuralModel:
    return st.benchmark76.building()


@pytest.fixture(scope="session")
def b76_tmd() -> st.StructuralModel:
    return st.benchmark76.with_tmd()


@pytest.fixture(scope="session")
def b76_plant(b76_tmd) -> st.Plant:
    return b76_tmd.plant()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


@pytest.fixture
def nothing_built(monkeypatch):
    """Building a model or an FMU fails the test (input that must be refused before anything is built)."""
    def refuse(*_a, **_k):
        raise AssertionError("something was built: the input was not refused first")

    monkeypatch.setattr(structures.benchmark76, "building", refuse)
    monkeypatch.setattr(structures.benchmark76, "with_tmd", refuse)
    monkeypatch.setattr(fmu, "export_plant", refuse)
    monkeypatch.setattr(scenarios.fmu_cache, "export_plant", refuse)  # the run's own reference to it


class _BuiltFMUs(dict):
    """``c_fmus[name, fmi_version]``: the C test FMU ``name`` of ``tests/fmu_sources/``, built on first use."""

    def __init__(self, directory):
        super().__init__()
        self.directory = directory

    def __missing__(self, key):
        from fmu_testlib import build_test_fmu

        name, fmi_version = key
        path = self[key] = build_test_fmu(name, self.directory, fmi_version=fmi_version)
        return path


@pytest.fixture(scope="session")
def c_fmus(tmp_path_factory) -> _BuiltFMUs:
    """The small C test FMUs (``tests/fmu_testlib.py``), each built once per session when a test first asks."""
    return _BuiltFMUs(tmp_path_factory.mktemp("c_fmus"))
