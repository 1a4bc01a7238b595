"""Run files: the signed navigation errors of one test run, as a CSV file with a metadata header.

A run file is what ``micron-cov evaluate`` reads and :func:`write_run` writes
(docs/scenario.md, "Run files")::

    # type: lab_stationary
    # latitude: 33.835 deg
    # attitude: heading 45 deg
    # duration: 4 hr
    t [hr],dr_N [nm],dr_E [nm],dv_N [ft/s],dv_E [ft/s]
    0,0,0,0.01,-0.02
    0.0166666666667,0.0011,-0.0004,0.05,-0.03
    ...

* Leading ``# key: value`` lines are the run's metadata (:data:`META_KEYS`; every
  other key is an error). They sit in the run's own file, not in a sidecar, so a
  run cannot be separated from its description, and a file without them -- the
  ``errors.csv`` of ``micron-cov simulate`` -- is a run file too.
* Then one header line: the time ``t [UNIT]`` first (``s``, ``min`` or ``hr``; any
  time unit parses), then any of the nine navigation states ``psi_N … dr_D`` as
  ``STATE [UNIT]`` -- the columns of ``rms.csv`` -- in any order, each at most once.
* Then at least :data:`MIN_ROWS` rows of numbers, times strictly increasing, every
  value finite. Blank lines are skipped.

Every problem raises :class:`RunFileError` naming the file, the row (and its line)
and the column.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ArgumentTypeError, ScenarioError, nearest_name, shorten
from ..states import NAV_STATES
from ..units import display_factor, parse_quantity
from .inputs import decode_text, read_input

__all__ = [
    "RunFileError",
    "RunRecord",
    "read_run",
    "read_runs",
    "write_run",
    "META_KEYS",
    "RUN_TYPES",
    "RUN_GROUPS",
    "STATE_KINDS",
    "MIN_ROWS",
    "MAX_BYTES",
    "DEFAULT_UNITS",
]

#: Largest magnitude of a value in a run file [SI]: its square, summed over any run, stays far from overflow.
MAX_VALUE = 1e100

#: Kind of quantity of each navigation state (for :func:`micron_cov.units.parse_quantity`).
STATE_KINDS = {s.name: {"psi": "angle", "dv": "velocity", "dr": "length"}[s.name.split("_")[0]] for s in NAV_STATES}
#: Units :func:`write_run` uses when none are given (those of ``rms.csv``'s defaults; time in s).
DEFAULT_UNITS = {"t": "s", **{s.name: s.unit for s in NAV_STATES}}

#: Metadata keys: name -> kind of value ("text" or a quantity kind parsed with its unit).
META_KEYS = {
    "type": "text",  # the kind of test (RUN_TYPES, or any other word)
    "latitude": "angle",  # site latitude
    "attitude": "text",  # the case attitude, as the tester describes it
    "duration": "time",  # length of the navigation run
    "test": "text",  # the test's number or name
    "initial_azimuth_error": "angle",  # measured at the end of alignment (Fig. 4.2-3)
    "note": "text",  # anything else
}
#: The test types of Table 4.2-1 (a run may name another type; it is then its own group).
RUN_TYPES = (
    "lab_stationary",
    "lab_attitude_changes",
    "scorsby",
    "linear_vibration",
    "correlated_vibration",
    "angular_rates",
    "shock",
    "low_temperature",
    "van_stationary",
    "van_moving",
)
#: The four symbol classes of Figs. 4.2-1 and 4.2-2, by test type.
RUN_GROUPS = {
    "lab_stationary": "lab, stationary",
    "lab_attitude_changes": "lab, stationary",
    **{t: "lab, environmental" for t in RUN_TYPES[2:8]},
    "van_stationary": "van, stationary",
    "van_moving": "van, moving",
}
#: Fewest rows of a run: a straight line with intercept through 3 points leaves one residual.
MIN_ROWS = 3
#: Largest run file read [bytes] (12 hr at 1 s in nine columns is about 6 MB).
MAX_BYTES = 256 * 1024 * 1024
#: Longest text of a metadata value [characters].
MAX_META_TEXT = 200

_HEADER_FIELD = re.compile(r"^\s*([A-Za-z_]\w*)\s*\[\s*([^\]]+?)\s*\]\s*$")
_META_LINE = re.compile(r"^#\s*([A-Za-z_]\w*)\s*:\s*(.*?)\s*$")
_TYPE_WORD = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")


class RunFileError(ScenarioError):
    """A run file is malformed.

    Parameters
    ----------
    path : str
        ``FILE, row R (line L), column 'NAME'`` -- as much of it as applies.
    message : str
        What was expected, and what was found.
    """


@dataclass(frozen=True)
class RunRecord:
    """One run: signed navigation errors at sample times, and what the run was.

    Parameters
    ----------
    name : str
        The file's stem (``lab_07`` for ``runs/lab_07.csv``).
    times : ndarray, shape (N,) [s]
        Strictly increasing sample times, as in the file (not shifted to zero).
    states : tuple of str
        The navigation states present, in file order (``("dr_N", "dr_E", "dv_N", "dv_E")``).
    values : ndarray, shape (N, len(states)) [SI: rad, m/s, m]
        Signed errors (navigator minus reference), L frame (N, E, D).
    meta : dict
        The metadata lines: ``type``, ``attitude``, ``test``, ``note`` as text;
        ``latitude`` [rad], ``duration`` [s], ``initial_azimuth_error`` [rad] as floats.
        Only the keys the file gives.
    """

    name: str
    times: np.ndarray
    states: tuple
    values: np.ndarray
    meta: dict = field(default_factory=dict)

    def column(self, state):
        """The history of one state, or None when the run does not have it.

        Parameters
        ----------
        state : str
            A navigation state name (``dr_N``).

        Returns
        -------
        ndarray, shape (N,) [SI] or None
            The signed errors.
        """
        return self.values[:, self.states.index(state)] if state in self.states else None

    @property
    def run_type(self):
        """The ``type`` metadata, or ``"unspecified"``."""
        return self.meta.get("type", "unspecified")

    @property
    def group(self):
        """The symbol class of Figs. 4.2-1/4.2-2 (:data:`RUN_GROUPS`), else the run type itself."""
        return RUN_GROUPS.get(self.run_type, self.run_type)


def _where(file, row=None, line=None, column=None):
    parts = [shorten(str(file), 120)]
    if row is not None:
        parts.append(f"row {row} (line {line})")
    elif line is not None:
        parts.append(f"line {line}")
    if column is not None:
        parts.append(f"column '{shorten(column)}'")
    return ", ".join(parts)


def _read_text(file):
    """The file's text: a regular file of at most MAX_BYTES, UTF-8; a FIFO or device is refused unopened."""
    shown = shorten(str(file), 120)

    def refuse(kind, detail):
        if kind == "missing":
            return RunFileError(shown, "run file not found")
        if kind == "directory" or (kind == "irregular" and stat.S_ISDIR(detail)):
            return RunFileError(shown, "expected a run file (CSV), got a directory")
        if kind == "irregular":
            return RunFileError(shown, "expected a run file (a regular file), got a FIFO, device or socket")
        if kind == "encoding":
            return RunFileError(shown, f"expected UTF-8 text, got byte {detail[0]:#04x} at offset {detail[1]}")
        return RunFileError(shown, f"cannot read the run file: {detail.strerror or detail}")

    data = read_input(file, MAX_BYTES, refuse)
    if len(data) > MAX_BYTES:
        raise RunFileError(shown, f"larger than {MAX_BYTES // 2**20} MB")
    return decode_text(data, refuse)


