"""Result files: every writer in one place.

The writers write one file each, at the path they are given. A command
writes them through :class:`~micron_cov.output.outdir.ResultWriter`, which
stages them inside the output directory and publishes the set whole, from
one run, or not at all.
"""

from __future__ import annotations

import hashlib
import json
import platform
from pathlib import Path

import numpy as np

from .. import __version__
from ..models.measurements import measurement_kind
from ..units import display_factor

__all__ = ["rms_table", "write_rms_csv", "write_rms_json", "write_covariance_npz", "summary_dict",
           "write_summary", "write_json", "inputs_hash", "format_number", "si_unit", "write_updates_csv",
           "updates_columns"]


def format_number(x):
    """A number with 12 significant digits (docs/scenario.md asks for at least 10).

    Parameters
    ----------
    x : float
        Value.

    Returns
    -------
    str
        ``%.12g`` formatting.
    """
    return f"{x:.12g}"


def rms_table(result):
    """Header and rows of ``rms.csv``.

    Parameters
    ----------
    result : Result
        A propagation result.

    Returns
    -------
    header : list of str
        ``t [s]`` then ``STATE [UNIT]`` per state.
    data : ndarray, shape (N, 1 + n)
        Time [s] and RMS in display units.
    """
    header = ["t [s]"] + [f"{s.name} [{s.unit}]" for s in result.states]
    data = np.column_stack([result.times, result.rms_display()])
    return header, data


def write_csv(path, header, data):
    """Write a numeric table as CSV with 12 significant digits.

    Parameters
    ----------
    path : path-like
        Destination.
    header : sequence of str
        Column names.
    data : ndarray, shape (N, len(header))
        Values.
    """
    with open(path, "w", newline="") as fh:
        fh.write(",".join(header) + "\n")
        np.savetxt(fh, data, delimiter=",", fmt="%.12g")


def updates_columns(result):
    """The innovation-σ columns of ``updates.csv``: one per (type, axis) the scenario measures.

    Parameters
    ----------
    result : Result
        An aided propagation result.

    Returns
    -------
    list of (str, str, str)
        ``(type, axis, display unit)`` in the order of first appearance in ``scenario.measurements``;
        the unit is the ``output.units`` entry its kind names (``MeasurementKind.display``,
        :mod:`micron_cov.models.measurements`).
    """
    units = result.scenario.output_units
    out = []
    for spec in result.scenario.measurements:
        for axis in spec.axes:
            key = (spec.type, axis, units[spec.kind.display])
            if key not in out:
                out.append(key)
    return out


def _column_name(kind, axis, unit):
    return f"{measurement_kind(kind).column_name(axis)} [{unit}]"


def write_updates_csv(path, result):
    """Write ``updates.csv``: one row per measurement update (docs/scenario.md, "Result files").

    Columns ``t [s]``, ``type``, then the innovation σ √(H P⁻ Hᵀ + R)_ii of every measured axis in
    display units: one column per type and axis the scenario measures (``position_N [nm]``,
    ``velocity_E [kts]``, ``altitude [nm]``, ``heading [arcsec]`` …), empty where a row's type
    does not measure it.

    Parameters
    ----------
    path : path-like
        Destination.
    result : Result
        An aided propagation result (``result.updates``).
    """
    from ..units import display_factor

    columns = updates_columns(result)
    where = {(kind, axis): i for i, (kind, axis, _) in enumerate(columns)}
    factors = [display_factor(unit) for _, _, unit in columns]
    with open(path, "w", newline="") as fh:
        fh.write(",".join(["t [s]", "type"] + [_column_name(*c) for c in columns]) + "\n")
        for u in result.updates:
            cells = [""] * len(columns)
            for axis, sigma in zip(u.axes, u.innovation_sigma):
                i = where[(u.type, axis)]
                cells[i] = format_number(float(sigma) / factors[i])
            fh.write(",".join([format_number(u.time), u.type] + cells) + "\n")


def write_rms_csv(path, result):
    """Write ``rms.csv`` (docs/scenario.md, "Results").

    Parameters
    ----------
    path : path-like
        Destination.
    result : Result
        A propagation result.
    """
    write_csv(path, *rms_table(result))


_SI_UNITS = {
    "rad": "rad", "mrad": "rad", "urad": "rad", "deg": "rad", "arcmin": "rad", "arcsec": "rad",
    "m/s": "m/s", "ft/s": "m/s", "kts": "m/s", "m": "m", "km": "m", "ft": "m", "nm": "m",
    "s": "s", "min": "s", "hr": "s", "deg/hr": "rad/s", "rad/s": "rad/s", "ug": "m/s^2", "m/s^2": "m/s^2",
    "ppm": "-", "-": "-", "deg/hr/g": "rad s/m", "rad s/m": "rad s/m",
}


