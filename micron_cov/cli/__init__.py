"""The ``micron-cov`` command line: a thin click layer over the Python API.

Each command lives in its own module here and only parses options, calls the
API and prints. Errors the user can cause (:class:`~micron_cov.errors.MicronCovError`)
become one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import os

import click

# The matrices here are small (45 × 45): a multi-threaded BLAS only adds
# synchronisation cost, and on a loaded machine it can be many times slower.
# Users who want threads set these variables themselves.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from .. import __version__
from .common import MicronGroup

__all__ = ["main"]


@click.group(name="micron-cov", cls=MicronGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="micron-cov")
def main():
    """Covariance error analysis for strapdown MESG inertial navigators.

    Describe a navigator's instrument errors and a laboratory scenario in a
    YAML file; get the RMS histories of the attitude (ψ), velocity and position
    errors of the MICRON 45-state model (AFAL-TR-75-66) or of the exact
    linearised model, with plots, error budgets and sweeps.

    \b
    Start with:
      micron-cov propagate scenarios/lab_anaheim.yaml -o out/lab --plot
      micron-cov states
    """


from . import propagate as _propagate  # noqa: E402,F401  (registers the command)
from . import states as _states  # noqa: E402,F401
from . import budget as _budget  # noqa: E402,F401
from . import sweep as _sweep  # noqa: E402,F401
from . import montecarlo as _montecarlo  # noqa: E402,F401
from . import compare as _compare  # noqa: E402,F401
from . import check as _check  # noqa: E402,F401
from . import sources as _sources  # noqa: E402,F401
from . import simulate as _simulate  # noqa: E402,F401
from . import align as _align  # noqa: E402,F401
from . import evaluate as _evaluate  # noqa: E402,F401
from . import predict as _predict  # noqa: E402,F401
from . import filter as _filter  # noqa: E402,F401
from . import identify as _identify  # noqa: E402,F401
