"""The true motion of a moving scenario: ground track, altitude, speed and attitude."""

from __future__ import annotations

import math

import numpy as np

from .layout import (
    BOUNDARY_LABEL,
    figure_legend,
    interior_boundaries,
    mark_boundaries,
    pyplot,
    readable_ticks,
    save,
    time_axis,
    time_unit,
)

__all__ = [
    "altitude_unit",
    "trajectory_figure",
    "plot_trajectory",
    "ground_track",
    "TRACK_SAMPLES",
    "LONG_FLIGHT",
    "MAX_WRAPS",
]

#: Sample intervals of the motion in the figure (the boundaries are added).
TRACK_SAMPLES = 4000
#: Most wraps of the heading through 360 deg drawn wrapped (more: the unwrapped heading).
MAX_WRAPS = 20
#: Farthest distance from the start [m] up to which the track is drawn in north/east distance.
LONG_FLIGHT = 500e3


def ground_track(motion, state):
    """The ground track: north and east distance from the start, or latitude and longitude for long flights.

    North and east are the local flat projection at the start,
    ``(lat − lat₀)(R_N + h₀)`` and ``(lon − lon₀)(R_E + h₀) cos lat₀``; beyond
    :data:`LONG_FLIGHT` from the start the track is drawn in degrees instead.

    Parameters
    ----------
    motion : Motion
        The motion (its earth model).
    state : KinematicState
        The motion at the sample times (first sample: the start).

    Returns
    -------
    east, north : ndarray
        Horizontal and vertical coordinates of the track, in ``unit``.
    unit : str
        ``m``, ``km`` or ``deg`` (then east is longitude, north latitude).
    """
    lat0, lon0, h0 = float(state.latitude[0]), float(state.longitude[0]), float(state.altitude[0])
    r_n, r_e = (float(r) for r in motion.earth.radii(lat0))
    dlon = (state.longitude - lon0 + math.pi) % (2 * math.pi) - math.pi
    north = (state.latitude - lat0) * (r_n + h0)
    east = dlon * (r_e + h0) * math.cos(lat0)
    far = float(np.hypot(north, east).max())
    if far > LONG_FLIGHT:
        return np.degrees(lon0 + dlon), np.degrees(state.latitude), "deg"
    if far >= 10e3:
        return east / 1000.0, north / 1000.0, "km"
    return east, north, "m"


def _sample_times(motion, duration):
    times = np.linspace(0.0, duration, TRACK_SAMPLES + 1)
    return np.union1d(times, interior_boundaries(motion, duration))


def _wrapped_heading(heading):
    """Heading in [0, 360) deg with a gap (NaN) where it wraps, so no line crosses the panel."""
    deg = np.degrees(heading) % 360.0
    jumps = np.flatnonzero(np.abs(np.diff(deg)) > 180.0) + 1
    return np.insert(deg, jumps, np.nan), jumps


def _track_panel(ax, motion, state, times):
    """The ground track; returns its length unit (``m``, ``km`` or ``deg``)."""
    east, north, unit = ground_track(motion, state)
    ax.plot(east, north, lw=1.2, color="tab:blue")
    ax.plot(east[:1], north[:1], "o", color="tab:green", label="start")
    ax.plot(east[-1:], north[-1:], "s", color="tab:red", label="end")
    at = np.searchsorted(times, interior_boundaries(motion, float(times[-1])))
    if at.size:
        ax.plot(east[at], north[at], "d", color="tab:purple", ms=5, ls="none", label=BOUNDARY_LABEL)
    if unit == "deg":
        ax.set_xlabel("longitude [deg]")
        ax.set_ylabel("latitude [deg]")
    else:
        ax.set_xlabel(f"east of the start [{unit}]")
        ax.set_ylabel(f"north of the start [{unit}]")
    if max(float(np.ptp(east)), float(np.ptp(north))) == 0.0:  # a fixed site: a point in a small window
        ax.set_xlim(float(east[0]) - 1.0, float(east[0]) + 1.0)
        ax.set_ylim(float(north[0]) - 1.0, float(north[0]) + 1.0)
    elif unit != "deg":
        ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("ground track", fontsize=10)
    ax.legend(fontsize=7)
    return unit


