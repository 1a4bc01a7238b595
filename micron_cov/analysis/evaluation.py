"""Evaluation of navigation runs as Chapter 4 did it, and the same figures predicted from the error model.

Per run (signed errors e(t) at sample times t_0 < … < t_{N−1}, T = t_{N−1} − t_0):

radial error rate
    the slope b of the least-squares straight line ``r ≈ a + b t`` (with intercept) through the
    radial position error ``r = √(δr_N² + δr_E²)`` at the samples (every sample weighted alike):
    ``b = Σ (t_i − t̄)(r_i − r̄) / Σ (t_i − t̄)²``. Beside it the slope through the origin at the
    first sample, ``b_0 = Σ τ_i r_i / Σ τ_i²`` with ``τ = t − t_0``.
time RMS
    ``√( (1/T) ∫ e² dt )``, the integral by the trapezoidal rule over the samples; per axis for the
    velocity (N, E), for the vertical velocity (D) and for the tilts ψ_N, ψ_E.
initial azimuth error
    the run's ``initial_azimuth_error`` metadata, else ψ_D at its first sample, else none.

Over runs:

CEP rate
    the median of the radial error rates (``numpy.median``: the mean of the two middle values
    when the number of runs is even): half the runs grow slower.
68th percentile (the report's "1σ … 68 % of the time the system accuracy will equal or better")
    the smallest value that at least 68 % of the values do not exceed: the order statistic
    ``x_(k)``, ``k = ⌈0.68 n⌉`` (numpy's ``method="inverted_cdf"``), of the per-axis velocity time
    RMS pooled over runs and both axes (2n values), likewise of the tilts, the vertical velocity
    and the magnitude of the initial azimuth error.

Prediction samples N error histories of the scenario's linear model exactly as
:func:`micron_cov.analysis.montecarlo.monte_carlo` does (the same random streams: a seed gives the
same histories, whose RMS is that command's ensemble RMS) and evaluates each like a run. The
sampling spread of a campaign of M runs is the 5–95 % range of a statistic over campaigns of M
runs drawn (with replacement) from the N samples; for the median also the order-statistic
interval: the sample median of M runs is ``F⁻¹(U)`` with ``U ~ Beta((M+1)/2, (M+1)/2)`` (exact
for odd M, the continuous middle for even M), F the predicted distribution.

Every function here computes; reading and writing is in :mod:`micron_cov.scenario.run_file` and
:mod:`micron_cov.output.evaluation_files`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..dataframes import label, pandas_module
from ..engine.plan import output_grid
from ..engine.runner import Run
from ..errors import ArgumentValueError, ScenarioError, require_seed, shorten
from ..resources import Estimate, campaign_estimate, propagate_estimate, require_fit
from ..states import N_NAV, NAV_STATES
from ..units import ARCMIN, FT, HR, NM
from .alignment import run_start
from .montecarlo import (
    BLOCK,
    Sampler,
    StepCache,
    handoff_factors,
    initial_factors,
    noise_first_order,
)
from .propagate import propagate

__all__ = [
    "radial_error",
    "line_fit",
    "origin_slope",
    "time_rms",
    "report_percentile",
    "PERCENTILE",
    "RunMetrics",
    "run_metrics",
    "history_metrics",
    "missing_states",
    "REQUIRED_STATES",
    "STATISTICS",
    "Statistic",
    "summarize",
    "Target",
    "DEFAULT_TARGETS",
    "TARGET_KEYS",
    "check_targets",
    "histograms",
    "histogram_edges",
    "histogram_values",
    "MAX_BINS",
    "BIN_RULE",
    "campaign_spread",
    "median_interval",
    "distribution_tests",
    "history_chunks",
    "sample_histories",
    "predict_metrics",
    "history_bytes",
]

#: The percentile of the "1σ" figures [-].
PERCENTILE = 0.68
#: States a run must have: the radial error rate is the point of the evaluation.
REQUIRED_STATES = ("dr_N", "dr_E")
_NAV_NAMES = tuple(s.name for s in NAV_STATES)


# --- per run -------------------------------------------------------------------------


def radial_error(dr_n, dr_e):
    """Radial (horizontal) position error.

    Parameters
    ----------
    dr_n, dr_e : array_like [m]
        North and east position errors.

    Returns
    -------
    ndarray [m]
        ``√(δr_N² + δr_E²)``.
    """
    return np.hypot(dr_n, dr_e)


def line_fit(times, values):
    """Least-squares straight line with intercept, every sample weighted alike.

    Parameters
    ----------
    times : array_like, shape (N,) [s]
        Sample times (at least two distinct).
    values : array_like, shape (..., N) [any unit]
        Samples; leading axes are separate series.

    Returns
    -------
    slope : ndarray, shape (...) [unit/s]
        ``Σ (t − t̄)(y − ȳ) / Σ (t − t̄)²``.
    intercept : ndarray, shape (...) [unit]
        ``ȳ − slope t̄`` (the line's value at t = 0).
    """
    t = np.asarray(times, float)
    y = np.asarray(values, float)
    dt = t - t.mean()
    slope = (y @ dt) / (dt @ dt)
    return slope, y.mean(axis=-1) - slope * t.mean()


def origin_slope(times, values):
    """Least-squares slope of the line through zero at the first sample.

    Parameters
    ----------
    times : array_like, shape (N,) [s]
        Sample times.
    values : array_like, shape (..., N) [any unit]
        Samples.

    Returns
    -------
    ndarray, shape (...) [unit/s]
        ``Σ τ y / Σ τ²`` with ``τ = t − t_0``.
    """
    tau = np.asarray(times, float) - float(times[0])
    return (np.asarray(values, float) @ tau) / (tau @ tau)


def time_rms(times, values):
    """Time RMS over the run, the integral of the square by the trapezoidal rule.

    Parameters
    ----------
    times : array_like, shape (N,) [s]
        Sample times.
    values : array_like, shape (..., N) [any unit]
        Samples.

    Returns
    -------
    ndarray, shape (...) [unit]
        ``√( ∫ y² dt / (t_{N−1} − t_0) )``.
    """
    t = np.asarray(times, float)
    sq = np.square(np.asarray(values, float))
    w = np.empty_like(t)  # trapezoid weights
    w[0], w[-1] = 0.5 * (t[1] - t[0]), 0.5 * (t[-1] - t[-2])
    w[1:-1] = 0.5 * (t[2:] - t[:-2])
    return np.sqrt((sq @ w) / (t[-1] - t[0]))


def report_percentile(values, q=PERCENTILE):
    """The smallest value that a fraction ``q`` of the values do not exceed: ``x_(⌈q n⌉)``.

    Parameters
    ----------
    values : array_like [any unit]
        Values; NaN (no data) are left out.
    q : float [-]
        Fraction in (0, 1].

    Returns
    -------
    float [unit]
        The ``⌈q n⌉``-th smallest value (numpy's ``inverted_cdf``); NaN when there is no value.
    """
    v = np.sort(np.asarray(values, float).ravel())
    v = v[~np.isnan(v)]
    if v.size == 0:
        return math.nan
    k = max(1, math.ceil(q * v.size - 1e-9))  # 1e-9: 0.68 * 25 is 17.000000000000004 in floating point
    return float(v[k - 1])


@dataclass(frozen=True)
class RunMetrics:
    """The metrics of a set of runs, one entry per run, SI; NaN where a run lacks the data.

    Parameters
    ----------
    names : tuple of str
        Run names.
    run_types : tuple of str
        Test types (run-file ``type``).
    groups : tuple of str
        Symbol classes of Figs. 4.2-1/4.2-2.
    radial_rate : ndarray, shape (m,) [m/s]
        Slope of the line with intercept through the radial error.
    radial_rate_origin : ndarray, shape (m,) [m/s]
        Slope through the origin at the first sample.
    velocity : ndarray, shape (m, 2) [m/s]
        Time RMS of δv_N, δv_E.
    vertical_velocity : ndarray, shape (m,) [m/s]
        Time RMS of δv_D.
    tilt : ndarray, shape (m, 2) [rad]
        Time RMS of ψ_N, ψ_E.
    initial_azimuth : ndarray, shape (m,) [rad]
        Signed initial azimuth error.
    duration : ndarray, shape (m,) [s]
        Span of the samples.
    """

    names: tuple
    run_types: tuple
    groups: tuple
    radial_rate: np.ndarray
    radial_rate_origin: np.ndarray
    velocity: np.ndarray
    vertical_velocity: np.ndarray
    tilt: np.ndarray
    initial_azimuth: np.ndarray
    duration: np.ndarray

    def __len__(self):
        return len(self.names)

    @staticmethod
    def concatenate(parts):
        """Join metrics of several sets of runs, in order.

        Parameters
        ----------
        parts : sequence of RunMetrics
            The sets.

        Returns
        -------
        RunMetrics
            All runs.
        """
        return RunMetrics(
            *(sum((getattr(p, f) for p in parts), ()) for f in ("names", "run_types", "groups")),
            *(
                np.concatenate([getattr(p, f) for p in parts])
                for f in (
                    "radial_rate",
                    "radial_rate_origin",
                    "velocity",
                    "vertical_velocity",
                    "tilt",
                    "initial_azimuth",
                    "duration",
                )
            ),
        )

    def to_dataframe(self, display=True):
        """One row per run, the columns of ``metrics.csv``, as a pandas DataFrame.

        Parameters
        ----------
        display : bool
            Columns ``NAME [UNIT]`` in the units of ``metrics.csv`` (True: nm/hr, ft/s, arcmin,
            hr) or SI with bare names (m/s, rad, s).

        Returns
        -------
        pandas.DataFrame
            Indexed by ``run``; ``radial_error_rate``, ``velocity_time_rms_N``,
            ``velocity_time_rms_E``, ``radial_error_rate_origin``, ``vertical_velocity_time_rms``,
            ``tilt_time_rms_N``, ``tilt_time_rms_E``, ``initial_azimuth_error`` (signed),
            ``duration``, then ``type`` and ``group``; NaN where a run lacks the data.
        """
        pd = pandas_module("RunMetrics.to_dataframe()")
        rate = NM / HR
        columns = (
            ("radial_error_rate", "nm/hr", rate, self.radial_rate),
            ("velocity_time_rms_N", "ft/s", FT, self.velocity[:, 0]),
            ("velocity_time_rms_E", "ft/s", FT, self.velocity[:, 1]),
            ("radial_error_rate_origin", "nm/hr", rate, self.radial_rate_origin),
            ("vertical_velocity_time_rms", "ft/s", FT, self.vertical_velocity),
            ("tilt_time_rms_N", "arcmin", ARCMIN, self.tilt[:, 0]),
            ("tilt_time_rms_E", "arcmin", ARCMIN, self.tilt[:, 1]),
            ("initial_azimuth_error", "arcmin", ARCMIN, self.initial_azimuth),
            ("duration", "hr", HR, self.duration),
        )
        data = {
            label(name, unit, display): np.asarray(values, float) / (factor if display else 1.0)
            for name, unit, factor, values in columns
        }
        data["type"], data["group"] = list(self.run_types), list(self.groups)
        return pd.DataFrame(data, index=pd.Index(list(self.names), name="run"))

    def summary_dataframe(self, targets=None, display=True):
        """The figures over the runs beside their targets (what ``evaluate`` prints), as a pandas DataFrame.

        Parameters
        ----------
        targets : sequence of Target, optional
            The targets; default :data:`DEFAULT_TARGETS` (Table 4.1-1).
        display : bool
            Values in each figure's display unit (True, with a ``unit`` column) or SI.

        Returns
        -------
        pandas.DataFrame
            Indexed by ``statistic`` (:data:`STATISTICS` keys, ``cep_rate`` …); columns
            ``label``, ``unit`` (display only), ``value``, ``target`` (the bound, NaN where no
            target bounds the figure) and ``pass`` (True, False, or None without a target or a
            finite value).
        """
        pd = pandas_module("RunMetrics.summary_dataframe()")
        summary = summarize(self)
        bound = {r["statistic"]: r for r in check_targets(summary, DEFAULT_TARGETS if targets is None else targets)}
        rows = []
        for s in STATISTICS:
            f = s.factor if display else 1.0
            row = bound.get(s.key)
            limit = math.nan if row is None else row["limit"] * s.factor / f
            rows.append(
                {
                    "statistic": s.key,
                    "label": s.label,
                    "unit": s.unit,
                    "value": summary[s.key] / f,
                    "target": limit,
                    "pass": None if row is None else row["pass"],
                }
            )
        frame = pd.DataFrame(rows).set_index("statistic")
        return frame if display else frame.drop(columns="unit")


def missing_states(record):
    """The states of :data:`REQUIRED_STATES` a run lacks.

    Parameters
    ----------
    record : RunRecord
        A run.

    Returns
    -------
    list of str
        Empty when the run can be evaluated.
    """
    return [s for s in REQUIRED_STATES if s not in record.states]


def _column_or_nan(record, state):
    col = record.column(state)
    return np.full(record.times.size, np.nan) if col is None else col


def run_metrics(records):
    """Evaluate recorded runs.

    Parameters
    ----------
    records : sequence of RunRecord
        Runs (:func:`micron_cov.scenario.run_file.read_runs`), each with ``dr_N`` and ``dr_E``.

    Returns
    -------
    RunMetrics
        One entry per run, in order.

    Raises
    ------
    ScenarioError
        Naming the run, if it lacks ``dr_N`` or ``dr_E``.
    """
    rows = []
    for rec in records:
        absent = missing_states(rec)
        if absent:
            raise ScenarioError(
                rec.name,
                f"missing column {', '.join(absent)}: the radial error rate needs {' and '.join(REQUIRED_STATES)}",
            )
        t = rec.times
        r = radial_error(rec.column("dr_N"), rec.column("dr_E"))
        other = np.stack([_column_or_nan(rec, s) for s in ("dv_N", "dv_E", "dv_D", "psi_N", "psi_E")])
        rms = time_rms(t, other)
        azimuth = rec.meta.get("initial_azimuth_error")
        if azimuth is None:
            azimuth = rec.column("psi_D")[0] if "psi_D" in rec.states else math.nan
        rows.append((line_fit(t, r)[0], origin_slope(t, r), rms, azimuth, t[-1] - t[0]))
    return RunMetrics(
        tuple(r.name for r in records),
        tuple(r.run_type for r in records),
        tuple(r.group for r in records),
        np.array([x[0] for x in rows], float),
        np.array([x[1] for x in rows], float),
        np.array([x[2][0:2] for x in rows], float).reshape(-1, 2),
        np.array([x[2][2] for x in rows], float),
        np.array([x[2][3:5] for x in rows], float).reshape(-1, 2),
        np.array([x[3] for x in rows], float),
        np.array([x[4] for x in rows], float),
    )


def history_metrics(times, histories, names, run_type="predicted", group=None):
    """Evaluate error histories of the nine navigation states (sampled from a model) like runs.

    Parameters
    ----------
    times : array_like, shape (N_t,) [s]
        Output times.
    histories : ndarray, shape (m, N_t, 9) [SI]
        Signed errors ψ_N … δr_D (the order of :data:`micron_cov.states.NAV_STATES`).
    names : sequence of str
        One name per history.
    run_type : str
        Type given to every history.
    group : str, optional
        Symbol class; default ``run_type``.

    Returns
    -------
    RunMetrics
        As :func:`run_metrics` of the same histories written as run files (ψ_D at t_0 as the
        initial azimuth error).
    """
    t = np.asarray(times, float)
    h = np.moveaxis(np.asarray(histories, float), -1, 0)  # (9, m, N_t)
    ix = {n: i for i, n in enumerate(_NAV_NAMES)}
    r = radial_error(h[ix["dr_N"]], h[ix["dr_E"]])
    rms = time_rms(t, h[[ix[s] for s in ("dv_N", "dv_E", "dv_D", "psi_N", "psi_E")]])  # (5, m)
    m = h.shape[1]
    return RunMetrics(
        tuple(names),
        (run_type,) * m,
        (group or run_type,) * m,
        line_fit(t, r)[0],
        origin_slope(t, r),
        rms[0:2].T.copy(),
        rms[2].copy(),
        rms[3:5].T.copy(),
        h[ix["psi_D"], :, 0].copy(),
        np.full(m, t[-1] - t[0]),
    )


# --- over runs -------------------------------------------------------------------------


@dataclass(frozen=True)
class Statistic:
    """One figure over runs.

    Parameters
    ----------
    key : str
        Name in ``summary.json`` (with the unit appended there).
    label : str
        Words for tables.
    unit : str
        Display unit (``nm/hr``, ``ft/s``, ``arcmin``).
    factor : float [SI per display unit]
        SI value of one display unit.
    """

    key: str
    label: str
    unit: str
    factor: float

    def value(self, metrics):
        """The figure of a set of runs.

        Parameters
        ----------
        metrics : RunMetrics
            The runs.

        Returns
        -------
        float [SI]
            NaN without data.
        """
        return _STATISTIC_VALUES[self.key](metrics)


_STATISTIC_VALUES = {
    "cep_rate": lambda m: float(np.median(m.radial_rate)) if len(m) else math.nan,
    "cep_rate_origin": lambda m: float(np.median(m.radial_rate_origin)) if len(m) else math.nan,
    "velocity_time_rms_68": lambda m: report_percentile(m.velocity),
    "vertical_velocity_time_rms_68": lambda m: report_percentile(m.vertical_velocity),
    "tilt_time_rms_68": lambda m: report_percentile(m.tilt),
    "initial_azimuth_68": lambda m: report_percentile(np.abs(m.initial_azimuth)),
}
_NM_PER_HR = NM / HR

#: The figures over runs, in table order.
STATISTICS = (
    Statistic("cep_rate", "CEP rate (median radial error rate, line with intercept)", "nm/hr", _NM_PER_HR),
    Statistic("cep_rate_origin", "CEP rate, lines through the origin", "nm/hr", _NM_PER_HR),
    Statistic("velocity_time_rms_68", "horizontal velocity, time RMS per axis, 68 %", "ft/s", FT),
    Statistic("vertical_velocity_time_rms_68", "vertical velocity, time RMS, 68 %", "ft/s", FT),
    Statistic("tilt_time_rms_68", "tilt, time RMS per axis, 68 %", "arcmin", ARCMIN),
    Statistic("initial_azimuth_68", "initial azimuth error, |value|, 68 %", "arcmin", ARCMIN),
)
_BY_KEY = {s.key: s for s in STATISTICS}


def summarize(metrics):
    """Every figure of :data:`STATISTICS` over a set of runs.

    Parameters
    ----------
    metrics : RunMetrics
        The runs.

    Returns
    -------
    dict
        ``{key: value [SI]}`` (NaN without data), plus ``runs`` (count), ``runs_by_type``
        (``{type: count}``, first-seen order) and ``data`` (``{key: number of values used}``).
    """
    out = {"runs": len(metrics)}
    for s in STATISTICS:
        out[s.key] = s.value(metrics)
    types = {}
    for t in metrics.run_types:
        types[t] = types.get(t, 0) + 1
    out["runs_by_type"] = types
    out["data"] = {
        "cep_rate": len(metrics),
        "cep_rate_origin": len(metrics),
        "velocity_time_rms_68": int(np.count_nonzero(~np.isnan(metrics.velocity))),
        "vertical_velocity_time_rms_68": int(np.count_nonzero(~np.isnan(metrics.vertical_velocity))),
        "tilt_time_rms_68": int(np.count_nonzero(~np.isnan(metrics.tilt))),
        "initial_azimuth_68": int(np.count_nonzero(~np.isnan(metrics.initial_azimuth))),
    }
    return out


@dataclass(frozen=True)
class Target:
    """A performance target of Table 4.1-1.

    Parameters
    ----------
    key : str
        Its name in a targets file (:data:`TARGET_KEYS`).
    statistic : str
        The figure of :data:`STATISTICS` it bounds.
    value : float [SI]
        The bound: the figure passes when it does not exceed it.
    text : str
        The value as written (``"1 nm/hr"``).
    """

    key: str
    statistic: str
    value: float
    text: str


#: Targets-file key -> (statistic, quantity kind).
TARGET_KEYS = {
    "cep_rate": ("cep_rate", "velocity"),
    "velocity_time_rms": ("velocity_time_rms_68", "velocity"),
    "vertical_velocity": ("vertical_velocity_time_rms_68", "velocity"),
    "tilt_time_rms": ("tilt_time_rms_68", "angle"),
    "initial_azimuth": ("initial_azimuth_68", "angle"),
}

#: Table 4.1-1's targets (also ``models/n57a_targets.yaml``).
DEFAULT_TARGETS = (
    Target("cep_rate", "cep_rate", _NM_PER_HR, "1 nm/hr"),
    Target("velocity_time_rms", "velocity_time_rms_68", 5 * FT, "5 ft/s"),
    Target("vertical_velocity", "vertical_velocity_time_rms_68", 2 * FT, "2 ft/s"),
    Target("tilt_time_rms", "tilt_time_rms_68", ARCMIN, "1 arcmin"),
    Target("initial_azimuth", "initial_azimuth_68", 4 * ARCMIN, "4 arcmin"),
)


def check_targets(summary, targets=DEFAULT_TARGETS):
    """Each target beside the figure it bounds.

    Parameters
    ----------
    summary : dict
        From :func:`summarize`.
    targets : sequence of Target
        The targets.

    Returns
    -------
    list of dict
        ``{"target", "statistic", "label", "unit", "value", "limit", "limit_text", "pass"}`` with
        ``value`` and ``limit`` in the display unit; ``pass`` is True, False, or None when the
        figure has no finite value (no data, or one that cannot be computed): never a pass.
    """
    rows = []
    for target in targets:
        s = _BY_KEY[target.statistic]
        value = summary[s.key]
        verdict = None if not math.isfinite(value) else bool(value <= target.value)  # not computed: no verdict
        rows.append(
            {
                "target": target.key,
                "statistic": s.key,
                "label": s.label,
                "unit": s.unit,
                "value": value / s.factor,
                "limit": target.value / s.factor,
                "limit_text": target.text,
                "pass": verdict,
            }
        )
    return rows


#: Most bins of a histogram (a long tail must not make the bins too thin to read).
MAX_BINS = 60
#: The rule of the histogram bins, as the docs and figure captions state it.
BIN_RULE = "numpy's 'auto' rule (the more bins of Freedman–Diaconis and Sturges), at most 60"


def histogram_edges(values, lo=None):
    """Bin edges by :data:`BIN_RULE` over ``[min(lo, min values), max values]``.

    numpy's ``auto`` takes the smaller bin width of Freedman–Diaconis (``2 IQR / n^(1/3)``) and
    Sturges (range over ``log2 n + 1`` bins): Sturges for small samples, Freedman–Diaconis for
    large ones (2000 predicted histories get some 30 bins, not 10). At most :data:`MAX_BINS` bins.

    Parameters
    ----------
    values : array_like
        Finite values (display units).
    lo : float, optional
        Lowest edge at most this (0 for the histograms of evaluate, so that the axis starts at 0).

    Returns
    -------
    ndarray
        The edges, equally spaced.
    """
    values = np.asarray(values, float).ravel()
    start = float(values.min()) if lo is None else min(float(lo), float(values.min()))
    stop = float(values.max())
    if stop <= start:
        stop = start + 1.0
    edges = np.histogram_bin_edges(values, bins="auto", range=(start, stop))
    if edges.size - 1 > MAX_BINS:
        edges = np.linspace(start, stop, MAX_BINS + 1)
    return edges


def histogram_values(metrics):
    """The values of each histogram, in display units.

    Parameters
    ----------
    metrics : RunMetrics
        The runs (or predicted histories).

    Returns
    -------
    dict
        ``{key: (values, unit)}``, values of shape (runs, 1) or (runs, 2) with NaN where not
        computed; keys as :func:`histograms`.
    """
    return {
        "radial_error_rate": (metrics.radial_rate[:, None] / _NM_PER_HR, "nm/hr"),
        "velocity_time_rms": (metrics.velocity / FT, "ft/s"),
        "initial_azimuth": (np.abs(metrics.initial_azimuth)[:, None] / ARCMIN, "arcmin"),
    }


def histograms(metrics, bins=None):
    """Counts by symbol class, as Figs. 4.2-1 (radial error rate) and 4.2-2 (velocity time RMS).

    Parameters
    ----------
    metrics : RunMetrics
        The runs.
    bins : int, optional
        Bins over the range of the values; default :data:`BIN_RULE` (:func:`histogram_edges`).

    Returns
    -------
    dict
        ``{"radial_error_rate": {...}, "velocity_time_rms": {...}, "initial_azimuth": {...}}``, each
        ``{"unit", "edges" (display unit), "counts": {group: [count per bin]}}``; the velocity
        counts both axes of every run, the azimuth its magnitude. A histogram without data is left out.
    """
    groups = list(dict.fromkeys(metrics.groups))
    out = {}
    for key, (v, unit) in histogram_values(metrics).items():
        finite = v[~np.isnan(v)]
        if finite.size == 0:
            continue
        if bins is None:
            edges = histogram_edges(finite, 0.0)
        else:
            lo, hi = float(finite.min()), float(finite.max())
            edges = np.linspace(min(lo, 0.0), hi if hi > lo else lo + 1.0, bins + 1)
        counts = {}
        for g in groups:
            rows = np.array([x == g for x in metrics.groups])
            sel = v[rows]
            counts[g] = np.histogram(sel[~np.isnan(sel)], edges)[0].tolist()
        out[key] = {"unit": unit, "edges": edges.tolist(), "counts": counts}
    return out


# --- the sampling spread of a campaign -----------------------------------------------------


def median_interval(values, runs, level=0.90):
    """Where the median of ``runs`` independent draws from the distribution of ``values`` lands.

    Parameters
    ----------
    values : array_like [any unit]
        Samples of the distribution (NaN left out).
    runs : int
        Runs in a campaign, M.
    level : float [-]
        Two-sided probability.

    Returns
    -------
    lo, hi : float [unit]
        ``F̂⁻¹(B⁻¹((1 ∓ level)/2))`` with B the Beta((M+1)/2, (M+1)/2) distribution of ``F(median)``
        and F̂⁻¹ the empirical quantile (numpy's ``linear``) of ``values``.
    """
    from scipy.stats import beta

    v = np.asarray(values, float).ravel()
    v = v[~np.isnan(v)]
    a = 0.5 * (runs + 1)
    p = beta.ppf([0.5 * (1 - level), 0.5 * (1 + level)], a, a)
    lo, hi = np.quantile(v, p)
    return float(lo), float(hi)


def campaign_spread(metrics, runs, campaigns=2000, seed=0, level=0.90):
    """The spread of every figure over campaigns of ``runs`` runs drawn from ``metrics``.

    Parameters
    ----------
    metrics : RunMetrics
        Many runs (predicted histories) standing for the distribution.
    runs : int
        Runs in a campaign, M (at least 1).
    campaigns : int
        Campaigns drawn, each ``runs`` runs with replacement.
    seed : int
        Seed of the draws (``SeedSequence(seed, spawn_key=(1,))``, apart from the sampling's streams).
    level : float [-]
        Two-sided probability of the range.

    Returns
    -------
    dict
        ``{"runs", "campaigns", "level", "ranges": {key: [lo, hi] SI}, "median_interval":
        {"cep_rate": [lo, hi] SI, "cep_rate_origin": [...]}}``; ranges are the
        ``(1 ∓ level)/2`` quantiles (numpy's ``linear``) over campaigns.

    Raises
    ------
    ResourceError
        Before anything is drawn, when the campaigns would not fit in memory
        (:func:`micron_cov.resources.campaign_estimate`).
    """
    require_fit(campaign_estimate(int(runs), int(campaigns)))
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1,)))
    idx = rng.integers(0, len(metrics), size=(campaigns, runs))
    q = [0.5 * (1 - level), 0.5 * (1 + level)]
    per_campaign = {
        "cep_rate": np.median(metrics.radial_rate[idx], axis=1),
        "cep_rate_origin": np.median(metrics.radial_rate_origin[idx], axis=1),
        "velocity_time_rms_68": _percentile_rows(metrics.velocity[idx].reshape(campaigns, -1)),
        "vertical_velocity_time_rms_68": _percentile_rows(metrics.vertical_velocity[idx]),
        "tilt_time_rms_68": _percentile_rows(metrics.tilt[idx].reshape(campaigns, -1)),
        "initial_azimuth_68": _percentile_rows(np.abs(metrics.initial_azimuth[idx])),
    }
    ranges = {
        k: [float(x) for x in np.quantile(v, q)] if np.isfinite(v).all() else [math.nan, math.nan]
        for k, v in per_campaign.items()
    }
    return {
        "runs": int(runs),
        "campaigns": int(campaigns),
        "level": level,
        "ranges": ranges,
        "median_interval": {
            "cep_rate": list(median_interval(metrics.radial_rate, runs, level)),
            "cep_rate_origin": list(median_interval(metrics.radial_rate_origin, runs, level)),
        },
    }


def _percentile_rows(values):
    """:func:`report_percentile` of every row (campaigns × values), vectorised."""
    v = np.sort(values, axis=1)
    if np.isnan(v).any():
        return np.array([report_percentile(row) for row in values])
    k = max(1, math.ceil(PERCENTILE * v.shape[1] - 1e-9))
    return v[:, k - 1]


def distribution_tests(measured, predicted, bins=10):
    """Do measured runs follow the predicted distribution? Kolmogorov–Smirnov and chi-square.

    Parameters
    ----------
    measured : RunMetrics
        Runs evaluated (M).
    predicted : RunMetrics
        Predicted histories (N).
    bins : int
        Chi-square bins: equal-probability bins of the predicted values (deciles for 10).

    Returns
    -------
    dict
        ``{"radial_rate_ks": {"statistic", "p"}}`` -- the two-sample KS test of the radial error
        rates -- and ``{"velocity_N_chi2": {"statistic", "dof", "p"}, "velocity_E_chi2": …}`` --
        the chi-square test of homogeneity of the two samples' counts in the bins of each axis's
        velocity time RMS (a 2 × bins table, bins − 1 degrees of freedom), None when either
        side has no velocity data. Reject at a false-alarm rate α when ``p < α``.
    """
    from scipy.stats import chi2_contingency, ks_2samp

    ks = ks_2samp(measured.radial_rate, predicted.radial_rate)
    out = {"radial_rate_ks": {"statistic": float(ks.statistic), "p": float(ks.pvalue)}}
    for j, axis in enumerate("NE"):
        p_values, m_values = predicted.velocity[:, j], measured.velocity[:, j]
        p_values, m_values = p_values[~np.isnan(p_values)], m_values[~np.isnan(m_values)]
        if p_values.size < bins or m_values.size == 0:
            out[f"velocity_{axis}_chi2"] = None
            continue
        edges = np.quantile(p_values, np.linspace(0, 1, bins + 1))
        edges[0], edges[-1] = -np.inf, np.inf
        table = np.array([np.histogram(m_values, edges)[0], np.histogram(p_values, edges)[0]])
        table = table[:, table.sum(axis=0) > 0]
        stat, p, dof, _ = chi2_contingency(table, correction=False)
        out[f"velocity_{axis}_chi2"] = {"statistic": float(stat), "dof": int(dof), "p": float(p)}
    return out


# --- sampled error histories of the model --------------------------------------------------


def history_bytes(scenario, n_samples):
    """Memory the histories of one block of samples take.

    Parameters
    ----------
    scenario : Scenario
        The scenario (its output times).
    n_samples : int
        Samples held at once.

    Returns
    -------
    int [bytes]
        ``8 × 9 × outputs × n_samples``.
    """
    return 8 * N_NAV * output_grid(scenario).size * int(n_samples)


def _history_sampler(run, seed, updates=()):
    """A Sampler whose ``add`` keeps the navigation states of its block (the totals are not formed).

    The factors and the state order (noise subspace first) are those of
    :func:`micron_cov.analysis.montecarlo.monte_carlo`
    (:func:`~micron_cov.analysis.montecarlo.initial_factors`,
    :func:`~micron_cov.analysis.montecarlo.noise_first_order`), and so are an aided run's
    corrections (the covariance run's ``updates``) and a start from an alignment.
    """

    class HistorySampler(Sampler):
        def add(self, row, x):
            self.histories[row] = x[0][self.nav_rows]

    g, r_factor, m_factor = initial_factors(run)
    perm = noise_first_order(run.idx, g.shape[0])
    empty = np.zeros((0, 0))
    sampler = HistorySampler(
        run,
        StepCache(perm),
        run.idx.size,
        g[perm],
        r_factor,
        m_factor[perm],
        seed,
        bool(run.scenario.events),
        empty,
        empty,
    )
    sampler.nav_rows = np.argsort(perm)[:N_NAV]
    sampler.updates = tuple(updates)
    if run.joint0 is not None:  # errors.initial: from_alignment
        sampler.handoff = handoff_factors(run, perm)
    return sampler


def history_chunks(scenario, n_samples, seed, model=None, only=None):
    """Sampled error histories of the navigation states, one block of samples at a time.

    The samples are :func:`~micron_cov.analysis.montecarlo.monte_carlo`'s: block b of
    :data:`~micron_cov.analysis.montecarlo.BLOCK` samples draws from ``SeedSequence(seed,
    spawn_key=(b,))`` and moves through the same exact transitions and discrete noise; with
    ``measurements`` each sample is corrected at the update times with the covariance run's
    gains, ``x ← (I − K H) x − K v``, and with ``errors.initial: from_alignment`` it starts from
    the alignment's covariance, as in :func:`~micron_cov.analysis.montecarlo.monte_carlo`.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    n_samples : int
        Histories (at least 1).
    seed : int
        Non-negative seed.
    model : str, optional
        Model; default the scenario's.
    only : str or iterable of str, optional
        Keep only these error sources.

    Yields
    ------
    times : ndarray, shape (N_t,) [s]
        The scenario's output times.
    histories : ndarray, shape (size, N_t, 9) [SI]
        Signed errors ψ_N … δr_D of the block's samples.
    """
    from threadpoolctl import threadpool_limits

    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 1:
        raise ArgumentValueError(f"n_samples must be a positive integer, got {shorten(repr(n_samples))}")
    require_seed(seed)

    def estimate(sc, n_states, time_invariant):
        base = propagate_estimate(sc, n_states, time_invariant)
        size = min(int(n_samples), BLOCK)
        return Estimate(
            f"sampling {n_samples} error histories",
            base.bytes + history_bytes(sc, size) + 8 * size * (n_states + 29) * 3,
            base.seconds,
            "ask for fewer samples or a coarser output step",
        )

    with threadpool_limits(limits=1, user_api="blas"):
        run = Run(scenario, model, only, estimate=estimate, joint0=run_start(scenario, model, only))
        updates = ()
        if scenario.measurements:  # an aided run: each sample corrected with the filter's gains
            updates = propagate(scenario, model=model, only=only).updates
        sampler = _history_sampler(run, int(seed), updates)
        for b, start in enumerate(range(0, int(n_samples), BLOCK)):
            size = min(BLOCK, int(n_samples) - start)
            sampler.histories = np.empty((run.grid.size, N_NAV, size))
            sampler.run_chunk([(b, size)])
            yield run.grid.copy(), np.transpose(sampler.histories, (2, 0, 1))


def sample_histories(scenario, n_samples, seed, model=None, only=None):
    """All sampled histories at once (:func:`history_chunks`).

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    n_samples : int
        Histories.
    seed : int
        Seed.
    model : str, optional
        Model; default the scenario's.
    only : str or iterable of str, optional
        Sources kept.

    Returns
    -------
    times : ndarray, shape (N_t,) [s]
        Output times.
    histories : ndarray, shape (n_samples, N_t, 9) [SI]
        Signed navigation errors.
    """
    parts = list(history_chunks(scenario, n_samples, seed, model, only))
    return parts[0][0], np.concatenate([h for _, h in parts])


def predict_metrics(scenario, n_samples, seed, model=None, only=None, run_type="predicted", progress=None):
    """The metrics of ``n_samples`` sampled histories of a scenario, evaluated like runs.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    n_samples : int
        Histories (at least 2).
    seed : int
        Seed (:func:`history_chunks`).
    model : str, optional
        Model; default the scenario's.
    only : str or iterable of str, optional
        Sources kept.
    run_type : str
        Type given to the histories.
    progress : callable, optional
        Called with the number of histories done after each block.

    Returns
    -------
    RunMetrics
        One entry per history, named ``sample_00001`` …
    """
    parts, done = [], 0
    width = max(5, len(str(n_samples)))
    for times, h in history_chunks(scenario, n_samples, seed, model, only):
        names = [f"sample_{done + i + 1:0{width}d}" for i in range(h.shape[0])]
        parts.append(history_metrics(times, h, names, run_type))
        done += h.shape[0]
        if progress is not None:
            progress(done)
    return RunMetrics.concatenate(parts)
