"""The one engine every analysis runs on.

- :mod:`.plan` — the run plan: segments between attitude events, runs of equal
  steps, the stretches between stops, output times and time tolerances.
- :mod:`.runner` — :class:`~.runner.Run` (what a propagation shares) and
  :func:`~.runner.walk`, which hands the plan to a consumer
  (``begin_segment``, ``advance``, ``event``, ``record``).
- :mod:`.transitions` — a segment's step matrices; the one place a model's
  time dependence (doubling with one Φ, or ``model.transition`` per step) is handled.
- :mod:`.factored` — the factored covariance ``Ψ P_raw Ψᵀ + M`` and its doubling kernels.
- :mod:`.checks` — PSD and symmetry checks.

The consumers live with their analyses: :mod:`micron_cov.analysis.propagate`,
:mod:`micron_cov.analysis.budget`, :mod:`micron_cov.analysis.montecarlo` and
:mod:`micron_cov.validation.direct`.
"""
