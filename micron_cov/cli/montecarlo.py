"""``micron-cov montecarlo``: sampled error histories against the covariance, with the sampling band."""

from __future__ import annotations

import sys

import click

from . import main
from ..errors import shorten
from .common import fail
from .preflight import check_montecarlo, yes_option

#: Level of the band written to montecarlo.csv and plotted.
BAND_LEVEL = 0.99
#: Family-wise false-alarm rate of the all-points check in summary.json.
FAMILYWISE_FALSE_ALARM = 1e-3


def _parse_int(option, text, minimum, what):
    """An integer option of at least ``minimum``, or a one-line error naming the option."""
    try:
        value = int(str(text).strip())
    except ValueError:
        value = None
    if value is None or value < minimum:
        fail(f"{option}: expected {what}, got {shorten(repr(text))}")
    return value


#: Every file this command can write (a re-run removes the ones it did not write this time).
MONTECARLO_FILES = ("montecarlo.csv", "summary.json", "montecarlo.png")


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@click.option("-n", "--samples", "n_text", default="1000", show_default=True, metavar="N",
              help="Number of sampled error histories (at least 2).")
@click.option("--seed", "seed_text", default="0", show_default=True, metavar="S",
              help="Seed (non-negative integer); equal seeds give identical files.")
@click.option("-o", "--output", "outdir", type=click.Path(file_okay=False), default=None,
              help="Directory for montecarlo.csv and summary.json [default: out/NAME/montecarlo].")
@click.option("--model", type=click.Choice(["micron45", "exact"]), default=None,
              help="Override the scenario's model.")
@click.option("--only", metavar="NAME[,NAME…]", default=None,
              help="Keep only these error sources (as propagate --only).")
@click.option("--plot", is_flag=True, help="Also write montecarlo.png (ensemble RMS, covariance RMS, band).")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors.")
@yes_option
def montecarlo(scenario_file, n_text, seed_text, outdir, model, only, plot, quiet, yes):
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
    from ..analysis.montecarlo import monte_carlo
    from ..io.scenario import load_scenario
    from ..sources import select_sources

    n_samples = _parse_int("-n", n_text, 2, "an integer of at least 2")
    seed = _parse_int("--seed", seed_text, 0, "a non-negative integer")
    selection = None
    if only is not None:
        try:
            selection = select_sources(only)
        except ValueError as exc:
            fail(f"--only: {exc}")
    scenario = load_scenario(scenario_file)
    check_montecarlo(scenario, model, n_samples, yes)
    show = not quiet and sys.stderr.isatty()
    if show:
        with click.progressbar(length=n_samples, label="sampling", file=sys.stderr) as bar:
            state = {"done": 0}

            def progress(done):
                bar.update(done - state["done"])
                state["done"] = done

            result = monte_carlo(scenario, n_samples, seed, model=model, only=selection, progress=progress)
    else:
        result = monte_carlo(scenario, n_samples, seed, model=model, only=selection)
    outdir = outdir or f"out/{scenario.name}/montecarlo"
    _write(outdir, result, plot)
    if not quiet:
        _print_table(result)
        click.echo(f"wrote {outdir}/montecarlo.csv, summary.json" + (", montecarlo.png" if plot else ""))


def _write(outdir, result, plot):
    """All result files, atomically."""
    import json

    from ..io.results import ResultWriter, write_csv

    with ResultWriter(outdir, family=MONTECARLO_FILES) as writer:
        write_csv(writer.path("montecarlo.csv"), *montecarlo_table(result))
        with open(writer.path("summary.json"), "w") as fh:
            json.dump(summary(result), fh, indent=2)
            fh.write("\n")
        if plot:
            from ..analysis.montecarlo import plot_montecarlo

            plot_montecarlo(writer.path("montecarlo.png"), result, level=BAND_LEVEL)


def montecarlo_table(result, level=BAND_LEVEL):
    """Header and rows of ``montecarlo.csv``.

    Parameters
    ----------
    result : MonteCarloResult
        A Monte Carlo run.
    level : float
        Band level.

    Returns
    -------
    header : list of str
        ``t [s]``, then ``STATE mc [UNIT]``, ``STATE cov [UNIT]``, ``STATE band_lo [UNIT]``,
        ``STATE band_hi [UNIT]`` for each navigation state.
    data : ndarray, shape (N_t, 1 + 4·9)
        Time [s] and the four columns per state in display units.
    """
    import numpy as np

    from ..states import N_NAV
    from ..units import display_factor

    lo, hi = result.band(level)
    header, cols = ["t [s]"], [result.times]
    for j, s in enumerate(result.states[:N_NAV]):
        f = display_factor(s.unit)
        for label, values in (("mc", result.rms), ("cov", result.cov_rms), ("band_lo", lo), ("band_hi", hi)):
            header.append(f"{s.name} {label} [{s.unit}]")
            cols.append(values[:, j] / f)
    return header, np.column_stack(cols)


