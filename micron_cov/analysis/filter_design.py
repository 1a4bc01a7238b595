"""Filter design: the true error covariance of a suboptimal Kalman filter (truth model against filter model).

The classical truth-model / filter-model analysis (Maybeck, *Stochastic Models,
Estimation and Control*, Vol. 1 ch. 6; Grewal & Andrews, *Kalman Filtering*
ch. 8), written for micron-cov's error models (docs/filter_design.md):

* the **truth** is the scenario's full model (micron45 or exact, every source):
  ``x ← Φ x + w``, ``w ~ N(0, Q_k)``, ``x(0) = G r + B m`` (n_t states);
* the **filter** keeps the states named in the scenario's ``filter`` block
  (indices s, n_f states, the nine navigation states among them). Its model is
  the truth's rows and columns of those states, ``F_f = F[s, s]``,
  ``Q_c,f = Q_c[s, s] + diag(q_added)``, ``P0_f = P0[s, s]`` with the block's
  initial σ overrides, ``H_f = H[:, s]``. It propagates its own covariance
  ``P_f ← Φ_f P_f Φ_fᵀ + Q_f`` and takes its gains from it,
  ``K = P_f H_fᵀ (H_f P_f H_fᵀ + R)⁻¹`` (Joseph form, :func:`micron_cov.engine.updates.joseph_update`);
* the filter's estimate moves as ``x̂ ← Φ_f x̂`` and at an update
  ``x̂ ← x̂ + K (H x + v − H_f x̂)``, starting at ``x̂(0) = 0``.

The pair ``z = [x; x̂]`` is linear in the independent inputs, so its covariance
(n_t + n_f square) propagates exactly::

    Z ← A Z Aᵀ + [[Q_k, 0], [0, 0]],           A = [[Φ, 0], [0, Φ_f]]
    Z ← U Z Uᵀ + [0; K] R [0; K]ᵀ at an update, U = [[I, 0], [K H, I − K H_f]]

and the true error of the filter's navigation states ``e = x̂_nav − x_nav = D z``
has covariance ``D Z Dᵀ``. The filter believes it is ``P_f[nav, nav]``.

With fixed gains the same recursion applies to each input alone: a random
constant j as the vector ``z_j`` (``σ_j² z_j z_jᵀ``), a Markov source as its own
``Z_j`` with its own ``Q_k^j``, each measurement's noise as its own ``Z_i`` fed
only by ``K_i R_i K_iᵀ`` at its updates. The parts sum to Z (the budget of an
aided system, checked against the separately propagated Z as its closure).
When the filter keeps every state it is the optimal filter and true = believed.

On a time-varying model (exact, in the laboratory or on a moving vehicle) the
filter's transition is the truth's block ``Φ[s, s]``; that is the transition of
``F_f`` because no kept state drives a dropped one (checked). Its discrete noise
is the truth's Q_k block when it keeps every noise-driven state, and Van Loan's
with F_f at the middle of the step for what it adds (or when it drops a
noise-driven state). At an attitude change the truth moves as ``x ← T_x x + T_r r``
(the raw constants r carried beside z) and the filter, which does not carry r,
as ``x̂ ← T_x[s, s] x̂`` with ``P_f ← T_f P_f T_fᵀ + (T_r P_raw T_rᵀ)[s, s]``: a
filter of every state is then no longer optimal.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from .. import sources as src
from ..dataframes import label, pandas_module, time_index
from ..discretisation import discrete_noise, sampling_factor
from ..engine.factored import markov_noise, markov_start
from ..engine.runner import Consumer, Run, display_states, walk
from ..engine.updates import joseph_update
from ..errors import ScenarioError, nearest_name
from ..models.measurements import measurement_noise, observation_matrix
from ..states import N_NAV, nav_states
from ..units import display_factor
from .alignment import run_start
from .budget import Budget
from .propagate import Result

__all__ = [
    "FilterModel",
    "GainRecord",
    "FilterResult",
    "FilterSample",
    "filter_model",
    "filter_design",
    "check_filter_scenario",
    "FilterCovariance",
    "FilterSampler",
    "sample_filter",
    "update_schedule",
    "MEASUREMENT_GROUP",
]

#: Budget group of the measurement-noise sources of an aided run.
MEASUREMENT_GROUP = "measurements"


@dataclass(frozen=True)
class FilterModel:
    """The filter's states inside a truth model, and its tuning.

    Parameters
    ----------
    names : tuple of str
        Filter states, in the truth model's order (the nine navigation states first).
    index : ndarray of int, shape (n_f,)
        Their rows in the truth model.
    added_noise : ndarray, shape (n_f,) [SI²/s]
        White-noise density added on each filter state.
    initial_sigma : dict of str to float [SI]
        Initial σ overrides (the row and column of P0_f are scaled to it).
    """

    names: tuple
    index: np.ndarray
    added_noise: np.ndarray
    initial_sigma: dict

    @property
    def size(self):
        """n_f, the number of filter states."""
        return int(self.index.size)

    @property
    def optimal(self):
        """Whether the filter is the truth model untuned (then it is the optimal filter)."""
        return not np.any(self.added_noise) and not self.initial_sigma


def filter_model(spec, model):
    """Resolve a scenario's ``filter`` block against a truth model.

    Parameters
    ----------
    spec : FilterSpec
        ``Scenario.filter``: state names, added process noise [SI²/s], initial σ [SI].
    model : model object
        The truth model.

    Returns
    -------
    FilterModel
        Indices and tuning.

    Raises
    ------
    ScenarioError
        At ``filter.states[i]`` for a name the model lacks (with the nearest valid
        name), at ``filter.states`` when a navigation state is missing, at
        ``filter.process_noise.NAME`` / ``filter.initial_sigma.NAME`` for a state
        the filter does not keep.
    """
    names = [s.name for s in model.states]
    for i, name in enumerate(spec.states):
        if name not in names:
            close = nearest_name(name, names)
            hint = f" (did you mean '{close}'?)" if close else ""
            raise ScenarioError(f"filter.states[{i}]", f"unknown state {name!r} of model {model.name}{hint}")
    index = np.array(sorted({names.index(n) for n in spec.states}), dtype=int)
    missing = [names[k] for k in range(N_NAV) if k not in set(index.tolist())]
    if missing:
        raise ScenarioError(
            "filter.states",
            f"expected the nine navigation states among the filter's states "
            f"(add 'navigation'); missing {', '.join(missing)}",
        )
    kept = tuple(names[k] for k in index)
    for key, table in (("process_noise", spec.process_noise), ("initial_sigma", spec.initial_sigma)):
        for name in table:
            if name not in kept:
                close = nearest_name(name, kept)
                hint = f" (did you mean '{close}'?)" if close else "; name one of the filter's states"
                raise ScenarioError(f"filter.{key}.{name}", f"not a state of the filter{hint}")
    added = np.array([float(spec.process_noise.get(n, 0.0)) for n in kept])
    return FilterModel(kept, index, added, {n: float(v) for n, v in spec.initial_sigma.items()})


@dataclass(frozen=True)
class GainRecord:
    """One update of the filter: what the Monte Carlo check and ``updates`` need.

    Parameters
    ----------
    time : float [s]
        Update time.
    specs : tuple of int
        The measurements (positions in ``Scenario.measurements``) applied together.
    H : ndarray, shape (m, n_t)
        Observation matrix on the truth states.
    R : ndarray, shape (m, m) [SI²]
        Measurement noise.
    K : ndarray, shape (n_f, m)
        The filter's gain.
    S : ndarray, shape (m, m) [SI²]
        The filter's innovation covariance (what it believes).
    """

    time: float
    specs: tuple
    H: np.ndarray
    R: np.ndarray
    K: np.ndarray
    S: np.ndarray


def update_schedule(measurements, run):
    """Update times of a run and the measurements applied at each.

    Parameters
    ----------
    measurements : sequence of MeasurementSpec
        ``Scenario.measurements``.
    run : Run
        The run (its step times and tolerance).

    Returns
    -------
    list of (float, tuple of int)
        ``(t [s], spec positions)``, in time order; measurements at one time are applied together.

    Raises
    ------
    ScenarioError
        At a measurement's key if one of its times does not end a step of the run's plan
        (the plan splits steps at update times, so this guards against a plan that did not).
    """
    tol = run.tol
    merged = []
    for i, spec in enumerate(measurements):
        for t in np.asarray(spec.times, float):
            if not _on_a_step(run, t):
                raise ScenarioError(
                    spec.key,
                    f"expected update times at the end of a propagation step "
                    f"(multiples of time.step = {run.scenario.step:g} s), got {t:g} s",
                )
            merged.append((float(t), i))
    merged.sort()
    out = []
    for t, i in merged:
        if out and abs(out[-1][0] - t) <= tol:
            out[-1] = (out[-1][0], out[-1][1] + (i,))
        else:
            out.append((t, (i,)))
    return out


def _on_a_step(run, t):
    """Whether t ends a step of the run's plan (or is its start)."""
    if abs(t) <= run.tol:
        return True
    return any(step_run.position_of(t, run.tol) is not None for seg in run.plan for step_run in seg.runs)


