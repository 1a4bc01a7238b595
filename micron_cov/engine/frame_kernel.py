"""The two-stage frame's steps, fixes, conditioning and recorded rows as one compiled loop (numba).

Pure numerics: no model, no scenario, no I/O. The same algorithm as
:meth:`micron_cov.engine.two_stage.TwoStageFrame.run` (module docstring there), for
measurements that select m ≤ 3 adjacent states of the noise subspace with a diagonal R
(position, velocity, zero-velocity fixes), written as loops so that a step and a fix cost their
flops and not a numpy call each:

* a step: ``P̄⁻ = Φ_ss P̄ Φ_ssᵀ + Q_k`` (symmetrised), ``V⁻ = Φ_ss V + W_k E``; then
  ``W ← W Φ_cc``, ``T ← T Φ_cc`` (``W_k = Φ_sc Φ_cc^k``, ``T = Φ_cc^k``);
* a fix: ``S̄ = H_s P̄⁻ H_sᵀ + R``, ``K̄ = P̄⁻ H_sᵀ S̄⁻¹``, the Joseph form
  ``P̄ = A P̄⁻ Aᵀ + K̄ R K̄ᵀ`` (``A = I − K̄ H_s``, applied as ``P̄⁻ − K̄ (H_s P̄⁻)``: H_s selects),
  ``V = A V⁻``;
* θ conditioned on the fix at once (the numpy path's batch of one: the batch there spreads the
  cost of a numpy call over 32 fixes, which a compiled loop does not pay; a batch of one is the
  fewest flops): ``G = H_s V⁻``, ``S = S̄ + G C Gᵀ = L Lᵀ``, ``Ỹᵀ = L⁻¹ G C``,
  ``C ← C − Ỹ Ỹᵀ``, and ``cov(θ, r) ← cov(θ, r) − Ỹ L⁻¹ (H_s D⁻ + G cov(θ, r))``;
* a recorded row: ``diag(P̄ + V C Vᵀ)`` on s, ``diag(T C_cc Tᵀ)`` on the constants (y order).

Each fix leaves its innovation σ (the row norms of L), L, Ỹᵀ, ``P̄⁻ H_sᵀ`` and V⁻: what
:class:`micron_cov.engine.two_stage.FrameGains` forms the gain from.

numba is imported at the first call of :func:`frame_kernel`, never at import: compiled once
(``cache=True``: the machine code is kept beside this file, or in numba's cache directory, and
loaded by every later process), one signature.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import ArgumentValueError
from .two_stage import FrameGains, TwoStageFrame, selected_block

__all__ = [
    "CompiledFrame",
    "frame_kernel",
    "compiled_frame_holds",
    "use_compiled",
    "KERNEL_ENV",
    "AMORTISED_UPDATES",
    "FRAME_OK",
    "FRAME_NOT_PD",
]

#: The environment variable that picks the frame's path: ``numpy`` (the reference), ``numba``, or
#: ``auto`` (the default: numba where the run's updates amortise its import, :data:`AMORTISED_UPDATES`).
KERNEL_ENV = "MICRON_COV_KERNEL"
#: Updates of a run from which ``auto`` takes the compiled loop: importing numba and loading the
#: cached loop costs 0.3–0.5 s in a fresh process; the loop saves 5–10 µs a fix (benchmarks/aided.py).
AMORTISED_UPDATES = 50_000

#: Status of :func:`frame_kernel`'s loop: all steps done.
FRAME_OK = 0
#: Status: an innovation covariance was not positive definite (the step index is returned beside it).
FRAME_NOT_PD = 1

_COMPILED = None  # the njit dispatcher, made at the first call


def frame_kernel():
    """The compiled loop (numba's njit of :func:`_frame_steps`), compiled or loaded from the cache once.

    Returns
    -------
    callable
        ``f(...) -> (status, step reached)``: :data:`FRAME_OK` or :data:`FRAME_NOT_PD` and the step.
    """
    global _COMPILED
    if _COMPILED is None:
        import numba

        # reassociation and FMA contraction let the row loops vectorise; no flag that assumes finite
        # values, so a NaN still fails the positive-definiteness tests
        jit = numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
        helpers = globals()
        for name in ("_product", "_cholesky_into", "_spd_inverse"):  # compiled first: the loop calls them
            helpers[name] = jit(helpers[name])
        # the gathered sums stay scalar: vectorised, they become gathers, slower on these sizes
        helpers["_sparse_product"] = numba.njit(cache=True, nogil=True)(helpers["_sparse_product"])
        _COMPILED = jit(_frame_steps)
    return _COMPILED


def use_compiled(n_updates):
    """Whether an aided run takes the compiled frame (:data:`KERNEL_ENV`; ``auto`` by its update count).

    Parameters
    ----------
    n_updates : int
        The run's measurement updates.

    Returns
    -------
    bool

    Raises
    ------
    ArgumentValueError
        If the variable holds anything but ``auto``, ``numba`` or ``numpy``.
    """
    choice = os.environ.get(KERNEL_ENV, "auto").strip().lower() or "auto"
    if choice not in ("auto", "numba", "numpy"):
        raise ArgumentValueError(f"{KERNEL_ENV}: expected auto, numba or numpy, got {choice[:40]!r}")
    return choice == "numba" or (choice == "auto" and n_updates >= AMORTISED_UPDATES)


def compiled_frame_holds(observations, perm, ns):
    """Whether every measurement is a fix :class:`CompiledFrame` takes (:func:`~micron_cov.engine.two_stage.selected_block`).

    Parameters
    ----------
    observations : iterable of (H, R)
        Each measurement's observation matrix (model order) and noise covariance.
    perm : ndarray of int, shape (n,)
        The frame's order (the noise subspace first).
    ns : int
        Size s of the noise subspace.

    Returns
    -------
    bool
    """
    return all(selected_block(H, R, perm, ns) is not None for H, R in observations)


class CompiledFrame(TwoStageFrame):
    """:class:`~micron_cov.engine.two_stage.TwoStageFrame` with its steps and fixes in the compiled loop.

    Takes the same arguments and answers the same calls (:meth:`run`, :meth:`covariance`,
    :meth:`power`, the sink's records); every measurement must be one that
    :func:`compiled_frame_holds`. θ is conditioned after every fix (module docstring), so
    nothing is pending between calls.

    Parameters
    ----------
    p : ndarray, shape (n, n) [SI²]
        P at the start of the frame, symmetric.
    c : ndarray, shape (n, r) or None
        Cross-covariance ``E[x rᵀ]`` with the raw constants (kept for an attitude event).
    phi : ndarray, shape (n, n)
        One step's transition matrix, of the block form.
    q_s : ndarray, shape (s, s) [SI²]
        One step's process noise on the noise subspace.
    idx : ndarray of int, shape (s,)
        The noise subspace.
    sink : callable
        Called with the records of the fixes of each call, as :class:`TwoStageFrame`'s.
    batch : int, optional
        Unused by the loop (it conditions every fix at once); kept for the numpy frame's slots.
    """

    CHUNK = 0  # no slabs of W_k: the loop steps W and Φ_cc^k itself

    def __init__(self, p, c, phi, q_s, idx, sink, batch=None):
        super().__init__(p, c, phi, q_s, idx, sink, batch)
        s = self.ns
        self.v = np.ascontiguousarray(self.vw[0, :s])  # [V | D]
        self.w, self.t = np.ascontiguousarray(self._w), np.eye(self.nc)  # W_k = Φ_sc Φ_cc^k, Φ_cc^k
        self.qk = np.ascontiguousarray(2.0 * self._q_half)
        self.er_k = np.zeros((self.q, 0)) if self.er is None else self.er
        self._pm1, self._vm1 = np.empty((s, s)), np.empty_like(self.v)
        self._index, self._measured, self._lo, self._m, self._r = {}, [], [], [], []
        cols = [np.flatnonzero(col) for col in self.pcc.T]  # Φ_cc in compressed columns (sparse, as its powers)
        self._pcc_rows = (
            np.cumsum([0] + [c.size for c in cols]).astype(np.int64),
            np.concatenate(cols).astype(np.int64),
            np.concatenate([col[c] for col, c in zip(self.pcc.T, cols)]),
        )
        self._kernel = frame_kernel()

    def _fill_chunk(self):
        pass

    def _v_now(self):
        return self.v

    def _slot(self, i, t, fixed):
        # the position of measurement i in the loop's tables (lo, m, R's diagonal), made once
        j = self._index.get(i)
        if j is None:
            obs = self._observation(i, t, fixed)
            if not obs.select:
                raise ValueError(f"measurement {i} is not a fix the compiled frame takes")
            j = self._index[i] = len(self._lo)
            obs.index = i
            self._measured.append(i)
            self._lo.append(obs.lo)
            self._m.append(obs.m)
            self._r.append(np.pad(np.diag(obs.R), (0, 3 - obs.m)))
            self._tables = (np.array(self._lo, np.int64), np.array(self._m, np.int64), np.array(self._r))
        return j

    def run(self, steps, fixed):
        """Steps and the updates at their ends; the rows recorded after them (as :meth:`TwoStageFrame.run`).

        Parameters
        ----------
        steps : sequence of (float, tuple of int, bool)
            For each step: its end time [s], the measurements due there and whether a row is recorded.
        fixed : callable
            ``fixed(index, time)`` gives measurement index's ``(H, R, type, axes)``.

        Returns
        -------
        ndarray, shape (n_recorded, n) [SI²]
            The diagonal of P in x after each recorded step.
        """
        ends = np.array([t for t, _, _ in steps], float)
        recorded = np.array([r for _, _, r in steps], np.bool_)
        return self.run_stretch(ends, recorded, [(a, due) for a, (_, due, _) in enumerate(steps) if due], fixed)

    def run_stretch(self, ends, recorded, updates, fixed):
        """The same steps given as arrays (:meth:`TwoStageFrame.run_stretch`), in one call of the loop.

        Parameters
        ----------
        ends : ndarray, shape (N,) [s]
            End time of each step.
        recorded : ndarray of bool, shape (N,)
            Whether a row is recorded after it.
        updates : list of (int, tuple of int)
            ``(step position, measurements due)`` of the steps with updates, in order.
        fixed : callable
            ``fixed(index, time)`` gives measurement index's ``(H, R, type, axes)``.

        Returns
        -------
        ndarray, shape (n_recorded, n) [SI²]
            The diagonal of P in x after each recorded step.

        Raises
        ------
        numpy.linalg.LinAlgError
            If an innovation covariance is not positive definite.
        """
        n = ends.size
        ptr = np.zeros(n + 1, np.int64)
        pos, dues = [a for a, _ in updates], [due for _, due in updates]
        if dues and all(due is dues[0] for due in dues):  # one pattern throughout (the due tuples are shared)
            slots = [self._slot(i, float(ends[pos[0]]), fixed) for i in dues[0]]
            ptr[np.array(pos) + 1] = len(slots)
            which, at = np.tile(slots, len(pos)), np.repeat(pos, len(slots))
        else:
            which, at = [], []
            for a, due in updates:
                ptr[a + 1] = len(due)
                for i in due:
                    which.append(self._slot(i, float(ends[a]), fixed))
                    at.append(a)
        np.cumsum(ptr, out=ptr)
        nf, s, q = len(which), self.ns, self.q
        rows = np.empty((int(np.count_nonzero(recorded)), self.n))
        sigma, chol, ytr = np.zeros((nf, 3)), np.zeros((nf, 3, 3)), np.empty((nf, 3, q))
        pht, vprior = np.empty((nf, s, 3)), np.empty((nf, s, q))
        lo, m, r = self._tables if nf else (np.zeros(1, np.int64), np.ones(1, np.int64), np.ones((1, 3)))
        which = np.array(which, np.int64)
        status, reached = self._kernel(
            self.pss, self.qk, *self._pcc_rows, self.pb, self.v, self.w, self.t, self.C, self.er_k, self.off,
            ptr, which, np.ascontiguousarray(recorded, np.bool_), lo, m, r,
            rows, sigma, chol, ytr, pht, vprior, self._pm1, self._vm1,
        )  # fmt: skip
        if status != FRAME_OK:
            raise np.linalg.LinAlgError(f"innovation covariance not positive definite (at {ends[reached]} s)")
        if nf:
            at = np.asarray(at)
            self._hand_over(ends[at].tolist(), (self.k + 1 + at).tolist(), which, (sigma, chol, ytr, pht, vprior))
        self.k += n
        self._tk = (self.k, self.t.copy())
        return rows[:, self.inv]

    def _hand_over(self, times, ks, which, made):
        # the fixes' records to the sink: σ and the gains' makings, one FrameGains per m
        sigma, chol, ytr, pht, vprior = made
        obs = [self._obs[i] for i in self._measured]
        ms = np.array(self._m)[which]
        sources, sigmas = [None] * len(times), [None] * len(times)
        for m in np.unique(ms).tolist():
            at = np.flatnonzero(ms == m)
            pick = (lambda a: a) if at.size == ms.size else (lambda a: a[at])
            made_m = (pick(chol)[:, :m, :m], pick(ytr)[:, :m], pick(pht)[:, :, :m], pick(vprior))
            gains = FrameGains(made_m, [ks[b] for b in at.tolist()], self.pcc, self.ns, self.inv, self.off)
            for r, (b, sg) in enumerate(zip(at.tolist(), list(pick(sigma)[:, :m]))):
                sources[b], sigmas[b] = (gains, r), sg
        fixes = [obs[j] for j in which.tolist()]
        self.sink(
            list(
                zip(
                    times,
                    [o.index for o in fixes],
                    [o.kind for o in fixes],
                    [o.axes for o in fixes],
                    sigmas,
                    sources,
                    [o.H for o in fixes],
                )
            )
        )


def _frame_steps(
    pss,
    qk,
    pcc_ptr,
    pcc_row,
    pcc_val,
    pb,
    v,
    w,
    t,
    C,
    er,
    off,
    due_ptr,
    due_obs,
    recorded,
    obs_lo,
    obs_m,
    obs_r,
    rows,
    sigma,
    chol,
    ytr,
    pht,
    vprior,
    pm,
    vm,
):
    # One call: every step of `recorded` with its fixes `due_obs[due_ptr[i]:due_ptr[i+1]]` (indices
    # into obs_lo, obs_m, obs_r) and a row into `rows` where `recorded[i]`. The state (pb, v, w, t,
    # C, er) is updated in place; per fix its σ, L, Ỹᵀ, P̄⁻ H_sᵀ and V⁻[:, :q] go into sigma, chol,
    # ytr, pht, vprior. pm, vm: scratch for the prior. Loops run along rows (contiguous).
    s = pss.shape[0]
    nc = t.shape[0]
    q = C.shape[0]
    width = v.shape[1]
    nr = er.shape[1]
    t1 = np.empty((s, s))
    wn = np.empty((s, nc))
    tn = np.empty((nc, nc))
    kt = np.empty((3, s))
    hb = np.empty((3, s))
    bt = np.empty((s, s))
    yy = np.empty((3, q))
    yt = np.empty((3, q))
    lt = np.zeros((3, 3))
    sb = np.empty((3, 3))
    sinv = np.empty((3, 3))
    scratch = np.empty((3, 3))
    zr = np.empty((3, max(nr, 1)))
    vc = np.empty((s, q))
    tc = np.empty((nc, nc))
    nfix = 0
    nrow = 0
    for step in range(recorded.shape[0]):
        # the step: P̄⁻ = sym(Φ P̄ Φᵀ) + Q_k, V⁻ = Φ_ss V + W_k E, then W ← W Φ_cc, T ← T Φ_cc
        _product(pss, pb, t1)
        for i in range(s):
            for j in range(i + 1):
                acc = 0.0
                for l in range(s):
                    acc += t1[i, l] * pss[j, l]
                bt[i, j] = acc
        for i in range(s):
            for j in range(i + 1):
                pm[i, j] = pm[j, i] = bt[i, j] + qk[i, j]
        _product(pss, v, vm)
        for i in range(s):
            for j in range(nc):
                vm[i, off + j] += w[i, j]
        _sparse_product(w, pcc_ptr, pcc_row, pcc_val, wn)
        w[:, :] = wn
        _sparse_product(t, pcc_ptr, pcc_row, pcc_val, tn)
        t[:, :] = tn
        first = due_ptr[step]
        last = due_ptr[step + 1]
        if first == last:
            pb[:, :] = pm
            v[:, :] = vm
        for u in range(first, last):
            if u > first:  # the next fix's prior is the last one's posterior
                pm[:, :] = pb
                vm[:, :] = v
            o = due_obs[u]
            lo = obs_lo[o]
            m = obs_m[o]
            # S̄ = H_s P̄⁻ H_sᵀ + R and its inverse; K̄ᵀ = S̄⁻¹ H_s P̄⁻ (m × s)
            for a in range(m):
                for b in range(m):
                    sb[a, b] = pm[lo + a, lo + b]
                sb[a, a] += obs_r[o, a]
            if not _cholesky_into(sb, lt, m):
                return FRAME_NOT_PD, step
            _spd_inverse(lt, sinv, scratch, m)
            for a in range(m):
                for j in range(s):
                    kt[a, j] = 0.0
                for b in range(m):
                    c = sinv[a, b]
                    for j in range(s):
                        kt[a, j] += c * pm[lo + b, j]
            # the Joseph form with A = I − K̄ H_s: B = P̄⁻ Aᵀ = P̄⁻ − (P̄⁻ H_sᵀ) K̄ᵀ,
            # P̄ = A B + K̄ R K̄ᵀ = B − K̄ (H_s B − R K̄ᵀ), symmetrised
            bt[:, :] = pm
            for i in range(s):
                for a in range(m):
                    c = pm[i, lo + a]
                    for j in range(s):
                        bt[i, j] -= c * kt[a, j]
            for a in range(m):
                r = obs_r[o, a]
                for j in range(s):
                    hb[a, j] = bt[lo + a, j] - r * kt[a, j]
            for i in range(s):
                for a in range(m):
                    c = kt[a, i]
                    for j in range(s):
                        bt[i, j] -= c * hb[a, j]
            for i in range(s):
                for j in range(i + 1):
                    pb[i, j] = pb[j, i] = 0.5 * (bt[i, j] + bt[j, i])
            # V = A V⁻ = V⁻ − K̄ (H_s V⁻)
            v[:, :] = vm
            for i in range(s):
                for a in range(m):
                    c = kt[a, i]
                    for j in range(width):
                        v[i, j] -= c * vm[lo + a, j]
            # θ measured by G θ + ν̄, G = H_s V⁻[:, :q]: Y = C Gᵀ (as rows G C), S = S̄ + G Y = L Lᵀ
            for a in range(m):
                for j in range(q):
                    yy[a, j] = 0.0
                for l in range(q):
                    c = vm[lo + a, l]
                    for j in range(q):
                        yy[a, j] += c * C[l, j]
            for a in range(m):
                for b in range(a + 1):
                    acc = 0.0
                    for j in range(q):
                        acc += yy[a, j] * vm[lo + b, j]
                    sb[a, b] = sb[b, a] = 0.5 * (sb[a, b] + sb[b, a]) + acc
            if not _cholesky_into(sb, lt, m):
                return FRAME_NOT_PD, step
            # Ỹᵀ = L⁻¹ G C (forward substitution), C ← C − Ỹ Ỹᵀ
            for a in range(m):
                for j in range(q):
                    yt[a, j] = yy[a, j]
                for b in range(a):
                    c = lt[a, b]
                    for j in range(q):
                        yt[a, j] -= c * yt[b, j]
                c = 1.0 / lt[a, a]
                for j in range(q):
                    yt[a, j] *= c
            if nr:  # cov(θ, r) ← cov(θ, r) − Ỹ L⁻¹ (H_s D⁻ + G cov(θ, r))
                for a in range(m):
                    for j in range(nr):
                        zr[a, j] = vm[lo + a, q + j]
                    for l in range(q):
                        c = vm[lo + a, l]
                        for j in range(nr):
                            zr[a, j] += c * er[l, j]
                    for b in range(a):
                        c = lt[a, b]
                        for j in range(nr):
                            zr[a, j] -= c * zr[b, j]
                    c = 1.0 / lt[a, a]
                    for j in range(nr):
                        zr[a, j] *= c
                for i in range(q):
                    for a in range(m):
                        c = yt[a, i]
                        for j in range(nr):
                            er[i, j] -= c * zr[a, j]
            for i in range(q):
                for a in range(m):
                    c = yt[a, i]
                    for j in range(i + 1):
                        C[i, j] -= c * yt[a, j]
                for j in range(i):
                    C[j, i] = C[i, j]
            # what the gain is formed from, and the innovation σ (√diag S: L's row norms)
            for a in range(m):
                acc = 0.0
                for b in range(a + 1):
                    chol[nfix, a, b] = lt[a, b]
                    acc += lt[a, b] * lt[a, b]
                sigma[nfix, a] = np.sqrt(acc)
                for j in range(q):
                    ytr[nfix, a, j] = yt[a, j]
                for i in range(s):
                    pht[nfix, i, a] = pm[i, lo + a]
            for i in range(s):
                for j in range(q):
                    vprior[nfix, i, j] = vm[i, j]
            nfix += 1
        if recorded[step]:  # diag(P̄ + V C Vᵀ) on s, diag(T C_cc Tᵀ) on the constants
            for i in range(s):
                for j in range(q):
                    vc[i, j] = 0.0
                for l in range(q):
                    c = v[i, l]
                    for j in range(q):
                        vc[i, j] += c * C[l, j]
                acc = pb[i, i]
                for j in range(q):
                    acc += vc[i, j] * v[i, j]
                rows[nrow, i] = acc
            for i in range(nc):
                for j in range(nc):
                    tc[i, j] = 0.0
                for l in range(nc):
                    c = t[i, l]
                    if c != 0.0:
                        for j in range(nc):
                            tc[i, j] += c * C[off + l, off + j]
                acc = 0.0
                for j in range(nc):
                    acc += tc[i, j] * t[i, j]
                rows[nrow, s + i] = acc
            nrow += 1
    return FRAME_OK, recorded.shape[0]


def _product(a, b, out):
    # out = a b, along rows; a's zero entries skipped (Φ and its powers are sparse).
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            out[i, j] = 0.0
        for l in range(a.shape[1]):
            c = a[i, l]
            if c != 0.0:
                for j in range(b.shape[1]):
                    out[i, j] += c * b[l, j]


def _sparse_product(a, ptr, row, val, out):
    # out = a B for B in compressed columns (ptr, row, val): each entry a gathered sum.
    for i in range(a.shape[0]):
        for j in range(out.shape[1]):
            acc = 0.0
            for p in range(ptr[j], ptr[j + 1]):
                acc += a[i, row[p]] * val[p]
            out[i, j] = acc


def _cholesky_into(a, out, m):
    # Lower Cholesky factor of the leading m × m block of a into out; False if not positive definite.
    for i in range(m):
        for j in range(i + 1):
            acc = a[i, j]
            for k in range(j):
                acc -= out[i, k] * out[j, k]
            if i == j:
                if not acc > 0.0:
                    return False
                out[i, i] = np.sqrt(acc)
            else:
                out[i, j] = acc / out[j, j]
        for j in range(i + 1, m):
            out[i, j] = 0.0
    return True


def _spd_inverse(lt, out, inv, m):
    # (L Lᵀ)⁻¹ = L⁻ᵀ L⁻¹ from the lower factor L (m ≤ 3), into out; inv: scratch for L⁻¹.
    for j in range(m):
        for i in range(j):
            inv[i, j] = 0.0
        inv[j, j] = 1.0 / lt[j, j]
        for i in range(j + 1, m):
            acc = 0.0
            for k in range(j, i):
                acc -= lt[i, k] * inv[k, j]
            inv[i, j] = acc / lt[i, i]
    for i in range(m):
        for j in range(m):
            acc = 0.0
            for k in range(max(i, j), m):
                acc += inv[k, i] * inv[k, j]
            out[i, j] = acc
