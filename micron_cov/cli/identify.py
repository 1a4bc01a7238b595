"""``micron-cov identify``: the scenario's error sources estimated from recorded runs."""

from __future__ import annotations

import math

import click

from .common import fail, model_option, output_option, quiet_option
from .group import main

#: State kinds whose measurement noise ``--noise`` sets.
NOISE_KINDS = {"psi": "angle", "dv": "velocity", "dr": "length"}
#: Range of a ``--noise`` 1σ by kind [SI]: below, the weights overflow the least squares; above, nothing is measured.
NOISE_RANGE = {"angle": (1e-12, 3.2, "rad"), "velocity": (1e-9, 1e6, "m/s"), "length": (1e-9, 1e9, "m")}


def parse_noise(items):
    """``--noise KIND=QUANTITY`` options as 1σ in SI by state kind or name.

    Parameters
    ----------
    items : tuple of str
        ``dr=1 ft``, ``dv_E=0.01 ft/s`` …

    Returns
    -------
    dict
        ``{kind or state: σ [SI]}``.
    """
    from ..errors import ScenarioError, shorten
    from ..units import parse_quantity

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        kind = NOISE_KINDS.get(key.split("_")[0])
        if not sep or kind is None or ("_" in key and key.split("_")[1] not in ("N", "E", "D")):
            fail(f"--noise: expected KIND=QUANTITY with KIND psi, dv, dr or a state (dr_N …), got '{shorten(item)}'")
        try:
            sigma = parse_quantity(value.strip(), kind, f"--noise {key}")
        except ScenarioError as exc:
            fail(str(exc))
        if not sigma > 0:
            fail(f"--noise {key}: expected a positive 1σ, got {shorten(value.strip())}")
        low, high, unit = NOISE_RANGE[kind]
        if not low <= sigma <= high:
            fail(
                f"--noise {key}: expected a 1σ between {low:g} {unit} and {high:g} {unit}, got {shorten(value.strip())}"
            )
        out[key] = sigma
    return out


def _finite_threshold(value):
    """``--threshold``: FloatRange lets nan through (every comparison with it is false)."""
    if value is not None and not math.isfinite(value):
        raise click.BadParameter(f"expected a finite number above 0, got {value}", param_hint="'--threshold'")
    return value


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
@click.argument("run_files", metavar="RUN...", nargs=-1, required=True, type=click.Path(dir_okay=False))
@output_option("estimates.csv, correlations.csv, summary.json and identified.yaml", "out/NAME/identify")
@click.option(
    "--noise",
    "noise",
    metavar="KIND=QTY",
    multiple=True,
    help="Measurement noise 1σ of the recorded errors, by kind (psi, dv, dr) or state (dr_N); "
    "repeatable [default: psi=1 arcsec, dv=0.01 ft/s, dr=1 ft].",
)
@click.option(
    "--threshold",
    type=click.FloatRange(min=0.0, max=1e12, min_open=True),
    default=None,
    callback=lambda ctx, param, value: _finite_threshold(value),
    help="Information in prior units below which a combination counts as not separated [default: 1].",
)
@model_option
@quiet_option
def identify(scenario_file, run_files, outdir, noise, threshold, model, quiet):
    """Estimate the error sources of the scenario in FILE from the run files RUN...

    The 29 random constants (initial errors, MESG drifts and ARO, mass
    unbalance, accelerometer bias and scale factor, altimeter bias) by
    generalised least squares on the model's sensitivities Ψ(t), with the
    scenario's σ as their prior and the Markov sources as correlated noise;
    the Markov sources by a smoother. Each run is taken at its own latitude,
    attitude and duration (its metadata lines), the scenario's otherwise.
    Prints every estimate with its σ, the combinations the runs cannot
    separate and a χ² test of whether the model explains the runs.

    \b
    Writes to DIR:
      estimates.csv      prior σ, estimate, posterior σ, identified level of every source
      correlations.csv   posterior correlations of the 29 constants
      summary.json       χ² test, unresolved combinations, per-run χ², estimates in SI
      identified.yaml    the scenario with the identified levels, for propagate

    \b
    Example:
      micron-cov identify scenarios/lab_anaheim.yaml runs/*.csv -o out/identify
      micron-cov propagate out/identify/identified.yaml -o out/identified
    """
    from ..analysis.identify import SEPARATION_THRESHOLD
    from ..analysis.identify import identify as run_identify
    from ..output.identify_files import (
        IDENTIFY_FILES,
        identify_summary,
        scenario_of_run,
        write_correlations_csv,
        write_estimates_csv,
        write_identified_scenario,
    )
    from ..output.outdir import ResultWriter
    from ..scenario.loader import load_scenario
    from ..scenario.run_file import read_runs
    from .common import default_outdir

    sigmas = parse_noise(noise)
    scenario = load_scenario(scenario_file)
    if scenario.moving:
        fail(
            f"{scenario_file}: identify takes laboratory scenarios (runs at rest, with attitude events); "
            f"this one has a trajectory"
        )
    records = read_runs(run_files)
    runs = [(scenario_of_run(scenario, r), r) for r in records]
    outdir = outdir or default_outdir(scenario.name, "out/{name}/identify")
    with ResultWriter(outdir, family=IDENTIFY_FILES, command="identify") as writer:
        result = run_identify(runs, noise=sigmas, model=model, threshold=threshold or SEPARATION_THRESHOLD)
        write_estimates_csv(writer.path("estimates.csv"), result)
        write_correlations_csv(writer.path("correlations.csv"), result)
        from ..output.files import write_json

        write_json(writer.path("summary.json"), identify_summary(result, scenario_file, run_files))
        write_identified_scenario(writer.path("identified.yaml"), scenario, result)
    if not quiet:
        print_identification(scenario, result, len(records), outdir)


