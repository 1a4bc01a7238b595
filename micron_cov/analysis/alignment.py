"""Stationary alignment as a covariance analysis, its closed-form limits, and the hand-off to a run.

The navigator stands at the scenario's site and attitude for ``alignment.duration``
while zero-velocity updates (and optionally a heading reference) are applied at
their times: levelling and gyrocompassing (docs/alignment.md). The covariance is
carried on the augmented state ``z = [x; r]`` (the model's n states and the 29
raw constants), stepped by the engine's transitions between updates
(``P_z ← Φ_z P_z Φ_zᵀ + Q_k``, :func:`micron_cov.engine.runner.walk`) and updated
in Joseph form (:func:`micron_cov.engine.updates.joseph_update`) with
``H_z = [H 0]``. Carrying ``r`` keeps what the updates learn about the constant
sources (their correlation with ψ) for the run that follows.

The hand-off (``errors.initial: from_alignment``): the run starts from the final
``P_z``. In the factored form ``P = Ψ P_raw Ψᵀ + M`` of the engine it is carried
as ``P_z = L Lᵀ``: ``Ψ₀ = L_x`` (the state rows of L), the raw constants ``r = L_r ξ``
(so that an attitude change ``x ← T_x x + T_r r`` remaps with ``T_r L_r``), and
``M₀ = 0``: the Markov states' covariance at the hand-off, and its correlation with
ψ, are inside ``L_x``; M holds only the noise that drives them after it. The budget of such a
run (:func:`handoff_budget`) is that residual as one row plus each Markov source's noise after
the hand-off: the constant sources no longer split from the initial errors. An aided run from its
alignment (``measurements`` beside ``from_alignment``) adds one row per measurement's noise, every
row pushed through the full run's gains (:class:`HandoffAidedBudgetConsumer`).

Closed forms (:func:`closed_form_limits`): with the navigator at rest and the
velocity error held at zero, ψ, the accelerometer biases ∇ and the gyro drift ε
settle on the combination the updates cannot see::

    tilt:     g ψ_N = ∇_E,  g ψ_E = −∇_N         → σ_ψN = σ_∇E / g,  σ_ψE = σ_∇N / g
    azimuth:  ε_E = Ω sin φ ψ_N + Ω cos φ ψ_D     → σ_ψD = σ(ε_E − Ω sin φ ∇_E / g) / (Ω cos φ)

(signs as the model's F has them), each combined harmonically with the σ the
alignment starts from (``σ⁻² = σ_start⁻² + σ_limit⁻²``: the start is information too).
ε and ∇ are the model's constant sources mapped by F at the start, so the limit holds
for the constant sources; Markov sources are left out of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..engine.checks import CovarianceChecks
from ..engine.factored import FactoredCovariance, markov_start, raw_factor
from ..engine.runner import Consumer, Run, display_states, walk
from ..engine.updates import joseph_update
from ..errors import CovarianceError, ScenarioError
from ..models.measurements import measurement_noise, observation_matrix
from .propagate import StateHistories
from ..states import N_NAV
from .budget import AidedBudgetConsumer, Budget, BudgetConsumer, measurement_sources

__all__ = ["AlignmentResult", "AlignmentConsumer", "align", "alignment_scenario", "closed_form_limits",
           "handoff_covariance", "handoff_state", "handoff_budget", "HandoffBudgetConsumer", "LIMIT_STATES",
           "RESIDUAL", "HandoffAidedBudgetConsumer"]

#: The states whose closed-form limits :func:`closed_form_limits` gives: the two tilts and the azimuth.
LIMIT_STATES = ("psi_N", "psi_E", "psi_D")


@dataclass
class AlignmentResult(StateHistories):
    """σ histories and the final covariance of a stationary alignment.

    Parameters
    ----------
    scenario : Scenario
        The alignment as a scenario of its own (:func:`alignment_scenario`).
    model : str
        Model name.
    states : tuple of StateInfo
        The model's states, display units as the scenario asks.
    times : ndarray, shape (N,) [s]
        Output times from the start of the alignment (after the update at each).
    variance : ndarray, shape (N, n) [SI²]
        Diagonal of P at each output time.
    joint : ndarray, shape (n + 29, n + 29) [SI²]
        Final covariance of ``z = [x; r]``: the hand-off.
    limits : dict of str to float [rad]
        Closed-form limits of ``psi_N``, ``psi_E``, ``psi_D`` (:func:`closed_form_limits`).
    diagnostics : dict
        PSD and symmetry checks, steps and updates.
    """

    scenario: object
    model: str
    states: tuple
    times: np.ndarray
    variance: np.ndarray
    joint: np.ndarray
    limits: dict = field(default_factory=dict)
    diagnostics: dict = field(default_factory=dict)

    def rms_display(self):
        """σ histories in each state's display unit, shape (N, n)."""
        from ..units import display_factor

        return self.rms / np.array([display_factor(s.unit) for s in self.states])

    @property
    def covariance(self):
        """Final P of the model's states (n × n) [SI²]."""
        n = len(self.states)
        return self.joint[:n, :n]


