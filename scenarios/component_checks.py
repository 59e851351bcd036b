"""The checks of a scenario's external FMUs and their wiring before any run (:mod:`scenarios.components`).

:func:`check_components` opens every ``[[components]]`` FMU and FMU controller (called by
:func:`scenarios.environment.check_environment`); :func:`check_wiring` checks the connections against the
plant's variables when the run starts (the plant's names depend on the building). :func:`real_outputs` and
:func:`output_count` count what a run records of the components.
"""

from __future__ import annotations

import functools
import re
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from fmu import Port, PythonComponent
from fmu.errors import TopologyError

from .component_specs import BUILTIN, check_component_specs, check_controller_kinds, spec_error
from .errors import ScenarioError

__all__ = ["causality", "check_components", "check_wiring", "fmu_variables", "output_count", "real_outputs"]

def fmu_variables(file: Path, *, key: str, name: str = "fmu", path: Path | None = None, step: float | None = None,
                  parameters: Mapping[str, Any] = (), dt: float | None = None):
    """Check an FMU file before any run and return it as a (not instantiated) :class:`fmu.FMUComponent`.

    Checks: the file exists and is an FMU (a zip with a model description), FMI 2.0 or 3.0 with a
    Co-Simulation interface and a binary for this platform (fmpy's ``platform`` / ``platform_tuple``),
    every parameter exists, is a parameter and has the right type, ``step`` divides ``dt``.

    Parameters
    ----------
    file : Path
    key : str
        The scenario key of the FMU (``components[1]``, ``controllers[2]``): messages name ``<key>.fmu``,
        ``<key>.parameters.<name>``, ``<key>.step``.
    name : str
        The component's name (in messages about its variables).
    path : Path, optional
        The scenario file (for messages).
    step, dt : float, optional
        The component's step and the master's, s.
    parameters : mapping
        Parameter name -> value.

    Raises
    ------
    ScenarioError
    """
    import fmpy
    from fmpy import read_model_description

    from fmu import FMUComponent

    shown = str(file)
    if not Path(file).is_file():
        raise spec_error(path, f"{key}.fmu", "expected an existing FMU file", shown)
    try:
        md = read_model_description(str(file), validate=False)
    except Exception as exc:  # noqa: BLE001 -- fmpy raises bare Exception on bad files
        raise spec_error(path, f"{key}.fmu", f"expected an FMU (a zip with modelDescription.xml; {exc})", shown) from None
    if md.fmiVersion not in ("2.0", "3.0"):
        raise spec_error(path, f"{key}.fmu", f"expected an FMI 2.0 or 3.0 FMU, this one is FMI {md.fmiVersion}", shown)
    if md.coSimulation is None:
        raise spec_error(path, f"{key}.fmu", "expected an FMU with a Co-Simulation interface (this one has none)", shown)
    plat = fmpy.platform if md.fmiVersion == "2.0" else fmpy.platform_tuple
    lib = f"binaries/{plat}/{md.coSimulation.modelIdentifier}{fmpy.sharedLibraryExtension}"
    with zipfile.ZipFile(file) as z:
        if lib not in z.namelist():
            have = sorted({n.split("/")[1] for n in z.namelist() if n.startswith("binaries/") and n.count("/") >= 2})
            raise spec_error(path, f"{key}.fmu", f"expected a co-simulation binary for this platform ({lib}; the FMU has "
                       f"binaries for: {', '.join(have) or 'none'})", shown)
    if step is not None and dt is not None:
        r = dt / step
        if abs(r - round(r)) > 1e-9 * r or round(r) < 1:
            raise spec_error(path, f"{key}.step", f"expected a divisor of simulation.dt = {dt:g} s", step)
    comp = FMUComponent(name, file, step=step)
    for name, value in dict(parameters).items():
        ch = comp.channels.get(name)
        if ch is None:
            import difflib

            close = difflib.get_close_matches(name, [c for c, v in comp.channels.items() if v.causality == "parameter"],
                                              n=3)
            hint = f" (close matches: {', '.join(close)})" if close else ""
            raise spec_error(path, f"{key}.parameters.{name}", f"expected a variable of {Path(file).name}{hint}", name)
        if ch.causality != "parameter":
            raise spec_error(path, f"{key}.parameters.{name}", f"expected a parameter of {Path(file).name}, {name!r} is "
                       f"{'an' if ch.causality[:1] in 'aeiou' else 'a'} {ch.causality}", name)
        try:
            comp._check_value(name, value)
        except TopologyError as exc:
            raise spec_error(path, f"{key}.parameters.{name}", f"expected a value of the parameter's type ({exc})",
                       value) from None
    return comp


