"""Error budgets: every raw source's share of the navigation errors, in one pass.

The error models are linear and the raw sources independent (rule R5), so the
covariance of a run is the sum of one covariance per source. The factored
propagation of :mod:`micron_cov.analysis.propagate` already carries what that needs::

    P = Ψ P_raw Ψᵀ + M,   P_raw = diag(σ_j²)

* a random constant j contributes ``Ψ[:, j]² σ_j²`` to the diagonal — the
  columns of Ψ are pushed once, by doubling, exactly as ``propagate`` pushes
  them, and remapped at an attitude change by ``Ψ ← T_x Ψ + T_r``;
* a Markov source j contributes the diagonal of its own ``M_j``, propagated
  with ``M_j ← Φ_s M_j Φ_sᵀ + Q_k^j`` on the small noise subspace (``Q_k`` is
  linear in the spectral density, so ``Σ_j Q_k^j = Q_k``). On a moving vehicle
  Φ_s and every ``Q_k^j`` differ at each fine step: each source's comes from the
  model's Magnus Van Loan step with its density alone
  (:meth:`~micron_cov.engine.transitions.Transitions.each_source_noise`) and
  ``M_j`` is pushed step by step.

A budget over all 35 sources therefore costs about one propagation, not 35.

An aided run (``measurements``, docs/aided.md, docs/budget.md) stays exact: with the gains K_k
of the full run fixed (:func:`~micron_cov.analysis.propagate.propagate` computes them), the
true error is linear in the independent sources, so each source's covariance propagates on its
own: a constant's column ``Ψ_j ← Φ Ψ_j``, ``Ψ_j ← (I − K H) Ψ_j`` at an update; a Markov
source's (now dense) ``M_j ← Φ M_j Φᵀ + Q_k^j``, ``M_j ← (I − K H) M_j (I − K H)ᵀ``; and each
measurement's noise is one more source, ``M_v ← Φ M_v Φᵀ``, ``M_v ← (I − K H) M_v (I − K H)ᵀ
+ K R Kᵀ`` at its own updates (the other updates apply only their (I − K H)). The sum is the
full run's P (:class:`AidedBudgetConsumer`).
:func:`error_budget` returns a :class:`Budget`; ``budget.total`` equals the
diagonal of :func:`~micron_cov.analysis.propagate.propagate` to round-off, and each
source's row equals ``propagate(scenario, only=[name])``.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from .. import sources as src
from ..discretisation import discrete_noise, psd_factor
from ..engine.factored import doubling_psi, markov_noise, power_and_noise
from ..engine.runner import Consumer, Run, display_states, walk
from ..resources import budget_estimate
from ..states import N_NAV
from ..units import display_factor

__all__ = ["Budget", "error_budget", "GROUPS", "BudgetConsumer", "markov_stack_diagonals", "AidedBudgetConsumer",
           "MEASUREMENT_GROUP", "measurement_sources"]

#: Budget groups in the order of :data:`micron_cov.sources.BLOCKS`.
GROUPS = tuple(dict.fromkeys(b.group for b in src.BLOCKS))
#: The group of the IMU-noise sources (angle, velocity and rate random walk, bias instability).
IMU_NOISE_GROUP = "imu_noise"
#: Group of the measurement-noise sources of an aided run (after :data:`GROUPS`).
MEASUREMENT_GROUP = "measurement"


@dataclass
class Budget:
    """Contribution of every raw error source to the navigation-error variances.

    Parameters
    ----------
    scenario : Scenario
        What was run.
    model : str
        Model name.
    states : tuple of StateInfo
        The nine navigation states, display units as the scenario asks.
    times : ndarray, shape (N,) [s]
        Output times.
    sources : tuple of Source
        All raw sources: the 29 constants, then the 6 Markov sources.
    variance : ndarray, shape (N, n_sources, 9) [SI²]
        Each source's contribution to each navigation variance at each output time.
    full : ndarray, shape (N, 9) [SI²] or None
        Variances of the full run (:func:`~micron_cov.analysis.propagate.propagate`), when checked.
    wall_time : float [s]
        Time the budget pass took (without the check).
    diagnostics : dict
        Step counts and, when checked, the closure of the sum against the full run.
    """

    scenario: object
    model: str
    states: tuple
    times: np.ndarray
    sources: tuple
    variance: np.ndarray
    full: np.ndarray | None = None
    wall_time: float = 0.0
    diagnostics: dict = field(default_factory=dict)

    def __post_init__(self):
        # IMU-noise sources a scenario does not give are left out, so that a budget without them has
        # the rows it had before they existed (docs/budget.md)
        keep = [not (s.group == IMU_NOISE_GROUP and s.sigma == 0) for s in self.sources]
        if not all(keep) and np.ndim(self.variance) == 3 and np.shape(self.variance)[1] == len(keep):
            self.sources = tuple(s for s, k in zip(self.sources, keep) if k)
            self.variance = self.variance[:, np.flatnonzero(keep)]

    @property
    def names(self):
        """Source names, in row order."""
        return tuple(s.name for s in self.sources)

    @property
    def state_names(self):
        """Navigation state names, in column order."""
        return tuple(s.name for s in self.states)

    @property
    def total(self):
        """Sum of all contributions, shape (N, 9) [SI²]."""
        return self.variance.sum(axis=1)

    def groups(self):
        """Group names present, in :data:`GROUPS` order."""
        present = {s.group for s in self.sources}
        return tuple(g for g in GROUPS + (MEASUREMENT_GROUP,) if g in present)

    def group_variance(self):
        """Contribution of every group (sum of its members), shape (N, n_groups, 9) [SI²]."""
        gs = self.groups()
        member = np.array([[s.group == g for s in self.sources] for g in gs], float)
        return np.einsum("gs,tsn->tgn", member, self.variance)

    def rms(self, at="end", grouped=False):
        """RMS contributions [SI] at the end of the run or at their peak.

        Parameters
        ----------
        at : {"end", "peak"}
            Terminal value, or the largest value over the run.
        grouped : bool
            Rows per group instead of per source.

        Returns
        -------
        ndarray, shape (n_rows, 9) [SI]
            One row per source (or group).
        """
        var = self.group_variance() if grouped else self.variance
        if at == "end":
            v = var[-1]
        elif at == "peak":
            v = var.max(axis=0)
        else:
            raise ValueError(f"at must be 'end' or 'peak', got {at!r}")
        return np.sqrt(np.maximum(v, 0.0))

    def shares(self, grouped=False):
        """Terminal variance shares of each row in each navigation state.

        Parameters
        ----------
        grouped : bool
            Rows are source groups (True) or single sources (False).

        Returns
        -------
        ndarray, shape (rows, 9) [-]
            Shares; each column sums to 1.
        """
        var = (self.group_variance() if grouped else self.variance)[-1]
        tot = var.sum(axis=0)
        return np.divide(var, tot, out=np.zeros_like(var), where=tot > 0)

    def order(self, grouped=False):
        """Rows from largest to smallest mean terminal variance share over the nine states.

        Parameters
        ----------
        grouped : bool
            Rows are source groups (True) or single sources (False).

        Returns
        -------
        ndarray of int
            Row indices, largest share first.
        """
        return np.argsort(-self.shares(grouped).mean(axis=1), kind="stable")

    def closure(self):
        """Largest ``|Σ_j var_j − var_full|`` over the run, relative to each state's peak variance [-]."""
        if self.full is None:
            return None
        scale = np.maximum(self.full.max(axis=0), np.finfo(float).tiny)
        return float(np.max(np.abs(self.total - self.full) / scale))

    def display_factors(self):
        """SI value of each navigation state's display unit, shape (9,)."""
        return np.array([display_factor(s.unit) for s in self.states])


