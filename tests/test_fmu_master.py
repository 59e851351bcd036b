"""Tests of fmu.Master with FMUs built from tests/fmu_sources (FMI 2.0 and 3.0) and Python components."""

import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
import scipy.linalg

sys.path.insert(0, str(Path(__file__).parent))

from fmu_testlib import MODELS, build_test_fmu  # noqa: E402

from fmu import (  # noqa: E402
    CosimError,
    FMUComponent,
    Master,
    Port,
    PythonComponent,
    TopologyError,
)

# Tolerance for "same computation, different float rounding": the FMU's closed-form ZOH map against
# scipy's expm differ by a few ulps per step; over a few hundred steps of a stable loop with states of
# order 0.1 that stays below 1e-14, so 1e-12 fails on any real semantic difference (one step of delay
# changes x by ~1e-3).
ATOL = 1e-12


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("fmus")
    out = {}
    for v in ("2.0", "3.0"):
        for name in ("spring_mass", "pi", "gain", "counter"):
            out[name, v] = build_test_fmu(name, d, fmi_version=v)
    return out


def _p(name):
    return {v.name: v.start for v in MODELS[name].variables if v.causality == "parameter"}


def zoh(m, k, c, h):
    A = np.array([[0.0, 1.0], [-k / m, -c / m]])
    B = np.array([[0.0], [1.0 / m]])
    M = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, 3))]]) * h)
    return M[:2, :2], M[:2, 2]


