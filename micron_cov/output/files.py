"""The pieces every result file is written with: number format, CSV and JSON writers, SI units, the inputs' hash.

Each writer writes one file, at the path it is given (inside a
:class:`~micron_cov.output.outdir.ResultWriter`'s staging directory).
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

from ..units import display_factor, si_unit

__all__ = ["format_number", "write_csv", "si_unit", "inputs_hash", "write_json", "display_columns"]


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
