"""The result of a scenario run: one :class:`RunResult` per run label, gathered in a :class:`ScenarioResult`.

:func:`scenarios.run_scenario` fills a :class:`ScenarioResult` stage by stage (:meth:`ScenarioResult.with_run`
after each run, :func:`scenarios.evaluation.evaluate` adds the criteria, :mod:`scenarios.result_files` the
written files); ``runs[label]`` holds everything of one run. The per-label dicts of earlier versions
(``responses``, ``criteria``, ``damping``, ``info``, ``seismic``, ``errors``, ``device``, ``components``) are
read-only views derived from the runs.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .criteria import BenchmarkCriteria, BenchmarkResponses

__all__ = ["RunResult", "ScenarioResult"]


@dataclass(frozen=True, eq=False)
class RunResult:
    """What one run (``"uncontrolled"`` or a controller's label) gave, from t = 0 (the end of the warm-up).

    Attributes
    ----------
    label : str
    responses : BenchmarkResponses or None
        The recorded floor responses (None: the controller could not be built, or the run recorded fewer
        than 2 samples after its warm-up).
    time : ndarray, shape (n,) or None
        Time of the recorded samples, s (0 at the end of the warm-up).
    damping : ndarray, shape (n,) or None
        The applied damping, N s/m (TMD runs).
    a_tmd : ndarray, shape (n,) or None
        The TMD's absolute acceleration, m/s^2 (TMD runs; for the seismic criteria).
    command : float or ndarray or None
        The damping command of the whole run, warm-up included (``--ssp``): a constant for the passive TMD at
        its tuned damping, else the recorded damping, N s/m.
    device : dict of str to ndarray
        A damper device's recorded series (``[damper] kind = "mr"``: ``voltage`` V, ``device_force`` N,
        ``stroke_velocity`` m/s); empty for the ideal damper.
    components : dict of str to ndarray
        The external components' Real outputs by master signal (``"lag.y"``); empty without components.
    info : dict
        What the controller's build reported (e.g. a quality-gate fallback) and the run's wiring.
    error : str or None
        Why the run failed (its fields hold what was recorded before).
    built : bool
        False when the controller could not be built.
    criteria : BenchmarkCriteria or None
        J1..J12 against the uncontrolled run (the criteria stage, :func:`scenarios.evaluation.evaluate`).
    seismic : SeismicCriteria or None
        The seismic criteria (ground motions only).
    """

    label: str
    responses: BenchmarkResponses | None = None
    time: np.ndarray | None = None
    damping: np.ndarray | None = None
    a_tmd: np.ndarray | None = None
    command: Any = None
    device: dict[str, np.ndarray] = field(default_factory=dict)
    components: dict[str, np.ndarray] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    error: str | None = None
    built: bool = True
    criteria: Any = None
    seismic: Any = None


@dataclass(frozen=True)
class ScenarioResult:
    """Everything a scenario run produced.

    Attributes
    ----------
    scenario : Scenario
    runs : dict of str to RunResult
        Per run label (``"uncontrolled"`` first, then the controllers' labels in the scenario's order) what
        the run gave; a run that failed keeps what it recorded and its ``error``.
    time : ndarray, shape (n,)
        Time of the recorded samples, s (0 at the end of the warm-up; the uncontrolled run's).
    models : dict
        The identified models (``"sde"``: IdentifiedSDE, ``"predictor"``: PredictorModel).
    warmup : float
        Seconds of load played before t = 0.
    timings : dict of str to float
        Wall-clock seconds per stage (``"models and FMUs"``, ``"load"``, ``"training and identification"``,
        ``"run <label>"``).
    files : dict of str to Path
        What was written to the output folder.
    """

    scenario: Any
    runs: dict[str, RunResult] = field(default_factory=dict)
    time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    models: dict[str, Any] = field(default_factory=dict)
    warmup: float = 0.0
    timings: dict[str, float] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)

    def with_run(self, run: RunResult) -> ScenarioResult:
        """A copy with ``run`` added (or replaced) under its label; the uncontrolled run sets :attr:`time`."""
        time = run.time if run.label == "uncontrolled" and run.time is not None else self.time
        return dataclasses.replace(self, runs={**self.runs, run.label: run}, time=time)

    @property
    def responses(self) -> dict[str, BenchmarkResponses]:
        """Per run label the recorded floor responses from t = 0 (runs that recorded them)."""
        return {k: r.responses for k, r in self.runs.items() if r.responses is not None}

    @property
    def criteria(self) -> dict[str, BenchmarkCriteria]:
        """Per controlled run, J1..J12 against the uncontrolled run."""
        return {k: r.criteria for k, r in self.runs.items() if r.criteria is not None}

    @property
    def seismic(self) -> dict[str, Any]:
        """Per controlled run, the seismic criteria (ground motions only)."""
        return {k: r.seismic for k, r in self.runs.items() if r.seismic is not None}

    @property
    def damping(self) -> dict[str, np.ndarray]:
        """Per controlled run, the applied damping (N s/m) at every step."""
        return {k: r.damping for k, r in self.runs.items() if r.damping is not None}

    @property
    def info(self) -> dict[str, dict]:
        """Per controller, what its build reported (e.g. a quality-gate fallback to the passive TMD)."""
        return {k: r.info for k, r in self.runs.items() if k != "uncontrolled"}

    @property
    def errors(self) -> dict[str, str]:
        """Runs that failed, with the reason (their responses hold what was recorded before)."""
        return {k: r.error for k, r in self.runs.items() if r.error is not None}

    @property
    def device(self) -> dict[str, dict[str, np.ndarray]]:
        """Per controlled run with a damper device (``[damper] kind = "mr"``) its recorded series from t = 0:
        ``voltage`` (V), ``device_force`` (N), ``stroke_velocity`` (m/s)."""
        return {k: r.device for k, r in self.runs.items() if r.device}

    @property
    def components(self) -> dict[str, dict[str, np.ndarray]]:
        """Per run with external components (``[[components]]``) their Real outputs from t = 0 by master signal
        (``"lag.y"``: shape (n_samples,))."""
        return {k: r.components for k, r in self.runs.items() if r.components}

    @property
    def sde(self):
        """The paper's identified SDE, if a ``paper_smpc`` was run."""
        return self.models.get("sde")

    def table(self) -> str:
        """J1..J12 of every controlled run side by side."""
        labels = list(self.criteria)
        head = f"{'':6s}" + "".join(f"{lab:>14s}" for lab in labels)
        rows = [head]
        for j in range(1, 13):
            key = f"J{j}"
            vals = [getattr(self.criteria[lab], key) for lab in labels]
            unit = " kW" if j in (6, 12) else ""
            cells = "".join(f"{'-':>14s}" if v is None else
                            (f"{v / 1e3:14.4g}" if unit else f"{v:14.4f}") for v in vals)
            rows.append(f"{key + unit:6s}" + cells)
        notes = [f"  {lab}: {inf['fallback']}" for lab, inf in self.info.items() if "fallback" in inf]
        if notes:
            rows += ["fell back to the passive TMD (quality gate):", *notes]
        for lab, inf in self.info.items():  # an adaptive controller's swaps, refusals and withdrawals
            events = [e for e in inf.get("adaptation", ()) if e[1] != "launch"]
            if events:
                rows += [f"{lab}: online adaptation (t from the switch-on)",
                         *(f"  {float(t):8.1f} s  {what}: {detail}" for t, what, detail in events)]
        return "\n".join(rows)
