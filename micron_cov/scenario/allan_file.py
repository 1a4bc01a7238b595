"""Allan-deviation and rate-record CSV files, the inputs of ``micron-cov allan`` (docs/cli.md, "allan").

:func:`read_allan_csv` reads τ and σ_A (two columns, an optional ``tau [s],adev [deg/hr]`` header
naming the units); :func:`read_rate_csv` a rate or specific-force record (one column). Both read
through the hardened :func:`micron_cov.scenario.inputs.read_input`, so the file is recorded as an
input that no output directory may overwrite, and name the line and column of a bad cell.
"""

from __future__ import annotations

import math
import stat

import numpy as np

from ..errors import MicronCovError, ScenarioError, shorten
from ..units import parse_quantity
from .inputs import decode_text, read_input

__all__ = ["read_allan_csv", "read_rate_csv", "AllanFileError", "MAX_CSV_BYTES"]


class AllanFileError(ScenarioError):
    """An Allan-deviation or rate-record CSV file is malformed.

    Parameters
    ----------
    path : str
        ``FILE, line L, column C (NAME)``: as much of it as applies.
    message : str
        What was expected, and what was found.
    """


#: Largest CSV file read [bytes] (a rate record of some ten million samples).
MAX_CSV_BYTES = 256 * 1024 * 1024


def _csv_rows(path):
    """The file's non-empty, non-comment rows as ``(line number, cells)``: a regular UTF-8 file of at
    most :data:`MAX_CSV_BYTES`, recorded as an input (no output directory may overwrite it)."""
    import csv

    shown = shorten(str(path), 120)

    def refuse(kind, detail):
        if kind == "missing":
            return AllanFileError(shown, "no such file")
        if kind == "directory" or (kind == "irregular" and stat.S_ISDIR(detail)):
            return AllanFileError(shown, "is a directory, expected a CSV file")
        if kind == "irregular":
            return AllanFileError(shown, "expected a CSV file (a regular file), got a FIFO, device or socket")
        if kind == "encoding":
            return AllanFileError(shown, f"expected UTF-8 text, got byte {detail[0]:#04x} at offset {detail[1]}")
        return AllanFileError(shown, f"cannot be read ({detail.strerror or detail})")

    data = read_input(path, MAX_CSV_BYTES, refuse)
    if len(data) > MAX_CSV_BYTES:
        raise AllanFileError(shown, f"larger than {MAX_CSV_BYTES // 2**20} MB")
    text = decode_text(data, refuse)
    try:
        rows = [
            (i + 1, r) for i, r in enumerate(csv.reader(text.splitlines())) if r and not r[0].lstrip().startswith("#")
        ]
    except csv.Error as exc:
        raise AllanFileError(shown, f"not a CSV file ({shorten(exc, 80)})") from None
    if not rows:
        raise AllanFileError(shown, "empty: expected a header such as 'tau [s],adev [deg/hr]' and rows")
    return rows


def _is_number(cell):
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _header_units(path, head, columns):
    """(factor of each column, kind) from a header's ``[unit]`` parts; kinds: ``time`` then the σ's."""
    import re

    factors, kind = [1.0] * len(columns), None
    for i, what in enumerate(columns):
        found = re.search(r"\[(.+)\]", head[i]) if i < len(head) else None
        if not found:
            continue
        unit = found.group(1).strip()
        if what == "time":
            factors[i] = parse_quantity(f"1 {unit}", "time", f"{shorten(path)}: column {i + 1} ({head[i].strip()})")
            continue
        for k, quantity in (("gyro", "rate"), ("accelerometer", "acceleration")):
            try:
                factors[i], kind = parse_quantity(f"1 {unit}", quantity, "σ"), k
                break
            except MicronCovError:
                continue
        else:
            raise AllanFileError(
                f"{shorten(path)}: column {i + 1} ({shorten(head[i].strip(), 40)})",
                f"expected a rate unit such as deg/hr or an acceleration unit such as ug, got '{shorten(unit, 40)}'",
            )
    return factors, kind


