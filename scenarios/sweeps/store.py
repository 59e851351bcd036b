"""Old path of :mod:`scenarios.studies.sweeps.store`, kept for one release: this name is that module."""

import sys

from ..studies.sweeps import store as _module

sys.modules[__name__] = _module
