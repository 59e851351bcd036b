"""Names inside an output folder (:mod:`scenarios.outputs`): relative names that stay inside, never through a
symbolic link; our temporary names; the files of a folder that are not ours.

- :func:`relative_name`: a name as a relative path (no absolute path, no ``..``, no hidden part);
- :func:`inside_folder`: its path in the folder, refused when a folder on the way is a symbolic link;
- :func:`listed_file`: a name a manifest lists, for reading (also the file itself no link out);
- :func:`tmp_name` / :func:`is_tmp`: ``.masmpc-tmp-<pid>-<8 hex>-<final name>``, a pattern of ours only;
- :func:`unknown_files`, :func:`remove_tmp`: what in a folder is not ours, and our temporaries removed
  (neither enters a symbolic link).
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
from collections.abc import Iterator
from pathlib import Path, PurePosixPath

from .errors import ScenarioError

__all__ = ["LOCK", "PROBE", "inside_folder", "is_tmp", "listed_file", "relative_name", "remove_tmp", "shown_names",
           "tmp_name", "unknown_files", "walk_folder"]

#: File name of the lock held while a command writes its folder.
LOCK = ".masmpc.lock"
#: The probe file of ``masmpc run``'s writability check (scenarios.cli).
PROBE = ".masmpc-write-test"
#: Our temporary names: ``.masmpc-tmp-<pid>-<8 hex>-<final name>`` (the final name last: its suffix stays).
_TMP_PREFIX = ".masmpc-tmp-"
_TMP_RE = re.compile(r"^\.masmpc-tmp-\d+-[0-9a-f]{8}-.")


def relative_name(name: str, *, what: str = "name") -> PurePosixPath:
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
    """The path of ``name`` (relative, :func:`relative_name`) in the folder ``root``, refused when a folder on the
    way is a symbolic link (it could lead out of ``root``: a write or a delete there never follows it).

    With ``make`` the missing folders on the way are created. The last part is not followed either: the caller
    replaces or removes the entry itself (``os.replace`` and ``unlink`` act on a link, not its target).
    """
    rel = relative_name(name, what=what)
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


def shown_names(names: list[str]) -> str:
    return ", ".join(names[:4]) + (f", ... ({len(names)} files)" if len(names) > 4 else "")


def tmp_name(final: Path) -> Path:
    return final.with_name(f"{_TMP_PREFIX}{os.getpid()}-{secrets.token_hex(4)}-{final.name}")


def is_tmp(name: str) -> bool:
    return _TMP_RE.match(name) is not None


def walk_folder(root: Path) -> Iterator[tuple[Path, list[str], list[str]]]:
    """``os.walk`` of ``root`` that never enters a symbolic link (links are listed among the files)."""
    for here, dirs, files in os.walk(root, followlinks=False):
        here = Path(here)
        links = [d for d in dirs if (here / d).is_symlink()]
        dirs[:] = [d for d in dirs if d not in links]
        yield here, dirs, files + links


def unknown_files(root: Path) -> list[str]:
    """Files (and links) in ``root`` that are not ours: everything but our temporaries, the lock and the
    probe (empty folders do not count)."""
    found = []
    for here, dirs, files in walk_folder(root):
        dirs[:] = sorted(d for d in dirs if not is_tmp(d))
        found += [(here / f).relative_to(root).as_posix() for f in sorted(files)
                  if not is_tmp(f) and not (here == root and f in (LOCK, PROBE))]
    return found


def remove_tmp(root: Path) -> list[str]:
    """Remove our temporaries in ``root`` (files, and the folders of :meth:`RunFolder.writing_folder` with
    their files); nothing else, no link followed."""
    removed = []
    for here, dirs, files in walk_folder(root):
        for f in files:
            if is_tmp(f):
                (here / f).unlink()
                removed.append((here / f).relative_to(root).as_posix())
        for d in [d for d in dirs if is_tmp(d)]:
            dirs.remove(d)
            tmp = here / d
            for q in tmp.iterdir():
                if q.is_file() or q.is_symlink():
                    q.unlink()
            with contextlib.suppress(OSError):  # a subfolder in it: not ours, kept
                tmp.rmdir()
            removed.append(tmp.relative_to(root).as_posix())
    return removed
