"""The consumer of an aided run's walk: P carried through the steps and updated at the update times.

An aided run (a scenario with ``measurements``, docs/aided.md) cannot keep the factored form of
:class:`~micron_cov.analysis.propagate.FactoredConsumer` — the gain reaches every state, so the
part of the error independent of the raw constants leaves the noise subspace — so
:class:`AidedConsumer` carries P instead, through the same plan. For a time-invariant model the
walk hands it fine stretches and it applies the updates at the step ends they fall on: a long run
of steps between two updates by doubling, and steps with updates close behind each other as a
bias-free filter and its constants (:class:`micron_cov.engine.two_stage.TwoStageFrame`, compiled
by :mod:`micron_cov.engine.frame_kernel` where it pays). For a time-varying model the update
times are stops of the walk (:func:`micron_cov.engine.plan.update_times`) and P is pushed step
by step. Each update is applied in Joseph form after the propagation to its time, so that the row
recorded at an update time is the posterior. :func:`micron_cov.analysis.propagate.propagate`
chooses this consumer for a scenario with measurements.
"""

from __future__ import annotations

import numpy as np

from ..engine.checks import CovarianceChecks
from ..engine.factored import doubling_m
from ..engine.frame_kernel import CompiledFrame, compiled_frame_holds, use_compiled
from ..engine.plan import Stretch, matching_time, update_times
from ..engine.runner import Consumer
from ..engine.two_stage import TwoStageFrame, holds_block_form
from ..engine.updates import joseph_update, step_and_update
from ..models.measurements import measurement_noise, observation_matrix
from ..resources import update_count
from .update_records import UpdateRecord, UpdateRecords

__all__ = ["AidedConsumer", "CHECK_EVERY", "FRAME_CHECK_EVERY", "FRAME_GAP"]


def _peak_asymmetry(p, peak):
    """Largest ``|P_ij − P_ji| / sqrt(peak_i peak_j)``: the asymmetry on each state's scale over the run.

    A product state whose variance passes through zero (docs/model.md §3) is judged against its
    own peak, as the PSD check judges it, not against its momentary variance.
    """
    scale = np.sqrt(np.maximum(np.maximum(np.abs(np.diag(p)), peak), np.finfo(float).tiny))
    return float(np.max(np.abs(p - p.T) / scale[:, None] / scale[None, :]))


def _unique_columns(counts):
    """``np.unique(counts, axis=1, return_inverse=True)`` of non-negative counts, by one integer key a column.

    The key (the column's counts as the digits of one number, the first row the most significant)
    orders the columns as ``np.unique`` does, without its structured-array sort (3 ms for 4320
    columns against 0.1 ms); counts too large for the key take ``np.unique`` itself.
    """
    base = int(counts.max(initial=0)) + 1
    if base ** counts.shape[0] >= 2**62:
        return np.unique(counts, axis=1, return_inverse=True)
    key = np.zeros(counts.shape[1], np.int64)
    for row in counts:
        key = key * base + row
    _, first, which = np.unique(key, return_index=True, return_inverse=True)
    return counts[:, first], which


#: Updates between two eigenvalue (PSD) checks of an aided run. Every stop that is not an update,
#: and the end, is checked too; every recorded row is checked finite and non-negative.
CHECK_EVERY = 32
#: Updates between two PSD checks inside the two-stage frame: a check there assembles P in x
#: (a few 45 × 45 products and an eigenvalue solve, ten steps' worth of work), so it is made less
#: often than on the dense path, where a step costs more than a check.
FRAME_CHECK_EVERY = 128
#: Updates at most this many steps apart (up to FRAME_GAP − 1 steps without one between them, or
#: before the first in a stretch) stay inside one run of the two-stage frame; a longer gap is pushed
#: by doubling on the dense P.
FRAME_GAP = 8


