"""Nothing bad is accepted silently (issue 22, "accepted silently"): a sweep's ``--reference`` that names no run,
a NaN state given to the LQ law, a law whose command is not finite, control characters of a description.

A controller in service never sends a non-finite command to the plant: it goes on with the passive damping for
the rest of the run and reports it in its faults, as after a failed sensor (``scenarios.faults``).
"""

import math
import warnings

import numpy as np
import pytest
from cli_testlib import one_error_line
from controllers_testlib import Playback
from scenario_testlib import MINIMAL, write_scenario
from sweep_testlib import TINY

from fmu import Master
from masmpc.errors import ControlError
from masmpc.lq import lq_gain
from masmpc.predictor import LinearPredictor
from scenarios.cli import main
from scenarios.controllers.predictive import PredictorDamping, clipped_law
from scenarios.errors import ScenarioError
from scenarios.scenario import parse


# --------------------------------------------------------------------------- --reference
def test_a_reference_that_names_no_run_exits_2_naming_the_labels(tmp_path, capsys, nothing_built):
    # it gave an empty paired.csv (exit 0) after every case had run
    out = tmp_path / "out"
    assert main(["sweep", str(write_scenario(tmp_path, TINY)), "--out", str(out), "--reference", "nope",
                 "--no-progress"]) == 2
    one_error_line(capsys, "reference: expected a run label of the scenario (uncontrolled, passive, groundhook), got "
                      "'nope' (--reference)")
    assert not out.exists()


# --------------------------------------------------------------------------- the LQ law and non-finite numbers
A2 = np.array([[[1.5, 0.1], [0.0, 1.2]], [[-0.7, 0.0], [0.05, -0.5]]])  # a stable ARX(2), 2 outputs, 1 input
B2 = np.array([[[1.0], [0.5]], [[0.3], [0.0]]])


@pytest.mark.parametrize("entry, value", [(0, math.nan), (3, math.inf), (4, -math.inf)])
def test_the_lq_command_refuses_a_non_finite_state(entry, value):
    d = lq_gain(LinearPredictor(A=A2, B=B2, noise_cov=np.eye(2), dt=0.1, y_scale=[1.0, 1.0], u_scale=[1.0]),
                Q_outputs=1.0, R=0.1)
    z = np.ones(d.K.shape[1])
    assert np.all(np.isfinite(d.command(z)))
    z[entry] = value
    with pytest.raises(ControlError, match=f"z: expected finite values .*, got {value!r} at entry {entry}"):
        d.command(z)  # it returned NaN
    with pytest.raises(ControlError, match="the command -K z overflows"):
        d.command(np.sign(d.K[0]) * 1e308)  # finite entries whose sum overflows (sum |K| = 2.3 here)
    with pytest.raises(ControlError, match="z: expected shape"):
        d.command(np.ones(2))


NAMES = ("x_76", "v_76", "x_tmd", "v_tmd")


# the four sensor signals at the master's 0.05 s steps: small and alive, then from step 20 on 1e200 (finite, but the
# law's K z overflows)
_K = np.arange(41)[:, None]
READINGS = np.where(_K >= 20, 1e200, 0.01) * np.cos(_K + np.arange(len(NAMES)))


def test_a_law_whose_command_overflows_goes_passive_and_reports_it():
    # the lq kind's law (clipped_law) on a predictor of order 2: K z with readings of 1e200 is inf - inf, which
    # raised a ValueError from math.fsum and failed the run; a NaN command reached the plant (min/max keep NaN)
    pred = LinearPredictor(A=np.zeros((2, 4, 4)), B=np.zeros((2, 4, 1)), noise_cov=np.eye(4), dt=0.1)
    K = np.where(np.arange(pred.n_states) % 2 == 0, 1e200, -1e200)  # finite gains; K z overflows both ways
    ctrl = PredictorDamping("ctrl", pred, clipped_law(K, [0.0, -1.0, 0.0, 1.0], 1e5), sensors=NAMES, c_nominal=1e5,
                            c_min=0.0, c_max=2e5, sv_weights=[0.0, -1.0, 0.0, 1.0])
    ctrl.switch_on(0.0, 1e5)
    ctrl.guard(flat_steps=1000)  # as in a run: the readings are finite, the guard has nothing to say
    m = Master(step=0.05)
    m.add(Playback("src", NAMES, READINGS, dt=0.05))
    m.add(ctrl)
    for n in NAMES:
        m.connect(f"src.{n}", f"ctrl.{n}")
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # numpy's overflow warning of K z is silenced: handled
        c = np.asarray(m.run(2.0, record=["ctrl.c_cmd"])["ctrl.c_cmd"])
    assert c.shape == (41,) and np.all(np.isfinite(c))  # the run went to its end, every command finite
    assert np.all((c[:20] >= 0.0) & (c[:20] <= 2e5))  # its own law before (clipped to the bounds)
    assert np.all(c[20:] == 1e5)  # the passive damping from the first overflow on, for the rest of the run
    ((t, signal, what, action),) = ctrl.faults  # reported once, like a failed sensor
    assert t == pytest.approx(1.0, abs=1e-9) and signal == "c_cmd" and what == "non-finite command nan"
    assert action == "passive (c_before) for the rest of the run"
    ctrl.initialize(0.0)  # a new run starts with the law again
    assert ctrl.faults == []


# --------------------------------------------------------------------------- the description
@pytest.mark.parametrize("text, code", [
    ("\\u001b[2J\\u001b[31mred", "U+001B"),  # an ANSI escape: it cleared the terminal of whoever read criteria.txt
    ("two\\nlines", "U+000A"),
    ("tab\\there", "U+0009"),
    ("safe\\u202Eevil", "U+202E"),  # a bidirectional override
    ("line\\u2028separator", "U+2028"),
])
def test_a_description_with_control_characters_exits_2(tmp_path, capsys, nothing_built, text, code):
    path = write_scenario(tmp_path, f'description = "{text}"\n' + MINIMAL)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    one_error_line(capsys, "description: expected one line of printable text", f"got the control character {code}")
    assert not out.exists()


def test_a_printable_description_is_kept_and_a_long_one_refused():
    text = "76 étages, 500 t TMD — vent transversal 風"
    assert parse(f'description = "{text}"\n' + MINIMAL).description == text
    with pytest.raises(ScenarioError, match="description: expected at most 1000 characters"):
        parse(f'description = "{"x" * 1001}"\n' + MINIMAL)