def _parse_meta(key, value, file, line):
    """One metadata line's value: text, or a quantity in SI."""
    if key not in META_KEYS:
        close = nearest_name(key, META_KEYS)
        hint = f" (did you mean '{close}'?)" if close else ""
        raise RunFileError(
            _where(file, line=line), f"unknown metadata key '{shorten(key)}'{hint}; expected {', '.join(META_KEYS)}"
        )
    if not value:
        raise RunFileError(_where(file, line=line), f"metadata '{key}' has no value")
    if len(value) > MAX_META_TEXT:
        raise RunFileError(_where(file, line=line), f"metadata '{key}' longer than {MAX_META_TEXT} characters")
    kind = META_KEYS[key]
    if kind == "text":
        if key == "type" and not _TYPE_WORD.match(value):
            raise RunFileError(
                _where(file, line=line),
                f"metadata 'type' must be one word such as '{RUN_TYPES[0]}', got {shorten(repr(value))}",
            )
        return value
    try:
        si = parse_quantity(value, kind, key)
    except ScenarioError as exc:
        raise RunFileError(_where(file, line=line), f"metadata {exc.path}: {exc.message}") from None
    if key == "latitude" and abs(si) > math.pi / 2:
        raise RunFileError(_where(file, line=line), f"metadata 'latitude' beyond ±90 deg: {value!r}")
    if key == "duration" and si <= 0:
        raise RunFileError(_where(file, line=line), f"metadata 'duration' must be positive, got {value!r}")
    return si


