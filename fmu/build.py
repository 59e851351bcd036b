"""Compile C sources into a Co-Simulation FMU (FMI 2.0 or 3.0) with gcc.

:func:`build_fmu` is the low-level packer used by the exporters (with the toolkit :mod:`fmu.writer`) and by
the tests' small FMUs:

- The caller provides the complete ``modelDescription.xml`` text and the C sources (a mapping from
  relative file name to text; ``.c`` files are compiled, every other file, e.g. headers, is only
  written beside them so ``#include "x.h"`` works).
- Compilation: ``gcc -shared -fPIC -fvisibility=hidden <cflags> -I<sources> -I<FMI headers>
  -o <id>.so <*.c> -lm`` in a temporary directory that is removed even when the build fails.
  Because of ``-fvisibility=hidden``, the FMI functions must be *defined* with default visibility:
  include ``fmi2Functions.h`` / ``fmi3Functions.h`` (found by :func:`fmi_headers_dir`) and do not
  define ``FMI2_FUNCTION_PREFIX`` / ``FMI3_FUNCTION_PREFIX``; their ``FMI2_Export`` / ``FMI3_Export``
  macros give the declared functions default visibility, so the definitions export them and every
  other (``static`` or not) symbol stays hidden.
- Layout of the archive: ``modelDescription.xml``, ``binaries/linux64/<id>.so`` (FMI 2.0) or
  ``binaries/x86_64-linux/<id>.so`` (FMI 3.0), and with ``include_sources`` the sources under
  ``sources/``; for FMI 3.0 also ``sources/buildDescription.xml`` (the one given, else a default
  listing the ``.c`` files). For FMI 2.0 list the source files in the model description's
  ``<CoSimulation><SourceFiles>`` yourself if you want them declared.
- The archive is written to a temporary name beside ``path`` and renamed, so ``path`` is either the
  old file or the complete new FMU.

- fmpy's ``FMU2Slave`` / ``FMU3Slave`` look up *every* ``fmi2*`` / ``fmi3*`` function of the
  Co-Simulation interface when they load the library (an ``AttributeError`` if one is missing), so
  define them all; stubs returning ``fmi2Error`` / ``fmi3Error`` are fine for unused ones
  (:func:`fmu.writer.c_stubs` generates them from the ``...TYPE`` typedefs of
  ``fmi2FunctionTypes.h`` / ``fmi3FunctionTypes.h``).
- Errors are :class:`fmu.errors.FMUBuildError` (a :class:`fmu.errors.CosimError`): gcc missing
  ("gcc not found on PATH"), a compile error (the message holds the gcc command and its stderr),
  bad arguments.

The model description is not checked here; run ``fmpy.validation.validate_fmu(str(path))``, which
returns a list of problems (fmpy 0.3.32 has no top-level ``fmpy.validate_fmu``). It wants an
``initial`` on outputs, outputs listed in ``ModelStructure`` (and, for FMI 2.0, in
``InitialUnknowns``), and a ``<UnitDefinitions>`` entry for every unit used. A complete example is
``tests/fmu_testlib.py:build_test_fmu`` with ``tests/fmu_sources/fmi2_skeleton.h`` and
``fmi3_skeleton.h``.

Examples
--------
>>> build_fmu("gain.fmu", model_identifier="gain", model_description=xml_text,   # doctest: +SKIP
...           sources={"gain.c": c_text, "gain.h": h_text}, fmi_version="2.0")
PosixPath('/abs/path/gain.fmu')
"""

from __future__ import annotations

import os
import pathlib
import re
import shutil
import subprocess
import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from typing import Literal
from xml.sax.saxutils import quoteattr

from .errors import FMUBuildError

__all__ = ["build_fmu", "fmi_headers_dir", "binary_platform"]

FMIVersion = Literal["2.0", "3.0"]

_PLATFORM = {"2.0": "linux64", "3.0": "x86_64-linux"}
_HEADERS = {
    "2.0": ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
    "3.0": ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
}
_GCC_TIMEOUT = 600.0  # s; a generated plant of a few hundred states compiles in seconds


