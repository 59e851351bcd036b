"""The command line refuses bad input early, in one line, with the right exit code.

Each bad input is refused before anything is built (no model, no FMU, no array; the output folder is not
even created) with exit 2 and one line on stderr; a run that fails after it started exits 1 with one line;
Ctrl-C before a run or in another command is one line and exit 130. Code users get the same checks from
:class:`scenarios.Scenario` itself (``tests/test_scenarios_scenario.py``).
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from cli_testlib import one_error_line
from scenario_testlib import MINIMAL, PAPER, write_scenario

import structures
from scenarios import assembly
from scenarios import scenario as scn
from scenarios.cli import main
from scenarios.errors import ScenarioError
from scenarios.outputs import read_manifest


# --------------------------------------------------------------------------- overrides, exit 2
@pytest.mark.parametrize("args, needle", [
    (["--duration", "inf"], "--duration must be a finite number > 0 s, got inf"),
    (["--duration", "nan"], "--duration must be a finite number > 0 s, got nan"),
    (["--duration", "-5"], "--duration must be a finite number > 0 s, got -5"),
    (["--dt", "inf"], "--dt must be a finite number > 0 s, got inf"),
    (["--dt", "0"], "--dt must be a finite number > 0 s, got 0"),
    (["--seed", "-1"], "--seed must be an integer >= 0, got -1"),
    (["--seed", "abc"], "argument --seed: invalid int value: 'abc'"),
    # a step that does not divide the duration: refused before the FMU build
    (["--duration", "10.005"], "simulation.duration: expected a multiple of simulation.dt = 0.01 s, got 10.005"),
    (["--dt", "0.03"], "simulation.duration: expected a multiple of simulation.dt = 0.03 s, got 20"),
    # dt larger than the duration
    (["--dt", "30"], "simulation.dt: expected at most a tenth of simulation.duration = 20 s, got 30"),
    (["--duration", "0.005"], "simulation.dt: expected at most a tenth of simulation.duration = 0.005 s"),
])
def test_bad_overrides_exit_2_before_anything_is_built(tmp_path, capsys, nothing_built, args, needle):
    out = tmp_path / "out"
    assert main(["run", str(write_scenario(tmp_path, MINIMAL)), "--out", str(out), *args]) == 2
    one_error_line(capsys, needle)
    assert not out.exists()  # refused before the output folder was made


def test_auto_warmup_needs_a_step_dividing_one_second(tmp_path, capsys, nothing_built):
    # the automatic warm-up is a whole number of seconds: 299 s at 0.03 s would not be a whole number of steps
    path = write_scenario(tmp_path, MINIMAL.replace("warmup = 0.0", 'warmup = "auto"').replace("20.0", "30.0"))
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--dt", "0.03"]) == 2
    one_error_line(capsys, "simulation.dt: expected a step that divides 1 s with simulation.warmup = 'auto'")


@pytest.mark.parametrize("edit, needle", [
    # the window and probe hold below dt were a ZeroDivisionError after the training run
    (("window = 5.0", "window = 0.005"), "training.window: expected at least 2 steps of simulation.dt = 0.01 s, "
                                         "got 0.005 s"),
    (("window = 5.0", "window = 5.005"), "training.window: expected a multiple of simulation.dt = 0.01 s"),
    (("skip = 0.0", "skip = 0.0\nprobe_hold = 0.005"), "training.probe_hold: expected at least one step of "
                                                       "simulation.dt = 0.01 s, got 0.005 s"),
    # a training run that is not a whole number of steps: refused before the first run
    (("duration = 60.0", "duration = 60.005"), "training.duration: expected a multiple of simulation.dt"),
])
def test_training_keys_below_the_step_exit_2(tmp_path, capsys, nothing_built, edit, needle):
    path = write_scenario(tmp_path, PAPER.replace(*edit))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    one_error_line(capsys, needle)
    # code users get the same error from the scenario itself
    with pytest.raises(ScenarioError, match=needle.split(":")[0]):
        scn.load(path)


# --------------------------------------------------------------------------- the memory estimate
def test_a_run_that_cannot_fit_in_memory_is_refused_with_the_estimate_and_the_limit(tmp_path, capsys,
                                                                                      nothing_built):
    # refused before the FMUs are built (the recorded arrays would take 5.53 TiB); simulation.max_steps raised above
    # the run's billion steps, so that the memory check is the one that refuses
    text = Path(scn.read("benchmark76-acrosswind").path).read_text()
    path = write_scenario(tmp_path, text.replace("[simulation]\n", "[simulation]\nmax_steps = 2_000_000_000\n", 1))
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--duration", "1e7"]) == 2
    line = one_error_line(capsys, "simulation.duration: the run would keep", "TiB of recorded arrays",
                     "6 runs of 1,000,030,001 steps at dt = 0.01 s", "of memory available")
    assert "expected at most the" in line


# --------------------------------------------------------------------------- files and folders
def test_non_utf8_scenario_exits_2_inone_error_line(tmp_path, capsys, nothing_built):
    path = tmp_path / "bad.toml"
    path.write_bytes(MINIMAL.encode().replace(b'"t"', b'"\xff\xfe"'))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    one_error_line(capsys, "expected UTF-8 text, got an undecodable byte at offset")


def test_missing_scenario_file_exits_2(tmp_path, capsys, nothing_built):
    assert main(["run", str(tmp_path / "nope.toml")]) == 2
    one_error_line(capsys, "expected a shipped name", "nope.toml")


def test_a_folder_as_scenario_exits_2(tmp_path, capsys, nothing_built):
    assert main(["run", str(tmp_path)]) == 2
    one_error_line(capsys, "expected a shipped name")


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root reads files without read permission")
def test_unreadable_scenario_file_exits_2(tmp_path, capsys, nothing_built):
    path = write_scenario(tmp_path, MINIMAL)
    path.chmod(0o000)
    try:
        assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
        one_error_line(capsys, f"scenario {path}: cannot read (Permission denied)")
    finally:
        path.chmod(0o600)


def test_out_on_a_file_exits_2(tmp_path, capsys, nothing_built):
    f = tmp_path / "file"
    f.write_text("mine")
    assert main(["run", str(write_scenario(tmp_path, MINIMAL)), "--out", str(f)]) == 2
    one_error_line(capsys, "--out: expected a folder, got the file")
    assert f.read_text() == "mine"


def test_out_where_nothing_can_be_written_exits_2(tmp_path, capsys, nothing_built):
    # /proc refuses new folders even to root (whom a read-only mode does not stop)
    assert main(["run", str(write_scenario(tmp_path, MINIMAL)), "--out", "/proc/masmpc-out"]) == 2
    one_error_line(capsys, "--out: cannot write to /proc/masmpc-out")


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes into read-only folders")
def test_out_on_a_read_only_folder_exits_2(tmp_path, capsys, nothing_built):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main(["run", str(write_scenario(tmp_path, MINIMAL)), "--out", str(ro)]) == 2
        one_error_line(capsys, f"--out: cannot write to {ro}")
    finally:
        ro.chmod(0o700)


def test_model_with_too_many_modes_exits_2(capsys):
    assert main(["model", "benchmark76", "--modes", "1000"]) == 2
    one_error_line(capsys, "--modes: expected at most 77 (the model's DOFs), got 1000")
    assert main(["model", "benchmark76", "--modes", "0"]) == 2
    one_error_line(capsys, "--modes must be at least 1, got 0")


# --------------------------------------------------------------------------- after the start: exit 1
def test_a_run_that_fails_after_it_started_exits_1_and_a_refused_one_2(tmp_path, capsys, monkeypatch):
    from scenarios import assembly
    from scenarios.outputs import read_manifest

    def broken(sc):
        raise structures.StructureError("building: the matrices\nare singular")  # two lines: printed as one

    monkeypatch.setattr(assembly, "build_building", broken)
    path, out = write_scenario(tmp_path, MINIMAL), tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 1
    one_error_line(capsys, "masmpc run: error: StructureError: building: the matrices are singular")
    assert read_manifest(out).status.startswith("failed: StructureError")
    # a second run into the folder is refused before it starts (bad input): 2, and the first run's record stays
    assert main(["run", str(path), "--out", str(out)]) == 2
    one_error_line(capsys, "holds the run of scenario 't'", "--overwrite")
    assert read_manifest(out).status.startswith("failed: StructureError")


def test_package_errors_and_oserrors_from_any_command_areone_error_line(capsys, monkeypatch):
    from scenarios import cli

    def lost():
        raise OSError(5, "Input/output error", "/data/B76_inp.mat")

    monkeypatch.setitem(cli.MODELS, "benchmark76", lost)
    assert main(["model", "benchmark76"]) == 1
    one_error_line(capsys, "masmpc model: error: /data/B76_inp.mat: Input/output error")


def test_argument_errors_are_one_line_without_usage(capsys):
    assert main(["run"]) == 2
    one_error_line(capsys, "masmpc run: error: the following arguments are required: scenario", "masmpc run -h")
    assert main(["nonsense"]) == 2
    one_error_line(capsys, "argument command: invalid choice: 'nonsense'")


# --------------------------------------------------------------------------- code users


# --------------------------------------------------------------------------- the console script
def test_console_script_bad_input_is_one_line_and_exit_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_bytes(b'name = "\xff"\n')
    r = subprocess.run([sys.executable, "-m", "scenarios.cli", "run", str(path), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, check=False, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().count("\n") == 0 and "expected UTF-8 text" in r.stderr


@pytest.mark.parametrize("load, needle", [
    ('kind = "across_wind"\ncutoff_frequency = 4.0', "load.cutoff_frequency: expected at most the Nyquist"),
    ('kind = "white_noise"\nintensity = 1e5\ncutoff = 2.5', "load.cutoff: expected a band limit below the Nyquist"),
])
def test_a_band_limit_above_nyquist_exits_2_before_anything_is_built(tmp_path, capsys, nothing_built, load, needle):
    """At dt = 0.2 s the Nyquist frequency is 2.5 Hz: the load kind's check runs when the scenario is made
    (before anything is built)."""
    text = MINIMAL.replace('kind = "along_wind"\nmean_speed = 12.0', load)
    assert main(["run", str(write_scenario(tmp_path, text)), "--out", str(tmp_path / "o"), "--dt", "0.2"]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1, err


# an existing folder in which no file can be created, even by root (permission bits do not stop root)
UNWRITABLE = Path("/proc/self")


def _the_line(capsys, *needles: str) -> str:
    """The one line on stderr (no traceback) holding every needle (an interrupt line has no ``error:``)."""
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for n in needles:
        assert n in lines[0], err
    return lines[0]


# --------------------------------------------------------------------------- Ctrl-C before the run
def test_ctrl_c_while_the_scenario_is_read_is_one_line_and_exit_130(tmp_path, capsys, monkeypatch, nothing_built):
    def interrupted(_name):
        raise KeyboardInterrupt

    monkeypatch.setattr(scn, "read", interrupted)  # cli._cmd_run imports it when it runs
    out = tmp_path / "out"
    assert main(["run", str(write_scenario(tmp_path, MINIMAL)), "--out", str(out)]) == 130
    _the_line(capsys, "masmpc run: interrupted")
    assert not out.exists()  # interrupted before the folder was made


def test_ctrl_c_in_the_model_command_is_one_line_and_exit_130(capsys, monkeypatch):
    from scenarios import cli

    def interrupted():
        raise KeyboardInterrupt

    monkeypatch.setitem(cli.MODELS, "benchmark76", interrupted)
    assert main(["model", "benchmark76"]) == 130
    _the_line(capsys, "masmpc model: interrupted")


# --------------------------------------------------------------------------- arithmetic failures in a run
def test_an_overflow_inside_a_run_is_one_line_exit_1_and_marked_failed(tmp_path, capsys, monkeypatch):
    def overflow(_sc):  # what the along-wind load does with mean_speed = 1e300 (friction velocity squared)
        raise OverflowError(34, "Numerical result out of range")

    monkeypatch.setattr(assembly, "build_building", overflow)
    out = tmp_path / "out"
    assert main(["run", str(write_scenario(tmp_path, MINIMAL)), "--out", str(out)]) == 1
    _the_line(capsys, "masmpc run: error: OverflowError:", "Numerical result out of range")
    assert read_manifest(out).status.startswith("failed: OverflowError")


# --------------------------------------------------------------------------- an unwritable existing folder
@pytest.mark.skipif(not UNWRITABLE.is_dir(), reason="needs /proc")
def test_out_on_an_existing_folder_without_write_access_exits_2(tmp_path, capsys, nothing_built):
    # a read-only existing folder, in a form that also holds as root
    assert main(["run", str(write_scenario(tmp_path, MINIMAL)), "--out", str(UNWRITABLE)]) == 2
    _the_line(capsys, f"masmpc run: error: --out: cannot write to {UNWRITABLE}")
