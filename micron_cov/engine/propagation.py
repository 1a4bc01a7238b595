"""Covariance propagation with attitude-change events.

The propagated covariance is kept in factored form, which is exact for the
linear error models of micron-cov::

    P(t) = Ψ(t) P_raw Ψ(t)ᵀ + M(t)

* ``Ψ = ∂x/∂r`` (n × 29) carries the raw random constants ``r`` with their
  covariance ``P_raw`` (diagonal for independent sources, rule R5). It starts
  at ``G`` and moves as ``Ψ ← Φ Ψ``; at an attitude change ``Ψ ← T_x Ψ + T_r``.
* ``M`` is the Markov part: the steady-state start ``B Σ Bᵀ`` plus the
  accumulated discrete noise, ``M ← Φ M Φᵀ + Q_k``. It lives on the states the
  noise can reach (navigation errors and Markov states), a small subspace.

The factored form is PSD and symmetric by construction, carries the
augmented raw-constant covariance that an exact event remap needs, gives the
error budget of every source in the same pass, and — since a run of equal
steps of a time-invariant model is pushed through by doubling
(``Ψ_{k+L} = Φ^L Ψ_k`` for a whole block of k at once) — is several times
faster than stepping ``P ← Φ P Φᵀ + Q_k``. :func:`propagate_direct` does the
latter, and the tests hold the two to round-off.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from .. import sources as src
from ..discretisation import discrete_noise, psd_factor, reachability
from ..errors import CovarianceError
from ..models import build_model

__all__ = ["Result", "propagate", "propagate_direct", "noise_subspace", "raw_covariance",
           "initial_covariance", "markov_noise", "scaled_asymmetry"]

#: Smallest eigenvalue of the correlation matrix accepted as PSD round-off.
PSD_TOLERANCE = 1e-9
#: Fraction of the summed term sizes below which a variance counts as cancelled to zero.
_CANCELLATION = 1e-4
#: Steps pushed through one doubling block (bounds memory: ~chunk × n × 29 floats).
CHUNK = 2048


@dataclass
class Result:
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

    @property
    def rms(self):
        """RMS histories [SI], shape (N, n)."""
        return np.sqrt(np.maximum(self.variance, 0.0))

    @property
    def names(self):
        """State names, in column order."""
        return tuple(s.name for s in self.states)

    def index(self, name):
        """Column of a state.

        Parameters
        ----------
        name : str
            State name (``psi_N``, ``dr_E`` …).

        Returns
        -------
        int
            Its index.
        """
        return self.names.index(name)

    def rms_of(self, name):
        """RMS history of one state [SI].

        Parameters
        ----------
        name : str
            State name.

        Returns
        -------
        ndarray, shape (N,)
            Its RMS at each output time.
        """
        return self.rms[:, self.index(name)]

    def terminal_rms_si(self):
        """Final RMS of every state, ``{name: value}`` in SI."""
        return {n: float(v) for n, v in zip(self.names, self.rms[-1])}

    def peak_rms_si(self):
        """Largest RMS of every state over the run, ``{name: value}`` in SI."""
        return {n: float(v) for n, v in zip(self.names, self.rms.max(axis=0))}

    def rms_display(self):
        """RMS histories in each state's display unit, shape (N, n)."""
        from ..units import display_factor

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
        import pandas as pd

        if display:
            cols = [f"{s.name} [{s.unit}]" for s in self.states]
            data = self.rms_display()
        else:
            cols, data = list(self.names), self.rms
        return pd.DataFrame(data, index=pd.Index(self.times, name="t [s]"), columns=cols)


# --- building blocks ---------------------------------------------------------

def raw_covariance(scenario, only=None):
    """Covariance of the raw constants (R5): diagonal of their σ².

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    only : frozenset of str, optional
        Keep these sources, zero the others.

    Returns
    -------
    ndarray, shape (29, 29) [SI²]
        ``P_raw``.
    """
    sig = np.array([s.sigma if only is None or s.name in only else 0.0
                    for s in src.constant_sources(scenario)])
    return np.diag(sig**2)


def markov_variances(scenario, only=None):
    """Steady-state variances and decay rates of the six Markov sources.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    only : frozenset of str, optional
        Keep these sources, zero the others.

    Returns
    -------
    var : ndarray, shape (6,) [SI²]
        σ² of random drift N, E, D and random accelerometer x, y, z.
    beta : ndarray, shape (6,) [1/s]
        Inverse correlation times.
    """
    ms = src.markov_sources(scenario)
    var = np.array([s.sigma**2 if only is None or s.name in only else 0.0 for s in ms])
    return var, np.array([1.0 / s.correlation_time for s in ms])


