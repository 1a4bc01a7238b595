"""Synthetic laboratory runs for the identification example of docs/evaluation.md.

Each run is made from the linear error model of a scenario: the 29 raw
constants drawn once from the scenario's σ (one navigator, the same
constants in every run), the Markov sources and a white measurement noise
drawn per run, the errors recorded at the scenario's output times.

    .venv/bin/python docs/figures/make_identify_runs.py scenarios/lab_anaheim.yaml DIR \
        --headings 0,90,180,270 --seed 1

writes DIR/run_<heading>.csv (run files with ``type``, ``latitude``,
``attitude`` and ``duration`` lines) and DIR/injected.csv (the drawn
constants, in display units).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from micron_cov import load_scenario
from micron_cov.analysis.identify import measurement_variances, run_model, run_scenario, synthetic_values
from micron_cov.frames import euler_to_dcm
from micron_cov.io.run_file import RunRecord, write_run
from micron_cov.sources import constant_sources
from micron_cov.units import display_factor

STATES = ("dv_N", "dv_E", "dv_D", "dr_N", "dr_E", "dr_D")


def make_runs(scenario, directory, headings_deg, seed, states=STATES, noise=None):
    """Write one run per heading (level case) and the injected constants; return the constants [SI]."""
    rng = np.random.default_rng(seed)
    sources = constant_sources(scenario)
    r = np.array([s.sigma for s in sources]) * rng.standard_normal(len(sources))
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    for h in headings_deg:
        sc = run_scenario(scenario, scenario.duration, None, None, euler_to_dcm(0.0, 0.0, np.radians(h)))
        times = sc.output_times()
        rm = run_model(sc, times, states)
        y = synthetic_values(rm, r, measurement_variances(states, noise), rng)
        meta = {"type": "lab_stationary", "latitude": scenario.latitude, "attitude": f"heading {h:g} deg",
                "duration": float(scenario.duration)}
        write_run(directory / f"run_{h:03.0f}.csv", RunRecord(f"run_{h:03.0f}", times, states, y, meta),
                  units={"t": "hr", "dv": "ft/s", "dr": "ft"})
    with open(directory / "injected.csv", "w") as fh:
        fh.write("source,unit,injected\n")
        for s, v in zip(sources, r):
            fh.write(f"{s.name},{s.unit},{v / display_factor(s.unit):.6g}\n")
    return r


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("directory")
    parser.add_argument("--headings", default="0", help="level-case headings [deg], comma separated")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    headings = [float(h) for h in args.headings.split(",")]
    make_runs(load_scenario(args.scenario), args.directory, headings, args.seed)
    print(f"wrote {len(headings)} runs and injected.csv to {args.directory}")


if __name__ == "__main__":
    main()