#: Longest model identifier, characters.
MAX_IDENTIFIER = 64


def check_model_identifier(model_identifier: object, *, error: type[Exception] = FMUBuildError) -> str:
    """``model_identifier`` if it is a C identifier of ASCII letters, digits and ``_`` (not starting with a digit),
    at most :data:`MAX_IDENTIFIER` characters: it names the shared library, the C symbols' prefix and the XML's
    ``modelIdentifier``; else ``error`` naming the value."""
    if not isinstance(model_identifier, str) or len(model_identifier) > MAX_IDENTIFIER \
            or not re.fullmatch(r"[A-Za-z_]\w*", model_identifier, re.ASCII):
        raise error(f"model_identifier must be a C identifier, got {model_identifier!r} (expected "
                    f"[A-Za-z_][A-Za-z0-9_]*, at most {MAX_IDENTIFIER} characters; it names the shared library)")
    return model_identifier


def _check_version(fmi_version: str) -> str:
    if fmi_version not in _PLATFORM:
        raise FMUBuildError(f"fmi_version must be '2.0' or '3.0', got {fmi_version!r}")
    return fmi_version


def fmi_headers_dir(fmi_version: FMIVersion) -> pathlib.Path:
    """Directory holding the FMI C headers shipped with fmpy for ``fmi_version``.

    Parameters
    ----------
    fmi_version : {"2.0", "3.0"}

    Returns
    -------
    pathlib.Path
        A directory containing ``fmi2Functions.h`` etc. (FMI 2.0) or ``fmi3Functions.h`` etc.
        (FMI 3.0). With fmpy 0.3.x both sets live in ``fmpy/c-code/``.

    Raises
    ------
    FMUBuildError
        If the version is unknown or the headers are not found.
    """
    import fmpy

    _check_version(fmi_version)
    base = pathlib.Path(os.path.dirname(fmpy.__file__)) / "c-code"
    for cand in (base, base / ("fmi2" if fmi_version == "2.0" else "fmi3")):
        if all((cand / h).is_file() for h in _HEADERS[fmi_version]):
            return cand
    raise FMUBuildError(
        f"FMI {fmi_version} headers {', '.join(_HEADERS[fmi_version])} not found under {base}"
    )


def binary_platform(fmi_version: FMIVersion) -> str:
    """The ``binaries/<platform>`` folder name for Linux x86-64 (``linux64`` or ``x86_64-linux``)."""
    return _PLATFORM[_check_version(fmi_version)]


def _default_build_description(model_identifier: str, c_files: Sequence[str]) -> str:
    files = "\n".join(f"      <SourceFile name={quoteattr(f)}/>" for f in c_files)
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<fmiBuildDescription fmiVersion="3.0">\n'
        f"  <BuildConfiguration modelIdentifier={quoteattr(model_identifier)}>\n"
        '    <SourceFileSet language="C99">\n'
        f"{files}\n"
        "    </SourceFileSet>\n"
        "  </BuildConfiguration>\n"
        "</fmiBuildDescription>\n"
    )


def _check_source_name(name: str) -> None:
    p = pathlib.PurePosixPath(name)
    if not name or p.is_absolute() or ".." in p.parts or "\\" in name:
        raise FMUBuildError(f"source file name must be a relative path without '..', got {name!r}")


