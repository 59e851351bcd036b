"""The memory estimate's channel counts equal what real runs record (a passive run, a training run)."""


import pytest
from scenario_testlib import MINIMAL, PAPER, write_scenario

from scenarios import scenario as scn


def test_memory_estimate_channels_match_a_real_run(tmp_path, monkeypatch):
    from scenarios import run, run_master, training_stage

    widths = []

    class Spy(run_master.Master):  # the master of every run, recording what each run keeps
        def run(self, *a, **k):
            rec = super().run(*a, **k)
            widths.append((len(rec), 1 + sum(v.shape[1] if v.ndim == 2 else 1 for v in rec.signals.values())))
            return rec

    monkeypatch.setattr(run_master, "Master", Spy)
    sc = scn.load(write_scenario(tmp_path, MINIMAL)).replace(duration=2.0, skip=0.0)
    run.run_scenario(sc, tmp_path / "out", figures=False, rrd=False)
    # rows and channels (time included) of the uncontrolled run and the passive TMD run, as the estimate counts
    assert widths == [(201, scn._CHANNELS["uncontrolled"]), (201, scn._CHANNELS["tmd"])]

    def stop(*_a, **_k):
        raise RuntimeError("training recorded; the identification is not needed here")

    monkeypatch.setattr(training_stage, "train_sde", stop)
    with pytest.raises(RuntimeError, match="training recorded"):
        run.run_scenario(scn.load(write_scenario(tmp_path, PAPER)), tmp_path / "out2", figures=False, rrd=False)
    assert widths[-1] == (6001, scn._CHANNELS["training"])  # 60 s at 0.01 s after no warm-up
