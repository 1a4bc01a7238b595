"""Small 3-vector algebra over a leading trial axis, written element by element (docs/mcsp.md, "Ensembles").

Every product is spelled out as sums of elementwise products in a fixed order, so a
trial's result does not depend on how many trials share the array (no BLAS kernel or
pairwise reduction whose order could change with the batch size): an ensemble run is
bit-identical whatever its chunk of trials. The cross product and the rotations written the
same way are in :mod:`micron_cov.rotations`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["matvec", "matmul", "transpose", "cumulative_rotate_batch"]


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
    return (
        A[..., :, 0, None] * B[..., None, 0, :]
        + A[..., :, 1, None] * B[..., None, 1, :]
        + A[..., :, 2, None] * B[..., None, 2, :]
    )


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
