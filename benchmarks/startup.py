"""Benchmark: what a ``micron-cov`` command costs before it computes anything.

Run from the repository root::

    python benchmarks/startup.py [--repeats N] [--against DIR]

Measures side by side, in one run and interleaved (one of each per round, so
that a loaded machine slows all of them alike), the wall time of

(a) the bare imports every command needs,
    ``python -c "import numpy, scipy.linalg, yaml, click"``;
(b) ``micron-cov --help``;
(c) ``micron-cov check scenarios/lab_anaheim.yaml`` (its work is milliseconds);
(d) ``micron-cov propagate scenarios/lab_anaheim.yaml -o TMP -q`` minus the
    compute time the run reports (``summary.json`` → ``run.wall_time_s``),

(e) the same as (d) with the unit memo turned off (``MICRON_COV_CACHE_DIR=""``,
    so pint is imported and parses every unit; for comparison, no goal),

and prints the median of each, its ratio to (a) and whether the ratio meets
the goal: at most 1.3 × the bare imports. (b)-(d) use the unit memo as a user's
second and later runs do (the warm-up run writes it, in a temporary directory). The ratios, not the seconds, are the
result: seconds depend on the machine and on how busy it is.

``--against DIR`` runs (b)-(d) a second time in every round, alternately, with
the package of another checkout first on ``PYTHONPATH`` (an earlier revision,
say ``git worktree add /tmp/before REV``), and prints each command's median
against that revision's: the goal "no slower than before" measured side by
side. Medians of 7 move by about 10 % between runs at load 1 on 2 cores, so a
ratio up to 1.1 reads as "no slower".
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"
GOAL = 1.3
SAME = 1.1  # now / before up to this reads as "no slower" (medians' spread between runs)
BEFORE = "before: "  # the label of the cases timed with the earlier checkout


def micron_cov_command():
    """The ``micron-cov`` executable beside this Python, else ``python -m micron_cov``."""
    beside = Path(sys.executable).with_name("micron-cov")
    if beside.exists():
        return [str(beside)]
    found = shutil.which("micron-cov")
    return [found] if found else [sys.executable, "-m", "micron_cov"]


def timed(cmd, env):
    """Wall time [s] of one command; fails loudly if the command fails."""
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    return time.perf_counter() - t0


def propagate_overhead(cli, out, env):
    """Wall time [s] of ``propagate`` minus the compute time it reports in summary.json."""
    wall = timed(cli + ["propagate", str(LAB), "-o", str(out), "-q"], env)
    compute = json.loads((out / "summary.json").read_text())["run"]["wall_time_s"]
    return wall - compute


def measure(repeats, against=None):
    """Per case, the list of wall times [s] over ``repeats`` interleaved rounds.

    With ``against`` (a checkout's root), the cases (b)-(d) are also timed with that
    checkout's package first on ``PYTHONPATH``, as "before: (b) ..." etc.
    """
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    # As after ``pip install``: modules load from bytecode (the warm-up run writes it).
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    cli = micron_cov_command()
    memo_dir = tempfile.mkdtemp(prefix="micron-cov-startup-")
    env["MICRON_COV_CACHE_DIR"] = memo_dir
    no_memo = dict(env, MICRON_COV_CACHE_DIR="")
    cases = {
        "(a) bare imports": lambda i, tmp: timed(
            [sys.executable, "-c", "import numpy, scipy.linalg, yaml, click"], env
        ),
        **command_cases("", cli, env),
        "(e) same, no unit memo": lambda i, tmp: propagate_overhead(cli, Path(tmp) / f"cold{i}", no_memo),
    }
    if against is not None:
        before_env = dict(env, PYTHONPATH=str(against), MICRON_COV_CACHE_DIR=tempfile.mkdtemp(dir=memo_dir))
        cases.update(command_cases(BEFORE, cli, before_env))
    times = {name: [] for name in cases}
    with tempfile.TemporaryDirectory() as tmp:
        for case in cases.values():  # warm the file cache and write bytecode once; not counted
            case(-1, tmp)
        for i in range(repeats):
            for name, case in cases.items():
                times[name].append(case(i, tmp))
    shutil.rmtree(memo_dir, ignore_errors=True)
    return times


def command_cases(label, cli, env):
    """The cases (b)-(d) under ``env``, their names prefixed with ``label``."""
    tag = label.strip(": ")
    return {
        f"{label}(b) micron-cov --help": lambda i, tmp: timed(cli + ["--help"], env),
        f"{label}(c) micron-cov check": lambda i, tmp: timed(cli + ["check", str(LAB)], env),
        f"{label}(d) propagate - compute": lambda i, tmp: propagate_overhead(cli, Path(tmp) / f"{tag}run{i}", env),
    }


def report(times):
    """Print the table; return True when every command meets the goal."""
    bare = statistics.median(times["(a) bare imports"])
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"start-up, median of {len(times['(a) bare imports'])} interleaved runs; load average {load:.2f}")
    print(f"{'case':<27}{'median [s]':>11}{'min [s]':>9}{'max [s]':>9}{'ratio':>8}  goal <= {GOAL}")
    all_met = True
    for name, values in times.items():
        if name.startswith(BEFORE):
            continue
        median = statistics.median(values)
        ratio = median / bare
        verdict = "" if name[:3] in ("(a)", "(e)") else ("met" if ratio <= GOAL else "NOT met")
        all_met &= verdict != "NOT met"
        print(f"{name:<27}{median:>11.3f}{min(values):>9.3f}{max(values):>9.3f}{ratio:>8.2f}  {verdict}")
    before = {name[len(BEFORE) :]: values for name, values in times.items() if name.startswith(BEFORE)}
    if before:
        print(f"against the earlier checkout, alternately: now / before, goal <= {SAME} (no slower)")
        print(f"{'case':<27}{'before [s]':>11}{'now [s]':>9}{'ratio':>8}")
        for name, values in before.items():
            b, n = statistics.median(values), statistics.median(times[name])
            verdict = "met" if n / b <= SAME else "NOT met"
            all_met &= verdict == "met"
            print(f"{name:<27}{b:>11.3f}{n:>9.3f}{n / b:>8.2f}  {verdict}")
    return all_met


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="interleaved rounds (default 7)")
    parser.add_argument(
        "--against",
        type=Path,
        metavar="DIR",
        help="root of an earlier checkout: time (b)-(d) with its package too, alternately",
    )
    args = parser.parse_args()
    if args.against is not None and not (args.against / "micron_cov" / "__init__.py").is_file():
        parser.error(f"--against {args.against}: expected a checkout's root, with micron_cov/__init__.py")
    ok = report(measure(args.repeats, args.against and args.against.resolve()))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
