"""Frames, rotations and the earth-rate motion of the rotor spin axes.

Frames (fixed once for the package, see :mod:`micron_cov`):

* L -- local-level, north-slaved NED frame (x north, y east, z down).
* M -- the MICRON case frame; ``C_ML`` maps M components to L components.
* S -- the spin frame spanned by the rotor spin axes (RSA) gamma1, gamma2.
"""

from __future__ import annotations

import numpy as np

from .rotations import skew

__all__ = [
    "earth_rate_vector",
    "transport_matrix",
    "euler_to_dcm",
    "nearest_rotation",
    "rotation_defect",
    "rsa_at",
    "earth_rotation",
]


def earth_rate_vector(latitude, earth_rate):
    """Earth rate in the L frame.

    Parameters
    ----------
    latitude : float [rad]
        Geodetic latitude, north positive.
    earth_rate : float [rad/s]
        Magnitude of the earth's rotation rate.

    Returns
    -------
    ndarray, shape (3,) [rad/s]
        ``Ω [cos φ, 0, −sin φ]`` (NED).
    """
    return earth_rate * np.array([np.cos(latitude), 0.0, -np.sin(latitude)])


def transport_matrix(latitude, earth_rate):
    """The matrix ``A = −[ω×]`` that moves inertially fixed vectors in L.

    Parameters
    ----------
    latitude : float [rad]
        Geodetic latitude.
    earth_rate : float [rad/s]
        Earth rotation rate.

    Returns
    -------
    ndarray, shape (3, 3) [rad/s]
        ``A`` with ``A v = −ω × v``; an inertially fixed vector obeys
        ``γ̇ᴸ = A γᴸ``.
    """
    return -skew(earth_rate_vector(latitude, earth_rate))


def earth_rotation(latitude, earth_rate, t):
    """``expm(A t)``, the earth-fixed view of an inertially fixed vector, in closed form.

    Parameters
    ----------
    latitude : float [rad]
        Site latitude.
    earth_rate : float [rad/s]
        Ω.
    t : float [s]
        Time since t0.

    Returns
    -------
    ndarray, shape (3, 3)
        The rotation by −Ωt about ω̂ (Rodrigues), L frame.
    """
    w = earth_rate_vector(latitude, 1.0)
    k = skew(w)
    a = earth_rate * t
    return np.eye(3) - np.sin(a) * k + (1.0 - np.cos(a)) * (k @ k)


def rsa_at(gamma0, latitude, earth_rate, t):
    """Rotor spin axis in L at time ``t`` (inertially fixed, seen from the earth).

    Parameters
    ----------
    gamma0 : array_like, shape (3,)
        Unit RSA vector in L at t = 0.
    latitude : float [rad]
        Site latitude.
    earth_rate : float [rad/s]
        Earth rotation rate.
    t : float [s]
        Time since t = 0.

    Returns
    -------
    ndarray, shape (3,)
        ``expm(A t) γ(0)`` (:func:`earth_rotation`).
    """
    return earth_rotation(latitude, earth_rate, t) @ np.asarray(gamma0, float)


def euler_to_dcm(roll, pitch, heading):
    """Case-to-level DCM ``C_M^L`` from 3-2-1 Euler angles (NED).

    Parameters
    ----------
    roll : float [rad]
        Rotation about the case x axis.
    pitch : float [rad]
        Rotation about the intermediate y axis, nose up positive.
    heading : float [rad]
        Rotation about the down axis, from north toward east.

    Returns
    -------
    ndarray, shape (3, 3)
        ``C_M^L = R_z(heading) R_y(pitch) R_x(roll)``.
    """
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    ch, sh = np.cos(heading), np.sin(heading)
    rz = np.array([[ch, -sh, 0.0], [sh, ch, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def rotation_defect(matrix):
    """How far a 3×3 matrix is from a rotation.

    Parameters
    ----------
    matrix : array_like, shape (3, 3)
        Candidate direction-cosine matrix.

    Returns
    -------
    float [-]
        Largest entry of ``|Cᵀ C − I|``.
    """
    c = np.asarray(matrix, dtype=float)
    return float(np.max(np.abs(c.T @ c - np.eye(3))))


def nearest_rotation(matrix):
    """Nearest proper rotation in the Frobenius norm (SVD polar factor).

    Parameters
    ----------
    matrix : array_like, shape (3, 3)
        A near-rotation, such as Eq. (3.3-8) printed to three decimals.

    Returns
    -------
    ndarray, shape (3, 3)
        ``U Vᵀ`` with ``det = +1``.

    Raises
    ------
    ValueError
        If the matrix has a non-positive determinant (a reflection or singular).
    """
    c = np.asarray(matrix, dtype=float)
    if not np.linalg.det(c) > 0.0:
        raise ValueError("determinant is not positive (not a proper rotation)")
    u, _, vt = np.linalg.svd(c)
    return u @ vt
