"""``micron-cov montecarlo``: sampled error histories against the covariance, with the sampling band."""

from __future__ import annotations

import sys

import click

from ..errors import shorten
from ..output.montecarlo_files import MONTECARLO_BAND_LEVEL as BAND_LEVEL
from .common import (
    default_outdir,
    fail,
    load_with_units,
    model_option,
    output_option,
    parse_only,
    quiet_option,
    units_option,
    with_sample_progress,
)
from .group import main
from .preflight import check_run, note_first_compile, yes_option


def _parse_int(option, text, minimum, what):
    """An integer option of at least ``minimum``, or a one-line error naming the option."""
    try:
        value = int(str(text).strip())
    except ValueError:
        value = None
    if value is None or value < minimum:
        fail(f"{option}: expected {what}, got {shorten(repr(text))}")
    return value


#: Every file this command can write (DIR/.micron-cov.json records which ones a run wrote).
MONTECARLO_FILES = ("montecarlo.csv", "summary.json", "montecarlo.png")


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
    "--seed",
    "seed_text",
    default="0",
    show_default=True,
    metavar="S",
    help="Seed (non-negative integer); equal seeds give identical files.",
)
@output_option("montecarlo.csv and summary.json", "out/NAME/montecarlo")
@model_option
@click.option(
    "--only",
    metavar="NAME[,NAME…]",
    default=None,
    help="Keep only these error sources (as propagate --only; `micron-cov sources FILE` lists them).",
)
@click.option("--plot", is_flag=True, help="Also write montecarlo.png (ensemble RMS, covariance RMS, band).")
@units_option
@quiet_option
@yes_option
def montecarlo(scenario_file, n_text, seed_text, outdir, model, only, plot, units, quiet, yes):
    """Check the covariance of FILE against N sampled error histories.

    Samples the raw error constants and the Markov processes of the scenario,
    propagates N error histories through the same model (with the exact
    discrete noise of every step) and compares their ensemble RMS with
    √diag(P) of `micron-cov propagate`. For a correct covariance each
    ensemble RMS lies in its 99 % sampling band (exact chi-square quantiles)
    with probability 0.99.

    Writes DIR/montecarlo.csv (per navigation state: ensemble RMS, covariance
    RMS and the band, display units), DIR/summary.json (N, seed, fraction of
    points inside the band, a family-wise check, throughput) and, with
    --plot, DIR/montecarlo.png. Files appear only when the run has succeeded.

    \b
    Example:
      micron-cov montecarlo scenarios/lab_anaheim.yaml -n 10000 --seed 1 --plot
    """
    from ..analysis.montecarlo import BLOCK, DEFAULT_CHUNK
    from ..output.outdir import ResultWriter
    from ..resources import montecarlo_estimate

    n_samples = _parse_int("-n", n_text, 2, "an integer of at least 2")
    seed = _parse_int("--seed", seed_text, 0, "a non-negative integer")
    selection = parse_only(only)
    scenario = load_with_units(scenario_file, units)
    check_run(montecarlo_estimate, scenario, model, yes, n_samples=n_samples, chunk=DEFAULT_CHUNK, block=BLOCK)
    note_first_compile(scenario, model, quiet)
    outdir = outdir or default_outdir(scenario.name, "out/{name}/montecarlo")
    with ResultWriter(outdir, family=MONTECARLO_FILES, command="montecarlo") as writer:  # DIR checked first
        result = _sample(scenario, n_samples, seed, model, selection, show=not quiet and sys.stderr.isatty())
        _write(writer, result, plot)
    if not quiet:
        from ..output.tables import montecarlo_lines

        for line in montecarlo_lines(result, BAND_LEVEL):
            click.echo(line)
        click.echo(f"wrote {outdir}/montecarlo.csv, summary.json" + (", montecarlo.png" if plot else ""))


def _sample(scenario, n_samples, seed, model, selection, show):
    """The Monte Carlo run, with a progress bar on stderr when ``show``."""
    from ..analysis.montecarlo import monte_carlo

    return with_sample_progress(
        lambda progress: monte_carlo(scenario, n_samples, seed, model=model, only=selection, progress=progress),
        n_samples,
        show,
    )


def _write(writer, result, plot):
    """All result files, into the writer's staging directory."""
    from ..output.montecarlo_files import write_montecarlo_csv, write_montecarlo_summary

    write_montecarlo_csv(writer.path("montecarlo.csv"), result, BAND_LEVEL)
    write_montecarlo_summary(writer.path("summary.json"), result)
    if plot:
        from ..output.plots import plot_montecarlo

        plot_montecarlo(writer.path("montecarlo.png"), result, level=BAND_LEVEL)