def error_budget(scenario, model=None, check=False, progress=None):
    """Contribution of every raw error source to the navigation errors, in one pass.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario (independent sources, the scenario's diagonal P_raw).
    model : str, optional
        ``"micron45"`` or ``"exact"``; default the scenario's.
    check : bool
        Also run :func:`~micron_cov.analysis.propagate.propagate` and keep its
        navigation variances as ``Budget.full`` (the closure check).
    progress : callable, optional
        Called with the time reached [s] after each block of steps.

    Returns
    -------
    Budget
        Per-source variance histories of the nine navigation states.

    Raises
    ------
    CovarianceError
        From the check run, if its covariance stops being valid.
    ResourceError
        If the budget would not fit in memory (:func:`~micron_cov.resources.budget_estimate`),
        before anything is propagated.
    """
    if getattr(scenario, "from_alignment", False):  # the alignment's residual, the Markov sources, the measurements
        from .alignment import handoff_budget

        return handoff_budget(scenario, model, check, progress)
    if getattr(scenario, "measurements", ()):
        return _aided_budget(scenario, model, check, progress)
    start = _time.perf_counter()
    run = Run(scenario, model, None, None, estimate=budget_estimate)
    one = BudgetConsumer(run, progress)
    n_steps = walk(run, one)
    wall = _time.perf_counter() - start
    full = None
    diagnostics = {"n_steps": n_steps, "method": "factored budget"}
    if check:
        from .propagate import propagate

        result = propagate(scenario, model=model)
        full = result.variance[:, :N_NAV]
        diagnostics["full_run_wall_time_s"] = result.wall_time
    budget = Budget(scenario, run.model.name, display_states(run.model, scenario)[:N_NAV], run.grid,
                    src.all_sources(scenario), np.concatenate(one.rows), full, wall, diagnostics)
    if check:
        budget.diagnostics["closure"] = budget.closure()
    return budget


