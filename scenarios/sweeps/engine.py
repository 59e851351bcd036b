"""Old path of :mod:`scenarios.studies.sweeps.engine`, kept for one release: this name is that module."""

import sys

from ..studies.sweeps import engine as _module

sys.modules[__name__] = _module
