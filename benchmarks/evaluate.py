"""evaluate speed: 1000 four-hour runs at 60 s (241 rows, nine states), goal under 5 s.

Run from the repository root::

    PYTHONPATH=. python benchmarks/evaluate.py [--runs N]

Writes N run files (sampled from the 4-h laboratory case, not timed), then times, in one
process and side by side: reading them (``read_runs``), the metrics (``run_metrics``), the
summary, the whole command (``micron-cov evaluate DIR/*.csv -o OUT`` in a subprocess,
start-up included), and for scale the floor of reading the same files with ``numpy.loadtxt``
alone. The ratio of the command's time to the goal is below 1 when the goal is met.
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import single_thread  # noqa: F401  (one BLAS thread; before numpy)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from micron_cov import load_scenario  # noqa: E402
from micron_cov.analysis.evaluation import (  # noqa: E402
    DEFAULT_TARGETS,  # noqa: E402
    run_metrics,
    sample_histories,
)
from micron_cov.output.evaluation_files import summary_document  # noqa: E402
from micron_cov.scenario.run_file import RunRecord, read_runs, write_run  # noqa: E402
from micron_cov.states import NAV_STATES  # noqa: E402

GOAL_S = 5.0
GOAL_RUNS = 1000


def timed(label, fn, *args):
    start = time.perf_counter()
    out = fn(*args)
    wall = time.perf_counter() - start
    print(f"  {label:<52} {wall:7.3f} s")
    return out, wall


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=GOAL_RUNS)
    args = parser.parse_args(argv)
    scenario = dataclasses.replace(load_scenario(ROOT / "scenarios" / "lab_anaheim.yaml"), duration=4 * 3600.0)
    names = tuple(s.name for s in NAV_STATES)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "runs"
        folder.mkdir()
        times, h = sample_histories(scenario, args.runs, 1)
        paths = [
            str(
                write_run(
                    folder / f"run_{i:04d}.csv",
                    RunRecord(f"run_{i:04d}", times, names, h[i], {"type": "lab_stationary"}),
                    {"t": "hr", "dv": "ft/s"},
                )
            )
            for i in range(args.runs)
        ]
        size = sum(Path(p).stat().st_size for p in paths)
        print(f"evaluate: {args.runs} runs of {times.size} rows x {len(names)} states, {size / 1e6:.1f} MB")
        _, floor = timed(
            "numpy.loadtxt of every file (floor)", lambda: [np.loadtxt(p, delimiter=",", skiprows=2) for p in paths]
        )
        records, read = timed("read_runs", read_runs, paths)
        metrics, compute = timed("run_metrics", run_metrics, records)
        timed("summary (figures, targets, histograms)", summary_document, metrics, DEFAULT_TARGETS)
        command = [sys.executable, "-m", "micron_cov", "evaluate", *paths, "-o", str(Path(tmp) / "out"), "-q"]
        _, cli = timed(
            "micron-cov evaluate (subprocess, start-up included)", lambda: subprocess.run(command, check=True)
        )
        print(
            f"  read_runs / loadtxt floor: {read / floor:.2f}; command / goal {GOAL_S:g} s: {cli / GOAL_S:.2f}"
            f" ({'meets' if cli <= GOAL_S else 'misses'} the goal)"
        )


if __name__ == "__main__":
    main()
