"""The exact linearised model (docs/model.md §4): raw constants as states, F(t) time-varying.

States (:data:`~micron_cov.states.EXACT_STATES`, 35): the nine navigation
errors in L, the 20 raw constants in their own frames (ε_B1^M, ε_B2^M,
δC_1^M, δC_2^M, δP_g, ∇_b^M, K^M, δh_R) and the Markov states (∇_r^M, ε_r^L).

F(t) follows docs/model.md §2 without the report's simplifications:

* ψ̇ = Aψ + C_M^L (D1 ε_B1 + D2 ε_B2) + δP_g g^L + P_g C_M^L ∇^M + ε_r^L, with
  D1, D2 the general redundant-axis drift maps (:func:`sensing.drift_maps`)
  and ∇^M = ∇_b + ∇_r + K f^M the total accelerometer error. The common
  terms pass through D1 + D2, which is the identity for any RSA pair
  (``D1 + D2 = I − γ1γ1ᵀ + γ1γ1ᵀ``), so they enter without γ.
* δv̇ = 2Aδv − ψ×f + δg + C_M^L (K f^M + ∇_b + ∇_r) + J1(t) δC_1 + J2(t) δC_2,
  J_i the ARO jacobians (:mod:`sensing`: physical projection through C_S^L
  plus the redundant-axis term, or the report's C_M^L resolution).
* the navigation block and the vertical channel of Appendix A from
  :mod:`navigation`, as in :mod:`micron45`; Markov states decay with their
  own correlation times.

γ_i^L(t) = expm(At) γ_i^L(0) and γ_i^M = C_L^M γ_i^L, so only the columns of
ε_B1, ε_B2, δC_1, δC_2 (rows ψ and δv) depend on t; F's block on the
navigation and Markov states is constant. Those columns are trigonometric
polynomials in Ωt of degree ≤ 4 (24-h period in the laboratory), which makes
the transition matrix exact in closed form (:class:`HarmonicTransition`):

    Φ(t + Δt, t) = e^{F_c Δt} + ∫₀^Δt e^{F_c(Δt−τ)} F_v(t + τ) dτ

(F = F_c + F_v(t); F_v's columns are constant states, whose rows of Φ are
identity rows, so the Duhamel series stops after one term). The harmonics
of F_v are taken by an FFT of F_v over one period and checked off-grid; the
integrals of each harmonic come from one block exponential. A 4th-order
Magnus step (:func:`magnus_transition`) is the independent check.

On a moving vehicle (``scenario.moving``, docs/model.md §7) F(t) is that of
§7 at the motion's point: ω, ρ(t), f^L(t), the earth model's gravity gradient,
C_M^L(t) = C_B^L(t) C_M^B, and the spin axes kept inertially fixed
(:class:`SpinAxes`); every block varies in time. Φ and Q_k then come from
4th-order Magnus substeps set by the body rate (:class:`MovingStep`), with
Q_k from the same Magnus step of Van Loan's augmented system.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm
from scipy.linalg.lapack import dgebal

from .. import sources as src
from ..discretisation import balanced_expm, reachability, stacked_phi1
from ..earth import earth_model
from ..frames import earth_rotation
from ..resources import Estimate, require_fit
from ..rotations import expm_skew, skew
from ..states import (
    ACC_BI_STATES_M,
    EX_ACC_BIAS,
    EX_ACC_RANDOM,
    EX_ACC_SF,
    EX_ALT,
    EX_ARO1,
    EX_ARO2,
    EX_DPG,
    EX_DRIFT_B1,
    EX_DRIFT_B2,
    EX_DRIFT_RANDOM,
    EXACT_STATES,
    N_NAV,
    POS,
    PSI,
    VEL,
)
from .imu_noise import ImuStates, add_imu_noise_columns
from .navigation import (
    NavigationInputs,
    gravity_gradients,
    loop_gains_of,
    markov_decay,
    markov_rates,
    navigation_block,
    vertical_loop,
)
from .sensing import (
    aro_projection_jacobians,
    aro_redundant_axis_jacobians,
    aro_report_jacobians,
    drift_maps,
    moving_couplings,
)

__all__ = [
    "Exact",
    "ARO_TERMS",
    "magnus_transition",
    "HarmonicTransition",
    "SpinAxes",
    "MovingStep",
    "magnus_generator",
    "magnus_transitions",
    "magnus_blocks",
    "common_balanced_expm",
    "DRIVEN",
    "MAGNUS_ANGLE",
    "MAGNUS_MAX_STEP",
    "SPIN_STEP",
]

N_STATES = 35
#: Columns of F that depend on t (bias drifts and ARO scale factors of both MESGs).
TV_COLS = np.arange(EX_DRIFT_B1.start, EX_ARO2.stop)
#: ARO terms the exact model can include (see :mod:`micron_cov.models.sensing`).
ARO_TERMS = ("projection", "redundant_axis", "report")
_R = src.CONSTANT_INDEX
#: Samples per period for the harmonic fit: exact for degree ≤ 7 (F_v has degree ≤ 4).
_N_SAMPLES = 16
#: Largest rotation of the case per Magnus substep on a moving vehicle [rad] (docs/model.md §7).
MAGNUS_ANGLE = 0.1
#: Longest Magnus substep on a moving vehicle [s] (bounds the slow navigation-block variation).
MAGNUS_MAX_STEP = 10.0
_C1, _C2 = 0.5 - np.sqrt(3.0) / 6.0, 0.5 + np.sqrt(3.0) / 6.0
_BATCH = 128  # Magnus substeps whose F(t) is built at once (their stacks, ~1.3 MB, stay in cache)
#: Longest interval of the spin-axis grid [s] (:class:`SpinAxes`).
SPIN_STEP = 2.0
#: The Markov states (contiguous, after the raw constants), whose rows of F are their decay alone.
_MARKOV = slice(EX_ACC_RANDOM.start, EX_DRIFT_RANDOM.stop)
#: The raw constants (zero rows of F), between the navigation and the Markov states.
_CONSTANT = slice(N_NAV, EX_ACC_RANDOM.start)
_UNIT_CONSTANTS = np.diag(np.isin(np.arange(N_STATES), np.arange(_CONSTANT.start, _CONSTANT.stop)).astype(float))
#: The states whose rows of F are not zero: navigation errors and Markov states (the noise reaches no others).
DRIVEN = np.r_[np.arange(N_NAV), np.arange(_MARKOV.start, _MARKOV.stop)]


def _layout(n):
    """(Markov slice, DRIVEN, unit rows of the constants) of an n-state exact model: 35, or more
    with the IMU noise's own states after ε_r (ε_w, ε_bi, ∇_bi: diagonal rows of F, Markov-like)."""
    if n == N_STATES:
        return _MARKOV, DRIVEN, _UNIT_CONSTANTS
    markov = slice(_MARKOV.start, n)
    return (
        markov,
        np.r_[np.arange(N_NAV), np.arange(markov.start, n)],
        np.diag(np.r_[np.zeros(N_NAV), np.ones(_CONSTANT.stop - N_NAV), np.zeros(n - _CONSTANT.stop)]),
    )


