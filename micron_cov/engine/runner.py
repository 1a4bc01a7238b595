"""The walk of a run plan, and what every analysis shares: one engine for all of them.

:func:`walk` goes through the plan of a :class:`Run` — segments between
attitude events, runs of equal steps, the stretches between stops — and hands
each piece to a consumer:

``begin_segment(segment, transitions)``
    A new segment starts; ``transitions`` (:class:`~micron_cov.engine.transitions.Transitions`)
    gives its step matrices and pushes sensitivities.
``advance(stretch)``
    Push the consumer's state through a :class:`~micron_cov.engine.plan.Stretch`
    and record a row after every step whose ``stretch.record`` is set. The end
    of a stretch is a stop: snapshot time, chunk boundary or the end of a run
    of equal steps, where a consumer may assemble its full state.
``event(segment, t_x, t_r)``
    The attitude change at ``segment.t1``: ``x ← T_x x + T_r r``.
``record(t)``
    Record a row after an event at an output time t.

:class:`Consumer` is their base: it keeps each segment's transitions and
documents the four calls once.

A consumer's ``coarse`` attribute says whether a stretch may join the steps
between two recorded times into one (``Φ^L``, ``Q_L``): the covariance and the
budget do, the Monte Carlo sampler and the reference loop step every step.
Times a consumer must see the full state at (snapshots today; measurement
times of an aided navigator later) are passed to :func:`walk` as stops: a
stretch ends at each, so a consumer can apply an update at the end of the
``advance`` that reaches it, or the walk can grow one more call for it.

The consumers are :func:`micron_cov.analysis.propagate.propagate`,
:func:`micron_cov.analysis.budget.error_budget`,
:func:`micron_cov.analysis.montecarlo.monte_carlo` and
:func:`micron_cov.validation.direct.propagate_direct`.
"""

from __future__ import annotations

import numpy as np

from .. import sources as src
from ..models import build_model
from ..resources import propagate_estimate, require_fit
from ..scenario.spec import require_scenario
from ..states import display_state_infos
from .factored import (
    FactoredCovariance,
    handoff_state,
    markov_noise,
    markov_start,
    markov_starts,
    markov_variances,
    noise_subspace,
    raw_covariance,
)
from .plan import build_plan, output_grid, stretches, time_tolerance
from .transitions import Transitions

__all__ = ["Consumer", "Run", "walk", "display_states", "selected_sources"]


class Consumer:
    """Base of what :func:`walk` calls (see the module docstring): the shared defaults, written once.

    A consumer sets ``coarse`` and implements :meth:`advance`, :meth:`event`
    and :meth:`record`; :meth:`begin_segment` keeps the segment's transitions
    in ``self.transitions``, which is all most consumers need (extend it to keep
    more). The three others have no default on purpose: a consumer that ignored
    an attitude event or an event row would answer wrongly without a sound.

    Attributes
    ----------
    coarse : bool
        Whether a stretch may join the steps between two recorded times
        (``substeps > 1``).
    transitions : Transitions or None
        The current segment's step matrices.
    """

    coarse = True
    transitions = None

    def begin_segment(self, segment, transitions):
        """A segment starts: keep its transitions.

        Parameters
        ----------
        segment : Segment
            The segment (attitude, start, end).
        transitions : Transitions
            Its step matrices.
        """
        self.transitions = transitions

    def advance(self, stretch):
        """Push through a stretch; record the rows it marks.

        Parameters
        ----------
        stretch : Stretch
            The steps (``substeps > 1`` only for a consumer whose ``coarse`` is True).
        """
        raise NotImplementedError(f"{type(self).__name__}.advance")

    def event(self, segment, t_x, t_r):
        """The attitude change at the segment's end.

        Parameters
        ----------
        segment : Segment
            The segment that ends.
        t_x : ndarray, shape (n, n)
            Map of the states.
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.
        """
        raise NotImplementedError(f"{type(self).__name__}.event")

    def record(self, t):
        """A row after an event at an output time.

        Parameters
        ----------
        t : float [s]
            The event time.
        """
        raise NotImplementedError(f"{type(self).__name__}.record")