def causality(comp, var: str, want: str, *, key: str, path, value) -> tuple[str, ...]:
    try:
        chans, _ = comp.resolve(var)
    except TopologyError as exc:
        raise spec_error(path, key, f"expected a variable of '{comp.name}' ({exc})", value) from None
    for ch in chans:
        got = comp.channels[ch].causality
        if got != want:
            raise spec_error(path, key, f"expected {'an' if want[:1] in 'aeiou' else 'a'} {want} of '{comp.name}', "
                       f"'{ch}' is {'an' if got[:1] in 'aeiou' else 'a'} {got}", value)
    return chans


def check_components(sc) -> None:
    """Check a scenario's components, connections and FMU controllers before anything is built.

    Called by :func:`scenarios.environment.check_environment`. Checks each FMU (:func:`fmu_variables`), the connections' names
    and the external FMUs' variables (existence and causality); the plant's variables and the sizes are
    checked by :func:`check_wiring` when the run starts.

    Raises
    ------
    ScenarioError
        Naming the scenario file, the key and the value.
    """
    path = getattr(sc, "path", None)
    check_component_specs(sc)  # the specs' own values (also checked at construction)
    comps = {}
    for spec in sc.components:
        if spec.factory is not None:
            comps[spec.name] = spec.factory(spec.name)
            continue
        comps[spec.name] = fmu_variables(spec.fmu, key=spec.key, name=spec.name, path=path, step=spec.step,
                                         parameters=dict(spec.parameters), dt=sc.dt)
    named = {c.src_component for c in sc.connections} | {c.dst_component for c in sc.connections}
    for spec in sc.components:
        if spec.name not in named:
            raise spec_error(path, f"{spec.key}.name", "expected a component that a [[connections]] entry names (else "
                       "it takes part in no run)", spec.name)
    check_controller_kinds(sc, reading_files=True)  # an FMU controller's FMU (the others: at construction)
    seismic = bool(sc.load.seismic)
    builtin_out = {"load": ("a_g",) if seismic else ("F",), "sensors": ("y",), "ctrl": ("c_cmd",)}
    driven: dict[str, str] = {}
    for con in sc.connections:
        for end, comp_name, var, want in (("from", con.src_component, con.src_variable, "output"),
                                          ("to", con.dst_component, con.dst_variable, "input")):
            key = f"{con.key}.{end}"
            value = con.src if end == "from" else con.dst
            if comp_name in comps:
                causality(comps[comp_name], var, want, key=key, path=path, value=value)
            elif comp_name not in BUILTIN:
                raise spec_error(path, key, f"expected a component of [[components]] ({', '.join(comps) or 'none'}) or a "
                           f"built-in one ({', '.join(BUILTIN)})", value)
            elif want == "input" and comp_name not in ("plant", "sensors"):
                raise spec_error(path, key, f"expected an input of plant, sensors or a [[components]] FMU; the inputs of "
                           f"'{comp_name}' are the scenario's own", value)
            elif want == "output" and comp_name in builtin_out:
                base = re.sub(r"(\[\d+\]|_\d+)$", "", var)
                if base not in builtin_out[comp_name]:
                    raise spec_error(path, key, f"expected an output of '{comp_name}' "
                               f"({', '.join(builtin_out[comp_name])}, or one element like "
                               f"{builtin_out[comp_name][0]}[1])", value)
        if con.src_component in BUILTIN and con.dst_component in BUILTIN:
            raise spec_error(path, f"{con.key}.to", "expected a [[components]] FMU at one end (the wiring between built-in "
                       "components is the scenario's own)", con.dst)
        if con.dst in driven:
            raise spec_error(path, f"{con.key}.to", f"expected an input not driven by another connection (already driven by "
                       f"{driven[con.dst]})", con.dst)
        driven[con.dst] = f"{con.key} from {con.src!r}"


# --------------------------------------------------------------------------- the run's wiring
#: Units of the plant FMU's inputs (:mod:`fmu.export`); its outputs' are ``Plant.output_unit``.
_PLANT_INPUT_UNITS = {"c_cmd": "N.s/m", "f_a": "N", "a_g": "m/s2"}


