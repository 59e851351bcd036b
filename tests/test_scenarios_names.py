"""Scenario names are safe file stems (they name the output files) or refused, by Scenario, parse_table and the
command line, with nothing created."""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from importlib import resources

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from names_testlib import is_safe_stem

from scenarios.cli import main as cli_main
from scenarios.errors import ScenarioError
from scenarios.scenario import load, parse_table

# an absolute path as a scenario name (in the system's temporary folder, where a leaked write would land)
ABSOLUTE = os.path.join(tempfile.gettempdir(), "masmpc-abs-x")


@pytest.fixture(scope="module")
def base_scenario():
    return load("benchmark76-acrosswind")


@settings(max_examples=400, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.one_of(st.text(), st.text(alphabet="./\\-_ a1~:"), st.sampled_from(["../../x", ABSOLUTE, "..", "."])))
def test_scenario_name_is_a_safe_file_stem_or_refused(base_scenario, name):
    table = dict(base_scenario.table, name=name)
    if is_safe_stem(name):
        assert base_scenario.replace(name=name).name == name
        assert parse_table(table).name == name
    else:
        for make in (lambda: base_scenario.replace(name=name), lambda: parse_table(table)):
            with pytest.raises(ScenarioError, match="name: expected") as exc:
                make()
            assert repr(name) in str(exc.value)


@pytest.mark.parametrize("name", ["../../x", ABSOLUTE, "a/b", "..", "x\\y"])
def test_scenario_name_as_a_path_is_refused_everywhere(base_scenario, tmp_path, monkeypatch, capsys, name):
    with pytest.raises(ScenarioError, match="it names the output files"):
        base_scenario.replace(name=name)
    with pytest.raises(ScenarioError, match="it names the output files"):
        dataclasses.replace(base_scenario, name=name)  # direct construction is validated too
    # the command line: a scenario file with that name is refused (exit 2) and nothing is created
    text = resources.files("scenarios").joinpath("data", "benchmark76-acrosswind.toml").read_text()
    lines = [f"name = {json.dumps(name)}" if ln.startswith("name =") else ln for ln in text.splitlines()]
    assert sum(ln.startswith("name =") for ln in lines) == 1
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    toml = work / "sc.toml"
    toml.write_text("\n".join(lines) + "\n")
    monkeypatch.chdir(work)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    assert cli_main(["run", str(toml), "--duration", "1"]) == 2
    assert "it names the output files" in capsys.readouterr().err
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before
    assert not os.path.exists(ABSOLUTE + ".rrd")
