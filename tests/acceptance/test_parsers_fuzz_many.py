"""The fuzz tests of the file parsers (issue 22) with many more cases than the unit set: mutated SSD files,
matrices files and floor tables, AT2 and CSV records, predictor dicts and sde.json files each give the
format's result or the package's error, nothing else (about 20 s in all)."""

import json

import pytest
from test_hardening_building_files import _fuzz_arrays, _fuzz_tables
from test_hardening_model_files import PREDICTOR, SDE, _read_predictor, _read_sde
from test_hardening_model_files import _fuzz as _fuzz_models
from test_hardening_record_files import FORMATS
from test_hardening_record_files import _fuzz as _fuzz_records
from test_hardening_ssp_files import _fuzz as _fuzz_ssd
from test_hardening_ssp_files import system  # noqa: F401 -- the fixture of the SSD fuzz


def test_ssd_files_1000_cases(system):  # noqa: F811 -- the fixture
    counts = _fuzz_ssd(system, seed=2026, n=1000)
    assert counts["master"] >= 40 and counts["error"] >= 700, counts  # both outcomes (measured at this seed)


def test_matrices_files_400_cases_and_floor_tables_500(tmp_path):
    arrays = _fuzz_arrays(tmp_path, seed=2026, n=400)
    tables = _fuzz_tables(tmp_path, seed=2026, n=500)
    assert arrays["building"] >= 40 and arrays["error"] >= 200, arrays
    # both outcomes: 120-case runs accepted 8-25 tables over seeds 0-19 (7-21 %), so 500 cases at least 5 %
    assert tables["building"] >= 25 and tables["error"] >= 400, tables


@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_records_500_cases(tmp_path, fmt):
    base, name, read = FORMATS[fmt]
    counts = _fuzz_records(tmp_path, base, name, read, seed=2026, n=500)
    assert counts["record"] >= 50 and counts["error"] >= 300, counts


def test_predictor_dicts_and_sde_files_800_cases_each(tmp_path):
    pred = _fuzz_models(json.dumps(PREDICTOR.to_dict(), indent=1).encode(), _read_predictor, seed=2026, n=800)
    sde = _fuzz_models(json.dumps(SDE.to_dict(), indent=1).encode(), _read_sde(tmp_path), seed=2026, n=800)
    assert pred["model"] >= 30 and pred["error"] >= 500, pred
    assert sde["model"] >= 15 and sde["error"] >= 500, sde
