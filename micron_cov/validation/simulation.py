"""Direct (nonlinear) simulation of the MICRON S-frame mechanization.

No covariance and no linearisation: the true rotor spin axes (RSA) γ_i, the
readouts, the computer's RSA estimates S_N1, S_N2 and its redundant-axis (RA)
control (Appendix C) are propagated as vectors, so the first-order terms of
:mod:`micron_cov.models.sensing` can be checked against them.

Frames: L (NED), M (case); ``C_ML`` maps M to L and is a rotation. The computer
resolves the S-frame projections through the non-orthogonal basis
``[S_N1, S_N2, S_N1×S_N2]`` (rows of its ``Ĉ_L^S``), and its RA control is the MCSP's
(:func:`micron_cov.mcsp.navigator.redundant_axis_step`, ``redundant_axis_solve``).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..frames import nearest_rotation
from ..mcsp.navigator import redundant_axis_solve, redundant_axis_step

__all__ = ["projection_error", "redundant_axis_drift"]


def projection_error(C_ML, gamma1_L, gamma2_L, f_L, aro1, aro2, redundant_axis=True, loop_gain=None):
    """Specific-force error of the S-frame resolution under ARO scale-factor errors.

    Readouts ``γc_i^M = (I + diag(aro_i)) γ_i^M`` (not renormalised, Eq. 3.3-2);
    projections ``f^S = [f·γc1, f·γc2, f·(γc1×γc2)]`` of the exact f^M
    (Eq. 3.2-6); resolution ``f̂^L = [S_N1; S_N2; S_N1×S_N2]⁻¹ f^S``.

    Parameters
    ----------
    C_ML : array_like, shape (3, 3)
        Case-to-level rotation.
    gamma1_L, gamma2_L : array_like, shape (3,)
        True unit RSA vectors in L.
    f_L : array_like, shape (3,)
        True specific force in L [m/s²].
    aro1, aro2 : array_like, shape (3,) [-]
        ARO scale-factor errors δC_1, δC_2 of the two MESGs (M axes).
    redundant_axis : bool, optional
        If False the computer's estimates are the true RSAs; if True (default)
        S_N2 is moved by the RA control until S_N1·S_N2 = γc1·γc2.
    loop_gain : float, optional
        If given, reach the RA fixed point by iterating the Appendix C loop
        with this k_c (to convergence) instead of solving it in closed form.

    Returns
    -------
    ndarray, shape (3,) [m/s²]
        ``δf^L = f̂^L − f^L``.
    """
    C = np.asarray(C_ML, float)
    g1L, g2L, fL = (np.asarray(v, float) for v in (gamma1_L, gamma2_L, f_L))
    g1M, g2M, fM = C.T @ g1L, C.T @ g2L, C.T @ fL
    gc1 = (1.0 + np.asarray(aro1, float)) * g1M
    gc2 = (1.0 + np.asarray(aro2, float)) * g2M
    fS = np.array([fM @ gc1, fM @ gc2, fM @ np.cross(gc1, gc2)])
    s1, s2 = g1L, g2L
    if redundant_axis:
        target = gc1 @ gc2
        if loop_gain is None:
            s2 = redundant_axis_solve(s1, s2, target)
        else:
            for _ in range(10000):
                s2 = redundant_axis_step(s1, s2, target, loop_gain)
                if abs(s1 @ s2 - target) < 1e-15:
                    break
    basis = np.vstack([s1, s2, np.cross(s1, s2)])
    return np.linalg.solve(basis, fS) - fL


def redundant_axis_drift(C_ML, gamma1_L, gamma2_L, dP1_M, dP2_M, duration, dt, k_c):
    """Rotation of the computed S basis produced by gyro drift under RA control.

    The true RSAs drift, ``γ̇_i = (C_ML δP_i) × γ_i`` (earth rate off, exact
    per-step rotations); the computer's S_N1 stays put and S_N2 moves only by
    one RA-loop pass per step (Appendix C), driven by the exact readout dot
    product γ1·γ2 (no ARO error).

    Parameters
    ----------
    C_ML : array_like, shape (3, 3)
        Case-to-level rotation.
    gamma1_L, gamma2_L : array_like, shape (3,)
        Initial unit RSA vectors in L (also the computer's initial estimates).
    dP1_M, dP2_M : array_like, shape (3,) [rad/s]
        Residual drift-rate vectors of the two MESGs in M.
    duration : float [s]
        Simulated time.
    dt : float [s]
        Step (RA-loop sample interval).
    k_c : float [-]
        RA gain constant of Eq. (C-3).

    Returns
    -------
    ndarray, shape (3,) [rad]
        ψ in L: the rotation that takes the computed basis
        ``[S_N1, S_N2, S_N1×S_N2]`` onto the true ``[γ1, γ2, γ1×γ2]`` (least
        squares), so ``γ_i ≈ S_Ni + ψ × S_Ni``; compare ψ/duration with
        ``C_ML ε^M``.
    """
    C = np.asarray(C_ML, float)
    R1 = Rotation.from_rotvec(C @ np.asarray(dP1_M, float) * dt).as_matrix()
    R2 = Rotation.from_rotvec(C @ np.asarray(dP2_M, float) * dt).as_matrix()
    g1, g2 = np.asarray(gamma1_L, float).copy(), np.asarray(gamma2_L, float).copy()
    s1, s2 = g1.copy(), g2.copy()
    for _ in range(int(round(duration / dt))):
        g1, g2 = R1 @ g1, R2 @ g2
        s2 = redundant_axis_step(s1, s2, g1 @ g2, k_c)
    true = np.column_stack([g1, g2, np.cross(g1, g2)])
    comp = np.column_stack([s1, s2, np.cross(s1, s2)])
    return Rotation.from_matrix(nearest_rotation(true @ comp.T)).as_rotvec()