def print_identification(scenario, result, n_runs, outdir):
    """Print the estimates table, the unresolved combinations and the χ² verdict.

    Parameters
    ----------
    scenario : Scenario
        The navigator's scenario.
    result : Identification
        The identification.
    n_runs : int
        Runs used.
    outdir : str
        Where the files went.
    """
    from ..analysis.identify import CHI2_FALSE_ALARM, known_noise
    from ..output.identify_files import combination_lines, estimate_lines

    click.echo(
        f"{scenario.name}: {n_runs} run(s), {result.dof} measurements, "
        f"{int(result.estimated.sum())} constants estimated ({result.wall_time:.2f} s)"
    )
    noise = known_noise(scenario)
    if noise:
        click.echo(f"known noise, not estimated: {', '.join(noise)} (in the Markov part's Q, at the scenario's levels)")
    for line in estimate_lines(result):
        click.echo(line)
    combos = result.combinations()
    click.echo(
        f"combinations the runs cannot separate (information below {result.threshold:g} in prior units): {len(combos)}"
    )
    for line in combination_lines(result):
        click.echo(line)
    p = result.p_value()
    verdict = {
        "explained": "the model explains the runs",
        "understated": "the model does NOT explain the runs (they miss it by more than its sigma)",
        "overstated": "the runs fit better than the model's sigma allow: the model overstates the errors",
    }[result.verdict()]
    click.echo(
        f"chi-square: {result.chi2:.1f} on {result.dof} degrees of freedom, p = {p:.3g} "
        f"(lower tail {result.p_value_low():.3g}; false-alarm rate {CHI2_FALSE_ALARM:g}, "
        f"two-sided): {verdict}"
    )
    worst = max(result.runs, key=lambda r: r["chi2"] / max(r["measurements"], 1))
    if result.verdict() == "understated":
        click.echo(
            f"  largest misfit: run {worst['name']}, chi-square per measurement "
            f"{worst['chi2'] / max(worst['measurements'], 1):.2f}"
        )
    click.echo(f"wrote {outdir}/estimates.csv, correlations.csv, summary.json, identified.yaml")
