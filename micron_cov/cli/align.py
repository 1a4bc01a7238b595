"""``micron-cov align``: the stationary alignment of a scenario, its σ against time and the closed-form limits."""

from __future__ import annotations

import math

import click

from ..durations import duration_text
from .common import (
    default_outdir,
    load_with_units,
    model_option,
    output_option,
    parse_only,
    psd_text,
    quiet_option,
    units_option,
)
from .group import main
from .preflight import check_alignment, yes_option

#: Every file this command can write (DIR/.micron-cov.json records which ones a run wrote).
ALIGN_FILES = ("alignment.csv", "summary.json", "alignment.png")

#: Rows of the printed table: fractions of the alignment's duration (and its end).
TABLE_FRACTIONS = (0.0, 1 / 60, 1 / 12, 1 / 4, 1 / 2, 1.0)

ARCSEC = math.pi / (180.0 * 3600.0)  # [rad]


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@output_option("alignment.csv and summary.json", "out/NAME-alignment")
@click.option("--plot", is_flag=True, help="Also write alignment.png (tilt and azimuth σ with their limits).")
@model_option
@click.option(
    "--only",
    metavar="NAME[,NAME…]",
    default=None,
    help="Keep only these error sources (e.g. accelerometer.bias, mesg1).",
)
@units_option
@quiet_option
@yes_option
def align(scenario_file, outdir, plot, model, only, units, quiet, yes):
    """Run the stationary alignment of the scenario in FILE as a covariance analysis.

    The navigator stands at the scenario's site and attitude for
    alignment.duration with the zero-velocity updates (and heading aid) of its
    alignment block (docs/alignment.md). Prints the tilt and azimuth σ at a few
    times and the final values beside the closed-form limits; writes
    DIR/alignment.csv (σ of every state at the alignment's output times, the
    columns of rms.csv) and DIR/summary.json, with --plot DIR/alignment.png.
    Files appear only when the run has succeeded.

    \b
    Example:
      micron-cov align scenarios/lab_alignment.yaml -o out/lab_alignment --plot
      micron-cov propagate scenarios/lab_alignment.yaml   # starts from the alignment
    """
    from ..analysis.alignment import align as run_alignment
    from ..output.outdir import ResultWriter
    from ..output.results import write_rms_csv
    from .progress import run_log

    log = run_log()
    scenario = load_with_units(scenario_file, units)
    selection = parse_only(only)
    if scenario.alignment is None:
        from ..errors import ScenarioError

        raise ScenarioError("alignment", "missing: align needs an alignment block (docs/alignment.md)")
    check_alignment(scenario, model, yes)
    outdir = outdir or default_outdir(scenario.name, "out/{name}-alignment")
    written = ["alignment.csv", "summary.json"]
    with ResultWriter(outdir, family=ALIGN_FILES, command="align") as writer:
        result = run_alignment(scenario, model=model, only=selection)
        write_rms_csv(writer.path("alignment.csv"), result)
        write_alignment_summary(writer.path("summary.json"), result, log)
        if plot:
            from ..output.plots.alignment import plot_alignment

            plot_alignment(writer.path("alignment.png"), result)
            written.append("alignment.png")
    if not quiet:
        for note in scenario.align_notes:  # the others: check, and the runs that start from it
            click.echo(f"note: {note}")
        for line in alignment_lines(result):
            click.echo(line)
        click.echo(f"wrote {outdir}/{', '.join(written)}")


def table_rows(result):
    """Indices of the output rows the printed table shows (:data:`TABLE_FRACTIONS` of the duration).

    Parameters
    ----------
    result : AlignmentResult
        The alignment.

    Returns
    -------
    list of int
        Distinct row indices, in time order.
    """
    import numpy as np

    times = result.times
    rows = [int(np.argmin(np.abs(times - f * times[-1]))) for f in TABLE_FRACTIONS]
    return sorted(set(rows))


def alignment_lines(result):
    """The lines ``align`` prints: σ of ψ_N, ψ_E (arcsec) and ψ_D (arcmin) at a few times, then the limits.

    In the units of :func:`micron_cov.output.plots.alignment.alignment_units` (``--units``).

    Parameters
    ----------
    result : AlignmentResult
        The alignment.

    Returns
    -------
    list of str
        The lines.
    """
    from ..output.plots.alignment import alignment_units
    from ..units import display_factor

    scenario, d = result.scenario, result.diagnostics
    names = ("psi_N", "psi_E", "psi_D")
    units = alignment_units(result)
    f = {k: display_factor(units[k]) for k in names}
    # the differences in the tilt's unit, as they are a few seconds of arc in the default units
    fine = {k: units["psi_N"] if units[k] == "arcmin" else units[k] for k in names}
    lines = [
        f"{scenario.name}: model {result.model}, {duration_text(result.times[-1])}, "
        f"{d['n_updates']} updates, latitude {math.degrees(scenario.latitude):g} deg",
        "  " + " ".join([f"{'t [min]':>8}", *(f"{f'{k} [{units[k]}]':>15}" for k in names)]),
    ]
    rms = {k: result.rms_of(k) for k in names}
    for i in table_rows(result):
        lines.append(
            "  "
            + " ".join([f"{result.times[i] / 60:8.2f}", *(f"{rms[k][i] / f[k]:15.4{_fmt(units[k])}}" for k in names)])
        )
    lim = result.limits
    lines.append(
        "  "
        + " ".join([f"{'limit':>8}", *(f"{lim[k] / f[k]:15.4{_fmt(units[k])}}" for k in names)])
        + "   (closed form, constant sources; docs/alignment.md)"
    )
    lines.append(
        "  final - limit: "
        + ", ".join(
            f"{k} {(rms[k][-1] - lim[k]) / display_factor(fine[k]):+.4{_fmt(fine[k])}} {fine[k]}" for k in names
        )
    )
    lines.append(psd_text(d, asymmetry=False))
    return lines


def _fmt(unit):
    """Fixed point for the angle units whose σ reads in units (arcsec, arcmin), else significant digits."""
    return "f" if unit in ("arcsec", "arcmin") else "g"


def write_alignment_summary(path, result, run=None):
    """Write the alignment's ``summary.json``: final σ and closed-form limits [rad], checks, run log.

    Parameters
    ----------
    path : path-like
        Destination.
    result : AlignmentResult
        The alignment.
    run : dict, optional
        The command line and start time (:func:`micron_cov.cli.progress.run_log`).
    """
    from .. import __version__
    from ..output.files import inputs_hash, write_json

    final = {name: float(result.rms_of(name)[-1]) for name in ("psi_N", "psi_E", "psi_D")}
    doc = {
        "model": result.model,
        "n_states": len(result.states),
        "duration_s": float(result.times[-1]),
        "final_sigma_rad": final,
        "limits_rad": {k: float(v) for k, v in result.limits.items()},
        "terminal_rms_si": {k: float(v) for k, v in zip(result.names, result.rms[-1])},
        "checks": result.diagnostics,
        "run": dict(run or {}, version=__version__, inputs_sha256=inputs_hash(result.scenario)),
    }
    write_json(path, doc)
