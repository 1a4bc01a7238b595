"""A nonlinear strapdown navigator along a moving vehicle's trajectory (docs/model.md §7).

The navigator is driven by what ideal sensors on the true motion would measure (the
motion's ``state(t)``: ω_IB^B and f^B), plus injected sensor errors, and integrates on
the rotating earth in the local-level NED frame N at its *computed* position, with the
earth model's radii and gravity. No linearisation anywhere. Its navigation errors
against the true motion are what the linear ψ-angle model of docs/model.md §7 must
reproduce to first order.

Computer (hats: computed; N the NED frame at the computed position)::

    Ĉ̇_B^N = Ĉ_B^N [ω̃_IB^B ×] − [ω̂_IN^N ×] Ĉ_B^N,      ω̂_IN = ω(lat̂) + ρ(lat̂, ĥ, v̂)
    v̂̇^N  = Ĉ_B^N f̃^B − (2ω̂ + ρ̂) × v̂^N + g^N(lat̂, ĥ) + δg_b + [0, 0, k2 e]
    (lat̂, lon̂, ĥ)˙ = (v̂_N/(R_N+ĥ), v̂_E/((R_E+ĥ) cos lat̂), −v̂_D − k1 e)
    e = ĥ − (h + δh_R)

with g^N = [0, 0, g(lat̂, ĥ)] the earth model's plumb-bob gravity (the same field the
true motion flies in), δg_b a gravity bias (computed minus true, N components), h the
true altitude and δh_R the altimeter bias (positive up): the altimeter-damped vertical
channel of Appendix A as at rest (:mod:`micron_cov.validation.mechanization`), gains
``k1 = 2/τ``, ``k2 = 2ω_s² + 1/(τξ)²`` held at the start altitude's ω_s² = g(h0)/(R+h0)
(the computer's constants). Linearised: ``δṙ_D = δv_D − k1(δr_D + δh_R)``,
``δv̇_D = … − k2(δr_D + δh_R)``.

Sensors (mount ``C_MB`` = C_M^B: the case frame M in B)::

    ω̃_IB^B = ω_IB^B − C_M^B ε^M
    f̃^B    = f^B + C_M^B (∇^M + K f^M),   f^M = C_B^M f^B,  K = diag(k_x, k_y, k_z)

ε^M is the platform drift of mechanization.py (for the MESG: the rotors' rotation rate,
case-fixed bias drift); the computer integrates ω − ε, so ψ̇ = … + ε^L.

Method: one fixed step h integrates (φ, v̂, lat̂, lon̂, ĥ) together with the classical
fourth-order Runge-Kutta scheme, the sensor inputs evaluated at t_k, t_k + h/2 and
t_k + h. The attitude over a step is ``Ĉ(t_k + τ) = Ĉ_k expm([φ(τ)×])``, φ(0) = 0,
with φ from the exact rotation-vector (Bortz) equation::

    φ̇ = ω + ½ φ × ω + (1/|φ|²) (1 − (|φ|/2) cot(|φ|/2)) φ × (φ × ω),   ω = ω̃_IB^B − Ĉ^T ω̂_IN

so the step's end is an exact exponential (Ĉ stays orthonormal to round-off) and the
non-commutativity (coning) of the rotation over the step is resolved to the scheme's
fourth order. The order is measured in tests/test_strapdown.py and docs/trajectories.md.

Outputs (errors resolved in the true L at the true position, as the linear model's)::

    expm(−[ψ×]) = C_E^L C_N̂^E Ĉ_B^N C_L^B                  (ψ: computer frame → platform)
    δv^L = C_E^L (C_N̂^E v̂^N − C_L^E v^L)                    (earth-frame velocity difference)
    δr^L = C_E^L (R̂^E − R^E)                                (ECEF position difference)

These are the errors whose exact evolution, linearised, is §7 (it is the linearisation
of the same navigator written in the earth frame E, resolved in L). Note δv is *not*
``v̂^N − v^L``: that differs from the earth-frame difference by δθ × v, first order in
the position error once the vehicle moves.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..earth import ecef_position, ecef_to_geodetic, ned_to_ecef
from ..models.micron45 import vertical_gains
from ..numerics import rk4_step
from ..rotations import cross, expm_skew, rotation_vector
from ..trajectory import left_limits

__all__ = [
    "StrapdownErrors",
    "navigate",
    "ecef_position",
    "ecef_to_geodetic",
    "ned_to_ecef",
    "NAVIGATION_STATES",
    "VELOCITY_ERRORS",
]

#: The nine outputs, in order.
NAVIGATION_STATES = ("psi_N", "psi_E", "psi_D", "dv_N", "dv_E", "dv_D", "dr_N", "dr_E", "dr_D")


def _vec(x=(0.0, 0.0, 0.0)):
    return np.asarray(x, float).reshape(3)


@dataclass(frozen=True)
class StrapdownErrors:
    """One set of injected errors (deterministic values, not σ).

    Parameters
    ----------
    psi0 : array_like, shape (3,) [rad]
        Initial ψ in L: the small rotation from the computer frame to the platform frame
        (``Ĉ ≈ (I − [ψ×]) C``).
    dv0 : array_like, shape (3,) [m/s]
        Initial velocity error δv in L.
    dr0 : array_like, shape (3,) [m]
        Initial position error δr in L (north, east, down distances).
    acc_bias : array_like, shape (3,) [m/s²]
        Accelerometer bias ∇ in the case frame M.
    acc_scale : array_like, shape (3,) [-]
        Accelerometer scale-factor errors (k_x, k_y, k_z) on f^M.
    drift : array_like, shape (3,) [rad/s]
        Constant gyro (platform) drift ε in M.
    alt_bias : float [m]
        Altimeter bias δh_R, positive up.
    gravity_bias : array_like, shape (3,) [m/s²]
        Error of the computed gravity (computed minus true), NED components.
    """

    psi0: np.ndarray = field(default_factory=_vec)
    dv0: np.ndarray = field(default_factory=_vec)
    dr0: np.ndarray = field(default_factory=_vec)
    acc_bias: np.ndarray = field(default_factory=_vec)
    acc_scale: np.ndarray = field(default_factory=_vec)
    drift: np.ndarray = field(default_factory=_vec)
    alt_bias: float = 0.0
    gravity_bias: np.ndarray = field(default_factory=_vec)

    def __post_init__(self):
        for name in ("psi0", "dv0", "dr0", "acc_bias", "acc_scale", "drift", "gravity_bias"):
            object.__setattr__(self, name, _vec(getattr(self, name)))
        object.__setattr__(self, "alt_bias", float(self.alt_bias))

    def scaled(self, k):
        """The same errors scaled (for the second-order check).

        Parameters
        ----------
        k : float [-]
            Factor on every error.

        Returns
        -------
        StrapdownErrors
            Every error times ``k``.
        """
        return StrapdownErrors(
            k * self.psi0,
            k * self.dv0,
            k * self.dr0,
            k * self.acc_bias,
            k * self.acc_scale,
            k * self.drift,
            k * self.alt_bias,
            k * self.gravity_bias,
        )


def _bortz(phi, w):
    """φ̇ of the rotation-vector equation for body rate w (rows)."""
    a2 = np.sum(phi * phi, axis=-1)
    a = np.sqrt(a2)
    small = a < 0.05
    safe = np.where(small, 1.0, a)
    exact = (1.0 - 0.5 * safe / np.tan(0.5 * safe)) / safe**2
    coef = np.where(small, 1.0 / 12.0 + a2 / 720.0 + a2**2 / 30240.0, exact)
    pxw = cross(phi, w)
    return w + 0.5 * pxw + coef[..., None] * cross(phi, pxw)


def _mv(m, v):
    return np.einsum("...ij,...j->...i", m, v)


class _Computer:
    """The navigator's equations for a batch of error sets (leading axis: the batch)."""

    def __init__(self, earth, errors, C_MB, k1, k2):
        self.earth, self.k1, self.k2 = earth, k1, k2
        self.C_MB = np.asarray(C_MB, float)
        self.drift_B = np.array([self.C_MB @ e.drift for e in errors])
        self.bias_M = np.array([e.acc_bias for e in errors])
        self.scale_M = np.array([e.acc_scale for e in errors])
        self.alt_bias = np.array([e.alt_bias for e in errors])
        self.g_bias = np.array([e.gravity_bias for e in errors])

    def sensed(self, w_ib, f_b):
        """Gyro and accelerometer outputs (n, 3) from the true ω_IB^B and f^B (3,)."""
        f_m = self.C_MB.T @ f_b
        acc_err = (self.bias_M + self.scale_M * f_m) @ self.C_MB.T
        return w_ib - self.drift_B, f_b + acc_err

    def derivative(self, C_k, phi, v, pos, w_meas, f_meas, h_true):
        """(φ̇, v̂̇, position rate) of every case; ``phi`` None at the step's start (φ = 0: Ĉ = Ĉ_k, φ̇ = ω)."""
        earth = self.earth
        lat, h = pos[:, 0], pos[:, 2]
        C = C_k if phi is None else C_k @ expm_skew(phi)
        omega = earth.earth_rate(lat)
        rho = earth.transport_rate(lat, h, v)
        w_body = w_meas - _mv(np.swapaxes(C, -1, -2), omega + rho)
        e = h - (h_true + self.alt_bias)
        acc = _mv(C, f_meas) - cross(2.0 * omega + rho, v) + earth.gravity_vector(lat, h) + self.g_bias
        acc[:, 2] += self.k2 * e
        rate = earth.position_rate(lat, h, v)
        rate[:, 2] -= self.k1 * e
        return (w_body if phi is None else _bortz(phi, w_body)), acc, rate


