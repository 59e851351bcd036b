"""Old path of :mod:`scenarios.studies.reproduce.figures`, kept for one release: this name is that module."""

import sys

from ..studies.reproduce import figures as _module

sys.modules[__name__] = _module
