"""Pre-flight estimates: the memory and the work a run needs, checked before it starts.

A run that cannot fit in memory is refused before anything large is
allocated, with what would fit; a run that fits but would take long is
announced with its expected duration (the command line then asks for
confirmation, or ``--yes``). The estimates are deliberately simple and err
on the large side:

* memory: bytes of the arrays a command keeps per recorded output row, per
  propagation step, per Monte Carlo sample block and per sweep point
  (measured with tracemalloc on the shipped scenarios, then rounded up);
* work: steps × states² (× samples for Monte Carlo), divided by a rough rate of
  this implementation on one core (:data:`RATE_TIME_INVARIANT` …), so the
  durations are rough, good to a factor of a few.

The memory available is ``MemAvailable`` of ``/proc/meminfo`` (else
``os.sysconf``), lowered by the address-space limit if one is set and by the
environment variable :data:`MEMORY_ENV` (e.g. ``MICRON_COV_MEMORY=4GB``);
a run may plan to use :data:`MEMORY_FRACTION` of it.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

from .durations import duration_text
from .errors import ResourceError

__all__ = [
    "Estimate",
    "available_memory",
    "propagate_estimate",
    "budget_estimate",
    "montecarlo_estimate",
    "sweep_estimate",
    "combined_estimate",
    "update_count",
    "alignment_estimate",
    "require_fit",
    "format_bytes",
    "format_duration",
    "MEMORY_ENV",
    "MEMORY_FRACTION",
    "CONFIRM_SECONDS",
]

FLOAT = 8  # bytes per float64
#: Copies of one recorded row of variances a propagation holds at its peak (rows, concatenation, RMS, files).
ROW_COPIES = 4
#: Bytes per propagation step for the step grid and the run plan (times, ends, flags, sorting).
STEP_BYTES = 12 * FLOAT
#: Bytes per recorded row of an error budget, per raw source (35 sources × 9 states, copies included).
BUDGET_ROW_BYTES_PER_SOURCE = 9 * FLOAT * 5
#: Bytes per Monte Carlo sample and state while a chunk is propagated (states, buffers, random numbers).
MC_SAMPLE_BYTES_PER_STATE = 8 * FLOAT
#: Bytes per block of 1000 samples in the Monte Carlo plan (a list of (index, size) pairs).
MC_BLOCK_BYTES = 160
#: Bytes per sweep point (its values, its outcome, its table row), before the values themselves.
SWEEP_POINT_BYTES = 2000
#: Bytes per measurement update of an aided run (its record: gain or the makings of it, H,
#: innovation σ; its time, its stop and its row of updates.csv), measured at 5 to 9 kB, rounded up.
UPDATE_BYTES = 10 * 2**10
#: Bytes per update of an alignment (its stacked H and R by step), measured at 2.4 kB, rounded up.
ALIGNMENT_UPDATE_BYTES = 4 * 2**10
#: Rough cost of one measurement update (a dense step, the Joseph form, its record) [s].
UPDATE_SECONDS = 2e-3
#: Fixed overhead of a run (model, plan, interpreter objects) [bytes].
BASE_BYTES = 64 * 2**20
#: Rough rates of this implementation [states² × steps per second]: a time-invariant model
#: propagates equal steps by doubling; a time-varying one takes an exponential per step.
RATE_TIME_INVARIANT = 5e7
RATE_TIME_VARYING = 1e6
#: An error budget costs about this many propagations.
BUDGET_FACTOR = 10
#: Monte Carlo rate [states² × samples × steps per second].
RATE_MONTECARLO = 1e9
#: Fixed cost of one sweep point (loading, planning) [s].
SWEEP_POINT_SECONDS = 0.05
#: Longest expected duration started without confirmation [s].
CONFIRM_SECONDS = 600.0
#: Share of the available memory a run may plan to use.
MEMORY_FRACTION = 0.8
#: Environment variable that caps the memory a run may use (bytes, or with kB, MB, GB).
MEMORY_ENV = "MICRON_COV_MEMORY"


@dataclass(frozen=True)
class Estimate:
    """What a run needs, estimated before it starts.

    Parameters
    ----------
    what : str
        The run, in words (``propagation of 49939200 steps``).
    bytes : float [bytes]
        Peak memory.
    seconds : float [s]
        Rough duration on one core.
    advice : str
        How to make it smaller, for the message when it does not fit.
    faster : str
        How to make it shorter, for the message when it cannot finish.
    """

    what: str
    bytes: float
    seconds: float
    advice: str = ""
    faster: str = "use a longer time.step or a shorter time.duration"

    @property
    def needs_confirmation(self):
        """True when the run is expected to take longer than :data:`CONFIRM_SECONDS`."""
        return self.seconds > CONFIRM_SECONDS

    def describe(self):
        """``about 2 h and 3.1 GB`` for messages and prompts.

        Returns
        -------
        str
            Duration and memory in words.
        """
        return f"about {format_duration(self.seconds)} and {format_bytes(self.bytes)}"


# --- the machine -----------------------------------------------------------------
def available_memory():
    """Memory a run may count on [bytes].

    Returns
    -------
    int
        ``MemAvailable`` (else free pages from ``os.sysconf``), at most the
        address-space limit and the :data:`MEMORY_ENV` cap when set.
    """
    candidates = [_meminfo_available() or _sysconf_available() or 2**34]
    candidates.append(_address_space_limit())
    candidates.append(_env_cap())
    return int(min(c for c in candidates if c))


def _meminfo_available():
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _sysconf_available():
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def _address_space_limit():
    try:
        import resource
    except ImportError:  # pragma: no cover - not on POSIX
        return None
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    return None if soft == resource.RLIM_INFINITY or soft <= 0 else soft


def _env_cap():
    text = os.environ.get(MEMORY_ENV, "").strip()
    if not text:
        return None
    match = re.fullmatch(r"(\d+(?:\.\d+)?)\s*([kKmMgGtT]?)i?[bB]?", text)
    if not match:
        raise ResourceError(f"{MEMORY_ENV}: expected a size such as 4GB or 500MB, got {text[:60]!r}")
    scale = {"": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}[match.group(2).lower()]
    return int(float(match.group(1)) * scale)


# --- estimates ------------------------------------------------------------------------
def update_count(scenario):
    """Measurement updates of a run (every time of every ``measurements`` entry), without building anything.

    Parameters
    ----------
    scenario : Scenario
        The run.

    Returns
    -------
    int
        The number of updates.
    """
    return int(sum(len(getattr(m, "times", ())) for m in scenario.measurements or ()))


def _rows_and_steps(scenario):
    """(output rows, propagation steps) of a scenario, without building its time grid."""
    steps = scenario.n_steps
    rows = math.ceil(steps / scenario.output_stride) + 1 + len(scenario.events)
    return rows, steps


def _propagation_seconds(scenario, n_states, time_invariant):
    """Rough duration of one propagation [s]: steps × states² at the model's rate."""
    rate = RATE_TIME_INVARIANT if time_invariant else RATE_TIME_VARYING
    return scenario.n_steps * n_states**2 / rate + update_count(scenario) * UPDATE_SECONDS


