"""The manifest ``run.json`` of an output folder (:mod:`scenarios.outputs`) and what it identifies.

- :class:`Manifest`: status, kind (the command, :data:`KINDS`), what was run and its SHA-256
  (:class:`RunIdentity`: :func:`scenario_identity`, :func:`file_identity`, :func:`table_identity`), seed,
  package version, times, every file with its size, the scenario's input files with their digests;
  :meth:`Manifest.from_dict` checks every field's type and every listed name (relative, inside the folder,
  not the manifest itself);
- :func:`read_manifest`: the manifest of a folder, or a :class:`~scenarios.ScenarioError` naming the file.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import tomllib
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from ._checks import file_digest, sha256_file
from .errors import ScenarioError
from .folder_names import relative_name

__all__ = ["KINDS", "MANIFEST", "Manifest", "RunIdentity", "ScenarioDigest", "file_identity", "input_digests",
           "now", "one_line", "package_version", "read_manifest", "scenario_digest", "scenario_identity", "table_identity"]

#: File name of the manifest in a run's folder.
MANIFEST = "run.json"
_FORMAT = "masmpc-run/1"
#: The kinds of folder (the command that wrote it) and how a message names each.
KINDS = {"scenario": "the run of scenario", "ssp": "the SSP run of system", "sweep": "the sweep of scenario",
         "reproduce": "the reproduced experiments"}
#: The manifest's scalar fields and their JSON types (``seed``, ``scenario_file`` and ``ended`` may be null).
_FIELD_TYPES = {"status": (str,), "scenario": (str,), "scenario_file": (str, type(None)), "scenario_sha256": (str,),
                "scenario_hashed": (str,), "seed": (int, type(None)), "package_version": (str,), "started": (str,),
                "ended": (str, type(None)), "pid": (int,)}



def now() -> str:
    """The time now, ISO 8601 UTC to the second."""
    return datetime.now(UTC).isoformat(timespec="seconds")


def package_version() -> str:
    """The installed ``masmpc`` package's version (``"unknown"`` in a source tree without installation)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("masmpc")
    except PackageNotFoundError:  # pragma: no cover -- a source tree without installation
        return "unknown"


def one_line(text: str) -> str:
    """``text`` on one line, its whitespace runs made single spaces."""
    return " ".join(str(text).split())


@dataclass(frozen=True)
class ScenarioDigest:
    """The SHA-256 of what defines a run's scenario.

    Attributes
    ----------
    sha256 : str
        Hex digest.
    of : {"file", "table", "fields"}
        What was hashed: the scenario file's bytes (the scenario is exactly its file), its canonical table
        (built in code, or a file with overrides such as ``--duration``: sorted-key compact JSON of the TOML
        table), or the repr of its fields (built in Python without a table).
    """

    sha256: str
    of: str


