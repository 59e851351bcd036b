"""Old path of :mod:`scenarios.studies.sweeps.figures`, kept for one release: this name is that module."""

import sys

from ..studies.sweeps import figures as _module

sys.modules[__name__] = _module
