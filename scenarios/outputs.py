"""The output folder of every command that writes one: atomic files, an exclusive lock, a manifest written last.

``masmpc run SCENARIO``, ``masmpc run system.ssp``, ``masmpc sweep`` and ``masmpc reproduce`` all write their
folder through :class:`RunFolder` (its ``kind``: ``"scenario"``, ``"ssp"``, ``"sweep"``, ``"reproduce"``)::

    run.json        the manifest (:class:`Manifest`): kind, what was run (scenario, system or sweep) and its
                    SHA-256, seed, package version, start and end time (ISO 8601, UTC), status and every file
                    of the command with its size
    .masmpc.lock    held while the command writes (created with O_CREAT | O_EXCL; JSON with pid and host)
    ...             the command's files (criteria.txt, results.json, figures/*.png, fmu/*.fmu, ...)

Rules (what the operator of a shared server demands: nothing deleted that is not ours, nothing written or
read outside the folder, never a half-written result that looks complete):

- **Atomic files.** Every file is written to a hidden temporary name in its own folder
  (``.masmpc-tmp-<pid>-<8 hex>-<name>``, a pattern of ours only) and renamed over its final name
  (``os.replace``, atomic on POSIX). Figures are written into a hidden temporary folder and each renamed into
  ``figures/``. Only names of that pattern are ever cleaned up as temporaries (under the lock).
- **The manifest is the record of the command.** It is written when it starts (status ``running``),
  rewritten before each file is renamed into place (so it always lists a superset of the files, even after
  a ``kill -9``), and written last with the final status: ``complete``, ``failed: <reason>`` or
  ``interrupted`` (Ctrl-C or SIGTERM: both raise :class:`Terminated` / ``KeyboardInterrupt`` in the main
  thread while the folder is open, and the lock is released).
- **Only what a manifest lists is ever deleted.** A folder holding another command's manifest is refused
  with a :class:`~scenarios.ScenarioError` naming it and ``--overwrite``; with ``overwrite=True`` the files
  that manifest lists (only those, only inside the folder) are removed first, then empty subfolders. A folder
  holding files that no manifest lists (a user's files, or results written before manifests existed) is
  refused, with or without ``overwrite``: nothing in it is removed, and the message names the files and says
  to choose an empty folder or move them away. A command of the same kind and identity may continue a folder
  (``resume=True``: a sweep's missing cases, further reproduced experiments).
- **Symbolic links are never followed out of the folder** for a write or a delete: a name whose path inside
  the folder passes through a symbolic link is refused (:func:`inside_folder`); a listed name is a
  relative path without ``..`` (:func:`listed_file` for readers such as ``masmpc view``).
- **An exclusive lock** while the command writes: a second one into the folder is refused, naming the pid
  holding it; a lock left by a dead process (same host) is reported with its pid and how to remove it (it is
  never removed silently: the process could be on another machine sharing the folder).
- **Refused means untouched.** Everything that can refuse (the lock, the folder's content, the caller's
  ``check``) runs before the first manifest is written; a refused command leaves the folder as it found it
  (a folder it created is removed again when empty).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import re
import secrets
import signal
import socket
import threading
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path, PurePosixPath
from typing import Any

from ._checks import file_digest
from .errors import ScenarioError

__all__ = ["KINDS", "LOCK", "MANIFEST", "Manifest", "RunFolder", "RunIdentity", "ScenarioDigest", "Terminated",
           "inside_folder", "listed_file", "read_manifest", "remove_run", "scenario_digest", "scenario_identity",
           "table_identity", "file_identity"]

#: File name of the manifest in a run's folder.
MANIFEST = "run.json"
#: File name of the lock held while a run writes its folder.
LOCK = ".masmpc.lock"
_FORMAT = "masmpc-run/1"
#: The kinds of folder (the command that wrote it) and how a message names each.
KINDS = {"scenario": "the run of scenario", "ssp": "the SSP run of system", "sweep": "the sweep of scenario",
         "reproduce": "the reproduced experiments"}
#: Our temporary names: ``.masmpc-tmp-<pid>-<8 hex>-<final name>`` (the final name last: its suffix stays).
_TMP_PREFIX = ".masmpc-tmp-"
#: Result files of runs written before manifests existed: a folder holding one is refused (never cleaned).
_LEGACY = ("criteria.txt", "results.json", "sde.json", "predictor.json")
_LEGACY_GLOBS = ("*.rrd", "figures/*.png", "fmu/*.fmu")
_TMP_RE = re.compile(r"^\.masmpc-tmp-\d+-[0-9a-f]{8}-.")
#: The probe file of ``masmpc run``'s writability check (scenarios.cli).
_PROBE = ".masmpc-write-test"


#: The manifest's scalar fields and their JSON types (``seed``, ``scenario_file`` and ``ended`` may be null).
_FIELD_TYPES = {"status": (str,), "scenario": (str,), "scenario_file": (str, type(None)), "scenario_sha256": (str,),
                "scenario_hashed": (str,), "seed": (int, type(None)), "package_version": (str,), "started": (str,),
                "ended": (str, type(None)), "pid": (int,)}


class Terminated(KeyboardInterrupt):
    """SIGTERM while a :class:`RunFolder` is open: handled like Ctrl-C (the manifest says ``interrupted``,
    the lock is released); the command line exits 143."""


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("masmpc")
    except PackageNotFoundError:  # pragma: no cover -- a source tree without installation
        return "unknown"


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


# --------------------------------------------------------------------------- the scenario's identity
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
    return RunIdentity(name=p.stem, file=str(p), sha256=hashlib.sha256(p.read_bytes()).hexdigest(), hashed="file")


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
        d = dataclasses.asdict(self)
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
            if _relative(name, what=f"{where}: files").as_posix() == MANIFEST:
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


def _input_digests(sc) -> tuple[tuple[str, str], ...]:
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


# --------------------------------------------------------------------------- names inside the folder
def _relative(name: str, *, what: str = "name") -> PurePosixPath:
    """``name`` as a relative path inside a folder: no absolute path, no ``..``, no empty or hidden part."""
    if not isinstance(name, str) or not name:
        raise ScenarioError(f"{what}: expected a file name inside the output folder, got {name!r}")
    p = PurePosixPath(name)
    bad = (p.is_absolute() or "\\" in name or "\x00" in name
           or any(part in ("", ".", "..") or part.startswith(".") for part in p.parts))
    if bad:
        raise ScenarioError(f"{what}: expected a relative file name inside the output folder (no absolute path, "
                            f"no '..', no hidden part), got {name!r}")
    return p


def inside_folder(root, name: str, *, what: str = "name", make: bool = False) -> Path:
    """The path of ``name`` (relative, :func:`_relative`) in the folder ``root``, refused when a folder on the
    way is a symbolic link (it could lead out of ``root``: a write or a delete there never follows it).

    With ``make`` the missing folders on the way are created. The last part is not followed either: the caller
    replaces or removes the entry itself (``os.replace`` and ``unlink`` act on a link, not its target).
    """
    rel = _relative(name, what=what)
    root = Path(root)
    here = root
    for part in rel.parts[:-1]:
        here = here / part
        if here.is_symlink():
            raise ScenarioError(f"{what}: {name!r} is reached through the symbolic link {here} -> "
                                f"{os.readlink(here)}; masmpc never follows a link out of the output folder "
                                f"{root}: replace the link by a folder or choose another output folder")
        if make and not here.exists():
            here.mkdir()
    return root / rel


def listed_file(root, name: str, *, what: str) -> Path:
    """A file a manifest names, for reading: :func:`inside_folder`, and the file itself (if a symbolic link)
    must resolve inside ``root``; otherwise a :class:`ScenarioError` naming ``what`` and the name."""
    p = inside_folder(root, name, what=what)
    if p.is_symlink():
        real, top = p.resolve(), Path(root).resolve()
        if real != top and top not in real.parents:
            raise ScenarioError(f"{what}: {name!r} is a symbolic link out of the folder {root} (to {real}); "
                                "masmpc reads only files inside the folder")
    return p


def _shown(names: list[str]) -> str:
    return ", ".join(names[:4]) + (f", ... ({len(names)} files)" if len(names) > 4 else "")


def _tmp_name(final: Path) -> Path:
    return final.with_name(f"{_TMP_PREFIX}{os.getpid()}-{secrets.token_hex(4)}-{final.name}")


def _is_tmp(name: str) -> bool:
    return _TMP_RE.match(name) is not None


def _walk(root: Path) -> Iterator[tuple[Path, list[str], list[str]]]:
    """``os.walk`` of ``root`` that never enters a symbolic link (links are listed among the files)."""
    for here, dirs, files in os.walk(root, followlinks=False):
        here = Path(here)
        links = [d for d in dirs if (here / d).is_symlink()]
        dirs[:] = [d for d in dirs if d not in links]
        yield here, dirs, files + links


def _unknown_files(root: Path) -> list[str]:
    """Files (and links) in ``root`` that are not ours: everything but our temporaries, the lock and the
    probe (empty folders do not count)."""
    found = []
    for here, dirs, files in _walk(root):
        dirs[:] = sorted(d for d in dirs if not _is_tmp(d))
        found += [(here / f).relative_to(root).as_posix() for f in sorted(files)
                  if not _is_tmp(f) and not (here == root and f in (LOCK, _PROBE))]
    return found


def _remove_tmp(root: Path) -> list[str]:
    """Remove our temporaries in ``root`` (files, and the folders of :meth:`RunFolder.writing_folder` with
    their files); nothing else, no link followed."""
    removed = []
    for here, dirs, files in _walk(root):
        for f in files:
            if _is_tmp(f):
                (here / f).unlink()
                removed.append((here / f).relative_to(root).as_posix())
        for d in [d for d in dirs if _is_tmp(d)]:
            dirs.remove(d)
            tmp = here / d
            for q in tmp.iterdir():
                if q.is_file() or q.is_symlink():
                    q.unlink()
            with contextlib.suppress(OSError):  # a subfolder in it: not ours, kept
                tmp.rmdir()
            removed.append(tmp.relative_to(root).as_posix())
    return removed


def remove_run(folder) -> list[str]:
    """Remove the files the manifest of ``folder`` lists, our temporary files, the manifest, then the listed
    files' subfolders if they are empty. Returns the removed names.

    Never removes anything else (a folder without a manifest loses only temporaries), never a folder that is
    not empty, nothing outside ``folder``: every listed name is checked first (a name that is not a relative
    path inside the folder, or that passes through a symbolic link, is an error and nothing is removed).
    """
    root = Path(folder)
    man = read_manifest(root)
    where = f"{root / MANIFEST}: files"
    paths = [] if man is None else [(n, inside_folder(root, n, what=where)) for n, _ in man.files]
    removed = []
    for n, p in paths:
        if p.is_file() or p.is_symlink():
            p.unlink()
            removed.append(PurePosixPath(n).as_posix())
    removed += _remove_tmp(root)
    if man is not None:
        (root / MANIFEST).unlink()
        removed.append(MANIFEST)
    subs = {PurePosixPath(n).parent for n, _ in paths}
    subs |= {q for s in subs for q in s.parents}
    for sub in sorted(subs, key=lambda s: -len(s.parts)):
        if sub.parts and not (root / sub).is_symlink():
            with contextlib.suppress(OSError):  # not empty or absent: kept
                (root / sub).rmdir()
    return removed


# --------------------------------------------------------------------------- the lock
def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def _acquire(folder: Path) -> Path:
    lock = folder / LOCK
    info = {"pid": os.getpid(), "host": socket.gethostname(), "started": _now()}
    try:
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        raise ScenarioError(_held_message(folder, lock)) from None
    except OSError as exc:
        raise ScenarioError(f"out: cannot create the lock {lock} ({exc.strerror or exc})") from None
    try:
        os.write(fd, json.dumps(info).encode())
    finally:
        os.close(fd)
    return lock


def _held_message(folder: Path, lock: Path) -> str:
    try:
        info = json.loads(lock.read_text())
        pid, host, started = int(info["pid"]), str(info["host"]), str(info.get("started", "?"))
    except (OSError, ValueError, KeyError, TypeError):
        return (f"out: {folder} is locked by another run ({lock} exists, unreadable); if no run writes to this "
                f"folder, remove {lock} and start again")
    if host == socket.gethostname() and not _pid_alive(pid):
        return (f"out: {folder} has a stale lock of the run of pid {pid} (started {started}), which is no longer "
                f"running; if no other run writes to this folder, remove {lock} and start again (add "
                "--overwrite to replace what that run left)")
    return (f"out: {folder} is in use by the run of pid {pid} on {host} (started {started}, lock {lock}); wait "
            "for it to finish or choose another output folder")


# --------------------------------------------------------------------------- signals
def _on_sigterm(signum, frame) -> None:  # noqa: ARG001 -- signal handler signature
    raise Terminated(f"signal {signal.Signals(signum).name}")


def _hold_signals() -> tuple[Any] | None:
    """Make SIGTERM raise :class:`Terminated` (the main thread only: handlers cannot be set elsewhere);
    returns ``(previous handler,)`` to restore, or None."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return (signal.signal(signal.SIGTERM, _on_sigterm),)


