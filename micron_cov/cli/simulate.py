"""``micron-cov simulate``: trials of the direct simulation of the MICRON mechanization (docs/mcsp.md)."""

from __future__ import annotations

import click

from ..durations import duration_text
from ..errors import ScenarioError, shorten
from .common import default_outdir, fail, load_with_units, output_option, quiet_option, units_option
from .group import main
from .preflight import compile_note, confirm_run, yes_option

#: Every file this command can write (DIR/.micron-cov.json records which ones a run wrote).
SIMULATE_FILES = (
    "errors.csv",
    "errors_table.csv",
    "trajectory.csv",
    "rms.csv",
    "summary.json",
    "errors.png",
    "rms.png",
    "noise_fit.yaml",
)


def _trials(text):
    try:
        value = int(str(text).strip())
    except ValueError:
        value = 0
    if value < 1:
        fail(f"--trials: expected a positive integer, got {shorten(repr(text))}")
    return value


def _seed(text):
    try:
        value = int(str(text).strip())
    except ValueError:
        value = -1
    if value < 0:
        fail(f"--seed: expected a non-negative integer, got {shorten(repr(text))}")
    return value


def _cluster_options(scheduler_text, workers_text, trials):
    """``(scheduler, workers)`` of --scheduler / --workers (None when neither), checked before anything runs."""
    if scheduler_text is None and workers_text is None:
        return None
    if scheduler_text is not None and workers_text is not None:
        fail("--workers: not with --scheduler (the cluster of the scheduler has its own workers)")
    option = "--scheduler" if scheduler_text is not None else "--workers"
    if trials < 2:
        fail(f"{option}: only for an ensemble (--trials N with N > 1)")
    if scheduler_text is not None:
        from ..mcsp.distributed import parse_scheduler_address, scheduler_timeout  # dask itself is not loaded

        scheduler_timeout()  # a bad MICRON_COV_SCHEDULER_TIMEOUT is refused now
        return parse_scheduler_address(scheduler_text), None
    try:
        workers = int(str(workers_text).strip())
    except ValueError:
        workers = 0
    if workers < 1:
        fail(f"--workers: expected a positive integer, got {shorten(repr(workers_text))}")
    from ..resources import check_local_workers

    check_local_workers(workers, memory=False)  # the cores, now; their memory where the cluster starts
    return None, workers


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@click.option(
    "--seed",
    "seed_text",
    default="0",
    show_default=True,
    metavar="S",
    help="Seed of the error draw (non-negative integer); equal seeds give identical files.",
)
@click.option(
    "--trials",
    "trials_text",
    default="1",
    show_default=True,
    metavar="N",
    help="Number of trials; above 1 writes the RMS over trials (rms.csv) instead of errors.csv.",
)
@click.option(
    "--scheduler",
    "scheduler_text",
    default=None,
    metavar="ADDRESS",
    help="With --trials: fly the chunks of trials on the dask.distributed cluster of this scheduler "
    "(tcp://host:8786); same files as in one process.",
)
@click.option(
    "--workers",
    "workers_text",
    default=None,
    metavar="N",
    help="With --trials: fly the chunks of trials on a local dask cluster of N worker processes.",
)
@click.option(
    "--plot",
    is_flag=True,
    help="Also write DIR/errors.png (one trial's errors) or DIR/rms.png (an ensemble's RMS beside σ).",
)
@click.option(
    "--fit-noise",
    is_flag=True,
    help="With --trials: fit the angle and velocity random walks with which propagate follows the "
    "ensemble's RMS and write them to DIR/noise_fit.yaml, an instrument file a scenario merges.",
)
@output_option("errors.csv, errors_table.csv, trajectory.csv (or rms.csv) and summary.json", "out/NAME/simulate")
@units_option
@quiet_option
@yes_option
def simulate(
    scenario_file, seed_text, trials_text, scheduler_text, workers_text, plot, fit_noise, outdir, units, quiet, yes
):
    """Fly FILE through the direct simulation of the MICRON mechanization.

    Draws every error of the scenario from its 1σ (seeded; or takes the signed
    values of the scenario's simulation.errors block), simulates the true
    motion and the MESG rotors at the truth loop frequency, the S-frame
    projection of the accelerometers at the fast loop frequency and the
    navigation computer at the slow loop frequency (the scenario's simulation
    block: tlf, flf, slf in Hz, default 64, 64, 16), and writes the signed
    navigation errors. The vertical channel is damped as vertical_channel.damping
    says; a scenario with measurements, attitude events or errors.initial:
    from_alignment is refused (the simulation flies none of them).

    One trial writes DIR/errors.csv (signed ψ, δv, δr at the output times,
    the columns of rms.csv), DIR/errors_table.csv (terminal and maximum
    north, east and radial position and velocity errors in ft and ft/s, as
    the report's Tables 2.2-2, 2.3-2 and 2.4-3 give them; also printed),
    DIR/trajectory.csv (the true motion flown, the trajectory-file format),
    DIR/summary.json (the simulation block as run, terminal and maximum
    errors) and, with --plot, DIR/errors.png. With --trials N > 1, trial i draws from SeedSequence(S,
    spawn_key=(i,)); the trials run vectorised in chunks bounded in memory and
    DIR/rms.csv (the RMS over trials, as propagate writes it) and
    DIR/summary.json (trials, terminal and peak RMS), DIR/errors_table.csv (the
    report's table of the RMS) and DIR/trajectory.csv are written, with --plot
    DIR/rms.png (the RMS beside propagate's σ); with --fit-noise
    DIR/noise_fit.yaml (the equivalent angle and velocity random walks). A trial
    count that would not fit in memory is refused before the run. Files
    appear only when the run has succeeded.

    \b
    Examples:
      micron-cov simulate scenarios/lab_anaheim.yaml -o out/lab-sim --seed 3
      micron-cov simulate scenarios/turn_5min.yaml -o out/turn-mc --trials 200
      micron-cov simulate scenarios/high_roll_4a_nominal.yaml -o out/roll --seed 1 --plot
    """
    import numpy as np

    from ..mcsp import Rates, draw_errors, motion_of
    from ..mcsp import simulate as run_trial
    from ..mcsp.errors import fixed_errors
    from ..mcsp.simulate import check_simulable, output_nodes
    from ..output.outdir import ResultWriter
    from ..output.simulation_files import write_simulation_outputs
    from ..output.tables import report_error_lines, simulation_lines
    from ..states import nav_states
    from ..units import display_factor
    from .progress import RunProgress

    seed = _seed(seed_text)
    trials = _trials(trials_text)
    cluster = _cluster_options(scheduler_text, workers_text, trials)
    if fit_noise and trials < 2:
        fail("--fit-noise: only for an ensemble (--trials N with N > 1)")
    if fit_noise and cluster is not None:
        fail("--fit-noise: not with --scheduler or --workers (the fit needs every trial's errors in one process)")
    scenario = check_simulable(load_with_units(scenario_file, units))  # measurements, events, from_alignment: refused
    rates = Rates(**scenario.simulation.rates)
    _size(scenario, rates, trials, cluster, yes, quiet)  # memory and work, before the output grid is built
    times = scenario.output_times()
    try:
        output_nodes(times, 1.0 / rates.slf, motion_of(scenario)[0].duration)
    except ValueError as exc:
        raise ScenarioError("time.step", f"{exc} (simulation.slf {rates.slf:g} Hz)") from None
    states = nav_states(scenario.output_units)
    outdir = outdir or default_outdir(scenario.name, "out/{name}/simulate")
    fixed = fixed_errors(scenario)
    if fixed is not None and trials > 1:
        fail(
            "--trials: simulation.errors fixes the error values of one trial; an ensemble draws them "
            "(remove simulation.errors or give --trials 1)"
        )
    if trials > 1:
        _ensemble(scenario, seed, trials, times, rates, states, outdir, quiet, cluster, plot, fit_noise)
        return
    motion = motion_of(scenario)[0]
    with ResultWriter(outdir, family=SIMULATE_FILES, command="simulate") as writer:  # DIR checked first
        errors = draw_errors(scenario, seed) if fixed is None else fixed  # simulation.errors: given signed values
        with RunProgress(scenario.duration, None, quiet, label="simulating") as progress:
            trial = run_trial(
                scenario,
                errors,
                times,
                rates=rates,
                noise_seed=np.random.SeedSequence(seed).spawn(1)[0],
                progress=progress,
            )
        written = write_simulation_outputs(writer, trial, scenario, states, seed, motion)
        if plot:
            from ..output.plots import plot_simulation

            plot_simulation(
                writer.path("errors.png"),
                trial.times,
                trial.errors,
                states,
                f"{scenario.name}: one trial of the direct simulation (MCSP), seed {seed}",
                motion,
            )
            written.append("errors.png")
    if not quiet:
        click.echo(
            f"simulated {scenario.name}: {duration_text(trial.times[-1])} at TLF {rates.tlf:g} Hz, FLF {rates.flf:g} Hz, "
            f"SLF {rates.slf:g} Hz, seed {seed}"
        )
        for line in simulation_lines(scenario)[1:]:  # the vibration, when there is one
            if "no vibration" not in line:
                click.echo("  " + line.strip())
        final = trial.errors[-1]
        for j, s in enumerate(states):
            click.echo(f"  {s.name:6s} final {final[j] / display_factor(s.unit):+.6g} {s.unit}")
        for line in report_error_lines(trial.times, trial.errors):
            click.echo(line)
        click.echo(f"wrote {outdir}/{', '.join(written)}")


