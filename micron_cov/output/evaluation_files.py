"""The result files and tables of ``micron-cov evaluate`` and ``micron-cov predict``, and targets files.

Both commands write the same two files (docs/evaluation.md), so that measured and predicted
figures sit side by side:

``metrics.csv``
    one row per run (or predicted history): ``run``, ``radial_error_rate [nm/hr]``,
    ``velocity_time_rms_N [ft/s]``, ``velocity_time_rms_E [ft/s]`` (the contract's four columns,
    first and in this order), then ``radial_error_rate_origin [nm/hr]``,
    ``vertical_velocity_time_rms [ft/s]``, ``tilt_time_rms_N [arcmin]``, ``tilt_time_rms_E
    [arcmin]``, ``initial_azimuth_error [arcmin]``, ``duration [hr]``, ``type``, ``group``; an empty
    cell where a run lacks the data.
``summary.json``
    ``runs``, ``cep_rate_nm_per_hr``, ``velocity_time_rms_68_ft_per_s`` and every other figure of
    :data:`~micron_cov.analysis.evaluation.STATISTICS` as ``KEY_UNIT`` (null without data), the
    percentile definition, runs by type, the targets with pass/fail, the histograms; ``predict``
    adds ``prediction`` (scenario, model, samples, seed) and ``campaign`` (the spread of M runs).
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.evaluation import (
    STATISTICS,
    TARGET_KEYS,
    RunMetrics,
    Target,
    check_targets,
    distribution_tests,
    histograms,
    summarize,
)
from ..errors import ScenarioError, nearest_name, shorten
from ..scenario.inputs import note_input
from ..scenario.yaml_safe import read_yaml
from ..units import ARCMIN, FT, HR, NM, parse_quantity
from .files import write_json

__all__ = [
    "METRICS_COLUMNS",
    "metrics_table",
    "write_metrics_csv",
    "summary_document",
    "write_evaluation_summary",
    "evaluation_lines",
    "read_targets",
    "summary_key",
    "PERCENTILE_DEFINITION",
    "read_metrics_csv",
    "against_document",
]

#: Header of metrics.csv.
METRICS_COLUMNS = (
    "run",
    "radial_error_rate [nm/hr]",
    "velocity_time_rms_N [ft/s]",
    "velocity_time_rms_E [ft/s]",
    "radial_error_rate_origin [nm/hr]",
    "vertical_velocity_time_rms [ft/s]",
    "tilt_time_rms_N [arcmin]",
    "tilt_time_rms_E [arcmin]",
    "initial_azimuth_error [arcmin]",
    "duration [hr]",
    "type",
    "group",
)
#: How the 68th percentiles are computed, in words (summary.json).
PERCENTILE_DEFINITION = (
    "the smallest value that at least 68 % of the values do not exceed: the k-th smallest, "
    "k = ceil(0.68 n) (numpy method 'inverted_cdf'); CEP rate: numpy.median"
)
_UNIT_SUFFIX = {"nm/hr": "nm_per_hr", "ft/s": "ft_per_s", "arcmin": "arcmin"}


def summary_key(statistic):
    """The summary.json key of a figure: its key and unit (``cep_rate_nm_per_hr``).

    Parameters
    ----------
    statistic : Statistic
        A figure of :data:`~micron_cov.analysis.evaluation.STATISTICS`.

    Returns
    -------
    str
        The key.
    """
    return f"{statistic.key}_{_UNIT_SUFFIX[statistic.unit]}"


def _cell(x):
    return "" if isinstance(x, float) and math.isnan(x) else (f"{x:.12g}" if isinstance(x, float) else str(x))


def metrics_table(metrics):
    """Header and rows of metrics.csv, in display units.

    Parameters
    ----------
    metrics : RunMetrics
        Evaluated runs.

    Returns
    -------
    header : tuple of str
        :data:`METRICS_COLUMNS`.
    rows : list of list of str
        One per run; empty cells without data.
    """
    rate = NM / HR
    rows = []
    for i, name in enumerate(metrics.names):
        values = (
            metrics.radial_rate[i] / rate,
            metrics.velocity[i, 0] / FT,
            metrics.velocity[i, 1] / FT,
            metrics.radial_rate_origin[i] / rate,
            metrics.vertical_velocity[i] / FT,
            metrics.tilt[i, 0] / ARCMIN,
            metrics.tilt[i, 1] / ARCMIN,
            metrics.initial_azimuth[i] / ARCMIN,
            metrics.duration[i] / HR,
        )
        rows.append([name] + [_cell(float(v)) for v in values] + [metrics.run_types[i], metrics.groups[i]])
    return METRICS_COLUMNS, rows


def write_metrics_csv(path, metrics):
    """Write metrics.csv (module docstring).

    Parameters
    ----------
    path : path-like
        Destination.
    metrics : RunMetrics
        Evaluated runs.
    """
    import csv

    header, rows = metrics_table(metrics)
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def _finite_or_none(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


def summary_document(metrics, targets, prediction=None, campaign=None, bins=None):
    """Contents of summary.json.

    Parameters
    ----------
    metrics : RunMetrics
        Evaluated runs (or predicted histories).
    targets : sequence of Target
        Targets checked.
    prediction : dict, optional
        ``predict``'s inputs (scenario, model, samples, seed).
    campaign : dict, optional
        :func:`~micron_cov.analysis.evaluation.campaign_spread` (SI), written in display units.
    bins : int, optional
        Histogram bins; default the stated rule
        (:data:`~micron_cov.analysis.evaluation.BIN_RULE`).

    Returns
    -------
    dict
        The document; NaN written as null.
    """
    summary = summarize(metrics)
    doc = {"runs": summary["runs"]}
    for s in STATISTICS:
        doc[summary_key(s)] = _finite_or_none(summary[s.key] / s.factor)
    doc["percentile"] = {"q": 0.68, "definition": PERCENTILE_DEFINITION}
    doc["runs_by_type"] = summary["runs_by_type"]
    doc["values_used"] = summary["data"]
    doc["targets"] = [{k: _finite_or_none(v) for k, v in row.items()} for row in check_targets(summary, targets)]
    doc["histograms"] = histograms(metrics, bins)
    if prediction is not None:
        doc["prediction"] = prediction
    if campaign is not None:
        doc["campaign"] = _campaign_display(campaign)
    return doc


def _campaign_display(campaign):
    by_key = {s.key: s for s in STATISTICS}
    ranges = {
        summary_key(by_key[k]): [_finite_or_none(x / by_key[k].factor) for x in v]
        for k, v in campaign["ranges"].items()
    }
    interval = {
        summary_key(by_key[k]): [_finite_or_none(x / by_key[k].factor) for x in v]
        for k, v in campaign["median_interval"].items()
    }
    return {
        "runs": campaign["runs"],
        "campaigns": campaign["campaigns"],
        "level": campaign["level"],
        "ranges": ranges,
        "median_order_statistic_interval": interval,
    }


def write_evaluation_summary(path, document):
    """Write summary.json.

    Parameters
    ----------
    path : path-like
        Destination.
    document : dict
        From :func:`summary_document`.
    """
    write_json(path, document)


def evaluation_lines(document, title):
    """The terminal table: every figure, its target and pass/fail, and the campaign spread if predicted.

    Parameters
    ----------
    document : dict
        From :func:`summary_document`.
    title : str
        First line.

    Returns
    -------
    list of str
        Lines to print.
    """
    by_type = ", ".join(f"{t} {n}" for t, n in document["runs_by_type"].items())
    lines = [title, f"  {document['runs']} runs: {by_type}"]
    targets = {row["statistic"]: row for row in document["targets"]}
    campaign = document.get("campaign")
    against = document.get("against")
    head = f"  {'figure':<58} {'value':>9} {'unit':<7} {'target':>9}  {'':<4}"
    if against:
        head += f"  {'predicted':>9}"
    if campaign:
        head += f"  {campaign['runs']}-run campaigns {100 * campaign['level']:.0f} %"
    lines.append(head)
    for s in STATISTICS:
        key = summary_key(s)
        value = document[key]
        row = targets.get(s.key)
        target = f"{row['limit']:9.4g}" if row else f"{'':>9}"
        verdict = "" if row is None else {True: "pass", False: "FAIL", None: "-"}[row["pass"]]
        text = f"  {s.label:<58} {_show(value)} {s.unit:<7} {target}  {verdict:<4}"
        if against:
            text += f"  {_show(against['figures'][key])}"
        if campaign and key in campaign["ranges"]:
            lo, hi = campaign["ranges"][key]
            text += f"  {_show(lo).strip()} – {_show(hi).strip()}"
        lines.append(text)
    if against:
        lines.append(
            f"  against {against['runs']} predicted histories ({against['metrics']}): "
            + ", ".join(_test_text(name, t) for name, t in against["tests"].items())
        )
    if campaign:
        interval = campaign["median_order_statistic_interval"]
        for key, (lo, hi) in interval.items():
            lines.append(
                f"  order-statistic interval of the median, {campaign['runs']} runs, {key}: "
                f"{_show(lo).strip()} – {_show(hi).strip()}"
            )
    return lines


def _test_text(name, test):
    words = {
        "radial_rate_ks": "KS radial error rate",
        "velocity_N_chi2": "chi2 velocity N",
        "velocity_E_chi2": "chi2 velocity E",
    }[name]
    return f"{words} p = -" if test is None else f"{words} p = {test['p']:.3g}"


def _show(x):
    return f"{'-':>9}" if x is None else f"{x:9.4g}"


def read_targets(path):
    """Read a targets file: ``targets: {KEY: "VALUE UNIT", …}`` and an optional ``name``.

    Parameters
    ----------
    path : str or path-like
        The YAML file (:data:`~micron_cov.analysis.evaluation.TARGET_KEYS` are its keys; the targets
        it lists are the ones checked).

    Returns
    -------
    tuple of Target
        In the file's order.

    Raises
    ------
    ScenarioError
        Naming the key: an unknown key, a value without a unit of the right kind, no targets.
    """
    doc = read_yaml(path, "--targets")
    if not isinstance(doc, dict):
        raise ScenarioError("--targets", f"{shorten(str(path), 120)}: expected a mapping with the key 'targets'")
    for key in doc:
        if key not in ("name", "targets"):
            raise ScenarioError(f"--targets: {shorten(str(key))}", "unknown key; expected name, targets")
    block = doc.get("targets")
    if not isinstance(block, dict) or not block:
        raise ScenarioError(
            "--targets: targets", f"expected a mapping of {', '.join(TARGET_KEYS)} to values with units"
        )
    out = []
    for key, value in block.items():
        if key not in TARGET_KEYS:
            close = nearest_name(str(key), TARGET_KEYS)
            hint = f" (did you mean '{close}'?)" if close else ""
            raise ScenarioError(
                f"--targets: targets.{shorten(str(key))}", f"unknown target{hint}; expected {', '.join(TARGET_KEYS)}"
            )
        statistic, kind = TARGET_KEYS[key]
        si = parse_quantity(value, kind, f"--targets: targets.{key}")
        if si <= 0:
            raise ScenarioError(f"--targets: targets.{key}", f"expected a positive value, got {value!r}")
        out.append(Target(key, statistic, si, value))
    return tuple(out)


#: Columns read_metrics_csv needs (the contract's), the others are optional.
REQUIRED_METRICS = METRICS_COLUMNS[:4]


def read_metrics_csv(path):
    """Read a metrics.csv (of ``evaluate`` or ``predict``) back into metrics, SI.

    Parameters
    ----------
    path : str or path-like
        The file, or a directory holding ``metrics.csv``.

    Returns
    -------
    RunMetrics
        One entry per row; NaN for empty cells and absent optional columns.

    Raises
    ------
    ScenarioError
        Naming the file, row and column: missing file, a missing required column, a value that
        is not a finite number, no rows.
    """
    import csv
    import os
    from pathlib import Path

    file = Path(path) / "metrics.csv" if os.path.isdir(path) else Path(path)
    shown = shorten(str(file), 120)
    try:
        text = file.read_text(encoding="utf-8")
        note_input(file)  # an input: no output directory may overwrite it
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(shown, f"cannot read the metrics file: {getattr(exc, 'strerror', None) or exc}") from None
    rows = list(csv.reader(text.splitlines()))
    header = rows[0] if rows else []
    absent = [c for c in REQUIRED_METRICS if c not in header]
    if absent:
        raise ScenarioError(f"{shown}, line 1", f"missing column(s) {', '.join(absent)}: not a metrics.csv")
    if len(rows) < 2:
        raise ScenarioError(shown, "no runs in the metrics file")
    factors = dict(zip(METRICS_COLUMNS[1:10], (NM / HR, FT, FT, NM / HR, FT, ARCMIN, ARCMIN, ARCMIN, HR)))
    data = {c: np.full(len(rows) - 1, np.nan) for c in factors}
    for r, row in enumerate(rows[1:], start=1):
        if len(row) != len(header):
            raise ScenarioError(f"{shown}, row {r} (line {r + 1})", f"expected {len(header)} values, found {len(row)}")
        for j, column in enumerate(header):
            if column not in factors or row[j] == "":
                continue
            try:
                value = float(row[j])
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise ScenarioError(
                    f"{shown}, row {r} (line {r + 1}), column '{column}'",
                    f"expected a finite number, got {shorten(repr(row[j]))}",
                )
            data[column][r - 1] = value * factors[column]
    text_col = {
        c: [row[header.index(c)] if c in header else "predicted" for row in rows[1:]] for c in ("type", "group")
    }
    c = METRICS_COLUMNS
    if np.isnan(data[c[1]]).any():
        raise ScenarioError(f"{shown}, column '{c[1]}'", "every run needs its radial error rate")
    return RunMetrics(
        tuple(row[0] for row in rows[1:]),
        tuple(text_col["type"]),
        tuple(text_col["group"]),
        data[c[1]],
        data[c[4]],
        np.column_stack([data[c[2]], data[c[3]]]),
        data[c[5]],
        np.column_stack([data[c[6]], data[c[7]]]),
        data[c[8]],
        data[c[9]],
    )


def against_document(measured, predicted, source):
    """What ``evaluate --against`` adds to summary.json: the predicted figures and the distribution tests.

    Parameters
    ----------
    measured : RunMetrics
        The runs evaluated.
    predicted : RunMetrics
        The metrics read from a predict directory.
    source : str
        Where they were read.

    Returns
    -------
    dict
        ``{"metrics", "runs", "figures": {KEY_UNIT: value}, "tests": {...}}``
        (:func:`~micron_cov.analysis.evaluation.distribution_tests`).
    """
    figures = summarize(predicted)
    return {
        "metrics": source,
        "runs": len(predicted),
        "figures": {summary_key(s): _finite_or_none(figures[s.key] / s.factor) for s in STATISTICS},
        "tests": distribution_tests(measured, predicted),
    }
