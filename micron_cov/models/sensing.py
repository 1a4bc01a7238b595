"""First-order acceleration-sensing and drift error terms of the MICRON S-frame mechanization.

These are the blocks the ``exact`` model assembles F(t) from (docs/model.md §2). All
inputs are in the case frame M unless the name says otherwise:

* ``C_ML`` -- 3×3 rotation, M components → L components.
* ``g1``, ``g2`` -- unit rotor-spin-axis (RSA) vectors γ1^M, γ2^M of the primary
  and secondary MESG; ``c = γ1·γ2`` need not be zero, ``s² = 1 − c²``.
* ``f_M`` -- specific force in M [m/s²].

ARO (attitude-readout) scale-factor errors follow Eq. (3.3-2):
``δγ_i^M = diag(δC_i) γ_i^M`` with ``δC_i`` (3,) dimensionless. Every jacobian
returned here maps ``δC_i`` to a specific-force error in L [m/s² per unit scale
factor].

The spin frame S has axes γ1, γ2, γ1×γ2 and ``C_M^S = [γ1, γ2, γ1×γ2]ᵀ``
(Eq. 3.2-7); the mechanization forms the *covariant* components
``f^S = C_M^S f^M`` (Eq. 3.2-6) and resolves them to L with
``C_S^L = C_M^L (C_M^S)⁻¹`` (not ``C_M^L``; see docs/model.md §2, "A slip in the
report").
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "spin_frame_matrix",
    "spin_to_level",
    "projection_rows",
    "aro_projection_jacobians",
    "aro_report_jacobians",
    "aro_redundant_axis_jacobians",
    "aro_jacobians",
    "drift_maps",
    "moving_couplings",
]


def _vec(v):
    return np.asarray(v, dtype=float).reshape(3)


def spin_frame_matrix(g1, g2):
    """Case-to-spin matrix ``C_M^S`` (Eq. 3.2-7).

    Parameters
    ----------
    g1, g2 : array_like, shape (3,)
        Unit RSA vectors γ1^M, γ2^M [-], M frame.

    Returns
    -------
    ndarray, shape (3, 3)
        Rows γ1, γ2, γ1×γ2, so that ``C_M^S f^M`` are the projections of
        Eq. (3.2-6). Not orthogonal unless γ1 ⟂ γ2.
    """
    g1, g2 = _vec(g1), _vec(g2)
    return np.vstack([g1, g2, np.cross(g1, g2)])


def spin_to_level(C_ML, g1, g2):
    """Resolution of the S-frame projections to L, ``C_S^L = C_M^L (C_M^S)⁻¹``.

    Parameters
    ----------
    C_ML : array_like, shape (3, 3)
        Case-to-level rotation.
    g1, g2 : array_like, shape (3,)
        Unit RSA vectors in M.

    Returns
    -------
    ndarray, shape (3, 3)
        ``C_S^L``; its columns b1, b2, b3 are the dual (reciprocal) basis of
        γ1, γ2, γ1×γ2 resolved in L. Equals ``C_M^L (C_M^S)ᵀ`` for orthogonal RSAs.
    """
    return np.asarray(C_ML, float) @ np.linalg.inv(spin_frame_matrix(g1, g2))


def projection_rows(g1, g2, f_M):
    """Eq. (3.2-11): ``δC_M^S f^M = P1 δγ1 + P2 δγ2``.

    Parameters
    ----------
    g1, g2 : array_like, shape (3,)
        Unit RSA vectors in M.
    f_M : array_like, shape (3,)
        Specific force in M [m/s²].

    Returns
    -------
    P1, P2 : ndarray, shape (3, 3) [m/s² per unit of δγ]
        ``P1 = [fᵀ; 0; (γ2×f)ᵀ]``, ``P2 = [0; fᵀ; (f×γ1)ᵀ]`` (S components).
    """
    g1, g2, f = _vec(g1), _vec(g2), _vec(f_M)
    zero = np.zeros(3)
    return np.vstack([f, zero, np.cross(g2, f)]), np.vstack([zero, f, np.cross(f, g1)])


def aro_projection_jacobians(C_ML, g1, g2, f_M):
    """Projection term of the ARO error: ``δf^L = C_S^L δC_M^S f^M``.

    Parameters
    ----------
    C_ML : array_like, shape (3, 3)
        Case-to-level rotation.
    g1, g2 : array_like, shape (3,)
        Unit RSA vectors in M.
    f_M : array_like, shape (3,)
        Specific force in M [m/s²].

    Returns
    -------
    J1, J2 : ndarray, shape (3, 3) [m/s² per unit scale factor]
        ``δf^L = J1 δC_1 + J2 δC_2`` with ``δγ_i = diag(δC_i) γ_i`` (Eq. 3.3-2),
        resolved with the physical ``C_S^L``.
    """
    P1, P2 = projection_rows(g1, g2, f_M)
    CSL = spin_to_level(C_ML, g1, g2)
    return CSL @ P1 @ np.diag(_vec(g1)), CSL @ P2 @ np.diag(_vec(g2))


def aro_report_jacobians(C_ML, g1, g2, f_M):
    """The report's ARO term as printed, ``δf^L = C_M^L δC_M^S f^M`` (Eqs. 3.2-12, -13).

    Parameters
    ----------
    C_ML : array_like, shape (3, 3)
        Case-to-level rotation.
    g1, g2 : array_like, shape (3,)
        Unit RSA vectors in M.
    f_M : array_like, shape (3,)
        Specific force in M [m/s²].

    Returns
    -------
    J1, J2 : ndarray, shape (3, 3) [m/s² per unit scale factor]
        As :func:`aro_projection_jacobians` but resolved with ``C_M^L``; kept
        only to split the report-versus-physical difference into its parts.
    """
    P1, P2 = projection_rows(g1, g2, f_M)
    C = np.asarray(C_ML, float)
    return C @ P1 @ np.diag(_vec(g1)), C @ P2 @ np.diag(_vec(g2))


def aro_redundant_axis_jacobians(C_ML, g1, g2, f_M):
    """Redundant-axis-control response to ARO errors, ``δf^L_RA``.

    The control (Appendix C, Eq. C-1) drives the computer's S_N1·S_N2 to the
    readouts' γc1·γc2, off by ``Δ = δγ1·γ2 + γ1·δγ2``. Keeping S_N2 of unit
    length in the S_N1–S_N2 plane moves it by ``δS2 = (Δ/s²)(γ1 − cγ2)``, so the
    computed ``C_L^S`` gains rows ``[0; δS2ᵀ; (γ1×δS2)ᵀ]`` and, resolving the
    true projections through it, ``δf = −C_S^L δC_L^S f``:

    ``δf_RA = −(Δ/s²) C_S^L [0, f·(γ1 − cγ2), −c f·(γ1×γ2)]ᵀ``

    (for c = 0: ``−Δ (γ1·f) b2``, b2 the second column of C_S^L).

    Parameters
    ----------
    C_ML : array_like, shape (3, 3)
        Case-to-level rotation.
    g1, g2 : array_like, shape (3,)
        Unit RSA vectors in M.
    f_M : array_like, shape (3,)
        Specific force in M [m/s²].

    Returns
    -------
    J1, J2 : ndarray, shape (3, 3) [m/s² per unit scale factor]
        ``δf^L_RA = J1 δC_1 + J2 δC_2``. Both equal ``u (γ1∘γ2)ᵀ`` because
        ``Δ = (γ1∘γ2)·(δC_1 + δC_2)`` under Eq. (3.3-2).
    """
    g1, g2, f = _vec(g1), _vec(g2), _vec(f_M)
    c = g1 @ g2
    s2 = 1.0 - c * c
    row = np.array([0.0, f @ (g1 - c * g2), -c * (f @ np.cross(g1, g2))]) / s2
    u = -spin_to_level(C_ML, g1, g2) @ row  # δf per unit Δ [m/s²]
    J = np.outer(u, g1 * g2)
    return J, J.copy()


def aro_jacobians(C_ML, g1, g2, f_M, redundant_axis=True):
    """Total first-order ARO specific-force error of the exact model.

    Parameters
    ----------
    C_ML : array_like, shape (3, 3)
        Case-to-level rotation.
    g1, g2 : array_like, shape (3,)
        Unit RSA vectors in M.
    f_M : array_like, shape (3,)
        Specific force in M [m/s²].
    redundant_axis : bool, optional
        Include the redundant-axis-control term (default True).

    Returns
    -------
    J1, J2 : ndarray, shape (3, 3) [m/s² per unit scale factor]
        Projection (+ redundant-axis) jacobians, ``δf^L = J1 δC_1 + J2 δC_2``.
    """
    J1, J2 = aro_projection_jacobians(C_ML, g1, g2, f_M)
    if redundant_axis:
        R1, R2 = aro_redundant_axis_jacobians(C_ML, g1, g2, f_M)
        J1, J2 = J1 + R1, J2 + R2
    return J1, J2


def drift_maps(g1, g2):
    """Drift of the computed S basis under redundant-axis control (general Eq. 3.2-14).

    ``ε^M = (I − γ1γ1ᵀ)δP1 + γ1 [(γ1 − cγ2)ᵀδP2 + cγ2ᵀ(I − γ1γ1ᵀ)δP1] / s²``.
    Derivation: S_N1 is held, so ``ψ̇ × γ1 = δP1 × γ1`` fixes ψ̇ off γ1; the
    control moves S_N2 only along ``γ1 − cγ2`` (in plane, unit length), so the
    component of ``(ψ̇ − δP2) × γ2`` along γ1×γ2 vanishes:
    ``(ψ̇ − δP2)·(γ1 − cγ2) = 0``, which fixes ψ̇·γ1.

    Parameters
    ----------
    g1, g2 : array_like, shape (3,)
        Unit RSA vectors in M (need not be orthogonal).

    Returns
    -------
    D1, D2 : ndarray, shape (3, 3) [-]
        ``ε^M = D1 δP1 + D2 δP2`` [rad/s] with δP_i the residual drift-rate
        vectors of the two MESGs in M; ``ε^L = C_M^L ε^M``.
    """
    g1, g2 = _vec(g1), _vec(g2)
    c = g1 @ g2
    s2 = 1.0 - c * c
    P1 = np.eye(3) - np.outer(g1, g1)
    D1 = P1 + (c / s2) * np.outer(g1, g2 @ P1)
    D2 = np.outer(g1, g1 - c * g2) / s2
    return D1, D2


def _bmv(m, v):
    return np.einsum("...ij,...j->...i", m, v)


def moving_couplings(C_ML, g1, g2, f_M, terms=("projection", "redundant_axis")):
    """Drift maps and ARO jacobians at many times at once (the vectorised form of this module).

    Each time's result equals :func:`drift_maps` and the sum of the chosen ARO jacobians
    (:func:`aro_projection_jacobians`, :func:`aro_report_jacobians`,
    :func:`aro_redundant_axis_jacobians`) at that time; the moving exact model uses it to
    build F(t) at every Magnus node of a step in one pass.

    Parameters
    ----------
    C_ML : ndarray, shape (k, 3, 3)
        Case-to-level rotations.
    g1, g2 : ndarray, shape (k, 3)
        Unit RSA vectors in M [-].
    f_M : ndarray, shape (k, 3)
        Specific force in M [m/s²].
    terms : sequence of str
        ARO terms: ``"projection"``, ``"report"``, ``"redundant_axis"``.

    Returns
    -------
    D1, D2 : ndarray, shape (k, 3, 3) [-]
        ``ε^M = D1 δP1 + D2 δP2``.
    J1, J2 : ndarray, shape (k, 3, 3) [m/s² per unit scale factor]
        ``δf^L = J1 δC_1 + J2 δC_2``.
    """
    c = np.asarray(C_ML, float)
    g1, g2, f = (np.asarray(x, float) for x in (g1, g2, f_M))
    dot = np.sum(g1 * g2, axis=-1)
    s2 = 1.0 - dot * dot
    eye = np.eye(3)
    p1 = eye - g1[:, :, None] * g1[:, None, :]
    d1 = p1 + (dot / s2)[:, None, None] * g1[:, :, None] * _bmv(np.swapaxes(p1, -1, -2), g2)[:, None, :]
    d2 = g1[:, :, None] * (g1 - dot[:, None] * g2)[:, None, :] / s2[:, None, None]
    j1 = np.zeros_like(c)
    j2 = np.zeros_like(c)
    if not terms:
        return d1, d2, j1, j2
    g12 = np.cross(g1, g2)
    csl = c @ np.linalg.inv(np.stack([g1, g2, g12], axis=-2))
    zero = np.zeros_like(f)
    rows1 = np.stack([f, zero, np.cross(g2, f)], axis=-2)
    rows2 = np.stack([zero, f, np.cross(f, g1)], axis=-2)
    if "projection" in terms:
        j1 = j1 + (csl @ rows1) * g1[:, None, :]
        j2 = j2 + (csl @ rows2) * g2[:, None, :]
    if "report" in terms:
        j1 = j1 + (c @ rows1) * g1[:, None, :]
        j2 = j2 + (c @ rows2) * g2[:, None, :]
    if "redundant_axis" in terms:
        row = (
            np.stack(
                [np.zeros_like(dot), np.sum(f * (g1 - dot[:, None] * g2), axis=-1), -dot * np.sum(f * g12, axis=-1)],
                axis=-1,
            )
            / s2[:, None]
        )
        u = -_bmv(csl, row)
        j = u[:, :, None] * (g1 * g2)[:, None, :]
        j1, j2 = j1 + j, j2 + j
    return d1, d2, j1, j2
