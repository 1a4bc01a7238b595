"""Typed exceptions for the errors a user can cause.

Every exception a user can trigger with a scenario file or a command-line
argument derives from :class:`MicronCovError`; the CLI turns each into a
one-line message and exit code 2.
"""

from __future__ import annotations


class MicronCovError(Exception):
    """Base class of every error micron-cov reports to its user."""


class ScenarioError(MicronCovError, ValueError):
    """A scenario document is malformed.

    Parameters
    ----------
    path : str
        Dotted key path of the offending entry, e.g. ``errors.mesg1.bias_drift[2]``.
        Empty for whole-file problems (missing file, invalid YAML).
    message : str
        What was expected, and what was found.
    """

    def __init__(self, path: str, message: str):
        self.path = path
        self.message = message
        super().__init__(f"{path}: {message}" if path else message)


class CovarianceError(MicronCovError, ArithmeticError):
    """The propagated covariance stopped being a valid covariance.

    Parameters
    ----------
    time : float [s]
        Time at which the check failed.
    message : str
        What failed (asymmetry, negative eigenvalue, non-finite entries).
    """

    def __init__(self, time: float, message: str):
        self.time = time
        self.message = message
        super().__init__(f"covariance invalid at t = {time:.1f} s: {message}")