def si_unit(display_unit):
    """The SI unit that a display unit is converted to inside micron-cov.

    Parameters
    ----------
    display_unit : str
        A unit accepted by :func:`micron_cov.units.display_factor`.

    Returns
    -------
    str
        ``rad``, ``m/s``, ``m``, ``s``, ``rad/s``, ``m/s^2``, ``-`` or ``rad s/m``.
    """
    return _SI_UNITS[display_unit]


def write_rms_json(path, result):
    """Write ``rms.json``: the table of ``rms.csv`` as JSON, 12 significant digits.

    Parameters
    ----------
    path : path-like
        Destination.
    result : Result
        A propagation result.

    Notes
    -----
    ``{"t_s": [...], "states": {NAME: {"unit": UNIT, "rms": [...]}, ...}}`` with
    the RMS in the display unit ``UNIT``.
    """
    rms = result.rms_display()
    doc = {"t_s": [float(format_number(t)) for t in result.times],
           "states": {s.name: {"unit": s.unit, "rms": [float(format_number(v)) for v in rms[:, j]]}
                      for j, s in enumerate(result.states)}}
    with open(path, "w") as fh:
        json.dump(doc, fh, separators=(",", ":"))
        fh.write("\n")


def write_covariance_npz(path, result):
    """Write the full covariance snapshots as a numpy ``.npz`` archive.

    Parameters
    ----------
    path : path-like
        Destination (``covariance.npz``).
    result : Result
        A propagation result; its ``snapshots`` (or, if there are none, its
        final covariance) are written.

    Notes
    -----
    Arrays: ``times`` (k,) [s]; ``covariance`` (k, n, n) in SI (the product of
    the two states' ``units``); ``states`` (n,) names; ``units`` (n,) SI units;
    ``display_units`` (n,). Read with ``numpy.load(path)`` (no pickle needed).
    """
    if result.snapshots:
        times = np.array(sorted(result.snapshots), dtype=float)
        cov = np.stack([result.snapshots[t] for t in times])
    else:
        times = np.array([result.times[-1]], dtype=float)
        cov = result.covariance[None]
    np.savez_compressed(
        path, times=times, covariance=cov, states=np.array(result.names),
        units=np.array([si_unit(s.unit) for s in result.states]),
        display_units=np.array([s.unit for s in result.states]))


