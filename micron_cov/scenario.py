"""Scenario files: the :class:`Scenario` object and its loader.

A scenario (SCENARIO.md) is read once, validated completely, and turned into
a frozen :class:`Scenario` whose every number is SI. Nothing downstream sees
units or YAML.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

__all__ = ["Constants", "AttitudeEvent", "Scenario", "load_scenario", "scenario_from_dict"]


@dataclass(frozen=True)
class Constants:
    """Physical constants (MODEL.md §1), each overridable by a scenario.

    Parameters
    ----------
    earth_radius : float [m]
        R.
    gravity : float [m/s²]
        g (magnitude of gravity at the site).
    earth_rate : float [rad/s]
        Ω.
    """

    earth_radius: float = 6378137.0
    gravity: float = 9.80665
    earth_rate: float = 7.292115e-5

    @property
    def schuler_frequency(self):
        """ω_s = sqrt(g/R) [rad/s]."""
        return float(np.sqrt(self.gravity / self.earth_radius))


@dataclass(frozen=True)
class AttitudeEvent:
    """A discrete change of the case attitude.

    Parameters
    ----------
    time : float [s]
        When the case rotates (0 < time < duration).
    C_ML : ndarray, shape (3, 3)
        The new case-to-level DCM (orthonormal).
    """

    time: float
    C_ML: np.ndarray


@dataclass(frozen=True)
class Scenario:
    """A validated scenario, all in SI.

    Parameters
    ----------
    name : str
        Free text.
    model : str
        ``"micron45"`` or ``"exact"``.
    latitude : float [rad]
        Site latitude.
    constants : Constants
        R, g, Ω.
    C_ML : ndarray, shape (3, 3)
        Case-to-level DCM at t0 (orthonormal).
    gamma1, gamma2 : ndarray, shape (3,)
        Unit RSA vectors in L at t0.
    duration : float [s]
        Length of the run.
    step : float [s]
        Output step (and the propagation step of micron45).
    tau_vertical : float [s]
        Vertical-channel time constant τ (Appendix A).
    zeta : float [-]
        Vertical-channel damping ratio ξ.
    errors : mapping of str to ndarray
        1σ of every block of :data:`micron_cov.sources.BLOCKS`, keyed by block key
        (``"mesg1.bias_drift"`` …), SI, zeros where the scenario gives none.
    correlation_times : mapping of str to ndarray [s]
        ``"random_drift"`` and ``"accelerometer.random"``: three correlation times each.
    mass_unbalance_coefficient : float [rad·s/m]
        P_g, deterministic (deg/hr per g in the file).
    events : tuple of AttitudeEvent
        Sorted by time, each inside the run.
    output_units : mapping of str to str
        Display units of ``psi``, ``dv``, ``dr``.
    notes : tuple of str
        What the loader did that the user should know (orthonormalised C_ML …).
    document : dict
        The parsed document (after instrument files are merged), for sweeps.
    source : str or None
        Path of the file it came from.
    """

    name: str
    model: str
    latitude: float
    constants: Constants
    C_ML: np.ndarray
    gamma1: np.ndarray
    gamma2: np.ndarray
    duration: float
    step: float
    tau_vertical: float
    zeta: float
    errors: Mapping[str, np.ndarray]
    correlation_times: Mapping[str, np.ndarray]
    mass_unbalance_coefficient: float = 0.0
    events: tuple = ()
    output_units: Mapping[str, str] = field(default_factory=lambda: {"psi": "arcsec", "dv": "kts", "dr": "nm"})
    notes: tuple = ()
    document: dict = field(default_factory=dict)
    source: str | None = None

    @property
    def n_steps(self):
        """Number of output steps (the last one may be shorter if the step does not divide the duration)."""
        return int(np.ceil(self.duration / self.step - 1e-9))

    def output_times(self):
        """Output times [s], t0 = 0 included, the duration included."""
        times = np.arange(self.n_steps + 1, dtype=float) * self.step
        times[-1] = self.duration
        return times


def load_scenario(path):
    """Read, validate and convert a scenario file.

    Parameters
    ----------
    path : str or path-like
        YAML file written to SCENARIO.md.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        With the key path and what was expected, for any malformed input.
    """
    raise NotImplementedError


def scenario_from_dict(document, base_dir=None, source=None):
    """Validate and convert an already parsed scenario document.

    Parameters
    ----------
    document : dict
        The YAML document as Python objects.
    base_dir : path-like, optional
        Directory that relative ``instruments`` paths are resolved against.
    source : str, optional
        Label of where the document came from.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        With the key path and what was expected.
    """
    raise NotImplementedError
