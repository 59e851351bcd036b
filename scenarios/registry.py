"""One registry of kinds for every table of a scenario that has a ``kind``: controllers, loads, buildings, dampers.

A *kind* is a frozen dataclass registered with :meth:`Registry.register` (a class decorator). Its dataclass
fields *are* its scenario keys (besides ``kind``): :meth:`Registry.parse` checks a TOML table against them,
validates every given key from the field's type and metadata (:func:`key`) and makes the instance, so adding a
kind touches one module, the kind's own. Checks between keys (one of two keys required, a key that applies
only with another) live in the kind's :meth:`Kind.check_given` (which keys are given, before their values)
and :meth:`Kind.from_values` (on the checked values); checks of a kind built in Python in its
``__post_init__``.

Field metadata (:func:`key`): ``unit`` (str), ``minimum`` (inclusive), ``positive`` (strictly > 0), ``below``
(exclusive upper bound), ``length`` (tuples: the number of entries; ``"sensors"`` means one per sensor signal;
``entries`` names them in messages), ``choices`` (strings), ``table`` (a TOML table of ``name = value``:
``str`` or ``"scalar"`` values), ``parse`` (a callable ``parse(where, value, meta, context) -> value``
replacing the generic check, for file names and values of their own shape), ``nested`` (the field is a
dataclass whose own fields are keys of the same table),
``internal`` (not a scenario key), ``required`` (the key must be given: the end of the message saying so,
checked before any value) and ``doc`` (one line for ``masmpc scenarios --keys``).

Error messages name the key (``section.key``), what was expected and what was received. A kind family words
them in its style (:attr:`Kind.key_style`): ``"plain"`` (controllers, buildings: ``expected a number in m,
got 'x'``), ``"bounded"`` (loads, dampers: ``expected a finite number > 0 m, got 'x'``) or ``"interval"``
(the wind loads: ``expected a finite number in (0, inf) m/s, received 'x'``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from collections.abc import Callable, Iterable
from dataclasses import MISSING, dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from ._checks import did_you_mean
from .errors import ScenarioError

__all__ = ["Kind", "Registry", "key", "check_keys", "key_fields", "table_keys", "key_lines", "number", "parse_spec",
           "parse_values", "check_value", "import_kind_modules"]


def key(default=MISSING, *, unit: str = "", minimum: float | None = None, positive: bool = False,
        below: float | None = None, length: int | str | None = None, choices: tuple | None = None,
        table: Any = None, parse: Callable | None = None, nested: bool = False, internal: bool = False,
        required: str | None = None, entries: str = "", doc: str = "", default_factory=MISSING, **options):
    """A dataclass field that is a scenario key, with the parser's metadata (module docstring).

    ``options`` go to :func:`dataclasses.field` (``repr``, ``compare``, ``init``).
    """
    meta = {"unit": unit, "minimum": minimum, "positive": positive, "below": below, "length": length,
            "choices": choices, "table": table, "parse": parse, "nested": nested, "internal": internal,
            "required": required, "entries": entries, "doc": doc}
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata=meta, **options)
    return field(default=default, metadata=meta, **options)


class Kind:
    """Base of the registered kinds (mixed into each family's base class).

    Class attributes
    ----------------
    name : str
        The ``kind`` value in scenario files.
    summary : str
        One line for ``masmpc scenarios --kinds`` (default: the first line of the class docstring).
    keys : tuple of str
        The table's keys besides ``kind`` (set by :meth:`Registry.register` from the fields).
    key_style : str
        Wording of the generic error messages: ``"plain"``, ``"bounded"`` or ``"interval"``.
    section : str
        The table's name in scenario files (``"load"``, ...): the default ``section`` of :meth:`from_table`.
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    keys: ClassVar[tuple[str, ...]] = ()
    key_style: ClassVar[str] = "plain"
    section: ClassVar[str] = ""

    @classmethod
    def listing(cls) -> str:
        """The kind's line in ``masmpc scenarios --kinds``: its summary, else its docstring's first line."""
        return cls.__dict__.get("summary") or cls.summary or _first_line(cls.__doc__)

    @classmethod
    def check_given(cls, table: dict[str, Any], *, section: str) -> None:
        """Checks of which keys the table gives (one of two keys required, ...), before any value is checked."""

    @classmethod
    def from_values(cls, values: dict[str, Any], *, section: str, context: dict[str, Any]):
        """The instance from the validated ``values`` of the keys given (checks between keys go here)."""
        return cls(**values)

    @classmethod
    def from_table(cls, table: dict[str, Any], *, section: str | None = None, **context):
        """The kind's table (``kind`` removed) -> its instance: unknown keys refused, each key checked by its
        field, then :meth:`from_values`; ``context`` holds what the checks may use (``base_dir``, ...)."""
        section = section or cls.section
        check_keys(section, table, cls.keys)
        return Registry.build(cls, table, section=section, context=context)


def _hints(cls) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def key_fields(cls) -> list[dataclasses.Field]:
    """The fields of ``cls`` that are scenario keys (``nested`` fields expanded), in declaration order."""
    return [f for f, _tp in _key_items(cls)]


@functools.cache
def _key_items(cls) -> tuple[tuple[dataclasses.Field, Any], ...]:
    """``(field, type)`` of each key field of ``cls`` (``nested`` fields expanded), once per class."""
    out: list[tuple[dataclasses.Field, Any]] = []
    hints = _hints(cls)
    for f in fields(cls):
        if not f.init or f.metadata.get("internal"):
            continue
        if f.metadata.get("nested"):
            out.extend(_key_items(hints[f.name]))
        else:
            out.append((f, hints[f.name]))
    return tuple(out)


def table_keys(cls) -> tuple[str, ...]:
    """The keys of the kind's table besides ``kind``: its key fields."""
    return tuple(f.name for f in key_fields(cls))


def check_keys(section: str, table: dict, allowed: Iterable[str]) -> None:
    """Unknown keys are errors, with a "did you mean" hint and the keys allowed."""
    allowed = tuple(allowed)
    for k in table:
        if k not in allowed:
            raise ScenarioError(f"{section}.{k}: unknown key{did_you_mean(k, allowed)}; expected one of "
                                f"{', '.join(allowed) or '(none)'}")


# --------------------------------------------------------------------------- value checks
def _bound(meta) -> str:
    lo, pos, hi = meta.get("minimum"), meta.get("positive"), meta.get("below")
    if hi is not None:
        left = "(" if pos or lo is None else "["
        return f"in {left}{0.0 if lo is None else lo:g}, {hi:g})"
    return "> 0" if pos else (f">= {lo:g}" if lo is not None else "finite")


def number(where: str, value, meta: dict, *, style: str = "plain", integer: bool = False):
    """``value`` as a finite float (int with ``integer``) within the bounds of ``meta``, or a ScenarioError
    naming ``where`` (worded in ``style``, module docstring)."""
    unit = meta.get("unit") or ""
    lo, pos, hi = meta.get("minimum"), meta.get("positive"), meta.get("below")
    if style == "interval":
        left = "(" if pos else "["
        rng = f"{left}{0.0 if lo is None else lo:g}, {'inf)' if hi is None else f'{hi:g})'}"
        expected = f"a finite number in {rng} {unit}".rstrip()
        if isinstance(value, bool) or not _is_number(value):
            raise ScenarioError(f"{where}: expected {expected}, received {value!r}")
        v = float(value)
        low = 0.0 if lo is None else lo
        if not math.isfinite(v) or (v <= low if pos else v < low) or (hi is not None and v >= hi):
            raise ScenarioError(f"{where}: expected {expected}, received {v!r}")
        return v
    ok = isinstance(value, int) if integer else _is_number(value)
    if isinstance(value, bool) or not ok:
        if style == "bounded" and not integer:
            raise ScenarioError(f"{where}: expected a finite number {_bound(meta)}{' ' + unit if unit else ''}, "
                                f"got {value!r}")
        what = "an integer" if integer else "a number"
        raise ScenarioError(f"{where}: expected {what}{' in ' + unit if unit else ''}, got {value!r}")
    v = int(value) if integer else float(value)
    if not math.isfinite(v) or (pos and v <= 0) or (lo is not None and v < lo) or (hi is not None and v >= hi):
        raise ScenarioError(f"{where}: expected a finite number {_bound(meta)}{' ' + unit if unit else ''}, got "
                            f"{value!r}")
    return v


def _is_number(value) -> bool:
    return isinstance(value, int | float | np.integer | np.floating)


def _scalar(where: str, value, tp, meta, style: str) -> Any:
    got = "received" if style == "interval" else "got"
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: expected true or false, {got} {value!r}")
        return value
    if tp is str or typing.get_origin(tp) is typing.Literal:
        choices = meta.get("choices") or (typing.get_args(tp) if tp is not str else None)
        if choices and (not isinstance(value, str) or value not in choices):
            listed = ", ".join(choices if style == "interval" else map(repr, choices))
            raise ScenarioError(f"{where}: expected one of {listed}, {got} {value!r}")
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: expected a string, {got} {value!r}")
        return value
    return number(where, value, meta, style=style, integer=tp is int)


def _table(where: str, value, item) -> tuple[tuple[str, Any], ...]:
    """A TOML table ``name = value`` as ``((name, value), ...)``; ``item`` is ``str`` or ``"scalar"`` (a number
    or true/false)."""
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}: expected a table of name = value, got {value!r}")
    out = []
    for k, v in value.items():
        ok = isinstance(v, str) if item is str else (isinstance(v, bool | int | float) and (
            not isinstance(v, float) or math.isfinite(v)))
        if not ok:
            what = "a string" if item is str else "a finite number or true/false"
            raise ScenarioError(f"{where}.{k}: expected {what}, got {v!r}")
        out.append((str(k), v))
    return tuple(out)


