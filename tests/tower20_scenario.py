"""The scenario texts and the reference model shared by the tests of the 20-storey floor table
(tests/data/tower20.csv) with a 2 % TMD on its top floor under along-wind load: buildings, MR damper."""

from pathlib import Path

import numpy as np

import structures as st
from scenarios import scenario

DATA = Path(__file__).resolve().parent / "data"
TOWER_CSV = DATA / "tower20.csv"


def tower20_text(*, name: str, duration: float, warmup: float, tail: str = "") -> str:
    """A scenario file's text: ``[simulation]`` with ``duration`` and ``warmup`` (s) last before ``tail``."""
    return f"""
name = "{name}"
seed = 7
[building]
kind = "floor_table"
file = "tower20.csv"
damping_ratios = [0.02]
width = 30.0
depth = 30.0
[tmd]
mass_ratio = 0.02
[load]
kind = "along_wind"
mean_speed = 20.0
[simulation]
dt = 0.02
duration = {duration!r}
warmup = {warmup!r}
{tail}"""


# the MR damper tests' tower: no warm-up, so the recording starts with the devices at rest (the numpy MR model
# they compare with is driven from t = 0); DAMPER and CONTROLLERS are its [damper] and [[controllers]] tables
MR_TOWER = tower20_text(name="tower20mr", duration=40.0, warmup=0.0, tail="[training]\nduration = 60.0\n")
DAMPER = """
[damper]
kind = "mr"
design_stroke = 0.1
"""
CONTROLLERS = """
[[controllers]]
kind = "passive"
[[controllers]]
kind = "groundhook"
[[controllers]]
kind = "clipped_lqg"
[[controllers]]
kind = "mr_voltage"
label = "passive_off"
[[controllers]]
kind = "mr_voltage"
label = "passive_on"
voltage = 2.25
"""


def parse_tower(text: str):
    """The scenario ``text`` parsed as if it were a file beside ``tests/data/tower20.csv``."""
    return scenario.parse(text, path=DATA / "tower20mr.toml")


# the buildings tests' tower: 20 s of warm-up, 60 s evaluated, passive and groundhook
TOWER_SCENARIO = tower20_text(name="tower20", duration=60.0, warmup=20.0, tail="""[[controllers]]
kind = "passive"
[[controllers]]
kind = "groundhook"
""")


def tower_scenario(text=TOWER_SCENARIO, folder=DATA):
    """``text`` parsed as the file ``folder / tower20.toml`` (default: the two-controller tower scenario)."""
    return scenario.parse(text, path=folder / "tower20.toml")


def tower_columns():
    """tower20.csv read independently of the package (numpy), SI units."""
    lines = [ln for ln in TOWER_CSV.read_text().splitlines() if ln and not ln.startswith("#")]
    head = lines[0].split(",")
    a = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    col = lambda name: a[:, head.index(name)]  # noqa: E731
    return col("storey_height_m"), col("floor_mass_kg"), col("EI_Nm2"), col("mass_per_length_kg_per_m")


def builder_tower(zeta=0.02):
    """The tower built by structures.cantilever from the columns of tower20.csv (modal damping ``zeta``)."""
    h, m, ei, mb = tower_columns()
    return st.cantilever(h, ei, mb, m, damping=st.ModalDamping([zeta]))