def summary(result):
    """Contents of the Monte Carlo ``summary.json``.

    Parameters
    ----------
    result : MonteCarloResult
        A Monte Carlo run.

    Returns
    -------
    dict
        N, seed, model, the fraction of (time, navigation state) points inside
        the 99 % band, the Bonferroni family-wise check, terminal RMS (SI),
        wall time [s] and samples × steps per second.
    """
    from .. import __version__
    from ..io.results import inputs_hash

    sc = result.scenario
    nav = [s.name for s in result.states[:9]]
    fw_level = result.familywise_level(FAMILYWISE_FALSE_ALARM)
    return {
        "name": sc.name,
        "model": result.model,
        "n_samples": result.n_samples,
        "seed": result.seed,
        "n_steps": result.n_steps,
        "t_final_s": float(result.times[-1]),
        "only": sorted(result.covariance.only) if result.covariance.only is not None else None,
        "band_level": BAND_LEVEL,
        "fraction_inside_band": result.inside_fraction(BAND_LEVEL),
        "fraction_mean_inside_band": float(result.mean_inside(BAND_LEVEL, nav).mean()),
        "familywise": {
            "false_alarm_rate": FAMILYWISE_FALSE_ALARM,
            "points": int(result.times.size * len(nav)),
            "pointwise_level": fw_level,
            "rms_all_inside": bool(result.inside(fw_level, nav).all()),
            "mean_all_inside": bool(result.mean_inside(fw_level, nav).all()),
        },
        "terminal_rms_si": {n: float(result.rms[-1, j]) for j, n in enumerate(nav)},
        "terminal_cov_rms_si": {n: float(result.cov_rms[-1, j]) for j, n in enumerate(nav)},
        "wall_time_s": round(result.wall_time, 6),
        "samples_steps_per_second": float(result.samples_steps_per_second),
        "chunk": result.chunk,
        "run": {"version": __version__, "scenario": sc.source, "inputs_sha256": inputs_hash(sc),
                "covariance_wall_time_s": round(float(result.covariance.wall_time), 6)},
    }


def _print_table(result):
    """Terminal ensemble and covariance RMS of the navigation errors, and the band check."""
    import numpy as np

    from ..units import display_factor

    sc = result.scenario
    lo, hi = result.band(BAND_LEVEL)
    inside = result.inside(BAND_LEVEL, [s.name for s in result.states[:9]])
    click.echo(f"{sc.name}: model {result.model}, N = {result.n_samples}, seed {result.seed}, "
               f"{result.n_steps} steps in {result.wall_time:.2f} s "
               f"({result.samples_steps_per_second:.3g} samples·steps/s)")
    click.echo(f"  {'state':<7} {'unit':<7} {'MC rms':>11} {'cov rms':>11} {'MC/cov':>7} "
               f"{'99% band of MC/cov':>19} {'inside':>7}")
    for j, s in enumerate(result.states[:9]):
        f = display_factor(s.unit)
        mc, cov = result.rms[-1, j], result.cov_rms[-1, j]
        ratio = mc / cov if cov > 0 else float("nan")
        b_lo, b_hi = (lo[-1, j] / cov, hi[-1, j] / cov) if cov > 0 else (np.nan, np.nan)
        click.echo(f"  {s.name:<7} {s.unit:<7} {mc / f:11.5g} {cov / f:11.5g} {ratio:7.4f} "
                   f"{b_lo:9.4f} – {b_hi:<7.4f} {100 * inside[:, j].mean():6.1f}%")
    fw = summary_familywise(result)
    click.echo(f"  all {inside.size} (time, state) points: {100 * inside.mean():.2f}% inside the 99% band; "
               f"family-wise check (false alarm {FAMILYWISE_FALSE_ALARM:g}): {'pass' if fw else 'FAIL'}")


def summary_familywise(result):
    """True when every navigation (time, state) point is inside its Bonferroni band."""
    nav = [s.name for s in result.states[:9]]
    return bool(result.inside(result.familywise_level(FAMILYWISE_FALSE_ALARM), nav).all())
