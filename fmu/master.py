"""The fixed-step co-simulation master.

Semantics (H the macro step, t_k = t0 + k H, never accumulated):

1. Setup: every component is instantiated and initialised (FMUs stay in initialisation mode).
2. Initial exchange: outputs are read, then inputs are set in *exchange order* (a topological order
   of the direct-feedthrough graph, so a feedthrough output is re-read after its own inputs changed),
   initialisation is left, and the exchange is repeated. The first sample is recorded at t0.
3. Macro step k:
   - ``"jacobi"``: every component advances from t_k with the inputs of the last exchange.
   - ``"gauss-seidel"``: components advance one after the other in the *stepping order*; before its
     step a component receives the outputs that components earlier in the order produced at t_{k+1}.
   A component with step h = H / n does n sub-steps at t_k + j h (j = 0..n-1), inputs held.
   Then all outputs are read and the exchange of step 2 is repeated at t_{k+1}, so recorded inputs
   and outputs are consistent.
4. Recording every m-th macro step; teardown (terminate / free) in all cases.
5. A component that asks to end the run (:class:`fmu.components.StopRequest`: an FMU's
   ``fmi2Discard`` + ``fmi2Terminated``, FMI 3's ``terminateSimulation``) ends it normally. If it
   reached the end t_{k+1} of the macro step, the step is finished (the other components step, the
   exchange at t_{k+1} is made without setting the stopped component's inputs) and the sample at
   t_{k+1} is kept when it is a recording instant; else the run ends at t_k. The recording is a
   success whose ``message`` names the component, the time it reached and its reason.

A connection may carry a linear transformation ``dst = factor * src + offset`` (SSP's
``ssc:LinearTransformation``), Real channels only; a connected input is recorded as transformed.

Stepping order for Gauss-Seidel: the ``order`` given to :class:`Master`, else a topological order of
the connection graph (source before destination); ties and cycles are broken by the order in which
the components were added (when no component has all its sources placed, the earliest-added
remaining one goes next). An algebraic loop (a cycle through direct-feedthrough ports only) is a
:class:`TopologyError` naming the ports and components.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Iterable, Sequence
from typing import Literal

import numpy as np

from .components import Component, StopRequest, as_index
from .errors import CosimError, TopologyError
from .progress import ProgressBar
from .recording import Recording
from .topology import RTOL, Connection, find_cycle, split_signal, stable_order, step_ratio

__all__ = ["Master", "Connection", "Scheme", "split_signal"]

Scheme = Literal["jacobi", "gauss-seidel"]


def _a(word: str) -> str:
    return f"{'an' if word[:1] in 'aeiou' else 'a'} {word}"


_ADV, _READ, _FEED = 0, 1, 2  # kinds of the operations of one macro step


class Master:
    """Fixed-step co-simulation master over connected components.

    Parameters
    ----------
    step : float
        Macro (communication) step H, s.
    scheme : {"gauss-seidel", "jacobi"}, default "gauss-seidel"
    order : sequence of str, optional
        Gauss-Seidel stepping order (all component names). Default: see the module notes.

    Examples
    --------
    >>> m = Master(step=0.01, scheme="gauss-seidel")                       # doctest: +SKIP
    >>> m.add(FMUComponent("plant", "b76.fmu", step=0.0005))               # doctest: +SKIP
    >>> m.connect("wind.F", "plant.F")                                     # doctest: +SKIP
    >>> rec = m.run(600.0, record=["plant.x_76"], every=0.01)              # doctest: +SKIP
    """

    def __init__(self, step: float, *, scheme: Scheme = "gauss-seidel", order: Sequence[str] | None = None) -> None:
        if not (isinstance(step, int | float) and math.isfinite(step) and step > 0):
            raise TopologyError(f"step must be a positive finite float (s), got {step!r}")
        if scheme not in ("jacobi", "gauss-seidel"):
            raise TopologyError(f"scheme must be 'jacobi' or 'gauss-seidel', got {scheme!r}")
        self.step = float(step)
        self.scheme: Scheme = scheme
        self.order = None if order is None else tuple(order)
        self._components: dict[str, Component] = {}
        self._connections: list[Connection] = []
        self._driven: dict[tuple[str, str], str] = {}

    # ---- building -------------------------------------------------------------------------------
    @property
    def components(self) -> dict[str, Component]:
        """Components by name, in the order added (a copy)."""
        return dict(self._components)

    @property
    def connections(self) -> tuple[Connection, ...]:
        return tuple(self._connections)

    def add(self, component: Component) -> Component:
        """Add a component; its step must divide the macro step. Returns the component."""
        if not isinstance(component, Component):
            raise TopologyError(f"expected a Component, got {type(component).__name__}")
        if component.name in self._components:
            raise TopologyError(f"a component named '{component.name}' was already added", component=component.name)
        h = self.step if component.step is None else component.step
        if step_ratio(self.step, h) is None:
            raise TopologyError(
                f"component step {h:.10g} s does not divide the macro step {self.step:.10g} s "
                f"(ratio {self.step / h:.10g})", component=component.name)
        self._components[component.name] = component
        return component

    def _split(self, signal: str) -> tuple[Component, str]:
        cname, var = split_signal(signal)
        comp = self._components.get(cname)
        if comp is None:
            raise TopologyError(f"unknown component '{cname}' in {signal!r}; components: "
                                f"{', '.join(self._components) or 'none'}")
        return comp, var

    def connect(self, src: str, dst: str, *, factor: float = 1.0, offset: float = 0.0) -> Connection:
        """Connect output signal ``src`` to input signal ``dst`` (``"comp.var"``; vectors allowed).

        Parameters
        ----------
        src, dst : str
        factor : float, default 1.0
            ``dst = factor * src + offset`` (Real channels only).
        offset : float, default 0.0
            In the destination's unit.

        Raises
        ------
        TopologyError
            Unknown component or variable, ``src`` not an output or ``dst`` not an input, size,
            type or unit mismatch, an input already driven, a non-finite factor or offset, or a
            transformation on a non-Real connection.
        """
        for key, val in (("factor", factor), ("offset", offset)):
            if isinstance(val, bool) or not isinstance(val, int | float | np.integer | np.floating) \
                    or not math.isfinite(val):
                raise TopologyError(f"connect({src!r}, {dst!r}): {key} must be a finite number, got {val!r}")
        sc, sv = self._split(src)
        dc, dv = self._split(dst)
        s_ch, _ = sc.resolve(sv)
        d_ch, _ = dc.resolve(dv)
        if len(s_ch) != len(d_ch):
            raise TopologyError(f"size mismatch: {src!r} has {len(s_ch)} element(s), {dst!r} has {len(d_ch)}")
        for a, b in zip(s_ch, d_ch, strict=True):
            ca, cb = sc.channels[a], dc.channels[b]
            if ca.causality != "output":
                raise TopologyError(f"'{sc.name}.{a}' is {_a(ca.causality)}, not an output; cannot drive {dst!r}")
            if cb.causality != "input":
                raise TopologyError(f"'{dc.name}.{b}' is {_a(cb.causality)}, not an input; "
                                    f"cannot be driven by {src!r}")
            if ca.type != cb.type:
                raise TopologyError(f"type mismatch: '{sc.name}.{a}' is {ca.type}, '{dc.name}.{b}' is {cb.type}")
            if ca.unit and cb.unit and ca.unit != cb.unit:
                raise TopologyError(f"unit mismatch: '{sc.name}.{a}' is in {ca.unit!r}, "
                                    f"'{dc.name}.{b}' in {cb.unit!r}")
            prev = self._driven.get((dc.name, b))
            if prev is not None:
                raise TopologyError(f"input '{dc.name}.{b}' is already driven by {prev!r}; cannot also connect {src!r}")
            if (factor != 1.0 or offset != 0.0) and ca.type != "Real":
                raise TopologyError(f"connect({src!r}, {dst!r}): a linear transformation (factor {factor!r}, "
                                    f"offset {offset!r}) needs Real channels; '{sc.name}.{a}' is {ca.type}")
        for b in d_ch:
            self._driven[(dc.name, b)] = src
        con = Connection(src, dst, tuple(s_ch), tuple(d_ch), float(factor), float(offset))
        self._connections.append(con)
        return con

    # ---- analysis -------------------------------------------------------------------------------
    def _check_algebraic_loops(self) -> None:
        succ: dict[tuple[str, str], list[tuple[str, str]]] = {}
        for con in self._connections:
            for a, b in zip(con.src_channels, con.dst_channels, strict=True):
                succ.setdefault((con.src_component, a), []).append((con.dst_component, b))
        for comp in self._components.values():
            for out, deps in comp.feedthrough.items():
                for d in deps:
                    succ.setdefault((comp.name, d), []).append((comp.name, out))
        cycle = find_cycle(succ)
        if cycle:
            names = list(dict.fromkeys(c for c, _ in cycle))
            raise TopologyError(
                "algebraic loop among direct-feedthrough ports: "
                + " -> ".join(f"{c}.{v}" for c, v in cycle)
                + f" (components: {', '.join(names)}); break it with a component without feedthrough")

    def exchange_order(self) -> list[str]:
        """Order of the input exchange: sources with direct feedthrough before their destinations."""
        names = list(self._components)
        edges = []
        for con in self._connections:
            src = self._components[con.src_component]
            ft = src.ft_outputs()
            if any(c in ft for c in con.src_channels):
                edges.append((con.src_component, con.dst_component))
        order, stuck = stable_order(names, edges, break_cycles=False)
        if stuck:
            self._check_algebraic_loops()
            raise TopologyError(
                f"the components {', '.join(sorted(stuck))} feed each other through direct-feedthrough "
                "outputs at component level (no port-level algebraic loop); this is not supported: "
                "split one of them")
        return order

    def stepping_order(self) -> list[str]:
        """Gauss-Seidel stepping order (see the module notes)."""
        names = list(self._components)
        if self.order is not None:
            if sorted(self.order) != sorted(names):
                raise TopologyError(f"order must list every component once: expected {sorted(names)}, "
                                    f"got {list(self.order)}")
            return list(self.order)
        edges = [(c.src_component, c.dst_component) for c in self._connections]
        return stable_order(names, edges, break_cycles=True)[0]

    def check(self) -> None:
        """Validate the whole system (algebraic loops, order); raises TopologyError. Run calls it."""
        if not self._components:
            raise TopologyError("the master has no components")
        self._check_algebraic_loops()
        self.exchange_order()
        self.stepping_order()

    # ---- running --------------------------------------------------------------------------------
    def _resolve_record(self, record: Sequence[str]):
        """[(name, [(comp, channel, via), ...], is_vector, type, unit)]; connected inputs map to their sources.

        ``via`` is ``(connection, position in it)`` for an input fed through a transformed connection
        (recorded as the value fed), else None.
        """
        src_of = {}
        for con in self._connections:
            for k, (a, b) in enumerate(zip(con.src_channels, con.dst_channels, strict=True)):
                src_of[(con.dst_component, b)] = (con.src_component, a, (con, k) if con.transformed else None)
        out = []
        seen = set()
        for name in record:
            if name in seen:
                raise TopologyError(f"signal {name!r} is listed twice in record")
            seen.add(name)
            comp, var = self._split(name)
            chans, is_vec = comp.resolve(var)
            types = {comp.channels[c].type for c in chans}
            if not types <= {"Real", "Integer", "Boolean"}:
                raise TopologyError(f"cannot record {name!r} of type {sorted(types)}")
            typ = types.pop() if len(types) == 1 else "Real"
            refs = [src_of.get((comp.name, c), (comp.name, c, None)) for c in chans]
            out.append((name, refs, is_vec, typ, comp.channels[chans[0]].unit))
        return out

    def run(
        self,
        stop_time: float,
        *,
        start_time: float = 0.0,
        record: Sequence[str] = (),
        every: float | None = None,
        on_error: Literal["raise", "return"] = "raise",
        progress: bool = False,
    ) -> Recording:
        """Run from ``start_time`` to ``stop_time``.

        Parameters
        ----------
        stop_time : float
            End time, s; ``stop_time - start_time`` must be a multiple of the macro step.
        start_time : float, default 0.0
        record : sequence of str
            Signals to record, ``"component.signal"`` (outputs, inputs, or any FMU variable); a
            vector name records a (n, size) array. A connected input is recorded as its source.
        every : float, optional
            Recording interval, s, a multiple of the macro step; default the macro step.
        on_error : {"raise", "return"}, default "raise"
            On a component failure: raise the :class:`CosimError` with the partial recording in its
            ``recording`` attribute, or return that recording with ``success=False`` and ``error`` set.
        progress : bool, default False
            Show a progress bar on stderr (only if stderr is a terminal).

        Returns
        -------
        Recording
            ``time`` shape (n,), signals (n,) or (n, size). When a component asked to end the run
            (module notes, item 5) it is a success that ends early, and ``message`` says
            ``"component '<name>' requested termination at t=<time> s: <reason>"``.

        Raises
        ------
        TopologyError
            Ill-formed system, bad times or names; raised before anything is instantiated.
        CosimError
            A component failed (``on_error="raise"``).
        """
        H = self.step
        if on_error not in ("raise", "return"):
            raise TopologyError(f"on_error must be 'raise' or 'return', got {on_error!r}")
        span = float(stop_time) - float(start_time)
        n_macro = step_ratio(span, H) if span > 0 else None
        if n_macro is None:
            raise TopologyError(f"stop_time - start_time = {span:.10g} s must be a positive multiple of "
                                f"the macro step {H:.10g} s")
        m_rec = 1 if every is None else step_ratio(float(every), H)
        if m_rec is None:
            raise TopologyError(f"every = {every!r} s must be a positive multiple of the macro step {H:.10g} s")
        self.check()
        comps = list(self._components.values())
        index = {c.name: i for i, c in enumerate(comps)}
        rec_specs = self._resolve_record(record)

        # bound inputs and reads per component
        inputs: list[list[str]] = [[] for _ in comps]
        reads: list[dict[str, int]] = [{} for _ in comps]
        for con in self._connections:
            i, j = index[con.src_component], index[con.dst_component]
            for a, b in zip(con.src_channels, con.dst_channels, strict=True):
                reads[i].setdefault(a, len(reads[i]))
                inputs[j].append(b)
        for _, refs, *_ in rec_specs:
            for cname, ch, _via in refs:
                reads[index[cname]].setdefault(ch, len(reads[index[cname]]))
        # per destination: (connection, source index, source positions, input positions)
        sources: list[list[tuple[Connection, int, np.ndarray, np.ndarray]]] = [[] for _ in comps]
        for j, comp in enumerate(comps):
            pos = {b: p for p, b in enumerate(inputs[j])}
            for con in self._connections:
                if con.dst_component == comp.name:
                    i = index[con.src_component]
                    sources[j].append((con, i, np.array([reads[i][a] for a in con.src_channels], dtype=np.intp),
                                       np.array([pos[b] for b in con.dst_channels], dtype=np.intp)))
        for j, c in enumerate(comps):
            h = H if c.step is None else c.step
            c._n_sub = step_ratio(H, h)
            c._h = h
            c._bind(inputs[j], list(reads[j]))

        exch = [index[n] for n in self.exchange_order()]
        has_ft = [bool(c.ft_outputs()) for c in comps]
        readers = [i for i in range(len(comps)) if reads[i]]
        exch_order = [(i, has_ft[i] and bool(reads[i])) for i in exch if sources[i] or (has_ft[i] and reads[i])]
        if self.scheme == "gauss-seidel":
            placed: set[int] = set()
            gs_order = []  # (index, feed before the step, read after it)
            for i in (index[n] for n in self.stepping_order()):
                gs_order.append((i, any(s[1] in placed for s in sources[i]), bool(reads[i])))
                placed.add(i)
        arrays: list[np.ndarray] = [np.zeros(0)] * len(comps)  # each reader's _get array, the same all run
        feeders: list = [None] * len(comps)
        tbufs: dict[int, np.ndarray] = {}  # id(connection) -> the values it feeds (transformed connections)

        def make_feeder(j: int):
            parts, transforms = [], []
            for con, i, sp, dp in sources[j]:
                if con.transformed:
                    buf = tbufs[id(con)] = np.zeros(sp.size)
                    transforms.append((buf, arrays[i], as_index(sp), con.factor, con.offset))
                    parts.append((buf, slice(0, sp.size), as_index(dp)))
                else:
                    parts.append((arrays[i], as_index(sp), as_index(dp)))
            feed, slow = comps[j]._feeder(parts)
            if not transforms:
                return feed, slow

            def transform_and_feed():
                for buf, src, idx, a, b in transforms:
                    np.multiply(src[idx], a, out=buf)
                    buf += b
                return feed()
            return transform_and_feed, slow

        # recording layout: (array, positions in it, columns) per source array
        n_rec = n_macro // m_rec + 1
        widths = [len(refs) for _, refs, *_ in rec_specs]
        offsets = np.concatenate([[0], np.cumsum(widths)]).astype(int)
        data = np.empty((n_rec, int(offsets[-1])))
        t0 = float(start_time)
        times = t0 + (m_rec * np.arange(n_rec)) * H  # t = t0 + k H with integer k, as in the loop
        rec_plan: list = []

        def make_rec_plan() -> list:
            per: dict[tuple, tuple[np.ndarray, list[int], list[int]]] = {}
            col = 0
            for _, refs, *_ in rec_specs:
                for cname, ch, via in refs:
                    if via is None:
                        key, arr, at = ("c", index[cname]), arrays[index[cname]], reads[index[cname]][ch]
                    else:
                        key, arr, at = ("t", id(via[0])), tbufs[id(via[0])], via[1]
                    _, src, dst = per.setdefault(key, (arr, [], []))
                    src.append(at)
                    dst.append(col)
                    col += 1
            return [(arr, as_index(src), as_index(dst)) for arr, src, dst in per.values()]

        clock, clock1 = ctypes.c_double(t0), ctypes.c_double(t0)  # the macro step's t and t + H

        def run_ops(ops) -> None:
            for fn, slow in ops:
                st = fn()
                if st:
                    slow(st)

        def exchange_ops(skip_feeds: set[int] = frozenset()) -> list:
            """The exchange as operations: feed, then (with feedthrough) re-read, in exchange order."""
            ops = []
            for i, rr in exch_order:
                if sources[i] and i not in skip_feeds:
                    ops.append(feeders[i])
                if rr:
                    ops.append(step_read[i][1])
            return ops

        def sample(row: int) -> None:
            out = data[row]
            for arr, src, dst in rec_plan:
                out[dst] = arr[src]

        exch_pos = {i: p for p, (i, _) in enumerate(exch_order)}
        rereads = {i for i, rr in exch_order if rr}

        def read_after_step(i: int, early: Iterable[int] = ()) -> bool:
            """Whether i's outputs right after its step are used: by an early feed of the step, or by an
            exchange feed before i is re-read there. Else the read is skipped (one C call fewer)."""
            if i not in rereads:
                return True
            users = [j for j in range(len(comps)) if any(s[1] == i for s in sources[j])]
            return any(j in early for j in users) or any(exch_pos[j] < exch_pos[i] for j in users)

        def step_ops() -> tuple[list, list[tuple[int, int]]]:
            """The macro step as operations, and (kind, component index) of each."""
            if self.scheme == "jacobi":
                meta = [(_ADV, i) for i in range(len(comps))] + \
                    [(_READ, i) for i in readers if read_after_step(i)]
            else:
                meta = []
                for p, (i, feed_first, rd) in enumerate(gs_order):
                    if feed_first:
                        meta.append((_FEED, i))
                    meta.append((_ADV, i))
                    if rd and read_after_step(i, [j for j, ff, _ in gs_order[p + 1:] if ff]):
                        meta.append((_READ, i))
            ops = [feeders[i] if kind == _FEED else step_read[i][0 if kind == _ADV else 1] for kind, i in meta]
            return ops, meta

        stops: list[StopRequest] = []
        tol = RTOL * H

        def finish_step(ops, meta, req: StopRequest, t1: float) -> bool:
            """After ``req`` from a component's step: run the rest of the macro step (other requests are
            handled alike); False if a component stopped before t1 (the step is not complete)."""
            while True:
                stops.append(req)
                if req.time < t1 - tol:
                    return False
                ci = index[req.component]
                p = meta.index((_ADV, ci)) + 1
                try:
                    run_ops(ops[p:])
                    return True
                except StopRequest as again:
                    req = again

        rows = 0
        error: CosimError | None = None
        failed: str | None = None
        bar = ProgressBar(n_macro, t0 + n_macro * H, enabled=progress)
        t = t0
        try:
            try:
                for c in comps:
                    t = t0
                    c._setup(t0, t0 + n_macro * H)
                for i in readers:
                    arrays[i] = comps[i]._get(t0)
                feeders = [make_feeder(j) if sources[j] else None for j in range(len(comps))]
                step_read = [c._ops(clock, clock1, H) for c in comps]
                plan = exchange_ops()
                rec_plan = make_rec_plan()
                ops, meta = step_ops()
                run_ops(plan)
                for c in comps:
                    c._exit_init()
                for i in readers:
                    if comps[i]._get(t0) is not arrays[i]:
                        raise CosimError("_get must return the same array on every call of a run "
                                         "(component protocol)", component=comps[i].name, time=t0)
                run_ops(plan)
                sample(0)
                rows = 1
                show = bar.enabled
                for k in range(n_macro):
                    t = t0 + k * H
                    t1 = t0 + (k + 1) * H
                    clock.value = t
                    clock1.value = t1
                    try:  # the macro step's operations, inlined (this loop is the master's per-step cost)
                        for fn, slow in ops:
                            st = fn()
                            if st:
                                slow(st)
                    except StopRequest as req:
                        if finish_step(ops, meta, req, t1):
                            run_ops(exchange_ops({index[r.component] for r in stops}))
                            if (k + 1) % m_rec == 0:
                                sample(rows)
                                rows += 1
                        t = min(r.time for r in stops)
                        break
                    for fn, slow in plan:  # the exchange at t1, inlined
                        st = fn()
                        if st:
                            slow(st)
                    if (k + 1) % m_rec == 0:
                        out = data[rows]  # sample(rows), inlined
                        for arr, src, dst in rec_plan:
                            out[dst] = arr[src]
                        rows += 1
                    if show:
                        bar.update(k + 1, t1)
            except CosimError as exc:
                if exc.time is None:
                    exc.time = t
                    exc.args = (exc._format(),)
                error = exc
                failed = exc.component
        finally:
            bar.close()
            teardown_error = None
            for c in comps:
                try:
                    c._teardown(failed=c.name == failed)
                except Exception as exc:  # noqa: BLE001 -- keep freeing the others
                    if teardown_error is None:
                        teardown_error = CosimError(f"teardown failed: {exc}", component=c.name)
        message = "; ".join(str(r) for r in stops)
        if error is None and teardown_error is not None:
            error = teardown_error
        rec = self._recording(times[:rows], data[:rows], rec_specs, offsets, error, message, stops)
        if error is not None:
            if on_error == "raise":
                error.recording = rec
                raise error
        return rec

    @staticmethod
    def _recording(times, data, rec_specs, offsets, error, message="", stops=()) -> Recording:
        signals, units = {}, {}
        for k, (name, _refs, is_vec, typ, unit) in enumerate(rec_specs):
            block = data[:, offsets[k]:offsets[k + 1]]
            if typ == "Integer":
                block = np.rint(block).astype(np.int64)
            elif typ == "Boolean":
                block = block != 0
            else:
                block = block.copy()
            signals[name] = block if is_vec else block[:, 0]
            units[name] = unit
        return Recording(time=times.copy(), signals=signals, units=units, success=error is None,
                         message=message if error is None else str(error), error=error, stops=tuple(stops))