class AidedConsumer(Consumer):
    """The walk's consumer of an aided run: P pushed through the steps and updated at the update times.

    Parameters
    ----------
    run : Run
        The run; its scenario has ``measurements``.
    snapshots : tuple of float [s]
        Output times at which to keep the full P.
    progress : callable or None
        Called with the time reached [s] at every stop.

    Attributes
    ----------
    update_times : tuple of float [s]
        The update times (snapped onto the step grid).
    inline : bool
        True for a time-invariant model: the walk need not stop at the update times (fine
        stretches, the updates applied at their step ends inside them); False: the update
        times must be stops of the walk.
    updates : UpdateRecords
        The updates applied, in order.
    """

    def __init__(self, run, snapshots=(), progress=None):
        self.run, self.snaps, self.progress = run, snapshots, progress
        self.coarse = bool(run.model.time_invariant)  # a constant Φ: coarse steps and doubling
        self.names = [s.name for s in run.model.states]
        state = run.initial()
        self.p, self.asym = state.covariance()
        # an attitude event maps x ← T_x x + T_r r: keep the cross-covariance E[x rᵀ] for it
        self.c = (
            None
            if len(run.plan) == 1
            # from an alignment r = L_r ξ: E[x rᵀ] = L_x L_rᵀ
            else (
                state.psi @ state.factor.T
                if run.joint0 is not None
                else run.model.initial_map(run.scenario.C_ML, 0.0) @ run.p_raw
            )
        )
        self.checks = CovarianceChecks()
        self.checks.check(self.p, self.asym, 0.0)
        self.rows = [np.diag(self.p)[None].copy()]
        self._peak = np.abs(self.rows[0][0])
        self.kept = {0.0: self.p.copy()} if 0.0 in snapshots else {}
        times = update_times(run.scenario)
        self.update_times = tuple(np.asarray(times, float).tolist())
        self._times = times
        self._due, self._pattern_of = self._due_lists(run.scenario.measurements)
        self.updates = UpdateRecords()
        self._h, self._r, self._unchecked, self._next, self._updated_at = {}, {}, 0, 0, None
        self._frame = self._frame_mats = None  # TwoStageFrame while updates follow each other closely
        self._cache = {}
        self._compiled = None  # the compiled two-stage frame, decided when the frame is first entered
        # a time-invariant model: fine stretches, the updates applied at their step ends inside them
        self.inline = self.coarse
        if self.inline:
            self.coarse = False

    def _due_lists(self, measurements):
        """The measurement indices due at each update time, in file order (one tuple per pattern, shared),
        and each update time's pattern: its position in the list of distinct tuples (:meth:`_updates_in`)."""
        if not self._times.size:
            return [], ([], np.zeros(0, np.int64))
        counts = np.zeros((len(measurements), self._times.size), int)
        for i, spec in enumerate(measurements):
            np.add.at(counts[i], self._nearest(np.asarray(spec.times, float)), 1)
        patterns, which = _unique_columns(counts)
        due = [tuple(int(i) for i in np.repeat(np.arange(len(measurements)), pattern)) for pattern in patterns.T]
        which = np.ravel(which).astype(np.int64)
        return [due[k] for k in which.tolist()], (due, which)

    def _nearest(self, t):
        """Index in the update times of each time of ``t`` (times snapped within the tolerance)."""
        j = np.clip(np.searchsorted(self._times, t), 1, max(1, self._times.size - 1))
        left = np.abs(self._times[np.maximum(j - 1, 0)] - t) <= np.abs(
            self._times[np.minimum(j, self._times.size - 1)] - t
        )
        return np.where(left, j - 1, j).astype(int) if self._times.size > 1 else np.zeros(np.size(t), int)

    def advance(self, stretch):
        """Push P through a stretch, record the marked rows, apply the updates due at its end.

        Parameters
        ----------
        stretch : Stretch
            The steps.
        """
        if self.inline:
            self._advance_inline(stretch)
            return
        rec, t = stretch.record, stretch.t_end
        due = self._due_at(t)
        if due and self.coarse and stretch.count == 1:  # one step and an update: joined (engine/updates.py)
            self._step_and_update(stretch, due[0], t)
            diag = np.diag(self.p)[None].copy() if rec[0] else np.zeros((0, self.p.shape[0]))
            due = due[1:]
        else:
            p, diag = self._doubling(stretch) if self.coarse else self._each_step(stretch)
            self.p = 0.5 * (p + p.T)
            self._raw = p
        for i in due:
            self._update(i, t)
        if self._updated_at == t and rec[-1]:
            diag[-1] = np.diag(self.p)
        if diag.shape[0]:
            self.rows.append(diag)
            self._peak = np.maximum(self._peak, diag.max(axis=0))
        self._stop(t, self._updated_at == t)

    def _updates_in(self, ends):
        """The steps of ``ends`` that end at an update time: their positions and the patterns due there.

        Returns
        -------
        positions, patterns : ndarray of int, shape (N,)
            Each such step's position k in ``ends``, in order, and the index of the measurements due
            there in the list of distinct patterns (``self._pattern_of[0]``).
        """
        times, tol = self._times, self.run.tol
        if not times.size:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        j = np.minimum(np.searchsorted(times, ends - tol), times.size - 1)
        hit = np.flatnonzero(np.abs(times[j] - ends) <= tol)
        return hit, self._pattern_of[1][j[hit]]

    def _advance_inline(self, stretch):
        """A fine stretch of a time-invariant model with the updates at its step ends applied inside it.

        Updates that follow each other within :data:`FRAME_GAP` steps go through the two-stage
        frame (:class:`~micron_cov.engine.two_stage.TwoStageFrame`), the steps between them
        included, up to the next PSD check (every :data:`FRAME_CHECK_EVERY` updates) a call; a
        longer run between updates by doubling, the update after it on the dense P
        (:meth:`_update`), as the stops of a time-varying model are.
        """
        ends, rec, lo = stretch.ends, stretch.record, 0
        ks, pats = self._updates_in(ends)
        breaks = np.flatnonzero(np.diff(ks) > FRAME_GAP) + 1  # where a run of close updates ends
        due_of, u, updated_last = self._pattern_of[0], 0, False
        while u < ks.size:
            k = int(ks[u])
            if k - lo < FRAME_GAP and self._in_frame(stretch.dt):
                room = max(1, FRAME_CHECK_EVERY - self._unchecked)
                after = np.searchsorted(breaks, u, side="right")
                v = min(ks.size, u + room, int(breaks[after]) if after < breaks.size else ks.size)
                last = int(ks[v - 1])
                updates = (ks[u:v] - lo, pats[u:v], due_of)
                self._append(self._frame.run_stretch(ends[lo : last + 1], rec[lo : last + 1], updates, self._fixed))
                self._unchecked += v - u
                t, lo, u = float(ends[last]), last + 1, v
                if self._unchecked >= FRAME_CHECK_EVERY:
                    self._check(t, True)
            else:
                t = float(ends[k])
                diag = self._push(stretch, lo, k + 1)
                for i in due_of[pats[u]]:
                    self._update(i, t)
                if rec[k]:
                    diag[-1] = np.diag(self.p)  # the row at an update time is the posterior
                self._append(diag)
                self._unchecked += 1
                lo, u = k + 1, u + 1
                if self._unchecked >= CHECK_EVERY:
                    self._check(t, True)
            updated_last = True
        if lo < stretch.count:
            self._append(self._push(stretch, lo, stretch.count))
            updated_last = False
        t = stretch.t_end
        if not updated_last:
            self._check(t, False)
        self._keep(t)

    def _push(self, stretch, lo, hi):
        """The steps lo … hi − 1 of a fine stretch on the dense P (doubling); returns their recorded rows."""
        self._leave_frame()
        start = float(stretch.ends[lo - 1]) if lo else stretch.t
        piece = Stretch(start, stretch.dt, 1, stretch.ends[lo:hi], stretch.record[lo:hi])
        p, diag = self._doubling(piece)
        self.p, self._raw = 0.5 * (p + p.T), p
        return diag

    def _append(self, diag):
        """Recorded rows (n_rows, n) and the peaks they raise."""
        if diag.shape[0]:
            self.rows.append(diag)
            self._peak = np.maximum(self._peak, diag.max(axis=0))

    def _check(self, t, updated):
        """Check P in x (assembled from the frame if need be; the frame goes on)."""
        if self._frame is not None:  # symmetrised as it is assembled: its asymmetry is exactly zero
            self.checks.check(self._frame.covariance()[0], 0.0, t, self._peak)
        else:
            self.checks.check(self.p, _peak_asymmetry(self._raw if not updated else self.p, self._peak), t, self._peak)
        self._unchecked = 0

    def _keep(self, t):
        """A snapshot at t if one is asked for, and the progress report."""
        snap = matching_time(t, self.snaps, self.run.tol)
        if snap is not None:
            self.kept[snap] = (self._frame.covariance()[0] if self._frame is not None else self.p).copy()
        if self.progress is not None:
            self.progress(t)

    def _in_frame(self, dt):
        """Carry the steps in the two-stage frame (:class:`~micron_cov.engine.two_stage.TwoStageFrame`), entering it if need be."""
        mats = self.transitions.step(dt)
        if self._frame is not None and self._frame_mats is mats:
            return True
        self._leave_frame()
        if not holds_block_form(mats.phi, self.run.idx):
            return False
        self._frame = self._frame_type()(
            self.p,
            self.c,
            mats.phi,
            mats.q_s,
            self.run.idx,
            self._sink,
            batch=max(TwoStageFrame.BATCH, len(self.run.scenario.measurements)),
        )
        self._frame_mats = mats
        return True

    def _frame_type(self):
        """The compiled frame where it is chosen (:func:`~micron_cov.engine.frame_kernel.use_compiled`) and takes every measurement."""
        if self._compiled is None:
            idx, n = self.run.idx, self.p.shape[0]
            perm = np.concatenate([idx, np.setdiff1d(np.arange(n), idx)])
            fixes = [self._fixed(i, 0.0)[:2] for i in range(len(self.run.scenario.measurements))]
            self._compiled = use_compiled(update_count(self.run.scenario)) and compiled_frame_holds(
                fixes, perm, idx.size
            )
        return CompiledFrame if self._compiled else TwoStageFrame

    def _sink(self, records):
        """Updates applied in the frame: ``(time, index, type, axes, innovation σ, gain source, H)`` each."""
        self.updates.extend(records)

    def _leave_frame(self):
        """P (and E[x rᵀ]) back in x from the frame, which ends."""
        if self._frame is not None:
            self.p, self._raw, c = self._frame.covariance()
            if self.c is not None:
                self.c = c
            self._frame = self._frame_mats = None

    def _fixed(self, i, t):
        """H, R, type and axes of measurement i (H at t; formed once where it does not move)."""
        hit = self._cache.get(i)
        if hit is None:
            spec = self.run.scenario.measurements[i]
            hit = (self._observation(i, spec, t), self._noise(i), spec.type, tuple(spec.axes))
            if self.run.scenario.trajectory is not None and spec.kind.moves_with_vehicle:
                return hit  # the row moves with the vehicle's latitude (the heading's)
            self._cache[i] = hit
        return hit

    def begin_segment(self, segment, transitions):
        """A segment starts: leave the frame of the last one, keep the new transitions.

        Parameters
        ----------
        segment : Segment
            The segment.
        transitions : Transitions
            Its step matrices.
        """
        self._leave_frame()
        super().begin_segment(segment, transitions)

    def _step_and_update(self, stretch, i, t):
        """One (coarse) step and the update by measurement i at its end, without forming P⁻."""
        mats = self.transitions.coarse(stretch.dt, stretch.substeps)
        spec = self.run.scenario.measurements[i]
        H = self._observation(i, spec, t)
        up = step_and_update(self.p, mats.phi, mats.q_s, H, self._noise(i), self.run.idx)
        if self.c is not None:
            self.c = (mats.phi - up.K @ (H @ mats.phi)) @ self.c
        self._record_update(up, i, spec, H, t)

    def _doubling(self, stretch):
        """P after each (coarse) step by doubling with the constant Φ^L, Q_L; the recorded diagonals."""
        mats = self.transitions.coarse(stretch.dt, stretch.substeps)
        if self.c is not None:
            self.c = np.linalg.matrix_power(mats.phi, stretch.count) @ self.c
        if stretch.count == 1:
            p = mats.phi @ self.p @ mats.phi.T + mats.q
            return p, (np.diag(p)[None].copy() if stretch.record[0] else np.zeros((0, p.shape[0])))
        stack = doubling_m(mats.phi, mats.q, self.p, stretch.count)
        return stack[-1], np.einsum("kii->ki", stack)[stretch.record].copy()

    def _each_step(self, stretch):
        """P through every fine step of a time-varying model (its own Φ, Q_k on the noise subspace)."""
        s = np.ix_(self.run.idx, self.run.idx)
        p, c, L, rec = self.p, self.c, stretch.substeps, stretch.record
        rows = []
        noise = self.transitions.each_noise(stretch)
        for j, phi in enumerate(self.transitions.each_step(stretch)):
            _, q_s = next(noise)
            p = phi @ p @ phi.T
            p[s] += q_s
            if c is not None:
                c = phi @ c
            if (j + 1) % L == 0 and rec[(j + 1) // L - 1]:
                rows.append(np.diag(p).copy())
        self.c = c
        return p, (np.array(rows) if rows else np.zeros((0, p.shape[0])))

    def _due_at(self, t):
        """The measurements due at t, in file order (none if t is not an update time)."""
        j = self._next  # stops come in time order: the next update time is the only candidate
        while j < self._times.size and self._times[j] < t - self.run.tol:
            j += 1
        self._next = j
        if j == self._times.size or abs(self._times[j] - t) > self.run.tol:
            return []
        self._next = j + 1
        return list(self._due[j])

    def _update(self, i, t):
        """One Joseph-form update by measurement i at t (after the propagation to t)."""
        spec = self.run.scenario.measurements[i]
        H = self._observation(i, spec, t)
        up = joseph_update(self.p, H, self._noise(i))
        if self.c is not None:
            self.c = self.c - up.K @ (H @ self.c)
        self._record_update(up, i, spec, H, t)

    def _noise(self, i):
        """R of measurement i, formed once."""
        if i not in self._r:
            self._r[i] = measurement_noise(self.run.scenario.measurements[i])
        return self._r[i]

    def _record_update(self, up, i, spec, H, t):
        self.p = up.P
        self._updated_at = t
        self.updates.append(UpdateRecord(float(t), i, spec.type, tuple(spec.axes), np.sqrt(np.diag(up.S)), up.K, H))

    def _observation(self, i, spec, t):
        """H of measurement i at t (a row that depends on the latitude, the heading's: per time on a moving vehicle)."""
        moving = self.run.scenario.trajectory is not None and spec.kind.moves_with_vehicle
        if i in self._h and not moving:
            return self._h[i]
        scenario = self.run.scenario
        if scenario.trajectory is None:
            latitude, radius = scenario.latitude, scenario.constants.earth_radius
        else:
            state = scenario.trajectory.state(t)
            latitude = float(state.latitude)
            earth = scenario.earth
            radius = (
                float(earth.radii(latitude)[1]) + float(state.altitude)
                if earth is not None
                else scenario.constants.earth_radius
            )
        H = observation_matrix(spec, self.names, latitude, radius)
        if not moving:
            self._h[i] = H
        return H

    def _stop(self, t, updated):
        """Check P (every CHECK_EVERY updates, and at every other stop), keep a snapshot, report progress."""
        self._unchecked += 1
        if not updated or self._unchecked >= CHECK_EVERY:
            asym = _peak_asymmetry(self._raw if not updated else self.p, self._peak)
            self.checks.check(self.p, asym, t, self._peak)  # each state judged on its scale over every row
            self._unchecked = 0
        snap = matching_time(t, self.snaps, self.run.tol)
        if snap is not None:
            self.kept[snap] = self.p.copy()
        if self.progress is not None:
            self.progress(t)

    def event(self, segment, t_x, t_r):
        """Attitude change: ``P ← T_x P T_xᵀ + T_x C T_rᵀ + T_r Cᵀ T_xᵀ + T_r P_raw T_rᵀ``, ``C ← T_x C + T_r P_raw``.

        Parameters
        ----------
        segment : Segment
            The segment that ends.
        t_x : ndarray, shape (n, n)
            Map of the states.
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.
        """
        self._leave_frame()
        p_raw = self.run.p_raw
        cross = t_x @ self.c @ t_r.T
        p = t_x @ self.p @ t_x.T + cross + cross.T + t_r @ p_raw @ t_r.T
        self.c = t_x @ self.c + t_r @ p_raw
        self.p = 0.5 * (p + p.T)
        self._raw = p
        self.checks.check(self.p, _peak_asymmetry(p, self._peak), segment.t1, self._peak)

    def record(self, t):
        """Record the row after an event at an output time (and its snapshot).

        Parameters
        ----------
        t : float [s]
            The event time.
        """
        self._leave_frame()
        self.rows.append(np.diag(self.p)[None].copy())
        snap = matching_time(t, self.snaps, self.run.tol)
        if snap is not None:
            self.kept[snap] = self.p.copy()

    @property
    def peak(self):
        """Largest recorded variance of each state so far [SI²]: the scale its PSD check uses."""
        return self._peak

    def final_covariance(self):
        """The full P at the end of the walk and its asymmetry before symmetrising.

        Returns
        -------
        p : ndarray, shape (n, n) [SI²]
            Symmetrised P.
        asym : float [-]
            :func:`~micron_cov.engine.checks.scaled_asymmetry` of the last P before symmetrising.
        """
        self._leave_frame()
        return self.p, _peak_asymmetry(getattr(self, "_raw", self.p), self._peak)
