"""A table-player FMU: a recorded signal table played as the outputs of a standard FMI 2.0 Co-Simulation FMU.

:func:`export_table_player` writes an FMU without inputs whose outputs play the columns of a table sampled
every ``dt`` seconds (a sample-and-hold: at time t the outputs are row ``round(t / dt)``, ties to even,
clamped to the table). It is how a scenario's load (floor forces ``F_<floor>`` in N, or the ground
acceleration ``a_g`` in m/s^2) and a controller's recorded command (``c_cmd`` in N s/m) become parts of a
standard SSP system (:mod:`scenarios.ssp_export`) that another SSP tool can load.

- The table is the resource ``resources/table.f64`` of the FMU (IEEE-754 float64, little-endian, row-major,
  ``n_samples x n_outputs``), read at ``fmi2Instantiate`` through the ``fmuResourceLocation`` the importer
  passes; the values are played bit for bit (no interpolation, no text round trip).
- The C (``fmu/c/table_player_fmi2.c``) is generic; the table's shape, the sample interval and the GUID are
  compile-time constants (``-D`` flags, the interval as a C99 hexadecimal float, so it is the same double).
  The FMU is a source FMU (its C in ``sources/``; it needs the same ``-D`` flags, listed in the model
  description's ``description``).
- Row semantics equal ``scenarios.run``'s Python load player: row 0 at initialisation, row
  ``min(round((t + h) / dt), n - 1)`` after ``doStep(t, h)``.
"""

from __future__ import annotations

import math
import os
import pathlib
import re
from collections.abc import Mapping, Sequence

import numpy as np

from .build import build_fmu, check_model_identifier
from .errors import PlantExportError
from .writer import (
    Variable,
    c_stubs,
    check_description,
    content_token,
    float64_le,
    model_description,
    read_template,
)

__all__ = ["SIGNAL_NAME", "SIGNAL_UNITS", "TABLE_RESOURCE", "export_table_player"]

TABLE_RESOURCE = "resources/table.f64"  #: where the table is inside the FMU
SIGNAL_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.\[\]]{0,63}")
#: The units an output may have (their definitions are :data:`fmu.writer.UNITS`').
SIGNAL_UNITS = ("N", "m/s2", "N.s/m", "m", "s", "m/s")
_C_FILE = "table_player_fmi2.c"


def _model_description(names: Sequence[str], units: Mapping[str, str], *, model_identifier: str, guid: str,
                       n_samples: int, dt: float, description: str, flags: str) -> str:
    variables = [Variable(name, "output", "discrete", "calculated", unit=units.get(name) or None, depends=(),
                          init_depends=()) for name in names]
    return model_description(
        "2.0", variables, model_identifier=model_identifier, model_name=model_identifier,
        description=f"{description} ({n_samples} samples every {dt!r} s; sources compiled with {flags})",
        token=guid, step=dt, stop_time=(n_samples - 1) * dt, c_files=[_C_FILE, "table_player_stubs.c"],
        generation_tool="masmpc fmu.table_player", fmu_state=False, memory_callbacks=False,
        log_categories=(("logStatusError", "rejected calls"),))


def export_table_player(path: str | os.PathLike, *, names: Sequence[str], table, dt: float,
                        units: Mapping[str, str] | None = None, model_identifier: str = "table_player",
                        description: str = "recorded signals played as outputs") -> pathlib.Path:
    """Write an FMI 2.0 Co-Simulation FMU that plays ``table`` on outputs ``names``.

    Parameters
    ----------
    path : path-like
        The ``.fmu`` to write (replaced atomically).
    names : sequence of str
        Output names, one per column (``[A-Za-z_][A-Za-z0-9_.[]]*``, at most 64 characters, distinct).
    table : array_like, shape (n_samples, n_outputs)
        The values (finite), row k at t_k = k ``dt``; in the outputs' units.
    dt : float
        Sample interval, s (> 0).
    units : mapping of str to str, optional
        Unit of an output by name (``"N"``, ``"m/s2"``, ``"N.s/m"``, ``"m"``, ``"m/s"``, ``"s"``).
    model_identifier : str
        C identifier naming the shared library.
    description : str
        What the table is (goes into the model description).

    Returns
    -------
    pathlib.Path
        The FMU, absolute.

    Raises
    ------
    PlantExportError
        Bad names, table (not 2-D, a column count other than ``len(names)``, fewer than one row, a non-finite
        value), ``dt`` or unit.
    fmu.errors.FMUBuildError
        gcc missing or failing.
    """
    names = list(names)
    bad = [n for n in names if not (isinstance(n, str) and SIGNAL_NAME.fullmatch(n))]
    if not names or bad or len(set(names)) != len(names):
        raise PlantExportError(f"names: expected distinct output names matching {SIGNAL_NAME.pattern}, got {names!r}")
    data = np.asarray(table, dtype=float)
    if data.ndim != 2 or data.shape[1] != len(names) or data.shape[0] < 1:
        raise PlantExportError(f"table: expected shape (n_samples >= 1, {len(names)}), got {data.shape}")
    if not np.all(np.isfinite(data)):
        raise PlantExportError(f"table: expected finite values, got {int(np.sum(~np.isfinite(data)))} non-finite")
    if isinstance(dt, bool) or not isinstance(dt, int | float) or not (math.isfinite(dt) and dt > 0):
        raise PlantExportError(f"dt: expected a sample interval > 0 s, got {dt!r}")
    check_model_identifier(model_identifier, error=PlantExportError)
    check_description(description)
    units = dict(units or {})
    for k, u in units.items():
        if k not in names or u not in SIGNAL_UNITS:
            raise PlantExportError(f"units: {k!r}: expected an output name with a unit in {sorted(SIGNAL_UNITS)}, got {u!r}")
    # the GUID follows the content: the same table, names and step give the same FMU (reproducible SSP files)
    guid = content_token(repr((names, float(dt), model_identifier)).encode() + data.tobytes(), version=None)
    flags = (f'-DTP_GUID="\\"{guid}\\"" -DTP_N_OUT={len(names)} -DTP_N_SAMPLES={data.shape[0]}L '
             f"-DTP_DT={float(dt).hex()}")
    cflags = ("-O2", "-Wall", "-std=c99", "-D_POSIX_C_SOURCE=200112L", f'-DTP_GUID="{guid}"',
              f"-DTP_N_OUT={len(names)}", f"-DTP_N_SAMPLES={data.shape[0]}L", f"-DTP_DT={float(dt).hex()}")
    c_text = read_template(_C_FILE)
    sources = {_C_FILE: c_text, "resource_table.inc": read_template("resource_table.inc"), "table_player_stubs.c": c_stubs(
        "2.0", c_text, comment="Generated by masmpc fmu.table_player: FMI 2.0 functions the table player does "
                               "not provide.")}
    md = _model_description(names, units, model_identifier=model_identifier, guid=guid, n_samples=data.shape[0],
                            dt=float(dt), description=description, flags=flags)
    return build_fmu(pathlib.Path(path), model_identifier=model_identifier, model_description=md, sources=sources,
                     fmi_version="2.0", cflags=cflags, resources={TABLE_RESOURCE.removeprefix("resources/"): float64_le(data)})