class _FilterSteps:
    """Φ_f and Q_f of the filter per step (once per step size for a time-invariant model).

    Time-invariant model: Van Loan on (F_f, Q_c,f). Time-varying model: Φ_f = Φ[s, s]; Q_f is the
    truth's own Q_k block when the filter keeps every noise-driven state (then exact), else Van
    Loan with F_f at mid-step, and the added process noise always Van Loan with F_f at mid-step.
    """

    def __init__(self, run, fm):
        self.run, self.fm = run, fm
        self.s = fm.index
        self._cache = {}
        idx = run.idx
        self.keeps_noise = bool(np.all(np.isin(idx, self.s)))
        self.noise_rows = np.searchsorted(self.s, idx) if self.keeps_noise else None

    def segment(self, transitions):
        self.transitions = transitions
        self._cache = {}
        s = self.s
        self.qc_truth = transitions.qc[np.ix_(s, s)]
        self.qc_added = np.diag(self.fm.added_noise)
        self.qc_f = self.qc_truth + self.qc_added
        if not transitions.time_invariant:
            dropped = np.setdiff1d(np.arange(transitions.f.shape[0]), s)
            if np.any(transitions.f[np.ix_(dropped, s)]):
                raise ScenarioError(
                    "filter.states",
                    "a kept state drives a dropped one in this time-varying model; keep the states it drives too",
                )

    def matrices(self, phi_t, q_s, t0, dt):
        """(Φ_f, Q_f) of the step from t0 of ``dt`` [s]; q_s is the truth's Q_k on its noise subspace."""
        s, tr = self.s, self.transitions
        if tr.time_invariant:
            if dt not in self._cache:
                self._cache[dt] = discrete_noise(tr.f[np.ix_(s, s)], self.qc_f, dt)
            return self._cache[dt]
        phi_f = phi_t[np.ix_(s, s)]
        q_f = np.zeros_like(phi_f)
        mid = None
        if self.keeps_noise:
            q_f[np.ix_(self.noise_rows, self.noise_rows)] = q_s
        elif np.any(self.qc_truth):
            mid = self._mid(t0, dt)
            q_f += discrete_noise(mid, self.qc_truth, dt)[1]
        if np.any(self.qc_added):
            mid = self._mid(t0, dt) if mid is None else mid
            q_f += discrete_noise(mid, self.qc_added, dt)[1]
        return phi_f, q_f

    def _mid(self, t0, dt):
        """F_f at the middle of the step."""
        return np.asarray(self.run.model.dynamics(self.transitions.C_ML, t0 + 0.5 * dt), float)[np.ix_(self.s, self.s)]