def _pushed_squares(flat, factors, s, k1):
    """``Φ^l L_j`` for every power l and member j; per member, the row sums of its squares.

    Returns ``(y, sums)``: y of shape (s, k1, R) (all factor columns side by
    side) and sums of shape (s, k1, B).
    """
    widths = [f.shape[1] for f in factors]
    if sum(widths) == 0:
        return np.zeros((s, k1, 0)), np.zeros((s, k1, len(factors)))
    y = (flat @ np.concatenate(factors, axis=1)).reshape(s, k1, -1)
    sq = y * y
    sums = np.zeros((s, k1, len(factors)))
    start = 0
    for j, w in enumerate(widths):
        if w:
            sums[:, :, j] = sq[:, :, start:start + w].sum(axis=2)
        start += w
    return y, sums


def markov_stack_diagonals(phi, q, m0, k):
    """Diagonals of ``M_j ← Φ M_j Φᵀ + Q_j`` for a stack of B covariances over k steps, and the last M.

    ``M_j(i) = Φ^i M_j(0) Φ^iᵀ + Σ_{l<i} Φ^l Q_j Φ^lᵀ``. The powers ``Φ^0 … Φ^k``
    are shared by the whole stack and come from one doubling. With square-root
    factors ``M_j(0) = A_j A_jᵀ`` and ``Q_j = L_j L_jᵀ`` (narrow: a Markov
    source's start is rank one, its one-step noise numerically rank ~8) every
    diagonal is a sum of squares of ``Φ^l A_j`` or ``Φ^l L_j``: one wide matrix
    product for the whole stack.

    Parameters
    ----------
    phi : ndarray, shape (s, s)
        Transition matrix shared by the stack.
    q : ndarray, shape (B, s, s)
        Discrete noise of each member over one step.
    m0 : ndarray, shape (B, s, s)
        Covariances at the start (symmetric PSD).
    k : int
        Steps.

    Returns
    -------
    diag : ndarray, shape (k, B, s)
        Diagonals after 1 … k steps.
    m_end : ndarray, shape (B, s, s)
        The covariances after k steps, symmetric.
    """
    s, b = phi.shape[0], q.shape[0]
    powers = np.empty((s, k + 1, s))  # Φ^l side by side, l = 0..k
    powers[:, 0] = np.eye(s)
    powers[:, 1:] = doubling_psi(phi, np.eye(s), k)
    flat = powers.reshape(s * (k + 1), s)
    # computed covariances: round-off directions (and round-off negatives) dropped, factors narrow
    start_f = [psd_factor(m, 1e-15, None) for m in m0]
    noise_f = [psd_factor(m, 1e-15, None) for m in q]
    y0, sum0 = _pushed_squares(flat, start_f, s, k + 1)
    yq, sumq = _pushed_squares(flat, noise_f, s, k + 1)
    diag = np.transpose(sum0[:, 1:] + np.cumsum(sumq[:, :k], axis=1), (1, 2, 0))
    m_end = np.empty((b, s, s))
    c0 = cq = 0
    for j in range(b):
        w0, wq = start_f[j].shape[1], noise_f[j].shape[1]
        a = y0[:, k, c0:c0 + w0]
        tail = np.ascontiguousarray(yq[:, :k, cq:cq + wq]).reshape(s, -1)
        m = a @ a.T + tail @ tail.T
        m_end[j] = 0.5 * (m + m.T)
        c0, cq = c0 + w0, cq + wq
    return diag, m_end