def _stand_ins(building, n_sensors: int, seismic: bool) -> dict[str, Any]:
    """Components with the built-in components' channels and units (for :func:`check_wiring`): never run."""
    plant = building.plant
    plant_in = (*plant.input_names, "c_cmd")
    n_load = sum(1 for n in plant.input_names if n.startswith("F_"))
    load_out = (Port("a_g", unit="m/s2"),) if seismic else (Port("F", size=n_load, unit="N"),)
    ins = tuple(Port(n, unit=_PLANT_INPUT_UNITS.get(n, "N")) for n in plant_in)
    outs = tuple(Port(n, unit=plant.output_unit(n)) for n in plant.output_names)
    return {"plant": PythonComponent("plant", inputs=ins, outputs=outs),
            "load": PythonComponent("load", outputs=load_out),
            "sensors": PythonComponent("sensors", inputs=(Port("x", size=n_sensors),),
                                       outputs=(Port("y", size=n_sensors),)),
            "ctrl": PythonComponent("ctrl", outputs=(Port("c_cmd", unit="N.s/m"),))}


def check_wiring(sc, building) -> None:
    """The checks of the connections that need the building: the plant's variables (existence and causality),
    the load's and sensors' elements, the sizes and units of both ends, one driver per input channel.

    Called by :func:`scenarios.run_scenario` before the output folder is touched (``masmpc run`` exits 2).

    Parameters
    ----------
    sc : Scenario
    building : scenarios.run.Building
        The scenario's structures (its TMD plant names the plant's variables).

    Raises
    ------
    ScenarioError
    """
    if not sc.connections:
        return
    path = getattr(sc, "path", None)
    comps = _stand_ins(building, len(sc.sensor_names), bool(sc.load.seismic))
    for spec in sc.components:
        comps[spec.name] = spec.make()
    driven: dict[tuple[str, str], str] = {}
    for con in sc.connections:
        s = causality(comps[con.src_component], con.src_variable, "output", key=f"{con.key}.from", path=path,
                       value=con.src)
        d = causality(comps[con.dst_component], con.dst_variable, "input", key=f"{con.key}.to", path=path,
                       value=con.dst)
        if len(s) != len(d):
            raise spec_error(path, f"{con.key}.to", f"expected {len(s)} element(s) like {con.src!r}, {con.dst!r} has "
                       f"{len(d)}", con.dst)
        src_c, dst_c = comps[con.src_component], comps[con.dst_component]
        for a, b in zip(s, d, strict=True):
            ta, tb = src_c.channels[a].type, dst_c.channels[b].type
            if ta != tb:
                raise spec_error(path, f"{con.key}.to", f"expected the type of {con.src!r} ({ta}), '{con.dst_component}.{b}' "
                           f"is {tb}", con.dst)
            ua, ub = src_c.channels[a].unit, dst_c.channels[b].unit
            if ua and ub and ua != ub:  # what the master refuses (no unit conversion)
                raise spec_error(path, f"{con.key}.to", f"expected the unit of {con.src!r} ({ua!r}; no conversion), "
                           f"'{con.dst_component}.{b}' is in {ub!r}", con.dst)
        for ch in d:
            prev = driven.get((con.dst_component, ch))
            if prev is not None:
                raise spec_error(path, f"{con.key}.to", f"expected an input not driven by another connection "
                           f"('{con.dst_component}.{ch}' is driven by {prev})", con.dst)
            driven[(con.dst_component, ch)] = f"{con.key} from {con.src!r}"


def real_outputs(comp) -> tuple[str, ...]:
    """Names of a component's Real output channels (what a run records of it)."""
    return tuple(n for n, c in comp.channels.items() if c.causality == "output" and c.type == "Real")


def output_count(sc) -> int:
    """Real outputs of the scenario's external FMU components (what each evaluated run records of them; a
    Python component's outputs are not known before it is made and count 0). Each FMU's model description
    is read once per file version (:func:`_fmu_output_count`): this runs on every Scenario construction."""
    n = 0
    for spec in sc.components:
        if spec.fmu is None:
            continue
        try:
            st = Path(spec.fmu).stat()
            n += _fmu_output_count(str(Path(spec.fmu).resolve()), st.st_mtime_ns, st.st_size)
        except (OSError, ScenarioError):  # reported by check_components
            continue
    return n


@functools.lru_cache(maxsize=64)
def _fmu_output_count(file: str, _mtime_ns: int, _size: int) -> int:
    return len(real_outputs(fmu_variables(Path(file), key="components", name="fmu")))
