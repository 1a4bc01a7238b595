"""What a direct simulation needs before it starts: the memory of a trial, an ensemble, a chunk.

A trial's truth block, its recorded rows and a chunk of trials are sized here, so that
:func:`micron_cov.mcsp.simulate` and :func:`micron_cov.mcsp.ensemble.simulate_ensemble` (and
the cluster's workers) refuse what cannot fit before anything of its size is allocated.
"""

from __future__ import annotations

import math

from ..errors import ResourceError
from ..resources import MEMORY_FRACTION, available_memory, format_bytes

__all__ = [
    "TRUTH_BLOCK",
    "DEFAULT_CHUNK_BYTES",
    "trial_bytes",
    "ensemble_bytes",
    "check_ensemble_fits",
    "TRIAL_ROW_BYTES",
    "single_trial_bytes",
    "check_trial_fits",
    "check_client_fits",
    "default_chunk",
    "block_steps",
    "free_block",
]


#: TLF steps of one truth-loop block (rounded up to whole SLF steps); independent of the chunk of trials.
TRUTH_BLOCK = 1024


#: Memory a chunk of trials may take when no chunk size is given [bytes].
DEFAULT_CHUNK_BYTES = 512 * 2**20


def trial_bytes(rates):
    """Working memory of one trial in a chunk [bytes] (estimate, a truth block dominates).

    Parameters
    ----------
    rates : Rates
        Loop frequencies.

    Returns
    -------
    int
        About 700 B per TLF step of a block (measured: 0.55 MB a trial at 64 Hz), plus the slow
        loop's state.
    """
    if rates.whole:
        return int(block_steps(rates) * 700 + 65536)
    slow, truth = free_block(rates)  # the interpolating driver also holds ~400 B per fast node of a block
    return int(truth * 700 + math.ceil(slow * rates.flf / rates.slf + 1) * 400 + 65536)


def ensemble_bytes(n_times, trials, chunk, rates, keep=False):
    """Memory an ensemble run holds at once [bytes].

    Parameters
    ----------
    n_times : int
        Output times.
    trials : int
        N.
    chunk : int
        Trials per chunk.
    rates : Rates
        Loop frequencies.
    keep : bool
        Whether every trial's errors are kept.

    Returns
    -------
    int
        The chunk's working memory, the accumulators and the kept errors.
    """
    per_time = 9 * 8
    kept = trials * n_times * per_time if keep else 0
    return int(min(chunk, trials) * (trial_bytes(rates) + n_times * per_time) + 2 * n_times * per_time + kept)