# --------------------------------------------------------------------------- the folder of one command
class RunFolder:
    """The output folder of one command, a context manager (see the module docstring).

    ``with RunFolder(out, scenario=sc) as folder:`` creates the folder, takes the lock, refuses (or with
    ``overwrite`` clears) a folder holding another command's files, runs ``check``, and writes the manifest
    ``running``; on leaving it writes the manifest last with the status (``complete``, ``failed: <reason>``
    for an exception or after :meth:`fail`, ``interrupted`` for a KeyboardInterrupt or SIGTERM) and releases
    the lock. Exceptions propagate.

    Parameters
    ----------
    path : path-like
        The folder (created with its parents).
    scenario : Scenario, optional
        A scenario run's scenario (its name, seed and :func:`scenario_digest` go into the manifest, and its
        :meth:`~scenarios.Scenario.input_files` with their digests).
    kind : str
        The command (:data:`KINDS`), default ``"scenario"``.
    identity : RunIdentity, optional
        What the command runs (default :func:`scenario_identity` of ``scenario``).
    overwrite : bool
        Remove the files another command's manifest lists (:func:`remove_run`) instead of refusing.
    resume : bool
        Continue a folder of the same kind and identity (its listed files stay and stay listed) instead of
        refusing it.
    check : callable, optional
        ``check(root, resumed)`` run under the lock before anything is written (``resumed``: the manifest
        continued, or None); a :class:`ScenarioError` it raises refuses the command and leaves the folder as
        it was.
    """

    def __init__(self, path, *, scenario=None, kind: str = "scenario", identity: RunIdentity | None = None,
                 overwrite: bool = False, resume: bool = False,
                 check: Callable[[Path, Manifest | None], None] | None = None):
        for opt, v in (("overwrite", overwrite), ("resume", resume)):
            if not isinstance(v, bool):
                raise ScenarioError(f"{opt}: expected True or False, got {v!r}")
        if kind not in KINDS:
            raise ScenarioError(f"kind: expected one of {', '.join(KINDS)}, got {kind!r}")
        if identity is None and scenario is None:
            raise ScenarioError("RunFolder: expected a scenario or an identity, got neither")
        self.root = Path(path)
        self.kind = kind
        self._scenario = scenario
        self._identity = identity
        self._overwrite = overwrite
        self._resume = resume
        self._check = check
        self._files: dict[str, int | None] = {}
        self._failure: str | None = None
        self._lock: Path | None = None
        self._started = ""
        self._inputs: tuple[tuple[str, str], ...] = ()
        self._old_handler: tuple[Any] | None = None
        self.manifest: Manifest | None = None
        self.resumed: Manifest | None = None

    @property
    def identity(self) -> RunIdentity:
        """What the command runs (:class:`RunIdentity`)."""
        if self._identity is None:
            self._identity = scenario_identity(self._scenario)
        return self._identity

    # -- entering and leaving
    def __enter__(self) -> RunFolder:
        root = self.root
        if root.exists() and not root.is_dir():
            raise ScenarioError(f"out: expected a folder, got the file {root}")
        created = not root.exists()
        try:
            root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ScenarioError(f"out: cannot create the folder {root} ({exc.strerror or exc})") from None
        try:
            self._lock = _acquire(root)
        except BaseException:
            if created:
                with contextlib.suppress(OSError):
                    root.rmdir()
            raise
        try:
            self._claim()
            if self._check is not None:
                self._check(root, self.resumed)
        except BaseException:
            self._release()
            if created:
                with contextlib.suppress(OSError):  # refused: a folder we made goes again
                    root.rmdir()
            raise
        try:
            if self.resumed is None and self._overwrite:
                remove_run(root)
            else:
                _remove_tmp(root)  # our temporaries of an interrupted write, under the lock
            self._started = _now()
            self._inputs = _input_digests(self._scenario) if self._scenario is not None else ()
            self._old_handler = _hold_signals()
            self._write_manifest("running", ended=None)
        except BaseException:
            self._leave_signals()
            self._release()
            raise
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is not None and issubclass(exc_type, KeyboardInterrupt):
                status = "interrupted"
            elif exc is not None:
                why = str(exc) if isinstance(exc, ScenarioError) else f"{exc_type.__name__}: {exc}"
                status = f"failed: {_one_line(why)}"
            elif self._failure is not None:
                status = f"failed: {self._failure}"
            else:
                status = "complete"
            for name in list(self._files):  # sizes of what exists; a file never renamed into place is dropped
                p = self.root / name
                if p.is_file() and not p.is_symlink():
                    self._files[name] = p.stat().st_size
                else:
                    del self._files[name]
            self._write_manifest(status, ended=_now())
        finally:
            self._leave_signals()
            self._release()

    def _leave_signals(self) -> None:
        old, self._old_handler = self._old_handler, None
        if old is not None:  # a handler set outside Python reads as None: the default then
            signal.signal(signal.SIGTERM, signal.SIG_DFL if old[0] is None else old[0])

    def _claim(self) -> None:
        """Refuse a folder that is not ours to write (nothing changed); note a folder to continue."""
        root = self.root
        man = read_manifest(root)
        if man is None:
            unknown = _unknown_files(root)
            legacy = [n for n in unknown if not PurePosixPath(n).name.startswith(".")
                      and (n in _LEGACY or any(PurePosixPath(n).match(g) for g in _LEGACY_GLOBS))]
            if legacy:
                raise ScenarioError(f"out: {root} holds files of an earlier run without a manifest ({_shown(legacy)}); "
                                    f"masmpc removes only files a {MANIFEST} lists, so it never removes these: move "
                                    "them away or choose another output folder")
            if unknown and self._overwrite:
                raise ScenarioError(f"out: {root} holds files that no {MANIFEST} lists ({_shown(unknown)}); "
                                    "--overwrite (overwrite=True) removes only files a run's manifest lists, so "
                                    "nothing there is touched: choose an empty or new output folder, or move those "
                                    "files away")
            return
        same = man.kind == self.kind and man.scenario_sha256 == self.identity.sha256
        if same and self._resume:
            self.resumed = man
            for name, size in man.files:
                inside_folder(root, name, what=f"{root / MANIFEST}: files")  # a tampered manifest is refused
                self._files[PurePosixPath(name).as_posix()] = size
            return
        if self._overwrite:
            for name, _ in man.files:  # checked now, so that a refusal leaves every file in place
                inside_folder(root, name, what=f"{root / MANIFEST}: files")
            return
        other = ", not this one (another scenario or other settings)" if man.kind == self.kind and self._resume else ""
        raise ScenarioError(f"out: {root} holds {man.describe()}{other}"
                            + "; choose another output folder or add --overwrite (overwrite=True) to remove that "
                            "run's files first")

    def _release(self) -> None:
        lock, self._lock = self._lock, None
        if lock is None:
            return
        with contextlib.suppress(OSError, ValueError, KeyError, TypeError):
            if int(json.loads(lock.read_text())["pid"]) == os.getpid():
                lock.unlink()

    def _write_manifest(self, status: str, *, ended: str | None) -> None:
        ident = self.identity
        self.manifest = Manifest(status=status, scenario=ident.name, scenario_file=ident.file,
                                 scenario_sha256=ident.sha256, scenario_hashed=ident.hashed, seed=ident.seed,
                                 package_version=_package_version(), started=self._started, ended=ended,
                                 files=tuple(sorted(self._files.items())), pid=os.getpid(), inputs=self._inputs,
                                 kind=self.kind)
        final = self.root / MANIFEST
        tmp = _tmp_name(final)
        tmp.write_text(json.dumps(self.manifest.to_dict(), indent=1), encoding="utf-8")
        os.replace(tmp, final)

    # -- while running
    @property
    def files(self) -> dict[str, Path]:
        """The command's files so far, by name relative to the folder."""
        return {n: self.root / n for n in self._files}

    def fail(self, reason: str) -> None:
        """Mark the run ``failed: <reason>`` (the files already written stay listed)."""
        self._failure = _one_line(reason) or "unknown reason"

    def path(self, name: str) -> Path:
        """The path of ``name`` inside the folder, its folders created (never through a symbolic link); for a
        folder others write into, such as a sweep's FMU cache; itself no symbolic link either). The name is not
        listed in the manifest."""
        p = inside_folder(self.root, name, make=True)
        if p.is_symlink():
            raise ScenarioError(f"name: {name!r} in {self.root} is a symbolic link (to {os.readlink(p)}); masmpc never "
                                "follows a link out of the output folder: replace it by a folder or choose another "
                                "output folder")
        return p

    def _expect(self, name: str, *, written: bool = False) -> Path:
        """List ``name`` in the manifest (before the file exists) and return its final path."""
        rel = _relative(name).as_posix()
        if rel == MANIFEST:
            raise ScenarioError(f"name: {MANIFEST!r} is the manifest, not a result file")
        final = inside_folder(self.root, rel, make=True)
        if rel not in self._files:
            if (final.exists() or final.is_symlink()) and not written:
                raise ScenarioError(f"name: {rel!r} exists in {self.root} and no {MANIFEST} lists it; masmpc never "
                                    "replaces a file it did not write: move it away or choose another output folder")
            self._files[rel] = None
            self._write_manifest("running", ended=None)
        return final

    def record(self, name: str, *, written: bool = False) -> Path:
        """List ``name`` and return its path, for a file the caller writes itself (appended to, or by a writer
        that is atomic on its own); an existing file the manifest does not list is refused, unless
        ``written`` (the caller has just written it into the folder itself)."""
        return self._expect(name, written=written)

    @contextlib.contextmanager
    def writing(self, name: str, *, atomic: bool = False) -> Iterator[Path]:
        """Write the file ``name`` (relative to the folder) atomically.

        Yields the path to write to: a temporary name in the same folder, renamed to ``name`` when the block
        ends without an exception (removed otherwise); with ``atomic=True`` the final path itself, for a
        writer that is atomic on its own (``fmu.export_plant``).
        """
        final = self._expect(name)
        if atomic:
            yield final
            return
        tmp = _tmp_name(final)
        try:
            yield tmp
            os.replace(tmp, final)
        finally:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()

    def write_text(self, name: str, text: str) -> Path:
        """Write ``text`` (UTF-8) to ``name`` atomically; returns the final path."""
        with self.writing(name) as tmp:
            tmp.write_text(text, encoding="utf-8")
        return self.root / name

    @contextlib.contextmanager
    def writing_folder(self, name: str) -> Iterator[Path]:
        """Write several files into the subfolder ``name``: yields a hidden temporary folder beside it; when
        the block ends each file written there is renamed into ``name`` (each rename atomic)."""
        rel = _relative(name).as_posix()
        final = inside_folder(self.root, rel, make=True)
        tmp = _tmp_name(final)
        tmp.mkdir()
        try:
            yield tmp
            for p in sorted(tmp.iterdir()):
                if p.is_file() and not p.is_symlink():
                    os.replace(p, self._expect(f"{rel}/{p.name}"))
        finally:
            for p in tmp.iterdir():
                if p.is_file() or p.is_symlink():
                    p.unlink()
            with contextlib.suppress(OSError):
                tmp.rmdir()
