"""Identifying a navigator's error sources from its recorded navigation errors.

A run's measured errors are linear in the 29 raw constants ``r`` of
:mod:`micron_cov.sources` (the initial errors among them)::

    y_k = H Ψ(t_k) r + H m(t_k) + v_k

* ``Ψ(t) = ∂x/∂r`` is the factored propagation's sensitivity
  (:mod:`micron_cov.engine.factored`), pushed exactly as ``propagate`` and
  ``budget`` push it and remapped at every attitude change; ``H`` picks the
  navigation states the run recorded.
* ``m(t)`` is the Markov part: the six first-order Markov sources and the
  navigation errors they drive, ``m_{k+1} = Φ_s m_k + w_k`` on the noise
  subspace with the exact discrete noise ``Q`` of the step, ``m_0`` from the
  sources' steady state. It is correlated in time.
* ``v_k ~ N(0, R)``: the measurement noise of the run, white, ``R`` diagonal.

Treatment of the Markov sources: generalised least squares
    ``e_k = H m(t_k) + v_k`` is correlated noise with a state-space model, so
    its full covariance over a run is never formed. A Kalman filter of that
    noise model whitens it: its innovations are independent with covariances
    ``S_k``. The filter's gains do not depend on the data, so the same filter
    applied to every column of ``H Ψ`` gives the whitened regressors, and
    ``rows = S_k^{-1/2} (ν_y, ν_Ψ)`` turn the problem into ordinary least
    squares. This is exact generalised least squares with the Markov
    covariance (and equals the constants' part of a Kalman smoother of the
    model augmented with ``r``), at the cost of one filter pass of the
    15-state noise subspace per run. The Markov sources' own histories then
    come from a Rauch–Tung–Striebel smoother of ``m`` given the estimated
    constants (:func:`smooth_markov`).

Estimate (Bayesian, regularised least squares)
    The scenario's σ of every constant is its prior, ``r ~ N(0, P_raw)``.
    Information ``Λ = P_raw⁻¹ + J`` with the prior-free information
    ``J = Σ_k A_kᵀ A_k`` (``A_k`` the whitened regressor rows), the estimate
    ``r̂ = Λ⁻¹ Σ_k A_kᵀ w_k`` and its posterior covariance ``Λ⁻¹``. Constants
    of zero σ are held at zero (not estimated). Runs — one per attitude or
    site, or a run with attitude events — stack their rows. The instrument
    constants (20: drifts, ARO, mass unbalance, accelerometer bias and scale
    factor, altimeter bias) are the navigator's and shared by every run; the
    initial errors (9: ψ, δv, δr at t = 0) are each run's own, since every run
    starts from its own alignment (:func:`parameter_layout`).

Separability
    ``J̃ = D J D`` with ``D = diag(prior σ)`` is the information in prior units.
    An eigenvector of ``J̃`` with eigenvalue ``λ`` is a combination the runs
    reduce from its prior variance 1 to ``1/(1 + λ)``; with ``λ`` below
    :data:`SEPARATION_THRESHOLD` (the runs tell less about it than the prior
    did: its posterior σ stays above ``1/√2`` of the prior's) it is a
    combination the runs cannot separate, reported with its sources.

Model check
    ``χ² = Σ_k |w_k − A_k r̂|² + Σ_j (r̂_j/σ_j)²`` is exactly χ² distributed with
    ``N`` degrees of freedom (the number of scalar measurements) when the runs
    follow the model: it is the minimum of the regularised least-squares
    objective, which equals ``yᵀ (Σ_e + H Ψ P_raw Ψᵀ Hᵀ)⁻¹ y``. A run the model
    cannot explain gives a small p-value; it is reported, never raised.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from .. import sources as src
from ..dataframes import pandas_module
from ..discretisation import sampling_factor
from ..engine.factored import markov_start
from ..engine.runner import Consumer, Run, walk
from ..errors import ArgumentValueError, ScenarioError, shorten
from ..scenario.loader import scenario_from_dict
from ..states import N_NAV, NAV_STATES
from ..units import display_factor
from .alignment import run_start

#: The nine navigation state names, in state order.
NAV_NAMES = tuple(s.name for s in NAV_STATES)

__all__ = [
    "RunModel",
    "Identification",
    "SEPARATION_THRESHOLD",
    "ROUND_OFF",
    "PIVOT_TIE",
    "round_off_tolerance",
    "canonical_basis",
    "unresolved_groups",
    "CHI2_FALSE_ALARM",
    "DEFAULT_NOISE",
    "run_model",
    "run_scenario",
    "known_noise",
    "whiten",
    "solve",
    "parameter_layout",
    "PER_RUN_BLOCKS",
    "PER_RUN",
    "identify",
    "synthetic_values",
    "identified_sigma",
    "smooth_markov",
    "measurement_variances",
    "MarkovLevels",
    "markov_levels",
    "FilterHistory",
    "smooth_history",
]

#: The constants each run has its own value of: the initial errors of its alignment.
PER_RUN_BLOCKS = ("initial.psi", "initial.velocity", "initial.position")
PER_RUN = np.concatenate([np.arange(src.CONSTANT_INDEX[k].start, src.CONSTANT_INDEX[k].stop) for k in PER_RUN_BLOCKS])
#: Prior-unit information below which a combination of sources counts as not separated [-].
SEPARATION_THRESHOLD = 1.0
#: False-alarm rate of the χ² test: the probability that runs following the model are rejected [-].
CHI2_FALSE_ALARM = 0.01
#: Default 1σ measurement noise by state kind [SI: rad, m/s, m].
DEFAULT_NOISE = {"psi": 1.0 * np.pi / (180 * 3600), "dv": 0.003048, "dr": 0.3048}
#: Distance from an output time, as a fraction of the step, below which a run time is that output time [-].
GRID_TOLERANCE = 1e-6
#: Smallest weight of a source named in a combination (components of a unit vector) [-].
COMBINATION_WEIGHT = 0.2
#: Terms named for a combination with no weight of at least COMBINATION_WEIGHT [-].
SPREAD_TERMS = 3
#: Round-off tolerance of the prior-unit information's eigenvalues, in units of ``n ε λ_max`` (``n``
#: estimated parameters, ``ε`` the machine epsilon, ``λ_max`` the largest): an eigenvalue at or below
#: it is zero, and eigenvalues closer than it are one eigenvalue of a degenerate subspace [-].
ROUND_OFF = 100.0
#: Pivots of a canonical basis: residual squared norms within this fraction of the largest tie, and
#: the tie goes to the first parameter in order (well below the printed weights' 0.005) [-].
PIVOT_TIE = 1e-3


def round_off_tolerance(eigenvalues):
    """Eigenvalues of the prior-unit information at or below this are round-off: ``ROUND_OFF · n ε λ_max``.

    ``eigh``'s eigenvalues carry an error of a few ``ε λ_max``: a direction the runs do not see at
    all comes out anywhere in ``±`` that, with a sign and a basis that follow the BLAS kernel's
    order of sums, and an eigenvector is fixed only to about ``ε λ_max / gap``. Below
    ``100 n ε λ_max`` an eigenvector is not fixed against the null space to ``1/(100 n)``, a few
    parts in 10⁴ of the two printed decimals: all of that is one subspace, of information zero.
    The documented runs (29 to 641 parameters, OpenBLAS Haswell and Prescott kernels) put the
    round-off eigenvalues at up to 4.4e-15 λ_max (533 parameters; 2.2e-16 λ_max with 56), 2700
    times or more below the tolerance, and the smallest information they hold at 2.1e-10 λ_max or
    more, 300 times or more above it. Short runs hold information down to round-off (one 30-min
    level run: 1.1e-13 λ_max, below the tolerance, counted as none; two 2-hr runs at headings 0
    and 90 deg: 6e-12 λ_max, 7 times above it), so the gap is reported with every identification
    (``summary.json`` ``null_space``, the terminal's last combination line).

    Parameters
    ----------
    eigenvalues : array_like [-]
        All eigenvalues of the prior-unit information.

    Returns
    -------
    float [-]
        The tolerance (zero when there are no eigenvalues or all are zero).
    """
    lam = np.asarray(eigenvalues, float)
    if lam.size == 0:
        return 0.0
    return float(ROUND_OFF * lam.size * np.finfo(float).eps * np.max(np.abs(lam)))


def canonical_basis(vectors, tie=PIVOT_TIE):
    """The basis of a subspace fixed by the subspace alone: reduced over the parameters, unit, signs fixed.

    Pivots are chosen as in a column-pivoted QR of ``vectorsᵀ`` (a pivoted Cholesky of the projector):
    each time the parameter with the largest residual weight in the subspace (the diagonal of the
    projector, less what the pivots already chosen take), a tie within ``tie`` of the largest going
    to the first parameter in order. Those weights depend on the projector only, not on the basis
    given. The basis ``V (V[P, :])⁻¹`` then has weight 1 at its own pivot and 0 at every other pivot
    (a reduced row-echelon form of ``Vᵀ``), again a function of the subspace alone; each vector is
    scaled to unit length (its pivot weight positive) and they are sorted by pivot.

    Parameters
    ----------
    vectors : ndarray, shape (n, k)
        Any basis of the subspace (independent columns).
    tie : float [-]
        Relative tie tolerance of the residual squared weights.

    Returns
    -------
    basis : ndarray, shape (n, k)
        Unit vectors spanning the same subspace, each zero at the other vectors' pivots.
    pivots : ndarray of int, shape (k,)
        The parameter each vector leads with, ascending.
    """
    v = np.asarray(vectors, float)
    k = v.shape[1]
    if k == 0:
        return np.zeros_like(v), np.zeros(0, int)
    q = np.linalg.qr(v)[0]  # orthonormal: the residual weights below are the projector's
    res = q.copy()
    pivots = []
    for _ in range(k):
        d = np.einsum("ij,ij->i", res, res)
        d[pivots] = 0.0
        p = int(np.flatnonzero(d >= (1.0 - tie) * d.max())[0])
        pivots.append(p)
        u = res[p] / np.sqrt(d[p])
        res = res - np.outer(res @ u, u)
    pivots = np.sort(np.array(pivots))
    basis = q @ np.linalg.inv(q[pivots])
    basis /= np.linalg.norm(basis, axis=0)
    return basis, pivots


def unresolved_groups(eigenvalues, threshold):
    """The eigenvalues below the threshold, grouped into the subspaces the runs determine.

    Eigenvalues at or below :func:`round_off_tolerance` are one group, the null space (the runs hold
    no information on it); the others group where consecutive ones are closer than the tolerance (a
    degenerate eigenvalue, whose eigenvectors the round-off picks).

    Parameters
    ----------
    eigenvalues : ndarray [-]
        Eigenvalues of the prior-unit information, ascending.
    threshold : float [-]
        :data:`SEPARATION_THRESHOLD`.

    Returns
    -------
    list of (ndarray of int, bool)
        The eigenvalues' indices in each group and whether it is the null space (first if any).
    """
    lam = np.asarray(eigenvalues, float)
    tol = round_off_tolerance(lam)
    low = np.flatnonzero(lam < threshold)
    null = low[lam[low] <= tol]
    groups = [(null, True)] if null.size else []
    rest = low[lam[low] > tol]
    start = 0
    for j in range(1, rest.size + 1):
        if j == rest.size or lam[rest[j]] - lam[rest[j - 1]] > tol:
            groups.append((rest[start:j], False))
            start = j
    return groups


def measurement_variances(states, noise=None):
    """Measurement-noise variances of the recorded states.

    Parameters
    ----------
    states : sequence of str
        Navigation state names (``dr_N`` …).
    noise : mapping of str to float, optional
        1σ [SI] by state name (``dr_N``) or kind (``dr``, ``dv``, ``psi``); default :data:`DEFAULT_NOISE`.

    Returns
    -------
    ndarray, shape (len(states),) [SI²]
        R's diagonal.
    """
    noise = dict(DEFAULT_NOISE, **(noise or {}))
    return np.array([float(noise.get(s, noise[s.split("_")[0]])) ** 2 for s in states])


def run_scenario(scenario, duration, output_step=None, latitude=None, C_ML=None):
    """The scenario of one run: the navigator's errors, the run's length, site and attitude.

    Parameters
    ----------
    scenario : Scenario
        The navigator's scenario (errors, model, events).
    duration : float [s]
        The run's length; events at or after it are dropped.
    output_step : float [s], optional
        The run's sampling interval (a whole multiple of the scenario's step); default the step.
    latitude : float [rad], optional
        The run's site; default the scenario's.
    C_ML : array_like, shape (3, 3), optional
        The run's initial attitude; default the scenario's.

    Returns
    -------
    Scenario
        Rebuilt and validated from the scenario's document.
    """
    doc = {k: v for k, v in scenario.document.items()}
    time = dict(doc.get("time", {}))
    time["duration"] = f"{float(duration)!r} s"
    time["step"] = f"{float(scenario.step)!r} s"
    time.pop("output_step", None)
    if output_step is not None and abs(output_step - scenario.step) > 1e-9 * scenario.step:
        time["output_step"] = f"{float(output_step)!r} s"
    doc["time"] = time
    if latitude is not None:
        doc["site"] = dict(doc.get("site", {}), latitude=f"{float(latitude)!r} rad")
    if C_ML is not None:
        doc["attitude"] = {"C_ML": np.asarray(C_ML, float).tolist()}
    kept = [e for e, ev in zip(doc.get("events", []), scenario.events) if ev.time < duration]
    if kept:
        doc["events"] = kept
    else:
        doc.pop("events", None)
    return scenario_from_dict(doc, source=scenario.source)


@dataclass
class RunModel:
    """The linear model of one run's measurements, built from its scenario.

    Parameters
    ----------
    name : str
        The run's name.
    times : ndarray, shape (T,) [s]
        Measurement times.
    states : tuple of str
        Recorded navigation states.
    d : ndarray, shape (T, m, 29)
        ``H Ψ(t_k)``: the measurements' sensitivities to the raw constants [SI per SI].
    c : ndarray, shape (m, s)
        ``H`` on the noise subspace.
    m0 : ndarray, shape (s, s) [SI²]
        Covariance of the Markov part at t = 0.
    steps : list
        Between measurements, in order: ``("step", Φ_s, Q_s)``, ``("event", T_s)``, ``("measure", k)``.
    markov_map : ndarray, shape (T, s, 6)
        Directions of the six Markov sources on the noise subspace at each measurement (the
        case-frame accelerometer sources turn with the case at an attitude change).
    prior : ndarray, shape (29,) [SI]
        The scenario's σ of every constant.
    """

    name: str
    times: np.ndarray
    states: tuple
    d: np.ndarray
    c: np.ndarray
    m0: np.ndarray
    steps: list
    markov_map: np.ndarray
    prior: np.ndarray


class _SensitivityConsumer(Consumer):
    """Records ``Ψ``'s navigation rows at every output time and the Markov part's steps between them."""

    coarse = True

    def __init__(self, run):
        self.run = run
        c = run.scenario.C_ML
        self.psi = run.model.initial_map(c, 0.0)
        self.active = np.diag(run.p_raw) > 0  # a constant of zero σ is held at zero: its column stays zero
        self.b = run.model.markov_map(c)[run.idx][:, : src.N_REPORT_MARKOV]  # the report's Markov sources
        self.rows, self.maps = [self.psi[:N_NAV].copy()], [self.b]
        self.steps = [("measure", 0)]
        self.cache = {}

    def _keep(self, psi_nav):
        self.rows.append(psi_nav)
        self.maps.append(self.b)
        self.steps.append(("measure", len(self.rows) - 1))

    def advance(self, stretch):
        """Push Ψ through a stretch; log each coarse step's ``Φ_s``, ``Q_s`` (see :class:`Consumer`).

        Parameters
        ----------
        stretch : Stretch
            The steps.
        """
        groups, self.psi = self.transitions.push(stretch, self.psi, self.active)
        n_rec = int(np.count_nonzero(stretch.record))
        nav = np.zeros((n_rec, N_NAV, self.psi.shape[1]))
        for rows, cols, stack in groups:  # columns pushed on the rows they reach (engine/factored.py)
            on = rows < N_NAV
            if np.any(on):
                nav[np.ix_(np.arange(n_rec), rows[on], cols)] = np.transpose(stack[on], (1, 0, 2))
        noise = self._noise(stretch)
        r = 0
        for j, rec in enumerate(stretch.record):
            self.steps.append(("step",) + noise[j])
            if rec:
                self._keep(nav[r])
                r += 1

    def _noise(self, stretch):
        """``(Φ_s, Q_s)`` of every coarse step of the stretch."""
        t = self.transitions
        if not t.moving:
            key = (id(t), stretch.dt, stretch.substeps)
            if key not in self.cache:
                m = t.coarse(stretch.dt, stretch.substeps)
                self.cache[key] = (m.phi_s, m.q_s)
            return [self.cache[key]] * stretch.count
        out, phi, q, L = [], None, None, stretch.substeps
        for j, (p, qk) in enumerate(t.each_noise(stretch)):
            phi, q = (p, qk) if phi is None else (p @ phi, p @ q @ p.T + qk)
            if (j + 1) % L == 0:
                out.append((phi, 0.5 * (q + q.T)))
                phi = q = None
        return out

    def event(self, segment, t_x, t_r):
        """Attitude change: ``Ψ ← T_x Ψ + T_r``, the Markov part ``m ← T_s m``.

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
        self.steps.append(("event", t_x[np.ix_(self.run.idx, self.run.idx)]))
        self.b = self.run.model.markov_map(segment.next_C_ML)[self.run.idx][:, : src.N_REPORT_MARKOV]

    def record(self, t):
        """A measurement time right after an event.

        Parameters
        ----------
        t : float [s]
            The event time.
        """
        self._keep(self.psi[:N_NAV].copy())


