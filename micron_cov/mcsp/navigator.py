"""Slow loop of the MCSP: the MICRON navigation computer (docs/mcsp.md, "Slow loop").

Frame N: free azimuth, local level (z down) at the computed position, not turning about
its vertical in inertial space (ω_IN^N · z = 0); ``C_N^E`` (position matrix) carries the
computed latitude, longitude and wander angle, ĥ the computed height. In N::

    v̇ = C_S^N f^S − (2ω_IE^N + ω_EN^N) × v + g^N + [0, 0, k2 e]
    Ċ_N^E = C_N^E [ω_EN^N ×],   ω_EN^N = C_L^N [ρ_N, ρ_E, 0] − [0, 0, ω_IE,z^N]
    ḣ = −v_z − k1 e,            e = ĥ − (h + δh_R)
    Ṡ_Ni = −(ω_IN^N − ε̂^N) × S_Ni,   ε̂^N = −P_g f̂^N   (drift model: mass-unbalance compensation)

with ``C_S^N = [S_N1; S_N2; S_N1×S_N2]⁻¹`` (the non-orthogonal resolution, Eq. 3.2-6) and
``C_S^N f^S`` integrated as ``C_S^N(t + H/2) Δv^S`` from the fast loop's sum. One SLF step
is the explicit midpoint method (second order): every rate at the start predicts the
midpoint (S, v, C_N^E, ĥ), the midpoint rates take the full step; attitude and position
matrices advance by exact rotations. Then one pass of the redundant-axis control
(Appendix C, Eqs. C-2, C-3) moves S_N2 towards ``S_N1·S_N2 = γc1·γc2`` with the readouts at
the step's end (or, with gain None, onto that fixed point exactly).
"""

from __future__ import annotations

import numpy as np

from ..rotations import cross, rotate, rotation_matrix
from .batch import matmul, matvec, transpose
from .implementation import IDEAL, stored

__all__ = ["SlowLoops", "redundant_axis_solve", "redundant_axis_step"]


def redundant_axis_solve(s1, s2, target):
    """Exact fixed point of the RA control: S_N2 in the S_N1–S_N2 plane, unit, S_N1·S_N2 = target.

    Parameters
    ----------
    s1, s2 : array_like, shape (3,)
        Computer's unit RSA estimates (any frame).
    target : float [-]
        Measured dot product γc1·γc2.

    Returns
    -------
    ndarray, shape (3,)
        The adjusted S_N2, on the same side of S_N1 as the input.
    """
    s1, s2 = np.asarray(s1, float), np.asarray(s2, float)
    w = s2 - (s1 @ s2) * s1
    w /= np.linalg.norm(w)
    return target * s1 + np.sqrt(1.0 - target * target) * w


def redundant_axis_step(s1, s2, target, k_c):
    """One pass of the RA loop of Appendix C (Eqs. C-2, C-3), S_N2 re-normalised.

    Parameters
    ----------
    s1, s2 : array_like, shape (3,)
        Computer's unit RSA estimates.
    target : float [-]
        Measured dot product γc1·γc2.
    k_c : float [-]
        Loop gain constant; ``k = k_c / (1 − (S_N1·S_N2)²)``.

    Returns
    -------
    ndarray, shape (3,)
        ``S_N2 + k/(1+k) (target − S_N1·S_N2) S_N1``, normalised.
    """
    s1, s2 = np.asarray(s1, float), np.asarray(s2, float)
    d = s1 @ s2
    k = k_c / (1.0 - d * d)
    s2 = s2 + (k / (1.0 + k)) * (target - d) * s1
    return s2 / np.linalg.norm(s2)


def _ned_to_ecef_batch(lat, lon):
    """C_L^E of stacked points (T, 3, 3)."""
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    z = np.zeros_like(lat)
    return np.stack(
        [np.stack([-sl * co, -so, -cl * co], -1), np.stack([-sl * so, co, -cl * so], -1), np.stack([cl, z, -sl], -1)],
        -2,
    )


