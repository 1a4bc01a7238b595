"""Result files of a sweep: sweep.csv and each point's histories.

Each writer writes one file, at the path it is given (inside a
:class:`~micron_cov.output.outdir.ResultWriter`'s staging directory).
"""

from __future__ import annotations

from pathlib import Path

from ..units import display_factor
from .files import format_number
from .results import write_rms_csv
from .simulation_files import write_errors_csv

__all__ = ["sweep_table", "write_sweep_csv", "sweep_point_label", "write_sweep_histories"]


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

    A point flown by one simulated trial (:class:`~micron_cov.mcsp.study.SimulatedPoint` with
    signed ``errors``) also gets ``errors.csv``, its signed errors as ``simulate`` writes them.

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
        signed = getattr(point.result, "errors", None)
        if signed is not None:
            write_errors_csv(directory / name / "errors.csv", point.result, point.result.states)
        names.append(name)
    return names
