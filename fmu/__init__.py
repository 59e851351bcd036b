"""fmu: FMI co-simulation: FMU export of a plant, FMU import through fmpy, Python components, master.

Public API
----------
- :class:`Master` -- fixed-step Jacobi / Gauss-Seidel multi-rate master; :class:`Connection`;
  :func:`split_signal` (``"component.variable"`` into its parts); :class:`SignalEnds` (the parts of a
  connection's ``src`` and ``dst``, a mixin).
- :class:`FMUComponent` (FMI 2.0 / 3.0 Co-Simulation FMUs via fmpy), :class:`PythonComponent`
  with :class:`Port`; the base :class:`Component`; :class:`StopRequest` (a component or an FMU asks to
  end the run: FMI 2 Discard + Terminated, FMI 3 ``terminateSimulation``; the run ends normally).
- :class:`Recording` -- recorded signals (``time``, ``rec["plant.x"]``, ``to_csv``, ``to_npz``,
  ``to_pandas``).
- :func:`export_plant` -- a :class:`structures.Plant` as an FMI 2.0 / 3.0 Co-Simulation FMU (generated C);
  :func:`export_mr_damper` (the MR damper), :func:`export_table_player` (a table played as outputs),
  :func:`export_sensor_player` (sensors replaying recorded noise with a dead time),
  :func:`export_lq_controller` (a clipped LQ damping law on sampled measurements); the toolkit they share
  (model description, C stubs, C literals, checks) is :mod:`fmu.writer`.
- :func:`build_fmu`, :func:`fmi_headers_dir` -- compile C sources into an FMU with gcc.
- :func:`read_ssp`, :func:`write_ssd`, :func:`write_ssp` -- SSP 1.0 system structure files.
- Errors: :class:`CosimError` (root), :class:`FMUBuildError`, :class:`TopologyError`.
"""

from .build import build_fmu, fmi_headers_dir
from .components import Channel, Component, Port, PythonComponent, StopRequest
from .devices import export_mr_damper
from .errors import CosimError, FMUBuildError, PlantExportError, TopologyError
from .export import export_plant
from .fmu_component import FMUComponent
from .lq_controller import export_lq_controller
from .master import Master
from .recording import Recording
from .sensor_player import export_sensor_player
from .ssp import read_ssp, write_ssd, write_ssp
from .table_player import export_table_player
from .topology import Connection, SignalEnds, split_signal

__all__ = [
    "export_mr_damper",
    "export_table_player", "export_sensor_player", "export_lq_controller",
    "Master", "Connection", "SignalEnds", "split_signal", "Component", "FMUComponent", "PythonComponent", "Port", "Channel",
    "StopRequest", "Recording", "build_fmu", "fmi_headers_dir", "read_ssp", "write_ssd", "write_ssp",
    "CosimError", "FMUBuildError", "PlantExportError", "TopologyError", "export_plant",
]
