"""The ``micron-cov`` command line: a thin click layer over the Python API.

Each command lives in its own module here and only parses options, calls the
API and prints. Errors the user can cause (:class:`~micron_cov.errors.MicronCovError`)
become one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

from .group import main

__all__ = ["main"]

from . import align as _align  # noqa: F401
from . import allan as _allan  # noqa: F401
from . import budget as _budget  # noqa: F401
from . import check as _check  # noqa: F401
from . import compare as _compare  # noqa: F401
from . import evaluate as _evaluate  # noqa: F401
from . import filter as _filter  # noqa: F401
from . import identify as _identify  # noqa: F401
from . import montecarlo as _montecarlo  # noqa: F401
from . import predict as _predict  # noqa: F401
from . import propagate as _propagate  # noqa: F401  (registers the command)
from . import simulate as _simulate  # noqa: F401
from . import sources as _sources  # noqa: F401
from . import states as _states  # noqa: F401
from . import sweep as _sweep  # noqa: F401
