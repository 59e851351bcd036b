"""A dependency-free progress bar on stderr, shown only on a terminal."""

from __future__ import annotations

import sys
import time as _time

__all__ = ["ProgressBar"]


class ProgressBar:
    """Text progress bar ``[#####.....]  50.0 %  t = 300.00 s  (12 s left)``.

    Parameters
    ----------
    total : int
        Number of macro steps.
    stop_time : float
        Final simulation time, s (for the label).
    enabled : bool, default True
        Draw only if also ``stream.isatty()``; otherwise :meth:`update` is a no-op.
    stream : file, optional
        Defaults to ``sys.stderr``.
    min_interval : float, default 0.25
        Seconds between redraws.
    """

    def __init__(self, total: int, stop_time: float, *, enabled: bool = True, stream=None,
                 min_interval: float = 0.25) -> None:
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(enabled and total > 0 and isatty is not None and isatty())
        self.total = total
        self.stop_time = stop_time
        self.min_interval = min_interval
        # check the clock only every `stride` steps to keep the hot loop cheap
        self.stride = max(1, total // 1000)
        self._t0 = _time.monotonic()
        self._last = -1.0

    def update(self, k: int, t: float) -> None:
        """Report that ``k`` of ``total`` macro steps are done, simulation time ``t`` s."""
        if not self.enabled or k % self.stride:
            return
        now = _time.monotonic()
        if now - self._last < self.min_interval and k < self.total:
            return
        self._last = now
        frac = k / self.total
        width = 30
        bar = "#" * int(frac * width) + "." * (width - int(frac * width))
        left = (now - self._t0) * (1 - frac) / frac if frac > 0 else float("nan")
        self.stream.write(f"\r[{bar}] {100 * frac:5.1f} %  t = {t:.2f} / {self.stop_time:.2f} s  ({left:.0f} s left)")
        self.stream.flush()

    def close(self) -> None:
        """Finish the line."""
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
