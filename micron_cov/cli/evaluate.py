"""``micron-cov evaluate``: the figures of recorded navigation runs against the targets (Chapter 4)."""

from __future__ import annotations

import click

from .common import output_option, quiet_option
from .group import main

#: Every file this command can write (DIR/.micron-cov.json records which ones a run wrote).
EVALUATE_FILES = ("metrics.csv", "summary.json", "evaluation.png")


def targets_option(command):
    """The ``--targets FILE`` option of evaluate and predict.

    Parameters
    ----------
    command : callable
        The click command being decorated.

    Returns
    -------
    callable
        The decorated command.
    """
    return click.option(
        "--targets",
        "targets_file",
        type=click.Path(dir_okay=False),
        default=None,
        metavar="FILE",
        help="Targets file (YAML; default Table 4.1-1's, as models/n57a_targets.yaml).",
    )(command)


def load_targets(targets_file):
    """The targets of ``--targets``, or Table 4.1-1's.

    Parameters
    ----------
    targets_file : str or None
        The option's value.

    Returns
    -------
    tuple of Target
        The targets checked.
    """
    from ..analysis.evaluation import DEFAULT_TARGETS
    from ..output.evaluation_files import read_targets

    return DEFAULT_TARGETS if targets_file is None else read_targets(targets_file)


def write_results(writer, document, metrics, plot, title, predicted=None, model=None):
    """metrics.csv, summary.json and, with ``plot``, evaluation.png into the writer's staging directory.

    Parameters
    ----------
    writer : ResultWriter
        The open writer.
    document : dict
        The summary document.
    metrics : RunMetrics
        The runs.
    plot : bool
        Also draw the histograms.
    title : str
        Figure title.
    predicted : RunMetrics, optional
        ``--against``: the predicted metrics, drawn beside the runs.
    model : str, optional
        The prediction's error model, for the title.
    """
    from ..output.evaluation_files import write_evaluation_summary, write_metrics_csv

    write_metrics_csv(writer.path("metrics.csv"), metrics)
    write_evaluation_summary(writer.path("summary.json"), document)
    if plot:
        from ..analysis.evaluation import histogram_values
        from ..output.plots.evaluation import plot_evaluation

        shown = histogram_values(predicted) if predicted is not None else None
        plot_evaluation(writer.path("evaluation.png"), document, title, shown, model)


def prediction_model(against):
    """The error model of a predict directory (its summary.json), or None when it does not say.

    Parameters
    ----------
    against : str
        ``--against``: the directory or its metrics.csv.

    Returns
    -------
    str or None
        ``micron45``, ``exact`` …
    """
    import json
    from pathlib import Path

    path = Path(against)
    summary = (path if path.is_dir() else path.parent) / "summary.json"
    try:
        return json.loads(summary.read_text(encoding="utf-8"))["prediction"]["model"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


@main.command()
@click.argument("run_files", metavar="RUN...", nargs=-1, required=True, type=click.Path(dir_okay=False))
@output_option("metrics.csv and summary.json", "out/evaluate")
@targets_option
@click.option(
    "--against",
    "against",
    type=click.Path(),
    default=None,
    metavar="DIR",
    help="A predict output directory (or its metrics.csv): print its figures beside the measured ones "
    "and test the runs against its distribution (KS, chi-square).",
)
@click.option("--plot", is_flag=True, help="Also write evaluation.png (histograms by test type, Figs. 4.2-1 to 4.2-3).")
@quiet_option
def evaluate(run_files, outdir, targets_file, against, plot, quiet):
    """Evaluate recorded navigation runs as the report's Chapter 4 did.

    Each RUN is a run file (docs/scenario.md, "Run files"): the signed
    navigation errors of one run in the columns of rms.csv, with `# key: value`
    metadata lines (type, latitude, attitude, duration, ...). Every run needs
    dr_N and dr_E.

    Per run: the radial error rate (slope of the least-squares line with
    intercept through sqrt(dr_N^2 + dr_E^2); the slope through the origin
    beside it), the time-RMS velocity error per axis, vertical velocity and
    tilt. Over the runs: the CEP rate (median radial error rate), the 68th
    percentiles, and each against its target (Table 4.1-1 unless --targets).

    Writes DIR/metrics.csv, DIR/summary.json and, with --plot,
    DIR/evaluation.png; nothing when a run file is bad. With --against DIR
    (a `micron-cov predict` output), the predicted figures sit beside the
    measured ones and the runs are tested against the predicted distribution:
    two-sample Kolmogorov-Smirnov on the radial error rates, chi-square on the
    per-axis velocity time RMS in deciles of the prediction (p-values; reject
    at a false-alarm rate a when p < a).

    \b
    Example:
      micron-cov evaluate runs/*.csv -o out/n57a --plot
    """
    from ..analysis.evaluation import missing_states, run_metrics
    from ..output.evaluation_files import against_document, evaluation_lines, read_metrics_csv, summary_document
    from ..output.outdir import ResultWriter
    from ..scenario.run_file import RunFileError, read_runs

    targets = load_targets(targets_file)
    predicted = read_metrics_csv(against) if against is not None else None
    records = read_runs(run_files)
    for path, record in zip(run_files, records):
        absent = missing_states(record)
        if absent:
            raise RunFileError(path, f"missing column {', '.join(absent)}: the radial error rate needs dr_N and dr_E")
    metrics = run_metrics(records)
    document = summary_document(metrics, targets)
    if predicted is not None:
        document["against"] = against_document(metrics, predicted, str(against))
    outdir = outdir or "out/evaluate"
    with ResultWriter(outdir, family=EVALUATE_FILES, command="evaluate") as writer:
        title = f"{len(records)} runs evaluated"
        model = None
        if predicted is not None:
            model = prediction_model(against)
            title += f" against the prediction of {against}" + (f" ({model})" if model else "")
        write_results(writer, document, metrics, plot, title, predicted, model)
    if not quiet:
        for line in evaluation_lines(document, f"evaluate: {len(records)} runs"):
            click.echo(line)
        click.echo(f"wrote {outdir}/metrics.csv, summary.json" + (", evaluation.png" if plot else ""))
