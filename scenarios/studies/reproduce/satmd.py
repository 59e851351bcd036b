"""The paper's SATMD example re-measured on the true 76-storey benchmark (``masmpc reproduce satmd``).

The paper (its Sec. 4.3, Table 1, Fig. 9) controls the damping of the 500 t TMD on floor 76 of the
wind-excited 76-storey benchmark (Yang et al. 2004) with its SMPC on a 4-state SDE of the sensors
``[x_76, v_76, x_tmd, v_tmd]``, identified from output-only data under white noise at every floor:
``Q = diag(1, 1, 0, 0)``, ``R = R_u = 0.1``, ``m_c = m_p = 10`` control steps of 0.01 s, ``N_c = 100``
paths. It prints no number for this case; Fig. 9(c) shows the roof response "drastically" reduced once the
control is switched on.

Here the shipped scenario ``benchmark76-whitenoise`` (the paper's forcing, the benchmark's matrices, FMU
co-simulation, a played warm-up so that every run is stationary) runs on N seeds with these controllers on
the same load draw:

``passive``
    the TMD at its tuned damping (Den Hartog, 69.5 kN s/m), the reference of every ratio;
``paper_units``
    the paper's SMPC with its weights in the unit convention the paper implies: ``R_u = R_du = 0.1`` on the
    damping departure in N s/m, i.e. a cost ``0.1 u^2`` with ``u`` in N s/m. ``paper_smpc`` weighs the
    departure scaled by the half-range ``h = (c_max - c_min) / 2`` (its cost is ``R_key (u / h)^2``), so the
    paper's convention is the key ``R_key = 0.1 h^2`` (1.09e9 for the benchmark's ``h`` = 104.3 kN s/m); the
    run's own report (``info["R_u_physical"]``) is checked to equal 0.1;
``paper_scaled``
    the same SMPC with the package's convention: ``R_u = R_du = 0.1`` on ``u / h``;
``paper_unweighted`` (only with ``unweighted=True``)
    the same SMPC with ``R_u = R_du = 0``: what the paper's model and horizon can do without any weight (its
    solves hit the damping bounds and iterate longer, so it is off by default; its cost is in
    ``docs/decisions.md``);
``lq``, ``smpc``
    the package's model-agnostic controllers on the output-only predictor (behind the quality gate);
``clipped_lqg``
    the full-knowledge reference (it reads the true model).

Rows: RMS ``x_76`` and RMS ``a_75`` of each controlled run over the passive TMD's and over the uncontrolled
building's on the same draw, the benchmark criteria J1 and J3, and the RMS departure of the applied damping
from the tuned damping (0 means the controller left the TMD passive). Mean and sample standard deviation over
the seeds; a per-seed table is written to ``<out>/satmd_seeds.csv``.
"""

from __future__ import annotations

import copy
import math
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ...errors import ScenarioError
from .common import check_seed, check_seeds, out_folder, progress_log, seed_sequences
from .table import ExperimentResult, Row, atomic_write_text

__all__ = ["FAST_ORDERS", "OTHERS", "PAPER_WEIGHT", "SCENARIO", "damping_half_range", "run_satmd", "satmd_scenario"]

#: The shipped scenario the example runs on (the paper's white noise at every floor).
SCENARIO = "benchmark76-whitenoise"
#: ``R = R_u = 0.1`` of the paper's Table 1 (read as ``R_du = R_u = 0.1``; the paper's ``R`` of the
#: Lotka-Volterra row is the weight of the control increments, see the README's SMPC example).
PAPER_WEIGHT = 0.1
#: The paper's control step (s), horizons (control steps, ``m_c = m_p``) and paths (``N_c``).
PAPER_DT, PAPER_HORIZON, PAPER_PATHS = 0.01, 10, 100
#: Predictor orders of ``lq`` / ``smpc`` by default here: the order their gate picks on the shipped scenario
#: (30 lags of 0.2 s), instead of the shipped five candidates 18..30 (the gate's cost is per candidate).
FAST_ORDERS = (30, 30)
#: The comparison controllers run beside the passive TMD and the paper's SMPC.
OTHERS = ("lq", "smpc", "clipped_lqg")

