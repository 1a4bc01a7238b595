"""Output directories: one complete result set per directory, from one run.

A command's files are published by :class:`ResultWriter`, which a command
enters *before* it computes, so that an unusable output directory is reported
before a long run rather than after it:

1. The output directory ``DIR`` (and any missing parents) is created and
   locked: an exclusive :func:`fcntl.flock` on the directory itself, held
   from before the computation until publication. A second run into ``DIR``
   waits up to :data:`DEFAULT_LOCK_WAIT` seconds (environment variable
   ``MICRON_COV_LOCK_WAIT``) and is then refused.
2. A hidden staging directory is created inside ``DIR``
   (``DIR/.micron-cov.stage-*``): the same filesystem, so the final renames
   work on any mount. A read-only or unusable ``DIR`` fails here. The files
   are written into it; an entry may also be a directory (``sweep``'s
   ``points``), which is published, replaced and removed as one entry.
3. With SIGINT, SIGTERM and SIGHUP held, the set is published: the manifest
   ``DIR/.micron-cov.json`` is first rewritten as a journal (``complete:
   false``, the new entries and those they replace), then the previous set's
   entries (those named by the previous manifest) and the namesakes of the new
   entries are moved aside, the new entries moved in, and the manifest
   rewritten as ``complete: true`` naming exactly the new set. A failure
   part-way rolls every step back. Files the manifest does not name are never
   touched, unless a new entry of the same name replaces them; a directory is
   moved aside only when the previous manifest lists it among its
   ``directories`` or a new directory entry replaces it.

Anything that stops a run before publication (an error, a full disk, a
signal) leaves ``DIR`` as it was and removes the directories the run created.

A run never overwrites or removes one of its own inputs (the files it has
read, :mod:`micron_cov.scenario.inputs`): when a file it would write (a name of its
``family``, the manifest) or remove (an entry of the previous set, a leftover
staging directory) is one of them — the same file by device and inode, hard
links included, the same resolved path, or a directory holding one — the run
is refused when the writer is entered, before any computation, and again
before publication (for files read meanwhile), with nothing written.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import stat
import tempfile
import threading
import time
import uuid
from datetime import datetime, timezone
from pathlib import Path

from .. import __version__
from ..errors import MicronCovError, shorten
from ..scenario.inputs import inputs_read, note_input

try:  # POSIX; elsewhere runs are not locked against each other
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None

__all__ = [
    "ResultWriter",
    "OutputError",
    "Interrupted",
    "InterruptedAfterWrite",
    "signals_deferred",
    "terminating_signals",
    "safe_component",
    "read_manifest",
    "MANIFEST",
    "STAGE_PREFIX",
    "DEFAULT_LOCK_WAIT",
    "LOCK_WAIT_ENV",
    "HELD_SIGNALS",
    "PUBLISHED",
]

#: Name of the manifest beside the results: which command and run wrote which files.
MANIFEST = ".micron-cov.json"
#: Prefix of the hidden staging directory inside the output directory.
STAGE_PREFIX = ".micron-cov.stage-"
#: Seconds a run waits for another run that is writing into the same directory.
DEFAULT_LOCK_WAIT = 10.0
#: Environment variable overriding :data:`DEFAULT_LOCK_WAIT` [s].
LOCK_WAIT_ENV = "MICRON_COV_LOCK_WAIT"
#: Signals held while directories are created and while a set is published.
HELD_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))
#: Output directories published by this process, most recent last (the CLI names them on an interrupt).
PUBLISHED = []

_MANIFEST_FORMAT = 1
_BACKUP = ".previous"


class OutputError(MicronCovError):
    """The results could not be written: the message names the path and the reason."""


class Interrupted(KeyboardInterrupt):
    """A signal (SIGINT, SIGTERM, SIGHUP) stopped the run.

    Parameters
    ----------
    signum : int
        The signal; the CLI exits with ``128 + signum`` (130, 143, 129).
    """

    def __init__(self, signum=signal.SIGINT):
        self.signum = int(signum)
        super().__init__(self.describe())

    @property
    def exit_code(self):
        """``128 + signum``, the shell's code for a process stopped by the signal."""
        return 128 + self.signum

    def describe(self, outdir=None):
        """One line for stderr (without the ``micron-cov:`` prefix).

        Parameters
        ----------
        outdir : path-like, optional
            Where complete results were written before the signal arrived.

        Returns
        -------
        str
            ``interrupted; no results written``, ``interrupted by SIGTERM; no results written``,
            or ``interrupted … after the results were written to DIR``.
        """
        how = "interrupted" if self.signum == signal.SIGINT else f"interrupted by {signal.Signals(self.signum).name}"
        if outdir is None:
            return f"{how}; no results written"
        return f"{how} after the results were written to {outdir}"


