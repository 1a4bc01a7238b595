"""Synthetic laboratory runs for the identification example of docs/evaluation.md.

Each run is made from the linear error model of a scenario: the 20
instrument constants drawn once from the scenario's σ (one navigator, the
same constants in every run), each run's 9 initial errors, its Markov sources
and a white measurement noise (1 ft, 0.01 ft/s: identify's default) drawn
per run, the errors δv and δr recorded at the scenario's output times.

    .venv/bin/python docs/figures/make_identify_runs.py scenarios/lab_anaheim.yaml DIR \
        --headings 0,90,180,270 --seed 1

writes DIR/run_<heading>.csv (level case at each heading; run files with
``type``, ``latitude``, ``attitude`` and ``duration`` lines) and
DIR/injected.csv (the drawn constants, in display units). ``--headings
scenario`` writes one run, DIR/run.csv, at the scenario's own attitude and
with its attitude events.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from micron_cov import load_scenario
from micron_cov.analysis.identify import PER_RUN, measurement_variances, run_model, run_scenario, synthetic_values
from micron_cov.frames import euler_to_dcm
from micron_cov.scenario.run_file import RunRecord, write_run
from micron_cov.sources import constant_sources
from micron_cov.units import display_factor

STATES = ("dv_N", "dv_E", "dv_D", "dr_N", "dr_E", "dr_D")


def make_runs(scenario, directory, headings_deg, seed, states=STATES, noise=None):
    """Write one run per heading (None: the scenario's attitude and events) and injected.csv.

    Returns the injected constants of every run [SI], shape (runs, 29).
    """
    rng = np.random.default_rng(seed)
    sources = constant_sources(scenario)
    prior = np.array([s.sigma for s in sources])
    shared = prior * rng.standard_normal(prior.size)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    injected = []
    for h in headings_deg:
        r = shared.copy()
        r[PER_RUN] = prior[PER_RUN] * rng.standard_normal(PER_RUN.size)
        c_ml = None if h is None else euler_to_dcm(0.0, 0.0, np.radians(h))
        sc = run_scenario(scenario, scenario.duration, None, None, c_ml)
        times = sc.output_times()
        rm = run_model(sc, times, states)
        y = synthetic_values(rm, r, measurement_variances(states, noise), rng)
        name = "run" if h is None else f"run_{h:03.0f}"
        meta = {
            "type": "lab_attitude_changes" if sc.events else "lab_stationary",
            "latitude": scenario.latitude,
            "duration": float(scenario.duration),
        }
        if h is not None:
            meta["attitude"] = f"heading {h:g} deg"
        write_run(
            directory / f"{name}.csv",
            RunRecord(name, times, states, y, meta),
            units={"t": "hr", "dv": "ft/s", "dr": "ft"},
        )
        injected.append((name, r))
    with open(directory / "injected.csv", "w") as fh:
        fh.write("source,run,unit,injected\n")
        for i, s in enumerate(sources):
            for name, r in injected if i in PER_RUN else injected[:1]:
                run = name if i in PER_RUN else ""
                fh.write(f"{s.name},{run},{s.unit},{r[i] / display_factor(s.unit):.6g}\n")
    return np.array([r for _, r in injected])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("directory")
    parser.add_argument("--headings", default="0", help="level-case headings [deg], comma separated, or 'scenario'")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    headings = [None] if args.headings == "scenario" else [float(h) for h in args.headings.split(",")]
    make_runs(load_scenario(args.scenario), args.directory, headings, args.seed)
    print(f"wrote {len(headings)} run(s) and injected.csv to {args.directory}")


if __name__ == "__main__":
    main()
