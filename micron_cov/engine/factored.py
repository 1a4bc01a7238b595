"""The factored covariance ``P = Ψ P_raw Ψᵀ + M`` and the doubling kernels that push it.

The propagated covariance is kept in factored form, which is exact for the
linear error models of micron-cov::

    P(t) = Ψ(t) P_raw Ψ(t)ᵀ + M(t)

* ``Ψ = ∂x/∂r`` (n × 29) carries the raw random constants ``r`` with their
  covariance ``P_raw`` (diagonal for independent sources, rule R5). It starts
  at ``G`` and moves as ``Ψ ← Φ Ψ``; at an attitude change ``Ψ ← T_x Ψ + T_r``.
* ``M`` is the Markov part: the steady-state start ``B Σ Bᵀ`` plus the
  accumulated discrete noise, ``M ← Φ M Φᵀ + Q_k``. It lives on the states the
  noise can reach (navigation errors and Markov states), a small subspace.

The factored form is PSD and symmetric by construction, carries the
augmented raw-constant covariance that an exact event remap needs and gives
the error budget of every source in the same pass. A run of equal steps of a
time-invariant model is pushed by doubling (``Ψ_{k+L} = Φ^L Ψ_k`` for a whole
block of k at once); between two recorded times only ``Φ^L`` and the
accumulated noise ``Q_L`` are needed (:func:`power_and_noise`, log2 L products).
"""

from __future__ import annotations

import numpy as np

from .. import sources as src
from ..discretisation import psd_factor, reachability
from ..errors import CovarianceError
from .checks import PSD_TOLERANCE, scaled_asymmetry

__all__ = [
    "raw_covariance",
    "markov_variances",
    "markov_starts",
    "markov_noise",
    "markov_start",
    "initial_covariance",
    "noise_subspace",
    "FactoredCovariance",
    "raw_factor",
    "doubling_psi",
    "doubling_m",
    "power_and_noise",
    "column_groups",
    "group_variances",
    "handoff_state",
]


# --- building blocks ---------------------------------------------------------


def raw_covariance(scenario, only=None):
    """Covariance of the raw constants (R5): diagonal of their σ².

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    only : frozenset of str, optional
        Keep these sources, zero the others.

    Returns
    -------
    ndarray, shape (29, 29) [SI²]
        ``P_raw``.
    """
    sig = np.array([s.sigma if only is None or s.name in only else 0.0 for s in src.constant_sources(scenario)])
    return np.diag(sig**2)


def markov_variances(scenario, only=None):
    """Steady-state variances and decay rates of the noise sources (the Van Loan pair of each).

    For the report's six Markov sources these are σ² and 1/T_c; for a white noise or a random
    walk of level N they are N²/2 and 1 s⁻¹, so that ``2 v β = N²`` in :func:`markov_noise`
    (:func:`micron_cov.sources.noise_parameters`); their start is :func:`markov_starts`.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    only : frozenset of str, optional
        Keep these sources, zero the others.

    Returns
    -------
    var : ndarray, shape (21,) [SI²]
        σ² of random drift N, E, D and random accelerometer x, y, z, then ``v`` of the IMU noise.
    beta : ndarray, shape (21,) [1/s]
        Inverse correlation times (1 s⁻¹ for a white noise or a random walk).
    """
    ms = src.markov_sources(scenario)
    var, beta, _ = src.noise_parameters(ms)
    return np.where([only is None or s.name in only for s in ms], var, 0.0), beta


def markov_starts(scenario, only=None):
    """Variances the noise sources start with along their directions: σ² of a Markov source
    (its steady state), 0 for a white noise or a random walk.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    only : frozenset of str, optional
        Keep these sources, zero the others.

    Returns
    -------
    ndarray, shape (21,) [SI²]
        ``v0`` of each source (:func:`micron_cov.sources.noise_parameters`).
    """
    ms = src.markov_sources(scenario)
    start = src.noise_parameters(ms)[2]
    return np.where([only is None or s.name in only for s in ms], start, 0.0)


def _used(b, w):
    """The report's columns and the IMU-noise columns of non-zero weight (so that a scenario
    without IMU noise sums exactly the products it summed before they existed)."""
    k = src.N_REPORT_MARKOV
    if b.shape[1] <= k or not np.any(w[k:]):
        return b[:, :k], w[:k]
    cols = np.r_[np.arange(k), k + np.flatnonzero(w[k:])]
    return b[:, cols], w[cols]


