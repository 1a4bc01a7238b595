"""The MCSP: direct simulation of the MICRON mechanization (micron_cov.mcsp, docs/mcsp.md).

Checked against what it was not written from: its own convergence with the loop step (no
errors: second order), the linear exact model's deterministic response Φ(t) x0 at rest and
along a turn (halving every error divides the residual by 4), the at-rest ECEF navigator of
micron_cov.validation.mechanization, and the command's file contract.

``python tests/test_mcsp.py`` prints the measured numbers quoted in docs/mcsp.md.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import json
import math

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from lab import lab_document, lab_scenario
from test_strapdown import C_MB, turn

from micron_cov.cli import main
from micron_cov.errors import ScenarioError
from micron_cov.mcsp import Rates, TrialErrors, draw_errors, raw_constants, simulate, simulate_trials
from micron_cov.mcsp.simulate import DEFAULT_REDUNDANT_AXIS_GAIN
from micron_cov.models.exact import Exact
from micron_cov.scenario.loader import scenario_from_dict, simulation_rates
from micron_cov.validation import mechanization as mech

DEG_PER_HR = math.radians(1.0) / 3600.0
BLOCKS = (slice(0, 3), slice(3, 6), slice(6, 9))

#: One error class at a time, well above the mechanization's floor.
CLASSES = {
    "psi": TrialErrors(psi0=[1e-3, -1e-3, 3e-3]),
    "dv": TrialErrors(dv0=[1.0, -1.0, 0.5]),
    "dr": TrialErrors(dr0=[500.0, -500.0, 200.0]),
    "acc_bias": TrialErrors(acc_bias=[1e-2, -1e-2, 5e-3]),
    "scale": TrialErrors(acc_scale=[1e-3, -1e-3, 5e-4]),
    "drift": TrialErrors(
        bias_drift1=[5 * DEG_PER_HR, -5 * DEG_PER_HR, 10 * DEG_PER_HR],
        bias_drift2=[-4 * DEG_PER_HR, 6 * DEG_PER_HR, 3 * DEG_PER_HR],
    ),
    "aro": TrialErrors(aro1=[1e-3, -2e-3, 1e-3], aro2=[-1e-3, 1e-3, 2e-3]),
    "mass_unbalance": TrialErrors(mass_unbalance=5 * DEG_PER_HR / 9.8),
    "altimeter": TrialErrors(alt_bias=300.0),
}
#: Classes whose ψ the linear model drives (the others leave ψ at the mechanization's floor).
PSI_CLASSES = ("drift", "mass_unbalance", "acc_bias")
#: ψ residual [rad] below which a ratio means nothing (the mechanization's own ψ error is ~1e-13 rad).
PSI_FLOOR = 1e-11


def on_turn(**overrides):
    """The laboratory's instruments along the 300-s turn of tests/test_strapdown.py."""
    motion = turn()
    lab = lab_scenario(model="exact", **overrides)
    return dataclasses.replace(
        lab, trajectory=motion, earth=motion.earth, C_MB=np.asarray(C_MB, float), moving=True, duration=motion.duration
    )


def at_rest(duration, **overrides):
    """The laboratory case, shortened."""
    return lab_scenario(model="exact", duration=duration, **overrides)


def block_max(x):
    """max |x| over time per block (ψ, δv, δr): shape (..., 3)."""
    return np.stack([np.abs(x[..., s]).max(axis=-1).max(axis=-1) for s in BLOCKS], axis=-1)


def linear_response(scenario, errors, times):
    """Φ(t, 0) x0 of the exact model for each set of errors: (n, nt, 9)."""
    model = Exact(scenario)
    C = None if scenario.moving else scenario.C_ML
    out = []
    for e in errors:
        x = model.initial_map(C, 0.0) @ raw_constants(e)
        rows = [x[:9].copy()]
        for a, b in zip(times[:-1], times[1:]):
            x = model.transition(C, a, b - a) @ x
            rows.append(x[:9].copy())
        out.append(np.array(rows))
    return np.array(out)


