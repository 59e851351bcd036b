"""Long and non-stationary loads as a sequence of stationary segments, generated and played block by block.

A load whose mean wind speed changes in time (a :class:`~scenarios.loads.schedule.Schedule`), or a stationary
load longer than :data:`STREAMED_ABOVE`, is realised as stationary segments of ``segment`` s, each drawn by
the kind's own stationary generator with its parameters at the segment's centre, joined by equal-power
cross-fades over ``join`` s:

    x(t) = cos(theta(t)) x_i(t) + sin(theta(t)) x_{i+1}(t),   theta rising from 0 to pi/2 over the join,

so ``w_1^2 + w_2^2 = 1`` at every instant and, the segments being independent zero-mean processes, the
variance (and the cross-covariance between floors) is kept through the join when both sides have the same
law, and moves between the two laws when they differ. The segments are independent: segment ``i`` is drawn
from its own generator, spawned from the record's generator (:meth:`numpy.random.Generator.spawn`) when the
record is made, so a segment's draw does not depend on which segments were drawn before (or at all): a record
read block by block equals the record materialised at once, bit for bit.

This is the piecewise-stationary (locally stationary) approximation of a non-stationary process: within a
segment the process is stationary with the spectrum of the segment's parameters, which is how Priestley's
evolutionary spectra (J. R. Stat. Soc. B 27 (1965) 204) are read when the spectrum changes slowly compared
with the process's memory; Deodatis (Probab. Eng. Mech. 11 (1996) 149) extends the spectral representation to
evolutionary cross-spectra, one continuous sum with time-dependent amplitudes (both references from memory
of them, not checked here). Overlapping windows with power-complementary (cos / sin) weights are the
cross-fade of signal processing. Here the segments must be long
against the correlation time of the load (for the across-wind lift, ``1 / (pi beta f_s)``, about 10 s at the
defaults) and the join long against it too, so the segments' spectra hold within them; the 600 s / 60 s
defaults are the 10-minute averaging period of wind engineering's mean speeds and a tenth of it.

Layout, in samples (``S = round(segment / dt)``, ``J = round(join / dt)``, ``h = J // 2``): ``m =
max(1, round(n / S))`` segments; the boundaries ``b_i = i S`` (``i = 1 .. m - 1``; the last segment takes
the remainder, between ``S / 2`` and ``3 S / 2``); the join ``i`` covers ``[b_i - h, b_i - h + J)``, where the
weight of segment ``i`` rises as ``sin((pi / 2) (j + 1) / (J + 1))``, ``j = 0 .. J - 1``; segment ``i`` is
drawn over ``[b_i - h, b_{i+1} - h + J)`` (``[0, ...)`` for the first, ``[..., n)`` for the last); its
*nominal* span ``[b_i, b_{i+1})`` has the centre where its parameters are taken.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ScenarioError
from .base import LoadRecord

__all__ = ["STREAMED_ABOVE", "SEGMENT_CHUNK_ELEMENTS", "SegmentLayout", "StreamedLoadRecord", "spawned_seeds"]

#: A stationary record longer than this is generated as segments (s): 30 minutes, i.e. 2.2 MB per floor at
#: 0.01 s; a shorter record is drawn at once as before (the shipped scenarios' 480 s and 900 s records).
STREAMED_ABOVE = 1800.0
#: Elements of the spectral synthesis' temporary FFT buffers of one segment (complex, 16 bytes each: 8 MB),
#: so a segment's generation needs about its own size plus 16 MB (:func:`scenarios.loads.spectral.synthesize`).
SEGMENT_CHUNK_ELEMENTS = 2**19
#: Fewest samples of a segment (the stationary generators' minimum).
_MIN_SEGMENT_STEPS = 10


@dataclass(frozen=True)
class SegmentLayout:
    """Where the segments of a record of ``n_samples`` at ``dt`` lie (module docstring), in samples.

    Attributes
    ----------
    n_samples : int
        Samples of the record, ``t_k = k dt``.
    dt : float
        Time step, s.
    segment_steps : int
        ``S``: nominal samples per segment.
    join_steps : int
        ``J``: samples of each cross-fade, at most ``S / 2 + 1``.
    """

    n_samples: int
    dt: float
    segment_steps: int
    join_steps: int

    @classmethod
    def of(cls, *, n_samples: int, dt: float, segment: float, join: float) -> SegmentLayout:
        """The layout of ``segment`` s segments joined over ``join`` s (``0 <= join <= segment / 2``)."""
        s, j = int(round(segment / dt)), int(round(join / dt))
        if s < _MIN_SEGMENT_STEPS:
            raise ScenarioError(f"load.segment: expected at least {_MIN_SEGMENT_STEPS} time steps at dt = {dt:g} s, "
                                f"received {segment!r} s")
        if not 0.0 <= join <= 0.5 * segment:
            raise ScenarioError(f"load.join: expected a time in [0, segment / 2] = [0, {0.5 * segment:g}] s, "
                                f"received {join!r} s")
        return cls(n_samples=int(n_samples), dt=float(dt), segment_steps=s, join_steps=min(j, s // 2 + 1))

    @property
    def n_segments(self) -> int:
        """``m = max(1, round(n / S))``."""
        return max(1, int(math.floor(self.n_samples / self.segment_steps + 0.5)))

    def _start(self, i: int) -> int:
        """First sample drawn of segment ``i`` (``i = m``: ``n``)."""
        if i <= 0:
            return 0
        if i >= self.n_segments:
            return self.n_samples
        return i * self.segment_steps - self.join_steps // 2

    def drawn(self, i: int) -> tuple[int, int]:
        """``(start, stop)`` samples segment ``i`` is drawn over (its joins included)."""
        stop = self.n_samples if i == self.n_segments - 1 else self._start(i + 1) + self.join_steps
        return self._start(i), stop

    def piece(self, i: int) -> tuple[int, int]:
        """``(start, stop)`` of piece ``i``: the join into segment ``i`` and its stationary part; the pieces
        tile the record."""
        return self._start(i), self._start(i + 1)

    def nominal(self, i: int) -> tuple[int, int]:
        """``(start, stop)`` of the nominal span of segment ``i`` (``[i S, (i + 1) S)``, the last to ``n``)."""
        last = i == self.n_segments - 1
        return i * self.segment_steps, self.n_samples if last else (i + 1) * self.segment_steps

    def nominal_times(self, i: int) -> tuple[float, float]:
        """The nominal span of segment ``i`` in time, s: ``[i S dt, (i + 1) S dt]``, the last to the record's
        end ``(n - 1) dt``."""
        a, b = self.nominal(i)
        return a * self.dt, (b - 1 if i == self.n_segments - 1 else b) * self.dt

    def centre_time(self, i: int) -> float:
        """Centre of segment ``i``'s nominal span in time, s: where its parameters are taken."""
        a, b = self.nominal_times(i)
        return 0.5 * (a + b)

    def piece_of(self, k: int) -> int:
        """The piece holding sample ``k`` (``0 <= k < n``)."""
        i = min(self.n_segments - 1, max(0, (k + self.join_steps // 2) // self.segment_steps))
        return i if k >= self._start(i) else i - 1

    def weights(self) -> tuple[np.ndarray, np.ndarray]:
        """``(cos theta_j, sin theta_j)`` of a join, ``theta_j = (pi / 2) (j + 1) / (J + 1)``, shape (J,):
        the weights of the fading and of the rising segment."""
        theta = 0.5 * math.pi * (np.arange(self.join_steps) + 1.0) / (self.join_steps + 1.0)
        return np.cos(theta), np.sin(theta)

    @property
    def held_rows(self) -> int:
        """Rows a streamed record holds at most: the piece being read (or the segment being drawn, the
        longest one counted twice: the block still referenced while the next is drawn) plus a join's tail."""
        m = self.n_segments  # the first, a middle one (all alike) and the last: O(1) for any length
        longest = max(b - a for a, b in (self.drawn(i) for i in {0, min(1, m - 1), m - 1}))
        return min(self.n_samples, 2 * longest + self.join_steps)

    def segment_table(self) -> list[tuple[float, float, float]]:
        """``(start_s, stop_s, centre_s)`` of every segment's nominal span."""
        return [(*self.nominal_times(i), self.centre_time(i)) for i in range(self.n_segments)]


def spawned_seeds(rng: np.random.Generator, n: int) -> tuple[np.random.Generator, ...]:
    """``n`` independent child generators of ``rng`` (:meth:`numpy.random.Generator.spawn`), one per segment;
    a segment draws from a fresh copy of its child (:func:`_fresh`), so its draw is the same whenever made."""
    return tuple(rng.spawn(n))


def _fresh(child: np.random.Generator) -> np.random.Generator:
    """A new generator in the initial state of the spawned ``child`` (same bit generator and seed sequence)."""
    bit = child.bit_generator
    return np.random.Generator(type(bit)(bit.seed_seq))


class StreamedLoadRecord(LoadRecord):
    """A :class:`~scenarios.loads.base.LoadRecord` of segments computed when read (module docstring).

    :meth:`block` returns samples ``start:stop``, keeping one piece (the join into a segment and the segment's
    stationary part) and the tail of the last segment drawn: a reader going forward piece by piece
    (:meth:`block_span`, as :class:`scenarios.run_master.LoadPlayback` does) draws every segment once and
    holds at most :attr:`SegmentLayout.held_rows` rows. ``force`` / ``ground_acceleration`` materialise the
    whole record on first access (then kept, read-only), for code that needs the whole array. The cache holds
    immutable ``(index, array)`` pairs, so readers in several threads get the same values (at worst a segment
    drawn twice).

    Parameters
    ----------
    kind : str
        The load kind's name.
    layout : SegmentLayout
    draw : callable
        ``draw(i, rng)`` -> segment ``i`` over :meth:`SegmentLayout.drawn` samples, shape (stop - start,
        n_columns) (floor forces, N) or (stop - start,) with ``seismic``; ``rng`` a fresh generator of the
        segment's own stream. Must be deterministic given ``rng``.
    children : tuple of numpy.random.Generator
        One spawned generator per segment (:func:`spawned_seeds`).
    n_columns : int
        Floors (1 with ``seismic``).
    seismic : bool
        The record is a ground acceleration (m/s^2), else floor forces.
    mean_force : ndarray or None
        As :class:`LoadRecord`.
    info : dict
        As :class:`LoadRecord`.
    """

    def __init__(self, *, kind: str, layout: SegmentLayout, draw: Callable[[int, np.random.Generator], np.ndarray],
                 children: tuple[np.random.Generator, ...], n_columns: int, seismic: bool = False,
                 mean_force: np.ndarray | None = None, info: dict[str, Any] | None = None):
        if len(children) != layout.n_segments:
            raise ScenarioError(f"children: expected one generator per segment ({layout.n_segments}), received "
                                f"{len(children)}")
        put = object.__setattr__  # the dataclass is frozen
        put(self, "kind", kind)
        put(self, "dt", layout.dt)
        put(self, "mean_force", mean_force)
        put(self, "info", dict(info or {}))
        put(self, "layout", layout)
        put(self, "_draw", draw)
        put(self, "_children", tuple(children))
        put(self, "_n_columns", int(n_columns))
        put(self, "_seismic", bool(seismic))
        put(self, "_piece", None)  # (i, array) of the last piece
        put(self, "_tail", None)  # (i, array): segment i's samples in join i + 1
        put(self, "_whole", None)
        if mean_force is not None:
            mean_force.setflags(write=False)

    # ------------------------------------------------------------------ the LoadRecord interface
    @property
    def streamed(self) -> bool:
        return True

    @property
    def n_steps(self) -> int:
        return self.layout.n_samples

    @property
    def n_columns(self) -> int:
        return self._n_columns

    @property
    def is_seismic(self) -> bool:
        return self._seismic

    @property
    def force(self) -> np.ndarray | None:
        """The whole floor-force record, N, shape (n_steps, n_floors), materialised on first access."""
        return None if self._seismic else self._materialised()

    @property
    def ground_acceleration(self) -> np.ndarray | None:
        """The whole ground acceleration, m/s^2, shape (n_steps,), materialised on first access."""
        return self._materialised() if self._seismic else None

    def block_span(self, k: int) -> tuple[int, int]:
        """The piece holding sample ``k``: ``(start, stop)``, served by :meth:`block` without copying."""
        return self.layout.piece(self.layout.piece_of(int(k)))

    def block(self, start: int, stop: int) -> np.ndarray:
        """Samples ``start:stop`` (``0 <= start <= stop <= n_steps``), read-only: a view of the cached piece when
        inside one, else a new array assembled piece by piece."""
        n = self.layout.n_samples
        if not 0 <= start <= stop <= n:
            raise ScenarioError(f"block: expected 0 <= start <= stop <= {n}, received {start}, {stop}")
        if self._whole is not None:
            return self._whole[start:stop]
        first = self.layout.piece_of(start) if start < n else self.layout.n_segments - 1
        a, b = self.layout.piece(first)
        if stop <= b:
            return self._piece_array(first)[start - a:stop - a]
        out = np.empty((stop - start,) + self._row_shape())
        k, i = start, first
        while k < stop:
            a, b = self.layout.piece(i)
            e = min(b, stop)
            out[k - start:e - start] = self._piece_array(i)[k - a:e - a]
            k, i = e, i + 1
        out.setflags(write=False)
        return out

    def window(self, start: int, stop: int | None = None) -> LoadRecord:
        """The samples ``start:stop`` as an in-memory record of its own (time restarts at 0)."""
        stop = self.n_steps if stop is None else stop
        data = np.array(self.block(start, stop))
        key = "ground_acceleration" if self._seismic else "force"
        return LoadRecord(kind=self.kind, dt=self.dt, mean_force=self.mean_force, info=dict(self.info),
                          **{key: data})

    def __repr__(self) -> str:
        return (f"StreamedLoadRecord(kind={self.kind!r}, dt={self.dt!r}, n_steps={self.n_steps}, "
                f"n_columns={self.n_columns}, segments={self.layout.n_segments})")

    __eq__ = object.__eq__
    __hash__ = object.__hash__

    # ------------------------------------------------------------------ the segments
    def segment(self, i: int) -> np.ndarray:
        """Segment ``i`` as drawn (no join applied), over :meth:`SegmentLayout.drawn` samples."""
        if not 0 <= i < self.layout.n_segments:
            raise ScenarioError(f"segment: expected an index in [0, {self.layout.n_segments}), received {i!r}")
        a, b = self.layout.drawn(i)
        x = np.asarray(self._draw(i, _fresh(self._children[i])), dtype=float)
        if x.shape != (b - a,) + self._row_shape():
            raise ScenarioError(f"segment {i}: expected shape {(b - a,) + self._row_shape()}, received {x.shape}")
        return x

    def _row_shape(self) -> tuple[int, ...]:
        return () if self._seismic else (self._n_columns,)

    def _piece_array(self, i: int) -> np.ndarray:
        if self._piece is not None and self._piece[0] == i:
            return self._piece[1]
        object.__setattr__(self, "_piece", None)  # release the old piece before drawing the next
        lay = self.layout
        a, b = lay.piece(i)
        x = self.segment(i)
        j = lay.join_steps
        if i > 0 and j:
            tail = self._tail[1] if self._tail is not None and self._tail[0] == i - 1 else self._tail_of(i - 1)
            fade, rise = lay.weights()
            shape = (j,) + (1,) * (x.ndim - 1)
            x[:j] = fade.reshape(shape) * tail + rise.reshape(shape) * x[:j]
        keep = np.array(x[b - a:]) if i < lay.n_segments - 1 else None
        object.__setattr__(self, "_tail", None if keep is None else (i, keep))
        piece = x[:b - a]
        piece.setflags(write=False)
        object.__setattr__(self, "_piece", (i, piece))
        return piece

    def _tail_of(self, i: int) -> np.ndarray:
        """Segment ``i``'s samples in join ``i + 1`` (drawn again when not kept)."""
        a, _b = self.layout.drawn(i)
        start = self.layout.piece(i + 1)[0]
        return np.array(self.segment(i)[start - a:])

    def _materialised(self) -> np.ndarray:
        if self._whole is None:
            whole = self.block(0, self.n_steps)
            object.__setattr__(self, "_whole", whole)
            object.__setattr__(self, "_piece", None)
            object.__setattr__(self, "_tail", None)
        return self._whole
