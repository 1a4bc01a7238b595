"""The report's MCSP rows under each reading of its inputs: the numbers of docs/mcsp.md, "Readings".

Run from the repository root::

    PYTHONPATH=. python benchmarks/report_readings.py mesg        # Table 2.2-2
    PYTHONPATH=. python benchmarks/report_readings.py vibration   # Table 2.3-2, cases 7 and 8
    PYTHONPATH=. python benchmarks/report_readings.py roll        # Table 2.4-3, trajectory 4a nominal
    PYTHONPATH=. python benchmarks/report_readings.py implementation   # the perfect rows and cases 7, 8
                                                                       #   under each implementation choice

The MESG inputs enter the errors linearly at these levels (checked below: the direct run of each
reading beside its linear prediction), so every deterministic pattern of the twelve MESG inputs
(drift and ARO on three case axes of two MESGs) is the error-free trial plus the sensitivities of
twelve unit trials, flown once together (``simulate_trials``). Printed per reading: north, east,
radial position [ft] and velocity [ft/s], terminal (Tables 2.2-2, 2.4-3) or the signed value at
the largest magnitude (Table 2.3-2), beside the report's.
"""

from __future__ import annotations

import dataclasses
import itertools
import sys
from pathlib import Path

import numpy as np
import single_thread  # noqa: F401  (one BLAS thread; before numpy)

from micron_cov import load_scenario  # noqa: E402
from micron_cov.mcsp import Rates, TrialErrors  # noqa: E402
from micron_cov.mcsp.ensemble import simulate_trials  # noqa: E402
from micron_cov.mcsp.errors import fixed_errors  # noqa: E402
from micron_cov.scenario.loader import scenario_from_dict  # noqa: E402
from micron_cov.scenario.spec import ImplementationSpec  # noqa: E402
from micron_cov.scenario.yaml_safe import read_yaml  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
FT = 0.3048
DEG_HR = np.pi / 180 / 3600
#: Table 2.2-2: N, E, radial position [ft], N, E, radial velocity [ft/s].
TABLE_2_2_2 = {
    "nominal": (20.8, -60.3, 63.8, -0.226, -0.525, 0.571),
    "calibration_only": (14.4, -54.1, 56.0, -0.228, -0.412, 0.471),
    "reduced_preload": (27.7, -48.7, 56.0, -0.105, -0.477, 0.488),
}
LEVELS = {"nominal": (0.0100, 0.100), "calibration_only": (0.0092, 0.078), "reduced_preload": (0.0070, 0.110)}
#: Table 2.3-2, cases 7 and 8: max N, E position [ft], max N, E velocity [ft/s].
TABLE_2_3_2 = {7: (-78.195, 78.008, -5.249, 5.875), 8: (-95.657, 95.514, -10.000, 11.500)}
#: Table 2.4-3, trajectory 4a nominal: N, E position [ft], N, E velocity [ft/s].
TABLE_2_4_3 = (1.367, 0.195, 0.108, 0.023)
FIELDS = ("bias_drift1", "bias_drift2", "aro1", "aro2")


def table(errors, maximum=False):
    """(N, E, radial position [ft], N, E, radial velocity [ft/s]) of one (n, 9) history."""
    e = np.asarray(errors)
    pos, vel = e[:, 6:8] / FT, e[:, 3:5] / FT
    out = []
    for pair in (pos, vel):
        cols = [pair[:, 0], pair[:, 1], np.hypot(pair[:, 0], pair[:, 1])]
        out += [c[int(np.argmax(np.abs(c)))] if maximum else c[-1] for c in cols]
    return np.array(out)


def unit_errors(drift, aro):
    """The 12 unit trials: one MESG input at its level, every other zero (order: FIELDS × xyz)."""
    trials = []
    for name in FIELDS:
        size = drift * DEG_HR if name.startswith("bias") else aro * 1e-3
        for i in range(3):
            v = np.zeros(3)
            v[i] = size
            trials.append(TrialErrors(**{name: v}))
    return trials


