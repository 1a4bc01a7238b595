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
from dataclasses import dataclass

__all__ = ["InputFile", "note_input", "inputs_read", "clear_inputs", "MAX_INPUTS"]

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
        entry = InputFile(text, os.path.join(os.path.realpath(os.path.dirname(absolute)), os.path.basename(absolute)),
                          os.path.realpath(absolute), st.st_dev, st.st_ino)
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
