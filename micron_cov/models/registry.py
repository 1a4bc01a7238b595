"""The model registry: every model the tool knows, by name, in one table.

Each entry names the class that implements :class:`~micron_cov.models.base.ErrorModel`
(imported only when the model is used, so the CLI starts fast), a one-line
description and whether the model supports a moving vehicle. Everything that
lists model names (the scenario's ``model`` key, the CLI's ``--model``
choices, ``micron-cov states``, ``micron-cov compare``) reads them from here.

Adding a model: write ``micron_cov/models/NAME.py`` with a class that has the
members of :class:`~micron_cov.models.base.ErrorModel` and is built by
``Class(scenario)`` (or a classmethod ``Class.from_scenario(scenario)``), then
add one line to :data:`REGISTRY`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from ..errors import ScenarioError

__all__ = ["ModelEntry", "REGISTRY", "model_names", "model_entry", "model_class", "build_model"]


@dataclass(frozen=True)
class ModelEntry:
    """One registered model.

    Parameters
    ----------
    name : str
        The name users give (scenario ``model`` key, ``--model``).
    target : str or type
        ``"package.module:Class"``, imported on first use, or the class itself.
    description : str
        One line for listings.
    moving : bool
        True if the model supports a moving vehicle (a trajectory), not only the laboratory.
    """

    name: str
    target: object
    description: str
    moving: bool = False

    def load(self):
        """The model class.

        Returns
        -------
        type
            The class named by :attr:`target`.
        """
        if not isinstance(self.target, str):
            return self.target
        module, _, attr = self.target.partition(":")
        return getattr(importlib.import_module(module), attr)

    def build(self, scenario):
        """The model bound to a scenario.

        Parameters
        ----------
        scenario : Scenario
            A loaded scenario.

        Returns
        -------
        ErrorModel
            ``Class.from_scenario(scenario)`` if the class has it, else ``Class(scenario)``.
        """
        cls = self.load()
        return getattr(cls, "from_scenario", cls)(scenario)


#: name → entry. One line per model.
REGISTRY = {
    e.name: e
    for e in (
        ModelEntry(
            "micron45",
            "micron_cov.models.micron45:Micron45",
            "the report's 45-state model, linear time-invariant (Table B-1, Fig. B-1)",
        ),
        ModelEntry(
            "exact",
            "micron_cov.models.exact:Exact",
            "35 states: raw constants in their own frames, F(t) without the report's simplifications",
            moving=True,
        ),
    )
}


def model_names():
    """Names of the registered models, in registry order.

    Returns
    -------
    tuple of str
        ``("micron45", "exact", …)``.
    """
    return tuple(REGISTRY)


def model_entry(name):
    """The registry entry of a model.

    Parameters
    ----------
    name : str
        A registered name.

    Returns
    -------
    ModelEntry
        Its entry.

    Raises
    ------
    ScenarioError
        At key ``model`` if the name is not registered.
    """
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise ScenarioError("model", f"unknown model {name!r}; expected one of {', '.join(model_names())}") from None


def model_class(name):
    """The class of a registered model (its ``states`` are known without a scenario).

    Parameters
    ----------
    name : str
        A registered name.

    Returns
    -------
    type
        The model class.
    """
    return model_entry(name).load()


def build_model(scenario, name=None):
    """The model object for a scenario.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    name : str or model object, optional
        A registered name; default ``scenario.model``. A model object (one with
        ``dynamics``) is returned as it is, so that a configured model, e.g.
        ``Exact(scenario, aro_terms=("report",))``, can be passed to
        ``propagate(scenario, model=...)``.

    Returns
    -------
    ErrorModel
        The model bound to the scenario.

    Raises
    ------
    ScenarioError
        If the name is unknown or the scenario does not suit the model; at key
        ``trajectory`` if the scenario moves and the model's entry is not ``moving``.
    """
    if hasattr(name, "dynamics"):
        return name
    entry = model_entry(name or scenario.model)
    if scenario.moving and not entry.moving:
        movers = ", ".join(e.name for e in REGISTRY.values() if e.moving) or "none yet"
        raise ScenarioError(
            "trajectory",
            f"model {entry.name} is for a stationary navigator only and cannot "
            f"follow a moving vehicle; use a model that can ({movers})",
        )
    return entry.build(scenario)
