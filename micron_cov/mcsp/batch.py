"""Small 3-vector algebra over a leading trial axis, written element by element (docs/mcsp.md, "Ensembles").

Every product is spelled out as sums of elementwise products in a fixed order, so a
trial's result does not depend on how many trials share the array (no BLAS kernel or
pairwise reduction whose order could change with the batch size): an ensemble run is
bit-identical whatever its chunk of trials.
"""

from __future__ import annotations

import numpy as np

__all__ = ["matvec", "matmul", "transpose", "cross", "rodrigues", "cumulative_rotate_batch", "rotate_through", "rotate"]


def matvec(A, x):
    """``A x`` over leading axes.

    Parameters
    ----------
    A : ndarray, shape (..., 3, 3)
        Matrices.
    x : ndarray, shape (..., 3)
        Vectors (broadcast against ``A``'s leading axes).

    Returns
    -------
    ndarray, shape (..., 3)
        The products.
    """
    return A[..., :, 0] * x[..., None, 0] + A[..., :, 1] * x[..., None, 1] + A[..., :, 2] * x[..., None, 2]


def matmul(A, B):
    """``A B`` over leading axes.

    Parameters
    ----------
    A, B : ndarray, shape (..., 3, 3)
        Matrices (leading axes broadcast).

    Returns
    -------
    ndarray, shape (..., 3, 3)
        The products.
    """
    return (A[..., :, 0, None] * B[..., None, 0, :] + A[..., :, 1, None] * B[..., None, 1, :]
            + A[..., :, 2, None] * B[..., None, 2, :])


def transpose(A):
    """The transposes of stacked matrices.

    Parameters
    ----------
    A : ndarray, shape (..., 3, 3)
        Matrices.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        A view with the last two axes swapped.
    """
    return np.swapaxes(A, -1, -2)


def cross(a, b):
    """``a × b`` over leading axes.

    Parameters
    ----------
    a, b : ndarray, shape (..., 3)
        Vectors.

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


def rodrigues(theta):
    """``expm([θ×])`` for stacked rotation vectors (series below 1e-4 rad).

    Parameters
    ----------
    theta : ndarray, shape (..., 3) [rad]
        Rotation vectors.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Rotation matrices.
    """
    x, y, z = theta[..., 0], theta[..., 1], theta[..., 2]
    a2 = x * x + y * y + z * z
    small = a2 < 1e-8
    s = 1.0 - a2 / 6.0 + a2 * a2 / 120.0
    c = 0.5 - a2 / 24.0 + a2 * a2 / 720.0
    if not small.all():  # elementwise choice: a trial's value does not depend on its neighbours
        safe = np.where(small, 1.0, np.sqrt(a2))
        s = np.where(small, s, np.sin(safe) / safe)
        c = np.where(small, c, (1.0 - np.cos(safe)) / (safe * safe))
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


def cumulative_rotate_batch(rotations, vectors):
    """Vectors carried through sequences of rotations, one sequence per trial.

    The two-level scan of :func:`micron_cov.mcsp.truth.cumulative_rotate` (prefix products
    inside blocks of ~√n, then across blocks) with a leading trial axis.

    Parameters
    ----------
    rotations : ndarray, shape (T, n, 3, 3)
        R_0 … R_{n−1} of each trial.
    vectors : ndarray, shape (T, 3)
        x_0 of each trial.

    Returns
    -------
    ndarray, shape (T, n + 1, 3)
        ``[x_0, R_0 x_0, R_1 R_0 x_0, …]`` of each trial.
    """
    T, n = rotations.shape[:2]
    out = np.empty((T, n + 1, 3))
    out[:, 0] = vectors
    if n == 0:
        return out
    b = max(1, int(np.ceil(np.sqrt(n))))
    m = -(-n // b)
    pad = np.broadcast_to(np.eye(3), (T, m * b - n, 3, 3))
    blocks = np.concatenate([rotations, pad], axis=1).reshape(T, m, b, 3, 3)
    prefix = np.empty_like(blocks)
    prefix[:, :, 0] = blocks[:, :, 0]
    for i in range(1, b):
        prefix[:, :, i] = matmul(blocks[:, :, i], prefix[:, :, i - 1])
    starts = np.empty((T, m, 3))
    starts[:, 0] = vectors
    for j in range(1, m):
        starts[:, j] = matvec(prefix[:, j - 1, -1], starts[:, j - 1])
    carried = matvec(prefix, starts[:, :, None, :]).reshape(T, m * b, 3)
    out[:, 1:] = carried[:, :n]
    return out


def _rodrigues_coefficients(a2):
    """sin(a)/a and (1 − cos(a))/a² of squared angles a² (series below 1e-4 rad), elementwise."""
    small = a2 < 1e-8
    s = 1.0 - a2 / 6.0 + a2 * a2 / 120.0
    c = 0.5 - a2 / 24.0 + a2 * a2 / 720.0
    if not small.all():
        safe = np.where(small, 1.0, np.sqrt(a2))
        s = np.where(small, s, np.sin(safe) / safe)
        c = np.where(small, c, (1.0 - np.cos(safe)) / (safe * safe))
    return s, c


def rotate_through(theta, vectors):
    """Vectors carried step by step through the rotations ``expm([θ_k×])``, one sequence per trial.

    ``x_{k+1} = x_k + s_k θ_k × x_k + c_k θ_k × (θ_k × x_k)`` (Rodrigues applied to the vector,
    s = sin(a)/a, c = (1 − cos a)/a², series below 1e-4 rad): no rotation matrix is formed,
    and each step is a few elementwise operations over the trials, so a trial's result does
    not depend on how many trials share the array.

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
    s, c = _rodrigues_coefficients(x * x + y * y + z * z)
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
        ``x + s θ × x + c θ × (θ × x)``, s = sin(a)/a, c = (1 − cos a)/a² (series below 1e-4 rad).
    """
    x, y, z = theta[:, 0], theta[:, 1], theta[:, 2]
    s, c = _rodrigues_coefficients(x * x + y * y + z * z)
    th = theta[:, None, :]
    u = cross(th, vectors)
    w = cross(th, u)
    u *= s[:, None, None]
    w *= c[:, None, None]
    u += vectors
    u += w
    return u