def magnus_transition(dynamics, t, dt, substeps=1):
    """Φ(t + Δt, t) of ẋ = F(t)x by the 4th-order Magnus method (two Gauss–Legendre points).

    Parameters
    ----------
    dynamics : callable
        ``dynamics(t)`` → F(t) [1/s], shape (n, n).
    t : float [s]
        Start of the step.
    dt : float [s]
        Step.
    substeps : int
        Equal substeps, each ``expm(h/2 (A1 + A2) − √3 h²/12 [A1, A2])``.

    Returns
    -------
    ndarray, shape (n, n)
        The transition matrix over the step.
    """
    h = dt / substeps
    c1, c2 = 0.5 - np.sqrt(3.0) / 6.0, 0.5 + np.sqrt(3.0) / 6.0
    phi = None
    for j in range(substeps):
        t0 = t + j * h
        a1, a2 = dynamics(t0 + c1 * h), dynamics(t0 + c2 * h)
        omega = 0.5 * h * (a1 + a2) - (np.sqrt(3.0) / 12.0) * h * h * (a1 @ a2 - a2 @ a1)
        step = balanced_expm(omega)
        phi = step if phi is None else step @ phi
    return phi


def magnus_generator(a1, a2, h):
    """The 4th-order Magnus exponent ``h/2 (A1 + A2) − √3 h²/12 [A1, A2]``.

    Parameters
    ----------
    a1, a2 : ndarray, shape (..., n, n)
        F at the two Gauss–Legendre points ``t + (1/2 ∓ √3/6) h`` [1/s].
    h : float or ndarray broadcasting against a1 [s]
        Substep.

    Returns
    -------
    ndarray, shape (..., n, n)
        Ω, with ``Φ(t + h, t) ≈ expm(Ω)`` to O(h⁵) per substep.
    """
    return 0.5 * h * (a1 + a2) - (np.sqrt(3.0) / 12.0) * h * h * (a1 @ a2 - a2 @ a1)


#: Bytes per point of the spin-axis grid while it is built and kept (Γ, Γ̇, the motion at its nodes), rounded up.
SPIN_POINT_BYTES = 1024


def _check_spin_grid(duration, n_cuts):
    """Refuse, before it is built, a spin-axis grid that would not fit in memory (a motion of years)."""
    points = duration / SPIN_STEP + 2 * n_cuts
    require_fit(
        Estimate(
            f"the spin-axis grid of a motion of {duration:g} s ({points:.3g} points at {SPIN_STEP:g} s)",
            points * SPIN_POINT_BYTES,
            0.0,
            "use a shorter trajectory (its duration, or fewer segments)",
        )
    )


class SpinAxes:
    """Inertially fixed spin axes seen from the moving L frame: ``γ̇^L = −ω_IL × γ^L`` (docs/model.md §7).

    ``Γ̇ = −[ω_IL(t)×] Γ``, Γ(0) = I, is integrated once on a grid of at most
    :data:`SPIN_STEP` per interval, restarted at the motion's segment boundaries, each
    interval by the 4th-order Magnus rotation ``exp(−[θ×])``,
    ``θ = h/2 (ω1 + ω2) + (√3/12) h² ω1 × ω2`` (ω at the two Gauss–Legendre points), so
    Γ stays a rotation. Between grid points Γ is the cubic Hermite interpolant of Γ and Γ̇
    (error ≤ h⁴/384 |Γ⁗|, below 1e-10 rad in a 3°/s turn at 200 m/s).
    ``γ_i^L(t) = Γ(t) γ_i^L(0)``.

    Parameters
    ----------
    motion : Motion
        The true motion (``state(t).omega_il`` [rad/s], ``duration`` [s]).
    gamma1, gamma2 : array_like, shape (3,)
        γ1^L(0), γ2^L(0) [-].
    """

    def __init__(self, motion, gamma1, gamma2):
        self.gammas = np.column_stack([np.asarray(gamma1, float), np.asarray(gamma2, float)])
        cuts = np.unique(np.concatenate([[0.0, motion.duration], np.asarray(getattr(motion, "boundaries", ()), float)]))
        cuts = cuts[(cuts >= 0.0) & (cuts <= motion.duration)]
        _check_spin_grid(motion.duration, cuts.size)
        grids = [np.linspace(a, b, max(1, int(np.ceil((b - a) / SPIN_STEP))) + 1) for a, b in zip(cuts[:-1], cuts[1:])]
        times, rot, rate = [], [], []
        g = np.eye(3)
        nodes = [
            np.concatenate([grid, grid[:-1] + _C1 * np.diff(grid), grid[:-1] + _C2 * np.diff(grid)]) for grid in grids
        ]
        rates = np.split(motion.state(np.concatenate(nodes)).omega_il, np.cumsum([x.size for x in nodes])[:-1])
        for grid, w in zip(grids, rates):  # the motion evaluated once at every grid's nodes
            h = np.diff(grid)
            k = h.size
            w_grid, w1, w2 = w[: k + 1], w[k + 1 : 2 * k + 1], w[2 * k + 1 :]
            theta = 0.5 * h[:, None] * (w1 + w2) + (np.sqrt(3.0) / 12.0) * (h * h)[:, None] * np.cross(w1, w2)
            steps = expm_skew(-theta)
            piece = [g]
            for r in steps:
                g = r @ g
                piece.append(g)
            piece = np.array(piece)
            times.append(grid)
            rot.append(piece)
            rate.append(-skew(w_grid) @ piece)
        self.times = np.concatenate(times)
        self.rot = np.concatenate(rot)
        self.rate = np.concatenate(rate)

    def rotation(self, t):
        """Γ(t), the rotation carrying γ^L(0) to γ^L(t).

        Parameters
        ----------
        t : float [s]
            Time since t0.

        Returns
        -------
        ndarray, shape (3, 3)
            Γ(t).
        """
        return self._interpolate(np.array([float(t)]))[0]

    def _interpolate(self, times):
        i = np.clip(np.searchsorted(self.times, times, side="right") - 1, 0, self.times.size - 2)
        t0, t1 = self.times[i], self.times[i + 1]
        h = t1 - t0
        s = ((times - t0) / h)[:, None, None]
        h = h[:, None, None]
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        return h00 * self.rot[i] + h10 * h * self.rate[i] + h01 * self.rot[i + 1] + h11 * h * self.rate[i + 1]

    def at(self, times):
        """γ1^L and γ2^L at many times.

        Parameters
        ----------
        times : ndarray, shape (k,) [s]
            Times since t0.

        Returns
        -------
        ndarray, shape (k, 3, 2)
            Columns γ1^L(t), γ2^L(t) at each time.
        """
        return self._interpolate(np.atleast_1d(np.asarray(times, float))) @ self.gammas

    def __call__(self, t):
        """γ1^L(t), γ2^L(t).

        Parameters
        ----------
        t : float [s]
            Time since t0.

        Returns
        -------
        gamma1, gamma2 : ndarray, shape (3,)
            The spin axes in L at t.
        """
        g = self.rotation(t) @ self.gammas
        return g[:, 0], g[:, 1]