class _FilterWalk(Consumer):
    """What the covariance and the sampler share: the step loop, the update schedule, the rows."""

    coarse = False
    progress = None

    def __init__(self, run, fm, measurements):
        self.run, self.fm, self.measurements = run, fm, tuple(measurements)
        self.steps = _FilterSteps(run, fm)
        self.schedule = update_schedule(self.measurements, run)
        self.next = 0
        self.n_t = len(run.model.states)

    def begin_segment(self, segment, transitions):
        """Keep the segment's transitions and the filter's matrices of it.

        Parameters
        ----------
        segment : Segment
            The segment.
        transitions : Transitions
            Its step matrices.
        """
        super().begin_segment(segment, transitions)
        self.steps.segment(transitions)

    def _due(self, t):
        if self.next < len(self.schedule) and abs(self.schedule[self.next][0] - t) <= self.run.tol:
            self.next += 1
            return self.schedule[self.next - 1]
        return None

    def _start(self):
        due = self._due(0.0)
        if due is not None:
            self.update(*due)
        self.record_row()

    def advance(self, stretch):
        """Every fine step of a stretch: truth and filter transition, noise, updates, rows.

        Parameters
        ----------
        stretch : Stretch
            Fine steps.
        """
        tr = self.transitions
        src_noise = self.source_noise(stretch)
        for j, (phi_t, (_, q_s)) in enumerate(zip(tr.each_step(stretch), tr.each_noise(stretch))):
            t0 = stretch.step_start(j)
            phi_f, q_f = self.steps.matrices(phi_t, q_s, t0, stretch.dt)
            self.step(phi_t, q_s, None if src_noise is None else next(src_noise), phi_f, q_f)
            due = self._due(float(stretch.ends[j]))
            if due is not None:
                self.update(*due)
            if stretch.record[j]:
                self.record_row()
        if self.progress is not None:
            self.progress(stretch.t_end)

    def source_noise(self, stretch):
        """Iterator of per-source Q_k (None when the consumer does not need them)."""
        return None

    def event(self, segment, t_x, t_r):
        """The attitude change: the truth ``x ← T_x x + T_r r``, the filter ``x̂ ← T_x[s, s] x̂``.

        Parameters
        ----------
        segment : Segment
            The segment that ends.
        t_x : ndarray, shape (n, n)
            Map of the states.
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.
        """
        s = self.fm.index
        self.remap(np.asarray(t_x, float), np.asarray(t_r, float), np.asarray(t_x, float)[np.ix_(s, s)])

    def record(self, t):
        """A row after an event at an output time.

        Parameters
        ----------
        t : float [s]
            The event time.
        """
        self.record_row()

    def _place(self, t):
        """Latitude [rad] and radius of the parallel's curvature R_E + h [m] at t (the heading row)."""
        sc = self.run.scenario
        if not sc.moving:
            return sc.latitude, sc.constants.earth_radius
        st = sc.trajectory.state(float(t))
        lat = float(st.latitude)
        r_e = float(sc.earth.radii(lat)[1]) if sc.earth is not None else sc.constants.earth_radius
        return lat, r_e + float(st.altitude)

    def observation(self, specs, t):
        """Stacked H on the truth states at time t [s], block-diagonal R and each measurement's rows."""
        names = [s.name for s in self.run.model.states]
        latitude, radius = self._place(t)
        hs = [
            np.atleast_2d(np.asarray(observation_matrix(self.measurements[i], names, latitude, radius), float))
            for i in specs
        ]
        rs = [np.atleast_2d(np.asarray(measurement_noise(self.measurements[i]), float)) for i in specs]
        m = sum(h.shape[0] for h in hs)
        R = np.zeros((m, m))
        rows, lo = [], 0
        for r in rs:
            R[lo : lo + r.shape[0], lo : lo + r.shape[0]] = r
            rows.append(np.arange(lo, lo + r.shape[0]))
            lo += r.shape[0]
        return np.vstack(hs), R, rows