def markov_noise(b, var, beta):
    """Spectral density of the Markov driving noise, ``Σ 2σ²β b bᵀ``.

    Parameters
    ----------
    b : ndarray, shape (n, 6)
        Markov directions.
    var : ndarray, shape (6,) [SI²]
        Steady-state variances.
    beta : ndarray, shape (6,) [1/s]
        Decay rates.

    Returns
    -------
    ndarray, shape (n, n)
        ``Q_c``.
    """
    return (b * (2.0 * var * beta)) @ b.T


def initial_covariance(model, scenario, p_raw, markov_var):
    """P0 = G P_raw Gᵀ + B Σ Bᵀ at the initial attitude.

    Parameters
    ----------
    model : model object
        From :func:`micron_cov.models.build_model`.
    scenario : Scenario
        The scenario.
    p_raw : ndarray, shape (29, 29)
        Raw-constant covariance.
    markov_var : ndarray, shape (6,)
        Markov steady-state variances.

    Returns
    -------
    ndarray, shape (n, n)
        P0.
    """
    g = model.initial_map(scenario.C_ML, 0.0)
    b = model.markov_map(scenario.C_ML)
    return g @ p_raw @ g.T + (b * markov_var) @ b.T


def noise_subspace(F, Qc):
    """States that the white noise can reach (structural controllability).

    Parameters
    ----------
    F : ndarray, shape (n, n)
        Dynamics matrix.
    Qc : ndarray, shape (n, n)
        Noise spectral density.

    Returns
    -------
    ndarray of int
        Sorted indices closed under ``F``: no state outside is driven from inside.
    """
    reach = np.abs(np.diag(Qc)) > 0
    reach |= np.any(Qc != 0, axis=0)
    adjacency = F != 0
    while True:
        grown = reach | np.any(adjacency[:, reach], axis=1)
        if np.array_equal(grown, reach):
            return np.flatnonzero(reach)
        reach = grown


def _segments(scenario):
    """Split the run at the events: ``[(t_start, t_end, C_ML, event_after), …]``."""
    bounds = [0.0] + [e.time for e in scenario.events] + [scenario.duration]
    attitudes = [scenario.C_ML] + [e.C_ML for e in scenario.events]
    return [(bounds[i], bounds[i + 1], attitudes[i], i < len(scenario.events)) for i in range(len(attitudes))]


def _step_plan(t0, t1, grid, steps=None):
    """Steps from t0 to t1 that land on every propagation time ``steps`` (default: ``grid``) in between.

    Returns the list of step end times and, for each, whether it is an output time.
    """
    steps = grid if steps is None else steps
    inside = steps[(steps > t0 + 1e-9) & (steps < t1 - 1e-9)]
    ends = np.append(inside, t1)
    return ends, np.isin(ends, grid)


@dataclass(frozen=True)
class StepRun:
    """Equal steps in a row: what every propagator pushes through at once.

    Parameters
    ----------
    t : float [s]
        Start of the first step.
    dt : float [s]
        Step.
    ends : ndarray [s]
        End time of each step.
    record : ndarray of bool
        Whether an output row is recorded after each step.
    """

    t: float
    dt: float
    ends: np.ndarray
    record: np.ndarray

    @property
    def count(self):
        """Number of steps."""
        return int(self.ends.size)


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


def _plan(scenario, grid, steps):
    """The whole run as segments of equal-step runs (see :class:`Segment`)."""
    segments = _segments(scenario)
    plan = []
    for si, (t0, t1, c, event_after) in enumerate(segments):
        ends, is_out = _step_plan(t0, t1, grid, steps)
        if event_after:
            is_out[-1] = False  # the row at an event is recorded after the remap
        dts = np.diff(np.concatenate([[t0], ends]))
        runs, done, t = [], 0, t0
        for dt, count in _runs(dts):
            runs.append(StepRun(t, dt, ends[done:done + count], is_out[done:done + count]))
            done += count
            t = float(ends[done - 1])
        next_c = segments[si + 1][2] if event_after else None
        on_grid = bool(event_after and np.any(np.isclose(grid, t1, rtol=0, atol=1e-9)))
        plan.append(Segment(si, t0, t1, c, tuple(runs), next_c, on_grid))
    return plan


