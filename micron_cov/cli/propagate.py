"""``micron-cov propagate``: one covariance run, its files and its summary."""

from __future__ import annotations

import click

from ..durations import duration_text
from ..errors import shorten
from .common import (
    default_outdir,
    fail,
    load_with_units,
    model_option,
    output_option,
    parse_only,
    print_nav_table,
    psd_text,
    quiet_option,
    units_option,
)
from .group import main
from .preflight import check_run, note_first_compile, yes_option
from .progress import RunProgress, run_log

FORMATS = ("csv", "json", "npz")


#: Every file this command can write (DIR/.micron-cov.json records which ones a run wrote).
PROPAGATE_FILES = (
    "rms.csv",
    "rms.json",
    "covariance.npz",
    "summary.json",
    "rms.png",
    "trajectory.csv",
    "trajectory.png",
    "updates.csv",
)


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@output_option("rms.csv and summary.json", "out/NAME")
@click.option(
    "--plot",
    is_flag=True,
    help="Also write rms.png (ψ, velocity, position histories) and, for a moving scenario, trajectory.png.",
)
@model_option
@click.option(
    "--only",
    metavar="NAME[,NAME…]",
    default=None,
    help="Keep only these error sources (e.g. mesg1.bias_drift.x, accelerometer.bias, mesg1, aro).",
)
@click.option(
    "--format",
    "formats",
    metavar="FMT[,FMT…]",
    default="csv",
    show_default=True,
    help="Result files besides summary.json: csv (rms.csv), json (rms.json), "
    "npz (covariance.npz, full covariance snapshots).",
)
@click.option(
    "--snapshots",
    metavar="TIME[,TIME…]",
    default=None,
    help="Times of the full covariance snapshots in covariance.npz, e.g. '1h,6h,12h' "
    "(implies --format npz; default: the final time).",
)
@click.option(
    "--progress/--no-progress",
    "show_progress",
    default=None,
    help="Show progress [default: a bar on a terminal for runs longer than about a second].",
)
@units_option
@quiet_option
@yes_option
def propagate(scenario_file, outdir, plot, model, only, formats, snapshots, show_progress, units, quiet, yes):
    """Propagate the covariance of the scenario in FILE.

    Writes DIR/rms.csv (RMS of every state at every output time, display
    units), DIR/summary.json (terminal and peak RMS in SI, PSD checks, run
    log), with --format json DIR/rms.json, with --format npz or --snapshots
    DIR/covariance.npz, and with --plot DIR/rms.png. An aided scenario (a
    measurements block) also writes DIR/updates.csv. A moving scenario also
    writes DIR/trajectory.csv (the true motion at the output times) and, with
    --plot, DIR/trajectory.png. Files appear only when
    the run has succeeded; Ctrl-C, SIGTERM or SIGHUP leave none (exit codes
    130, 143, 129).

    \b
    Example:
      micron-cov propagate scenarios/fig_3_3_2.yaml -o out/fig332 --plot
      micron-cov propagate scenarios/lab_anaheim.yaml --only mesg1.bias_drift.x
      micron-cov propagate scenarios/lab_anaheim.yaml --snapshots 1h,6h,12h
    """
    from ..analysis.propagate import propagate as run_propagation
    from ..output.outdir import ResultWriter
    from ..output.results import write_covariance_npz, write_rms_csv, write_rms_json, write_summary, write_updates_csv
    from ..resources import propagate_estimate
    from ..scenario.trajectory_file import write_trajectory_file

    log = run_log()
    chosen = parse_formats(formats, snapshots is not None)
    scenario = load_with_units(scenario_file, units)
    snap_times = parse_snapshots(snapshots, scenario) if snapshots is not None else ()
    selection = parse_only(only)
    check_run(propagate_estimate, scenario, model, yes)
    note_first_compile(scenario, model, quiet)
    outdir = outdir or default_outdir(scenario.name)
    written = ["summary.json"]
    with ResultWriter(outdir, family=PROPAGATE_FILES, command="propagate") as writer:  # DIR checked before the run
        with RunProgress(scenario.duration, show_progress, quiet) as progress:
            result = run_propagation(scenario, model=model, only=selection, snapshots=snap_times, progress=progress)
        if "csv" in chosen:
            write_rms_csv(writer.path("rms.csv"), result)
            written.insert(0, "rms.csv")
        if "json" in chosen:
            write_rms_json(writer.path("rms.json"), result)
            written.append("rms.json")
        if "npz" in chosen:
            write_covariance_npz(writer.path("covariance.npz"), result)
            written.append("covariance.npz")
        write_summary(writer.path("summary.json"), result, run=log)
        if scenario.measurements:
            write_updates_csv(writer.path("updates.csv"), result)
            written.append("updates.csv")
        if scenario.moving:
            write_trajectory_file(writer.path("trajectory.csv"), scenario.trajectory, result.times)
            written.append("trajectory.csv")
        if plot:
            from ..output.plots import plot_rms, plot_trajectory

            plot_rms(writer.path("rms.png"), result)
            written.append("rms.png")
            if scenario.moving:
                plot_trajectory(
                    writer.path("trajectory.png"),
                    scenario.trajectory,
                    scenario.duration,
                    f"{scenario.name} ({result.model}): the true motion",
                )
                written.append("trajectory.png")
    if not quiet:
        report(scenario, result, snap_times, snapshots)
        click.echo(f"wrote {outdir}/{', '.join(written)}")