class FilterCovariance(_FilterWalk):
    """The walk's consumer of a filter design: the filter's P_f, the augmented Z and its parts per source.

    Parameters
    ----------
    run : Run
        The truth run (its model, sources and grid).
    fm : FilterModel
        The filter.
    measurements : sequence of MeasurementSpec
        The measurements.
    """

    def __init__(self, run, fm, measurements):
        super().__init__(run, fm, measurements)
        n_t, s = self.n_t, fm.index
        self.n_a = n_a = n_t + fm.size
        c = run.scenario.C_ML
        g, b = run.model.initial_map(c, 0.0), run.model.markov_map(c)
        self.sig2 = np.diag(run.p_raw).copy()
        self.markov = np.flatnonzero(run.mvar > 0)
        self.psi = np.zeros((n_a, g.shape[1]))
        self.psi[:n_t] = g
        self.z = np.zeros((self.markov.size, n_a, n_a))
        for k, j in enumerate(self.markov):
            self.z[k, :n_t, :n_t] = run.mstart[j] * np.outer(b[:, j], b[:, j])
        self.w = np.zeros((len(self.measurements), n_a, n_a))
        p0 = g @ run.p_raw @ g.T + markov_start(b, run.mstart)
        self.n_r = n_r = run.p_raw.shape[0] if run.scenario.events else 0  # the raw constants, for events
        self.total = np.zeros((n_a + n_r, n_a + n_r))
        self.total[:n_t, :n_t] = p0
        if n_r:
            self.total[:n_t, n_a:] = g @ run.p_raw
            self.total[n_a:, :n_t] = run.p_raw @ g.T
            self.total[n_a:, n_a:] = run.p_raw
        self.p_f = _initial_filter_covariance(p0[np.ix_(s, s)], fm)
        self.d = np.zeros((N_NAV, n_a))
        self.d[:, :N_NAV] = -np.eye(N_NAV)
        self.d[:, n_t : n_t + N_NAV] = np.eye(N_NAV)  # the filter's navigation states lead its order
        self.d_total = np.hstack([self.d, np.zeros((N_NAV, n_r))])
        self.gains, self.true_rows, self.believed_rows, self.share_rows = [], [], [], []
        self._a, self._a_total = None, (None, None)
        self._start()

    def _with_constants(self, m):
        """blkdiag(m, I) over the carried raw constants (m itself without events)."""
        if not self.n_r:
            return m
        out = np.eye(m.shape[0] + self.n_r)
        out[: m.shape[0], : m.shape[1]] = m
        return out

    def begin_segment(self, segment, transitions):
        """Keep the segment's transitions and each Markov source's density on the noise subspace.

        Parameters
        ----------
        segment : Segment
            The segment.
        transitions : Transitions
            Its step matrices.
        """
        super().begin_segment(segment, transitions)
        run, idx = self.run, self.run.idx
        b = run.model.markov_map(segment.C_ML)[idx]
        self.qcs = np.array([markov_noise(b[:, [j]], run.mvar[[j]], run.beta[[j]]) for j in self.markov]).reshape(
            self.markov.size, idx.size, idx.size
        )

    def source_noise(self, stretch):
        """Each Markov source's Q_k per fine step (:meth:`~micron_cov.engine.transitions.Transitions.each_source_noise`).

        Parameters
        ----------
        stretch : Stretch
            Fine steps.

        Returns
        -------
        iterator of ndarray, shape (B, s, s) or None
            Per fine step.
        """
        if not self.markov.size:
            return None
        return iter(self.transitions.each_source_noise(stretch, self.qcs))

    def _augmented(self, phi_t, phi_f):
        """A = blkdiag(Φ, Φ_f); kept while a time-invariant model repeats the same two matrices."""
        kept = self._a
        if kept is not None and kept[0] is phi_t and kept[1] is phi_f:
            return kept[2]
        a = np.zeros((self.n_a, self.n_a))
        a[: self.n_t, : self.n_t] = phi_t
        a[self.n_t :, self.n_t :] = phi_f
        self._a = (phi_t, phi_f, a) if self.transitions.time_invariant else None
        return a

    def step(self, phi_t, q_s, q_src, phi_f, q_f):
        """One step: ``z ← A z``, ``Z ← A Z Aᵀ + Q``, ``P_f ← Φ_f P_f Φ_fᵀ + Q_f``.

        Parameters
        ----------
        phi_t : ndarray, shape (n_t, n_t)
            Truth transition.
        q_s : ndarray, shape (s, s) [SI²]
            Truth discrete noise on the noise subspace.
        q_src : ndarray, shape (B, s, s) or None [SI²]
            Each Markov source's part of it.
        phi_f, q_f : ndarray, shape (n_f, n_f)
            The filter's transition and discrete noise.
        """
        a, idx = self._augmented(phi_t, phi_f), self.run.idx
        self.psi = a @ self.psi
        a_total = self._a_total if self._a_total[0] is a else (a, self._with_constants(a))
        self._a_total = a_total
        self.total = a_total[1] @ self.total @ a_total[1].T
        self.total[np.ix_(idx, idx)] += q_s
        self.total = _symmetric(self.total)
        if self.markov.size:
            self.z = a @ self.z @ a.T
            self.z[:, idx[:, None], idx[None, :]] += q_src
        if self.w.size:
            self.w = a @ self.w @ a.T
        self.p_f = _symmetric(phi_f @ self.p_f @ phi_f.T + q_f)

    def update(self, t, specs):
        """An update with the filter's own gain, applied to P_f, Z and every part.

        Parameters
        ----------
        t : float [s]
            Its time.
        specs : tuple of int
            Measurements applied together.
        """
        h, r, rows = self.observation(specs, t)
        h_f = h[:, self.fm.index]
        up = joseph_update(self.p_f, h_f, r)
        k = np.asarray(up.K, float)
        self.p_f = np.asarray(up.P, float)
        n_t = self.n_t
        u = np.eye(self.n_a)
        u[n_t:, :n_t] = k @ h
        u[n_t:, n_t:] -= k @ h_f
        kbar = np.zeros((self.n_a, h.shape[0]))
        kbar[n_t:] = k
        self.psi = u @ self.psi
        u_total, kbar_total = self._with_constants(u), np.vstack([kbar, np.zeros((self.n_r, kbar.shape[1]))])
        self.total = _symmetric(u_total @ self.total @ u_total.T + kbar_total @ r @ kbar_total.T)
        if self.markov.size:
            self.z = _symmetric(u @ self.z @ u.T)
        if self.w.size:
            self.w = u @ self.w @ u.T
            for i, rw in zip(specs, rows):
                self.w[i] += kbar[:, rw] @ r[np.ix_(rw, rw)] @ kbar[:, rw].T
            self.w = _symmetric(self.w)
        self.gains.append(GainRecord(float(t), tuple(specs), h, r, k, np.asarray(up.S, float)))

    def remap(self, t_x, t_r, t_f):
        """Attitude change: every part by ``T = blkdiag(T_x, T_f)``, the constants by ``T_r``; the filter's
        P_f by ``T_f`` plus the jump ``(T_r P_raw T_rᵀ)[s, s]`` it cannot attribute.

        Parameters
        ----------
        t_x : ndarray, shape (n_t, n_t)
            Map of the truth states.
        t_r : ndarray, shape (n_t, 29)
            Map of the raw constants.
        t_f : ndarray, shape (n_f, n_f)
            The filter's map, ``T_x[s, s]``.
        """
        n_t, n_a, s = self.n_t, self.n_a, self.fm.index
        t_a = np.zeros((n_a, n_a))
        t_a[:n_t, :n_t] = t_x
        t_a[n_t:, n_t:] = t_f
        jump = np.zeros((n_a, t_r.shape[1]))
        jump[:n_t] = t_r
        self.psi = t_a @ self.psi + jump
        t_total = self._with_constants(t_a)
        t_total[:n_a, n_a:] = jump
        self.total = _symmetric(t_total @ self.total @ t_total.T)
        if self.markov.size:
            self.z = _symmetric(t_a @ self.z @ t_a.T)
        if self.w.size:
            self.w = _symmetric(t_a @ self.w @ t_a.T)
        raw = t_r[s] @ self.run.p_raw @ t_r[s].T
        self.p_f = _symmetric(t_f @ self.p_f @ t_f.T + raw)
        self._a, self._a_total = None, (None, None)

    def record_row(self):
        """Append the true and believed navigation variances and every source's share."""
        d = self.d
        self.true_rows.append(_quadratic_diagonal(self.d_total, self.total))
        self.believed_rows.append(np.diag(self.p_f)[:N_NAV].copy())
        dpsi = d @ self.psi
        shares = np.zeros((self.sig2.size + src.N_MARKOV + len(self.measurements), N_NAV))
        shares[: self.sig2.size] = (dpsi**2 * self.sig2).T
        if self.markov.size:
            shares[self.sig2.size + self.markov] = _quadratic_diagonal(d, self.z)
        if self.w.size:
            shares[self.sig2.size + src.N_MARKOV :] = _quadratic_diagonal(d, self.w)
        self.share_rows.append(shares)


