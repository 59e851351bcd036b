"""Old path of :mod:`scenarios.studies.reproduce.table`, kept for one release: this name is that module."""

import sys

from ..studies.reproduce import table as _module

sys.modules[__name__] = _module
