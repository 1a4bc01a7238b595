"""Model registry: a model name to the object that defines its matrices.

A model object bound to a scenario provides

* ``name``, ``states`` (tuple of :class:`~micron_cov.states.StateInfo`),
  ``time_invariant`` (bool);
* ``dynamics(C_ML, t)`` → F [SI]; for a time-varying model, F's block on the
  navigation and Markov states must not depend on ``t`` (noise never enters
  the time-varying columns);
* ``transition(C_ML, t, dt)`` → Φ over [t, t + dt] (time-varying models only);
* ``initial_map(C_ML, t)`` → G, the states as a linear map of the 29 raw constants;
* ``markov_map(C_ML)`` → B, the directions of the 6 Markov sources;
* ``event_map(C_old, C_new, t)`` → (T_x, T_r): ``x ← T_x x + T_r r`` at an attitude change.
"""

from __future__ import annotations

from ..errors import ScenarioError

__all__ = ["MODELS", "build_model"]

MODELS = ("micron45", "exact")


def build_model(scenario, name=None):
    """The model object for a scenario.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    name : str or model object, optional
        ``"micron45"`` or ``"exact"``; default ``scenario.model``. A model
        object (one with ``dynamics``) is returned as it is, so that a
        configured model, e.g. ``Exact(scenario, aro_terms=("report",))``,
        can be passed to ``propagate(scenario, model=...)``.

    Returns
    -------
    object
        A model object (see the module docstring).

    Raises
    ------
    ScenarioError
        If the name is unknown or the scenario does not suit the model.
    ArgumentTypeError
        If ``scenario`` is not a Scenario.
    """
    from ..io.scenario import require_scenario

    require_scenario(scenario, "propagate")  # every propagation builds its model here
    if hasattr(name, "dynamics"):
        return name
    name = name or scenario.model
    if name == "micron45":
        from .micron45 import Micron45

        try:
            return Micron45(scenario)
        except ValueError as exc:
            raise ScenarioError("errors.accelerometer.random.correlation_time", str(exc)) from None
    if name == "exact":
        from .exact import Exact

        return Exact(scenario)
    raise ScenarioError("model", f"unknown model {name!r}; expected one of {', '.join(MODELS)}")
