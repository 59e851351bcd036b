"""The ``masmpc`` command line.

``masmpc model NAME`` prints a structural model's summary; ``masmpc run SCENARIO`` runs a wind scenario
(a shipped name or a TOML file) and writes its results (``--ssp``: also each run as an SSP system), ``masmpc
run system.ssp`` runs an SSP system (:mod:`scenarios.ssp_export`); ``masmpc view OUT_DIR [--web]`` opens a
run's rerun recording (:mod:`scenarios.view`); ``masmpc sweep SCENARIO --vary KEY=VALUES --seeds N``
runs it over a grid of keys and load draws on Dask (:mod:`scenarios.sweeps`); ``masmpc scenarios`` lists the
shipped ones; ``masmpc reproduce [table2|noise|setpoint|deadtime|satmd|all] --seeds N --out DIR`` re-measures
the paper's experiments (:mod:`scenarios.reproduce`). Exit codes: 0 success, 1 a run (a case) failed or did
not finish after it started (results so far are written and marked), 2 bad input refused before anything is
built (arguments, the scenario with its overrides, its memory estimate, the output folder), 130 interrupted
(Ctrl-C; what was finished is written and marked). Every error is one line on stderr, ``masmpc <command>:
error: <what>``, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

__all__ = ["main", "MODELS"]


class _ArgumentError(Exception):
    """A bad command-line argument: one line on stderr and exit 2 (raised by the parser instead of exiting)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's wording on one line, without the usage block
        raise _ArgumentError(f"{self.prog}: error: {message} (see '{self.prog} -h')")


def _errors() -> tuple[type[BaseException], ...]:
    """The exceptions that reach the command line as a one-line message instead of a traceback."""
    from fmu import CosimError, PlantExportError
    from masmpc import ControlError, IdentificationError
    from structures import StructureError

    from .errors import ScenarioError

    # ArithmeticError: an overflow in the numerics of a run (e.g. a load key far outside physical values, 1e300 m/s)
    # fails the run (exit 1, run.json failed) in one line like the package's own errors
    return (ScenarioError, StructureError, CosimError, PlantExportError, ControlError, IdentificationError, OSError,
            MemoryError, ArithmeticError)


def _fail(prog: str, exc: BaseException | str, code: int) -> int:
    """Print ``prog: error: <what>`` as one line on stderr and return the exit ``code``."""
    from .errors import ScenarioError

    if isinstance(exc, str):
        what = exc
    elif isinstance(exc, OSError) and exc.strerror:
        what = f"{exc.filename}: {exc.strerror}" if exc.filename else exc.strerror
    elif isinstance(exc, ScenarioError):
        what = str(exc)  # names the key, the expected and the received value
    else:
        what = f"{type(exc).__name__}: {exc}"
    print(f"{prog}: error: {' '.join(what.split())}", file=sys.stderr)
    return code


def _benchmark(source: str) -> Callable[[], object]:
    def build():
        from structures import benchmark76

        return benchmark76.with_tmd(source)

    return build


#: Model names the command line knows, each a builder of a StructuralModel.
MODELS: dict[str, Callable[[], object]] = {
    "benchmark76": _benchmark("rebuilt"),
    "benchmark76-published": _benchmark("published"),
}