def _grid_positions(grid, times, tol, name):
    """Index into the output grid of every run time (each must be one)."""
    pos = np.clip(np.searchsorted(grid, times), 0, grid.size - 1)
    left = np.clip(pos - 1, 0, grid.size - 1)
    pos = np.where(np.abs(grid[left] - times) < np.abs(grid[pos] - times), left, pos)
    off = np.abs(grid[pos] - times) > tol
    if np.any(off):
        k = int(np.flatnonzero(off)[0])
        raise ScenarioError(
            f"{name}: row {k + 1}", f"expected a time on the run's {grid[1] - grid[0]:g} s grid, got {times[k]:g} s"
        )
    return pos


def known_noise(scenario):
    """The IMU-noise keys a scenario gives (non-zero): known noise to identify, never estimated.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.

    Returns
    -------
    tuple of str
        Keys of :data:`micron_cov.sources.MARKOV_BLOCKS` after the report's two, in their order.
    """
    return tuple(b.key for b in src.MARKOV_BLOCKS[2:] if np.any(np.asarray(scenario.errors.get(b.key, 0.0)) != 0))


def run_model(scenario, times, states, name="run", model=None):
    """The sensitivities and noise model of one run's measurements.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario (:func:`run_scenario`): its output grid must hold every time.
    times : array_like, shape (T,) [s]
        Measurement times, sorted.
    states : sequence of str
        Recorded navigation states (``dr_N`` …).
    name : str
        The run's name, for messages.
    model : str, optional
        Model name; default the scenario's.

    Returns
    -------
    RunModel
        ``H Ψ`` at the times, ``H`` on the noise subspace, the Markov steps.

    Raises
    ------
    ScenarioError
        If a state is not a navigation state or a time is off the scenario's output grid.

    Notes
    -----
    IMU noise (angle, velocity and rate random walk, bias instability) is known noise of the
    Markov part, never estimated: the white noises and the walk enter each step's ``Q_s``, a bias
    instability its Markov process (steady state in ``m0``, driving noise in ``Q_s``).
    """
    states = tuple(states)
    for j, s in enumerate(states):
        if s not in NAV_NAMES:
            raise ScenarioError(
                f"{name}: column {j + 1}", f"expected a navigation state ({', '.join(NAV_NAMES)}), got {s!r}"
            )
    run = Run(scenario, model, joint0=run_start(scenario, model))
    consumer = _SensitivityConsumer(run)
    walk(run, consumer)
    times = np.asarray(times, float)
    # a run file keeps 12 significant digits: a time in hours is then off by up to ~1e-7 s
    pos = _grid_positions(run.grid, times, max(run.tol, GRID_TOLERANCE * scenario.step), name)
    keep = {int(p): k for k, p in enumerate(pos)}
    sel = np.array([NAV_NAMES.index(s) for s in states])
    psi = np.array(consumer.rows)  # (n_grid, 9, 29)
    d = psi[pos][:, sel, :]
    steps = []
    for item in consumer.steps:
        if item[0] != "measure":
            steps.append(item)
        elif item[1] in keep:
            steps.append(("measure", keep[item[1]]))
    idx = run.idx
    h = np.zeros((len(states), idx.size))
    for i, j in enumerate(sel):
        hit = np.flatnonzero(idx == j)
        if hit.size:
            h[i, hit[0]] = 1.0
    full = run.model.markov_map(scenario.C_ML)[idx]  # every noise column: a bias instability starts at σ²
    return RunModel(
        name,
        times,
        states,
        d,
        h,
        markov_start(full, run.mstart),
        steps,
        np.array(consumer.maps)[pos],
        np.sqrt(np.diag(run.p_raw)),
    )


