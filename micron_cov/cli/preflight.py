"""Pre-flight checks every long-running command makes before it starts.

The estimates live in :mod:`micron_cov.resources`; here they become the
command line's behaviour: a run that does not fit is one line and exit code 2,
a run expected to take longer than :data:`~micron_cov.resources.CONFIRM_SECONDS`
asks for confirmation on a terminal and otherwise needs ``--yes``.
"""

from __future__ import annotations

import sys

import click

from .common import fail

__all__ = [
    "yes_option",
    "confirm_run",
    "check_run",
    "note_first_compile",
    "check_alignment",
    "check_predict",
    "check_compare",
    "check_sweep",
]


#: The ``--yes`` flag of a command that may start a long run.
yes_option = click.option(
    "--yes", "yes", is_flag=True, help="Start a run expected to take long without asking for confirmation."
)


#: A run expected to take at least this long [s] (and not long enough to ask) is announced
#: before it starts by the commands that pass ``announce`` (``simulate``).
ANNOUNCE_SECONDS = 10.0


def confirm_run(estimate, yes, announce=False):
    """Refuse what does not fit; announce, and confirm, what takes long.

    Parameters
    ----------
    estimate : Estimate
        From :mod:`micron_cov.resources`.
    yes : bool
        ``--yes`` was given.
    announce : bool
        Say on stderr how long a run will take, before it starts, from :data:`ANNOUNCE_SECONDS`
        on (``note: … is expected to take about 2 min and 25 MB``), and not only above the
        confirmation threshold.
    """
    from ..resources import LONGEST_SECONDS, format_duration, require_fit

    require_fit(estimate)
    message = f"{estimate.what} is expected to take {estimate.describe()}"
    if not estimate.needs_confirmation:
        if announce and estimate.seconds >= ANNOUNCE_SECONDS:
            click.echo(f"note: {message}", err=True)
        return
    if estimate.seconds > LONGEST_SECONDS:  # not started even with --yes
        fail(f"{message}, more than {format_duration(LONGEST_SECONDS)}: it cannot finish; {estimate.faster}")
    if yes:
        click.echo(f"note: {message}", err=True)
        return
    if not sys.stdin.isatty():
        fail(f"{message}; pass --yes to start it without confirmation (stdin is not a terminal)")
    if not click.confirm(f"{message}. Start it?", default=False, err=True):
        click.echo("micron-cov: not started", err=True)
        sys.exit(1)


def _shape(scenario, model):
    from ..models import build_model

    built = build_model(scenario, model)
    return len(built.states), bool(built.time_invariant)


def check_run(estimate, scenario, model, yes, **options):
    """Pre-flight of a single run (``propagate``, ``budget``, ``montecarlo``).

    Parameters
    ----------
    estimate : callable
        ``estimate(scenario, n_states, time_invariant, **options)`` of
        :mod:`micron_cov.resources` (:func:`~micron_cov.resources.propagate_estimate`,
        :func:`~micron_cov.resources.budget_estimate`, :func:`~micron_cov.resources.montecarlo_estimate`):
        the same estimate the engine's ``Run`` checks.
    scenario : Scenario
        The run.
    model : str or None
        Model override.
    yes : bool
        ``--yes`` was given.
    **options
        Further arguments of ``estimate`` (``n_samples``, ``chunk``, ``block`` of a Monte Carlo run).
    """
    confirm_run(_run_estimate(estimate, scenario, model, **options), yes)


def note_first_compile(scenario, model, quiet):
    """Say so (stderr) when an aided run will take the compiled two-stage frame and this machine has not compiled it yet.

    The run takes it where :func:`~micron_cov.engine.frame_kernel.use_compiled` says so for its
    update count (``MICRON_COV_KERNEL``) and its model is time-invariant (a laboratory run of
    micron45); numba's cache is looked for without importing numba
    (:func:`~micron_cov.engine.frame_kernel.frame_kernel_cached`).

    Parameters
    ----------
    scenario : Scenario
        The run.
    model : str or None
        Model override.
    quiet : bool
        ``--quiet`` was given: say nothing.
    """
    if quiet or not scenario.measurements or scenario.moving:
        return
    from ..engine import frame_kernel
    from ..resources import update_count

    if (
        frame_kernel.use_compiled(update_count(scenario))
        and not frame_kernel.frame_kernel_cached()
        and _shape(scenario, model)[1]
    ):
        click.echo(compile_note("the aided run's loop (the two-stage frame)", frame_kernel.__file__), err=True)


