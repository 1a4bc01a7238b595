"""Error models: the interface, the registry and the shared navigation block.

* :mod:`.base` -- :class:`ErrorModel`, the members every model provides
  (``name``, ``states``, ``time_invariant``, ``dynamics``, ``transition``,
  ``initial_map``, ``markov_map``, ``event_map``);
* :mod:`.registry` -- the one table of models (name → class, description,
  moving-vehicle support) and :func:`build_model`;
* :mod:`.navigation` -- the navigation-error block of F (ψ, δv, δr, vertical
  channel, Markov decay) and :class:`NavigationInputs`;
* :mod:`.micron45`, :mod:`.exact` -- the two models; :mod:`.sensing` -- the
  exact model's drift and ARO maps.
"""

from __future__ import annotations

from .base import ErrorModel
from .registry import REGISTRY, ModelEntry, build_model, model_class, model_entry, model_names

__all__ = ["ErrorModel", "ModelEntry", "REGISTRY", "MODELS", "build_model", "model_class", "model_entry", "model_names"]

#: Names of the registered models at import (use :func:`model_names` for the live registry).
MODELS = model_names()
