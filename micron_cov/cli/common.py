"""What every command shares: error handling, signals, output directories, the summary table."""

from __future__ import annotations

import os
import sys

import click

from ..durations import duration_unit
from ..errors import MicronCovError
from ..models.registry import model_names

__all__ = [
    "MicronGroup",
    "fail",
    "print_nav_table",
    "default_outdir",
    "output_option",
    "model_option",
    "quiet_option",
    "units_option",
    "load_with_units",
    "parse_only",
    "EXIT_USAGE",
]

EXIT_USAGE = 2
#: Exit code when the reader of stdout has gone (``micron-cov states | head -1``): the shell's 128 + SIGPIPE.
EXIT_PIPE = 141


class MicronGroup(click.Group):
    """A click group that turns user errors into one line and exit code 2.

    It also keeps the arguments it was called with (``ctx.meta["argv"]``), so
    that a run log records the command as typed, however the CLI was started
    (console script, ``python -m micron_cov``, or a test's CliRunner).
    """

    def parse_args(self, ctx, args):
        ctx.meta["argv"] = list(args)
        try:
            return super().parse_args(ctx, args)
        except BrokenPipeError:  # --help, --version into a closed pipe (click would exit 1)
            if _stdout_gone():
                stdout_closed()
            raise

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        """Run the CLI; a bad option or argument is one line and exit code 2, like a bad scenario."""
        from ..output.outdir import PUBLISHED, terminating_signals
        from ..scenario.inputs import clear_inputs

        PUBLISHED.clear()
        clear_inputs()  # the files this command reads: never overwritten by its results
        try:
            with terminating_signals():  # SIGTERM and SIGHUP clean up like Ctrl-C
                if not standalone_mode:
                    return super().main(args, prog_name, complete_var, standalone_mode, **extra)
                try:
                    self._main_standalone(args, prog_name, complete_var, **extra)
                finally:
                    _flush_stdout()  # what is still buffered, before the interpreter's own flush at exit
                    if args is None:  # this process's own command line: it ends when the command ends
                        _hold_until_exit()
        finally:
            if args is None and standalone_mode:
                _hold_until_exit()  # the handlers the block restored give way again, to the end of the process

    def _main_standalone(self, args, prog_name, complete_var, **extra):
        try:
            code = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click.UsageError as exc:
            where = exc.ctx.command_path if exc.ctx is not None else "micron-cov"
            click.echo(f"micron-cov: error: {exc.format_message()} (see '{where} --help')", err=True)
            sys.exit(EXIT_USAGE)
        except click.ClickException as exc:
            click.echo(f"micron-cov: error: {exc.format_message()}", err=True)
            sys.exit(exc.exit_code)
        except click.Abort as exc:  # a signal while click parsed the command line
            interrupted(exc.__context__ if isinstance(exc.__context__, KeyboardInterrupt) else KeyboardInterrupt())
        sys.exit(code if isinstance(code, int) else 0)

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except MicronCovError as exc:
            fail(str(exc))
        except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM, SIGHUP
            interrupted(exc)
        except OSError as exc:  # outside a ResultWriter (which names its own): still one line
            if isinstance(exc, BrokenPipeError) and _stdout_gone():
                stdout_closed()  # `micron-cov states | head -1`: not an error
            fail(f"{exc.filename}: {exc.strerror}" if exc.filename and exc.strerror else str(exc))


def _stdout_fd():
    try:
        return sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # a test's captured stdout
        return None


def _stdout_gone():
    """Whether stdout is a pipe (or socket) whose reader has closed it."""
    fd = _stdout_fd()
    if fd is None:
        return False
    try:
        import select

        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        return any(events & (select.POLLERR | select.POLLHUP) for _, events in poller.poll(0))
    except (AttributeError, OSError, ValueError):  # no poll(): a broken pipe on write is then taken as stdout's
        return True


def stdout_closed():
    """End quietly with :data:`EXIT_PIPE`: the reader of stdout has gone (``| head``), which is not an error.

    As the Python documentation's "Note on SIGPIPE" advises: stdout is pointed at
    ``os.devnull``, so that the interpreter's final flush of what is still
    buffered raises nothing.
    """
    fd = _stdout_fd()
    if fd is not None:
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, fd)
            os.close(devnull)
        except OSError:
            pass
    sys.exit(EXIT_PIPE)


