"""``micron-cov allan``: IMU noise levels fitted to an Allan deviation, as a scenario fragment."""

from __future__ import annotations

import click

from .common import output_option, quiet_option
from .group import main

#: Every file this command can write (DIR/.micron-cov.json records which ones a run wrote).
ALLAN_FILES = ("allan.csv", "fragment.yaml", "allan.png")


@main.command()
@click.argument("input_file", metavar="FILE", type=click.Path(dir_okay=False))
@output_option("allan.csv and fragment.yaml", "out/allan")
@click.option(
    "--rate",
    "rate_record",
    is_flag=True,
    help="FILE is a rate (or specific-force) record, one sample a row, not τ and σ; needs --dt.",
)
@click.option(
    "--dt",
    "dt_text",
    default=None,
    metavar="TIME",
    help="Sample interval of a --rate record, a quantity such as '0.01 s' or '10 ms' (a bare number is s).",
)
@click.option(
    "--kind",
    type=click.Choice(["gyro", "accelerometer"]),
    default=None,
    help="What the data are; default from the σ (or rate) unit of the header, else gyro.",
)
@click.option("--plot", is_flag=True, help="Also write allan.png (the data and the fitted model's Allan deviation).")
@quiet_option
def allan(input_file, outdir, rate_record, dt_text, kind, plot, quiet):
    """Fit angle (velocity) random walk, bias instability and rate random walk to the Allan deviation in FILE.

    FILE is a CSV of averaging time τ and Allan deviation σ, two columns, with
    an optional header naming their units (`tau [s],adev [deg/hr]`; σ in a rate
    unit for a gyro, an acceleration unit such as ug for an accelerometer;
    without a header τ is in s and σ in SI). With --rate FILE is a record of
    samples instead (one column, `rate [deg/hr]` or `f [ug]` as header), each the
    mean over --dt; its overlapping Allan deviation is fitted.

    The model is docs/scenario.md's: σ_A² = N²/τ + (the bias instability's
    first-order Markov process, σ_M = 1.076 B, correlation time T_c) + K²τ/3.

    \b
    Writes to DIR:
      allan.csv       each fitted level with its 1σ, datasheet units and SI
      fragment.yaml   the levels as a scenario's errors block (datasheet units)
      allan.png       with --plot: the data and the fitted model, each term

    \b
    Examples:
      micron-cov allan gyro_adev.csv -o out/gyro --plot
      micron-cov allan gyro_rate.csv --rate --dt "0.01 s" -o out/gyro
    """
    from ..analysis.allan import fit_allan, fit_levels, fit_record
    from ..analysis.allan import scenario_fragment as fragment_of
    from ..errors import ArgumentValueError, shorten
    from ..output.allan_files import write_allan_csv, write_fragment
    from ..output.outdir import ResultWriter
    from ..output.plots.allan import plot_allan
    from ..scenario.allan_file import read_allan_csv, read_rate_csv
    from ..units import parse_quantity

    if rate_record:
        if dt_text is None:
            raise ArgumentValueError("--rate: the record's sample interval is needed: give --dt, e.g. --dt '0.01 s'")
        text = dt_text.strip()
        try:
            float(text)
            text = f"{text} s"
        except ValueError:
            pass
        dt = parse_quantity(text, "time", "--dt")
        if not dt > 0:
            raise ArgumentValueError(f"--dt: expected a sample interval > 0, got '{shorten(dt_text, 40)}'")
        rate, found = read_rate_csv(input_file)
        kind = kind or found or "gyro"
        fit = fit_record(rate, dt, kind)
        source = f"{input_file} (a rate record, dt = {dt:g} s, {rate.size} samples)"
    else:
        if dt_text is not None:
            raise ArgumentValueError("--dt: only a --rate record has a sample interval; leave --dt out for τ and σ")
        tau, adev, found = read_allan_csv(input_file)
        kind = kind or found or "gyro"
        fit = fit_allan(tau, adev, kind)
        source = f"{input_file} ({tau.size} points of τ and σ)"
    levels = fit_levels(fit)
    fragment = fragment_of(gyro=fit) if kind == "gyro" else fragment_of(accelerometer=fit)
    outdir = outdir or "out/allan"
    with ResultWriter(outdir, family=ALLAN_FILES, command="allan", inputs=(input_file,)) as writer:
        write_allan_csv(writer.path("allan.csv"), levels)
        write_fragment(writer.path("fragment.yaml"), fragment, source)
        if plot:
            plot_allan(fit, writer.path("allan.png"), title=f"{kind}: {shorten(input_file, 60)}")
    if not quiet:
        click.echo(f"allan: {kind}, {source}")
        for name, value, sigma, unit, _, _ in levels:
            click.echo(f"  {name:26s} {value:12.4g} ± {sigma:<10.2g} {unit}")
        click.echo(f"wrote {outdir}/allan.csv, fragment.yaml" + (", allan.png" if plot else ""))
