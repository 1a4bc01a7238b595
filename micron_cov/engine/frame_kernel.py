"""The two-stage frame's steps, fixes, conditioning and recorded rows as one compiled loop (numba).

Pure numerics: no model, no scenario, no I/O. The same algorithm as
:meth:`micron_cov.engine.two_stage.TwoStageFrame.run` (module docstring there), for
measurements that select m ≤ 3 adjacent states of the noise subspace with a diagonal R
(position, velocity, zero-velocity fixes), written as loops so that a step and a fix cost their
flops and not a numpy call each:

* a step: ``P̄⁻ = Φ_ss P̄ Φ_ssᵀ + Q_k`` (symmetrised), ``V⁻ = Φ_ss V + Φ_sc T E``; then
  ``T ← Φ_cc T`` (``T = Φ_cc^k``, ``W_k = Φ_sc Φ_cc^k``);
* a fix: ``S̄ = H_s P̄⁻ H_sᵀ + R``, ``K̄ = P̄⁻ H_sᵀ S̄⁻¹``, the Joseph form
  ``P̄ = A P̄⁻ Aᵀ + K̄ R K̄ᵀ`` (``A = I − K̄ H_s``, applied as ``P̄⁻ − K̄ (H_s P̄⁻)``: H_s selects),
  ``V = A V⁻``;
* θ conditioned on the fix at once (the numpy path's batch of one: the batch there spreads the
  cost of a numpy call over 32 fixes, which a compiled loop does not pay; a batch of one is the
  fewest flops): ``G = H_s V⁻``, ``S = S̄ + G C Gᵀ = L Lᵀ``, ``Ỹᵀ = L⁻¹ G C``,
  ``C ← C − Ỹ Ỹᵀ``, and ``cov(θ, r) ← cov(θ, r) − Ỹ L⁻¹ (H_s D⁻ + G cov(θ, r))``;
* a recorded row: ``diag(P̄ + V C Vᵀ)`` on s, ``diag(T C_cc Tᵀ)`` on the constants (y order).

θ is carried on its active entries only: those with a variance or a covariance with the raw
constants (13 of the 30 constants in the laboratory case). An entry without either stays without
through every fix (its rows of ``G C`` and Ỹ are exact zeros), and nothing of P reads V's columns
for it, so V, C and cov(θ, r) drop them, and T is kept on the active constants' columns only, on
the entries where some power of Φ_cc can be non-zero there (30 of 390 in the laboratory case):
``Φ_sc T`` and ``Φ_cc T`` then cost those entries' column lengths, and Φ_ss P̄ Φ_ssᵀ runs over
Φ_ss's non-zeros. Each fix leaves its innovation σ (the row norms of L), L, Ỹᵀ, ``P̄⁻ H_sᵀ`` and
V⁻: what :class:`micron_cov.engine.two_stage.FrameGains` forms the gain from; a call's fixes reach
the sink as one :class:`~micron_cov.engine.frame_records.FrameRecords`, whose records are made
when read.

numba is imported at the first call of :func:`frame_kernel`, never at import: compiled once
(``cache=True``: the machine code is kept beside this file, or in numba's cache directory, and
loaded by every later process), one signature.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from ..compile_cache import cached_jit, has_index
from ..errors import ArgumentValueError
from .frame_records import FrameRecords
from .two_stage import FrameGains, TwoStageFrame, selected_block

__all__ = [
    "CompiledFrame",
    "frame_kernel",
    "frame_kernel_cached",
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
#: cached loop costs 0.5–0.6 s in a fresh process, and the whole ``micron-cov propagate`` saves about
#: 20 µs a fix; the two paths were level from 35 000 to 43 000 updates (docs/aided.md, "Cost").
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
        # reassociation and FMA contraction let the row loops vectorise; no flag that assumes finite
        # values, so a NaN still fails the positive-definiteness tests
        # error_model="numpy": a division is not checked for a zero divisor (each divides by a factor's
        # diagonal that the positive-definiteness test before it has proved positive)
        options = {"nogil": True, "error_model": "numpy", "fastmath": {"reassoc", "contract"}}

        def jit(func):
            return cached_jit(func, **options)

        helpers = globals()
        for name in ("_rows_product", "_cholesky_into", "_spd_inverse"):  # compiled first: the loop calls them
            helpers[name] = jit(helpers[name])
        _COMPILED = jit(_frame_steps)
    return _COMPILED


def frame_kernel_cached():
    """Whether numba's cache already holds this version of the compiled loop (a first run on a machine compiles it).

    Looks for the index file numba writes for :func:`_frame_steps` (named by its line and the
    Python version), no older than this module's source, wherever numba keeps this module's
    cache (:func:`micron_cov.compile_cache.cache_folder`); a cache made for another machine or
    numba is recompiled all the same, so True is a good guess, not a promise. numba is not
    imported.

    Returns
    -------
    bool
    """
    version = f"py{sys.version_info[0]}{sys.version_info[1]}"
    name = f"frame_kernel._frame_steps-{_frame_steps.__code__.co_firstlineno}.{version}.nbi"
    return has_index(__file__, name, newer_than=Path(__file__).stat().st_mtime)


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
    nothing is pending between calls. The loop carries only θ's active entries (those with a
    variance or a covariance with the raw constants: a constant without variance stays exactly
    without, an update never reaches it), and Φ_cc^k on their columns; the sink is handed the
    fixes of each call as a :class:`~micron_cov.engine.frame_records.FrameRecords`.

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

    CHUNK = 0  # no slabs of W_k: the loop steps Φ_cc^k itself

    def __init__(self, p, c, phi, q_s, idx, sink, batch=None):
        super().__init__(p, c, phi, q_s, idx, sink, batch)
        s, q, off = self.ns, self.q, self.off
        live = np.any(self.C != 0, axis=1)
        if self.er is not None:
            live |= np.any(self.er != 0, axis=1)
        self.active = act = np.flatnonzero(live)  # θ's active entries, in order: y_s(0)'s first
        self.na_s = int(np.count_nonzero(act < off))
        self.ca = np.ascontiguousarray(self.C[np.ix_(act, act)])
        self.era = np.ascontiguousarray(self.er[act]) if self.er is not None else np.zeros((act.size, 0))
        self.va = np.ascontiguousarray(self.vw[0, :s][:, np.concatenate([act, np.arange(q, q + self.nr)])])
        self.ta = np.ascontiguousarray(np.eye(self.nc)[:, act[self.na_s :] - off])  # Φ_cc^k on the active constants
        self.qk = np.ascontiguousarray(2.0 * self._q_half)
        reach = self.ta != 0  # where Φ_cc^k can be non-zero on those columns, for any k
        while True:
            wider = reach | ((self.pcc != 0).astype(np.int64) @ reach.astype(np.int64) > 0)
            if np.array_equal(wider, reach):
                break
            reach = wider
        self._sparse = (
            *_compressed(self.pss),  # rows of Φ_ss
            *_compressed(self.pcc.T),  # columns of Φ_cc
            *_compressed(self._w.T),  # columns of Φ_sc (W_0)
            *_compressed(reach.T)[:2],  # Φ_cc^k's pattern by columns
            *_compressed(reach)[:2],  # and by rows
        )
        self._pm1, self._vm1 = np.empty((s, s)), np.empty_like(self.va)
        self._index, self._measured, self._lo, self._m, self._r = {}, [], [], [], []
        self._pattern_slots = {}
        self._gain_frame = (self.pcc, self.ns, self.inv, self.off, self.active)
        self._kernel = frame_kernel()

    def _fill_chunk(self):
        pass

    def _slot(self, i, t, fixed):
        # the position of measurement i in the loop's tables (lo, m, R's diagonal), made once
        j = self._index.get(i)
        if j is None:
            obs = self._observation(i, t, fixed)
            if not obs.select:
                raise ValueError(f"measurement {i} is not a fix the compiled frame takes")
            j = self._index[i] = len(self._lo)
            obs.index = i
            self._measured.append(obs)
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
        dues = sorted({due for _, due, _ in steps if due})
        at = [(a, dues.index(due)) for a, (_, due, _) in enumerate(steps) if due]
        updates = (np.array([a for a, _ in at], np.int64), np.array([j for _, j in at], np.int64), dues)
        return self.run_stretch(ends, recorded, updates, fixed)

    def run_stretch(self, ends, recorded, updates, fixed):
        """The same steps given as arrays (:meth:`TwoStageFrame.run_stretch`), in one call of the loop.

        Parameters
        ----------
        ends : ndarray, shape (N,) [s]
            End time of each step.
        recorded : ndarray of bool, shape (N,)
            Whether a row is recorded after it.
        updates : (ndarray of int, ndarray of int, list of tuple of int)
            The steps with updates: their positions, in order, and for each the index in the list
            (the third item) of the measurements due there.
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
        n, (pos, pattern, dues) = ends.size, updates
        which, count = self._fixes(pos, pattern, dues, ends, fixed)
        ptr = np.zeros(n + 1, np.int64)
        ptr[pos + 1] = count
        np.cumsum(ptr, out=ptr)
        nf, s, qa = which.size, self.ns, self.active.size
        rows = np.empty((int(np.count_nonzero(recorded)), self.n))
        sigma, chol, ytr = np.zeros((nf, 3)), np.zeros((nf, 3, 3)), np.empty((nf, 3, qa))
        pht, vprior = np.empty((nf, s, 3)), np.empty((nf, s, qa))
        lo, m, r = self._tables if nf else (np.zeros(1, np.int64), np.ones(1, np.int64), np.ones((1, 3)))
        status, reached = self._kernel(
            self.pss, *self._sparse[:3], self.qk, *self._sparse[3:], self.pb, self.va, self.ta, self.ca, self.era, self.na_s,
            ptr, which, np.ascontiguousarray(recorded, np.bool_), lo, m, r,
            rows, sigma, chol, ytr, pht, vprior, self._pm1, self._vm1,
        )  # fmt: skip
        if status != FRAME_OK:
            raise np.linalg.LinAlgError(f"innovation covariance not positive definite (at {ends[reached]} s)")
        if nf:
            at = np.repeat(pos, count)
            self._hand_over(ends[at], self.k + 1 + at, which, (sigma, chol, ytr, pht, vprior))
        self.k += n
        return rows[:, self.inv]

    def _fixes(self, pos, pattern, dues, ends, fixed):
        # the loop's slot of every fix, in order, and the number of fixes at each update step
        if pattern.size and not np.any(pattern != pattern[0]):  # one pattern throughout
            slots = self._slots_of(int(pattern[0]), dues, float(ends[pos[0]]), fixed)
            return np.tile(slots, pattern.size), np.full(pattern.size, slots.size, np.int64)
        if not pattern.size:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        per, sizes = {}, np.zeros(len(dues), np.int64)
        for j in np.unique(pattern).tolist():  # each pattern's slots at its first time here
            per[j] = self._slots_of(j, dues, float(ends[pos[np.argmax(pattern == j)]]), fixed)
            sizes[j] = per[j].size
        return np.concatenate([per[j] for j in pattern.tolist()]), sizes[pattern]

    def _slots_of(self, j, dues, t, fixed):
        # the slots of the measurements of pattern j (dues[j]), formed once per pattern tuple
        key = dues[j]
        slots = self._pattern_slots.get(key)
        if slots is None:
            slots = self._pattern_slots[key] = np.array([self._slot(i, t, fixed) for i in key], np.int64)
        return slots

    def _hand_over(self, times, ks, which, made):
        # the fixes' records to the sink, made when read (FrameRecords): one FrameGains per m
        sigma, chol, ytr, pht, vprior = made
        ms = self._tables[1][which]
        if not np.any(ms != ms[0]):  # one m throughout: the arrays as they are
            m = int(ms[0])
            gains = {
                m: FrameGains((chol[:, :m, :m], ytr[:, :m], pht[:, :, :m], vprior), ks.tolist(), *self._gain_frame)
            }
            self.sink(FrameRecords(times, which, self._measured, sigma, gains))
            return
        rank, gains = FrameRecords.ranks(ms), {}
        for m in np.unique(ms).tolist():
            at = None if rank is None else np.flatnonzero(ms == m)
            pick = (lambda a: a) if at is None else (lambda a: a[at])
            made_m = (pick(chol)[:, :m, :m], pick(ytr)[:, :m], pick(pht)[:, :, :m], pick(vprior))
            steps = ks.tolist() if at is None else ks[at].tolist()
            gains[m] = FrameGains(made_m, steps, *self._gain_frame)
        self.sink(FrameRecords(times, which, self._measured, sigma, gains, rank))

    def covariance(self):
        """P and ``E[x rᵀ]`` in x (the model's order), from θ's active entries (:meth:`TwoStageFrame.covariance`).

        Returns
        -------
        p : ndarray, shape (n, n) [SI²]
        raw : ndarray, shape (n, n) [SI²]
        c : ndarray, shape (n, r) or None
        """
        s, na_s, qa, C = self.ns, self.na_s, self.active.size, self.ca
        t, v = self.ta, self.va[:, :qa]
        vc = v @ C
        raw = np.empty((self.n, self.n))
        raw[:s, :s] = self.pb + vc @ v.T
        raw[:s, s:] = vc[:, na_s:] @ t.T
        raw[s:, :s] = t @ vc[:, na_s:].T
        raw[s:, s:] = t @ C[na_s:, na_s:] @ t.T
        raw = raw.take(self.inv, 0).take(self.inv, 1)  # to x (the same entries as raw[np.ix_(inv, inv)])
        c = None
        if self.er is not None:
            c = np.empty((self.n, self.nr))
            c[:s] = self.va[:, qa:] + v @ self.era
            c[s:] = t @ self.era[na_s:]
            c = c[self.inv]
        return 0.5 * (raw + raw.T), raw, c