def inputs_hash(scenario):
    """SHA-256 of the scenario's merged document (canonical JSON).

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.

    Returns
    -------
    str
        Hex digest; equal documents give equal hashes.
    """
    text = json.dumps(scenario.document, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def summary_dict(result, run=None):
    """Contents of ``summary.json``.

    Parameters
    ----------
    result : Result
        A propagation result.
    run : dict, optional
        More entries of the ``run`` log (the command line, a UTC timestamp …).

    Returns
    -------
    dict
        ``model``, ``n_states``, ``t_final_s``, ``terminal_rms_si``, ``peak_rms_si``,
        ``units``, ``checks``, ``notes`` and ``run`` (version, inputs hash, wall time).
    """
    sc = result.scenario
    return {
        "name": sc.name,
        "model": result.model,
        "n_states": len(result.states),
        "t_final_s": float(result.times[-1]),
        "n_outputs": int(result.times.size),
        "terminal_rms_si": result.terminal_rms_si(),
        "peak_rms_si": result.peak_rms_si(),
        "display_units": {s.name: s.unit for s in result.states},
        "only": sorted(result.only) if result.only is not None else None,
        "checks": result.diagnostics,
        "notes": list(sc.notes),
        "run": {
            "version": __version__,
            "model": result.model,
            "scenario": sc.source,
            "inputs_sha256": inputs_hash(sc),
            "wall_time_s": round(float(result.wall_time), 6),
            "python": platform.python_version(),
            "numpy": np.__version__,
            **(run or {}),
        },
    }


def write_summary(path, result, extra=None, run=None):
    """Write ``summary.json``.

    Parameters
    ----------
    path : path-like
        Destination.
    result : Result
        A propagation result.
    extra : dict, optional
        More top-level entries.
    run : dict, optional
        More entries of the ``run`` log (see :func:`summary_dict`).
    """
    doc = summary_dict(result, run)
    doc.update(extra or {})
    write_json(path, doc)


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def write_json(path, doc):
    """Write a JSON document, indented, numpy values as plain numbers, with a final newline.

    Parameters
    ----------
    path : path-like
        Destination.
    doc : dict
        The document.
    """
    with open(path, "w") as fh:
        json.dump(doc, fh, indent=2, default=_json_default)
        fh.write("\n")


def nav_summary_rows(result):
    """Terminal and peak RMS of the nine navigation states, in display units.

    Parameters
    ----------
    result : Result
        A propagation result.

    Returns
    -------
    list of tuple
        ``(name, unit, terminal, peak, time_of_peak [s])``.
    """
    rows = []
    rms = result.rms
    for j, s in enumerate(result.states[:9]):
        f = display_factor(s.unit)
        k = int(np.argmax(rms[:, j]))
        rows.append((s.name, s.unit, rms[-1, j] / f, rms[k, j] / f, float(result.times[k])))
    return rows


# --- the analyses' result files ------------------------------------------------------

__all__ += ["budget_table", "write_budget_csv", "write_budget_histories",
            "sweep_table", "write_sweep_csv", "sweep_point_label", "write_sweep_histories",
            "compare_table", "write_compare_csv", "compare_summary", "write_compare_summary",
            "montecarlo_table", "write_montecarlo_csv", "montecarlo_summary", "write_montecarlo_summary",
            "MONTECARLO_BAND_LEVEL", "FAMILYWISE_FALSE_ALARM"]


# --- error budgets -------------------------------------------------------------------

def budget_table(budget, at="end", grouped=False):
    """Header and rows of ``budget.csv`` (docs/scenario.md, "Error sources and budgets").

    Parameters
    ----------
    budget : Budget
        From :func:`micron_cov.analysis.budget.error_budget`.
    at : {"end", "peak"}
        Terminal contributions (``budget.csv``) or peak contributions (``budget_peak.csv``).
    grouped : bool
        One row per group (``budget_groups.csv``) instead of per source.

    Returns
    -------
    header : list of str
        ``source``, ``group``, then ``STATE [UNIT]`` per navigation state.
    rows : list of list
        One row per source (or group) in display units, then ``total`` — the
        full run's RMS (``budget.full``) when it was checked, else the root sum
        of squares of the rows.
    """
    factors = budget.display_factors()
    header = ["source", "group"] + [f"{s.name} [{s.unit}]" for s in budget.states]
    values = budget.rms(at, grouped) / factors
    labels = ([(g, g) for g in budget.groups()] if grouped else [(s.name, s.group) for s in budget.sources])
    rows = [[name, group] + list(v) for (name, group), v in zip(labels, values)]
    total_var = budget.full if budget.full is not None else budget.total
    total = total_var[-1] if at == "end" else total_var.max(axis=0)
    rows.append(["total", ""] + list(np.sqrt(np.maximum(total, 0.0)) / factors))
    return header, rows


def write_budget_csv(path, budget, at="end", grouped=False):
    """Write ``budget.csv`` (or the peak / grouped variants) with 12 significant digits.

    Parameters
    ----------
    path : path-like
        Destination.
    budget : Budget
        From :func:`micron_cov.analysis.budget.error_budget`.
    at : {"end", "peak"}
        Which contributions.
    grouped : bool
        Rows per group.
    """
    header, rows = budget_table(budget, at, grouped)
    with open(path, "w", newline="") as fh:
        fh.write(",".join(header) + "\n")
        for row in rows:
            fh.write(",".join(row[:2] + [format_number(v) for v in row[2:]]) + "\n")


def write_budget_histories(csv_path, npz_path, budget):
    """Per-source RMS histories: a long CSV and a compact ``.npz``.

    Parameters
    ----------
    csv_path : path-like
        ``t [s],source,STATE [UNIT]…``: one row per output time per source with
        non-zero σ, display units.
    npz_path : path-like
        Arrays ``times`` [s], ``sources``, ``groups``, ``states``, ``units``,
        ``rms`` (N, n_sources, 9) [SI] for all sources, ``full_rms`` (N, 9) [SI].
    budget : Budget
        From :func:`micron_cov.analysis.budget.error_budget`.
    """
    rms = np.sqrt(np.maximum(budget.variance, 0.0))
    factors = budget.display_factors()
    with open(csv_path, "w", newline="") as fh:
        fh.write(",".join(["t [s]", "source"] + [f"{s.name} [{s.unit}]" for s in budget.states]) + "\n")
        for i, s in enumerate(budget.sources):
            if s.sigma == 0.0:
                continue
            for t, v in zip(budget.times, rms[:, i] / factors):
                fh.write(",".join([format_number(t), s.name] + [format_number(x) for x in v]) + "\n")
    full = budget.full if budget.full is not None else budget.total
    np.savez_compressed(npz_path, times=budget.times, sources=np.array(budget.names),
                        groups=np.array([s.group for s in budget.sources]),
                        states=np.array(budget.state_names), units=np.array([s.unit for s in budget.states]),
                        rms=rms, full_rms=np.sqrt(np.maximum(full, 0.0)))


# --- sweeps --------------------------------------------------------------------------

def sweep_table(points, settings, outputs):
    """Header and rows of ``sweep.csv``: swept values, outputs in display units, ``error``.

    Parameters
    ----------
    points : sequence of SweepPoint
        From :func:`micron_cov.analysis.sweep.run_sweep`.
    settings : sequence of Setting
        The swept keys.
    outputs : sequence of str
        Output state names.

    Returns
    -------
    header : list of str
        Swept key labels, ``STATE [UNIT]`` per output, ``error``.
    rows : list of list of str
        One row per point; outputs empty and ``error`` filled for a failed point.
    """
    units = next((p.units for p in points if p.error is None), {})
    header = [s.label for s in settings] + [f"{n} [{units.get(n, 'SI')}]" for n in outputs] + ["error"]
    rows = []
    for p in points:
        row = [str(p.values[s.label]) for s in settings]
        if p.error is None:
            row += [format_number(p.outputs[n] / display_factor(units[n])) for n in outputs] + [""]
        else:
            row += [""] * len(outputs) + [p.error]
        rows.append(row)
    return header, rows


def write_sweep_csv(path, points, settings, outputs):
    """Write ``sweep.csv`` (quoted where a value holds a comma).

    Parameters
    ----------
    path : path-like
        Destination.
    points : sequence of SweepPoint
        From :func:`micron_cov.analysis.sweep.run_sweep`.
    settings : sequence of Setting
        The swept keys.
    outputs : sequence of str
        Output state names.
    """
    import csv

    header, rows = sweep_table(points, settings, outputs)
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def _slug(text):
    """``text`` with every run of characters other than letters, digits, ``.``, ``+``, ``-`` as one ``_``."""
    import re

    return re.sub(r"[^A-Za-z0-9.+-]+", "_", text).strip("_")


def sweep_point_label(number, point, settings):
    """Directory name of one sweep point: ``NNN_KEY-VALUE_…`` (``001_bias_drift-0.005_deg_hr``).

    Parameters
    ----------
    number : int
        The point's row number in ``sweep.csv`` (from 1).
    point : SweepPoint
        The point.
    settings : sequence of Setting
        The swept keys; each is named by its last part (``latitude``, ``bias_drift[0]``).

    Returns
    -------
    str
        A name safe on every file system; an instrument file is named by its stem.
    """
    parts = []
    for s in settings:
        value = point.values[s.label]
        if s.key == "instruments":
            value = Path(str(value)).stem
        parts.append(f"{s.label.split('.')[-1]}-{value}")
    return f"{number:03d}_" + _slug("_".join(parts))


def write_sweep_histories(directory, points, settings):
    """Write ``DIRECTORY/NNN_LABEL/rms.csv`` (as ``propagate`` writes it) for every point that ran.

    Parameters
    ----------
    directory : path-like
        Parent directory (``DIR/points``); created.
    points : sequence of SweepPoint
        From :func:`micron_cov.analysis.sweep.run_sweep` with ``keep_results=True``.
    settings : sequence of Setting
        The swept keys (for the directory names, :func:`sweep_point_label`).

    Returns
    -------
    list of str
        The directory names written, in point order.
    """
    directory = Path(directory)
    names = []
    for number, point in enumerate(points, start=1):
        if point.error is not None or point.result is None:
            continue
        name = sweep_point_label(number, point, settings)
        (directory / name).mkdir(parents=True)
        write_rms_csv(directory / name / "rms.csv", point.result)
        names.append(name)
    return names


# --- both models -----------------------------------------------------------------------

def compare_table(comparison):
    """Header and rows of ``compare.csv``.

    Parameters
    ----------
    comparison : Comparison
        Both runs (:func:`micron_cov.analysis.compare.compare_models`).

    Returns
    -------
    header : list of str
        ``t [s]``, then per navigation state ``STATE A [UNIT]``, ``STATE B [UNIT]``,
        ``STATE ratio [-]`` (A, B the baseline and candidate names: micron45, exact).
    data : ndarray, shape (N, 1 + 27)
        Time [s], RMS in display units, ratios.
    """
    (na, ra), (nb, rb) = comparison.runs.items()
    header, cols = ["t [s]"], [comparison.times]
    ratio = comparison.ratio()
    for j, s in enumerate(comparison.nav_states):
        f = display_factor(s.unit)
        header += [f"{s.name} {na} [{s.unit}]", f"{s.name} {nb} [{s.unit}]", f"{s.name} ratio [-]"]
        cols += [ra.rms[:, j] / f, rb.rms[:, j] / f, ratio[:, j]]
    return header, np.column_stack(cols)


def write_compare_csv(path, comparison):
    """Write ``compare.csv`` (see :func:`compare_table`).

    Parameters
    ----------
    path : path-like
        Destination.
    comparison : Comparison
        Both runs.
    """
    write_csv(path, *compare_table(comparison))


def _finite(x):
    return float(x) if np.isfinite(x) else None


def compare_summary(comparison):
    """Contents of the comparison's ``summary.json`` (SI; ratios dimensionless, null if undefined).

    Parameters
    ----------
    comparison : Comparison
        Both runs.

    Returns
    -------
    dict
        ``name``, ``models``, ``t_final_s``, ``n_outputs``, ``terminal_rms_si`` and
        ``peak_rms_si`` per model (navigation states), ``terminal_ratio``, ``peak_ratio``,
        ``display_units``, ``checks`` per model, ``notes``, ``run``.
    """
    sc = comparison.scenario
    runs = comparison.runs
    names = [s.name for s in comparison.nav_states]
    rows = comparison.rows()
    return {
        "name": sc.name,
        "models": list(comparison.models),
        "t_final_s": float(comparison.times[-1]),
        "n_outputs": int(comparison.times.size),
        "terminal_rms_si": {m: {n: float(r.rms[-1, j]) for j, n in enumerate(names)} for m, r in runs.items()},
        "peak_rms_si": {m: {n: float(r.rms[:, j].max()) for j, n in enumerate(names)} for m, r in runs.items()},
        "terminal_ratio": {row["state"]: _finite(row["terminal_ratio"]) for row in rows},
        "peak_ratio": {row["state"]: _finite(row["peak_ratio"]) for row in rows},
        "display_units": {s.name: s.unit for s in comparison.nav_states},
        "only": sorted(comparison.candidate.only) if comparison.candidate.only is not None else None,
        "checks": {m: r.diagnostics for m, r in runs.items()},
        "notes": list(sc.notes),
        "run": {
            "version": __version__,
            "scenario": sc.source,
            "inputs_sha256": inputs_hash(sc),
            "wall_time_s": {m: round(float(r.wall_time), 6) for m, r in runs.items()},
        },
    }


def write_compare_summary(path, comparison):
    """Write the comparison's ``summary.json`` (:func:`compare_summary`, indented).

    Parameters
    ----------
    path : path-like
        Destination.
    comparison : Comparison
        Both runs.
    """
    write_json(path, compare_summary(comparison))


# --- Monte Carlo ---------------------------------------------------------------------

#: Level of the sampling band written to ``montecarlo.csv`` and plotted.
MONTECARLO_BAND_LEVEL = 0.99
#: Family-wise false-alarm rate of the all-points check in the Monte Carlo ``summary.json``.
FAMILYWISE_FALSE_ALARM = 1e-3


def montecarlo_table(result, level=MONTECARLO_BAND_LEVEL):
    """Header and rows of ``montecarlo.csv``.

    Parameters
    ----------
    result : MonteCarloResult
        A Monte Carlo run (:func:`micron_cov.analysis.montecarlo.monte_carlo`).
    level : float
        Band level [-].

    Returns
    -------
    header : list of str
        ``t [s]``, then ``STATE mc [UNIT]``, ``STATE cov [UNIT]``, ``STATE band_lo [UNIT]``,
        ``STATE band_hi [UNIT]`` for each navigation state.
    data : ndarray, shape (N_t, 1 + 4·9)
        Time [s] and the four columns per state in display units.
    """
    from ..states import N_NAV

    lo, hi = result.band(level)
    header, cols = ["t [s]"], [result.times]
    for j, s in enumerate(result.states[:N_NAV]):
        f = display_factor(s.unit)
        for label, values in (("mc", result.rms), ("cov", result.cov_rms), ("band_lo", lo), ("band_hi", hi)):
            header.append(f"{s.name} {label} [{s.unit}]")
            cols.append(values[:, j] / f)
    return header, np.column_stack(cols)


def write_montecarlo_csv(path, result, level=MONTECARLO_BAND_LEVEL):
    """Write ``montecarlo.csv`` (see :func:`montecarlo_table`).

    Parameters
    ----------
    path : path-like
        Destination.
    result : MonteCarloResult
        A Monte Carlo run.
    level : float
        Band level [-].
    """
    write_csv(path, *montecarlo_table(result, level))


def montecarlo_summary(result):
    """Contents of the Monte Carlo ``summary.json``.

    Parameters
    ----------
    result : MonteCarloResult
        A Monte Carlo run.

    Returns
    -------
    dict
        N, seed, model, the fraction of (time, navigation state) points inside
        the :data:`MONTECARLO_BAND_LEVEL` band, the Bonferroni family-wise check,
        terminal RMS (SI), wall time [s] and samples × steps per second.
    """
    sc = result.scenario
    nav = [s.name for s in result.states[:9]]
    fw_level = result.familywise_level(FAMILYWISE_FALSE_ALARM)
    return {
        "name": sc.name,
        "model": result.model,
        "n_samples": result.n_samples,
        "seed": result.seed,
        "n_steps": result.n_steps,
        "t_final_s": float(result.times[-1]),
        "only": sorted(result.covariance.only) if result.covariance.only is not None else None,
        "band_level": MONTECARLO_BAND_LEVEL,
        "fraction_inside_band": result.inside_fraction(MONTECARLO_BAND_LEVEL),
        "fraction_mean_inside_band": float(result.mean_inside(MONTECARLO_BAND_LEVEL, nav).mean()),
        "familywise": {
            "false_alarm_rate": FAMILYWISE_FALSE_ALARM,
            "points": int(result.times.size * len(nav)),
            "pointwise_level": fw_level,
            "rms_all_inside": bool(result.inside(fw_level, nav).all()),
            "mean_all_inside": bool(result.mean_inside(fw_level, nav).all()),
        },
        "terminal_rms_si": {n: float(result.rms[-1, j]) for j, n in enumerate(nav)},
        "terminal_cov_rms_si": {n: float(result.cov_rms[-1, j]) for j, n in enumerate(nav)},
        "wall_time_s": round(result.wall_time, 6),
        "samples_steps_per_second": float(result.samples_steps_per_second),
        "chunk": result.chunk,
        "run": {"version": __version__, "scenario": sc.source, "inputs_sha256": inputs_hash(sc),
                "covariance_wall_time_s": round(float(result.covariance.wall_time), 6)},
    }


def write_montecarlo_summary(path, result):
    """Write the Monte Carlo ``summary.json`` (:func:`montecarlo_summary`, indented).

    Parameters
    ----------
    path : path-like
        Destination.
    result : MonteCarloResult
        A Monte Carlo run.
    """
    write_json(path, montecarlo_summary(result))


# --- the direct simulation (micron-cov simulate) -----------------------------------------------
__all__ += ["display_columns", "errors_table", "write_errors_csv", "simulation_summary", "write_simulation_summary"]


def display_columns(times, values, states):
    """Header and rows of a time table in the columns of ``rms.csv``: ``t [s]``, then ``STATE [UNIT]``.

    Parameters
    ----------
    times : ndarray, shape (N,) [s]
        Output times.
    values : ndarray, shape (N, n) [SI]
        One column per state.
    states : sequence of StateInfo
        The states with their display units.

    Returns
    -------
    header : list of str
        ``t [s]`` then ``STATE [UNIT]``.
    data : ndarray, shape (N, 1 + n)
        Time [s] and the values in display units.
    """
    header = ["t [s]"] + [f"{s.name} [{s.unit}]" for s in states]
    factors = np.array([display_factor(s.unit) for s in states])
    return header, np.column_stack([times, np.asarray(values) / factors])


def errors_table(trial, states):
    """Header and rows of ``errors.csv``: signed navigation errors, the columns of ``rms.csv``.

    Parameters
    ----------
    trial : Trial
        One MCSP trial (:func:`micron_cov.mcsp.simulate`).
    states : sequence of StateInfo
        The nine navigation states with their display units (:func:`micron_cov.states.nav_states`).

    Returns
    -------
    header : list of str
        ``t [s]`` then ``STATE [UNIT]``.
    data : ndarray, shape (N, 10)
        Time [s] and the signed errors in display units.
    """
    return display_columns(trial.times, trial.errors, states)


def write_errors_csv(path, trial, states):
    """Write ``errors.csv`` (:func:`errors_table`).

    Parameters
    ----------
    path : path-like
        Destination.
    trial : Trial
        One MCSP trial.
    states : sequence of StateInfo
        Navigation states with display units.
    """
    write_csv(path, *errors_table(trial, states))


def simulation_summary(trial, scenario, states, seed=None):
    """Contents of the ``summary.json`` of ``micron-cov simulate``.

    Parameters
    ----------
    trial : Trial
        One MCSP trial.
    scenario : Scenario
        Its scenario.
    states : sequence of StateInfo
        Navigation states with display units.
    seed : int, optional
        Seed the errors were drawn with (None: none drawn).

    Returns
    -------
    dict
        Name, loop frequencies [Hz], seed, the simulation block as run
        (:func:`simulation_block`), final time, terminal and maximum absolute errors (SI) with
        the time of each maximum, the report's table (:func:`report_errors`), display units
        and the run log.
    """
    names = [s.name for s in states]
    err = np.asarray(trial.errors, float)
    peak = np.argmax(np.abs(err), axis=0)
    return {
        "name": scenario.name,
        "rates_hz": {"tlf": trial.rates.tlf, "flf": trial.rates.flf, "slf": trial.rates.slf},
        "seed": seed,
        "simulation": simulation_block(scenario, trial.rates, seed),
        "t_final_s": float(trial.times[-1]),
        "n_outputs": int(trial.times.size),
        "terminal_error_si": {n: float(err[-1, j]) for j, n in enumerate(names)},
        "max_abs_error_si": {n: float(abs(err[peak[j], j])) for j, n in enumerate(names)},
        "max_abs_error_time_s": {n: float(trial.times[peak[j]]) for j, n in enumerate(names)},
        "report_errors": {row["quantity"]: {k: row[k] for k in ("unit", "terminal", "maximum", "time_of_maximum_s")}
                          for row in report_errors(trial.times, err)},
        "display_units": {s.name: s.unit for s in states},
        "run": {"version": __version__, "scenario": scenario.source, "inputs_sha256": inputs_hash(scenario),
                "python": platform.python_version(), "numpy": np.__version__},
    }


def write_simulation_summary(path, trial, scenario, states, seed=None):
    """Write the ``summary.json`` of ``micron-cov simulate`` (:func:`simulation_summary`, indented).

    Parameters
    ----------
    path : path-like
        Destination.
    trial : Trial
        One MCSP trial.
    scenario : Scenario
        Its scenario.
    states : sequence of StateInfo
        Navigation states with display units.
    seed : int, optional
        Seed the errors were drawn with.
    """
    write_json(path, simulation_summary(trial, scenario, states, seed))


# --- ensembles of the direct simulation (micron-cov simulate --trials N) ------------------------
__all__ += ["ensemble_rms_table", "write_ensemble_rms_csv", "ensemble_summary", "write_ensemble_summary"]


def ensemble_rms_table(ensemble, states):
    """Header and rows of an ensemble's ``rms.csv`` (the columns of ``propagate``'s nine navigation states).

    Parameters
    ----------
    ensemble : Ensemble
        From :func:`micron_cov.mcsp.simulate_ensemble`.
    states : sequence of StateInfo
        The nine navigation states with their display units.

    Returns
    -------
    header : list of str
        ``t [s]`` then ``STATE [UNIT]``.
    data : ndarray, shape (N, 10)
        Time [s] and the RMS over trials in display units.
    """
    return display_columns(ensemble.times, ensemble.rms, states)


def write_ensemble_rms_csv(path, ensemble, states):
    """Write an ensemble's ``rms.csv`` (:func:`ensemble_rms_table`, 12 significant digits).

    Parameters
    ----------
    path : path-like
        Destination.
    ensemble : Ensemble
        The ensemble.
    states : sequence of StateInfo
        Navigation states with display units.
    """
    write_csv(path, *ensemble_rms_table(ensemble, states))


def ensemble_summary(ensemble, scenario, states, wall_time=None):
    """Contents of the ``summary.json`` of ``micron-cov simulate --trials N``.

    Parameters
    ----------
    ensemble : Ensemble
        The ensemble.
    scenario : Scenario
        Its scenario.
    states : sequence of StateInfo
        Navigation states with display units.
    wall_time : float, optional [s]
        Wall time of the run.

    Returns
    -------
    dict
        Name, ``trials``, seed, loop frequencies [Hz], trials per chunk, final time,
        ``terminal_rms_si`` and ``peak_rms_si`` (SI), display units and the run log.
    """
    names = [s.name for s in states]
    rms = np.asarray(ensemble.rms, float)
    rates = ensemble.rates
    return {
        "name": scenario.name,
        "trials": int(ensemble.trials),
        "seed": ensemble.seed,
        "rates_hz": {"tlf": rates.tlf, "flf": rates.flf, "slf": rates.slf},
        "chunk": int(ensemble.chunk),
        "t_final_s": float(ensemble.times[-1]),
        "n_outputs": int(ensemble.times.size),
        "terminal_rms_si": {n: float(rms[-1, j]) for j, n in enumerate(names)},
        "peak_rms_si": {n: float(rms[:, j].max()) for j, n in enumerate(names)},
        "display_units": {s.name: s.unit for s in states},
        "run": {"version": __version__, "scenario": scenario.source, "inputs_sha256": inputs_hash(scenario),
                "wall_time_s": None if wall_time is None else round(float(wall_time), 6),
                "python": platform.python_version(), "numpy": np.__version__},
    }


def write_ensemble_summary(path, ensemble, scenario, states, wall_time=None):
    """Write the ``summary.json`` of an ensemble (:func:`ensemble_summary`, indented).

    Parameters
    ----------
    path : path-like
        Destination.
    ensemble : Ensemble
        The ensemble.
    scenario : Scenario
        Its scenario.
    states : sequence of StateInfo
        Navigation states with display units.
    wall_time : float, optional [s]
        Wall time of the run.
    """
    write_json(path, ensemble_summary(ensemble, scenario, states, wall_time))


# --- the report's tables of the direct simulation (Tables 2.2-2, 2.3-2, 2.4-3) ----------------------
__all__ += ["REPORT_QUANTITIES", "report_errors", "write_errors_table_csv", "simulation_block",
            "write_simulation_outputs"]

#: The quantities of the report's MCSP tables: name, unit, how each is formed from the nine errors.
#: "radial" is Table 2.2-2's: the horizontal magnitude √(N² + E²) (its rows give exactly that).
REPORT_QUANTITIES = (("north position error", "ft", ("dr_N",)), ("east position error", "ft", ("dr_E",)),
                     ("radial position error", "ft", ("dr_N", "dr_E")),
                     ("north velocity error", "ft/s", ("dv_N",)), ("east velocity error", "ft/s", ("dv_E",)),
                     ("radial velocity error", "ft/s", ("dv_N", "dv_E")))


def report_errors(times, errors):
    """Terminal and maximum errors as the report's MCSP tables give them (ft, ft/s).

    Tables 2.2-2 and 2.4-3 give the terminal north, east (and in 2.2-2 radial) position and
    velocity errors of one trial, Table 2.3-2 the maximum: here the signed value where the
    magnitude is largest over the output times (the radial ones are magnitudes).

    Parameters
    ----------
    times : ndarray, shape (n,) [s]
        Output times.
    errors : ndarray, shape (n, 9) [rad, m/s, m]
        Signed ψ, δv, δr in L (:data:`micron_cov.mcsp.NAVIGATION_STATES` order).

    Returns
    -------
    list of dict
        One per :data:`REPORT_QUANTITIES` row: ``quantity``, ``unit``, ``terminal``, ``maximum``
        (display unit) and ``time_of_maximum_s`` [s].
    """
    from ..mcsp.simulate import NAVIGATION_STATES

    errors = np.asarray(errors, float)
    rows = []
    for quantity, unit, parts in REPORT_QUANTITIES:
        cols = errors[:, [NAVIGATION_STATES.index(p) for p in parts]] / display_factor(unit)
        value = cols[:, 0] if len(parts) == 1 else np.hypot(cols[:, 0], cols[:, 1])
        k = int(np.argmax(np.abs(value)))
        rows.append({"quantity": quantity, "unit": unit, "terminal": float(value[-1]), "maximum": float(value[k]),
                     "time_of_maximum_s": float(times[k])})
    return rows


def write_errors_table_csv(path, times, errors):
    """Write ``errors_table.csv``: :func:`report_errors`, one row per quantity, 6 significant digits.

    Parameters
    ----------
    path : path-like
        Destination.
    times : ndarray, shape (n,) [s]
        Output times.
    errors : ndarray, shape (n, 9) [rad, m/s, m]
        Signed navigation errors.
    """
    with open(path, "w", newline="") as fh:
        fh.write("quantity,unit,terminal,maximum,time of maximum [s]\n")
        for row in report_errors(times, errors):
            fh.write(f"{row['quantity']},{row['unit']},{row['terminal']:.6g},{row['maximum']:.6g},"
                     f"{row['time_of_maximum_s']:.6g}\n")


def simulation_block(scenario, rates, seed=None):
    """The ``simulation`` block as run: loop frequencies, vibration, seed and how the errors were drawn.

    Parameters
    ----------
    scenario : Scenario
        The scenario (its ``simulation.vibration``, when present).
    rates : Rates
        Loop frequencies used.
    seed : int, optional
        Seed of the draw.

    Returns
    -------
    dict
        ``rates_hz``; ``vibration`` (``frequency_hz``, ``max_normal_acceleration_m_s2``,
        ``moment_arm_m``, ``max_angle_rad``, ``axis``, ``arm``) or None; ``seed``;
        ``error_draw``: ``seeded: …`` (the errors drawn from the scenario's 1σ with
        ``numpy.random.default_rng(SeedSequence(seed))``) or ``fixed: …`` (the signed values
        of ``simulation.errors``).
    """
    from ..vibration import scenario_vibration

    vib = scenario_vibration(scenario)
    if vib is not None:
        omega = 2.0 * np.pi * vib["frequency"]
        vib = {"frequency_hz": vib["frequency"],
               "max_normal_acceleration_m_s2": float(vib["moment_arm"] * omega ** 2 * vib["max_angle"]),
               "moment_arm_m": vib["moment_arm"], "max_angle_rad": vib["max_angle"], "axis": vib["axis"],
               "arm": vib["arm"]}
    fixed = scenario.simulation.errors is not None
    draw = ("fixed: the signed values of simulation.errors (blocks not given zero); " if fixed else
            "seeded: every error drawn from the scenario's 1σ, SeedSequence(seed); ")
    return {"rates_hz": {"tlf": rates.tlf, "flf": rates.flf, "slf": rates.slf}, "vibration": vib, "seed": seed,
            "error_draw": draw + "Markov noise from SeedSequence(seed).spawn(1)[0]"}


def write_simulation_outputs(writer, trial, scenario, states, seed, motion):
    """Write every file of a single ``micron-cov simulate`` trial through a ResultWriter.

    Parameters
    ----------
    writer : ResultWriter
        The open output directory.
    trial : Trial
        The trial.
    scenario : Scenario
        Its scenario.
    states : sequence of StateInfo
        Navigation states with display units.
    seed : int
        Seed of the draw.
    motion : Motion
        The true motion flown (with the vibration, when the scenario has one).

    Returns
    -------
    list of str
        The files written, in order.
    """
    from ..scenario.trajectory_file import write_trajectory_file

    write_errors_csv(writer.path("errors.csv"), trial, states)
    write_errors_table_csv(writer.path("errors_table.csv"), trial.times, trial.errors)
    write_trajectory_file(writer.path("trajectory.csv"), motion, trial.times)
    write_simulation_summary(writer.path("summary.json"), trial, scenario, states, seed)
    return ["errors.csv", "errors_table.csv", "trajectory.csv", "summary.json"]