def markov_start(b, start):
    """``Σ v0_j b_j b_jᵀ``: the noise sources' part of P0 (zero for white noise and random walks).

    Parameters
    ----------
    b : ndarray, shape (n, k)
        Noise directions (a model's ``markov_map``, or some of its columns).
    start : ndarray, shape (k,) [SI²]
        :func:`markov_starts`.

    Returns
    -------
    ndarray, shape (n, n)
        The start covariance.
    """
    b, w = _used(b, np.asarray(start, float))
    return (b * w) @ b.T


def markov_noise(b, var, beta):
    """Spectral density of the Markov driving noise, ``Σ 2σ²β b bᵀ``.

    Parameters
    ----------
    b : ndarray, shape (n, k)
        Noise directions (white noise straight on ψ or δv, the others on their states).
    var : ndarray, shape (k,) [SI²]
        Steady-state variances (N²/2 for a white noise or a random walk).
    beta : ndarray, shape (k,) [1/s]
        Decay rates (1 s⁻¹ for a white noise or a random walk).

    Returns
    -------
    ndarray, shape (n, n)
        ``Q_c``.
    """
    b, w = _used(b, 2.0 * var * beta)
    return (b * w) @ b.T


def initial_covariance(model, scenario, p_raw, markov_var):
    """P0 = G P_raw Gᵀ + B Σ Bᵀ at the initial attitude.

    Parameters
    ----------
    model : model object
        From :func:`micron_cov.models.build_model`.
    scenario : Scenario
        The scenario.
    p_raw : ndarray, shape (29, 29)
        Raw-constant covariance.
    markov_var : ndarray, shape (k,)
        Start variances of the noise sources (:func:`markov_starts`; for the report's six
        Markov sources their steady-state variances).

    Returns
    -------
    ndarray, shape (n, n)
        P0.
    """
    g = model.initial_map(scenario.C_ML, 0.0)
    b = model.markov_map(scenario.C_ML)
    markov_var = np.asarray(markov_var, float)
    if markov_var.size < b.shape[1]:
        markov_var = np.r_[markov_var, np.zeros(b.shape[1] - markov_var.size)]
    return g @ p_raw @ g.T + markov_start(b, markov_var)


def noise_subspace(F, Qc):
    """States that the white noise can reach (structural controllability).

    Parameters
    ----------
    F : ndarray, shape (n, n)
        Dynamics matrix.
    Qc : ndarray, shape (n, n)
        Noise spectral density.

    Returns
    -------
    ndarray of int
        Sorted indices closed under ``F``: no state outside is driven from inside.
    """
    reach = np.abs(np.diag(Qc)) > 0
    reach |= np.any(Qc != 0, axis=0)
    adjacency = F != 0
    while True:
        grown = reach | np.any(adjacency[:, reach], axis=1)
        if np.array_equal(grown, reach):
            return np.flatnonzero(reach)
        reach = grown


def doubling_psi(phi, psi0, k):
    """``Ψ_j = Φ^j Ψ_0`` for j = 1..k as an (n, k, c) array, by doubling.

    Each pass multiplies the filled block by ``Φ^filled`` in one matrix
    product, so k steps cost log2(k) products of growing width.

    Parameters
    ----------
    phi : ndarray, shape (n, n)
        Transition matrix of one step.
    psi0 : ndarray, shape (n, c)
        Start.
    k : int
        Steps.

    Returns
    -------
    ndarray, shape (n, k, c)
        ``Φ^j Ψ_0`` for j = 1..k.
    """
    n, c = psi0.shape
    stack = np.empty((n, k * c))
    stack[:, :c] = phi @ psi0
    filled, power = 1, phi
    while filled < k:
        take = min(filled, k - filled)
        stack[:, filled * c : (filled + take) * c] = power @ stack[:, : take * c]
        filled += take
        if filled < k:
            power = power @ power
    return stack.reshape(n, k, c)


def column_groups(phi, psi, active):
    """Group the columns of Ψ by the states each can ever reach under Φ.

    Parameters
    ----------
    phi : ndarray, shape (n, n)
        Transition matrix (its sparsity pattern is what matters).
    psi : ndarray, shape (n, c)
        Current sensitivities to the raw constants.
    active : ndarray of bool, shape (c,)
        Columns to propagate (sources with non-zero σ).

    Returns
    -------
    list of (ndarray, ndarray)
        ``(rows, cols)``: ``Ψ[rows, cols]`` moves as ``Φ[rows, rows] Ψ[rows, cols]``
        and ``Ψ`` is zero outside ``rows`` in those columns, exactly.
    """
    reach = reachability(phi)
    groups = {}
    for j in np.flatnonzero(active):
        rows = np.flatnonzero(np.any(reach[:, psi[:, j] != 0], axis=1))
        groups.setdefault(tuple(rows), []).append(j)
    return [(np.array(rows, int), np.array(cols, int)) for rows, cols in groups.items() if rows]