def responses(scenario, times, rates, classes=CLASSES):
    """Φ x0 of every class (n, nt, 9) and the trials: error-free, every class at full, then at half size."""
    lin = linear_response(scenario, classes.values(), times)
    # every trial of the check flown together (the ensemble equals single trials to round-off:
    # tests/test_mcsp_ensemble.py); trial 0 is error-free
    cases = [TrialErrors()] + [e for e in classes.values()] + [e.scaled(0.5) for e in classes.values()]
    runs = simulate_trials(scenario, cases, times, rates=rates, redundant_axis_gain=None)
    return lin, runs


def residuals(lin, runs, every=1):
    """Residual |trial − error-free trial − Φ x0| per class and block, full and half size; the linear peaks.

    ``every``: take every k-th output time only.
    """
    lin, runs = lin[:, ::every], runs[:, ::every]
    zero, k = runs[0], len(lin)
    full = [block_max(runs[1 + j] - zero - l) for j, l in enumerate(lin)]
    half = [block_max(runs[1 + k + j] - zero - 0.5 * l) for j, l in enumerate(lin)]
    return np.array(full), np.array(half), block_max(lin)


def halving(scenario, times, rates, classes=CLASSES):
    """Residual |trial − error-free trial − Φ x0| per class and block, full and half size; the linear peaks."""
    return residuals(*responses(scenario, times, rates, classes))


@functools.cache
def laboratory_at_rest():
    """:func:`responses` of every class on the laboratory (P_g as shipped), 10 min at 16 Hz, every 30 s.

    One simulation serves the second-order check and the mass-unbalance check below.
    """
    lin, runs = responses(at_rest(600.0), np.arange(0.0, 601.0, 30.0), Rates(16.0, 16.0, 16.0))
    lin.flags.writeable = runs.flags.writeable = False
    return lin, runs


def assert_second_order(full, half, peak, classes=CLASSES, tol=0.15):
    """δv, δr of every class, ψ of the ψ classes: ratio 4, residual below 2 % of the peak (measured ≤ 0.96 %)."""
    names = list(classes)
    ratio = full[:, 1:] / half[:, 1:]
    assert np.all(np.abs(ratio - 4.0) < tol), dict(zip(names, ratio.round(3)))
    assert np.all(full[:, 1:] < 2e-2 * peak[:, 1:])
    for name in PSI_CLASSES:
        if name in names:
            i = names.index(name)
            assert full[i, 0] < max(2e-2 * peak[i, 0], PSI_FLOOR)
            if full[i, 0] > PSI_FLOOR:  # above the mechanization's ψ floor, the residual is second order
                assert abs(full[i, 0] / half[i, 0] - 4.0) < tol, (name, full[i, 0] / half[i, 0])


# --------------------------------------------------------------------------------------------
# Loop frequencies
# --------------------------------------------------------------------------------------------


def test_rates_must_be_ordered():
    """TLF ≥ FLF ≥ SLF; ratios need not be whole (tests/test_mcsp_free_rates.py flies them)."""
    assert Rates().truth_per_fast == 1 and Rates().fast_per_slow == 4 and Rates().whole
    assert not Rates(tlf=48.0, flf=32.0, slf=16.0).whole and not Rates(tlf=96.0, flf=24.0, slf=16.0).whole
    with pytest.raises(ValueError, match="^tlf"):
        Rates(tlf=32.0, flf=64.0, slf=16.0)
    with pytest.raises(ValueError, match="^flf"):
        Rates(tlf=96.0, flf=8.0, slf=16.0)
    assert simulation_rates({}) == {"tlf": 64.0, "flf": 64.0, "slf": 16.0}
    with pytest.raises(ScenarioError, match="simulation.tlf"):
        simulation_rates({"tlf": 32.0})
    assert simulation_rates({"tlf": 120.0, "flf": 40.0}) == {"tlf": 120.0, "flf": 40.0, "slf": 16.0}


# --------------------------------------------------------------------------------------------
# No errors: the mechanization's own error and its order
# --------------------------------------------------------------------------------------------


def test_error_free_at_rest_stays_at_round_off():
    """At rest the S-frame integration is exact up to the step: 2 min at the default rates, |δv| < 1e-7 m/s."""
    sc = at_rest(120.0)
    trial = simulate(sc, TrialErrors(), np.arange(0.0, 121.0, 30.0))
    assert trial.errors.shape == (5, 9)
    assert np.all(block_max(trial.errors) < [1e-12, 1e-7, 1e-6])