def check_value(where: str, v, tp, meta, *, style: str = "plain", context: dict | None = None) -> Any:
    """One key's value checked against its type ``tp`` and field metadata ``meta`` (module docstring)."""
    context = context or {}
    if meta.get("parse") is not None:
        return meta["parse"](where, v, meta, context)
    if meta.get("table") is not None:
        return _table(where, v, meta["table"])
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if v is None and style == "plain":  # the controllers' "not given" (TOML has no null)
            return None
        return check_value(where, v, args[0], meta, style=style, context=context)
    if origin is tuple:
        (item, *_rest) = typing.get_args(tp)
        n = meta.get("length")
        n = context.get("n_sensors") if n == "sensors" else n
        if isinstance(v, int | float) and not isinstance(v, bool) and n is not None:
            v = [v] * n
        if not isinstance(v, list) or (n is not None and len(v) != n):
            count = f"{n} numbers" if n is not None else "a list"
            entries = f" ({meta['entries']})" if meta.get("entries") else ""
            raise ScenarioError(f"{where}: expected a number or {count}{entries}, got {v!r}")
        return tuple(_scalar(f"{where}[{i}]", x, item, meta, style) for i, x in enumerate(v))
    return _scalar(where, v, tp, meta, style)


def parse_values(cls, table: dict, *, section: str, context: dict | None = None) -> dict[str, Any]:
    """The given keys of ``table`` (``kind`` removed, unknown keys already refused) checked by their fields, in
    the fields' order (``nested`` fields' keys at the top level)."""
    items = _key_items(cls)
    for f, _tp in items:
        text = f.metadata.get("required")
        if text is not None and f.name not in table:
            raise ScenarioError(f"{section}.{f.name}: required{text}")
    style = getattr(cls, "key_style", "plain")
    out: dict[str, Any] = {}
    for f, tp in items:
        if f.name in table:
            out[f.name] = check_value(f"{section}.{f.name}", table[f.name], tp, f.metadata, style=style,
                                      context=context)
    return out


