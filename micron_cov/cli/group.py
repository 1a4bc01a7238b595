"""The ``micron-cov`` click group that every command module registers itself on."""

from __future__ import annotations

import os

import click

# The matrices here are small (45 × 45): a multi-threaded BLAS only adds
# synchronisation cost, and on a loaded machine it can be many times slower.
# Users who want threads set these variables themselves.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from .. import __version__  # noqa: E402
from .common import MicronGroup  # noqa: E402

__all__ = ["main"]


@click.group(name="micron-cov", cls=MicronGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="micron-cov")
def main():
    """Covariance error analysis for strapdown MESG inertial navigators.

    Describe a navigator's instrument errors and a scenario -- the laboratory
    at rest, a turntable, a Scorsby table or a vehicle flying a trajectory --
    in a YAML file; get the RMS histories of the attitude (ψ), velocity and
    position errors of the MICRON 45-state model (AFAL-TR-75-66) or of the
    exact linearised model, with plots, error budgets, sweeps and Monte Carlo
    checks; aided runs (measurement updates), alignments and suboptimal
    filters; the report's direct simulation (MCSP, simulate); and the test
    data loop of recorded runs (evaluate, predict, identify).

    \b
    Start with:
      micron-cov propagate scenarios/lab_anaheim.yaml -o out/lab --plot
      micron-cov states
    """
