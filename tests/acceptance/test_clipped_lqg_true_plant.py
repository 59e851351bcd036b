"""The clipped-LQG reference on the true plant: the exported benchmark FMU in the co-simulation master, one
test per load family (floor forces: across-wind and white noise; a base acceleration)."""

import numpy as np
import pytest
from clipped_lqg_testlib import LOADS, NOISE, SENSORS, WARM, H, T, ground_motion, make_designs

from fmu import FMUComponent, Master, Port, PythonComponent, export_plant
from scenarios.controllers.clipped_lqg import ClippedLQGDamping
from scenarios.controllers.damping import PassiveDamping, Sensors


@pytest.fixture(scope="module")
def designs(b76_plant):
    return make_designs(b76_plant)


class _Playback(PythonComponent):
    """Plays ``load[k]`` at t = t0 + k H: floor forces (N) on the vector port ``F``, or a base acceleration
    (m/s^2, a 1-D record) on ``a_g``."""

    def __init__(self, name, load, t0):
        self.load, self.t0 = load, t0
        self.port = "a_g" if load.ndim == 1 else "F"
        port = Port("a_g", unit="m/s2") if load.ndim == 1 else Port("F", size=load.shape[1], unit="N")
        super().__init__(name, outputs=(port,))

    def initialize(self, t):
        self.y[self.port] = self.load[0]

    def do_step(self, t, h):
        self.y[self.port] = self.load[min(int(round((t + h - self.t0) / H)), self.load.shape[0] - 1)]


@pytest.fixture(scope="module")
def tmd_fmu(tmp_path_factory, b76_plant):
    return export_plant(b76_plant, tmp_path_factory.mktemp("fmu") / "b76.fmu", step=0.01, model_identifier="b76lqg")


def _run(fmu_path, ctrl, load, c_nominal):
    """One run from t = -WARM (passive TMD until t = 0) to T; the responses from t = 0."""
    m = Master(step=H, scheme="jacobi")
    m.add(FMUComponent("plant", fmu_path))
    play = m.add(_Playback("load", load, -WARM))
    m.connect(f"load.{play.port}", f"plant.{play.port}")
    m.add(ctrl)
    m.connect("ctrl.c_cmd", "plant.c_cmd")
    if ctrl.inputs:
        ctrl.switch_on(0.0, c_nominal)
        m.add(Sensors("sensors", len(SENSORS), noise_std=NOISE, seed=7))
        for i, s in enumerate(SENSORS, start=1):
            m.connect(f"plant.{s}", f"sensors.x[{i}]")
            m.connect(f"sensors.y[{i}]", f"ctrl.{s}")
    rec = m.run(start_time=-WARM, stop_time=T, record=["plant.x_76", "plant.a_75", "plant.damping"], every=H)
    k = rec.time >= -1e-9
    return {s: rec[f"plant.{s}"][k] for s in ("x_76", "a_75", "damping")}


def _ratios(fmu_path, plant, design, load):
    """RMS of x_76 and a_75 under the clipped LQG over the passive TMD's, on the same load record."""
    rp = _run(fmu_path, PassiveDamping("ctrl", plant.c_nominal), load, plant.c_nominal)
    rl = _run(fmu_path, ClippedLQGDamping("ctrl", design), load, plant.c_nominal)
    assert np.all(rp["damping"] == plant.c_nominal) and np.ptp(rl["damping"]) > 0
    rms = lambda r, s: np.sqrt(np.mean(r[s] ** 2))  # noqa: E731
    return rms(rl, "x_76") / rms(rp, "x_76"), rms(rl, "a_75") / rms(rp, "a_75")


SEEDS = (1, 2, 3)  # the evaluation draws (the designs' sample is drawn from seed 1000)
# a_75 under white floor forces may exceed passive by at most this fraction (see the test's comment)
A75_WHITE = 3e-3
GOLDEN = {  # (x_76, a_75) ratios per seed
    "across_wind": [[0.79911374, 0.80438404], [0.78524974, 0.78861103], [0.77274169, 0.75975701]],
    "white_noise": [[0.85154779, 0.99867687], [0.84098449, 0.99909452], [0.88213774, 0.99925633]],
    "ground_motion": [[0.91133222, 0.99381738], [0.8789116, 0.9939567], [0.91987774, 0.99320727]],
}


@pytest.fixture(scope="module")
def ratios(tmd_fmu, b76_plant, designs):
    """Per load family, the RMS ratios (x_76, a_75) of the clipped LQG to the passive TMD on each seed.

    Each run starts stationary: 300 s of the same load under the passive TMD before t = 0 (the slowest mode
    with the TMD, 4 % at 0.15 Hz, decays in 1 / (zeta omega) = 27 s and the 1 % second mode in 21 s, so 300 s
    is more than 10 decay times; the load's own filter, 11 s); the controller's filter follows the plant during
    the warm-up and switches on at t = 0; the criteria are taken over 150 s from t = 0.
    """
    n = int((WARM + T) / H) + 2
    out = {load: np.array([_ratios(tmd_fmu, b76_plant, designs[load], gen(n, np.random.default_rng(seed)))
                           for seed in SEEDS]) for load, gen in LOADS.items()}
    out["ground_motion"] = np.array([_ratios(tmd_fmu, b76_plant, designs["ground_motion"],
                                             ground_motion(n, np.random.default_rng(seed))) for seed in SEEDS])
    for load, r in out.items():
        print(f"\n{load}: clipped LQG / passive TMD, RMS x_76 {r[:, 0]!r}, RMS a_75 {r[:, 1]!r}")
    return out


def test_clipped_lqg_beats_the_passive_tmd_across_wind(ratios):
    # a narrow-band load at the first mode: the TMD's own band, where the controller acts on what the criteria
    # see. 0.9 is the claim (a 10 % gain on both); see docs/decisions.md (tests) for the measured figures
    r = ratios["across_wind"]
    assert np.all(r < 0.9), r


def test_clipped_lqg_beats_the_passive_tmd_on_white_floor_forces(ratios):
    # the roof displacement is first-mode dominated: below passive on every seed. The floor acceleration under
    # white floor forces is the forces' direct feedthrough and the modes above the first, which a roof TMD
    # cannot touch: the controller moves it by the first mode's small share only (a 12-16 % lower roof RMS
    # lowers a_75 by 0.07-0.13 %), so the claim is that it does not make it worse by more than that share,
    # twice the largest change, rounded up (docs/decisions.md, tests)
    r = ratios["white_noise"]
    assert np.all(r[:, 0] < 1.0), r
    assert np.all(r[:, 1] <= 1.0 + A75_WHITE), r


def test_clipped_lqg_on_a_stationary_ground_motion(ratios):
    """The base-acceleration variant through the FMU's a_g input: the roof TMD acts on the first mode only,
    which holds most of the roof displacement and little of the absolute floor acceleration."""
    # below passive on both on every draw: measured x_76 0.879-0.920 and a_75 0.9932-0.9940 over the three
    # seeds, so a_75 sits 0.6 % below 1 with a spread of 0.04 % between draws (15 spreads of room)
    r = ratios["ground_motion"]
    assert np.all(r[:, 0] < 1.0) and np.all(r[:, 1] < 1.0), r


def test_golden_figures_of_the_fixed_seeds(ratios):
    """The fixed-seed figures, pinned at numerical tolerance (a change here is a change of arithmetic, not
    necessarily of the claims above): deterministic runs, single-threaded BLAS."""
    for load, want in GOLDEN.items():
        np.testing.assert_allclose(ratios[load], want, rtol=1e-6, err_msg=load)
