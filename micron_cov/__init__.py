"""micron-cov: covariance error analysis for strapdown MESG inertial navigators.

Conventions, fixed once for the whole package:

Frames
    L  local-level, north-slaved NED (x north, y east, z down); every navigation
       error and every micron45 state is in L.
    M  the MICRON case frame (accelerometers and both MESG cases); ``C_ML``
       maps M components to L components.
    S  the spin frame of the two rotor spin axes γ1, γ2 (not orthogonal in general).
Signs
    Earth rate in L is ``ω = Ω [cos φ, 0, −sin φ]``; ``A = −[ω×]`` moves an
    inertially fixed vector in L: ``γ̇ = A γ``. ψ is the small rotation from the
    computer frame to the platform (S) frame; ``ψ̇ = A ψ + ε``.
    Specific force at rest is ``f = [0, 0, −g]``. The altimeter error δh_R is
    positive up, the position error δr_D positive down.
Units
    SI everywhere inside (rad, m, s, m/s, m/s², rad/s). Units appear only in
    scenario files (parsed by :mod:`micron_cov.units`) and in result files
    (display units of :mod:`micron_cov.states`).
Noise
    Every σ is 1σ. A first-order Markov process ``ẋ = −βx + w`` has steady-state
    RMS σ, correlation time 1/β and white-noise spectral density ``2σ²β``; it
    starts in its steady state.

Python API
    ``load_scenario(path)`` reads and validates a scenario file;
    ``propagate(scenario, only=None, snapshots=(), progress=None)`` returns a
    :class:`Result` with named states (``result.names``), display units
    (``result.states[j].unit``), RMS histories in SI (``result.rms``,
    ``result.rms_of(name)``), the final and snapshot covariances and, with
    pandas, ``result.to_dataframe()``. From the repository's top directory::

        >>> import micron_cov
        >>> scenario = micron_cov.load_scenario("scenarios/lab_anaheim.yaml")
        >>> result = micron_cov.propagate(scenario, snapshots=[6 * 3600.0])
        >>> len(result.names), result.names[6], result.states[6].unit
        (45, 'dr_N', 'nm')
        >>> print(f"{result.rms_of('dr_N')[-1] / 1852.0:.3f} nm after {result.times[-1] / 3600:g} hr")
        4.694 nm after 12 hr
        >>> result.snapshots[21600.0].shape
        (45, 45)

    Bad input raises :class:`ScenarioError` naming the key; see docs/api.md.
    Every command has its function here, imported on first use: ``error_budget``,
    ``monte_carlo``, ``run_sweep``, ``compare_models``, ``simulate``, ``simulate_ensemble``,
    ``align``, ``filter_design``, ``run_metrics``, ``predict_metrics``, ``identify``; every
    result they return has ``to_dataframe()`` (pandas, an optional extra).

Layout (docs/architecture.md)
    shared            :mod:`errors`, :mod:`frames`, :mod:`units`, :mod:`states` (every state
                      is defined there), :mod:`sources`, :mod:`discretisation`,
                      :mod:`resources`, :mod:`earth`, :mod:`trajectory`
    models            :mod:`models` (``base`` Protocol, ``registry``, ``navigation``,
                      ``micron45``, ``exact``, ``sensing``)
    engine            :mod:`engine` (``plan``, ``runner``, ``transitions``, ``factored``, ``checks``)
    analysis          :mod:`analysis` (``propagate``, ``budget``, ``montecarlo``, ``sweep``, ``compare``)
    I/O               :mod:`io` (scenario loading, result directory, writers, tables, plots)
    validation        :mod:`validation` (textbook loop, nonlinear navigators, S-frame
                      simulation, ODE reference)
    command line      :mod:`cli`
"""

__version__ = "0.1.0"

__all__ = [
    "load_scenario",
    "scenario_from_dict",
    "propagate",
    "propagate_direct",
    "Result",
    "Scenario",
    "MicronCovError",
    "ScenarioError",
    "CovarianceError",
    "__version__",
]

_LAZY = {
    "load_scenario": "scenario.loader",
    "scenario_from_dict": "scenario.loader",
    "Scenario": "scenario.spec",
    "propagate": "analysis.propagate",
    "propagate_direct": "validation.direct",
    "Result": "analysis.propagate",
    "MicronCovError": "errors",
    "ScenarioError": "errors",
    "CovarianceError": "errors",
}


# The Python function of every command (docs/api.md), imported on first use like the names above.
__all__ += [
    "error_budget",
    "monte_carlo",
    "parse_set",
    "run_sweep",
    "compare_models",
    "simulate",
    "simulate_ensemble",
    "draw_errors",
    "align",
    "filter_design",
    "read_runs",
    "run_metrics",
    "predict_metrics",
    "identify",
    "fit_allan",
    "fit_record",
    "read_allan_csv",
    "fit_white_noise",
]
_LAZY.update(
    {
        "error_budget": "analysis.budget",
        "monte_carlo": "analysis.montecarlo",
        "parse_set": "analysis.sweep",
        "run_sweep": "analysis.sweep",
        "compare_models": "analysis.compare",
        "simulate": "mcsp",
        "simulate_ensemble": "mcsp",
        "draw_errors": "mcsp",
        "align": "analysis.alignment",
        "filter_design": "analysis.filter_design",
        "read_runs": "scenario.run_file",
        "run_metrics": "analysis.evaluation",
        "predict_metrics": "analysis.evaluation",
        "identify": "analysis.identify",
        "fit_allan": "analysis.allan",
        "fit_record": "analysis.allan",
        "read_allan_csv": "scenario.allan_file",
        "fit_white_noise": "mcsp.noise_fit",
    }
)


def __dir__():
    """The public names, the lazily imported ones included (``dir(micron_cov)``, tab completion)."""
    return sorted(set(__all__) | {n for n in globals() if not n.startswith("_")})


def __getattr__(name):
    """Import the public API on first use, so that ``micron-cov --help`` starts fast."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
