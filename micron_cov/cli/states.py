"""``micron-cov states``: the state table of a model."""

from __future__ import annotations

import click

from ..models.registry import model_names
from .group import main


@main.command()
@click.option(
    "--model",
    type=click.Choice(model_names()),
    default="micron45",
    show_default=True,
    help="Which model's states to list.",
)
def states(model):
    """Print the state table: index (Table B-1 numbering), name, display unit, meaning."""
    from ..models.registry import model_class

    table = model_class(model).states
    click.echo(f"{model}: {len(table)} states")
    click.echo(f"{'#':>3}  {'name':<16} {'unit':<9} description")
    for i, s in enumerate(table, start=1):
        click.echo(f"{i:>3}  {s.name:<16} {s.unit:<9} {s.description}")
