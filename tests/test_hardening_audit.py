"""Issue 11, audit: the gaps found when every line of the issue was reproduced against the code.

- Ctrl-C before a run starts (reading and checking the scenario) or in another command was a Python traceback;
  now one line and exit 130 like an interrupted run.
- An arithmetic failure inside a run (an ``OverflowError`` from a load key far outside physical values, e.g.
  ``mean_speed = 1e300``) was a traceback with exit 1; now one line, exit 1, the folder marked failed.
- An existing output folder where nothing can be created (the read-only case; as root only such places as
  ``/proc/<pid>`` refuse writes) is refused before anything is built, on the command line and in
  :func:`scenarios.run_scenario`.
"""

from pathlib import Path

import pytest
from scenario_testlib import MINIMAL

from scenarios import assembly
from scenarios import run as run_module
from scenarios import scenario as scn
from scenarios.cli import main
from scenarios.errors import ScenarioError
from scenarios.outputs import read_manifest

# an existing folder in which no file can be created, even by root (permission bits do not stop root)
UNWRITABLE = Path("/proc/self")


def _scenario_file(tmp_path: Path) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(MINIMAL)
    return path


def _one_line(capsys, *needles: str) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # one line: no traceback
    for n in needles:
        assert n in lines[0], err
    return lines[0]


# --------------------------------------------------------------------------- Ctrl-C before the run
def test_ctrl_c_while_the_scenario_is_read_is_one_line_and_exit_130(tmp_path, capsys, monkeypatch, nothing_built):
    def interrupted(_name):
        raise KeyboardInterrupt

    monkeypatch.setattr(scn, "read", interrupted)  # cli._cmd_run imports it when it runs
    out = tmp_path / "out"
    assert main(["run", str(_scenario_file(tmp_path)), "--out", str(out)]) == 130
    _one_line(capsys, "masmpc run: interrupted")
    assert not out.exists()  # interrupted before the folder was made


def test_ctrl_c_in_the_model_command_is_one_line_and_exit_130(capsys, monkeypatch):
    from scenarios import cli

    def interrupted():
        raise KeyboardInterrupt

    monkeypatch.setitem(cli.MODELS, "benchmark76", interrupted)
    assert main(["model", "benchmark76"]) == 130
    _one_line(capsys, "masmpc model: interrupted")


# --------------------------------------------------------------------------- arithmetic failures in a run
def test_an_overflow_inside_a_run_is_one_line_exit_1_and_marked_failed(tmp_path, capsys, monkeypatch):
    def overflow(_sc):  # what the along-wind load does with mean_speed = 1e300 (friction velocity squared)
        raise OverflowError(34, "Numerical result out of range")

    monkeypatch.setattr(assembly, "build_building", overflow)
    out = tmp_path / "out"
    assert main(["run", str(_scenario_file(tmp_path)), "--out", str(out)]) == 1
    _one_line(capsys, "masmpc run: error: OverflowError:", "Numerical result out of range")
    assert read_manifest(out).status.startswith("failed: OverflowError")


# --------------------------------------------------------------------------- an unwritable existing folder
@pytest.mark.skipif(not UNWRITABLE.is_dir(), reason="needs /proc")
def test_out_on_an_existing_folder_without_write_access_exits_2(tmp_path, capsys, nothing_built):
    # the read-only folder of issue 11 item 4, in a form that also holds as root
    assert main(["run", str(_scenario_file(tmp_path)), "--out", str(UNWRITABLE)]) == 2
    _one_line(capsys, f"masmpc run: error: --out: cannot write to {UNWRITABLE}")


@pytest.mark.skipif(not UNWRITABLE.is_dir(), reason="needs /proc")
def test_run_scenario_into_an_unwritable_folder_is_refused_before_anything_is_built(tmp_path, nothing_built):
    sc = scn.load(_scenario_file(tmp_path))
    with pytest.raises(ScenarioError, match=f"out: cannot create the lock {UNWRITABLE}/.masmpc.lock"):
        run_module.run_scenario(sc, UNWRITABLE)
