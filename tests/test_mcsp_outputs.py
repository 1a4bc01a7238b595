"""What ``micron-cov simulate`` writes and the shipped scenarios of the report's MCSP studies.

The outputs of one trial: errors.csv, the report's table of terminal and maximum errors
(errors_table.csv, printed), trajectory.csv, summary.json with the simulation block as run,
errors.png with --plot (rms.png for an ensemble); ``check`` reads the simulation block back.
The shipped scenarios of the MESG variation study (§2.2) and the high roll rate study (§2.4)
load, carry what the report's runs assume, and give the mechanization-only errors the report
calls small.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from lab import lab_document

from micron_cov import load_scenario
from micron_cov.cli import main
from micron_cov.mcsp import Rates, draw_errors, motion_of, simulate
from micron_cov.mcsp.simulate import NAVIGATION_STATES
from micron_cov.output.simulation_files import REPORT_QUANTITIES, report_errors
from micron_cov.scenario.loader import scenario_from_dict
from micron_cov.scenario.trajectory_file import read_trajectory_file
from micron_cov.units import display_factor

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
FT = 0.3048
DEG_PER_HR = math.radians(1.0) / 3600.0
#: Table 2.2-1: residual drift [deg/hr] and ARO [mrad] of each MESG level, and its instrument file.
MESG_LEVELS = {
    "perfect": (0.0, 0.0),
    "nominal": (0.0100, 0.100),
    "calibration_only": (0.0092, 0.078),
    "reduced_preload": (0.0070, 0.110),
}
MESG_STUDY = [f"mesg_study_{k}" for k in MESG_LEVELS]
HIGH_ROLL = [f"high_roll_{t}_{k}" for t in ("4", "4a") for k in ("perfect", "nominal")]


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def short_lab(tmp_path, simulation=None, minutes=1):
    """The laboratory for a minute at 30-s steps, optionally with a simulation block, as a file."""
    doc = lab_document()
    doc["time"] = {"duration": f"{minutes} min", "step": "30 s"}
    doc["simulation"] = simulation or {"tlf": "8 Hz", "flf": "8 Hz", "slf": "4 Hz"}
    scenario_from_dict(doc)
    path = tmp_path / "lab.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


# --- the report's table ----------------------------------------------------------------------------
def test_report_errors_take_the_terminal_and_the_signed_maximum():
    times = np.array([0.0, 1.0, 2.0, 3.0])
    err = np.zeros((4, 9))
    j = {n: NAVIGATION_STATES.index(n) for n in NAVIGATION_STATES}
    err[:, j["dr_N"]] = np.array([0.0, -5.0, 2.0, 3.0]) * FT
    err[:, j["dr_E"]] = np.array([0.0, 1.0, 1.0, -4.0]) * FT
    err[:, j["dv_N"]] = np.array([0.0, 0.5, -0.7, 0.1]) * FT
    rows = {r["quantity"]: r for r in report_errors(times, err)}
    assert [r[0] for r in REPORT_QUANTITIES] == list(rows)
    north, east, radial = (rows[f"{k} position error"] for k in ("north", "east", "radial"))
    assert (north["terminal"], north["maximum"], north["time_of_maximum_s"]) == pytest.approx((3.0, -5.0, 1.0))
    assert (east["terminal"], east["maximum"], east["time_of_maximum_s"]) == pytest.approx((-4.0, -4.0, 3.0))
    assert (radial["terminal"], radial["maximum"]) == pytest.approx((5.0, math.hypot(5.0, 1.0)))
    assert rows["north velocity error"]["maximum"] == pytest.approx(-0.7)
    assert rows["north velocity error"]["unit"] == "ft/s" and north["unit"] == "ft"


def test_radial_is_the_horizontal_magnitude_as_table_2_2_2_gives_it():
    """Table 2.2-2's radial column is √(N² + E²) of its north and east columns (to its rounding)."""
    table = {
        "nominal": (20.8, -60.3, 63.8, -0.226, -0.525, 0.571),
        "calibration_only": (14.4, -54.1, 56.0, -0.228, -0.412, 0.471),
        "reduced_preload": (27.7, -48.7, 56.0, -0.105, -0.477, 0.488),
        "perfect": (-2.1, -3.8, 4.3),
    }
    for name, row in table.items():
        assert math.hypot(row[0], row[1]) == pytest.approx(row[2], abs=0.06), name
        if len(row) > 3:
            assert math.hypot(row[3], row[4]) == pytest.approx(row[5], abs=6e-4), name


