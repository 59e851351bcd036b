"""Named arrays of ``.npz`` (``numpy.savez``) and MATLAB ``.mat`` (v4-v7) files, with their shapes known
before anything is loaded.

A building's matrices (:mod:`scenarios.buildings.matrices`) and recorded floor forces
(:mod:`scenarios.loads.record_files`) are read here: :func:`array_shapes` lists the arrays with their shapes
from the file's headers (a 115 kB ``.npz`` may unpack to gigabytes: the callers bound the shapes first), then
:func:`load_arrays` loads the ones asked for and :func:`real_array` makes one a float array or refuses it
(complex, text, booleans, objects: a complex matrix is not cast to its real part with a warning).
Every error is a :class:`~scenarios.errors.ScenarioError` naming the file (``source``), the array and the value.
"""

from __future__ import annotations

import zipfile
import zlib
from pathlib import Path

import numpy as np
from scipy.io.matlab import MatReadError

from .errors import ScenarioError

__all__ = ["array_shapes", "load_arrays", "real_array"]

#: What a damaged ``.npz`` or ``.mat`` raises while it is read (bad zip, bad deflate stream, bad header).
_READ_ERRORS = (MatReadError, OSError, ValueError, TypeError, EOFError, KeyError, IndexError, zipfile.BadZipFile,
                zipfile.LargeZipFile, zlib.error, NotImplementedError, AttributeError, UnicodeError,
                OverflowError, MemoryError)


_HEADERS = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}


def array_shapes(path: Path, source: str) -> dict[str, tuple[int, ...]]:
    """The shape of every array of the ``.npz`` or ``.mat`` file ``path``, read from its headers only.

    Raises
    ------
    ScenarioError
        An unreadable file (``source`` names it and says why), a MATLAB v7.3 (HDF5) file.
    """
    path = Path(path)
    try:
        if path.suffix.lower() == ".npz":
            out = {}
            with zipfile.ZipFile(path) as z:
                for info in z.infolist():
                    if not info.filename.endswith(".npy"):
                        continue
                    with z.open(info) as f:
                        version = np.lib.format.read_magic(f)
                        if version not in _HEADERS:
                            raise ValueError(f"array {info.filename[:-4]!r}: .npy format {version} is not read")
                        shape, _, _ = _HEADERS[version](f)  # the header only
                    out[info.filename[:-4]] = tuple(int(n) for n in shape)
            return out
        import scipy.io

        return {name: tuple(int(n) for n in shape) for name, shape, _ in scipy.io.whosmat(str(path))}
    except NotImplementedError as exc:  # scipy on a v7.3 file; zipfile on a compression method it lacks
        if path.suffix.lower() == ".npz":
            raise _unreadable(path, source, exc) from None
        raise ScenarioError(f"{source}: MATLAB v7.3 (HDF5) file; save it with -v7") from None
    except _READ_ERRORS as exc:
        raise _unreadable(path, source, exc) from None


def _unreadable(path: Path, source: str, exc: BaseException) -> ScenarioError:
    kind = ".npz" if path.suffix.lower() == ".npz" else "MATLAB .mat"
    return ScenarioError(f"{source}: not a readable {kind} file ({type(exc).__name__}: {exc})")


def load_arrays(path: Path, source: str, names) -> dict[str, np.ndarray]:
    """The arrays ``names`` of the file (those it has), loaded (no pickled objects)."""
    path = Path(path)
    names = list(names)
    try:
        if path.suffix.lower() == ".npz":
            with np.load(path, allow_pickle=False) as d:
                return {k: np.asarray(d[k]) for k in names if k in d.files}
        import scipy.io

        return {k: np.asarray(v) for k, v in scipy.io.loadmat(str(path), variable_names=names).items()
                if not k.startswith("__")}
    except _READ_ERRORS as exc:
        raise _unreadable(path, source, exc) from None


def real_array(source: str, name: str, arr: np.ndarray, what: str = "") -> np.ndarray:
    """``arr`` as a float array, or a ScenarioError naming ``source``, the array ``name`` (``what``: its key) and
    what it holds: complex numbers (the largest imaginary part), text, booleans or objects."""
    label = f"{source}: array {name!r}" + (f" ({what})" if what else "")
    arr = np.asarray(arr)
    if arr.dtype.kind == "c":
        imag = float(np.max(np.abs(arr.imag))) if arr.size else 0.0
        raise ScenarioError(f"{label}: expected real numbers, got {arr.dtype} (largest imaginary part {imag:.6g}); "
                            "save its real part if that is what you mean")
    if arr.dtype.kind not in "iuf":
        raise ScenarioError(f"{label}: expected numbers, got {arr.dtype} values (e.g. {arr.reshape(-1)[:1].tolist()})"
                            if arr.size else f"{label}: expected numbers, got an empty {arr.dtype} array")
    return np.array(arr, dtype=float)