def alignment_scenario(scenario):
    """The alignment of a scenario as a scenario of its own.

    Same site, attitude, instruments and model; the duration, step and output step of
    the ``alignment`` block, its starting σ in place of ``errors.initial``, its
    zero-velocity (and heading) updates as the measurements, no attitude events.

    Parameters
    ----------
    scenario : Scenario
        A scenario with an ``alignment`` block.

    Returns
    -------
    Scenario
        The alignment run (``alignment`` None, ``from_alignment`` False).

    Raises
    ------
    ScenarioError
        Naming ``alignment`` when the scenario has none.
    """
    block = scenario.alignment
    if block is None:
        raise ScenarioError("alignment", "missing: the scenario has no alignment block (docs/alignment.md)")
    errors = dict(scenario.errors, **block.initial)
    output_step = None if block.output_step == block.step else block.output_step
    return replace(scenario, name=f"{scenario.name} alignment", duration=block.duration, step=block.step,
                   output_step=output_step, errors=errors, events=(), measurements=block.measurements,
                   alignment=None, from_alignment=False)


class AlignmentConsumer(Consumer):
    """The walk's consumer for ``P_z ← Φ_z P_z Φ_zᵀ + Q_k`` with Joseph updates at the measurement times.

    Parameters
    ----------
    run : Run
        The alignment run (its scenario's ``measurements`` are the updates).
    """

    coarse = False

    def __init__(self, run):
        self.run = run
        scenario, model = run.scenario, run.model
        c = scenario.C_ML
        g = model.initial_map(c, 0.0)
        self.n, nc = g.shape
        n, b = self.n, model.markov_map(c)
        root = np.vstack([g, np.eye(nc)]) @ raw_factor(run.p_raw)  # [x; r] = [G; I] r, as a sum of squares
        big = root @ root.T
        big[:n, :n] += markov_start(b, run.mstart)
        self.big = 0.5 * (big + big.T)
        self.rows = [np.diag(big)[:n].copy()]
        self.checks = CovarianceChecks()
        self.checks.check(big[:n, :n], 0.0, 0.0)
        self.updates = self._updates(scenario, model)
        self.n_updates = 0

    def _updates(self, scenario, model):
        """``{k: (H_z, R)}``: the stacked update after step k (the step times are ``k × step``)."""
        names = [s.name for s in model.states]
        radius = scenario.constants.earth_radius
        by_step = {}
        for spec in scenario.measurements:
            h = observation_matrix(spec, names, scenario.latitude, radius)
            r = measurement_noise(spec)
            for t in spec.times:
                by_step.setdefault(int(round(t / scenario.step)), []).append((h, r))
        n_raw = len(self.run.p_raw)
        out = {}
        for k, parts in by_step.items():
            h = np.vstack([p[0] for p in parts])
            out[k] = (np.hstack([h, np.zeros((h.shape[0], n_raw))]),
                      np.diag(np.concatenate([np.diag(p[1]) for p in parts])))
        return out

    def advance(self, stretch):
        """Step P_z through every step of the stretch, update at the measurement times, record.

        Parameters
        ----------
        stretch : Stretch
            Fine steps.
        """
        n, step = self.n, self.run.scenario.step
        qk = self.transitions.step(stretch.dt).q
        phi_z = np.eye(self.big.shape[0])
        for j, phi in enumerate(self.transitions.each_step(stretch)):
            phi_z[:n, :n] = phi
            big = phi_z @ self.big @ phi_z.T
            big[:n, :n] += qk
            big = 0.5 * (big + big.T)
            update = self.updates.get(int(round(float(stretch.ends[j]) / step)))
            if update is not None:
                big = self._update(big, update, float(stretch.ends[j]))
            self.big = big
            if stretch.record[j]:
                self.rows.append(np.diag(big)[:n].copy())
                self.checks.check(big[:n, :n], 0.0, float(stretch.ends[j]))

    def _update(self, big, update, t):
        """Joseph update of P_z; a round-off-singular innovation covariance as a CovarianceError."""
        try:
            big = joseph_update(big, *update).P
        except np.linalg.LinAlgError:
            raise CovarianceError(t, "innovation covariance H P Hᵀ + R not positive definite: the update "
                                     "σ is below what round-off resolves; give a larger σ") from None
        self.n_updates += 1
        return big

    def event(self, segment, t_x, t_r):
        """An alignment has no attitude events.

        Parameters
        ----------
        segment : Segment
            The segment that ends.
        t_x : ndarray, shape (n, n)
            Map of the states.
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.
        """
        raise AssertionError("an alignment has no attitude events")

    def record(self, t):
        """An alignment has no event rows.

        Parameters
        ----------
        t : float [s]
            The event time.
        """
        raise AssertionError("an alignment has no attitude events")


