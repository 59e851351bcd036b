"""Old path of :mod:`scenarios.studies.sweeps`, kept for one release: import from there.

Its names are re-exported here; each old submodule path (``scenarios.sweeps.engine``, ...) is the new
module itself (the same object in ``sys.modules``), so imports and monkeypatching reach the real module.
"""

from ..studies.sweeps import *  # noqa: F403
from ..studies.sweeps import __all__  # noqa: F401
from . import cases, engine, figures, grid, stats, store  # noqa: F401  (the aliases, as the old package had)