def sensitivities(scenario, drift, aro, maximum=False):
    """Error-free table, the (12, 6) tables of the unit inputs minus it, and the histories (linear model)."""
    rates = Rates(**scenario.simulation.rates)
    runs = simulate_trials(scenario, [TrialErrors(), *unit_errors(drift, aro)], rates=rates)
    base = runs[0]
    return base, runs[1:] - base[None]


def pattern_errors(pattern):
    """TrialErrors of a pattern u (12 numbers in units of the level) at drift, aro."""
    u = np.asarray(pattern, float).reshape(4, 3)

    def at(drift, aro):
        return TrialErrors(
            bias_drift1=u[0] * drift * DEG_HR,
            bias_drift2=u[1] * drift * DEG_HR,
            aro1=u[2] * aro * 1e-3,
            aro2=u[3] * aro * 1e-3,
        )

    return at


def row(label, ours, report, cols):
    cells = " | ".join(f"{o:+.3g} / {r:+.3g}" for o, r in zip(ours[list(cols)], report))
    print(f"| {label} | {cells} |")


def mesg():
    print(
        "Table 2.2-2 (terminal at 300 s), ours / report: N pos, E pos, radial pos [ft], N vel, E vel, radial vel [ft/s]"
    )
    sens, fits = {}, {}
    for level, (drift, aro) in LEVELS.items():
        sc = load_scenario(SCENARIOS / f"report_mesg_{level}.yaml")
        base, d = sensitivities(sc, drift, aro)
        sens[level] = (sc, base, d)
        report = TABLE_2_2_2[level]
        predict = lambda u: table(base + np.tensordot(np.asarray(u, float), d, 1))  # noqa: E731
        print(f"\n{level}: |ε| = {drift} deg/hr, |δγ| = {aro} mrad")
        direct = table(simulate_trials(sc, [fixed_errors(sc)], rates=Rates(**sc.simulation.rates))[0])
        a = np.full(12, 1 / np.sqrt(3))
        row(
            "A: |ε|, |δγ| the vector length along [1,1,1], both MESGs (shipped scenario, direct)",
            direct,
            report,
            range(6),
        )
        row("A (linear prediction)", predict(a), report, range(6))
        row("B: every component +level (|component| = level)", predict(np.ones(12)), report, range(6))
        row(
            "C: MESG 2 opposite to MESG 1 (+level, then −level)",
            predict(np.r_[np.ones(3), -np.ones(3), np.ones(3), -np.ones(3)]),
            report,
            range(6),
        )
        best, best_cost, radial = None, np.inf, []
        for signs in itertools.product((1.0, -1.0), repeat=12):
            t = predict(signs)
            radial.append(t[2])
            cost = np.sum(
                (
                    (t[[0, 1, 3, 4]] - np.array(report)[[0, 1, 3, 4]])
                    / np.array([report[2], report[2], report[5], report[5]])
                )
                ** 2
            )
            if cost < best_cost:
                best, best_cost = signs, cost
        row(
            f"D: closest of the 4096 sign patterns of ±level (inverse check; radial range {min(radial):.3g}-{max(radial):.3g} ft)",
            predict(best),
            report,
            range(6),
        )
        print(
            f"   D pattern: {''.join('+' if s > 0 else '-' for s in best)} (drift1 xyz, drift2 xyz, aro1 xyz, aro2 xyz)"
        )
        fits[level] = (base, d)
    joint_fit(sens)


def joint_fit(sens):
    """Inverse check: one pattern u (|u_i| ≤ 3, units of each row's level) for the three rows at once."""
    from scipy.optimize import lsq_linear

    A, b = [], []
    for level, (_, base, d) in sens.items():
        report = np.array(TABLE_2_2_2[level])
        scale = np.array([report[2], report[2], report[5], report[5]])
        t0 = table(base)[[0, 1, 3, 4]]
        # the terminal table is linear in the history (no maxima): columns of each unit input
        cols = np.array([table(base + di)[[0, 1, 3, 4]] - t0 for di in d]).T
        A.append(cols / scale[:, None])
        b.append((report[[0, 1, 3, 4]] - t0) / scale)
    A, b = np.vstack(A), np.concatenate(b)
    fit = lsq_linear(A, b, bounds=(-3.0, 3.0))
    print(
        "\nInverse check (a fit, not a reproduction): one pattern u of the 12 MESG inputs, |u_i| ≤ 3 (units of each row's level),"
    )
    print(
        f"least squares over the three rows' N, E position and velocity (each / its row's radial): rank {np.linalg.matrix_rank(A)} of 12 equations"
    )
    print("   u = [" + ", ".join(f"{x:+.2f}" for x in fit.x) + "]")
    for level, (sc, base, d) in sens.items():
        drift, aro = LEVELS[level]
        direct = table(simulate_trials(sc, [pattern_errors(fit.x)(drift, aro)], rates=Rates(**sc.simulation.rates))[0])
        row(f"fit, {level} (direct run of u)", direct, TABLE_2_2_2[level], range(6))
    res = A @ fit.x - b
    print(
        f"   residual RMS {np.sqrt(np.mean(res**2)):.3g} of each row's radial; largest |u_i| {np.abs(fit.x).max():.2f}"
    )


