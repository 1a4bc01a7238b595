"""The vibro-pendulous motion of the MICRON vibration studies (AFAL-TR-75-66 §2.3, docs/mcsp.md).

The system is mounted on the end of a pendulum whose pivot is fixed to a base motion (the
laboratory at rest, or any :class:`~micron_cov.trajectory.Motion`). Geometry, in the base's
body frame B0 (the base motion's B):

* the arm is the vector ``a = LMA e_arm`` from the pivot to the case at β = 0; the pivot is
  fixed in B0 at ``−a`` from the base point, so at β = 0 the case sits on the base motion;
* the arm swings about the unit pivot axis ``n`` (⟂ e_arm) by ``β(t) = β_max sin(ω_p t)``;
  the case turns with it: ``C_B^L = C_B0^L R_n(β)`` (B the case's body frame);
* the case's offset from the base point is ``d = (R_n(β) − I) a`` in B0, with the exact
  derivatives ``ḋ = β̇ n × R a`` and ``d̈ = β̈ n × R a + β̇² n × (n × R a)``.

The acceleration normal to the arm is ``LMA β̈``, so its maximum is
``a_n,max = LMA ω_p² β_max`` (Eq. 2.3-1); the study takes ``β_max = k/ω_p²`` with
``k = 1 s⁻²`` (Eq. 2.3-2), so that ``a_n,max = LMA k``.

The case's position, velocity and acceleration are formed in the earth frame E, then taken
to the NED frame L at the case's own position: ``v_L = C_E^L V^E`` and
``dv_L/dt = C_E^L A^E − ρ × v_L``. Attitude and rates follow exactly: ``ω_IB^B =
R_n(β)ᵀ ω_IB0^B0 + β̇ n``; the Euler angles and rates of the :class:`KinematicState` are
taken from ``C_B^L`` and ``ω_LB^B``. Every derivative is a closed form except the base's
angular acceleration in E, a central difference of ω_EB0^B0 (exactly zero for a base at
rest or turning at a constant rate, the laboratory of the study).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .earth import ecef_position, ecef_to_geodetic, ned_to_ecef
from .errors import ScenarioError
from .rotations import skew
from .trajectory import Motion, kinematic_state

__all__ = [
    "VibroPendulous",
    "PENDULUM_K",
    "AXES",
    "max_angle_of",
    "vibrated",
    "scenario_vibration",
    "euler_from_dcm",
    "euler_rates_from_body_rate",
]

#: k of Eq. (2.3-2): β_max = k / ω_p² [1/s²].
PENDULUM_K = 1.0
#: Axis names of the pivot axis and the arm, unit vectors of B0.
AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_BASE_STEP = 1e-4  # [s] central difference of the base's angular rate in E


def max_angle_of(frequency):
    """β_max of Eq. (2.3-2) for a vibration frequency.

    Parameters
    ----------
    frequency : float [Hz]
        Vibration frequency f_p (ω_p = 2π f_p).

    Returns
    -------
    float [rad]
        ``k / ω_p²`` with ``k = 1 s⁻²``.
    """
    return PENDULUM_K / (2.0 * math.pi * float(frequency)) ** 2


def _apply(m, v):
    return np.einsum("...ij,...j->...i", m, v)


def euler_from_dcm(c):
    """3-2-1 Euler angles (φ, θ, ψ) of C_B^L = R_z(ψ) R_y(θ) R_x(φ).

    Parameters
    ----------
    c : ndarray, shape (..., 3, 3)
        C_B^L.

    Returns
    -------
    ndarray, shape (..., 3) [rad]
        (roll φ, pitch θ, heading ψ), |θ| < π/2.
    """
    roll = np.arctan2(c[..., 2, 1], c[..., 2, 2])
    pitch = np.arctan2(-c[..., 2, 0], np.hypot(c[..., 0, 0], c[..., 1, 0]))
    heading = np.arctan2(c[..., 1, 0], c[..., 0, 0])
    return np.stack([roll, pitch, heading], -1)


def euler_rates_from_body_rate(euler, omega_lb):
    """Euler rates (φ̇, θ̇, ψ̇) from ω_LB^B: the inverse of ``trajectory.body_rate_from_euler``.

    Parameters
    ----------
    euler : ndarray, shape (..., 3) [rad]
        (φ, θ, ψ).
    omega_lb : ndarray, shape (..., 3) [rad/s]
        Body rate relative to L, in B.

    Returns
    -------
    ndarray, shape (..., 3) [rad/s]
        ``[p + (q sin φ + r cos φ) tan θ, q cos φ − r sin φ, (q sin φ + r cos φ)/cos θ]``.
    """
    cr, sr = np.cos(euler[..., 0]), np.sin(euler[..., 0])
    cp, tp = np.cos(euler[..., 1]), np.tan(euler[..., 1])
    p, q, r = omega_lb[..., 0], omega_lb[..., 1], omega_lb[..., 2]
    w = q * sr + r * cr
    return np.stack([p + w * tp, q * cr - r * sr, w / cp], -1)


class VibroPendulous(Motion):
    """A base motion plus a pendulum oscillation of the case (module docstring: the geometry).

    Parameters
    ----------
    base : Motion
        Motion of the base frame B0 and of the base point (the case's position at β = 0).
    frequency : float [Hz]
        Vibration frequency f_p, ω_p = 2π f_p.
    moment_arm : float [m]
        LMA, pivot to case.
    max_angle : float, optional [rad]
        β_max; default ``k/ω_p²`` (Eq. 2.3-2).
    axis : str or array_like, shape (3,)
        Pivot axis n in B0 (``x``, ``y``, ``z`` or a vector).
    arm : str or array_like, shape (3,)
        Direction of the arm in B0 at β = 0, perpendicular to ``axis``.
    phase : float, optional [rad]
        Phase of the swing at t = 0: ``β(t) = β_max sin(ω_p t + phase)`` (default 0; π/2 starts
        at the largest angle, at rest).

    Raises
    ------
    ValueError
        For a non-positive frequency, arm or angle, or an arm not perpendicular to the axis.
    """

    def __init__(self, base, frequency, moment_arm, max_angle=None, axis="x", arm="z", phase=0.0):
        super().__init__(base.earth, base.duration)
        self.base = base
        self.frequency, self.moment_arm = float(frequency), float(moment_arm)
        self.max_angle = max_angle_of(frequency) if max_angle is None else float(max_angle)
        for name, value in (
            ("frequency", self.frequency),
            ("moment_arm", self.moment_arm),
            ("max_angle", self.max_angle),
        ):
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"{name}: expected a positive value, got {value!r}")
        self.axis, arm_unit = (self._unit(AXES.get(v, v) if isinstance(v, str) else v) for v in (axis, arm))
        self.phase = float(phase)
        if not math.isfinite(self.phase):
            raise ValueError(f"phase: expected a finite angle, got {phase!r}")
        if abs(self.axis @ arm_unit) > 1e-9:
            raise ValueError("arm: expected a direction perpendicular to the pivot axis")
        self.arm = self.moment_arm * arm_unit
        self.omega = 2.0 * math.pi * self.frequency
        if hasattr(base, "boundaries"):
            self.boundaries = base.boundaries

    @staticmethod
    def _unit(v):
        v = np.asarray(v, float).reshape(3)
        return v / np.linalg.norm(v)

    @property
    def max_normal_acceleration(self):
        """a_n,max = LMA ω_p² β_max (Eq. 2.3-1) [m/s²]."""
        return self.moment_arm * self.omega**2 * self.max_angle

    def angle(self, t):
        """β, β̇, β̈ at times t.

        Parameters
        ----------
        t : array_like [s]
            Times.

        Returns
        -------
        tuple of ndarray [rad, rad/s, rad/s²]
            ``β_max sin(ω_p t + phase)`` and its first two derivatives.
        """
        arg = self.omega * np.asarray(t, float)
        if self.phase:  # the default adds nothing, not even a rounding
            arg = arg + self.phase
        b = self.max_angle
        return b * np.sin(arg), b * self.omega * np.cos(arg), -b * self.omega**2 * np.sin(arg)

    def _rotation(self, beta):
        k = skew(self.axis)
        s, c = np.sin(beta)[:, None, None], (1.0 - np.cos(beta))[:, None, None]
        return np.eye(3) + s * k + c * (k @ k)

    def _base_rate_in_earth(self, t):
        """ω_EB0^B0 of the base at times t."""
        s = self.base.state(t)
        return s.omega_ib_body - _apply(np.swapaxes(s.C_BL, -1, -2), s.earth_rate)

    def _base_angular_acceleration(self, t):
        """d/dt ω_EB0^B0, a central difference (one-sided at the ends of the motion)."""
        lo = np.clip(t - _BASE_STEP, 0.0, self.duration)
        hi = np.clip(t + _BASE_STEP, 0.0, self.duration)
        return (self._base_rate_in_earth(hi) - self._base_rate_in_earth(lo)) / (hi - lo)[:, None]

    def _state(self, t):
        s = self.base.state(t)
        beta, beta_dot, beta_ddot = self.angle(t)
        R = self._rotation(beta)
        Ra = _apply(R, self.arm)
        nRa = np.cross(self.axis, Ra)
        d, d_dot = Ra - self.arm, beta_dot[:, None] * nRa
        d_ddot = beta_ddot[:, None] * nRa + (beta_dot**2)[:, None] * np.cross(self.axis, nRa)
        w = self._base_rate_in_earth(t)
        alpha = self._base_angular_acceleration(t)
        C_LE = ned_to_ecef(s.latitude, s.longitude)
        C_BE = C_LE @ s.C_BL
        P = ecef_position(self.earth, s.latitude, s.longitude, s.altitude) + _apply(C_BE, d)
        V = _apply(C_LE, s.velocity) + _apply(C_BE, d_dot + np.cross(w, d))
        A = _apply(C_LE, s.acceleration + np.cross(s.transport_rate, s.velocity)) + _apply(
            C_BE, d_ddot + 2.0 * np.cross(w, d_dot) + np.cross(alpha, d) + np.cross(w, np.cross(w, d))
        )
        lat, lon, h = np.moveaxis(ecef_to_geodetic(self.earth, P), -1, 0)
        C_EL = np.swapaxes(ned_to_ecef(lat, lon), -1, -2)
        v = _apply(C_EL, V)
        rho = self.earth.transport_rate(lat, h, v)
        a = _apply(C_EL, A) - np.cross(rho, v)
        C_BL = C_EL @ C_BE @ R
        euler = euler_from_dcm(C_BL)
        omega_ib = _apply(np.swapaxes(R, -1, -2), s.omega_ib_body) + beta_dot[:, None] * self.axis
        omega_il = self.earth.earth_rate(lat) + rho
        omega_lb = omega_ib - _apply(np.swapaxes(C_BL, -1, -2), omega_il)
        return kinematic_state(self.earth, t, lat, lon, h, v, a, euler, euler_rates_from_body_rate(euler, omega_lb))


def vibrated(motion, vibration):
    """A motion with the scenario's vibration applied (or the motion itself when none is given).

    Parameters
    ----------
    motion : Motion
        The scenario's motion (the base).
    vibration : mapping or None
        The checked ``simulation.vibration`` block of
        :func:`micron_cov.scenario.loader.vibration_settings`: ``frequency`` [Hz],
        ``moment_arm`` [m], ``max_angle`` [rad], ``axis``, ``arm``, optional ``phase`` [rad].

    Returns
    -------
    Motion
        :class:`VibroPendulous` about ``motion``, or ``motion``.

    Raises
    ------
    ScenarioError
        Naming ``simulation.vibration`` when the geometry cannot be built.
    """
    if not vibration:
        return motion
    try:
        return VibroPendulous(
            motion,
            vibration["frequency"],
            vibration["moment_arm"],
            vibration["max_angle"],
            vibration["axis"],
            vibration["arm"],
            vibration.get("phase", 0.0),
        )
    except ValueError as exc:
        raise ScenarioError("simulation.vibration", str(exc)) from None


def scenario_vibration(scenario):
    """The checked ``simulation.vibration`` block of a scenario, or None when it has none.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario (its typed ``simulation`` block).

    Returns
    -------
    dict or None
        ``frequency`` [Hz], ``moment_arm`` [m], ``max_angle`` [rad], ``axis``, ``arm``, ``phase``
        [rad] (:class:`micron_cov.scenario.spec.VibrationSpec` as a mapping).
    """
    spec = scenario.simulation.vibration
    return None if spec is None else dataclasses.asdict(spec)
