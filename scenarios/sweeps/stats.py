"""Old path of :mod:`scenarios.studies.sweeps.stats`, kept for one release: this name is that module."""

import sys

from ..studies.sweeps import stats as _module

sys.modules[__name__] = _module