class MovingStep:
    """Φ(t + Δt, t) and the discrete noise Q_k of the exact model along a motion (docs/model.md §7).

    The step is cut at the motion's segment boundaries (F jumps there) and each piece into
    equal substeps ``h = min(piece, MAGNUS_ANGLE/w, MAGNUS_MAX_STEP)``, w the largest body
    rate ``|ω_IB^B|`` sampled at nine points of the piece. Each substep is one 4th-order
    Magnus step ``expm(Ω)``; Q_k on the noise subspace comes from the same Magnus step
    applied to Van Loan's augmented system ``Ż = [[F, Q_c], [0, −Fᵀ]] Z``, whose exponent is
    block triangular: ``expm(Ω_M) = [[Φ, E12], [0, Φ⁻ᵀ]]`` and ``Q = E12 Φᵀ`` (exact for
    any F(t), so Q_k is 4th order too). Substeps are joined ``Φ ← Φ_j Φ``,
    ``Q ← Φ_j Q Φ_jᵀ + Q_j``.

    Parameters
    ----------
    model : Exact
        A model on a moving scenario (:meth:`Exact.dynamics_at`).
    qc : ndarray, shape (s, s) or None
        Noise spectral density on the noise subspace; None or zero: no Q_k.
    idx : ndarray of int, shape (s,) or None
        The noise subspace.
    """

    def __init__(self, model, qc=None, idx=None):
        self.model = model
        self.idx = None if idx is None else np.asarray(idx, int)
        self.qc = None if qc is None or not np.any(qc) else np.asarray(qc, float)
        self.substeps_taken = 0

    def substeps(self, t0, t1):
        """Substep count of one piece ``[t0, t1]`` without a segment boundary inside.

        Parameters
        ----------
        t0, t1 : float [s]
            The piece.

        Returns
        -------
        int
            At least 1.
        """
        return int(self._counts(np.array([[t0, t1]]))[0])

    def _counts(self, pieces):
        """Substeps of each piece, from its body rate at nine points (one motion call for all)."""
        span = pieces[:, 1] - pieces[:, 0]
        probe = pieces[:, :1] + span[:, None] * np.linspace(0.0, 1.0, 9)[None, :]
        rate = np.linalg.norm(self.model.motion.state(probe.ravel()).omega_ib_body, axis=-1)
        w = np.max(rate.reshape(-1, 9), axis=1)
        h = np.minimum(
            np.minimum(span, MAGNUS_MAX_STEP), np.where(w > 0, MAGNUS_ANGLE / np.where(w > 0, w, 1.0), np.inf)
        )
        return np.maximum(1, np.ceil(span / h - 1e-9).astype(int))

    def pieces(self, t, dt):
        """The step cut at the motion's segment boundaries.

        Parameters
        ----------
        t : float [s]
            Step start.
        dt : float [s]
            Step.

        Returns
        -------
        list of (float, float)
            Pieces ``(t0, t1)`` in order.
        """
        b = np.asarray(getattr(self.model.motion, "boundaries", ()), float)
        tol = 1e-9 * max(1.0, abs(t) + dt)
        inner = b[(b > t + tol) & (b < t + dt - tol)]
        edges = np.concatenate([[t], inner, [t + dt]])
        return [(float(x), float(y)) for x, y in zip(edges[:-1], edges[1:])]

    def __call__(self, t, dt):
        """Φ and Q_k of the step ``[t, t + Δt]``.

        Parameters
        ----------
        t : float [s]
            Step start.
        dt : float [s]
            Step.

        Returns
        -------
        phi : ndarray, shape (35, 35)
            Φ(t + Δt, t).
        q : ndarray, shape (s, s) or None [SI²]
            Q_k on the noise subspace (None without noise).
        """
        return self.steps([t], dt)[0]

    def steps(self, starts, dt):
        """Φ and Q_k of several steps of one size, their F(t) evaluated in batches.

        Parameters
        ----------
        starts : sequence of float [s]
            Step starts.
        dt : float [s]
            Step.

        Returns
        -------
        list of (ndarray, ndarray or None)
            (Φ, Q_k on the noise subspace or None) of each step, in order.
        """
        owner, pieces = [], []
        for i, t in enumerate(starts):
            for piece in self.pieces(float(t), float(dt)):
                owner.append(i)
                pieces.append(piece)
        pieces = np.array(pieces)
        counts = self._counts(pieces)
        out = [[None, None, None] for _ in starts]  # (Φ_d, Φ_nc, Q_k) so far; None before the first substep
        lo = 0
        while lo < len(pieces):  # batches of about _BATCH substeps
            hi = lo + max(1, int(np.searchsorted(np.cumsum(counts[lo:]), _BATCH, side="right")))
            self._fold(pieces[lo:hi], counts[lo:hi], owner[lo:hi], out)
            lo = hi
        self.substeps_taken += int(np.sum(counts))
        return [(_assemble(driven, coupling), None if q is None else 0.5 * (q + q.T)) for driven, coupling, q in out]

    def _fold(self, pieces, counts, owner, out):
        """Magnus substeps of a batch of pieces, joined into their steps' Φ and Q_k."""
        h = (pieces[:, 1] - pieces[:, 0]) / counts
        piece = np.repeat(np.arange(len(pieces)), counts)
        j = np.arange(piece.size) - np.repeat(np.cumsum(counts) - counts, counts)
        start = pieces[piece, 0] + h[piece] * j
        hs = h[piece][:, None, None]
        fs = self.model.dynamics_at(np.concatenate([start + _C1 * h[piece], start + _C2 * h[piece]]))
        a1, a2 = fs[: piece.size], fs[piece.size :]
        noise = None if self.qc is None else self._noise(a1, a2, hs)
        # Van Loan's exponential holds Φ on the noise subspace; when that is every driven state, it is Φ_d
        shared = noise is not None and np.array_equal(self.idx, _layout(a1.shape[-1])[1])
        driven, coupling = magnus_blocks(a1, a2, hs, noise[0] if shared else None)
        n = N_NAV
        for i, p in enumerate(piece):  # [[D, C], [0, I]] products: D ← D_j D, C ← D_j[nav, nav] C + C_j
            step = out[owner[p]]
            if step[0] is None:
                step[0], step[1] = driven[i].copy(), coupling[i].copy()
            else:
                step[1] = driven[i, :n, :n] @ step[1] + coupling[i]
                step[0] = driven[i] @ step[0]
            if noise is not None:  # Φ_j Q Φ_jᵀ + Q_j; the first substep's is Q_j itself (Φ 0 Φᵀ = 0 exactly)
                phi_s = noise[0][i]
                step[2] = noise[1][i].copy() if step[2] is None else phi_s @ step[2] @ phi_s.T + noise[1][i]

    def _noise(self, a1, a2, h):
        """(Φ_s, Q_j) of each substep from the Magnus step of Van Loan's augmented system.

        The augmented matrices ``[[A_i, Q_c], [0, −A_iᵀ]]`` (A_i = F on the noise subspace)
        give a block-triangular Magnus exponent, assembled from its blocks:
        ``[[Ω_s, h Q_c − (√3/12) h² (D Q_c + Q_c Dᵀ)], [0, −Ω_sᵀ]]`` with Ω_s the Magnus
        exponent of A_1, A_2 and ``D = A_1 − A_2`` (the commutator's blocks written out).
        """
        m, k = self.idx.size, a1.shape[0]
        sub = (slice(None), self.idx[:, None], self.idx)
        s1, s2 = a1[sub], a2[sub]
        d = s1 - s2
        z = np.empty((k, 2 * m, 2 * m))
        z[:, :m, :m] = magnus_generator(s1, s2, h)
        z[:, :m, m:] = h * self.qc - (np.sqrt(3.0) / 12.0) * h * h * (d @ self.qc + self.qc @ np.swapaxes(d, -1, -2))
        z[:, m:, :m] = 0.0
        z[:, m:, m:] = -np.swapaxes(z[:, :m, :m], -1, -2)
        e = common_balanced_expm(z)
        phis = e[:, :m, :m]
        return phis, e[:, :m, m:] @ np.swapaxes(phis, -1, -2)


