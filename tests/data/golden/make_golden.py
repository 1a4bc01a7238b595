"""Write the reference results that ``tests/test_golden.py`` holds every change to.

Run from the repository's top directory only when a change of numbers is
intended and understood::

    python tests/data/golden/make_golden.py

For every shipped scenario it stores, with both models, the variance history
of ``propagate`` (every state), the per-source budget of the nine navigation
states, and a small seeded Monte Carlo ensemble; every 12th output row and the
last, compressed. A moving-vehicle scenario stores the exact model only
(micron45 refuses a trajectory), over the span :data:`MOVING_SPANS` gives (the
first part of a long motion, a ``time.duration`` override). Names on the
command line write only those scenarios' files (without names, every file there is is
rewritten; the scenarios ``tests/test_golden.py`` leaves out get none)::

    python tests/data/golden/make_golden.py turn_5min flight_4h
"""

from __future__ import annotations

import copy
import pathlib
import sys

import numpy as np

import micron_cov
from micron_cov.analysis.budget import error_budget
from micron_cov.analysis.montecarlo import monte_carlo

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[2]
MODELS = ("micron45", "exact")
MC_SAMPLES, MC_SEED = 200, 7
#: Span of each moving-vehicle scenario held (``time.duration``); None: the whole motion.
MOVING_SPANS = {
    "turn_5min": None,
    "trajectory_4": None,
    "trajectory_4a": None,
    "scorsby_lab": "5 min",
    "yaw_rate_lab": "5 min",
    "van_triangle": "10 min",
    "flight_4h": "10 min",
    "van_triangle_aided": "10 min",
}


def rows(n):
    """Output rows kept: every 12th and the last [-]."""
    return np.unique(np.append(np.arange(0, n, 12), n - 1))


def load(path):
    """The scenario of a shipped file; a moving one cut to its span in :data:`MOVING_SPANS`."""
    scenario = micron_cov.load_scenario(path)
    span = MOVING_SPANS.get(pathlib.Path(path).stem)
    if not scenario.moving or span is None:
        return scenario
    document = copy.deepcopy(scenario.document)
    document.setdefault("time", {})["duration"] = span
    return micron_cov.scenario_from_dict(document, base_dir=pathlib.Path(path).parent, source=str(path))


def results(path):
    """Arrays of one scenario, keyed ``<model>/<quantity>`` [SI²]."""
    scenario = load(path)
    out = {}
    for model in ("exact",) if scenario.moving else MODELS:
        res = micron_cov.propagate(scenario, model=model)
        keep = rows(res.times.size)
        out[f"{model}/times"] = res.times[keep]
        out[f"{model}/variance"] = res.variance[keep]
        out[f"{model}/final_covariance"] = res.covariance
        out[f"{model}/budget"] = error_budget(scenario, model=model).variance[keep]
        mc = monte_carlo(scenario, MC_SAMPLES, MC_SEED, model=model)
        out[f"{model}/mc_rms"] = mc.rms[keep]
    return out


def main(names=()):
    """Rewrite the golden files named (default: every one there is; a new name adds its file)."""
    names = set(names) or {p.stem for p in HERE.glob("*.npz")}
    for path in sorted((ROOT / "scenarios").glob("*.yaml")):
        if path.stem not in names:
            continue
        np.savez_compressed(HERE / f"{path.stem}.npz", **results(path))
        print("wrote", (HERE / f"{path.stem}.npz").relative_to(ROOT))


if __name__ == "__main__":
    main(sys.argv[1:])
