"""Scenario texts and folder helpers shared by the scenario, output and CLI tests."""

from pathlib import Path

from scenarios import scenario as scn

# N s/m, the tuned (Den Hartog) damping of the benchmark's 500 t TMD, to the 8 digits the tests compare
C_NOMINAL = 69530.857

# the smallest runnable scenario: 20 s of along-wind load, passive TMD only, no warm-up
MINIMAL = """
name = "t"
[load]
kind = "along_wind"
mean_speed = 12.0
[simulation]
duration = 20.0
skip = 5.0
warmup = 0.0
[[controllers]]
kind = "passive"
"""

# the sensor-fault tests' scenario: 12 s of along-wind load after 2 s of warm-up, sensors with noise (a live reading
# never repeats), the passive TMD and the groundhook law (a guarded controller without a model)
GUARDED = """
name = "f"
[load]
kind = "along_wind"
mean_speed = 12.0
[simulation]
duration = 12.0
warmup = 2.0
[sensors]
noise_std = 1e-4
[[controllers]]
kind = "passive"
[[controllers]]
kind = "groundhook"
"""

# a paper-SMPC scenario on white noise with a short training run (60 s) and no warm-up
PAPER = """
name = "p"
[load]
kind = "white_noise"
intensity = 1e5
[simulation]
duration = 20.0
warmup = 0.0
[training]
duration = 60.0
window = 5.0
skip = 0.0
[[controllers]]
kind = "paper_smpc"
dt = 0.05
"""

# the output-folder tests' scenario: 4 s of along-wind load, passive TMD only
PASSIVE_4S = """
name = "t"
[load]
kind = "along_wind"
mean_speed = 12.0
[simulation]
duration = 4.0
skip = 1.0
warmup = 0.0
[[controllers]]
kind = "passive"
"""


def file_names(folder: Path) -> set[str]:
    """Every path below ``folder`` (files and folders), relative to it, with ``/`` separators."""
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*")}


def tmp_names(folder: Path) -> list[str]:
    """The temporary files of the atomic writes left below ``folder`` (``.masmpc-tmp-...``; the experiments'
    figures' ``.<stem>.tmp-<pid>``)."""
    return [n for n in file_names(folder) if ".tmp-" in n or ".masmpc-tmp-" in n]


def write_scenario(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    """Write the scenario ``text`` to ``tmp_path / name`` and return the path."""
    path = tmp_path / name
    path.write_text(text)
    return path


def short_scenario(name: str = "benchmark76-acrosswind", **changes) -> scn.Scenario:
    """The shipped scenario ``name`` shortened: 30 s of warm-up, 20 s evaluated, a 200 s training run
    (5 s windows, predictor orders 10..20); ``changes`` go to :meth:`Scenario.replace`."""
    sc = scn.load(name)
    tr = scn.TrainingSpec(duration=200.0, window=5.0, skip=5.0, min_order=10, max_order=20)
    return sc.replace(duration=20.0, warmup=30.0, training=tr, **changes)


def write_small_recording(folder: Path) -> Path:
    """Write a small rerun recording ``folder / "t.rrd"`` (one run, 20 samples, like a run's output); return
    ``folder``."""
    import numpy as np

    from scenarios.report import RunRecord, write_rrd

    t = np.arange(20) * 0.05
    x = np.outer(np.sin(t), np.linspace(0.0, 0.1, 76))
    write_rrd(folder / "t.rrd", [RunRecord(label="uncontrolled", time=t, displacement=x, acceleration=-x)])
    return folder


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
