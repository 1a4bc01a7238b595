"""Measurements of the navigation errors: what each kind observes (docs/aided.md).

A measurement is the navigator's indicated value minus an external reference's,

    z = (indicated) − (reference) = H x + v,      v ~ N(0, R),  R = diag(σ²)

with x the error state of a model (docs/model.md: ψ, δv, δr in L, NED; δ = indicated − true)
and v the reference's own error. The rows of H, per kind:

``position``  (axes N, E, D, or N, E for a horizontal fix)
    z = r̂ − r_ref = δr: one row per axis, +1 on ``dr_N``, ``dr_E``, ``dr_D``.
``velocity`` and ``zero_velocity``  (axes N, E, D, or N, E)
    z = v̂ − v_ref = δv: +1 on ``dv_N``, ``dv_E``, ``dv_D``. A zero-velocity update is a
    velocity reference of exactly zero while the vehicle is at rest (the laboratory).
``altitude``  (axis D)
    The navigator indicates ĥ = h − δr_D (δr_D is positive down, docs/model.md §1, §2);
    the altimeter reads h + δh_R (its bias δh_R is positive up, the ``alt_bias`` state).
    So z = ĥ − h_alt = −δr_D − δh_R: −1 on ``dr_D`` and −1 on ``alt_bias`` (when the
    model carries that state; a model without it has a perfect-bias altimeter).
``heading``  (axis heading)
    The azimuth of a horizontal line fixed in the vehicle (clockwise from north, seen from
    above: positive about down). The navigator's attitude is Ĉ_B^N̂ = C_L^N̂ (I − [ψ×]) C_B^L
    (docs/model.md §1: ψ is the rotation from the computer frame to the platform frame),
    and N̂, north at the indicated position, is turned from L about down by
    δθ_D = −tan φ δr_E / R (meridians converge towards the pole). A small rotation
    I − [φ×] turns a horizontal line's azimuth by −φ_D, so
    z = ĥ − h_ref = −ψ_D − δθ_D = −ψ_D + (tan φ / R) δr_E: −1 on ``psi_D`` and
    tan φ / R on ``dr_E`` (φ the latitude, R the radius of the parallel's curvature,
    both given to :func:`observation_matrix`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError

__all__ = ["MEASUREMENT_TYPES", "MEASUREMENT_AXES", "MEASUREMENT_KINDS", "MeasurementSpec",
           "observation_matrix", "measurement_noise", "DEFAULT_RADIUS"]

#: The kinds of measurement a scenario may give.
MEASUREMENT_TYPES = ("position", "velocity", "zero_velocity", "altitude", "heading")

#: The axes each kind may measure: the first entry is its default.
MEASUREMENT_AXES = {
    "position": (("N", "E", "D"), ("N", "E")),
    "velocity": (("N", "E", "D"), ("N", "E")),
    "zero_velocity": (("N", "E", "D"), ("N", "E")),
    "altitude": (("D",),),
    "heading": (("heading",),),
}

#: Quantity kind of each measurement's σ (micron_cov.units.KINDS).
MEASUREMENT_KINDS = {"position": "length", "velocity": "velocity", "zero_velocity": "velocity",
                     "altitude": "length", "heading": "angle"}

#: Radius used for the heading row's meridian convergence when none is given [m] (docs/model.md §1).
DEFAULT_RADIUS = 6378137.0

_PREFIX = {"position": "dr", "velocity": "dv", "zero_velocity": "dv"}


@dataclass(frozen=True)
class MeasurementSpec:
    """One kind of measurement and the times it is made.

    Parameters
    ----------
    type : str
        One of :data:`MEASUREMENT_TYPES`.
    axes : tuple of str
        Measured axes: ``("N", "E", "D")``, ``("N", "E")`` (horizontal), ``("D",)``
        (altitude) or ``("heading",)``.
    sigma : ndarray, shape (len(axes),) [SI: m, m/s or rad]
        1σ of the reference's white error, one per axis, each > 0.
    times : ndarray [s]
        Update times, sorted, strictly increasing, inside the run.
    key : str
        Scenario key path (``measurements[0]``), for messages.
    """

    type: str
    axes: tuple
    sigma: np.ndarray
    times: np.ndarray
    key: str = "measurements"

    @property
    def size(self):
        """Number of measured axes m."""
        return len(self.axes)


def _column(names, state, spec):
    try:
        return names.index(state)
    except ValueError:
        raise ScenarioError(spec.key, f"a {spec.type} measurement needs the state '{state}', which the model "
                                      f"lacks (it has {len(names)} states: {', '.join(names[:9])}, …)") from None


def observation_matrix(spec, state_names, latitude=0.0, radius=DEFAULT_RADIUS):
    """H of a measurement for a model whose states are ``state_names``.

    Parameters
    ----------
    spec : MeasurementSpec
        The measurement (its type and axes).
    state_names : sequence of str
        The model's state names in order (:mod:`micron_cov.states`: ``psi_N`` … ``dr_D``,
        ``alt_bias`` …).
    latitude : float [rad]
        Latitude φ of the vehicle at the update (heading only: the meridian-convergence term).
    radius : float [m]
        Radius of curvature of the parallel, R_E + h (heading only).

    Returns
    -------
    ndarray, shape (m, n)
        One row per axis, the signs of the module docstring.

    Raises
    ------
    ScenarioError
        Naming ``spec.key`` when the model lacks a state the measurement needs.
    """
    names = list(state_names)
    H = np.zeros((spec.size, len(names)))
    if spec.type in _PREFIX:
        for row, axis in enumerate(spec.axes):
            H[row, _column(names, f"{_PREFIX[spec.type]}_{axis}", spec)] = 1.0
    elif spec.type == "altitude":
        H[0, _column(names, "dr_D", spec)] = -1.0
        if "alt_bias" in names:
            H[0, names.index("alt_bias")] = -1.0
    elif spec.type == "heading":
        H[0, _column(names, "psi_D", spec)] = -1.0
        H[0, _column(names, "dr_E", spec)] = math.tan(latitude) / radius
    else:
        raise ScenarioError(f"{spec.key}.type", f"expected one of {', '.join(MEASUREMENT_TYPES)}, got {spec.type!r}")
    return H


def measurement_noise(spec):
    """R = diag(σ²) of a measurement.

    Parameters
    ----------
    spec : MeasurementSpec
        The measurement.

    Returns
    -------
    ndarray, shape (m, m) [SI², m², (m/s)² or rad²]
        Diagonal.
    """
    return np.diag(np.asarray(spec.sigma, dtype=float) ** 2)
