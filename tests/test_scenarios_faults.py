"""Sensor faults (``[[faults]]``, scenarios.faults): their table, their effect on the sensors, the controllers'
guard, and a run where a sensor dies or reads NaN."""

import dataclasses
import math

import numpy as np
import pytest
from scenario_testlib import C_NOMINAL, GUARDED

from fmu import Master, Port, PythonComponent
from scenarios import ScenarioError
from scenarios.controllers.damping import GroundhookDamping, Sensors
from scenarios.faults import FAULT_KINDS, SensorGuard, parse_faults
from scenarios.scenario import parse


def _with(faults: str) -> str:
    return GUARDED + faults


# ------------------------------------------------------------------------------------------ the table
def test_fault_kinds_and_their_table():
    sc = parse(_with('[[faults]]\nkind = "drift"\nsignal = "v_tmd"\nstart = 3.0\nrate = 1e-3\n'
                     '[[faults]]\nkind = "dead"\nsignal = "x_76"\n'))
    assert [f.name for f in sc.faults] == ["drift", "dead"] and sc.faults[0].rate == 1e-3
    assert sc.faults[1].start == 0.0 and sc.sensors.flat_seconds == 1.0
    assert list(FAULT_KINDS) == ["dead", "stuck", "nan", "drift"]


@pytest.mark.parametrize("table, match", [
    ('kind = "ded"\nsignal = "x_76"', r"faults\[0\].kind: .*'ded'.*did you mean 'dead'"),
    ('signal = "x_76"', r"faults\[0\].kind: required, one of dead, stuck, nan, drift"),
    ('kind = "dead"', r"faults\[0\].signal: required \(the measured signal"),
    ('kind = "dead"\nsignal = "x_75"', r"faults\[0\].signal: expected one of the measured signals x_76, v_76, "
                                       r"x_tmd, v_tmd, got 'x_75'"),
    ('kind = "dead"\nsignal = "x_76"\nstart = 12.0', r"faults\[0\].start: expected less than simulation.duration = "
                                                     r"12 s, got 12"),
    ('kind = "dead"\nsignal = "x_76"\nstart = -1.0', r"faults\[0\].start: expected a finite number >= 0 s"),
    ('kind = "dead"\nsignal = "x_76"\nrate = 1.0', r"faults\[0\].rate: unknown key; expected one of signal, start"),
    ('kind = "drift"\nsignal = "x_76"', r"faults\[0\].rate: required \(signal units per second\)"),
    ('kind = "drift"\nsignal = "x_76"\nrate = "fast"', r"faults\[0\].rate: expected a number in signal units/s, "
                                                       r"got 'fast'"),
])
def test_bad_fault_tables_are_one_clear_error(table, match):
    with pytest.raises(ScenarioError, match=match):
        parse(_with(f"[[faults]]\n{table}\n"))


def test_one_fault_per_signal_and_the_array_shape():
    with pytest.raises(ScenarioError, match=r"faults\[1\].signal: expected at most one fault per signal"):
        parse(_with('[[faults]]\nkind = "dead"\nsignal = "x_76"\n[[faults]]\nkind = "nan"\nsignal = "x_76"\n'))
    with pytest.raises(ScenarioError, match=r"faults: expected an array of tables \[\[faults\]\]"):
        parse_faults({"kind": "dead"})
    with pytest.raises(ScenarioError, match=r"sensors.flat_seconds: expected a finite number > 0 s"):
        parse(GUARDED.replace("noise_std = 1e-4", "noise_std = 1e-4\nflat_seconds = 0.0"))


# ------------------------------------------------------------------------------------------ the sensors
class _Ramp(PythonComponent):
    """x = [t, 2 t] at every instant."""

    def __init__(self):
        super().__init__("src", outputs=(Port("x", size=2),))

    def initialize(self, t):
        self.y["x"] = [t, 2 * t]

    def do_step(self, t, h):
        self.y["x"] = [t + h, 2 * (t + h)]


@pytest.mark.parametrize("kind, expected", [
    ("dead", lambda t, x: 0.0), ("stuck", lambda t, x: 2.0 * 1.5), ("nan", lambda t, x: math.nan),
    ("drift", lambda t, x: x + 0.5 * (t - 1.5)),
])
def test_sensors_apply_the_fault_from_its_start(kind, expected):
    table = f'kind = "{kind}"\nsignal = "v"\nstart = 0.5' + ('\nrate = 0.5' if kind == "drift" else "")
    import tomllib

    (fault,) = parse_faults([tomllib.loads(table)])
    m = Master(step=0.1)
    m.add(_Ramp())
    m.add(Sensors("sensors", 2, faults=[(1, fault)], t_faults=1.0))  # the fault at 1.0 + 0.5 s
    m.connect("src.x", "sensors.x")
    rec = m.run(3.0, record=["sensors.y[1]", "sensors.y[2]"])
    t, y0, y1 = rec.time, np.asarray(rec["sensors.y[1]"]), np.asarray(rec["sensors.y[2]"])
    assert np.allclose(y0, t, rtol=0, atol=1e-12)  # the other signal is sound (t + h sums: 1e-12)
    before = t < 1.5 - 1e-9
    assert np.allclose(y1[before], 2 * t[before], rtol=0, atol=1e-12)  # sound until the start
    want = np.array([expected(tk, 2 * tk) for tk in t[~before]])
    np.testing.assert_allclose(y1[~before], want, rtol=0, atol=1e-12, equal_nan=True)