def _quadratic_diagonal(d, m):
    """diag(D M Dᵀ) of one matrix M (n, n) or of each of a stack (k, n, n)."""
    return np.sum((d @ m) * d, axis=-1)


def _symmetric(m):
    return 0.5 * (m + np.swapaxes(m, -1, -2))


def _initial_filter_covariance(p0, fm):
    """P0_f: the truth's block, each overridden state's row and column scaled to its new σ."""
    p = np.array(p0, float)
    for name, sigma in fm.initial_sigma.items():
        k = fm.names.index(name)
        old = np.sqrt(max(p[k, k], 0.0))
        if old > 0:
            scale = np.ones(len(p))
            scale[k] = sigma / old
            p = p * np.outer(scale, scale)
        else:
            p[k, :] = p[:, k] = 0.0
            p[k, k] = sigma**2
    return p


@dataclass
class FilterResult:
    """True and filter-believed navigation errors of a filter, and the true error's budget.

    Parameters
    ----------
    scenario : Scenario
        What was run.
    model : str
        Truth model name.
    filter : FilterModel
        The filter.
    states : tuple of StateInfo
        The nine navigation states, display units as the scenario asks.
    times : ndarray, shape (N,) [s]
        Output times (rows at an update time hold the values after it).
    true_variance : ndarray, shape (N, 9) [SI²]
        True error variance of the filter's navigation estimate.
    believed_variance : ndarray, shape (N, 9) [SI²]
        The filter's own P_f diagonal of the navigation states.
    budget : Budget
        Each source's share of the true variance: the 29 constants, the 6 Markov
        sources, then one row per measurement (its noise); ``budget.full`` is
        ``true_variance``.
    gains : tuple of GainRecord
        Every update, in time order.
    true_covariance : ndarray, shape (n_f, n_f) [SI²]
        True error covariance of all filter states at the end.
    believed_covariance : ndarray, shape (n_f, n_f) [SI²]
        P_f at the end.
    wall_time : float [s]
        Time the analysis took.
    diagnostics : dict
        Closure of the budget, steps, symmetry and smallest eigenvalue of the final Z.
    """

    scenario: object
    model: str
    filter: FilterModel
    states: tuple
    times: np.ndarray
    true_variance: np.ndarray
    believed_variance: np.ndarray
    budget: Budget
    gains: tuple
    true_covariance: np.ndarray
    believed_covariance: np.ndarray
    wall_time: float = 0.0
    diagnostics: dict = field(default_factory=dict)

    @property
    def true_rms(self):
        """True σ [SI], shape (N, 9)."""
        return np.sqrt(np.maximum(self.true_variance, 0.0))

    @property
    def believed_rms(self):
        """Filter-believed σ [SI], shape (N, 9)."""
        return np.sqrt(np.maximum(self.believed_variance, 0.0))

    @property
    def update_times(self):
        """Update times [s]."""
        return np.array([g.time for g in self.gains])

    def ratio(self):
        """True over believed σ at the end, per navigation state (inf where the filter believes 0)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.believed_rms[-1] > 0, self.true_rms[-1] / self.believed_rms[-1], np.inf)

    def largest_ratio(self):
        """Largest true over believed σ over the run and the navigation states, with where it is.

        Returns
        -------
        ratio : float
            The largest ratio (points where both σ are zero are left out).
        state : str
            Its state.
        time : float [s]
            Its time.
        """
        t, b = self.true_rms, self.believed_rms
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(b > 0, t / b, np.where(t > 0, np.inf, 0.0))
        i, j = np.unravel_index(int(np.argmax(r)), r.shape)
        return float(r[i, j]), self.states[j].name, float(self.times[i])

    def as_results(self):
        """The true and believed σ as two :class:`~micron_cov.analysis.propagate.Result` (for ``rms.csv``).

        Returns
        -------
        true, believed : Result
            Navigation states only; ``covariance`` their final navigation block.
        """
        nav = slice(0, N_NAV)
        true = Result(
            self.scenario,
            self.model,
            self.states,
            self.times,
            self.true_variance,
            self.true_covariance[nav, nav],
            wall_time=self.wall_time,
        )
        believed = Result(
            self.scenario,
            self.model,
            self.states,
            self.times,
            self.believed_variance,
            self.believed_covariance[nav, nav],
            wall_time=self.wall_time,
        )
        return true, believed

    def to_dataframe(self, display=True):
        """True and filter-believed σ of the navigation states, as a pandas DataFrame indexed by time [s].

        Parameters
        ----------
        display : bool
            Columns ``STATE true [UNIT]``, ``STATE believed [UNIT]`` in display units (True) or
            SI with bare names.

        Returns
        -------
        pandas.DataFrame
            Per navigation state ``STATE true`` (``rms.csv`` of ``micron-cov filter``) then
            ``STATE believed`` (``filter_rms.csv``); rows at an update time hold the values after
            it. The true error's budget is ``result.budget.to_dataframe()``.
        """
        pd = pandas_module("FilterResult.to_dataframe()")
        data = {}
        for j, s in enumerate(self.states):
            f = display_factor(s.unit) if display else 1.0
            data[label(f"{s.name} true", s.unit, display)] = self.true_rms[:, j] / f
            data[label(f"{s.name} believed", s.unit, display)] = self.believed_rms[:, j] / f
        return pd.DataFrame(data, index=time_index(pd, self.times))


def _measurement_sources(measurements):
    return tuple(
        src.Source(
            f"{m.key}.{m.type}",
            MEASUREMENT_GROUP,
            float(np.max(m.sigma)) if np.size(m.sigma) else 0.0,
            "-",
            False,
            float("nan"),
            i,
        )
        for i, m in enumerate(measurements)
    )


def _one_blas_thread():
    """One BLAS thread while the small matrices are pushed, if threadpoolctl is there (a threaded BLAS
    only adds synchronisation on 50 × 50 products; on a loaded machine it made this 50 times slower)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - optional speed-up
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def check_filter_scenario(scenario):
    """Refuse what filter design cannot run, before anything is computed.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.

    Raises
    ------
    ScenarioError
        At ``filter`` when the block is missing.
    """
    if scenario.filter is None:
        raise ScenarioError(
            "filter", "missing: expected a filter block naming the filter's states (e.g. filter: {states: navigation})"
        )


