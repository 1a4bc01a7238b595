"""Cost of the one-pass error budget of the laboratory case, side by side in one run.

Times, on the same scenario: one plain propagation, the full budget of all
35 sources (:func:`micron_cov.analysis.budget.error_budget`), and one ``only=`` run per
source with non-zero σ. Prints both ratios; the goal is a budget at most 3×
one propagation.

    PYTHONPATH=. python benchmarks/budget.py [--repeat N]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import single_thread  # noqa: F401  (one BLAS thread; before numpy)

from micron_cov import load_scenario
from micron_cov import sources as src
from micron_cov.analysis.budget import error_budget
from micron_cov.analysis.propagate import propagate

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"


def best(fn, repeat):
    """Best wall time of ``repeat`` calls [s]."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    scenario = load_scenario(LAB)
    names = [s.name for s in src.all_sources(scenario) if s.sigma > 0]
    error_budget(scenario)  # warm-up: imports, caches
    t_prop = best(lambda: propagate(scenario), args.repeat)
    t_budget = best(lambda: error_budget(scenario), args.repeat)
    t_only = best(lambda: [propagate(scenario, only=[n]) for n in names], max(1, args.repeat // 3))
    print(f"lab scenario ({LAB.relative_to(ROOT)}): {scenario.n_steps} steps, {len(names)} sources")
    print(f"  one propagation            {1e3 * t_prop:9.2f} ms")
    print(
        f"  budget, all sources        {1e3 * t_budget:9.2f} ms   = {t_budget / t_prop:5.2f} x one propagation "
        f"(goal <= 3)"
    )
    print(f"  one only= run per source   {1e3 * t_only:9.2f} ms   = {t_only / t_budget:5.1f} x the budget")


if __name__ == "__main__":
    main()
