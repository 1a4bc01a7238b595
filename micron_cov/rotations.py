"""Rotations: the cross-product matrix and rotation vector ↔ matrix (Rodrigues), written once.

``expm([θ×]) = I + s [θ×] + c [θ×]²``, ``s = sin(a)/a``, ``c = (1 − cos a)/a²``, ``a = |θ|``
(a series below 1e-4 rad). Three kinds of caller, three forms:

* :func:`rotation_matrix`, :func:`rotate`, :func:`rotate_through`, :func:`rotation_vector`: the
  batch kernel. Every operation is elementwise over the leading axes, each sum written out in a
  fixed order (no BLAS kernel, no pairwise reduction), so a trial's result does not depend on how
  many trials share the array: the MCSP ensemble is bit-identical whatever its chunk of trials.
* :func:`expm_skew`: rows of rotation vectors through numpy's 3×3 products (the single MCSP
  trial's truth loop, and its initial tilt).
* :func:`step_rotation`: one rotation vector in scalar arithmetic, the navigator's per-step
  rotation of a single trial (called several times a slow-loop step: a few µs).
* :func:`rotation_matrix_of`: one rotation vector in closed form (an initial tilt: the MCSP's and
  the navigator at rest's).

Other scalar uses take scipy's :class:`scipy.spatial.transform.Rotation`. The single trial and
the ensemble keep the forms they were written in: their results are compared bit by bit
(tests/test_mcsp*.py), and changing a form moves them at round-off.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "skew",
    "cross",
    "rodrigues_coefficients",
    "rotation_matrix",
    "rotation_vector",
    "rotate",
    "rotate_through",
    "expm_skew",
    "step_rotation",
    "rotation_matrix_of",
]


def skew(v):
    """Cross-product matrices.

    Parameters
    ----------
    v : array_like, shape (..., 3)
        Vectors [any unit]: one, or stacked.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``[v×]`` of each, such that ``skew(v) @ w == np.cross(v, w)``.
    """
    v = np.asarray(v, float)
    if v.ndim == 1:
        x, y, z = v
        return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def cross(a, b):
    """``a × b`` over leading axes, elementwise.

    Parameters
    ----------
    a, b : ndarray, shape (..., 3)
        Vectors (leading axes broadcast).

    Returns
    -------
    ndarray, shape (..., 3)
        The cross products.
    """
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    for i, (j, k) in enumerate(((1, 2), (2, 0), (0, 1))):
        np.multiply(a[..., j], b[..., k], out=out[..., i])
        out[..., i] -= a[..., k] * b[..., j]
    return out


def rodrigues_coefficients(a2):
    """``s = sin(a)/a`` and ``c = (1 − cos a)/a²`` of squared angles, elementwise.

    Parameters
    ----------
    a2 : ndarray [rad²]
        Squared rotation angles; below 1e-8 (1e-4 rad) the series to a⁴.

    Returns
    -------
    s, c : ndarray
        The coefficients, shaped as ``a2``.
    """
    small = a2 < 1e-8
    s = 1.0 - a2 / 6.0 + a2 * a2 / 120.0
    c = 0.5 - a2 / 24.0 + a2 * a2 / 720.0
    if not small.all():  # elementwise choice: a trial's value does not depend on its neighbours
        safe = np.where(small, 1.0, np.sqrt(a2))
        s = np.where(small, s, np.sin(safe) / safe)
        c = np.where(small, c, (1.0 - np.cos(safe)) / (safe * safe))
    return s, c


def rotation_matrix(theta):
    """``expm([θ×])`` of stacked rotation vectors, the batch kernel.

    Parameters
    ----------
    theta : ndarray, shape (..., 3) [rad]
        Rotation vectors.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Rotation matrices, ``(1 − c a²) I + s [θ×] + c θθᵀ`` (:func:`rodrigues_coefficients`).
    """
    theta = np.asarray(theta, float)
    x, y, z = theta[..., 0], theta[..., 1], theta[..., 2]
    a2 = x * x + y * y + z * z
    s, c = rodrigues_coefficients(a2)
    out = c[..., None, None] * (theta[..., :, None] * theta[..., None, :])  # c θθᵀ
    d = 1.0 - c * a2  # I + s[θ×] + c[θ×]² = (1 − c a²) I + s[θ×] + c θθᵀ
    sx, sy, sz = s * x, s * y, s * z
    out[..., 0, 0] += d
    out[..., 1, 1] += d
    out[..., 2, 2] += d
    out[..., 0, 1] -= sz
    out[..., 0, 2] += sy
    out[..., 1, 0] += sz
    out[..., 1, 2] -= sx
    out[..., 2, 0] -= sy
    out[..., 2, 1] += sx
    return out


def rotation_vector(R):
    """Rotation vectors of stacked rotation matrices (angles below π), the batch kernel's inverse.

    Parameters
    ----------
    R : ndarray, shape (..., 3, 3)
        Proper rotations.

    Returns
    -------
    ndarray, shape (..., 3) [rad]
        φ with ``expm([φ×]) = R``: the axial vector v of ``(R − Rᵀ)/2`` times ``a / |v|``,
        ``a = atan2(|v|, (tr R − 1)/2)`` (v itself where ``|v| < 1e-12``).
    """
    R = np.asarray(R, float)
    v = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    sin_a = np.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1] + v[..., 2] * v[..., 2])
    a = np.arctan2(sin_a, 0.5 * (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0))
    tiny = sin_a < 1e-12
    return np.where(tiny[..., None], v, v * (a / np.where(tiny, 1.0, sin_a))[..., None])


def rotate(theta, vectors):
    """``expm([θ×]) x`` of each trial's vectors, by Rodrigues on the vectors (no matrix formed).

    Parameters
    ----------
    theta : ndarray, shape (T, 3) [rad]
        One rotation vector per trial.
    vectors : ndarray, shape (T, k, 3)
        The k vectors of each trial.

    Returns
    -------
    ndarray, shape (T, k, 3)
        ``x + s θ × x + c θ × (θ × x)`` (:func:`rodrigues_coefficients`).
    """
    x, y, z = theta[:, 0], theta[:, 1], theta[:, 2]
    s, c = rodrigues_coefficients(x * x + y * y + z * z)
    th = theta[:, None, :]
    u = cross(th, vectors)
    w = cross(th, u)
    u *= s[:, None, None]
    w *= c[:, None, None]
    u += vectors
    u += w
    return u


def rotate_through(theta, vectors):
    """Vectors carried step by step through the rotations ``expm([θ_k×])``, one sequence per trial.

    ``x_{k+1} = x_k + s_k θ_k × x_k + c_k θ_k × (θ_k × x_k)``: no rotation matrix is formed, and
    each step is a few elementwise operations over the trials.

    Parameters
    ----------
    theta : ndarray, shape (T, n, 3) [rad]
        Rotation vectors θ_0 … θ_{n−1} of each trial.
    vectors : ndarray, shape (T, 3)
        x_0 of each trial.

    Returns
    -------
    ndarray, shape (T, n + 1, 3)
        ``[x_0, R_0 x_0, R_1 R_0 x_0, …]`` of each trial.
    """
    T, n = theta.shape[:2]
    steps = np.ascontiguousarray(np.swapaxes(theta, 0, 1))  # (n, T, 3): one step's trials contiguous
    x, y, z = steps[..., 0], steps[..., 1], steps[..., 2]
    s, c = rodrigues_coefficients(x * x + y * y + z * z)
    s, c = s[..., None], c[..., None]
    first = steps[..., [1, 2, 0]]  # θ × u = first · u[[2, 0, 1]] − second · u[[1, 2, 0]]
    second = steps[..., [2, 0, 1]]
    out = np.empty((n + 1, T, 3))
    out[0] = vectors
    up, down = [2, 0, 1], [1, 2, 0]
    for k in range(n):
        v = out[k]
        u = first[k] * v[:, up] - second[k] * v[:, down]
        w = first[k] * u[:, up] - second[k] * u[:, down]
        out[k + 1] = v + s[k] * u + c[k] * w
    return np.swapaxes(out, 0, 1)


def expm_skew(theta):
    """``expm([θ×])`` of rows of rotation vectors, ``I + s K + c K²`` with numpy's 3×3 products.

    Parameters
    ----------
    theta : array_like, shape (..., 3) [rad]
        Rotation vectors.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Rotation matrices.
    """
    theta = np.asarray(theta, float)
    a2 = np.sum(theta * theta, axis=-1)
    a = np.sqrt(a2)
    small = a < 1e-4
    safe = np.where(small, 1.0, a)
    s = np.where(small, 1.0 - a2 / 6.0 + a2 * a2 / 120.0, np.sin(safe) / safe)
    c = np.where(small, 0.5 - a2 / 24.0 + a2 * a2 / 720.0, (1.0 - np.cos(safe)) / safe**2)
    k = skew(theta)
    return np.eye(3) + s[..., None, None] * k + c[..., None, None] * (k @ k)


def step_rotation(theta):
    """``expm([θ×])`` of one rotation vector in scalar arithmetic (series below 1e-4 rad).

    Parameters
    ----------
    theta : array_like, shape (3,) [rad]
        Rotation vector.

    Returns
    -------
    ndarray, shape (3, 3)
        The rotation matrix, ``I + s K + c K²``.
    """
    x, y, z = float(theta[0]), float(theta[1]), float(theta[2])
    a2 = x * x + y * y + z * z
    if a2 < 1e-8:
        s, c = 1.0 - a2 / 6.0 + a2 * a2 / 120.0, 0.5 - a2 / 24.0 + a2 * a2 / 720.0
    else:
        a = math.sqrt(a2)
        s, c = math.sin(a) / a, (1.0 - math.cos(a)) / a2
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + s * k + c * (k @ k)


def rotation_matrix_of(phi):
    """``expm([φ×])`` of one rotation vector in closed form (first order below 1e-8 rad).

    Parameters
    ----------
    phi : array_like, shape (3,) [rad]
        Rotation vector (axis × angle).

    Returns
    -------
    ndarray, shape (3, 3)
        The rotation matrix.
    """
    phi = np.asarray(phi, float)
    a = float(np.linalg.norm(phi))
    K = skew(phi)
    if a < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + (np.sin(a) / a) * K + ((1.0 - np.cos(a)) / a**2) * K @ K
