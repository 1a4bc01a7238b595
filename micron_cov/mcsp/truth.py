"""Truth loop and fast loop of the MCSP (docs/mcsp.md, "Truth loop", "Fast loop").

Truth loop (TLF, step h_T). The motion's ``state(t)`` gives the true position, velocity,
attitude C_B^L, f^B at every TLF node. The case attitude in inertial space is
``C_M^I = C_E^I(t) C_L^E(φ, λ) C_B^L C_M^B`` (I = E at t = 0, ``C_E^I = R_z(Ωt)``). The two
rotor spin axes γ_i^I are inertially fixed except for their residual drift::

    γ̇_i^I = w_i × γ_i^I,   w_i = C_M^I (ε_Bi^M − (P_g + δP_g) f^M) + C_L^I ε_r^L

integrated per TLF step as an exact rotation by ``θ = h_T (w(t_j) + w(t_{j+1}⁻))/2`` (second
order). The ARO readouts are ``γc_i^M = (I + diag(δC_i)) C_I^M γ_i^I`` (Eq. 3.3-2, not
renormalised). The accelerometers measure ``f̃^M = f^M + ∇_b + ∇_r + K f^M``.

Fast loop (FLF, step h_F = r_TF h_T). Each FLF interval's accelerometer increment
``Δv^M = Σ h_T (f̃^M(t_j) + f̃^M(t_{j+1}⁻))/2`` (trapezoid over the TLF samples) is projected
on the S frame of the readouts, ``Δv^S = ½(Γc(t_k) + Γc(t_{k+1})) Δv^M`` with
``Γc = [γc1; γc2; γc1×γc2]`` (Eq. 3.2-6); the slow loop receives their sum over its
interval. With a :class:`~micron_cov.mcsp.implementation.Mechanization` the increments are
counted in pulses, the readouts quantized and the projection may take the start's readouts
alone (docs/mcsp.md, "Implementation choices"). Rates and specific force may jump at a segment boundary: a step that ends on one
takes the left limit (``state`` 1e-9 s earlier).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..earth import ned_to_ecef
from ..rotations import expm_skew
from ..trajectory import left_limits
from .implementation import IDEAL, count_pulses, quantize_readouts

__all__ = ["TruthLoop", "SlowInputs", "cumulative_rotate", "earth_to_inertial"]


def cumulative_rotate(rotations, vector):
    """``[x_0, R_0 x_0, R_1 R_0 x_0, …]``: a vector carried through a sequence of rotations.

    Two-level scan (prefix products inside blocks of ~√n, then across blocks), so the
    Python loops run about 2√n times over batched 3×3 products.

    Parameters
    ----------
    rotations : ndarray, shape (n, 3, 3)
        R_0 … R_{n−1}.
    vector : ndarray, shape (3,)
        x_0.

    Returns
    -------
    ndarray, shape (n + 1, 3)
        The vector after 0 … n rotations.
    """
    n = len(rotations)
    out = np.empty((n + 1, 3))
    out[0] = vector
    if n == 0:
        return out
    b = max(1, int(np.ceil(np.sqrt(n))))
    m = -(-n // b)
    pad = np.broadcast_to(np.eye(3), (m * b - n, 3, 3))
    blocks = np.concatenate([rotations, pad]).reshape(m, b, 3, 3)
    prefix = np.empty_like(blocks)
    prefix[:, 0] = blocks[:, 0]
    for i in range(1, b):
        prefix[:, i] = blocks[:, i] @ prefix[:, i - 1]
    starts = np.empty((m, 3))
    starts[0] = vector
    for j in range(1, m):
        starts[j] = prefix[j - 1, -1] @ starts[j - 1]
    carried = np.einsum("mbij,mj->mbi", prefix, starts).reshape(m * b, 3)
    out[1:] = carried[:n]
    return out


def earth_to_inertial(angle):
    """C_E^I = R_z(Ωt) for earth angles Ωt.

    Parameters
    ----------
    angle : ndarray, shape (n,) [rad]
        Ωt.

    Returns
    -------
    ndarray, shape (n, 3, 3)
        Earth-to-inertial rotations (I = E at t = 0).
    """
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(np.shape(angle) + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1], out[..., 2, 2] = c, -s, s, c, 1.0
    return out


@dataclass
class SlowInputs:
    """What the truth and fast loops hand the slow loop for a run of SLF intervals.

    Parameters
    ----------
    dv_S : ndarray, shape (n, 3) [m/s]
        Integrated S-frame projections of each SLF interval.
    target : ndarray, shape (n + 1,) [-]
        Readout dot product γc1·γc2 at the SLF nodes.
    altitude : ndarray, shape (n + 1,) [m]
        True altitude at the SLF nodes.
    gamma_I : ndarray, shape (2, n + 1, 3) [-]
        True spin axes in I at the SLF nodes.
    """

    dv_S: np.ndarray
    target: np.ndarray
    altitude: np.ndarray
    gamma_I: np.ndarray


class TruthLoop:
    """True motion, spin axes, readouts and accelerometers; the fast loop's projections.

    Parameters
    ----------
    motion : Motion
        The true motion.
    C_MB : ndarray, shape (3, 3)
        Case frame M in the body B.
    gammas_L : tuple of ndarray, shape (3,)
        Spin axes in L at t = 0 (normalised here).
    errors : TrialErrors
        Signed errors.
    mass_unbalance_coefficient : float [rad·s/m]
        P_g (the part the computer compensates).
    markov : tuple
        ``(beta_drift (3,), sigma_drift (3,), beta_acc (3,), sigma_acc (3,), rng or None)``: the
        random drift (L) and accelerometer random error (M), first-order Markov processes sampled
        exactly at the TLF; with ``rng`` None they decay from their initial values without noise.
    truth_step : float [s]
        h_T.
    per_fast : int
        TLF steps per FLF step.
    mechanization : Mechanization
        Pulse weight, readout resolution and projection of the fast loop; default the ideal one.
    """

    def __init__(
        self,
        motion,
        C_MB,
        gammas_L,
        errors,
        mass_unbalance_coefficient,
        markov,
        truth_step,
        per_fast,
        mechanization=IDEAL,
    ):
        self.motion, self.C_MB, self.e = motion, np.asarray(C_MB, float), errors
        self.mech, self.pulse_residual = mechanization, np.zeros(3)
        self.h, self.per_fast = float(truth_step), int(per_fast)
        self.P_g = float(mass_unbalance_coefficient)
        self.rate = motion.earth.rate
        s0 = motion.state(0.0)
        C_LI = ned_to_ecef(s0.latitude, s0.longitude)
        self.gamma = np.array([C_LI @ (g / np.linalg.norm(g)) for g in gammas_L])
        self.beta_d, self.sig_d, self.beta_a, self.sig_a, self.rng = markov
        self.drift_r, self.acc_r = errors.random_drift.copy(), errors.acc_random.copy()
        # the bias instabilities' own processes, beside the report's (:meth:`_beside`)
        self.drift_bi, self.acc_bi = errors.drift_bi.copy(), errors.acc_bi.copy()

    def _markov(self, n, x, beta, sigma):
        """n + 1 exact samples of a first-order Markov process starting at x (and the last)."""
        if self.rng is None and not np.any(x):
            return np.zeros((n + 1, 3))  # no initial value and no noise: the process stays zero
        a = np.exp(-np.asarray(beta, float) * self.h)
        out = np.empty((n + 1, 3))
        out[0] = x
        noise = np.zeros((n, 3))
        if self.rng is not None:  # β = 0: a random walk whose σ is its level K (increments K√h)
            noise = (
                self.rng.standard_normal((n, 3))
                * np.asarray(sigma, float)
                * np.where(np.asarray(beta, float) > 0, np.sqrt(1.0 - a * a), np.sqrt(self.h))
            )
        for j in range(n):
            out[j + 1] = a * out[j] + noise[j]
        return out

    def _beside(self, n, name, beta, sigma):
        """A bias instability's own Markov process from its start ``self.<name>``: its samples (and
        the last kept), or None when it is not given (no start, no noise: no draws)."""
        start = getattr(self, name)
        if not (np.any(sigma) or np.any(start)):
            return None
        x = self._markov(n, start, beta, sigma)
        setattr(self, name, x[-1].copy())
        return x

    def _frames(self, state, t):
        """C_M^I and C_L^I at the given states."""
        C_LI = earth_to_inertial(self.rate * t) @ ned_to_ecef(state.latitude, state.longitude)
        return C_LI @ state.C_BL @ self.C_MB, C_LI

    def _sensed(self, state, acc_r):
        """f^M and the accelerometer outputs f̃^M."""
        f_M = state.specific_force_body @ self.C_MB
        return f_M, f_M + self.e.acc_bias + acc_r + self.e.acc_scale * f_M

    def _drift_rates(self, C_MI, C_LI, f_M, drift_r):
        """The rotors' inertial drift rates w_1, w_2 (n, 3) each."""
        common = -(self.P_g + self.e.mass_unbalance) * f_M
        out = []
        for bias in (self.e.bias_drift1, self.e.bias_drift2):
            out.append(np.einsum("nij,nj->ni", C_MI, bias + common) + np.einsum("nij,nj->ni", C_LI, drift_r))
        return out

    def run(self, j0, n):
        """Advance over TLF steps j0 … j0 + n (n a multiple of the TLF steps per SLF step).

        Parameters
        ----------
        j0 : int
            Index of the first TLF node.
        n : int
            Number of TLF steps.

        Returns
        -------
        dv_M : ndarray, shape (n / per_fast, 3) [m/s]
            Accelerometer increments of each FLF interval.
        dv_S : ndarray, shape (n / per_fast, 3) [m/s]
            Their projections on the S frame.
        readouts : ndarray, shape (2, n / per_fast + 1, 3) [-]
            γc_1^M, γc_2^M at the FLF nodes.
        gamma : ndarray, shape (2, n / per_fast + 1, 3) [-]
            True spin axes in I at the FLF nodes.
        """
        t = self.h * np.arange(j0, j0 + n + 1)
        right = self.motion.state(np.minimum(t[:-1], self.motion.duration))
        left = left_limits(self.motion, t[1:])
        acc_r = self._markov(n, self.acc_r, self.beta_a, self.sig_a)
        drift_r = self._markov(n, self.drift_r, self.beta_d, self.sig_d)
        self.acc_r, self.drift_r = acc_r[-1].copy(), drift_r[-1].copy()
        walk = getattr(self, "walk", None)
        if walk is not None and np.any(walk):  # the rate random walk beside the random drift (β = 0)
            start = getattr(self, "drift_w", None)
            w = self._markov(n, np.zeros(3) if start is None else start, np.zeros(3), walk)
            self.drift_w = w[-1].copy()
            drift_r = drift_r + w
        bi = getattr(self, "bias_instability", None)
        if bi is not None:  # each bias instability beside the report's process of its sensor, with its own β
            drift_bi, acc_bi = self._beside(n, "drift_bi", *bi[:2]), self._beside(n, "acc_bi", *bi[2:])
            drift_r = drift_r if drift_bi is None else drift_r + drift_bi
            acc_r = acc_r if acc_bi is None else acc_r + acc_bi
        C_MI_r, C_LI_r = self._frames(right, t[:-1])
        C_MI_l, C_LI_l = self._frames(left, t[1:])
        f_r, fs_r = self._sensed(right, acc_r[:-1])
        f_l, fs_l = self._sensed(left, acc_r[1:])
        w_r = self._drift_rates(C_MI_r, C_LI_r, f_r, drift_r[:-1])
        w_l = self._drift_rates(C_MI_l, C_LI_l, f_l, drift_r[1:])
        arw, vrw = getattr(self, "white", None) or (np.zeros(3), np.zeros(3))
        if self.rng is not None and np.any(arw):  # white rate noise in M, constant over each truth step, both rotors
            w = self.rng.standard_normal((n, 3)) * (arw / np.sqrt(self.h))
            w_r = [x + np.einsum("nij,nj->ni", C_MI_r, w) for x in w_r]
            w_l = [x + np.einsum("nij,nj->ni", C_MI_l, w) for x in w_l]
        if self.rng is not None and np.any(vrw):  # white specific-force noise: Δv of σ VRW√h per step
            a_w = self.rng.standard_normal((n, 3)) * (vrw / np.sqrt(self.h))
            fs_r, fs_l = fs_r + a_w, fs_l + a_w
        C_MI = np.concatenate([C_MI_r, C_MI_l[-1:]])  # attitude is continuous: node values
        gammas = np.array(
            [cumulative_rotate(expm_skew(0.5 * self.h * (a + b)), g) for a, b, g in zip(w_r, w_l, self.gamma)]
        )
        self.gamma = gammas[:, -1].copy()
        k = self.per_fast
        gammas = gammas[:, ::k]
        C_MI = C_MI[::k]
        dv_M = (0.5 * self.h * (fs_r + fs_l)).reshape(-1, k, 3).sum(axis=1)
        mech = self.mech
        if mech.pulse:  # the pulse counters, read at each FLF node
            dv_M, self.pulse_residual = count_pulses(dv_M, self.pulse_residual, mech.pulse)
        readouts = np.einsum("nji,snj->sni", C_MI, gammas)  # γ^M = C_I^M γ^I
        readouts = readouts * (1.0 + np.stack([self.e.aro1, self.e.aro2]))[:, None, :]
        readouts = quantize_readouts(readouts, mech.resolution)
        basis = np.stack([readouts[0], readouts[1], np.cross(readouts[0], readouts[1])], axis=1)  # (m+1, 3, 3)
        projector = 0.5 * (basis[:-1] + basis[1:]) if mech.average else basis[:-1]
        dv_S = np.einsum("nij,nj->ni", projector, dv_M)
        return dv_M, dv_S, readouts, gammas