def _size(scenario, rates, trials, cluster, yes, quiet=False):
    """Refuse what does not fit or cannot finish, ask (or ``--yes``) above the threshold: before anything is built."""
    import math

    from ..mcsp.sizing import (
        check_client_fits,
        check_ensemble_fits,
        check_trial_fits,
        default_chunk,
        ensemble_bytes,
        single_trial_bytes,
    )
    from ..mcsp.truth_nodes import truth_steps
    from ..resources import simulate_estimate

    n_times = math.ceil(scenario.n_steps / scenario.output_stride) + 1  # scenario.output_times(), not built
    if trials == 1:
        check_trial_fits(n_times, rates)
        chunk, n_bytes = 1, single_trial_bytes(n_times, rates)
    else:
        chunk = default_chunk(rates, n_times, trials)
        if cluster is None:
            check_ensemble_fits(n_times, trials, chunk, rates)
            n_bytes = ensemble_bytes(n_times, trials, chunk, rates)
        else:
            check_client_fits(n_times, trials, chunk)
            n_bytes = (min(chunk, trials) + 2) * n_times * 72
    from dataclasses import replace

    from ..mcsp.probe import probe_cost
    from ..resources import require_fit

    steps = truth_steps(rates, scenario.duration)  # each trajectory segment's at its own TLF, when given
    given = steps if rates.truth_segments else None
    estimate = require_fit(
        simulate_estimate(scenario.duration, rates.tlf, trials, chunk, n_bytes, given)
    )  # memory first
    _note_first_compile(rates, min(chunk, trials) * steps, quiet)  # each chunk takes the kernels or not
    cost = probe_cost(scenario, rates, chunk, trials)  # the first truth steps, timed here
    if cost is not None:
        estimate = replace(estimate, seconds=cost.seconds(steps, trials, chunk))
    if cluster is not None and cluster[1] is not None:  # --workers N: N cores share the chunks
        estimate = replace(estimate, seconds=estimate.seconds / cluster[1])
    confirm_run(estimate, yes, announce=not quiet)  # how long, before it starts


