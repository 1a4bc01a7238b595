"""Where numba keeps the compiled loops of a module, found without importing numba.

The compiled paths (the MCSP's kernels, the aided run's frame) are jitted with ``cache=True``.
numba writes a function's cache, an index ``<module>.<function>-<line>.py<XY>.nbi`` and one
``.nbc`` per signature, to the first of these folders that it can make and write to (numba's
user guide, "Cache notes" under ``@jit(cache=True)``, and ``NUMBA_CACHE_DIR``), and reads it
from there only:

1. ``NUMBA_CACHE_DIR``, when set;
2. the ``__pycache__`` folder beside the module;
3. a user-wide cache folder (``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba`` on Linux,
   ``~/Library/Caches/numba`` on macOS, ``%LOCALAPPDATA%\\numba\\Cache`` on Windows), in a
   sub-folder named after the module's folder: the place of an install into a folder the user
   cannot write, such as a shared environment.

Where none of them can be written (a read-only install and no writable home), numba refuses
``cache=True`` outright; :func:`cached_jit` then compiles for the process alone, and the
commands say that every run will compile. A command says "compiling …, once" before a run whose
loops have no index in numba's folder; that is a good guess, not a promise (a cache made by
another numba or for another CPU is recompiled all the same).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["cache_folder", "cached_jit", "has_index"]


def cache_folder(module_file):
    """The folder where numba keeps (and looks for) the cache of a module's jitted functions.

    Parameters
    ----------
    module_file : str or Path
        The module's source file.

    Returns
    -------
    Path or None
        The first of ``NUMBA_CACHE_DIR`` (when set), the module's ``__pycache__`` and the
        user-wide cache folder that can be made and written to; None when none can, where numba
        cannot cache at all.
    """
    candidates = [Path(module_file).resolve().parent / "__pycache__", _user_wide()]
    if os.environ.get("NUMBA_CACHE_DIR"):
        candidates.insert(0, Path(os.environ["NUMBA_CACHE_DIR"]))
    return next((folder for folder in candidates if _writable(folder)), None)


def has_index(module_file, pattern, newer_than=None):
    """Whether numba's cache holds an index file for a module's jitted function.

    Parameters
    ----------
    module_file : str or Path
        The module's source file.
    pattern : str
        Glob of the index file's name, e.g. ``"kernels.*.nbi"``.
    newer_than : float, optional
        Modification time [s since the epoch] an index must reach (the module's, so that an
        index of an older source does not count).

    Returns
    -------
    bool
    """
    folder = cache_folder(module_file)
    if folder is None or not folder.is_dir():
        return False
    # the user-wide folder holds every package's caches: look in this module's sub-folders only
    places = folder.glob(f"{Path(module_file).resolve().parent.name}_*") if folder == _user_wide() else [folder]
    return any(
        newer_than is None or index.stat().st_mtime >= newer_than for place in places for index in place.rglob(pattern)
    )


def cached_jit(func, **options):
    """numba's ``njit(cache=True, **options)`` of ``func``; without the cache where numba has no folder for it.

    Parameters
    ----------
    func : callable
        The function to compile (numba is imported here).
    **options
        Further ``numba.njit`` options.

    Returns
    -------
    numba dispatcher
        Cached on disk where numba can write (:func:`cache_folder`), else compiled anew in each
        process.
    """
    import numba

    try:
        return numba.njit(cache=True, **options)(func)
    except RuntimeError as exc:  # numba: "cannot cache function ...: no locator available for file ..."
        if "cannot cache" not in str(exc):
            raise
        return numba.njit(cache=False, **options)(func)


def _writable(folder):
    # numba's test is to make the folder and write a file in it; without writing: the nearest
    # existing folder on the way is a folder this process may write to
    probe = folder
    while not probe.exists() and probe.parent != probe:
        probe = probe.parent
    return probe.is_dir() and os.access(probe, os.W_OK | os.X_OK)


def _user_wide():
    # numba's user-wide cache folder (appdirs' user_cache_dir for the app "numba")
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "numba"
    if sys.platform.startswith("win"):
        return Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local")) / "numba" / "Cache"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "numba"