@dataclass
class FilterHistory:
    """What the smoother needs from a filter pass over one run (T measurements, c columns).

    Parameters
    ----------
    x_pred, x_filt : ndarray, shape (T, s, c)
        Predicted and filtered estimates of the Markov part, per column.
    p_pred, p_filt : ndarray, shape (T, s, s) [SI²]
        Their covariances.
    phi : ndarray, shape (T, s, s)
        Transition of the Markov part from measurement k−1 to k (``phi[0]``: from t = 0).
    """

    x_pred: np.ndarray
    x_filt: np.ndarray
    p_pred: np.ndarray
    p_filt: np.ndarray
    phi: np.ndarray


def _filter(rm, cols, r_var):
    """Kalman filter of the Markov noise model applied to columns ``cols`` (T, m, c).

    Returns the whitened columns (T, m, c) and the :class:`FilterHistory`.
    """
    s, (n_t, _, c) = rm.c.shape[1], cols.shape
    p = rm.m0.copy()
    x = np.zeros((s, c))
    out = np.empty_like(cols)
    rmat = np.diag(r_var)
    hist = FilterHistory(
        np.empty((n_t, s, c)),
        np.empty((n_t, s, c)),
        np.empty((n_t, s, s)),
        np.empty((n_t, s, s)),
        np.empty((n_t, s, s)),
    )
    acc, eye, h = np.eye(s), np.eye(s), rm.c
    for item in rm.steps:
        kind = item[0]
        if kind != "measure":
            phi = item[1]
            x = phi @ x
            p = phi @ p @ phi.T + (item[2] if kind == "step" else 0.0)
            acc = phi @ acc
            continue
        k = item[1]
        hist.x_pred[k], hist.p_pred[k], hist.phi[k] = x, p, acc
        acc = eye
        nu = cols[k] - h @ x
        ph = p @ h.T
        sk = h @ ph + rmat
        white = np.linalg.inv(np.linalg.cholesky(0.5 * (sk + sk.T)))  # L⁻¹ with L Lᵀ = S (m × m, small)
        gain = (ph @ white.T) @ white  # P Hᵀ S⁻¹
        x = x + gain @ nu
        ikc = eye - gain @ h
        p = ikc @ p @ ikc.T + gain @ rmat @ gain.T
        p = 0.5 * (p + p.T)
        out[k] = white @ nu
        hist.x_filt[k], hist.p_filt[k] = x, p
    return out, hist


