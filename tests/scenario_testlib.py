"""Scenario texts and folder helpers shared by the scenario, output and CLI tests."""

from pathlib import Path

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

# the output-folder tests' scenario: 4 s of along-wind load, passive TMD only
SHORT = """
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
    """The temporary files of the atomic writes left below ``folder``."""
    return [n for n in file_names(folder) if ".tmp-" in n]
