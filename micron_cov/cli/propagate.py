"""``micron-cov propagate``: one covariance run, its files and its summary."""

from __future__ import annotations

import click

from . import main
from .common import fail, print_nav_table


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "outdir", type=click.Path(file_okay=False), default=None,
              help="Directory for rms.csv and summary.json [default: out/NAME].")
@click.option("--plot", is_flag=True, help="Also write rms.png (ψ, velocity, position histories).")
@click.option("--model", type=click.Choice(["micron45", "exact"]), default=None,
              help="Override the scenario's model.")
@click.option("--only", metavar="NAME[,NAME…]", default=None,
              help="Keep only these error sources (e.g. mesg1.bias_drift.x, accelerometer.bias, mesg1, aro).")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors.")
def propagate(scenario_file, outdir, plot, model, only, quiet):
    """Propagate the covariance of the scenario in FILE.

    Writes DIR/rms.csv (RMS of every state at every output time, display
    units), DIR/summary.json (terminal and peak RMS in SI, PSD checks, run
    log) and, with --plot, DIR/rms.png. Files appear only when the run has
    succeeded.

    \b
    Example:
      micron-cov propagate scenarios/fig_3_3_2.yaml -o out/fig332 --plot
      micron-cov propagate scenarios/lab_anaheim.yaml --only mesg1.bias_drift.x
    """
    from ..output import ResultWriter, write_rms_csv, write_summary
    from ..propagation import propagate as run_propagation
    from ..scenario import load_scenario
    from ..sources import select_sources

    scenario = load_scenario(scenario_file)
    selection = None
    if only is not None:
        try:
            selection = select_sources(only)
        except ValueError as exc:
            fail(f"--only: {exc}")
    result = run_propagation(scenario, model=model, only=selection)
    outdir = outdir or f"out/{scenario.name}"
    with ResultWriter(outdir) as writer:
        write_rms_csv(writer.path("rms.csv"), result)
        write_summary(writer.path("summary.json"), result)
        if plot:
            from ..plots import plot_rms

            plot_rms(writer.path("rms.png"), result)
    if not quiet:
        for note in scenario.notes:
            click.echo(f"note: {note}")
        d = result.diagnostics
        print_nav_table(result, f"{scenario.name}: model {result.model}, {len(result.states)} states, "
                                f"{result.times[-1] / 3600:g} hr, {d['n_steps']} steps in {result.wall_time:.3f} s")
        click.echo(f"  P symmetric PSD: min scaled eigenvalue {d['min_scaled_eigenvalue']:.2e}, "
                   f"asymmetry {d['symmetry_error']:.1e}")
        click.echo(f"wrote {outdir}/rms.csv, summary.json" + (", rms.png" if plot else ""))
