"""Where numba keeps a module's compiled loops: micron_cov.compile_cache against numba itself.

Each case lets numba compile a one-line function with ``cache=True`` in a fresh process, in a
folder set up so that numba must choose one of its cache places, and asks ``has_index`` whether
the index is there: before the run (no), after it (yes), and from where numba would not look.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from micron_cov import compile_cache
from micron_cov.compile_cache import cache_folder, has_index

SOURCE = textwrap.dedent(
    """
    import numba

    @numba.njit(cache=True)
    def twice(x):
        return 2.0 * x
    """
)


def _module(folder):
    folder.mkdir(parents=True)
    path = folder / "tiny.py"
    path.write_text(SOURCE)
    return path


def _compile(path, env):
    # a fresh process that calls the function once, so numba writes its cache where it chooses
    code = f"import sys; sys.path.insert(0, {str(path.parent)!r}); import tiny; assert tiny.twice(2.0) == 4.0"
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=300)


#: each case so marked starts a process that imports numba and compiles
compiles = pytest.mark.slow


@pytest.fixture
def env(tmp_path, monkeypatch):
    """A process environment whose user-wide cache is under tmp_path and no NUMBA_CACHE_DIR."""
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    return dict(os.environ)


@compiles
def test_the_index_is_found_beside_the_module_where_numba_writes_it(tmp_path, env):
    path = _module(tmp_path / "pkg")
    assert not has_index(path, "tiny.twice-*.nbi")
    _compile(path, env)
    assert list((path.parent / "__pycache__").glob("tiny.twice-*.nbi"))
    assert cache_folder(path) == path.parent / "__pycache__"
    assert has_index(path, "tiny.twice-*.nbi")
    assert not has_index(path, "tiny.other-*.nbi")


@compiles
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the user-wide folder's XDG path is Linux's")
def test_the_index_is_found_in_the_user_wide_folder_where_the_module_folder_is_closed(tmp_path, env):
    # a __pycache__ that cannot be a folder stands for an install the user may not write to
    path = _module(tmp_path / "site" / "pkg")
    (path.parent / "__pycache__").write_text("not a folder")
    _compile(path, env)
    written = list((tmp_path / "xdg" / "numba").rglob("tiny.twice-*.nbi"))
    assert written, "numba did not fall back to the user-wide folder"
    assert written[0].relative_to(tmp_path / "xdg" / "numba").parts[0].startswith("pkg_")
    assert cache_folder(path) == tmp_path / "xdg" / "numba"
    assert has_index(path, "tiny.twice-*.nbi")
    # another package's module of the same name, in a folder of another name, is not this one
    other = _module(tmp_path / "elsewhere" / "lib")
    assert not has_index(other, "tiny.twice-*.nbi")


@compiles
def test_numba_cache_dir_is_the_only_place_when_set(tmp_path, env, monkeypatch):
    path = _module(tmp_path / "pkg")
    _compile(path, env)  # an index beside the module ...
    assert has_index(path, "tiny.twice-*.nbi")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba-cache"))
    assert cache_folder(path) == tmp_path / "numba-cache"
    assert not has_index(path, "tiny.twice-*.nbi")  # ... which numba no longer reads
    _compile(path, dict(os.environ))
    assert list((tmp_path / "numba-cache").rglob("tiny.twice-*.nbi"))
    assert has_index(path, "tiny.twice-*.nbi")


@compiles
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the user-wide folder's XDG path is Linux's")
def test_where_numba_has_no_folder_the_loops_are_compiled_for_the_process(tmp_path, env):
    # a read-only install and no writable home: numba refuses cache=True; cached_jit compiles all the same
    path = _module(tmp_path / "site" / "pkg")
    (path.parent / "__pycache__").write_text("not a folder")
    (tmp_path / "xdg").write_text("not a folder either")
    assert cache_folder(path) is None
    assert not has_index(path, "tiny.twice-*.nbi")
    refused = subprocess.run(
        [sys.executable, "-c", f"import sys; sys.path.insert(0, {str(path.parent)!r}); import tiny"],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert refused.returncode != 0 and "cannot cache function" in refused.stderr
    (path.parent / "tiny_ours.py").write_text(
        "from micron_cov.compile_cache import cached_jit\n\n\ndef twice(x):\n    return 2.0 * x\n\n\ntwice = cached_jit(twice)\n"
    )
    code = f"import sys; sys.path.insert(0, {str(path.parent)!r}); import tiny_ours; print(tiny_ours.twice(2.0))"
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.strip() == "4.0", done.stderr
    assert not list((tmp_path / "site").rglob("*.nbi"))  # nothing cached, nowhere


@compiles
def test_an_index_older_than_the_source_does_not_count(tmp_path, env):
    path = _module(tmp_path / "pkg")
    _compile(path, env)
    (index,) = (path.parent / "__pycache__").glob("tiny.twice-*.nbi")
    os.utime(index, (1.0e9, 1.0e9))
    assert has_index(path, "tiny.twice-*.nbi")
    assert not has_index(path, "tiny.twice-*.nbi", newer_than=path.stat().st_mtime)


@pytest.mark.parametrize(
    ("platform", "variable", "tail"),
    [
        ("linux", "XDG_CACHE_HOME", ("numba",)),
        ("darwin", None, ("Library", "Caches", "numba")),
        ("win32", "LOCALAPPDATA", ("numba", "Cache")),
    ],
)
def test_the_user_wide_folder_of_each_platform(tmp_path, monkeypatch, platform, variable, tail):
    monkeypatch.setattr(compile_cache.sys, "platform", platform)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    if variable:
        monkeypatch.setenv(variable, str(tmp_path / "base"))
    base = tmp_path / "base" if variable else tmp_path / "home"
    assert compile_cache._user_wide() == base.joinpath(*tail)