def whiten(rm, values, r_var, keep=False):
    """Whitened regressor rows and data of one run (generalised least squares by a Kalman filter).

    Parameters
    ----------
    rm : RunModel
        The run's model.
    values : ndarray, shape (T, m) or (T, m, K) [SI]
        The recorded errors (K data sets at once: the same filter whitens them all).
    r_var : ndarray, shape (m,) [SI²]
        Measurement-noise variances.
    keep : bool
        Also return the filter's history (for :func:`smooth_history`).

    Returns
    -------
    a : ndarray, shape (T·m, 29)
        Whitened sensitivities.
    w : ndarray, shape (T·m,) or (T·m, K)
        Whitened data.
    history : FilterHistory
        With ``keep``: columns the 29 sensitivities, then the data.
    """
    values = np.asarray(values, float)
    single = values.ndim == 2
    v = values[:, :, None] if single else values
    cols = np.concatenate([rm.d, v], axis=2)
    out, hist = _filter(rm, cols, np.asarray(r_var, float))
    n = out.shape[0] * out.shape[1]
    flat = out.reshape(n, -1)
    a, w = flat[:, : src.N_CONSTANTS], flat[:, src.N_CONSTANTS :]
    return (a, (w[:, 0] if single else w), hist) if keep else (a, (w[:, 0] if single else w))