def filter_design(scenario, model=None, measurements=None, progress=None):
    """True error covariance of the scenario's filter against the full truth model.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario with a ``filter`` block (and, usually, ``measurements``).
    model : str, optional
        Truth model, ``"micron45"`` or ``"exact"``; default the scenario's. The
        filter's state names must be the truth model's.
    measurements : sequence of MeasurementSpec, optional
        Default ``scenario.measurements``.
    progress : callable, optional
        Called with the time reached [s] after each stretch.

    Returns
    -------
    FilterResult
        True and believed navigation σ at the output times, the true error's budget.

    Raises
    ------
    ScenarioError
        Without a ``filter`` block, with
        filter states the model lacks, or update times off the propagation steps.
    """
    start = _time.perf_counter()
    check_filter_scenario(scenario)
    measurements = tuple(scenario.measurements if measurements is None else measurements)
    run = Run(scenario, model, joint0=run_start(scenario, model))
    fm = filter_model(scenario.filter, run.model)
    consumer = FilterCovariance(run, fm, measurements)
    if progress is not None:
        consumer.progress = progress
    with _one_blas_thread():
        n_steps = walk(run, consumer)
    true_var, believed = np.array(consumer.true_rows), np.array(consumer.believed_rows)
    if consumer.next != len(consumer.schedule):
        raise AssertionError(f"applied {consumer.next} of {len(consumer.schedule)} updates")
    if true_var.shape[0] != run.grid.size:
        raise AssertionError(f"recorded {true_var.shape[0]} rows for {run.grid.size} output times")
    states = display_states(run.model, scenario)[:N_NAV]
    sources = src.all_sources(scenario) + _measurement_sources(measurements)
    wall = _time.perf_counter() - start
    budget = Budget(
        scenario,
        run.model.name,
        states,
        run.grid,
        sources,
        np.array(consumer.share_rows),
        true_var,
        wall,
        {"n_steps": n_steps, "method": "filter design"},
    )
    dz = np.zeros((fm.size, consumer.total.shape[0]))
    dz[:, fm.index] = -np.eye(fm.size)
    dz[:, consumer.n_t : consumer.n_a] = np.eye(fm.size)
    true_cov = _symmetric(dz @ consumer.total @ dz.T)
    eig = np.linalg.eigvalsh(consumer.total)
    diagnostics = {
        "n_steps": n_steps,
        "n_updates": len(consumer.gains),
        "n_filter_states": fm.size,
        "n_truth_states": consumer.n_t,
        "closure": budget.closure(),
        "min_eigenvalue_ratio": float(eig[0] / max(eig[-1], np.finfo(float).tiny)),
        "method": "augmented truth and filter covariance",
    }
    budget.diagnostics["closure"] = diagnostics["closure"]
    return FilterResult(
        scenario,
        run.model.name,
        fm,
        states,
        run.grid,
        true_var,
        believed,
        budget,
        tuple(consumer.gains),
        true_cov,
        _symmetric(consumer.p_f),
        wall,
        diagnostics,
    )