def altitude_unit(track_unit, altitude):
    """The altitude's unit: the ground track's length unit, so that both read in one unit.

    Parameters
    ----------
    track_unit : str
        The track's unit (:func:`ground_track`): ``m``, ``km`` or ``deg``.
    altitude : ndarray [m]
        The altitudes drawn.

    Returns
    -------
    factor : float [m]
        Metres per unit.
    name : str
        ``m`` or ``km`` (``km`` beside a track in degrees when the altitude reaches 1 km).
    """
    if track_unit == "km" or (track_unit == "deg" and float(np.max(np.abs(altitude))) >= 1000.0):
        return 1000.0, "km"
    return 1.0, "m"


def trajectory_figure(motion, duration=None, title=None):
    """The figure of :func:`plot_trajectory`, not yet written (to inspect or write elsewhere).

    Parameters
    ----------
    motion : Motion
        A segment trajectory, table motion or recorded trajectory.
    duration : float, optional [s]
        The part of the motion drawn, ``[0, duration]``; default all of it.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib Figure
        Six panels: ground track, altitude, speed (top row), roll, pitch, heading
        (bottom row); the five time panels share the time axis.
    """
    duration = float(motion.duration if duration is None else min(duration, motion.duration))
    times = _sample_times(motion, duration)
    s = motion.state(times)
    t, t_label = time_axis(times)
    factor, _ = time_unit(duration)
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(13.0, 6.6), constrained_layout=True)
    track, alt, speed, roll, pitch, heading = axes.flat
    track_unit = _track_panel(track, motion, s, times)
    alt_factor, alt_unit = altitude_unit(track_unit, s.altitude)
    heading_deg, jumps = _wrapped_heading(s.euler[:, 2])
    t_heading = np.insert(t, jumps, np.nan)
    wrapped = jumps.size <= MAX_WRAPS
    if not wrapped:  # many turns (a rate table): the unwrapped heading reads better than a solid band
        heading_deg, t_heading = np.degrees(np.unwrap(s.euler[:, 2])), t
    curves = (
        (alt, t, s.altitude / alt_factor, "altitude", "altitude", alt_unit),
        (speed, t, np.linalg.norm(s.velocity, axis=-1), "speed |v|", "speed", "m/s"),
        (roll, t, np.degrees(s.euler[:, 0]), "roll", "roll", "deg"),
        (pitch, t, np.degrees(s.euler[:, 1]), "pitch", "pitch", "deg"),
        (heading, t_heading, heading_deg, "heading" if wrapped else "heading (unwrapped)", "heading", "deg"),
    )
    for ax, x, y, name, quantity, unit in curves:
        ax.plot(x, y, lw=1.2)
        if np.nanmax(y) == np.nanmin(y):  # a constant: a window of ±1 unit around it
            ax.set_ylim(float(np.nanmin(y)) - 1.0, float(np.nanmin(y)) + 1.0)
        ax.set_title(name, fontsize=10)
        ax.set_ylabel(f"{quantity} [{unit}]")
        ax.set_xlabel(t_label)
        ax.set_xlim(0.0, t[-1])
        ax.grid(True, alpha=0.3)
        readable_ticks(ax.yaxis)
    track.grid(True, alpha=0.3)
    if wrapped:
        heading.set_ylim(-10.0, 370.0)
        heading.set_yticks([0, 90, 180, 270, 360])
    time_panels = [alt, speed, roll, pitch, heading]
    if mark_boundaries(time_panels, motion, factor, duration):
        figure_legend(fig, time_panels, loc="outside lower center")
    if title:
        fig.suptitle(title)
    return fig


def plot_trajectory(path, motion, duration=None, title=None):
    """Ground track, altitude, speed and attitude of a motion against time, as a PNG.

    The ground track is north/east distance from the start (latitude/longitude
    beyond :data:`LONG_FLIGHT`), the altitude in the track's length unit (:func:`altitude_unit`),
    every axis labelled with its quantity and unit; the segment boundaries are marked on every
    panel (points on the track, dashed lines against time).

    Parameters
    ----------
    path : path-like
        PNG to write.
    motion : Motion
        A segment trajectory, table motion or recorded trajectory.
    duration : float, optional [s]
        The part of the motion drawn (the run's duration); default all of it.
    title : str, optional
        Figure title (the scenario name).

    Returns
    -------
    path-like
        ``path``.
    """
    return save(trajectory_figure(motion, duration, title), path)
