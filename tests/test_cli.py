"""The masmpc command line."""

import subprocess
import sys

from scenarios.cli import main


def test_model_summary(capsys):
    assert main(["model", "benchmark76"]) == 0
    out = capsys.readouterr().out
    assert "77 (76 floors + TMD)" in out
    assert "0.1600, 0.7651, 1.9921, 3.7899, 6.3945 Hz" in out  # the building's own first five modes
    assert "den_hartog" in out and "69.53 kN s/m" in out
    assert "153,000 t" in out  # the documented mass discrepancy


def test_unknown_model_exits_2(capsys):
    assert main(["model", "benchmark77"]) == 2
    err = capsys.readouterr().err
    assert "unknown model 'benchmark77'" in err and "benchmark76" in err


def test_console_script_runs():
    r = subprocess.run([sys.executable, "-m", "scenarios.cli", "model", "benchmark76-published"],
                       capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    assert "published B76_inp.mat" in r.stdout
