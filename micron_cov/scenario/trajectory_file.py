"""Recorded trajectories: a CSV file of position, velocity and attitude, interpolated exactly once.

The file (docs/scenario.md, "A moving vehicle") has one header line naming ten
columns, each with its unit in brackets, in any order::

    t [s],latitude [deg],longitude [deg],altitude [m],v_N [m/s],v_E [m/s],v_D [m/s],roll [deg],pitch [deg],heading [deg]

Units may be spelt as anywhere in a scenario (``altitude [ft]``, ``v_N [kts]``,
``t [min]``, ``roll [rad]``). Times are taken relative to the first row (t = 0
there). Blank lines are ignored.

Interpolation and differentiation (the program's documented choice):

* position: cubic Hermite in (lat, lon, h) between rows, whose end slopes are the
  position rates of the recorded velocity (``v_N/(R_N+h)``, ``v_E/((R_E+h) cos lat)``,
  ``−v_D``) -- position and velocity stay consistent to third order;
* velocity v_L: a not-a-knot cubic spline of each NED component; dv_L/dt is the
  spline's exact derivative;
* attitude: a not-a-knot cubic spline of each Euler angle (roll and heading unwrapped
  first); the Euler rates are the spline's exact derivatives, and ω_IB^B, f^B follow
  from :func:`micron_cov.trajectory.kinematic_state`.

The interpolant is C² in velocity and attitude, so f^L and ω_IB^B are continuous.
Accuracy on a file sampled at 10 Hz from a segment trajectory: see
``docs/trajectories.md`` (cubic-spline derivatives err by O(Δt³ ⋅ v'''') on smooth
motion; within about 1 s of a jump in acceleration or Euler rate -- which a
sampled file cannot resolve -- the error is up to half the jump).
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np

from ..earth import sphere
from ..errors import ScenarioError, nearest_name
from ..trajectory import MIN_ALTITUDE, Motion, TrajectoryError, kinematic_state
from ..units import parse_quantity
from .inputs import note_input

__all__ = [
    "TrajectoryFileError",
    "RecordedTrajectory",
    "read_trajectory_file",
    "write_trajectory_file",
    "COLUMNS",
    "DEFAULT_UNITS",
    "DEFAULT_MAX_GAP",
]

#: Column names and the kind of quantity each holds.
COLUMNS = {
    "t": "time",
    "latitude": "angle",
    "longitude": "angle",
    "altitude": "length",
    "v_N": "velocity",
    "v_E": "velocity",
    "v_D": "velocity",
    "roll": "angle",
    "pitch": "angle",
    "heading": "angle",
}
#: Units written by :func:`write_trajectory_file` (the contract's header).
DEFAULT_UNITS = {
    "t": "s",
    "latitude": "deg",
    "longitude": "deg",
    "altitude": "m",
    "v_N": "m/s",
    "v_E": "m/s",
    "v_D": "m/s",
    "roll": "deg",
    "pitch": "deg",
    "heading": "deg",
}
#: Largest time between two rows accepted by default [s].
DEFAULT_MAX_GAP = 1.0

_HEADER_FIELD = re.compile(r"^\s*([A-Za-z_]\w*)\s*\[\s*([^\]]+?)\s*\]\s*$")


class TrajectoryFileError(TrajectoryError):
    """A trajectory file is malformed.

    Parameters
    ----------
    path : str
        ``FILE, row R (line L), column 'NAME'`` -- as much of it as applies.
    message : str
        What was expected, and what was found.
    """


def _where(file, row=None, line=None, column=None):
    parts = [str(file)]
    if row is not None:
        parts.append(f"row {row} (line {line})")
    elif line is not None:
        parts.append(f"line {line}")
    if column is not None:
        parts.append(f"column '{column}'")
    return ", ".join(parts)


class RecordedTrajectory(Motion):
    """A trajectory given at sample times, interpolated as the module docstring states.

    Parameters
    ----------
    time : array_like, shape (n,) [s]
        Strictly increasing sample times, n ≥ 2; the motion runs over
        ``[0, time[-1] − time[0]]``.
    latitude, longitude : array_like, shape (n,) [rad]
        Geodetic position (|latitude| < π/2).
    altitude : array_like, shape (n,) [m]
        Height above the earth model's surface.
    velocity : array_like, shape (n, 3) [m/s]
        v_L (NED).
    euler : array_like, shape (n, 3) [rad]
        (roll, pitch, heading), |pitch| < π/2.
    earth : EarthModel, optional
        Default the sphere of docs/model.md §1.
    source : str
        Where the samples came from (for messages).
    """

    def __init__(self, time, latitude, longitude, altitude, velocity, euler, earth=None, source=""):
        from scipy.interpolate import CubicHermiteSpline, CubicSpline

        earth = earth if earth is not None else sphere()
        t = np.asarray(time, float)
        t = t - t[0]
        super().__init__(earth, t[-1])
        self.source = source
        self.sample_times = t
        lat, h = np.asarray(latitude, float), np.asarray(altitude, float)
        v = np.asarray(velocity, float)
        pos = np.stack([lat, np.unwrap(np.asarray(longitude, float)), h], axis=-1)
        self._position = CubicHermiteSpline(t, pos, earth.position_rate(lat, h, v), axis=0)
        self._velocity = CubicSpline(t, v, axis=0)
        self._acceleration = self._velocity.derivative()
        e = np.array(euler, float)
        e[:, 0], e[:, 2] = np.unwrap(e[:, 0]), np.unwrap(e[:, 2])
        self._euler = CubicSpline(t, e, axis=0)
        self._euler_rates = self._euler.derivative()

    def _state(self, t):
        pos = self._position(t)
        lon = (pos[:, 1] + math.pi) % (2 * math.pi) - math.pi
        return kinematic_state(
            self.earth,
            t,
            pos[:, 0],
            lon,
            pos[:, 2],
            self._velocity(t),
            self._acceleration(t),
            self._euler(t),
            self._euler_rates(t),
        )


def _parse_header(fields, file):
    """Column name → (index, SI factor) from the header fields."""
    columns = {}
    for j, text in enumerate(fields):
        m = _HEADER_FIELD.match(text)
        if not m:
            raise TrajectoryFileError(
                _where(file, line=1, column=text.strip()),
                "expected a column such as 'latitude [deg]': a name and its unit in brackets",
            )
        name, unit = m.groups()
        if name not in COLUMNS:
            close = nearest_name(name, COLUMNS)
            hint = f" (did you mean '{close}'?)" if close else ""
            raise TrajectoryFileError(
                _where(file, line=1, column=text.strip()),
                f"unknown column '{name}'{hint}; expected {', '.join(COLUMNS)}",
            )
        if name in columns:
            raise TrajectoryFileError(_where(file, line=1, column=text.strip()), f"column '{name}' appears twice")
        try:
            factor = parse_quantity(f"1 {unit}", COLUMNS[name], "unit")
        except ScenarioError as exc:
            raise TrajectoryFileError(
                _where(file, line=1, column=text.strip()), f"cannot use the unit [{unit}]: {exc.message}"
            ) from None
        columns[name] = (j, factor)
    absent = [c for c in COLUMNS if c not in columns]
    if absent:
        raise TrajectoryFileError(_where(file, line=1), f"missing column(s) {', '.join(absent)}")
    return columns


def _read_rows(file, max_gap):
    """The SI sample arrays, each row checked."""
    text = Path(file).read_text(encoding="utf-8-sig")
    note_input(file)  # an input: no output directory may overwrite it
    lines = [(i + 1, row) for i, row in enumerate(csv.reader(text.splitlines())) if any(c.strip() for c in row)]
    if not lines or lines[0][0] != 1:
        raise TrajectoryFileError(_where(file, line=1), "expected a header line naming the columns")
    header = [c for c in lines[0][1]]
    columns = _parse_header(header, file)
    rows = lines[1:]
    if len(rows) < 2:
        raise TrajectoryFileError(str(file), f"expected at least 2 rows of samples, found {len(rows)}")
    data = {name: np.empty(len(rows)) for name in COLUMNS}
    for r, (line, fields) in enumerate(rows, start=1):
        if len(fields) != len(header):
            raise TrajectoryFileError(_where(file, r, line), f"expected {len(header)} values, found {len(fields)}")
        for name, (j, factor) in columns.items():
            try:
                value = float(fields[j])
            except ValueError:
                raise TrajectoryFileError(
                    _where(file, r, line, header[j].strip()), f"expected a number, got {fields[j].strip()!r}"
                ) from None
            if not math.isfinite(value):
                raise TrajectoryFileError(
                    _where(file, r, line, header[j].strip()), f"value is not finite: {fields[j].strip()!r}"
                )
            data[name][r - 1] = value * factor
        _check_row(data, r, line, file, header, columns, max_gap)
    return data


def _check_row(data, r, line, file, header, columns, max_gap):
    i = r - 1

    def where(name):
        return _where(file, r, line, header[columns[name][0]].strip())

    if abs(data["latitude"][i]) >= math.pi / 2:
        raise TrajectoryFileError(
            where("latitude"), "the latitude reaches ±90 deg (a pole); the NED frame is undefined there"
        )
    if abs(data["pitch"][i]) >= math.pi / 2:
        raise TrajectoryFileError(where("pitch"), "the pitch reaches ±90 deg; the Euler set is singular there")
    if data["altitude"][i] < MIN_ALTITUDE:
        raise TrajectoryFileError(
            where("altitude"),
            f"expected an altitude of at least {MIN_ALTITUDE / 1e3:g} km, "
            f"got {data['altitude'][i] / 1e3:g} km (the earth's centre is about 6371 km down)",
        )
    if i > 0:
        step = data["t"][i] - data["t"][i - 1]
        if step == 0:
            raise TrajectoryFileError(where("t"), f"duplicate time (the same as row {r - 1})")
        if step < 0:
            raise TrajectoryFileError(where("t"), f"times not sorted: earlier than row {r - 1}")
        if step > max_gap:
            raise TrajectoryFileError(
                where("t"), f"gap of {step:g} s after row {r - 1} exceeds the limit of {max_gap:g} s"
            )


#: How far a row's position may lie from the previous row's carried by their mean velocity [m]: this
#: much, plus :data:`CONSISTENCY_SHARE` of the distance flown and |Δv| Δt / 4 (twice the trapezoid's
#: error under an acceleration that changes within the interval).
CONSISTENCY_METRES = 10.0
CONSISTENCY_SHARE = 0.1


def _check_consistent(data, velocity, earth, file):
    """Refuse a file whose velocity contradicts its positions, naming the first row that does."""
    earth = sphere() if earth is None else earth
    lat, h, t = data["latitude"], data["altitude"], data["t"]
    r_n, r_e = earth.radii(0.5 * (lat[1:] + lat[:-1]))
    hm = 0.5 * (h[1:] + h[:-1])
    dlon = np.angle(np.exp(1j * np.diff(data["longitude"])))  # across ±180 deg
    moved = np.stack(
        [np.diff(lat) * (r_n + hm), dlon * (r_e + hm) * np.cos(0.5 * (lat[1:] + lat[:-1])), -np.diff(h)], axis=-1
    )
    dt = np.diff(t)[:, None]
    carried = 0.5 * (velocity[1:] + velocity[:-1]) * dt
    miss = np.linalg.norm(moved - carried, axis=-1)
    tol = (
        CONSISTENCY_METRES
        + CONSISTENCY_SHARE * np.linalg.norm(carried, axis=-1)
        + 0.25 * np.linalg.norm(np.diff(velocity, axis=0), axis=-1) * dt[:, 0]
    )
    bad = np.flatnonzero(~(miss <= tol))
    if bad.size:
        i = int(bad[0])
        raise TrajectoryFileError(
            f"{_where(file)}, row {i + 2}",
            f"the position moves {np.linalg.norm(moved[i]):.4g} m "
            f"from row {i + 1} in {dt[i, 0]:g} s, but the velocity carries it "
            f"{np.linalg.norm(carried[i]):.4g} m ({miss[i]:.3g} m apart; at most "
            f"{CONSISTENCY_METRES:g} m + {CONSISTENCY_SHARE:.0%} of the distance + "
            f"|Δv| Δt / 4 accepted): velocity and positions contradict each other",
        )


def read_trajectory_file(file, earth=None, max_gap=DEFAULT_MAX_GAP):
    """Read a recorded trajectory from a CSV file.

    Parameters
    ----------
    file : str or path-like
        The CSV file (header and columns as in the module docstring).
    earth : EarthModel, optional
        Earth for the interpolation and kinematics; default the sphere of docs/model.md §1.
    max_gap : float [s]
        Largest accepted time between consecutive rows.

    Returns
    -------
    RecordedTrajectory
        The interpolated motion, t = 0 at the first row.

    Raises
    ------
    TrajectoryFileError
        Naming the file, row and column: a missing, unknown or repeated column, a unit
        that does not parse or is of the wrong kind, a value that is not a finite number,
        an unsorted or duplicate time, a gap above ``max_gap``, |pitch| or |latitude|
        reaching 90 deg, a velocity that contradicts the positions (:func:`_check_consistent`),
        fewer than 2 rows, or an unreadable file.
    """
    try:
        data = _read_rows(file, max_gap)
    except OSError as exc:
        raise TrajectoryFileError(str(file), f"cannot read the trajectory file: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise TrajectoryFileError(str(file), "not a text (UTF-8) file") from None
    velocity = np.stack([data["v_N"], data["v_E"], data["v_D"]], axis=-1)
    _check_consistent(data, velocity, earth, file)
    euler = np.stack([data["roll"], data["pitch"], data["heading"]], axis=-1)
    return RecordedTrajectory(
        data["t"], data["latitude"], data["longitude"], data["altitude"], velocity, euler, earth, source=str(file)
    )


def write_trajectory_file(file, motion, times):
    """Write a motion's samples as a trajectory file (the contract's header and units).

    Parameters
    ----------
    file : str or path-like
        Destination CSV file.
    motion : Motion
        Any motion (segment trajectory, table motion, recorded trajectory).
    times : array_like [s]
        Sample times within ``[0, motion.duration]``.

    Returns
    -------
    Path
        The file written.
    """
    s = motion.state(np.atleast_1d(np.asarray(times, float)))
    deg = 180.0 / math.pi
    columns = [
        s.time,
        s.latitude * deg,
        s.longitude * deg,
        s.altitude,
        s.velocity[:, 0],
        s.velocity[:, 1],
        s.velocity[:, 2],
        s.euler[:, 0] * deg,
        s.euler[:, 1] * deg,
        s.euler[:, 2] * deg,
    ]
    header = ",".join(f"{name} [{unit}]" for name, unit in DEFAULT_UNITS.items())
    body = "\n".join(",".join(repr(float(x)) for x in row) for row in zip(*columns))
    path = Path(file)
    path.write_text(header + "\n" + body + "\n", encoding="utf-8")
    return path