class InterruptedAfterWrite(Interrupted):
    """A signal arrived while the finished files were being published: they are complete.

    Parameters
    ----------
    signum : int
        The signal.
    outdir : path-like
        The directory that holds the complete set.
    """

    def __init__(self, signum, outdir):
        self.outdir = outdir
        super().__init__(signum)
        self.args = (self.describe(outdir),)


@contextlib.contextmanager
def signals_deferred(signals=HELD_SIGNALS):
    """Hold SIGINT, SIGTERM and SIGHUP until the block has finished, then deliver the first.

    Only in the main thread (the only one that receives signals); elsewhere a
    plain block. A signal the process ignores stays ignored.

    Parameters
    ----------
    signals : tuple of int
        The signals to hold.

    Yields
    ------
    list of int
        The signals that arrived during the block.
    """
    received = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return
    previous = {}
    for signum in signals:
        handler = signal.getsignal(signum)
        if handler is signal.SIG_IGN:
            continue
        previous[signum] = handler
        signal.signal(signum, lambda s, frame: received.append(s))
    try:
        yield received
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)
    if received:
        _deliver(received[0], previous.get(received[0]))


def _deliver(signum, handler):
    if handler is signal.default_int_handler:
        raise KeyboardInterrupt
    if callable(handler):
        handler(signum, None)
    elif handler in (signal.SIG_DFL, None):
        signal.raise_signal(signum)


def _raise_interrupted(signum, frame):
    raise Interrupted(signum)


@contextlib.contextmanager
def terminating_signals():
    """Treat SIGTERM and SIGHUP like Ctrl-C in the block: they raise :class:`Interrupted`.

    So that a CI time-out, ``docker stop`` or a closed terminal cleans up like
    Ctrl-C does. Signals the process ignores (``nohup``) stay ignored; only in
    the main thread.

    Yields
    ------
    None
    """
    installed = {}
    if threading.current_thread() is threading.main_thread():
        for signum in HELD_SIGNALS:
            if signum == signal.SIGINT or signal.getsignal(signum) is signal.SIG_IGN:
                continue
            installed[signum] = signal.signal(signum, _raise_interrupted)
    try:
        yield
    finally:
        for signum, handler in installed.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)


_UNSAFE = re.compile(r"[^\w.+-]")


def safe_component(name, fallback="unnamed", max_length=200):
    """A scenario name made into one safe file-name component.

    Every character other than a letter, digit, ``_``, ``.``, ``+`` or ``-``
    becomes ``_``; leading dots are removed (no ``..``, no hidden name); the
    result is cut to ``max_length`` characters.

    Parameters
    ----------
    name : str
        The scenario's ``name``.
    fallback : str
        Used when nothing is left.
    max_length : int
        Longest result [characters].

    Returns
    -------
    str
        E.g. ``../victim`` → ``_victim``, ``lab run`` → ``lab_run``.
    """
    text = _UNSAFE.sub("_", str(name)).lstrip(".")[:max_length]
    return text or fallback


def _plain_name(name):
    return (
        isinstance(name, str)
        and name not in ("", ".", "..")
        and not name.startswith(".")
        and "/" not in name
        and "\\" not in name
        and "\0" not in name
    )


def _real_directory(path):
    return path.is_dir() and not path.is_symlink()


