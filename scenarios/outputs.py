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
  without a manifest is written into as it is, unless it holds results written before manifests existed
  (refused, with or without ``overwrite``) or ``overwrite`` is given: ``overwrite`` removes only what a
  manifest lists, so a folder of files no manifest lists (a user's files) is then refused, nothing in it
  removed, the message naming the files and saying to choose an empty folder or move them away. A command of
  the same kind and identity may continue a folder (``resume=True``: a sweep's missing cases, further
  reproduced experiments).
- **A file in the way is refused before the work.** Every command names the files it writes (``outputs``:
  names or patterns such as ``figures/*.png``, :data:`OUTPUTS` by kind); an existing file matching one that
  no manifest lists (or only the manifest ``overwrite`` replaces) refuses the command when the folder is
  claimed, not when the result is written after the work.
- **Symbolic links are never followed out of the folder** for a write or a delete: a name whose path inside
  the folder passes through a symbolic link is refused (:func:`inside_folder`); a listed name is a
  relative path without ``..`` (:func:`listed_file` for readers such as ``masmpc view``).
- **An exclusive lock** while the command writes: a second one into the folder is refused, naming the pid
  holding it; a lock left by a dead process (same host) is reported with its pid and how to remove it (it is
  never removed silently: the process could be on another machine sharing the folder).
- **Refused means untouched.** Everything that can refuse (the lock, the folder's content, the caller's
  ``check``) runs before the first manifest is written; a refused command leaves the folder as it found it
  (a folder it created is removed again when empty).
- **Cost per file.** Listing a new name rewrites the manifest (compact JSON); a command that knows its names
  ahead (a sweep's cases) lists them in one write (:meth:`RunFolder.expect`), so each file then costs no
  manifest write.
"""

from __future__ import annotations

import contextlib
import fnmatch
import json
import os
import signal
import socket
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path, PurePosixPath
from typing import Any

from .errors import ScenarioError
from .folder_names import (
    LOCK,
    inside_folder,
    listed_file,
    relative_name,
    remove_tmp,
    shown_names,
    tmp_name,
    unknown_files,
)
from .manifest import (
    KINDS,
    MANIFEST,
    Manifest,
    RunIdentity,
    ScenarioDigest,
    file_identity,
    input_digests,
    now,
    one_line,
    package_version,
    read_manifest,
    scenario_digest,
    scenario_identity,
    table_identity,
)

__all__ = ["KINDS", "LOCK", "MANIFEST", "OUTPUTS", "Manifest", "RunFolder", "RunIdentity", "ScenarioDigest", "Terminated",
           "file_identity", "inside_folder", "listed_file", "read_manifest", "remove_run", "scenario_digest",
           "scenario_identity", "table_identity"]

#: Result files of runs written before manifests existed: a folder holding one is refused (never cleaned).
_LEGACY = ("criteria.txt", "results.json", "sde.json", "predictor.json")
_LEGACY_GLOBS = ("*.rrd", "figures/*.png", "fmu/*.fmu")
#: The files each kind of command writes (names, or patterns with wildcards in the last part only), checked when
#: the folder is claimed (a ``reproduce`` gives its experiments' names itself).
OUTPUTS: dict[str, tuple[str, ...]] = {
    "scenario": (*_LEGACY, *_LEGACY_GLOBS, "ssp/*.ssp"),
    "ssp": ("responses.npz", "summary.json", "figures/*.png", "*.rrd"),
    "sweep": ("sweep.json", "results.csv", "summary.csv", "paired.csv", "results.parquet/case-*.parquet",
              "figures/*.png"),
    "reproduce": (),
}


def _check_outputs(outputs) -> tuple[str, ...]:
    """``outputs`` as a tuple of relative names or patterns (wildcards in the last part only), or a
    :class:`ScenarioError` naming the first bad one."""
    if isinstance(outputs, str) or not isinstance(outputs, Sequence):
        raise ScenarioError(f"outputs: expected a sequence of file names or patterns, got {outputs!r}")
    for pat in outputs:
        rel = relative_name(pat, what="outputs")
        if any(c in part for part in rel.parts[:-1] for c in "*?["):
            raise ScenarioError(f"outputs: expected wildcards in the last part of a name only, got {pat!r}")
    return tuple(outputs)


def _matching(root: Path, patterns: Iterable[str]) -> list[str]:
    """The entries of ``root`` (files and links, not hidden) whose relative names match one of ``patterns``
    (each part as :func:`fnmatch.fnmatchcase`), sorted; a folder on the way that is a symbolic link is not
    entered."""
    by_dir: dict[PurePosixPath, list[str]] = {}
    for pat in patterns:
        p = PurePosixPath(pat)
        by_dir.setdefault(p.parent, []).append(p.name)
    found = []
    for sub, names in by_dir.items():
        if any((root / q).is_symlink() for q in (sub, *sub.parents) if q.parts):
            continue
        try:
            entries = list(os.scandir(root / sub))
        except (FileNotFoundError, NotADirectoryError):
            continue
        found += [(sub / e.name).as_posix() for e in entries
                  if not e.name.startswith(".") and not e.is_dir(follow_symlinks=False)
                  and any(fnmatch.fnmatchcase(e.name, n) for n in names)]
    return sorted(found)


class Terminated(KeyboardInterrupt):
    """SIGTERM while a :class:`RunFolder` is open: handled like Ctrl-C (the manifest says ``interrupted``,
    the lock is released); the command line exits 143."""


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
    removed += remove_tmp(root)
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
    info = {"pid": os.getpid(), "host": socket.gethostname(), "started": now()}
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
    outputs : sequence of str, optional
        The files the command writes: names relative to the folder, or patterns with ``*``, ``?`` or ``[...]``
        in the last part (``figures/*.png``); default :data:`OUTPUTS` of ``kind``. An existing file matching
        one that the folder's manifest does not list (with ``overwrite``: that the replaced manifest does not
        list) refuses the command before anything is written.
    """

    def __init__(self, path, *, scenario=None, kind: str = "scenario", identity: RunIdentity | None = None,
                 overwrite: bool = False, resume: bool = False,
                 check: Callable[[Path, Manifest | None], None] | None = None,
                 outputs: Sequence[str] | None = None):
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
        self._outputs = OUTPUTS[kind] if outputs is None else _check_outputs(outputs)
        self._version = ""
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
                remove_tmp(root)  # our temporaries of an interrupted write, under the lock
            self._started = now()
            self._version = package_version()  # once: the manifest is rewritten as files are listed
            self._inputs = input_digests(self._scenario) if self._scenario is not None else ()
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
                status = f"failed: {one_line(why)}"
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
            self._write_manifest(status, ended=now())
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
            unknown = unknown_files(root)
            legacy = [n for n in unknown if not PurePosixPath(n).name.startswith(".")
                      and (n in _LEGACY or any(PurePosixPath(n).match(g) for g in _LEGACY_GLOBS))]
            if legacy:
                raise ScenarioError(f"out: {root} holds files of an earlier run without a manifest ({shown_names(legacy)}); "
                                    f"masmpc removes only files a {MANIFEST} lists, so it never removes these: move "
                                    "them away or choose another output folder")
            if unknown and self._overwrite:
                raise ScenarioError(f"out: {root} holds files that no {MANIFEST} lists ({shown_names(unknown)}); "
                                    "--overwrite (overwrite=True) removes only files a run's manifest lists, so "
                                    "nothing there is touched: choose an empty or new output folder, or move those "
                                    "files away")
            self._refuse_in_the_way(set())
            return
        same = man.kind == self.kind and man.scenario_sha256 == self.identity.sha256
        if same and self._resume:
            self.resumed = man
            for name, size in man.files:
                inside_folder(root, name, what=f"{root / MANIFEST}: files")  # a tampered manifest is refused
                self._files[PurePosixPath(name).as_posix()] = size
            self._refuse_in_the_way(set(self._files))
            return
        if self._overwrite:
            for name, _ in man.files:  # checked now, so that a refusal leaves every file in place
                inside_folder(root, name, what=f"{root / MANIFEST}: files")
            self._refuse_in_the_way({PurePosixPath(n).as_posix() for n, _ in man.files})  # those are removed
            return
        other = ", not this one (another scenario or other settings)" if man.kind == self.kind and self._resume else ""
        raise ScenarioError(f"out: {root} holds {man.describe()}{other}"
                            + "; choose another output folder or add --overwrite (overwrite=True) to remove that "
                            "run's files first")

    def _refuse_in_the_way(self, listed: set[str]) -> None:
        """Refuse the folder when a file the command writes (``outputs``) exists and ``listed`` lacks it."""
        theirs = [n for n in _matching(self.root, self._outputs) if n not in listed]
        if theirs:
            raise ScenarioError(f"out: {self.root} holds {shown_names(theirs)}, which no {MANIFEST} lists and "
                                "which this command writes; masmpc never replaces a file it did not write: move "
                                "them away or choose another output folder")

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
                                 package_version=self._version, started=self._started, ended=ended,
                                 files=tuple(sorted(self._files.items())), pid=os.getpid(), inputs=self._inputs,
                                 kind=self.kind)
        final = self.root / MANIFEST
        tmp = tmp_name(final)
        tmp.write_text(json.dumps(self.manifest.to_dict(), separators=(",", ":")), encoding="utf-8")
        os.replace(tmp, final)

    # -- while running
    @property
    def files(self) -> dict[str, Path]:
        """The command's files so far, by name relative to the folder."""
        return {n: self.root / n for n in self._files}

    def fail(self, reason: str) -> None:
        """Mark the run ``failed: <reason>`` (the files already written stay listed)."""
        self._failure = one_line(reason) or "unknown reason"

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

    def _listable(self, name: str, *, written: bool) -> tuple[str, Path]:
        """``name`` as the manifest lists it and its final path (its folders created); an existing file the
        manifest does not list is refused unless ``written`` (the caller wrote it into the folder itself)."""
        rel = relative_name(name).as_posix()
        if rel == MANIFEST:
            raise ScenarioError(f"name: {MANIFEST!r} is the manifest, not a result file")
        final = inside_folder(self.root, rel, make=True)
        if rel not in self._files and (final.exists() or final.is_symlink()) and not written:
            raise ScenarioError(f"name: {rel!r} exists in {self.root} and no {MANIFEST} lists it; masmpc never "
                                "replaces a file it did not write: move it away or choose another output folder")
        return rel, final

    def _list(self, names: list[str]) -> None:
        """List the names the manifest lacks, in one manifest write (before any of them is renamed into place)."""
        new = [n for n in dict.fromkeys(names) if n not in self._files]
        if new:
            self._files.update(dict.fromkeys(new))
            self._write_manifest("running", ended=None)

    def _expect(self, name: str, *, written: bool = False) -> Path:
        """List ``name`` in the manifest (before the file exists) and return its final path."""
        rel, final = self._listable(name, written=written)
        self._list([rel])
        return final

    def expect(self, names: Iterable[str]) -> None:
        """List the files ``names`` the command is about to write, in one manifest write (a file never written
        is dropped from the manifest at the end); each is then written (:meth:`writing`) without a manifest
        write of its own. An existing file of these names that the manifest does not list is refused."""
        self._list([self._listable(n, written=False)[0] for n in names])

    def record_written(self, pattern: str) -> list[str]:
        """List every file matching ``pattern`` (as ``outputs``) that the caller has written into the folder
        itself and the manifest does not list yet (regular files only, no link); returns their names. For a
        writer outside the folder's control (an experiment's figures), in a ``finally``: what it wrote before it
        was interrupted is listed too, so that a rerun accepts it."""
        new = [n for n in _matching(self.root, _check_outputs([pattern])) if n not in self._files
               and (self.root / n).is_file() and not (self.root / n).is_symlink()]
        self._list([self._listable(n, written=True)[0] for n in new])
        return new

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
        tmp = tmp_name(final)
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
        rel = relative_name(name).as_posix()
        final = inside_folder(self.root, rel, make=True)
        tmp = tmp_name(final)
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