def _flush_stdout():
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        stdout_closed()
    except (AttributeError, OSError, ValueError):
        pass


def _hold_until_exit():
    """From here to the end of the process, a signal gives the documented line and its exit code at once.

    The command has finished (its results published, or its error printed); what is left is the
    interpreter's shutdown (atexit handlers, a local dask cluster closing, modules torn down),
    during which the default action would kill the process by the raw signal (exit −15, no
    line) and a raised KeyboardInterrupt would print a traceback. Signals the process ignores
    stay ignored; only in the main thread.
    """
    import signal
    import threading

    from ..output.outdir import HELD_SIGNALS

    if threading.current_thread() is not threading.main_thread():
        return
    for signum in HELD_SIGNALS:
        if signal.getsignal(signum) is not signal.SIG_IGN:
            signal.signal(signum, _exit_at_once)


def _exit_at_once(signum, frame):
    """The line :func:`interrupted` prints for ``signum``, then ``os._exit(128 + signum)``: no shutdown left to run."""
    import os

    from ..output.outdir import PUBLISHED, Interrupted

    signal = Interrupted(signum)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    try:
        os.write(2, f"micron-cov: {signal.describe(PUBLISHED[-1] if PUBLISHED else None)}\n".encode())
    except OSError:  # SIGHUP: the terminal may be gone
        pass
    os._exit(signal.exit_code)


def interrupted(exc):
    """Print one line for a signal that stopped the command and exit with ``128 + signum``.

    Parameters
    ----------
    exc : KeyboardInterrupt
        Plain Ctrl-C, or an :class:`~micron_cov.output.outdir.Interrupted` for SIGTERM and SIGHUP
        (an :class:`~micron_cov.output.outdir.InterruptedAfterWrite` names the complete results).
    """
    from ..output.outdir import PUBLISHED, Interrupted, InterruptedAfterWrite

    signal = exc if isinstance(exc, Interrupted) else Interrupted()
    if isinstance(exc, InterruptedAfterWrite):
        line = str(exc)
    else:
        line = signal.describe(PUBLISHED[-1] if PUBLISHED else None)
    try:
        click.echo(f"micron-cov: {line}", err=True)
    except OSError:  # SIGHUP: the terminal may be gone
        pass
    sys.exit(signal.exit_code)


def default_outdir(scenario_name, template="out/{name}"):
    """The output directory used when ``-o`` is not given: always inside ``out/``.

    Parameters
    ----------
    scenario_name : str
        The scenario's ``name``; made into one safe path component
        (:func:`micron_cov.output.outdir.safe_component`: ``../victim`` → ``_victim``).
    template : str
        Where, with ``{name}``: ``out/{name}``, ``out/{name}-compare``, ``out/{name}/budget`` …

    Returns
    -------
    str
        The directory.
    """
    from ..output.outdir import safe_component

    return template.format(name=safe_component(scenario_name))


def output_option(contents, default):
    """The ``-o/--output DIR`` option of a command that writes results.

    Parameters
    ----------
    contents : str
        What the directory receives, for the help (``rms.csv and summary.json``).
    default : str
        The directory without ``-o``, for the help (``out/NAME``).

    Returns
    -------
    callable
        The click decorator.
    """
    return click.option(
        "-o",
        "--output",
        "outdir",
        type=click.Path(file_okay=False),
        default=None,
        help=f"Directory for {contents} [default: {default}].",
    )


#: The ``--model`` option that overrides the scenario's model.
model_option = click.option(
    "--model", type=click.Choice(model_names()), default=None, help="Override the scenario's model."
)

#: The ``-q/--quiet`` flag.
quiet_option = click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors.")


#: The ``--units SPEC`` option of every command whose results carry navigation display units.
units_option = click.option(
    "--units",
    "units",
    metavar="SPEC",
    default=None,
    help="Display units for this run, over the scenario's output.units: a system (si: rad, m/s, m and SI "
    "for every state; report: the defaults) and/or KEY=UNIT items, KEY a group (psi, dv, dr) or a state "
    "(dr_D), e.g. 'si', 'dr=m,dv=m/s', 'si,dr_N=nm'.",
)


