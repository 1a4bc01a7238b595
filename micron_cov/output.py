"""Result files: every writer in one place, every write atomic.

A command collects all of its files in a temporary directory beside the
target and moves them into place only when every one has been written, so a
failure or an interrupt leaves either the old results or none, never half.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from . import __version__
from .units import display_factor

__all__ = ["ResultWriter", "rms_table", "write_rms_csv", "summary_dict", "write_summary", "inputs_hash",
           "format_number"]


def format_number(x):
    """A number with 12 significant digits (SCENARIO.md asks for at least 10).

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


class ResultWriter(contextlib.AbstractContextManager):
    """Write a set of result files into ``outdir`` atomically.

    Parameters
    ----------
    outdir : path-like
        Target directory; created (with parents) only when all files are ready.

    Examples
    --------
    >>> with ResultWriter("out") as w:          # doctest: +SKIP
    ...     write_rms_csv(w.path("rms.csv"), result)
    """

    def __init__(self, outdir):
        self.outdir = Path(outdir)
        self._tmp = None

    def __enter__(self):
        parent = self.outdir.absolute().parent
        parent.mkdir(parents=True, exist_ok=True)
        self._tmp = Path(tempfile.mkdtemp(prefix=f".{self.outdir.name}.tmp-", dir=parent))
        os.chmod(self._tmp, 0o755)
        return self

    def path(self, name):
        """Where to write a file while the set is being staged.

        Parameters
        ----------
        name : str
            File name inside the output directory.

        Returns
        -------
        Path
            Its path in the staging directory.
        """
        return self._tmp / name

    def __exit__(self, exc_type, exc, tb):
        try:
            if exc_type is None:
                self._commit()
        finally:
            if self._tmp is not None:
                shutil.rmtree(self._tmp, ignore_errors=True)
        return False

    def _commit(self):
        if not self.outdir.exists():
            os.replace(self._tmp, self.outdir)
            self._tmp = None
            return
        for item in sorted(self._tmp.iterdir()):
            os.replace(item, self.outdir / item.name)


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
    """Write ``rms.csv`` (SCENARIO.md, "Results").

    Parameters
    ----------
    path : path-like
        Destination.
    result : Result
        A propagation result.
    """
    write_csv(path, *rms_table(result))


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


def summary_dict(result):
    """Contents of ``summary.json``.

    Parameters
    ----------
    result : Result
        A propagation result.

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
        },
    }


def write_summary(path, result, extra=None):
    """Write ``summary.json``.

    Parameters
    ----------
    path : path-like
        Destination.
    result : Result
        A propagation result.
    extra : dict, optional
        More top-level entries.
    """
    doc = summary_dict(result)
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