def _names(value):
    return [n for n in value if _plain_name(n)] if isinstance(value, list) else []


def read_manifest(outdir):
    """The manifest of the result set in ``outdir``, or None if there is none (or it is unreadable).

    Parameters
    ----------
    outdir : path-like
        An output directory.

    Returns
    -------
    dict or None
        ``tool``, ``format``, ``version``, ``command``, ``run_id``, ``written_utc``,
        ``complete`` (False only while a set is being published, or if that was
        cut short by SIGKILL), ``files`` (the set's entries), ``directories``
        (those of them that are directories, published and removed whole; while
        publishing also the replaced ones) and, while publishing, ``replaces``
        (the previous set's entries).
    """
    try:
        with open(Path(outdir) / MANIFEST) as fh:
            doc = json.load(fh)
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("tool") != "micron-cov" or not isinstance(doc.get("files"), list):
        return None
    return doc


def _lock_wait():
    """Seconds to wait for a locked directory: :data:`LOCK_WAIT_ENV`, else the default."""
    text = os.environ.get(LOCK_WAIT_ENV)
    if text is None:
        return DEFAULT_LOCK_WAIT
    try:
        wait = float(text)
    except ValueError:
        wait = float("nan")
    if not 0.0 <= wait < float("inf"):
        raise OutputError(f"{LOCK_WAIT_ENV}: expected a number of seconds, 0 or more, got {text[:40]!r}")
    return wait


