"""Measurement updates of a covariance: the Joseph form (docs/aided.md).

Pure numerics: no model, no scenario, no I/O. A measurement ``z = H x + v`` with
``v ~ N(0, R)`` updates the error covariance P by a gain K as

    P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ

which holds for any gain (the Joseph form); the optimal gain is
``K = P Hᵀ S⁻¹`` with the innovation covariance ``S = H P Hᵀ + R``. The form is a sum of
two symmetric PSD terms, so P⁺ stays symmetric and PSD to round-off however often it is
applied; the result is symmetrised once more to remove the last round-off asymmetry.

:func:`step_and_update` joins one propagation step ``P⁻ = Φ P Φᵀ + Q`` and the update
that follows it: ``P⁺ = M P Mᵀ + A Q Aᵀ + K R Kᵀ`` with ``A = I − K H``, ``M = A Φ``,
the same Joseph form of the same P⁻ (``A P⁻ Aᵀ + K R Kᵀ``) without forming P⁻: two
products of the size of P instead of four, which is what an update after every step costs.

An aided run's frequent updates are applied in the two-stage form of
:mod:`micron_cov.engine.two_stage` (the same Joseph form on the bias-free filter).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

__all__ = ["Update", "joseph_update", "gain_update", "optimal_gain", "step_and_update"]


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
        P Hᵀ S⁻¹, from a Cholesky solve of S Kᵀ = H P (never an explicit inverse).
    S : ndarray, shape (m, m)
        H P Hᵀ + R, symmetrised.

    Raises
    ------
    numpy.linalg.LinAlgError
        If S is not positive definite (R positive definite rules that out).
    """
    return _gain(*_checked(P, H, R))


def _gain(P, H, R):
    PHt = P @ H.T
    S = H @ PHt + R
    S = 0.5 * (S + S.T)
    return _solved(S, PHt), S


_DPOSV = None  # LAPACK's dposv, imported at the first solve (scipy is a heavy import)


def _solved(S, B):
    """K = B S⁻¹ from a Cholesky solve of S Kᵀ = Bᵀ (S symmetric positive definite)."""
    global _DPOSV
    if _DPOSV is None:
        _DPOSV = lapack.dposv
    _, kt, info = _DPOSV(S, B.T)
    if info != 0:
        raise np.linalg.LinAlgError(f"innovation covariance not positive definite (LAPACK dposv info {info})")
    return np.ascontiguousarray(kt.T)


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
    return _joseph(P, H, R, K)


def _joseph(P, H, R, K):
    A = -(K @ H)
    A.flat[:: A.shape[0] + 1] += 1.0  # I − K H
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
    P, H, R = _checked(P, H, R)
    K, S = _gain(P, H, R)
    return Update(P=_joseph(P, H, R, K), K=K, S=S)


def step_and_update(P, phi, q, H, R, idx=None):
    """One step ``P⁻ = Φ P Φᵀ + Q`` and the optimal Joseph update of P⁻, without forming P⁻.

    Parameters
    ----------
    P : array_like, shape (n, n)
        Covariance at the start of the step [SI].
    phi : array_like, shape (n, n)
        Transition matrix of the step.
    q : array_like, shape (n, n), or (s, s) with ``idx``
        Discrete noise of the step [SI]; with ``idx`` only its block on those states (zero elsewhere).
    H : array_like, shape (m, n)
        Observation matrix at the end of the step.
    R : array_like, shape (m, m)
        Measurement-noise covariance, positive definite.
    idx : ndarray of int, shape (s,), optional
        The states the noise reaches (default all).

    Returns
    -------
    Update
        ``P`` = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ (symmetrised), ``K`` = P⁻ Hᵀ S⁻¹,
        ``S`` = H P⁻ Hᵀ + R.
    """
    P, H, R = _checked(P, H, R)
    phi = np.asarray(phi, dtype=float)
    idx = np.arange(P.shape[0]) if idx is None else np.asarray(idx)
    q = np.asarray(q, dtype=float)
    h_phi = H @ phi
    h_s = H[:, idx]
    B = phi @ (P @ h_phi.T)  # Φ P Φᵀ Hᵀ
    B[idx] += q @ h_s.T  # + Q Hᵀ: P⁻ Hᵀ
    S = H @ B + R
    S = 0.5 * (S + S.T)
    K = _solved(S, B)
    M = phi - K @ h_phi  # (I − K H) Φ
    A_s = -(K @ h_s)  # (I − K H)[:, idx]
    A_s[idx, np.arange(idx.size)] += 1.0
    out = M @ P @ M.T + A_s @ q @ A_s.T + K @ R @ K.T
    return Update(P=0.5 * (out + out.T), K=K, S=S)
