"""Direct (nonlinear) simulation of the MICRON S-frame mechanization.

No covariance and no linearisation: the true rotor spin axes (RSA) γ_i, the
readouts, the computer's RSA estimates S_N1, S_N2 and its redundant-axis (RA)
control (Appendix C) are propagated as vectors, so the first-order terms of
:mod:`micron_cov.models.sensing` can be checked against them.

Frames: L (NED), M (case); ``C_ML`` maps M to L and is a rotation. The computer
resolves the S-frame projections through the non-orthogonal basis
``[S_N1, S_N2, S_N1×S_N2]`` (rows of its ``Ĉ_L^S``).
"""

from __future__ import annotations

import numpy as np

from ..frames import nearest_rotation, skew

__all__ = [
    "rotation_vector_matrix",
    "rotation_matrix_vector",
    "redundant_axis_solve",
    "redundant_axis_step",
    "projection_error",
    "redundant_axis_drift",
]


def rotation_vector_matrix(phi):
    """Rotation matrix of a rotation vector (Rodrigues).

    Parameters
    ----------
    phi : array_like, shape (3,) [rad]
        Rotation vector (axis × angle).

    Returns
    -------
    ndarray, shape (3, 3)
        ``expm([φ×])``.
    """
    phi = np.asarray(phi, float)
    a = float(np.linalg.norm(phi))
    K = skew(phi)
    if a < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + (np.sin(a) / a) * K + ((1.0 - np.cos(a)) / a**2) * K @ K


def rotation_matrix_vector(R):
    """Rotation vector of a rotation matrix (inverse of :func:`rotation_vector_matrix`).

    Parameters
    ----------
    R : array_like, shape (3, 3)
        Proper rotation, angle below π.

    Returns
    -------
    ndarray, shape (3,) [rad]
        φ with ``expm([φ×]) = R``.
    """
    R = np.asarray(R, float)
    v = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    sin_a = float(np.linalg.norm(v))
    a = np.arctan2(sin_a, 0.5 * (np.trace(R) - 1.0))
    return v if sin_a < 1e-12 else v * (a / sin_a)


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
    R1 = rotation_vector_matrix(C @ np.asarray(dP1_M, float) * dt)
    R2 = rotation_vector_matrix(C @ np.asarray(dP2_M, float) * dt)
    g1, g2 = np.asarray(gamma1_L, float).copy(), np.asarray(gamma2_L, float).copy()
    s1, s2 = g1.copy(), g2.copy()
    for _ in range(int(round(duration / dt))):
        g1, g2 = R1 @ g1, R2 @ g2
        s2 = redundant_axis_step(s1, s2, g1 @ g2, k_c)
    true = np.column_stack([g1, g2, np.cross(g1, g2)])
    comp = np.column_stack([s1, s2, np.cross(s1, s2)])
    return rotation_matrix_vector(nearest_rotation(true @ comp.T))