class ResultWriter(contextlib.AbstractContextManager):
    """Write a set of result files into ``outdir``: complete, from one run, or not at all.

    See the module's description for the steps. A command enters it before it
    computes: the directory is then checked (created, locked, staged into)
    before any work and stays locked for the whole run. On an exception or a
    signal before publication the staging directory and any directories this writer
    created are removed; an :class:`OSError` (full disk, read-only or missing
    directory, a name too long) becomes an :class:`OutputError` naming the
    path. A signal that arrives during publication is delivered afterwards as
    :class:`InterruptedAfterWrite`.

    Parameters
    ----------
    outdir : path-like
        Target directory; created with its parents.
    family : iterable of str, optional
        Every file name the command can write (documentation; the manifest,
        not this list, decides what a re-run removes).
    command : str, optional
        The command recorded in the manifest, e.g. ``propagate``.
    inputs : iterable of path-like, optional
        Files the run reads besides those its readers have noted
        (:func:`micron_cov.scenario.inputs.inputs_read`); none of them is ever
        overwritten or removed.

    Examples
    --------
    >>> with ResultWriter("out", command="propagate") as w:          # doctest: +SKIP
    ...     write_rms_csv(w.path("rms.csv"), result)
    """

    def __init__(self, outdir, family=(), command=None, inputs=()):
        self.outdir = Path(outdir)
        self.family = frozenset(family)
        for extra in inputs:
            note_input(extra)
        self.command = command or "micron-cov"
        self.run_id = uuid.uuid4().hex
        self._dir = Path(os.path.abspath(self.outdir))
        self._stage = None
        self._staged_at = None  # kept after clean-up, to name files in error messages
        self._fd = None
        self._made = []  # deepest first

    # --- opening: directories, lock, staging ---------------------------------------------------
    def __enter__(self):
        try:
            self._open()
        except BaseException as exc:
            # __exit__ does not run for a failed __enter__: undo here
            with signals_deferred():
                self._close(published=False)
            if isinstance(exc, OSError) and not isinstance(exc, OutputError):
                raise self._output_error(exc) from exc
            raise
        return self

    def _open(self):
        if self.outdir.is_symlink() and not self.outdir.exists():
            raise OutputError(
                f"output directory {self.outdir}: a symbolic link to {os.readlink(self.outdir)}, which does not exist"
            )
        deadline = time.monotonic() + _lock_wait()
        while True:
            with signals_deferred():
                self._make_dirs()
            if self._lock(deadline):
                break
        old = read_manifest(self._dir) or {}
        leftovers = [p.name for p in self._dir.glob(STAGE_PREFIX + "*")]
        self._refuse_inputs(
            written=[*sorted(self.family), MANIFEST],
            removed=[*_names(old.get("files", [])), *_names(old.get("replaces", [])), *leftovers],
            previous=old.get("command"),
        )
        with signals_deferred():
            for leftover in self._dir.glob(STAGE_PREFIX + "*"):  # of a run killed by SIGKILL: we hold the lock
                shutil.rmtree(leftover, ignore_errors=True)
            self._stage = self._staged_at = Path(tempfile.mkdtemp(prefix=STAGE_PREFIX, dir=self._dir))

    def _make_dirs(self):
        missing = [d for d in [self._dir, *self._dir.parents] if not d.exists()]
        for d in reversed(missing):
            try:
                os.mkdir(d)
            except FileExistsError:
                if not d.is_dir():
                    raise
                continue  # made by someone else meanwhile
            self._made.insert(0, d)

    def _lock(self, deadline):
        """Lock the directory; False if it was removed meanwhile (by a failed run that made it)."""
        self._fd = os.open(self._dir, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        if fcntl is None:  # pragma: no cover
            return True
        while True:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    raise OutputError(
                        f"output directory {self.outdir}: another micron-cov run is computing or "
                        f"writing its results there (waited {_lock_wait():g} s; {LOCK_WAIT_ENV} sets the wait)"
                    )
                time.sleep(0.05)
        held, now = os.fstat(self._fd), None
        with contextlib.suppress(OSError):
            now = os.stat(self._dir)
        if now is not None and (now.st_dev, now.st_ino) == (held.st_dev, held.st_ino):
            return True
        os.close(self._fd)
        self._fd = None
        return False

    def _refuse_inputs(self, written, removed, previous=None):
        """Raise OutputError if a file to be written or removed in DIR is one of the run's inputs."""
        inputs = inputs_read()
        if not inputs:
            return
        root = Path(os.path.realpath(self._dir))
        for name, how in [*((n, "overwrite") for n in written), *((n, "remove") for n in removed)]:
            target = root / name
            try:
                st = os.lstat(target)
            except OSError:
                continue  # nothing there: nothing to lose
            for f in inputs:
                inside = stat.S_ISDIR(st.st_mode) and any(_within(p, target) for p in (f.path, f.real))
                if inside or (st.st_dev, st.st_ino) == (f.device, f.inode) or str(target) in (f.path, f.real):
                    raise OutputError(self._input_message(name, how, f, inside, previous))

    def _input_message(self, name, how, f, inside, previous):
        shown = self.outdir / name
        same = os.path.abspath(f.shown) == os.path.abspath(shown)
        what = (
            f"{shorten(shown, 120)}/, which holds the input {shorten(f.shown, 120)}"
            if inside
            else f"{shorten(shown, 120)}, an input of this run"
            if same
            else f"{shorten(shown, 120)}, the same file as the input {shorten(f.shown, 120)}"
        )
        why = (
            f"{self.command} writes {name} there"
            if how == "overwrite"
            else f"it belongs to the result set{f' of {previous}' if isinstance(previous, str) else ''} there, "
            f"which a new set replaces"
        )
        return (
            f"output directory {shorten(self.outdir, 120)}: refused, the run would {how} {what} ({why}); "
            f"nothing written, choose another output directory"
        )

    def path(self, name):
        """Where to write a file, or make a directory, while the set is being staged.

        A directory made there is one entry of the set: published, replaced and
        removed as a whole (listed in the manifest's ``directories``).

        Parameters
        ----------
        name : str
            Entry name inside the output directory (one plain component).

        Returns
        -------
        Path
            Its path in the staging directory.
        """
        if not _plain_name(name):
            raise ValueError(f"not a plain result file name: {name!r}")
        return self._stage / name

    # --- closing: publish or undo --------------------------------------------------------------
    def __exit__(self, exc_type, exc, tb):
        published = False
        with signals_deferred() as received:
            try:
                if exc_type is None:
                    self._publish()
                    published = True
            except OSError as err:
                failure = err
            else:
                failure = None
            finally:
                self._close(published)
            if failure is not None:
                received.clear()
                raise self._output_error(failure) from failure
            if published:
                PUBLISHED.append(self.outdir)
                if received:
                    signum = received[0]
                    received.clear()
                    raise InterruptedAfterWrite(signum, self.outdir)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise self._output_error(exc) from exc
        return False

    def _close(self, published):
        if self._stage is not None:
            shutil.rmtree(self._stage, ignore_errors=True)
            self._stage = None
        if not published:
            for d in self._made:
                with contextlib.suppress(OSError):
                    d.rmdir()  # only if still empty
        self._made = []
        if self._fd is not None:
            os.close(self._fd)  # releases the lock
            self._fd = None

    def _manifest(self, files, directories, replaces=None):
        doc = {
            "tool": "micron-cov",
            "format": _MANIFEST_FORMAT,
            "version": __version__,
            "command": self.command,
            "run_id": self.run_id,
            "written_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "complete": replaces is None,
            "files": sorted(files),
            "directories": sorted(directories),
        }
        if replaces is not None:
            doc["replaces"] = sorted(replaces)
        path = self._stage / (MANIFEST + (".journal" if replaces is not None else ".final"))
        with open(path, "w") as fh:
            json.dump(doc, fh, indent=2)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        return path

    def _publish(self):
        new = sorted(p.name for p in self._stage.iterdir() if _plain_name(p.name))
        new_dirs = {n for n in new if _real_directory(self._stage / n)}
        old = read_manifest(self._dir) or {}
        previous = {n for n in [*old.get("files", []), *old.get("replaces", [])] if _plain_name(n)}
        old_dirs = previous & set(_names(old.get("directories")))
        self._refuse_inputs(
            written=[*new, MANIFEST], removed=sorted(previous - set(new)), previous=old.get("command")
        )  # files read during the run, too
        backup = self._stage / _BACKUP
        backup.mkdir()
        moved_out, moved_in, journal = [], [], False
        try:
            if os.path.lexists(self._dir / MANIFEST):
                os.replace(self._dir / MANIFEST, backup / MANIFEST)
                moved_out.append(MANIFEST)
            journal_dirs = new_dirs | old_dirs
            os.replace(self._manifest(new, journal_dirs, replaces=previous - set(new)), self._dir / MANIFEST)
            journal = True
            for name in sorted(set(new) | previous):
                target = self._dir / name
                # a directory goes aside only if it is an entry of a set (old or new), never as a plain name
                if os.path.lexists(target) and (not _real_directory(target) or name in journal_dirs):
                    os.replace(target, backup / name)
                    moved_out.append(name)
            for name in new:
                os.replace(self._stage / name, self._dir / name)
                moved_in.append(name)
            os.replace(self._manifest(new, new_dirs), self._dir / MANIFEST)
            _fsync_dir(self._dir)
        except BaseException:
            self._roll_back(moved_in, moved_out, journal, backup)
            raise

    def _roll_back(self, moved_in, moved_out, journal, backup):
        for name in moved_in:
            with contextlib.suppress(OSError):
                os.replace(self._dir / name, self._stage / name)
        if journal and MANIFEST not in moved_out:
            with contextlib.suppress(OSError):
                os.unlink(self._dir / MANIFEST)
        for name in moved_out:
            with contextlib.suppress(OSError):
                os.replace(backup / name, self._dir / name)

    def _output_error(self, err):
        where = Path(err.filename) if err.filename else None
        if where is not None and self._staged_at is not None and self._staged_at in where.parents:
            where = self.outdir / where.relative_to(self._staged_at).parts[-1]
        elif where is None or Path(os.path.abspath(where)) == self._dir or STAGE_PREFIX in str(where):
            where = None
        reason = err.strerror or str(err) or type(err).__name__
        place = f"output directory {self.outdir}" if where is None else str(where)
        return OutputError(f"{place}: {reason}")


def _within(path, directory):
    """Whether ``path`` lies inside ``directory`` (both absolute)."""
    return Path(path) != directory and directory in Path(path).parents


def _fsync_dir(path):
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
