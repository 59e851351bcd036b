"""The ``masmpc`` command line.

``masmpc model NAME`` prints a structural model's summary; ``masmpc run SCENARIO`` runs a wind scenario
(a shipped name or a TOML file) and writes its results; ``masmpc scenarios`` lists the shipped ones.
Exit codes: 0 success, 1 a run failed (results so far are written), 2 bad arguments or scenario.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["main", "MODELS"]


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
        print(f"masmpc model: unknown model {args.name!r}; known models: {', '.join(sorted(MODELS))}",
              file=sys.stderr)
        return 2
    print(model_summary(args.name, builder(), n_modes=args.modes))
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from .errors import ScenarioError
    from .run import run_scenario
    from .scenario import load

    try:
        sc = load(args.scenario)
        changes = {}
        if args.duration is not None:
            changes["duration"] = args.duration
            changes["skip"] = min(sc.skip, 0.5 * args.duration)
        if args.seed is not None:
            changes["seed"] = args.seed
        if changes:
            sc = sc.replace(**changes)
    except ScenarioError as exc:
        print(f"masmpc run: {exc}", file=sys.stderr)
        return 2
    out = args.out or f"masmpc-{sc.name}"
    result = run_scenario(sc, out, log=print, figures=not args.no_figures, rrd=not args.no_rrd)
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


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from .scenario import load, shipped

    for name in shipped():
        print(f"{name:<24s} {load(name).description}")
    if args.kinds:
        print(kinds_text())
    return 0


def kinds_text() -> str:
    """The registered load and controller kinds with their scenario keys."""
    from dataclasses import MISSING, fields

    from .controllers import CONTROLLER_KINDS
    from .loads import LOAD_KINDS

    lines = ["", "load kinds ([load] kind = ...):"]
    for name, cls in LOAD_KINDS.items():
        doc = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
        lines.append(f"  {name:<16s} {doc}")
        lines.append(f"  {'':<16s} keys: {', '.join(cls.keys)}")
    lines += ["", "controller kinds ([[controllers]] kind = ...):"]
    for name, cls in CONTROLLER_KINDS.items():
        ref = " [full-knowledge reference]" if cls.reference else ""
        lines.append(f"  {name:<16s} {cls.summary}{ref}")
        for f in fields(cls):
            if f.name == "label":
                continue
            meta = f.metadata
            default = "" if f.default is MISSING else f" = {f.default!r}"
            unit = f" [{meta['unit']}]" if meta.get("unit") else ""
            lines.append(f"  {'':<16s}   {f.name}{default}{unit}  {meta.get('doc', '')}")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="masmpc", description="Structural-control co-simulation "
                                     "of the 76-storey benchmark building with a semi-active TMD.")
    sub = parser.add_subparsers(dest="command", required=True)
    p_model = sub.add_parser("model", help="print a structural model's summary")
    p_model.add_argument("name", help=f"model name ({', '.join(sorted(MODELS))})")
    p_model.add_argument("--modes", type=int, default=10, help="number of modes to list (default 10)")
    p_model.set_defaults(func=_cmd_model)
    p_run = sub.add_parser("run", help="run a scenario: the uncontrolled building and each controller")
    p_run.add_argument("scenario", help="a shipped scenario name (see 'masmpc scenarios') or a TOML file")
    p_run.add_argument("--out", help="output folder (default ./masmpc-<scenario name>)")
    p_run.add_argument("--duration", type=float, help="override the length of each run, s")
    p_run.add_argument("--seed", type=int, help="override the scenario's seed")
    p_run.add_argument("--no-figures", action="store_true", help="do not write the figures")
    p_run.add_argument("--no-rrd", action="store_true", help="do not write the rerun recording")
    p_run.set_defaults(func=_cmd_run)
    p_sc = sub.add_parser("scenarios", help="list the shipped scenarios (and with --kinds the load and controller "
                          "kinds with their keys)")
    p_sc.add_argument("--kinds", action="store_true", help="also list the load and controller kinds and their keys")
    p_sc.set_defaults(func=_cmd_scenarios)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``masmpc`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "modes", 1) < 1:
        parser.error(f"--modes must be at least 1, got {args.modes}")
    if getattr(args, "duration", None) is not None and not args.duration > 0:
        parser.error(f"--duration must be > 0 s, got {args.duration}")
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