def model_summary(name: str, model, *, n_modes: int = 10) -> str:
    """A readable summary of a structural model with a TMD."""
    from structures import benchmark76

    lines = [f"model {name}: {model.source}"]
    n_floors = model.n_dof - (1 if model.tmd else 0)
    lines.append(f"  DOFs            {model.n_dof} ({n_floors} floors" + (" + TMD)" if model.tmd else ")"))
    building_mass = model.total_mass - (model.tmd.device.mass if model.tmd else 0.0)
    lines.append(f"  total mass      {building_mass / 1e3:,.1f} t building (r' M r)"
                 + (f" + {model.tmd.device.mass / 1e3:,.1f} t TMD" if model.tmd else ""))
    if model.elevations is not None:
        lines.append(f"  height          {model.elevations[:n_floors].max():.1f} m")
    if model.tmd is not None:
        bare = model.without_tmd()
        f5 = ", ".join(f"{f:.4f}" for f in bare.frequencies_hz(min(5, bare.n_dof)))
        z5 = ", ".join(f"{100 * z:.2f}" for z in bare.damping_ratios(min(5, bare.n_dof)))
        lines.append(f"  building alone  f = {f5} Hz; damping {z5} %")
    dm = model.damped_modes(n_modes)
    lines.append(f"  first {n_modes} modes (complex eigenvalues of the state matrix, TMD at nominal damping):")
    lines.append("     mode   f [Hz]   period [s]   damping [%]")
    for i, (f, z) in enumerate(zip(dm.frequencies_hz, dm.damping_ratios, strict=True)):
        lines.append(f"     {i + 1:4d}  {f:7.4f}   {1 / f:9.4f}   {100 * z:9.3f}")
    if model.tmd is not None:
        dev = model.tmd.device
        tun = dev.tuning
        lines.append(f"  TMD on {model.dof_labels[model.tmd.floor_index]}: mass {dev.mass / 1e3:.1f} t, "
                     f"k {dev.stiffness / 1e3:.1f} kN/m, c {dev.damping / 1e3:.2f} kN s/m, "
                     f"f {dev.frequency_hz:.4f} Hz")
        if tun is not None:
            lines.append(f"    tuning: {tun.rule} to mode {tun.mode} ({tun.structure_frequency_hz:.4f} Hz), "
                         f"modal mass {tun.modal_mass / 1e3:,.0f} t (top-normalised), mass ratio "
                         f"{100 * tun.mass_ratio:.3f} %, damping ratio {100 * tun.damping_ratio:.2f} %")
        lines.append(f"    semi-active damping range [{dev.c_min / 1e3:.2f}, {dev.c_max / 1e3:.2f}] kN s/m")
    if name.startswith("benchmark76"):
        t = benchmark76.floor_table()
        lines.append(f"  sources: Yang, Agrawal, Samali, Wu, J. Eng. Mech. 130(4) 2004; "
                     f"{'published B76_inp.mat' if 'published' in name else 'rebuilt from floors.csv (76-element cantilever, Guyan condensation) with the 76 modal damping ratios of damping_ratios.csv'}")
        lines.append(f"  note: the benchmark text gives 153,000 t; the matrices hold {np.sum(t['floor_mass']) / 1e3:,.0f} t "
                     "of lumped floor mass plus the beam mass; the TMD is sized on the first modal mass")
    return "\n".join(lines)


def _cmd_model(args: argparse.Namespace) -> int:
    builder = MODELS.get(args.name)
    if builder is None:
        return _fail("masmpc model", f"unknown model {args.name!r}; known models: {', '.join(sorted(MODELS))}", 2)
    try:
        model = builder()  # the matrices only (well under a second); the DOF count is the model's
        if args.modes > model.n_dof:
            return _fail("masmpc model", f"--modes: expected at most {model.n_dof} (the model's DOFs), got "
                                         f"{args.modes}", 2)
        text = model_summary(args.name, model, n_modes=args.modes)
    except _errors() as exc:
        return _fail("masmpc model", exc, 1)
    print(text)
    return 0


def _manifest(out: Path):
    """The manifest of the run in ``out`` (None: none or unreadable)."""
    from .errors import ScenarioError
    from .outputs import read_manifest

    try:
        return read_manifest(out)
    except (ScenarioError, OSError):
        return None


def _started(out: Path, before) -> bool:
    """The command wrote its own manifest into ``out`` (it started: a failure now is exit 1, not a refusal)."""
    return _manifest(out) not in (None, before)