def _note_first_compile(rates, work, quiet):
    """Say so when the run takes the compiled loops and this machine has not compiled them yet."""
    from ..mcsp import kernels
    from ..mcsp.compiled import kernels_cached, use_kernels

    if not quiet and use_kernels(rates, work) and not kernels_cached():
        click.echo(compile_note("the direct simulation's loops", kernels.__file__), err=True)


def _ensemble(scenario, seed, trials, times, rates, states, outdir, quiet, cluster=None, plot=False, fit_noise=False):
    """Run N trials, write DIR/rms.csv and DIR/summary.json (the memory and cluster checks come first)."""
    import contextlib
    import sys
    import time

    import numpy as np

    from ..mcsp import motion_of
    from ..mcsp.ensemble import simulate_ensemble
    from ..mcsp.sizing import check_client_fits, check_ensemble_fits, default_chunk
    from ..output.outdir import ResultWriter
    from ..output.simulation_files import write_ensemble_rms_csv, write_ensemble_summary, write_errors_table_csv
    from ..output.tables import report_error_lines
    from ..scenario.trajectory_file import write_trajectory_file
    from ..units import display_factor
    from .progress import EnsembleProgress

    fit = None
    with contextlib.ExitStack() as stack:
        if cluster is None:
            chunk, runner, where = default_chunk(rates, times.size, trials), None, ""
            check_ensemble_fits(times.size, trials, chunk, rates, keep=fit_noise)
        else:
            plan = stack.enter_context(_cluster(rates, times.size, trials, *cluster))
            chunk, runner = plan.chunk, plan.runner
            check_client_fits(times.size, trials, chunk)  # the sums and one chunk's errors, here
            where = f" on {plan.workers} workers ({plan.threads} threads) of {plan.address}"
        with ResultWriter(outdir, family=SIMULATE_FILES, command="simulate") as writer:
            start = time.perf_counter()
            if quiet or not sys.stderr.isatty():
                ensemble = simulate_ensemble(
                    scenario, seed, trials, times, rates=rates, chunk=chunk, runner=runner, keep=fit_noise
                )
            else:  # over trials and over the time each chunk has flown (a cluster's: chunks only)
                with EnsembleProgress(trials, chunk, float(times[-1])) as bar:
                    ensemble = simulate_ensemble(
                        scenario,
                        seed,
                        trials,
                        times,
                        rates=rates,
                        chunk=chunk,
                        runner=runner,
                        keep=fit_noise,
                        progress=bar.chunk_done,
                        flown=bar.flown if runner is None else None,
                    )
            wall = time.perf_counter() - start
            write_ensemble_rms_csv(writer.path("rms.csv"), ensemble, states)
            write_ensemble_summary(writer.path("summary.json"), ensemble, scenario, states, wall)
            # the report's table of the RMS over trials (radial: the RMS of the horizontal magnitude)
            write_errors_table_csv(writer.path("errors_table.csv"), ensemble.times, ensemble.rms)
            write_trajectory_file(writer.path("trajectory.csv"), motion_of(scenario)[0], ensemble.times)
            if plot:
                plot_ensemble_rms(writer.path("rms.png"), ensemble, scenario, states)
            fit = _fit_noise(writer, scenario, ensemble) if fit_noise else None
    if not quiet:
        click.echo(
            f"simulated {scenario.name}: {trials} trials of {duration_text(times[-1])} at TLF {rates.tlf:g} Hz, "
            f"FLF {rates.flf:g} Hz, SLF {rates.slf:g} Hz, seed {seed}{where} ({trials / wall:.3g} trials/s)"
        )
        for j, s in enumerate(states):
            click.echo(f"  {s.name:6s} final RMS {ensemble.rms[-1, j] / display_factor(s.unit):.6g} {s.unit}")
        title = f"the report's table, RMS of {trials} trials"
        for line in report_error_lines(ensemble.times, ensemble.rms, title=title, signed=False):
            click.echo(line)
        if fit is not None:
            click.echo(
                f"equivalent white noise over {fit.span[0]:g}-{fit.span[1]:g} s (relative residual {fit.residual:.3g}): "
                f"ARW {np.degrees(fit.angle_random_walk) * 60:.4g} ± {np.degrees(fit.angle_random_walk_sigma) * 60:.2g} "
                f"deg/sqrt(hr), VRW {fit.velocity_random_walk / 9.80665e-6:.4g} ± "
                f"{fit.velocity_random_walk_sigma / 9.80665e-6:.2g} ug/sqrt(Hz)"
            )
        click.echo(
            f"wrote {outdir}/rms.csv, summary.json, errors_table.csv, trajectory.csv"
            + (", rms.png" if plot else "")
            + (", noise_fit.yaml" if fit is not None else "")
        )


