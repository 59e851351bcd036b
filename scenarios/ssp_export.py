"""SSP both ways: a scenario's runs written as standard SSP systems, and SSP systems run like scenarios.

Writing (``masmpc run SCENARIO --ssp``, :func:`write_run_systems`): every run of a scenario (the uncontrolled
building and each controller) becomes ``<out>/ssp/<run>.ssp``, an SSP 1.0 archive that another SSP tool can
load (:func:`fmu.write_ssp`):

- ``plant``: the run's plant FMU (the building, or the building with its TMD), as the scenario ran it;
- ``load``: the scenario's load draw (warm-up included) as a *table-player FMU*
  (:func:`fmu.table_player.export_table_player`): outputs ``F_<floor>`` (N) or ``a_g`` (m/s^2), the very
  float64 values the scenario's Python load player played, sample-and-hold at the step; connected to the
  plant's inputs of the same names;
- the damping command:

  * ``passive`` (a constant damping): the plant's input ``c_cmd`` is bound to it
    (``ssd:ParameterBinding``; start value of the input) -- the run is fully standard;
  * the uncontrolled building has no damper;
  * a deployed ``lq`` (its law is a linear state update, a gain and a clip: :class:`ClosedLoop`) is written as
    the **closed loop** it ran: ``sensors``, a sensor FMU (:func:`fmu.sensor_player.export_sensor_player`)
    that adds the run's very noise draws (a resource table) and dead time to the plant's measured outputs,
    and ``controller``, the controller FMU of its design (:func:`scenarios.controller_export.export_controller`)
    commanding ``plant.c_cmd``: changing the load in the SSP changes the command;
  * every other controller is a Python component of this package (an observer, an optimiser, a running
    re-identification): it has no FMU and no SSP representation. Its run is written as an open-loop
    *replay*: a second table player ``command`` plays the damping the controller applied in the run
    (``plant.damping`` at every step, N s/m) into ``c_cmd``. The replay reproduces the recorded run; it is
    not the feedback law (changing the load in the SSP does not change the command). A ``<masmpc:Note>`` in
    the file's ``org.masmpc.cosim`` annotation says so.

  Every file carries the standard ``ssd:DefaultExperiment`` (start 0, stop = warm-up + duration, s) and the
  macro step and scheme in our annotation. Read back with :func:`fmu.read_ssp` and run to the stop time, it
  gives the same recording as the scenario's own run, bit for bit (tests/test_scenarios_ssp.py). The files
  validate against the SSP 1.0 XSD (fmpy's copy), and fmpy's own SSP simulator
  (``fmpy.ssp.simulation.simulate_ssp``) loads and runs them (it starts its connectors at 0 and records the
  declared connectors only, so its run is not ours bit for bit).

Running (``masmpc run system.ssp``, :func:`run_ssp`): :func:`fmu.read_ssp` builds the master (parameter
sets given inline or as ``.ssv`` files, on components or on the system; anything it does not support is
refused by the element's name), runs it from 0 to ``stopTime`` (or ``stop_time=``), records the component
whose outputs follow the plant's names (``x_1..x_N``, ``a_1..a_N``; with a TMD also ``stroke``,
``damping``), and writes ``responses.npz``, ``summary.json`` (peak and RMS per floor), the figures and the
rerun recording (on any number of floors; where the report cannot read the outputs as floors
they are skipped with a note).
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fmu import CosimError, FMUComponent, Master, TopologyError, read_ssp, write_ssp
from fmu.ssp import SSD_NS, ssd_root
from fmu.table_player import export_table_player

from .errors import ScenarioError

__all__ = ["ClosedLoop", "SSPRunResult", "plant_component", "read_default_experiment", "run_ssp",
           "write_run_systems"]

SSP_TABLE_BYTES = 512 * 2**20  # the largest streamed load an SSP export writes as a table (the player holds it whole)

_NOTE_REPLAY = ("controller {label!r} is a Python component of the masmpc package (no FMU, not exportable to SSP): "
                "this system replays the damping it applied in the scenario's run (component 'command', N s/m, "
                "open loop); it reproduces that run, not the feedback law")


# --------------------------------------------------------------------------- writing
@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """A run whose controller is written as FMUs (:func:`write_run_systems`).

    Attributes
    ----------
    design : scenarios.controller_export.ControllerDesign
        The deployed law (its ``sensors`` are the plant's measured outputs it reads).
    noise : ndarray, shape (n_instants, n_sensors)
        The sensors' noise draw at every exchange instant of the run (:func:`scenarios.run_master.sensor_noise`),
        in the signals' units; ``sensors`` the scenario's measured outputs in that order.
    sensors : tuple of str
    delay : int
        The sensors' dead time, master steps.
    """

    design: Any
    noise: np.ndarray
    sensors: tuple[str, ...]
    delay: int = 0


def _closed_loop(m: Master, tmp: Path, label: str, loop: ClosedLoop, dt: float) -> str:
    """Add the sensor and controller FMUs of ``loop`` to ``m`` and connect them to its plant; the note."""
    from fmu.sensor_player import export_sensor_player

    from .controller_export import export_controller

    sensors = export_sensor_player(tmp / f"sensors_{label}.fmu", noise=loop.noise, delay=loop.delay, dt=dt,
                                   names=list(loop.sensors), model_identifier="sensors",
                                   description=f"sensors of run {label!r}: the run's noise draws, dead time "
                                               f"{loop.delay} steps")
    ctrl = export_controller(loop.design, tmp / f"controller_{label}.fmu", fmi_version="2.0",
                             description=f"controller of run {label!r} (masmpc lq, the gate's design)")
    m.add(FMUComponent("sensors", sensors))
    m.add(FMUComponent("controller", ctrl))
    for s in loop.sensors:
        m.connect(f"plant.{s}", f"sensors.{s}_in")
    for s in loop.design.sensors:
        m.connect(f"sensors.{s}", f"controller.{s}")
    m.connect("controller.c_cmd", "plant.c_cmd")
    return (f"run {label!r}: closed loop, the controller FMU 'controller' (clipped LQ of order {loop.design.order}, "
            f"every {loop.design.period:g} s) on the sensor FMU 'sensors' (the run's noise draws)")


def _load_player(path: Path, load, plant_fmu: Path) -> Path:
    """The load record as a table-player FMU whose outputs are named like the plant's load inputs."""
    if load.streamed and load.n_steps * load.n_columns * 8 > SSP_TABLE_BYTES:
        raise ScenarioError(f"--ssp: the load is a table in the SSP's player FMU, expected at most "
                            f"{SSP_TABLE_BYTES / 2**20:g} MiB of it, got {load.n_steps * load.n_columns * 8 / 2**20:.0f} "
                            f"MiB (shorten simulation.duration, or run without --ssp)")
    plant = FMUComponent("plant", plant_fmu)
    if load.is_seismic:
        names, table, unit = ["a_g"], np.asarray(load.ground_acceleration, dtype=float)[:, None], "m/s2"
        what = "ground acceleration a_g (m/s2)"
    else:
        names, _vec = plant.resolve("F")
        names, table, unit = list(names), np.asarray(load.force, dtype=float), "N"
        what = f"floor forces F (N), {table.shape[1]} floors"
    return export_table_player(path, names=names, table=table, dt=load.dt, units=dict.fromkeys(names, unit),
                               model_identifier="load_player", description=f"scenario load: {what}")


def write_run_systems(folder: Path, *, fmus: Mapping[str, Path], load, dt: float, stop_time: float,
                      runs: Mapping[str, Any], scenario_name: str = "scenario") -> dict[str, Path]:
    """Write one ``<folder>/<label>.ssp`` per run.

    Parameters
    ----------
    folder : Path
        Where to write (created).
    fmus : mapping
        ``"bare"`` and ``"tmd"``: the plant FMUs of the scenario's run.
    load : scenarios.loads.LoadRecord
        The load the runs played (from master time 0, warm-up included).
    dt : float
        Macro step, s.
    stop_time : float
        End of the runs in master time (warm-up + duration), s.
    runs : mapping of str to (None, float, ndarray or ClosedLoop)
        Per run label: ``None`` the uncontrolled building (the bare plant), a float a constant damping
        command (N s/m, bound to ``plant.c_cmd``), an array of shape (n,) the damping applied at every step
        from master time 0 (N s/m), replayed by a table player, a :class:`ClosedLoop` the controller and its
        sensors as FMUs.
    scenario_name : str
        Goes into the files' names (``ssd`` ``name``).

    Returns
    -------
    dict of str to Path
        The ``.ssp`` of every run.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out: dict[str, Path] = {}
    with tempfile.TemporaryDirectory(prefix="masmpc_ssp_export_") as tmp:
        tmp = Path(tmp)
        players: dict[str, Path] = {}
        for label, command in runs.items():
            key = "bare" if command is None else "tmd"
            if key not in players:  # the load player's outputs follow the plant's input names
                players[key] = _load_player(tmp / f"load_{key}.fmu", load, fmus[key])
            m = Master(step=dt, scheme="jacobi")
            notes = [f"run {label!r} of scenario {scenario_name!r}: stop at {stop_time!r} s (warm-up included)"]
            params = {"c_cmd": float(command)} if isinstance(command, int | float) else None
            m.add(FMUComponent("plant", fmus[key], parameters=params))
            m.add(FMUComponent("load", players[key]))
            m.connect("load.a_g" if load.is_seismic else "load.F", "plant.a_g" if load.is_seismic else "plant.F")
            if isinstance(command, ClosedLoop):
                notes.append(_closed_loop(m, tmp, label, command, dt))
            elif command is not None and not isinstance(command, int | float):
                c = np.asarray(command, dtype=float)
                cmd = export_table_player(tmp / f"command_{label}.fmu", names=["c_cmd"], table=c[:, None], dt=dt,
                                          units={"c_cmd": "N.s/m"}, model_identifier="command_player",
                                          description=f"damping command recorded in run {label!r} (open loop)")
                m.add(FMUComponent("command", cmd))
                m.connect("command.c_cmd", "plant.c_cmd")
                notes.append(_NOTE_REPLAY.format(label=label))
            elif command is not None:
                notes.append(f"run {label!r}: constant damping command plant.c_cmd = {float(command)!r} N s/m")
            path = folder / f"{label}.ssp"
            write_ssp(m, path, name=f"{scenario_name}-{label}", stop_time=stop_time, notes=notes)
            out[label] = path
    return out


# --------------------------------------------------------------------------- reading and running
def read_default_experiment(path) -> tuple[float | None, float | None]:
    """``(startTime, stopTime)`` of the ``ssd:DefaultExperiment`` of an ``.ssp`` or ``.ssd`` (None if absent), s."""
    path = Path(path)
    try:
        root = ssd_root(path)
    except TopologyError as exc:
        raise ScenarioError(f"{path}: expected an SSP archive (.ssp with SystemStructure.ssd) or an .ssd file, "
                            f"got an unreadable file ({exc})") from None
    exp = root.find(f"{{{SSD_NS}}}DefaultExperiment")
    if exp is None:
        return None, None
    values = []
    for key in ("startTime", "stopTime"):
        text = exp.get(key)
        try:
            v = None if text is None else float(text)
        except ValueError:
            v = math.nan
        if v is not None and not math.isfinite(v):
            raise ScenarioError(f"{path}: ssd:DefaultExperiment {key}={text!r} is not a finite number (s)")
        values.append(v)
    return values[0], values[1]


def plant_component(master: Master) -> tuple[str, int]:
    """The component whose outputs follow the plant's names ``x_1..x_N`` and ``a_1..a_N``, and N.

    Raises
    ------
    ScenarioError
        None or several such components.
    """
    found = []
    for name, comp in master.components.items():
        try:
            xs, _ = comp.resolve("x")
            acc, _ = comp.resolve("a")
        except CosimError:
            continue
        outs = all(comp.channels[c].causality == "output" for c in (*xs, *acc))
        if outs and len(xs) == len(acc) and xs[0] == "x_1":
            found.append((name, len(xs)))
    if len(found) != 1:
        which = ", ".join(n for n, _ in found) or "none"
        raise ScenarioError(f"the system must have exactly one component with the plant's outputs x_1..x_N and "
                            f"a_1..a_N (floor displacements, m, and absolute accelerations, m/s2), got {which} "
                            f"(components: {', '.join(master.components)})")
    return found[0]


@dataclass(frozen=True)
class SSPRunResult:
    """A run of an SSP system.

    Attributes
    ----------
    path : Path
        The ``.ssp`` / ``.ssd``.
    plant : str
        The component recorded as the building.
    time : ndarray, shape (n,)
        Sample times, s.
    signals : dict of str to ndarray
        ``"x"``, ``"a"`` shape (n, N) (m, m/s^2) and, with a TMD, ``"stroke"`` (m), ``"damping"`` (N s/m)
        shape (n,).
    files : dict of str to Path
        What was written.
    notes : tuple of str
        The file's ``<masmpc:Note>`` texts and what was skipped.
    """

    path: Path
    plant: str
    time: np.ndarray
    signals: dict[str, np.ndarray]
    files: dict[str, Path] = field(default_factory=dict)
    notes: tuple[str, ...] = ()


def _notes(path: Path) -> list[str]:
    root = ssd_root(path)
    return [n.text or "" for n in root.iter("{urn:masmpc:cosim}Note")]


def run_ssp(path, out_dir=None, *, stop_time: float | None = None, step: float | None = None,
            figures: bool = True, rrd: bool = True, rrd_every: float = 0.05,
            log: Callable[[str], None] | None = None, overwrite: bool = False) -> SSPRunResult:
    """Run an SSP system under :class:`fmu.Master` and write its floor responses.

    Parameters
    ----------
    path : path-like
        ``.ssp`` archive or ``.ssd`` file.
    out_dir : path-like, optional
        Folder for ``responses.npz``, ``summary.json``, ``figures/`` and ``<name>.rrd``; None: write nothing.
        A :class:`scenarios.outputs.RunFolder` of kind ``"ssp"``, taken before the run starts (lock, manifest,
        atomic files; another command's folder is refused).
    stop_time : float, optional
        End time, s (default the file's ``ssd:DefaultExperiment stopTime``).
    step : float, optional
        Macro step, s (default our annotation's; required for a file without it).
    figures, rrd : bool
        Write the figures and the rerun recording (any number of floors).
    rrd_every : float
        Sample interval of the recording, s.
    log : callable, optional
        Receives progress lines.
    overwrite : bool
        The folder holds another command's files: remove those its manifest lists first instead of refusing.

    Raises
    ------
    ScenarioError
        Not an SSP file, no stop time, no plant-like component; an output folder that is not ours to write.
    fmu.TopologyError
        Unsupported SSP content (named by element), a missing FMU, unknown variables, no macro step.
    fmu.CosimError
        A component failed during the run.
    """
    log = log or (lambda _m: None)
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"system: expected an .ssp or .ssd file, got {str(path)!r} (no such file)")
    start, stop = read_default_experiment(path)
    if stop_time is None:
        stop_time = stop
    if stop_time is None:
        raise ScenarioError(f"{path}: no ssd:DefaultExperiment stopTime: give the stop time (--duration), s")
    if start not in (None, 0.0):
        raise ScenarioError(f"{path}: ssd:DefaultExperiment startTime={start!r}: only runs from 0 s are supported")
    master = read_ssp(path, step=step)
    plant, n_floors = plant_component(master)
    comp = master.components[plant]
    record = [f"{plant}.x", f"{plant}.a"]
    extra = [k for k in ("stroke", "damping") if k in comp.channels]
    record += [f"{plant}.{k}" for k in extra]
    notes = _notes(path)
    for n in notes:
        log(f"  note: {n}")
    log(f"system {path.name}: {len(master.components)} components ({', '.join(master.components)}), plant "
        f"'{plant}' with {n_floors} floors, {stop_time:g} s at {master.step:g} s")
    if out_dir is None:
        return _run_master(master, path, plant, record, extra, stop_time, notes)
    from .outputs import RunFolder, file_identity

    with RunFolder(out_dir, kind="ssp", identity=file_identity(path), overwrite=overwrite) as folder:
        result = _run_master(master, path, plant, record, extra, stop_time, notes)
        return _write_ssp_run(result, folder, figures=figures, rrd=rrd, rrd_every=rrd_every, log=log)


def _run_master(master, path: Path, plant: str, record: list[str], extra: list[str], stop_time: float,
                notes: list[str]) -> SSPRunResult:
    rec = master.run(stop_time=stop_time, record=record, every=master.step, on_error="return")
    if rec.error is not None:  # a component failed while running (not bad input): its CosimError
        raise rec.error
    signals = {"x": rec[f"{plant}.x"], "a": rec[f"{plant}.a"], **{k: rec[f"{plant}.{k}"] for k in extra}}
    return SSPRunResult(path=path, plant=plant, time=np.asarray(rec.time), signals=signals, notes=tuple(notes))


def _write_ssp_run(res: SSPRunResult, folder, *, figures: bool, rrd: bool, rrd_every: float,
                   log) -> SSPRunResult:
    from .report import write_figures
    from .rrd import write_rrd
    from .run_record import RunRecord

    out = folder.root
    files: dict[str, Path] = {}
    with folder.writing("responses.npz") as tmp:
        np.savez(tmp, time=res.time, **res.signals)
    files["responses"] = out / "responses.npz"
    x, a = res.signals["x"], res.signals["a"]
    summary = {"system": str(res.path), "plant": res.plant, "n_floors": x.shape[1], "duration_s": float(res.time[-1]),
               "peak_displacement_m": np.max(np.abs(x), axis=0).tolist(),
               "rms_displacement_m": np.sqrt(np.mean(x ** 2, axis=0)).tolist(),
               "peak_acceleration_m_s2": np.max(np.abs(a), axis=0).tolist(),
               "rms_acceleration_m_s2": np.sqrt(np.mean(a ** 2, axis=0)).tolist(), "notes": list(res.notes)}
    if "stroke" in res.signals:
        summary["peak_stroke_m"] = float(np.max(np.abs(res.signals["stroke"])))
    files["summary"] = folder.write_text("summary.json", json.dumps(summary, indent=1))
    notes = list(res.notes)
    if figures or rrd:
        label = "".join(c if c.isalnum() or c in "_.-" else "_" for c in res.path.stem) or "system"
        label = label.lstrip(".") or "system"  # a file name inside the folder: not hidden

        def record(k: int):
            return [RunRecord(label=label, time=res.time[::k], displacement=x[::k], acceleration=a[::k],
                              stroke=res.signals["stroke"][::k] if "stroke" in res.signals else None,
                              damping=res.signals["damping"][::k] if "damping" in res.signals else None,
                              n_floors=x.shape[1])]
        try:
            if figures:
                with folder.writing_folder("figures") as tmp_dir:
                    written = write_figures(tmp_dir, record(1))
                for p in written:
                    files[f"figure {p.stem}"] = out / "figures" / p.name
            if rrd:
                dt = float(res.time[1] - res.time[0]) if res.time.size > 1 else rrd_every
                k = max(1, int(round(rrd_every / dt)))
                with folder.writing(f"{label}.rrd") as tmp:
                    write_rrd(tmp, record(k), recording_id=label)
                files["rrd"] = out / f"{label}.rrd"
        except ScenarioError as exc:  # e.g. outputs the report cannot read as floors
            why = f"figures and recording skipped: {exc}"
            notes.append(why)
            log(f"  {why}")
    return SSPRunResult(path=res.path, plant=res.plant, time=res.time, signals=res.signals, files=files,
                        notes=tuple(notes))

