"""``micron-cov budget``: every error source's contribution to the navigation errors."""

from __future__ import annotations

import click

from ..durations import duration_text
from .common import default_outdir, load_with_units, model_option, output_option, quiet_option, units_option
from .group import main
from .preflight import check_run, note_first_compile, yes_option

#: Every file this command can write (DIR/.micron-cov.json records which ones a run wrote).
BUDGET_FILES = (
    "budget.csv",
    "budget_peak.csv",
    "budget_groups.csv",
    "budget_histories.csv",
    "budget_histories.npz",
    "budget.png",
    "budget_histories.png",
)


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@output_option("budget.csv and the other files", "out/NAME/budget")
@click.option("--plot", is_flag=True, help="Also write budget.png (variance shares) and budget_histories.png.")
@model_option
@click.option(
    "--top",
    type=click.IntRange(min=1),
    default=15,
    show_default=True,
    help="Sources listed on the terminal (all are in the files).",
)
@units_option
@quiet_option
@yes_option
def budget(scenario_file, outdir, plot, model, top, units, quiet, yes):
    """Error budget of the scenario in FILE: each raw source's share of the RMS errors.

    One covariance pass gives every source's contribution to the nine
    navigation errors (random constants through Ψ = ∂x/∂r, each Markov source
    through its own covariance); the squares of the contributions add up to
    the full run's variance, which is checked against a separate propagation.

    \b
    Writes to DIR:
      budget.csv             terminal RMS contribution of every source, last row total
      budget_peak.csv        peak contributions (their squares do not add up)
      budget_groups.csv      terminal contributions of the source groups
      budget_histories.csv   RMS history of every source (t, source, nine states)
      budget_histories.npz   the same for all sources, SI, with the full run
      budget.png, budget_histories.png   with --plot

    \b
    Example:
      micron-cov budget scenarios/lab_anaheim.yaml -o out/lab_budget --plot
    """
    from ..analysis.budget import error_budget
    from ..output.budget_files import write_budget_csv, write_budget_histories
    from ..output.outdir import ResultWriter
    from ..resources import budget_estimate

    scenario = load_with_units(scenario_file, units)
    check_run(budget_estimate, scenario, model, yes)
    note_first_compile(scenario, model, quiet)
    outdir = outdir or default_outdir(scenario.name, "out/{name}/budget")
    with ResultWriter(outdir, family=BUDGET_FILES, command="budget") as writer:  # DIR checked before the run
        result = error_budget(scenario, model=model, check=True)
        write_budget_csv(writer.path("budget.csv"), result)
        write_budget_csv(writer.path("budget_peak.csv"), result, at="peak")
        write_budget_csv(writer.path("budget_groups.csv"), result, grouped=True)
        write_budget_histories(writer.path("budget_histories.csv"), writer.path("budget_histories.npz"), result)
        if plot:
            from ..output.plots import plot_budget_histories, plot_budget_shares

            plot_budget_shares(writer.path("budget.png"), result)
            plot_budget_histories(writer.path("budget_histories.png"), result)
    if quiet:
        return
    for note in scenario.run_notes:  # the others: check
        click.echo(f"note: {note}")
    click.echo(
        f"{scenario.name}: model {result.model}, terminal RMS contributions at "
        f"t = {duration_text(result.times[-1])} ({result.wall_time:.3f} s for all sources)"
    )
    print_budget_table(result, top)
    click.echo(
        f"sum of the contributions' variances vs the full run: largest difference "
        f"{result.diagnostics['closure']:.1e} of each state's peak variance"
    )
    click.echo(
        f"wrote {outdir}/budget.csv, budget_peak.csv, budget_groups.csv, budget_histories.csv/.npz"
        + (", budget.png, budget_histories.png" if plot else "")
    )


def print_budget_table(result, top):
    """Print sources and groups, largest mean variance share first (:func:`micron_cov.output.tables.budget_lines`).

    Parameters
    ----------
    result : Budget
        From :func:`micron_cov.analysis.budget.error_budget`.
    top : int
        Source rows to print.
    """
    from ..output.tables import budget_lines

    for line in budget_lines(result, top):
        click.echo(line)