def compile_note(what, module_file):
    """The note before a run that compiles ``what``: once, or, where numba has no folder to keep it in, every run.

    Parameters
    ----------
    what : str
        The loops, as the note names them.
    module_file : str
        The source file of the module that jits them (:func:`micron_cov.compile_cache.cache_folder`).

    Returns
    -------
    str
    """
    from ..compile_cache import cache_folder

    if cache_folder(module_file) is None:
        return (
            f"note: compiling {what} for this run (about 10-30 s): numba has no folder it can write its cache to "
            "here, so every run compiles anew; set NUMBA_CACHE_DIR to a writable folder"
        )
    return (
        f"note: compiling {what} for this machine, once (about 10-30 s; later runs load the compiled code "
        "from numba's cache)"
    )


def _run_estimate(estimate, scenario, model, **options):
    """``estimate`` of the scenario, and of its alignment before it for ``errors.initial: from_alignment``."""
    run = estimate(scenario, *_shape(scenario, model), **options)
    if scenario.from_alignment and scenario.alignment is not None:  # the alignment runs first
        from ..resources import combined_estimate, require_fit

        alignment = require_fit(_alignment_estimate(scenario, model))
        run = combined_estimate(f"{run.what} after {alignment.what}", [alignment, run])
    return run


def check_predict(scenario, model, yes, n_samples, runs, campaigns):
    """Pre-flight of ``predict``: the sampled histories (a Monte Carlo run) and the campaigns drawn from them.

    Parameters
    ----------
    scenario : Scenario
        The run.
    model : str or None
        Model override.
    yes : bool
        ``--yes`` was given.
    n_samples : int
        ``-n``.
    runs : int
        ``--runs``: runs per campaign.
    campaigns : int
        Campaigns drawn.
    """
    from ..analysis.montecarlo import BLOCK, DEFAULT_CHUNK
    from ..resources import campaign_estimate, combined_estimate, montecarlo_estimate, require_fit

    sampling = require_fit(
        _run_estimate(montecarlo_estimate, scenario, model, n_samples=n_samples, chunk=DEFAULT_CHUNK, block=BLOCK)
    )
    spread = require_fit(campaign_estimate(runs, campaigns))
    confirm_run(
        combined_estimate(f"a prediction from {n_samples} histories and {spread.what}", [sampling, spread]), yes
    )


def _alignment_estimate(scenario, model):
    from ..analysis.alignment import alignment_scenario
    from ..resources import alignment_estimate

    aligned = alignment_scenario(scenario)
    return alignment_estimate(aligned, *_shape(aligned, model))


def check_alignment(scenario, model, yes):
    """Pre-flight of ``align``: the alignment's steps, updates and output rows.

    Parameters
    ----------
    scenario : Scenario
        A scenario with an ``alignment`` block.
    model : str or None
        Model override.
    yes : bool
        ``--yes`` was given.
    """
    confirm_run(_alignment_estimate(scenario, model), yes)


def check_compare(scenario, yes):
    """Pre-flight of ``compare``: both models' propagations, whose results are held together.

    Parameters
    ----------
    scenario : Scenario
        The run.
    yes : bool
        ``--yes`` was given.
    """
    from ..analysis.compare import default_pair
    from ..resources import combined_estimate, propagate_estimate

    models = default_pair()
    runs = [propagate_estimate(scenario, *_shape(scenario, name)) for name in models]
    confirm_run(combined_estimate(f"a comparison of {' and '.join(models)}", runs), yes)


def check_sweep(scenario, model, settings, n_points, yes):
    """Pre-flight of ``sweep``: every point is sized like the longest one (longest duration, shortest step).

    Parameters
    ----------
    scenario : Scenario
        The base scenario.
    model : str or None
        Model override.
    settings : sequence of Setting
        The ``--set`` options.
    n_points : int
        Points of the sweep.
    yes : bool
        ``--yes`` was given.
    """
    from ..resources import propagate_estimate, require_fit, sweep_estimate

    longest = _longest_point(scenario, settings)
    point = require_fit(propagate_estimate(longest, *_shape(longest, model)))
    confirm_run(sweep_estimate(point, n_points, len(settings)), yes)


def _longest_point(scenario, settings):
    """The scenario at its longest swept duration and shortest swept step (each point is sized like it)."""
    from dataclasses import replace

    from ..errors import ScenarioError
    from ..units import parse_quantity

    swept = {s.key: s.values for s in settings if s.key in ("time.duration", "time.step")}
    if not swept:
        return scenario
    try:
        seconds = {key: [parse_quantity(v, "time", key) for v in values] for key, values in swept.items()}
    except ScenarioError:
        return scenario  # the point that holds the bad value reports it
    duration = max(seconds.get("time.duration", [scenario.duration]))
    step = min(seconds.get("time.step", [scenario.step]))
    if not (duration > 0 and step > 0):
        return scenario
    step = min(step, duration)
    output_step = scenario.output_step if "time.step" not in swept and scenario.output_step is not None else None
    if output_step is not None and output_step > duration:
        output_step = None
    return replace(scenario, duration=duration, step=step, output_step=output_step, events=())