def _interrupted(prog: str, exc: BaseException, what: str) -> int:
    """Ctrl-C (exit 130) or SIGTERM (exit 143, :class:`scenarios.outputs.Terminated`): one line on stderr."""
    from .outputs import Terminated

    term = isinstance(exc, Terminated)
    print(f"{prog}: {'terminated (SIGTERM)' if term else 'interrupted'}; {what}", file=sys.stderr)
    return 143 if term else 130


def _writable_folder(out: Path, *, check_file: bool = False) -> str | None:
    """Make the output folder ``out`` and try writing into it: None, or the ``--out`` error (also when ``out``
    is a file, with ``check_file``)."""
    from .folder_names import PROBE

    if check_file and out.exists() and not out.is_dir():
        return f"--out: expected a folder, got the file {out}"
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / PROBE
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        return f"--out: cannot write to {out} ({exc.strerror or exc})"
    return None


def _cmd_run_ssp(args: argparse.Namespace) -> int:
    """``masmpc run system.ssp``: run an SSP system (scenarios.ssp_export.run_ssp)."""
    from .ssp_export import run_ssp

    for opt, given in (("--seed", args.seed is not None), ("--ssp", args.ssp)):
        if given:
            return _fail("masmpc run", f"{opt}: not for an SSP system ({args.scenario}); it is for scenarios", 2)
    out = Path(args.out or f"masmpc-{Path(args.scenario).stem}")
    if out.exists() and not out.is_dir():
        return _fail("masmpc run", f"--out: expected a folder, got the file {out}", 2)
    if not Path(args.scenario).is_file():
        return _fail("masmpc run", f"system: expected an .ssp or .ssd file, got {args.scenario!r} (no such file)", 2)
    problem = _writable_folder(out)
    if problem:
        return _fail("masmpc run", problem, 2)
    before = _manifest(out)
    try:
        res = run_ssp(args.scenario, out, stop_time=args.duration, step=args.dt, figures=not args.no_figures,
                      rrd=not args.no_rrd, log=print, overwrite=args.overwrite)
    except _errors() as exc:  # refused before the run (the file, its content, a missing FMU, the folder): exit 2
        from fmu import TopologyError

        from .errors import ScenarioError

        refused = isinstance(exc, ScenarioError | TopologyError) and not _started(out, before)
        return _fail("masmpc run", exc, 2 if refused else 1)
    except KeyboardInterrupt as exc:
        return _interrupted("masmpc run", exc, f"what the run had finished is in {out} (run.json: interrupted)")
    x = res.signals["x"]
    print(f"\n{res.plant}: peak |x_{x.shape[1]}| = {np.max(np.abs(x[:, -1])):.4g} m, "
          f"RMS a_{x.shape[1]} = {np.sqrt(np.mean(res.signals['a'][:, -1] ** 2)):.4g} m/s2 over {res.time[-1]:g} s")
    for key, path in res.files.items():
        print(f"  {key:<10s} {path}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from .run import run_scenario
    from .scenario import check_environment, read

    if str(args.scenario).lower().endswith((".ssp", ".ssd")):
        return _cmd_run_ssp(args)

    # bad input (exit 2) is refused here, before anything is built: the scenario with its overrides (every
    # check of Scenario, then its files, FMUs and memory estimate: check_environment) and the output folder
    try:
        sc = read(args.scenario)
        changes = {}
        if args.duration is not None:
            changes["duration"] = args.duration
            changes["skip"] = min(sc.skip, 0.5 * args.duration)
        if args.seed is not None:
            changes["seed"] = args.seed
        if args.dt is not None:
            changes["dt"] = args.dt
        if changes:
            sc = sc.replace(**changes)
        check_environment(sc)
    except _errors() as exc:
        return _fail("masmpc run", exc, 2)
    out = Path(args.out or f"masmpc-{sc.name}")
    problem = _writable_folder(out, check_file=True)
    if problem:
        return _fail("masmpc run", problem, 2)
    before = _manifest(out)
    try:
        result = run_scenario(sc, out, log=print, figures=not args.no_figures, rrd=not args.no_rrd,
                              overwrite=args.overwrite, ssp=args.ssp, environment_checked=True)
    except _errors() as exc:
        # refused before it started (the folder holds another run, is locked, ...: no manifest of its own
        # written) is bad input, exit 2; failed after it started (what it had is written, run.json says
        # failed) exit 1
        return _fail("masmpc run", exc, 1 if _started(out, before) else 2)
    except KeyboardInterrupt as exc:
        return _interrupted("masmpc run", exc, f"what the run had finished is in {out} (run.json: interrupted)")
    print()
    print(f"criteria against the uncontrolled building (evaluated from t = {sc.skip:g} s to {sc.duration:g} s, "
          f"after a {result.warmup:g} s warm-up):")
    print(result.table())
    print()
    for key, path in result.files.items():
        print(f"  {key:<10s} {path}")
    for label, err in result.errors.items():
        print(f"masmpc run: run {label!r} failed: {err}", file=sys.stderr)
    return 1 if result.errors else 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .errors import ScenarioError
    from .scenario import read
    from .sweeps import sweep

    try:
        sc = read(args.scenario)  # the sweep checks the environment of its points (check_environment)
        if args.duration is not None:
            sc = sc.with_keys({"simulation.duration": args.duration,
                               "simulation.skip": min(sc.skip, 0.5 * args.duration)})
    except _errors() as exc:
        return _fail("masmpc sweep", exc, 2 if isinstance(exc, ScenarioError) else 1)
    out = Path(args.out or f"masmpc-sweep-{sc.name}")
    before = _manifest(out)
    try:
        result = sweep(sc, args.vary or None, seeds=args.seeds, out=out, workers=args.workers,
                       scheduler=args.scheduler, retry_failed=args.retry_failed, reference=args.reference,
                       fmu_dir=args.fmu_dir, figures=not args.no_figures, progress=not args.no_progress,
                       log=print, overwrite=args.overwrite,
                       **({} if args.max_cases is None else {"max_cases": args.max_cases}))
    except _errors() as exc:  # the sweep checks every grid point and its folder before it runs anything (a
        # refusal: exit 2); an error after it started is exit 1 (a case's own failure is a row, not an exception)
        refused = isinstance(exc, ScenarioError) and not _started(out, before)
        return _fail("masmpc sweep", exc, 2 if refused else 1)
    except KeyboardInterrupt as exc:
        return _interrupted("masmpc sweep", exc, f"the finished cases are in {out}: run the same command again "
                            "to run only the missing ones")
    print()
    print(sweep_text(result))
    for key, path in result.files.items():
        print(f"  {key:<12s} {path}")
    if result.lost:
        print(f"masmpc sweep: {len(result.lost)} of {result.n_cases} cases did not finish (worker or scheduler "
              "lost): run the same command again to run them", file=sys.stderr)
    if result.failed:
        print(f"masmpc sweep: {len(result.failed)} of {result.n_cases} cases had an error (see the error column of "
              f"{result.files.get('results_csv', 'the results')}; --retry-failed reruns them)", file=sys.stderr)
    return 0 if result.ok else 1


def sweep_text(result) -> str:
    """J1 and J3 of a sweep: mean and interval per grid point and controller, and the paired differences."""
    keys = result.grid.keys
    lines = [f"sweep {result.scenario.name}: {result.n_cases} cases ({len(result.grid)} grid points x "
             f"{result.n_seeds} draws; {result.n_run} run now, {result.n_resumed} found finished) in "
             f"{result.wall_time:.1f} s"]

    def fmt(v):
        return "-" if v is None else f"{v:.4f}"

    def point(r):
        return ", ".join(f"{k}={r[k]!r}" for k in keys) or "-"

    summary = [r for r in result.summary.to_pylist() if r["metric"] in ("J1", "J3")]
    if summary:
        lines.append(f"{'grid point':<32s} {'controller':<22s} {'metric':<6s} {'n':>3s} {'mean':>8s}  interval")
        for r in summary:
            lines.append(f"{point(r):<32s} {r['controller']:<22s} {r['metric']:<6s} {r['n']:3d} {fmt(r['mean']):>8s}"
                         f"  [{fmt(r['ci_low'])}, {fmt(r['ci_high'])}]")
    paired = [r for r in result.paired.to_pylist() if r["metric"] in ("J1", "J3")]
    if paired:
        lines += ["", "paired differences against the reference (same draws):",
                  f"{'grid point':<32s} {'controller':<22s} {'metric':<6s} {'n':>3s} {'diff':>8s}  interval"]
        for r in paired:
            lines.append(f"{point(r):<32s} {r['controller'] + ' - ' + r['reference']:<22s} {r['metric']:<6s} "
                         f"{r['n']:3d} {fmt(r['mean_difference']):>8s}  [{fmt(r['ci_low'])}, {fmt(r['ci_high'])}]")
    return "\n".join(lines)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import EXPERIMENTS, reproduce

    prog = "masmpc reproduce"
    names = list(dict.fromkeys(args.experiment))
    unknown = [n for n in names if n not in EXPERIMENTS and n != "all"]
    if unknown or ("all" in names and len(names) > 1):
        what = f"unknown experiment {', '.join(map(repr, unknown))}" if unknown else "'all' with other names"
        return _fail(prog, f"experiment: {what}; expected one or more of {', '.join(EXPERIMENTS)}, or all", 2)
    for opt in ("seeds", "lstm_seeds"):
        if getattr(args, opt) < 1:
            return _fail(prog, f"--{opt.replace('_', '-')}: expected an integer >= 1, got {getattr(args, opt)}", 2)
    if args.lstm_epochs is not None and args.lstm_epochs < 1:
        return _fail(prog, f"--lstm-epochs: expected an integer >= 1, got {args.lstm_epochs}", 2)
    if args.lstm_control_time is not None and not (np.isfinite(args.lstm_control_time)
                                                   and args.lstm_control_time > 0):
        return _fail(prog, f"--lstm-control-time: expected a finite number > 0 s, got {args.lstm_control_time}", 2)
    out = Path(args.out or "masmpc-reproduce")
    if out.exists() and not out.is_dir():
        return _fail(prog, f"--out: expected a folder, got the file {out}", 2)
    table2 = {"lstm_seeds": args.lstm_seeds, "lstm_control_time": args.lstm_control_time}
    if args.lstm_epochs is not None:
        table2["lstm_epochs"] = args.lstm_epochs
    selected = list(EXPERIMENTS) if names == ["all"] else names
    options = {"table2": table2} if "table2" in selected else {}
    before = _manifest(out)
    try:
        results = reproduce(selected, seeds=args.seeds, out=out, seed=args.seed, log=print, options=options)
    except KeyboardInterrupt as exc:
        return _interrupted(prog, exc, f"the experiments that finished are in {out}")
    except _errors() as exc:
        from .errors import ScenarioError

        refused = isinstance(exc, ScenarioError) and not _started(out, before)
        return _fail(prog, exc, 2 if refused else 1)
    print()
    for name, res in results.items():
        print(f"  {name:<9s} {res.elapsed:7.1f} s  {out / (name + '.md')}")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from .view import view

    # bad input (no recording, no viewer, bad ports, no display) is exit 2; the viewer failing after it
    # started is exit 1
    try:
        view(args.out_dir, web=args.web, port=args.port, grpc_port=args.grpc_port, bind=args.bind, host=args.host)
    except _errors() as exc:
        return _fail("masmpc view", exc, 2)
    except KeyboardInterrupt:
        print("masmpc view: stopped", file=sys.stderr)
        return 0
    return 0


def _cmd_export_controller(args: argparse.Namespace) -> int:
    """``masmpc export-controller RUN_DIR``: a run's deployed lq controller as an FMU
    (scenarios.controller_export)."""
    from .controller_export import export_controller, run_designs

    prog = "masmpc export-controller"
    try:
        designs = run_designs(args.run_dir)
    except _errors() as exc:
        return _fail(prog, exc, 2)
    if not designs:
        return _fail(prog, f"RUN_DIR: expected a run with an exportable controller (kind 'lq' deployed; a fallback "
                           f"to passive, smpc and adaptive_lq are not), got none in {args.run_dir}", 2)
    label = args.label
    if label is None:
        if len(designs) > 1:
            return _fail(prog, f"--label: the run has several exportable controllers, expected one of "
                               f"{', '.join(sorted(designs))}", 2)
        label = next(iter(designs))
    if label not in designs:
        return _fail(prog, f"--label: expected one of {', '.join(sorted(designs))}, got {label!r}", 2)
    out = Path(args.out) if args.out else Path(f"controller_{label}.fmu")
    try:
        path = export_controller(designs[label], out, fmi_version=args.fmi_version)
    except _errors() as exc:
        return _fail(prog, exc, 1)
    d = designs[label]
    print(f"controller {label!r}: order {d.order} on {', '.join(d.sensors)} every {d.period:g} s, FMI "
          f"{args.fmi_version} Co-Simulation FMU written to {path}")
    return 0


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from .scenario import load, shipped

    for name in shipped():
        print(f"{name:<24s} {load(name).description}")
    if args.kinds:
        print(kinds_text())
    return 0


def kinds_text() -> str:
    """Every table's keys with their defaults and units (``masmpc scenarios --kinds`` / ``--keys``): the kinds of
    ``[building]``, ``[damper]``, ``[load]`` and ``[[controllers]]`` (each kind's summary and keys), ``[tmd]``,
    ``[simulation]``, ``[sensors]``, ``[training]``, the ``[[faults]]`` kinds, and the ``[[components]]`` /
    ``[[connections]]`` sections."""
    from .buildings import BUILDING_KINDS, TMDSpec
    from .components import keys_text
    from .controllers import CONTROLLER_KINDS
    from .damper import damper_kinds_lines
    from .faults import FAULT_KINDS
    from .loads import LOAD_KINDS
    from .registry import key_lines
    from .scenario import SensorSpec, SimulationSpec, TrainingSpec

    lines = BUILDING_KINDS.kinds_lines("building kinds ([building] kind = ..., default benchmark76):")
    lines += ["", "the TMD ([tmd]):", *key_lines(TMDSpec)]
    lines += damper_kinds_lines()
    lines += LOAD_KINDS.kinds_lines("load kinds ([load] kind = ...):")
    lines += CONTROLLER_KINDS.kinds_lines("controller kinds ([[controllers]] kind = ...):")
    from .sensors import SensorModel

    for table, spec in (("[simulation]", SimulationSpec), ("[sensors]", SensorSpec),
                        ("[sensors.models.<signal>] (the errors of one signal, in its unit)", SensorModel),
                        ("[training]", TrainingSpec)):
        lines += ["", f"{table}:", *key_lines(spec)]
    lines += FAULT_KINDS.kinds_lines("sensor fault kinds ([[faults]] kind = ..., start in s after the warm-up):")
    return "\n".join([*lines, "", keys_text()])


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="masmpc", description="Structural-control co-simulation "
                                     "of the 76-storey benchmark building with a semi-active TMD.")
    sub = parser.add_subparsers(dest="command", required=True)
    p_model = sub.add_parser("model", help="print a structural model's summary")
    p_model.add_argument("name", help=f"model name ({', '.join(sorted(MODELS))})")
    p_model.add_argument("--modes", type=int, default=10, help="number of modes to list (default 10)")
    p_model.set_defaults(func=_cmd_model)
    p_run = sub.add_parser("run", help="run a scenario: the uncontrolled building and each controller")
    p_run.add_argument("scenario", help="a shipped scenario name (see 'masmpc scenarios'), a TOML file, or an "
                       "SSP system (.ssp / .ssd) to run under the master")
    p_run.add_argument("--out", help="output folder (default ./masmpc-<scenario name>)")
    p_run.add_argument("--duration", type=float, help="override the length of each run, s")
    p_run.add_argument("--seed", type=int, help="override the scenario's seed")
    p_run.add_argument("--dt", type=float, help="override the master and FMU step, s (it must divide the run's "
                                                "times and the controllers' intervals)")
    p_run.add_argument("--no-figures", action="store_true", help="do not write the figures")
    p_run.add_argument("--no-rrd", action="store_true", help="do not write the rerun recording")
    p_run.add_argument("--ssp", action="store_true", help="also write every run as a standard SSP system "
                       "OUT/ssp/<run>.ssp (plant FMU, load as a table-player FMU, damping command)")
    p_run.add_argument("--overwrite", action="store_true", help="the output folder holds another run: remove "
                       "that run's files (those its run.json lists) first instead of refusing")
    p_run.set_defaults(func=_cmd_run)
    p_sw = sub.add_parser("sweep", help="run a scenario over a grid of its keys and several load draws (Dask)")
    p_sw.add_argument("scenario", help="a shipped scenario name or a TOML file")
    p_sw.add_argument("--vary", action="append", metavar="KEY=VALUES",
                      help="a dotted scenario key and its values: a list 10,15,20 or a range 10:40:5 (stop "
                           "included); repeat for a full grid")
    p_sw.add_argument("--seeds", type=int, default=1, help="load draws per grid point (default 1)")
    p_sw.add_argument("--max-cases", type=int, default=None, help="the most cases (grid points x seeds) the "
                      "sweep accepts before it starts (default 10,000); raise it for a larger study")
    where = p_sw.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="worker processes of the local Dask cluster (default: cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler (tcp://host:8786)")
    p_sw.add_argument("--out", help="results folder (default ./masmpc-sweep-<scenario name>); rerun with the "
                                    "same arguments to resume")
    p_sw.add_argument("--retry-failed", action="store_true", help="also rerun the cases that had an error")
    p_sw.add_argument("--duration", type=float, help="override the length of each run, s")
    p_sw.add_argument("--reference", default="passive", help="run label of the paired differences (default "
                                                              "passive)")
    p_sw.add_argument("--fmu-dir", help="a folder every worker can read for the plant FMUs (default OUT/fmu "
                                        "locally, a temporary folder on each remote worker)")
    p_sw.add_argument("--no-figures", action="store_true", help="do not write the figures")
    p_sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    p_sw.add_argument("--overwrite", action="store_true", help="remove the results found in the folder (of this "
                      "or another sweep, or of a run) and start afresh instead of resuming or refusing")
    p_sw.set_defaults(func=_cmd_sweep)
    p_vw = sub.add_parser("view", help="open a run's rerun recording in the viewer (--web: serve it to a browser)")
    p_vw.add_argument("out_dir", help="the output folder of a run (masmpc run ... --out OUT_DIR)")
    p_vw.add_argument("--web", action="store_true", help="serve rerun's web viewer and print its address "
                      "instead of opening the native viewer (for a remote machine)")
    p_vw.add_argument("--port", type=int, default=9090, help="--web: HTTP port of the web viewer (default 9090)")
    p_vw.add_argument("--grpc-port", type=int, default=9876, help="--web: port of rerun's gRPC server holding "
                      "the recording (default 9876); the browser connects to both")
    p_vw.add_argument("--bind", default="127.0.0.1", help="--web: address to listen on (default 127.0.0.1: "
                      "tunnel both ports with ssh -L; 0.0.0.0 for every interface)")
    p_vw.add_argument("--host", help="--web: host name the browser uses, in the printed address (default "
                                     "localhost)")
    p_vw.set_defaults(func=_cmd_view)
    p_ex = sub.add_parser("export-controller", help="write a run's deployed lq controller as an FMI Co-Simulation "
                          "FMU (its law, gain and sampling as the run ran it)")
    p_ex.add_argument("run_dir", help="the output folder of a finished run (masmpc run ... --out RUN_DIR)")
    p_ex.add_argument("--label", help="the controller's run label (default: the run's only exportable one)")
    p_ex.add_argument("--fmi-version", choices=("2.0", "3.0"), default="2.0", help="FMI version (default 2.0)")
    p_ex.add_argument("--out", help="the .fmu to write (default ./controller_<label>.fmu)")
    p_ex.set_defaults(func=_cmd_export_controller)
    p_sc = sub.add_parser("scenarios", help="list the shipped scenarios (and with --kinds / --keys every table's "
                          "kinds and keys)")
    p_sc.add_argument("--kinds", "--keys", action="store_true", help="also list every table's keys with their "
                      "defaults and units: the kinds of [building], [damper], [load] and [[controllers]], [tmd], "
                      "[simulation], [sensors], [training], [[faults]], [[components]] and [[connections]]")
    p_sc.set_defaults(func=_cmd_scenarios)
    p_re = sub.add_parser("reproduce", help="re-measure the paper's experiments on the true systems and write our "
                          "values beside the paper's (table2, noise, setpoint, deadtime, satmd or all)")
    p_re.add_argument("experiment", nargs="*", default=["all"],
                      help="table2, noise, setpoint, deadtime, satmd or all (default all)")
    p_re.add_argument("--seeds", type=int, default=5, help="repetitions per experiment: mean and std over them "
                                                           "(default 5)")
    p_re.add_argument("--seed", type=int, default=2026, help="root seed of every draw (default 2026)")
    p_re.add_argument("--out", help="output folder for <name>.csv, <name>.md and figures (default "
                                    "./masmpc-reproduce)")
    p_re.add_argument("--lstm-epochs", type=int, default=None, help="LSTM baseline training epochs (default 200; "
                                                                    "the paper's 1000 take ~15 min per seed)")
    p_re.add_argument("--lstm-seeds", type=int, default=1, help="seeds the LSTM baseline runs on (default 1)")
    p_re.add_argument("--lstm-control-time", type=float, default=None,
                      help="length of the LSTM-MPC control stage, s (default 15 s Lotka-Volterra, 5 s Lorenz)")
    p_re.set_defaults(func=_cmd_reproduce)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``masmpc`` console script; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)

        def bad(message):
            sub = f"masmpc {args.command}"
            raise _ArgumentError(f"{sub}: error: {message} (see '{sub} -h')")

        if getattr(args, "modes", 1) < 1:
            bad(f"--modes must be at least 1, got {args.modes}")
        for opt in ("duration", "dt"):
            v = getattr(args, opt, None)
            if v is not None and not (np.isfinite(v) and v > 0):
                bad(f"--{opt} must be a finite number > 0 s, got {v}")
        if getattr(args, "seed", None) is not None and args.seed < 0:
            bad(f"--seed must be an integer >= 0, got {args.seed}")
        if args.command == "sweep":
            if args.seeds < 1:
                bad(f"--seeds must be at least 1, got {args.seeds}")
            if args.workers is not None and args.workers < 1:
                bad(f"--workers must be at least 1, got {args.workers}")
            if args.max_cases is not None and args.max_cases < 1:
                bad(f"--max-cases must be at least 1, got {args.max_cases}")
    except _ArgumentError as exc:
        print(exc, file=sys.stderr)
        return 2
    try:
        return args.func(args)
    except _errors() as exc:  # what a command did not map itself failed while it ran
        return _fail(f"masmpc {args.command}", exc, 1)
    except KeyboardInterrupt as exc:  # before a run started (reading the scenario, the checks) or elsewhere
        return _interrupted(f"masmpc {args.command}", exc, "nothing was finished")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