_TITLES = {
    "passive": "passive TMD",
    "paper_units": "paper's SMPC, R_u = R_du = 0.1 per (N s/m)^2 (the paper's units)",
    "paper_scaled": "paper's SMPC, R_u = R_du = 0.1 on u / half-range (corrected)",
    "paper_unweighted": "paper's SMPC, R_u = R_du = 0",
    "lq": "lq (model-agnostic)",
    "smpc": "smpc (model-agnostic)",
    "clipped_lqg": "clipped_lqg (full-knowledge reference)",
}
_PAPER_CLAIM = "drastic reduction once control is on (Fig. 9c; no number printed)"


def damping_half_range(sc) -> float:
    """Half the damping range ``(c_max - c_min) / 2`` of the scenario's semi-active TMD, N s/m."""
    from ...assembly import build_building

    p = build_building(sc).plant
    return 0.5 * (float(p.c_max) - float(p.c_min))


def satmd_scenario(*, seed: int = 2026, duration: float = 30.0, training: float = 3600.0,
                   warmup: float | None = None, n_paths: int = PAPER_PATHS, unweighted: bool = False,
                   predictor_orders: tuple[int, int] | None = FAST_ORDERS, others: tuple[str, ...] = OTHERS,
                   half_range: float | None = None):
    """The shipped white-noise scenario with the paper's SMPC in both weight conventions beside the others.

    Parameters
    ----------
    seed : int
        The scenario's seed (load, training load, probe, sensor noise, identification, controllers).
    duration : float
        Evaluated run length after the warm-up, s.
    training : float
        Length of the training run under the random damping probe, s (the figures of
        ``docs/reproduction.md`` are with 3600 s; the shipped scenario trains 7200 s, see
        ``docs/decisions.md``).
    warmup : float, optional
        Load played before t = 0, s (default ``"auto"``: three decay times of the bare building, 299 s).
    n_paths : int
        Rollouts per SMPC solve (the paper's ``N_c = 100``).
    unweighted : bool
        Also run the paper's SMPC with ``R_u = R_du = 0``.
    predictor_orders : (int, int) or None
        ``training.min_order``, ``training.max_order`` of the output-only predictor (default
        :data:`FAST_ORDERS`: the order the gate picks on the shipped scenario only, five times fewer designs for
        the gate to judge); None keeps the shipped range.
    others : tuple of str
        The comparison controllers beside ``passive`` and the paper's SMPC, among :data:`OTHERS` (with their
        settings of the shipped scenario).
    half_range : float, optional
        ``(c_max - c_min) / 2`` of the TMD, N s/m (default: computed from the scenario's building).

    Returns
    -------
    scenarios.Scenario
        Controllers labelled ``passive``, ``paper_units``, ``paper_scaled`` (``paper_unweighted``), ``lq``,
        ``smpc``, ``clipped_lqg``.
    """
    from ...scenario import load, parse_table

    if isinstance(others, str) or any(k not in OTHERS for k in others):
        raise ScenarioError(f"others: expected controller kinds among {', '.join(OTHERS)}, got {others!r}")
    base = load(SCENARIO)
    h = damping_half_range(base) if half_range is None else float(half_range)
    if not (math.isfinite(h) and h > 0):
        raise ScenarioError(f"half_range: expected a positive damping half-range in N s/m, got {half_range!r}")
    shipped = {c["kind"]: dict(c) for c in base.table["controllers"]}
    paper = {"kind": "paper_smpc", "dt": PAPER_DT, "horizon": PAPER_HORIZON, "n_paths": int(n_paths),
             "Q": [1.0, 1.0, 0.0, 0.0]}
    w_units = PAPER_WEIGHT * h**2  # R_key (u / h)^2 = 0.1 u^2 with u in N s/m
    ctrls = [shipped["passive"],
             dict(paper, label="paper_units", R_u=w_units, R_du=w_units),
             dict(paper, label="paper_scaled", R_u=PAPER_WEIGHT, R_du=PAPER_WEIGHT)]
    if unweighted:
        ctrls.append(dict(paper, label="paper_unweighted", R_u=0.0, R_du=0.0))
    ctrls += [shipped[k] for k in OTHERS if k in others]
    table = copy.deepcopy(base.table)
    table["controllers"] = ctrls
    sc = parse_table(table, path=base.path)
    keys = {"seed": int(seed), "simulation.duration": float(duration), "training.duration": float(training)}
    if warmup is not None:
        keys["simulation.warmup"] = float(warmup)
    if predictor_orders is not None:
        lo, hi = predictor_orders
        keys["training.min_order"], keys["training.max_order"] = int(lo), int(hi)
    return sc.with_keys(keys)


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


