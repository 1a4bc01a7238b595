"""Where numba keeps the compiled loops of a module, found without importing numba.

The compiled paths (the MCSP's kernels, the aided run's frame) are jitted with ``cache=True``.
numba writes a function's cache, an index ``<module>.<function>-<line>.py<XY>.nbi`` and one
``.nbc`` per signature, to the first of these places that it can use (numba's user guide,
"Cache notes" under ``@jit(cache=True)``, and ``NUMBA_CACHE_DIR``):

1. ``NUMBA_CACHE_DIR``, when set;
2. the ``__pycache__`` folder beside the module, when the user may write there;
3. a user-wide cache folder (``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba`` on Linux,
   ``~/Library/Caches/numba`` on macOS, ``%LOCALAPPDATA%\\numba\\Cache`` on Windows), in a
   sub-folder named after the module's folder — the place of an install into a folder the
   user cannot write, such as a shared environment.

A command says "compiling …, once" before a run whose loops have no index in any of them; the
answer is a good guess, not a promise (a cache made by another numba or for another CPU is
recompiled all the same).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["cache_folders", "has_index"]


def cache_folders(module_file):
    """The folders where numba may keep the cache of a module's jitted functions.

    Parameters
    ----------
    module_file : str or Path
        The module's source file.

    Returns
    -------
    list of Path
        ``NUMBA_CACHE_DIR`` alone when it is set; else the module's ``__pycache__`` and the
        user-wide cache folder (whose sub-folders for this module are named after its folder).
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return [Path(os.environ["NUMBA_CACHE_DIR"])]
    return [Path(module_file).parent / "__pycache__", _user_wide()]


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
    module_dir = Path(module_file).resolve().parent
    for folder in cache_folders(module_file):
        if not folder.is_dir():
            continue
        # the user-wide folder holds every package's caches: look in this module's folders only
        places = [folder] if folder != _user_wide() else folder.glob(f"{module_dir.name}_*")
        for place in places:
            for index in place.rglob(pattern):
                if newer_than is None or index.stat().st_mtime >= newer_than:
                    return True
    return False


def _user_wide():
    # numba's user-wide cache folder (appdirs' user_cache_dir for the app "numba")
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "numba"
    if sys.platform.startswith("win"):
        return Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local")) / "numba" / "Cache"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "numba"
