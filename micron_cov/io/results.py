"""Result files: every writer in one place.

The writers write one file each, at the path they are given. A command
writes them through :class:`~micron_cov.io.outdir.ResultWriter` (re-exported
here), which stages them inside the output directory and publishes the set
whole, from one run, or not at all.
"""

from __future__ import annotations

import hashlib
import json
import platform

import numpy as np

from .. import __version__
from ..units import display_factor
from .outdir import InterruptedAfterWrite, ResultWriter, sigint_deferred  # noqa: F401  (their old home)

__all__ = ["ResultWriter", "rms_table", "write_rms_csv", "write_rms_json", "write_covariance_npz", "summary_dict",
           "write_summary", "inputs_hash", "format_number", "si_unit", "InterruptedAfterWrite"]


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
    with open(path, "w") as fh:
        json.dump(doc, fh, indent=2, sort_keys=False, default=_json_default)
        fh.write("\n")


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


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
