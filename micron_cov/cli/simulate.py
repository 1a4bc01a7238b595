"""``micron-cov simulate``: one trial of the direct simulation of the MICRON mechanization (docs/mcsp.md)."""

from __future__ import annotations

import click

from . import main
from ..errors import ScenarioError, shorten
from .common import default_outdir, fail, output_option, quiet_option

#: Every file this command can write (DIR/.micron-cov.json records which ones a run wrote).
SIMULATE_FILES = ("errors.csv", "summary.json")


def _seed(text):
    try:
        value = int(str(text).strip())
    except ValueError:
        value = -1
    if value < 0:
        fail(f"--seed: expected a non-negative integer, got {shorten(repr(text))}")
    return value


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@click.option("--seed", "seed_text", default="0", show_default=True, metavar="S",
              help="Seed of the error draw (non-negative integer); equal seeds give identical files.")
@click.option("--trials", "trials_text", default="1", show_default=True, metavar="N",
              help="Number of trials; only 1 (ensembles are not available yet).")
@output_option("errors.csv and summary.json", "out/NAME/simulate")
@quiet_option
def simulate(scenario_file, seed_text, trials_text, outdir, quiet):
    """Fly FILE once through the direct simulation of the MICRON mechanization.

    Draws every error of the scenario from its 1σ (seeded), simulates the true
    motion and the MESG rotors at the truth loop frequency, the S-frame
    projection of the accelerometers at the fast loop frequency and the
    navigation computer at the slow loop frequency (the scenario's simulation
    block: tlf, flf, slf in Hz, default 64, 64, 16), and writes the signed
    navigation errors.

    Writes DIR/errors.csv (signed ψ, δv, δr at the output times, the columns
    of rms.csv) and DIR/summary.json (terminal and maximum errors). Files appear
    only when the run has succeeded.

    \b
    Example:
      micron-cov simulate scenarios/lab_anaheim.yaml -o out/lab-sim --seed 3
    """
    import numpy as np

    from ..io.outdir import ResultWriter
    from ..io.results import write_errors_csv, write_simulation_summary
    from ..io.scenario import SIMULATION, load_scenario, simulation_rates
    from ..io.schema import walk
    from ..mcsp import Rates, draw_errors, motion_of, simulate as run_trial
    from ..mcsp.simulate import output_nodes
    from ..states import nav_states
    from ..units import display_factor

    seed = _seed(seed_text)
    if str(trials_text).strip() != "1":
        fail(f"--trials: only one trial is available (ensembles are not implemented yet), "
             f"got {shorten(repr(trials_text))}")
    scenario = load_scenario(scenario_file)
    rates = Rates(**simulation_rates(walk(scenario.document.get("simulation", {}), SIMULATION, "simulation")))
    times = scenario.output_times()
    try:
        output_nodes(times, 1.0 / rates.slf, motion_of(scenario)[0].duration)
    except ValueError as exc:
        raise ScenarioError("time.step", f"{exc} (simulation.slf {rates.slf:g} Hz)") from None
    states = nav_states(scenario.output_units)
    outdir = outdir or default_outdir(scenario.name, "out/{name}/simulate")
    with ResultWriter(outdir, family=SIMULATE_FILES, command="simulate") as writer:  # DIR checked first
        errors = draw_errors(scenario, seed)
        trial = run_trial(scenario, errors, times, rates=rates, noise_seed=np.random.SeedSequence(seed).spawn(1)[0])
        write_errors_csv(writer.path("errors.csv"), trial, states)
        write_simulation_summary(writer.path("summary.json"), trial, scenario, states, seed)
    if not quiet:
        click.echo(f"simulated {scenario.name}: {trial.times[-1]:g} s at TLF {rates.tlf:g} Hz, FLF {rates.flf:g} Hz, "
                   f"SLF {rates.slf:g} Hz, seed {seed}")
        m = motion_of(scenario)[0]
        if hasattr(m, "max_normal_acceleration"):  # the vibro-pendulous motion of simulation.vibration
            click.echo(f"  vibration {m.frequency:g} Hz, a_n,max {m.max_normal_acceleration / 9.80665:g} g, "
                       f"LMA {m.moment_arm:g} m, beta_max {m.max_angle:.4g} rad")
        final = trial.errors[-1]
        for j, s in enumerate(states):
            click.echo(f"  {s.name:6s} final {final[j] / display_factor(s.unit):+.6g} {s.unit}")
        click.echo(f"wrote {outdir}/errors.csv, summary.json")