def load_with_units(scenario_file, units):
    """Load the scenario in ``scenario_file`` with the display units of ``--units`` laid over its own.

    Parameters
    ----------
    scenario_file : str
        The scenario's path.
    units : str or None
        The option's value (None: the scenario's own units). Read before the file, so that a bad
        value is refused without reading it: one line naming ``--units``, exit code 2.

    Returns
    -------
    Scenario
        The loaded scenario (:func:`micron_cov.scenario.loader.with_units`).
    """
    from ..scenario.loader import load_scenario, with_units
    from ..states import parse_unit_spec

    choice = None
    if units is not None:
        try:
            choice = parse_unit_spec(units)
        except ValueError as exc:
            fail(f"--units: {exc}")
    scenario = load_scenario(scenario_file)
    return scenario if choice is None else with_units(scenario, choice)


def parse_only(text):
    """The sources selected by ``--only`` (None when it is not given), or a one-line error.

    Parameters
    ----------
    text : str or None
        The option's value, e.g. ``mesg1.bias_drift.x,aro``.

    Returns
    -------
    frozenset of str or None
        The selected source names.
    """
    from ..sources import select_sources

    if text is None:
        return None
    try:
        return select_sources(text)
    except ValueError as exc:
        fail(f"--only: {exc}")


def fail(message):
    """Print ``micron-cov: error: MESSAGE`` on stderr and exit with code 2.

    Parameters
    ----------
    message : str
        One line that names the key path or option and what was expected.
    """
    click.echo(f"micron-cov: error: {message}", err=True)
    sys.exit(EXIT_USAGE)


#: Size below which the PSD check's figures are round-off, printed as such [-] (their digits
#: depend on the order of the BLAS kernel's sums).
ROUND_OFF_FIGURE = 1e-12


def psd_text(diagnostics, asymmetry=True):
    """The PSD check's line: ``P symmetric PSD: min scaled eigenvalue …, asymmetry …``.

    Parameters
    ----------
    diagnostics : dict
        ``min_scaled_eigenvalue`` [-] and ``symmetry_error`` [-] of a run.
    asymmetry : bool
        Also give the asymmetry.

    Returns
    -------
    str
        The line, indented two spaces. A figure smaller than :data:`ROUND_OFF_FIGURE` is said
        to be at round-off, not printed: its digits depend on the BLAS kernel, not on the run.
    """
    figures = {"min scaled eigenvalue": diagnostics["min_scaled_eigenvalue"]}
    if asymmetry:
        figures["asymmetry"] = diagnostics["symmetry_error"]
    small = [k for k, v in figures.items() if abs(v) < ROUND_OFF_FIGURE]
    parts = [f"{k} {v:.2e}" for k, v in figures.items() if k not in small]
    if small:
        parts.append(f"{' and '.join(small)} at round-off (|x| < {ROUND_OFF_FIGURE:.0e})")
    return "  P symmetric PSD: " + ", ".join(parts)


def print_nav_table(result, title=None):
    """Print the terminal and peak RMS of the nine navigation errors.

    Parameters
    ----------
    result : Result
        A propagation result.
    title : str, optional
        Line printed above the table.
    """
    from ..output.results import nav_summary_rows

    if title:
        click.echo(title)
    size, time_name = duration_unit(result.times[-1])  # peak times in the unit of the run's length
    click.echo(f"  {'state':<7} {'unit':<7} {'terminal':>12} {'peak':>12} {'at [' + time_name + ']':>8}")
    for name, unit, term, peak, t_peak in nav_summary_rows(result):
        click.echo(f"  {name:<7} {unit:<7} {term:12.5g} {peak:12.5g} {t_peak / size:8.2f}")


def with_sample_progress(run, n_samples, show):
    """Call ``run(progress)`` with a click progress bar over samples on stderr when ``show``.

    Parameters
    ----------
    run : callable
        ``run(progress)`` computes the result; ``progress(done)`` is called with the number of
        samples done so far, or ``progress`` is None when nothing is shown.
    n_samples : int [-]
        Samples in all (the bar's length).
    show : bool
        Whether to show the bar (a terminal, and no ``--quiet``).

    Returns
    -------
    object
        What ``run`` returns.
    """
    if not show:
        return run(None)
    with click.progressbar(length=n_samples, label="sampling", file=sys.stderr) as bar:
        state = {"done": 0}

        def progress(done):
            bar.update(done - state["done"])
            state["done"] = done

        return run(progress)
