"""Winds that change and long loads (scenarios/loads/schedule.py, segmented.py, across_wind.py): the schedule, the
segments and their equal-power joins, the streamed record read block by block, its playback and its memory."""

import math
import tracemalloc

import numpy as np
import pytest
import scipy.signal as ss
from scenario_testlib import write_scenario

from fmu import Master
from scenarios import scenario as scn
from scenarios.errors import ScenarioError
from scenarios.loads.across_wind import AcrossWind
from scenarios.loads.base import BuildingGeometry, LoadRecord, parse_load
from scenarios.loads.schedule import Schedule
from scenarios.loads.segmented import STREAMED_ABOVE, SegmentLayout, StreamedLoadRecord
from scenarios.run_master import LoadPlayback

# five floors 40 m apart, 42 m wide: U_H = 26.8 (200 / 10)^0.25 = 56.7 m/s, f_s = 0.135 Hz at the defaults
SMALL = BuildingGeometry(elevations=np.array([40.0, 80.0, 120.0, 160.0, 200.0]), storey_heights=np.full(5, 40.0))
STORM = [[0, 20], [5400, 30], [10800, 20]]


# --------------------------------------------------------------------------- the schedule
def test_schedule_is_piecewise_linear_and_constant_outside():
    s = Schedule(times=(100.0, 200.0, 400.0), values=(20.0, 30.0, 10.0))
    assert s.at(0.0) == 20.0 and s.at(100.0) == 20.0  # constant before the first point
    assert s.at(150.0) == pytest.approx(25.0, rel=1e-15) and s.at(300.0) == pytest.approx(20.0, rel=1e-15)
    assert s.at(400.0) == 10.0 and s.at(1e6) == 10.0  # and after the last
    np.testing.assert_allclose(s.at(np.array([[0.0, 250.0]])), [[20.0, 25.0]], rtol=1e-15)
    assert s.pairs == [[100.0, 20.0], [200.0, 30.0], [400.0, 10.0]] and not s.is_constant
    assert s.describe("m/s") == "[[100, 20], [200, 30], [400, 10]] m/s"
    k = AcrossWind(mean_speed=s)
    assert k.mean_speed_at(150.0) == pytest.approx(25.0) and AcrossWind().mean_speed_at(1e4) == 26.8
    assert k.at(300.0) == AcrossWind(mean_speed=20.0)  # the stationary kind at time t


@pytest.mark.parametrize("value, match", [
    ([[0, 20], [100, 30], [100, 25]], r"load.mean_speed\[2\]: expected strictly increasing times, received 100.0 s "
                                      r"after 100.0 s"),
    ([[0, 20], [50, -3]], r"load.mean_speed\[1\]: expected a finite value > 0 m/s, received -3.0"),
    ([[0, 0]], r"load.mean_speed\[0\]: expected a finite value > 0 m/s, received 0.0"),
    ([[-5, 20]], r"load.mean_speed\[0\]: expected a finite time >= 0 s, received -5.0"),
    ([[0, 20, 3]], r"load.mean_speed\[0\]: expected a pair \[time_s, value\] of numbers, received \[0, 20, 3\]"),
    ([[0, "fast"]], r"load.mean_speed\[0\]: expected a pair .* received \[0, 'fast'\]"),
    ([], r"load.mean_speed: expected a schedule \[\[time_s, value_m/s\], ...\] of at least one pair, received \[\]"),
    ("fast", r"load.mean_speed: expected a finite number in \(0, inf\) m/s, received 'fast'"),  # today's message
], ids=lambda v: str(v)[:40])
def test_bad_schedules_name_the_key_the_expected_and_the_received(value, match):
    with pytest.raises(ScenarioError, match=match):
        parse_load({"kind": "across_wind", "mean_speed": value})