# ---- single FMU against fmpy.simulate_fmu ----------------------------------------------------------
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_single_fmu_matches_simulate_fmu(fmus, version):
    path = fmus["spring_mass", version]
    params = {"c": 0.5, "x0": 0.2, "F": 1.5}
    m = Master(0.01)
    m.add(FMUComponent("plant", path, parameters=params))
    rec = m.run(2.0, record=["plant.x", "plant.v"])
    ref = fmpy.simulate_fmu(str(path), stop_time=2.0, output_interval=0.01, start_values=params)
    assert rec.success and len(rec) == len(ref) == 201
    np.testing.assert_allclose(rec.time, ref["time"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec["plant.x"], ref["x"], rtol=0, atol=ATOL)
    np.testing.assert_allclose(rec["plant.v"], ref["v"], rtol=0, atol=ATOL)
    assert rec.units["plant.x"] == "m"
    assert abs(rec["plant.x"][-1] - rec["plant.x"][0]) > 1e-3  # the response actually moves


# ---- two-FMU loop against the analytic discrete-time result ----------------------------------------
def expected_loop(scheme, plant_first, n, H, n_sub):
    p, c = _p("spring_mass"), _p("pi")
    Ad, Bd = zoh(p["m"], p["k"], p["c"], H / n_sub)
    s = np.array([p["x0"], p["v0"]])
    integral, u = 0.0, c["u0"]
    xs, us = [s.copy()], [u]

    def plant(s, u):
        for _ in range(n_sub):
            s = Ad @ s + Bd * u
        return s

    def ctrl(y, integral):
        e = c["r"] - y
        integral += H * e
        return c["kp"] * e + c["ki"] * integral, integral

    for _ in range(n):
        if scheme == "jacobi":
            s_new = plant(s, u)
            u, integral = ctrl(s[0], integral)
            s = s_new
        elif plant_first:
            s = plant(s, u)
            u, integral = ctrl(s[0], integral)
        else:
            u, integral = ctrl(s[0], integral)
            s = plant(s, u)
        xs.append(s.copy())
        us.append(u)
    return np.array(xs), np.array(us)


@pytest.mark.parametrize("scheme, plant_first, plant_step, versions", [
    ("jacobi", True, None, ("2.0", "2.0")),
    ("gauss-seidel", True, None, ("2.0", "2.0")),
    ("gauss-seidel", False, None, ("2.0", "2.0")),
    ("jacobi", True, 0.002, ("3.0", "2.0")),
    ("gauss-seidel", True, 0.002, ("3.0", "3.0")),
    ("gauss-seidel", False, 0.002, ("2.0", "3.0")),
], ids=["jacobi", "gs-plant-first", "gs-ctrl-first", "jacobi-multirate-fmi3", "gs-multirate-fmi3",
        "gs-ctrl-first-multirate-mixed"])
def test_closed_loop_matches_analytic(fmus, scheme, plant_first, plant_step, versions):
    H, T = 0.01, 3.0
    order = ["plant", "ctrl"] if plant_first else ["ctrl", "plant"]
    m = Master(H, scheme=scheme, order=order if scheme == "gauss-seidel" else None)
    m.add(FMUComponent("plant", fmus["spring_mass", versions[0]], step=plant_step))
    m.add(FMUComponent("ctrl", fmus["pi", versions[1]]))
    m.connect("plant.x", "ctrl.y")
    m.connect("ctrl.u", "plant.F")
    rec = m.run(T, record=["plant.x", "plant.v", "ctrl.u", "plant.F"])
    n_sub = 1 if plant_step is None else round(H / plant_step)
    xs, us = expected_loop(scheme, plant_first, round(T / H), H, n_sub)
    np.testing.assert_allclose(rec["plant.x"], xs[:, 0], rtol=0, atol=ATOL)
    np.testing.assert_allclose(rec["plant.v"], xs[:, 1], rtol=0, atol=ATOL)
    np.testing.assert_allclose(rec["ctrl.u"], us, rtol=0, atol=ATOL * 1e3)  # u ~ kp x: 20x larger, and I
    np.testing.assert_array_equal(rec["plant.F"], rec["ctrl.u"])  # a connected input is its source
    assert np.ptp(rec["ctrl.u"]) > 0.5  # the controller acts (u of order kp (r - x0) = -1 N)


def test_schemes_differ(fmus):
    # guards the analytic test: the three orderings must give different trajectories
    xs = [expected_loop(s, pf, 100, 0.01, 1)[0][:, 0] for s, pf in
          [("jacobi", True), ("gauss-seidel", True), ("gauss-seidel", False)]]
    assert min(np.max(np.abs(a - b)) for a, b in [(xs[0], xs[1]), (xs[0], xs[2]), (xs[1], xs[2])]) > 1e-4


def test_default_gauss_seidel_order_breaks_cycle_by_insertion(fmus):
    m = Master(0.01)
    m.add(FMUComponent("ctrl", fmus["pi", "2.0"]))
    m.add(FMUComponent("plant", fmus["spring_mass", "2.0"]))
    m.connect("plant.x", "ctrl.y")
    m.connect("ctrl.u", "plant.F")
    assert m.stepping_order() == ["ctrl", "plant"]
    m2 = Master(0.01)
    m2.add(FMUComponent("src", fmus["counter", "2.0"]))
    m2.add(FMUComponent("a", fmus["gain", "2.0"]))
    m2.add(FMUComponent("b", fmus["gain", "2.0"]))
    m2.connect("a.y", "b.u")
    m2.connect("src.y", "a.u")
    assert m2.stepping_order() == ["src", "a", "b"]  # topological, not insertion order


# ---- multi-rate timing -------------------------------------------------------------------------------
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_multirate_step_counts_and_times(fmus, version):
    H, T = 0.01, 1.0
    steps = {"fast": 0.001, "mid": 0.0025, "slow": None}
    m = Master(H, scheme="jacobi")
    for name, h in steps.items():
        m.add(FMUComponent(name, fmus["counter", version], step=h))
    rec = m.run(T, record=[f"{n}.{s}" for n in steps for s in ("n", "t_last", "t_sum", "h_last")], every=0.1)
    np.testing.assert_array_equal(rec.time, (10 * np.arange(11)) * H)  # t = k H, k integer: exact
    for name, h in steps.items():
        h_eff = H if h is None else h
        n_sub = round(H / h_eff)
        np.testing.assert_array_equal(rec[f"{name}.n"], n_sub * 10 * np.arange(11))
        assert rec[f"{name}.n"].dtype == np.int64
        # communication points t = k H + j h, by multiplication: exact float equality
        pts = [k * H + j * h_eff for k in range(100) for j in range(n_sub)]
        assert rec[f"{name}.t_last"][-1] == pts[-1]
        total = 0.0
        for t in pts:  # same summation order as the FMU
            total += t
        assert rec[f"{name}.t_sum"][-1] == total
        assert rec[f"{name}.h_last"][-1] == h_eff
    # accumulating t += h would have drifted: 1000 additions of 0.001 are not 0.999
    acc = 0.0
    for _ in range(999):
        acc += 0.001
    assert acc != 99 * 0.01 + 9 * 0.001


def test_step_must_divide_macro_step(fmus):
    m = Master(0.01)
    with pytest.raises(TopologyError, match=r"component 'c'.*0.003 s does not divide the macro step 0.01 s"):
        m.add(FMUComponent("c", fmus["counter", "2.0"], step=0.003))
    with pytest.raises(TopologyError, match="positive multiple of the macro step"):
        m.add(FMUComponent("ok", fmus["counter", "2.0"], step=0.005))
        m.run(0.015)
    with pytest.raises(TopologyError, match="every = 0.015"):
        m.run(0.1, every=0.015)


# ---- types ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_integer_and_boolean_parameters_and_transfer(fmus, version):
    f = fmus["counter", version]
    m = Master(0.01, scheme="gauss-seidel")
    m.add(FMUComponent("a", f, parameters={"increment": 3}))
    m.add(FMUComponent("b", f))
    m.add(FMUComponent("off", f, parameters={"enabled": False, "scale": 2.0}))
    m.connect("a.n", "b.ui")        # Integer -> Integer
    m.connect("a.yb", "b.ub")       # Boolean -> Boolean
    rec = m.run(0.1, record=["a.n", "b.yi", "b.yb", "a.yb", "off.n"])
    np.testing.assert_array_equal(rec["a.n"], 3 * np.arange(11))
    np.testing.assert_array_equal(rec["b.yi"][1:], 3 * np.arange(1, 11))  # b steps after a (GS)
    assert rec["a.yb"].dtype == bool and rec["a.yb"].all()  # yb = not ub = not False
    assert not rec["b.yb"][1:].any()                           # not a.yb
    np.testing.assert_array_equal(rec["off.n"], 0)


@pytest.mark.parametrize("params, match", [
    ({"increment": 1.5}, r"'increment' is Integer .*got float 1.5"),
    ({"enabled": 1}, r"'enabled' is Boolean .*got int"),
    ({"scale": "x"}, r"'scale' is Real"),
    ({"scal": 1.0}, r"no variable 'scal'; close matches: scale"),
    ({"fail_at": (1.0, "ms")}, r"unit 'ms' given, the variable's unit is 's'"),
])
def test_bad_parameters(fmus, params, match):
    with pytest.raises(TopologyError, match=match):
        FMUComponent("c", fmus["counter", "2.0"], parameters=params)


# ---- Python components, vectors, feedthrough -------------------------------------------------------------
class Ramp(PythonComponent):
    """Vector source F(t) = w t (w = 1, 2, 3) computed at the end of each step."""

    outputs = (Port("F", size=3, unit="N"),)

    def do_step(self, t, h):
        self.y["F"] = np.array([1.0, 2.0, 3.0]) * (t + h)


class Sum3(PythonComponent):
    """Scalar inputs F_1..F_3 (a vector connection target); feedthrough output s = sum."""

    inputs = (Port("F_1", unit="N"), Port("F_2", unit="N"), Port("F_3", unit="N"))
    outputs = (Port("s", unit="N"),)
    feedthrough = {"s": ("F_1", "F_2", "F_3")}

    def compute_outputs(self, t):
        self.y["s"] = self.u["F_1"] + self.u["F_2"] + self.u["F_3"]


@pytest.mark.parametrize("scheme", ["jacobi", "gauss-seidel"])
def test_vector_connection_and_feedthrough_consistency(fmus, scheme):
    m = Master(0.01, scheme=scheme)
    m.add(Ramp("ramp"))
    m.add(Sum3("sum"))
    m.add(FMUComponent("g", fmus["gain", "3.0"], parameters={"k": 0.5}))
    m.connect("ramp.F", "sum.F")      # vector: F[1..3] -> F_1..F_3
    m.connect("sum.s", "g.u")
    rec = m.run(0.2, record=["ramp.F", "sum.F", "sum.s", "g.y"])
    assert rec["ramp.F"].shape == (21, 3) and rec["sum.s"].shape == (21,)
    np.testing.assert_allclose(rec["ramp.F"], np.outer(rec.time, [1, 2, 3]), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(rec["sum.F"], rec["ramp.F"])
    # feedthrough outputs are consistent with their inputs at every recorded instant, in both schemes
    np.testing.assert_allclose(rec["sum.s"], 6 * rec.time, rtol=0, atol=1e-14)
    np.testing.assert_allclose(rec["g.y"], 3 * rec.time, rtol=0, atol=1e-14)


def test_python_component_declarations():
    with pytest.raises(TopologyError, match="no parameter 'kk'"):
        Sum3("s", parameters={"kk": 1})
    with pytest.raises(TopologyError, match="feedthrough"):
        PythonComponent("p", inputs=(Port("u"),), outputs=(Port("y"),), feedthrough={"y": ("v",)})
    with pytest.raises(TopologyError, match=r"start value of port 'F' must be a scalar or shape \(3,\)"):
        Ramp("r", start_values={"F": [1.0, 2.0]})
    with pytest.raises(TopologyError, match="without '.'"):
        Ramp("a.b")


# ---- algebraic loops and bad connections, rejected before anything runs -----------------------------------
def test_algebraic_loop_is_reported(fmus, monkeypatch):
    extracted = []
    real = fmpy.extract
    monkeypatch.setattr(fmpy, "extract", lambda *a, **k: extracted.append(a) or real(*a, **k))
    m = Master(0.01)
    m.add(FMUComponent("g1", fmus["gain", "2.0"]))
    m.add(FMUComponent("g2", fmus["gain", "3.0"]))
    m.add(FMUComponent("plant", fmus["spring_mass", "2.0"]))
    m.connect("g1.y", "g2.u")
    m.connect("g2.y", "g1.u")
    with pytest.raises(TopologyError, match=r"algebraic loop .*g1\.y -> g2\.u -> g2\.y -> g1\.u -> g1\.y"
                                            r" \(components: g1, g2\)"):
        m.run(0.1)
    assert extracted == []  # nothing was instantiated


def test_loop_through_state_is_not_algebraic(fmus):
    m = Master(0.01)
    m.add(FMUComponent("g", fmus["gain", "2.0"], parameters={"k": -1.0}))
    m.add(FMUComponent("plant", fmus["spring_mass", "2.0"]))
    m.connect("plant.x", "g.u")
    m.connect("g.y", "plant.F")
    # only feedthrough outputs constrain the exchange: g (y = k u) must be refreshed before plant.F is set
    assert m.exchange_order() == ["g", "plant"]
    rec = m.run(0.05, record=["g.y", "plant.x"])
    np.testing.assert_array_equal(rec["g.y"], -rec["plant.x"])


@pytest.mark.parametrize("src, dst, match", [
    ("nope.x", "ctrl.y", r"unknown component 'nope' in 'nope.x'; components: plant, ctrl, cnt, ramp, sum"),
    ("plant.xx", "ctrl.y", r"component 'plant': no variable 'xx' .*close matches: x"),
    ("cnt.n", "plant.F", r"type mismatch: 'cnt.n' is Integer, 'plant.F' is Real"),
    ("plant.x", "plant.F", r"unit mismatch: 'plant.x' is in 'm', 'plant.F' in 'N'"),
    ("ctrl.u", "plant.x", r"'plant.x' is an output, not an input"),
    ("plant.F", "ctrl.y", r"'plant.F' is an input, not an output"),
    ("ramp.F", "plant.F", r"size mismatch: 'ramp.F' has 3 element\(s\), 'plant.F' has 1"),
    ("plant.x", "ctrl", r"signal must be 'component.variable', got 'ctrl'"),
])
def test_bad_connections_are_rejected(fmus, src, dst, match):
    m = Master(0.01)
    m.add(FMUComponent("plant", fmus["spring_mass", "2.0"]))
    m.add(FMUComponent("ctrl", fmus["pi", "2.0"]))
    m.add(FMUComponent("cnt", fmus["counter", "2.0"]))
    m.add(Ramp("ramp"))
    m.add(Sum3("sum"))
    with pytest.raises(TopologyError, match=match):
        m.connect(src, dst)
    assert m.connections == ()


class TwoWay(PythonComponent):
    """in1 -> out1 direct; in2 only reaches the state, out2 is state-only."""

    inputs = (Port("in1"), Port("in2"))
    outputs = (Port("out1"), Port("out2"))
    feedthrough = {"out1": ("in1",)}


def test_component_level_feedthrough_cycle_without_algebraic_loop_is_reported():
    m = Master(0.01)
    m.add(TwoWay("a"))
    m.add(Sum3("b"))
    m.connect("a.out1", "b.F_1")
    m.connect("b.s", "a.in2")  # a.in2 does not reach a.out1: no port-level loop
    with pytest.raises(TopologyError, match=r"components a, b feed each other .*no port-level algebraic loop"):
        m.run(0.1)


@pytest.mark.parametrize("kw, match", [
    ({"step": -0.01}, "step must be a positive finite float"),
    ({"step": 0.01, "scheme": "newton"}, "scheme must be 'jacobi' or 'gauss-seidel', got 'newton'"),
])
def test_bad_master_arguments(kw, match):
    with pytest.raises(TopologyError, match=match):
        Master(**kw)


def test_bad_run_arguments():
    m = Master(0.01)
    with pytest.raises(TopologyError, match="no components"):
        m.run(0.1)
    m.add(Ramp("r"))
    m.add(Sum3("s"))
    with pytest.raises(TopologyError, match="on_error must be 'raise' or 'return'"):
        m.run(0.1, on_error="ignore")
    m2 = Master(0.01, order=["r"])
    m2.add(Ramp("r"))
    m2.add(Sum3("s"))
    with pytest.raises(TopologyError, match=r"order must list every component once: expected \['r', 's'\]"):
        m2.run(0.1)


def test_input_driven_twice_is_rejected(fmus):
    m = Master(0.01)
    m.add(FMUComponent("ctrl", fmus["pi", "2.0"]))
    m.add(FMUComponent("p1", fmus["spring_mass", "2.0"]))
    m.add(FMUComponent("p2", fmus["spring_mass", "2.0"]))
    m.connect("p1.x", "ctrl.y")
    with pytest.raises(TopologyError, match=r"input 'ctrl.y' is already driven by 'p1.x'; cannot also connect 'p2.x'"):
        m.connect("p2.x", "ctrl.y")
    with pytest.raises(TopologyError, match="already added"):
        m.add(FMUComponent("ctrl", fmus["pi", "2.0"]))


# ---- failures ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_failing_fmu_raises_with_partial_recording(fmus, version, monkeypatch):
    dirs = []
    real = fmpy.extract
    monkeypatch.setattr(fmpy, "extract", lambda *a, **k: dirs.append(real(*a, **k)) or dirs[-1])
    m = Master(0.01)
    m.add(FMUComponent("plant", fmus["spring_mass", version]))
    m.add(FMUComponent("bad", fmus["counter", version], step=0.005, parameters={"fail_at": 0.5}))
    with pytest.raises(CosimError) as info:
        m.run(1.0, record=["plant.x", "bad.n"], every=0.1)
    err = info.value
    assert err.component == "bad" and err.time == 0.5
    assert f"fmi{version[0]}Error" in err.reason and "model_step failed at t=0.5" in err.reason
    assert str(err).startswith("component 'bad' failed at t=0.5 s: ")
    rec = err.recording
    assert not rec.success and rec.error is err
    np.testing.assert_allclose(rec.time, 0.1 * np.arange(6), atol=1e-15)  # samples up to t = 0.5
    np.testing.assert_array_equal(rec["bad.n"], 20 * np.arange(6))
    assert len(dirs) == 2 and not any(Path(d).exists() for d in dirs)  # both FMUs cleaned up
    assert all(c._fmu is None for c in m.components.values())


class Exploder(PythonComponent):
    outputs = (Port("y"),)
    parameters = {"at": 0.3}

    def do_step(self, t, h):
        if t >= self.p.at:
            raise ZeroDivisionError("boom")
        self.y["y"] = t


def test_failing_python_component_returns_partial_recording(fmus):
    m = Master(0.01)
    m.add(FMUComponent("plant", fmus["spring_mass", "2.0"]))
    m.add(Exploder("x", step=0.005))
    rec = m.run(1.0, record=["x.y", "plant.x"], on_error="return")
    assert not rec.success and isinstance(rec.error, CosimError)
    assert rec.error.component == "x" and rec.error.time == pytest.approx(0.3, abs=1e-15)
    assert "ZeroDivisionError: boom" in rec.message
    assert isinstance(rec.error.__cause__, ZeroDivisionError)
    assert rec.time[-1] == pytest.approx(0.3) and len(rec) == 31
    # the master can run again after a failure (everything was freed)
    rec2 = m.run(0.1, record=["plant.x"])
    assert rec2.success and len(rec2) == 11


# ---- FMU state -----------------------------------------------------------------------------------------
class StateProbe(PythonComponent):
    """Saves the plant state at save_at and restores it at restore_at (rollback)."""

    outputs = (Port("done"),)
    parameters = {"save_at": 0.1, "restore_at": 0.2}

    def __init__(self, name, plant, **kw):
        super().__init__(name, **kw)
        self.plant = plant
        self.saved = None

    def do_step(self, t, h):
        if abs(t + h - self.p.save_at) < 1e-12:
            self.saved = self.plant.get_state()
        if abs(t + h - self.p.restore_at) < 1e-12:
            self.plant.set_state(self.saved)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_get_set_state_rolls_back(fmus, version):
    plant = FMUComponent("plant", fmus["spring_mass", version])
    m = Master(0.01, order=["plant", "probe"])
    m.add(plant)
    m.add(StateProbe("probe", plant))
    rec = m.run(0.3, record=["plant.x"])
    x = rec["plant.x"]
    # after the restore at t = 0.2 the plant repeats its trajectory from t = 0.1: x(0.2 + s) = x(0.1 + s)
    np.testing.assert_array_equal(x[21:31], x[11:21])
    assert abs(x[20] - x[10]) > 1e-4  # it had moved on before the rollback
    with pytest.raises(CosimError, match="not instantiated"):
        plant.get_state()


# ---- recording ------------------------------------------------------------------------------------------
def test_recording_files(fmus, tmp_path, monkeypatch):
    m = Master(0.01)
    m.add(FMUComponent("c", fmus["counter", "2.0"]))
    m.add(Ramp("ramp"))
    rec = m.run(0.05, record=["c.n", "ramp.F", "c.yb"])
    rec.to_csv(tmp_path / "r.csv")
    lines = (tmp_path / "r.csv").read_text().splitlines()
    assert lines[0] == "time,c.n,ramp.F[1],ramp.F[2],ramp.F[3],c.yb" and len(lines) == 7
    np.testing.assert_allclose(np.loadtxt(tmp_path / "r.csv", delimiter=",", skiprows=1)[:, 4], 3 * rec.time)
    rec.to_npz(tmp_path / "r.npz")
    back = type(rec).from_npz(tmp_path / "r.npz")
    assert back.names == rec.names and back.units == rec.units and back.success
    for k in rec.names:
        np.testing.assert_array_equal(back[k], rec[k])
    with pytest.raises(KeyError, match="was not recorded"):
        rec["c.t_sum"]
    with pytest.raises(ValueError):
        rec.time[0] = 1.0  # read-only
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match="needs pandas"):
        rec.to_pandas()


def test_progress_bar_only_on_tty():
    import io

    from fmu.progress import ProgressBar

    class Tty(io.StringIO):
        def isatty(self):
            return True

    s = Tty()
    bar = ProgressBar(10, 1.0, stream=s, min_interval=0.0)
    for k in range(1, 11):
        bar.update(k, k * 0.1)
    bar.close()
    assert "100.0 %" in s.getvalue() and s.getvalue().endswith("\n")
    plain = io.StringIO()
    bar = ProgressBar(10, 1.0, stream=plain, min_interval=0.0)
    bar.update(10, 1.0)
    bar.close()
    assert plain.getvalue() == ""
