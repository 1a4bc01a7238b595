"""A synthetic N57A campaign: 90 four-hour runs in the mix of Table 4.2-1, sampled from error models.

Table 4.2-1 lists 94 tests; the four shock tests were made with the system not operating
(its footnote), which leaves the 90 navigation runs of §4.2.

Run from the repository root::

    PYTHONPATH=. python benchmarks/campaign.py [--out out/campaign] [--seed 1]

Writes ``OUT/runs/NN_TYPE.csv`` (run files, docs/scenario.md "Run files") and the four-hour
scenarios they were sampled from, ``OUT/scenarios/*.yaml``:

* the stationary laboratory and van runs and the lab environmental tests that the error models do
  not represent (vibration, angular rates, low temperature): ``lab_4h.yaml``, the laboratory
  case (scenarios/lab_anaheim.yaml) for 4 hr;
* "Laboratory - Stationary with Discrete Attitude Changes": ``lab_4h_heading_change.yaml``,
  scenarios/lab_anaheim_heading_change.yaml for 4 hr with the change after 2 hr (the Test Plan:
  "changing heading and IMU tilt after two hrs during some of the runs");
* Scorsby motion: scenarios/scorsby_lab.yaml; moving van: scenarios/van_triangle.yaml.

Each test type draws its histories with its own seed (``100 seed + type number``) through
:func:`micron_cov.analysis.evaluation.sample_histories`, the sampler of ``micron-cov predict``.
A run file holds ``dr_N``, ``dr_E`` [nm] and ``dv_N``, ``dv_E``, ``dv_D`` [ft/s] every minute;
as in the N57A tests, the initial azimuth error (ψ_D at t = 0) is given for one test in three
(metadata ``initial_azimuth_error``) and no attitude history is given.

``predict``'s sampler draws every history's 29 constants afresh: each run is another navigator
of the population the scenario describes, which is what ``evaluate --against`` compares.
``--navigator`` makes instead the campaign of ONE navigator, the form ``micron-cov identify``
takes: the 69 runs of the laboratory case (every type above but Scorsby and the moving van,
whose trajectories identify refuses), the 20 instrument constants drawn once from the
scenario's σ and shared by every run, each run's 9 initial errors (ψ_D given for one test in three, as above), Markov sources and a white
measurement noise (identify's default: 1 ft, 0.01 ft/s) drawn per run, through
:func:`micron_cov.analysis.identify.synthetic_values`. It writes ``OUT/runs/NN_TYPE.csv``,
``OUT/scenarios/*.yaml`` (the scenarios the runs claim) and ``OUT/injected.csv``, the true value
of every constant (``source,run,unit,injected``; ``run`` empty for the shared ones).
``--random-drift QTY`` makes the runs with another σ of the random drift than the scenarios
claim (the truth scenarios are written beside them as ``truth_*.yaml``).

    PYTHONPATH=. python benchmarks/campaign.py --navigator --out out/navigator [--seed 1] \
        [--random-drift "0.006 deg/hr"]

``--compare DIR/estimates.csv`` prints the observable shared constants of a ``micron-cov identify``
output beside the injected values of ``OUT/injected.csv``. ``--identify-all`` identifies the 69 runs
of ``OUT`` together, each with the scenario it claims (the attitude-change runs with theirs: the
command line takes one scenario for all its runs, the API one per run), and compares.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import single_thread  # noqa: F401  (one BLAS thread; before numpy)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from micron_cov import load_scenario  # noqa: E402
from micron_cov.analysis.evaluation import sample_histories  # noqa: E402
from micron_cov.scenario.run_file import RunRecord, write_run  # noqa: E402
from micron_cov.states import NAV_STATES  # noqa: E402

#: Table 4.2-1: test type, number of tests, scenario, attitude as the run file states it.
MIX = (
    ("lab_stationary", 20, "lab_4h", "C_ML of Eq. 3.3-8"),
    ("lab_attitude_changes", 12, "lab_4h_heading_change", "C_ML of Eq. 3.3-8, level heading 90 deg at 2 hr"),
    ("scorsby", 4, "scorsby_lab", "Scorsby table, roll/pitch 10 deg, yaw 5 deg"),
    ("linear_vibration", 9, "lab_4h", "C_ML of Eq. 3.3-8 (vibration not modelled)"),
    ("correlated_vibration", 3, "lab_4h", "C_ML of Eq. 3.3-8 (vibration not modelled)"),
    ("angular_rates", 5, "lab_4h", "C_ML of Eq. 3.3-8 (rates not modelled)"),
    # ("shock", 4, ...): "System was not operating during shock" -- Table 4.2-1's 94 tests are 90 runs
    ("low_temperature", 1, "lab_4h", "C_ML of Eq. 3.3-8"),
    ("van_stationary", 19, "lab_4h", "C_ML of Eq. 3.3-8"),
    ("van_moving", 17, "van_triangle", "triangular course, heading north at start"),
)
COLUMNS = ("dv_N", "dv_E", "dv_D", "dr_N", "dr_E")
#: The random drift σ of the shipped laboratory case, as its files write it.
RANDOM_DRIFT = 'sigma: "0.002 deg/hr"'

UNITS = {"t": "hr", "dr": "nm", "dv": "ft/s"}


def _derived(text, replacements):
    for old, new in replacements:
        if old not in text:
            raise AssertionError(f"{old!r} not in the shipped scenario; update benchmarks/campaign.py")
        text = text.replace(old, new)
    return text


def write_scenarios(folder):
    """The four-hour scenarios of the campaign, as files (``micron-cov predict`` takes them)."""
    folder.mkdir(parents=True, exist_ok=True)
    models = [("../models/", f"{ROOT / 'models'}/")]
    lab = (ROOT / "scenarios" / "lab_anaheim.yaml").read_text()
    change = (ROOT / "scenarios" / "lab_anaheim_heading_change.yaml").read_text()
    files = {
        "lab_4h": _derived(
            lab, models + [("name: lab_anaheim", "name: lab_4h"), ('duration: "12 hr"', 'duration: "4 hr"')]
        ),
        "lab_4h_heading_change": _derived(
            change,
            models
            + [
                ("name: lab_anaheim_heading_change", "name: lab_4h_heading_change"),
                ('duration: "12 hr"', 'duration: "4 hr"'),
                ('- at: "4 hr"', '- at: "2 hr"'),
            ],
        ),
    }
    paths = {}
    for name, text in files.items():
        paths[name] = folder / f"{name}.yaml"
        paths[name].write_text(text)
    for name in ("scorsby_lab", "van_triangle"):
        paths[name] = ROOT / "scenarios" / f"{name}.yaml"
    return paths


def write_navigator(out, scenarios, seed, random_drift=None):
    """One navigator's campaign: the laboratory-case runs of :data:`MIX`, shared instrument constants.

    Returns the number of runs written.
    """
    from micron_cov.analysis.identify import PER_RUN, measurement_variances, run_model, synthetic_values
    from micron_cov.sources import constant_sources
    from micron_cov.units import display_factor

    truth = dict(scenarios)
    if random_drift is not None:
        for name in ("lab_4h", "lab_4h_heading_change"):
            truth[name] = scenarios[name].with_name(f"truth_{name}.yaml")
            truth[name].write_text(
                _derived(
                    scenarios[name].read_text(),
                    [(RANDOM_DRIFT, f'sigma: "{random_drift}"'), (f"name: {name}", f"name: truth_{name}")],
                )
            )
    runs = out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    for old in runs.glob("*.csv"):
        old.unlink()
    lab = load_scenario(truth["lab_4h"])
    sources = constant_sources(lab)
    prior = np.array([s.sigma for s in sources])
    shared = prior * np.random.default_rng([seed, 0]).standard_normal(prior.size)
    r_var = measurement_variances(COLUMNS)
    psi_d = [s.name for s in sources].index("initial.psi.D")
    test, injected, models = 0, [], {}
    for k, (run_type, count, scenario_name, _) in enumerate(MIX):
        if scenario_name not in ("lab_4h", "lab_4h_heading_change"):
            test += count
            continue
        start = time.perf_counter()
        scenario = load_scenario(truth[scenario_name])
        times = scenario.output_times()
        if scenario_name not in models:
            models[scenario_name] = run_model(scenario, times, COLUMNS, scenario_name)
        rng = np.random.default_rng([seed, 1, k])
        r = np.repeat(shared[:, None], count, axis=1)
        r[PER_RUN] = prior[PER_RUN, None] * rng.standard_normal((PER_RUN.size, count))
        y = synthetic_values(models[scenario_name], r, r_var, rng)
        for i in range(count):
            test += 1
            name = f"{test:02d}_{run_type}"
            meta = {
                "type": run_type,
                "latitude": float(scenario.latitude),
                "duration": float(times[-1]),
                "test": str(test),
            }
            if test % 3 == 0:
                meta["initial_azimuth_error"] = float(r[psi_d, i])
            write_run(runs / f"{name}.csv", RunRecord(name, times, COLUMNS, y[:, :, i], meta), UNITS)
            injected.append((name, r[:, i]))
        print(
            f"{run_type:<22} {count:3d} runs of one navigator, {truth[scenario_name].name:<30} "
            f"({time.perf_counter() - start:5.1f} s)"
        )
    with open(out / "injected.csv", "w") as fh:
        fh.write("source,run,unit,injected\n")
        for j, s in enumerate(sources):
            for name, r in injected if j in PER_RUN else injected[:1]:
                fh.write(f"{s.name},{name if j in PER_RUN else ''},{s.unit},{r[j] / display_factor(s.unit):.6g}\n")
    return len(injected)


def compare(injected_csv, estimates_csv):
    """Print the shared constants identify estimated beside the injected truth (observable ones)."""
    import csv

    with open(injected_csv) as fh:
        truth = {row["source"]: float(row["injected"]) for row in csv.DictReader(fh) if not row["run"]}
    with open(estimates_csv) as fh:
        rows = [row for row in csv.DictReader(fh) if row["kind"] == "constant" and row["source"] in truth]
    print(
        f"  {'source':<30} {'unit':<9} {'prior σ':>8} {'injected':>10} {'estimate':>10} {'post. σ':>9} {'|err|/σ':>7}"
    )
    inside = shown = 0
    for row in rows:
        if row["observable"] != "true":
            continue
        est, sig = float(row["estimate"]), float(row["posterior_sigma"])
        z = abs(est - truth[row["source"]]) / sig
        shown += 1
        inside += z <= 1
        print(
            f"  {row['source']:<30} {row['unit']:<9} {float(row['prior_sigma']):8.4g} {truth[row['source']]:10.4g} "
            f"{est:10.4g} {sig:9.4g} {z:7.2f}"
        )
    print(f"  {inside} of {shown} observable shared constants within 1 posterior σ of the injected value")


def identify_all(out):
    """Identify the navigator from all its runs together, each with the scenario it claims (the API does this).

    Writes ``OUT/id69/estimates.csv`` and prints the χ² verdict and the comparison with the truth.
    """
    from micron_cov.analysis.identify import identify
    from micron_cov.output.identify_files import scenario_of_run, write_estimates_csv
    from micron_cov.scenario.run_file import read_runs

    claimed = {name: load_scenario(out / "scenarios" / f"{name}.yaml") for name in ("lab_4h", "lab_4h_heading_change")}
    made_from = {run_type: name for run_type, _, name, _ in MIX}
    records = read_runs(sorted((out / "runs").glob("*.csv")))
    result = identify([(scenario_of_run(claimed[made_from[r.run_type]], r), r) for r in records])
    folder = out / "id69"
    folder.mkdir(parents=True, exist_ok=True)
    write_estimates_csv(folder / "estimates.csv", result)
    print(
        f"identify: {len(records)} runs together ({sum(made_from[r.run_type] == 'lab_4h_heading_change' for r in records)} "
        f"with the attitude change), {result.dof} measurements, {int(result.estimated.sum())} parameters, "
        f"{result.wall_time:.2f} s"
    )
    print(
        f"  chi-square {result.chi2:.1f} on {result.dof} dof, p = {result.p_value():.3g}; "
        f"{len(result.combinations())} combinations unresolved; wrote {folder / 'estimates.csv'}"
    )
    compare(out / "injected.csv", folder / "estimates.csv")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/campaign")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--navigator",
        action="store_true",
        help="one navigator's laboratory runs with shared constants and injected.csv (for identify)",
    )
    parser.add_argument(
        "--random-drift",
        default=None,
        metavar="QTY",
        help="with --navigator: the runs' random drift sigma, e.g. '0.006 deg/hr'",
    )
    parser.add_argument(
        "--compare",
        metavar="ESTIMATES_CSV",
        default=None,
        help="print identify's estimates.csv beside OUT/injected.csv and stop",
    )
    parser.add_argument(
        "--identify-all",
        action="store_true",
        help="identify OUT's runs of one navigator together, each with the scenario it was made from",
    )
    args = parser.parse_args(argv)
    out = Path(args.out)
    if args.identify_all:
        identify_all(out)
        return
    if args.compare is not None:
        compare(out / "injected.csv", args.compare)
        return
    scenarios = write_scenarios(out / "scenarios")
    if args.random_drift is not None and not args.navigator:
        parser.error("--random-drift needs --navigator")
    if args.navigator:
        n = write_navigator(out, scenarios, args.seed, args.random_drift)
        print(f"wrote {n} run files of one navigator to {out / 'runs'}, the constants to {out / 'injected.csv'}")
        return
    runs = out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    for old in runs.glob("*.csv"):
        old.unlink()
    nav = [s.name for s in NAV_STATES]
    cols = [nav.index(c) for c in COLUMNS]
    test = 0
    for k, (run_type, count, scenario_name, attitude) in enumerate(MIX):
        start = time.perf_counter()
        scenario = load_scenario(scenarios[scenario_name])
        times, h = sample_histories(scenario, count, 100 * args.seed + k)
        for i in range(count):
            test += 1
            meta = {
                "type": run_type,
                "latitude": float(scenario.latitude),
                "attitude": attitude,
                "duration": float(times[-1]),
                "test": str(test),
            }
            if test % 3 == 0:
                meta["initial_azimuth_error"] = float(h[i, 0, nav.index("psi_D")])
            name = f"{test:02d}_{run_type}"
            write_run(runs / f"{name}.csv", RunRecord(name, times, COLUMNS, h[i][:, cols], meta), UNITS)
        print(
            f"{run_type:<22} {count:3d} runs from {scenario_name:<22} seed {100 * args.seed + k:4d} "
            f"({time.perf_counter() - start:5.1f} s)"
        )
    print(f"wrote {test} run files to {runs} and the scenarios to {out / 'scenarios'}")


if __name__ == "__main__":
    main()
