"""``micron-cov filter``: a suboptimal filter's believed σ against its true error, and the true error's budget."""

from __future__ import annotations

import math

import click

from ..durations import duration_text
from .common import default_outdir, load_with_units, model_option, output_option, quiet_option, units_option
from .group import main

#: Every file this command can write (DIR/.micron-cov.json records which ones a run wrote).
FILTER_FILES = ("rms.csv", "filter_rms.csv", "budget.csv", "summary.json", "filter.png")


@main.command(name="filter")
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@output_option("rms.csv, filter_rms.csv, budget.csv and summary.json", "out/NAME/filter")
@click.option("--plot", is_flag=True, help="Also write filter.png (believed dashed, true solid, updates marked).")
@model_option
@units_option
@quiet_option
def filter_command(scenario_file, outdir, plot, model, units, quiet):
    """Covariance analysis of the filter in FILE's filter block against the full truth model.

    The truth is the scenario's model with every source; the filter keeps
    the states of the filter block (the truth's rows and columns of them,
    plus its tuning) and takes its gains from its own covariance at the
    updates of the measurements block. The true error covariance of that
    filter is propagated beside it (docs/filter_design.md).

    \b
    Writes to DIR:
      rms.csv          true σ of the nine navigation errors (rms.csv format)
      filter_rms.csv   the filter-believed σ, same format
      budget.csv       each source's share of the true error at the end, last row total
      summary.json     terminal believed and true σ (SI), ratios, closure, run log
      filter.png       with --plot

    \b
    Example:
      micron-cov filter scenarios/lab_filter_design.yaml -o out/lab_filter --plot
    """
    from ..analysis.filter_design import check_filter_scenario, filter_design
    from ..output.budget_files import write_budget_csv
    from ..output.outdir import ResultWriter
    from ..output.results import write_rms_csv

    scenario = load_with_units(scenario_file, units)
    check_filter_scenario(scenario)
    outdir = outdir or default_outdir(scenario.name, "out/{name}/filter")
    with ResultWriter(outdir, family=FILTER_FILES, command="filter") as writer:  # DIR checked before the run
        result = filter_design(scenario, model=model)
        true, believed = result.as_results()
        write_rms_csv(writer.path("rms.csv"), true)
        write_rms_csv(writer.path("filter_rms.csv"), believed)
        write_budget_csv(writer.path("budget.csv"), result.budget)
        write_filter_summary(writer.path("summary.json"), result)
        if plot:
            from ..output.plots.filter_design import plot_filter_design

            plot_filter_design(writer.path("filter.png"), result)
    if quiet:
        return
    for note in scenario.run_notes:  # the others: check
        click.echo(f"note: {note}")
    for line in filter_lines(result):
        click.echo(line)
    click.echo(f"wrote {outdir}/rms.csv, filter_rms.csv, budget.csv, summary.json" + (", filter.png" if plot else ""))


def filter_lines(result):
    """The terminal report: believed against true σ at the end per navigation state, the largest ratio.

    Parameters
    ----------
    result : FilterResult
        From :func:`micron_cov.analysis.filter_design.filter_design`.

    Returns
    -------
    list of str
        Lines to print.
    """
    from ..units import display_factor

    d = result.diagnostics
    lines = [
        f"{result.scenario.name}: {result.filter.size}-state filter against the {d['n_truth_states']}-state "
        f"{result.model} truth, {d['n_updates']} updates, at t = {duration_text(result.times[-1])}",
        f"  {'state':<7} {'unit':<7} {'believed':>12} {'true':>12} {'true/bel.':>10}",
    ]
    ratio = result.ratio()
    for j, s in enumerate(result.states):
        f = display_factor(s.unit)
        lines.append(
            f"  {s.name:<7} {s.unit:<7} {result.believed_rms[-1, j] / f:12.5g} "
            f"{result.true_rms[-1, j] / f:12.5g} {ratio[j]:10.3g}"
        )
    worst, state, at = result.largest_ratio()
    lines.append(f"largest true/believed σ over the run: {worst:.3g} ({state} at {duration_text(at)})")
    lines.append(
        f"sum of the sources' true variances vs the true run: largest difference {d['closure']:.1e} "
        f"of each state's peak variance"
    )
    return lines


def write_filter_summary(path, result):
    """Write the filter command's ``summary.json``.

    Parameters
    ----------
    path : path-like
        Destination.
    result : FilterResult
        From :func:`micron_cov.analysis.filter_design.filter_design`.
    """
    from .. import __version__
    from ..output.files import inputs_hash, write_json

    names = [s.name for s in result.states]
    worst, state, at = result.largest_ratio()
    write_json(
        path,
        {
            "name": result.scenario.name,
            "model": result.model,
            "filter_states": list(result.filter.names),
            "n_filter_states": result.filter.size,
            "n_truth_states": result.diagnostics["n_truth_states"],
            "t_final_s": float(result.times[-1]),
            "update_times_s": result.update_times,
            "terminal_true_rms_si": dict(zip(names, result.true_rms[-1].tolist())),
            "terminal_believed_rms_si": dict(zip(names, result.believed_rms[-1].tolist())),
            "terminal_ratio": dict(zip(names, [_finite(r) for r in result.ratio()])),
            "largest_ratio": {"ratio": _finite(worst), "state": state, "t_s": at},
            "display_units": {s.name: s.unit for s in result.states},
            "checks": result.diagnostics,
            "run": {
                "version": __version__,
                "scenario": result.scenario.source,
                "inputs_sha256": inputs_hash(result.scenario),
                "wall_time_s": round(float(result.wall_time), 6),
            },
        },
    )


def _finite(x):
    """A float for JSON, None where the filter believes a zero σ (an infinite ratio)."""
    return float(x) if math.isfinite(x) else None