def _initial(earth, truth, errors):
    """Computed attitude, velocity and position at t0 carrying the errors exactly (output definitions)."""
    C_LE = ned_to_ecef(truth.latitude, truth.longitude)
    r_true = ecef_position(earth, truth.latitude, truth.longitude, truth.altitude)
    pos = np.array([ecef_to_geodetic(earth, r_true + C_LE @ e.dr0) for e in errors])
    C_NE = ned_to_ecef(pos[:, 0], pos[:, 1])
    to_n = np.swapaxes(C_NE, -1, -2) @ C_LE  # C_L^N̂
    v = _mv(to_n, np.array([truth.velocity + e.dv0 for e in errors]))
    att = to_n @ np.array([expm_skew(-e.psi0) for e in errors]) @ truth.C_BL
    return att, v, pos


def _errors(earth, truth, att, v, pos):
    """ψ, δv, δr in L of every case (n, 9) against one true state."""
    C_LE = ned_to_ecef(truth.latitude, truth.longitude)
    C_EL = C_LE.T
    C_NE = ned_to_ecef(pos[:, 0], pos[:, 1])
    m = C_EL @ C_NE @ att @ truth.C_BL.T
    out = np.empty((len(v), 9))
    out[:, 0:3] = -rotation_vector(m)
    out[:, 3:6] = _mv(C_EL @ C_NE, v) - truth.velocity
    r_hat = ecef_position(earth, pos[:, 0], pos[:, 1], pos[:, 2])
    r_true = ecef_position(earth, truth.latitude, truth.longitude, truth.altitude)
    out[:, 6:9] = (r_hat - r_true) @ C_LE
    return out