def selected_sources(only):
    """Selected source names (or None) from an ``only`` argument.

    Parameters
    ----------
    only : str or iterable of str or None
        As ``propagate --only`` takes it.

    Returns
    -------
    frozenset of str or None
        The selection.
    """
    if only is None:
        return None
    return src.select_sources(only)


def display_states(model, scenario):
    """The model's states, with the display units the scenario asks for.

    This is where every result takes its display units from: its ``states`` carry them to every
    writer, table and figure.

    Parameters
    ----------
    model : model object
        The model run.
    scenario : Scenario
        Its ``output_units`` (:func:`micron_cov.states.state_units`).

    Returns
    -------
    tuple of StateInfo
        One per state; a state the scenario's units do not name keeps its table's unit.
    """
    return display_state_infos(model.states, scenario.output_units)


class Run:
    """Everything a propagation of one scenario shares: model, sources, times, plan, noise subspace.

    The run is handed how it starts: the scenario's sources (``P_raw``, the Markov steady
    states) or, for ``errors.initial: from_alignment``, the joint covariance of ``[x; r]`` the
    alignment ends with (``joint0``), which the analysis that aligns computes
    (:func:`micron_cov.analysis.alignment.run_start`). The engine runs no analysis of its own;
    the analyses' entry points also check that ``scenario`` is a Scenario.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    model : str or None
        Model name; default the scenario's.
    only : str or iterable of str or None
        Keep only these sources.
    p_raw : ndarray, shape (29, 29) or None [SI²]
        Raw-constant covariance replacing the scenario's diagonal one.
    estimate : callable, optional
        ``estimate(scenario, n_states, time_invariant)`` → :class:`~micron_cov.resources.Estimate`
        of what the consumer will need; default
        :func:`~micron_cov.resources.propagate_estimate`. Checked by
        :func:`~micron_cov.resources.require_fit` once the model is built and
        before anything of the size of the run is allocated.
    joint0 : ndarray, shape (n + 29, n + 29) or None [SI²]
        The covariance of ``[x; r]`` the run starts from, in place of the scenario's sources;
        required when the scenario says ``errors.initial: from_alignment``. Its raw-constant
        block becomes ``p_raw``.

    Raises
    ------
    ResourceError
        If the run would not fit in memory.
    ValueError
        If ``joint0`` is missing for a scenario that starts from its alignment, or not of the
        model's shape.
    """

    def __init__(self, scenario, model=None, only=None, p_raw=None, estimate=None, joint0=None):
        require_scenario(scenario, "scenario")  # every propagation, budget and Monte Carlo run starts here
        if joint0 is None and scenario.from_alignment:  # never silently from the sources instead
            raise ValueError(
                f"Run: {scenario.name} starts from its alignment (errors.initial: from_alignment): "
                "pass the covariance it starts from as joint0 (micron_cov.analysis.alignment.run_start)"
            )
        self.scenario = scenario
        self.model = build_model(scenario, model)
        require_fit((estimate or propagate_estimate)(scenario, len(self.model.states), bool(self.model.time_invariant)))
        self.only = selected_sources(only)
        self.p_raw = raw_covariance(scenario, self.only) if p_raw is None else src.require_raw_covariance(p_raw)
        self.mvar, self.beta = markov_variances(scenario, self.only)
        self.mstart = markov_starts(scenario, self.only)  # 0 for white noise and random walks
        self.grid = output_grid(scenario)
        self.tol = time_tolerance(scenario.step, scenario.duration)
        self.plan = build_plan(scenario)
        self._dynamics = {}
        self._transitions = {}
        self.idx = self._subspace()
        self.joint0 = None if joint0 is None else self._joint_start(joint0)  # P of [x; r] at t0
        if self.joint0 is not None:
            n = len(self.model.states)
            self.p_raw = 0.5 * (self.joint0[n:, n:] + self.joint0[n:, n:].T)

    def _joint_start(self, joint0):
        """``joint0`` as a float array, checked against the model's size."""
        joint0 = np.asarray(joint0, float)
        size = len(self.model.states) + len(self.p_raw)
        if joint0.shape != (size, size):
            raise ValueError(
                f"Run: joint0 must be {size} × {size} ([x; r] of {self.model.name}), got shape {joint0.shape}"
            )
        return joint0

    def _subspace(self):
        union = np.zeros(len(self.model.states), bool)
        for seg in self.plan:
            b = self.model.markov_map(seg.C_ML)
            qc = markov_noise(b, np.ones_like(self.mvar), np.ones_like(self.beta))
            union[noise_subspace(self.dynamics(seg.C_ML, seg.t0), qc)] = True
        return np.flatnonzero(union)

    def dynamics(self, c, t0):
        """F for an attitude at a time, built once per segment.

        Parameters
        ----------
        c : ndarray, shape (3, 3)
            C_ML.
        t0 : float [s]
            Segment start.

        Returns
        -------
        ndarray, shape (n, n)
            F.
        """
        key = (c.tobytes(), float(t0))
        if key not in self._dynamics:
            self._dynamics[key] = self.model.dynamics(c, t0)
        return self._dynamics[key]

    def segment_matrices(self, c, t0):
        """F at the segment start and the Markov noise density for an attitude.

        Parameters
        ----------
        c : ndarray, shape (3, 3)
            C_ML.
        t0 : float [s]
            Segment start.

        Returns
        -------
        f, qc : ndarray, shape (n, n)
            F and ``Q_c``.
        """
        return self.dynamics(c, t0), markov_noise(self.model.markov_map(c), self.mvar, self.beta)

    def transitions(self, segment):
        """The :class:`~micron_cov.engine.transitions.Transitions` of a segment (one per attitude and start).

        Parameters
        ----------
        segment : Segment
            A segment of the plan.

        Returns
        -------
        Transitions
            Its step matrices.
        """
        key = (segment.C_ML.tobytes(), float(segment.t0))
        if key not in self._transitions:
            f, qc = self.segment_matrices(segment.C_ML, segment.t0)
            self._transitions[key] = Transitions(self.model, segment.C_ML, f, qc, self.idx)
        return self._transitions[key]

    def initial(self):
        """Factored P0 at the initial attitude.

        Returns
        -------
        FactoredCovariance
            ``G P_raw Gᵀ + B Σ Bᵀ`` as ``Ψ = G``, ``M = B Σ Bᵀ`` on the noise subspace; with
            ``errors.initial: from_alignment`` the covariance of ``[x; r]`` the run was handed
            (:func:`~micron_cov.engine.factored.handoff_state`).
        """
        if self.joint0 is not None:
            return handoff_state(self.joint0, len(self.model.states), self.idx)
        c = self.scenario.C_ML
        psi = self.model.initial_map(c, 0.0)
        b = self.model.markov_map(c)[self.idx]
        return FactoredCovariance(psi, self.p_raw, markov_start(b, self.mstart), self.idx)


def walk(run, consumer, snapshots=()):
    """Hand every stretch, event and event row of a run to a consumer, in time order.

    Parameters
    ----------
    run : Run
        The run and its plan.
    consumer : Consumer
        Receives ``begin_segment``, ``advance``, ``event`` and ``record`` (module docstring).
    snapshots : tuple of float [s]
        Output times at which a stretch must end.

    Returns
    -------
    int
        Fine steps walked.
    """
    n_steps = 0
    for seg in run.plan:
        consumer.begin_segment(seg, run.transitions(seg))
        for step_run in seg.runs:
            for stretch in stretches(step_run, snapshots, run.tol, consumer.coarse):
                consumer.advance(stretch)
            n_steps += step_run.count
        if seg.next_C_ML is not None:
            t_x, t_r = run.model.event_map(seg.C_ML, seg.next_C_ML, seg.t1)
            consumer.event(seg, t_x, t_r)
            if seg.record_event:
                consumer.record(seg.t1)
    return n_steps
