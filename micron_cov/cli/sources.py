"""``micron-cov sources``: the error sources of a scenario and the keys a sweep can set."""

from __future__ import annotations

import textwrap

import click

from .group import main


@main.command()
@click.argument("scenario_file", metavar="FILE", type=click.Path(dir_okay=False))
def sources(scenario_file):
    """List what --only and sweep --set accept for the scenario in FILE.

    \b
    Prints
      every raw error source (the names --only takes in propagate, compare and
      montecarlo): its budget group, its block key, its 1σ in display units,
      constant or Markov, and whether it is non-zero in FILE; then the groups
      and key prefixes --only also takes;
      every key sweep --set takes, how many entries it holds (KEY[0] … KEY[2]
      set one entry of a 3-entry key) and its value in FILE.
    Writes nothing.

    \b
    Example:
      micron-cov sources scenarios/lab_anaheim.yaml
      micron-cov propagate scenarios/lab_anaheim.yaml --only mesg1.bias_drift.x,aro
    """
    from .. import sources as src
    from ..analysis.sweep import SWEEP_KEYS
    from ..output.tables import source_lines, sweep_key_lines
    from ..scenario.loader import load_scenario

    scenario = load_scenario(scenario_file)
    every = src.all_sources(scenario)
    non_zero = sum(s.sigma != 0 for s in every)
    names, prefixes = src.source_names()
    groups = tuple(dict.fromkeys(b.group for b in src.BLOCKS))
    click.echo(f"{scenario.name} ({scenario_file}): {len(every)} error sources, {non_zero} non-zero")
    click.echo("")
    click.echo("sources (--only NAME[,NAME…] in propagate, compare, montecarlo):")
    for line in source_lines(scenario):
        click.echo(line)
    others = [p for p in prefixes if p not in groups and p not in names]
    for line in textwrap.wrap(
        f"--only also takes a group: {', '.join(groups)}; or a block key or prefix: {', '.join(others)}",
        width=100,
        initial_indent="  ",
        subsequent_indent="    ",
    ):
        click.echo(line)
    click.echo("")
    click.echo("keys (sweep --set KEY=V1,V2,… or KEY=START:STOP:N, values with units as in the file):")
    for line in sweep_key_lines(SWEEP_KEYS, scenario.document):
        click.echo(line)