def parse_spec(cls, table, *, section: str) -> dict[str, Any]:
    """A table without a ``kind`` (``[simulation]``, ``[sensors]``, ...) checked against the key fields of the
    dataclass ``cls``: the given keys' values (the caller makes the instance)."""
    if not isinstance(table, dict):
        raise ScenarioError(f"{section}: expected a table, got {type(table).__name__}")
    check_keys(section, table, table_keys(cls))
    return parse_values(cls, table, section=section)


# --------------------------------------------------------------------------- the registry
class Registry(dict):
    """Registered kinds by scenario name, in registration order (a ``dict`` of name -> class).

    Parameters
    ----------
    what : str
        The family (``"load"``, ``"controller"``, ...), for messages.
    section : str
        The table's name in scenario files (``"load"``, ``"building"``, ...).
    default : str or None
        The kind of a table without ``kind`` (None: ``kind`` is required).
    sorted_names : bool
        List the kinds in messages sorted by name (else in registration order).
    """

    def __init__(self, what: str, *, section: str, default: str | None = None, sorted_names: bool = False):
        super().__init__()
        self.what, self.section, self.default, self.sorted_names = what, section, default, sorted_names

    def register(self, cls):
        """Class decorator: make ``cls`` a frozen dataclass (unless it already is one; its fields are its keys),
        set ``cls.keys`` from its fields and add it under ``cls.name``."""
        if not cls.name or cls.name in self:
            raise ValueError(f"{self.what} kind name {cls.name!r} missing or registered twice")
        if "__dataclass_fields__" not in cls.__dict__ or "__dataclass_params__" not in cls.__dict__:
            cls = dataclass(frozen=True)(cls)
        cls.keys = table_keys(cls)
        self[cls.name] = cls
        return cls

    def names(self) -> list[str]:
        """The kinds' names as messages list them."""
        return sorted(self) if self.sorted_names else list(self)

    def lookup(self, name, *, key: str | None = None, where: str = ""):
        """The kind ``name``, or a ScenarioError naming ``key`` (default ``<section>.kind``), the kinds, what
        was received, the closest kind and ``where`` (appended, e.g. the scenario file)."""
        if not isinstance(name, str) or name not in self:
            raise ScenarioError(f"{key or self.section + '.kind'}: expected one of {', '.join(self.names())}, got "
                                f"{name!r}{did_you_mean(name, self)}{where}")
        return self[name]

    def parse(self, table, *, section: str | None = None, context: dict | None = None):
        """A table -> its validated kind instance: the kind (``default`` when absent), unknown keys refused,
        every given key checked by its field, then :meth:`Kind.from_values`."""
        section = section or self.section
        if not isinstance(table, dict):
            raise ScenarioError(f"{section}: expected a table, got {type(table).__name__}")
        if "kind" not in table and self.default is None:
            raise ScenarioError(f"{section}.kind: required, one of {', '.join(self.names())}")
        cls = self.lookup(table.get("kind", self.default), key=f"{section}.kind")
        rest = {k: v for k, v in table.items() if k != "kind"}
        check_keys(section, rest, cls.keys)
        return self.build(cls, rest, section=section, context=context)

    @staticmethod
    def build(cls, rest: dict, *, section: str, context: dict | None = None):
        """The instance of kind ``cls`` from its table ``rest`` (``kind`` removed, keys already checked)."""
        context = dict(context or {})
        cls.check_given(rest, section=section)
        values = parse_values(cls, rest, section=section, context=context)
        return cls.from_values(values, section=section, context=context)

    def kinds_lines(self, title: str) -> list[str]:
        """``title`` then per kind: its summary, its keys, and one line per key with its default, unit and doc
        (``masmpc scenarios --kinds`` / ``--keys``)."""
        lines = ["", title]
        for name, cls in self.items():
            lines.append(f"  {name:<16s} {cls.listing()}")
            if cls.keys:
                lines.append(f"  {'':<16s} keys: {', '.join(cls.keys)}")
                lines += key_lines(cls, indent=f"  {'':<16s}   ")
        return lines