def _parse_header(fields, file, line):
    """The state names and the SI factor of every column (time first)."""
    names, factors = [], []
    for j, text in enumerate(fields):
        m = _HEADER_FIELD.match(text)
        if not m:
            raise RunFileError(
                _where(file, line=line, column=text.strip()),
                "expected a column such as 'dr_N [nm]': a name and its unit in brackets",
            )
        name, unit = m.groups()
        if j == 0:
            if name != "t":
                raise RunFileError(
                    _where(file, line=line, column=text.strip()),
                    "the first column must be the time, 't [s]' or 't [hr]'",
                )
            kind = "time"
        elif name not in STATE_KINDS:
            close = nearest_name(name, STATE_KINDS)
            hint = f" (did you mean '{close}'?)" if close else ""
            raise RunFileError(
                _where(file, line=line, column=text.strip()),
                f"unknown column '{shorten(name)}'{hint}; expected navigation states {', '.join(STATE_KINDS)}",
            )
        else:
            kind = STATE_KINDS[name]
        if name in names:
            raise RunFileError(_where(file, line=line, column=text.strip()), f"column '{name}' appears twice")
        try:
            factor = parse_quantity(f"1 {unit}", kind, "unit")
        except ScenarioError as exc:
            detail = exc.message.rstrip(": ")  # a parser error without text leaves a bare colon
            raise RunFileError(
                _where(file, line=line, column=text.strip()), f"cannot use the unit [{shorten(unit)}]: {detail}"
            ) from None
        names.append(name)
        factors.append(factor)
    if len(names) < 2:
        raise RunFileError(
            _where(file, line=line),
            f"missing columns: expected the time and at least one navigation state ({', '.join(STATE_KINDS)})",
        )
    return tuple(names[1:]), np.array(factors)


def _split(text, file):
    """Metadata lines, the header line and the data lines, each with its line number."""
    meta_lines, header, rows = [], None, []
    for number, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if not stripped:
            continue
        if header is None and stripped.startswith("#"):
            if stripped.strip("#").strip():
                meta_lines.append((number, stripped))
            continue
        if header is None:
            header = (number, stripped)
        elif stripped.startswith("#"):  # a comment among the rows: skipped, as CSV readers that skip '#' do
            m = _META_LINE.match(stripped)
            if m and m.group(1) in META_KEYS:
                raise RunFileError(
                    _where(file, line=number),
                    f"metadata '{m.group(1)}' after the header line: metadata lines come before it",
                )
        else:
            rows.append((number, raw))
    if header is None:
        raise RunFileError(_where(file), "expected a header line such as 't [s],dr_N [nm],dr_E [nm]'")
    return meta_lines, header, rows


