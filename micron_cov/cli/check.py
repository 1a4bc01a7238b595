"""``micron-cov check``: validate a scenario and read back what it will run, without running it."""

from __future__ import annotations

import math

import click

from ..durations import duration_text
from ..models.registry import model_names
from .common import fail
from .group import main

LABEL = 13  # width of the label column


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@click.option(
    "--model",
    type=click.Choice(model_names()),
    default=None,
    help="Check against this model instead of the scenario's.",
)
def check(scenario_file, model):
    """Validate the scenario in FILE and print what it means.

    Prints the model, the site, the attitude (C_ML and its 3-2-1 Euler
    angles) -- for a moving vehicle instead the earth model, the mount, the
    case attitude at t0 and the trajectory: its segments, duration, distance,
    extreme specific force and body rates --, the spin axes, the time grid,
    the vertical channel and its damping, the measurements (type, axes, σ, number of
    updates, first and last time), the alignment and filter blocks when given, the
    simulation block (loop frequencies, vibration) when given, every non-zero error source with its 1σ in display units, the events and the
    loader's notes. Exit code 0 if the file is valid, 2 (with a one-line
    error naming the key) if not. Nothing is written.

    \b
    Example:
      micron-cov check scenarios/lab_anaheim.yaml
    """
    from ..engine.plan import build_plan
    from ..models import build_model
    from ..scenario.loader import load_scenario

    scenario = load_scenario(scenario_file)
    build_plan(scenario)  # what every run refuses (an event or an update at the start) is refused here too
    name = model or scenario.model
    try:
        states = build_model(scenario, name).states
    except ImportError:
        fail(f"model: '{name}' is not available in this version of micron-cov")
    for line in describe(scenario, name, len(states)):
        click.echo(line)
    click.echo(f"{scenario_file}: valid")


def describe(scenario, model, n_states):
    """Lines that read a scenario back in display units.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    model : str
        The model it will run with.
    n_states : int
        That model's number of states.

    Returns
    -------
    list of str
        The report, one line per item.
    """
    from .. import sources as src
    from ..output import tables
    from ..states import describe_units
    from ..units import display_factor

    sc = scenario
    where = (
        _motion_lines(sc)
        if sc.moving
        else [
            f"  site       latitude {math.degrees(sc.latitude):.6f} deg",
            *_constants(sc),
            *_attitude_lines("  attitude", sc.C_ML),
        ]
    )
    lines = [
        f"scenario {sc.name}" + (f" ({sc.source})" if sc.source else ""),
        f"  model      {model}, {n_states} states",
        *where,
        f"  rsa        gamma1 = {_vector(sc.gamma1)} (L), gamma2 = {_vector(sc.gamma2)} (L), "
        f"angle {math.degrees(math.acos(max(-1.0, min(1.0, float(sc.gamma1 @ sc.gamma2))))):.6g} deg",
        f"  time       0 to {_time(sc.duration)}, step {_time(sc.step)} ({sc.n_steps} steps), "
        f"output every {_time(sc.output_step or sc.step)} ({len(sc.output_times())} rows)",
        f"  vertical   tau {_time(sc.tau_vertical)}, zeta {sc.zeta:g}",
        *tables.measurement_lines(sc),  # damping, measurements, alignment, filter
        *tables.simulation_lines(sc),
    ]  # micron-cov simulate's loops and vibration, when given
    sources = [s for s in src.all_sources(sc) if s.sigma != 0]
    lines.append(f"  sources    {len(sources)} non-zero (1σ)" if sources else "  sources    none (every σ is zero)")
    for s in sources:
        tau = f", correlation time {_time(s.correlation_time)}" if s.markov else ""
        lines.append(f"    {s.name:<30} {s.sigma / display_factor(s.unit):.6g} {s.unit}{tau}")
    if sc.mass_unbalance_coefficient:
        lines.append(
            f"    {'mass_unbalance.coefficient':<30} "
            f"{sc.mass_unbalance_coefficient / display_factor('deg/hr/g'):.6g} deg/hr/g (deterministic P_g)"
        )
    lines.append(f"  events     {len(sc.events)}" if sc.events else "  events     none")
    for i, event in enumerate(sc.events):
        lines.append(f"    [{i}] at {_time(event.time)}, the case turns to")
        lines += _attitude_lines("", event.C_ML)
    lines.append(f"  output     {describe_units(sc.output_units)}")
    lines += [f"note: {note}" for note in sc.notes]
    return lines