def report(scenario, result, snap_times, snapshots_text):
    """Print the loader's notes, the navigation table and the PSD checks of a finished run."""
    for note in scenario.run_notes:  # the others: check
        click.echo(f"note: {note}")
    if snapshots_text is not None:
        asked = [t.strip() for t in snapshots_text.split(",")]
        kept = sorted(result.snapshots)
        for text, t in zip(asked, snap_times):
            nearest = min(kept, key=lambda k: abs(k - t))
            if abs(nearest - t) > 1e-6:
                click.echo(f"note: snapshot {text} taken at the nearest output time, {duration_text(nearest)}")
    d = result.diagnostics
    print_nav_table(
        result,
        f"{scenario.name}: model {result.model}, {len(result.states)} states, "
        f"{duration_text(result.times[-1])}, {d['n_steps']} steps in {result.wall_time:.3f} s",
    )
    click.echo(psd_text(d))
    if result.updates:
        click.echo(f"  {len(result.updates)} measurement updates (Joseph form), posterior rows at the update times")


def parse_formats(text, snapshots_given):
    """The set of result formats named in ``--format`` (npz added when snapshots are asked for).

    Parameters
    ----------
    text : str
        Comma-separated format names.
    snapshots_given : bool
        Whether ``--snapshots`` was given.

    Returns
    -------
    set of str
        A subset of :data:`FORMATS`.
    """
    import difflib

    chosen = set()
    for word in (w.strip().lower() for w in text.split(",")):
        if word not in FORMATS:
            close = difflib.get_close_matches(word, FORMATS, n=1, cutoff=0.5)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            fail(f"--format: expected csv, json or npz, got {shorten(repr(word))}{hint}")
        chosen.add(word)
    if snapshots_given:
        chosen.add("npz")
    return chosen


def parse_snapshots(text, scenario):
    """Snapshot times [s] from ``--snapshots`` ('1h,6h,12h', '3600 s', '1 hr'), each inside the run.

    Parameters
    ----------
    text : str
        Comma-separated times with units.
    scenario : Scenario
        The run they belong to.

    Returns
    -------
    tuple of float [s]
        The times, in the order given.
    """
    from ..errors import ScenarioError
    from ..units import parse_quantity

    times = []
    for i, item in enumerate(t.strip() for t in text.split(",")):
        where = f"--snapshots[{i}]"
        try:
            t = parse_quantity(item, "time", where)
        except ScenarioError as exc:
            fail(str(exc))
        if not 0.0 <= t <= scenario.duration * (1 + 1e-12):
            fail(f"{where}: expected a time inside the run (0 s to {scenario.duration:g} s), got {shorten(repr(item))}")
        times.append(min(t, scenario.duration))
    return tuple(times)