def magnus_transitions(a1, a2, h, driven=None):
    """``expm(Ω)`` of the exact model's Magnus exponents, from their one non-trivial block row.

    F has nine navigation rows, diagonal Markov rows (decay −β) and zero rows (the raw
    constants), so Ω has the same pattern: ``Ω = [[Ω_nn, Ω_nm, Ω_nc], [0, Λ, 0], [0, 0, 0]]``
    (n navigation, m Markov, c constant states; Λ = h/2 diag(d1 + d2), the commutator's Markov
    and constant rows being zero). Its exponential is exactly

        Φ = [[Φ_d, φ₁(Ω_nn) Ω_nc], [0, I]],   Φ_d = expm([[Ω_nn, Ω_nm], [0, Λ]]),

    ``φ₁(A) = Σ A^k/(k+1)!`` (:func:`~micron_cov.discretisation.stacked_phi1`): the 35 × 35
    exponential is one of order 15 (Φ_d, on the navigation and Markov states, which Van Loan's
    exponential of the noise already holds) and a φ₁ of order 9 (:func:`magnus_blocks`).

    Parameters
    ----------
    a1, a2 : ndarray, shape (k, 35, 35)
        F of the exact model at the two Gauss–Legendre points of each substep [1/s].
    h : ndarray, shape (k, 1, 1) [s]
        Substeps.
    driven : ndarray, shape (k, 15, 15), optional
        Φ_d of each substep when known (on :data:`DRIVEN`, in its order); default computed here.

    Returns
    -------
    ndarray, shape (k, 35, 35)
        Φ of each substep; the constant states' rows are exactly unit rows.
    """
    d, c = magnus_blocks(a1, a2, h, driven)
    return np.array([_assemble(x, y) for x, y in zip(d, c)]).reshape(a1.shape)


def magnus_blocks(a1, a2, h, driven=None):
    """The two non-trivial blocks of :func:`magnus_transitions`: Φ_d and ``φ₁(Ω_nn) Ω_nc``.

    Products of such transitions stay in the form ``[[D, C], [0, I]]`` (rows :data:`DRIVEN`
    and the constants; C non-zero on the navigation rows only), so steps are joined block by
    block: ``D ← D_j D``, ``C ← D_j[nav, nav] C + C_j``.

    Parameters
    ----------
    a1, a2 : ndarray, shape (k, 35, 35)
        F at the two Gauss–Legendre points of each substep [1/s].
    h : ndarray, shape (k, 1, 1) [s]
        Substeps.
    driven : ndarray, shape (k, 15, 15), optional
        Φ_d of each substep when known; default computed here.

    Returns
    -------
    driven : ndarray, shape (k, 15, 15)
        Φ on :data:`DRIVEN` (navigation errors, then the Markov states).
    coupling : ndarray, shape (k, 9, 20)
        Φ[navigation, raw constants].
    """
    n = N_NAV
    markov, rows, _ = _layout(a1.shape[-1])  # the Markov states (and ε_w), the driven rows
    nav1, nav2 = a1[:, :n], a2[:, :n]
    comm = nav1[:, :, :n] @ a2[:, :n]  # (A1 A2)[nav]: A2's zero rows add nothing, its Markov rows are diagonal
    comm[:, :, markov] += nav1[:, :, markov] * np.diagonal(a2[:, markov, markov], axis1=1, axis2=2)[:, None, :]
    comm -= nav2[:, :, :n] @ a1[:, :n]
    comm[:, :, markov] -= nav2[:, :, markov] * np.diagonal(a1[:, markov, markov], axis1=1, axis2=2)[:, None, :]
    omega = nav1 + nav2
    omega *= 0.5 * h
    omega -= (np.sqrt(3.0) / 12.0) * h * h * comm
    if driven is None:
        lam = (
            0.5
            * h[:, :, 0]
            * (
                np.diagonal(a1[:, markov, markov], axis1=1, axis2=2)
                + np.diagonal(a2[:, markov, markov], axis1=1, axis2=2)
            )
        )
        z = np.zeros((a1.shape[0], rows.size, rows.size))
        z[:, :n, :n] = omega[:, :, :n]
        z[:, :n, n:] = omega[:, :, markov]
        z[:, np.arange(n, rows.size), np.arange(n, rows.size)] = lam
        driven = common_balanced_expm(z)
    return driven, stacked_phi1(omega[:, :, :n])[1] @ omega[:, :, _CONSTANT]