def _doubling_psi(phi, psi0, k):
    """``Ψ_j = Φ^j Ψ_0`` for j = 1..k as an (n, k, c) array, by doubling.

    Each pass multiplies the filled block by ``Φ^filled`` in one matrix
    product, so k steps cost log2(k) products of growing width.
    """
    n, c = psi0.shape
    stack = np.empty((n, k * c))
    stack[:, :c] = phi @ psi0
    filled, power = 1, phi
    while filled < k:
        take = min(filled, k - filled)
        stack[:, filled * c:(filled + take) * c] = power @ stack[:, :take * c]
        filled += take
        if filled < k:
            power = power @ power
    return stack.reshape(n, k, c)


def column_groups(phi, psi, active):
    """Group the columns of Ψ by the states each can ever reach under Φ.

    Parameters
    ----------
    phi : ndarray, shape (n, n)
        Transition matrix (its sparsity pattern is what matters).
    psi : ndarray, shape (n, c)
        Current sensitivities to the raw constants.
    active : ndarray of bool, shape (c,)
        Columns to propagate (sources with non-zero σ).

    Returns
    -------
    list of (ndarray, ndarray)
        ``(rows, cols)``: ``Ψ[rows, cols]`` moves as ``Φ[rows, rows] Ψ[rows, cols]``
        and ``Ψ`` is zero outside ``rows`` in those columns, exactly.
    """
    reach = reachability(phi)
    groups = {}
    for j in np.flatnonzero(active):
        rows = np.flatnonzero(np.any(reach[:, psi[:, j] != 0], axis=1))
        groups.setdefault(tuple(rows), []).append(j)
    return [(np.array(rows, int), np.array(cols, int)) for rows, cols in groups.items() if rows]


def _doubling_m(phi, q, m0, k):
    """``M_j`` (``M ← Φ M Φᵀ + Q``) for j = 1..k as a (k, s, s) array, by doubling."""
    s = m0.shape[0]
    stack = np.empty((k, s, s))
    stack[0] = phi @ m0 @ phi.T + q
    filled, power, qpow = 1, phi, q
    while filled < k:
        take = min(filled, k - filled)
        left = (power @ stack[:take].transpose(1, 0, 2).reshape(s, take * s)).reshape(s, take, s)
        right = np.ascontiguousarray(left.transpose(1, 0, 2)).reshape(take * s, s) @ power.T
        stack[filled:filled + take] = right.reshape(take, s, s) + qpow
        filled += take
        if filled < k:
            qpow = power @ qpow @ power.T + qpow
            power = power @ power
    return stack


class _Checks:
    """Running PSD and symmetry diagnostics of the propagated covariance.

    Each state is scaled by the square root of the largest variance it has had
    so far, so that a state whose variance passes through zero (a product
    state whose RSA component vanishes) is judged against its own scale, not
    against round-off.
    """

    def __init__(self):
        self.min_eigenvalue = np.inf
        self.min_eigenvalue_time = 0.0
        self.symmetry_error = 0.0
        self.count = 0
        self.peak = None
        self.last_time = None

    def check(self, p, asym, t, floor=None):
        """Check one full covariance; raise :class:`CovarianceError` if invalid.

        ``floor`` (per state, SI²) raises each state's scale to at least that
        value: a state whose variance cancels to zero between correlated
        sources is then judged against the size of the terms that cancel.
        """
        if not np.all(np.isfinite(p)):
            raise CovarianceError(t, "non-finite entries")
        d = np.diag(p)
        size = np.abs(d) if floor is None else np.maximum(np.abs(d), floor)
        self.peak = size if self.peak is None else np.maximum(self.peak, size)
        keep = self.peak > 0
        if np.any(d[keep] < -PSD_TOLERANCE * self.peak[keep]):
            worst = int(np.argmin(np.where(keep, d / np.where(keep, self.peak, 1.0), 0.0)))
            raise CovarianceError(t, f"negative variance of state {worst}")
        scale = 1.0 / np.sqrt(self.peak[keep])
        scaled = p[np.ix_(keep, keep)] * scale[:, None] * scale[None, :]
        lam = float(np.linalg.eigvalsh(scaled)[0]) if keep.any() else 0.0
        if lam < -PSD_TOLERANCE:
            raise CovarianceError(t, f"not positive semi-definite (scaled eigenvalue {lam:.3e})")
        if lam < self.min_eigenvalue:
            self.min_eigenvalue, self.min_eigenvalue_time = lam, t
        self.symmetry_error = max(self.symmetry_error, asym)
        self.count += 1
        self.last_time = float(t)

    def summary(self):
        """Diagnostics for summary.json."""
        return {
            "psd": True,
            "min_scaled_eigenvalue": float(self.min_eigenvalue) if self.count else 0.0,
            "min_eigenvalue_time_s": float(self.min_eigenvalue_time),
            "symmetry_error": float(self.symmetry_error),
            "psd_checks": self.count,
            "psd_tolerance": PSD_TOLERANCE,
        }