def vibration_doc(case, *, units="Hz", start="truth", phase="0 deg", axis="x"):
    doc = read_yaml(SCENARIOS / f"report_vibration_case_{case}.yaml")
    vib = doc["simulation"]["vibration"]
    f = float(vib["frequency"].split()[0])
    if units == "rad/s":  # the table's frequency read as ω_p in rad/s
        vib["frequency"] = f"{f / (2 * np.pi)!r} Hz"
    vib["phase"], vib["axis"] = phase, axis
    vib.pop("arm", None)
    doc["simulation"]["start"] = start
    return scenario_from_dict(doc, base_dir=SCENARIOS)


def vibration():
    print(
        "Table 2.3-2 (maximum over 30 s), ours / report: N pos, E pos [ft], N vel, E vel [ft/s]; nominal MESGs along [1,1,1]"
    )
    for case in (7, 8):
        report = TABLE_2_3_2[case]
        print(f"\ncase {case}")
        results = []
        for units, start, phase, axis in itertools.product(
            ("Hz", "rad/s"), ("truth", "rest"), ("0 deg", "90 deg"), ("x", [1, -1, 0], [1, 1, 0])
        ):
            sc = vibration_doc(case, units=units, start=start, phase=phase, axis=axis)
            e = simulate_trials(sc, [fixed_errors(sc)], rates=Rates(**sc.simulation.rates))[0]
            t = table(e, maximum=True)[[0, 1, 3, 4]]
            cost = np.sqrt(np.mean(((t - report) / np.abs(report)) ** 2))
            name = {"x": "N", str([1, -1, 0]): "NW-SE", str([1, 1, 0]): "NE-SW"}[str(axis)]
            results.append((cost, f"f in {units}, start {start}, phase {phase}, pivot {name}", t))
        for cost, label, t in sorted(results, key=lambda r: r[0]):
            cells = " | ".join(f"{o:+.4g} / {r:+.4g}" for o, r in zip(t, report))
            print(f"| {label} | {cells} | {cost:.2f} |")


def roll():
    print(
        "Table 2.4-3, trajectory 4a nominal (terminal at 30 s), ours / report: N pos, E pos [ft], N vel, E vel [ft/s]"
    )
    sc = load_scenario(SCENARIOS / "report_high_roll_4a_nominal.yaml")
    base, d = sensitivities(sc, 0.01, 0.1)
    predict = lambda u: table(base + np.tensordot(np.asarray(u, float), d, 1))[[0, 1, 3, 4]]  # noqa: E731
    direct = table(simulate_trials(sc, [fixed_errors(sc)], rates=Rates(**sc.simulation.rates))[0])[[0, 1, 3, 4]]
    report = np.array(TABLE_2_4_3)
    for label, t in (
        ("A: along [1,1,1], both MESGs (shipped scenario, direct)", direct),
        ("B: every component +level", predict(np.ones(12))),
        ("perfect MESGs (mechanization alone)", table(base)[[0, 1, 3, 4]]),
    ):
        print(f"| {label} | " + " | ".join(f"{o:+.3g} / {r:+.3g}" for o, r in zip(t, report)) + " |")
    best, cost = None, np.inf
    for signs in itertools.product((1.0, -1.0), repeat=12):
        t = predict(signs)
        c = np.sum(((t - report) / np.array([1.38, 1.38, 0.11, 0.11])) ** 2)
        if c < cost:
            best, cost = t, c
    print(
        "| D: closest of the 4096 sign patterns of ±level (inverse check) | "
        + " | ".join(f"{o:+.3g} / {r:+.3g}" for o, r in zip(best, report))
        + " |"
    )