def scenario_digest(sc) -> ScenarioDigest:
    """:class:`ScenarioDigest` of the scenario ``sc`` (a :class:`scenarios.Scenario`)."""
    table = getattr(sc, "table", None)
    path = getattr(sc, "path", None)
    if path is not None and table is not None:
        with contextlib.suppress(OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            raw = Path(path).read_bytes()
            if tomllib.loads(raw.decode("utf-8")) == table:
                return ScenarioDigest(sha256=hashlib.sha256(raw).hexdigest(), of="file")
    if table is not None:
        text = json.dumps(table, sort_keys=True, separators=(",", ":"), default=str)
        return ScenarioDigest(sha256=hashlib.sha256(text.encode()).hexdigest(), of="table")
    fields = repr(dataclasses.replace(sc, path=None)) if dataclasses.is_dataclass(sc) else repr(sc)
    return ScenarioDigest(sha256=hashlib.sha256(fields.encode()).hexdigest(), of="fields")


@dataclass(frozen=True)
class RunIdentity:
    """What a folder's command ran, as its manifest records it.

    Attributes
    ----------
    name : str
        The scenario's or system's name (``"reproduce"`` for the reproduced experiments).
    file : str or None
        Where it was read from.
    sha256, hashed : str
        SHA-256 of what defines it and what was hashed (``"file"``, ``"table"``, ``"fields"``).
    seed : int or None
        The scenario's seed.
    """

    name: str
    file: str | None
    sha256: str
    hashed: str
    seed: int | None = None


def scenario_identity(sc) -> RunIdentity:
    """:class:`RunIdentity` of a scenario (:func:`scenario_digest`)."""
    dig = scenario_digest(sc)
    path = getattr(sc, "path", None)
    return RunIdentity(name=str(getattr(sc, "name", "?")), file=None if path is None else str(path),
                       sha256=dig.sha256, hashed=dig.of, seed=getattr(sc, "seed", None))


def file_identity(path) -> RunIdentity:
    """:class:`RunIdentity` of a file run as it is (an SSP system): its stem and the SHA-256 of its bytes."""
    p = Path(path)
    return RunIdentity(name=p.stem, file=str(p), sha256=sha256_file(p), hashed="file")


def table_identity(name: str, table, *, file=None, seed=None) -> RunIdentity:
    """:class:`RunIdentity` of a JSON-able description (a sweep's base scenario and varied keys): the SHA-256 of
    its sorted-key compact JSON."""
    text = json.dumps(table, sort_keys=True, separators=(",", ":"), default=str)
    return RunIdentity(name=str(name), file=None if file is None else str(file),
                       sha256=hashlib.sha256(text.encode()).hexdigest(), hashed="table", seed=seed)


# --------------------------------------------------------------------------- the manifest
@dataclass(frozen=True)
class Manifest:
    """The manifest ``run.json`` of a run's folder.

    Attributes
    ----------
    status : str
        ``"running"`` (written at the start and while files are written), ``"complete"``,
        ``"failed: <reason>"`` or ``"interrupted"``.
    scenario : str
        The scenario's name.
    scenario_file : str or None
        Where the scenario was read from.
    scenario_sha256, scenario_hashed : str
        :class:`ScenarioDigest` of the scenario (``scenario_hashed``: ``"file"``, ``"table"`` or ``"fields"``).
    seed : int or None
        The scenario's seed.
    package_version : str
        Version of the ``masmpc`` package that wrote the run.
    started, ended : str
        ISO 8601 UTC times of the start and of the end (``ended`` is None while running).
    files : tuple of (str, int or None)
        Every file of the run: its path relative to the folder (``/``-separated) and its size in bytes
        (None for a file listed before it was renamed into place).
    pid : int
        The process that wrote the run.
    inputs : tuple of (str, str)
        The files the scenario read besides its own (:meth:`scenarios.Scenario.input_files`: a building or
        load file, external and controller FMUs), each with the SHA-256 of its bytes when the run started
        (``""`` for a file that could not be read). Manifests written before this field read as ``()``.
    kind : str
        The command that wrote the folder (:data:`KINDS`); manifests written before this field read as
        ``"scenario"``.
    """

    status: str
    scenario: str
    scenario_file: str | None
    scenario_sha256: str
    scenario_hashed: str
    seed: int | None
    package_version: str
    started: str
    ended: str | None
    files: tuple[tuple[str, int | None], ...]
    pid: int
    inputs: tuple[tuple[str, str], ...] = ()
    kind: str = "scenario"

    @property
    def complete(self) -> bool:
        """The run finished and every file it lists was written."""
        return self.status == "complete"

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of ``run.json``."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}  # flat: asdict copies every pair
        d["files"] = [{"name": n, "size": s} for n, s in self.files]
        d["inputs"] = [{"path": p, "sha256": h} for p, h in self.inputs]
        return {"format": _FORMAT, **d}

    @classmethod
    def from_dict(cls, d: dict, *, where: str = "manifest") -> Manifest:
        """A manifest from the JSON object of ``run.json`` (a :class:`ScenarioError` naming ``where`` and
        the key when it is not one)."""
        if not isinstance(d, dict) or d.get("format") != _FORMAT:
            got = d.get("format") if isinstance(d, dict) else type(d).__name__
            raise ScenarioError(f"{where}: expected a run manifest with format {_FORMAT!r}, got {got!r}")
        try:
            files = tuple((str(f["name"]), None if f["size"] is None else int(f["size"])) for f in d["files"])
            inputs = tuple((str(f["path"]), str(f["sha256"])) for f in d.get("inputs", ()))
            kw = {f.name: d[f.name] for f in dataclasses.fields(cls) if f.name not in ("files", "inputs", "kind")}
            kind = d.get("kind", "scenario")
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ScenarioError(f"{where}: expected a run manifest, got one without a valid {exc}") from None
        for key, types in _FIELD_TYPES.items():
            if not isinstance(kw[key], types) or isinstance(kw[key], bool):
                raise ScenarioError(f"{where}: {key}: expected {' or '.join(t.__name__ for t in types)}, got "
                                    f"{kw[key]!r}")
        if not isinstance(kind, str) or kind not in KINDS:
            raise ScenarioError(f"{where}: kind: expected one of {', '.join(KINDS)}, got {kind!r}")
        for name, _size in files:  # every listed name a file inside the folder, never the manifest itself
            if relative_name(name, what=f"{where}: files").as_posix() == MANIFEST:
                raise ScenarioError(f"{where}: files: expected the run's files, got the manifest {MANIFEST!r}")
        return cls(files=files, inputs=inputs, kind=kind, **kw)

    def describe(self) -> str:
        """The manifest's command in a message: ``the run of scenario 'x' (status ..., started ..., N files)``."""
        what = KINDS[self.kind] if self.kind == "reproduce" else f"{KINDS[self.kind]} {self.scenario!r}"
        return f"{what} (status {self.status}, started {self.started}, {len(self.files)} files)"


def read_manifest(folder) -> Manifest | None:
    """The manifest of the run in ``folder``, or None if it has none."""
    path = Path(folder) / MANIFEST
    if not path.is_file():
        return None
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ScenarioError(f"{path}: expected a run manifest (JSON), got an unreadable file ({exc}); "
                            "remove it if the folder holds no run") from None
    return Manifest.from_dict(d, where=str(path))


def input_digests(sc) -> tuple[tuple[str, str], ...]:
    """(path, SHA-256) of every file the scenario reads besides its own (``""``: unreadable)."""
    files = getattr(sc, "input_files", None)
    out = []
    for path in (files() if callable(files) else ()):
        try:
            digest = file_digest(path)
        except OSError:
            digest = ""
        out.append((str(path), digest))
    return tuple(out)