def _values(rows, width, file, header_fields):
    """The numbers of every data row, checked: field count, number, finite."""
    body = "\n".join(raw for _, raw in rows)
    try:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("error")
            data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, dtype=float, comments=None)
        if data.shape == (len(rows), width) and np.isfinite(data).all():
            return data
    except (ValueError, Warning):
        pass
    return _values_slowly(rows, width, file, header_fields)


def _values_slowly(rows, width, file, header_fields):
    """Row by row, to name the first bad value's row and column."""
    data = np.empty((len(rows), width))
    for r, (number, fields) in enumerate(zip((n for n, _ in rows), csv.reader(raw for _, raw in rows)), start=1):
        if len(fields) != width:
            raise RunFileError(_where(file, r, number), f"expected {width} values, found {len(fields)}")
        for j, text in enumerate(fields):
            try:
                value = float(text)
            except ValueError:
                raise RunFileError(
                    _where(file, r, number, header_fields[j].strip()),
                    f"expected a number, got {shorten(repr(text.strip()))}",
                ) from None
            if not math.isfinite(value):
                raise RunFileError(
                    _where(file, r, number, header_fields[j].strip()), f"value is not finite: {text.strip()!r}"
                )
            data[r - 1, j] = value
    return data


def _check_magnitudes(data, raw, rows, file, header_fields):
    """Every value at most :data:`MAX_VALUE` in SI (finite once converted), else the first offending cell."""
    bad = np.argwhere(~(np.abs(data) <= MAX_VALUE))
    if bad.size:
        r, j = (int(k) for k in bad[0])
        raise RunFileError(
            _where(file, r + 1, rows[r][0], header_fields[j].strip()),
            f"value too large: {raw[r, j]:g} is beyond {MAX_VALUE:g} in SI units (m, m/s, rad, s), "
            "and the figures square and sum the values",
        )


def _check_times(times, rows, file, column):
    """Strictly increasing times, else the first offending row."""
    steps = np.diff(times)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        r = int(bad[0]) + 2
        what = "duplicate time (the same as row" if steps[bad[0]] == 0 else "times not sorted (earlier than row"
        raise RunFileError(_where(file, r, rows[r - 1][0], column), f"{what} {r - 1})")


def read_run(path):
    """Read one run file.

    Parameters
    ----------
    path : str or path-like
        The CSV run file (module docstring).

    Returns
    -------
    RunRecord
        Times [s] and signed errors [SI], metadata parsed.

    Raises
    ------
    RunFileError
        Naming the file, row and column: unreadable or non-regular file, not UTF-8,
        unknown or valueless metadata key, a metadata quantity that does not parse,
        no header, a first column that is not the time, an unknown or repeated
        column, no state column, a unit that does not parse or is of the wrong kind,
        a row with too few or too many values, a value that is not a finite number,
        an unsorted or duplicate time, fewer than :data:`MIN_ROWS` rows.
    ArgumentTypeError
        If ``path`` is not a str or path-like.
    """
    if isinstance(path, bytes) or not isinstance(path, (str, os.PathLike)):
        raise ArgumentTypeError(f"run file: expected a file path (str or path-like), got {type(path).__name__}")
    file = os.fspath(path)
    text = _read_text(file)
    meta_lines, (header_line, header_text), rows = _split(text, file)
    meta = {}
    for number, line in meta_lines:
        m = _META_LINE.match(line)
        if not m:
            raise RunFileError(
                _where(file, line=number),
                f"expected a metadata line '# key: value' ({', '.join(META_KEYS)}), got {shorten(repr(line))}",
            )
        key, value = m.groups()
        if key in meta:
            raise RunFileError(_where(file, line=number), f"metadata '{key}' given twice")
        meta[key] = _parse_meta(key, value, file, number)
    header_fields = next(csv.reader([header_text]))
    states, factors = _parse_header(header_fields, file, header_line)
    if len(rows) < MIN_ROWS:
        raise RunFileError(
            _where(file),
            f"too few rows: expected at least {MIN_ROWS} (a straight-line fit needs them), found {len(rows)}",
        )
    raw = _values(rows, len(header_fields), file, header_fields)
    with np.errstate(over="ignore"):  # a value that overflows in SI is refused below, by row and column
        data = raw * factors
    _check_magnitudes(data, raw, rows, file, header_fields)
    _check_times(data[:, 0], rows, file, header_fields[0].strip())
    return RunRecord(Path(file).stem, data[:, 0].copy(), states, np.ascontiguousarray(data[:, 1:]), meta)