@pytest.mark.slow
def test_error_free_turn_falls_as_the_square_of_the_step():
    """Along the turn, the mechanization's own δv and δr fall 4× per halving of every loop step (second order).

    Measured: δv 5.5e-3, 1.4e-3, 3.4e-4 m/s and δr 1.14, 0.28, 0.071 m at 4, 8, 16 Hz (all loops equal).
    """
    sc = on_turn()
    times = np.arange(0.0, 300.1, 10.0)
    peaks = [block_max(simulate(sc, TrialErrors(), times, rates=Rates(f, f, f)).errors) for f in (4.0, 8.0, 16.0)]
    peaks = np.array(peaks)
    ratios = peaks[:-1, 1:] / peaks[1:, 1:]
    assert np.all(np.abs(ratios - 4.0) < 0.1), ratios
    assert peaks[-1, 1] < 1e-3 and peaks[-1, 2] < 0.1


# --------------------------------------------------------------------------------------------
# Small errors: the linear exact model's response, to second order
# --------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_second_order_agreement_with_the_exact_model_at_rest():
    """The laboratory (P_g as shipped, so δP_g and the P_g ∇ coupling are in), 10 min at 16 Hz: ratios 3.996-4.015.

    The ARO class runs with P_g = 0 (see the next test); measured 3.96 in δv and δr.
    """
    times = np.arange(0.0, 601.0, 30.0)
    classes = {k: v for k, v in CLASSES.items() if k != "aro"}
    rows = [list(CLASSES).index(k) for k in classes]
    assert_second_order(*(x[rows] for x in residuals(*laboratory_at_rest())), classes)
    aro = {"aro": CLASSES["aro"]}
    assert_second_order(
        *halving(at_rest(600.0, mass_unbalance_coefficient=0.0), times, Rates(16.0, 16.0, 16.0), aro), aro
    )


@pytest.mark.slow
def test_mass_unbalance_compensation_sees_the_aro_error():
    """A first-order term the exact model leaves out: the computer compensates P_g with the *resolved* f̂,
    which carries the ARO error J δC, so ψ̇ gains P_g J δC. With P_g as shipped the ARO class's ψ
    residual halves with the errors (ratio 2, first order) where the linear ψ is zero.
    """
    aro = [list(CLASSES).index("aro")]
    full, half, peak = (x[aro] for x in residuals(*laboratory_at_rest(), every=2))  # every 60 s
    assert peak[0, 0] == 0.0 and full[0, 0] > 1e-9
    assert abs(full[0, 0] / half[0, 0] - 2.0) < 0.01


@pytest.mark.slow
def test_second_order_agreement_with_the_exact_model_on_a_turn():
    """The 300-s turn with the case skewed in the body, at 16 Hz (P_g = 0): ratios 3.89-4.05 (measured)."""
    sc = on_turn(mass_unbalance_coefficient=0.0)
    full, half, peak = halving(sc, np.arange(0.0, 300.1, 10.0), Rates(16.0, 16.0, 16.0))
    assert_second_order(full, half, peak, tol=0.2)


@pytest.mark.slow
def test_redundant_axis_loop_lags_its_fixed_point_by_one_step_order():
    """Appendix C's loop (k_c = 1) against its exact fixed point on the turn: the difference halves with the step."""
    sc = on_turn()
    times = np.arange(0.0, 300.1, 10.0)
    e = CLASSES["aro"]
    lag = []
    for f in (8.0, 16.0):
        r = Rates(f, f, f)
        a = simulate(sc, e, times, rates=r, redundant_axis_gain=None).errors
        b = simulate(sc, e, times, rates=r, redundant_axis_gain=1.0).errors
        lag.append(block_max(a - b))
    ratio = lag[0][1:] / lag[1][1:]
    assert np.all(np.abs(ratio - 2.0) < 0.1), ratio
    assert DEFAULT_REDUNDANT_AXIS_GAIN == 1.0  # b at 16 Hz is the default run
    assert lag[1][1] < 1e-3 * np.abs(b[:, 3:6]).max()


