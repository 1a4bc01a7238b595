"""Result files of a covariance run: rms.csv, rms.json, summary.json, updates.csv, the covariance archive.

The writers write one file each, at the path they are given. A command
writes them through :class:`~micron_cov.output.outdir.ResultWriter`, which
stages them inside the output directory and publishes the set whole, from
one run, or not at all.
"""

from __future__ import annotations

import json
import platform

import numpy as np

from .. import __version__
from ..models.measurements import measurement_kind
from ..states import state_units
from ..units import display_factor
from .files import format_number, inputs_hash, si_unit, write_csv, write_json

__all__ = [
    "rms_table",
    "updates_columns",
    "write_updates_csv",
    "write_rms_csv",
    "write_rms_json",
    "write_covariance_npz",
    "summary_dict",
    "write_summary",
    "nav_summary_rows",
]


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
        the unit is that of the state of its kind's group (``MeasurementKind.display``,
        :mod:`micron_cov.models.measurements`) on its axis: ``position_D`` and ``altitude`` take
        ``dr_D``'s, ``heading`` ``psi_D``'s.
    """
    units = state_units(result.scenario.output_units)
    out = []
    for spec in result.scenario.measurements:
        for axis in spec.axes:
            key = (spec.type, axis, units[_display_state(spec.kind, axis)])
            if key not in out:
                out.append(key)
    return out


def _display_state(kind, axis):
    """The navigation state whose display unit an innovation σ of ``kind`` on ``axis`` takes."""
    axis = axis if axis in ("N", "E", "D") else "D"  # one-axis kinds (heading, altitude): the vertical
    return f"{kind.display}_{axis}"


def _column_name(kind, axis, unit):
    return f"{measurement_kind(kind).column_name(axis)} [{unit}]"


def write_updates_csv(path, result):
    """Write ``updates.csv``: one row per measurement update (docs/scenario.md, "Result files").

    Columns ``t [s]``, ``type``, then the innovation σ √(H P⁻ Hᵀ + R)_ii of every measured axis in
    display units: one column per type and axis the scenario measures (``position_N [nm]``,
    ``velocity_E [kts]``, ``altitude [ft]``, ``heading [arcsec]`` …), empty where a row's type
    does not measure it.

    Parameters
    ----------
    path : path-like
        Destination.
    result : Result
        An aided propagation result (``result.updates``).
    """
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
    doc = {
        "t_s": [float(format_number(t)) for t in result.times],
        "states": {
            s.name: {"unit": s.unit, "rms": [float(format_number(v)) for v in rms[:, j]]}
            for j, s in enumerate(result.states)
        },
    }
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
        path,
        times=times,
        covariance=cov,
        states=np.array(result.names),
        units=np.array([si_unit(s.unit) for s in result.states]),
        display_units=np.array([s.unit for s in result.states]),
    )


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
