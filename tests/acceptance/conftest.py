"""The acceptance set: end-to-end and statistical tests, deselected from the default ``pytest -q``.

Every test collected under ``tests/acceptance/`` is marked ``acceptance``; ``pyproject.toml``'s addopts
deselect that marker (``-m "not acceptance"``), so the README's ``pytest -q`` runs the unit set only.
Run this set with ``pytest -q -m acceptance tests/acceptance`` (``.ci/run`` does, after the unit set).

The shared helpers of ``tests/`` (the ``*_testlib`` modules, ``tower20_scenario``) and the fixtures of
``tests/conftest.py`` serve these tests as well: ``tests/`` is put on ``sys.path`` here, and pytest applies
the parent conftest to this directory. ``fmu_cache`` (below) is one plant-FMU cache for the whole session.
A file here must not share its basename with one in ``tests/`` (no ``__init__.py``: pytest imports both
as top-level modules).
"""

import sys
from pathlib import Path

import pytest

_TESTS = str(Path(__file__).resolve().parent.parent)
if _TESTS not in sys.path:
    sys.path.insert(0, _TESTS)

_HERE = Path(__file__).resolve().parent


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Mark every test collected in this directory (and below) ``acceptance``."""
    for item in items:
        if _HERE in Path(item.path).resolve().parents:
            item.add_marker(pytest.mark.acceptance)


@pytest.fixture(scope="session")
def fmu_cache(tmp_path_factory):
    """One plant-FMU cache for the acceptance runs (``run_scenario(..., fmu_cache=...)``): each building, step
    and FMI version is exported once per session instead of once per run."""
    return tmp_path_factory.mktemp("fmu_cache")