class _Factored:
    """Factored covariance ``Ψ P_raw Ψᵀ + M`` (see the module docstring)."""

    def __init__(self, psi, p_raw, m, idx):
        self.psi, self.p_raw, self.m, self.idx = psi, p_raw, m, idx
        self.factor = None
        d = np.diag(p_raw)
        self.diag_raw = d.copy() if np.array_equal(p_raw, np.diag(d)) else None
        if self.diag_raw is None:
            # correlated raw constants: carry Ψ L with P_raw = L Lᵀ, so that every variance is a
            # sum of squares (a shared realisation makes some states cancel to exactly zero)
            self.factor = _raw_factor(p_raw)
            self.psi = psi @ self.factor
            self.p_raw = np.eye(self.factor.shape[1])
            self.diag_raw = np.ones(self.factor.shape[1])

    def variances(self, psi_stack, m_stack):
        """Diagonals for stacks ``Ψ (n, L, c)`` and ``M (L, s, s)``: an (L, n) array."""
        if self.diag_raw is not None:
            var = np.einsum("nlc,c->ln", psi_stack**2, self.diag_raw)
        else:
            var = np.einsum("nlc,cd,nld->ln", psi_stack, self.p_raw, psi_stack)
        var[:, self.idx] += np.einsum("lii->li", m_stack)
        return var

    def current_variances(self):
        """Diagonal of the current P, shape (n,)."""
        return self.variances(self.psi[:, None, :], self.m[None])[0]

    def covariance(self):
        """Full P (n × n) and its asymmetry before symmetrising, as a correlation (see :func:`scaled_asymmetry`)."""
        p = self.psi @ self.p_raw @ self.psi.T
        p[np.ix_(self.idx, self.idx)] += self.m
        return 0.5 * (p + p.T), scaled_asymmetry(p)

    def remap(self, t_x, t_r):
        """Apply an attitude-change map ``x ← T_x x + T_r r``."""
        self.psi = t_x @ self.psi + (t_r if self.factor is None else t_r @ self.factor)
        t_s = t_x[np.ix_(self.idx, self.idx)]
        m = t_s @ self.m @ t_s.T
        self.m = 0.5 * (m + m.T)


def _raw_factor(p_raw):
    """``L`` with ``L Lᵀ = P_raw`` (:func:`~micron_cov.discretisation.psd_factor`); an invalid one is a CovarianceError."""
    try:
        return psd_factor(p_raw, 0.0, PSD_TOLERANCE)
    except ValueError as exc:
        raise CovarianceError(0.0, f"p_raw is not positive semi-definite ({exc})") from None


def scaled_asymmetry(p):
    """Largest ``|P_ij − P_ji| / sqrt(P_ii P_jj)`` (states of zero variance left out).

    Measured on the correlation scale, so that an asymmetry between two attitude
    states (rad², ~1e-8) is not hidden behind the position variances (m², ~1e8).

    Parameters
    ----------
    p : ndarray, shape (n, n) [SI²]
        A covariance as computed, before symmetrising.

    Returns
    -------
    float [-]
        0 for an exactly symmetric P.
    """
    d = np.abs(np.diag(p))
    keep = d > 0
    if not keep.any():
        return 0.0
    scale = 1.0 / np.sqrt(d[keep])
    sub = p[np.ix_(keep, keep)] * scale[:, None] * scale[None, :]
    return float(np.max(np.abs(sub - sub.T)))


def _runs(dts):
    """Split step sizes into runs of equal length: ``[(dt, count), …]``."""
    dts = np.asarray(dts, float)
    if dts.size == 0:
        return []
    change = np.flatnonzero(np.abs(np.diff(dts)) > 1e-9 * np.maximum(dts[1:], 1.0)) + 1
    starts = np.concatenate([[0], change])
    counts = np.diff(np.concatenate([starts, [dts.size]]))
    return [(float(dts[i]), int(n)) for i, n in zip(starts, counts)]