class BudgetConsumer(Consumer):
    """The walk's consumer of a budget: Ψ for the constants, one M per Markov source.

    Parameters
    ----------
    run : Run
        The run (the scenario's diagonal P_raw).
    progress : callable or None
        Called with the time reached [s] at every stop.
    """

    coarse = True

    def __init__(self, run, progress=None):
        self.run, self.progress = run, progress
        self.sig2 = np.diag(run.p_raw).copy()
        self.n_const = self.sig2.size
        self.markov = np.flatnonzero(run.mvar > 0)
        self.nav_s = np.flatnonzero(run.idx < N_NAV)  # positions in the subspace that are nav states
        self.nav_rows = run.idx[self.nav_s]
        c = run.scenario.C_ML
        self.psi = run.model.initial_map(c, 0.0)
        b = run.model.markov_map(c)[run.idx]
        self.m = np.array([run.mstart[j] * np.outer(b[:, j], b[:, j]) for j in self.markov]).reshape(
            -1, run.idx.size, run.idx.size)
        self.rows = [self._variances(self.psi[:, None, :], self._current_m_diag())]
        self.b, self._noise = None, {}

    def _variances(self, psi_stack, m_diag):
        """Contributions (L, n_sources, 9) from Ψ's nav rows (9, L, 29) and the M diagonals (L, B, s)."""
        L = psi_stack.shape[1]
        out = np.zeros((L, self.n_const + src.N_MARKOV, N_NAV))
        out[:, :self.n_const, :] = np.transpose(psi_stack[:N_NAV] ** 2 * self.sig2, (1, 2, 0))
        if self.markov.size:
            out[:, self.n_const + self.markov[:, None], self.nav_rows[None, :]] = m_diag[:, :, self.nav_s]
        return out

    def _current_m_diag(self):
        """Diagonals of the current M stack, shaped (1, B, s) for :meth:`_variances`."""
        return np.diagonal(self.m, axis1=1, axis2=2)[None]

    def begin_segment(self, segment, transitions):
        """Keep the segment's transitions (:meth:`Consumer.begin_segment`) and its Markov directions.

        Parameters
        ----------
        segment : Segment
            The segment.
        transitions : Transitions
            Its step matrices.
        """
        super().begin_segment(segment, transitions)
        self.b, self._noise = self.run.model.markov_map(segment.C_ML), {}

    def _source_densities(self):
        """Spectral density of each Markov source alone on the noise subspace, shape (B, s, s) [SI²/s]."""
        run, s = self.run, self.run.idx
        qcs = [markov_noise(self.b[s][:, [j]], run.mvar[[j]], run.beta[[j]]) for j in self.markov]
        return np.array(qcs).reshape(self.m.shape)

    def _markov_moving(self, stretch):
        """Diagonals (count, B, s) of every M_j after each coarse step, one Φ_s and Q_k^j per fine step."""
        L = stretch.substeps
        diag = np.empty((stretch.count, self.markov.size, self.run.idx.size))
        noise = zip(self.transitions.each_noise(stretch), self.transitions.each_source_noise(
            stretch, self._source_densities()))
        m = self.m
        for j, ((phi, _), q) in enumerate(noise):
            m = phi @ m @ phi.T + q
            if (j + 1) % L == 0:
                diag[(j + 1) // L - 1] = np.diagonal(m, axis1=1, axis2=2)
        self.m = 0.5 * (m + np.swapaxes(m, 1, 2))
        return diag

    def _markov_noise(self, dt, substeps):
        """Φ_s and one Q_k per Markov source on the subspace over ``substeps`` steps of ``dt``."""
        key = (dt, substeps)
        if key not in self._noise:
            run, s = self.run, self.run.idx
            f_s = self.transitions.f[np.ix_(s, s)]
            qks, phi_s = [], None
            for j in self.markov:
                qc_j = markov_noise(self.b[s][:, [j]], run.mvar[[j]], run.beta[[j]])
                phi_s, qk = discrete_noise(f_s, qc_j, dt)
                qks.append(qk)
            if phi_s is None:
                phi_s = self.transitions.step(dt).phi_s
            qks = np.array(qks).reshape(self.m.shape)
            self._noise[key] = power_and_noise(phi_s, qks, substeps)
        return self._noise[key]

    def advance(self, stretch):
        """Push Ψ and the M stack through a stretch; append the contributions at the recorded steps.

        Parameters
        ----------
        stretch : Stretch
            The steps.
        """
        rec = stretch.record
        n_rec = int(np.count_nonzero(rec))
        groups, self.psi = self.transitions.push(stretch, self.psi, self.sig2 > 0)
        psi_rec = np.zeros((N_NAV, n_rec, self.psi.shape[1]))
        if n_rec:
            for rows, cols, stack in groups:
                nav = rows < N_NAV
                if np.count_nonzero(nav) == N_NAV and np.array_equal(rows[:N_NAV], np.arange(N_NAV)):
                    psi_rec[:, :, cols] = stack[:N_NAV]
                elif np.any(nav):
                    psi_rec[np.ix_(rows[nav], np.arange(n_rec), cols)] = stack[nav]
        m_rec = None
        if self.markov.size:
            if self.transitions.moving:  # Φ_s and Q_k differ at every step (engine/transitions.py)
                diag = self._markov_moving(stretch)
            else:
                phi_s, qks = self._markov_noise(stretch.dt, stretch.substeps)
                diag, self.m = markov_stack_diagonals(phi_s, qks, self.m, stretch.count)
            m_rec = diag[rec]
        if n_rec:
            self.rows.append(self._variances(psi_rec, m_rec))
        if self.progress is not None:
            self.progress(stretch.t_end)

    def event(self, segment, t_x, t_r):
        """Attitude change: ``Ψ ← T_x Ψ + T_r``, ``M_j ← T_s M_j T_sᵀ``.

        Parameters
        ----------
        segment : Segment
            The segment that ends.
        t_x : ndarray, shape (n, n)
            Map of the states.
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.
        """
        idx = self.run.idx
        self.psi = t_x @ self.psi + t_r
        t_s = t_x[np.ix_(idx, idx)]
        m = t_s @ self.m @ t_s.T
        self.m = 0.5 * (m + np.swapaxes(m, 1, 2))

    def record(self, t):
        """Record the contributions after an event at an output time.

        Parameters
        ----------
        t : float [s]
            The event time.
        """
        self.rows.append(self._variances(self.psi[:, None, :], self._current_m_diag()))


# --- aided runs ---------------------------------------------------------------------------
def measurement_sources(scenario):
    """One budget source per entry of ``scenario.measurements``: that measurement's noise.

    Parameters
    ----------
    scenario : Scenario
        An aided scenario.

    Returns
    -------
    tuple of Source
        ``measurements[i].TYPE``, group :data:`MEASUREMENT_GROUP`, σ the largest of its axes [SI].
    """
    return tuple(src.Source(f"measurements[{i}].{m.type}", MEASUREMENT_GROUP, float(np.max(m.sigma)),
                            m.kind.si_unit, False, float("nan"), i)
                 for i, m in enumerate(scenario.measurements))


def _aided_budget(scenario, model, check, progress):
    """The budget of an aided run: the full run's gains, then every source on its own."""
    from .propagate import propagate

    full_run = propagate(scenario, model=model)
    start = _time.perf_counter()
    run = Run(scenario, model, None, None, estimate=budget_estimate)
    one = AidedBudgetConsumer(run, full_run.updates, progress)
    n_steps = walk(run, one, np.asarray(sorted({u.time for u in full_run.updates}), float))
    wall = _time.perf_counter() - start
    diagnostics = {"n_steps": n_steps, "method": "aided budget", "n_updates": len(full_run.updates)}
    full = None
    if check:
        full = full_run.variance[:, :N_NAV]
        diagnostics["full_run_wall_time_s"] = full_run.wall_time
    budget = Budget(scenario, run.model.name, display_states(run.model, scenario)[:N_NAV], run.grid,
                    src.all_sources(scenario) + measurement_sources(scenario), np.concatenate(one.rows), full, wall,
                    diagnostics)
    if check:
        budget.diagnostics["closure"] = budget.closure()
    return budget


class AidedBudgetConsumer(BudgetConsumer):
    """The walk's consumer of an aided budget: Ψ, a dense M per Markov source and per measurement noise.

    The gains are the full run's (:attr:`~micron_cov.analysis.propagate.Result.updates`), applied
    at their times after the propagation to them.

    Parameters
    ----------
    run : Run
        The run (the scenario's diagonal P_raw).
    updates : sequence of UpdateRecord
        The full run's updates, in time order.
    progress : callable or None
        Called with the time reached [s] at every stop.
    """

    def __init__(self, run, updates, progress=None):
        super().__init__(run, progress)
        self.coarse = bool(run.model.time_invariant)
        n, idx = len(run.model.states), run.idx
        self.n_meas = len(run.scenario.measurements)
        dense = np.zeros((self.markov.size + self.n_meas, n, n))
        dense[:self.markov.size][:, idx[:, None], idx[None, :]] = self.m
        self.dense = dense
        self.updates, self.next_update = tuple(updates), 0
        self.rows = [self._dense_variances(self.psi[:N_NAV, None, :], np.diagonal(dense, axis1=1, axis2=2)[None])]

    def _dense_variances(self, psi_nav, dense_diag):
        """Contributions (L, 35 + measurements, 9) from Ψ's nav rows (9, L, 29) and the dense diagonals (L, B, n)."""
        L = psi_nav.shape[1]
        out = np.zeros((L, self.n_const + src.N_MARKOV + self.n_meas, N_NAV))
        out[:, :self.n_const, :] = np.transpose(psi_nav ** 2 * self.sig2, (1, 2, 0))
        nm = self.markov.size
        if nm:
            out[:, self.n_const + self.markov, :] = dense_diag[:, :nm, :N_NAV]
        out[:, self.n_const + src.N_MARKOV:, :] = dense_diag[:, nm:, :N_NAV]
        return out

    def _step_noise(self, stretch):
        """Φ and each Markov source's Q_k (dense, n × n) of every (coarse) step of the stretch, in order."""
        idx, n = self.run.idx, len(self.run.model.states)
        nm = self.markov.size

        def dense(q_s):
            q = np.zeros((nm, n, n))
            q[:, idx[:, None], idx[None, :]] = q_s
            return q

        if self.coarse:
            phi = self.transitions.coarse(stretch.dt, stretch.substeps).phi
            q = dense(self._markov_noise(stretch.dt, stretch.substeps)[1]) if nm else None
            for _ in range(stretch.count):
                yield phi, q
            return
        phis = self.transitions.each_step(stretch)
        if not nm:
            for phi in phis:
                yield phi, None
            return
        if self.transitions.moving:
            for phi, q_s in zip(phis, self.transitions.each_source_noise(stretch, self._source_densities())):
                yield phi, dense(q_s)
            return
        q = dense(self._markov_noise(stretch.dt, 1)[1])
        for phi in phis:
            yield phi, q

    def advance(self, stretch):
        """Push Ψ and every dense M through a stretch, applying the full run's gains at their times.

        Parameters
        ----------
        stretch : Stretch
            The steps (fine for a time-varying model).
        """
        rec, L = stretch.record, (stretch.substeps if not self.coarse else 1)
        psi, dense, nm = self.psi, self.dense, self.markov.size
        psi_rows, dense_rows = [], []
        for j, (phi, q) in enumerate(self._step_noise(stretch)):
            psi = phi @ psi
            dense = np.matmul(np.matmul(phi, dense), phi.T)
            if q is not None:
                dense[:nm] += q
            if (j + 1) % L:
                continue
            k = (j + 1) // L - 1
            psi, dense = self._apply_gains(float(stretch.ends[k]), psi, dense)
            if rec[k]:
                psi_rows.append(psi[:N_NAV])
                dense_rows.append(np.diagonal(dense, axis1=1, axis2=2).copy())
        self.psi, self.dense = psi, 0.5 * (dense + np.swapaxes(dense, 1, 2))
        if psi_rows:
            self.rows.append(self._dense_variances(np.stack(psi_rows, axis=1), np.array(dense_rows)))
        if self.progress is not None:
            self.progress(stretch.t_end)

    def _apply_gains(self, t, psi, dense):
        """Every update of the full run at t: Ψ ← A Ψ, M ← A M Aᵀ, and K R Kᵀ into its measurement's noise."""
        from ..models.measurements import measurement_noise

        tol = self.run.tol
        while self.next_update < len(self.updates) and self.updates[self.next_update].time <= t + tol:
            u = self.updates[self.next_update]
            self.next_update += 1
            a = -(u.gain @ u.H)
            a.flat[::a.shape[0] + 1] += 1.0
            psi = a @ psi
            dense = np.matmul(np.matmul(a, dense), a.T)
            k = u.gain
            dense[self.markov.size + u.index] += k @ measurement_noise(self.run.scenario.measurements[u.index]) @ k.T
        return psi, dense

    def event(self, segment, t_x, t_r):
        """Attitude change: ``Ψ ← T_x Ψ + T_r``, every dense ``M ← T_x M T_xᵀ``.

        Parameters
        ----------
        segment : Segment
            The segment that ends.
        t_x : ndarray, shape (n, n)
            Map of the states.
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.
        """
        self.psi = t_x @ self.psi + t_r
        m = np.matmul(np.matmul(t_x, self.dense), t_x.T)
        self.dense = 0.5 * (m + np.swapaxes(m, 1, 2))

    def record(self, t):
        """Record the contributions after an event at an output time.

        Parameters
        ----------
        t : float [s]
            The event time.
        """
        self.rows.append(self._dense_variances(self.psi[:N_NAV, None, :],
                                               np.diagonal(self.dense, axis1=1, axis2=2)[None]))
