"""Old path of :mod:`scenarios.studies.reproduce.experiments`, kept for one release: this name is that module."""

import sys

from ..studies.reproduce import experiments as _module

sys.modules[__name__] = _module
