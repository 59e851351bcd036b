"""A playback component shared by the controller tests."""

import numpy as np

from fmu import Port, PythonComponent

H = 0.01  # s


class Playback(PythonComponent):
    """Outputs ``values[k, j]`` at t_k = k ``dt`` on the port ``ports[j]`` (the last row after the table's end)."""

    def __init__(self, name, ports, values, dt=H):
        self.values = np.asarray(values, dtype=float)
        self.names = ports
        self.dt = dt
        super().__init__(name, outputs=tuple(Port(p) for p in ports))

    def _write(self, k):
        k = min(k, len(self.values) - 1)
        for j, p in enumerate(self.names):
            self.y[p] = self.values[k, j]

    def initialize(self, t):
        self._write(0)

    def do_step(self, t, h):
        self._write(int(round((t + h) / self.dt)))