def _assemble(driven, coupling):
    """The 35 × 35 Φ of :func:`magnus_transitions` from its two blocks."""
    _, rows, unit = _layout(driven.shape[-1] + _CONSTANT.stop - N_NAV)
    phi = unit.copy()
    phi[np.ix_(rows, rows)] = driven
    phi[:N_NAV, _CONSTANT] = coupling
    return phi


def common_balanced_expm(stack):
    """``expm`` of a stack of matrices under one diagonal balancing (powers of two).

    The balancing ``T`` (LAPACK gebal, no permutation) of ``Σ|Ω_j|`` is applied to every
    matrix: ``expm(Ω) = T expm(T⁻¹ Ω T) T⁻¹`` holds for any diagonal T, and one T serves a
    step's substeps, whose matrices share their pattern of scales. The stack goes to
    :func:`scipy.linalg.expm` whole (benchmarks/expm.py: its cost beside the per-slice
    kernel loop this module used to run).

    Parameters
    ----------
    stack : ndarray, shape (k, n, n)
        Matrices.

    Returns
    -------
    ndarray, shape (k, n, n)
        Their exponentials.
    """
    total = np.sum(np.abs(stack), axis=0)
    if not np.any(total):
        return np.broadcast_to(np.eye(stack.shape[-1]), stack.shape).copy()
    _, _, _, scale, info = dgebal(np.array(total, dtype=float, order="F"), scale=1, permute=0)
    if info != 0:  # pragma: no cover - LAPACK reports only an illegal argument
        raise ValueError(f"balancing failed (dgebal info {info})")
    ratio = scale[None, :] / scale[:, None]  # powers of two: T⁻¹ Ω T and T E T⁻¹ entry by entry, exactly
    e = expm(stack * ratio)  # scipy ≥ 1.9 takes the (k, n, n) stack
    e *= ratio.T
    return e


def _trig_integrals(f, nu, dt):
    """``∫₀^Δt e^{F(Δt−τ)} cos(ντ) dτ`` and the sine one, by one block exponential.

    With Z = [Y_c; Y_s; C; S], Ẏ_c = F Y_c + C, Ẏ_s = F Y_s + S, Ċ = −νS, Ṡ = νC
    and Z(0) = [0; 0; I; 0].
    """
    n = f.shape[0]
    eye = np.eye(n)
    m = np.zeros((4 * n, 4 * n))
    m[:n, :n] = f
    m[n : 2 * n, n : 2 * n] = f
    m[:n, 2 * n : 3 * n] = eye
    m[n : 2 * n, 3 * n :] = eye
    m[2 * n : 3 * n, 3 * n :] = -nu * eye
    m[3 * n :, 2 * n : 3 * n] = nu * eye
    e = balanced_expm(m * dt)
    return e[:n, 2 * n : 3 * n], e[n : 2 * n, 2 * n : 3 * n]


def _dc_integral(f, dt):
    """``e^{FΔt}`` and ``∫₀^Δt e^{Fτ} dτ`` by one block exponential."""
    n = f.shape[0]
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = f
    m[:n, n:] = np.eye(n)
    e = balanced_expm(m * dt)
    return e[:n, :n], e[:n, n:]


