"""The figures of the reproduction tables before the noise-aware identifier of issue 23, for their "before" column.

Measured with ``masmpc reproduce table2 noise --seeds 5`` (root seed 2026, no PyTorch) at commit 2774cf6, whose
identifier regressed noisy increments on the library at a causal extrapolation of the window centre and floored
its corrected Gram matrix at three standard errors; the support scores count the control terms as the current
ones do (``common.support_score``). Cells are as printed then: mean ± sample standard deviation over the 5 seeds.
Rows that did not exist then, the LSTM rows (unchanged, skipped without PyTorch) and the SMPC solve times (a
property of the machine) have none. :func:`attach_before` gives them only to a run on the same draws.
"""

from __future__ import annotations

from dataclasses import replace

__all__ = ["BEFORE", "BEFORE_LABEL", "BEFORE_SEED", "BEFORE_SEEDS", "attach_before"]

BEFORE_SEED, BEFORE_SEEDS = 2026, 5  # the draws the cells were measured on
BEFORE_LABEL = ("the identifier of commit 2774cf6, before issue 23's noise-aware rows, on the same draws (root seed "
                "2026, seeds 0-4)")

BEFORE: dict[str, dict[str, str]] = {
    "table2": {
        "Lotka-Volterra prey: prediction error (MASMPC)": "72.33 ± 8.129",
        "Lotka-Volterra prey: prediction error over the first 13 s (MASMPC)": "21.17 ± 13.99",
        "Lotka-Volterra prey: prediction error of the ensemble mean (MASMPC)": "64.89 ± 7.024",
        "Lotka-Volterra prey: control error (MASMPC)": "7.05 ± 9.95",
        "Lotka-Volterra prey: control offset (MASMPC)": "7.045 ± 9.954",
        "Lotka-Volterra predator: prediction error (MASMPC)": "14.06 ± 1.681",
        "Lotka-Volterra predator: prediction error over the first 13 s (MASMPC)": "3.323 ± 1.677",
        "Lotka-Volterra predator: prediction error of the ensemble mean (MASMPC)": "13.2 ± 1.575",
        "Lotka-Volterra predator: control error (MASMPC)": "0.1191 ± 0.02175",
        "Lotka-Volterra predator: control offset (MASMPC)": "0.01462 ± 0.007545",
        "Lotka-Volterra: false-positive drift terms": "2 ± 1.225",
        "Lotka-Volterra: false-negative drift terms": "0.4 ± 0.8944",
        "Lotka-Volterra: worst coefficient error": "0.3185 ± 0.3959",
        "Lotka-Volterra: identified Gamma_11 over the true (prey)": "0 ± 0",
        "Lotka-Volterra: identified Gamma_22 over the true (predator)": "0 ± 0",
        "Lorenz X: prediction error (MASMPC)": "8.866 ± 0.187",
        "Lorenz X: prediction error over the first 3 s (MASMPC)": "6.564 ± 0.5169",
        "Lorenz X: prediction error of the ensemble mean (MASMPC)": "2.046 ± 0.2158",
        "Lorenz X: control error (MASMPC)": "0.5753 ± 0.05988",
        "Lorenz X: control offset (MASMPC)": "0.05003 ± 0.04577",
        "Lorenz Y: prediction error (MASMPC)": "9.891 ± 0.2205",
        "Lorenz Y: prediction error over the first 3 s (MASMPC)": "7.636 ± 0.6593",
        "Lorenz Y: prediction error of the ensemble mean (MASMPC)": "2.273 ± 0.1864",
        "Lorenz Y: control error (MASMPC)": "1.014 ± 0.2159",
        "Lorenz Y: control offset (MASMPC)": "0.1515 ± 0.185",
        "Lorenz Z: prediction error (MASMPC)": "8.836 ± 0.2847",
        "Lorenz Z: prediction error over the first 3 s (MASMPC)": "6.679 ± 0.5653",
        "Lorenz Z: prediction error of the ensemble mean (MASMPC)": "2.044 ± 0.286",
        "Lorenz Z: control error (MASMPC)": "0.6365 ± 0.0987",
        "Lorenz Z: control offset (MASMPC)": "0.08604 ± 0.06793",
        "Lorenz: false-positive drift terms": "0 ± 0",
        "Lorenz: false-negative drift terms": "0 ± 0",
        "Lorenz: worst coefficient error": "0.1942 ± 0.08104",
        "Lorenz: identified Gamma_11 over the true (X)": "1.03 ± 0.03345",
        "Lorenz: identified Gamma_22 over the true (Y)": "1.01 ± 0.03813",
        "Lorenz: identified Gamma_33 over the true (Z)": "0.9947 ± 0.02998",
    },
    "noise": {
        "LV 0 % noise: true support found (fraction of seeds)": "1 ± 0",
        "LV 0 % noise: false-positive drift terms": "0 ± 0",
        "LV 0 % noise: false-negative drift terms": "0 ± 0",
        "LV 0 % noise: worst coefficient error": "0.008556 ± 0.006039",
        "LV 0 % noise: identified Gamma_11 over the true (prey)": "0.998 ± 0.003477",
        "LV 0 % noise: relative prediction error prey": "0.1181 ± 0.1704",
        "LV 0 % noise: relative prediction error prey, first 13 s": "0.01349 ± 0.01721",
        "LV 0 % noise: control error prey": "0.3764 ± 0.4009",
        "LV 0 % noise: identified Gamma_22 over the true (predator)": "1.001 ± 0.003528",
        "LV 0 % noise: relative prediction error predator": "0.1123 ± 0.1602",
        "LV 0 % noise: relative prediction error predator, first 13 s": "0.01181 ± 0.0141",
        "LV 0 % noise: control error predator": "0.2135 ± 0.2583",
        "LV 1 % noise: true support found (fraction of seeds)": "1 ± 0",
        "LV 1 % noise: false-positive drift terms": "0 ± 0",
        "LV 1 % noise: false-negative drift terms": "0 ± 0",
        "LV 1 % noise: worst coefficient error": "0.008314 ± 0.007851",
        "LV 1 % noise: identified Gamma_11 over the true (prey)": "0.6632 ± 1.483",
        "LV 1 % noise: relative prediction error prey": "0.2895 ± 0.1286",
        "LV 1 % noise: relative prediction error prey, first 13 s": "0.02863 ± 0.01295",
        "LV 1 % noise: control error prey": "0.3928 ± 0.3825",
        "LV 1 % noise: identified Gamma_22 over the true (predator)": "0.7243 ± 0.6811",
        "LV 1 % noise: relative prediction error predator": "0.2785 ± 0.1229",
        "LV 1 % noise: relative prediction error predator, first 13 s": "0.02496 ± 0.009971",
        "LV 1 % noise: control error predator": "0.2127 ± 0.2605",
        "LV 5 % noise: true support found (fraction of seeds)": "0 ± 0",
        "LV 5 % noise: false-positive drift terms": "2 ± 1.225",
        "LV 5 % noise: false-negative drift terms": "0.4 ± 0.8944",
        "LV 5 % noise: worst coefficient error": "0.3185 ± 0.3959",
        "LV 5 % noise: identified Gamma_11 over the true (prey)": "0 ± 0",
        "LV 5 % noise: relative prediction error prey": "0.7249 ± 0.1212",
        "LV 5 % noise: relative prediction error prey, first 13 s": "0.2141 ± 0.1349",
        "LV 5 % noise: control error prey": "7.185 ± 9.874",
        "LV 5 % noise: identified Gamma_22 over the true (predator)": "0 ± 0",
        "LV 5 % noise: relative prediction error predator": "0.6967 ± 0.1235",
        "LV 5 % noise: relative prediction error predator, first 13 s": "0.1964 ± 0.09558",
        "LV 5 % noise: control error predator": "0.2437 ± 0.2993",
        "LV 10 % noise: true support found (fraction of seeds)": "0 ± 0",
        "LV 10 % noise: false-positive drift terms": "3.4 ± 1.517",
        "LV 10 % noise: false-negative drift terms": "1.2 ± 0.8367",
        "LV 10 % noise: worst coefficient error": "0.9364 ± 0.1422",
        "LV 10 % noise: identified Gamma_11 over the true (prey)": "0 ± 0",
        "LV 10 % noise: relative prediction error prey":
            "0.7736 ± 0.03804 over 3 seeds; not finite (diverged) on 2 of 5",
        "LV 10 % noise: relative prediction error prey, first 13 s": "1.007 ± 1.178",
        "LV 10 % noise: control error prey": "14.24 ± 7.295",
        "LV 10 % noise: identified Gamma_22 over the true (predator)": "0 ± 0",
        "LV 10 % noise: relative prediction error predator":
            "0.7861 ± 0.1385 over 3 seeds; not finite (diverged) on 2 of 5",
        "LV 10 % noise: relative prediction error predator, first 13 s": "1.623 ± 2.793",
        "LV 10 % noise: control error predator": "0.3401 ± 0.3821",
        "LV 15 % noise: true support found (fraction of seeds)": "0.2 ± 0.4472",
        "LV 15 % noise: false-positive drift terms": "2.8 ± 2.28",
        "LV 15 % noise: false-negative drift terms": "0.8 ± 1.095",
        "LV 15 % noise: worst coefficient error": "0.5533 ± 0.4631",
        "LV 15 % noise: identified Gamma_11 over the true (prey)": "0 ± 0",
        "LV 15 % noise: relative prediction error prey":
            "0.6682 ± 0.1869 over 4 seeds; not finite (diverged) on 1 of 5",
        "LV 15 % noise: relative prediction error prey, first 13 s":
            "0.3932 ± 0.3218 over 4 seeds; not finite (diverged) on 1 of 5",
        "LV 15 % noise: control error prey": "7.794 ± 7.842",
        "LV 15 % noise: identified Gamma_22 over the true (predator)": "0 ± 0",
        "LV 15 % noise: relative prediction error predator":
            "0.6763 ± 0.2332 over 4 seeds; not finite (diverged) on 1 of 5",
        "LV 15 % noise: relative prediction error predator, first 13 s":
            "0.2768 ± 0.1612 over 4 seeds; not finite (diverged) on 1 of 5",
        "LV 15 % noise: control error predator": "0.4422 ± 0.544",
        "LV 20 % noise: true support found (fraction of seeds)": "0 ± 0",
        "LV 20 % noise: false-positive drift terms": "2.8 ± 1.789",
        "LV 20 % noise: false-negative drift terms": "1.6 ± 0.5477",
        "LV 20 % noise: worst coefficient error": "1 ± 0",
        "LV 20 % noise: identified Gamma_11 over the true (prey)": "0 ± 0",
        "LV 20 % noise: relative prediction error prey": "0.7317 ± 0.07724",
        "LV 20 % noise: relative prediction error prey, first 13 s": "0.5868 ± 0.1862",
        "LV 20 % noise: control error prey": "11.28 ± 5.439",
        "LV 20 % noise: identified Gamma_22 over the true (predator)": "0 ± 0",
        "LV 20 % noise: relative prediction error predator": "0.7847 ± 0.1486",
        "LV 20 % noise: relative prediction error predator, first 13 s": "0.3434 ± 0.05595",
        "LV 20 % noise: control error predator": "0.5131 ± 0.5568",
    },
}


def attach_before(experiment: str, rows, *, comparable: bool):
    """``rows`` with their ``before`` cells and the column's label, when the run used the draws the cells were
    measured on (``comparable``: root seed 2026, 5 seeds, and the experiment's default noise); else ``rows``
    unchanged and None (a 1-seed run beside 5-seed figures, or other draws, would read as a comparison)."""
    if not comparable:
        return list(rows), None
    cells = BEFORE[experiment]
    return [replace(r, before=cells.get(r.quantity)) for r in rows], BEFORE_LABEL
