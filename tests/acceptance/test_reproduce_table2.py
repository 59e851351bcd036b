"""``masmpc reproduce table2`` end to end on one seed: identification and SMPC on Lotka-Volterra and Lorenz, the
table beside the paper's, the figures."""

from __future__ import annotations

import csv
import importlib.util
import math

from scenarios.cli import main
from scenarios.reproduce import experiments as ex


def test_reproduce_table2_one_seed(tmp_path, capsys):
    out = tmp_path / "repro"
    torch_here = importlib.util.find_spec("torch") is not None
    # with PyTorch a few epochs and 0.2 s of LSTM-MPC keep the test short (the numbers are then not the
    # paper's baseline, only proof that the column is computed); without it the column is skipped
    argv = ["reproduce", "table2", "--seeds", "1", "--out", str(out), "--lstm-epochs", "2",
            "--lstm-control-time", "0.2"]
    assert main(argv) == 0
    capsys.readouterr()
    names = sorted(p.name for p in out.iterdir())
    # the run folder's manifest beside the experiment's table and figures
    assert names == ["run.json", "table2.csv", "table2.md", "table2_lorenz.png", "table2_lotka_volterra.png"]
    with open(out / "table2.csv", newline="") as fh:
        rows = {r["quantity"]: r for r in csv.DictReader(fh)}
    label = {"lotka_volterra": "Lotka-Volterra", "lorenz": "Lorenz"}
    for (system, state), (p_pred, p_ctrl, l_pred, l_ctrl) in ex.PAPER_TABLE2.items():
        name = f"{label[system]} {state}"
        assert float(rows[f"{name}: prediction error (MASMPC)"]["paper"]) == p_pred
        assert float(rows[f"{name}: control error (MASMPC)"]["paper"]) == p_ctrl
        assert float(rows[f"{name}: prediction error (LSTM)"]["paper"]) == l_pred
        assert float(rows[f"{name}: control error (LSTM)"]["paper"]) == l_ctrl
        for what in ("prediction", "control"):
            assert math.isfinite(float(rows[f"{name}: {what} error (MASMPC)"]["ours_mean"]))
            lstm = rows[f"{name}: {what} error (LSTM)"]
            if torch_here:
                assert lstm["ours_text"] == "" and math.isfinite(float(lstm["ours_mean"]))
            else:
                assert lstm["ours_text"] == "skipped: the LSTM baseline needs PyTorch: pip install -e '.[lstm]'"
    # the SMPC on the identified model holds the TRUE systems near the set point: uncontrolled, LV swings by
    # tens and Lorenz stays ~8 from its fixed point on average; measured (seed 2026) LV 0.50 / 0.14 and Lorenz
    # 0.49 / 1.09 / 0.61, bounds with a margin of ~3x for the noise of one seed
    for name, bound in (("Lotka-Volterra prey", 2.0), ("Lotka-Volterra predator", 2.0), ("Lorenz X", 3.0),
                        ("Lorenz Y", 3.0), ("Lorenz Z", 3.0)):
        assert float(rows[f"{name}: control error (MASMPC)"]["ours_mean"]) < bound
    md = (out / "table2.md").read_text()
    assert "Seeds: 1; wall time:" in md and "| Lorenz X: prediction error (MASMPC) |" in md
    assert "(table2_lorenz.png)" in md
    if not torch_here:
        assert "LSTM column skipped: the LSTM baseline needs PyTorch" in md