@dataclass
class Identification:
    """Estimates of the raw constants from one or more runs.

    Parameters
    ----------
    names : tuple of str
        The n parameters (:func:`parameter_layout`: the 29 constants in the order of ``r`` for
        one run; the shared instrument constants, then each run's initial errors, for several).
    units : tuple of str
        Their display units.
    prior : ndarray, shape (n,) [SI]
        Prior σ (the scenario's).
    estimate : ndarray, shape (n,) [SI]
        Posterior mean (zero where the prior σ is zero).
    covariance : ndarray, shape (n, n) [SI²]
        Posterior covariance.
    information : ndarray, shape (n, n) [1/SI²]
        Prior-free information ``J`` of the runs.
    eigenvalues : ndarray [-]
        Of the prior-unit information ``D J D`` on the estimated constants, ascending.
    eigenvectors : ndarray, shape (n, n_est)
        Their unit eigenvectors in prior units (zero rows for constants not estimated).
    chi2 : float [-]
        Weighted residuals plus prior term (see the module docstring).
    dof : int
        Scalar measurements.
    chi2_residual : float [-]
        The residuals' part alone.
    runs : list of dict
        Per run: name, measurements, χ² of its whitened residuals.
    threshold : float [-]
        :data:`SEPARATION_THRESHOLD` used.
    wall_time : float [s]
        Time the identification took.
    markov : MarkovLevels or None
        The Markov sources smoothed over the runs (:func:`markov_levels`).
    source : ndarray of int
        Index in ``r`` of every parameter (:func:`parameter_layout`).
    run : ndarray of int
        Run of every parameter (-1: shared by all runs).
    """

    names: tuple
    units: tuple
    prior: np.ndarray
    estimate: np.ndarray
    covariance: np.ndarray
    information: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    chi2: float
    dof: int
    chi2_residual: float
    runs: list = field(default_factory=list)
    threshold: float = SEPARATION_THRESHOLD
    wall_time: float = 0.0
    markov: object = None
    source: np.ndarray = None
    run: np.ndarray = None

    @property
    def sigma(self):
        """Posterior σ of every parameter [SI], shape (n,)."""
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    @property
    def estimated(self):
        """Parameters with a non-zero prior σ (the ones estimated), shape (n,) of bool."""
        return self.prior > 0

    @property
    def correlation(self):
        """Posterior correlation matrix [-], shape (n, n) (zero rows for constants not estimated)."""
        s = self.sigma
        d = np.where(s > 0, s, 1.0)
        corr = self.covariance / np.outer(d, d)
        corr[s == 0] = 0.0
        corr[:, s == 0] = 0.0
        return corr

    @property
    def observable(self):
        """Whether the runs determine each constant: posterior σ below ``prior σ/√(1 + threshold)``."""
        return self.estimated & (self.sigma < self.prior / np.sqrt(1.0 + self.threshold))

    def run_estimate(self, k):
        """The 29 constants of run k as estimated: shared ones and the run's own initial errors [SI].

        Parameters
        ----------
        k : int
            The run (its position in the runs given).

        Returns
        -------
        ndarray, shape (29,) [SI]
            In the order of ``r``.
        """
        take = (self.run == -1) | (self.run == k)
        out = np.zeros(src.N_CONSTANTS)
        out[self.source[take]] = self.estimate[take]
        return out

    def p_value(self):
        """Probability of a χ² at least this large for runs that follow the model [-] (upper tail)."""
        from scipy.stats import chi2

        return float(chi2.sf(self.chi2, self.dof))

    def p_value_low(self):
        """Probability of a χ² at most this large for runs that follow the model [-] (lower tail).

        A small value says the runs fit better than the model's σ allow: the model overstates
        the errors (e.g. a scenario whose levels were inflated, or identified twice).
        """
        from scipy.stats import chi2

        return float(chi2.cdf(self.chi2, self.dof))

    def verdict(self, false_alarm=CHI2_FALSE_ALARM):
        """The two-sided χ² verdict: ``"explained"``, ``"understated"`` or ``"overstated"``.

        Parameters
        ----------
        false_alarm : float [-]
            Probability of either rejection for runs that follow the model (half in each tail).

        Returns
        -------
        str
            ``"understated"`` when χ² is in the upper ``false_alarm/2`` tail (the runs miss the
            model by more than its σ), ``"overstated"`` in the lower tail, else ``"explained"``.
        """
        if self.p_value() < false_alarm / 2:
            return "understated"
        if self.p_value_low() < false_alarm / 2:
            return "overstated"
        return "explained"

    def explained(self, false_alarm=CHI2_FALSE_ALARM):
        """Whether the two-sided χ² test accepts the model at the given false-alarm rate.

        Parameters
        ----------
        false_alarm : float [-]
            Probability of rejecting runs that follow the model (half in each tail).

        Returns
        -------
        bool
            True when :meth:`verdict` is ``"explained"``.
        """
        return self.verdict(false_alarm) == "explained"

    @property
    def round_off(self):
        """Eigenvalues at or below this are zero to round-off (:func:`round_off_tolerance`) [-]."""
        return round_off_tolerance(self.eigenvalues)

    def combinations(self):
        """The combinations the runs cannot separate, in a canonical form fixed by the sources.

        The eigenvectors with eigenvalue below the threshold span what the runs leave unresolved.
        Where eigenvalues are degenerate — the null space, every eigenvalue at or below
        :attr:`round_off`, and any closer together than it — the eigenvectors are one basis among
        many, picked by round-off; that subspace is reported in :func:`canonical_basis` form instead
        (each combination led by its own source, with zero weight on the others' leading sources).
        An eigenvector of a distinct eigenvalue is kept, its largest weight (the first parameter of
        a tie) positive. Order: the null space first, then by eigenvalue, within a group by leading
        source.

        Returns
        -------
        list of dict
            ``eigenvalue`` [-] (the combination's information ``vᵀ J̃ v``; 0 in the null space),
            ``below_round_off`` (in the null space), ``posterior_ratio`` (the combination's posterior
            σ over its prior σ), ``leading`` (its leading source), ``vector`` (the unit vector of
            weights over all parameters, zero for those not estimated) and ``terms``: ``(source,
            weight)``, the leading source first, then those with ``|weight| ≥``
            :data:`COMBINATION_WEIGHT`, largest first (equal printed weights in parameter order), of
            the combination ``Σ weight · r_j / σ_j`` (prior units); a combination with no weight that
            large (spread over many runs' initial errors) lists its :data:`SPREAD_TERMS` largest.
        """
        out = []
        lam_all = np.asarray(self.eigenvalues, float)
        for group, null in unresolved_groups(lam_all, self.threshold):
            lam = lam_all[group]
            basis, pivots = canonical_basis(self.eigenvectors[:, group])
            coeff = self.eigenvectors[:, group].T @ basis  # (group, k): each vector on the group's eigenvectors
            coeff = coeff**2 / np.maximum((coeff**2).sum(axis=0), np.finfo(float).tiny)
            for j, p in enumerate(pivots):
                vec = basis[:, j]
                if null:  # no information: the prior's σ, exactly
                    info, ratio = 0.0, 1.0
                else:
                    info = float(coeff[:, j] @ lam)
                    ratio = float(np.sqrt(coeff[:, j] @ (1.0 / (1.0 + np.maximum(lam, 0.0)))))
                out.append(
                    {
                        "eigenvalue": info,
                        "below_round_off": bool(null),
                        "posterior_ratio": ratio,
                        "leading": self.names[p],
                        "vector": vec,
                        "terms": self._terms(vec, int(p)),
                    }
                )
        return out

    def _terms(self, vec, lead):
        """``(source, weight)`` of a combination: its leading source, then the large weights, largest first."""
        shown = np.round(np.abs(vec), 2)
        order = [i for i in np.lexsort((np.arange(vec.size), -shown)) if i != lead]
        big = [i for i in order if abs(vec[i]) >= COMBINATION_WEIGHT]
        if abs(vec[lead]) < COMBINATION_WEIGHT and not big:  # spread thinly over many runs' initial errors
            big = order[: SPREAD_TERMS - 1]
        return [(self.names[i], float(vec[i])) for i in [lead] + big]

    def to_dataframe(self, display=True):
        """The estimates table (``estimates.csv``) as a pandas DataFrame, one row per parameter.

        Parameters
        ----------
        display : bool
            Values in each parameter's display unit (True, with a ``unit`` column) or SI.

        Returns
        -------
        pandas.DataFrame
            Indexed by ``parameter`` (:attr:`names`: the raw constant, ``source@run`` for a run's
            own initial error when several runs are identified together), then the six Markov
            sources (when smoothed). Columns ``source``, ``run`` (the run's name for its own
            initial error, else empty), ``kind`` (``constant`` or ``markov``), ``unit`` (display
            only), ``prior_sigma``, ``estimate``, ``posterior_sigma``, ``rms_given_runs``
            (``√(estimate² + σ²)``) and ``observable``; a Markov source's estimate is the time-RMS of
            its smoothed history, its σ the time-RMS of the smoothed σ, ``observable`` whether
            the runs resolve it.
        """
        pd = pandas_module("Identification.to_dataframe()")
        raw = tuple(s for b in src.CONSTANT_BLOCKS for s in b.names)
        run_names = [r["name"] for r in self.runs]
        rows = []
        for i, unit in enumerate(self.units):
            f = display_factor(unit) if display else 1.0
            rows.append(
                {
                    "parameter": self.names[i],
                    "source": raw[self.source[i]],
                    "run": run_names[self.run[i]] if self.run[i] >= 0 else "",
                    "kind": "constant",
                    "unit": unit,
                    "prior_sigma": self.prior[i] / f,
                    "estimate": self.estimate[i] / f,
                    "posterior_sigma": self.sigma[i] / f,
                    "rms_given_runs": float(np.hypot(self.estimate[i], self.sigma[i])) / f,
                    "observable": bool(self.observable[i]),
                }
            )
        mk = self.markov
        if mk is not None:
            for i, (name, unit) in enumerate(zip(mk.names, mk.units)):
                f = display_factor(unit) if display else 1.0
                rows.append(
                    {
                        "parameter": name,
                        "source": name,
                        "run": "",
                        "kind": "markov",
                        "unit": unit,
                        "prior_sigma": mk.prior[i] / f,
                        "estimate": mk.rms[i] / f,
                        "posterior_sigma": mk.sigma[i] / f,
                        "rms_given_runs": mk.level[i] / f,
                        "observable": bool(mk.resolved[i]),
                    }
                )
        frame = pd.DataFrame(rows).set_index("parameter")
        return frame if display else frame.drop(columns="unit")

    def correlation_dataframe(self):
        """The posterior correlations (``correlations.csv``) as a pandas DataFrame.

        Returns
        -------
        pandas.DataFrame
            :attr:`correlation` [-] with the parameter names as index and columns.
        """
        pd = pandas_module("Identification.correlation_dataframe()")
        names = pd.Index(list(self.names), name="parameter")
        return pd.DataFrame(self.correlation, index=names, columns=list(self.names))