def read_runs(paths):
    """Read several run files, in the order given.

    Parameters
    ----------
    paths : iterable of str or path-like
        Run files.

    Returns
    -------
    tuple of RunRecord
        One per file.

    Raises
    ------
    RunFileError
        For the first bad file (see :func:`read_run`), or when two files share a stem
        (the runs would share a name in ``metrics.csv``), or when no file is given.
    """
    records, seen = [], {}
    for path in paths:
        record = read_run(path)
        if record.name in seen:
            raise RunFileError(
                _where(os.fspath(path)),
                f"a second run named '{record.name}' (the first is "
                f"{shorten(str(seen[record.name]), 120)}); run names are file stems and must differ",
            )
        seen[record.name] = os.fspath(path)
        records.append(record)
    if not records:
        raise RunFileError("", "no run files given")
    return tuple(records)


def _meta_text(key, value):
    """A metadata value as written: text as is, quantities in deg, hr (s where hours are inexact) or arcmin, 12 digits."""
    kind = META_KEYS[key]
    if kind == "text":
        return str(value)

    unit = {"angle": "deg", "time": "hr"}[kind] if key != "initial_azimuth_error" else "arcmin"
    text = f"{float(value) / display_factor(unit):.12g}"
    if kind == "time" and float(text) * display_factor(unit) != float(value):
        unit, text = "s", f"{float(value):.12g}"  # a duration that hours do not hold exactly (7230 s)
    return f"{text} {unit}"


def write_run(path, record, units=None):
    """Write a run file that :func:`read_run` reads back (12 significant digits).

    Parameters
    ----------
    path : str or path-like
        Destination CSV file.
    record : RunRecord
        The run; its ``meta`` keys must be :data:`META_KEYS`.
    units : dict, optional
        Display unit per column: ``"t"`` and state names (``{"t": "hr", "dr_N": "nm"}``),
        or the families ``"psi"``, ``"dv"``, ``"dr"``; missing ones take :data:`DEFAULT_UNITS`.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        If a metadata key, a state or a unit is unknown.
    """
    units = dict(units or {})
    unknown_meta = [k for k in record.meta if k not in META_KEYS]
    unknown_states = [s for s in record.states if s not in STATE_KINDS]
    if unknown_meta or unknown_states:
        raise ValueError(
            f"cannot write run {record.name!r}: unknown metadata {unknown_meta} or states {unknown_states}"
        )
    columns = ("t",) + tuple(record.states)
    chosen = [units.get(c, units.get(c.split("_")[0], DEFAULT_UNITS[c])) for c in columns]
    factors = np.array([display_factor(u) for u in chosen])
    lines = [f"# {k}: {_meta_text(k, v)}" for k, v in record.meta.items()]
    lines.append(",".join(f"{c} [{u}]" for c, u in zip(columns, chosen)))
    out = io.StringIO()
    np.savetxt(out, np.column_stack([record.times, record.values]) / factors, delimiter=",", fmt="%.12g")
    target = Path(path)
    target.write_text("\n".join(lines) + "\n" + out.getvalue(), encoding="utf-8")
    return target
