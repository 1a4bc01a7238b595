"""Small 3-vector algebra over a leading trial axis, written element by element (docs/mcsp.md, "Ensembles").

Every product is spelled out as sums of elementwise products in a fixed order, so a
trial's result does not depend on how many trials share the array (no BLAS kernel or
pairwise reduction whose order could change with the batch size): an ensemble run is
bit-identical whatever its chunk of trials. The cross product and the rotations written the
same way are in :mod:`micron_cov.rotations`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["matvec", "matmul", "transpose"]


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
