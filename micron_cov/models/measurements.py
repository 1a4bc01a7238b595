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

Every kind is one :class:`MeasurementKind` record in :data:`MEASUREMENT_REGISTRY`: its axes, the
terms of its rows of H, the quantity kind of its σ and its display units, its columns in
``updates.csv`` and the checks the scenario loader makes. Every layer reads the record (the
loader's ``measurements`` walk, the analyses' H and R, ``updates.csv`` and ``micron-cov check``),
so a new kind is one more record here (docs/architecture.md, "a new measurement kind").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError

__all__ = [
    "MeasurementKind",
    "Term",
    "MEASUREMENT_REGISTRY",
    "measurement_kind",
    "MeasurementSpec",
    "observation_matrix",
    "measurement_noise",
    "DEFAULT_RADIUS",
]

#: Radius used for the heading row's meridian convergence when none is given [m] (docs/model.md §1).
DEFAULT_RADIUS = 6378137.0

#: SI unit of each quantity kind of :data:`micron_cov.units.KINDS`.
_SI_UNITS = {
    "angle": "rad",
    "rate": "rad/s",
    "velocity": "m/s",
    "length": "m",
    "acceleration": "m/s^2",
    "time": "s",
    "frequency": "Hz",
    "dimensionless": "-",
    "rate_per_g": "rad s/m",
}


@dataclass(frozen=True)
class Term:
    """One entry of every row of a measurement kind's H.

    Parameters
    ----------
    state : str
        The state it falls on; ``{axis}`` is replaced by the row's axis (``dr_{axis}``).
    coefficient : float or callable
        Its value, or ``coefficient(latitude [rad], radius [m])`` for a row that moves with
        the vehicle's position (the heading's meridian convergence).
    optional : bool
        True if a model without the state leaves the term out (the altimeter bias); otherwise
        such a model is refused.
    """

    state: str
    coefficient: object = 1.0
    optional: bool = False

    def value(self, latitude, radius):
        """The coefficient at a position.

        Parameters
        ----------
        latitude : float [rad]
            Latitude φ of the vehicle.
        radius : float [m]
            Radius of curvature of the parallel, R_E + h.

        Returns
        -------
        float
            :attr:`coefficient`, evaluated if it is a function.
        """
        return self.coefficient(latitude, radius) if callable(self.coefficient) else self.coefficient


@dataclass(frozen=True)
class MeasurementKind:
    """Everything the tool knows of one kind of measurement, read by every layer.

    Parameters
    ----------
    name : str
        The scenario's ``type`` word.
    axes : tuple of str
        The axes it measures by default (``axes: all``).
    terms : tuple of Term
        The terms of each row of H (one row per measured axis).
    quantity : str
        Quantity kind of its σ (:data:`micron_cov.units.KINDS`), as the scenario gives it.
    unit : str
        Display unit of its σ in ``micron-cov check``.
    display : str
        ``output.units`` key of the display unit of its innovation σ in ``updates.csv``.
    horizontal : tuple of str
        The axes with ``axes: horizontal``; empty for a kind that measures one set of axes
        (giving ``axes`` is then refused).
    column : str
        Name of its ``updates.csv`` column for one axis: ``{name}`` and ``{axis}`` replaced.
    at_rest : bool
        True if its times must find the vehicle at rest (a zero-velocity update).
    altimeter : bool
        True if it reads the altimeter: its presence leaves the vertical channel undamped by
        default (docs/aided.md, "The altimeter").
    """

    name: str
    axes: tuple
    terms: tuple
    quantity: str
    unit: str
    display: str
    horizontal: tuple = ()
    column: str = "{name}_{axis}"
    at_rest: bool = False
    altimeter: bool = False

    @property
    def axis_options(self):
        """The axes it may measure, the default first: ``(axes,)`` or ``(axes, horizontal)``."""
        return (self.axes, self.horizontal) if self.horizontal else (self.axes,)

    @property
    def si_unit(self):
        """The SI unit of its σ inside the tool (``m``, ``m/s``, ``rad`` …), from :attr:`quantity`."""
        return _SI_UNITS[self.quantity]

    @property
    def moves_with_vehicle(self):
        """True if its H depends on the vehicle's position (formed per update on a moving vehicle)."""
        return any(callable(term.coefficient) for term in self.terms)

    def column_name(self, axis):
        """The ``updates.csv`` column of one axis, without its unit.

        Parameters
        ----------
        axis : str
            One of its axes.

        Returns
        -------
        str
            :attr:`column` with the name and axis filled in (``position_N``, ``heading``).
        """
        return self.column.format(name=self.name, axis=axis)

    def rows(self, spec, state_names, latitude=0.0, radius=DEFAULT_RADIUS):
        """H of a measurement of this kind (:func:`observation_matrix`).

        Parameters
        ----------
        spec : MeasurementSpec
            The measurement (its axes and key).
        state_names : sequence of str
            The model's state names in order.
        latitude : float [rad]
            Latitude of the vehicle at the update.
        radius : float [m]
            Radius of curvature of the parallel, R_E + h.

        Returns
        -------
        ndarray, shape (m, n)
            One row per axis.

        Raises
        ------
        ScenarioError
            Naming ``spec.key`` when the model lacks a state a required term needs.
        """
        names = list(state_names)
        H = np.zeros((spec.size, len(names)))
        for row, axis in enumerate(spec.axes):
            for term in self.terms:
                state = term.state.format(axis=axis)
                if term.optional and state not in names:
                    continue
                col = _column(names, state, spec)
                value = term.value(latitude, radius)
                H[row, col] = H[row, col] + value if H[row, col] else value
        return H