def _resolve(scenario, only):
    """Selected source names (or None) from an ``only`` argument."""
    if only is None:
        return None
    return src.select_sources(only)


class _Run:
    """State of one propagation: what the public functions share."""

    def __init__(self, scenario, model, only, p_raw):
        self.scenario = scenario
        self.model = build_model(scenario, model)
        self.only = _resolve(scenario, only)
        self.p_raw = raw_covariance(scenario, self.only) if p_raw is None else src.require_raw_covariance(p_raw)
        self.mvar, self.beta = markov_variances(scenario, self.only)
        self.grid = scenario.output_times()
        self.steps = scenario.step_times() if hasattr(scenario, "step_times") else self.grid
        self.plan = _plan(scenario, self.grid, self.steps)
        self._dynamics = {}
        self.idx = self._subspace()

    def _subspace(self):
        union = np.zeros(len(self.model.states), bool)
        for seg in self.plan:
            b = self.model.markov_map(seg.C_ML)
            qc = markov_noise(b, np.ones_like(self.mvar), np.ones_like(self.beta))
            union[noise_subspace(self.dynamics(seg.C_ML, seg.t0), qc)] = True
        return np.flatnonzero(union)

    def dynamics(self, c, t0):
        """F for attitude ``c`` at ``t0``, built once per segment."""
        key = (c.tobytes(), float(t0))
        if key not in self._dynamics:
            self._dynamics[key] = self.model.dynamics(c, t0)
        return self._dynamics[key]

    def segment_matrices(self, c, t0):
        """F at the segment start and the Markov noise density for attitude ``c``."""
        return self.dynamics(c, t0), markov_noise(self.model.markov_map(c), self.mvar, self.beta)

    def initial(self):
        """Factored P0."""
        c = self.scenario.C_ML
        psi = self.model.initial_map(c, 0.0)
        b = self.model.markov_map(c)[self.idx]
        return _Factored(psi, self.p_raw, (b * self.mvar) @ b.T, self.idx)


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
    """
    start = _time.perf_counter()
    run = _Run(scenario, model, only, p_raw)
    snaps = _snapshot_times(run.grid, snapshots)
    state = run.initial()
    checks = _Checks()
    rows = [state.current_variances()[None]]
    kept = {}
    n_steps = 0
    if 0.0 in snaps:
        kept[0.0] = state.covariance()[0]
    checks.check(*state.covariance(), 0.0)
    for seg in run.plan:
        f, qc = run.segment_matrices(seg.C_ML, seg.t0)
        cache = {}
        for step_run in seg.runs:
            stops = _stops(step_run.ends, snaps)
            rows += _advance(run, state, (f, qc, seg.C_ML), (step_run.t, step_run.dt), step_run.record, stops,
                             (checks, kept, snaps, progress), cache)
            n_steps += step_run.count
        if seg.next_C_ML is not None:
            state.remap(*run.model.event_map(seg.C_ML, seg.next_C_ML, seg.t1))
            checks.check(*state.covariance(), seg.t1)
            if seg.record_event:
                rows.append(state.current_variances()[None])
                if _is_snap(seg.t1, snaps) is not None:
                    kept[_is_snap(seg.t1, snaps)] = state.covariance()[0]
    variance = np.concatenate(rows)
    _check_rows(variance, run.grid)
    p_final, asym = state.covariance()
    if checks.last_time != float(run.grid[-1]):
        checks.check(p_final, asym, float(run.grid[-1]))
    diagnostics = dict(checks.summary(), n_steps=n_steps, method="factored")
    return Result(scenario, run.model.name, _display_states(run.model, scenario), run.grid, variance,
                  p_final, kept, diagnostics, run.only, _time.perf_counter() - start)


def _advance(run, state, matrices, timing, record, stops, sinks, cache):
    """Push ``len(record)`` steps of size ``dt`` from time ``t``; return recorded variance rows.

    ``stops`` are the step counts (1-based, within this run) after which the
    full covariance is assembled: PSD check, snapshot, progress report.
    """
    f, qc, c = matrices
    t, dt = timing
    checks, kept, snaps, progress = sinks
    rows = []
    s = run.idx
    if dt not in cache:
        if run.model.time_invariant:
            cache[dt] = discrete_noise(f, qc, dt)
        else:
            phi_s, q_s = discrete_noise(f[np.ix_(s, s)], qc[np.ix_(s, s)], dt)
            cache[dt] = (None, (phi_s, q_s))
    phi, qk = cache[dt]
    groups = _groups(state, phi) if run.model.time_invariant else None
    done = 0
    for stop in stops:
        k = stop - done
        rec = record[done:stop]
        if run.model.time_invariant:
            var = _lti_block(state, phi, qk, k, rec, groups)
        else:
            var = _stepwise_block(run.model, c, t + done * dt, dt, k, rec, state, *qk)
        if var is not None:
            rows.append(var)
        done = stop
        t_now = t + done * dt
        p, asym = state.covariance()
        checks.check(p, asym, t_now)
        snap = _is_snap(t_now, snaps)
        if snap is not None:
            kept[snap] = p
        if progress is not None:
            progress(t_now)
    return rows


def _groups(state, phi):
    """Column groups to push separately (one group when P_raw is not diagonal)."""
    n, c = state.psi.shape
    if state.diag_raw is None:
        return [(np.arange(n), np.arange(c))]
    return column_groups(phi, state.psi, state.diag_raw > 0)


def _group_variances(stack, rows_cov):
    """Variance contributions of one column group's stack ``(r, L, c)`` → ``(L, r)``."""
    if rows_cov.ndim == 1:
        return (stack**2 @ rows_cov).T
    return np.einsum("rlc,cd,rld->lr", stack, rows_cov, stack)


