"""Covariance propagation of a scenario: RMS histories of every state.

:func:`propagate` walks the run plan (:func:`micron_cov.engine.runner.walk`)
with the factored covariance ``P = Ψ P_raw Ψᵀ + M``
(:class:`~micron_cov.engine.factored.FactoredCovariance`): a run of equal
steps is pushed by doubling, and between two recorded times L steps apart
only ``Φ^L`` and ``Q_L`` are formed, so a long run with a sparse output grid
costs about as much as its output rows. At every stop the full P is
assembled and checked (:class:`~micron_cov.engine.checks.CovarianceChecks`).
:func:`micron_cov.validation.direct.propagate_direct` is the textbook loop
``P ← Φ P Φᵀ + Q_k`` the tests hold this to.

An aided run (a scenario with ``measurements``, docs/aided.md) is carried as a dense P
by :class:`~micron_cov.analysis.aided.AidedConsumer`, through the same plan.
"""

from __future__ import annotations

import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..dataframes import pandas_module
from ..engine.checks import CovarianceChecks, check_rows
from ..engine.factored import group_variances
from ..engine.plan import matching_time, snapshot_times
from ..engine.runner import Consumer, Run, display_states, walk
from ..units import display_factor
from .aided import AidedConsumer
from .alignment import run_start
from .histories import StateHistories
from .update_records import UpdateRecord

__all__ = ["Result", "propagate", "FactoredConsumer", "AidedConsumer", "UpdateRecord"]


@dataclass
class Result(StateHistories):
    """RMS histories of one covariance run.

    Parameters
    ----------
    scenario : Scenario
        What was run.
    model : str
        Model name.
    states : tuple of StateInfo
        Names and display units, navigation units as the scenario asks.
    times : ndarray, shape (N,) [s]
        Output times.
    variance : ndarray, shape (N, n) [SI²]
        Diagonal of P at each output time.
    covariance : ndarray, shape (n, n) [SI²]
        P at the final time.
    snapshots : dict of float to ndarray
        Full P at requested times [s].
    diagnostics : dict
        PSD and symmetry checks, step counts.
    only : frozenset of str or None
        Sources kept by ``only`` (None: all).
    wall_time : float [s]
        Time the propagation took.
    updates : UpdateRecords or tuple
        The measurement updates applied (:class:`~micron_cov.analysis.update_records.UpdateRecord`
        each), in time order: a sequence as a tuple of them is (an empty tuple for an unaided run).
    """

    scenario: object
    model: str
    states: tuple
    times: np.ndarray
    variance: np.ndarray
    covariance: np.ndarray
    snapshots: dict = field(default_factory=dict)
    diagnostics: dict = field(default_factory=dict)
    only: frozenset | None = None
    wall_time: float = 0.0
    updates: Sequence = ()

    def terminal_rms_si(self):
        """Final RMS of every state, ``{name: value}`` in SI."""
        return {n: float(v) for n, v in zip(self.names, self.rms[-1])}

    def peak_rms_si(self):
        """Largest RMS of every state over the run, ``{name: value}`` in SI."""
        return {n: float(v) for n, v in zip(self.names, self.rms.max(axis=0))}

    def rms_display(self):
        """RMS histories in each state's display unit, shape (N, n)."""
        return self.rms / np.array([display_factor(s.unit) for s in self.states])

    def to_dataframe(self, display=True):
        """RMS histories as a pandas DataFrame indexed by time [s].

        Parameters
        ----------
        display : bool
            Columns ``STATE [UNIT]`` in display units (True) or SI with bare names.

        Returns
        -------
        pandas.DataFrame
            One column per state.
        """
        pd = pandas_module("Result.to_dataframe()")
        if display:
            cols = [f"{s.name} [{s.unit}]" for s in self.states]
            data = self.rms_display()
        else:
            cols, data = list(self.names), self.rms
        return pd.DataFrame(data, index=pd.Index(self.times, name="t [s]"), columns=cols)


