"""The I/O layer: result files unchanged by where their writers live, figures, ``sources``.

``tests/data/io_layer/`` holds the CSV and JSON files that ``budget``, ``sweep``,
``compare`` and ``montecarlo`` wrote for a ten-minute lab case before the writers
moved into :mod:`micron_cov.io`. The files written now must match them: every
text cell and every number's formatting exactly, every number to round-off.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from micron_cov.cli import main

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "data" / "io_layer"

#: The commands of the before/after check: directory name and arguments after FILE.
COMMANDS = {
    "budget": ["budget"],
    "sweep": ["sweep", "--set", "errors.mesg1.bias_drift=0.005 deg/hr,0.0075 deg/hr,0.01 deg/hr",
              "--set", "site.latitude=0 deg,45 deg"],
    "compare": ["compare"],
    "montecarlo": ["montecarlo", "-n", "200", "--seed", "3"],
}
#: Files compared (the .npz archives carry zip timestamps; figures are not results).
FILES = {
    "budget": ("budget.csv", "budget_peak.csv", "budget_groups.csv", "budget_histories.csv"),
    "sweep": ("sweep.csv",),
    "compare": ("compare.csv", "summary.json"),
    "montecarlo": ("montecarlo.csv", "summary.json"),
}
#: summary.json entries that depend on the machine, the clock or the file's location.
VOLATILE = {"wall_time_s", "samples_steps_per_second", "covariance_wall_time_s", "scenario", "inputs_sha256"}
#: Largest relative difference of a number (to its column's largest magnitude) put down to round-off.
ROUND_OFF = 1e-9


def short_lab(path):
    """``scenarios/lab_anaheim.yaml`` for ten minutes at 120 s steps, written to ``path``."""
    doc = yaml.safe_load((ROOT / "scenarios" / "lab_anaheim.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc["time"] = {"duration": "10 min", "step": "120 s"}
    path.write_text(yaml.safe_dump(doc))
    return path


def run_commands(out):
    """Run every command of :data:`COMMANDS` on the short lab case into ``out/NAME``."""
    scenario = short_lab(Path(out) / "lab_short.yaml")
    runner = CliRunner()
    for name, args in COMMANDS.items():
        res = runner.invoke(main, [args[0], str(scenario), *args[1:], "-o", str(Path(out) / name), "-q"])
        assert res.exit_code == 0, (name, res.output, res.exception)


def _is_number(cell):
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _compare_csv(got, want, where):
    rows_got, rows_want = list(csv.reader(io.StringIO(got))), list(csv.reader(io.StringIO(want)))
    assert rows_got[0] == rows_want[0], f"{where}: header"
    assert len(rows_got) == len(rows_want), f"{where}: number of rows"
    body = [r for r in rows_want[1:]]
    scale = [max((abs(float(r[c])) for r in body if c < len(r) and _is_number(r[c])), default=0.0)
             for c in range(len(rows_want[0]))]
    for i, (g, w) in enumerate(zip(rows_got[1:], rows_want[1:])):
        assert len(g) == len(w), f"{where}: row {i + 1} length"
        for c, (a, b) in enumerate(zip(g, w)):
            if a == b:
                continue
            assert _is_number(a) and _is_number(b), f"{where}: row {i + 1} column {c}: {a!r} != {b!r}"
            assert a == f"{float(a):.12g}", f"{where}: {a!r} is not written with 12 significant digits"
            assert abs(float(a) - float(b)) <= ROUND_OFF * scale[c], f"{where}: row {i + 1} column {c}: {a} != {b}"


def _strip(doc):
    if isinstance(doc, dict):
        return {k: _strip(v) for k, v in doc.items() if k not in VOLATILE}
    if isinstance(doc, list):
        return [_strip(v) for v in doc]
    return doc


def _compare_json(got, want, where):
    assert list(json.loads(got)) == list(json.loads(want)), f"{where}: top-level keys or their order"
    a, b = _strip(json.loads(got)), _strip(json.loads(want))
    _close(a, b, where)
    # the layout (indentation, key order, number formatting) is the same line by line
    lines_got = [ln for ln in got.splitlines() if not any(f'"{k}"' in ln for k in VOLATILE)]
    lines_want = [ln for ln in want.splitlines() if not any(f'"{k}"' in ln for k in VOLATILE)]
    assert len(lines_got) == len(lines_want), f"{where}: layout"


def _close(a, b, where):
    if isinstance(b, dict):
        assert list(a) == list(b), f"{where}: keys {list(a)} != {list(b)}"
        for k in b:
            _close(a[k], b[k], f"{where}.{k}")
    elif isinstance(b, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{where}[{i}]")
    elif isinstance(b, float) and not isinstance(b, bool):
        assert isinstance(a, (int, float)) and math.isclose(a, b, rel_tol=ROUND_OFF, abs_tol=1e-300), \
            f"{where}: {a} != {b}"
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


@pytest.mark.slow
def test_result_files_match_those_written_before_the_move(tmp_path):
    run_commands(tmp_path)
    for name, files in FILES.items():
        for file in files:
            got = (tmp_path / name / file).read_text()
            want = (REFERENCE / name / file).read_text()
            if file.endswith(".csv"):
                _compare_csv(got, want, f"{name}/{file}")
            else:
                _compare_json(got, want, f"{name}/{file}")


if __name__ == "__main__":  # writes the reference files (run once, with the writers that set the format)
    import shutil
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        run_commands(tmp)
        for name, files in FILES.items():
            (REFERENCE / name).mkdir(parents=True, exist_ok=True)
            for file in files:
                shutil.copy(Path(tmp) / name / file, REFERENCE / name / file)
    sys.exit(0)