def parameter_layout(run_names):
    """Where each run's 29 constants sit in the vector the runs estimate together.

    The instrument constants are the navigator's, shared by all runs; the initial
    errors (:data:`PER_RUN_BLOCKS`) are each run's own (every run has its own
    alignment). One run keeps the order of ``r``; several put the shared constants
    first, then each run's initial errors, named ``source@run``.

    Parameters
    ----------
    run_names : sequence of str
        The runs.

    Returns
    -------
    columns : list of ndarray of int, shape (29,)
        Per run, the position of each of its constants in the joint vector.
    names : tuple of str
        Name of every joint parameter.
    source : ndarray of int
        Index in ``r`` (0 … 28) of every joint parameter.
    run : ndarray of int
        Run of every joint parameter (-1: shared).
    """
    all_names = tuple(s for b in src.CONSTANT_BLOCKS for s in b.names)
    if len(run_names) == 1:
        return [np.arange(src.N_CONSTANTS)], all_names, np.arange(src.N_CONSTANTS), np.full(src.N_CONSTANTS, -1)
    shared = np.setdiff1d(np.arange(src.N_CONSTANTS), PER_RUN)
    source = list(shared)
    run = [-1] * shared.size
    names = [all_names[i] for i in shared]
    columns = []
    for k, rn in enumerate(run_names):
        col = np.empty(src.N_CONSTANTS, int)
        col[shared] = np.arange(shared.size)
        col[PER_RUN] = len(source) + np.arange(PER_RUN.size)
        source += list(PER_RUN)
        run += [k] * PER_RUN.size
        names += [f"{all_names[i]}@{rn}" for i in PER_RUN]
        columns.append(col)
    return columns, tuple(names), np.array(source), np.array(run)