# --------------------------------------------------------------------------------------------
# At rest against the nonlinear ECEF navigator
# --------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_stationary_run_agrees_with_the_ecef_navigator():
    """Same injected errors, 30 min: the two nonlinear navigators differ by the MCSP's O(h²) only.

    Measured relative to each block's peak: δv 5.5e-7, δr 1.6e-7 at 4 Hz, ×1/4 at 8 Hz; ψ 1.1e-12 rad (1.9e-9).
    """
    sc = at_rest(1800.0, mass_unbalance_coefficient=0.0)
    case = mech.ErrorCase(
        psi0=[2e-4, -1e-4, 5e-4],
        dv0=[0.3, -0.2, 0.1],
        dr0=[100.0, -50.0, 20.0],
        drift=[0.01 * DEG_PER_HR, -0.02 * DEG_PER_HR, 0.01 * DEG_PER_HR],
        acc_bias=[1e-4, -2e-4, 5e-5],
        alt_bias=30.0,
    )
    times = np.arange(0.0, 1801.0, 60.0)
    ref = mech.navigate(sc, [case], times, step=2.0)[0]
    d = sc.C_ML.T @ case.drift  # common drift of both rotors, case frame
    te = TrialErrors(
        psi0=case.psi0,
        dv0=case.dv0,
        dr0=case.dr0,
        bias_drift1=d,
        bias_drift2=d,
        acc_bias=case.acc_bias,
        alt_bias=case.alt_bias,
    )
    diffs = [block_max(simulate(sc, te, times, rates=Rates(f, f, f)).errors - ref) for f in (4.0, 8.0)]
    peak = block_max(ref)
    assert np.all(diffs[0][1:] < 1e-6 * peak[1:]) and diffs[0][0] < 1e-8 * peak[0]
    assert np.all(np.abs(diffs[0][1:] / diffs[1][1:] - 4.0) < 0.2)


# --------------------------------------------------------------------------------------------
# Draws and determinism
# --------------------------------------------------------------------------------------------


def test_draws_are_seeded_and_scaled_by_sigma():
    sc = at_rest(60.0)
    a, b, c = draw_errors(sc, 5), draw_errors(sc, 5), draw_errors(sc, 6)
    assert np.array_equal(raw_constants(a), raw_constants(b))
    assert not np.array_equal(raw_constants(a), raw_constants(c))
    quiet = lab_scenario(model="exact", errors={"initial.psi": [1e-4, 0.0, 0.0]})
    d = draw_errors(quiet, 1)
    assert d.psi0[0] != 0.0 and np.all(d.psi0[1:] == 0.0) and np.all(d.acc_bias == 0.0)


def test_markov_noise_is_seeded():
    """Random drift driven at the TLF: equal seeds, equal histories; another seed, another history."""
    sc = lab_scenario(model="exact", duration=60.0, errors={"random_drift": [1e-6, 1e-6, 1e-6]}, tau_drift=600.0)
    times = np.arange(0.0, 61.0, 30.0)
    r = Rates(4.0, 4.0, 4.0)
    e = TrialErrors()
    a = simulate(sc, e, times, rates=r, noise_seed=1).errors
    assert np.array_equal(a, simulate(sc, e, times, rates=r, noise_seed=1).errors)
    assert not np.allclose(a[-1, :3], simulate(sc, e, times, rates=r, noise_seed=2).errors[-1, :3])
    assert np.abs(a[-1, :3]).max() > 1e-6  # the driven drift reached ψ


def test_output_times_off_the_slow_grid_are_refused():
    with pytest.raises(ValueError, match="slow-loop step"):
        simulate(at_rest(60.0), TrialErrors(), [0.0, 0.1], rates=Rates(4.0, 4.0, 4.0))


# --------------------------------------------------------------------------------------------
# The command
# --------------------------------------------------------------------------------------------