def _seed_metrics(res, c_nominal: float) -> dict[str, dict[str, float]]:
    """Per run label: the rows' quantities of one seed (NaN for a run that failed: reported as text)."""
    sc = res.scenario
    k = int(round(sc.skip / sc.dt))
    unc = res.responses["uncontrolled"]
    ref = {"x": _rms(unc.displacement[k:, 75]), "a": _rms(unc.acceleration[k:, 74])}
    pas = res.responses["passive"]
    base = {"x": _rms(pas.displacement[k:, 75]), "a": _rms(pas.acceleration[k:, 74])}
    out: dict[str, dict[str, float]] = {"uncontrolled": {"rms_x76": ref["x"], "rms_a75": ref["a"]}}
    for label, crit in res.criteria.items():
        r = res.responses[label]
        x, a = _rms(r.displacement[k:, 75]), _rms(r.acceleration[k:, 74])
        m = {"rms_x76": x, "rms_a75": a, "x_passive": x / base["x"], "a_passive": a / base["a"],
             "x_uncontrolled": x / ref["x"], "a_uncontrolled": a / ref["a"], "J1": float(crit.J1),
             "J3": float(crit.J3), "dc_rms": _rms(res.damping[label][k:] - c_nominal)}
        if label in res.errors:
            m = {q: math.nan for q in m}
        out[label] = m
    return out


_DEFS = {
    "x_passive": ("RMS x_76 / passive", "RMS roof (floor 76) displacement over the evaluated run divided by the "
                  "passive TMD's on the same load draw"),
    "a_passive": ("RMS a_75 / passive", "RMS absolute floor-75 acceleration over the passive TMD's, same draw"),
    "x_uncontrolled": ("RMS x_76 / uncontrolled", "RMS roof displacement over the uncontrolled building's "
                       "(no TMD), same draw"),
    "a_uncontrolled": ("RMS a_75 / uncontrolled", "RMS floor-75 acceleration over the uncontrolled building's"),
    "J1": ("J1", "benchmark J1: max over floors {1, 30, 50, ..., 75} of RMS acceleration / uncontrolled RMS "
           "a_75 (scenarios.criteria)"),
    "J3": ("J3", "benchmark J3: max over floors {1, 30, 50, ..., 76} of RMS displacement / uncontrolled RMS "
           "x_76 (scenarios.criteria)"),
    "dc_rms": ("RMS damping departure (N s/m)", "RMS of the applied damping minus the tuned 69.5 kN s/m over "
               "the run; 0 = the TMD was left passive"),
}


def _rows(per_seed: list[dict], labels: list[str]) -> list[Row]:
    rows = [Row.from_samples("uncontrolled: RMS x_76 (m)", [s["uncontrolled"]["rms_x76"] for s in per_seed],
                             definition="RMS roof displacement of the building without TMD, m"),
            Row.from_samples("uncontrolled: RMS a_75 (m/s^2)", [s["uncontrolled"]["rms_a75"] for s in per_seed],
                             definition="RMS absolute floor-75 acceleration without TMD, m/s^2"),
            Row.from_samples("passive TMD: RMS x_76 (m)", [s["passive"]["rms_x76"] for s in per_seed],
                             definition="RMS roof displacement with the passive tuned TMD, m")]
    for label in labels:
        title = _TITLES.get(label, label)
        qs = ("x_uncontrolled", "a_uncontrolled", "J1", "J3") if label == "passive" else tuple(_DEFS)
        for q in qs:
            name, definition = _DEFS[q]
            paper = _PAPER_CLAIM if (label.startswith("paper_") and q == "x_passive") else None
            rows.append(Row.from_samples(f"{title}: {name}", [s[label][q] for s in per_seed], paper=paper,
                                         definition=definition))
    return rows


