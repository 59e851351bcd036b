"""Stage 2 of the run (:mod:`scenarios.run`): the plant FMUs, exported into the run's folder or a cache.

Every run steps its plant as a standard co-simulation FMU (:func:`fmu.export_plant`): ``<stem>_tmd`` (the
building with its TMD, for the TMD runs and the training run) and ``<stem>_bare`` (the uncontrolled runs),
plus the device FMUs of a ``[damper]`` kind (:meth:`scenarios.damper.DamperKind.export`).

The cache (``run_scenario(fmu_cache=...)``, used by sweeps and studies) keeps one folder per key::

    <cache>/<model>-<first 16 hex digits of the SHA-256 of the key>/<model>.fmu
    <cache>/<model>-<...>/key.json      {"key": the key (fmu_cache_key), "fmu_sha256": the FMU's SHA-256},
                                        written after the FMU

A cached FMU is trusted by its content, not its name (:func:`cached_fmu`): ``key.json`` records the
SHA-256 of the FMU as exported, and every use hashes the file again; an FMU whose bytes differ (another
TMD's FMU copied into the slot, a truncated file, a ``key.json`` of an older version without the digest)
is exported again into its slot before it is used, never used as it is. ``key.json`` is written atomically
after the FMU, so a matching pair means a complete export; concurrent exports of one key write the same
content (atomic replace; the zip's time stamps differ, so a stamp and an FMU of two racing exports may
disagree: the next use then exports once more, it never uses a wrong FMU). ``run_scenario(write=False, fmu_cache=...)`` writes
nothing into its ``out_dir`` (no manifest either); without a cache both plant FMUs are exported into the
run's ``fmu/`` on every call.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmu import export_plant

from ._checks import sha256_file
from .assembly import Assembly, Building
from .errors import ScenarioError

__all__ = ["FMURequest", "PlantFMUs", "cached_fmu", "cached_plant_fmu", "export_fmus", "fmu_cache_key", "plant_fmu_names",
           "plant_fmus"]


def plant_fmu_names(sc) -> dict[str, str]:
    """Model identifiers (and file stems) of the scenario's plant FMUs: ``{"tmd": "<stem>_tmd", "bare":
    "<stem>_bare"}`` with the building's :attr:`~scenarios.buildings.BuildingKind.fmu_stem` (``b76`` for the
    benchmark, the floor table's or matrices file's name otherwise)."""
    stem = sc.building.fmu_stem
    return {"tmd": f"{stem}_tmd", "bare": f"{stem}_bare"}


def fmu_cache_key(sc, which: str) -> dict[str, Any]:
    """What the plant FMU ``which`` (``"tmd"`` or ``"bare"``, :func:`plant_fmu_names`) of ``sc`` depends on:
    its model identifier, the building keys (the TMD's and a damper device's, ``{"damper": "mr"}``, only for
    ``"tmd"``), the step, the FMI version and the package version. (The MR damper's own FMU has its key in
    :meth:`scenarios.damper.MRDamperKind.export`.)"""
    from importlib.metadata import version

    if which not in ("tmd", "bare"):
        raise ScenarioError(f"fmu_cache_key: which must be 'tmd' or 'bare', got {which!r}")
    key: dict[str, Any] = {"model": plant_fmu_names(sc)[which], **sc.building.cache_key(), "dt": sc.dt,
                           "fmi_version": sc.fmi_version, "package": version("masmpc")}
    if which == "tmd":
        key.update(tmd_mass=sc.tmd_mass, tmd_rule=sc.tmd_rule, tmd_floor=sc.tmd_floor)
        if sc.tmd != type(sc.tmd)(mass=sc.tmd.mass, rule=sc.tmd.rule, floor=sc.tmd.floor):
            key["tmd"] = sc.tmd.cache_key()  # the keys beyond the first three (bounds, mode, ratio)
        key.update(sc.damper.plant_cache_key())  # {} for the ideal damper
    return key


def cached_plant_fmu(sc, plant, cache: Path, which: str) -> Path:
    """The plant FMU ``which`` of ``sc`` in the cache folder ``cache`` (see the module docstring), exported
    from ``plant`` (a :class:`structures.Plant`) when it is missing or not the one its key describes.
    Returns its path."""
    model = plant_fmu_names(sc)[which]
    return cached_fmu(Path(cache), model, fmu_cache_key(sc, which),
                      lambda path: export_plant(plant, path, fmi_version=sc.fmi_version, step=sc.dt,
                                                model_identifier=model))


def _trusted(path: Path, stamp: Path, key: dict) -> bool:
    """The FMU ``path`` is the one ``stamp`` (key.json) records for ``key``, byte for byte."""
    try:
        rec = json.loads(stamp.read_text(encoding="utf-8"))
        return (isinstance(rec, dict) and rec.get("key") == json.loads(json.dumps(key))
                and isinstance(rec.get("fmu_sha256"), str) and rec["fmu_sha256"] == sha256_file(path))
    except (OSError, UnicodeDecodeError, ValueError):
        return False


def cached_fmu(cache: Path, model: str, key: dict, export: Callable[[Path], object]) -> Path:
    """The FMU ``<cache>/<model>-<hash of key>/<model>.fmu`` (the protocol of the module docstring): used when
    its ``key.json`` records ``key`` and the SHA-256 of its bytes, else written by ``export(path)`` (atomic
    itself) and stamped with its digest. Shared by the plant FMUs and the device FMUs of a ``[damper]``."""
    text = json.dumps(key, sort_keys=True)
    folder = Path(cache) / f"{model}-{hashlib.sha256(text.encode()).hexdigest()[:16]}"
    path, stamp = folder / f"{model}.fmu", folder / "key.json"
    for p in (folder, path, stamp):
        if p.is_symlink():
            raise ScenarioError(f"fmu_cache: {p} is a symbolic link (to {os.readlink(p)}); a cached FMU is trusted "
                                "only as a file of the cache: remove the link")
    if path.is_file() and stamp.is_file() and _trusted(path, stamp, key):
        return path
    folder.mkdir(parents=True, exist_ok=True)
    export(path)
    tmp = folder / f".key-{os.getpid()}-{threading.get_ident()}.json"
    tmp.write_text(json.dumps({"key": key, "fmu_sha256": sha256_file(path)}, sort_keys=True))
    os.replace(tmp, stamp)
    return path


def plant_fmus(sc, building: Building, folder, cache=None) -> dict[str, Path]:
    """The FMUs of the runs of ``sc`` by key (``"tmd"``, ``"bare"`` and a damper device's): from the cache
    folder ``cache`` (:func:`cached_plant_fmu`), or exported into ``fmu/`` of the run's folder ``folder`` (a
    :class:`scenarios.outputs.RunFolder`) when ``cache`` is None."""
    plants = {"tmd": building.fmu_plant, "bare": building.bare_plant}
    if cache is not None:
        fmus = {which: cached_plant_fmu(sc, plants[which], Path(cache), which) for which in ("tmd", "bare")}
    else:
        fmus = {}
        for which, model in plant_fmu_names(sc).items():
            with folder.writing(f"fmu/{model}.fmu", atomic=True) as path:  # export_plant renames into place
                fmus[which] = export_plant(plants[which], path, fmi_version=sc.fmi_version, step=sc.dt,
                                           model_identifier=model)
    return {**fmus, **sc.damper.export(sc, building, folder, cache)}


@dataclass(frozen=True, eq=False)
class FMURequest:
    """The input of :func:`export_fmus`.

    Attributes
    ----------
    assembly : Assembly
        The output of :func:`scenarios.assembly.assemble`.
    folder : scenarios.outputs.RunFolder or None
        The run's folder (the FMUs go into its ``fmu/`` without a cache).
    cache : path-like or None
        A folder of plant FMUs to reuse (see the module docstring).
    """

    assembly: Assembly
    folder: Any = None
    cache: Any = None


@dataclass(frozen=True, eq=False)
class PlantFMUs:
    """The output of :func:`export_fmus`: the assembly and its FMUs by key (:func:`plant_fmus`)."""

    assembly: Assembly
    fmus: dict[str, Path]

    def summary(self) -> list[str]:
        """The run log's lines about the building, its TMD, the damper and the FMUs."""
        sc, b = self.assembly.scenario, self.assembly.building
        p = b.plant
        lines = [f"scenario {sc.name}: {sc.building.describe()}, {b.model.n_dof} DOF, TMD "
                 f"{b.model.tmd.device.mass / 1e3:g} t on floor {sc.tmd_floor}, "
                 f"c in [{p.c_min:.4g}, {p.c_max:.4g}] N s/m (tuned {p.c_nominal:.4g}); "
                 f"FMI {sc.fmi_version} FMUs in {self.fmus['tmd'].parent}"]
        if b.damper is not None:
            lines.append(f"  damper: {sc.damper.describe()}, full voltage {b.damper.v_max:g} V, internal step "
                         f"{b.damper.step:.3g} s")
        return lines


def export_fmus(req: FMURequest, *, log: Callable[[str], None] = lambda _msg: None) -> PlantFMUs:
    """Stage 2: the FMUs of the assembled scenario (:func:`plant_fmus`); ``log`` receives
    :meth:`PlantFMUs.summary`."""
    a = req.assembly
    out = PlantFMUs(assembly=a, fmus=plant_fmus(a.scenario, a.building, req.folder, req.cache))
    for line in out.summary():
        log(line)
    return out
