"""The paper's SATMD example run short (``masmpc reproduce satmd``, one seed): the paper's weight units switch the
control off; rows, figures and the per-seed table."""

from __future__ import annotations

import csv

import pytest

from scenarios.reproduce.satmd import run_satmd

UNITS = "paper's SMPC, R_u = R_du = 0.1 per (N s/m)^2 (the paper's units)"


SCALED = "paper's SMPC, R_u = R_du = 0.1 on u / half-range (corrected)"


def test_short_satmd_run_paper_units_switch_control_off(tmp_path):
    # one seed, short runs: 10 s warm-up, 200 s training, 2 s evaluated; lq and smpc left out (their gate alone
    # costs longer than this test may take; the default run has them)
    res = run_satmd(seeds=1, out=tmp_path, duration=2.0, training=200.0, warmup=10.0, others=("clipped_lqg",))
    assert res.name == "satmd" and res.seeds == 1
    for title in (UNITS, SCALED):
        for q in ("RMS x_76 / passive", "RMS a_75 / passive", "RMS x_76 / uncontrolled", "J1", "J3"):
            row = res.row(f"{title}: {q}")
            assert row.ours_text is None and row.ours_mean > 0
    # R_u = 0.1 per (N s/m)^2 switches the control off: the damping stays at the tuned value to
    # below 1 N s/m (1.4e-5 of it), so the roof response equals the passive TMD's to far better than 1e-6
    assert res.row(f"{UNITS}: RMS damping departure (N s/m)").ours_mean < 1.0
    assert res.row(f"{UNITS}: RMS x_76 / passive").ours_mean == pytest.approx(1.0, abs=1e-6)
    assert res.row(f"{UNITS}: RMS x_76 / passive").paper.startswith("drastic reduction")
    assert {p.name for p in res.figures} == {"satmd_ratios.png", "satmd_history.png"}
    assert all(p.stat().st_size > 10_000 for p in res.figures)  # a drawn figure, not an empty canvas
    with open(tmp_path / "satmd_seeds.csv") as f:
        runs = {r["run"] for r in csv.DictReader(f)}
    assert runs == {"uncontrolled", "passive", "paper_units", "paper_scaled", "clipped_lqg"}
    assert any("R_key = 0.1 h^2" in n for n in res.notes)
    assert not any("deployed by the quality gate" in r.quantity for r in res.rows)  # no lq / smpc here