def align(scenario, model=None, only=None, p_raw=None):
    """Run the stationary alignment of a scenario as a covariance analysis.

    Parameters
    ----------
    scenario : Scenario
        A scenario with an ``alignment`` block (stationary).
    model : str, optional
        ``"micron45"`` or ``"exact"``; default the scenario's.
    only : str or iterable of str, optional
        Keep only these error sources (as ``propagate --only``).
    p_raw : ndarray, shape (29, 29), optional
        Covariance of the raw constants, replacing the scenario's diagonal one (its
        ``initial.*`` block is the alignment's starting σ).

    Returns
    -------
    AlignmentResult
        σ histories, the final joint covariance and the closed-form limits.

    Raises
    ------
    ScenarioError
        Naming ``alignment`` when the scenario has none.
    CovarianceError
        If P stops being finite, symmetric PSD.
    """
    from ..io.scenario import require_scenario

    aligned = alignment_scenario(require_scenario(scenario, "align"))
    run = Run(aligned, model, only, p_raw)
    consumer = AlignmentConsumer(run)
    n_steps = walk(run, consumer)
    diagnostics = dict(consumer.checks.summary(), n_steps=n_steps, n_updates=consumer.n_updates)
    return AlignmentResult(aligned, run.model.name, display_states(run.model, aligned), run.grid,
                           np.array(consumer.rows), consumer.big, closed_form_limits(run), diagnostics)


def closed_form_limits(run):
    """Closed-form tilt and azimuth σ an alignment settles on (module docstring).

    Parameters
    ----------
    run : Run
        The alignment run (at rest): its model's F at the start, its constant sources'
        ``P_raw``, its site and the σ the alignment starts from.

    Returns
    -------
    dict of str to float [rad]
        ``psi_N``, ``psi_E``, ``psi_D``: the limits with the starting σ combined harmonically;
        ``tilt_N``, ``tilt_E``, ``gyrocompass`` the limits alone (σ_∇E/g, σ_∇N/g, the azimuth).
    """
    scenario, model = run.scenario, run.model
    c = scenario.C_ML
    f = run.dynamics(c, 0.0)
    g_map = model.initial_map(c, 0.0)
    p0 = g_map @ run.p_raw @ g_map.T  # the constant sources only
    rest = slice(6, f.shape[0])  # position errors and sensor states: what the updates cannot separate
    p_rest = p0[rest, rest]
    bias, drift = f[3:5, rest], f[1, rest]  # δv̇_N, δv̇_E ⊃ ∇ − ω_s² δr;  ψ̇_E ⊃ ε_E
    tilt_n = -bias[1] / f[4, 0]  # δv̇_E = F[4,0] ψ_N + ∇'_E = 0
    tilt_e = -bias[0] / f[3, 1]  # δv̇_N = F[3,1] ψ_E + ∇'_N = 0
    azimuth = -(drift + f[1, 0] * tilt_n) / f[1, 2]  # ψ̇_E = F[1,0] ψ_N + F[1,2] ψ_D + ε_E = 0
    # ψ constant also needs ε_N = −F[0,1] ψ_E and ε_D = −F[2,1] ψ_E: the updates see these two
    # combinations, so the limits are conditional on them (a Schur complement)
    seen = np.array([f[0, rest] + f[0, 1] * tilt_e, f[2, rest] + f[2, 1] * tilt_e])
    rows = np.array([tilt_n, tilt_e, azimuth])
    cov = rows @ p_rest @ rows.T
    s_seen = seen @ p_rest @ seen.T
    cross = rows @ p_rest @ seen.T
    keep = np.flatnonzero(np.diag(s_seen) > 0)
    if keep.size:
        cov = cov - cross[:, keep] @ np.linalg.pinv(s_seen[np.ix_(keep, keep)]) @ cross[:, keep].T
    start = np.sqrt(np.diag(p0)[0:3])
    limits = {}
    for i, (key, name) in enumerate((("tilt_N", "psi_N"), ("tilt_E", "psi_E"), ("gyrocompass", "psi_D"))):
        sigma = float(math.sqrt(max(cov[i, i], 0.0)))
        limits[key] = sigma
        limits[name] = _harmonic(sigma, float(start[i]))
    textbook = math.sqrt(max(azimuth @ p_rest @ azimuth, 0.0))
    limits["gyrocompass_unconditioned"] = float(textbook)
    return limits


