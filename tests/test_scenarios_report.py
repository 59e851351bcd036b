"""Figures and rerun recordings of runs of the 76-storey building (scenarios.report)."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread
from rerun.chunk import RrdReader

import structures as st
from scenarios.criteria import BenchmarkResponses, benchmark_criteria
from scenarios.errors import ScenarioError
from scenarios.report import FIGURE_NAMES, RunRecord, read_rrd_entities, write_figures, write_rrd

N = 2000  # samples
DT = 0.01  # s
TIME = np.arange(N) * DT
FLOORS = np.arange(1, 77)
SHAPE = (FLOORS / 76.0) ** 1.5  # first-mode-like: amplitude grows with height
RERUN = Path(sys.executable).with_name("rerun")


def _run(label, amp, *, device=True, t=TIME, f=0.16):
    """Floors sway at ``f`` Hz with roof amplitude ``amp`` m; accelerations are the exact second
    derivative; the device signals are a rectified sine (damping) and half the roof motion (stroke)."""
    w = 2 * np.pi * f
    x = amp * np.sin(w * t)[:, None] * SHAPE
    extra = {}
    if device:
        extra = {"stroke": 0.5 * x[:, -1], "damping": 1e5 * np.abs(np.sin(0.5 * w * t))}
    return RunRecord(label=label, time=t, displacement=x, acceleration=-(w**2) * x,
                     force=1e4 * np.cos(w * t)[:, None] * SHAPE, **extra)


@pytest.fixture(scope="module")
def runs():
    return [_run("uncontrolled", 0.2, device=False), _run("passive", 0.1), _run("smpc", 0.05)]


@pytest.fixture(scope="module")
def criteria(runs):
    resp = {r.label: BenchmarkResponses(displacement=r.displacement, acceleration=r.acceleration,
                                        stroke=r.stroke, dt=DT) for r in runs}
    return {k: benchmark_criteria(resp[k], resp["uncontrolled"]) for k in ("passive", "smpc")}


def _check_png(path, shape):
    """A readable RGBA PNG of exactly figsize x dpi pixels (savefig without bbox_inches='tight'), with
    more than 1 % non-white pixels: axes, lines and text (a blank canvas has none)."""
    img = imread(path)
    assert img.shape == shape
    assert img.dtype == np.float32 and img.min() >= 0.0 and img.max() <= 1.0
    non_white = np.any(img[..., :3] < 0.95, axis=-1).mean()
    assert non_white > 0.01


def _entity_data(path, entity):
    """Times (ns) and the Scalars of one entity, all its temporal chunks, sorted by time."""
    times, values = [], []
    for ch in RrdReader(path).stream().to_chunks():
        if ch.entity_path == entity and not ch.is_static:
            b = ch.to_record_batch()
            times.append(b.column("sim_time").cast("int64").to_numpy())
            col = b.column("Scalars:scalars")  # list<double>, equally long rows
            values.append(col.flatten().to_numpy().reshape(len(col), -1))
    t, v = np.concatenate(times), np.concatenate(values)
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


# ---------------------------------------------------------------------------------------- figures
def test_write_figures_all(tmp_path, runs, criteria):
    out = tmp_path / "figs" / "nested"  # created, parents included
    paths = write_figures(out, runs, criteria=criteria, skip=5.0, dpi=50)
    assert [p.name for p in paths] == [f"{s}.png" for s in FIGURE_NAMES]
    assert sorted(out.iterdir()) == sorted(paths)
    sizes = {"time_histories": (300, 450), "profiles": (400, 450), "device": (400, 650), "criteria": (225, 450)}
    for p in paths:
        _check_png(p, (*sizes[p.stem], 4))  # figsize (9, 6), (9, 8), (13, 8), (9, 4.5) in at 50 dpi


def test_write_figures_without_device_or_criteria(tmp_path, runs):
    # the bare building alone: no device figure, no criteria figure
    paths = write_figures(tmp_path, runs[:1], dpi=40)
    assert [p.stem for p in paths] == ["time_histories", "profiles"]
    for p in paths:
        assert imread(p).ndim == 3


def test_figures_leave_no_global_state(tmp_path):
    # importing and calling never goes through pyplot: no backend switch, no figure registry to leak
    code = (
        "import sys, numpy as np\n"
        "from scenarios.report import RunRecord, write_figures\n"
        "z = np.outer(np.sin(np.arange(50) * 0.1), np.linspace(0.01, 1, 76))\n"
        "r = RunRecord(label='a', time=np.arange(50) * 0.1, displacement=z, acceleration=z)\n"
        f"for _ in range(3): write_figures({str(tmp_path)!r}, [r], dpi=20)\n"
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).parents[1], timeout=60)


# ---------------------------------------------------------------------------------------- rerun
def test_write_rrd_layout_and_rows(tmp_path, runs):
    path = write_rrd(tmp_path / "sub" / "runs.rrd", runs, recording_id="rec-1", application_id="masmpc-test")
    assert path == tmp_path / "sub" / "runs.rrd" and path.stat().st_size > 0
    rows = read_rrd_entities(path)
    frames = math.ceil(N * DT / 0.1)  # default every=0.1 s: one 3D frame per 10 samples, 200 frames
    expected = {}
    for r in runs:
        for leaf in ("displacement", "acceleration", "force", "roof_displacement", "floor_75_acceleration"):
            expected[f"/runs/{r.label}/{leaf}"] = N
        if r.stroke is not None:
            expected[f"/runs/{r.label}/stroke"] = N
            expected[f"/runs/{r.label}/damping"] = N
        expected[f"/building/{r.label}"] = frames
        expected[f"/building/{r.label}/floors"] = frames
        expected[f"/building/{r.label}/undeformed"] = 0  # static only
    expected["/meta"] = 0
    expected["/__properties"] = 0  # rerun's recording properties (static)
    assert rows == expected
    static = read_rrd_entities(path, static=True)
    assert static["/meta"] >= 1 and static["/building/smpc/undeformed"] == 1
    reader = RrdReader(path)
    (entry,) = reader.recordings()
    assert (entry.application_id, entry.recording_id) == ("masmpc-test", "rec-1")
    assert len(reader.blueprints()) == 1  # the default layout


def test_write_rrd_values_round_trip(tmp_path, runs):
    path = write_rrd(tmp_path / "runs.rrd", runs, every=0.25, blueprint=False)
    assert RrdReader(path).blueprints() == []
    r = runs[1]
    t, x = _entity_data(path, "/runs/passive/displacement")
    # float64 scalars stored as given: exact; sim_time is a duration in integer ns, and 0.01 k s is
    # not exactly representable, so allow 1 ns of rounding
    np.testing.assert_array_equal(x, r.displacement)
    np.testing.assert_allclose(t, r.time * 1e9, rtol=0, atol=1.0)
    _, s = _entity_data(path, "/runs/passive/stroke")
    np.testing.assert_array_equal(s[:, 0], r.stroke)
    # every=0.25 s over 20 s: 80 frames of 76 floors
    assert read_rrd_entities(path)["/building/passive/floors"] == 80


def test_write_rrd_3d_positions(tmp_path, runs):
    path = write_rrd(tmp_path / "runs.rrd", runs, deflection_scale=10.0, every=1.0, heights=np.arange(1, 77) * 4.0)
    for ch in RrdReader(path).stream().to_chunks():
        if ch.entity_path == "/building/smpc/floors" and not ch.is_static:
            b = ch.to_record_batch()
            col = b.column("Points3D:positions")  # list<fixed_size_list<float32, 3>>, 76 per row
            pos = col.flatten().flatten().to_numpy().reshape(len(col), 76, 3)
            t = b.column("sim_time").cast("int64").to_numpy()
            break
    k = np.rint(t / 1e9 / DT).astype(int)  # frame times are sample times
    # float32 positions: 1e-6 relative is the float32 round-off of values up to 304 m
    np.testing.assert_allclose(pos[..., 0], 10.0 * runs[2].displacement[k], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(pos[..., 1], 2 * 0.25 * 304.0)  # third run: y = 2 x 0.25 x roof height
    np.testing.assert_allclose(pos[..., 2], np.broadcast_to(np.arange(1, 77) * 4.0, pos[..., 2].shape))


@pytest.mark.skipif(not RERUN.exists(), reason="rerun CLI not in the venv")
def test_rrd_verify_cli(tmp_path, runs):
    path = write_rrd(tmp_path / "runs.rrd", runs)
    res = subprocess.run([str(RERUN), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "verified without error" in res.stdout + res.stderr


# ---------------------------------------------------------------------------------------- plant
def test_from_plant_response_real_simulation(tmp_path, b76, b76_plant, rng):
    n_steps = 400  # 4 s at 0.01 s
    w = rng.normal(0.0, 2e5, (n_steps, 76))  # N per floor
    tmd = RunRecord.from_plant_response("passive", b76_plant.discretize(0.01).simulate(w, b76_plant.c_nominal))
    bare = RunRecord.from_plant_response("uncontrolled", b76.plant().discretize(0.01).simulate(w, 0.0))
    assert tmd.n_samples == bare.n_samples == n_steps + 1
    assert bare.stroke is None and bare.damping is None
    np.testing.assert_allclose(tmd.damping, b76_plant.c_nominal, rtol=1e-12)  # constant, inside the bounds
    np.testing.assert_array_equal(tmd.force[:-1], w)
    np.testing.assert_array_equal(tmd.force[-1], w[-1])
    assert np.abs(tmd.displacement[:, 75]).max() > 0 and np.abs(tmd.stroke).max() > 0
    paths = write_figures(tmp_path, [bare, tmd], dpi=40)
    assert [p.stem for p in paths] == ["time_histories", "profiles", "device"]
    rows = read_rrd_entities(write_rrd(tmp_path / "plant.rrd", [bare, tmd]))
    assert rows["/runs/passive/stroke"] == rows["/runs/uncontrolled/displacement"] == n_steps + 1
    assert "/runs/uncontrolled/stroke" not in rows
    assert rows["/building/passive"] == 41  # t = 0 .. 4.00 s in 0.1 s bins: 41 frames


def test_from_plant_response_rejects_other_objects():
    with pytest.raises(ScenarioError, match=r"resp must be a structures.PlantResponse, got dict"):
        RunRecord.from_plant_response("a", {})


def test_from_plant_response_rejects_other_buildings(rng):
    model = st.builders.shear_building([1e5] * 3, [1e8] * 3)  # undamped 3-storey building
    resp = model.plant().discretize(0.01).simulate(rng.normal(size=(5, 3)), 0.0)
    with pytest.raises(ScenarioError, match=r"floors 1\.\.76 .* got 3 floors named '1'\.\.'3'"):
        RunRecord.from_plant_response("a", resp)


# ---------------------------------------------------------------------------------------- errors
Z = np.zeros((N, 76))
GOOD = {"label": "a", "time": TIME, "displacement": Z, "acceleration": Z}
BAD_RECORDS = [
    ({"label": ""}, r"label must be a non-empty string .* got ''"),
    ({"label": "a/b"}, r"label must be .* got 'a/b'"),
    ({"label": 3}, r"label must be .* got 3"),
    ({"time": TIME[::-1]}, r"time must be strictly increasing \(s\), got 19\.99 then 19\.98"),
    ({"time": np.zeros((N, 1))}, r"time must have shape \(n,\) with n >= 1 \(s\), got \(2000, 1\)"),
    ({"time": "abc"}, r"time must be an array of numbers, got str"),
    ({"displacement": Z[:, :75]}, r"displacement must have shape \(2000, 76\) \(m, .*got \(2000, 75\)"),
    ({"acceleration": Z[:-1]}, r"acceleration must have shape \(2000, 76\) \(m/s\^2.*got \(1999, 76\)"),
    ({"force": Z.T}, r"force must have shape \(2000, 76\) \(N, .*got \(76, 2000\)"),
    ({"stroke": np.zeros(N + 1)}, r"stroke must have shape \(2000,\) \(m\), got \(2001,\)"),
    ({"damping": np.full(N, np.nan)}, r"'a': damping must be finite, got nan at sample 0"),
    ({"displacement": np.where(np.arange(76) == 75, np.inf, Z)}, r"displacement must be finite, got inf at sample 0, floor 76"),
]


@pytest.mark.parametrize("change, match", BAD_RECORDS, ids=[m[:40] for _, m in BAD_RECORDS])
def test_run_record_invalid(change, match):
    with pytest.raises(ScenarioError, match=match):
        RunRecord(**{**GOOD, **change})


def test_run_record_is_read_only():
    r = RunRecord(**GOOD)
    with pytest.raises(ValueError, match="read-only"):
        r.displacement[0, 0] = 1.0


def _ok():
    return [RunRecord(**GOOD)]


BAD_CALLS = [
    (lambda p: write_figures(p, []), r"runs must be a non-empty sequence of RunRecord, got list of length 0"),
    (lambda p: write_figures(p, RunRecord(**GOOD)), r"runs must be a non-empty sequence of RunRecord, got RunRecord"),
    (lambda p: write_figures(p, [1]), r"runs\[0\] must be a RunRecord, got int"),
    (lambda p: write_figures(p, _ok() * 2), r"runs must have distinct labels, got \['a'\] more than once"),
    (lambda p: write_figures(p, _ok(), heights=np.ones(75)), r"heights must have shape \(76,\) .* got \(75,\)"),
    (lambda p: write_figures(p, _ok(), heights=-np.arange(76.0)), r"heights must be positive and strictly increasing"),
    (lambda p: write_figures(p, _ok(), skip=-1.0), r"skip must be a non-negative finite number \(s\), got -1\.0"),
    (lambda p: write_figures(p, _ok(), skip=20.0), r"skip must leave at least one sample of run 'a': expected less than 19\.99 s, got 20 s"),
    (lambda p: write_figures(p, _ok(), dpi=0), r"dpi must be a positive finite number \(dots per inch\), got 0"),
    (lambda p: write_figures(p, _ok(), criteria={}), r"criteria must be a non-empty mapping .* got dict \(empty\)"),
    (lambda p: write_figures(p, _ok(), criteria={"a": 1.0}), r"criteria\['a'\] must be a BenchmarkCriteria, got float"),
    (lambda p: write_rrd(p / "x.txt", _ok()), r"path must end in '\.rrd', got '.*x\.txt'"),
    (lambda p: write_rrd(p / "x.rrd", _ok(), every=0.0), r"every must be a positive finite number \(s\), got 0\.0"),
    (lambda p: write_rrd(p / "x.rrd", _ok(), deflection_scale=math.nan), r"deflection_scale must be a positive finite number \(-\), got nan"),
    (lambda p: write_rrd(p / "x.rrd", _ok(), recording_id=""), r"recording_id must be a non-empty string, got ''"),
    (lambda p: write_rrd(p / "x.rrd", _ok(), application_id=None), r"application_id must be a non-empty string, got None"),
    (lambda p: write_rrd(p / "x.rrd", _ok(), blueprint=1), r"blueprint must be True or False, got 1"),
    (lambda p: read_rrd_entities(p / "missing.rrd"), r"path must be an existing \.rrd file, got '.*missing\.rrd'"),
]


@pytest.mark.parametrize("call, match", BAD_CALLS, ids=[m[:40] for _, m in BAD_CALLS])
def test_invalid_calls(tmp_path, call, match):
    with pytest.raises(ScenarioError, match=match):
        call(tmp_path)
    assert not (tmp_path / "x.rrd").exists()  # validated before anything is written


def test_read_rrd_entities_rejects_other_files(tmp_path):
    p = tmp_path / "junk.rrd"
    p.write_bytes(b"not a recording" * 10)
    with pytest.raises(ScenarioError, match=r"path must be a rerun recording \(\.rrd\), got '.*junk\.rrd'"):
        read_rrd_entities(p)



def test_command_statistics_of_a_switching_and_a_constant_command():
    from scenarios.report import command_statistics

    t = np.arange(1000) * 0.01  # 10 s
    on_off = np.where((np.arange(1000) // 50) % 2 == 0, 2e5, 0.0)  # 0.5 s at each bound in turn: 19 switches
    z = np.zeros((1000, 76))
    runs = [RunRecord(label="law", time=t, displacement=z, acceleration=z, damping=on_off),
            RunRecord(label="passive", time=t, displacement=z, acceleration=z, damping=np.full(1000, 7e4))]
    law, passive = command_statistics(runs)
    assert law.split() == ["law", "at", "min", "50.0", "%,", "at", "max", "50.0", "%,", "1.90", "switches/s,", "mean",
                           "100.0", "kN", "s/m"]  # 19 switches over 9.99 s
    assert passive == "passive      constant 70.0 kN s/m"
