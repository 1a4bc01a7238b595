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
``P_z``. :func:`run_start` computes it, and every analysis hands it to its
:class:`~micron_cov.engine.runner.Run` (``joint0``); the engine never aligns. In the factored
form ``P = Ψ P_raw Ψᵀ + M`` of the engine it is carried as ``P_z = L Lᵀ``
(:func:`~micron_cov.engine.factored.handoff_state`): ``Ψ₀ = L_x`` (the state rows of L), the raw
constants ``r = L_r ξ`` (so that an attitude change ``x ← T_x x + T_r r`` remaps with
``T_r L_r``), and ``M₀ = 0``: the Markov states' covariance at the hand-off, and its correlation
with ψ, are inside ``L_x``; M holds only the noise that drives them after it. The budget of such a
run (:func:`micron_cov.analysis.budget.error_budget`) is that residual as one row plus each Markov
source's noise after the hand-off: the constant sources no longer split from the initial errors. An
aided run from its alignment (``measurements`` beside ``from_alignment``) adds one row per
measurement's noise, every row pushed through the full run's gains.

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

from ..dataframes import label, pandas_module, time_index
from ..engine.checks import CovarianceChecks
from ..engine.factored import markov_start, raw_factor
from ..engine.runner import Consumer, Run, display_states, walk
from ..engine.updates import joseph_update
from ..errors import CovarianceError, ScenarioError
from ..models.measurements import measurement_noise, observation_matrix
from ..resources import alignment_estimate
from ..scenario.spec import require_scenario
from ..units import display_factor
from .histories import StateHistories

__all__ = [
    "AlignmentResult",
    "AlignmentConsumer",
    "align",
    "alignment_scenario",
    "closed_form_limits",
    "handoff_covariance",
    "run_start",
    "LIMIT_STATES",
]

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
        return self.rms / np.array([display_factor(s.unit) for s in self.states])

    @property
    def covariance(self):
        """Final P of the model's states (n × n) [SI²]."""
        n = len(self.states)
        return self.joint[:n, :n]

    def to_dataframe(self, display=True):
        """σ histories of the alignment as a pandas DataFrame indexed by time [s] from its start.

        Parameters
        ----------
        display : bool
            Columns ``STATE [UNIT]`` in display units (True) or SI with bare names.

        Returns
        -------
        pandas.DataFrame
            One column per state of the model (as :meth:`Result.to_dataframe
            <micron_cov.analysis.propagate.Result.to_dataframe>` and the alignment's ``rms.csv``);
            the closed-form limits are in :attr:`limits`.
        """
        pd = pandas_module("AlignmentResult.to_dataframe()")
        data = self.rms_display() if display else self.rms
        return pd.DataFrame(
            data, index=time_index(pd, self.times), columns=[label(s.name, s.unit, display) for s in self.states]
        )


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
    return replace(
        scenario,
        name=f"{scenario.name} alignment",
        duration=block.duration,
        step=block.step,
        output_step=output_step,
        errors=errors,
        events=(),
        measurements=block.measurements,
        alignment=None,
        from_alignment=False,
    )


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
            out[k] = (
                np.hstack([h, np.zeros((h.shape[0], n_raw))]),
                np.diag(np.concatenate([np.diag(p[1]) for p in parts])),
            )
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
            raise CovarianceError(
                t,
                "innovation covariance H P Hᵀ + R not positive definite: the update "
                "σ is below what round-off resolves; give a larger σ",
            ) from None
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
    aligned = alignment_scenario(require_scenario(scenario, "align"))
    run = Run(aligned, model, only, p_raw, estimate=alignment_estimate)
    consumer = AlignmentConsumer(run)
    n_steps = walk(run, consumer)
    diagnostics = dict(consumer.checks.summary(), n_steps=n_steps, n_updates=consumer.n_updates)
    return AlignmentResult(
        aligned,
        run.model.name,
        display_states(run.model, aligned),
        run.grid,
        np.array(consumer.rows),
        consumer.big,
        closed_form_limits(run),
        diagnostics,
    )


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
    return 1.0 / math.sqrt(a**-2 + b**-2)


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


def run_start(scenario, model=None, only=None, p_raw=None):
    """What a run starts from beyond its sources: ``joint0`` of :class:`~micron_cov.engine.runner.Run`, or None.

    Every analysis's entry point calls it before it builds its run: it checks that ``scenario``
    is a Scenario and, for ``errors.initial: from_alignment``, runs the alignment
    (:func:`handoff_covariance`, with the run's model, sources and ``p_raw``).

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    model : str or model object, optional
        The run's model (a model object's name for the alignment); default the scenario's.
    only : str or iterable of str, optional
        Sources kept in the run.
    p_raw : ndarray, shape (29, 29), optional
        Raw-constant covariance of the run.

    Returns
    -------
    ndarray, shape (n + 29, n + 29) [SI²] or None
        ``P_z`` at the end of the alignment, or None when the run starts from its sources.

    Raises
    ------
    ArgumentTypeError
        If ``scenario`` is not a Scenario.
    """
    require_scenario(scenario, "scenario")  # every propagation, budget and Monte Carlo run starts here
    if not scenario.from_alignment:
        return None
    name = model.name if hasattr(model, "dynamics") else model  # the alignment builds its own, by name
    return handoff_covariance(scenario, name, only, p_raw)