def _compressed(a):
    # the non-zeros of a's rows: (row pointers, column of each, value of each), int64 and float
    rows, cols = np.nonzero(a)
    ptr = np.zeros(a.shape[0] + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=a.shape[0]), out=ptr[1:])
    return ptr, cols.astype(np.int64), np.ascontiguousarray(a[rows, cols], float)


def _frame_steps(
    pss,
    pss_ptr,
    pss_col,
    pss_val,
    qk,
    pcc_ptr,
    pcc_row,
    pcc_val,
    psc_ptr,
    psc_row,
    psc_val,
    ta_ptr,
    ta_row,
    ta_rptr,
    ta_col,
    pb,
    v,
    ta,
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
    # into obs_lo, obs_m, obs_r) and a row into `rows` where `recorded[i]`. θ is the active part only
    # (q of its entries; the constants among them from `off` on, ta = Φ_cc^k on their columns). The
    # state (pb, v, ta, C, er) is updated in place; per fix its σ, L, Ỹᵀ, P̄⁻ H_sᵀ and V⁻[:, :q] go
    # into sigma, chol, ytr, pht, vprior. pm, vm: scratch for the prior. Loops run along rows.
    # Sparse operands: Φ_ss's rows (pss_*), Φ_cc's and Φ_sc's columns (pcc_*, psc_*), and where
    # Φ_cc^k on the active constants can be non-zero, by columns (ta_ptr, ta_row) and by rows
    # (ta_rptr, ta_col): each product below runs over those entries only.
    s = pss.shape[0]
    nc = ta.shape[0]
    na = ta.shape[1]
    q = C.shape[0]
    width = v.shape[1]
    nr = er.shape[1]
    t1 = np.empty((s, s))
    tn = np.zeros((nc, na))
    kt = np.empty((3, s))
    hb = np.empty((3, s))
    bt = np.empty((s, s))
    empty = np.empty((s, 0))
    yy = np.empty((3, q))
    yt = np.empty((3, q))
    lt = np.zeros((3, 3))
    sb = np.empty((3, 3))
    sinv = np.empty((3, 3))
    scratch = np.empty((3, 3))
    zr = np.empty((3, max(nr, 1)))
    vc = np.empty((s, q))
    nfix = 0
    nrow = 0
    for step in range(recorded.shape[0]):
        # the step: P̄⁻ = sym(Φ P̄ Φᵀ) + Q_k, V⁻ = Φ_ss V + W_k E (W_k = Φ_sc Φ_cc^k), then Φ_cc^k ← Φ_cc Φ_cc^k;
        # Φ P̄ Φᵀ as Φ (Φ P̄)ᵀ (P̄ symmetric): both products along rows, none a gathered sum
        _rows_product(pss_ptr, pss_col, pss_val, pb, t1, v, vm)
        for i in range(s):
            for j in range(s):
                bt[i, j] = t1[j, i]
        _rows_product(pss_ptr, pss_col, pss_val, bt, pm, empty, empty)
        for i in range(s):
            for j in range(i):
                pm[i, j] = pm[j, i] = 0.5 * (pm[i, j] + pm[j, i]) + qk[i, j]
            pm[i, i] += qk[i, i]
        for j in range(na):  # V⁻ += Φ_sc Φ_cc^k E, then Φ_cc^k ← Φ_cc Φ_cc^k, on its entries that can be non-zero
            for p in range(ta_ptr[j], ta_ptr[j + 1]):
                tn[ta_row[p], j] = 0.0
            for p in range(ta_ptr[j], ta_ptr[j + 1]):
                l = ta_row[p]
                c = ta[l, j]
                if c != 0.0:
                    for e in range(psc_ptr[l], psc_ptr[l + 1]):
                        vm[psc_row[e], off + j] += psc_val[e] * c
                    for e in range(pcc_ptr[l], pcc_ptr[l + 1]):
                        tn[pcc_row[e], j] += pcc_val[e] * c
            for p in range(ta_ptr[j], ta_ptr[j + 1]):
                ta[ta_row[p], j] = tn[ta_row[p], j]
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
            # the Joseph form with A = I − K̄ H_s: P̄ = A P̄⁻ Aᵀ + K̄ R K̄ᵀ = P̄⁻ − (P̄⁻ H_sᵀ) K̄ᵀ − K̄ hb with
            # hb = H_s P̄⁻ − S̄ K̄ᵀ (S̄ = H_s P̄⁻ H_sᵀ + R), formed on the lower triangle and mirrored
            for a in range(m):
                for j in range(s):
                    acc = pm[lo + a, j]
                    for b in range(m):
                        acc -= sb[a, b] * kt[b, j]
                    hb[a, j] = acc
            for i in range(s):
                for j in range(i + 1):
                    acc = pm[i, j]
                    for a in range(m):
                        acc -= pm[i, lo + a] * kt[a, j] + kt[a, i] * hb[a, j]
                    pb[i, j] = acc
                for j in range(i):
                    pb[j, i] = pb[i, j]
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
        if recorded[step]:  # diag(P̄ + V C Vᵀ) on s, diag(Φ_cc^k C_cc Φ_cc^kᵀ) on the constants (y order)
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
                acc = 0.0
                for p in range(ta_rptr[i], ta_rptr[i + 1]):
                    j = ta_col[p]
                    part = 0.0
                    for e in range(ta_rptr[i], ta_rptr[i + 1]):
                        part += C[off + j, off + ta_col[e]] * ta[i, ta_col[e]]
                    acc += ta[i, j] * part
                rows[nrow, s + i] = acc
            nrow += 1
    return FRAME_OK, recorded.shape[0]


def _rows_product(ptr, col, val, b, out, b2, out2):
    # out = A b and out2 = A b2, A's non-zeros by rows (ptr, col, val): each row of out a sum of rows of b
    w, w2 = b.shape[1], b2.shape[1]
    for i in range(out.shape[0]):
        for j in range(w):
            out[i, j] = 0.0
        for j in range(w2):
            out2[i, j] = 0.0
        for p in range(ptr[i], ptr[i + 1]):
            c = val[p]
            l = col[p]
            for j in range(w):
                out[i, j] += c * b[l, j]
            for j in range(w2):
                out2[i, j] += c * b2[l, j]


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
