"""``micron-cov sweep``: vary scenario keys and tabulate the RMS errors at every point."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from . import main
from ..errors import nearest_name, shorten
from .common import fail
from .preflight import yes_option

DEFAULT_OUTPUTS = "psi_N,psi_E,psi_D,dv_N,dv_E,dv_D,dr_N,dr_E,dr_D"


#: Every file this command can write (a re-run removes the ones it did not write this time).
SWEEP_FILES = ("sweep.csv", "sweep.png")


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@click.option("--set", "sets", metavar="KEY=VALUES", multiple=True, required=True,
              help="A key and its values: a list V1,V2,… or a range START:STOP:N. Repeat for a product.")
@click.option("-o", "--output", "outdir", type=click.Path(file_okay=False), default=None,
              help="Directory for sweep.csv [default: out/NAME/sweep].")
@click.option("--plot", is_flag=True, help="Also write sweep.png (outputs against the first key).")
@click.option("--output-state", "output_states", default=DEFAULT_OUTPUTS, show_default=True,
              metavar="STATE[,STATE…]", help="States to tabulate.")
@click.option("--at", type=click.Choice(["end", "peak"]), default="end", show_default=True,
              help="Terminal RMS, or the peak RMS over the run.")
@click.option("--model", type=click.Choice(["micron45", "exact"]), default=None,
              help="Override the scenario's model.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors.")
@yes_option
def sweep(scenario_file, sets, outdir, plot, output_states, at, model, quiet, yes):
    """Run the scenario in FILE over a grid of values of one or more keys.

    \b
    KEY is a dotted path in the scenario file:
      site.latitude, time.duration, time.step, attitude.euler.heading (roll, pitch),
      errors.mesg1.bias_drift (all three axes) or errors.mesg1.bias_drift[0] (x only),
      errors.random_drift.sigma, errors.accelerometer.random.correlation_time, …,
      instruments (an instrument model file, e.g. models/mesg_nominal.yaml: its
      errors replace the scenario's for the keys it gives).
    VALUES are written as in the file, units included:
      a list    --set site.latitude="0 deg,30 deg,60 deg"
      a range   --set site.latitude="0 deg:80 deg:9"    (9 points, ends included)
    Several --set give every combination. Setting attitude.euler.* on a
    scenario whose attitude is a C_ML first converts it to its 3-2-1 angles.

    Writes DIR/sweep.csv (swept values, RMS of each output state in display
    units, and an error column) and with --plot DIR/sweep.png. A point that
    fails is reported in its row and the sweep goes on; the exit code is 0
    if at least one point ran, 2 if none did.

    \b
    Example:
      micron-cov sweep scenarios/lab_anaheim.yaml --set site.latitude="0 deg:80 deg:9" --plot
      micron-cov sweep scenarios/lab_anaheim.yaml --set errors.mesg1.bias_drift="0.005 deg/hr,0.01 deg/hr" \\
          --set attitude.euler.heading="0 deg,90 deg" --output-state dr_N,dr_E --at peak
    """
    from ..io.results import ResultWriter
    from ..io.scenario import load_scenario
    from ..states import EXACT_STATES, MICRON45_STATES
    from ..analysis.sweep import parse_set, plot_sweep, run_sweep, sweep_size, sweep_table, write_sweep_csv
    from .preflight import check_sweep

    settings = [parse_set(s) for s in sets]
    n_points = sweep_size(settings)
    outputs = [s.strip() for s in output_states.split(",") if s.strip()]
    known = {s.name for s in MICRON45_STATES + EXACT_STATES}
    for name in outputs:
        if name not in known:
            close = nearest_name(name, sorted(known))
            fail(f"--output-state: unknown state '{shorten(name)}'" + (f" (did you mean '{close}'?)" if close else ""))
    if not outputs:
        fail("--output-state: no state given")
    scenario = load_scenario(scenario_file)
    check_sweep(scenario, model, settings, n_points, yes)
    base_dir = Path(scenario_file).parent
    run = dict(at=at, base_dir=base_dir, source=str(scenario_file), model=model)
    if not quiet and n_points > 1:
        with click.progressbar(length=n_points, label=f"sweep of {n_points} points", file=sys.stderr) as bar:
            points = run_sweep(scenario.document, settings, outputs, progress=lambda: bar.update(1), **run)
    else:
        points = run_sweep(scenario.document, settings, outputs, **run)
    ran = [p for p in points if p.error is None]
    if not ran:
        fail(f"no sweep point ran; first error: {points[0].error}")
    outdir = outdir or f"out/{scenario.name}/sweep"
    with ResultWriter(outdir, family=SWEEP_FILES) as writer:
        write_sweep_csv(writer.path("sweep.csv"), points, settings, outputs)
        if plot:
            plot_sweep(writer.path("sweep.png"), points, settings, outputs,
                       title=f"{scenario.name}: RMS at the {'end' if at == 'end' else 'peak'}")
    if quiet:
        return
    header, rows = sweep_table(points, settings, outputs)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    widths = [min(w, 24) if i < len(settings) else w for i, w in enumerate(widths)]
    click.echo(f"{scenario.name}: {len(ran)} of {n_points} points ran, RMS at the {at}")
    click.echo("  " + " ".join(h.rjust(w) for h, w in zip(header[:-1], widths)) + "  error")
    for row in rows:
        vals = [row[i][:widths[i]].rjust(widths[i]) if i < len(settings) else
                (f"{float(row[i]):.5g}" if row[i] else "-").rjust(widths[i]) for i in range(len(header) - 1)]
        click.echo("  " + " ".join(vals) + ("  " + row[-1] if row[-1] else ""))
    click.echo(f"wrote {outdir}/sweep.csv" + (", sweep.png" if plot else ""))