def _fit_noise(writer, scenario, ensemble):
    """Fit the equivalent ARW and VRW of the ensemble and write DIR/noise_fit.yaml."""
    from ..mcsp.noise_fit import fit_white_noise, noise_fragment

    fit = fit_white_noise(scenario, ensemble.times, ensemble.errors)
    writer.path("noise_fit.yaml").write_text(noise_fragment(fit, scenario.name), encoding="utf-8")
    return fit


def plot_ensemble_rms(path, ensemble, scenario, states):
    """Write DIR/rms.png: the ensemble's RMS beside propagate's σ and the σ's sampling band.

    The band is the 99 % χ² band of the RMS of that many trials around σ (that of
    ``montecarlo``, :func:`micron_cov.analysis.montecarlo.rms_band`); when the covariance run's
    times differ from the ensemble's, the band is the 99 % interval of the true σ given the
    RMS instead (the same χ² quantiles, inverted).

    Parameters
    ----------
    path : path-like
        PNG to write.
    ensemble : Ensemble
        The finished ensemble.
    scenario : Scenario
        Its scenario (propagated once for σ: cheap beside the trials).
    states : sequence of StateInfo
        Navigation states with display units.
    """
    import numpy as np

    from ..analysis.montecarlo import rms_band
    from ..analysis.propagate import propagate
    from ..mcsp import motion_of
    from ..output.montecarlo_files import MONTECARLO_BAND_LEVEL as BAND_LEVEL
    from ..output.plots import plot_ensemble

    cov = propagate(scenario)
    sigma = cov.rms[:, [cov.index(s.name) for s in states]] if np.allclose(cov.times, ensemble.times) else None
    if sigma is not None:
        lo, hi = rms_band(sigma, ensemble.trials, BAND_LEVEL)
    else:  # σ such that the RMS lies in the band: RMS / (the band's factors)
        f_lo, f_hi = rms_band(1.0, ensemble.trials, BAND_LEVEL)
        lo, hi = ensemble.rms / f_hi, ensemble.rms / f_lo
    plot_ensemble(
        path,
        ensemble.times,
        ensemble.rms,
        states,
        f"{scenario.name}: {ensemble.trials} trials of the direct simulation, seed {ensemble.seed}, σ of {cov.model}",
        sigma,
        ensemble.trials,
        motion_of(scenario)[0],
        band=(lo, hi, BAND_LEVEL),
    )


def _cluster(rates, n_times, trials, scheduler, workers):
    """The dask cluster of --scheduler / --workers (:func:`micron_cov.mcsp.distributed.ensemble_cluster`)."""
    option = "--scheduler" if scheduler is not None else "--workers"
    try:
        import distributed  # noqa: F401  (only for these options: the command line starts without dask)
    except ImportError:
        fail(f"{option}: needs dask.distributed (pip install 'micron-cov[distributed]')")
    from ..mcsp.distributed import ensemble_cluster

    return ensemble_cluster(rates, n_times, trials, scheduler=scheduler, workers=workers)
