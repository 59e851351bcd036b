"""The grid of a sweep: ``--vary KEY=VALUES`` parsed, type-checked against the scenario, expanded.

``KEY`` is any scenario key in dotted form (``load.mean_speed``, ``tmd.mass``,
``controllers.smpc.horizon``, ``seed``; see :meth:`scenarios.Scenario.with_keys`). ``VALUES`` is

- a list ``10,15,20`` (numbers, ``true`` / ``false``, or words such as ``rebuilt,published``), or
- a range ``START:STOP:STEP`` (``10:40:5`` is 10, 15, ..., 40: the stop is included when the steps land on
  it to 1e-9 of a step; float ranges are rounded to 12 significant digits, so ``0.1:0.3:0.1`` is
  0.1, 0.2, 0.3).

Tokens that read as integers are ints, other numbers floats (a key whose values mix them is float).
Every grid point is tried on the scenario with ``with_keys`` before anything runs (a value can be valid
with some values of the other keys only, e.g. ``simulation.skip`` and ``simulation.duration``); the
error names the first point it rejects and why.
Several keys make a full grid, in the order given (the last key varies fastest).

Size: a sweep runs at most ``max_cases`` cases (grid points x load draws; :data:`MAX_CASES` by default, raised
by ``sweep(max_cases=...)`` / ``masmpc sweep --max-cases``). The bound is checked from the counts alone before
anything is expanded or validated: a range's count before its values are made (``1:1e9:1`` is refused at once),
the grid's product before its points.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ...errors import ScenarioError
from ...scenario import Scenario

__all__ = ["MAX_CASES", "Grid", "check_case_count", "make_grid", "parse_values", "parse_vary"]

#: The default bound on a sweep's cases (grid points x load draws); docs/decisions.md argues it.
MAX_CASES = 10_000

Value = bool | int | float | str


@dataclass(frozen=True)
class Grid:
    """A validated full grid of scenario keys.

    Attributes
    ----------
    keys : tuple of str
        The varied keys (dotted), in the order given.
    values : tuple of tuple
        Per key, its values (bool, int, float or str), in the order given.
    points : tuple of tuple
        Every grid point as ``((key, value), ...)``, in grid order (the last key varies fastest); one empty
        point when nothing is varied.
    """

    keys: tuple[str, ...]
    values: tuple[tuple[Value, ...], ...]
    points: tuple[tuple[tuple[str, Value], ...], ...]

    def __len__(self) -> int:
        return len(self.points)

    def value_type(self, key: str) -> str:
        """``"bool"``, ``"int"``, ``"float"`` or ``"str"``: the column type of ``key``."""
        return _common_type(key, self.values[self.keys.index(key)])


def _token(text: str) -> Value:
    t = text.strip()
    if len(t) >= 2 and t[0] == t[-1] and t[0] in "'\"":
        return t[1:-1]
    if t.lower() in ("true", "false"):
        return t.lower() == "true"
    try:
        return int(t)
    except ValueError:
        pass
    try:
        v = float(t)
    except ValueError:
        return t
    return v if math.isfinite(v) else t


def _limit(max_cases) -> int:
    if isinstance(max_cases, bool) or not isinstance(max_cases, int | np.integer) or max_cases < 1:
        raise ScenarioError(f"max_cases (--max-cases): expected an integer >= 1, got {max_cases!r}")
    return int(max_cases)


def check_case_count(sizes: Sequence[int], n_seeds: int, max_cases: int = MAX_CASES) -> int:
    """The number of cases of a grid of ``sizes`` values per key and ``n_seeds`` draws per point, or a
    ScenarioError when it exceeds ``max_cases`` (the message gives the count, the limit and how to raise it)."""
    limit = _limit(max_cases)
    n = math.prod(int(k) for k in sizes) * int(n_seeds)
    if n > limit:
        points = " x ".join(f"{int(k):,}" for k in sizes) + " grid points" if sizes else "1 grid point"
        raise ScenarioError(f"sweep: {n:,} cases ({points} x {int(n_seeds):,} load draws); expected at "
                            f"most {limit:,} (raise the limit with --max-cases, sweep(max_cases=...), if you mean "
                            f"a study this large)")
    return n


def _range(where: str, text: str, limit: int = MAX_CASES) -> list[int | float]:
    parts = text.split(":")
    if len(parts) != 3:
        raise ScenarioError(f"{where}: expected a range START:STOP:STEP, got {text!r}")
    nums = [_token(p) for p in parts]
    if not all(isinstance(x, int | float) and not isinstance(x, bool) for x in nums):
        raise ScenarioError(f"{where}: expected numbers in the range START:STOP:STEP, got {text!r}")
    start, stop, step = nums
    if step == 0:
        raise ScenarioError(f"{where}: expected a range step other than 0, got {text!r}")
    n = (stop - start) / step
    if n < -1e-9:
        raise ScenarioError(f"{where}: the range {text!r} is empty (STEP {step:g} goes away from STOP {stop:g})")
    # counted before any value is made (1:1e9:1 is refused at once); the stop counts when a step lands on it
    count = math.floor(n + 1e-9) + 1 if math.isfinite(n) else math.inf  # inf: STOP - START beyond a float
    if count > limit:
        raise ScenarioError(f"{where}: the range {text!r} has {count:,.0f} values; expected at most {limit:,} (the "
                            f"sweep's case limit; raise it with --max-cases, sweep(max_cases=...))")
    if all(isinstance(x, int) for x in nums):
        return [start + i * step for i in range(count)]
    return [float(f"{start + i * step:.12g}") for i in range(count)]


def parse_values(where: str, text: str, *, max_cases: int = MAX_CASES) -> tuple[Value, ...]:
    """``VALUES`` of ``--vary``: a comma list or a ``START:STOP:STEP`` range (see the module docstring) of at
    most ``max_cases`` values."""
    if not isinstance(text, str) or not text.strip():
        raise ScenarioError(f"{where}: expected values (a list 10,15,20 or a range 10:40:5), got {text!r}")
    if ":" in text and "," not in text:
        values: list[Value] = list(_range(where, text, _limit(max_cases)))
    else:
        items = text.split(",")
        if any(not s.strip() for s in items):
            raise ScenarioError(f"{where}: expected a comma-separated list without empty entries, got {text!r}")
        values = [_token(s) for s in items]
    return _normalise(where, values)


def parse_vary(text: str, *, max_cases: int = MAX_CASES) -> tuple[str, tuple[Value, ...]]:
    """One ``--vary KEY=VALUES`` argument -> ``(key, values)`` (not yet checked against a scenario)."""
    if not isinstance(text, str) or "=" not in text:
        raise ScenarioError(f"--vary: expected KEY=VALUES (e.g. load.mean_speed=10:40:5), got {text!r}")
    key, _, values = text.partition("=")
    key = key.strip()
    if not key:
        raise ScenarioError(f"--vary: expected a scenario key before '=', got {text!r}")
    return key, parse_values(f"--vary {key}", values, max_cases=max_cases)


def _scalar(where: str, v) -> Value:
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, bool | int | str):
        return v
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ScenarioError(f"{where}: expected finite values, got {v!r}")
        return v
    raise ScenarioError(f"{where}: expected numbers, true/false or strings as values, got {v!r} "
                        f"({type(v).__name__})")


def _common_type(where: str, values) -> str:
    kinds = {"bool" if isinstance(v, bool) else "int" if isinstance(v, int) else
             "float" if isinstance(v, float) else "str" for v in values}
    if kinds <= {"int"}:
        return "int"
    if kinds <= {"int", "float"}:
        return "float"
    if len(kinds) == 1:
        return kinds.pop()
    raise ScenarioError(f"{where}: expected values of one type, got a mix of {', '.join(sorted(kinds))} "
                        f"({list(values)!r})")


def _normalise(where: str, values) -> tuple[Value, ...]:
    out = [_scalar(where, v) for v in values]
    if not out:
        raise ScenarioError(f"{where}: expected at least one value, got none")
    kind = _common_type(where, out)
    if kind == "float":
        out = [float(v) for v in out]
    seen = set()
    for v in out:
        if v in seen:
            raise ScenarioError(f"{where}: expected distinct values, got {v!r} twice")
        seen.add(v)
    return tuple(out)


def make_grid(scenario: Scenario, vary: Mapping[str, object] | Sequence[str] | None, *, n_seeds: int = 1,
              max_cases: int = MAX_CASES) -> Grid:
    """The validated grid of ``vary`` on ``scenario``.

    Parameters
    ----------
    scenario : Scenario
        Loaded from a file (it needs its TOML table; see :meth:`Scenario.with_keys`).
    vary : dict of str to values, or sequence of "KEY=VALUES", or None
        Per dotted key, a sequence of values or a ``VALUES`` string (list or range); or ``--vary``
        arguments. None or empty: a single point (the scenario itself).
    n_seeds : int
        Load draws per grid point (for the case count).
    max_cases : int
        The largest number of cases (grid points x ``n_seeds``) accepted; checked before the grid is expanded.

    Raises
    ------
    ScenarioError
        A malformed key or value, an unknown key (with a did-you-mean hint), a value of the wrong type or
        out of range, a grid point the scenario rejects, more than ``max_cases`` cases. Nothing has run when it
        raises.
    """
    if not isinstance(scenario, Scenario):
        raise ScenarioError(f"scenario: expected a scenarios.Scenario, got {type(scenario).__name__}")
    pairs: list[tuple[str, tuple[Value, ...]]] = []
    if vary is None:
        pass
    elif isinstance(vary, Mapping):
        for key, vals in vary.items():
            if not isinstance(key, str) or not key:
                raise ScenarioError(f"vary: expected dotted scenario keys, got {key!r}")
            where = f"vary {key}"
            if isinstance(vals, str):
                pairs.append((key, parse_values(where, vals, max_cases=max_cases)))
            elif isinstance(vals, Sequence | np.ndarray):
                check_case_count([np.size(vals) if isinstance(vals, np.ndarray) else len(vals)], 1, max_cases)
                pairs.append((key, _normalise(where, list(np.asarray(vals, dtype=object).ravel())
                                              if isinstance(vals, np.ndarray) else list(vals))))
            else:
                raise ScenarioError(f"{where}: expected a sequence of values or a VALUES string, got "
                                    f"{type(vals).__name__}")
    elif isinstance(vary, Sequence) and not isinstance(vary, str):
        pairs = [parse_vary(t, max_cases=max_cases) for t in vary]
    else:
        raise ScenarioError(f"vary: expected a dict of key -> values or a list of 'KEY=VALUES', got {vary!r}")
    keys = [k for k, _ in pairs]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ScenarioError(f"vary: expected each key once, got {', '.join(dup)} more than once")
    check_case_count([len(v) for _, v in pairs], n_seeds, max_cases)  # before the points are made and tried
    points = tuple(tuple(zip(keys, combo, strict=True)) for combo in itertools.product(*(v for _, v in pairs)))
    if pairs:
        # every point (a value may be valid only with the other keys' values, e.g. skip and duration); the
        # message names the first point the scenario rejects
        for pt in points:
            try:
                scenario.with_keys(dict(pt))
            except ScenarioError as exc:
                text = ", ".join(f"{k}={v!r}" for k, v in pt)
                raise ScenarioError(f"vary {text}: {exc}") from None
    return Grid(keys=tuple(keys), values=tuple(v for _, v in pairs), points=points)