def _motion_lines(sc):
    """Earth, mount, motion (kind, duration, start) and the case at t0 of a moving scenario."""
    import numpy as np

    from ..output import tables

    motion = sc.trajectory
    earth = sc.earth
    if earth is None or earth.name == "sphere":
        lines = [
            "  earth      sphere"
            + (
                ""
                if earth is None
                else f", R = {earth.semi_major_axis:.10g} m, "
                f"g = {earth.surface_gravity:.10g} m/s^2 at the surface, Ω = {earth.rate:.10g} rad/s"
            )
        ]
    else:
        lines = [
            f"  earth      {earth.name}, a = {earth.semi_major_axis:.10g} m, f = 1/{1 / earth.flattening:.12g}, "
            f"Ω = {earth.rate:.10g} rad/s"
        ]
    c_mb = sc.C_MB if sc.C_MB is not None else np.eye(3)
    lines += _attitude_lines("  mount", c_mb, "C_MB")
    if sc.duration < motion.duration:
        lines.append(f"  run        stops at {_time(sc.duration)} of the motion's {_time(motion.duration)}")
    lines += _attitude_lines("  case at t0", sc.C_ML)
    # the motion itself: kind, start, segments, distance, extremes (the earth line is already above)
    lines += [line for line in tables.trajectory_lines(sc) if not line.startswith("  earth")]
    return lines


def _constants(sc):
    c = sc.constants
    return [f"  constants  R = {c.earth_radius:.10g} m, g = {c.gravity:.10g} m/s^2, Ω = {c.earth_rate:.10g} rad/s"]


def euler_angles(c_ml):
    """3-2-1 Euler angles of a case-to-level DCM (inverse of :func:`micron_cov.frames.euler_to_dcm`).

    Parameters
    ----------
    c_ml : ndarray, shape (3, 3)
        ``C_M^L = R_z(heading) R_y(pitch) R_x(roll)``.

    Returns
    -------
    tuple of float [rad]
        ``(roll, pitch, heading)``, pitch in [−π/2, π/2].
    """
    pitch = -math.asin(max(-1.0, min(1.0, float(c_ml[2, 0]))))
    roll = math.atan2(float(c_ml[2, 1]), float(c_ml[2, 2]))
    heading = math.atan2(float(c_ml[1, 0]), float(c_ml[0, 0]))
    return roll, pitch, heading


def _attitude_lines(head, c_ml, name="C_ML"):
    """A DCM as three rows and its Euler angles, under a label padded to :data:`LABEL` columns."""
    roll, pitch, heading = (math.degrees(a) + 0.0 for a in euler_angles(c_ml))
    rows = [" ".join(f"{v + 0.0:+.6f}" for v in row) for row in c_ml]
    pad = " " * LABEL
    gap = " " * (len(name) + 1)
    return [
        f"{head:<{LABEL}}{name} [{rows[0]}]",
        f"{pad}{gap}[{rows[1]}]",
        f"{pad}{gap}[{rows[2]}]",
        f"{pad}3-2-1 roll {roll:.6g} deg, pitch {pitch:.6g} deg, heading {heading:.6g} deg",
    ]


def _vector(v):
    return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"


def _time(seconds):
    """A time in the unit that reads best (:func:`micron_cov.durations.duration_text`); ``none`` for no time."""
    return duration_text(seconds) if math.isfinite(seconds) else "none"