# --- Monte Carlo of the filter ------------------------------------------------------------


@dataclass
class FilterSample:
    """Ensemble statistics of the filter's navigation errors on sampled truth histories.

    Parameters
    ----------
    times : ndarray, shape (N,) [s]
        Output times.
    rms : ndarray, shape (N, 9) [SI]
        Ensemble RMS of ``x̂_nav − x_nav``.
    mean : ndarray, shape (N, 9) [SI]
        Ensemble mean.
    n_samples : int
        Ensemble size.
    seed : int
        Seed.
    """

    times: np.ndarray
    rms: np.ndarray
    mean: np.ndarray
    n_samples: int
    seed: int

    def to_dataframe(self, display=True, states=None):
        """Ensemble RMS and mean of the estimate's navigation errors, as a pandas DataFrame indexed by time [s].

        Parameters
        ----------
        display : bool
            Columns ``STATE rms [UNIT]``, ``STATE mean [UNIT]`` in display units (True) or SI
            with bare names.
        states : sequence of StateInfo, optional
            The nine navigation states with their display units; default
            :func:`micron_cov.states.nav_states` (``FilterResult.states`` gives the scenario's).

        Returns
        -------
        pandas.DataFrame
            Per navigation state ``STATE rms`` then ``STATE mean``.
        """
        pd = pandas_module("FilterSample.to_dataframe()")
        data = {}
        for j, s in enumerate(nav_states() if states is None else states):
            f = display_factor(s.unit) if display else 1.0
            data[label(f"{s.name} rms", s.unit, display)] = self.rms[:, j] / f
            data[label(f"{s.name} mean", s.unit, display)] = self.mean[:, j] / f
        return pd.DataFrame(data, index=time_index(pd, self.times))


