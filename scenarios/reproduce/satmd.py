"""Old path of :mod:`scenarios.studies.reproduce.satmd`, kept for one release: this name is that module."""

import sys

from ..studies.reproduce import satmd as _module

sys.modules[__name__] = _module
