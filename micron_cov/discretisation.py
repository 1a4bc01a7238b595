"""Exact discretisation of linear stochastic systems (no model, no I/O).

For ``ẋ = F x + w`` with ``E[w(t) w(s)ᵀ] = Q_c δ(t − s)`` over a step Δt:

* the transition matrix ``Φ = expm(F Δt)``;
* the discrete noise ``Q_k = ∫₀^Δt Φ(τ) Q_c Φ(τ)ᵀ dτ`` (Eq. 3.3-5), by Van Loan's
  block exponential.

The states of an inertial error model differ in scale by many orders of
magnitude (10⁻⁸ rad/s drifts beside 10³ m positions), so both exponentials are
taken of a diagonally balanced matrix (:func:`scipy.linalg.matrix_balance`,
powers of two, hence exact) and transformed back.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "transition_matrix",
    "discrete_noise",
    "balanced_expm",
    "stacked_phi1",
    "lyapunov_residual",
    "reachability",
    "psd_factor",
    "sampling_factor",
    "PIVOT_TOLERANCE",
    "stiff_halvings",
]

#: Largest |λ(F)| Δt for which Van Loan's block exponential is taken in one piece.
#: Its ``expm(−F Δt)`` block grows as e^{|λ| Δt}, and ``Q_k = Φ E₁₂`` cancels that
#: growth, losing about |λ| Δt / ln 10 digits (all of them at β Δt = 60 for a
#: 1 s correlation time and a 60 s step).
STIFF_LIMIT = 1.0


def reachability(F):
    """Structural pattern of ``expm(F t)``: which states can drive which.

    Parameters
    ----------
    F : ndarray, shape (n, n)
        Dynamics matrix.

    Returns
    -------
    ndarray of bool, shape (n, n)
        ``reach[i, j]`` is True when state j reaches state i through a chain
        of non-zero entries of F (or i == j). Entries of Φ outside this
        pattern are exactly zero.
    """
    reach = (np.asarray(F) != 0) | np.eye(F.shape[0], dtype=bool)
    while True:
        grown = (reach.astype(float) @ reach.astype(float)) > 0
        if np.array_equal(grown, reach):
            return reach
        reach = grown


def _structural(phi, F):
    """Zero the entries of Φ that are structurally zero; unit rows for undriven states."""
    phi = np.where(reachability(F), phi, 0.0)
    constant = ~np.any(np.asarray(F) != 0, axis=1)  # ẋ_i = 0: row i of Φ is e_i
    phi[constant] = 0.0
    phi[constant, constant] = 1.0
    return phi


def balanced_expm(m):
    """Matrix exponential of a balanced similarity transform of ``m``.

    Parameters
    ----------
    m : ndarray, shape (n, n)
        Square matrix.

    Returns
    -------
    ndarray, shape (n, n)
        ``expm(m)``, computed as ``T expm(T⁻¹ m T) T⁻¹`` with a diagonal ``T``
        of powers of two.
    """
    if not np.any(m):
        return np.eye(m.shape[0])
    balanced, scale = _balance(m)
    from scipy.linalg import expm  # scipy.linalg costs 0.2 s to import: only where an exponential is taken

    e = expm(balanced)
    return e * scale[:, None] / scale[None, :]


def _balance(m):
    """Diagonal balancing by powers of two (LAPACK gebal, no permutation): the balanced matrix and the scales.

    This is what :func:`scipy.linalg.matrix_balance` computes, called directly:
    its scale factors stay floats, whereas matrix_balance casts them to int and
    warns once one exceeds 2**63 (a correlation time of 1e300 s needs 2**535).
    """
    from scipy.linalg.lapack import dgebal

    balanced, _, _, scale, info = dgebal(np.array(m, dtype=float, order="F"), scale=1, permute=0)
    if info != 0:  # pragma: no cover - LAPACK reports only an illegal argument
        raise ValueError(f"balancing failed (dgebal info {info})")
    return balanced, scale


#: Taylor degree of :func:`stacked_phi1` and the largest balanced 1-norm it takes unscaled:
#: the remainder Σ_{k>14} 0.5^k/(k+1)! is 1.5e-18, below the unit round-off.
PHI1_DEGREE, PHI1_NORM = 14, 0.5


def stacked_phi1(stack):
    """``e^A`` and ``φ₁(A) = Σ_k A^k/(k+1)! = ∫₀¹ e^{As} ds`` of a stack of matrices, the stack at once.

    One diagonal balancing (powers of two, :func:`_balance` of ``Σ|A_j|``) serves the stack;
    φ₁ of the balanced matrices scaled by ``2^-s`` (largest 1-norm ≤ :data:`PHI1_NORM`) is
    their Taylor polynomial of degree :data:`PHI1_DEGREE` (Paterson–Stockmeyer, six
    products), ``e^A = I + A φ₁(A)``, and each of the s doublings is
    ``φ₁(2A) = φ₁(A) (e^A + I)/2``, ``e^{2A} = (e^A)²``. φ₁ gives the response to a
    constant input over a step: ``expm([[A, B], [0, 0]]) = [[e^A, φ₁(A) B], [0, I]]``.

    Parameters
    ----------
    stack : ndarray, shape (k, n, n)
        Matrices (their entries multiplied by the step, dimensionless).

    Returns
    -------
    expA : ndarray, shape (k, n, n)
        ``e^A`` of each.
    phi1 : ndarray, shape (k, n, n)
        ``φ₁(A)`` of each.
    """
    a = np.asarray(stack, float)
    eye = np.eye(a.shape[-1])
    total = np.sum(np.abs(a), axis=0)
    if not np.any(total):
        ones = np.broadcast_to(eye, a.shape).copy()
        return ones, ones.copy()
    scale = _balance(total)[1]
    ratio = scale[None, :] / scale[:, None]  # powers of two: T⁻¹ A T entry by entry, exactly
    b = a * ratio
    norm = float(np.max(np.sum(np.abs(b), axis=-2)))
    s = 0 if norm <= PHI1_NORM else int(np.ceil(np.log2(norm / PHI1_NORM)))
    b *= 2.0**-s
    factorial = np.cumprod(np.arange(1.0, PHI1_DEGREE + 2.0))
    phi = _polynomial(b, 1.0 / factorial)  # coefficients 1/(k+1)!
    e = eye + b @ phi
    for _ in range(s):
        phi = 0.5 * (phi + phi @ e)
        e = e @ e
    back = ratio.T
    return e * back, phi * back


def _polynomial(a, c):
    """``Σ_k c_k A^k`` of a stack A by Paterson–Stockmeyer (about 2√deg products)."""
    d = len(c) - 1
    p = max(1, int(round(np.sqrt(d))))
    powers = [np.broadcast_to(np.eye(a.shape[-1]), a.shape), a]
    while len(powers) <= p:
        powers.append(powers[-1] @ a)
    r = d // p
    x = sum(c[r * p + j] * powers[j] for j in range(d - r * p + 1))
    for i in range(r - 1, -1, -1):
        x = sum(c[i * p + j] * powers[j] for j in range(p)) + powers[p] @ x
    return x


def transition_matrix(F, dt):
    """Transition matrix of a time-invariant system over one step.

    Parameters
    ----------
    F : ndarray, shape (n, n) [1/s]
        Dynamics matrix.
    dt : float [s]
        Step.

    Returns
    -------
    ndarray, shape (n, n)
        ``Φ = expm(F Δt)``.
    """
    F = np.asarray(F, float)
    return _structural(balanced_expm(F * dt), F)


def discrete_noise(F, Qc, dt):
    """Transition matrix and discrete process noise by Van Loan's method.

    Parameters
    ----------
    F : ndarray, shape (n, n) [1/s]
        Dynamics matrix.
    Qc : ndarray, shape (n, n) [state²/s]
        Spectral density of the white noise driving the states.
    dt : float [s]
        Step.

    Returns
    -------
    Phi : ndarray, shape (n, n)
        ``expm(F Δt)``.
    Qk : ndarray, shape (n, n) [state²]
        ``∫₀^Δt Φ(τ) Q_c Φ(τ)ᵀ dτ``, symmetric.

    Notes
    -----
    With ``M = [[−F, Q_c], [0, Fᵀ]] Δt`` and ``E = expm(M)``,
    ``Φ = E₂₂ᵀ`` and ``Q_k = Φ E₁₂`` (Van Loan 1978).
    """
    F = np.asarray(F, float)
    Qc = np.asarray(Qc, float)
    n = F.shape[0]
    if not np.any(Qc):
        return transition_matrix(F, dt), np.zeros((n, n))
    halvings = stiff_halvings(F, dt)
    if halvings:
        return _doubled_noise(F, Qc, dt, halvings)
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = -F * dt
    m[:n, n:] = Qc * dt
    m[n:, n:] = F.T * dt
    e = balanced_expm(m)
    phi = _structural(e[n:, n:].T, F)
    qk = phi @ e[:n, n:]
    return phi, 0.5 * (qk + qk.T)


def lyapunov_residual(F, Qc, Phi, Qk):
    """Residual of the identity ``F Q_k + Q_k Fᵀ + Q_c = Φ Q_c Φᵀ``.

    Parameters
    ----------
    F : ndarray, shape (n, n) [1/s]
        Dynamics matrix.
    Qc : ndarray, shape (n, n)
        Noise spectral density.
    Phi : ndarray, shape (n, n)
        Transition matrix over the step.
    Qk : ndarray, shape (n, n)
        Discrete noise over the step.

    Returns
    -------
    ndarray, shape (n, n)
        ``F Q_k + Q_k Fᵀ + Q_c − Φ Q_c Φᵀ`` (zero for an exact ``Q_k``).
    """
    return F @ Qk + Qk @ F.T + Qc - Phi @ Qc @ Phi.T


def stiff_halvings(F, dt):
    """How many times to halve a step so that Van Loan's method keeps its digits.

    Parameters
    ----------
    F : ndarray, shape (n, n) [1/s]
        Dynamics matrix.
    dt : float [s]
        Step.

    Returns
    -------
    int
        Smallest ``s >= 0`` with ``max |λ(F)| Δt / 2**s <= STIFF_LIMIT``.
    """
    if not np.any(F):
        return 0
    balanced = _balance(F)[0]
    radius = float(np.max(np.abs(np.linalg.eigvals(balanced)))) * abs(dt)
    if not np.isfinite(radius) or radius <= STIFF_LIMIT:
        return 0
    return int(np.ceil(np.log2(radius / STIFF_LIMIT)))


def _doubled_noise(F, Qc, dt, halvings):
    """Φ and Q_k over ``dt`` from ``dt / 2**halvings`` by doubling: ``Q_2h = Φ_h Q_h Φ_hᵀ + Q_h``.

    Every doubling adds two PSD terms, so nothing cancels however stiff F is.
    """
    phi, qk = discrete_noise(F, Qc, dt / 2.0**halvings)
    for _ in range(halvings):
        qk = phi @ qk @ phi.T + qk
        qk = 0.5 * (qk + qk.T)
        phi = phi @ phi
    return phi, qk


def psd_factor(m, rtol=0.0, negative_tolerance=1e-9):
    """A factor ``L`` with ``L Lᵀ = M`` for a symmetric PSD, possibly singular, badly scaled ``M``.

    The eigen-decomposition is taken of the correlation matrix ``D⁻¹ M D⁻¹``
    (``D = √diag M``), so states whose scales differ by many decades are all
    factored to full relative precision. Eigenvalues at or below ``rtol``
    times the largest are dropped (rank deficiency), round-off negatives with
    them, so the factor of a rank-deficient matrix stays narrow.

    Parameters
    ----------
    m : ndarray, shape (n, n) [SI²]
        Covariance.
    rtol : float [-]
        Relative eigenvalue cut-off (0 keeps every positive eigenvalue).
    negative_tolerance : float [-] or None
        Largest negative eigenvalue of the correlation matrix accepted as round-off.
        None for a matrix the program computed itself: negative variances and
        eigenvalues are then taken as round-off and dropped, never an error.

    Returns
    -------
    ndarray, shape (n, k) [SI]
        ``L``; ``k`` is the numerical rank (0 for ``M = 0``).

    Raises
    ------
    ValueError
        If ``M`` has a negative variance or a clearly negative eigenvalue.
    """
    n, keep, d, c = _correlation(m, negative_tolerance)
    if c is None:
        return np.zeros((n, 0))
    w, v = np.linalg.eigh(c)
    if negative_tolerance is not None and w[0] < -negative_tolerance:
        raise ValueError(f"covariance is not positive semidefinite (scaled eigenvalue {w[0]:.2e})")
    big = w > max(rtol * w[-1], 0.0)
    out = np.zeros((n, int(np.count_nonzero(big))))
    out[keep] = d[:, None] * v[:, big] * np.sqrt(w[big])
    return out


def _correlation(m, negative_tolerance):
    # The symmetrised M as its correlation matrix C = D⁻¹ M D⁻¹ over the states of positive variance:
    # (n, their mask, D, C), C None when no state has any.
    m = np.asarray(m, float)
    m = 0.5 * (m + m.T)
    diag = np.diag(m)
    if negative_tolerance is not None and np.any(diag < 0.0):
        raise ValueError("covariance has a negative variance")
    keep = diag > 0.0
    if not np.any(keep):
        return m.shape[0], keep, None, None
    d = np.sqrt(diag[keep])
    return m.shape[0], keep, d, m[np.ix_(keep, keep)] / np.outer(d, d)


def sampling_factor(m, rtol=0.0, negative_tolerance=1e-9):
    """The factor ``L`` (``L Lᵀ = M``) that turns standard normal draws into samples of a PSD ``M``.

    ``M`` is factored as its correlation matrix ``C = D⁻¹ M D⁻¹`` (``D = √diag M``),
    so states whose scales differ by many decades are all factored to full
    relative precision, by the Cholesky algorithm in the states' own order
    (no pivoting). Column ``j`` of the factor is state ``j``'s part of ``M`` not
    explained by the states before it; its pivot ``d_j`` (that residual
    variance as a fraction of the state's own, between 0 and 1) decides:

    * ``d_j >`` :data:`PIVOT_TOLERANCE` (or ``rtol``, the larger): the column is kept;
    * otherwise the state is fixed by the states before it (a singular ``M``:
      rank deficiency, or round-off of a zero) and the column is dropped, which
      leaves out at most that fraction of its variance.

    The factor is lower trapezoidal, so it is a continuous function of ``M``
    wherever no pivot crosses the tolerance: the same ``M`` to round-off
    gives the same ``L`` to round-off, and so the same samples ``L z`` from
    the same draws ``z``, whatever the BLAS kernel.
    (An eigen-factor, :func:`psd_factor`, is not: its basis turns freely inside
    an eigenspace of repeated eigenvalues with the last bit of ``M``.) States of
    zero variance get zero rows.

    Where ``M`` is singular, a dropped pivot ``d_j`` leaves out ``d_j`` of state
    ``j``'s variance and at most ``√d_j`` of its correlations with later states;
    use :func:`psd_factor` where only ``L Lᵀ`` matters (a budget, a factored
    covariance): its truncation is smaller (eigenvalues below ``rtol`` of the
    largest) and its basis does not show.

    Parameters
    ----------
    m : ndarray, shape (n, n) [SI²]
        Covariance.
    rtol : float [-]
        Smallest pivot kept, as a fraction of the state's variance; at least
        :data:`PIVOT_TOLERANCE`, which is far above the round-off of a pivot
        (about ``n ε`` ≈ 1e-14).
    negative_tolerance : float [-] or None
        Largest negative eigenvalue of the correlation matrix accepted as round-off.
        None for a matrix the program computed itself: negative variances and
        eigenvalues are then taken as round-off and dropped, never an error.

    Returns
    -------
    ndarray, shape (n, k) [SI]
        ``L``; ``k`` is the number of pivots kept, the numerical rank (0 for ``M = 0``).

    Raises
    ------
    ValueError
        If ``M`` has a negative variance or a clearly negative eigenvalue.
    """
    n, keep, d, c = _correlation(m, negative_tolerance)
    if c is None:
        return np.zeros((n, 0))
    tol = max(float(rtol), PIVOT_TOLERANCE)
    low = _full_rank_cholesky(c, tol)
    if low is None:
        if negative_tolerance is not None:
            w0 = float(np.linalg.eigvalsh(c)[0])
            if w0 < -negative_tolerance:
                raise ValueError(f"covariance is not positive semidefinite (scaled eigenvalue {w0:.2e})")
        low = _thresholded_cholesky(c, tol)
    out = np.zeros((n, low.shape[1]))
    out[keep] = d[:, None] * low
    return out


#: Smallest pivot of :func:`sampling_factor` kept, as a fraction of the state's variance [-]: a hundred
#: times the round-off of a pivot of a 45-state correlation matrix (``n ε`` ≈ 1e-14), so that
#: round-off never decides whether a column is kept.
PIVOT_TOLERANCE = 1e-12


def _full_rank_cholesky(c, tol):
    # LAPACK's Cholesky when every pivot clears tol; None when one does not (or C is singular).
    from scipy.linalg import LinAlgError, cholesky

    try:
        low = cholesky(c, lower=True, check_finite=False)
    except LinAlgError:
        return None
    return low if np.min(np.diag(low)) ** 2 > tol else None


def _thresholded_cholesky(c, tol):
    # Left-looking Cholesky in the states' order; a pivot at or below tol drops its column.
    n = c.shape[0]
    low = np.zeros((n, n))
    k = 0
    for j in range(n):
        row = low[j, :k]
        pivot = c[j, j] - row @ row
        if pivot <= tol:
            continue
        low[j:, k] = (c[j:, j] - low[j:, :k] @ row) / np.sqrt(pivot)
        k += 1
    return low[:, :k]