# --- one trial's files -----------------------------------------------------------------------------
def test_one_trial_writes_the_table_the_trajectory_and_the_simulation_block(tmp_path):
    path = short_lab(tmp_path)
    out = tmp_path / "out"
    res = run("simulate", path, "-o", out, "--seed", "5")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [
        "errors.csv",
        "errors_table.csv",
        "summary.json",
        "trajectory.csv",
    ]
    with open(out / "errors.csv") as fh:
        header = next(csv.reader(fh))
    data = np.loadtxt(out / "errors.csv", delimiter=",", skiprows=1)
    units = [h.split("[")[1].rstrip("]") for h in header[1:]]
    errors = data[:, 1:] * np.array([display_factor(u) for u in units])
    with open(out / "errors_table.csv") as fh:
        table = list(csv.DictReader(fh))
    expected = report_errors(data[:, 0], errors)
    assert [r["quantity"] for r in table] == [r["quantity"] for r in expected]
    for got, want in zip(table, expected):
        assert float(got["terminal"]) == pytest.approx(want["terminal"], rel=1e-5, abs=1e-12)
        assert float(got["maximum"]) == pytest.approx(want["maximum"], rel=1e-5, abs=1e-12)
        assert got["quantity"] in res.output  # printed too
    summary = json.loads((out / "summary.json").read_text())
    block = summary["simulation"]
    assert block["rates_hz"] == {"tlf": 8.0, "flf": 8.0, "slf": 4.0} and block["seed"] == 5
    assert block["vibration"] is None and block["error_draw"].startswith("seeded")
    assert summary["report_errors"]["north position error"]["terminal"] == pytest.approx(expected[0]["terminal"])
    motion = read_trajectory_file(out / "trajectory.csv", max_gap=60.0)
    assert motion.duration == data[-1, 0]
    truth = motion_of(load_scenario(path))[0].state(data[:, 0])
    np.testing.assert_allclose(motion.state(data[:, 0]).latitude, truth.latitude, atol=1e-15)
    assert "wrote" in res.output and "errors_table.csv" in res.output


def test_the_trajectory_file_holds_the_vibrated_motion(tmp_path):
    vib = {"frequency": "2 Hz", "max_normal_acceleration": "0.1 g"}
    path = short_lab(tmp_path, {"tlf": "8 Hz", "flf": "8 Hz", "slf": "4 Hz", "vibration": vib})
    out = tmp_path / "out"
    assert run("simulate", path, "-o", out).exit_code == 0
    recorded = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    truth = motion_of(load_scenario(path))[0].state(recorded[:, 0])
    np.testing.assert_allclose(recorded[:, 4:7], truth.velocity, atol=1e-12)
    # the pendulum swings east-west at its peak speed a_n,max/ω_p at whole seconds: not the table at rest
    np.testing.assert_allclose(np.abs(recorded[:, 5]), 0.1 * 9.80665 / (2 * math.pi * 2.0), rtol=1e-9)
    summary = json.loads((out / "summary.json").read_text())
    v = summary["simulation"]["vibration"]
    assert v["frequency_hz"] == 2.0 and v["axis"] == "x" and v["arm"] == "z"
    assert v["max_normal_acceleration_m_s2"] == pytest.approx(0.1 * 9.80665, rel=1e-12)
    assert v["max_angle_rad"] == pytest.approx(1.0 / (2 * math.pi * 2.0) ** 2, rel=1e-12)  # k/ω_p², Eq. 2.3-2