# ------------------------------------------------------------------------------------------ the guard
def test_guard_reports_nan_at_once_and_a_flat_reading_after_its_steps():
    g = SensorGuard(("a", "b"), flat_steps=5)
    rng = np.random.default_rng(0)
    for k in range(200):  # live noisy signals never repeat a float64 reading: the guard stays quiet (control)
        assert g.check(0.01 * k, rng.standard_normal(2)) is None
    assert g.check(2.0, [0.3, math.nan]) == (2.0, "b", "non-finite reading nan")
    assert g.check(2.01, [0.1, math.nan]) is None  # reported once: b is no longer watched
    hits = [g.check(2.02 + 0.01 * k, [0.25, math.nan]) for k in range(10)]
    assert hits[:5] == [None] * 5 and hits[5][1:] == ("a", "flat: the same reading 0.25 for 5 steps")
    assert [d[1] for d in g.detections] == ["b", "a"]
    g.reset()
    for _k in range(20):  # the same instant computed again does not count as a step
        assert g.check(0.0, [0.25, 1.0]) is None
    g.ignore("a")
    assert g.check(1.0, [math.nan, 1.0]) is None  # an ignored signal is not watched


def test_a_guarded_controller_commands_passive_and_never_its_reading():
    ctrl = GroundhookDamping("ctrl", c_min=0.0, c_max=2e5)
    ctrl.switch_on(0.0, C_NOMINAL)
    ctrl.guard(flat_steps=3)

    class Src(PythonComponent):
        def initialize(self, t):
            self.do_step(t - 0.01, 0.01)

        def do_step(self, t, h):
            k = int(round((t + h) / 0.01))
            self.y["v_76"] = math.nan if k >= 10 else 0.3 * math.sin(k)
            self.y["v_tmd"] = 0.2 * math.cos(k)

    m = Master(step=0.01)
    m.add(Src("src", outputs=(Port("v_76"), Port("v_tmd"))))
    m.add(ctrl)
    m.connect("src.v_76", "ctrl.v_76")
    m.connect("src.v_tmd", "ctrl.v_tmd")
    c = np.asarray(m.run(0.3, record=["ctrl.c_cmd"])["ctrl.c_cmd"])
    assert np.all(np.isfinite(c)) and np.all(c[10:] == C_NOMINAL)
    assert set(c[:10]) <= {0.0, 2e5} and len(set(c[:10])) == 2  # the law switched before (not passive already)
    ((t, sig, what, action),) = ctrl.faults
    assert (t, sig, what) == (pytest.approx(0.1), "v_76", "non-finite reading nan") and action.startswith("passive")


# ------------------------------------------------------------------------------------------ spare designs
def test_spare_weights_keep_the_cost_or_refuse():
    from scenarios.predictor_model import spare_weights

    names = ("x_76", "v_76", "x_tmd", "v_tmd")
    assert spare_weights((1.0, 0.0, 0.0, 0.0), [0, 1, 3], names) == (1.0, 0.0, 0.0)  # x_tmd gone: Q kept
    with pytest.raises(ScenarioError, match="training.spare: the design's cost weighs x_76; a design without it"):
        spare_weights((1.0, 0.0, 0.0, 0.0), [1, 2, 3], names)
    acc = ("a_50", "a_75", "a_tmd", "stroke", "stroke_velocity")
    # a lost floor accelerometer's weight moves to the highest one kept; the TMD's acceleration is not a floor's
    assert spare_weights((0.0, 1.0, 0.0, 0.0, 0.0), [0, 2, 3, 4], acc) == (1.0, 0.0, 0.0, 0.0)
    assert spare_weights((0.5, 1.0, 0.0, 0.0, 0.0), [0, 2, 3, 4], acc) == (1.5, 0.0, 0.0, 0.0)
    with pytest.raises(ScenarioError, match="the design's cost weighs a_75"):
        spare_weights((0.0, 1.0, 0.0, 0.0, 0.0), [2, 3, 4], acc)  # no floor accelerometer left


