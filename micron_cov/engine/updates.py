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

:func:`sparse_joseph_update` is the same Joseph form for an H that touches a few columns only
(every measurement of docs/aided.md: at most four), with ``B = P Hᵀ`` (P's columns that H
picks): the Joseph form expanded into rank-m terms, ``P + E + Eᵀ`` with ``E = K (½ S Kᵀ − Bᵀ)``
(equal to it for any gain), O(n² m) and no n × n product.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Update", "joseph_update", "gain_update", "optimal_gain", "step_and_update", "sparse_joseph_update",
           "SelectionUpdate"]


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
        from scipy.linalg import lapack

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
    A.flat[::A.shape[0] + 1] += 1.0  # I − K H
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



def sparse_joseph_update(P, cols, h, R):
    """The optimal Joseph update for an H whose non-zero columns are ``cols``, in O(n² m).

    With ``B = P Hᵀ`` (P's columns that H picks) and ``S = H P Hᵀ + R``, the Joseph form
    expands, for any gain K, into ``(I − K H) P (I − K H)ᵀ + K R Kᵀ = P + E + Eᵀ`` with
    ``E = K (½ S Kᵀ − Bᵀ)``: rank-m terms, no n × n product. The sum ``P + (E + Eᵀ)`` is
    symmetric exactly when P is, and a gain's error δK enters it to second order only
    (the first-order terms ``−δK (Bᵀ − S Kᵀ)`` and their transpose vanish for the optimal
    K = B S⁻¹), which is what makes the Joseph form stable.

    Parameters
    ----------
    P : ndarray, shape (n, n)
        Prior covariance [SI], symmetric.
    cols : ndarray of int or slice
        The columns of H that are not zero.
    h : ndarray, shape (m, j), or None
        H on those columns (``H[:, cols]``); None when that block is the identity (H selects).
    R : ndarray, shape (m, m)
        Measurement-noise covariance [SI of the measurement, squared], positive definite.

    Returns
    -------
    Update
        ``P`` = (I − K H) P (I − K H)ᵀ + K R Kᵀ, ``K`` = P Hᵀ S⁻¹ (a Cholesky solve) and
        ``S`` = H P Hᵀ + R; equal to :func:`joseph_update` with the full H to round-off.
    """
    B = P[:, cols] if h is None else P[:, cols] @ h.T  # P Hᵀ
    S = (B[cols] if h is None else h @ B[cols]) + R
    kt = _solved(S, B).T  # Kᵀ, m × n
    half = S @ kt
    half *= 0.5
    half -= B.T  # ½ S Kᵀ − Bᵀ
    E = kt.T @ half
    E += E.T
    return Update(P=P + E, K=kt.T, S=S)


def _small_inverse(s):
    """Inverse of a symmetric positive-definite m × m matrix (m ≤ 3) given as nested lists, by cofactors.

    Raises numpy.linalg.LinAlgError when a leading principal minor is not positive.
    """
    if len(s) == 1:
        (a,), = s
        if not a > 0.0:
            raise np.linalg.LinAlgError("innovation covariance not positive definite (1 x 1)")
        return [[1.0 / a]]
    if len(s) == 2:
        (a, b), (c, d) = s
        det = a * d - b * c
        if not (a > 0.0 and det > 0.0):
            raise np.linalg.LinAlgError("innovation covariance not positive definite (2 x 2)")
        return [[d / det, -b / det], [-c / det, a / det]]
    (a, b, c), (d, e, f), (g, h, i) = s
    c00, c10, c20 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c00 + b * c10 + c * c20
    if not (a > 0.0 and a * e - b * d > 0.0 and det > 0.0):
        raise np.linalg.LinAlgError("innovation covariance not positive definite (3 x 3)")
    r = 1.0 / det
    return [[c00 * r, (c * h - b * i) * r, (b * f - c * e) * r],
            [c10 * r, (a * i - c * g) * r, (c * d - a * f) * r],
            [c20 * r, (b * g - a * h) * r, (a * e - b * d) * r]]


class SelectionUpdate:
    """The optimal Joseph update, in place, for an H that selects m ≤ 3 adjacent states.

    For ``H = [0 … I_m … 0]`` (columns ``lo … hi − 1``) ``B = P Hᵀ`` is a slice of P and
    ``S = P[lo:hi, lo:hi] + R``; the Joseph form is the rank-m correction
    ``P ← P + (E + Eᵀ)``, ``E = K (½ S Kᵀ − Bᵀ)``, ``K = B S⁻¹`` (as
    :func:`sparse_joseph_update`), with S inverted by cofactors and every n × n term written
    into buffers made once: about ten numpy calls an update. ``tests/test_aided.py`` holds it,
    in the aided run, to the dense path.

    Parameters
    ----------
    n : int
        Number of states.
    lo, hi : int
        The selected states ``lo … hi − 1`` (``hi − lo`` ≤ 3).
    R : ndarray, shape (m, m)
        Measurement-noise covariance [SI of the measurement, squared], positive definite.
    upper : bool
        Update only P's upper triangle, ``P + K h + hᵀ Kᵀ`` (h = ½ S Kᵀ − Bᵀ) in one BLAS
        ``dsyr2k``: the lower triangle is left as it was and the caller mirrors the upper one
        into it before P is read in full. P must be C-contiguous and its rows
        ``lo … hi − 1`` valid in full (the lower triangle may be stale elsewhere).
    """

    def __init__(self, n, lo, hi, R, upper=False):
        if not 1 <= hi - lo <= 3:
            raise ValueError(f"a selection of 1 to 3 states, not {hi - lo}")
        self.lo, self.hi, self.R, self.upper = lo, hi, np.asarray(R, dtype=float), upper
        self._e, self._sym = np.empty((n, n)), np.empty((n, n))
        if upper:
            from scipy.linalg import blas

            self._syr2k = blas.dsyr2k

    def __call__(self, P):
        """Update P (symmetric, shape (n, n)) in place; return ``(K, S)``.

        Parameters
        ----------
        P : ndarray, shape (n, n)
            Prior covariance [SI], symmetric; overwritten by the posterior (symmetric exactly).

        Returns
        -------
        K : ndarray, shape (n, m)
            The gain ``P Hᵀ S⁻¹``.
        S : ndarray, shape (m, m)
            ``H P Hᵀ + R``.
        """
        lo, hi = self.lo, self.hi
        bt = P[lo:hi]  # Bᵀ = H P: rows of P (P symmetric), contiguous
        S = P[lo:hi, lo:hi] + self.R
        kt = np.array(_small_inverse(S.tolist())) @ bt  # Kᵀ = S⁻¹ Bᵀ
        half = (0.5 * S) @ kt
        half -= bt  # ½ S Kᵀ − Bᵀ
        if self.upper:  # P's memory read as Fortran's is Pᵀ: its lower triangle is P's upper one
            self._syr2k(1.0, kt.T, half.T, beta=1.0, c=P.T, lower=1, overwrite_c=1)
            return kt.T, S
        e = np.matmul(kt.T, half, out=self._e)
        np.add(P, np.add(e, e.T, out=self._sym), out=P)
        return kt.T, S