def _harmonic(a, b):
    """(a⁻² + b⁻²)^(−1/2), with 0 where either is 0."""
    if a == 0.0 or b == 0.0:
        return 0.0
    return 1.0 / math.sqrt(a ** -2 + b ** -2)


def handoff_covariance(scenario, model=None, only=None, p_raw=None):
    """The joint covariance of ``[x; r]`` a ``from_alignment`` run starts from: the alignment's final one.

    Parameters
    ----------
    scenario : Scenario
        A scenario with an ``alignment`` block.
    model : str, optional
        The run's model; the alignment uses the same.
    only : str or iterable of str, optional
        Sources kept in the alignment (as in the run).
    p_raw : ndarray, shape (29, 29), optional
        Raw-constant covariance of the alignment (as :func:`align`).

    Returns
    -------
    ndarray, shape (n + 29, n + 29) [SI²]
        ``P_z`` at the end of the alignment.
    """
    return align(scenario, model, only, p_raw).joint


def handoff_state(joint, n, idx):
    """The factored covariance of a run that starts from a joint ``P_z`` (module docstring).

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


# --- the budget of a run from an alignment ------------------------------------------------------
#: Name of the budget row that holds the alignment's residual (the initial errors and every constant source).
RESIDUAL = "alignment_residual"


def handoff_budget(scenario, model=None, check=False, progress=None):
    """The error budget of a run that starts from its alignment (``errors.initial: from_alignment``).

    After an alignment the initial errors and the constant sources are correlated (a residual
    tilt *is* the accelerometer bias, seen through the updates), so they no longer split by
    source. What does split, exactly: one row :data:`RESIDUAL` (group ``initial``), the
    alignment's final ``P_z`` propagated (the initial errors and every constant source together),
    and one row per Markov source, the noise that drives it after the hand-off. Their sum is the
    run's covariance (``check`` measures the closure). The 29 constant sources have no rows.

    Parameters
    ----------
    scenario : Scenario
        A scenario with ``errors.initial: from_alignment``.
    model : str, optional
        ``"micron45"`` or ``"exact"``; default the scenario's.
    check : bool
        Also run :func:`~micron_cov.analysis.propagate.propagate` and keep its navigation
        variances as ``Budget.full``.
    progress : callable, optional
        Called with the time reached [s] after each block of steps.

    Returns
    -------
    Budget
        Rows :data:`RESIDUAL`, the six Markov sources and, for an aided run, one row per
        measurement's noise (``measurements[i].TYPE``).
    """
    import time as _time

    from .. import sources as src
    from ..resources import budget_estimate

    from .propagate import propagate

    aided = bool(getattr(scenario, "measurements", ()))
    full_run = propagate(scenario, model=model) if (check or aided) else None
    start = _time.perf_counter()
    run = Run(scenario, model, None, None, estimate=budget_estimate)
    if aided:  # the full run's gains, then the residual, each Markov source and each measurement's noise
        one = HandoffAidedBudgetConsumer(run, full_run.updates, progress)
        n_steps = walk(run, one, np.asarray(sorted({u.time for u in full_run.updates}), float))
    else:
        one = HandoffBudgetConsumer(run, progress)
        n_steps = walk(run, one)
    wall = _time.perf_counter() - start
    rows = np.concatenate(one.rows)
    k = one.n_const
    variance = np.concatenate([rows[:, :k].sum(axis=1, keepdims=True), rows[:, k:]], axis=1)
    residual = src.Source(RESIDUAL, "initial", 1.0, "-", False, float("nan"), 0)  # unit weight: P_z = L Lᵀ
    method = "aided budget from the alignment" if aided else "factored budget from the alignment"
    full, diagnostics = None, {"n_steps": n_steps, "method": method}
    if aided:
        diagnostics["n_updates"] = len(full_run.updates)
    if check:
        full = full_run.variance[:, :N_NAV]
        diagnostics["full_run_wall_time_s"] = full_run.wall_time
    sources = (residual,) + src.markov_sources(scenario) + (measurement_sources(scenario) if aided else ())
    budget = Budget(scenario, run.model.name, display_states(run.model, scenario)[:N_NAV], run.grid,
                    sources, variance, full, wall, diagnostics)
    if check:
        budget.diagnostics["closure"] = budget.closure()
    return budget


class HandoffBudgetConsumer(BudgetConsumer):
    """The budget's consumer started from the alignment: Ψ = L_x (unit weights), every M_j = 0.

    Parameters
    ----------
    run : Run
        A run whose scenario starts from its alignment (``run.joint0``).
    progress : callable or None
        Called with the time reached [s] at every stop.
    """

    def __init__(self, run, progress=None):
        self.run, self.progress = run, progress
        state = run.initial()
        self.psi, self.factor = state.psi, state.factor
        self.sig2 = np.ones(self.psi.shape[1])
        self.n_const = self.sig2.size
        self.markov = np.flatnonzero(run.mvar > 0)
        self.nav_s = np.flatnonzero(run.idx < N_NAV)
        self.nav_rows = run.idx[self.nav_s]
        self.m = np.zeros((self.markov.size, run.idx.size, run.idx.size))
        self.rows = [self._variances(self.psi[:, None, :], self._current_m_diag())]
        self.b, self._noise = None, {}

    def event(self, segment, t_x, t_r):
        """Attitude change: ``Ψ ← T_x Ψ + T_r L_r``, ``M_j ← T_s M_j T_sᵀ``.

        Parameters
        ----------
        segment : Segment
            The segment that ends.
        t_x : ndarray, shape (n, n)
            Map of the states.
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.
        """
        super().event(segment, t_x, t_r @ self.factor)


class HandoffAidedBudgetConsumer(AidedBudgetConsumer):
    """The aided budget's consumer started from the alignment: Ψ = L_x (unit weights), every dense M = 0.

    The full run's gains act on every part alike (``Ψ ← A Ψ``, ``M ← A M Aᵀ``, ``K R Kᵀ`` into its
    measurement's part), so the residual row, the Markov rows and the measurement rows sum to the
    aided run from the alignment.

    Parameters
    ----------
    run : Run
        A run whose scenario starts from its alignment (``run.joint0``) and has measurements.
    updates : sequence of UpdateRecord
        The full run's updates, in time order.
    progress : callable or None
        Called with the time reached [s] at every stop.
    """

    def __init__(self, run, updates, progress=None):
        super().__init__(run, updates, progress)
        state = run.initial()
        self.psi, self.factor = state.psi, state.factor
        self.sig2 = np.ones(self.psi.shape[1])
        self.n_const = self.sig2.size
        self.m = np.zeros_like(self.m)
        self.dense = np.zeros_like(self.dense)
        self.rows = [self._dense_variances(self.psi[:N_NAV, None, :],
                                           np.diagonal(self.dense, axis1=1, axis2=2)[None])]

    def event(self, segment, t_x, t_r):
        """Attitude change: ``Ψ ← T_x Ψ + T_r L_r``, every dense ``M ← T_x M T_xᵀ``.

        Parameters
        ----------
        segment : Segment
            The segment that ends.
        t_x : ndarray, shape (n, n)
            Map of the states.
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.
        """
        super().event(segment, t_x, t_r @ self.factor)
