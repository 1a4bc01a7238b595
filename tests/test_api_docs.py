"""The documented Python API examples run and print what the documentation says."""

from __future__ import annotations

import contextlib
import doctest
import io
import re
from pathlib import Path

import micron_cov

ROOT = Path(__file__).resolve().parents[1]


def _blocks(kind):
    return re.findall(rf"```{kind}\n(.*?)```", (ROOT / "docs" / "api.md").read_text(), re.S)


def test_api_md_example_prints_its_documented_output(monkeypatch):
    monkeypatch.chdir(ROOT)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(_blocks("python")[0], "docs/api.md", "exec"), {"__name__": "api_example"})
    got = [line.rstrip() for line in out.getvalue().splitlines()]
    want = [line.rstrip() for line in _blocks("text")[0].splitlines()]
    assert len(got) == len(want), out.getvalue()
    for g, w in zip(got, want):
        if w.startswith("min scaled eigenvalue"):  # round-off: only its size is documented
            lam, asym = map(float, re.findall(r"(-?\d\.\de[-+]\d+)", g))
            assert abs(lam) < 1e-12 and 0 <= asym < 1e-12, g
        else:
            assert g == w


def test_package_docstring_example(monkeypatch):
    monkeypatch.chdir(ROOT)
    finder = doctest.DocTestFinder(recurse=False)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    tests = finder.find(micron_cov, "micron_cov", globs={})
    assert sum(len(t.examples) for t in tests) >= 5
    for test in tests:
        runner.run(test)
    assert runner.failures == 0