def _limit():
    """Bytes a run may plan to use."""
    return MEMORY_FRACTION * available_memory()


#: The keys an advice names: a run's (output step, step, duration) and an alignment's.
RUN_KEYS = ("time.output_step", "time.step", "time.duration")
ALIGNMENT_KEYS = ("alignment.output_step", "alignment.zero_velocity.every", "alignment.duration")


def _recording_run(what, scenario, per_row, seconds, keys=RUN_KEYS, per_update=UPDATE_BYTES):
    """A run that keeps ``per_row`` bytes per output row besides the step grid, with the output step that fits."""
    rows, steps = _rows_and_steps(scenario)
    fixed = BASE_BYTES + steps * STEP_BYTES
    updates = update_count(scenario)
    if not updates:
        return Estimate(
            f"{what} of {steps} steps recording {rows} output rows",
            fixed + rows * per_row,
            seconds,
            _output_advice(scenario, per_row, fixed, _limit(), keys),
        )
    limit, kept = _limit(), updates * per_update
    if fixed + rows * per_row <= limit < fixed + rows * per_row + kept:  # the updates are what does not fit
        fit = int(max(0.0, limit - fixed - rows * per_row) // per_update)
        busiest = max(scenario.measurements, key=lambda m: len(m.times))
        where = getattr(busiest, "key", "measurements[i]")
        every = keys[1] if keys is ALIGNMENT_KEYS else f"{where}.every"
        advice = (
            f"at most about {fit} measurement updates fit: use a longer {every}, fewer updates or a shorter {keys[2]}"
        )
    else:
        advice = _output_advice(scenario, per_row, fixed + kept, limit, keys)
    return Estimate(
        f"{what} of {steps} steps with {updates} measurement updates recording {rows} output rows",
        fixed + rows * per_row + kept,
        seconds,
        advice,
    )


def _output_advice(scenario, per_row, fixed, limit, keys=RUN_KEYS):
    """The output step that makes the recorded rows fit (or a shorter run if none does)."""
    output_key, step_key, duration_key = keys
    rows_fit = int((limit - fixed) // per_row) if limit > fixed else 0
    if rows_fit < 2:
        return f"the propagation steps alone do not fit: use a longer {step_key} or a shorter {duration_key}"
    output_step = scenario.duration / (rows_fit - 1)
    multiple = max(1, math.ceil(output_step / scenario.step))
    return (
        f"at most {rows_fit} output rows fit: use {output_key} of at least {multiple * scenario.step:g} s "
        f"({multiple} steps of {scenario.step:g} s), or a longer {step_key} or a shorter {duration_key}"
    )


def propagate_estimate(scenario, n_states, time_invariant):
    """Memory and work of one covariance propagation.

    Parameters
    ----------
    scenario : Scenario
        The run.
    n_states : int
        States of its model.
    time_invariant : bool
        Whether the model is time-invariant (equal steps propagate by doubling).

    Returns
    -------
    Estimate
        Peak bytes, rough seconds, and the output step that would fit.
    """
    return _recording_run(
        "a propagation",
        scenario,
        ROW_COPIES * n_states * FLOAT,
        _propagation_seconds(scenario, n_states, time_invariant),
    )


def alignment_estimate(scenario, n_states, time_invariant):
    """Memory and work of a stationary alignment (its run as :func:`micron_cov.analysis.alignment.alignment_scenario`
    makes it: the alignment's steps, zero-velocity and heading updates, output rows).

    Parameters
    ----------
    scenario : Scenario
        The alignment run.
    n_states : int
        States of its model.
    time_invariant : bool
        Whether the model is time-invariant.

    Returns
    -------
    Estimate
        Peak bytes, rough seconds, and what would fit, naming the ``alignment`` keys.
    """
    return _recording_run(
        "an alignment",
        scenario,
        ROW_COPIES * n_states * FLOAT,
        _propagation_seconds(scenario, n_states, time_invariant),
        ALIGNMENT_KEYS,
        ALIGNMENT_UPDATE_BYTES,
    )


def budget_estimate(scenario, n_states, time_invariant, n_sources=35):
    """Memory and work of an error budget (its per-source histories and the checking propagation).

    Parameters
    ----------
    scenario : Scenario
        The run.
    n_states : int
        States of its model.
    time_invariant : bool
        Whether the model is time-invariant.
    n_sources : int
        Raw sources with a history (29 constants and 6 Markov sources).

    Returns
    -------
    Estimate
        Peak bytes, rough seconds, and the output step that would fit.
    """
    per_row = ROW_COPIES * n_states * FLOAT + n_sources * BUDGET_ROW_BYTES_PER_SOURCE
    return _recording_run(
        "an error budget",
        scenario,
        per_row,
        _propagation_seconds(scenario, n_states, time_invariant) * (BUDGET_FACTOR + 1),
    )


def montecarlo_estimate(scenario, n_states, time_invariant, n_samples, chunk=5000, block=1000):
    """Memory and work of a Monte Carlo check (the covariance run, the chunk, the totals, the plan).

    Parameters
    ----------
    scenario : Scenario
        The run.
    n_states : int
        States of its model.
    time_invariant : bool
        Whether the model is time-invariant (otherwise Φ and the noise of every step are kept).
    n_samples : int
        Ensemble size.
    chunk : int
        Samples propagated together.
    block : int
        Samples per random stream.

    Returns
    -------
    Estimate
        Peak bytes and rough seconds.
    """
    base = propagate_estimate(scenario, n_states, time_invariant)
    rows, steps = _rows_and_steps(scenario)
    chunk_bytes = min(n_samples, chunk) * (n_states + 29) * MC_SAMPLE_BYTES_PER_STATE
    totals = 2 * rows * n_states * FLOAT
    per_step = 0 if time_invariant else 2 * n_states**2 * FLOAT
    plan = math.ceil(n_samples / block) * MC_BLOCK_BYTES
    total = base.bytes + chunk_bytes + totals + steps * per_step + plan
    seconds = base.seconds + n_samples * steps * n_states**2 / RATE_MONTECARLO
    limit = _limit()
    fit = int(max(0.0, limit - (total - plan)) // MC_BLOCK_BYTES) * block
    advice = (
        f"at most about {fit} samples fit: use a smaller -n"
        if plan > limit - (total - plan) and fit > 0
        else base.advice
    )
    return Estimate(
        f"a Monte Carlo check of {n_samples} samples over {steps} steps", total, seconds, advice, "use a smaller -n"
    )


def sweep_estimate(point, n_points, n_values):
    """Memory and work of a sweep: its points and one propagation per point.

    Parameters
    ----------
    point : Estimate
        One propagation of the scenario as written (see :func:`propagate_estimate`).
    n_points : int
        Points of the sweep (the product of the value counts).
    n_values : int
        Swept keys (values held per point).

    Returns
    -------
    Estimate
        Peak bytes and rough seconds.
    """
    per_point = SWEEP_POINT_BYTES + 2 * FLOAT * n_values
    limit = _limit()
    fit = int(max(0.0, limit - point.bytes) // per_point)
    return Estimate(
        f"a sweep of {n_points} points",
        point.bytes + n_points * per_point,
        n_points * (point.seconds + SWEEP_POINT_SECONDS),
        f"at most about {fit} points fit: give fewer values to --set",
        "give fewer values to --set",
    )


def combined_estimate(what, estimates):
    """Memory and work of runs made one after the other whose results are all kept (``compare``).

    Parameters
    ----------
    what : str
        The runs together, in words.
    estimates : sequence of Estimate
        One per run.

    Returns
    -------
    Estimate
        Their bytes and seconds added (the fixed overhead counted once), with
        the advice of the largest.
    """
    largest = max(estimates, key=lambda e: e.bytes)
    total = sum(e.bytes for e in estimates) - (len(estimates) - 1) * BASE_BYTES
    return Estimate(what, total, sum(e.seconds for e in estimates), largest.advice)


def require_fit(estimate):
    """Refuse a run whose estimated memory exceeds what is available.

    Parameters
    ----------
    estimate : Estimate
        From one of the ``*_estimate`` functions.

    Returns
    -------
    Estimate
        ``estimate``, when it fits.

    Raises
    ------
    ResourceError
        One line: the run, the memory it needs and what is available, and what would fit.
    """
    available = available_memory()
    if estimate.bytes > MEMORY_FRACTION * available:
        raise ResourceError(
            f"{estimate.what} needs about {format_bytes(estimate.bytes)} of memory, more than "
            f"{MEMORY_FRACTION:.0%} of the {format_bytes(available)} available; {estimate.advice}"
        )
    return estimate


def format_bytes(n):
    """``3.1 GB`` and the like.

    Parameters
    ----------
    n : float [bytes]
        A size.

    Returns
    -------
    str
        In B, kB, MB, GB, TB or PB (powers of 1024).
    """
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if abs(n) < 1024:
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} PB"


def format_duration(seconds):
    """``40 s``, ``12 min``, ``3.5 hr``, ``8.6 days``: an estimate's duration, to three digits.

    Parameters
    ----------
    seconds : float [s]
        A duration.

    Returns
    -------
    str
        The duration in the largest sensible unit.
    """
    return duration_text(seconds, digits=3)


# --- the direct simulation (micron-cov simulate) ---------------------------------------------
#: Cost of one truth-loop step of a chunk of trials, whatever their number (the motion, C_M^I, the
#: slow loop) [s], measured at 35 µs on one core and rounded up.
SIMULATE_STEP_SECONDS = 4e-5
#: Cost of one truth-loop step of each trial in a chunk (its rotors, readouts, Markov noise) [s],
#: measured at 2 µs and rounded up.
SIMULATE_TRIAL_STEP_SECONDS = 3e-6
#: Memory of one local dask worker process before it holds any trial (interpreter, numpy, dask) [bytes],
#: measured at about 130 MB.
WORKER_PROCESS_BYTES = 160 * 2**20
#: Local worker processes accepted per core (beyond one per core they only share the cores).
WORKERS_PER_CORE = 4


def simulate_estimate(duration, tlf, trials, chunk, n_bytes, steps=None):
    """Work of ``simulate``: truth-loop steps of every chunk and of every trial (a per-step cost model).

    Parameters
    ----------
    duration : float [s]
        Flown time of one trial.
    tlf : float [Hz]
        Truth loop frequency.
    trials : int
        Trials in all.
    chunk : int
        Trials flown together.
    n_bytes : float [bytes]
        Peak memory (from :func:`micron_cov.mcsp.sizing.ensemble_bytes` or
        :func:`micron_cov.mcsp.sizing.single_trial_bytes`).
    steps : float, optional
        Truth steps of one trial when the TLF differs per trajectory segment
        (:func:`micron_cov.mcsp.truth_nodes.truth_steps`); default ``duration · tlf``.

    Returns
    -------
    Estimate
        Bytes and rough seconds on one core, with what would shorten it.
    """
    at = f"TLF {tlf:g} Hz" if steps is None else "the TLF of each segment"
    steps = duration * tlf if steps is None else float(steps)
    chunks = math.ceil(trials / max(1, chunk))
    seconds = steps * (chunks * SIMULATE_STEP_SECONDS + trials * SIMULATE_TRIAL_STEP_SECONDS)
    what = (
        f"a simulation of {trials} trial{'s' if trials != 1 else ''} of {duration_text(duration)} at {at} "
        f"({steps:.3g} truth steps each)"
    )
    advice = "use fewer --trials, a lower simulation.tlf or a shorter time.duration"
    advice = advice if trials > 1 else advice.replace("fewer --trials, ", "")
    return Estimate(what, n_bytes, seconds, advice, advice)


def check_local_workers(workers, available=None, cores=None, memory=True):
    """Refuse a local dask cluster of more worker processes than the cores (:data:`WORKERS_PER_CORE` each) or the memory hold.

    Parameters
    ----------
    workers : int
        ``--workers N``.
    available : int, optional
        Memory [bytes]; default :func:`available_memory`.
    cores : int, optional
        Cores this process may use; default its CPU affinity (else ``os.cpu_count()``).
    memory : bool
        Also check the memory of the worker processes (False: the cores only, before anything is loaded).

    Raises
    ------
    ResourceError
        Naming ``--workers`` and the largest N that would fit.
    """
    if cores is None:
        try:
            cores = len(os.sched_getaffinity(0))
        except (AttributeError, OSError):  # pragma: no cover - not on Linux
            cores = os.cpu_count() or 1
    available = available_memory() if available is None else int(available)
    fit = int(MEMORY_FRACTION * available // WORKER_PROCESS_BYTES)
    if workers > WORKERS_PER_CORE * cores:
        raise ResourceError(
            f"--workers: expected at most {WORKERS_PER_CORE * cores} ({WORKERS_PER_CORE} per core of "
            f"the {cores} this process may use: more worker processes only share them), got {workers}"
        )
    if memory and workers > fit:
        raise ResourceError(
            f"--workers: {workers} worker processes need about "
            f"{format_bytes(workers * WORKER_PROCESS_BYTES)} of memory before any trial, more than "
            f"{MEMORY_FRACTION:.0%} of the {format_bytes(available)} available; at most {fit} fit"
        )


#: Longest expected duration started at all, even with ``--yes`` [s]: a run expected to take longer
#: than a year cannot be meant.
LONGEST_SECONDS = 3.15576e7
__all__ += ["simulate_estimate", "check_local_workers", "LONGEST_SECONDS"]


# --- predict: the campaigns drawn from the predicted histories ---------------------------------
#: Bytes per run of one campaign (its index, the figures drawn for it, their sorted copies).
CAMPAIGN_RUN_BYTES = 160
#: Rough cost per run of one campaign (the draw, the medians and percentiles) [s].
CAMPAIGN_RUN_SECONDS = 1e-7


def campaign_estimate(runs, campaigns):
    """Memory and work of ``predict``'s campaign spread: ``campaigns`` campaigns of ``runs`` runs each.

    Parameters
    ----------
    runs : int
        Runs in a campaign (``--runs``).
    campaigns : int
        Campaigns drawn.

    Returns
    -------
    Estimate
        Bytes and rough seconds, with the largest ``--runs`` that fits.
    """
    fit = int(max(0.0, _limit() - BASE_BYTES) // (campaigns * CAMPAIGN_RUN_BYTES))
    return Estimate(
        f"the spread of {campaigns} campaigns of {runs} runs",
        BASE_BYTES + campaigns * runs * CAMPAIGN_RUN_BYTES,
        campaigns * runs * CAMPAIGN_RUN_SECONDS,
        f"at most about {fit} runs fit: use a smaller --runs",
        "use a smaller --runs",
    )


__all__ += ["campaign_estimate"]