def test_segment_and_join_keys_are_checked():
    with pytest.raises(ScenarioError, match=r"load.join: expected at most segment / 2 = 50 s, received 60.0 s"):
        parse_load({"kind": "across_wind", "segment": 100.0})
    with pytest.raises(ScenarioError, match=r"AcrossWind.join: expected at most segment / 2 = 50 s, received 60.0 s"):
        AcrossWind(segment=100.0)
    with pytest.raises(ScenarioError, match=r"load.join: expected a finite number in \[0, inf\) s, received -1.0"):
        parse_load({"kind": "across_wind", "join": -1.0})
    k = parse_load({"kind": "across_wind", "mean_speed": STORM, "segment": 0.5, "join": 0.0})
    with pytest.raises(ScenarioError, match=r"load.segment: expected at least 10 time steps at dt = 0.1 s, "
                                            r"received 0.5 s"):
        k.check_grid(dt=0.1, duration=100.0)
    AcrossWind(segment=0.5, join=0.0).check_grid(dt=0.1, duration=100.0)  # a short constant record has no segments
    with pytest.raises(ScenarioError, match=r"load.cutoff_frequency: expected at most the Nyquist frequency"):
        AcrossWind(cutoff_frequency=2.0).generate(SMALL, duration=4000.0, dt=0.5, rng=0)  # before any segment
    with pytest.raises(ScenarioError, match=r"AcrossWind.mean_speed: expected a constant speed .* received the "
                                            r"schedule \[\[0, 20\], \[5400, 30\], \[10800, 20\]\] m/s; use at\(t\)"):
        k.shedding_frequency(SMALL)


def test_schedule_parsed_from_a_scenario_file(tmp_path):
    text = f"""
name = "storm"
[load]
kind = "across_wind"
mean_speed = {STORM}
segment = 300.0
join = 30.0
[simulation]
duration = 20.0
warmup = 0.0
[[controllers]]
kind = "passive"
"""
    sc = scn.load(write_scenario(tmp_path, text))
    assert sc.load == AcrossWind(mean_speed=Schedule(times=(0, 5400, 10800), values=(20, 30, 20)), segment=300.0,
                                 join=30.0)
    assert "schedule [[0, 20], [5400, 30], [10800, 20]] m/s at 10 m" in sc.load.describe()
    changed = sc.with_keys({"load.mean_speed": [[0, 22], [600, 31]]})
    assert changed.load.mean_speed == Schedule(times=(0.0, 600.0), values=(22.0, 31.0))
    assert sc.with_keys({"load.mean_speed": 24.0}).load.mean_speed == 24.0  # a number as before
    with pytest.raises(ScenarioError, match=r"load.mean_speed\[1\]: expected strictly increasing times"):
        sc.with_keys({"load.mean_speed": [[10, 22], [5, 31]]})


# --------------------------------------------------------------------------- records
def test_short_constant_records_are_drawn_at_once_as_before():
    # the values of this draw before segments existed (same machine arithmetic: rtol 1e-12 leaves room for a
    # different FFT library's rounding, while another draw or another model differs at the first digit)
    r = AcrossWind().generate(SMALL, duration=STREAMED_ABOVE, dt=0.5, rng=11)
    assert type(r) is LoadRecord and not r.streamed and r.force.shape == (3601, 5)
    np.testing.assert_allclose([r.force[0, 0], r.force[1234, 3], r.force[-1, 4]],
                               [-28880.598139174195, 364717.0919804463, 207784.91360223698], rtol=1e-12)
    assert np.array_equal(r.block(10, 20), r.force[10:20]) and r.block_span(5) == (0, 3601)
    longer = AcrossWind().generate(SMALL, duration=STREAMED_ABOVE + 0.5, dt=0.5, rng=11)
    assert isinstance(longer, StreamedLoadRecord) and longer.streamed and longer.layout.n_segments == 3


