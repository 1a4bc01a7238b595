"""The run plan: segments between attitude events, runs of equal steps, and the stretches between stops.

A run is cut at its attitude events into :class:`Segment` s. Each segment's
steps land on every propagation time inside it and end at the event; steps of
equal length form a :class:`StepRun`. The walk (:mod:`micron_cov.engine.runner`)
hands a run to its consumers in :class:`Stretch` es, cut where the full state
is needed: snapshot times, measurement-update times, the end of the run and
every :data:`CHUNK` steps (which bounds the memory of a stretch).

Measurement updates (``scenario.measurements``, docs/aided.md) are stops: an
update time that is a step time ends a stretch there (also inside a coarse
stretch, whose joined steps then end at it too); one that is not is a cut, and
the step that contains it is split there, as at an attitude event but without a
new segment. :func:`update_times` gives them, snapped onto the step times they
lie within the tolerance of.

A coarse stretch joins the steps between two recorded times into one step of
``substeps`` fine steps (``Φ^L``, ``Q_L``): what a long run with a sparse output
grid needs. A fine stretch has ``substeps == 1``.

Times are compared with a tolerance relative to the step
(:func:`time_tolerance`), so that neither a tiny step nor a long run is judged
against an absolute number of seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentTypeError, ArgumentValueError, ScenarioError, shorten

__all__ = [
    "CHUNK",
    "TIME_TOLERANCE",
    "StepRun",
    "Segment",
    "Stretch",
    "time_tolerance",
    "build_plan",
    "equal_runs",
    "snapshot_times",
    "matching_time",
    "stretches",
    "output_grid",
    "update_times",
]

#: Steps (coarse steps for a coarse stretch) in one stretch at most: bounds memory (~CHUNK × n × 29 floats).
CHUNK = 2048
#: Two times closer than this fraction of the step are the same time [-].
TIME_TOLERANCE = 1e-9


@dataclass(frozen=True)
class StepRun:
    """Equal steps in a row: what every propagator pushes through at once.

    The ends of the steps are the run's step times ``k × step`` (global index
    k from ``first_k``), except the last one when ``tail`` is given (an event
    or the end of the run). Nothing here grows with the number of steps.

    Parameters
    ----------
    t : float [s]
        Start of the first step.
    dt : float [s]
        Step.
    count : int
        Number of steps.
    first_k : int
        Global index of the first step's end among the run's step times.
    step : float [s]
        The scenario's step (step time k is ``k × step``).
    stride : int
        Steps per output step: step time k is an output time when ``k % stride == 0``.
    tail : float or None [s]
        End of the last step when it is not a step time ``k × step``.
    tail_recorded : bool
        Whether an output row is recorded after the tail step (the end of the run).
    """

    t: float
    dt: float
    count: int
    first_k: int
    step: float
    stride: int
    tail: float | None = None
    tail_recorded: bool = False

    @property
    def regular(self):
        """Steps whose end is a step time ``k × step``."""
        return self.count - (self.tail is not None)

    def end_at(self, j):
        """End times of the steps ``j`` (indices within the run) [s].

        Parameters
        ----------
        j : ndarray of int
            Step indices, 0 … count − 1.

        Returns
        -------
        ndarray [s]
            Their end times.
        """
        j = np.asarray(j)
        ends = (self.first_k + j).astype(float) * self.step
        if self.tail is not None:
            ends = np.where(j == self.count - 1, self.tail, ends)
        return ends

    def record_at(self, j):
        """Whether an output row is recorded after the steps ``j``.

        Parameters
        ----------
        j : ndarray of int
            Step indices, 0 … count − 1.

        Returns
        -------
        ndarray of bool
            True at output times.
        """
        j = np.asarray(j)
        rec = (self.first_k + j) % self.stride == 0
        if self.tail is not None:
            rec = np.where(j == self.count - 1, self.tail_recorded, rec)
        return rec

    def recorded(self):
        """Indices of the recorded steps, in order (work proportional to the output rows)."""
        start = (-self.first_k) % self.stride
        out = np.arange(start, self.regular, self.stride)
        if self.tail is not None and self.tail_recorded:
            out = np.append(out, self.count - 1)
        return out

    def position_of(self, t, tol):
        """Index of the step ending at t (within ``tol``), or None.

        Parameters
        ----------
        t : float [s]
            A time.
        tol : float [s]
            Tolerance.

        Returns
        -------
        int or None
            The step index.
        """
        if self.tail is not None and abs(self.tail - t) <= tol:
            return self.count - 1
        j = int(round(t / self.step)) - self.first_k
        if 0 <= j < self.regular and abs(self.end_at(j) - t) <= tol:
            return j
        return None

    @property
    def ends(self):
        """End time of every step [s] (an array of ``count``)."""
        return self.end_at(np.arange(self.count))

    @property
    def record(self):
        """Whether an output row is recorded after each step (an array of ``count``)."""
        return self.record_at(np.arange(self.count))


@dataclass(frozen=True)
class Segment:
    """The run between two attitude changes.

    Parameters
    ----------
    index : int
        Position in the run.
    t0, t1 : float [s]
        Start and end.
    C_ML : ndarray, shape (3, 3)
        Case attitude during the segment.
    runs : tuple of StepRun
        The steps, in runs of equal length; the step that ends at an event is not recorded.
    next_C_ML : ndarray or None
        Attitude after the event at t1 (None at the end of the run).
    record_event : bool
        Whether an output row is recorded after the event (t1 is an output time).
    """

    index: int
    t0: float
    t1: float
    C_ML: np.ndarray
    runs: tuple
    next_C_ML: np.ndarray | None
    record_event: bool


@dataclass(frozen=True)
class Stretch:
    """Steps a consumer is handed at once: ``count`` steps of ``substeps × dt`` each.

    Parameters
    ----------
    t : float [s]
        Start.
    dt : float [s]
        Fine step.
    substeps : int
        Fine steps per step of the stretch (1: every fine step; L: one step of ``Φ^L``, ``Q_L``).
    ends : ndarray, shape (count,) [s]
        End time of each step of the stretch.
    record : ndarray of bool, shape (count,)
        Whether an output row is recorded after each step.
    snapshot : bool
        Whether the end of the stretch is a snapshot time.
    origin : float [s]
        Start of the run of equal steps the stretch belongs to.
    first : int
        Index of the stretch's first fine step in that run.
    """

    t: float
    dt: float
    substeps: int
    ends: np.ndarray
    record: np.ndarray
    snapshot: bool = False
    origin: float = 0.0
    first: int = 0

    def step_start(self, j):
        """Start of the stretch's fine step j [s], timed as ``origin + (first + j) dt``.

        Parameters
        ----------
        j : int
            Fine step within the stretch, from 0.

        Returns
        -------
        float [s]
            Its start.
        """
        return self.origin + (self.first + j) * self.dt

    @property
    def count(self):
        """Steps of the stretch."""
        return int(self.ends.size)

    @property
    def fine_steps(self):
        """Fine steps of the stretch (``count × substeps``)."""
        return self.count * self.substeps

    @property
    def t_end(self):
        """End of the stretch [s]."""
        return float(self.ends[-1])


def time_tolerance(step, duration):
    """Distance below which two times of a run are one time [s].

    Parameters
    ----------
    step : float [s]
        The propagation step.
    duration : float [s]
        The run's length (its step times carry a rounding of a few ulp of it).

    Returns
    -------
    float [s]
        ``TIME_TOLERANCE × step`` plus the rounding of the step times.
    """
    return TIME_TOLERANCE * step + 8.0 * np.finfo(float).eps * duration


def equal_runs(dts, tol):
    """Split step sizes into runs of equal length.

    Parameters
    ----------
    dts : array_like [s]
        Step sizes.
    tol : float [s]
        Steps closer than this are equal.

    Returns
    -------
    list of (float, int)
        ``(dt, count)`` per run.
    """
    dts = np.asarray(dts, float)
    if dts.size == 0:
        return []
    change = np.flatnonzero(np.abs(np.diff(dts)) > tol) + 1
    starts = np.concatenate([[0], change])
    counts = np.diff(np.concatenate([starts, [dts.size]]))
    return [(float(dts[i]), int(n)) for i, n in zip(starts, counts)]


def output_grid(scenario):
    """Output times [s]: every ``output_stride``-th step time, 0 and the duration included.

    The same numbers as ``scenario.output_times()``, without forming every step time.

    Parameters
    ----------
    scenario : Scenario
        Duration, step and output step.

    Returns
    -------
    ndarray [s]
        Output times.
    """
    n, stride = scenario.n_steps, scenario.output_stride
    k = np.arange(0, n + 1, stride)
    times = k.astype(float) * scenario.step
    if k[-1] == n:
        times[-1] = scenario.duration
        return times
    return np.append(times, scenario.duration)


class _StepTimes:
    """Step time k of a run: ``k × step``, the last one the duration."""

    def __init__(self, scenario, split=1):
        self.step = scenario.step / split
        self.duration = float(scenario.duration)
        self.n = scenario.n_steps if split == 1 else int(np.ceil(self.duration / self.step - 1e-9))

    def __call__(self, k):
        return self.duration if k >= self.n else float(k) * self.step

    def nearest(self, t):
        """Index of the step time nearest to t."""
        k = min(max(int(round(t / self.step)), 0), self.n)
        return min((j for j in (k - 1, k, k + 1) if 0 <= j <= self.n), key=lambda j: abs(self(j) - t))

    def nearest_values(self, t):
        """The step time nearest to each of ``t`` (an array; :meth:`nearest` for every element at once)."""
        t = np.asarray(t, float)
        k = np.clip(np.round(t / self.step), 0, self.n)
        cands = np.stack([np.clip(k + d, 0, self.n) for d in (-1, 0, 1)])
        values = np.where(cands >= self.n, self.duration, cands * self.step)
        return values[np.argmin(np.abs(values - t), axis=0), np.arange(t.size)]

    def first_after(self, t):
        """Smallest k ≥ 1 with step time k > t."""
        k = max(1, int(np.floor(t / self.step)) + 1)
        while k > 1 and self(k - 1) > t:
            k -= 1
        while k < self.n and self(k) <= t:
            k += 1
        return k

    def last_before(self, t):
        """Largest k ≤ n with step time k < t (0 if none)."""
        k = min(self.n, max(0, int(np.ceil(t / self.step)) - 1))
        while k < self.n and self(k + 1) < t:
            k += 1
        while k > 0 and self(k) >= t:
            k -= 1
        return k


def _event_times(scenario, times, tol):
    """Event times, each moved onto a step time it lies within ``tol`` of; too close to an end is an error.

    ``events[i]`` in a message counts the events in time order (the order the
    scenario holds them in).
    """
    out = []
    for i, event in enumerate(scenario.events):
        t = float(event.time)
        near = times(times.nearest(t))
        t = near if abs(near - t) <= tol else t
        if t <= tol or t >= scenario.duration - tol:
            raise ScenarioError(
                f"events[{i}].at",
                f"expected a time at least {tol:.3g} s inside the run "
                f"(0 s to {scenario.duration:g} s), got {event.time!r} s",
            )
        if out and t - out[-1] <= tol:
            raise ScenarioError(
                f"events[{i}].at",
                f"expected events at least {tol:.3g} s apart, got {event.time!r} s after one at {out[-1]!r} s",
            )
        out.append(t)
    return out


def _segment_runs(times, t0, t1, tol, stride, final):
    """The runs of equal steps from t0 to t1: every step time in between, then t1."""
    ka, kb = times.first_after(t0 + tol), times.last_before(t1 - tol)
    m = max(0, kb - ka + 1)  # step times strictly inside; position m is the step ending at t1

    def end(i):
        return t0 if i < 0 else (times(ka + i) if i < m else t1)

    def dt(i):
        return end(i) - end(i - 1)

    splits = sorted({i for i in (1, m) if 1 <= i <= m and abs(dt(i) - dt(i - 1)) > tol})
    bounds = [0] + splits + [m + 1]
    runs = []
    for a, b in zip(bounds, bounds[1:]):
        tail = t1 if b == m + 1 else None
        runs.append(StepRun(end(a - 1), dt(a), b - a, ka + a, times.step, stride, tail, bool(final and tail)))
    return runs


def update_times(scenario):
    """Every measurement-update time of a scenario, snapped onto a step time within the tolerance.

    Parameters
    ----------
    scenario : Scenario
        Its ``measurements`` (empty for an unaided run), step and duration.

    Returns
    -------
    ndarray [s]
        Sorted, distinct update times (several measurements at one time count once).
    """
    specs = scenario.measurements
    if not specs:
        return np.zeros(0)
    tol = time_tolerance(scenario.step, scenario.duration)
    t = np.unique(np.concatenate([np.asarray(m.times, float) for m in specs]))
    near = _nearest_step_times(scenario, t)
    out = np.sort(np.where(np.abs(near - t) <= tol, near, t))
    if out.size > 1:
        out = out[np.concatenate([[True], np.diff(out) > tol])]
    return out


def _check_update_times(scenario, tol):
    """Refuse an update time within ``tol`` of the start, as an event there is: it would be the state at 0 s.

    Such a time is one time with t = 0 (:func:`time_tolerance`), where the run starts from
    ``errors.initial`` and no update is made; it is refused by key rather than dropped.
    """
    for spec in scenario.measurements:
        times = np.asarray(spec.times, float)
        if times.size and times[0] <= tol:
            key = spec.times_key or f"{spec.key}.every"
            raise ScenarioError(
                key,
                f"expected update times at least {tol:.3g} s inside the run (0 s to "
                f"{scenario.duration:g} s; the state at 0 s is errors.initial), got "
                f"{float(times[0])!r} s",
            )


def _nearest_step_times(scenario, t):
    """The step time (``k × step``, the last one the duration) nearest to each of ``t`` [s]."""
    n, step, duration = scenario.n_steps, scenario.step, float(scenario.duration)
    k = np.clip(np.round(np.asarray(t, float) / step), 0, n)
    cands = np.stack([np.clip(k + d, 0, n) for d in (-1, 0, 1)])
    values = np.where(cands >= n, duration, cands * step)
    return values[np.argmin(np.abs(values - t), axis=0), np.arange(values.shape[1])]


def _cuts(scenario, times, events, tol):
    """Update times that are not step times nor event times: the steps containing them are split there."""
    t = update_times(scenario)
    t = t[np.abs(times.nearest_values(t) - t) > tol] if t.size else t
    return [float(x) for x in t if matching_time(x, events, tol) is None and tol < x < scenario.duration - tol]


#: Largest number of equal parts a step is split into so that every update time is a step end.
MAX_SPLIT = 64


def _split(scenario, times, tol):
    """The smallest q <= MAX_SPLIT such that every off-grid update time is a multiple of step/q (1 if none).

    Updates at a regular interval that does not divide the step (every 10 s at a 60 s step)
    then become step ends of a grid q times finer, and the steps stay runs of equal length;
    otherwise each off-grid update is a cut (:func:`_cuts`).
    """
    off = update_times(scenario)
    off = off[np.abs(_nearest_step_times(scenario, off) - off) > tol]
    if off.size == 0:
        return 1
    for q in range(2, MAX_SPLIT + 1):
        fine = scenario.step / q
        k = np.round(off / fine)
        if np.all(np.abs(k * fine - off) <= tol):
            return q
    return 1


def build_plan(scenario):
    """The whole run as segments of equal-step runs.

    Work and memory grow with the number of events, not of steps.

    Parameters
    ----------
    scenario : Scenario
        Events, duration, step and output step.

    Returns
    -------
    list of Segment
        In time order.

    Raises
    ------
    ScenarioError
        ``events[i].at`` if an event lies within the time tolerance of the start,
        the end or another event.
    """
    tol = time_tolerance(scenario.step, scenario.duration)
    _check_update_times(scenario, tol)
    split = _split(scenario, _StepTimes(scenario), tol)
    times = _StepTimes(scenario, split)  # an aided run may need a finer grid of step ends
    stride = scenario.output_stride * split
    events = _event_times(scenario, times, tol)
    cuts = _cuts(scenario, times, events, tol)
    bounds = [0.0] + events + [float(scenario.duration)]
    attitudes = [scenario.C_ML] + [e.C_ML for e in scenario.events]
    plan = []
    for si, c in enumerate(attitudes):
        t0, t1 = bounds[si], bounds[si + 1]
        event_after = si < len(events)
        inner = [t for t in cuts if t0 < t < t1]
        pieces = list(zip([t0] + inner, inner + [t1]))
        runs = []
        for pi, (a, b) in enumerate(pieces):
            runs += _segment_runs(times, a, b, tol, stride, not event_after and pi == len(pieces) - 1)
        on_grid = False
        if event_after:
            k = times.nearest(t1)
            on_grid = abs(times(k) - t1) <= tol and k % stride == 0
        plan.append(
            Segment(
                si, t0, t1, c, tuple(r for r in runs if r.count), attitudes[si + 1] if event_after else None, on_grid
            )
        )
    return plan


def snapshot_times(grid, snapshots):
    """Requested snapshot times, each moved to the nearest output time.

    Parameters
    ----------
    grid : ndarray [s]
        Output times.
    snapshots : iterable of float [s]
        Requested times.

    Returns
    -------
    tuple of float [s]
        Sorted, distinct output times.

    Raises
    ------
    ArgumentTypeError
        If ``snapshots`` is not an iterable of numbers.
    ArgumentValueError
        If a time lies outside the run (or is not a number).
    """
    if isinstance(snapshots, (str, bytes)) or not hasattr(snapshots, "__iter__"):
        raise ArgumentTypeError(f"snapshots: expected a list of times in seconds, got {shorten(repr(snapshots))}")
    out = []
    for t in snapshots:
        if isinstance(t, bool) or not isinstance(t, (int, float, np.integer, np.floating)):
            raise ArgumentValueError(f"snapshots: expected times in seconds (numbers), got {shorten(repr(t))}")
        t = float(t)
        if not 0.0 <= t <= grid[-1] * (1 + 1e-12) + 1e-9:
            raise ArgumentValueError(f"snapshot time {t:g} s is outside the run (0 to {grid[-1]:g} s)")
        out.append(float(grid[np.argmin(np.abs(grid - t))]))
    return tuple(sorted(set(out)))


def matching_time(t, times, tol):
    """The member of ``times`` within ``tol`` of ``t``, or None.

    Parameters
    ----------
    t : float [s]
        A time.
    times : iterable of float [s]
        Candidates.
    tol : float [s]
        Tolerance.

    Returns
    -------
    float or None
        The matching time.
    """
    for s in times:
        if abs(s - t) <= tol:
            return s
    return None


def _member(t, times, tol):
    """Whether the sorted array ``times`` holds t (within ``tol``)."""
    i = int(np.searchsorted(times, t - tol, "left"))
    return i < times.size and times[i] <= t + tol


def _within(times, t0, t1, tol):
    """The members of ``times`` from t0 to t1 (within ``tol``), as a sorted array."""
    arr = np.asarray(times, dtype=float)
    if arr.size > 1 and np.any(arr[1:] < arr[:-1]):
        arr = np.sort(arr)
    return arr[np.searchsorted(arr, t0 - tol, "left") : np.searchsorted(arr, t1 + tol, "right")]


def stretches(step_run, snaps, tol, coarse=False, chunk=CHUNK):
    """Cut a run of equal steps into the stretches handed to the consumers.

    Parameters
    ----------
    step_run : StepRun
        The steps.
    snaps : tuple or ndarray of float [s]
        Stops: snapshot and update times (a stretch ends at each).
    tol : float [s]
        Time tolerance.
    coarse : bool
        Join the steps between recorded times into one step each (the same
        number of fine steps between every two of them in one stretch); the
        work is then proportional to the recorded rows, not the steps.
    chunk : int
        Steps of a stretch at most.

    Yields
    ------
    Stretch
        In time order; together they cover every step once.
    """
    count = step_run.count
    snaps = _within(snaps, step_run.t, float(step_run.end_at(count - 1)), tol)  # an aided run has thousands
    hits = [p for p in (step_run.position_of(s, tol) for s in snaps) if p is not None]
    if coarse:  # joined steps end at every recorded step and at every stop (an update may fall between rows)
        marks = np.union1d(np.union1d(step_run.recorded() + 1, [count]), np.array(hits, dtype=int) + 1)
        groups = equal_runs(np.diff(np.concatenate([[0], marks])), 0.5)
    else:
        marks, groups = None, [(1, count)]
    done = 0
    for gap, m in groups:
        gap = int(round(gap))
        stops = set(range(chunk, m, chunk)) | {m}
        if marks is None:
            stops.update(h + 1 for h in hits)
        else:
            local = marks[done : done + m] - 1
            for h in hits:
                pos = int(np.searchsorted(local, h))
                if pos < m and local[pos] == h:
                    stops.add(pos + 1)
        lo = 0
        for stop in sorted(stops):
            idx = np.arange(lo, stop) if marks is None else marks[done + lo : done + stop] - 1
            first = int(idx[0]) - gap + 1
            ends = step_run.end_at(idx)
            yield Stretch(
                step_run.t + first * step_run.dt,
                step_run.dt,
                gap,
                ends,
                step_run.record_at(idx),
                _member(float(ends[-1]), snaps, tol),
                step_run.t,
                first,
            )
            lo = stop
        done += m
