"""The sweep tests' scenario and grid, shared by the unit and the acceptance sweep tests."""

from scenarios.sweeps.cases import VOLATILE_COLUMNS

# a short scenario: 5 s of warm-up, 5 s evaluated, two cheap controllers (a case runs in under a second)
TINY = """
name = "tiny"
seed = 7
[load]
kind = "along_wind"
mean_speed = 15.0
[simulation]
duration = 5.0
warmup = 5.0
[[controllers]]
kind = "passive"
[[controllers]]
kind = "groundhook"
"""
GRID = {"load.mean_speed": [12, 18], "tmd.mass": [4e5, 5e5]}
GRID_ARGS = ["--vary", "load.mean_speed=12,18", "--vary", "tmd.mass=4e5,5e5"]


def stable_rows(rows):
    """The rows without their volatile columns (wall time and such): what two runs of a case share."""
    return [{k: v for k, v in r.items() if k not in VOLATILE_COLUMNS} for r in rows]
