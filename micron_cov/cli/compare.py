"""``micron-cov compare``: the report's 45-state model against the exact model on one scenario."""

from __future__ import annotations

import click

from ..durations import duration_text
from .common import default_outdir, load_with_units, output_option, parse_only, quiet_option, units_option
from .group import main
from .preflight import check_compare, yes_option


def print_compare_table(comparison, title=None):
    """Print terminal and peak RMS of each model and their ratios (:func:`micron_cov.output.tables.compare_lines`).

    Parameters
    ----------
    comparison : Comparison
        Both runs.
    title : str, optional
        Line printed above the table.
    """
    from ..output.tables import compare_lines

    for line in compare_lines(comparison, title):
        click.echo(line)


#: Every file this command can write (DIR/.micron-cov.json records which ones a run wrote).
COMPARE_FILES = ("compare.csv", "summary.json", "compare.png")


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@output_option("compare.csv and summary.json", "out/NAME-compare")
@click.option("--plot", is_flag=True, help="Also write compare.png (both models overlaid, the report's layout).")
@click.option(
    "--only",
    metavar="NAME[,NAME…]",
    default=None,
    help="Keep only these error sources (e.g. mesg1.bias_drift.x, aro, accelerometer).",
)
@units_option
@quiet_option
@yes_option
def compare(scenario_file, outdir, plot, only, units, quiet, yes):
    """Run micron45 and exact on the scenario in FILE and compare them.

    Writes DIR/compare.csv (per navigation state the RMS history of each model
    and their ratio exact/micron45, display units), DIR/summary.json
    (terminal and peak RMS of each model in SI, ratios, checks) and, with
    --plot, DIR/compare.png. The scenario's own `model` key is ignored. A
    ratio is 1 where both models give zero and empty (nan) where only
    micron45 does.

    \b
    Example:
      micron-cov compare scenarios/lab_anaheim.yaml -o out/lab-compare --plot
      micron-cov compare scenarios/lab_anaheim.yaml --only aro
    """
    from ..analysis.compare import compare_models
    from ..output.compare_files import write_compare_csv, write_compare_summary
    from ..output.outdir import ResultWriter

    scenario = load_with_units(scenario_file, units)
    selection = parse_only(only)
    check_compare(scenario, yes)
    outdir = outdir or default_outdir(scenario.name, "out/{name}-compare")
    with ResultWriter(outdir, family=COMPARE_FILES, command="compare") as writer:  # DIR checked before the runs
        comparison = compare_models(scenario, only=selection)
        write_compare_csv(writer.path("compare.csv"), comparison)
        write_compare_summary(writer.path("summary.json"), comparison)
        if plot:
            from ..output.plots import plot_rms

            plot_rms(
                writer.path("compare.png"),
                list(comparison.runs.values()),
                labels=list(comparison.models),
                title=f"{scenario.name}: {' vs '.join(comparison.models)}",
            )
    if not quiet:
        for note in scenario.run_notes:  # the others: check
            click.echo(f"note: {note}")
        w45, wex = comparison.micron45.wall_time, comparison.exact.wall_time
        print_compare_table(
            comparison,
            f"{scenario.name}: micron45 (45 states, {w45:.3f} s) vs exact "
            f"(35 states, {wex:.3f} s), {duration_text(comparison.times[-1])}",
        )
        click.echo(f"wrote {outdir}/compare.csv, summary.json" + (", compare.png" if plot else ""))