def build_fmu(
    path: str | os.PathLike,
    *,
    model_identifier: str,
    model_description: str,
    sources: Mapping[str, str],
    fmi_version: FMIVersion,
    cflags: Sequence[str] = ("-O2",),
    include_sources: bool = True,
    build_description: str | None = None,
    resources: Mapping[str, bytes | str] | None = None,
) -> pathlib.Path:
    """Compile ``sources`` with gcc and pack a Co-Simulation FMU at ``path``.

    Parameters
    ----------
    path : path-like
        The ``.fmu`` file to write (parent directories are created; an existing file is replaced).
    model_identifier : str
        The ``modelIdentifier`` of the model description's ``<CoSimulation>`` element; names the
        shared library ``<model_identifier>.so``. A C identifier.
    model_description : str
        Complete text of ``modelDescription.xml``.
    sources : mapping of str to str
        Relative file name -> file text. Every ``*.c`` is compiled (in name order); other files are
        only written beside them (headers). At least one ``.c`` file.
    fmi_version : {"2.0", "3.0"}
        Selects the FMI headers and the binary folder.
    cflags : sequence of str, default ("-O2",)
        Extra gcc flags, e.g. ``("-O2", "-DNX=4")``.
    include_sources : bool, default True
        Also store the sources under ``sources/`` (a source FMU that ``fmpy compile`` can rebuild).
    build_description : str, optional
        FMI 3.0 only: text of ``sources/buildDescription.xml``; a default listing the ``.c`` files
        is written when omitted (and ``include_sources`` is true).
    resources : mapping of str to bytes or str, optional
        Files of the FMU's ``resources/`` folder by their name in it (e.g. ``{"table.f64": data}``): what the
        binary reads at instantiation, or describes it.

    Returns
    -------
    pathlib.Path
        ``path``, absolute.

    Raises
    ------
    FMUBuildError
        ``gcc`` not on PATH, a bad source name, no ``.c`` file, or a compile / link error (the
        message holds gcc's command line and stderr).
    """
    fmi_version = _check_version(fmi_version)  # type: ignore[assignment]
    check_model_identifier(model_identifier)
    for name in sources:
        _check_source_name(name)
    for name in resources or {}:
        _check_source_name(name)
    c_files = sorted(n for n in sources if n.endswith(".c"))
    if not c_files:
        raise FMUBuildError(f"sources must contain at least one .c file, got {sorted(sources)}")
    if build_description is not None and fmi_version != "3.0":
        raise FMUBuildError("build_description is an FMI 3.0 file; got fmi_version='2.0'")
    gcc = shutil.which("gcc")
    if gcc is None:
        raise FMUBuildError("gcc not found on PATH; install gcc (e.g. apt-get install gcc) to build FMUs")
    headers = fmi_headers_dir(fmi_version)
    out = pathlib.Path(path).absolute()
    out.parent.mkdir(parents=True, exist_ok=True)

    with tempfile.TemporaryDirectory(prefix="masmpc_fmu_build_") as tmp:
        src_dir = pathlib.Path(tmp, "sources")
        for name, text in sources.items():
            f = src_dir / name
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_text(text)
        lib = pathlib.Path(tmp, f"{model_identifier}.so")
        cmd = [
            gcc, "-shared", "-fPIC", "-fvisibility=hidden", *cflags,
            f"-I{src_dir}", f"-I{headers}", "-o", str(lib),
            *(str(src_dir / n) for n in c_files), "-lm",
        ]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=_GCC_TIMEOUT, check=False)
        except subprocess.TimeoutExpired as exc:
            raise FMUBuildError(f"gcc timed out after {_GCC_TIMEOUT:g} s building {model_identifier}") from exc
        if proc.returncode != 0 or not lib.is_file():
            raise FMUBuildError(
                f"gcc failed (exit {proc.returncode}) building {model_identifier!r}:\n"
                f"  {' '.join(cmd)}\n{proc.stderr.strip()}"
            )
        tmp_zip = out.with_name(f".{out.name}.{os.getpid()}.tmp")
        try:
            with zipfile.ZipFile(tmp_zip, "w", zipfile.ZIP_DEFLATED) as z:
                z.writestr("modelDescription.xml", model_description)
                z.write(lib, f"binaries/{_PLATFORM[fmi_version]}/{model_identifier}.so")
                if include_sources:
                    for name in sorted(sources):
                        z.write(src_dir / name, f"sources/{name}")
                    if fmi_version == "3.0":
                        bd = build_description or _default_build_description(model_identifier, c_files)
                        z.writestr("sources/buildDescription.xml", bd)
                for name, data in sorted((resources or {}).items()):
                    z.writestr(f"resources/{name}", data)
            os.replace(tmp_zip, out)
        finally:
            if tmp_zip.exists():
                tmp_zip.unlink()
    return out