@pytest.mark.parametrize("spare, match", [
    ('["v_76"]', r"training.spare\[0\]: expected one of x_76, x_tmd \(the signals v_76, v_tmd make the stroke "
                 r"velocity of the clip law and cannot be spared\), got 'v_76'"),
    ('["x_75"]', r"training.spare\[0\]: expected one of the measured signals x_76, v_76, x_tmd, v_tmd, got 'x_75'"),
    ('["x_tmd", "x_tmd"]', r"training.spare: expected distinct signals"),
    ('["x_76"]', r"training.spare: controllers.lq.Q weighs x_76: a design without it has no measured cost"),
])
def test_bad_spares(spare, match):
    with pytest.raises(ScenarioError, match=match):
        parse(GUARDED + f'[[controllers]]\nkind = "lq"\n[training]\nspare = {spare}\n')
    assert parse(GUARDED + '[training]\nspare = ["x_tmd"]\n').training.spare == ("x_tmd",)


def test_the_spare_check_is_the_spare_designs_cost_rule():
    # check_training_load asks spare_weights what each spare design (the model without one signal) would weigh:
    # two floor accelerometers may both be spared (each design keeps the other one), the only one may not
    from scenarios import load as load_scenario

    base = load_scenario("benchmark76-accelerometers")
    both = base.replace(training=dataclasses.replace(base.training, spare=("a_50", "a_75")))
    assert both.training.spare == ("a_50", "a_75")
    one = GUARDED.replace('[[controllers]]\nkind = "groundhook"\n', "").replace("[sensors]\nnoise_std = 1e-4\n", '[sensors]\nsignals = ["a_76", "a_tmd", "stroke_velocity"]\n'
                          '[sensors.models.a_tmd]\nlatency = 0.01\n[sensors.models.a_76]\nlatency = 0.01\n')
    lq = '[[controllers]]\nkind = "lq"\nQ = [1.0, 0.0, 0.0]\n'
    assert parse(one + lq).sensor_names == ("a_76", "a_tmd", "stroke_velocity")
    with pytest.raises(ScenarioError, match=r"training.spare: controllers.lq.Q weighs a_76: a design without it has "
                                            r"no measured cost"):
        parse(one + lq + '[training]\nspare = ["a_76"]\n')


def test_a_predictor_controller_goes_on_with_its_spare_design():
    """PredictorDamping.on_fault: the design without the failed signal takes over, reading the others only (a NaN
    in the failed one never enters its state or its known input)."""
    from masmpc.predictor import LinearPredictor
    from scenarios.controllers.predictive import PredictorDamping

    names = ("x_76", "v_76", "x_tmd", "v_tmd")
    full = LinearPredictor(A=np.zeros((2, 4, 4)), B=np.zeros((2, 4, 1)), noise_cov=np.eye(4), dt=0.1)
    part = LinearPredictor(A=np.zeros((3, 3, 3)), B=np.zeros((3, 3, 1)), noise_cov=np.eye(3), dt=0.1)
    seen = []

    def law_full(z, y):
        return 1.5e5

    def law_part(z, y):
        seen.append(z.copy())
        return 0.5e5

    ctrl = PredictorDamping("ctrl", full, law_full, sensors=names, c_nominal=1e5, c_min=0.0, c_max=2e5,
                            sv_weights=[0.0, -1.0, 0.0, 1.0])
    ctrl.add_spare("x_76", part, law_part, [1, 2, 3])
    ctrl.switch_on(0.0, 1e5)
    ctrl.guard(flat_steps=1000)

    class Src(PythonComponent):
        def initialize(self, t):
            self.do_step(t - 0.05, 0.05)

        def do_step(self, t, h):
            k = int(round((t + h) / 0.05))
            self.y["x_76"] = math.nan if k >= 20 else 0.01 * math.sin(k)
            for i, n in enumerate(names[1:]):
                self.y[n] = 0.1 * math.cos(k + i)

    m = Master(step=0.05)
    m.add(Src("src", outputs=tuple(Port(n) for n in names)))
    m.add(ctrl)
    for n in names:
        m.connect(f"src.{n}", f"ctrl.{n}")
    c = np.asarray(m.run(2.0, record=["ctrl.c_cmd"])["ctrl.c_cmd"])
    assert np.all(c[2:20] == 1.5e5) and np.all(c[20:][::2] == 0.5e5)  # the spare's law from the NaN on
    ((t, sig, what, action),) = ctrl.faults
    assert sig == "x_76" and what == "non-finite reading nan" and "v_76, x_tmd, v_tmd (order 3)" in action
    assert seen and all(z.shape == (3 * 3 + 2,) and np.all(np.isfinite(z)) for z in seen)
    from scenarios.controller_export import controller_design

    ctrl.gain = np.zeros(2 * 4 + 1)
    design = controller_design(ctrl)  # after the switch: still the main design's (the FMU has no spares)
    assert design.order == 2 and "spares in the package: x_76" in design.provenance["not exported"]
    ctrl.initialize(0.0)  # a new run starts with the main design again
    assert ctrl.predictor is full and ctrl.faults == []