def _lti_block(state, phi, qk, k, rec, groups):
    """k equal steps of a time-invariant model by doubling; variances at the recorded steps."""
    n = state.psi.shape[0]
    every = bool(np.all(rec))
    var = np.zeros((n, int(np.count_nonzero(rec))))  # transposed: rows are states
    for rows, cols in groups:
        sub = np.ix_(rows, cols)
        stack = _doubling_psi(phi[np.ix_(rows, rows)], state.psi[sub], k)
        if var.shape[1]:
            cov = state.diag_raw[cols] if state.diag_raw is not None else state.p_raw[np.ix_(cols, cols)]
            var[rows] += _group_variances(stack if every else stack[:, rec], cov).T
        state.psi[sub] = stack[:, -1]
    s = state.idx
    m_stack = _doubling_m(phi[np.ix_(s, s)], qk[np.ix_(s, s)], state.m, k)
    diag = np.diagonal(m_stack, axis1=1, axis2=2)
    var[s] += (diag if every else diag[rec]).T
    state.m = 0.5 * (m_stack[-1] + m_stack[-1].T)
    return var.T if var.shape[1] else None


def _stepwise_block(model, c, t, dt, k, rec, state, phi_s, q_s):
    """k steps of a time-varying model: Ψ by each step's Φ, M on its time-invariant subspace."""
    n, cc = state.psi.shape
    psi_stack = np.empty((n, k, cc))
    psi = state.psi
    for j in range(k):
        psi = model.transition(c, t + j * dt, dt) @ psi
        psi_stack[:, j] = psi
    m_stack = _doubling_m(phi_s, q_s, state.m, k)
    var = state.variances(psi_stack[:, rec], m_stack[rec]) if np.any(rec) else None
    state.psi = np.ascontiguousarray(psi)
    state.m = 0.5 * (m_stack[-1] + m_stack[-1].T)
    return var


def _snapshot_times(grid, snapshots):
    """Requested snapshot times, each moved to the nearest output time."""
    out = []
    for t in snapshots:
        t = float(t)
        if not 0.0 <= t <= grid[-1] + 1e-9:
            raise ValueError(f"snapshot time {t:g} s is outside the run (0 to {grid[-1]:g} s)")
        out.append(float(grid[np.argmin(np.abs(grid - t))]))
    return tuple(sorted(set(out)))


def _is_snap(t, snaps):
    """The snapshot time equal to ``t`` (to 1 µs), or None."""
    for s in snaps:
        if abs(s - t) <= 1e-6:
            return s
    return None


def _stops(ends, snaps):
    """Step counts in a run after which the full state is needed."""
    count = len(ends)
    stops = set(range(CHUNK, count, CHUNK)) | {count}
    for s in snaps:
        hit = np.flatnonzero(np.abs(ends - s) <= 1e-6)
        stops.update(int(h) + 1 for h in hit)
    return sorted(stops)


