"""The documented Python API examples run and print what the documentation says."""

from __future__ import annotations

import contextlib
import doctest
import io
import re
from pathlib import Path

import pytest

import micron_cov

ROOT = Path(__file__).resolve().parents[1]


def _examples():
    """``(code, printed or None)`` of every python block of docs/api.md: its output is the text block right after it."""
    fences = re.findall(r"```(\w*)\n(.*?)```", (ROOT / "docs" / "api.md").read_text(), re.S)
    return [
        (code, fences[i + 1][1] if i + 1 < len(fences) and fences[i + 1][0] == "text" else None)
        for i, (kind, code) in enumerate(fences)
        if kind == "python"
    ]


EXAMPLES = _examples()


def test_api_md_has_an_example_for_every_command():
    code = "\n".join(c for c, _ in EXAMPLES)
    for function in (
        "propagate",
        "error_budget",
        "run_sweep",
        "compare_models",
        "monte_carlo",
        "simulate",
        "simulate_ensemble",
        "align",
        "filter_design",
        "run_metrics",
        "predict_metrics",
        "identify",
    ):
        assert f"micron_cov.{function}(" in code, function
    assert len(EXAMPLES) >= 12 and all(printed is not None for _, printed in EXAMPLES)


@pytest.mark.parametrize("k", range(len(EXAMPLES)))
def test_api_md_example_prints_its_documented_output(monkeypatch, k):
    code, printed = EXAMPLES[k]
    monkeypatch.chdir(ROOT)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, f"docs/api.md, python block {k + 1}", "exec"), {"__name__": "api_example"})
    if printed is None:
        return
    got = [line.rstrip() for line in out.getvalue().splitlines()]
    want = [line.rstrip() for line in printed.splitlines()]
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