class FactoredConsumer(Consumer):
    """The walk's consumer that pushes the factored covariance and records its diagonal.

    Parameters
    ----------
    run : Run
        The run.
    snapshots : tuple of float [s]
        Output times at which to keep the full P.
    progress : callable or None
        Called with the time reached [s] at every stop.
    """

    coarse = True

    def __init__(self, run, snapshots=(), progress=None):
        self.run, self.snaps, self.progress = run, snapshots, progress
        self.state = run.initial()
        self.checks = CovarianceChecks()
        self.rows = [self.state.current_variances()[None]]
        self.kept = {}
        p, asym = self.state.covariance()
        if 0.0 in self.snaps:
            self.kept[0.0] = p
        self.checks.check(p, asym, 0.0)

    def advance(self, stretch):
        """Push Ψ and M through a stretch, record the marked rows, check the full P at its end.

        Parameters
        ----------
        stretch : Stretch
            The steps.
        """
        state, rec = self.state, stretch.record
        n_rec = int(np.count_nonzero(rec))
        active = state.diag_raw > 0 if state.diag_raw is not None else None
        groups, state.psi = self.transitions.push(stretch, state.psi, active)
        var = np.zeros((state.psi.shape[0], n_rec))  # transposed: rows are states
        if n_rec:
            for rows, cols, stack in groups:
                cov = state.diag_raw[cols] if state.diag_raw is not None else state.p_raw[np.ix_(cols, cols)]
                var[rows] += group_variances(stack, cov).T
        m_stack = self.transitions.push_noise(stretch, state.m)
        if n_rec:
            diag = np.diagonal(m_stack, axis1=1, axis2=2)
            var[state.idx] += (diag if n_rec == stretch.count else diag[rec]).T
            self.rows.append(var.T)
        state.m = 0.5 * (m_stack[-1] + m_stack[-1].T)
        self._stop(stretch.t_end)

    def _stop(self, t):
        p, asym = self.state.covariance()
        self.checks.check(p, asym, t)
        snap = matching_time(t, self.snaps, self.run.tol)
        if snap is not None:
            self.kept[snap] = p
        if self.progress is not None:
            self.progress(t)

    def final_covariance(self):
        """The full P at the end of the walk and its asymmetry before symmetrising.

        Returns
        -------
        p : ndarray, shape (n, n) [SI²]
            Symmetrised P.
        asym : float [-]
            :func:`~micron_cov.engine.checks.scaled_asymmetry` before symmetrising.
        """
        return self.state.covariance()

    def event(self, segment, t_x, t_r):
        """Remap at the attitude change and check P.

        Parameters
        ----------
        segment : Segment
            The segment that ends.
        t_x : ndarray, shape (n, n)
            Map of the states.
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.
        """
        self.state.remap(t_x, t_r)
        self.checks.check(*self.state.covariance(), segment.t1)

    def record(self, t):
        """Record the row after an event at an output time (and its snapshot).

        Parameters
        ----------
        t : float [s]
            The event time.
        """
        self.rows.append(self.state.current_variances()[None])
        snap = matching_time(t, self.snaps, self.run.tol)
        if snap is not None:
            self.kept[snap] = self.state.covariance()[0]


def propagate(scenario, model=None, only=None, p_raw=None, snapshots=(), progress=None):
    """Propagate the covariance of a scenario and return its RMS histories.

    Parameters
    ----------
    scenario : Scenario
        From :func:`micron_cov.load_scenario`.
    model : str, optional
        ``"micron45"`` or ``"exact"``; default the scenario's.
    only : str or iterable of str, optional
        Keep only these error sources (names, block keys, prefixes or groups as
        ``propagate --only`` takes them); the others are set to zero.
    p_raw : ndarray, shape (29, 29), optional
        Covariance of the raw constants, replacing the scenario's diagonal one
        (e.g. fully correlated realisations built through the API).
    snapshots : iterable of float [s]
        Output times at which to keep the full covariance.
    progress : callable, optional
        Called with the time reached [s] after each block of steps.

    Returns
    -------
    Result
        Variances at every output time, the final covariance, diagnostics.

    Raises
    ------
    CovarianceError
        If P stops being finite, symmetric PSD.
    ResourceError
        If the run would not fit in memory (:func:`~micron_cov.resources.propagate_estimate`),
        before anything of its size is allocated.
    """
    start = _time.perf_counter()
    run = Run(scenario, model, only, p_raw, joint0=run_start(scenario, model, only, p_raw))
    snaps = snapshot_times(run.grid, snapshots)
    if scenario.measurements:
        consumer = AidedConsumer(run, snaps, progress)
        stops = (
            snaps if consumer.inline else np.union1d(np.asarray(snaps, float), np.asarray(consumer.update_times, float))
        )
        method = "aided"
    else:
        consumer, stops, method = FactoredConsumer(run, snaps, progress), snaps, "factored"
    n_steps = walk(run, consumer, stops)
    variance = np.concatenate(consumer.rows)
    check_rows(variance, run.grid)
    p_final, asym = consumer.final_covariance()
    checks = consumer.checks
    if checks.last_time != float(run.grid[-1]):
        checks.check(p_final, asym, float(run.grid[-1]), getattr(consumer, "peak", None))
    diagnostics = dict(checks.summary(), n_steps=n_steps, method=method)
    if method == "aided":
        diagnostics["n_updates"] = len(consumer.updates)
    return Result(
        scenario,
        run.model.name,
        display_states(run.model, scenario),
        run.grid,
        variance,
        p_final,
        consumer.kept,
        diagnostics,
        run.only,
        _time.perf_counter() - start,
        getattr(consumer, "updates", ()),
    )