def test_segments_follow_the_schedule_and_info_says_where():
    k = AcrossWind(mean_speed=Schedule(times=(0.0, 12000.0), values=(16.0, 32.0)), segment=4000.0)
    r = k.generate(SMALL, duration=12000.0, dt=1.0, rng=0)
    assert r.info["segment_start_s"] == (0.0, 4000.0, 8000.0) and r.info["segment_stop_s"] == (4000.0, 8000.0,
                                                                                                12000.0)
    # each segment at the schedule's speed at its centre (2000, 6000, 10000 s)
    np.testing.assert_allclose(r.info["segment_mean_speed_m_s"], [16 + 16 / 6, 24.0, 32 - 16 / 6], rtol=1e-12)
    assert r.info["segment_strouhal_frequency_hz"][1] == pytest.approx(k.at(6000.0).shedding_frequency(SMALL))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_each_segments_spectral_peak_follows_its_speed(seed):
    # Three 4000 s segments at 18.7, 24 and 29.3 m/s: f_s = St U_H / B moves by 28 % and 22 % from segment to
    # segment. The centroid of the top floor's Welch PSD (512 s Hann windows) over each segment's stationary
    # part is f_s (the Gaussian lift spectrum is symmetric about f_s); over 8 seeds it scattered by 0.8 % (the
    # largest deviation 1.4 %), so 4 % is 5 standard deviations, and a speed taken at a segment's start instead
    # of its centre (2.7 m/s, 11 % in f_s) fails.
    k = AcrossWind(mean_speed=Schedule(times=(0.0, 12000.0), values=(16.0, 32.0)), segment=4000.0)
    r = k.generate(SMALL, duration=12000.0, dt=1.0, rng=seed)
    lay = r.layout
    for i in range(lay.n_segments):
        a, b = lay.piece(i)
        f, p = ss.welch(r.block(a + lay.join_steps, b)[:, -1], fs=1.0, nperseg=512)
        centroid = float((f * p).sum() / p.sum())
        assert centroid == pytest.approx(k.at(lay.centre_time(i)).shedding_frequency(SMALL), rel=0.04), i