#: Table 2.2-2 perfect row; Table 2.4-3 perfect rows: N, E, radial position [ft], N, E, radial velocity [ft/s].
PERFECT = {
    "mesg_study_perfect": (-2.1, -3.8, 4.3, -0.010, -0.034, 0.054),
    "high_roll_4_perfect": (-0.226, -0.285, 0.364, -0.164e-3, -2.47e-3, 2.48e-3),
    "high_roll_4a_perfect": (-0.282, -0.051, 0.287, -1.92e-3, -2.80e-3, 3.40e-3),
}
#: The implementation readings: a label and the ImplementationSpec keywords (SI quanta).
READINGS = (
    ("ideal (defaults: midpoint, average, float64, no quanta)", {}),
    ("euler", {"integration": "euler"}),
    ("start", {"projection": "start"}),
    ("euler + start", {"integration": "euler", "projection": "start"}),
    ("float32", {"arithmetic": "float32"}),
    ("euler + start + float32", {"integration": "euler", "projection": "start", "arithmetic": "float32"}),
    ("pulse 0.001 ft/s", {"accelerometer_quantum": 0.001 * FT}),
    ("pulse 0.01 ft/s", {"accelerometer_quantum": 0.01 * FT}),
    ("pulse 0.02 ft/s", {"accelerometer_quantum": 0.02 * FT}),
    ("pulse 0.1 ft/s", {"accelerometer_quantum": 0.1 * FT}),
    ("readout 1 urad", {"readout_quantum": 1e-6}),
    ("readout 5 urad", {"readout_quantum": 5e-6}),
    ("readout 2^-16 (15.3 urad)", {"readout_quantum": 2.0**-16}),
)


def with_choices(sc, **choices):
    """The scenario with its navigation computer's implementation replaced."""
    spec = dataclasses.replace(sc.simulation, implementation=ImplementationSpec(**choices))
    return dataclasses.replace(sc, simulation=spec)


def fly(sc, maximum=False):
    """Table of the scenario's fixed errors (zero for a perfect scenario) flown once."""
    e = simulate_trials(sc, [fixed_errors(sc) or TrialErrors()], rates=Rates(**sc.simulation.rates))[0]
    return table(e, maximum)


def implementation():
    print("Perfect-instrument rows under each implementation reading, ours / report (terminal):")
    print("N pos, E pos, radial pos [ft], N vel, E vel, radial vel [ft/s]")
    for name, report in PERFECT.items():
        sc = load_scenario(SCENARIOS / f"{name}.yaml")
        print(f"\n{name}")
        for label, choices in READINGS:
            t = fly(with_choices(sc, **choices))
            print(f"| {label} | " + " | ".join(f"{o:+.3g} / {r:+.3g}" for o, r in zip(t, report)) + " |")
    print("\nTable 2.3-2 (maximum over 30 s), ours / report: N pos, E pos [ft], N vel, E vel [ft/s]")
    closest = ((7, {}), (7, {"units": "rad/s", "start": "rest", "axis": [1, 1, 0]}), (8, {}))
    for case, kw in (*closest, (8, {"start": "rest", "axis": [1, 1, 0]})):
        sc = vibration_doc(case, **kw)
        print(f"\ncase {case}, " + (", ".join(f"{k} {v}" for k, v in kw.items()) or "as shipped"))
        for label, choices in READINGS[:6]:
            t = fly(with_choices(sc, **choices), maximum=True)[[0, 1, 3, 4]]
            print(f"| {label} | " + " | ".join(f"{o:+.4g} / {r:+.4g}" for o, r in zip(t, TABLE_2_3_2[case])) + " |")


if __name__ == "__main__":
    commands = {"mesg": mesg, "vibration": vibration, "roll": roll, "implementation": implementation}
    commands[sys.argv[1] if len(sys.argv) > 1 else "mesg"]()
