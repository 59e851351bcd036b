"""The connection graph of the co-simulation master: signals, connections, orders, step ratios.

- :func:`split_signal` -- ``"component.variable"`` into its two parts (the variable may hold dots).
- :class:`SignalEnds` -- the component and variable parts of the ``src`` and ``dst`` signals of a connection
  (a mixin of :class:`Connection` and of the scenario's ``ConnectionSpec``).
- :class:`Connection` -- one connection ``src -> dst`` with the scalar channels it resolves to and its
  linear transformation ``dst = factor * src + offset``.
- :func:`stable_order` -- a topological order (Kahn's algorithm) with ties broken by position.
- :func:`find_cycle` -- a cycle of a directed graph, for the algebraic-loop check.
- :func:`step_ratio` -- ``big / small`` as an integer to the relative tolerance :data:`RTOL`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from .errors import TopologyError

__all__ = ["Connection", "SignalEnds", "split_signal", "stable_order", "find_cycle", "step_ratio", "RTOL"]

RTOL = 1e-9  #: relative tolerance on "H / h is an integer" and "T / H is an integer"


def split_signal(signal: str) -> tuple[str, str]:
    """``"component.variable"`` as ``(component, variable)``; the split is at the first dot.

    Raises
    ------
    TopologyError
        ``signal`` is not a str holding a dot.
    """
    if not isinstance(signal, str) or "." not in signal:
        raise TopologyError(f"signal must be 'component.variable', got {signal!r}")
    component, variable = signal.split(".", 1)
    return component, variable


class SignalEnds:
    """The parts of the two ends of a connection: a mixin for a class with the ``str`` attributes ``src`` and
    ``dst``, each ``"component.variable"`` (e.g. a frozen dataclass with those fields).

    The properties split the signals with :func:`split_signal` when read (a signal without a dot raises
    TopologyError then); they add no fields, so the dataclass's fields, equality and hash are its own.
    """

    __slots__ = ()

    src: str
    dst: str

    @property
    def src_component(self) -> str:
        """The component of ``src`` (before its first dot)."""
        return split_signal(self.src)[0]

    @property
    def dst_component(self) -> str:
        """The component of ``dst`` (before its first dot)."""
        return split_signal(self.dst)[0]

    @property
    def src_variable(self) -> str:
        """The variable of ``src`` (after its first dot; it may hold dots)."""
        return split_signal(self.src)[1]

    @property
    def dst_variable(self) -> str:
        """The variable of ``dst`` (after its first dot; it may hold dots)."""
        return split_signal(self.dst)[1]


@dataclass(frozen=True)
class Connection(SignalEnds):
    """One connection ``src -> dst`` as given, with the scalar channels it resolves to.

    ``factor`` and ``offset`` (in the destination's unit) define ``dst = factor * src + offset``;
    1 and 0 (the default) are a plain copy.
    """

    src: str
    dst: str
    src_channels: tuple[str, ...]
    dst_channels: tuple[str, ...]
    factor: float = 1.0
    offset: float = 0.0

    @property
    def transformed(self) -> bool:
        return self.factor != 1.0 or self.offset != 0.0


def step_ratio(big: float, small: float) -> int | None:
    """``big / small`` if it is an integer (>= 1) to the relative tolerance :data:`RTOL`, else None."""
    r = big / small
    if not math.isfinite(r):  # a step of 1e-320 s: no whole number of substeps
        return None
    n = round(r)
    if n >= 1 and abs(r - n) <= RTOL * n:
        return int(n)
    return None


def stable_order(nodes: Sequence[str], edges: Iterable[tuple[str, str]], *, break_cycles: bool):
    """Kahn's algorithm with ties broken by position in ``nodes``.

    Returns (order, stuck): ``stuck`` is the set of nodes left in cycles when ``break_cycles`` is
    false (then ``order`` is partial), else empty.
    """
    succ: dict[str, list[str]] = {n: [] for n in nodes}
    indeg = dict.fromkeys(nodes, 0)
    for a, b in set(edges):
        if a != b:
            succ[a].append(b)
            indeg[b] += 1
    remaining = list(nodes)
    order = []
    while remaining:
        pick = next((n for n in remaining if indeg[n] == 0), None)
        if pick is None:
            if not break_cycles:
                return order, set(remaining)
            pick = remaining[0]
        remaining.remove(pick)
        order.append(pick)
        for b in succ[pick]:
            indeg[b] -= 1
    return order, set()


def find_cycle(succ: dict[tuple[str, str], list[tuple[str, str]]]) -> list[tuple[str, str]] | None:
    """A cycle in a directed graph (iterative DFS), as a node list, or None."""
    color: dict = {}
    for root in succ:
        if color.get(root):
            continue
        stack = [(root, iter(succ.get(root, ())))]
        path = [root]
        color[root] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                color[node] = 2
                stack.pop()
                path.pop()
                continue
            c = color.get(nxt, 0)
            if c == 1:
                return path[path.index(nxt):] + [nxt]
            if c == 0:
                color[nxt] = 1
                path.append(nxt)
                stack.append((nxt, iter(succ.get(nxt, ()))))
    return None