def solve(rows, prior, threshold=SEPARATION_THRESHOLD):
    """Regularised least squares on stacked whitened rows.

    Parameters
    ----------
    rows : list of (ndarray, ndarray, str)
        ``(a, w, name)`` per run from :func:`whiten`: a (N_i, 29), w (N_i,).
    prior : ndarray, shape (29,) [SI]
        Prior σ of every constant (zero: held at zero).
    threshold : float [-]
        Prior-unit information below which a combination is not separated.

    Returns
    -------
    Identification
        Estimates, posterior covariance, separability and the χ² test, over the joint
        parameters of :func:`parameter_layout`.
    """
    columns, names, source, run = parameter_layout([r[2] for r in rows])
    prior = np.asarray(prior, float)[source]
    est = np.flatnonzero(prior > 0)
    n = prior.size
    j_full = np.zeros((n, n))
    b = np.zeros(n)
    for (a, w, _), col in zip(rows, columns):
        j_full[np.ix_(col, col)] += a.T @ a
        b[col] += a.T @ w
    d = prior[est]
    jt = d[:, None] * j_full[np.ix_(est, est)] * d[None, :]  # prior units
    cho = np.linalg.cholesky(jt + np.eye(est.size))
    u = np.linalg.solve(cho.T, np.linalg.solve(cho, d * b[est]))
    cov_u = np.linalg.solve(cho.T, np.linalg.solve(cho, np.eye(est.size)))
    estimate = np.zeros(n)
    estimate[est] = d * u
    cov = np.zeros((n, n))
    cov[np.ix_(est, est)] = d[:, None] * cov_u * d[None, :]
    runs, chi2_res, dof = [], 0.0, 0
    for (a, w, name), col in zip(rows, columns):
        res = w - a @ estimate[col]
        c = float(res @ res)
        runs.append({"name": name, "measurements": int(w.size), "chi2": c})
        chi2_res += c
        dof += int(w.size)
    lam, vec = np.linalg.eigh(0.5 * (jt + jt.T))
    vectors = np.zeros((n, est.size))
    vectors[est] = vec
    units = tuple(b_.unit for b_ in src.CONSTANT_BLOCKS for _ in b_.names)
    return Identification(
        names,
        tuple(units[i] for i in source),
        prior,
        estimate,
        0.5 * (cov + cov.T),
        j_full,
        lam,
        vectors,
        chi2_res + float(u @ u),
        dof,
        chi2_res,
        runs,
        threshold,
        source=source,
        run=run,
    )


def identify(runs, noise=None, model=None, threshold=SEPARATION_THRESHOLD):
    """Estimate the raw constants from runs, each with the scenario of its attitude, site and length.

    Parameters
    ----------
    runs : sequence of (Scenario, RunRecord-like)
        Each run's scenario (:func:`run_scenario`) and its record: ``name``, ``times`` [s],
        ``states`` (navigation state names) and ``values`` (T, m) [SI].
    noise : mapping of str to float, optional
        Measurement-noise 1σ [SI] by state or kind (:func:`measurement_variances`).
    model : str, optional
        Model name; default each scenario's.
    threshold : float [-]
        Prior-unit information below which a combination is not separated.

    Returns
    -------
    Identification
        The estimates of all runs together.
    """
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float)) or not 0 < threshold < math.inf:
        raise ArgumentValueError(f"threshold must be a finite number above 0, got {shorten(repr(threshold))}")
    start = _time.perf_counter()
    rows, models, prior = [], [], None
    for scenario, record in runs:
        rm = run_model(scenario, record.times, record.states, record.name, model)
        r_var = measurement_variances(rm.states, noise)
        a, w, hist = whiten(rm, record.values, r_var, keep=True)
        rows.append((a, w, record.name))
        models.append((rm, hist))
        prior = rm.prior if prior is None else prior
    result = solve(rows, prior, threshold=threshold)
    result.markov = markov_levels(models, [result.run_estimate(k) for k in range(len(models))], runs[0][0])
    result.wall_time = _time.perf_counter() - start
    return result


@dataclass
class MarkovLevels:
    """The six Markov sources as the runs' smoother sees them.

    Parameters
    ----------
    names, units : tuple of str
        Source names and display units.
    prior : ndarray, shape (6,) [SI]
        The scenario's steady-state σ.
    rms : ndarray, shape (6,) [SI]
        Time-RMS over all runs of the smoothed history.
    sigma : ndarray, shape (6,) [SI]
        Time-RMS of the smoothed σ.
    level : ndarray, shape (6,) [SI]
        ``√(mean(x̂² + σ²))`` = ``√E[x² | runs]`` averaged over the runs' times: the variance
        update of one expectation-maximisation step from the prior (the prior itself where
        the runs resolve nothing).
    """

    names: tuple
    units: tuple
    prior: np.ndarray
    rms: np.ndarray
    sigma: np.ndarray
    level: np.ndarray

    @property
    def resolved(self):
        """Whether the runs resolve each source's history: smoothed σ below ``prior/√2``."""
        return (self.prior > 0) & (self.sigma < self.prior / np.sqrt(2.0))


def markov_levels(models, estimate, scenario):
    """Smooth every run's Markov sources given the constants and pool them (:class:`MarkovLevels`).

    Parameters
    ----------
    models : list of (RunModel, FilterHistory)
        Each run's model and its filter pass (:func:`whiten` with ``keep``).
    estimate : list of ndarray, shape (29,) [SI]
        Each run's constants as estimated (:meth:`Identification.run_estimate`).
    scenario : Scenario
        For the Markov sources' names and prior σ.

    Returns
    -------
    MarkovLevels
        Pooled over all runs' measurement times.
    """
    sources = src.markov_sources(scenario)[: src.N_REPORT_MARKOV]
    prior = np.array([s.sigma for s in sources])
    sq, var, n = np.zeros(prior.size), np.zeros(prior.size), 0
    for (rm, hist), r_hat in zip(models, estimate):
        mean, sigma = smooth_history(rm, hist, np.append(-np.asarray(r_hat, float), 1.0))
        sq += (mean**2).sum(axis=0)
        var += (sigma**2).sum(axis=0)
        n += mean.shape[0]
    live = prior > 0
    rms = np.where(live, np.sqrt(sq / n), 0.0)
    sig = np.where(live, np.sqrt(var / n), 0.0)
    return MarkovLevels(
        tuple(s.name for s in sources), tuple(s.unit for s in sources), prior, rms, sig, np.hypot(rms, sig)
    )


