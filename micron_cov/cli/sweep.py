"""``micron-cov sweep``: vary scenario keys and tabulate the RMS errors at every point."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..errors import nearest_name, shorten
from .common import default_outdir, fail, load_with_units, model_option, output_option, quiet_option, units_option
from .group import main
from .preflight import yes_option

DEFAULT_OUTPUTS = "psi_N,psi_E,psi_D,dv_N,dv_E,dv_D,dr_N,dr_E,dr_D"


#: Subdirectory of the per-point histories: one entry of the result set, replaced as a whole by every run.
POINTS_DIR = "points"
#: Every entry this command can write (DIR/.micron-cov.json records which ones a run wrote).
#: A simulated point's directory holds errors.csv (one trial's signed errors) beside rms.csv.
SWEEP_FILES = ("sweep.csv", POINTS_DIR, "sweep.png", "sweep_histories.png")


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@click.option(
    "--set",
    "sets",
    metavar="KEY=VALUES",
    multiple=True,
    required=True,
    help="A key and its values: a list V1,V2,… or a range START:STOP:N. Repeat for a product.",
)
@output_option("sweep.csv", "out/NAME/sweep")
@click.option(
    "--plot", is_flag=True, help="Also write sweep.png (outputs against the first key) and sweep_histories.png."
)
@click.option(
    "--output-state",
    "output_states",
    default=DEFAULT_OUTPUTS,
    show_default=True,
    metavar="STATE[,STATE…]",
    help="States to tabulate.",
)
@click.option(
    "--plot-states",
    "plot_states",
    default=DEFAULT_OUTPUTS,
    show_default=True,
    metavar="STATE[,STATE…]",
    help="States of sweep_histories.png, every point overlaid.",
)
@click.option(
    "--histories/--no-histories",
    default=True,
    show_default=True,
    help="Write DIR/points/NNN_LABEL/rms.csv, the RMS history of every point.",
)
@click.option(
    "--at",
    type=click.Choice(["end", "peak"]),
    default="end",
    show_default=True,
    help="Terminal RMS, or the peak RMS over the run.",
)
@click.option(
    "--simulate",
    is_flag=True,
    help="Fly every point through the direct simulation (simulate) instead of propagate; "
    "implied by any simulation.* key.",
)
@click.option(
    "--trials",
    "trials_text",
    default="1",
    show_default=True,
    metavar="N",
    help="With a simulated sweep: trials per point (1: one deterministic trial; above 1: their RMS).",
)
@click.option(
    "--seed",
    "seed_text",
    default="0",
    show_default=True,
    metavar="S",
    help="With a simulated sweep: seed of the error draws, as simulate --seed.",
)
@model_option
@units_option
@quiet_option
@yes_option
def sweep(
    scenario_file,
    sets,
    outdir,
    plot,
    output_states,
    plot_states,
    histories,
    at,
    simulate,
    trials_text,
    seed_text,
    model,
    units,
    quiet,
    yes,
):
    """Run the scenario in FILE over a grid of values of one or more keys.

    \b
    KEY is a dotted path in the scenario file:
      site.latitude, time.duration, time.step, attitude.euler.heading (roll, pitch),
      errors.mesg1.bias_drift (all three axes) or errors.mesg1.bias_drift[0] (x only),
      errors.random_drift.sigma, errors.accelerometer.random.correlation_time, …,
      alignment.duration (the alignment a from_alignment run starts from), …,
      instruments (an instrument model file, e.g. models/mesg_nominal.yaml: its
      errors replace the scenario's for the keys it gives).
      `micron-cov sources FILE` lists every key and its value in FILE.
    VALUES are written as in the file, units included:
      a list    --set site.latitude="0 deg,30 deg,60 deg"
      a range   --set site.latitude="0 deg:80 deg:9"    (9 points, ends included)
    Several --set give every combination. Setting attitude.euler.* on a
    scenario whose attitude is a C_ML first converts it to its 3-2-1 angles.

    \b
    A mechanization-error study: simulation.tlf, .flf, .slf, .start,
    simulation.mechanization.integration (midpoint, euler), .projection
    (average, start), .arithmetic (float64, float32),
    simulation.quantization.accelerometer, .readout fly every point through
    the direct simulation (as --simulate does for any key): one trial, its
    errors the scenario's simulation.errors or drawn with --seed (none with
    perfect instruments), or the RMS of --trials N; each output is the |error|
    at the end (or its peak, --at peak), and DIR/points/NNN_LABEL/ holds
    rms.csv and, for one trial, errors.csv (the signed errors).

    Writes DIR/sweep.csv (swept values, RMS of each output state in display
    units, and an error column), DIR/points/NNN_LABEL/rms.csv (the RMS
    history of every point that ran, as propagate writes it) and with --plot
    DIR/sweep.png and DIR/sweep_histories.png (the --plot-states of every
    point overlaid). A point that fails is reported in its row and the
    sweep goes on; the exit code is 0 if at least one point ran, 2 if none
    did.

    \b
    Example:
      micron-cov sweep scenarios/lab_anaheim.yaml --set site.latitude="0 deg:80 deg:9" --plot
      micron-cov sweep scenarios/lab_anaheim.yaml --set errors.mesg1.bias_drift[0]="0 deg/hr:0.01 deg/hr:5" \\
          --plot --plot-states psi_D,dr_E
      micron-cov sweep scenarios/lab_anaheim.yaml --set errors.mesg1.bias_drift="0.005 deg/hr,0.01 deg/hr" \\
          --set attitude.euler.heading="0 deg,90 deg" --output-state dr_N,dr_E --at peak
      micron-cov sweep scenarios/mesg_study_perfect.yaml --set simulation.slf="16 Hz,32 Hz,64 Hz" \\
          --set simulation.mechanization.integration=midpoint,euler --plot
    """
    from ..analysis.sweep import is_simulation_sweep, parse_set, run_sweep, sweep_size
    from ..output.outdir import ResultWriter
    from ..output.sweep_files import write_sweep_csv, write_sweep_histories
    from ..output.tables import sweep_lines
    from .preflight import check_sweep

    settings = [parse_set(s) for s in sets]
    n_points = sweep_size(settings)
    outputs = _states("--output-state", output_states)
    shown = _states("--plot-states", plot_states)
    simulate = simulate or is_simulation_sweep(settings)
    trials, seed = _simulation_options(simulate, trials_text, seed_text, model)
    scenario = load_with_units(scenario_file, units)
    if simulate:
        _check_simulated_sweep(scenario, settings, n_points, trials, yes)
    else:
        check_sweep(scenario, model, settings, n_points, yes)
    base_dir = Path(scenario_file).parent
    run = dict(at=at, base_dir=base_dir, source=str(scenario_file), model=model, keep_results=histories or plot)
    run.update(simulate=simulate, trials=trials, seed=seed)
    outdir = outdir or default_outdir(scenario.name, "out/{name}/sweep")
    with ResultWriter(outdir, family=SWEEP_FILES, command="sweep") as writer:  # DIR checked before the points
        if not quiet and n_points > 1:
            with click.progressbar(length=n_points, label=f"sweep of {n_points} points", file=sys.stderr) as bar:
                points = run_sweep(scenario.document, settings, outputs, progress=lambda: bar.update(1), **run)
        else:
            points = run_sweep(scenario.document, settings, outputs, **run)
        ran = [p for p in points if p.error is None]
        if not ran:
            fail(f"no sweep point ran; first error: {points[0].error}")
        _check_plot_states(shown, ran)
        write_sweep_csv(writer.path("sweep.csv"), points, settings, outputs)
        if histories:
            write_sweep_histories(writer.path(POINTS_DIR), points, settings)  # one directory entry of the set
        if plot:
            from ..output.plots import plot_sweep, plot_sweep_histories

            what = f"{_quantity(simulate, trials)} at the {'end' if at == 'end' else 'peak'}"
            plot_sweep(
                writer.path("sweep.png"),
                points,
                settings,
                outputs,
                title=f"{scenario.name}: {what}",
                quantity="" if simulate and trials == 1 else "RMS",
            )
            word = "|error|" if simulate and trials == 1 else "RMS"
            plot_sweep_histories(
                writer.path("sweep_histories.png"),
                points,
                settings,
                shown,
                title=f"{scenario.name}: {word} histories of {len(ran)} sweep points",
                quantity="" if word == "|error|" else word,
            )
    for point in points:
        point.result = None  # the histories are written; free them
    if quiet:
        return
    for line in sweep_lines(points, settings, outputs, at, scenario.name, quantity=_quantity(simulate, trials)):
        click.echo(line)
    written = (
        ["sweep.csv"]
        + ([f"{POINTS_DIR}/*/rms.csv"] if histories else [])
        + ([f"{POINTS_DIR}/*/errors.csv"] if histories and simulate and trials == 1 else [])
        + (["sweep.png", "sweep_histories.png"] if plot else [])
    )
    click.echo(f"wrote {outdir}/" + ", ".join(written))


def _quantity(simulate, trials):
    """What each output of the sweep is, in words."""
    if not simulate:
        return "RMS"
    return "|error| of one simulated trial" if trials == 1 else f"RMS of {trials} simulated trials"


def _simulation_options(simulate, trials_text, seed_text, model):
    """``(trials, seed)`` of a simulated sweep; --trials, --seed refused without one, --model with one."""
    if not simulate:
        for option, text, default in (("--trials", trials_text, "1"), ("--seed", seed_text, "0")):
            if text != default:
                fail(f"{option}: only for a simulated sweep (a simulation.* key or --simulate)")
        return 1, 0
    if model is not None:
        fail("--model: not for a simulated sweep (the direct simulation flies the mechanization, no error model)")
    return _count("--trials", trials_text, 1, "a positive"), _count("--seed", seed_text, 0, "a non-negative")


def _count(option, text, least, what):
    """An integer option of at least ``least`` (else a one-line error)."""
    try:
        value = int(str(text).strip())
    except ValueError:
        value = least - 1
    if value < least:
        fail(f"{option}: expected {what} integer, got {shorten(repr(text))}")
    return value


def _check_simulated_sweep(scenario, settings, n_points, trials, yes):
    """Pre-flight of a simulated sweep: every point sized like one ``simulate`` at the highest swept TLF."""
    import math

    from ..mcsp import Rates
    from ..mcsp.sizing import check_trial_fits, default_chunk, ensemble_bytes, single_trial_bytes
    from ..resources import simulate_estimate
    from ..units import parse_quantity
    from .preflight import confirm_run

    tlf = scenario.simulation.tlf
    for s in settings:
        if s.key == "simulation.tlf":
            try:
                tlf = max([tlf] + [parse_quantity(v, "frequency", s.key) for v in s.values])
            except (ValueError, ArithmeticError, TypeError):
                pass  # the point that holds the bad value reports it
    rates = Rates(tlf, tlf, tlf)
    n_times = math.ceil(scenario.n_steps / scenario.output_stride) + 1
    if trials == 1:
        check_trial_fits(n_times, rates)
        chunk, n_bytes = 1, single_trial_bytes(n_times, rates)
    else:
        chunk = default_chunk(rates, n_times, trials)
        n_bytes = ensemble_bytes(n_times, trials, chunk, rates)
    one = simulate_estimate(scenario.duration, tlf, trials, chunk, n_bytes)
    from dataclasses import replace

    confirm_run(replace(one, what=f"a simulated sweep of {n_points} points", seconds=n_points * one.seconds), yes)


def _states(option, text):
    """State names of an option, each known to one of the models (else a one-line error)."""
    from ..states import EXACT_STATES, MICRON45_STATES

    names = [s.strip() for s in text.split(",") if s.strip()]
    known = {s.name for s in MICRON45_STATES + EXACT_STATES}
    for name in names:
        if name not in known:
            close = nearest_name(name, sorted(known))
            fail(f"{option}: unknown state '{shorten(name)}'" + (f" (did you mean '{close}'?)" if close else ""))
    if not names:
        fail(f"{option}: no state given")
    return names


def _check_plot_states(names, points):
    """Every --plot-states name is a state of the model that ran."""
    result = next((p.result for p in points if p.result is not None), None)
    if result is None:
        return
    for name in names:
        if name not in result.names:
            fail(f"--plot-states: unknown state '{name}' of model {result.model}")
