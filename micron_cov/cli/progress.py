"""Progress reporting and the run log shared by the commands that propagate.

A run that takes longer than about a second on a terminal shows a bar
(:func:`click.progressbar`) fed by the ``progress=`` callback of
:func:`micron_cov.analysis.propagate.propagate`. Output that is not a terminal gets
no bar, unless ``--progress`` asks for it: then plain ``progress:`` lines go
to stderr, at most one a second (useful in CI logs).
"""

from __future__ import annotations

import contextlib
import shlex
import sys
import time
from datetime import datetime, timezone

import click

from ..durations import duration_text, duration_unit

__all__ = ["RunProgress", "EnsembleProgress", "run_log"]

#: Seconds of wall time before an automatic bar appears.
BAR_DELAY = 1.0
#: Seconds between plain progress lines.
LINE_INTERVAL = 1.0
#: Resolution of the bar (steps per run).
BAR_STEPS = 1000


def run_log():
    """The command line and the UTC start time, for the ``run`` entry of summary.json.

    Returns
    -------
    dict
        ``{"command": "micron-cov …", "started_utc": "2025-01-01T12:00:00+00:00"}``.
    """
    ctx = click.get_current_context(silent=True)
    argv = ctx.meta.get("argv") if ctx is not None else None
    if argv is None:
        argv = sys.argv[1:]
    return {
        "command": shlex.join(["micron-cov", *argv]),
        "started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


class RunProgress(contextlib.AbstractContextManager):
    """A ``progress(t)`` callback that draws a bar or prints lines, as asked.

    Parameters
    ----------
    duration : float [s]
        Length of the run (the bar's 100 %).
    show : bool or None
        True: always report; False: never; None: a bar only on a terminal and
        only once the run has taken longer than :data:`BAR_DELAY`.
    quiet : bool
        ``--quiet`` given (turns the automatic bar off; ``--progress`` still wins).
    label : str
        The bar's label (``propagating``, ``simulating``).
    """

    def __init__(self, duration, show=None, quiet=False, label="propagating"):
        self.label = label
        self.duration = float(duration)
        self.tty = _isatty(sys.stdout)
        self.enabled = bool(show) if show is not None else (self.tty and not quiet)
        self.delay = 0.0 if show else BAR_DELAY
        self.start = time.perf_counter()
        self.bar = None
        self.shown = 0
        self.last_line = None

    def __call__(self, t):
        """Report that the run has reached time ``t`` [s]."""
        if not self.enabled:
            return
        now = time.perf_counter()
        if not self.tty:
            size, name = duration_unit(self.duration)
            if self.last_line is None or now - self.last_line >= LINE_INTERVAL:
                self.last_line = now
                click.echo(
                    f"progress: {100 * t / self.duration:5.1f}% (t = {t / size:.3g} {name} of "
                    f"{duration_text(self.duration)})",
                    err=True,
                )
            return
        if self.bar is None:
            if now - self.start < self.delay:
                return
            self.bar = click.progressbar(length=BAR_STEPS, label=self.label, file=sys.stdout)
            self.bar.__enter__()
        target = min(BAR_STEPS, int(BAR_STEPS * t / self.duration))
        if target > self.shown:
            self.bar.update(target - self.shown)
            self.shown = target

    def __exit__(self, exc_type, exc, tb):
        if self.bar is not None:
            self.bar.__exit__(exc_type, exc, tb)
            self.bar = None
        return False


def _isatty(stream):
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class EnsembleProgress(contextlib.AbstractContextManager):
    """A bar on stderr over an ensemble's trials and the time each chunk has flown.

    The bar is the share of the trial-time done, ``(trials done · D + chunk · t) / (N · D)``,
    ``D`` the duration; beside it the trials flying and the time they reached
    (``trials 101–200 of 1000, t = 3.2 hr of 12 hr``). Chunks flown on a cluster report only when
    they are done (:meth:`chunk_done`).

    Parameters
    ----------
    trials : int
        N.
    chunk : int
        Trials per chunk.
    duration : float [s]
        Flown time of one trial.
    """

    def __init__(self, trials, chunk, duration):
        self.trials, self.chunk, self.duration = int(trials), int(chunk), float(duration)
        self.chunks = -(-self.trials // max(1, self.chunk))
        self.done_chunks, self.shown, self.text = 0, 0, ""
        self.bar = click.progressbar(
            length=BAR_STEPS,
            label=f"{self.trials} trials in {self.chunks} chunk{'s' if self.chunks != 1 else ''}",
            file=sys.stderr,
            item_show_func=lambda _: self.text,
        )

    def __enter__(self):
        self.bar.__enter__()
        return self

    def _show(self, fraction):
        target = min(BAR_STEPS, int(BAR_STEPS * fraction))
        self.bar.update(max(0, target - self.shown), self.text)
        self.shown = max(self.shown, target)

    def flown(self, start, stop, t):
        """Chunk ``start … stop − 1`` has reached ``t`` [s]."""
        self.text = f"trials {start + 1}–{stop} of {self.trials}, t = {duration_text(t, digits=3)} of {duration_text(self.duration)}"
        self._show((start * self.duration + (stop - start) * t) / (self.trials * self.duration))

    def chunk_done(self):
        """One more chunk has been added to the sums."""
        self.done_chunks += 1
        if not self.text:  # flown elsewhere: only chunks
            self.text = f"{self.done_chunks} of {self.chunks} chunks"
        self._show(min(self.done_chunks * self.chunk, self.trials) / self.trials)

    def __exit__(self, exc_type, exc, tb):
        self.bar.__exit__(exc_type, exc, tb)
        return False
