"""Measurement updates of a covariance: the Joseph form (docs/aided.md).

Pure numerics: no model, no scenario, no I/O. A measurement ``z = H x + v`` with
``v ~ N(0, R)`` updates the error covariance P by a gain K as

    P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ

which holds for any gain (the Joseph form); the optimal gain is
``K = P Hᵀ S⁻¹`` with the innovation covariance ``S = H P Hᵀ + R``. The form is a sum of
two symmetric PSD terms, so P⁺ stays symmetric and PSD to round-off however often it is
applied; the result is symmetrised once more to remove the last round-off asymmetry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

__all__ = ["Update", "joseph_update", "gain_update", "optimal_gain"]


@dataclass(frozen=True)
class Update:
    """The result of one optimal update.

    Parameters
    ----------
    P : ndarray, shape (n, n)
        Posterior covariance [SI], symmetric.
    K : ndarray, shape (n, m)
        The gain applied.
    S : ndarray, shape (m, m)
        Innovation covariance H P Hᵀ + R [SI of the measurement, squared].
    """

    P: np.ndarray
    K: np.ndarray
    S: np.ndarray


def _checked(P, H, R):
    P = np.asarray(P, dtype=float)
    H = np.atleast_2d(np.asarray(H, dtype=float))
    R = np.atleast_2d(np.asarray(R, dtype=float))
    n, m = P.shape[0], H.shape[0]
    if P.shape != (n, n) or H.shape != (m, n) or R.shape != (m, m):
        raise ValueError(f"shapes do not match: P {P.shape}, H {H.shape}, R {R.shape}")
    return P, H, R


def optimal_gain(P, H, R):
    """The optimal (Kalman) gain and the innovation covariance.

    Parameters
    ----------
    P : array_like, shape (n, n)
        Prior covariance [SI].
    H : array_like, shape (m, n)
        Observation matrix.
    R : array_like, shape (m, m)
        Measurement-noise covariance, positive definite.

    Returns
    -------
    K : ndarray, shape (n, m)
        P Hᵀ S⁻¹, from a Cholesky solve of S (never an explicit inverse).
    S : ndarray, shape (m, m)
        H P Hᵀ + R, symmetrised.
    """
    P, H, R = _checked(P, H, R)
    PHt = P @ H.T
    S = H @ PHt + R
    S = 0.5 * (S + S.T)
    K = scipy.linalg.cho_solve(scipy.linalg.cho_factor(S, lower=True), PHt.T).T
    return K, S


def gain_update(P, H, R, K):
    """The Joseph-form posterior for a given (possibly suboptimal) gain.

    Parameters
    ----------
    P : array_like, shape (n, n)
        Prior covariance [SI].
    H : array_like, shape (m, n)
        Observation matrix.
    R : array_like, shape (m, m)
        Measurement-noise covariance.
    K : array_like, shape (n, m)
        The gain.

    Returns
    -------
    ndarray, shape (n, n)
        (I − K H) P (I − K H)ᵀ + K R Kᵀ, symmetrised.
    """
    P, H, R = _checked(P, H, R)
    K = np.asarray(K, dtype=float)
    if K.shape != (P.shape[0], H.shape[0]):
        raise ValueError(f"gain shape {K.shape} does not match P {P.shape} and H {H.shape}")
    A = np.eye(P.shape[0]) - K @ H
    out = A @ P @ A.T + K @ R @ K.T
    return 0.5 * (out + out.T)


def joseph_update(P, H, R):
    """One optimal measurement update in Joseph form.

    Parameters
    ----------
    P : array_like, shape (n, n)
        Prior covariance [SI].
    H : array_like, shape (m, n)
        Observation matrix (z = H x + v).
    R : array_like, shape (m, m)
        Measurement-noise covariance, positive definite.

    Returns
    -------
    Update
        Posterior P, gain K = P Hᵀ S⁻¹ and innovation covariance S = H P Hᵀ + R.
    """
    K, S = optimal_gain(P, H, R)
    return Update(P=gain_update(P, H, R, K), K=K, S=S)