def group_variances(stack, rows_cov):
    """Variance contributions of one column group's stack ``(r, L, c)`` → ``(L, r)``.

    Parameters
    ----------
    stack : ndarray, shape (r, L, c)
        Ψ rows of the group at L times.
    rows_cov : ndarray, shape (c,) or (c, c) [SI²]
        Diagonal of P_raw on the group's columns, or the block itself.

    Returns
    -------
    ndarray, shape (L, r) [SI²]
        Contributions to the variances.
    """
    if rows_cov.ndim == 1:
        return (stack**2 @ rows_cov).T
    return np.einsum("rlc,cd,rld->lr", stack, rows_cov, stack)


def doubling_m(phi, q, m0, k):
    """``M_j`` (``M ← Φ M Φᵀ + Q``) for j = 1..k as a (k, s, s) array, by doubling.

    Parameters
    ----------
    phi : ndarray, shape (s, s)
        Transition matrix of one step on the noise subspace.
    q : ndarray, shape (s, s)
        Discrete noise of one step.
    m0 : ndarray, shape (s, s)
        Start.
    k : int
        Steps.

    Returns
    -------
    ndarray, shape (k, s, s)
        M after 1 … k steps.
    """
    s = m0.shape[0]
    stack = np.empty((k, s, s))
    stack[0] = phi @ m0 @ phi.T + q
    filled, power, qpow = 1, phi, q
    while filled < k:
        take = min(filled, k - filled)
        left = (power @ stack[:take].transpose(1, 0, 2).reshape(s, take * s)).reshape(s, take, s)
        right = np.ascontiguousarray(left.transpose(1, 0, 2)).reshape(take * s, s) @ power.T
        stack[filled : filled + take] = right.reshape(take, s, s) + qpow
        filled += take
        if filled < k:
            qpow = power @ qpow @ power.T + qpow
            power = power @ power
    return stack


def power_and_noise(phi, q, steps):
    """``Φ^L`` and the noise ``Q_L`` accumulated over L equal steps, in about 2 log2 L products.

    ``M ← Φ M Φᵀ + Q`` applied L times equals ``M ← Φ^L M Φ^Lᵀ + Q_L``. Powers
    of two come from the doubling recursion ``Φ^{2a} = Φ^a Φ^a``,
    ``Q_{2a} = Φ^a Q_a Φ^aᵀ + Q_a``; the binary digits of L are joined by
    ``Φ_{a+b} = Φ^b Φ^a``, ``Q_{a+b} = Φ^b Q_a Φ^bᵀ + Q_b``.

    Parameters
    ----------
    phi : ndarray, shape (s, s)
        One step's transition matrix.
    q : ndarray, shape (s, s) or (B, s, s)
        One step's discrete noise (or a stack of them, one per source).
    steps : int
        L, at least 1.

    Returns
    -------
    phi_l : ndarray, shape (s, s)
        ``Φ^L``.
    q_l : ndarray, like ``q``
        ``Q_L``, symmetrised.
    """
    if steps == 1:
        return phi, q
    acc_phi = acc_q = None
    power, qpow, left = phi, q, int(steps)
    while left:
        if left & 1:
            if acc_phi is None:
                acc_phi, acc_q = power, qpow
            else:
                acc_q = power @ acc_q @ power.T + qpow
                acc_phi = power @ acc_phi
        left >>= 1
        if left:
            qpow = power @ qpow @ power.T + qpow
            power = power @ power
    return acc_phi, 0.5 * (acc_q + np.swapaxes(acc_q, -1, -2))