def synthetic_values(rm, r, r_var, rng, count=None, with_markov=False):
    """Measurements of a run made from the model: ``H Ψ r + H m + v`` with sampled Markov part and noise.

    Parameters
    ----------
    rm : RunModel
        The run's model.
    r : ndarray, shape (29,) or (29, K) [SI]
        Injected constants (K sets).
    r_var : ndarray, shape (m,) [SI²]
        Measurement-noise variances.
    rng : numpy.random.Generator
        Random stream.
    count : int, optional
        Data sets K when ``r`` is one vector shared by all (default: as many as ``r`` has columns).
    with_markov : bool
        Also return the sampled Markov sources.

    Returns
    -------
    values : ndarray, shape (T, m) or (T, m, K) [SI]
        Recorded errors.
    markov : ndarray, shape (T, 6) or (T, 6, K) [SI]
        The six Markov sources at the measurement times (with ``with_markov``).
    """
    r = np.asarray(r, float)
    single = r.ndim == 1 and count is None
    r2 = r[:, None] if r.ndim == 1 else r
    k = r2.shape[1] if count is None else count
    if r2.shape[1] != k:
        r2 = np.repeat(r2, k, axis=1)
    s = rm.c.shape[1]
    x = sampling_factor(rm.m0, 1e-15, None)
    m = x @ rng.standard_normal((x.shape[1], k)) if x.shape[1] else np.zeros((s, k))
    factors = {}
    out = np.einsum("tmc,ck->tmk", rm.d, r2)
    truth = np.zeros((out.shape[0], rm.markov_map.shape[2], k))
    pinvs = np.linalg.pinv(rm.markov_map)
    sd = np.sqrt(np.asarray(r_var, float))
    for item in rm.steps:
        if item[0] == "step":
            key = id(item[2])
            if key not in factors:
                factors[key] = sampling_factor(item[2], 1e-15, None)
            f = factors[key]
            m = item[1] @ m + (f @ rng.standard_normal((f.shape[1], k)) if f.shape[1] else 0.0)
        elif item[0] == "event":
            m = item[1] @ m
        else:
            out[item[1]] += rm.c @ m + sd[:, None] * rng.standard_normal((sd.size, k))
            truth[item[1]] = pinvs[item[1]] @ m
    if single:
        out, truth = out[:, :, 0], truth[:, :, 0]
    return (out, truth) if with_markov else out


def smooth_markov(rm, values, r_var, estimate):
    """Rauch–Tung–Striebel smoothed Markov sources of one run, given the estimated constants.

    Parameters
    ----------
    rm : RunModel
        The run's model.
    values : ndarray, shape (T, m) [SI]
        Recorded errors.
    r_var : ndarray, shape (m,) [SI²]
        Measurement-noise variances.
    estimate : ndarray, shape (29,) [SI]
        The constants' estimates.

    Returns
    -------
    mean : ndarray, shape (T, 6) [SI]
        Smoothed value of each Markov source at each measurement time.
    sigma : ndarray, shape (T, 6) [SI]
        Their smoothed σ.
    """
    _, _, hist = whiten(rm, values, r_var, keep=True)
    return smooth_history(rm, hist, np.append(-np.asarray(estimate, float), 1.0))


def smooth_history(rm, hist, coefficients):
    """The RTS smoother over a filter pass, for the data column ``Σ_j coefficients_j · column_j``.

    The filter is linear in its columns, so the estimates of the Markov part for
    data ``y − HΨ r̂`` are those of the columns combined with ``(−r̂, 1)``; the
    smoother's gains do not depend on the data, so K combinations are smoothed at once.

    Parameters
    ----------
    rm : RunModel
        The run's model.
    hist : FilterHistory
        From :func:`whiten` with ``keep``.
    coefficients : ndarray, shape (c,) or (c, K)
        Weights of the columns (K data sets).

    Returns
    -------
    mean : ndarray, shape (T, 6) or (T, 6, K) [SI]
        Smoothed Markov sources.
    sigma : ndarray, shape (T, 6) [SI]
        Their smoothed σ (the same for every data set).
    """
    coefficients = np.asarray(coefficients, float)
    xf = hist.x_filt @ coefficients
    xp = hist.x_pred @ coefficients
    pinvs = np.linalg.pinv(rm.markov_map)  # (T, 6, s)
    n_t = xf.shape[0]
    xs, ps = xf[-1], hist.p_filt[-1]
    means = np.empty((n_t, pinvs.shape[1]) + xf.shape[2:])
    variances = np.empty((n_t, pinvs.shape[1]))
    means[-1] = pinvs[-1] @ xs
    variances[-1] = np.einsum("ij,jk,ik->i", pinvs[-1], ps, pinvs[-1])
    for k in range(n_t - 2, -1, -1):
        pf, pp, phi = hist.p_filt[k], hist.p_pred[k + 1], hist.phi[k + 1]
        rhs = phi @ pf
        try:
            g = np.linalg.solve(pp, rhs).T
        except np.linalg.LinAlgError:
            g = np.linalg.lstsq(pp, rhs, rcond=1e-12)[0].T
        xs = xf[k] + g @ (xs - xp[k + 1])
        ps = pf + g @ (ps - pp) @ g.T
        ps = 0.5 * (ps + ps.T)
        means[k] = pinvs[k] @ xs
        variances[k] = np.einsum("ij,jk,ik->i", pinvs[k], ps, pinvs[k])
    return means, np.sqrt(np.maximum(variances, 0.0))


def identified_sigma(result):
    """Error level of every raw constant for the identified scenario: ``√E[r_j² | runs]`` [SI].

    ``E[r_j² | runs] = r̂_j² + σ_j²`` (estimate and posterior σ): the RMS of the
    source given the runs, which covers both the value the runs found and what
    they left uncertain (an unobservable source keeps about its prior σ). An
    initial error, each run's own, takes the mean of ``r̂² + σ²`` over the runs.

    Parameters
    ----------
    result : Identification
        From :func:`identify` or :func:`solve`.

    Returns
    -------
    ndarray, shape (29,) [SI]
        The levels (zero where the prior σ was zero).
    """
    second = result.estimate**2 + result.sigma**2
    total = np.bincount(result.source, weights=second, minlength=src.N_CONSTANTS)
    count = np.bincount(result.source, minlength=src.N_CONSTANTS)
    return np.sqrt(total / np.maximum(count, 1))
