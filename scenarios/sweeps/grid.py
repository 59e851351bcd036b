"""Old path of :mod:`scenarios.studies.sweeps.grid`, kept for one release: this name is that module."""

import sys

from ..studies.sweeps import grid as _module

sys.modules[__name__] = _module
