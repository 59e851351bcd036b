"""Old path of :mod:`scenarios.studies.sweeps.cases`, kept for one release: this name is that module."""

import sys

from ..studies.sweeps import cases as _module

sys.modules[__name__] = _module
