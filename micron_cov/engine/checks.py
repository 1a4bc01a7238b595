"""Validity checks of a propagated covariance: finite, symmetric, positive semi-definite.

Each state is judged on its own scale (the square root of the largest
variance it has had so far), so that a rad² attitude variance beside an m²
position variance, or a variance passing through zero, is not judged against
round-off of another state.
"""

from __future__ import annotations

import numpy as np

from ..errors import CovarianceError

__all__ = ["PSD_TOLERANCE", "CANCELLATION", "ROUND_OFF_VARIANCE", "CovarianceChecks", "scaled_asymmetry", "check_rows"]

#: Smallest eigenvalue of the correlation matrix accepted as PSD round-off [-].
PSD_TOLERANCE = 1e-9
#: Fraction of the summed term sizes below which a variance counts as cancelled to zero [-].
CANCELLATION = 1e-4
#: Variance [SI²] below which a state counts as unexcited: σ < 1e-20 in SI (2e-15 arcsec, 1e-20 m,
#: 1e-20 m/s) is far below any error a navigator has; a state with no σ of its own that an update
#: touches through round-off (a Joseph update leaves ±1e-46) is not judged against that round-off.
ROUND_OFF_VARIANCE = 1e-40


class CovarianceChecks:
    """Running PSD and symmetry diagnostics of the propagated covariance.

    Each state is scaled by the square root of the largest variance it has had
    so far, so that a state whose variance passes through zero (a product
    state whose RSA component vanishes) is judged against its own scale, not
    against round-off.
    """

    def __init__(self):
        self.min_eigenvalue = np.inf
        self.min_eigenvalue_time = 0.0
        self.symmetry_error = 0.0
        self.count = 0
        self.peak = None
        self.last_time = None

    def check(self, p, asym, t, floor=None):
        """Check one full covariance; raise :class:`CovarianceError` if invalid.

        Parameters
        ----------
        p : ndarray, shape (n, n) [SI²]
            The covariance (symmetrised).
        asym : float [-]
            Its asymmetry before symmetrising (:func:`scaled_asymmetry`).
        t : float [s]
            Time of ``p``.
        floor : ndarray, shape (n,) [SI²], optional
            Raises each state's scale to at least this value: a state whose
            variance cancels to zero between correlated sources is then judged
            against the size of the terms that cancel.
        """
        if not np.all(np.isfinite(p)):
            raise CovarianceError(t, "non-finite entries")
        d = np.diag(p)
        size = np.abs(d) if floor is None else np.maximum(np.abs(d), floor)
        self.peak = size if self.peak is None else np.maximum(self.peak, size)
        keep = self.peak > ROUND_OFF_VARIANCE
        if np.any(d[keep] < -PSD_TOLERANCE * self.peak[keep]):
            worst = int(np.argmin(np.where(keep, d / np.where(keep, self.peak, 1.0), 0.0)))
            raise CovarianceError(t, f"negative variance of state {worst}")
        scale = 1.0 / np.sqrt(self.peak[keep])
        kept = np.flatnonzero(keep)
        sub = p if kept.size == p.shape[0] else p.take(kept, 0).take(kept, 1)  # P[keep][:, keep]
        scaled = sub * scale[:, None] * scale[None, :]
        lam = float(np.linalg.eigvalsh(scaled)[0]) if keep.any() else 0.0
        if lam < -PSD_TOLERANCE:
            raise CovarianceError(t, f"not positive semi-definite (scaled eigenvalue {lam:.3e})")
        if lam < self.min_eigenvalue:
            self.min_eigenvalue, self.min_eigenvalue_time = lam, t
        self.symmetry_error = max(self.symmetry_error, asym)
        self.count += 1
        self.last_time = float(t)

    def summary(self):
        """Diagnostics for summary.json."""
        return {
            "psd": True,
            "min_scaled_eigenvalue": float(self.min_eigenvalue) if self.count else 0.0,
            "min_eigenvalue_time_s": float(self.min_eigenvalue_time),
            "symmetry_error": float(self.symmetry_error),
            "psd_checks": self.count,
            "psd_tolerance": PSD_TOLERANCE,
        }


def scaled_asymmetry(p):
    """Largest ``|P_ij − P_ji| / sqrt(P_ii P_jj)`` (states of zero variance left out).

    Measured on the correlation scale, so that an asymmetry between two attitude
    states (rad², ~1e-8) is not hidden behind the position variances (m², ~1e8).

    Parameters
    ----------
    p : ndarray, shape (n, n) [SI²]
        A covariance as computed, before symmetrising.

    Returns
    -------
    float [-]
        0 for an exactly symmetric P.
    """
    d = np.abs(np.diag(p))
    keep = d > 0
    if not keep.any():
        return 0.0
    scale = 1.0 / np.sqrt(d[keep])
    sub = p[np.ix_(keep, keep)] * scale[:, None] * scale[None, :]
    return float(np.max(np.abs(sub - sub.T)))


def check_rows(variance, grid, floor=None):
    """Every recorded variance finite and non-negative, one row per output time.

    Parameters
    ----------
    variance : ndarray, shape (N, n) [SI²]
        Recorded variance rows.
    grid : ndarray, shape (N,) [s]
        Output times.
    floor : ndarray, shape (n,) [SI²], optional
        Smallest scale of each state (see :meth:`CovarianceChecks.check`).

    Raises
    ------
    CovarianceError
        At the first output time with a non-finite or negative variance.
    """
    if variance.shape[0] != grid.shape[0]:
        raise AssertionError(f"recorded {variance.shape[0]} rows for {grid.shape[0]} output times")
    peak = np.max(np.abs(variance), axis=0) if np.all(np.isfinite(variance)) else np.inf
    if floor is not None:
        peak = np.maximum(peak, floor)
    bad = ~np.isfinite(variance) | ((variance < -PSD_TOLERANCE * peak) & (peak > ROUND_OFF_VARIANCE))
    if np.any(bad):
        k = int(np.argwhere(bad)[0][0])
        raise CovarianceError(float(grid[k]), "non-finite or negative variance")
