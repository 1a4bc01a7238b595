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
"""

from __future__ import annotations

import single_thread  # noqa: F401  (one BLAS thread; before numpy)

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from micron_cov import load_scenario  # noqa: E402
from micron_cov.analysis.evaluation import sample_histories  # noqa: E402
from micron_cov.io.run_file import RunRecord, write_run  # noqa: E402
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
        "lab_4h": _derived(lab, models + [("name: lab_anaheim", "name: lab_4h"), ('duration: "12 hr"', 'duration: "4 hr"')]),
        "lab_4h_heading_change": _derived(change, models + [("name: lab_anaheim_heading_change",
                                                              "name: lab_4h_heading_change"),
                                                             ('duration: "12 hr"', 'duration: "4 hr"'),
                                                             ('- at: "4 hr"', '- at: "2 hr"')]),
    }
    paths = {}
    for name, text in files.items():
        paths[name] = folder / f"{name}.yaml"
        paths[name].write_text(text)
    for name in ("scorsby_lab", "van_triangle"):
        paths[name] = ROOT / "scenarios" / f"{name}.yaml"
    return paths


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/campaign")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    out = Path(args.out)
    scenarios = write_scenarios(out / "scenarios")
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
            meta = {"type": run_type, "latitude": float(scenario.latitude), "attitude": attitude,
                    "duration": float(times[-1]), "test": str(test)}
            if test % 3 == 0:
                meta["initial_azimuth_error"] = float(h[i, 0, nav.index("psi_D")])
            name = f"{test:02d}_{run_type}"
            write_run(runs / f"{name}.csv", RunRecord(name, times, COLUMNS, h[i][:, cols], meta), UNITS)
        print(f"{run_type:<22} {count:3d} runs from {scenario_name:<22} seed {100 * args.seed + k:4d} "
              f"({time.perf_counter() - start:5.1f} s)")
    print(f"wrote {test} run files to {runs} and the scenarios to {out / 'scenarios'}")


if __name__ == "__main__":
    main()
