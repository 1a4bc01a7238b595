"""Monte Carlo throughput: 10 000 samples of the 12-h lab case at 60 s steps, goal under 30 s.

Run from the repository root::

    PYTHONPATH=. python benchmarks/montecarlo.py [--samples N] [--chunk C]

Prints, for each model (the exact model only once ``micron_cov.models.exact`` and its
transition exist), the wall time of the sampling, samples × steps per second,
the ratio of the wall time to the goal (below 1 meets it) and, for scale, the
covariance run of the same scenario measured in the same process.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import sys
import time
from pathlib import Path

import single_thread  # noqa: F401  (one BLAS thread; before numpy)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from micron_cov import load_scenario  # noqa: E402
from micron_cov.analysis.montecarlo import DEFAULT_CHUNK, monte_carlo  # noqa: E402

LAB = ROOT / "scenarios" / "lab_anaheim.yaml"

GOAL_S = 30.0
GOAL_SAMPLES = 10_000


def bench(model, n_samples, chunk, seed=1):
    """One timed Monte Carlo run; returns the result or None if the model is not available."""
    sc = dataclasses.replace(load_scenario(LAB), model=model)
    try:
        return monte_carlo(sc, n_samples, seed, model=model, chunk=chunk)
    except NotImplementedError as exc:
        print(f"{model:9s} skipped: {exc or 'transition not implemented'}")
        return None


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=GOAL_SAMPLES)
    parser.add_argument("--chunk", type=int, default=DEFAULT_CHUNK)
    args = parser.parse_args(argv)
    models = ["micron45"]
    if importlib.util.find_spec("micron_cov.models.exact") is not None:
        models.append("exact")
    else:
        print("exact     skipped: micron_cov.models.exact is not there yet")
    print(
        f"lab case, 12 h at 60 s, N = {args.samples}, chunk {args.chunk}; goal {GOAL_SAMPLES} samples in {GOAL_S:g} s"
    )
    print(
        f"{'model':9s} {'MC wall [s]':>11} {'samples*steps/s':>16} {'goal-scaled [s]':>15} {'ratio to goal':>13} "
        f"{'cov [s]':>8} {'MC/cov':>7}"
    )
    for model in models:
        start = time.perf_counter()
        res = bench(model, args.samples, args.chunk)
        if res is None:
            continue
        total = time.perf_counter() - start
        scaled = res.wall_time * GOAL_SAMPLES / args.samples
        cov = res.covariance.wall_time
        print(
            f"{model:9s} {res.wall_time:11.2f} {res.samples_steps_per_second:16.3e} {scaled:15.2f} "
            f"{scaled / GOAL_S:13.3f} {cov:8.3f} {res.wall_time / max(cov, 1e-9):7.0f}"
            f"   (total with setup {total:.2f} s; noise rank {res.diagnostics['noise_rank']})"
        )


if __name__ == "__main__":
    main()