@pytest.mark.slow
def test_plot_writes_the_error_figure_of_a_trial_and_the_rms_figure_of_an_ensemble(tmp_path):
    path = short_lab(tmp_path)
    one, many = tmp_path / "one", tmp_path / "many"
    res = run("simulate", path, "-o", one, "--plot")
    assert res.exit_code == 0, res.output
    assert (one / "errors.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    res = run("simulate", path, "-o", many, "--plot", "--trials", "3")
    assert res.exit_code == 0, res.output
    assert (many / "rms.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (one / "rms.png").exists() and not (many / "errors.png").exists()


@pytest.mark.slow
def test_an_ensemble_writes_the_reports_table_of_its_rms_and_the_trajectory(tmp_path):
    """--trials N: errors_table.csv of the RMS over trials (radial RMS = √(RMS_N² + RMS_E²)) and trajectory.csv."""
    path = SCENARIOS / "turn_5min.yaml"
    out = tmp_path / "ens"
    res = run("simulate", path, "-o", out, "--trials", "4", "--seed", "2")
    assert res.exit_code == 0, res.output
    with open(out / "rms.csv") as fh:
        header = next(csv.reader(fh))
    rms = np.loadtxt(out / "rms.csv", delimiter=",", skiprows=1)
    col = {name.split(" ")[0]: j for j, name in enumerate(header)}
    ft = display_factor("ft")
    with open(out / "errors_table.csv") as fh:
        rows = {r["quantity"]: r for r in csv.DictReader(fh)}
    north = rms[-1, col["dr_N"]] * display_factor(header[col["dr_N"]].split("[")[1][:-1]) / ft
    east = rms[-1, col["dr_E"]] * display_factor(header[col["dr_E"]].split("[")[1][:-1]) / ft
    assert float(rows["north position error"]["terminal"]) == pytest.approx(north, rel=1e-5)
    assert float(rows["radial position error"]["terminal"]) == pytest.approx(math.hypot(north, east), rel=1e-5)
    recorded = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(recorded[:, 0], rms[:, 0])
    truth = motion_of(load_scenario(path))[0].state(recorded[:, 0])
    np.testing.assert_allclose(recorded[:, 4:7], truth.velocity, atol=1e-12)


def test_without_plot_no_figure_is_written(tmp_path):
    out = tmp_path / "out"
    assert run("simulate", short_lab(tmp_path), "-o", out).exit_code == 0
    assert not list(out.glob("*.png"))


def test_the_figures_show_the_signed_errors_and_the_rms_beside_sigma():
    from micron_cov.output.plots import ensemble_figure, simulation_figure
    from micron_cov.states import nav_states

    sc = scenario_from_dict(lab_document())
    states = nav_states(sc.output_units)
    times = np.linspace(0.0, 60.0, 7)
    err = np.outer(np.linspace(-1.0, 1.0, 7), np.arange(1, 10)) * 1e-5
    fig = simulation_figure(times, err, states, "trial")
    lines = fig.axes[3].get_lines()
    np.testing.assert_allclose(lines[0].get_ydata(), err[:, 3] / display_factor(states[3].unit))
    assert fig.axes[3].get_title() == "north velocity error"
    fig2 = ensemble_figure(times, np.abs(err), states, "ens", sigma=2 * np.abs(err), trials=5)
    labels = [line.get_label() for line in fig2.axes[8].get_lines()]
    assert labels == ["RMS of 5 trials", "σ of propagate"]


# --- check ---------------------------------------------------------------------------------------
def test_check_reports_the_simulation_block(tmp_path):
    res = run("check", SCENARIOS / "vibration_case_7.yaml")
    assert res.exit_code == 0, res.output
    line = next(x for x in res.output.splitlines() if x.startswith("  simulation"))
    assert "TLF 64 Hz, FLF 64 Hz, SLF 16 Hz" in line
    assert "vibration 20 Hz, a_n,max 3 g, LMA 29.42 m" in res.output
    res = run("check", SCENARIOS / "high_roll_4a_perfect.yaml")
    assert "TLF 256 Hz, FLF 64 Hz, SLF 16 Hz (TLF/FLF 4, FLF/SLF 4)" in res.output and "no vibration" in res.output
    res = run("check", SCENARIOS / "lab_anaheim.yaml")
    assert res.exit_code == 0 and "simulation" not in res.output


# --- bad input -----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "block, key",
    [
        ({"tlf": "64 Hz", "flf": "8 Hz", "slf": "16 Hz"}, "simulation.flf"),
        (
            {"tlf": "16 Hz", "flf": "16 Hz", "slf": "16 Hz", "vibration": {"frequency": "10 Hz", "moment_arm": "1 m"}},
            "simulation.vibration.frequency",
        ),
    ],
)
def test_flf_below_slf_and_vibration_above_half_a_lowered_tlf_are_one_line(tmp_path, block, key):
    doc = lab_document()
    doc["simulation"] = block
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    res = run("simulate", path, "-o", out, "--plot")
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and "Traceback" not in res.output, res.output
    assert not out.exists()


# --- the shipped scenarios of the MESG variation and high roll rate studies -------------------------
@pytest.mark.parametrize("name", MESG_STUDY + HIGH_ROLL)
def test_study_scenario_carries_what_the_reports_runs_assume(name):
    text = (SCENARIOS / f"{name}.yaml").read_text()
    assert "AFAL-TR-75-66" in text and ("Table 2.2-1" in text or "Table 2.4-3" in text or "§2.4" in text)
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    assert sc.moving and sc.document["simulation"]["flf"] == "64 Hz" and sc.document["simulation"]["slf"] == "16 Hz"
    level = name.rsplit("_", 1)[-1] if name.startswith("high_roll") else name[len("mesg_study_") :]
    drift, aro = MESG_LEVELS[level]
    for k in ("mesg1", "mesg2"):
        np.testing.assert_allclose(sc.errors[f"{k}.bias_drift"], drift * DEG_PER_HR, rtol=1e-12)
        np.testing.assert_allclose(sc.errors[f"{k}.aro_scale_factor"], aro * 1e-3, rtol=1e-12)
    others = {key: s for key, s in sc.errors.items() if not key.startswith("mesg")}
    assert all(np.all(np.asarray(s) == 0) for s in others.values()), others  # perfect alignment, ideal instruments
    base = load_scenario(
        SCENARIOS / ("turn_5min.yaml" if name.startswith("mesg") else f"trajectory_{name.split('_')[2]}.yaml")
    )
    t = np.linspace(0.0, base.duration, 61)
    np.testing.assert_array_equal(sc.trajectory.state(t).velocity, base.trajectory.state(t).velocity)
    assert sc.output_units == {**{f"psi_{a}": "arcsec" for a in "NED"}, **{f"dv_{a}": "ft/s" for a in "NED"}} | {
        f"dr_{a}": "ft" for a in "NED"
    }


def study_trial(name, seed=1):
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    sim = sc.document["simulation"]
    rates = Rates(*(float(sim[k].split()[0]) for k in ("tlf", "flf", "slf")))
    return simulate(sc, draw_errors(sc, seed), rates=rates, noise_seed=np.random.SeedSequence(seed).spawn(1)[0])


def horizontal_ft(trial):
    """Largest horizontal position error over the run [ft]."""
    return float(np.max(np.hypot(trial.errors[:, 6], trial.errors[:, 7]))) / FT


@pytest.mark.slow
def test_high_roll_perfect_mesg_errors_are_tenths_of_a_foot_and_nominal_errors_larger():
    """Table 2.4-3: perfect MESGs leave the mechanization's own errors, a few tenths of a foot in 30 s."""
    perfect = study_trial("high_roll_4a_perfect")
    nominal = study_trial("high_roll_4a_nominal")
    assert 0.01 < horizontal_ft(perfect) < 0.5
    assert np.max(np.abs(perfect.errors[:, 3:5])) / FT < 0.05  # ft/s (the table: 2e-3 and 3e-3 terminal)
    assert horizontal_ft(nominal) > 2 * horizontal_ft(perfect)


@pytest.mark.slow
def test_study_scenarios_run_with_mechanization_errors_below_the_mesg_errors():
    """Every shipped study scenario runs; perfect MESGs stay well below nominal (§2.2: "less than 10%")."""
    trials = {name: study_trial(name) for name in MESG_STUDY + ["high_roll_4_perfect", "high_roll_4_nominal"]}
    for name, trial in trials.items():
        assert np.all(np.isfinite(trial.errors)), name
    assert horizontal_ft(trials["mesg_study_perfect"]) < 0.1 * horizontal_ft(trials["mesg_study_nominal"])
    assert horizontal_ft(trials["high_roll_4_perfect"]) < 0.5
    for level in ("calibration_only", "reduced_preload"):
        assert horizontal_ft(trials[f"mesg_study_{level}"]) > 10 * horizontal_ft(trials["mesg_study_perfect"])


# --- fixed signed error values: simulation.errors ----------------------------------------------------
FIXED = {
    "initial": {"psi": ["1 arcsec", "-2 arcsec", "3 arcmin"]},
    "mesg1": {"bias_drift": "-0.01 deg/hr"},
    "mesg2": {"aro_scale_factor": ["0.1 mrad", "-0.1 mrad", "0 mrad"]},
    "accelerometer": {"bias": ["-50 ug", "20 ug", "0 ug"], "random": ["10 ug", "-10 ug", "0 ug"]},
    "mass_unbalance": {"error": "-0.001 deg/hr/g"},
    "random_drift": "-0.002 deg/hr",
    "altimeter": {"bias": "-50 ft"},
}


def test_fixed_error_values_are_the_trials_signed_values(tmp_path):
    from micron_cov.mcsp import TrialErrors

    path = short_lab(tmp_path, {"tlf": "8 Hz", "flf": "8 Hz", "slf": "4 Hz", "errors": FIXED})
    out = tmp_path / "out"
    res = run("simulate", path, "-o", out, "--seed", "2")
    assert res.exit_code == 0, res.output
    ug, arcsec = 9.80665e-6, math.radians(1.0) / 3600.0
    want = TrialErrors(
        psi0=[arcsec, -2 * arcsec, 180 * arcsec],
        bias_drift1=[-0.01 * DEG_PER_HR] * 3,
        aro2=[1e-4, -1e-4, 0.0],
        acc_bias=[-50 * ug, 20 * ug, 0.0],
        acc_random=[10 * ug, -10 * ug, 0.0],
        mass_unbalance=-0.001 * DEG_PER_HR / 9.80665,
        random_drift=[-0.002 * DEG_PER_HR] * 3,
        alt_bias=-50 * FT,
    )
    sc = load_scenario(path)
    trial = simulate(sc, want, rates=Rates(8.0, 8.0, 4.0), noise_seed=np.random.SeedSequence(2).spawn(1)[0])
    data = np.loadtxt(out / "errors.csv", delimiter=",", skiprows=1)
    with open(out / "errors.csv") as fh:
        header = next(csv.reader(fh))
    scale = np.array([display_factor(h.split("[")[1].rstrip("]")) for h in header[1:]])
    np.testing.assert_allclose(data[:, 1:] * scale, trial.errors, rtol=1e-11, atol=1e-15)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["simulation"]["error_draw"].startswith("fixed")
    again = tmp_path / "again"  # the seed drives only the Markov noise now
    assert run("simulate", path, "-o", again, "--seed", "3").exit_code == 0
    other = np.loadtxt(again / "errors.csv", delimiter=",", skiprows=1)
    assert np.array_equal(other[0], data[0]) and not np.array_equal(other, data)
    check = run("check", path)
    assert "errors fixed by simulation.errors" in check.output
    assert "fixed mesg1.bias_drift" in check.output and "[-0.01, -0.01, -0.01] deg/hr" in check.output


def test_fixed_error_values_refuse_an_ensemble(tmp_path):
    path = short_lab(tmp_path, {"tlf": "8 Hz", "flf": "8 Hz", "slf": "4 Hz", "errors": FIXED})
    out = tmp_path / "out"
    res = run("simulate", path, "-o", out, "--trials", "4")
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and "--trials" in lines[0] and "simulation.errors" in lines[0]
    assert not out.exists()


@pytest.mark.parametrize(
    "errors, key",
    [
        ({"mesg1": {"bias_drift": "1 m"}}, "simulation.errors.mesg1.bias_drift"),
        ({"mesg3": {"bias_drift": "1 deg/hr"}}, "simulation.errors.mesg3"),
        ({"random_drift": {"sigma": "1 deg/hr"}}, "simulation.errors.random_drift"),
    ],
)
def test_bad_fixed_error_values_are_one_line(tmp_path, errors, key):
    doc = lab_document()
    doc["simulation"] = {"errors": errors}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    for command in ("simulate", "check"):
        out = tmp_path / "out"
        res = run(command, path, *(["-o", out] if command == "simulate" else []))
        assert res.exit_code == 2, res.output
        lines = res.output.strip().splitlines()
        assert len(lines) == 1 and key in lines[0], res.output
        assert not out.exists()


@pytest.mark.parametrize("damping", ["none", "altimeter"])
def test_the_vertical_channel_is_flown_as_the_scenario_damps_it(damping):
    # undamped: δr_D(t) = δr_D(0) cosh(t/τ_s), τ_s = √(r/2g) (the covariance model's closed form)
    from micron_cov.mcsp import TrialErrors

    doc = lab_document()
    doc["time"].update({"duration": "20 min", "step": "5 min"})
    doc["vertical_channel"] = {**doc.get("vertical_channel", {}), "damping": damping}
    sc = scenario_from_dict(doc)
    trial = simulate(sc, TrialErrors(dr0=[0.0, 0.0, 10.0]), rates=Rates(8.0, 8.0, 4.0))
    dr_d = trial.errors[:, NAVIGATION_STATES.index("dr_D")]
    r, g = sc.constants.earth_radius, float(motion_of(sc)[0].earth.gravity(sc.latitude, 0.0))
    cosh = 10.0 * np.cosh(trial.times / math.sqrt(r / (2.0 * g)))
    if damping == "none":
        np.testing.assert_allclose(dr_d, cosh, rtol=2e-3)
    else:
        assert np.all(np.abs(dr_d) < 12.0) and abs(dr_d[-1]) < 0.5 * cosh[-1]


def test_simulate_refuses_a_scenario_with_measurements(tmp_path):
    doc = lab_document()
    doc["measurements"] = [{"type": "position", "sigma": "30 m", "every": "10 min"}]
    path = tmp_path / "aided.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    res = run("simulate", path, "-o", out)
    lines = res.output.strip().splitlines()
    assert res.exit_code == 2 and len(lines) == 1 and "measurements" in lines[0] and "unaided" in lines[0]
    assert not out.exists()
