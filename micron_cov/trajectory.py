"""The true motion of a vehicle: segment trajectories, table motions, kinematics.

Conventions (docs/scenario.md, "A moving vehicle"):

* L is the north-slaved NED frame at the vehicle (x north, y east, z down).
* B is the body frame: x forward, y right, z down. The body attitude is the 3-2-1
  Euler set (heading ψ, pitch θ, roll φ) from L: ``C_B^L = R_z(ψ) R_y(θ) R_x(φ)``.
* A segment trajectory flies along body x with the flight-path angle equal to the
  pitch: ``v_L = V [cos θ cos ψ, cos θ sin ψ, −sin θ]``. In a segment ψ̇ and θ̇ are
  constant; V and φ̇ change only through ``acceleration`` V̇ and ``roll_acceleration``
  φ̈; ``roll_rate`` instead holds φ̇ at its value for the segment (and φ̇ keeps that
  value as the next segment starts). Speed, Euler angles and their rates are closed
  forms in time; position follows ``dlat/dt = v_N/(R_N+h)``,
  ``dlon/dt = v_E/((R_E+h) cos lat)``, ``dh/dt = −v_D``, integrated per segment with
  DOP853 (rtol 1e-12) and kept as dense output.
* True specific force in L: ``f^L = dv_L/dt + (2ω + ρ) × v_L − g^L`` with the
  plumb-bob gravity ``g^L = [0, 0, g(lat, h)]`` of the earth model; ``f^B = C_L^B f^L``.
* True body rate ``ω_IB^B = ω_LB^B + C_L^B ω_IL`` with ``ω_IL = ω + ρ`` and ω_LB^B
  from the Euler rates. Every derivative comes from the closed forms, none from
  numerical differencing.

Every motion (:class:`Trajectory`, :class:`Turntable`, :class:`Scorsby` and the
recorded trajectory of :mod:`micron_cov.scenario.trajectory_file`) answers
:meth:`Motion.state` with a :class:`KinematicState`, vectorised over times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from .earth import sphere
from .errors import ScenarioError, nearest_name
from .units import parse_quantity

__all__ = [
    "TrajectoryError",
    "StartState",
    "Segment",
    "KinematicState",
    "Motion",
    "Trajectory",
    "Turntable",
    "Scorsby",
    "ScorsbyAxis",
    "parse_trajectory",
    "kinematic_state",
    "euler_dcm",
    "body_rate_from_euler",
    "SEGMENT_KEYS",
    "START_KEYS",
    "POSITION_RTOL",
    "MIN_ALTITUDE",
    "left_limits",
]

#: Relative tolerance of the position integration (DOP853).
POSITION_RTOL = 1e-12
_POSITION_ATOL = np.array([1e-15, 1e-15, 1e-9])  # [rad, rad, m]
_POLE_MARGIN = 1e-6  # [rad] of colatitude (6.4 m): closer than this is "at the pole"
#: Lowest altitude of any motion [m]: ten times the deepest ocean; the earth's centre is 6371 km down.
MIN_ALTITUDE = -100e3

#: Keys of a segment and the kind of quantity each is (docs/scenario.md).
SEGMENT_KEYS = {
    "duration": "time",
    "acceleration": "acceleration",
    "heading_rate": "rate",
    "pitch_rate": "rate",
    "roll_acceleration": "angular_acceleration",
    "roll_rate": "rate",
}
#: Keys of the start state and their kinds.
START_KEYS = {
    "latitude": "angle",
    "longitude": "angle",
    "altitude": "length",
    "speed": "velocity",
    "heading": "angle",
    "pitch": "angle",
    "roll": "angle",
}


class TrajectoryError(ScenarioError):
    """A trajectory (segments, table motion or recorded file) cannot be flown.

    Parameters
    ----------
    path : str
        Key path (``trajectory.segments[2].acceleration``) or file, row and column.
    message : str
        What was expected, and what was found.
    """


@dataclass(frozen=True)
class StartState:
    """The vehicle at t = 0 (all SI).

    Parameters
    ----------
    latitude : float [rad]
        Geodetic latitude, |lat| < π/2.
    longitude : float [rad]
        Longitude, east positive.
    altitude : float [m]
        Height above the earth model's surface.
    speed : float [m/s]
        V ≥ 0, along body x.
    heading : float [rad]
        ψ, from north toward east.
    pitch : float [rad]
        θ, nose up positive, |θ| < π/2.
    roll : float [rad]
        φ, right wing down positive.
    """

    latitude: float = 0.0
    longitude: float = 0.0
    altitude: float = 0.0
    speed: float = 0.0
    heading: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0


@dataclass(frozen=True)
class Segment:
    """One segment of a trajectory (all SI; zero where not named).

    Parameters
    ----------
    duration : float [s]
        Length of the segment, > 0.
    acceleration : float [m/s²]
        V̇, constant in the segment.
    heading_rate : float [rad/s]
        ψ̇, constant in the segment.
    pitch_rate : float [rad/s]
        θ̇, constant in the segment.
    roll_acceleration : float [rad/s²]
        φ̈, constant in the segment (φ̇ carries over from the previous segment).
    roll_rate : float or None [rad/s]
        If given, φ̇ is held at this value for the segment (then ``roll_acceleration``
        must be zero).
    """

    duration: float
    acceleration: float = 0.0
    heading_rate: float = 0.0
    pitch_rate: float = 0.0
    roll_acceleration: float = 0.0
    roll_rate: float | None = None


@dataclass(frozen=True)
class KinematicState:
    """The true motion at one or several times (leading axis: time, absent for a scalar time).

    Parameters
    ----------
    time : ndarray [s]
        Times.
    latitude, longitude : ndarray [rad]
        Geodetic position.
    altitude : ndarray [m]
        Height above the earth model's surface.
    velocity : ndarray, shape (..., 3) [m/s]
        v_L (NED).
    acceleration : ndarray, shape (..., 3) [m/s²]
        dv_L/dt (rate of the NED components).
    euler : ndarray, shape (..., 3) [rad]
        (roll φ, pitch θ, heading ψ).
    euler_rates : ndarray, shape (..., 3) [rad/s]
        (φ̇, θ̇, ψ̇).
    C_BL : ndarray, shape (..., 3, 3)
        C_B^L, body to L.
    gravity : ndarray, shape (..., 3) [m/s²]
        Plumb-bob gravity g^L = [0, 0, g].
    specific_force : ndarray, shape (..., 3) [m/s²]
        f^L = dv_L/dt + (2ω + ρ) × v_L − g^L.
    specific_force_body : ndarray, shape (..., 3) [m/s²]
        f^B = C_L^B f^L.
    earth_rate : ndarray, shape (..., 3) [rad/s]
        ω in L.
    transport_rate : ndarray, shape (..., 3) [rad/s]
        ρ = ω_EL in L.
    omega_il : ndarray, shape (..., 3) [rad/s]
        ω_IL = ω + ρ in L.
    omega_ib_body : ndarray, shape (..., 3) [rad/s]
        ω_IB^B, the body rate a perfect gyro triad measures.
    """

    time: np.ndarray
    latitude: np.ndarray
    longitude: np.ndarray
    altitude: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    euler: np.ndarray
    euler_rates: np.ndarray
    C_BL: np.ndarray
    gravity: np.ndarray
    specific_force: np.ndarray
    specific_force_body: np.ndarray
    earth_rate: np.ndarray
    transport_rate: np.ndarray
    omega_il: np.ndarray
    omega_ib_body: np.ndarray

    def at_index(self, i):
        """The state at one of the times.

        Parameters
        ----------
        i : int
            Index into the leading (time) axis.

        Returns
        -------
        KinematicState
            Fields without the time axis.
        """
        return replace(self, **{f.name: getattr(self, f.name)[i] for f in fields(self)})


def euler_dcm(roll, pitch, heading):
    """C_B^L from 3-2-1 Euler angles, vectorised.

    Parameters
    ----------
    roll : array_like [rad]
        φ.
    pitch : array_like [rad]
        θ.
    heading : array_like [rad]
        ψ.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``R_z(ψ) R_y(θ) R_x(φ)``.
    """
    r, p, y = np.broadcast_arrays(*(np.asarray(a, float) for a in (roll, pitch, heading)))
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    c = np.empty(r.shape + (3, 3))
    c[..., 0, 0] = cp * cy
    c[..., 0, 1] = sr * sp * cy - cr * sy
    c[..., 0, 2] = cr * sp * cy + sr * sy
    c[..., 1, 0] = cp * sy
    c[..., 1, 1] = sr * sp * sy + cr * cy
    c[..., 1, 2] = cr * sp * sy - sr * cy
    c[..., 2, 0] = -sp
    c[..., 2, 1] = sr * cp
    c[..., 2, 2] = cr * cp
    return c


def body_rate_from_euler(euler, euler_rates):
    """ω_LB^B, the body rate relative to L, from the 3-2-1 Euler angles and their rates.

    Parameters
    ----------
    euler : array_like, shape (..., 3) [rad]
        (φ, θ, ψ).
    euler_rates : array_like, shape (..., 3) [rad/s]
        (φ̇, θ̇, ψ̇).

    Returns
    -------
    ndarray, shape (..., 3) [rad/s]
        ``[φ̇ − ψ̇ sin θ, θ̇ cos φ + ψ̇ cos θ sin φ, −θ̇ sin φ + ψ̇ cos θ cos φ]``.
    """
    e = np.asarray(euler, float)
    d = np.asarray(euler_rates, float)
    cr, sr, cp, sp = np.cos(e[..., 0]), np.sin(e[..., 0]), np.cos(e[..., 1]), np.sin(e[..., 1])
    return np.stack(
        [d[..., 0] - d[..., 2] * sp, d[..., 1] * cr + d[..., 2] * cp * sr, -d[..., 1] * sr + d[..., 2] * cp * cr],
        axis=-1,
    )


def kinematic_state(earth, time, latitude, longitude, altitude, velocity, acceleration, euler, euler_rates):
    """Complete the true motion from position, velocity, attitude and their rates.

    Parameters
    ----------
    earth : EarthModel
        Earth (radii, gravity, rate).
    time : array_like, shape (n,) [s]
        Times.
    latitude, longitude : array_like, shape (n,) [rad]
        Geodetic position.
    altitude : array_like, shape (n,) [m]
        Height.
    velocity : array_like, shape (n, 3) [m/s]
        v_L.
    acceleration : array_like, shape (n, 3) [m/s²]
        dv_L/dt.
    euler : array_like, shape (n, 3) [rad]
        (φ, θ, ψ).
    euler_rates : array_like, shape (n, 3) [rad/s]
        (φ̇, θ̇, ψ̇).

    Returns
    -------
    KinematicState
        With f^L, f^B, ρ, ω_IL and ω_IB^B computed exactly from the inputs.
    """
    lat = np.asarray(latitude, float)
    h = np.asarray(altitude, float)
    v = np.asarray(velocity, float)
    a = np.asarray(acceleration, float)
    e = np.asarray(euler, float)
    omega = earth.earth_rate(lat)
    rho = earth.transport_rate(lat, h, v)
    g = earth.gravity_vector(lat, h)
    f_l = a + np.cross(2.0 * omega + rho, v) - g
    c = euler_dcm(e[..., 0], e[..., 1], e[..., 2])
    to_body = np.swapaxes(c, -1, -2)
    omega_il = omega + rho
    w_ib = body_rate_from_euler(e, euler_rates) + np.einsum("...ij,...j->...i", to_body, omega_il)
    return KinematicState(
        time=np.asarray(time, float),
        latitude=lat,
        longitude=np.asarray(longitude, float),
        altitude=h,
        velocity=v,
        acceleration=a,
        euler=e,
        euler_rates=np.asarray(euler_rates, float),
        C_BL=c,
        gravity=g,
        specific_force=f_l,
        specific_force_body=np.einsum("...ij,...j->...i", to_body, f_l),
        earth_rate=omega,
        transport_rate=rho,
        omega_il=omega_il,
        omega_ib_body=w_ib,
    )


class Motion:
    """A true motion over ``[0, duration]``: the common interface.

    Subclasses implement :meth:`_state` for a 1-D array of times.

    Parameters
    ----------
    earth : EarthModel
        Earth the motion happens on.
    duration : float [s]
        Length of the motion.
    """

    def __init__(self, earth, duration):
        self.earth = earth
        self.duration = float(duration)

    def state(self, t):
        """The true motion at times t.

        Parameters
        ----------
        t : float or array_like [s]
            Times in ``[0, duration]``.

        Returns
        -------
        KinematicState
            Leading axis over the times; no time axis for a scalar t.

        Raises
        ------
        ValueError
            If a time is outside ``[0, duration]`` or not finite.
        """
        times = np.asarray(t, dtype=float)
        flat = np.atleast_1d(times).ravel()
        slack = 1e-9 * max(1.0, self.duration)
        if not np.all(np.isfinite(flat)) or np.any(flat < -slack) or np.any(flat > self.duration + slack):
            raise ValueError(f"times must lie in [0, {self.duration:g}] s")
        state = self._state(np.clip(flat, 0.0, self.duration))
        return state.at_index(0) if times.ndim == 0 else state

    def _state(self, t):  # pragma: no cover - abstract
        raise NotImplementedError

    def position(self, t):
        """Latitude, longitude and altitude.

        Parameters
        ----------
        t : float or array_like [s]
            Times.

        Returns
        -------
        ndarray, shape (..., 3) [rad, rad, m]
            (lat, lon, h).
        """
        s = self.state(t)
        return np.stack([s.latitude, s.longitude, s.altitude], axis=-1)

    def specific_force(self, t, frame="L"):
        """True specific force.

        Parameters
        ----------
        t : float or array_like [s]
            Times.
        frame : str
            ``L`` for f^L or ``B`` for f^B.

        Returns
        -------
        ndarray, shape (..., 3) [m/s²]
            The specific force in the frame asked for.
        """
        s = self.state(t)
        return s.specific_force if frame == "L" else s.specific_force_body

    def body_rate(self, t):
        """True inertial body rate ω_IB^B.

        Parameters
        ----------
        t : float or array_like [s]
            Times.

        Returns
        -------
        ndarray, shape (..., 3) [rad/s]
            What a perfect gyro triad on body axes reads.
        """
        return self.state(t).omega_ib_body


@dataclass(frozen=True)
class _SegmentStart:
    """Closed-form coefficients of one segment, from its start."""

    t0: float
    speed: float
    acceleration: float
    heading: float
    heading_rate: float
    pitch: float
    pitch_rate: float
    roll: float
    roll_rate: float
    roll_acceleration: float


def _check(value, path, what):
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise TrajectoryError(path, f"expected a finite {what}, got {value!r}")
    return float(value)


def _check_altitude(value, path):
    """Refuse an altitude below :data:`MIN_ALTITUDE` (toward or past the earth's centre)."""
    if value < MIN_ALTITUDE:
        raise TrajectoryError(
            path,
            f"expected an altitude of at least {MIN_ALTITUDE / 1e3:g} km, got {value / 1e3:g} km "
            "(the earth's centre is about 6371 km down)",
        )


class Trajectory(Motion):
    """A trajectory flown segment by segment from a start state (docs/scenario.md).

    Parameters
    ----------
    start : StartState
        The vehicle at t = 0.
    segments : sequence of Segment
        In order; the trajectory lasts as long as they do together.
    earth : EarthModel, optional
        Default the sphere of docs/model.md §1.
    path : str
        Key path used in error messages (default ``trajectory``).

    Raises
    ------
    TrajectoryError
        Naming ``path.start.KEY`` or ``path.segments[i].KEY`` for: non-finite values,
        no segments, a duration ≤ 0, a speed that goes negative, a pitch reaching ±90°,
        ``roll_rate`` together with ``roll_acceleration``, a latitude reaching ±90°.
    """

    def __init__(self, start, segments, earth=None, path="trajectory"):
        earth = earth if earth is not None else sphere()
        self.start = start
        self.segments = tuple(segments)
        self.path = path
        if not self.segments:
            raise TrajectoryError(f"{path}.segments", "expected at least one segment")
        self._check_start()
        self._starts = self._segment_starts()
        super().__init__(earth, self._starts[-1].t0 + self.segments[-1].duration)
        self.boundaries = np.array([s.t0 for s in self._starts] + [self.duration])
        self._solutions = self._integrate_positions()

    def _check_start(self):
        p = f"{self.path}.start"
        s = self.start
        for key in START_KEYS:
            _check(getattr(s, key), f"{p}.{key}", "number")
        if abs(s.latitude) >= math.pi / 2 - _POLE_MARGIN:
            raise TrajectoryError(f"{p}.latitude", "the trajectory may not start at a pole (|latitude| < 90 deg)")
        _check_altitude(s.altitude, f"{p}.altitude")
        if s.speed < 0:
            raise TrajectoryError(f"{p}.speed", f"expected a speed >= 0, got {s.speed:g} m/s")
        if abs(s.pitch) >= math.pi / 2:
            raise TrajectoryError(f"{p}.pitch", "expected |pitch| < 90 deg (the Euler set is singular there)")

    def _segment_starts(self):
        s = self.start
        t, speed, heading, pitch, roll, roll_rate = 0.0, s.speed, s.heading, s.pitch, s.roll, 0.0
        starts = []
        for i, seg in enumerate(self.segments):
            p = f"{self.path}.segments[{i}]"
            for key in ("duration", "acceleration", "heading_rate", "pitch_rate", "roll_acceleration"):
                _check(getattr(seg, key), f"{p}.{key}", "number")
            if seg.duration <= 0:
                raise TrajectoryError(f"{p}.duration", f"expected a duration > 0, got {seg.duration:g} s")
            if seg.roll_rate is not None:
                roll_rate = _check(seg.roll_rate, f"{p}.roll_rate", "number")
                if seg.roll_acceleration != 0:
                    raise TrajectoryError(f"{p}.roll_rate", "give roll_rate or roll_acceleration, not both")
            T = seg.duration
            end_speed = speed + seg.acceleration * T
            if end_speed < 0:
                raise TrajectoryError(
                    f"{p}.acceleration",
                    f"the speed goes negative ({end_speed:g} m/s at the segment's end, t = {t + T:g} s)",
                )
            end_pitch = pitch + seg.pitch_rate * T
            if abs(end_pitch) >= math.pi / 2:
                raise TrajectoryError(
                    f"{p}.pitch_rate",
                    f"the pitch reaches ±90 deg ({math.degrees(end_pitch):g} "
                    "deg at the segment's end); the Euler set is singular there",
                )
            starts.append(
                _SegmentStart(
                    t,
                    speed,
                    seg.acceleration,
                    heading,
                    seg.heading_rate,
                    pitch,
                    seg.pitch_rate,
                    roll,
                    roll_rate,
                    seg.roll_acceleration,
                )
            )
            t += T
            speed, heading, pitch = end_speed, heading + seg.heading_rate * T, end_pitch
            roll += roll_rate * T + 0.5 * seg.roll_acceleration * T * T
            roll_rate += seg.roll_acceleration * T
        return starts

    def _integrate_positions(self):
        """Per segment: DOP853 on (lat − lat_k, lon − lon_k, h), so that rtol applies to the distance flown."""
        from scipy.integrate import solve_ivp

        y = np.array([self.start.latitude, self.start.longitude, self.start.altitude])
        solutions = []
        for i, (k, seg) in enumerate(zip(self._starts, self.segments)):
            if k.speed == 0.0 and k.acceleration == 0.0:
                solutions.append(_RestingSegment(y.copy()))
                continue
            origin = np.array([y[0], y[1], 0.0])

            def rhs(tau, pos, k=k, origin=origin):
                v = _velocity(k, np.array([tau]))[0]
                return self.earth.position_rate(origin[0] + pos[0], pos[2], v)

            def pole(tau, pos, origin=origin):
                return math.pi / 2 - _POLE_MARGIN - abs(origin[0] + pos[0])

            pole.terminal = True

            def floor(tau, pos):
                return pos[2] - MIN_ALTITUDE

            floor.terminal = True

            sol = solve_ivp(
                rhs,
                (0.0, seg.duration),
                y - origin,
                method="DOP853",
                rtol=POSITION_RTOL,
                atol=_POSITION_ATOL,
                dense_output=True,
                events=(pole, floor),
            )
            if sol.status == 1 and len(sol.t_events[1]):
                raise TrajectoryError(
                    f"{self.path}.segments[{i}]",
                    f"the altitude falls below {MIN_ALTITUDE / 1e3:g} "
                    f"km at t = {k.t0 + sol.t_events[1][0]:.6g} s (the earth's centre is about "
                    "6371 km down)",
                )
            if sol.status == 1:
                raise TrajectoryError(
                    f"{self.path}.segments[{i}]",
                    "the latitude reaches ±90 deg (a pole: within "
                    f"{_POLE_MARGIN:g} rad) at t = {k.t0 + sol.t_events[0][0]:.6g} s; the NED "
                    "frame is undefined there",
                )
            if sol.status != 0:  # pragma: no cover - DOP853 on a smooth field
                raise TrajectoryError(f"{self.path}.segments[{i}]", f"position integration failed: {sol.message}")
            solutions.append(_FlyingSegment(sol.sol, origin))
            y = sol.y[:, -1] + origin
        return solutions

    @property
    def integration_steps(self):
        """Number of DOP853 steps taken over all segments (a measure of work).

        Returns
        -------
        int
            Steps (zero for segments at rest).
        """
        return int(sum(s.steps for s in self._solutions))

    def _state(self, t):
        index = np.clip(np.searchsorted(self.boundaries, t, side="right") - 1, 0, len(self.segments) - 1)
        pos = np.empty((t.size, 3))
        speed, accel = np.empty(t.size), np.empty(t.size)
        euler, rates = np.empty((t.size, 3)), np.empty((t.size, 3))
        for i in np.unique(index):
            sel = index == i
            k = self._starts[i]
            tau = t[sel] - k.t0
            sol = self._solutions[i]
            pos[sel] = sol(tau)
            speed[sel] = k.speed + k.acceleration * tau
            accel[sel] = k.acceleration
            euler[sel] = np.stack(
                [
                    k.roll + k.roll_rate * tau + 0.5 * k.roll_acceleration * tau**2,
                    k.pitch + k.pitch_rate * tau,
                    k.heading + k.heading_rate * tau,
                ],
                axis=-1,
            )
            rates[sel] = np.stack(
                [
                    k.roll_rate + k.roll_acceleration * tau,
                    np.full(tau.shape, k.pitch_rate),
                    np.full(tau.shape, k.heading_rate),
                ],
                axis=-1,
            )
        v, a = _flight_velocity(speed, accel, euler[:, 1], rates[:, 1], euler[:, 2], rates[:, 2])
        return kinematic_state(self.earth, t, pos[:, 0], pos[:, 1], pos[:, 2], v, a, euler, rates)


class _RestingSegment:
    """Position of a segment flown at zero speed: constant, exactly."""

    steps = 0

    def __init__(self, position):
        self.position = position

    def __call__(self, tau):
        return np.tile(self.position, (np.size(tau), 1))


class _FlyingSegment:
    """Dense DOP853 output of a segment plus the position it started from."""

    def __init__(self, dense, origin):
        self.dense, self.origin = dense, origin
        self.steps = len(dense.ts) - 1

    def __call__(self, tau):
        return self.dense(tau).T + self.origin


def _flight_velocity(speed, accel, pitch, pitch_rate, heading, heading_rate):
    """v_L = V u(θ, ψ) and its exact time derivative."""
    cp, sp, ch, sh = np.cos(pitch), np.sin(pitch), np.cos(heading), np.sin(heading)
    u = np.stack([cp * ch, cp * sh, -sp], axis=-1)
    du_dpitch = np.stack([-sp * ch, -sp * sh, -cp], axis=-1)
    du_dheading = np.stack([-cp * sh, cp * ch, np.zeros_like(cp)], axis=-1)
    v = speed[:, None] * u
    a = accel[:, None] * u + speed[:, None] * (pitch_rate[:, None] * du_dpitch + heading_rate[:, None] * du_dheading)
    return v, a


def _velocity(k, tau):
    """v_L of a segment at offsets tau from its start."""
    zeros = np.zeros_like(tau)
    v, _ = _flight_velocity(
        k.speed + k.acceleration * tau,
        zeros,
        k.pitch + k.pitch_rate * tau,
        zeros,
        k.heading + k.heading_rate * tau,
        zeros,
    )
    return v


class _FixedSite(Motion):
    """A motion at a fixed site: v_L = 0, f^L = −g^L exactly; the attitude moves."""

    def __init__(self, earth, duration, latitude, longitude, altitude, path):
        earth = earth if earth is not None else sphere()
        _check(duration, f"{path}.duration", "duration")
        if duration <= 0:
            raise TrajectoryError(f"{path}.duration", f"expected a duration > 0, got {duration:g} s")
        for key, value in (("latitude", latitude), ("longitude", longitude), ("altitude", altitude)):
            _check(value, f"{path}.{key}", key)
        if abs(latitude) >= math.pi / 2 - _POLE_MARGIN:
            raise TrajectoryError(f"{path}.latitude", "the site may not be at a pole (|latitude| < 90 deg)")
        _check_altitude(altitude, f"{path}.altitude")
        super().__init__(earth, duration)
        self.site = (float(latitude), float(longitude), float(altitude))
        self.path = path

    def _attitude(self, t):  # pragma: no cover - abstract
        raise NotImplementedError

    def _state(self, t):
        euler, rates = self._attitude(t)
        lat, lon, h = (np.full(t.shape, x) for x in self.site)
        zeros = np.zeros((t.size, 3))
        return kinematic_state(self.earth, t, lat, lon, h, zeros, zeros, euler, rates)


class Turntable(_FixedSite):
    """A rate table turning at a constant rate about the local vertical at a fixed site.

    Parameters
    ----------
    latitude, longitude : float [rad]
        The site.
    heading_rate : float [rad/s]
        ψ̇ (e.g. 12 deg/s), positive clockwise seen from above.
    duration : float [s]
        Length of the run.
    heading : float [rad]
        ψ at t = 0.
    pitch, roll : float [rad]
        Fixed tilt of the table top (|pitch| < π/2).
    altitude : float [m]
        Height of the site.
    earth : EarthModel, optional
        Default the sphere of docs/model.md §1.
    path : str
        Key path used in error messages.
    """

    def __init__(
        self,
        latitude,
        longitude,
        heading_rate,
        duration,
        heading=0.0,
        pitch=0.0,
        roll=0.0,
        altitude=0.0,
        earth=None,
        path="turntable",
    ):
        super().__init__(earth, duration, latitude, longitude, altitude, path)
        for key, value in (("heading_rate", heading_rate), ("heading", heading), ("pitch", pitch), ("roll", roll)):
            _check(value, f"{path}.{key}", key)
        if abs(pitch) >= math.pi / 2:
            raise TrajectoryError(f"{path}.pitch", "expected |pitch| < 90 deg")
        self.heading_rate, self.heading0, self.pitch, self.roll = map(float, (heading_rate, heading, pitch, roll))

    def _attitude(self, t):
        n = t.size
        euler = np.stack([np.full(n, self.roll), np.full(n, self.pitch), self.heading0 + self.heading_rate * t], -1)
        rates = np.stack([np.zeros(n), np.zeros(n), np.full(n, self.heading_rate)], -1)
        return euler, rates


@dataclass(frozen=True)
class ScorsbyAxis:
    """One Euler angle of a Scorsby motion: ``angle(t) = mean + amplitude sin(2π t/period + phase)``.

    Parameters
    ----------
    amplitude : float [rad]
        Peak excursion.
    period : float [s]
        Period, > 0.
    phase : float [rad]
        Phase at t = 0.
    mean : float [rad]
        Centre of the oscillation.
    """

    amplitude: float = 0.0
    period: float = 1.0
    phase: float = 0.0
    mean: float = 0.0


class Scorsby(_FixedSite):
    """Scorsby motion: sinusoidal roll, pitch and heading about a fixed site.

    Parameters
    ----------
    latitude, longitude : float [rad]
        The site.
    roll, pitch, heading : ScorsbyAxis
        The oscillation of each Euler angle (|pitch mean| + |pitch amplitude| < π/2).
    duration : float [s]
        Length of the run.
    altitude : float [m]
        Height of the site.
    earth : EarthModel, optional
        Default the sphere of docs/model.md §1.
    path : str
        Key path used in error messages.
    """

    def __init__(self, latitude, longitude, roll, pitch, heading, duration, altitude=0.0, earth=None, path="scorsby"):
        super().__init__(earth, duration, latitude, longitude, altitude, path)
        self.axes = (roll, pitch, heading)
        for name, axis in zip(("roll", "pitch", "heading"), self.axes):
            for key in ("amplitude", "period", "phase", "mean"):
                _check(getattr(axis, key), f"{path}.{name}.{key}", key)
            if axis.period <= 0:
                raise TrajectoryError(f"{path}.{name}.period", f"expected a period > 0, got {axis.period:g} s")
        if abs(pitch.mean) + abs(pitch.amplitude) >= math.pi / 2:
            raise TrajectoryError(f"{path}.pitch.amplitude", "the pitch reaches ±90 deg (Euler set singular)")

    def _attitude(self, t):
        euler, rates = np.empty((t.size, 3)), np.empty((t.size, 3))
        for j, axis in enumerate(self.axes):
            w = 2.0 * math.pi / axis.period
            arg = w * t + axis.phase
            euler[:, j] = axis.mean + axis.amplitude * np.sin(arg)
            rates[:, j] = axis.amplitude * w * np.cos(arg)
        return euler, rates


def _suggest_key(key, options):
    close = nearest_name(key, options)
    return f" (did you mean '{close}'?)" if close else ""


def parse_trajectory(block, earth=None, path="trajectory"):
    """Build a :class:`Trajectory` from a scenario's ``trajectory`` mapping of quantity strings.

    Parameters
    ----------
    block : mapping
        ``{start: {latitude: "30 deg", ...}, segments: [{duration: "2 s", ...}, ...]}``.
    earth : EarthModel, optional
        Default the sphere of docs/model.md §1.
    path : str
        Key path of the block, used in error messages.

    Returns
    -------
    Trajectory
        The trajectory, all values in SI.

    Raises
    ------
    ScenarioError
        Unknown or missing keys, values with a missing or wrong unit (naming the key),
        and every :class:`TrajectoryError` of :class:`Trajectory`.
    """
    if not isinstance(block, dict):
        raise TrajectoryError(path, "expected a mapping with 'start' and 'segments'")
    for key in block:
        if key not in ("start", "segments"):
            raise TrajectoryError(f"{path}.{key}", f"unknown key{_suggest_key(str(key), ('start', 'segments'))}")
    start = block.get("start", {})
    if not isinstance(start, dict):
        raise TrajectoryError(f"{path}.start", "expected a mapping")
    values = {}
    for key, value in start.items():
        if key not in START_KEYS:
            raise TrajectoryError(f"{path}.start.{key}", f"unknown key{_suggest_key(str(key), START_KEYS)}")
        values[key] = parse_quantity(value, START_KEYS[key], f"{path}.start.{key}")
    segments = block.get("segments")
    if not isinstance(segments, list) or not segments:
        raise TrajectoryError(f"{path}.segments", "expected a non-empty list of segments")
    return Trajectory(
        StartState(**values), [_parse_segment(s, f"{path}.segments[{i}]") for i, s in enumerate(segments)], earth, path
    )


def _parse_segment(seg, path):
    if not isinstance(seg, dict):
        raise TrajectoryError(path, 'expected a mapping such as {duration: "2 s", acceleration: "1 m/s^2"}')
    if "duration" not in seg:
        raise TrajectoryError(f"{path}.duration", "missing: every segment needs a duration")
    values = {}
    for key, value in seg.items():
        if key not in SEGMENT_KEYS:
            raise TrajectoryError(f"{path}.{key}", f"unknown key{_suggest_key(str(key), SEGMENT_KEYS)}")
        if SEGMENT_KEYS[key] == "angular_acceleration":
            values[key] = _angular_acceleration(value, f"{path}.{key}")
        else:
            values[key] = parse_quantity(value, SEGMENT_KEYS[key], f"{path}.{key}")
    return Segment(**values)


def _angular_acceleration(value, path):
    """An angular acceleration such as '2 deg/s^2' [rad/s²] (units has no such kind: parse value × 1 s)."""
    if isinstance(value, str) and "/" in value:
        head, _, tail = value.rpartition("/")
        tail = tail.strip()
        # "x deg/s^2" = ("x deg/s") / s : parse the rate, then divide by the trailing time unit.
        for power in ("^2", "**2", "²"):
            if tail.endswith(power):
                unit = tail[: -len(power)].strip()
                rate = parse_quantity(f"{head}/{unit}", "rate", path)
                return rate / parse_quantity(f"1 {unit}", "time", path)
    raise TrajectoryError(path, f"expected an angular acceleration such as '2 deg/s^2', got {value!r}")


def left_limits(motion, t):
    """The true states at step ends, the left limit where a segment boundary falls on one.

    Rates and accelerations may jump at a segment boundary (``motion.boundaries``);
    ``state(t)`` there gives the next segment's values, but the step that ends there
    belongs to the previous one. Evaluating it 1e-9 s early changes smooth inputs by
    ~1e-9 s times their rate, at those few steps only.

    Parameters
    ----------
    motion : Motion
        The true motion.
    t : array_like [s]
        Step-end times (clipped to the motion's duration).

    Returns
    -------
    KinematicState
        The states (1e-9 s before a boundary that a time falls on).
    """
    t = np.minimum(np.asarray(t, float), motion.duration)
    inner = np.asarray(getattr(motion, "boundaries", ()), float)[1:-1]
    if inner.size:
        on = np.any(np.abs(t[:, None] - inner[None, :]) < 1e-9 * max(1.0, motion.duration), axis=1)
        t = np.where(on, t - 1e-9, t)
    return motion.state(t)
