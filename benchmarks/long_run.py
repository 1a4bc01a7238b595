"""Time the 30-day laboratory run at 1 s steps, side by side with the same run at 60 s steps.

Run from the repository's top directory::

    PYTHONPATH=. python benchmarks/long_run.py

Prints wall times, their ratio, both goals and whether they are met —
30 days at 1 s in under 2 s, and the 1 s run at most 3x the 60 s run (between
two hourly outputs only Φ^L and Q_L are formed, by repeated squaring and the
doubling recursion, so 60x the steps cost about the same) — the rows and the
memory that ``time.output_step`` saves, and the largest relative difference of
the navigation RMS between the two step sizes.
"""

from __future__ import annotations

import time

import numpy as np
import single_thread  # noqa: F401  (one BLAS thread; before numpy)

from micron_cov import load_scenario, propagate, scenario_from_dict

GOAL_SECONDS = 2.0
GOAL_RATIO = 3.0


def timed(scenario, repeat=3):
    best, result = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        result = propagate(scenario)
        best = min(best, time.perf_counter() - start)
    return best, result


def main():
    document = load_scenario("scenarios/lab_anaheim.yaml").document
    runs = {}
    for label, step in (("1 s", "1 s"), ("60 s", "60 s")):
        scenario = scenario_from_dict(
            dict(document, time={"duration": "30 day", "step": step, "output_step": "1 hr"}), base_dir="scenarios"
        )
        runs[label] = timed(scenario)
    (t1, r1), (t60, r60) = runs["1 s"], runs["60 s"]
    n = len(r1.states)
    full_rows = r1.diagnostics["n_steps"] + 1
    print(f"30-day lab run, {n} states, hourly output ({r1.times.size} rows)")
    print(f"  step 1 s : {r1.diagnostics['n_steps']:>9} steps  {t1:7.3f} s")
    print(f"  step 60 s: {r60.diagnostics['n_steps']:>9} steps  {t60:7.3f} s")
    ratio = t1 / t60
    print(
        f"  ratio 1 s / 60 s wall time: {ratio:.1f} for {r1.diagnostics['n_steps'] / r60.diagnostics['n_steps']:.0f}x "
        f"the steps"
    )
    print(f"  goal: 30 days at 1 s under {GOAL_SECONDS:g} s: {t1:.2f} s, {'met' if t1 < GOAL_SECONDS else 'NOT met'}")
    print(f"  goal: ratio 1 s / 60 s <= {GOAL_RATIO:g}: {ratio:.1f}, {'met' if ratio <= GOAL_RATIO else 'NOT met'}")
    print(
        f"  without output_step: {full_rows} rows, {full_rows * n * 8 / 2**30:.2f} GiB of variances in RAM, "
        f"~{full_rows * (n + 1) * 18 / 2**30:.1f} GiB of rms.csv"
    )
    rel = np.max(np.abs(r1.rms[:, :9] - r60.rms[:, :9]) / np.maximum(r60.rms[:, :9], 1e-300))
    print(f"  largest relative difference of the nav RMS, 1 s vs 60 s steps: {rel:.1e}")
    d = r1.diagnostics
    print(
        f"  1 s run: min scaled eigenvalue {d['min_scaled_eigenvalue']:.1e}, asymmetry {d['symmetry_error']:.1e}, "
        f"{d['psd_checks']} PSD checks"
    )


if __name__ == "__main__":
    main()
