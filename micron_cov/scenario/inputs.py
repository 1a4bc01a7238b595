"""The files a command has read: so that its output directory never overwrites or removes one of them.

Every reader of a user's file (scenario and model YAML, trajectory files, run
files, metrics files) calls :func:`note_input` with the file it opened. A
:class:`~micron_cov.output.outdir.ResultWriter` compares the files it would
write or remove with these (the same file by device and inode, hard links
included, or the same resolved path, symbolic links included) and refuses
the run before anything is written. The CLI clears the record when a command
starts (:func:`clear_inputs`).
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass

__all__ = ["InputFile", "note_input", "inputs_read", "clear_inputs", "MAX_INPUTS", "read_input", "decode_text"]

#: Most files remembered; the oldest are forgotten first (a long Python session reads many).
MAX_INPUTS = 10_000


@dataclass(frozen=True)
class InputFile:
    """One file read: as given, where it resolves to, and its identity on disk.

    Parameters
    ----------
    shown : str
        The path as the command was given it (for messages).
    path : str
        Absolute path with its directory resolved and its own name kept (a symbolic link stays itself).
    real : str
        Fully resolved path.
    device, inode : int
        Its identity (``st_dev``, ``st_ino``) when it was read.
    """

    shown: str
    path: str
    real: str
    device: int
    inode: int


_READ = {}


def note_input(path, stat_result=None):
    """Remember that this process has read ``path``.

    Parameters
    ----------
    path : path-like
        The file as opened.
    stat_result : os.stat_result, optional
        Its ``fstat`` (of the descriptor read); otherwise ``os.stat(path)``.
    """
    try:
        st = stat_result if stat_result is not None else os.stat(path)
        text = os.fspath(path)
        absolute = os.path.abspath(text)
        entry = InputFile(
            text,
            os.path.join(os.path.realpath(os.path.dirname(absolute)), os.path.basename(absolute)),
            os.path.realpath(absolute),
            st.st_dev,
            st.st_ino,
        )
    except (OSError, TypeError, ValueError):
        return
    _READ.pop(entry.path, None)
    _READ[entry.path] = entry
    while len(_READ) > MAX_INPUTS:
        _READ.pop(next(iter(_READ)))


def inputs_read():
    """The files read since :func:`clear_inputs`, oldest first.

    Returns
    -------
    tuple of InputFile
        Each file once.
    """
    return tuple(_READ.values())


def clear_inputs():
    """Forget every file read (the CLI calls it when a command starts)."""
    _READ.clear()


def read_input(path, limit, refuse):
    """The bytes of a user's file, hardened: a regular file only, at most ``limit + 1`` bytes read.

    The file is opened without blocking (a FIFO, device or directory is refused before any
    read), noted as an input (:func:`note_input`), and read until ``limit + 1`` bytes: the
    caller refuses a longer file with its own message. Every refusal's message is the
    caller's: ``refuse(kind, detail)`` returns the exception to raise.

    Parameters
    ----------
    path : str or path-like
        The file.
    limit : int [bytes]
        The largest file the caller accepts.
    refuse : callable
        ``refuse(kind, detail)`` → exception; ``kind`` is ``"missing"``, ``"directory"`` (the
        open found a directory), ``"unreadable"`` (``detail`` the OSError) or ``"irregular"``
        (``detail`` the file's ``st_mode``: a directory, FIFO, device or socket).

    Returns
    -------
    bytes
        The file's first ``limit + 1`` bytes at most.
    """
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))  # never blocks on a FIFO
    except FileNotFoundError:
        raise refuse("missing", None) from None
    except IsADirectoryError:
        raise refuse("directory", None) from None
    except OSError as exc:
        raise refuse("unreadable", exc) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise refuse("irregular", st.st_mode)
        note_input(path, st)  # an input: no output directory may overwrite it
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, limit + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        return b"".join(chunks)
    except OSError as exc:
        raise refuse("unreadable", exc) from None
    finally:
        os.close(fd)


def decode_text(data, refuse):
    """UTF-8 text (a byte-order mark dropped) of a file's bytes.

    Parameters
    ----------
    data : bytes
        What :func:`read_input` returned.
    refuse : callable
        ``refuse("encoding", (byte, offset))`` → the exception for the first byte that is not UTF-8.

    Returns
    -------
    str
        The text.
    """
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise refuse("encoding", (data[exc.start], exc.start)) from None