def short_lab(tmp_path, minutes=2, simulation=None):
    doc = lab_document()
    doc["time"] = {"duration": f"{minutes} min", "step": "30 s"}
    if simulation is not None:
        doc["simulation"] = simulation
    scenario_from_dict(doc)  # the document is valid (or raises before a file is written)
    path = tmp_path / "lab.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_simulate_writes_signed_errors_and_a_summary(tmp_path):
    path = short_lab(tmp_path, simulation={"tlf": "8 Hz", "flf": "8 Hz", "slf": "4 Hz"})
    out = tmp_path / "out"
    res = run("simulate", path, "-o", out, "--seed", "3")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [
        ".micron-cov.json",
        "errors.csv",
        "errors_table.csv",
        "summary.json",
        "trajectory.csv",
    ]  # the last two: tests/test_mcsp_outputs.py
    rows = list(csv.reader((out / "errors.csv").read_text().splitlines()))
    assert rows[0] == [
        "t [s]",
        "psi_N [arcsec]",
        "psi_E [arcsec]",
        "psi_D [arcsec]",
        "dv_N [kts]",
        "dv_E [kts]",
        "dv_D [ft/s]",
        "dr_N [nm]",
        "dr_E [nm]",
        "dr_D [ft]",
    ]
    data = np.array(rows[1:], float)
    assert np.array_equal(data[:, 0], [0.0, 30.0, 60.0, 90.0, 120.0])
    assert np.any(data[:, 1:] < 0) and np.any(data[:, 1:] > 0)  # signed, not RMS
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rates_hz"] == {"tlf": 8.0, "flf": 8.0, "slf": 4.0} and summary["seed"] == 3
    assert summary["max_abs_error_si"]["dr_N"] >= abs(summary["terminal_error_si"]["dr_N"])
    again = tmp_path / "again"
    assert run("simulate", path, "-o", again, "--seed", "3").exit_code == 0
    assert (again / "errors.csv").read_bytes() == (out / "errors.csv").read_bytes()


@pytest.mark.parametrize(
    "block, key",
    [
        ({"tlf": "50 Hz", "flf": "60 Hz", "slf": "16 Hz"}, "simulation.tlf"),
        ({"tlf": "32 Hz", "flf": "64 Hz", "slf": "16 Hz"}, "simulation.tlf"),
        ({"tlf": "100 Hz", "flf": "60 Hz", "slf": "64 Hz"}, "simulation.flf"),
        ({"slf": "0 Hz"}, "simulation.slf"),
        ({"slf": 16}, "simulation.slf"),  # a frequency has a unit
        ({"tlf": "64 s"}, "simulation.tlf"),
        ({"slow": "16 Hz"}, "simulation.slow"),
    ],
)
def test_bad_simulation_block_is_one_line_and_writes_nothing(tmp_path, block, key):
    doc = lab_document()
    doc["simulation"] = block
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    res = run("simulate", path, "-o", out)
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and key in lines[0], res.output
    assert not out.exists()


def test_a_trial_count_below_one_is_refused(tmp_path):
    out = tmp_path / "out"
    res = run("simulate", short_lab(tmp_path), "-o", out, "--trials", "0")
    assert res.exit_code == 2 and "--trials" in res.output and len(res.output.strip().splitlines()) == 1
    assert not out.exists()


def test_output_step_off_the_slow_grid_is_refused(tmp_path):
    doc = lab_document()
    doc["time"] = {"duration": "1 min", "step": "0.1 s"}
    path = tmp_path / "lab.yaml"
    path.write_text(yaml.safe_dump(doc))
    res = run("simulate", path, "-o", tmp_path / "out")
    assert res.exit_code == 2 and "time.step" in res.output
    assert not (tmp_path / "out").exists()


def _print_measurements():  # pragma: no cover - the numbers of docs/mcsp.md
    times = np.arange(0.0, 300.1, 10.0)
    sc = on_turn(mass_unbalance_coefficient=0.0)
    for f in (4.0, 8.0, 16.0):
        print("error-free turn", f, "Hz:", block_max(simulate(sc, TrialErrors(), times, rates=Rates(f, f, f)).errors))
    for name, scen, t in (("rest", at_rest(600.0), np.arange(0.0, 601.0, 30.0)), ("turn", sc, times)):
        full, half, peak = halving(scen, t, Rates(16.0, 16.0, 16.0))
        for k, a, b, p in zip(CLASSES, full, half, peak):
            print(f"{name:4s} {k:15s} ratio {np.round(a / b, 3)}  residual/peak {a / np.maximum(p, 1e-300)}")


if __name__ == "__main__":  # pragma: no cover
    _print_measurements()