def check_ensemble_fits(n_times, trials, chunk, rates, keep=False, available=None):
    """Refuse, before anything is allocated, an ensemble that would not fit in memory.

    Parameters
    ----------
    n_times : int
        Output times.
    trials : int
        N.
    chunk : int
        Trials per chunk.
    rates : Rates
        Loop frequencies.
    keep : bool
        Whether every trial's errors are kept.
    available : int, optional
        Memory [bytes]; default :func:`micron_cov.resources.available_memory`.

    Raises
    ------
    ResourceError
        Naming the memory needed and the number of trials (or chunk) that would fit.
    """
    available = available_memory() if available is None else int(available)
    need = ensemble_bytes(n_times, trials, chunk, rates, keep)
    if need <= available:
        return
    base = ensemble_bytes(n_times, 1, 1, rates, False)
    if keep:
        fit = max(0, (available - ensemble_bytes(n_times, 1, chunk, rates, False)) // (n_times * 72))
        what = f"at most {fit} trials would fit with every trial's errors kept"
    elif base > available:
        what = "not even one trial fits (shorten the output grid or lower the loop frequencies)"
    else:
        fit = max(1, (available - base) // (trial_bytes(rates) + n_times * 72))
        what = f"a chunk of at most {fit} trials would fit"
    raise ResourceError(
        f"--trials: {trials} trials need {format_bytes(need)}, {format_bytes(available)} available; {what}"
    )


#: Bytes per output time of one trial flown alone (its errors, its entry in the map of output nodes,
#: the true motion written beside them in trajectory.csv), rounded up.
TRIAL_ROW_BYTES = 1024


def single_trial_bytes(n_times, rates):
    """Memory of one trial flown alone (``simulate`` without ``--trials``) [bytes].

    Parameters
    ----------
    n_times : int
        Output times.
    rates : Rates
        Loop frequencies.

    Returns
    -------
    int
        A truth block's working memory and :data:`TRIAL_ROW_BYTES` per output time.
    """
    return int(trial_bytes(rates) + n_times * TRIAL_ROW_BYTES)


def check_trial_fits(n_times, rates, available=None):
    """Refuse, before anything is allocated, one trial that would not fit in memory.

    Parameters
    ----------
    n_times : int
        Output times.
    rates : Rates
        Loop frequencies.
    available : int, optional
        Memory [bytes]; default :func:`micron_cov.resources.available_memory`.

    Raises
    ------
    ResourceError
        Naming the memory needed and the key that would make it fit.
    """

    available = available_memory() if available is None else int(available)
    limit = MEMORY_FRACTION * available
    need = single_trial_bytes(n_times, rates)
    if need <= limit:
        return
    if trial_bytes(rates) > limit:
        what = (
            f"a truth block of {block_steps(rates)} steps alone does not fit: lower simulation.tlf "
            f"({rates.tlf:g} Hz) or raise simulation.slf"
        )
    else:
        fit = int((limit - trial_bytes(rates)) // TRIAL_ROW_BYTES)
        what = f"at most {fit} output times fit: use a longer time.output_step or a shorter time.duration"
    raise ResourceError(
        f"a simulated trial with {n_times} output times at TLF {rates.tlf:g} Hz needs about "
        f"{format_bytes(need)} of memory, more than {MEMORY_FRACTION:.0%} of the "
        f"{format_bytes(available)} available; {what}"
    )


def check_client_fits(n_times, trials, chunk, keep=False, available=None):
    """Refuse an ensemble whose sums, one chunk's errors and kept errors would not fit here.

    What the process that adds up an ensemble flown elsewhere (:func:`simulate_ensemble` with a
    ``runner``) holds at once; the chunks' working memory is the workers' concern.

    Parameters
    ----------
    n_times : int
        Output times.
    trials : int
        N.
    chunk : int
        Trials per chunk.
    keep : bool
        Whether every trial's errors are kept.
    available : int, optional
        Memory [bytes]; default :func:`micron_cov.resources.available_memory`.

    Raises
    ------
    ResourceError
        Naming the memory needed and what would fit.
    """
    available = available_memory() if available is None else int(available)
    per_trial = n_times * 72
    need = (min(chunk, trials) + 2) * per_trial + (trials * per_trial if keep else 0)
    if need <= available:
        return
    if keep:
        fit = max(0, available // per_trial - min(chunk, trials) - 2)
        what = f"at most {fit} trials would fit with every trial's errors kept"
    else:
        what = f"a chunk of at most {max(0, available // per_trial - 2)} trials would fit"
    raise ResourceError(
        f"--trials: {trials} trials need {format_bytes(need)} here to add up the chunks, "
        f"{format_bytes(available)} available; {what}"
    )


def default_chunk(rates, n_times, trials):
    """Trials flown together when no chunk is given: as many as :data:`DEFAULT_CHUNK_BYTES` holds.

    Parameters
    ----------
    rates : Rates
        Loop frequencies.
    n_times : int
        Output times.
    trials : int
        N.

    Returns
    -------
    int
        The chunk, at least 1 and at most N.
    """
    return int(max(1, min(trials, DEFAULT_CHUNK_BYTES // (trial_bytes(rates) + 72 * n_times))))


def block_steps(rates):
    """TLF steps of one truth-loop block (the most a block holds when the rates do not nest).

    Parameters
    ----------
    rates : Rates
        Loop frequencies.

    Returns
    -------
    int
        Whole SLF steps' worth of TLF steps, at least :data:`TRUTH_BLOCK`; for rates that are not
        whole multiples, :func:`free_block`'s bound.
    """
    if not rates.whole:
        return free_block(rates)[1]
    per_slow = rates.truth_per_fast * rates.fast_per_slow
    return per_slow * max(1, -(-TRUTH_BLOCK // per_slow))


def free_block(rates):
    """Slow steps per block, and the most TLF steps a block holds, when the loops' nodes need not nest.

    Parameters
    ----------
    rates : Rates
        Loop frequencies (any ratios).

    Returns
    -------
    slow : int
        SLF steps per block: about :data:`TRUTH_BLOCK` TLF steps' worth, at least one (at the
        fastest segment's TLF when the truth loop runs at a rate per segment).
    truth : int
        TLF steps of a block, at most: ``slow · TLF/SLF`` rounded up, plus the step reaching the
        first fast node past the block's last slow node and the step kept from the block before
        (and, with a rate per segment, the short last step of each segment).
    """
    segments = getattr(rates, "truth_segments", ())
    per_slow = (max(f for _, f in segments) if segments else rates.tlf) / rates.slf
    slow = max(1, int(math.ceil(TRUTH_BLOCK / per_slow)))
    return slow, int(math.ceil(slow * per_slow)) + 3 + len(segments)
