"""``micron-cov predict``: the figures of ``evaluate`` predicted from a scenario's error model."""

from __future__ import annotations

import sys

import click

from ..errors import shorten
from .common import default_outdir, fail, model_option, output_option, parse_only, quiet_option, with_sample_progress
from .evaluate import EVALUATE_FILES, load_targets, targets_option, write_results
from .group import main
from .preflight import check_predict, yes_option

#: Campaigns drawn for the sampling spread.
CAMPAIGNS = 2000


def parse_int(option, text, minimum, what):
    """An integer option of at least ``minimum``, or a one-line error naming the option.

    Parameters
    ----------
    option : str
        The option, for the message (``--runs``).
    text : str
        Its value as typed.
    minimum : int
        Smallest value accepted.
    what : str
        What was expected, in words.

    Returns
    -------
    int
        The value.
    """
    try:
        value = int(str(text).strip())
    except ValueError:
        value = None
    if value is None or value < minimum:
        fail(f"{option}: expected {what}, got {shorten(repr(text))}")
    return value


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@click.option(
    "-n",
    "--samples",
    "n_text",
    default="1000",
    show_default=True,
    metavar="N",
    help="Number of sampled error histories (at least 2).",
)
@click.option(
    "--runs",
    "runs_text",
    default="90",
    show_default=True,
    metavar="M",
    help="Runs in a test campaign, for the sampling spread (Chapter 4 had 90).",
)
@click.option(
    "--seed",
    "seed_text",
    default="0",
    show_default=True,
    metavar="S",
    help="Seed (non-negative integer); equal seeds give identical files.",
)
@output_option("metrics.csv and summary.json", "out/NAME/predict")
@targets_option
@model_option
@click.option(
    "--only", metavar="NAME[,NAME…]", default=None, help="Keep only these error sources (as propagate --only)."
)
@click.option("--plot", is_flag=True, help="Also write evaluation.png (histograms of the predicted figures).")
@quiet_option
@yes_option
def predict(scenario_file, n_text, runs_text, seed_text, outdir, targets_file, model, only, plot, quiet, yes):
    """Predict the figures of `micron-cov evaluate` from the error model of FILE.

    Samples N error histories of the scenario's linear model (those of
    `micron-cov montecarlo` with the same seed), evaluates each like a run
    (radial error rate, time-RMS velocity, vertical velocity, tilt, initial
    azimuth = psi_D at t = 0) and writes the same files as evaluate, so that
    measured and predicted sit side by side. Adds the sampling spread a
    campaign of M runs would see: the 5-95 % range of every figure over 2000
    campaigns of M runs drawn from the N histories, and the order-statistic
    interval of the median radial error rate.

    Writes DIR/metrics.csv (one row per history), DIR/summary.json and, with
    --plot, DIR/evaluation.png.

    \b
    Example:
      micron-cov predict scenarios/lab_anaheim.yaml -n 2000 --runs 90 --seed 1
    """
    from ..analysis.evaluation import campaign_spread, history_bytes
    from ..analysis.montecarlo import BLOCK
    from ..output.evaluation_files import evaluation_lines, summary_document
    from ..output.outdir import ResultWriter
    from ..scenario.loader import load_scenario

    n_samples = parse_int("-n", n_text, 2, "an integer of at least 2")
    runs = parse_int("--runs", runs_text, 1, "an integer of at least 1")
    seed = parse_int("--seed", seed_text, 0, "a non-negative integer")
    selection = parse_only(only)
    targets = load_targets(targets_file)
    scenario = load_scenario(scenario_file)
    check_predict(scenario, model, yes, n_samples, runs, CAMPAIGNS)  # the histories and the campaigns, first
    outdir = outdir or default_outdir(scenario.name, "out/{name}/predict")
    with ResultWriter(outdir, family=EVALUATE_FILES, command="predict") as writer:
        metrics = _sample(scenario, n_samples, seed, model, selection, show=not quiet and sys.stderr.isatty())
        campaign = campaign_spread(metrics, runs, CAMPAIGNS, seed)
        prediction = {
            "scenario": str(scenario_file),
            "name": scenario.name,
            "model": model or scenario.model,
            "samples": n_samples,
            "seed": seed,
            "only": sorted(selection) if selection else None,
            "history_bytes_per_block": history_bytes(scenario, min(n_samples, BLOCK)),
        }
        document = summary_document(metrics, targets, prediction, campaign)
        title = f"{scenario.name} ({prediction['model']}): {n_samples} predicted histories"
        write_results(writer, document, metrics, plot, title)
    if not quiet:
        title = f"predict: {scenario.name}, model {prediction['model']}, N = {n_samples}, seed {seed}"
        for line in evaluation_lines(document, title):
            click.echo(line)
        click.echo(f"wrote {outdir}/metrics.csv, summary.json" + (", evaluation.png" if plot else ""))


def _sample(scenario, n_samples, seed, model, selection, show):
    """The predicted metrics, with a progress bar on stderr when ``show``."""
    from ..analysis.evaluation import predict_metrics

    return with_sample_progress(
        lambda progress: predict_metrics(scenario, n_samples, seed, model=model, only=selection, progress=progress),
        n_samples,
        show,
    )
