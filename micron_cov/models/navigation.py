"""The navigation-error block of F, written once (docs/model.md §2, §7).

Every model shares the nine navigation errors ψ, δv, δr (L frame, NED) and
their dynamics::

    ψ̇  = −ω_IL × ψ + ε                         ω_IL = ω + ρ
    δv̇ = −(2ω + ρ) × δv − ψ × f^L + δg + δf
    δṙ = −ρ × δr + δv
    δg  = (g/r) diag(−1, −1, 2) δr

with ω the earth rate in L, ρ the transport rate (zero at rest), f^L the
specific force, g the gravity and r the radius of the point, plus the
altimeter-damped vertical channel of Appendix A::

    δṙ_D += −k1 (δr_D + δh_R),   δv̇_D += −k2 (δr_D + δh_R)
    k1 = 2/τ,   k2 = 2ω_s² + 1/(τξ)²,   ω_s² = g/r

or, with ``vertical_channel: {damping: none}`` (the default of a scenario that reads the
altimeter as an ``altitude`` measurement instead, docs/aided.md), k1 = k2 = 0: the pure
inertial vertical channel δr̈_D = 2(g/r) δr_D, unstable with the time constant
τ_s = √(r/(2g)) ≈ 570 s (:func:`loop_gains_of`, :func:`unstable_time_constant`).

What changes along a run (the point, its motion, the specific force) enters
through one :class:`NavigationInputs`; a model asks for the inputs at a time
and builds its block from them, so a moving vehicle changes the inputs, not
the models. At rest ρ = 0 and f^L = [0, 0, −g] (:meth:`NavigationInputs.at_rest`).
The models add their own error-source columns (ε, δf, δh_R's source) to this block.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..earth import sphere
from ..frames import earth_rate_vector
from ..rotations import skew
from ..states import N_NAV, POS, PSI, VEL

__all__ = [
    "NavigationInputs",
    "vertical_gains",
    "loop_gains_of",
    "unstable_time_constant",
    "VERTICAL_DAMPING",
    "inertial_block",
    "vertical_loop",
    "navigation_block",
    "markov_rates",
    "markov_decay",
    "transport_rate",
    "gravity_gradient",
    "gravity_gradients",
]

#: The settings of ``vertical_channel.damping``: the altimeter loop of Appendix A, or none.
VERTICAL_DAMPING = ("altimeter", "none")

#: Row of δv_D and of δr_D in the nine navigation errors.
VEL_D, POS_D = VEL.start + 2, POS.start + 2


def _triad(x):
    v = np.array(x, dtype=float).reshape(3)
    v.setflags(write=False)
    return v


@dataclass(frozen=True, eq=False)
class NavigationInputs:
    """What the navigation block depends on, at one time.

    Parameters
    ----------
    latitude : float [rad]
        Latitude of the point (fixes the earth rate in L).
    radius : float [m]
        Distance r from the earth's centre (R + h); in the gravity gradient ``g/r``.
    gravity : float [m/s²]
        Gravity g at the point (its size; down in L).
    earth_rate : float [rad/s]
        Ω, the earth's rotation rate.
    specific_force : array_like, shape (3,) [m/s²]
        f^L, the specific force in L (``[0, 0, −g]`` at rest).
    tau_vertical : float [s]
        Vertical-channel time constant τ (Appendix A).
    zeta : float [-]
        Vertical-channel damping ratio ξ.
    transport_rate : array_like, shape (3,) [rad/s]
        ρ = ω_EL in L (zero at rest).
    gravity_gradient : array_like, shape (3, 3) [1/s²], optional
        δg^L = G δr. Default (None) the sphere's ``(g/r) diag(−1, −1, 2)``; on an
        ellipsoid :func:`gravity_gradient` (docs/model.md §7).
    loop_gains : tuple of float, optional
        (k1 [1/s], k2 [1/s²]) of the vertical loop held fixed (the computer's constants);
        default (None) from this point's ω_s² = g/r.
    """

    latitude: float
    radius: float
    gravity: float
    earth_rate: float
    specific_force: np.ndarray
    tau_vertical: float = 100.0
    zeta: float = 0.7
    transport_rate: np.ndarray = field(default_factory=lambda: _triad((0.0, 0.0, 0.0)))
    gravity_gradient: np.ndarray | None = None
    loop_gains: tuple | None = None

    def __post_init__(self):
        for name in ("latitude", "radius", "gravity", "earth_rate", "tau_vertical", "zeta"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "specific_force", _triad(self.specific_force))
        object.__setattr__(self, "transport_rate", _triad(self.transport_rate))
        if self.gravity_gradient is not None:
            g = np.array(self.gravity_gradient, dtype=float).reshape(3, 3)
            g.setflags(write=False)
            object.__setattr__(self, "gravity_gradient", g)
        if self.loop_gains is not None:
            object.__setattr__(self, "loop_gains", tuple(float(k) for k in self.loop_gains))

    @classmethod
    def at_rest(cls, latitude, radius, gravity, earth_rate, tau_vertical=100.0, zeta=0.7):
        """A point at rest on the earth: ρ = 0, f^L = [0, 0, −g].

        Parameters
        ----------
        latitude : float [rad]
            Site latitude.
        radius : float [m]
            Site radius r.
        gravity : float [m/s²]
            Gravity g at the site.
        earth_rate : float [rad/s]
            Ω.
        tau_vertical : float [s]
            Vertical-channel time constant τ.
        zeta : float [-]
            Vertical-channel damping ratio ξ.

        Returns
        -------
        NavigationInputs
            The stationary laboratory's inputs.
        """
        return cls(latitude, radius, gravity, earth_rate, (0.0, 0.0, -float(gravity)), tau_vertical, zeta)

    @classmethod
    def from_scenario(cls, scenario):
        """The laboratory site of a scenario, at rest.

        Parameters
        ----------
        scenario : Scenario
            Supplies ``latitude`` [rad], ``constants`` (``earth_radius`` [m],
            ``gravity`` [m/s²], ``earth_rate`` [rad/s]), ``tau_vertical`` [s]
            and ``zeta`` [-].

        Returns
        -------
        NavigationInputs
            :meth:`at_rest` at the scenario's site; with ``vertical_damping == "none"`` its
            loop gains held at zero (the undamped channel, :func:`loop_gains_of`).
        """
        c = scenario.constants
        site = cls.at_rest(
            scenario.latitude, c.earth_radius, c.gravity, c.earth_rate, scenario.tau_vertical, scenario.zeta
        )
        if scenario.vertical_damping == "none":
            return replace(site, loop_gains=(0.0, 0.0))
        return site

    @classmethod
    def on_motion(cls, state, earth, tau_vertical=100.0, zeta=0.7, loop_gains=None):
        """The inputs at one point of a true motion (docs/model.md §7).

        Parameters
        ----------
        state : KinematicState
            The motion at one time (:meth:`micron_cov.trajectory.Motion.state`): latitude,
            altitude, f^L, ρ.
        earth : EarthModel
            The earth the motion is on (radii, gravity, rate).
        tau_vertical : float [s]
            Vertical-channel time constant τ.
        zeta : float [-]
            Vertical-channel damping ratio ξ.
        loop_gains : tuple of float, optional
            (k1 [1/s], k2 [1/s²]) held fixed; default from this point's g/r.

        Returns
        -------
        NavigationInputs
            With r = √(R_N R_E) + h, g = g(φ, h) and the earth model's gravity gradient.
        """
        lat, h = float(state.latitude), float(state.altitude)
        r_n, r_e = (float(x) for x in earth.radii(lat))
        g = float(earth.gravity(lat, h))
        return cls(
            lat,
            np.sqrt(r_n * r_e) + h,
            g,
            earth.rate,
            state.specific_force,
            tau_vertical,
            zeta,
            state.transport_rate,
            gravity_gradient(earth, lat, h),
            loop_gains,
        )

    @property
    def earth_rate_vector(self):
        """ω, the earth rate in L [rad/s]: ``Ω [cos φ, 0, −sin φ]``."""
        return earth_rate_vector(self.latitude, self.earth_rate)

    @property
    def schuler_frequency(self):
        """ω_s = sqrt(g/r) [rad/s]."""
        return float(np.sqrt(self.gravity / self.radius))

    @property
    def gains(self):
        """(k1 [1/s], k2 [1/s²]) of the vertical channel: :attr:`loop_gains`, else :func:`vertical_gains` at g/r."""
        if self.loop_gains is not None:
            return self.loop_gains
        return vertical_gains(self.tau_vertical, self.zeta, np.sqrt(self.gravity / self.radius))


def vertical_gains(tau, zeta, schuler_frequency):
    """Altimeter-damping gains of Appendix A.

    Parameters
    ----------
    tau : float [s]
        Time constant τ.
    zeta : float [-]
        Damping ratio ξ.
    schuler_frequency : float [rad/s]
        ω_s.

    Returns
    -------
    k1 : float [1/s]
        ``2/τ`` (A-1).
    k2 : float [1/s²]
        ``2ω_s² + 1/(τξ)²`` (A-2).
    """
    return 2.0 / tau, 2.0 * schuler_frequency**2 + 1.0 / (tau * zeta) ** 2


def loop_gains_of(scenario, schuler_frequency):
    """The vertical-channel gains a scenario's navigator uses.

    Parameters
    ----------
    scenario : Scenario
        Supplies ``tau_vertical`` [s], ``zeta`` [-] and ``vertical_damping``
        (:data:`VERTICAL_DAMPING`; ``"altimeter"`` when the attribute is absent).
    schuler_frequency : float [rad/s]
        ω_s at which the computer's constants are set.

    Returns
    -------
    tuple of float
        (k1 [1/s], k2 [1/s²]): :func:`vertical_gains` with altimeter damping, (0, 0) for
        ``damping: none`` (the pure inertial vertical channel; the altimeter, if any, is
        read by ``altitude`` measurement updates instead).
    """
    if scenario.vertical_damping == "none":
        return 0.0, 0.0
    return vertical_gains(scenario.tau_vertical, scenario.zeta, schuler_frequency)


def unstable_time_constant(radius, gravity):
    """Time constant of the undamped vertical channel.

    With k1 = k2 = 0, δr̈_D = 2(g/r) δr_D, so δr_D(t) = δr_D(0) cosh(t/τ_s) +
    δv_D(0) τ_s sinh(t/τ_s).

    Parameters
    ----------
    radius : float [m]
        r = R + h.
    gravity : float [m/s²]
        g.

    Returns
    -------
    float [s]
        τ_s = √(r/(2g)) (570.3 s on the report's sphere).
    """
    return float(np.sqrt(radius / (2.0 * gravity)))


def inertial_block(inputs):
    """The free-inertial 9×9 block of F on ψ, δv, δr (no vertical loop).

    Parameters
    ----------
    inputs : NavigationInputs
        Earth rate, transport rate, specific force, gravity and radius.

    Returns
    -------
    ndarray, shape (9, 9) [SI]
        ``ψ̇ = −(ω + ρ)×ψ``, ``δv̇ = −(2ω + ρ)×δv − ψ×f + (g/r) diag(−1, −1, 2) δr``,
        ``δṙ = −ρ×δr + δv``; δg = :attr:`NavigationInputs.gravity_gradient` δr when given.
    """
    w, rho, f_L = inputs.earth_rate_vector, inputs.transport_rate, inputs.specific_force
    f = np.zeros((N_NAV, N_NAV))
    f[PSI, PSI] = -skew(w + rho)
    f[VEL, VEL] = -skew(2.0 * w + rho)
    f[VEL, PSI] = skew(f_L)  # −ψ × f = f × ψ
    if inputs.gravity_gradient is None:
        f[VEL, POS] = (inputs.gravity / inputs.radius) * np.diag([-1.0, -1.0, 2.0])
    else:
        f[VEL, POS] = inputs.gravity_gradient
    f[POS, VEL] = np.eye(3)
    f[POS, POS] = -skew(rho)
    return f


def vertical_loop(k1, k2):
    """The altimeter loop of Appendix A on the navigation errors.

    Parameters
    ----------
    k1 : float [1/s]
        Position gain.
    k2 : float [1/s²]
        Velocity gain.

    Returns
    -------
    feedback : ndarray, shape (9, 9) [SI]
        Added to F on the navigation errors: −k1 on (δr_D, δr_D), −k2 on (δv_D, δr_D).
    altimeter : ndarray, shape (9,) [SI]
        F's column of the altimeter bias δh_R on the navigation rows: −k2 on δv_D, −k1 on δr_D.
    """
    feedback, altimeter = np.zeros((N_NAV, N_NAV)), np.zeros(N_NAV)
    feedback[VEL_D, POS_D] = -k2
    feedback[POS_D, POS_D] = -k1
    altimeter[VEL_D] = -k2
    altimeter[POS_D] = -k1
    return feedback, altimeter


def navigation_block(inputs):
    """F on the navigation errors, with the altimeter-damped vertical channel.

    Parameters
    ----------
    inputs : NavigationInputs
        The point, its motion, the specific force and the vertical-channel τ, ξ.

    Returns
    -------
    nav : ndarray, shape (9, 9) [SI]
        :func:`inertial_block` plus the loop's feedback.
    altimeter : ndarray, shape (9,) [SI]
        The column of the altimeter bias δh_R on the navigation rows.
    """
    feedback, altimeter = vertical_loop(*inputs.gains)
    return inertial_block(inputs) + feedback, altimeter


def markov_rates(correlation_times):
    """Decay rates β = 1/τ of the six Markov sources.

    Parameters
    ----------
    correlation_times : mapping of str to array_like [s]
        ``"random_drift"`` (N, E, D) and ``"accelerometer.random"`` (x, y, z), three
        each (``inf`` for an absent process).

    Returns
    -------
    ndarray, shape (6,) [1/s]
        Random drift N, E, D, then random accelerometer x, y, z.
    """
    return np.concatenate(
        [
            1.0 / np.asarray(correlation_times["random_drift"], float),
            1.0 / np.asarray(correlation_times["accelerometer.random"], float),
        ]
    )


def markov_decay(rates):
    """F's block of first-order Markov states, ``ẋ = −β x``.

    Parameters
    ----------
    rates : array_like, shape (k,) [1/s]
        β of each state.

    Returns
    -------
    ndarray, shape (k, k) [1/s]
        ``−diag(β)``.
    """
    return -np.diag(np.asarray(rates, float))


def transport_rate(velocity, latitude, radius):
    """Transport rate ρ = ω_EL of the north-slaved NED frame over a sphere.

    Parameters
    ----------
    velocity : array_like, shape (3,) [m/s]
        Velocity relative to the earth in L (N, E, D).
    latitude : float [rad]
        Latitude of the point.
    radius : float [m]
        r = R + h.

    Returns
    -------
    ndarray, shape (3,) [rad/s]
        ``[v_E/r, −v_N/r, −v_E tan φ / r]`` (docs/model.md §7).
    """
    return sphere(radius=radius).transport_rate(latitude, 0.0, np.asarray(velocity, float))


def gravity_gradient(earth, latitude, height):
    """δg^L = G δr of an earth model's plumb-bob gravity (docs/model.md §7).

    Horizontal rows ``−g/(R_N+h)``, ``−g/(R_E+h)`` (the tilt of the plumb line over a
    displacement; −g/r on the sphere); the down row is the normal-gravity gradient
    ``δg_D = (∂g/∂φ)/(R_N+h) δr_N − (∂g/∂h) δr_D``, which on the sphere is ``2(g/r) δr_D``
    exactly. On an ellipsoid the derivatives are central differences of
    ``earth.gravity`` (quadratic in h, so exact there; 1e-5 rad in latitude, ~1e-10 relative).

    Parameters
    ----------
    earth : EarthModel
        Radii and gravity.
    latitude : float [rad]
        Geodetic latitude.
    height : float [m]
        Height above the surface.

    Returns
    -------
    ndarray, shape (3, 3) [1/s²]
        G, with rows N, E, D and columns δr_N, δr_E, δr_D [m].
    """
    lat, h = float(latitude), float(height)
    r_n, r_e = (float(x) for x in earth.radii(lat))
    g = float(earth.gravity(lat, h))
    out = np.diag([-g / (r_n + h), -g / (r_e + h), 0.0])
    if earth.flattening == 0.0:
        out[2, 2] = 2.0 * g / (r_n + h)
        return out
    dl, dh = 1e-5, 1.0
    by_lat = float(earth.gravity(lat + dl, h) - earth.gravity(lat - dl, h)) / (2.0 * dl)
    by_h = float(earth.gravity(lat, h + dh) - earth.gravity(lat, h - dh)) / (2.0 * dh)
    out[2, 0] = by_lat / (r_n + h)
    out[2, 2] = -by_h
    return out


def gravity_gradients(earth, latitude, height):
    """:func:`gravity_gradient` at many points at once.

    Parameters
    ----------
    earth : EarthModel
        Radii and gravity.
    latitude : ndarray, shape (k,) [rad]
        Geodetic latitudes.
    height : ndarray, shape (k,) [m]
        Heights.

    Returns
    -------
    ndarray, shape (k, 3, 3) [1/s²]
        G at each point.
    """
    lat, h = np.asarray(latitude, float), np.asarray(height, float)
    r_n, r_e = earth.radii(lat)
    g = earth.gravity(lat, h)
    out = np.zeros(lat.shape + (3, 3))
    out[..., 0, 0] = -g / (r_n + h)
    out[..., 1, 1] = -g / (r_e + h)
    if earth.flattening == 0.0:
        out[..., 2, 2] = 2.0 * g / (r_n + h)
        return out
    dl, dh = 1e-5, 1.0
    out[..., 2, 0] = (earth.gravity(lat + dl, h) - earth.gravity(lat - dl, h)) / (2.0 * dl) / (r_n + h)
    out[..., 2, 2] = -(earth.gravity(lat, h + dh) - earth.gravity(lat, h - dh)) / (2.0 * dh)
    return out