class HarmonicTransition:
    """Exact Φ(t + Δt, t) of the exact model for one attitude and one step size.

    Parameters
    ----------
    f_const : ndarray, shape (35, 35) [1/s]
        The time-invariant part F_c (zero in the columns :data:`TV_COLS`).
    coupling : callable
        ``coupling(t)`` → F_v(t)[NAV, TV_COLS], shape (9, 12).
    earth_rate : float [rad/s]
        Ω, the fundamental frequency of F_v.
    dt : float [s]
        Step.

    Raises
    ------
    RuntimeError
        If F_v is not reproduced by its harmonics (it would not be a
        trigonometric polynomial of degree < 8 in Ωt).
    """

    def __init__(self, f_const, coupling, earth_rate, dt):
        self.dt = float(dt)
        self.rate = float(earth_rate)
        a, b = self._harmonics(coupling)
        # structural zeros of Φ kept exactly (expm's linear solve fills them with round-off),
        # and unit rows for the constant states, which nothing drives
        pattern = f_const != 0
        pattern[:N_NAV, TV_COLS] |= np.any(a != 0, axis=0) | np.any(b != 0, axis=0)
        reach = reachability(pattern)
        self.phi_const = np.where(reach, balanced_expm(f_const * dt), 0.0)
        idle = ~np.any(pattern, axis=1)
        self.phi_const[idle] = np.eye(f_const.shape[0])[idle]
        f_nav = f_const[:N_NAV, :N_NAV]
        _, i0 = _dc_integral(f_nav, dt)
        blocks = [i0 @ a[0]]  # m = 0
        for m in range(1, a.shape[0]):
            ic, is_ = _trig_integrals(f_nav, m * self.rate, dt)
            blocks += [ic @ a[m] + is_ @ b[m], ic @ b[m] - is_ @ a[m]]  # × cos(mΩt), × sin(mΩt)
        self.blocks = np.where(reach[:N_NAV][:, TV_COLS], np.array(blocks), 0.0)  # (2K + 1, 9, 12)

    def _harmonics(self, coupling):
        """Cosine and sine coefficients a_m, b_m of F_v(t), m = 0 … K."""
        if self.rate == 0.0:
            return coupling(0.0)[None], np.zeros((1, N_NAV, TV_COLS.size))
        period = 2.0 * np.pi / self.rate
        samples = np.array([coupling(k * period / _N_SAMPLES) for k in range(_N_SAMPLES)])
        spec = np.fft.rfft(samples, axis=0) / _N_SAMPLES
        kmax = _N_SAMPLES // 2 - 1
        a = 2.0 * spec[: kmax + 1].real
        b = -2.0 * spec[: kmax + 1].imag
        a[0] *= 0.5
        b[0] = 0.0
        scale = max(float(np.max(np.abs(samples))), np.finfo(float).tiny)
        keep = np.flatnonzero(np.max(np.abs(a) + np.abs(b), axis=(1, 2)) > 1e-13 * scale)
        k = int(keep.max()) + 1 if keep.size else 1
        a, b = a[:k], b[:k]
        for t in (0.123 * period, 0.617 * period, 0.911 * period):
            err = np.max(np.abs(self._series(a, b, t) - coupling(t)))
            if err > 1e-10 * scale:
                raise RuntimeError(f"F(t) coupling is not a trigonometric polynomial (residual {err / scale:.1e})")
        return a, b

    def _series(self, a, b, t):
        m = np.arange(a.shape[0])[:, None, None]
        return np.sum(a * np.cos(m * self.rate * t) + b * np.sin(m * self.rate * t), axis=0)

    def weights(self, times):
        """Per-step weights of :attr:`blocks`.

        Parameters
        ----------
        times : array_like, shape (k,) [s]
            Step start times.

        Returns
        -------
        ndarray, shape (k, 2K + 1)
            1, cos Ωt, sin Ωt, cos 2Ωt, sin 2Ωt, … at each time.
        """
        times = np.atleast_1d(np.asarray(times, float))
        cols = [np.ones_like(times)]
        for m in range(1, (self.blocks.shape[0] + 1) // 2):
            cols += [np.cos(m * self.rate * times), np.sin(m * self.rate * times)]
        return np.column_stack(cols)

    def coupling_columns(self, times):
        """The time-varying columns of Φ, ``∫₀^Δt e^{F_c(Δt−τ)} F_v(t + τ) dτ``.

        Parameters
        ----------
        times : array_like, shape (k,) [s]
            Step start times t.

        Returns
        -------
        ndarray, shape (k, 9, 12)
            ``Φ[NAV, TV_COLS]`` of each step (SI).
        """
        w = self.weights(times)
        return np.tensordot(w, self.blocks, axes=(1, 0))

    def __call__(self, t):
        """Φ(t + Δt, t).

        Parameters
        ----------
        t : float [s]
            Step start.

        Returns
        -------
        ndarray, shape (35, 35)
            The transition matrix.
        """
        phi = self.phi_const.copy()
        phi[:N_NAV, TV_COLS] += self.coupling_columns(t)[0]
        return phi


class Exact:
    """The exact 35-state model bound to one scenario.

    Parameters
    ----------
    scenario : Scenario
        A scenario (unequal accelerometer correlation times are accepted).
    aro_terms : sequence of str, optional
        ARO specific-force terms to include, from :data:`ARO_TERMS`:
        ``"projection"`` (through the physical C_S^L), ``"redundant_axis"``
        (the control's response to the ARO errors), ``"report"`` (the
        report's C_M^L resolution, Eq. 3.2-12 as printed). Default: the
        physical pair. ``"report"`` and ``"projection"`` exclude each other.
    method : str, optional
        ``"harmonic"`` (exact, default) or ``"magnus"`` for :meth:`transition` in the
        laboratory; a moving scenario always uses :class:`MovingStep`.
    substeps : int, optional
        Magnus substeps per step.

    Raises
    ------
    ValueError
        For an unknown ARO term, ``report`` with ``projection``, or an unknown method.
    """

    name = "exact"
    states = EXACT_STATES
    time_invariant = False

    def __init__(self, scenario, aro_terms=("projection", "redundant_axis"), method="harmonic", substeps=1):
        terms = tuple(aro_terms)
        bad = [t for t in terms if t not in ARO_TERMS]
        if bad:
            raise ValueError(f"unknown ARO term {bad[0]!r}; expected some of {', '.join(ARO_TERMS)}")
        if "report" in terms and "projection" in terms:
            raise ValueError("ARO terms 'report' and 'projection' are two resolutions of one term; pick one")
        if method not in ("harmonic", "magnus"):
            raise ValueError(f"unknown transition method {method!r}; expected 'harmonic' or 'magnus'")
        self.scenario = scenario
        self.aro_terms = terms
        self.method = method
        self.substeps = int(substeps)
        self.navigation = NavigationInputs.from_scenario(scenario)
        self.betas = markov_rates(scenario.correlation_times)
        self.imu = ImuStates(scenario, N_STATES, EX_DRIFT_RANDOM, EX_ACC_RANDOM, ACC_BI_STATES_M)
        self.states = self.imu.states(EXACT_STATES)
        self._cache = {}
        self.moving = bool(scenario.moving)
        self.motion = self.earth = self.spin_axes = self.C_MB = self.loop_gains = None
        if self.moving:
            self._bind_motion(scenario)

    def _bind_motion(self, scenario):
        """Motion, earth, mount, spin axes and the computer's held vertical gains (docs/model.md §7)."""
        self.motion = scenario.trajectory
        self.earth = scenario.earth if scenario.earth is not None else earth_model("sphere", scenario.constants)
        self.C_MB = np.eye(3) if scenario.C_MB is None else np.asarray(scenario.C_MB, float)
        self.spin_axes = SpinAxes(self.motion, scenario.gamma1, scenario.gamma2)
        s0 = self.motion.state(0.0)
        r_n, r_e = (float(x) for x in self.earth.radii(float(s0.latitude)))
        h0 = float(s0.altitude)
        g0 = float(self.earth.gravity(float(s0.latitude), h0))
        # the computer's constants: ω_s² = g(h0)/(√(R_N R_E) + h0) at the start, held (as the navigator does)
        self.loop_gains = loop_gains_of(scenario, np.sqrt(g0 / (np.sqrt(r_n * r_e) + h0)))

    # --- geometry -------------------------------------------------------------
    def rsa(self, t):
        """RSA unit vectors at a time.

        Parameters
        ----------
        t : float [s]
            Time since t0.

        Returns
        -------
        gamma1, gamma2 : ndarray, shape (3,)
            γ1^L, γ2^L (L frame; inertially fixed, seen from the earth).
        """
        if self.moving:
            return self.spin_axes(t)
        s = self.scenario
        e = earth_rotation(s.latitude, s.constants.earth_rate, t)
        return e @ s.gamma1, e @ s.gamma2

    def navigation_inputs(self, t):
        """The inputs of the navigation block at a time.

        Parameters
        ----------
        t : float [s]
            Time since t0 (the stationary laboratory's inputs do not depend on it).

        Returns
        -------
        NavigationInputs
            Site, specific force and vertical channel; on a moving scenario the motion's
            point at t (:meth:`NavigationInputs.on_motion`, vertical gains held at the start's).
        """
        if self.moving:
            return self._inputs(self.motion.state(t))
        return self.navigation

    def _inputs(self, state):
        s = self.scenario
        return NavigationInputs.on_motion(state, self.earth, s.tau_vertical, s.zeta, self.loop_gains)

    def case_attitude(self, t):
        """C_M^L(t) = C_B^L(t) C_M^B on a moving scenario.

        Parameters
        ----------
        t : float [s]
            Time since t0.

        Returns
        -------
        ndarray, shape (3, 3)
            Case-to-level DCM; the scenario's C_ML for the laboratory.
        """
        if not self.moving:
            return np.asarray(self.scenario.C_ML, float)
        return self.motion.state(t).C_BL @ self.C_MB

    def specific_force(self):
        """Specific force in L [m/s²] (``[0, 0, −g]`` at rest), from :meth:`navigation_inputs`."""
        return np.array(self.navigation_inputs(0.0).specific_force)

    # --- F ---------------------------------------------------------------------
    def constant_dynamics(self, C_ML, nav=None):
        """F_c: every term of F that does not depend on t (zero in :data:`TV_COLS`).

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM.
        nav : NavigationInputs, optional
            The point (default the laboratory's, :meth:`navigation_inputs`).

        Returns
        -------
        ndarray, shape (35, 35) [SI]
            Navigation errors, vertical channel, the γ-free source couplings and the Markov decay.
        """
        nav = self.navigation_inputs(0.0) if nav is None else nav
        c = np.asarray(C_ML, float)
        f_L = nav.specific_force
        f = np.zeros((N_STATES, N_STATES))
        f[:N_NAV, :N_NAV], f[:N_NAV, EX_ALT] = navigation_block(nav)
        # accelerometer errors ∇^M = ∇_b + ∇_r + K f^M: into δv, and through P_g into ψ
        acc = ((EX_ACC_BIAS, c), (EX_ACC_RANDOM, c), (EX_ACC_SF, c @ np.diag(c.T @ f_L)))
        for cols, m in acc:
            f[VEL, cols] = m
            f[PSI, cols] = self.scenario.mass_unbalance_coefficient * m
        f[PSI, EX_DPG] = -f_L  # δP_g (−f^L): δP_g g^L at rest, following the specific force when moving
        f[PSI, EX_DRIFT_RANDOM] = np.eye(3)
        f[EX_DRIFT_RANDOM, EX_DRIFT_RANDOM] = markov_decay(self.betas[:3])
        f[EX_ACC_RANDOM, EX_ACC_RANDOM] = markov_decay(self.betas[3:])
        return self.imu.dynamics(f)

    def coupling(self, C_ML, t, gammas=None, f_L=None):
        """F_v(t) on its non-zero block: rows ψ, δv; columns ε_B1, ε_B2, δC_1, δC_2.

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM.
        t : float [s]
            Time since t0.
        gammas : tuple of ndarray, optional
            γ1^L, γ2^L at t (default :meth:`rsa`).
        f_L : ndarray, shape (3,), optional
            Specific force in L at t [m/s²] (default the laboratory's).

        Returns
        -------
        ndarray, shape (9, 12) [SI]
            ``F[NAV, TV_COLS]`` at t (position rows are zero).
        """
        c = np.asarray(C_ML, float)
        g1L, g2L = self.rsa(t) if gammas is None else gammas
        f_L = self.specific_force() if f_L is None else np.asarray(f_L, float)
        g1, g2, f_M = c.T @ g1L, c.T @ g2L, c.T @ f_L
        out = np.zeros((N_NAV, TV_COLS.size))
        d1, d2 = drift_maps(g1, g2)
        out[PSI, 0:3] = c @ d1
        out[PSI, 3:6] = c @ d2
        j1, j2 = np.zeros((3, 3)), np.zeros((3, 3))
        for term, fn in (
            ("projection", aro_projection_jacobians),
            ("report", aro_report_jacobians),
            ("redundant_axis", aro_redundant_axis_jacobians),
        ):
            if term in self.aro_terms:
                a1, a2 = fn(c, g1, g2, f_M)
                j1, j2 = j1 + a1, j2 + a2
        out[VEL, 6:9] = j1
        out[VEL, 9:12] = j2
        return out

    def dynamics(self, C_ML, t=0.0):
        """F(t) of docs/model.md §2.

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM.
        t : float [s]
            Time since t0.

        Returns
        -------
        ndarray, shape (35, 35) [SI]
            ``F_c + F_v(t)``; in the laboratory the block on the navigation and Markov states
            does not depend on t. On a moving scenario C_ML is ignored: F(t) of §7 at the
            motion's point, attitude and spin axes (:meth:`dynamics_at`).
        """
        if self.moving:
            return self.dynamics_at(np.array([float(t)]))[0]
        f = self.constant_dynamics(C_ML)
        f[:N_NAV, TV_COLS] = self.coupling(C_ML, t)
        return f

    def dynamics_at(self, times):
        """F(t) of docs/model.md §7 along the motion, at several times.

        Parameters
        ----------
        times : array_like, shape (k,) [s]
            Times since t0, in the motion.

        Returns
        -------
        ndarray, shape (k, 35, 35) [SI]
            F at each time: navigation block with ω, ρ(t), f^L(t), g(h), the gravity gradient
            and the held vertical gains; C_M^L(t) = C_B^L(t) C_M^B; the MESG and accelerometer
            columns with γ^M(t) = C_L^M(t) γ^L(t) and f^M(t).
        """
        times = np.atleast_1d(np.asarray(times, float))
        st = self.motion.state(times)
        k, sc = times.size, self.scenario
        c = st.C_BL @ self.C_MB
        c_t = np.swapaxes(c, -1, -2)
        f_L = st.specific_force
        f_M = np.einsum("kij,kj->ki", c_t, f_L)
        gam = np.einsum("kij,kjn->kin", c_t, self.spin_axes.at(times))
        f = np.zeros((k, N_STATES, N_STATES))
        f[:, PSI, PSI] = -skew(st.omega_il)
        f[:, VEL, VEL] = -skew(2.0 * st.earth_rate + st.transport_rate)
        f[:, VEL, PSI] = skew(f_L)
        f[:, VEL, POS] = gravity_gradients(self.earth, st.latitude, st.altitude)
        f[:, POS, VEL] = np.eye(3)
        f[:, POS, POS] = -skew(st.transport_rate)
        feedback, altimeter = vertical_loop(*self.loop_gains)
        f[:, :N_NAV, :N_NAV] += feedback
        f[:, :N_NAV, EX_ALT] = altimeter
        sf = c * f_M[:, None, :]  # C_M^L diag(f^M)
        for cols, m in ((EX_ACC_BIAS, c), (EX_ACC_RANDOM, c), (EX_ACC_SF, sf)):
            f[:, VEL, cols] = m
            f[:, PSI, cols] = sc.mass_unbalance_coefficient * m
        f[:, PSI, EX_DPG] = -f_L
        f[:, PSI, EX_DRIFT_RANDOM] = np.eye(3)
        f[:, EX_DRIFT_RANDOM, EX_DRIFT_RANDOM] = markov_decay(self.betas[:3])
        f[:, EX_ACC_RANDOM, EX_ACC_RANDOM] = markov_decay(self.betas[3:])
        terms = tuple(t for t in self.aro_terms)
        d1, d2, j1, j2 = moving_couplings(c, gam[..., 0], gam[..., 1], f_M, terms)
        f[:, PSI, EX_DRIFT_B1] = c @ d1
        f[:, PSI, EX_DRIFT_B2] = c @ d2
        f[:, VEL, EX_ARO1] = j1
        f[:, VEL, EX_ARO2] = j2
        return self.imu.dynamics(f)

    def moving_step(self, qc=None, idx=None):
        """The step builder along the motion (:class:`MovingStep`).

        Parameters
        ----------
        qc : ndarray, shape (s, s), optional
            Noise spectral density on the noise subspace [SI²/s].
        idx : ndarray of int, shape (s,), optional
            The noise subspace.

        Returns
        -------
        MovingStep
            Callable ``(t, dt)`` → (Φ, Q_k on the subspace or None).
        """
        return MovingStep(self, qc, idx)

    # --- Φ ---------------------------------------------------------------------
    def harmonic(self, C_ML, dt):
        """The exact transition builder for an attitude and a step, cached.

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM.
        dt : float [s]
            Step.

        Returns
        -------
        HarmonicTransition
            Callable ``t`` → Φ(t + Δt, t).
        """
        key = (np.asarray(C_ML, float).tobytes(), float(dt))
        if key not in self._cache:
            self._cache[key] = HarmonicTransition(
                self.constant_dynamics(C_ML), lambda t: self.coupling(C_ML, t), self.scenario.constants.earth_rate, dt
            )
        return self._cache[key]

    def transition(self, C_ML, t, dt):
        """Φ(t + Δt, t), shape (35, 35), by the method chosen at construction.

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM.
        t : float [s]
            Start of the step (since t0).
        dt : float [s]
            Step.

        Returns
        -------
        ndarray, shape (35, 35)
            Transition matrix.
        """
        if self.moving:
            if "step" not in self._cache:
                self._cache["step"] = MovingStep(self)
            return self._cache["step"](t, dt)[0]
        if self.method == "magnus":
            return magnus_transition(lambda u: self.dynamics(C_ML, u), t, dt, self.substeps)
        return self.harmonic(C_ML, dt)(t)

    # --- maps --------------------------------------------------------------------
    def initial_map(self, C_ML, t):
        """The states as a linear map of the 29 raw constants.

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM (unused: the states are the raw constants in their own frames).
        t : float [s]
            Time (unused, for the same reason).

        Returns
        -------
        ndarray, shape (35, 29)
            ``G``: identity on the nine initial conditions, a selection of the raw constants.
        """
        g = np.zeros((N_STATES, src.N_CONSTANTS))
        g[:N_NAV, :N_NAV] = np.eye(N_NAV)
        pairs = (
            (EX_DRIFT_B1, "mesg1.bias_drift"),
            (EX_DRIFT_B2, "mesg2.bias_drift"),
            (EX_ARO1, "mesg1.aro_scale_factor"),
            (EX_ARO2, "mesg2.aro_scale_factor"),
            (EX_ACC_BIAS, "accelerometer.bias"),
            (EX_ACC_SF, "accelerometer.scale_factor"),
        )
        for rows, key in pairs:
            g[rows, _R[key]] = np.eye(3)
        g[EX_DPG, _R["mass_unbalance.error"]] = 1.0
        g[EX_ALT, _R["altimeter.bias"]] = 1.0
        return self.imu.rows(g)

    def markov_map(self, C_ML):
        """Directions of the noise sources.

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3) or None
            Case-to-level DCM (unused by the Markov states: ∇_r is a state in M, ε_r in L;
            the white noise of the IMU enters ψ̇ and δv̇ through it). None on a moving vehicle,
            where the loader has required one white-noise level for the three axes.

        Returns
        -------
        ndarray, shape (35, 21)
            ``B``: random drift N, E, D on ε_r^L; accelerometer random x, y, z on ∇_r^M; then
            the IMU noise (:func:`micron_cov.models.imu_noise.add_imu_noise_columns`).
        """
        b = np.zeros((N_STATES, src.N_MARKOV))
        b[EX_DRIFT_RANDOM, 0:3] = np.eye(3)
        b[EX_ACC_RANDOM, 3:6] = np.eye(3)
        return add_imu_noise_columns(self.imu.rows(b), C_ML, self.scenario.mass_unbalance_coefficient, False, self.imu)

    def event_map(self, C_old, C_new, t):
        """Remap at an attitude change: nothing to remap.

        Parameters
        ----------
        C_old, C_new : ndarray, shape (3, 3)
            Case-to-level DCM before and after.
        t : float [s]
            Time of the event.

        Returns
        -------
        T_x : ndarray, shape (35, 35)
            Identity: every state is a raw constant in its own frame (M, or L for ε_r and the
            navigation errors); only C_M^L changes, and F and Φ are rebuilt with it.
        T_r : ndarray, shape (35, 29)
            Zero.
        """
        n = len(self.states)
        return np.eye(n), np.zeros((n, src.N_CONSTANTS))