def import_kind_modules(package: str, path) -> None:
    """Import every module of ``package`` (its ``__path__``) not imported yet and not starting with ``_``: the
    package's ``__init__`` imports its shipped kinds first (their order is the listing order), then calls this,
    so a new kind is one new module of the package."""
    import importlib
    import pkgutil

    for info in pkgutil.iter_modules(path):
        if not info.name.startswith("_"):
            importlib.import_module(f"{package}.{info.name}")


def _first_line(doc: str | None) -> str:
    return (doc or "").strip().splitlines()[0] if (doc or "").strip() else ""


def key_lines(cls, *, indent: str = "  ", skip: tuple[str, ...] = ()) -> list[str]:
    """One line per key field of dataclass ``cls``: ``name = default [unit]  doc`` (no default: required)."""
    lines = []
    for f in key_fields(cls):
        if f.name in skip:
            continue
        meta = f.metadata
        if f.default is not MISSING:
            default = f" = {f.default!r}"
        elif f.default_factory is not MISSING:
            default = f" = {f.default_factory()!r}"
        else:
            default = " (required)"
        unit = f" [{meta['unit']}]" if meta.get("unit") else ""
        doc = meta.get("doc", "")
        lines.append(f"{indent}{f.name}{default}{unit}{'  ' + doc if doc else ''}")
    return lines