def _numbers(path, rows, width, names):
    """The rows as an (n, width) array of finite numbers, or the first bad cell named."""
    data = np.empty((len(rows), width))
    for k, (line, cells) in enumerate(rows):
        if len(cells) < width:
            raise AllanFileError(
                f"{shorten(path)}, line {line}", f"expected {width} column(s) ({', '.join(names)}), got {len(cells)}"
            )
        for c in range(width):
            try:
                data[k, c] = float(cells[c])
            except ValueError:
                raise AllanFileError(
                    f"{shorten(path)}, line {line}, column {c + 1} ({names[c]})",
                    f"expected a number, got '{shorten(cells[c], 40)}'",
                ) from None
            if not math.isfinite(data[k, c]):
                raise AllanFileError(
                    f"{shorten(path)}, line {line}, column {c + 1} ({names[c]})",
                    f"expected a finite number, got {cells[c]}",
                )
    return data


def read_allan_csv(path):
    """τ and σ_A of a CSV file: two columns, τ then σ, an optional header naming their units.

    A header such as ``tau [s],adev [deg/hr]`` gives the units (τ in ``s``, ``min`` or ``hr``;
    σ in any rate or acceleration unit of the scenario files); without one τ is in s and σ in SI.
    Lines starting with ``#`` are skipped.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    tau : ndarray [s]
    adev : ndarray [SI]
    kind : str or None
        ``"gyro"`` or ``"accelerometer"`` from the σ unit, None without a header.

    Raises
    ------
    AllanFileError
        A missing or unreadable file, a bad unit, a cell that is not a number, τ or σ not
        positive, τ repeated, or fewer than 3 rows; the message names the line and column.
    """
    rows = _csv_rows(path)
    head, factors, kind = rows[0][1], [1.0, 1.0], None
    if not _is_number(head[0]):
        factors, kind = _header_units(path, head, ("time", "sigma"))
        rows = rows[1:]
    data = _numbers(path, rows, 2, ("τ", "σ"))
    for c, name in ((0, "τ"), (1, "σ")):
        bad = np.flatnonzero(data[:, c] <= 0) if data.size else []
        if len(bad):
            line = rows[bad[0]][0]
            raise AllanFileError(
                f"{shorten(path)}, line {line}, column {c + 1} ({name})",
                f"expected {name} > 0, got {data[bad[0], c]:g}",
            )
    if data.shape[0] < 3:
        raise AllanFileError(shorten(path), f"expected at least 3 rows of τ and σ to fit, got {data.shape[0]}")
    if np.unique(data[:, 0]).size < data.shape[0]:
        raise AllanFileError(shorten(path), "expected each τ once, got a τ repeated")
    return data[:, 0] * factors[0], data[:, 1] * factors[1], kind


def read_rate_csv(path):
    """A rate (or specific-force) record: one column of samples, an optional header naming the unit.

    A header such as ``rate [deg/hr]`` (or ``f [ug]``) gives the unit and the kind; without one
    the samples are SI (rad/s). The sample interval is not in the file (``micron-cov allan
    --rate --dt``).

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    rate : ndarray, shape (n,) [SI]
        The samples.
    kind : str or None
        ``"gyro"`` or ``"accelerometer"`` from the unit, None without a header.

    Raises
    ------
    AllanFileError
        A missing or unreadable file, a bad unit, a cell that is not a number, or fewer than
        7 samples (three averaging times).
    """
    rows = _csv_rows(path)
    head, factors, kind = rows[0][1], [1.0], None
    if not _is_number(head[0]):
        factors, kind = _header_units(path, head, ("sigma",))
        rows = rows[1:]
    data = _numbers(path, rows, 1, ("rate",))
    if data.shape[0] < 7:
        raise AllanFileError(shorten(path), f"expected at least 7 samples (three averaging times), got {data.shape[0]}")
    return data[:, 0] * factors[0], kind