#: Definitions of the velocity error :func:`navigate` can output.
VELOCITY_ERRORS = ("earth", "components")


def navigate(motion, errors, times, step, C_MB=None, tau_vertical=100.0, zeta=0.7, velocity_error="earth"):
    """Navigation errors of the nonlinear strapdown navigator along a motion.

    Parameters
    ----------
    motion : Motion
        The true motion (``Trajectory``, ``Turntable``, ``Scorsby`` or a recorded one); its
        ``earth`` is also the computer's earth model.
    errors : sequence of StrapdownErrors
        Injected errors, one run each (integrated together).
    times : array_like [s]
        Output times, increasing whole multiples of ``step`` within the motion.
    step : float [s]
        RK4 step h (sensor inputs at t_k, t_k + h/2, t_k + h).
    C_MB : array_like, shape (3, 3), optional
        C_M^B, the case frame M in the body frame B; default identity.
    tau_vertical : float [s]
        τ of the altimeter loop (Appendix A).
    zeta : float [-]
        ξ of the altimeter loop.
    velocity_error : str
        ``"earth"`` (default): ``δv = C_E^L (C_N̂^E v̂^N − C_L^E v^L)``, the δv of §7;
        ``"components"``: ``v̂^N − v^L``, which differs by δθ × v (first order once moving)
        and is offered only to show that difference.

    Returns
    -------
    ndarray, shape (len(errors), len(times), 9)
        psi_N psi_E psi_D [rad], dv_N dv_E dv_D [m/s], dr_N dr_E dr_D [m], in the true L
        (module docstring).

    Raises
    ------
    ValueError
        For output times off the step grid, decreasing, or beyond the motion, or an unknown
        ``velocity_error``.
    """
    if velocity_error not in VELOCITY_ERRORS:
        raise ValueError(f"unknown velocity_error {velocity_error!r}; expected one of {', '.join(VELOCITY_ERRORS)}")
    times = np.asarray(times, float)
    idx = np.rint(times / step).astype(int)
    if (
        np.any(np.abs(idx * step - times) > 1e-9 * max(1.0, float(np.max(times))))
        or np.any(np.diff(idx) < 0)
        or np.any(idx < 0)
    ):
        raise ValueError("output times must be increasing whole multiples of the step")
    n_steps = int(idx.max())
    if n_steps * step > motion.duration * (1 + 1e-12):
        raise ValueError(f"output times must lie within the motion's {motion.duration:g} s")
    earth = motion.earth
    errors = list(errors)
    truth = motion.state(np.minimum(0.5 * step * np.arange(2 * n_steps + 1), motion.duration))
    ends = left_limits(motion, step * np.arange(1, n_steps + 1))
    h0 = float(truth.altitude[0])
    r_n, r_e = earth.radii(truth.latitude[0])
    ws = np.sqrt(float(earth.gravity(truth.latitude[0], h0)) / (np.sqrt(r_n * r_e) + h0))
    k1, k2 = vertical_gains(tau_vertical, zeta, ws)
    comp = _Computer(earth, errors, np.eye(3) if C_MB is None else C_MB, k1, k2)
    att, v, pos = _initial(earth, truth.at_index(0), errors)
    want = {}
    for j, k in enumerate(idx):
        want.setdefault(int(k), []).append(j)
    out = np.empty((len(errors), len(times), 9))
    h = float(step)
    for k in range(n_steps + 1):
        for j in want.get(k, ()):
            state = truth.at_index(2 * k)
            out[:, j, :] = _errors(earth, state, att, v, pos)
            if velocity_error == "components":
                out[:, j, 3:6] = v - state.velocity
        if k == n_steps:
            break
        inputs = [
            comp.sensed(s.omega_ib_body[i], s.specific_force_body[i]) + (s.altitude[i],)
            for s, i in ((truth, 2 * k), (truth, 2 * k + 1), (ends, k))
        ]
        phi, v, pos = rk4_step(lambda y, u: comp.derivative(att, *y, *u), (None, v, pos), h, inputs)
        att = att @ expm_skew(phi)
    return out