class FactoredCovariance:
    """Factored covariance ``Ψ P_raw Ψᵀ + M`` (see the module docstring).

    Parameters
    ----------
    psi : ndarray, shape (n, 29)
        Sensitivities to the raw constants.
    p_raw : ndarray, shape (29, 29) [SI²]
        Raw-constant covariance; a non-diagonal one is carried as ``Ψ L`` with ``L Lᵀ = P_raw``.
    m : ndarray, shape (s, s) [SI²]
        Markov part on the noise subspace.
    idx : ndarray of int, shape (s,)
        The noise subspace (:func:`noise_subspace`).
    """

    def __init__(self, psi, p_raw, m, idx):
        self.psi, self.p_raw, self.m, self.idx = psi, p_raw, m, idx
        self.factor = None
        d = np.diag(p_raw)
        self.diag_raw = d.copy() if np.array_equal(p_raw, np.diag(d)) else None
        if self.diag_raw is None:
            # correlated raw constants: carry Ψ L with P_raw = L Lᵀ, so that every variance is a
            # sum of squares (a shared realisation makes some states cancel to exactly zero)
            self.factor = raw_factor(p_raw)
            self.psi = psi @ self.factor
            self.p_raw = np.eye(self.factor.shape[1])
            self.diag_raw = np.ones(self.factor.shape[1])

    def variances(self, psi_stack, m_stack):
        """Diagonals for stacks of Ψ and M.

        Parameters
        ----------
        psi_stack : ndarray, shape (n, L, c)
            Ψ at L times.
        m_stack : ndarray, shape (L, s, s) [SI²]
            M at the same times.

        Returns
        -------
        ndarray, shape (L, n) [SI²]
            Variances.
        """
        if self.diag_raw is not None:
            var = np.einsum("nlc,c->ln", psi_stack**2, self.diag_raw)
        else:
            var = np.einsum("nlc,cd,nld->ln", psi_stack, self.p_raw, psi_stack)
        var[:, self.idx] += np.einsum("lii->li", m_stack)
        return var

    def current_variances(self):
        """Diagonal of the current P, shape (n,)."""
        return self.variances(self.psi[:, None, :], self.m[None])[0]

    def covariance(self):
        """Full P (n × n) and its asymmetry before symmetrising, as a correlation (see :func:`scaled_asymmetry`)."""
        p = self.psi @ self.p_raw @ self.psi.T
        p[np.ix_(self.idx, self.idx)] += self.m
        return 0.5 * (p + p.T), scaled_asymmetry(p)

    def remap(self, t_x, t_r):
        """Apply an attitude-change map ``x ← T_x x + T_r r``.

        Parameters
        ----------
        t_x : ndarray, shape (n, n)
            Map of the states.
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.
        """
        self.psi = t_x @ self.psi + (t_r if self.factor is None else t_r @ self.factor)
        t_s = t_x[np.ix_(self.idx, self.idx)]
        m = t_s @ self.m @ t_s.T
        self.m = 0.5 * (m + m.T)


def raw_factor(p_raw):
    """``L`` with ``L Lᵀ = P_raw`` (:func:`~micron_cov.discretisation.psd_factor`).

    Parameters
    ----------
    p_raw : ndarray, shape (29, 29) [SI²]
        Raw-constant covariance.

    Returns
    -------
    ndarray, shape (29, k)
        The factor.

    Raises
    ------
    CovarianceError
        If ``p_raw`` is not positive semi-definite.
    """
    try:
        return psd_factor(p_raw, 0.0, PSD_TOLERANCE)
    except ValueError as exc:
        raise CovarianceError(0.0, f"p_raw is not positive semi-definite ({exc})") from None


def handoff_state(joint, n, idx):
    """The factored covariance of a run that starts from a joint ``P_z`` of ``[x; r]`` (an alignment's final one).

    ``P_z = L Lᵀ`` is carried as ``Ψ₀ = L_x`` (the state rows of L), the raw constants ``r = L_r ξ``
    (so that an attitude change ``x ← T_x x + T_r r`` remaps with ``T_r L_r``) and ``M₀ = 0``: the
    Markov states' covariance at the start, and its correlation with the others, are inside ``L_x``;
    M holds only the noise that drives them after it.

    Parameters
    ----------
    joint : ndarray, shape (n + 29, n + 29) [SI²]
        Covariance of ``[x; r]`` at the start.
    n : int
        Number of model states.
    idx : ndarray of int, shape (s,)
        The run's noise subspace.

    Returns
    -------
    FactoredCovariance
        ``Ψ = L_x``, raw factor ``L_r`` (for ``T_r``), ``P_raw = I``, ``M = 0``.
    """
    factor = raw_factor(joint)
    state = FactoredCovariance(factor[:n].copy(), np.eye(factor.shape[1]), np.zeros((idx.size, idx.size)), idx)
    state.factor = factor[n:].copy()
    return state