def _check_rows(variance, grid, floor=None):
    """Every recorded variance finite and non-negative, one row per output time."""
    if variance.shape[0] != grid.shape[0]:
        raise AssertionError(f"recorded {variance.shape[0]} rows for {grid.shape[0]} output times")
    peak = np.max(np.abs(variance), axis=0) if np.all(np.isfinite(variance)) else np.inf
    if floor is not None:
        peak = np.maximum(peak, floor)
    bad = ~np.isfinite(variance) | (variance < -PSD_TOLERANCE * peak)
    if np.any(bad):
        k = int(np.argwhere(bad)[0][0])
        raise CovarianceError(float(grid[k]), "non-finite or negative variance")


def _display_states(model, scenario):
    """The model's states, with the navigation display units the scenario asks for."""
    from ..states import N_NAV, nav_states

    return nav_states(scenario.output_units) + tuple(model.states[N_NAV:])


def propagate_direct(scenario, model=None, only=None, p_raw=None):
    """Reference propagation: ``P ← Φ P Φᵀ + Q_k`` on the augmented state, step by step.

    The plain textbook loop of Eqs. (3.3-4)–(3.3-6), on ``z = [x; r]`` so that
    attitude changes remap exactly (``P_z ← T P_z Tᵀ``). It is slower than
    :func:`propagate` and exists to check it.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    model : str, optional
        Model name; default the scenario's.
    only : str or iterable of str, optional
        Keep only these sources.
    p_raw : ndarray, shape (29, 29), optional
        Raw-constant covariance.

    Returns
    -------
    Result
        Same layout as :func:`propagate`.
    """
    start = _time.perf_counter()
    run = _Run(scenario, model, only, p_raw)
    g = run.model.initial_map(scenario.C_ML, 0.0)
    n, nc = g.shape
    b = run.model.markov_map(scenario.C_ML)
    big = np.zeros((n + nc, n + nc))
    big[:n, :n] = g @ run.p_raw @ g.T + (b * run.mvar) @ b.T
    big[:n, n:] = g @ run.p_raw
    big[n:, :n] = big[:n, n:].T
    big[n:, n:] = run.p_raw
    rows = [np.diag(big)[:n].copy()]
    checks = _Checks()
    # |Ψ| σ_raw: the size of the terms each variance is summed from (cancellation floor)
    psi, sd_raw = g.copy(), np.sqrt(np.diag(run.p_raw))
    floor = np.zeros(n)
    for seg in run.plan:
        c = seg.C_ML
        f, qc = run.segment_matrices(c, seg.t0)
        cache = {}
        for step_run in seg.runs:
            t = step_run.t
            for t_end, out in zip(step_run.ends, step_run.record):
                dt = float(t_end - t)
                if run.model.time_invariant:
                    if dt not in cache:
                        cache[dt] = discrete_noise(f, qc, dt)
                    phi, qk = cache[dt]
                else:
                    phi = run.model.transition(c, t, dt)
                    qk = np.zeros((n, n))
                    s = run.idx
                    qk[np.ix_(s, s)] = discrete_noise(f[np.ix_(s, s)], qc[np.ix_(s, s)], dt)[1]
                phi_z = np.eye(n + nc)
                phi_z[:n, :n] = phi
                big = phi_z @ big @ phi_z.T
                big[:n, :n] += qk
                big = 0.5 * (big + big.T)
                psi = phi @ psi
                t = float(t_end)
                if out:
                    rows.append(np.diag(big)[:n].copy())
                    floor = np.maximum(floor, _CANCELLATION * (np.abs(psi) @ sd_raw) ** 2)
                    checks.check(big[:n, :n], 0.0, t, floor)
        if seg.next_C_ML is not None:
            t_x, t_r = run.model.event_map(c, seg.next_C_ML, seg.t1)
            t_z = np.eye(n + nc)
            t_z[:n, :n], t_z[:n, n:] = t_x, t_r
            big = t_z @ big @ t_z.T
            psi = t_x @ psi + t_r
            if seg.record_event:
                rows.append(np.diag(big)[:n].copy())
    variance = np.array(rows)
    _check_rows(variance, run.grid, floor)
    checks.check(big[:n, :n], 0.0, float(run.grid[-1]), floor)
    return Result(scenario, run.model.name, _display_states(run.model, scenario), run.grid, variance,
                  big[:n, :n], {}, dict(checks.summary(), method="direct"), run.only,
                  _time.perf_counter() - start)