def _deployment_rows(infos: list[dict], labels: list[str]) -> list[Row]:
    rows = []
    for label in ("lq", "smpc"):
        if label not in labels:
            continue
        fell = sum("fallback" in inf.get(label, {}) for inf in infos)
        rows.append(Row.text(f"{_TITLES[label]}: deployed by the quality gate",
                             f"{len(infos) - fell} of {len(infos)} seeds (else the passive TMD)",
                             definition="scenarios.training quality gate on cross-fitted half-record models"))
    return rows


def _seed_csv(per_seed: list[dict], seeds_used: list[int]) -> str:
    cols = ("rms_x76", "rms_a75", "x_passive", "a_passive", "x_uncontrolled", "a_uncontrolled", "J1", "J3",
            "dc_rms")
    lines = ["seed_index,scenario_seed,run," + ",".join(cols)]
    for i, (s, sd) in enumerate(zip(per_seed, seeds_used, strict=True)):
        for label, m in s.items():
            lines.append(f"{i},{sd},{label}," + ",".join("" if q not in m else repr(m[q]) for q in cols))
    return "\n".join(lines) + "\n"


def _figures(out: Path, per_seed: list[dict], labels: list[str], first, c_nominal: float) -> list[Path]:
    from .figures import pyplot, save_figure

    plt = pyplot()
    ctrl = [lab for lab in labels if lab != "passive"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), constrained_layout=True)
    for ax, q, what in ((axes[0], "x_passive", "RMS x_76 / passive"), (axes[1], "a_passive", "RMS a_75 / passive")):
        vals = np.array([[s[lab][q] for s in per_seed] for lab in ctrl])  # (controllers, seeds)
        pos = np.arange(len(ctrl))
        for j in range(vals.shape[1]):
            ax.plot(pos, vals[:, j], "o", color="C0", ms=3, alpha=0.7)
        ax.plot(pos, np.nanmean(vals, axis=1), "_", color="k", ms=22, mew=2, label="mean over seeds")
        ax.axhline(1.0, color="k", lw=0.8, ls=":")
        ax.set_xticks(pos, ctrl, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel(what)
        lo = np.nanmin(vals) if np.isfinite(vals).any() else 0.5
        ax.set_ylim(min(0.8, lo - 0.05), 1.1)
    axes[0].set_title(f"SATMD under white noise at the floors: {len(per_seed)} seed(s), dots = seeds")
    axes[0].legend(fontsize=7, loc="lower left")
    paths = [save_figure(fig, out / "satmd_ratios.png")]

    fig, axes = plt.subplots(2, 1, figsize=(12, 6), sharex=True, constrained_layout=True)
    t = first.time
    for lab in ["passive"] + ctrl:
        if lab not in first.responses:
            continue
        style = {"lw": 0.8, "ls": "--" if lab.startswith("paper_") else "-"}
        axes[0].plot(t, first.responses[lab].displacement[:, 75], label=lab, **style)
        axes[1].plot(t, first.damping[lab] / 1e3, label=lab, **style)
    axes[1].axhline(c_nominal / 1e3, color="k", lw=0.6, ls=":")
    axes[0].set_ylabel("x_76 (m)")
    axes[1].set_ylabel("applied damping (kN s/m)")
    axes[1].set_xlabel("t after the warm-up (s); every controller switches on at t = 0")
    axes[0].legend(fontsize=7, ncol=4, loc="upper right")
    axes[0].set_title("seed 0: roof displacement and damping (paper's SMPC dashed; cf. the paper's Fig. 9c)")
    paths.append(save_figure(fig, out / "satmd_history.png"))
    return paths


def run_satmd(*, seeds: int = 5, out=None, seed: int = 2026, log: Callable[[str], None] | None = None,
              duration: float = 30.0, training: float = 3600.0, warmup: float | None = None,
              n_paths: int = PAPER_PATHS, unweighted: bool = False,
              predictor_orders: tuple[int, int] | None = FAST_ORDERS,
              others: tuple[str, ...] = OTHERS) -> ExperimentResult:
    """The paper's SATMD example: its SMPC in both weight conventions beside passive, lq, smpc and clipped_lqg.

    Parameters
    ----------
    seeds : int
        Independent repetitions: seed ``s`` runs the scenario with the seed drawn from child ``s`` of
        ``SeedSequence(seed)`` (a new load, training load, probe, sensor noise and identification).
    out : path-like, optional
        Folder for ``satmd_ratios.png``, ``satmd_history.png`` and ``satmd_seeds.csv``; None writes none
        (the FMUs go to a temporary folder either way).
    seed : int
        Root of every draw.
    log : callable, optional
        Progress lines.
    duration : float
        Evaluated run length after the warm-up, s (default 30 s: a paired ratio on the same draw needs far less
        than an absolute RMS; the shipped scenario evaluates 180 s).
    training : float
        Training run under the random damping probe, s (3600 s: see :func:`satmd_scenario`).
    warmup : float, optional
        Load played before t = 0, s (default: the scenario's automatic 299 s).
    n_paths : int
        Rollouts per solve of the paper's SMPC (the paper's ``N_c = 100``).
    unweighted : bool
        Also run the paper's SMPC with ``R_u = R_du = 0``.
    predictor_orders : (int, int) or None
        Order range of the output-only predictor (see :func:`satmd_scenario`; None: the shipped 18..30).
    others : tuple of str
        Comparison controllers among :data:`OTHERS` (default all three).

    Returns
    -------
    ExperimentResult
        ``name = "satmd"``; rows as in the module docstring.

    Raises
    ------
    ScenarioError
        A bad argument, or the conversion to the paper's units did not give ``R_u = 0.1`` per (N s/m)^2.
    """
    seeds, seed, log, out = check_seeds(seeds), check_seed(seed), progress_log(log), out_folder(out)
    for name, v in (("duration", duration), ("training", training)):
        if isinstance(v, bool) or not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ScenarioError(f"{name}: expected a length in s > 0, got {v!r}")
    if isinstance(n_paths, bool) or not (isinstance(n_paths, int | np.integer) and n_paths >= 2):
        raise ScenarioError(f"n_paths: expected an integer >= 2, got {n_paths!r}")
    from ...run import run_scenario

    per_seed, infos, seeds_used, first, errors = [], [], [], None, []
    half = c_nominal = None
    with tempfile.TemporaryDirectory(prefix="masmpc-satmd-") as tmp:
        for i, ss in enumerate(seed_sequences(seed, seeds, "satmd")):
            sd = int(ss.generate_state(1)[0])
            sc = satmd_scenario(seed=sd, duration=duration, training=training, warmup=warmup, n_paths=n_paths,
                                unweighted=unweighted, predictor_orders=predictor_orders, others=tuple(others),
                                half_range=half)
            if half is None:
                half = damping_half_range(sc)
            t0 = time.perf_counter()
            log(f"  satmd seed {i + 1}/{seeds} (scenario seed {sd}): {duration:g} s runs, {training:g} s training")
            res = run_scenario(sc, Path(tmp) / "run", write=False, fmu_cache=Path(tmp) / "fmu")
            got = res.info["paper_units"]["R_u_physical"]
            if not math.isclose(got, PAPER_WEIGHT, rel_tol=1e-9):
                raise ScenarioError(f"paper_units: expected R_u = {PAPER_WEIGHT} per (N s/m)^2 after the "
                                    f"conversion, got {got!r}")
            if c_nominal is None:
                from ...assembly import build_building

                c_nominal = float(build_building(sc).plant.c_nominal)
            per_seed.append(_seed_metrics(res, c_nominal))
            infos.append(res.info)
            seeds_used.append(sd)
            errors += [f"seed {i}: run {lab} failed: {err}" for lab, err in res.errors.items()]
            first = first or res
            log("    stages (s): " + ", ".join(f"{k} {v:.0f}" for k, v in res.timings.items()))
            log(f"    done in {time.perf_counter() - t0:.0f} s: RMS x_76 / passive "
                + ", ".join(f"{lab} {m['x_passive']:.3f}" for lab, m in per_seed[-1].items()
                            if "x_passive" in m and lab != "passive"))
    labels = [c.label for c in first.scenario.controllers]
    rows = _rows(per_seed, labels) + _deployment_rows(infos, labels)
    figures: list[Path] = []
    if out is not None:
        atomic_write_text(out / "satmd_seeds.csv", _seed_csv(per_seed, seeds_used))
        figures = _figures(out, per_seed, labels, first, c_nominal)
    notes = _notes(half, duration, training, warmup, first, n_paths, predictor_orders) + errors
    return ExperimentResult("satmd", rows, figures=figures, notes=notes, seeds=seeds)


def _notes(half: float, duration: float, training: float, warmup, res, n_paths: int, orders) -> list[str]:
    w = "automatic (three decay times of the bare building's first mode)" if warmup is None else f"{warmup:g} s"
    return [
        f"Scenario {SCENARIO} (white noise of 1e5 N/sqrt(Hz) at every floor, 500 t TMD on floor 76, sensors "
        f"x_76, v_76, x_tmd, v_tmd with 1e-4 noise), the true 77-DOF plant as an FMU; each seed is one load "
        f"draw shared by every run; {res.warmup:g} s warm-up ({w}) under the passive TMD, then {duration:g} s "
        f"evaluated (the shipped scenario evaluates 180 s: shortened to keep --seeds 5 to minutes; the ratios "
        f"are paired on the same draw).",
        f"The paper's SMPC as in Table 1: Q = diag(1, 1, 0, 0), control step {PAPER_DT:g} s, m_c = m_p = "
        f"{PAPER_HORIZON} (a {PAPER_DT * PAPER_HORIZON:g} s horizon), N_c = {n_paths} paths; R = 0.1 read as "
        f"the weight of the control increments (R_du).",
        f"Unit conventions: paper_smpc weighs the damping departure u scaled by the half-range h = (c_max - "
        f"c_min) / 2 = {half:.6g} N s/m, cost R_key (u / h)^2. The paper's convention (R_u = 0.1 on u in N s/m) "
        f"is R_key = 0.1 h^2 = {PAPER_WEIGHT * half**2:.4g} (paper_units; the run reports R_u = 0.1 per "
        f"(N s/m)^2); the corrected one is R_key = 0.1 (paper_scaled: {PAPER_WEIGHT / half**2:.3g} per "
        f"(N s/m)^2).",
        "Departures from the paper: the damping range is the package's [0, 3 c_opt] = [0, 208.6] kN s/m, not "
        "the paper's c_d +- 2000 N s/m (3 % of the tuned damping); the paper's bound |v_76| < 0.05 m/s is not "
        "imposed (paper_smpc has no state bound; under this load v_76 is about 0.04 m/s RMS, so it would bind "
        "constantly); prediction substeps are chosen automatically instead of 0.0005 s; the SDE is identified "
        f"from windows of 5 s of a {training:g} s training record under a random damping probe (the paper: "
        "'one-second data'), the same record lq and smpc are identified from.",
        "The paper's closed loop (its authors' code) runs the controller on the identified model as the plant; "
        "here every controller acts on the true 77-DOF building through the FMU, so model error counts.",
        "Paper column: the paper prints no number for this example; its claim is the figure.",
        f"Ratios to the uncontrolled building over {duration:g} s vary widely between draws (the bare building's "
        "first mode remembers for about 100 s); the paired ratios to the passive TMD are the comparison. Give a "
        "longer duration (the shipped 180 s) for the ratios to uncontrolled.",
    ] + ([] if orders is None else [
        f"lq / smpc: predictor orders {orders[0]}..{orders[1]} (the shipped scenario offers 18..30 to its quality "
        "gate, which picks 30 there; fewer candidates to save time)."])