def _convergence(latitude, radius):
    return math.tan(latitude) / radius


_THREE, _TWO = ("N", "E", "D"), ("N", "E")

#: name → kind, in the order ``expected one of …`` lists them. One record per kind.
MEASUREMENT_REGISTRY = {
    k.name: k
    for k in (
        MeasurementKind("position", _THREE, (Term("dr_{axis}"),), "length", "m", "dr", horizontal=_TWO),
        MeasurementKind("velocity", _THREE, (Term("dv_{axis}"),), "velocity", "m/s", "dv", horizontal=_TWO),
        MeasurementKind(
            "zero_velocity", _THREE, (Term("dv_{axis}"),), "velocity", "m/s", "dv", horizontal=_TWO, at_rest=True
        ),
        MeasurementKind(
            "altitude",
            ("D",),
            (Term("dr_D", -1.0), Term("alt_bias", -1.0, optional=True)),
            "length",
            "m",
            "dr",
            column="{name}",
            altimeter=True,
        ),
        MeasurementKind(
            "heading",
            ("heading",),
            (Term("psi_D", -1.0), Term("dr_E", _convergence)),
            "angle",
            "arcsec",
            "psi",
            column="{name}",
        ),
    )
}


def measurement_kind(name, key="measurements"):
    """The registered kind of a measurement.

    Parameters
    ----------
    name : str
        Its ``type``.
    key : str
        Scenario key path of the measurement, for the message.

    Returns
    -------
    MeasurementKind
        The record in :data:`MEASUREMENT_REGISTRY`.

    Raises
    ------
    ScenarioError
        At ``key.type`` when no kind of that name is registered.
    """
    try:
        return MEASUREMENT_REGISTRY[name]
    except (KeyError, TypeError):
        raise ScenarioError(f"{key}.type", f"expected one of {', '.join(MEASUREMENT_REGISTRY)}, got {name!r}") from None


@dataclass(frozen=True)
class MeasurementSpec:
    """One kind of measurement and the times it is made.

    Parameters
    ----------
    type : str
        The name of a kind in :data:`MEASUREMENT_REGISTRY`.
    axes : tuple of str
        Measured axes: ``("N", "E", "D")``, ``("N", "E")`` (horizontal), ``("D",)``
        (altitude) or ``("heading",)``.
    sigma : ndarray, shape (len(axes),) [SI: m, m/s or rad]
        1σ of the reference's white error, one per axis, each > 0.
    times : ndarray [s]
        Update times, sorted, strictly increasing, inside the run.
    key : str
        Scenario key path (``measurements[0]``), for messages.
    times_key : str
        The key its times came from (``measurements[0].at`` or ``.every``), for messages about
        them; empty: ``key + ".every"``.
    """

    type: str
    axes: tuple
    sigma: np.ndarray
    times: np.ndarray
    key: str = "measurements"
    times_key: str = ""

    @property
    def size(self):
        """Number of measured axes m."""
        return len(self.axes)

    @property
    def kind(self):
        """Its :class:`MeasurementKind` (raises :class:`ScenarioError` for an unknown type)."""
        return measurement_kind(self.type, self.key)


def _column(names, state, spec):
    try:
        return names.index(state)
    except ValueError:
        raise ScenarioError(
            spec.key,
            f"a {spec.type} measurement needs the state '{state}', which the model "
            f"lacks (it has {len(names)} states: {', '.join(names[:9])}, …)",
        ) from None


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
        One row per axis, the terms of its kind (the signs of the module docstring).

    Raises
    ------
    ScenarioError
        Naming ``spec.key`` when the model lacks a state the measurement needs, or
        ``spec.key.type`` when its type is not registered.
    """
    return spec.kind.rows(spec, state_names, latitude, radius)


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
