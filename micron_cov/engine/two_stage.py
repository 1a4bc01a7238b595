"""The covariance of an aided run between frequent updates, as a bias-free filter and its constants.

Pure numerics: no model, no scenario, no I/O. The states split into the noise subspace ``s``
(navigation errors and Markov processes: what process noise drives) and the rest ``c`` (the
instrument constants and their products), which nothing in ``s`` drives:
``Φ = [[Φ_ss, Φ_sc], [0, Φ_cc]]``. In the frame that turns with the constants (``y_s = x_s``,
``y_c = Φ_cc⁻ᵏ x_c`` after k steps) the constants stand still and a step is
``y_s ← Φ_ss y_s + W_k y_c + w``, ``W_k = Φ_sc Φ_cc^k``.

Collect the constants that stand still in θ (``y_c``; and, when the frame is entered with
``y_s`` correlated with them, ``y_s``'s value at entry too: ``θ = [y_s(0); y_c]``), and write
``y_s = x̄ + V θ`` with x̄ independent of θ — Friedland's separate-bias form of the optimal
filter, here an exact re-parametrisation of the covariance::

    P_y = [[P̄ + V C Vᵀ, V C Eᵀ],
           [E C Vᵀ,     E C Eᵀ]]        C = cov θ,  y_c = E θ

* a step: ``P̄ ← Φ_ss P̄ Φ_ssᵀ + Q_k``, ``V ← Φ_ss V + W_k E``; C stands still;
* an update by ``z = H_s y_s + H_c y_c + v``: the bias-free filter's gain
  ``K̄ = P̄ H_sᵀ S̄⁻¹``, ``S̄ = H_s P̄ H_sᵀ + R``, its Joseph form
  ``P̄ ← A P̄ Aᵀ + K̄ R K̄ᵀ`` (``A = I − K̄ H_s``) and ``V ← A V − K̄ H_c E``; and θ measured
  by ``G θ + ν̄`` (``G = H_s V⁻ + H_c E``), where the bias-free innovation ν̄ has covariance S̄
  and is independent of θ and of every other update's: ``C ← C − C Gᵀ S⁻¹ G C``,
  ``S = S̄ + G C Gᵀ`` (the update's innovation covariance).

The per-step work is on s × s and s × q blocks only (q = 30 constants beside s = 15 for the
45-state model), where the dense ``Φ P Φᵀ`` and update cost n × n products. Because the ν̄
are independent, the θ rows of up to :attr:`TwoStageFrame.BATCH` updates are conditioned
together: ``Γ`` (their G stacked), ``S_blk = blockdiag(S̄) + Γ C Γᵀ = L Lᵀ``,
``Ỹ = C Γᵀ L⁻ᵀ``, ``C ← C − Ỹ Ỹᵀ``; L's diagonal blocks are each update's S (``S_j =
L_jj L_jjᵀ``) and the θ part of its gain (``Ỹ_j L_jj⁻¹``) exactly as if the updates had been
applied one at a time, and the rows recorded between them are formed from the partial sums of
``Ỹ Ỹᵀ``. The cross-covariance with the raw constants r, when kept (an attitude event ahead),
rides along: ``D = cov(x̄, r)`` with V's rows, ``cov(θ, r)`` conditioned with C.

Frames: y as above; everything handed in or out is in x, the model's state order. Units: SI.

Reference: B. Friedland, "Treatment of bias in recursive filtering", IEEE Trans. Automatic
Control AC-14 (4), 359–367, 1969 (the separate-bias filter).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from .factored import doubling_psi

__all__ = ["TwoStageFrame", "FrameGains", "holds_block_form", "selected_block"]


def holds_block_form(phi, idx):
    """Whether a step's Φ has the block form (nothing outside ``idx`` driven from inside).

    Parameters
    ----------
    phi : ndarray, shape (n, n) or None
        The step's transition matrix (None for a time-varying model: never).
    idx : ndarray of int, shape (s,)
        The noise subspace.

    Returns
    -------
    bool
        True when :class:`TwoStageFrame` can carry the steps.
    """
    if phi is None or idx.size == phi.shape[0]:
        return False
    rest = np.setdiff1d(np.arange(phi.shape[0]), idx)
    return not np.any(phi[np.ix_(rest, idx)])


def selected_block(H, R, perm, ns):
    """The states a measurement selects, where it is a fix of m ≤ 3 adjacent noise states with a diagonal R.

    Parameters
    ----------
    H : ndarray, shape (m, n)
        Observation matrix, in the model's order.
    R : ndarray, shape (m, m)
        Measurement-noise covariance.
    perm : ndarray of int, shape (n,)
        The frame's order: the noise subspace first.
    ns : int
        Size s of the noise subspace.

    Returns
    -------
    int or None
        Where the selected block starts in the frame's order (H_s = [0 … I_m … 0], H_c = 0), or
        None for any other H (its update takes the general kernel).
    """
    hp = np.asarray(H, float)[:, perm]
    R = np.asarray(R, float)
    m, h_s = hp.shape[0], hp[:, :ns]
    cols = np.flatnonzero(np.any(h_s != 0, axis=0))
    if (
        np.any(hp[:, ns:])
        or m > 3
        or cols.size != m
        or not np.array_equal(cols, np.arange(cols[0], cols[0] + m))
        or not np.array_equal(h_s[:, cols], np.eye(m))
        or not np.array_equal(R, np.diag(np.diag(R)))
    ):
        return None
    return int(cols[0])


def _small_inverse(s):
    """Inverse of a symmetric positive-definite m × m matrix (m ≤ 3) given as nested lists, by cofactors.

    Raises numpy.linalg.LinAlgError when a leading principal minor is not positive.
    """
    if len(s) == 1:
        ((a,),) = s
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
    return [
        [c00 * r, (c * h - b * i) * r, (b * f - c * e) * r],
        [c10 * r, (a * i - c * g) * r, (c * d - a * f) * r],
        [c20 * r, (b * g - a * h) * r, (a * e - b * d) * r],
    ]


def _inverse(s):
    """Inverse of a symmetric positive-definite innovation covariance given as nested lists."""
    if len(s) <= 3:
        return np.array(_small_inverse(s))
    s = np.array(s)
    try:
        factor = np.linalg.cholesky(s)
    except np.linalg.LinAlgError:
        raise np.linalg.LinAlgError(f"innovation covariance not positive definite ({len(s)} x {len(s)})") from None
    inv = np.linalg.inv(factor)
    return inv.T @ inv


class FrameGains:
    """The gains of a batch of updates in the frame, formed (and turned back to x) when first asked for.

    In y, update j's gain is ``K_θ = Ỹ_j L_jj⁻¹`` on θ (its rows ``off …`` those of y_c) and
    ``K_s = P̄⁻ H_sᵀ S_j⁻¹ + V⁻ K_θ`` on y_s (module docstring); in x,
    ``K_x = [K_s; Φ_cc^k K_c]``, a batched product for the whole batch.

    Parameters
    ----------
    makings : tuple of ndarray
        ``(L_jj, Ỹ_jᵀ, P̄⁻ H_sᵀ, V⁻)`` of the N updates, stacked: shapes (N, m, m), (N, m, q),
        (N, s, m), (N, s, q).
    steps : list of int
        The step k into the frame of each (non-decreasing).
    phi_cc : ndarray, shape (n − s, n − s)
        The constant block of one step's Φ.
    ns : int
        Size s of the noise subspace.
    inv : ndarray of int, shape (n,)
        The permutation from y's order back to the model's.
    off : int
        Where y_c starts in θ.
    theta : ndarray of int, shape (q_a,), optional
        The entries of θ that ``Ỹ_jᵀ`` and ``V⁻`` hold (their columns), where they hold only those
        (the compiled frame's active entries; Ỹ is zero on the others); default all.
    """

    def __init__(self, makings, steps, phi_cc, ns, inv, off, theta=None):
        self._makings, self._steps, self._phi, self._ns, self._inv, self._off = makings, steps, phi_cc, ns, inv, off
        self._theta = theta
        self._x = None

    def gain(self, i):
        """The gain of the i-th update in x, shape (n, m).

        Parameters
        ----------
        i : int
            Position of the update in the batch.

        Returns
        -------
        ndarray, shape (n, m)
            Its gain in the model's state order.
        """
        if self._x is None:
            block, yt, pht, vm = self._makings
            ns, first = self._ns, self._steps[0]
            inv = np.linalg.inv(block)  # L_jj⁻¹
            k_theta = np.matmul(yt.transpose(0, 2, 1), inv)  # Ỹ_j L_jj⁻¹
            ks = np.empty((block.shape[0], self._inv.size, block.shape[1]))
            ks[:, :ns] = np.matmul(pht, np.matmul(inv.transpose(0, 2, 1), inv)) + np.matmul(vm, k_theta)
            if self._theta is not None:  # K_θ on all of θ: zero where θ has no variance
                full = np.zeros((k_theta.shape[0], self._off + self._phi.shape[0], k_theta.shape[2]))
                full[:, self._theta] = k_theta
                k_theta = full
            powers = np.empty((self._steps[-1] - first + 1,) + self._phi.shape)
            powers[0] = np.linalg.matrix_power(self._phi, first)
            if len(powers) > 1:
                powers[1:] = doubling_psi(self._phi, powers[0], len(powers) - 1).transpose(1, 0, 2)
            ks[:, ns:] = np.matmul(powers[np.asarray(self._steps) - first], k_theta[:, self._off :])
            self._x, self._makings = ks[:, self._inv], None
        return self._x[i]


class _Observation:
    """One measurement's H and R in the frame's order, and its bias-free update.

    An H that selects m ≤ 3 adjacent states of s with a diagonal R (a position, velocity or
    zero-velocity fix) takes the fast kernel inlined in :meth:`TwoStageFrame.run`: every block
    it reads or writes is a view made once here, S̄ is inverted by cofactors, six numpy calls an
    update; any other H takes :meth:`update`.
    """

    def __init__(self, frame, H, R, kind, axes):
        s, q = frame.ns, frame.q
        self.H, self.R, self.kind, self.axes = H, np.asarray(R, float), kind, tuple(axes)
        hp = np.asarray(H, float)[:, frame.perm]
        self.m, self.h_s = hp.shape[0], hp[:, :s].copy()
        self.h_c = hp[:, s:].copy() if np.any(hp[:, s:]) else None  # turns with the constants: H_c Φ_cc^k
        m, start = self.m, selected_block(H, R, frame.perm, s)
        self.select = start is not None
        self.xt = np.zeros((s + m, s))  # [Aᵀ; K̄ᵀ], Aᵀ = I − H_sᵀ K̄ᵀ
        self.xt[:s] = np.eye(s)
        self.a, self.kt, self.xt_top = self.xt[:s].T, self.xt[s:], self.xt[:s]
        self.yt = np.empty((s + m, s))  # [P̄⁻ Aᵀ; R K̄ᵀ]
        self.yt_t, self.yt_top, self.yt_bot = self.yt.T, self.yt[:s], self.yt[s:]
        self.pm, self.vm, self.theta_c = frame.pm, frame.vm, slice(frame.off, q)
        self.extra = {}  # slot → (S̄, Z, P̄⁻ H_sᵀ) of the general kernel
        if self.select:
            lo, hi = self.lo, self.hi = start, start + m
            self.noise = [float(x) for x in np.diag(self.R)]
            self.at_rows, self.i_rows = self.xt[lo:hi], np.eye(s)[lo:hi].copy()
            self.rows = [pm[lo:hi] for pm in frame.pm]  # H P̄⁻ (P̄⁻ symmetric)
            self.block = [pm[lo:hi, lo:hi] for pm in frame.pm]
            self.s_inv = np.empty((m, m))
            self._flat = self.s_inv.reshape(-1)

    def inverse(self, block):
        """S̄⁻¹ = (block + R)⁻¹ into :attr:`s_inv`, by cofactors; block the symmetric H P̄⁻ Hᵀ as nested lists."""
        if self.m != 3:
            self.s_inv[:] = _small_inverse(
                [
                    [x + (r if j == k else 0.0) for k, x in enumerate(row)]
                    for j, (row, r) in enumerate(zip(block, self.noise))
                ]
            )
            return
        (a, b, c), (_, e, f), (_, _, i) = block
        r0, r1, r2 = self.noise
        a, e, i = a + r0, e + r1, i + r2
        c00, c01, c02 = e * i - f * f, c * f - b * i, b * f - c * e
        det = a * c00 + b * c01 + c * c02
        if not (a > 0.0 and a * e - b * b > 0.0 and det > 0.0):
            raise np.linalg.LinAlgError("innovation covariance not positive definite (3 x 3)")
        r = 1.0 / det
        c01, c02, c12 = c01 * r, c02 * r, (b * c - a * f) * r
        self._flat[:] = (c00 * r, c01, c02, c01, (a * i - c * c) * r, c12, c02, c12, (a * e - b * b) * r)

    def update(self, b, v_out, p_out, hc_y):
        """The same for any H: H_s dense, H_c (turned to the frame: ``hc_y``, m × (n − s)) or None."""
        pm, vm = self.pm[b], self.vm[b]
        hp = self.h_s @ pm  # H_s P̄⁻
        S = hp @ self.h_s.T + self.R
        np.dot(_inverse(S.tolist()), hp, out=self.kt)
        np.subtract(np.eye(pm.shape[0]), self.h_s.T @ self.kt, out=self.xt_top)
        z = self.h_s @ vm  # [H_s V⁻ | H_s D⁻]
        np.dot(self.a, vm, out=v_out)
        if hc_y is not None:  # G = H_s V⁻ + H_c E, V⁺ = A V⁻ − K̄ H_c E
            z[:, self.theta_c] += hc_y
            v_out[:, self.theta_c] -= self.kt.T @ hc_y
        np.dot(pm, self.xt_top, out=self.yt_top)
        np.dot(self.R, self.kt, out=self.yt_bot)
        np.dot(self.yt_t, self.xt, out=p_out)
        self.extra[b] = (S, z, hp.T.copy())

    def batch(self, bs):
        """``(S̄, Z, P̄⁻ H_sᵀ)`` of the updates in slots ``bs`` (a slice or a list), stacked."""
        if self.select:
            lo, hi = self.lo, self.hi
            return (
                self.pm[bs, lo:hi, lo:hi] + self.R,
                self.vm[bs, lo:hi].reshape(-1, self.vm.shape[2]),
                self.pm[bs, :, lo:hi],
            )
        bs = range(self.pm.shape[0])[bs] if isinstance(bs, slice) else bs
        parts = [self.extra.pop(b) for b in bs]
        return (np.array([p[0] for p in parts]), np.concatenate([p[1] for p in parts]), np.array([p[2] for p in parts]))


class TwoStageFrame:
    """An aided run's P between frequent updates as the bias-free filter and its constants (module docstring).

    Parameters
    ----------
    p : ndarray, shape (n, n) [SI²]
        P at the start of the frame, symmetric.
    c : ndarray, shape (n, r) or None
        Cross-covariance ``E[x rᵀ]`` with the raw constants (kept for an attitude event).
    phi : ndarray, shape (n, n)
        One step's transition matrix, of the block form (:func:`holds_block_form`).
    q_s : ndarray, shape (s, s) [SI²]
        One step's process noise on the noise subspace.
    idx : ndarray of int, shape (s,)
        The noise subspace.
    sink : callable
        Called with a list of ``(time, index, type, axes, innovation σ, (FrameGains, i), H)``,
        one per update in order, when the updates' θ rows are conditioned (every :attr:`BATCH`
        updates, at the end of :meth:`run` and by :meth:`covariance`).
    batch : int, optional
        Updates conditioned together (default :attr:`BATCH`); at least the most updates that
        fall at one step.
    """

    #: Steps whose W_k are formed together.
    CHUNK = 256
    #: Updates whose θ rows are conditioned together.
    BATCH = 32

    def __init__(self, p, c, phi, q_s, idx, sink, batch=None):
        n, s = p.shape[0], idx.size
        self.BATCH = self.BATCH if batch is None else max(1, int(batch))
        self.n, self.ns, self.nc, self.sink = n, s, n - s, sink
        self.perm = np.concatenate([idx, np.setdiff1d(np.arange(n), idx)])
        self.inv = np.argsort(self.perm)
        phi = phi[np.ix_(self.perm, self.perm)]
        self.pss, self.pcc = phi[:s, :s].copy(), phi[s:, s:].copy()
        self._phi_half_t, self._q_half = 0.5 * self.pss.T, 0.5 * np.asarray(q_s, float)
        self._phi_i = np.hstack([self.pss, np.eye(s)])
        py = p[np.ix_(self.perm, self.perm)]
        cy = None if c is None else c[self.perm]
        # θ = y_c where y_s enters uncorrelated with the constants, else [y_s(0); y_c] (x̄(0) = 0)
        self.off = 0 if not np.any(py[:s, s:]) else s
        self.q = q = self.off + self.nc
        self.nr = 0 if cy is None else cy.shape[1]
        width = q + self.nr
        self.C = py[s:, s:].copy() if self.off == 0 else py.copy()
        self.er = None if cy is None else (cy[s:].copy() if self.off == 0 else cy.copy())
        self.pb = py[:s, :s].copy() if self.off == 0 else np.zeros((s, s))
        self.vw = np.zeros((self.CHUNK + 1, 2 * s, width))  # slab j: [[V | D] before step j], [W_j | 0]]
        self.vtop = [slab[:s] for slab in self.vw]
        if self.off:
            self.vw[0, :s, :s] = np.eye(s)
        if cy is not None and self.off == 0:
            self.vw[0, :s, q:] = cy[:s]
        self.pm, self.vm = np.empty((self.BATCH, s, s)), np.empty((self.BATCH, s, width))
        self._vw, self._pm, self._vm = list(self.vw), list(self.pm), list(self.vm)  # views made once
        self._t1, self._blk = np.empty((s, s)), np.empty((s, s))
        self._blk_t = self._blk.T
        self.k, self.j, self._w = 0, 0, phi[:s, s:].copy()  # steps into the frame; step in the chunk; W_k
        self._fill_chunk()
        self._obs, self._slots, self._recs, self._rows, self._nrows = {}, [], [], [], 0
        self._tk, self._powers = (0, np.eye(self.nc)), {}

    def _fill_chunk(self):
        """W_k of the next CHUNK steps in the slabs' lower halves (by doubling from the last)."""
        off, q, s = self.off, self.q, self.ns
        ws = doubling_psi(self.pcc.T, self._w.T, self.CHUNK)  # (Φ_sc Φ_cc^(k+j))ᵀ, j = 1 … CHUNK
        self.vw[0, s:, off:q] = self._w
        self.vw[1 : self.CHUNK, s:, off:q] = ws[:, :-1].transpose(1, 2, 0)
        self._w = ws[:, -1].T.copy()
        self.j = 0

    def _next_chunk(self):
        self._condition()  # the recorded rows read V from the slabs
        self.vw[0, : self.ns] = self.vw[self.CHUNK, : self.ns]
        self._fill_chunk()

    def power(self, k):
        """Φ_cc^k, shape (n − s, n − s), formed from the last one asked for.

        Parameters
        ----------
        k : int
            Steps into the frame (not less than the last k asked for).

        Returns
        -------
        ndarray, shape (n − s, n − s)
        """
        k0, t0 = self._tk
        if k0 != k:
            d = k - k0
            step = self._powers.get(d)
            if step is None:
                step = self._powers[d] = np.linalg.matrix_power(self.pcc, d)
            self._tk = (k, step @ t0)
        return self._tk[1]

    def _observation(self, i, t, fixed):
        obs = self._obs.get(i)
        if obs is None:
            obs = self._obs[i] = _Observation(self, *fixed(i, t))
        return obs

    def run(self, steps, fixed):
        """Steps and the updates at their ends; the rows recorded after them.

        Parameters
        ----------
        steps : sequence of (float, tuple of int, bool)
            For each step: its end time [s], the measurements due there (indices, in order) and
            whether a row is recorded after it.
        fixed : callable
            ``fixed(index, time)`` gives measurement index's ``(H, R, type, axes)``.

        Returns
        -------
        ndarray, shape (n_recorded, n) [SI²]
            The recorded rows: the diagonal of P in x after each recorded step.
        """
        dot, add, copyto = np.dot, np.add, np.copyto
        pss, phi_half_t, q_half, phi_i = self.pss, self._phi_half_t, self._q_half, self._phi_i
        t1, blk, blk_t, pb, vw, vtop, pm, vm = (
            self._t1,
            self._blk,
            self._blk_t,
            self.pb,
            self._vw,
            self.vtop,
            self._pm,
            self._vm,
        )
        slots, recs, obs_of, q, batch, chunk = self._slots, self._recs, self._obs, self.q, self.BATCH, self.CHUNK
        j, k, nrows = self.j, self.k, self._nrows
        for t, due, recorded in steps:
            b = len(slots)
            if j == chunk or b + len(due) > batch:
                self.j, self.k, self._nrows = j, k, nrows
                self._next_chunk() if j == chunk else self._condition()
                j, b, nrows = self.j, len(slots), self._nrows
            v_out = vtop[j + 1]
            dot(pss, pb, out=t1)
            dot(t1, phi_half_t, out=blk)
            add(blk, q_half, out=blk)
            if due:  # Φ P̄ Φᵀ + Q_k (symmetric exactly) and [Φ V + W_k | Φ D] into the slot: the prior
                add(blk, blk_t, out=pm[b])
                dot(phi_i, vw[j], out=vm[b])
            else:
                add(blk, blk_t, out=pb)
                dot(phi_i, vw[j], out=v_out)
            j, k = j + 1, k + 1
            for u, i in enumerate(due):
                obs = obs_of.get(i) or self._observation(i, t, fixed)
                if u:  # the next update's prior is the last one's posterior
                    b += 1
                    copyto(pm[b], pb)
                    copyto(vm[b], v_out)
                if obs.select:  # the bias-free Joseph update, K̄ᵀ = S̄⁻¹ H P̄⁻ (P̄⁻ symmetric)
                    kt = obs.kt
                    obs.inverse(obs.block[b].tolist())
                    dot(obs.s_inv, obs.rows[b], out=kt)
                    np.subtract(obs.i_rows, kt, out=obs.at_rows)
                    dot(obs.a, vm[b], out=v_out)
                    dot(pm[b], obs.xt_top, out=obs.yt_top)
                    dot(obs.R, kt, out=obs.yt_bot)
                    dot(obs.yt_t, obs.xt, out=pb)
                else:
                    self.k = k
                    obs.update(b, v_out, pb, None if obs.h_c is None else obs.h_c @ self.power(k))
                slots.append((obs, t, i, k))
                nrows += obs.m
            if recorded:
                recs.append((nrows, pb.diagonal().copy(), v_out[:, :q], k))
        self.j, self.k, self._nrows = j, k, nrows
        self._condition()
        rows, self._rows = self._rows, []
        return np.array(rows).reshape(-1, self.n)

    def run_stretch(self, ends, recorded, updates, fixed):
        """:meth:`run` of steps given as arrays: the same steps, the same rows.

        Parameters
        ----------
        ends : ndarray, shape (N,) [s]
            End time of each step.
        recorded : ndarray of bool, shape (N,)
            Whether a row is recorded after it.
        updates : (ndarray of int, ndarray of int, list of tuple of int)
            The steps with updates: their positions, in order, and for each the index in the list
            (the third item) of the measurements due there (indices, in order).
        fixed : callable
            As for :meth:`run`.

        Returns
        -------
        ndarray, shape (n_recorded, n) [SI²]
        """
        positions, patterns, dues = updates
        due = {a: dues[j] for a, j in zip(positions.tolist(), patterns.tolist())}
        steps = [(t, due.get(a, ()), r) for a, (t, r) in enumerate(zip(ends.tolist(), recorded.tolist()))]
        return self.run(steps, fixed)

    def _stacked(self):
        """The pending updates grouped by H, and their θ rows Z in update order.

        Each group is ``(m, slots, rows, S̄, P̄⁻ H_sᵀ)``: its m, its slot indices, the indices of its
        rows in Z as an array (its_updates, m), or None where one H made every update (its rows
        are then all of Z, in order, and its blocks the diagonal blocks of S and L).
        """
        slots = self._slots
        first = slots[0][0]
        if all(sl[0] is first for sl in slots):
            sbar, Z, pht = first.batch(slice(0, len(slots)))
            return [(first.m, np.arange(len(slots)), None, sbar, pht)], Z
        groups, rows = {}, []
        for b, sl in enumerate(slots):
            groups.setdefault(sl[0], []).append(b)
        parts = {obs: obs.batch(bs) for obs, bs in groups.items()}
        cursor = {obs: 0 for obs in groups}
        for sl in slots:  # Z in update order
            obs = sl[0]
            rows.append(parts[obs][1][cursor[obs] * obs.m : (cursor[obs] + 1) * obs.m])
            cursor[obs] += 1
        starts = np.cumsum([0] + [sl[0].m for sl in slots])
        return [
            (obs.m, np.array(bs), starts[bs][:, None] + np.arange(obs.m), parts[obs][0], parts[obs][2])
            for obs, bs in groups.items()
        ], np.concatenate(rows)

    def _condition(self):
        """Condition θ on the pending updates' rows; form their records and the pending recorded rows."""
        slots, recs = self._slots, self._recs
        if not slots and not recs:
            return
        q, C = self.q, self.C
        yt = L = None
        if slots:
            groups, Z = self._stacked()
            G = Z[:, :q]
            Y = C @ G.T
            S = G @ Y  # S_blk = blockdiag(S̄) + Γ C Γᵀ
            for m, _, ri, sbar, _ in groups:
                if ri is None:  # one H throughout: its blocks are S's diagonal blocks, in order
                    _diagonal_blocks(S, m)[...] += sbar
                else:
                    S[ri[:, :, None], ri[:, None, :]] += sbar
            L = _cholesky(S)
            yt = _lower_solve(L, Y.T)  # Ỹᵀ = L⁻¹ Γ C
        if recs:
            self._rows.extend(self._recorded(recs, yt))
        recs.clear()
        if not slots:
            return
        if self.er is not None:  # cov(θ, r) ← cov(θ, r) − K cov(z, r), K = Ỹ L⁻¹
            self.er -= yt.T @ _lower_solve(L, Z[:, q:] + G @ self.er)
        self.C = C - yt.T @ yt
        self._records(groups, L, yt)
        slots.clear()
        self._nrows = 0

    def _recorded(self, recs, yt):
        """The diagonal of P in x at each recorded step, θ conditioned on the rows applied before it.

        ``C_r = C − Σ_{i ≤ r} Ỹ_i Ỹ_iᵀ`` (the first rows of Ỹᵀ, summed segment by segment between
        the records): the y_s part is ``diag(P̄) + diag(V C_r Vᵀ)``, the constants'
        ``diag(Φ_cc^k C_r Φ_cc^kᵀ)``.
        """
        s, off = self.ns, self.off
        c_r = np.empty((len(recs),) + self.C.shape)
        c_r[:] = self.C
        if yt is not None:
            drop, last = np.zeros(self.C.shape), 0
            for r, (done, _, _, _) in enumerate(recs):
                if done > last:
                    segment = yt[last:done]
                    drop += segment.T @ segment
                    last = done
                c_r[r] -= drop
        v = np.array([r[2] for r in recs])
        t = np.array([self.power(r[3]) for r in recs])
        d = np.empty((len(recs), self.n))
        d[:, :s] = np.array([r[1] for r in recs]) + (np.matmul(v, c_r) * v).sum(axis=2)
        d[:, s:] = (np.matmul(t, c_r[:, off:, off:]) * t).sum(axis=2)
        return d[:, self.inv]

    def _records(self, groups, L, yt):
        """Each update's innovation σ (from L's diagonal blocks) and its gain's makings; handed to the sink."""
        slots, q, out = self._slots, self.q, [None] * len(self._slots)
        for m, bs, ri, _, pht in groups:
            if ri is None:  # one H throughout
                block, theta = np.array(_diagonal_blocks(L, m)), yt.reshape(bs.size, m, q)
            else:
                block, theta = L[ri[:, :, None], ri[:, None, :]], yt[ri]
            sigma = np.sqrt((block**2).sum(axis=2))  # L_jj: S_j = L_jj L_jjᵀ
            gains = FrameGains(
                (block, theta, np.array(pht), self.vm[bs, :, :q]),
                [slots[b][3] for b in bs],
                self.pcc,
                self.ns,
                self.inv,
                self.off,
            )
            for r, (b, sg) in enumerate(zip(bs.tolist(), sigma)):
                out[b] = (sg, (gains, r))
        self.sink(
            [(t, i, obs.kind, obs.axes, sigma, source, obs.H) for (obs, t, i, _), (sigma, source) in zip(slots, out)]
        )

    def _v_now(self):
        # [V | D] after the last step
        return self.vtop[self.j]

    def covariance(self):
        """P and ``E[x rᵀ]`` in x (the model's order): P symmetrised, P before symmetrising, E[x rᵀ].

        Returns
        -------
        p : ndarray, shape (n, n) [SI²]
        raw : ndarray, shape (n, n) [SI²]
        c : ndarray, shape (n, r) or None
        """
        self._condition()
        s, off, q, C = self.ns, self.off, self.q, self.C
        t = self.power(self.k)
        vd = self._v_now()
        v = vd[:, :q]
        vc = v @ C
        raw = np.empty((self.n, self.n))
        raw[:s, :s] = self.pb + vc @ v.T
        raw[:s, s:] = vc[:, off:] @ t.T
        raw[s:, :s] = t @ vc[:, off:].T
        raw[s:, s:] = t @ C[off:, off:] @ t.T
        raw = raw[np.ix_(self.inv, self.inv)]
        c = None
        if self.er is not None:
            c = np.empty((self.n, self.nr))
            c[:s] = vd[:, q:] + v @ self.er
            c[s:] = t @ self.er[off:]
            c = c[self.inv]
        return 0.5 * (raw + raw.T), raw, c


def _diagonal_blocks(A, m):
    """The m × m blocks on the diagonal of a square A, as a view of shape (n / m, m, m)."""
    s0, s1 = A.strides
    return np.lib.stride_tricks.as_strided(A, shape=(A.shape[0] // m, m, m), strides=(m * (s0 + s1), s0, s1))


def _cholesky(S):
    """Lower Cholesky factor of the stacked innovation covariance (LAPACK dpotrf)."""
    L, info = lapack.dpotrf(S, lower=1, clean=1)
    if info:
        raise np.linalg.LinAlgError(f"innovation covariance not positive definite ({S.shape[0]} rows)")
    return L


def _lower_solve(L, B):
    """L⁻¹ B for a lower-triangular L (LAPACK dtrtrs)."""
    X, info = lapack.dtrtrs(L, B, lower=1)
    if info:
        raise np.linalg.LinAlgError("singular Cholesky factor")
    return X
