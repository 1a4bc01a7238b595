"""Property: every scenario document either runs to a valid result or fails cleanly.

Hypothesis mutates a valid laboratory document — drops keys, misspells keys,
puts wrong units, negative, NaN, infinite or huge values, wrong types and
wrong list lengths in, adds events outside the run — or writes random junk
YAML, and runs ``micron-cov propagate`` in-process on it. Whatever it
generates must give either exit code 0 with finite, PSD results, or exit code
2 with one line on stderr that names a key (or says what is wrong with the
file as a whole); never a traceback, never a file left behind.
"""

from __future__ import annotations

import copy
import json
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from micron_cov.cli import main
from micron_cov.scenario.loader import load_scenario

ROOT = Path(__file__).resolve().parents[1]
BASE = load_scenario(ROOT / "scenarios" / "lab_anaheim_heading_change.yaml").document  # instruments merged in
BIG_INT = "9" * 5000
WHOLE_FILE = ("invalid YAML", "expected a mapping at the top level", "refused", "expected UTF-8")
#: Errors reported at another top-level key than the one mutated: the check involves both.
CROSS = {("time", "events"), ("model", "errors")}
KEY_PATH = re.compile(r"^[A-Za-z_<][\w<> ]*(\[\d+\])*(\.[\w<> ]+(\[\d+\])*)*: ")


def short_base(duration_min, step_s, latitude_deg):
    doc = copy.deepcopy(BASE)
    doc["time"] = {"duration": f"{duration_min} min", "step": f"{step_s} s"}
    doc["site"] = {"latitude": f"{latitude_deg} deg"}
    doc["events"] = [{"at": f"{duration_min // 2} min", "attitude": doc["events"][0]["attitude"]}]
    return doc


