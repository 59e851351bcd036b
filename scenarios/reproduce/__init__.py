"""Old path of :mod:`scenarios.studies.reproduce`, kept for one release: import from there.

Its names are re-exported here; each old submodule path (``scenarios.reproduce.satmd``, ...) is the new
module itself (the same object in ``sys.modules``), so imports and monkeypatching reach the real module.
"""

from ..studies.reproduce import *  # noqa: F403
from ..studies.reproduce import __all__  # noqa: F401
from . import table  # noqa: F401  (the alias, as the old package had)
