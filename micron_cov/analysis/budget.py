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
full run's P.

A run that starts from its alignment (``errors.initial: from_alignment``,
:mod:`micron_cov.analysis.alignment`) starts from ``P_z = L Lᵀ``: Ψ = L_x with unit weights and
every M_j = 0, its constant columns summed into one row :data:`RESIDUAL`.

Both features compose in one consumer, :class:`BudgetConsumer`: how it starts is a
:class:`BudgetStart` (the sources, or the hand-off), how its parts are pushed is
:class:`SubspaceParts` (no updates) or :class:`GainedParts` (the full run's gains).
:func:`error_budget` returns a :class:`Budget`; ``budget.total`` equals the
diagonal of :func:`~micron_cov.analysis.propagate.propagate` to round-off, and each
source's row equals ``propagate(scenario, only=[name])``.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from .. import sources as src
from ..dataframes import TIME_INDEX, label, pandas_module, time_index, unit_factors, xarray_module
from ..discretisation import discrete_noise, psd_factor
from ..engine.factored import doubling_psi, markov_noise, power_and_noise
from ..engine.runner import Consumer, Run, display_states, walk
from ..models.measurements import measurement_noise
from ..resources import budget_estimate
from ..scenario.spec import require_scenario
from ..states import N_NAV
from ..units import display_factor
from .alignment import run_start
from .propagate import propagate

__all__ = [
    "Budget",
    "error_budget",
    "GROUPS",
    "BudgetConsumer",
    "BudgetStart",
    "budget_start",
    "BudgetRows",
    "SourceNoise",
    "SubspaceParts",
    "GainedParts",
    "markov_stack_diagonals",
    "MEASUREMENT_GROUP",
    "RESIDUAL",
    "measurement_sources",
]

#: Budget groups in the order of :data:`micron_cov.sources.BLOCKS`.
GROUPS = tuple(dict.fromkeys(b.group for b in src.BLOCKS))
#: The group of the IMU-noise sources (angle, velocity and rate random walk, bias instability).
IMU_NOISE_GROUP = "imu_noise"
#: Group of the measurement-noise sources of an aided run (after :data:`GROUPS`).
MEASUREMENT_GROUP = "measurement"
#: Name of the budget row of a run from its alignment that holds the alignment's residual (the initial
#: errors and every constant source, correlated by the alignment's updates).
RESIDUAL = "alignment_residual"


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

    def to_dataframe(self, at="end", display=True, grouped=False):
        """RMS contributions as a pandas DataFrame: one row per source (or group), one column per state.

        Parameters
        ----------
        at : {"end", "peak", "history"}
            The terminal contributions (``budget.csv``), the peak ones (``budget_peak.csv``), or
            every output time.
        display : bool
            Columns ``STATE [UNIT]`` in display units (True) or SI with bare names.
        grouped : bool
            Rows per group (``budget_groups.csv``) instead of per source.

        Returns
        -------
        pandas.DataFrame
            ``at="end"`` or ``"peak"``: indexed by ``source`` (or ``group``), the nine navigation
            states as columns, with a ``group`` column first for sources. ``at="history"``: the
            same columns over a MultiIndex ``(t [s], source)`` (or ``(t [s], group)``), every
            source at every output time: ``frame.xs("mesg1.bias_drift.x", level="source")`` is
            one source's history. RMS values: the variances (their squares) add up to the run's.
        """
        pd = pandas_module("Budget.to_dataframe()")
        cols = [label(s.name, s.unit, display) for s in self.states]
        f = unit_factors([s.unit for s in self.states], display)
        rows = list(self.groups()) if grouped else list(self.names)
        key = "group" if grouped else "source"
        if at == "history":
            var = self.group_variance() if grouped else self.variance
            data = np.sqrt(np.maximum(var, 0.0)) / f
            index = pd.MultiIndex.from_product([time_index(pd, self.times), pd.Index(rows, name=key)])
            return pd.DataFrame(data.reshape(-1, f.size), index=index, columns=cols)
        frame = pd.DataFrame(self.rms(at, grouped) / f, index=pd.Index(rows, name=key), columns=cols)
        if not grouped:
            frame.insert(0, "group", [s.group for s in self.sources])
        return frame

    def to_xarray(self, display=True, grouped=False):
        """The RMS histories as an xarray DataArray of dimensions time × source × state.

        Parameters
        ----------
        display : bool
            Values in each state's display unit (True) or SI.
        grouped : bool
            A ``group`` dimension instead of ``source``.

        Returns
        -------
        xarray.DataArray
            Named ``rms``; dimensions ``t [s]``, ``source`` (or ``group``), ``state``; coordinate
            ``unit`` along ``state`` (the display units, or ``"SI"``), ``group`` along ``source``.
        """
        xr = xarray_module("Budget.to_xarray()")
        f = unit_factors([s.unit for s in self.states], display)
        var = self.group_variance() if grouped else self.variance
        key = "group" if grouped else "source"
        coords = {
            TIME_INDEX: np.asarray(self.times, float),
            key: list(self.groups()) if grouped else list(self.names),
            "state": list(self.state_names),
            "unit": ("state", [s.unit if display else "SI" for s in self.states]),
        }
        if not grouped:
            coords["group"] = ("source", [s.group for s in self.sources])
        return xr.DataArray(
            np.sqrt(np.maximum(var, 0.0)) / f,
            dims=(TIME_INDEX, key, "state"),
            coords=coords,
            name="rms",
            attrs={"model": self.model, "scenario": self.scenario.name},
        )


def error_budget(scenario, model=None, check=False, progress=None):
    """Contribution of every raw error source to the navigation errors, in one pass.

    With ``measurements`` every part goes through the full run's gains. With
    ``errors.initial: from_alignment`` the initial errors and the constant sources are
    correlated (a residual tilt *is* the accelerometer bias, seen through the updates), so they
    no longer split by source. What does split, exactly: one row :data:`RESIDUAL` (group
    ``initial``), the alignment's final ``P_z`` propagated (the initial errors and every constant
    source together), and one row per Markov source, the noise that drives it after the
    hand-off; the 29 constant sources have no rows. Either way the rows sum to the run's
    covariance (``check`` measures the closure).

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
        Per-source variance histories of the nine navigation states: the 29 constants and the
        6 Markov sources (from an alignment: the row :data:`RESIDUAL` and the Markov sources),
        then, for an aided run, one row per measurement's noise (``measurements[i].TYPE``).

    Raises
    ------
    ArgumentTypeError
        If ``scenario`` is not a Scenario.
    CovarianceError
        From the check run, if its covariance stops being valid.
    ResourceError
        If the budget would not fit in memory (:func:`~micron_cov.resources.budget_estimate`),
        before anything is propagated.
    """
    require_scenario(scenario, "scenario")
    aided, handoff = bool(scenario.measurements), bool(scenario.from_alignment)
    full_run = propagate(scenario, model=model) if aided else None  # its gains: every part goes through them
    start = _time.perf_counter()
    run = Run(scenario, model, None, None, estimate=budget_estimate, joint0=run_start(scenario, model))
    one = BudgetConsumer(run, progress, full_run.updates if aided else None)
    stops = np.asarray(sorted({u.time for u in full_run.updates}), float) if aided else ()
    n_steps = walk(run, one, stops)
    wall = _time.perf_counter() - start
    rows = np.concatenate(one.rows)
    if handoff:  # the initial errors and every constant source, together: one row
        rows = np.concatenate([rows[:, : one.n_const].sum(axis=1, keepdims=True), rows[:, one.n_const :]], axis=1)
        residual = src.Source(RESIDUAL, "initial", 1.0, "-", False, float("nan"), 0)  # unit weight: P_z = L Lᵀ
        sources = (residual,) + src.markov_sources(scenario)
    else:
        sources = src.all_sources(scenario)
    if aided:
        sources += measurement_sources(scenario)
    method = ("aided budget" if aided else "factored budget") + (" from the alignment" if handoff else "")
    diagnostics = {"n_steps": n_steps, "method": method}
    if aided:
        diagnostics["n_updates"] = len(full_run.updates)
    full = None
    if check:
        if full_run is None:
            full_run = propagate(scenario, model=model)
        full = full_run.variance[:, :N_NAV]
        diagnostics["full_run_wall_time_s"] = full_run.wall_time
    budget = Budget(
        scenario,
        run.model.name,
        display_states(run.model, scenario)[:N_NAV],
        run.grid,
        sources,
        rows,
        full,
        wall,
        diagnostics,
    )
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
            sums[:, :, j] = sq[:, :, start : start + w].sum(axis=2)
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
        a = y0[:, k, c0 : c0 + w0]
        tail = np.ascontiguousarray(yq[:, :k, cq : cq + wq]).reshape(s, -1)
        m = a @ a.T + tail @ tail.T
        m_end[j] = 0.5 * (m + m.T)
        c0, cq = c0 + w0, cq + wq
    return diag, m_end


@dataclass(frozen=True)
class BudgetStart:
    """How a budget starts: the columns of Ψ and their weights, the raw map of an event, each M_j.

    Built by :func:`budget_start` from the run: from the scenario's sources, or from the joint
    covariance of ``[x; r]`` the run was handed (``run.joint0``, an alignment's final one).

    Parameters
    ----------
    psi : ndarray, shape (n, c)
        Ψ at the start: G (c = 29, one column per constant) or ``L_x`` (the hand-off's factor).
    weights : ndarray, shape (c,) [SI²]
        Variance of each column: ``σ_j²``, or 1 for a factor's column.
    markov : ndarray, shape (B, s, s) [SI²]
        Each live Markov source's covariance at the start on the noise subspace: its steady
        state ``σ_j² b_j b_jᵀ``, or 0 after a hand-off (its share is inside ``L_x``).
    factor : ndarray, shape (29, c) or None
        ``L_r`` of a hand-off: the raw constants are ``L_r ξ``, an event adds ``T_r L_r``.
    """

    psi: np.ndarray
    weights: np.ndarray
    markov: np.ndarray
    factor: np.ndarray | None = None

    def raw_map(self, t_r):
        """What an event adds to Ψ: ``T_r`` (or ``T_r L_r`` after a hand-off).

        Parameters
        ----------
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.

        Returns
        -------
        ndarray, shape (n, c)
            The event's term of Ψ.
        """
        return t_r if self.factor is None else t_r @ self.factor


def budget_start(run):
    """The :class:`BudgetStart` of a run: its sources, or the joint covariance it was handed.

    Parameters
    ----------
    run : Run
        The run (the scenario's diagonal P_raw, or ``run.joint0``).

    Returns
    -------
    BudgetStart
        Ψ₀, its weights, each M_j at the start and, after a hand-off, ``L_r``.
    """
    markov, s = np.flatnonzero(run.mvar > 0), run.idx.size
    if run.joint0 is not None:  # P_z = L Lᵀ: Ψ = L_x with unit weights, every M_j = 0
        state = run.initial()
        return BudgetStart(state.psi, np.ones(state.psi.shape[1]), np.zeros((markov.size, s, s)), state.factor)
    c = run.scenario.C_ML
    b = run.model.markov_map(c)[run.idx]
    m = np.array([run.mstart[j] * np.outer(b[:, j], b[:, j]) for j in markov]).reshape(-1, s, s)
    return BudgetStart(run.model.initial_map(c, 0.0), np.diag(run.p_raw).copy(), m)


class BudgetConsumer(Consumer):
    """The walk's consumer of a budget: Ψ for the constants, one covariance per Markov source and measurement.

    Composed of how it starts (a :class:`BudgetStart`: the sources, or an alignment's hand-off)
    and how its parts are pushed: without ``updates`` Ψ by doubling and each M_j on the noise
    subspace (:class:`SubspaceParts`); with the full run's updates Ψ and a dense M per Markov
    source and per measurement's noise, step by step through its gains (:class:`GainedParts`).
    Every combination is this one class.

    Parameters
    ----------
    run : Run
        The run.
    progress : callable or None
        Called with the time reached [s] at every stop.
    updates : sequence of UpdateRecord or None
        The full run's updates, in time order (an aided run), or None.
    start : BudgetStart, optional
        Default :func:`budget_start` of the run.
    """

    def __init__(self, run, progress=None, updates=None, start=None):
        self.run, self.progress = run, progress
        self.start = budget_start(run) if start is None else start
        self.markov = np.flatnonzero(run.mvar > 0)
        n_meas = 0 if updates is None else len(run.scenario.measurements)
        layout = BudgetRows(self.start.weights, self.markov, n_meas)
        self.n_const = layout.n_const
        self.parts = (
            SubspaceParts(run, self.start, self.markov, layout)
            if updates is None
            else GainedParts(run, self.start, self.markov, updates, layout)
        )
        self.coarse = self.parts.coarse
        self.rows = [self.parts.current()]

    def begin_segment(self, segment, transitions):
        """Keep the segment's transitions (:meth:`Consumer.begin_segment`); hand the parts its noise.

        Parameters
        ----------
        segment : Segment
            The segment.
        transitions : Transitions
            Its step matrices.
        """
        super().begin_segment(segment, transitions)
        self.parts.begin_segment(transitions, SourceNoise(self.run, transitions, segment.C_ML, self.markov))

    def advance(self, stretch):
        """Push the parts through a stretch; append the contributions at the recorded steps.

        Parameters
        ----------
        stretch : Stretch
            The steps.
        """
        rows = self.parts.advance(stretch)
        if rows is not None:
            self.rows.append(rows)
        if self.progress is not None:
            self.progress(stretch.t_end)

    def event(self, segment, t_x, t_r):
        """Attitude change: ``Ψ ← T_x Ψ + T_r`` (``T_r L_r`` after a hand-off), every ``M ← T M Tᵀ``.

        Parameters
        ----------
        segment : Segment
            The segment that ends.
        t_x : ndarray, shape (n, n)
            Map of the states.
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.
        """
        self.parts.event(t_x, self.start.raw_map(t_r))

    def record(self, t):
        """Record the contributions after an event at an output time.

        Parameters
        ----------
        t : float [s]
            The event time.
        """
        self.rows.append(self.parts.current())


class BudgetRows:
    """The rows of a budget: each source's contribution to the nine navigation variances.

    Parameters
    ----------
    weights : ndarray, shape (c,) [SI²]
        Variance of each column of Ψ (:class:`BudgetStart`).
    markov : ndarray of int
        The live Markov sources (their rows among the six).
    n_meas : int
        Measurements with a noise row (0 without updates).
    """

    def __init__(self, weights, markov, n_meas):
        self.weights, self.markov, self.n_meas = weights, markov, n_meas
        self.n_const = weights.size

    def __call__(self, psi_nav, markov_nav, meas_nav=None):
        """Contributions (L, c + 6 + measurements, 9) of the parts at L times.

        Parameters
        ----------
        psi_nav : ndarray, shape (9, L, c)
            Ψ's navigation rows.
        markov_nav : ndarray, shape (L, B, 9) [SI²]
            Each live Markov source's navigation variances.
        meas_nav : ndarray, shape (L, V, 9) or None [SI²]
            Each measurement noise's navigation variances.

        Returns
        -------
        ndarray, shape (L, c + 6 + V, 9) [SI²]
            The rows.
        """
        L = psi_nav.shape[1]
        out = np.zeros((L, self.n_const + src.N_MARKOV + self.n_meas, N_NAV))
        out[:, : self.n_const, :] = np.transpose(psi_nav**2 * self.weights, (1, 2, 0))
        if self.markov.size:
            out[:, self.n_const + self.markov, :] = markov_nav
        if self.n_meas:
            out[:, self.n_const + src.N_MARKOV :, :] = meas_nav
        return out


class SourceNoise:
    """Each Markov source's noise alone on the noise subspace, for one segment (built once per segment).

    Parameters
    ----------
    run : Run
        The run.
    transitions : Transitions
        The segment's step matrices.
    c_ml : ndarray, shape (3, 3)
        The segment's attitude.
    markov : ndarray of int
        The live Markov sources.
    """

    def __init__(self, run, transitions, c_ml, markov):
        self.run, self.transitions, self.markov = run, transitions, markov
        self.b = run.model.markov_map(c_ml)
        self.shape = (markov.size, run.idx.size, run.idx.size)
        self._cache = {}

    def densities(self):
        """Spectral density of each Markov source alone on the noise subspace, shape (B, s, s) [SI²/s]."""
        run, s = self.run, self.run.idx
        qcs = [markov_noise(self.b[s][:, [j]], run.mvar[[j]], run.beta[[j]]) for j in self.markov]
        return np.array(qcs).reshape(self.shape)

    def over(self, dt, substeps):
        """Φ_s and one Q_k per Markov source on the subspace over ``substeps`` steps of ``dt``.

        Parameters
        ----------
        dt : float [s]
            Step.
        substeps : int
            Steps joined.

        Returns
        -------
        phi_s : ndarray, shape (s, s)
            ``Φ_s^substeps``.
        q : ndarray, shape (B, s, s) [SI²]
            Each source's noise over them.
        """
        key = (dt, substeps)
        if key not in self._cache:
            run, s = self.run, self.run.idx
            f_s = self.transitions.f[np.ix_(s, s)]
            qks, phi_s = [], None
            for j in self.markov:
                qc_j = markov_noise(self.b[s][:, [j]], run.mvar[[j]], run.beta[[j]])
                phi_s, qk = discrete_noise(f_s, qc_j, dt)
                qks.append(qk)
            if phi_s is None:
                phi_s = self.transitions.step(dt).phi_s
            qks = np.array(qks).reshape(self.shape)
            self._cache[key] = power_and_noise(phi_s, qks, substeps)
        return self._cache[key]


class SubspaceParts:
    """A budget's parts without updates: Ψ pushed by doubling, each M_j on the noise subspace.

    ``advance`` and ``current`` return the budget's rows (:class:`BudgetRows`), formed while the
    stretch's arrays are alive: formed after they were freed, the allocator's fresh pages cost the
    laboratory budget a quarter more time in page faults.

    Parameters
    ----------
    run : Run
        The run.
    start : BudgetStart
        Ψ₀ and each M_j at the start.
    markov : ndarray of int
        The live Markov sources.
    rows : BudgetRows
        The rows' layout.
    """

    coarse = True

    def __init__(self, run, start, markov, rows):
        self.run, self.markov, self.rows = run, markov, rows
        self.live = start.weights > 0
        self.psi, self.m = start.psi, start.markov
        self.nav_s = np.flatnonzero(run.idx < N_NAV)  # positions in the subspace that are nav states
        self.nav_rows = run.idx[self.nav_s]
        self.transitions = self.noise = None

    def begin_segment(self, transitions, noise):
        """A segment starts.

        Parameters
        ----------
        transitions : Transitions
            Its step matrices.
        noise : SourceNoise
            Its sources' noise.
        """
        self.transitions, self.noise = transitions, noise

    def _markov_nav(self, m_diag):
        """The nav columns (L, B, 9) of the M diagonals (L, B, s)."""
        out = np.zeros((m_diag.shape[0], self.markov.size, N_NAV))
        out[:, :, self.nav_rows] = m_diag[:, :, self.nav_s]
        return out

    def current(self):
        """The rows now (one time).

        Returns
        -------
        ndarray, shape (1, c + 6, 9) [SI²]
            The contributions.
        """
        return self.rows(self.psi[:N_NAV, None, :], self._markov_nav(np.diagonal(self.m, axis1=1, axis2=2)[None]))

    def _markov_moving(self, stretch):
        """Diagonals (count, B, s) of every M_j after each coarse step, one Φ_s and Q_k^j per fine step."""
        L = stretch.substeps
        diag = np.empty((stretch.count, self.markov.size, self.run.idx.size))
        noise = zip(
            self.transitions.each_noise(stretch), self.transitions.each_source_noise(stretch, self.noise.densities())
        )
        m = self.m
        for j, ((phi, _), q) in enumerate(noise):
            m = phi @ m @ phi.T + q
            if (j + 1) % L == 0:
                diag[(j + 1) // L - 1] = np.diagonal(m, axis1=1, axis2=2)
        self.m = 0.5 * (m + np.swapaxes(m, 1, 2))
        return diag

    def advance(self, stretch):
        """Push Ψ and the M stack through a stretch.

        Parameters
        ----------
        stretch : Stretch
            The steps.

        Returns
        -------
        ndarray, shape (L, c + 6, 9) or None [SI²]
            The rows at the L recorded steps, or None if none is recorded.
        """
        rec = stretch.record
        n_rec = int(np.count_nonzero(rec))
        groups, self.psi = self.transitions.push(stretch, self.psi, self.live)
        psi_rec = np.zeros((N_NAV, n_rec, self.psi.shape[1]))
        if n_rec:
            for rows, cols, stack in groups:
                nav = rows < N_NAV
                if np.count_nonzero(nav) == N_NAV and np.array_equal(rows[:N_NAV], np.arange(N_NAV)):
                    psi_rec[:, :, cols] = stack[:N_NAV]
                elif np.any(nav):
                    psi_rec[np.ix_(rows[nav], np.arange(n_rec), cols)] = stack[nav]
        m_rec = np.zeros((n_rec, 0, self.run.idx.size))
        if self.markov.size:
            if self.transitions.moving:  # Φ_s and Q_k differ at every step (engine/transitions.py)
                diag = self._markov_moving(stretch)
            else:
                phi_s, qks = self.noise.over(stretch.dt, stretch.substeps)
                diag, self.m = markov_stack_diagonals(phi_s, qks, self.m, stretch.count)
            m_rec = diag[rec]
        return self.rows(psi_rec, self._markov_nav(m_rec)) if n_rec else None

    def event(self, t_x, raw):
        """Attitude change: ``Ψ ← T_x Ψ + raw``, ``M_j ← T_s M_j T_sᵀ``.

        Parameters
        ----------
        t_x : ndarray, shape (n, n)
            Map of the states.
        raw : ndarray, shape (n, c)
            The raw constants' term (:meth:`BudgetStart.raw_map`).
        """
        idx = self.run.idx
        self.psi = t_x @ self.psi + raw
        t_s = t_x[np.ix_(idx, idx)]
        m = t_s @ self.m @ t_s.T
        self.m = 0.5 * (m + np.swapaxes(m, 1, 2))


class GainedParts:
    """A budget's parts through the full run's gains: Ψ, a dense M per Markov source and per measurement noise.

    The gains are the full run's (:attr:`~micron_cov.analysis.propagate.Result.updates`), applied
    at their times after the propagation to them: ``Ψ ← A Ψ``, ``M ← A M Aᵀ``, and ``K R Kᵀ``
    into its measurement's M, with ``A = I − K H``. ``advance`` and ``current`` return the
    budget's rows (:class:`BudgetRows`).

    Parameters
    ----------
    run : Run
        The run (a scenario with measurements).
    start : BudgetStart
        Ψ₀ and each M_j at the start.
    markov : ndarray of int
        The live Markov sources.
    updates : sequence of UpdateRecord
        The full run's updates, in time order.
    rows : BudgetRows
        The rows' layout.
    """

    def __init__(self, run, start, markov, updates, rows):
        self.run, self.markov, self.rows = run, markov, rows
        self.coarse = bool(run.model.time_invariant)
        n, idx = len(run.model.states), run.idx
        self.noises = [measurement_noise(m) for m in run.scenario.measurements]
        dense = np.zeros((markov.size + len(self.noises), n, n))
        dense[: markov.size][:, idx[:, None], idx[None, :]] = start.markov
        self.psi, self.dense = start.psi, dense
        self.updates, self.next_update = tuple(updates), 0
        self.transitions = self.noise = None

    def begin_segment(self, transitions, noise):
        """A segment starts.

        Parameters
        ----------
        transitions : Transitions
            Its step matrices.
        noise : SourceNoise
            Its sources' noise.
        """
        self.transitions, self.noise = transitions, noise

    def _rows(self, psi_nav, dense_diag):
        """The rows from Ψ's nav rows and the dense diagonals (L, B + V, n)."""
        nm = self.markov.size
        return self.rows(psi_nav, dense_diag[:, :nm, :N_NAV], dense_diag[:, nm:, :N_NAV])

    def current(self):
        """The rows now (one time).

        Returns
        -------
        ndarray, shape (1, c + 6 + V, 9) [SI²]
            The contributions.
        """
        return self._rows(self.psi[:N_NAV, None, :], np.diagonal(self.dense, axis1=1, axis2=2)[None])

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
            q = dense(self.noise.over(stretch.dt, stretch.substeps)[1]) if nm else None
            for _ in range(stretch.count):
                yield phi, q
            return
        phis = self.transitions.each_step(stretch)
        if not nm:
            for phi in phis:
                yield phi, None
            return
        if self.transitions.moving:
            for phi, q_s in zip(phis, self.transitions.each_source_noise(stretch, self.noise.densities())):
                yield phi, dense(q_s)
            return
        q = dense(self.noise.over(stretch.dt, 1)[1])
        for phi in phis:
            yield phi, q

    def advance(self, stretch):
        """Push Ψ and every dense M through a stretch, applying the full run's gains at their times.

        Parameters
        ----------
        stretch : Stretch
            The steps (fine for a time-varying model).

        Returns
        -------
        ndarray, shape (L, c + 6 + V, 9) or None [SI²]
            The rows at the L recorded steps, or None if none is recorded.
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
        return self._rows(np.stack(psi_rows, axis=1), np.array(dense_rows)) if psi_rows else None

    def _apply_gains(self, t, psi, dense):
        """Every update of the full run at t: Ψ ← A Ψ, M ← A M Aᵀ, and K R Kᵀ into its measurement's noise."""
        tol = self.run.tol
        while self.next_update < len(self.updates) and self.updates[self.next_update].time <= t + tol:
            u = self.updates[self.next_update]
            self.next_update += 1
            a = -(u.gain @ u.H)
            a.flat[:: a.shape[0] + 1] += 1.0
            psi = a @ psi
            dense = np.matmul(np.matmul(a, dense), a.T)
            k = u.gain
            dense[self.markov.size + u.index] += k @ self.noises[u.index] @ k.T
        return psi, dense

    def event(self, t_x, raw):
        """Attitude change: ``Ψ ← T_x Ψ + raw``, every dense ``M ← T_x M T_xᵀ``.

        Parameters
        ----------
        t_x : ndarray, shape (n, n)
            Map of the states.
        raw : ndarray, shape (n, c)
            The raw constants' term (:meth:`BudgetStart.raw_map`).
        """
        self.psi = t_x @ self.psi + raw
        m = np.matmul(np.matmul(t_x, self.dense), t_x.T)
        self.dense = 0.5 * (m + np.swapaxes(m, 1, 2))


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
    return tuple(
        src.Source(
            f"measurements[{i}].{m.type}",
            MEASUREMENT_GROUP,
            float(np.max(m.sigma)),
            m.kind.si_unit,
            False,
            float("nan"),
            i,
        )
        for i, m in enumerate(scenario.measurements)
    )