class SlowLoops:
    """The navigation computers of T trials, stepped together (the trial axis first).

    The navigation computer's state and its SLF step, with a leading trial axis and every
    product written element by element (:mod:`micron_cov.mcsp.batch`,
    :mod:`micron_cov.rotations`): a trial's numbers do not depend on how many share the step.

    Parameters
    ----------
    earth : EarthModel
        The computer's earth model.
    gains : tuple of float
        (k1 [1/s], k2 [1/s²]) of the vertical channel.
    mass_unbalance_coefficient : float [rad·s/m]
        P_g of the drift model.
    step : float [s]
        SLF step H.
    redundant_axis_gain : float or None
        k_c of Eq. (C-3); None solves the fixed point each step.
    C_NE : ndarray, shape (T, 3, 3)
        Initial position matrices.
    height : ndarray, shape (T,) [m]
        Initial computed heights.
    velocity : ndarray, shape (T, 3) [m/s]
        Initial computed velocities in N.
    S : ndarray, shape (T, 2, 3)
        Initial spin-axis estimates.
    mechanization : Mechanization
        Integration scheme and word; default the ideal computer.
    """

    def __init__(
        self,
        earth,
        gains,
        mass_unbalance_coefficient,
        step,
        redundant_axis_gain,
        C_NE,
        height,
        velocity,
        S,
        mechanization=IDEAL,
    ):
        self.earth, (self.k1, self.k2) = earth, gains
        self.P_g, self.H, self.k_c = float(mass_unbalance_coefficient), float(step), redundant_axis_gain
        self.C_NE, self.h = np.array(C_NE, float), np.array(height, float)
        self.v, self.S = np.array(velocity, float), np.array(S, float)
        self.mech = mechanization

    @staticmethod
    def position(C_NE):
        """Computed latitudes, longitudes [rad] and C_N^L of stacked position matrices.

        Parameters
        ----------
        C_NE : ndarray, shape (T, 3, 3)
            Position matrices.

        Returns
        -------
        lat, lon : ndarray, shape (T,) [rad]
            Latitudes and longitudes.
        C_NL : ndarray, shape (T, 3, 3)
            N to the NED frame at each point.
        """
        lat = np.arcsin(np.clip(-C_NE[:, 2, 2], -1.0, 1.0))
        lon = np.arctan2(-C_NE[:, 1, 2], -C_NE[:, 0, 2])
        return lat, lon, matmul(transpose(_ned_to_ecef_batch(lat, lon)), C_NE)

    def rates(self, C_NE, h, v):
        """ω_IE^N, ω_EN^N [rad/s] and g^N [m/s²] of every trial.

        Parameters
        ----------
        C_NE : ndarray, shape (T, 3, 3)
            Position matrices.
        h : ndarray, shape (T,) [m]
            Heights.
        v : ndarray, shape (T, 3) [m/s]
            Velocities in N.

        Returns
        -------
        w_ie, w_en, g : ndarray, shape (T, 3)
            Earth rate, free-azimuth transport rate and plumb-bob gravity in N.
        """
        lat = np.arcsin(np.clip(-C_NE[:, 2, 2], -1.0, 1.0))
        lon = np.arctan2(-C_NE[:, 1, 2], -C_NE[:, 0, 2])
        sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
        C_EN = transpose(C_NE)
        w_ie = self.earth.rate * C_NE[:, 2, :]  # C_E^N [0, 0, Ω]
        v_E = matvec(C_NE, v)
        v_n = -sl * co * v_E[:, 0] - sl * so * v_E[:, 1] + cl * v_E[:, 2]
        v_e = -so * v_E[:, 0] + co * v_E[:, 1]
        r_n, r_e = self.earth.radii(lat)
        rho_n, rho_e = v_e / (r_e + h), -v_n / (r_n + h)  # [ρ_N, ρ_E, 0] in L, then to E and N
        rho_E = np.empty(v.shape)
        rho_E[:, 0] = -rho_n * sl * co - rho_e * so
        rho_E[:, 1] = -rho_n * sl * so + rho_e * co
        rho_E[:, 2] = rho_n * cl
        w_en = matvec(C_EN, rho_E)
        w_en[:, 2] = -w_ie[:, 2]
        g = np.zeros(v.shape)
        g[:, 2] = self.earth.gravity(lat, h)
        return w_ie, w_en, g

    @staticmethod
    def resolve(S, dv_S):
        """``C_S^N Δv^S`` of every trial (the non-orthogonal basis).

        Parameters
        ----------
        S : ndarray, shape (T, 2, 3)
            S_N1, S_N2.
        dv_S : ndarray, shape (T, 3) [m/s]
            Projections on γc1, γc2, γc1×γc2.

        Returns
        -------
        ndarray, shape (T, 3) [m/s]
            The increments in N.
        """
        a, b = S[:, 0], S[:, 1]  # rows a, b, c = a × b: the inverse's columns are b × c, c × a, a × b
        c = cross(a, b)
        bc, ca = cross(b, c), cross(c, a)
        det = a[:, 0] * bc[:, 0] + a[:, 1] * bc[:, 1] + a[:, 2] * bc[:, 2]
        return (dv_S[:, 0, None] * bc + dv_S[:, 1, None] * ca + dv_S[:, 2, None] * c) / det[:, None]

    def _acceleration(self, rates, v, e):
        w_ie, w_en, g = rates
        a = g - cross(2.0 * w_ie + w_en, v)
        a[:, 2] += self.k2 * e
        return a

    def _turn_spin_axes(self, rates, f_N, dt):
        w_ie, w_en, _ = rates
        return rotate(-(w_ie + w_en + self.P_g * f_N) * dt, self.S)

    @staticmethod
    def _turn_position(C_NE, theta):
        return matmul(C_NE, rotation_matrix(theta))

    def step(self, dv_S, altimeter, target):
        """One SLF step of every trial.

        Parameters
        ----------
        dv_S : ndarray, shape (T, 3) [m/s]
            The fast loop's S-frame sums over the step.
        altimeter : tuple of ndarray, shape (T,) [m]
            Altimeter readings (true height plus bias) at the step's start and end.
        target : ndarray, shape (T,) [-]
            Readout dot product γc1·γc2 at the step's end.
        """
        H = self.H
        r0 = self.rates(self.C_NE, self.h, self.v)
        e0 = self.h - altimeter[0]
        if not self.mech.midpoint:
            self._euler(r0, e0, dv_S)
            self.redundant_axis(target)
            self.store()
            return
        f0 = self.resolve(self.S, dv_S) / H
        S_mid = self._turn_spin_axes(r0, f0, 0.5 * H)
        dv_f = self.resolve(S_mid, dv_S)
        v_mid = self.v + 0.5 * (dv_f + H * self._acceleration(r0, self.v, e0))
        h_mid = self.h + 0.5 * H * (-self.v[..., 2] - self.k1 * e0)
        C_mid = self._turn_position(self.C_NE, 0.5 * H * r0[1])
        e_mid = h_mid - 0.5 * (altimeter[0] + altimeter[1])
        rm = self.rates(C_mid, h_mid, v_mid)
        self.S = self._turn_spin_axes(rm, dv_f / H, H)
        self.v = self.v + dv_f + H * self._acceleration(rm, v_mid, e_mid)
        self.h = self.h + H * (-v_mid[..., 2] - self.k1 * e_mid)
        self.C_NE = self._turn_position(self.C_NE, H * rm[1])
        self.redundant_axis(target)
        self.store()

    def _euler(self, r0, e0, dv_S):
        # integration: euler — every rate at the step's start takes the full step (first order)
        H = self.H
        dv_f = self.resolve(self.S, dv_S)
        self.S = self._turn_spin_axes(r0, dv_f / H, H)
        self.h = self.h + H * (-self.v[..., 2] - self.k1 * e0)
        self.v = self.v + dv_f + H * self._acceleration(r0, self.v, e0)
        self.C_NE = self._turn_position(self.C_NE, H * r0[1])

    def store(self):
        """Round the stored state to the computer's word (``arithmetic: float32``; else nothing).

        What is stored between steps: the velocity, the position matrix C_N^E, the height and
        the spin-axis estimates S_N1, S_N2; each element to the nearest float32.
        """
        if self.mech.float32:
            self.v, self.C_NE, self.S = stored(self.v, True), stored(self.C_NE, True), stored(self.S, True)
            self.h = stored(self.h, True)

    def redundant_axis(self, target):
        """Redundant-axis control of every trial (Appendix C): S_N2 towards ``S_N1·S_N2 = target``.

        Parameters
        ----------
        target : ndarray, shape (T,) [-]
            Measured γc1·γc2.
        """
        s1, s2 = self.S[:, 0], self.S[:, 1]
        d = s1[:, 0] * s2[:, 0] + s1[:, 1] * s2[:, 1] + s1[:, 2] * s2[:, 2]
        if self.k_c is None:
            w = s2 - d[:, None] * s1
            w = w / _norm(w)[:, None]
            s2 = target[:, None] * s1 + np.sqrt(1.0 - target * target)[:, None] * w
        else:
            k = self.k_c / (1.0 - d * d)
            s2 = s2 + ((k / (1.0 + k)) * (target - d))[:, None] * s1
            s2 = s2 / _norm(s2)[:, None]
        self.S[:, 1] = s2


def _norm(x):
    return np.sqrt(x[:, 0] * x[:, 0] + x[:, 1] * x[:, 1] + x[:, 2] * x[:, 2])
