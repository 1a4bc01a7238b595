"""Write the reference results that ``tests/test_golden.py`` holds every change to.

Run from the repository's top directory only when a change of numbers is
intended and understood::

    python tests/data/golden/make_golden.py

For every shipped scenario it stores, with both models, the variance history
of ``propagate`` (every state), the per-source budget of the nine navigation
states, and a small seeded Monte Carlo ensemble; every 12th output row and the
last, compressed.
"""

from __future__ import annotations

import pathlib

import numpy as np

import micron_cov
from micron_cov.analysis.budget import error_budget
from micron_cov.analysis.montecarlo import monte_carlo

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[2]
MODELS = ("micron45", "exact")
MC_SAMPLES, MC_SEED = 200, 7


def rows(n):
    """Output rows kept: every 12th and the last [-]."""
    return np.unique(np.append(np.arange(0, n, 12), n - 1))


def results(path):
    """Arrays of one scenario, keyed ``<model>/<quantity>`` [SI²]."""
    scenario = micron_cov.load_scenario(path)
    out = {}
    for model in MODELS:
        res = micron_cov.propagate(scenario, model=model)
        keep = rows(res.times.size)
        out[f"{model}/times"] = res.times[keep]
        out[f"{model}/variance"] = res.variance[keep]
        out[f"{model}/final_covariance"] = res.covariance
        out[f"{model}/budget"] = error_budget(scenario, model=model).variance[keep]
        mc = monte_carlo(scenario, MC_SAMPLES, MC_SEED, model=model)
        out[f"{model}/mc_rms"] = mc.rms[keep]
    return out


def main():
    for path in sorted((ROOT / "scenarios").glob("*.yaml")):
        np.savez_compressed(HERE / f"{path.stem}.npz", **results(path))
        print("wrote", (HERE / f"{path.stem}.npz").relative_to(ROOT))


if __name__ == "__main__":
    main()