def test_equal_power_joins_keep_the_rms():
    # A constant speed in 100 s segments joined over 50 s (the longest join allowed), 40,000 s at 1 s: 399
    # joins. Over independent zero-mean segments cos^2 + sin^2 = 1 keeps the variance sigma_F^2 in the joins;
    # a linear cross-fade would give 2/3 of it over a join and 1/2 in its middle. The variance of a record of
    # length T estimates sigma^2 with a relative standard deviation 1 / sqrt(B_eq T), B_eq = sqrt(2 pi) beta f_s
    # = 0.068 Hz: 2.7 % over the joins (19,950 s) and the stationary parts, 4.7 % over the joins' middle
    # thirds (6,400 s); the tolerances are 4 standard deviations (measured on 6 seeds of the double length:
    # at most 4.6 % and 6 % off).
    k = AcrossWind(segment=100.0, join=50.0)
    r = k.generate(SMALL, duration=40000.0, dt=1.0, rng=4)
    x, lay = r.force[:, -1], r.layout
    fade, rise = lay.weights()
    np.testing.assert_allclose(fade**2 + rise**2, 1.0, rtol=1e-15)
    assert fade[0] > 0.99 and rise[-1] > 0.99  # from one segment to the other, continuously
    join, middle = np.zeros(x.size, bool), np.zeros(x.size, bool)
    for i in range(1, lay.n_segments):
        a = lay.piece(i)[0]
        join[a:a + lay.join_steps] = True
        middle[a + lay.join_steps // 3:a + 2 * lay.join_steps // 3] = True
    sigma2 = k.rms_force(SMALL)[-1] ** 2
    assert np.mean(x[join] ** 2) / sigma2 == pytest.approx(1.0, abs=0.11)
    assert np.mean(x[middle] ** 2) / sigma2 == pytest.approx(1.0, abs=0.19)
    assert np.mean(x[~join] ** 2) / sigma2 == pytest.approx(1.0, abs=0.11)


def test_lazy_reading_equals_the_materialised_record_bit_for_bit():
    k = parse_load({"kind": "across_wind", "mean_speed": STORM, "segment": 300.0, "join": 40.0})
    eager = k.generate(SMALL, duration=3000.0, dt=0.5, rng=5).force
    lazy = k.generate(SMALL, duration=3000.0, dt=0.5, rng=5)
    lay = lazy.layout
    order = [7, 2, 9, 0, 3, 3, 8, 1, 6, 4, 5]  # any order: a piece drawn again, a join's tail drawn again
    assert sorted(set(order)) == list(range(lay.n_segments))
    for i in order:
        a, b = lay.piece(i)
        np.testing.assert_array_equal(lazy.block(a, b), eager[a:b])
    np.testing.assert_array_equal(lazy.block(123, 4567), eager[123:4567])  # across pieces
    assert lazy.block_span(lay.piece(4)[0]) == lay.piece(4) and not lazy.block(0, 5).flags.writeable
    w = lazy.window(1000, 1010)
    assert type(w) is LoadRecord and np.array_equal(w.force, eager[1000:1010])
    # reproducible per seed, another seed another record
    np.testing.assert_array_equal(k.generate(SMALL, duration=3000.0, dt=0.5, rng=np.random.default_rng(5)).force,
                                  eager)
    other = k.generate(SMALL, duration=3000.0, dt=0.5, rng=6).force
    assert np.abs(other - eager).max() > 0.5 * eager.std()


def test_streamed_ground_acceleration_joins_its_segments():
    # the machinery on its own, for a kind of one column (a ground acceleration): unit-variance white segments
    lay = SegmentLayout.of(n_samples=2501, dt=0.1, segment=50.0, join=10.0)
    rng = np.random.default_rng(8)

    def draw(i, seg_rng):
        a, b = lay.drawn(i)
        return seg_rng.standard_normal(b - a) + 10.0 * i  # segment i around 10 i: the joins are visible

    def make():
        return StreamedLoadRecord(kind="test", layout=lay, draw=draw, children=tuple(rng.spawn(lay.n_segments)),
                                  n_columns=1, seismic=True)

    rec = make()
    assert rec.is_seismic and rec.force is None and rec.n_steps == 2501 and lay.n_segments == 5
    whole = rec.ground_acceleration
    assert whole.shape == (2501,) and not whole.flags.writeable
    fade, rise = lay.weights()
    a = lay.piece(2)[0]  # join 2: segment 1 (around 10) fades, segment 2 (around 20) rises
    seg1, seg2 = rec.segment(1), rec.segment(2)
    np.testing.assert_array_equal(whole[a:a + lay.join_steps], fade * seg1[a - lay.drawn(1)[0]:]
                                  + rise * seg2[:lay.join_steps])
    np.testing.assert_array_equal(whole[lay.piece(2)[0] + lay.join_steps:lay.piece(2)[1]],
                                  seg2[lay.join_steps:lay.piece(2)[1] - a])  # the stationary part untouched
    other = make()  # new children: another draw, and read backwards it equals its own whole
    backwards = np.concatenate([other.block(*lay.piece(i)) for i in reversed(range(5))][::-1])
    np.testing.assert_array_equal(backwards, other.ground_acceleration)
    play = LoadPlayback("load", make())
    play._setup(0.0, 250.0)
    play.initialize(0.0)
    play.do_step(100.0, 0.1)
    assert play.y["a_g"] == play.load.block(1001, 1002)[0]
    with pytest.raises(ScenarioError, match=r"block: expected 0 <= start <= stop <= 2501, received 5, 3"):
        rec.block(5, 3)


def test_layout_tiles_the_record():
    lay = SegmentLayout.of(n_samples=10_001, dt=0.1, segment=600.0, join=60.0)  # 1000 s: round(10001 / 6000) = 2
    assert lay.n_segments == 2 and lay.piece(0) == (0, 5700) and lay.piece(1) == (5700, 10_001)
    assert lay.drawn(0) == (0, 6300) and lay.drawn(1) == (5700, 10_001)
    assert lay.centre_time(0) == 300.0 and lay.centre_time(1) == 800.0
    assert [lay.piece_of(k) for k in (0, 5699, 5700, 10_000)] == [0, 0, 1, 1]
    assert lay.held_rows == 10_001  # never more than the record
    with pytest.raises(ScenarioError, match=r"load.join: expected a time in \[0, segment / 2\]"):
        SegmentLayout.of(n_samples=100, dt=0.1, segment=600.0, join=400.0)


# --------------------------------------------------------------------------- playback and memory
def _played_peak(record):
    """Step a LoadPlayback through ``record`` under tracemalloc: (peak bytes, played rows)."""
    tracemalloc.start()
    try:
        play = LoadPlayback("load", record)
        play._setup(0.0, record.n_steps * record.dt)  # what a master does before the first step
        play.initialize(0.0)
        rows = [np.array(play.y["F"])]
        for k in range(record.n_steps - 1):
            play.do_step(k * record.dt, record.dt)
            if k % 997 == 0:
                rows.append(np.array(play.y["F"]))
        return tracemalloc.get_traced_memory()[1], np.array(rows)
    finally:
        tracemalloc.stop()


def test_playback_of_a_long_record_holds_a_few_segments():
    # 6,000 s and 24,000 s at 1 s on 5 floors (0.24 MB and 0.96 MB as whole arrays), 300 s segments joined over
    # 30 s. The playback holds one piece (<= 345 rows, 14 kB) and a join's tail; drawing a segment needs its
    # array and about three complex copies of it (the FFT buffers, 16 bytes a value), and there are fixed costs
    # (the generators, the grids): measured 145 kB and 149 kB. So the peak must not grow with the duration
    # beyond the per-segment bookkeeping (seeds and info, well under 1 kB a segment: measured +4 kB for 60 more
    # segments, against +720 kB for a whole array; bound 5 % of that), and stays under a quarter of the longer
    # record's array (measured 16 %).
    k = AcrossWind(segment=300.0, join=30.0)
    peaks, whole = [], []
    for duration in (6000.0, 24000.0):
        rec = k.generate(SMALL, duration=duration, dt=1.0, rng=2)
        assert rec.streamed
        peak, rows = _played_peak(rec)
        peaks.append(peak)
        whole.append(rec.n_steps * rec.n_columns * 8)
    assert peaks[1] - peaks[0] < 0.05 * (whole[1] - whole[0])
    assert peaks[1] < 0.25 * whole[1]
    # what was played is the record: row k at t_k (the sampled rows)
    again = k.generate(SMALL, duration=24000.0, dt=1.0, rng=2).force
    np.testing.assert_array_equal(rows, again[[0] + [k + 1 for k in range(0, again.shape[0] - 1, 997)]])


def test_a_master_plays_a_streamed_record_as_the_whole_array():
    k = parse_load({"kind": "across_wind", "mean_speed": [[0, 20], [3000, 30]], "segment": 300.0, "join": 40.0})
    m = Master(step=0.5, scheme="jacobi")
    m.add(LoadPlayback("load", k.generate(SMALL, duration=3000.0, dt=0.5, rng=1)))
    played = np.asarray(m.run(stop_time=3000.0, record=["load.F"], every=0.5)["load.F"])
    np.testing.assert_array_equal(played, k.generate(SMALL, duration=3000.0, dt=0.5, rng=1).force)


def test_memory_estimate_counts_a_streamed_load_by_what_it_holds(tmp_path):
    text = """
name = "long"
[load]
kind = "across_wind"
[simulation]
duration = {duration}
warmup = 0.0
dt = 0.1
[[controllers]]
kind = "passive"
"""
    short = scn.load(write_scenario(tmp_path, text.format(duration=1800.0)))
    long = scn.load(write_scenario(tmp_path, text.format(duration=7200.0)))
    n_short, n_long = 18_001, 72_001
    # the recordings grow with the rows; the load's 76 columns are counted per held row: all 18,001 rows of
    # the record drawn at once, at most two 660 s segments plus a join (13,800 rows at 0.1 s) of the streamed one
    per_row = (short.memory_estimate - 8 * n_short * 76) / n_short  # the recorded columns' bytes per row
    held = AcrossWind().held_samples(duration=7200.0, dt=0.1)
    assert held == 2 * 6600 + 600
    assert long.memory_estimate == pytest.approx(per_row * n_long + 8 * 76 * held, rel=1e-12)
    assert math.isclose(short.load.held_samples(duration=1800.0, dt=0.1), n_short)
    # the bound of any length without walking its segments (the memory check of a 1e12 s scenario is instant)
    assert AcrossWind().held_samples(duration=1e12, dt=1e-6) == 2 * 660e6 + 60e6