def paths(node, prefix=()):
    """Every key path in a document (sections and leaves)."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for key, value in node.items():
            out += paths(value, prefix + (key,))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            out += paths(value, prefix + (i,))
    return out


def get_parent(doc, path):
    node = doc
    for key in path[:-1]:
        node = node[key]
    return node


BAD_VALUES = st.one_of(
    st.sampled_from(
        [
            "5 parsec",
            "10 kg",
            "3 deg",
            "1 hr",
            "50 ug",
            "0.01 deg/hr",
            "100 ppm",
            "-1 hr",
            "-20 arcsec",
            "nan deg",
            "inf s",
            "1e999 s",
            "1e400 ft",
            "12",
            "",
            "  ",
            "0 s",
            "1 dgr",
            "10 ugg",
            "3 arcmn",
            BIG_INT,
        ]
    ),
    st.sampled_from(
        [
            float("nan"),
            float("inf"),
            -float("inf"),
            1e308,
            -1e308,
            1e-320,
            0,
            -1,
            10**30,
            True,
            None,
            [],
            {},
            [1, 2],
            [1, 2, 3, 4],
            [[1, 0], [0, 1]],
            {"a": 1},
            ["1 hr"] * 3,
            [0, 0, 0],
        ]
    ),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**20), max_value=10**20),
    st.text(max_size=12),
)


def misspell(key, data):
    if not isinstance(key, str) or not key:
        return f"{key}x"
    i = data.draw(st.integers(0, len(key) - 1))
    how = data.draw(st.sampled_from(["drop", "double", "swap", "case"]))
    if how == "drop":
        return key[:i] + key[i + 1 :] or "x"
    if how == "double":
        return key[:i] + key[i] + key[i:]
    if how == "swap" and i + 1 < len(key):
        return key[:i] + key[i + 1] + key[i] + key[i + 2 :]
    return key.upper()


@st.composite
def documents(draw):
    """(text of a scenario file, top-level key the mutation touched or None)."""
    data = draw(st.data())
    doc = short_base(
        draw(st.integers(60, 120)),
        draw(st.sampled_from([60, 120, 300, 600])),
        draw(st.floats(-89.9, 89.9).map(lambda x: round(x, 3))),
    )
    kind = draw(
        st.sampled_from(["valid", "drop", "misspell", "replace", "replace", "length", "event", "output_step", "junk"])
    )
    touched = None
    if kind == "junk":
        return draw(
            st.one_of(
                st.text(max_size=200),
                st.sampled_from(
                    [
                        "{",
                        "[",
                        "a: [1, 2",
                        "- - -",
                        ": :",
                        "a: &x *x",
                        "? [a]\n: b",
                        "\t\tx",
                        "%YAML 9.9\n---\na: 1",
                        "a: 1\na: 2",
                        "!!binary AAAA",
                        "--- |\n  text",
                    ]
                ),
            )
        ), None
    candidates = paths(doc)
    path = candidates[draw(st.integers(0, len(candidates) - 1))]
    parent, last = get_parent(doc, path), path[-1]
    touched = path[0]
    if kind == "drop":
        if isinstance(parent, dict):
            del parent[last]
        else:
            parent.pop(last)
    elif kind == "misspell" and isinstance(parent, dict):
        wrong = misspell(last, data)
        parent[wrong] = parent.pop(last)
        touched = wrong if len(path) == 1 else touched
    elif kind == "replace":
        value = draw(BAD_VALUES)
        if path == ("model",) and value in ("exact", "micron45"):
            value = "exakt"
        parent[last] = value
    elif kind == "length" and isinstance(parent[last], list):
        items = parent[last]
        parent[last] = items[:-1] if draw(st.booleans()) and items else items + items[:1]
    elif kind == "event":
        at = draw(st.sampled_from(["-1 min", "0 s", "500 min", "1 day", doc["events"][0]["at"], "30 s"]))
        doc["events"].append(
            {
                "at": at,
                "attitude": {
                    "euler": {"roll": "0 deg", "pitch": "0 deg", "heading": draw(st.sampled_from(["10 deg", "x"]))}
                },
            }
        )
        touched = "events"
    elif kind == "output_step":
        doc["time"]["output_step"] = draw(st.sampled_from(["60 s", "10 min", "90 s", "1 hr", "5 hr", "-1 min", 600]))
        touched = "time"
    text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)
    return text.replace(f"'{BIG_INT}'", BIG_INT), touched


def check_outcome(text, touched):
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        path = tmp / "scenario.yaml"
        path.write_text(text, encoding="utf-8")
        result = CliRunner().invoke(main, ["propagate", str(path), "-o", str(tmp / "out"), "-q"])
        assert not isinstance(result.exception, Exception) or isinstance(result.exception, SystemExit), (
            f"uncaught {result.exception!r}"
        )
        assert "Traceback" not in result.output
        left = sorted(p.name for p in tmp.iterdir())
        if result.exit_code == 0:
            assert left == ["out", "scenario.yaml"]
            summary = json.loads((tmp / "out" / "summary.json").read_text())
            assert summary["checks"]["psd"] and summary["checks"]["min_scaled_eigenvalue"] > -1e-9
            table = np.loadtxt(tmp / "out" / "rms.csv", delimiter=",", skiprows=1, ndmin=2)
            assert np.all(np.isfinite(table)) and np.all(table >= 0)
            return "ok"
        assert result.exit_code == 2, result.output
        assert left == ["scenario.yaml"], left
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("micron-cov: error: "), result.stderr
        message = lines[0][len("micron-cov: error: ") :]
        assert KEY_PATH.match(message) or message.startswith(WHOLE_FILE), message
        if isinstance(touched, str) and KEY_PATH.match(message):
            top = re.split(r"[.\[:]", message, maxsplit=1)[0]
            assert top == touched or (touched, top) in CROSS, message
        return "refused"


@pytest.mark.slow
@settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(documents())
def test_every_document_runs_or_fails_cleanly(case):
    event(check_outcome(*case))


def test_the_generator_reaches_both_outcomes():
    """The property is not vacuous: the unmutated base runs, and typical mutations are refused."""
    text = yaml.safe_dump(short_base(90, 60, 33.8), sort_keys=False)
    assert check_outcome(text, None) == "ok"
    assert check_outcome(text.replace("step:", "stpe:"), "time") == "refused"
    assert check_outcome(text.replace("min\n", "parsec\n", 1), "time") == "refused"