class FilterSampler(_FilterWalk):
    """The walk's consumer that flies sampled truth errors and the filter's estimates with fixed gains.

    Parameters
    ----------
    run : Run
        The truth run.
    fm : FilterModel
        The filter.
    measurements : sequence of MeasurementSpec
        The measurements.
    gains : sequence of GainRecord
        The gains of :func:`filter_design`, in time order.
    n_samples : int
        Ensemble size.
    rng : numpy.random.Generator
        The random stream.
    """

    def __init__(self, run, fm, measurements, gains, n_samples, rng):
        super().__init__(run, fm, measurements)
        self.gains, self.rng, self.n = list(gains), rng, int(n_samples)
        c = run.scenario.C_ML
        g, b = run.model.initial_map(c, 0.0), run.model.markov_map(c)
        keep = run.mstart > 0  # white noise and random walks start at zero
        r_factor = sampling_factor(run.p_raw, 1e-12, 1e-9)
        m_factor = b[:, keep] * np.sqrt(run.mstart[keep])
        r = r_factor @ rng.standard_normal((r_factor.shape[1], self.n))
        self.x = g @ r + m_factor @ rng.standard_normal((m_factor.shape[1], self.n))
        self.r = r if run.scenario.events else None
        self.xf = np.zeros((fm.size, self.n))
        self.factors = {}
        self.sum_sq, self.total, self.used = [], [], 0
        self._start()

    def _factor(self, q_s):
        key = id(q_s)
        if key not in self.factors:
            self.factors = {key: (q_s, sampling_factor(q_s, 1e-12, 1e-9))}
        return self.factors[key][1]

    def step(self, phi_t, q_s, q_src, phi_f, q_f):
        """One step: ``x ← Φ x + L z``, ``x̂ ← Φ_f x̂``.

        Parameters
        ----------
        phi_t : ndarray, shape (n_t, n_t)
            Truth transition.
        q_s : ndarray, shape (s, s) [SI²]
            Truth discrete noise on the noise subspace.
        q_src : None
            Unused.
        phi_f, q_f : ndarray, shape (n_f, n_f)
            The filter's transition (its noise does not enter the estimate).
        """
        self.x = phi_t @ self.x
        factor = self._factor(q_s)
        if factor.shape[1]:
            self.x[self.run.idx] += factor @ self.rng.standard_normal((factor.shape[1], self.n))
        self.xf = phi_f @ self.xf

    def update(self, t, specs):
        """``x̂ ← x̂ + K (H x + v − H_f x̂)`` with the recorded gain.

        Parameters
        ----------
        t : float [s]
            Its time.
        specs : tuple of int
            Measurements applied together.
        """
        g = self.gains[self.used]
        self.used += 1
        if abs(g.time - t) > self.run.tol or tuple(g.specs) != tuple(specs):
            raise AssertionError(f"update at {t:g} s does not match the recorded gain at {g.time:g} s")
        v = sampling_factor(g.R, 0.0, 1e-9) @ self.rng.standard_normal((g.R.shape[0], self.n))
        y = g.H @ self.x + v
        self.xf = self.xf + g.K @ (y - g.H[:, self.fm.index] @ self.xf)

    def remap(self, t_x, t_r, t_f):
        """Attitude change: ``x ← T_x x + T_r r``, ``x̂ ← T_f x̂``.

        Parameters
        ----------
        t_x : ndarray, shape (n_t, n_t)
            Map of the truth states.
        t_r : ndarray, shape (n_t, 29)
            Map of the raw constants.
        t_f : ndarray, shape (n_f, n_f)
            The filter's map.
        """
        self.x = t_x @ self.x + t_r @ self.r
        self.xf = t_f @ self.xf

    def record_row(self):
        """Append the sums of ``e`` and ``e²`` over the ensemble, e = x̂_nav − x_nav."""
        e = self.xf[:N_NAV] - self.x[:N_NAV]
        self.sum_sq.append(np.einsum("ij,ij->i", e, e))
        self.total.append(e.sum(axis=1))


def sample_filter(result, n_samples, seed, measurements=None):
    """Monte Carlo of a filter: sampled truth error histories, the filter's estimates with its gains.

    Parameters
    ----------
    result : FilterResult
        From :func:`filter_design` (its scenario, truth model and gains).
    n_samples : int
        Ensemble size (at least 2).
    seed : int
        Seed of ``numpy.random.default_rng``.
    measurements : sequence of MeasurementSpec, optional
        As given to :func:`filter_design`; default ``scenario.measurements``.

    Returns
    -------
    FilterSample
        Ensemble RMS and mean of the navigation errors of the estimate at the output times.
    """
    scenario = result.scenario
    measurements = tuple(scenario.measurements if measurements is None else measurements)
    run = Run(scenario, result.model, joint0=run_start(scenario, result.model))
    rng = np.random.default_rng(int(seed))
    with _one_blas_thread():
        sampler = FilterSampler(run, result.filter, measurements, result.gains, int(n_samples), rng)
        walk(run, sampler)
    n = float(n_samples)
    return FilterSample(
        run.grid, np.sqrt(np.array(sampler.sum_sq) / n), np.array(sampler.total) / n, int(n_samples), int(seed)
    )
