"""Ensembles of the direct simulation (docs/mcsp.md, "Ensembles").

Vectorised over trials: the N-trial run equals N single trials to round-off, is bit-identical
whatever the chunk of trials, draws each trial from its own seeded stream, refuses what would
not fit in memory; with small errors its RMS lies in the χ² band of the covariance.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from lab import lab_document
from test_mcsp import at_rest, on_turn

from micron_cov.analysis.montecarlo import rms_band
from micron_cov.analysis.propagate import propagate
from micron_cov.cli import main
from micron_cov.errors import ResourceError
from micron_cov.mcsp import Rates, draw_errors, simulate, simulate_ensemble, simulate_trials, trial_seed
from micron_cov.mcsp.sizing import check_ensemble_fits
from micron_cov.scenario.loader import scenario_from_dict

DEG_PER_HR = math.radians(1.0) / 3600.0
#: Small constant errors (1σ, SI): the mechanization stays linear in them.
SMALL = {
    "initial.psi": [2e-4, 2e-4, 5e-4],
    "initial.velocity": [0.1, 0.1, 0.05],
    "initial.position": [30.0, 30.0, 10.0],
    "mesg1.bias_drift": [0.01 * DEG_PER_HR] * 3,
    "mesg2.bias_drift": [0.01 * DEG_PER_HR] * 3,
    "mesg1.aro_scale_factor": [1e-5] * 3,
    "mesg2.aro_scale_factor": [1e-5] * 3,
    "mass_unbalance.error": [0.01 * DEG_PER_HR / 9.80665],
    "accelerometer.bias": [1e-4] * 3,
    "accelerometer.scale_factor": [1e-4] * 3,
    "altimeter.bias": [10.0],
}
FAST = Rates(8.0, 8.0, 4.0)


def short_turn(duration=20.0, step=5.0, **errors):
    sc = on_turn(errors=dict(SMALL, **errors), step=step)
    return sc, np.arange(0.0, duration + step / 2, step)


def test_vectorised_trials_equal_single_trials():
    # simulate() flies its trial through the same loops (mcsp/loops.py): without noise, its own
    # blocks change nothing, so each trial is bit-identical to the trial flown beside others
    sc, times = short_turn()
    errs = [draw_errors(sc, trial_seed(5, i)) for i in range(3)]
    together = simulate_trials(sc, errs, times, rates=FAST)
    for e, got in zip(errs, together):
        alone = simulate(sc, e, times, rates=FAST).errors
        assert np.array_equal(got, alone) and np.all(np.abs(alone).max(axis=0) > 0)


def test_results_are_bit_identical_whatever_the_chunk():
    sc, times = short_turn(**{"random_drift": [0.01 * DEG_PER_HR] * 3, "accelerometer.random": [1e-4] * 3})
    runs = [simulate_ensemble(sc, 11, 5, times, rates=FAST, chunk=c, keep=True) for c in (1, 2, 5)]
    for r in runs[1:]:
        assert np.array_equal(r.errors, runs[0].errors) and np.array_equal(r.rms, runs[0].rms)
    assert np.array_equal(runs[0].rms, np.sqrt(np.mean(runs[0].errors ** 2, axis=0)))
    assert len({r.chunk for r in runs}) == 3


def test_a_trials_draw_does_not_depend_on_the_ensemble_size():
    sc, times = short_turn()
    small = simulate_ensemble(sc, 4, 2, times, rates=FAST, keep=True)
    large = simulate_ensemble(sc, 4, 4, times, rates=FAST, keep=True, chunk=3)
    assert np.array_equal(small.errors, large.errors[:2])
    assert not np.array_equal(large.errors[2], large.errors[3])  # trials differ
    other = simulate_ensemble(sc, 5, 2, times, rates=FAST, keep=True)
    assert not np.array_equal(other.errors, small.errors)  # the seed matters


def test_an_ensemble_that_would_not_fit_is_refused_before_it_runs():
    with pytest.raises(ResourceError, match=r"at most \d+ trials would fit") as info:
        check_ensemble_fits(1001, 10000, 1, FAST, keep=True, available=1 << 23)
    fit = int(str(info.value).split("at most ")[1].split()[0])
    assert fit >= 1
    check_ensemble_fits(1001, fit, 1, FAST, keep=True, available=1 << 23)  # what it says would fit does
    with pytest.raises(ResourceError):
        check_ensemble_fits(1001, fit + 1, 1, FAST, keep=True, available=1 << 23)
    with pytest.raises(ResourceError, match="not even one trial"):
        check_ensemble_fits(101, 10, 1, FAST, available=1000)
    with pytest.raises(ResourceError, match="a chunk of at most"):
        check_ensemble_fits(101, 1000, 1000, FAST, available=1 << 27)
    check_ensemble_fits(101, 1000, 10, FAST, available=1 << 27)  # a smaller chunk fits
    sc, times = short_turn()
    with pytest.raises(ResourceError):
        simulate_ensemble(sc, 0, 3, times, rates=FAST, keep=True, available=1000)


# --------------------------------------------------------------------------------------------
# The command
# --------------------------------------------------------------------------------------------


def short_lab(tmp_path):
    doc = lab_document()
    doc["time"] = {"duration": "1 min", "step": "30 s"}
    doc["simulation"] = {"tlf": "8 Hz", "flf": "8 Hz", "slf": "4 Hz"}
    scenario_from_dict(doc)
    path = tmp_path / "lab.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def run(*args, env=None):
    return CliRunner().invoke(main, [str(a) for a in args], env=env)


def test_trials_write_the_rms_over_trials_and_a_summary(tmp_path):
    path, out = short_lab(tmp_path), tmp_path / "out"
    res = run("simulate", path, "-o", out, "--seed", "2", "--trials", "3")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [
        ".micron-cov.json",
        "errors_table.csv",
        "rms.csv",
        "summary.json",
        "trajectory.csv",
    ]
    prop = tmp_path / "prop"
    assert run("propagate", path, "-o", prop).exit_code == 0
    header = next(csv.reader((prop / "rms.csv").read_text().splitlines()))
    rows = list(csv.reader((out / "rms.csv").read_text().splitlines()))
    assert rows[0] == header[:10]
    data = np.array(rows[1:], float)
    assert np.array_equal(data[:, 0], [0.0, 30.0, 60.0]) and np.all(data[:, 1:] >= 0)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 3 and summary["seed"] == 2
    from micron_cov import load_scenario

    ens = simulate_ensemble(load_scenario(path), 2, 3, rates=FAST)
    assert summary["terminal_rms_si"] == {n: float(v) for n, v in zip(summary["terminal_rms_si"], ens.rms[-1])}
    again = tmp_path / "again"
    assert run("simulate", path, "-o", again, "--seed", "2", "--trials", "3").exit_code == 0
    assert (again / "rms.csv").read_bytes() == (out / "rms.csv").read_bytes()


@pytest.mark.parametrize("trials", ["0", "-2", "two", "1.5"])
def test_a_bad_trial_count_is_one_line(tmp_path, trials):
    out = tmp_path / "out"
    res = run("simulate", short_lab(tmp_path), "-o", out, "--trials", trials)
    assert res.exit_code == 2 and "--trials" in res.output and len(res.output.strip().splitlines()) == 1
    assert not out.exists()


def test_trials_that_would_not_fit_are_refused_and_nothing_is_written(tmp_path):
    out = tmp_path / "out"
    res = run("simulate", short_lab(tmp_path), "-o", out, "--trials", "50", env={"MICRON_COV_MEMORY": "1000"})
    assert res.exit_code == 2 and "--trials" in res.output and len(res.output.strip().splitlines()) == 1
    assert not out.exists()


# --------------------------------------------------------------------------------------------
# The Monte Carlo check of the covariance with the nonlinear mechanization
# --------------------------------------------------------------------------------------------

N_TRIALS = 200
FALSE_ALARM = 1e-3


def chi2_check(scenario, rates):
    """Ensemble RMS against propagate's √diag P: inside the familywise band; 1.3 σ or σ/1.3 outside."""
    times = scenario.output_times()
    ens = simulate_ensemble(scenario, 2027, N_TRIALS, times, rates=rates, redundant_axis_gain=None)
    cov = propagate(scenario, model="exact")
    assert np.allclose(cov.times, times)
    sigma = cov.rms[:, :9]
    level = 1.0 - FALSE_ALARM / sigma.size  # Bonferroni over every (time, state) point
    lo, hi = rms_band(sigma, N_TRIALS, level)
    tol = 1e-6 * sigma.max(axis=0)  # states whose σ is zero at t = 0
    inside = (ens.rms >= lo - tol) & (ens.rms <= hi + tol)
    ratio = ens.rms / np.where(sigma > 0, sigma, 1.0)
    for wrong in (1.3, 1.0 / 1.3):  # the check can fail: a covariance off by 30 % is caught
        wlo, whi = rms_band(wrong * sigma, N_TRIALS, level)
        assert not np.all((ens.rms >= wlo - tol) & (ens.rms <= whi + tol))
    return inside, ratio[1:], level


@pytest.mark.slow
def test_ensemble_rms_sits_in_the_chi2_band_of_the_covariance_at_rest():
    sc = at_rest(600.0, errors=SMALL, step=30.0)
    inside, ratio, level = chi2_check(sc, Rates(4.0, 4.0, 4.0))
    assert inside.all(), (np.argwhere(~inside), ratio)


@pytest.mark.slow
def test_ensemble_rms_sits_in_the_chi2_band_of_the_covariance_on_a_turn():
    sc = on_turn(errors=SMALL, step=10.0)  # the 300-s turn: straight, 180° right, straight, 90° left
    inside, ratio, level = chi2_check(sc, Rates(16.0, 16.0, 16.0))
    assert inside.all(), (np.argwhere(~inside), ratio)


#: The two Markov sources alone (1σ, SI; every constant zero), so that they set the covariance the
#: check holds the ensemble to; correlated over a fraction of the run.
MARKOV = {"random_drift": [0.05 * DEG_PER_HR] * 3, "accelerometer.random": [3e-4] * 3}
MARKOV_TIMES = {"tau_drift": 300.0, "tau_acc": 120.0}  # [s]


@pytest.mark.slow
def test_ensemble_rms_sits_in_the_chi2_band_with_the_markov_sources_at_rest():
    """The Markov sources driven along every trial (seeded per trial) against the covariance.

    Random drift and accelerometer random error, first-order Markov, drawn at their steady-state σ
    at t = 0 and driven by exact discrete noise at the TLF; 200 trials, 10 min at 4 Hz. Every
    (time, state) point lies in the band at the Bonferroni level 1 − 1e-3/K: the probability
    that a correct covariance fails the check anywhere (its false-alarm rate) is at most 1e-3;
    a covariance 30 % off is caught.
    """
    sc = at_rest(600.0, errors=MARKOV, step=30.0, **MARKOV_TIMES)
    inside, ratio, level = chi2_check(sc, Rates(4.0, 4.0, 4.0))
    assert inside.all(), (np.argwhere(~inside), ratio)


@pytest.mark.slow
def test_ensemble_rms_sits_in_the_chi2_band_with_the_markov_sources_on_a_turn():
    """As at rest, along the 300-s turn at 16 Hz (false-alarm rate at most 1e-3 over the whole check)."""
    sc = on_turn(errors=MARKOV, step=10.0, **MARKOV_TIMES)
    inside, ratio, level = chi2_check(sc, Rates(16.0, 16.0, 16.0))
    assert inside.all(), (np.argwhere(~inside), ratio)


# --- progress over trials and simulated time; the timed probe ---------------------------------
def test_progress_follows_every_chunk_through_its_time_and_leaves_the_rms_alone():
    """5 trials in chunks of 2 on a 20-s turn: ``flown`` is called for chunks (0, 2), (2, 4), (4, 5)
    in order, each time non-decreasing and the last 20 s; ``progress`` once per chunk; the RMS is
    bit-identical to the run without callbacks."""
    sc, times = short_turn()
    calls, chunks = [], []
    with_bar = simulate_ensemble(
        sc, 4, 5, times, rates=FAST, chunk=2, progress=lambda: chunks.append(1), flown=lambda *a: calls.append(a)
    )
    plain = simulate_ensemble(sc, 4, 5, times, rates=FAST, chunk=2)
    assert np.array_equal(with_bar.rms, plain.rms)
    assert len(chunks) == 3
    seen = list(dict.fromkeys((a, b) for a, b, _ in calls))
    assert seen == [(0, 2), (2, 4), (4, 5)], seen
    for span in seen:
        ts = [t for a, b, t in calls if (a, b) == span]
        assert np.all(np.diff(ts) >= 0) and ts[-1] == pytest.approx(20.0, abs=1e-9), (span, ts)


def test_the_probe_flies_at_most_its_truth_steps_and_scales_to_the_run(monkeypatch):
    """The probe of a 20-s turn at FAST rates (2 truth steps per slow step) flies the run's first
    whole slow steps, at most PROBE_TRUTH_STEPS truth steps and never past the run; its estimate
    is chunks · setup + steps · (chunks · per_chunk + trials · per_trial), exactly."""
    from micron_cov.mcsp import probe

    monkeypatch.setenv("MICRON_COV_KERNELS", "numpy")  # no warm-up flight (tests/test_kernel_choice.py)
    sc, _ = short_turn()
    flights = []
    real = probe.simulate_trials

    def counted(scenario, errors, times, *args, **kwargs):
        flights.append((len(errors), float(np.asarray(times)[-1])))
        return real(scenario, errors, times, *args, **kwargs)

    monkeypatch.setattr(probe, "simulate_trials", counted)
    monkeypatch.setattr(probe, "PROBE_TRUTH_STEPS", 16)  # 8 slow steps of 0.25 s: 2 s of the turn
    cost = probe.probe_cost(sc, FAST, chunk=4, trials=10)
    assert flights == [(4, 0.0), (1, 2.0), (4, 2.0)], flights  # setup, one trial, a chunk of 4
    assert cost.per_chunk >= 0 and cost.per_trial >= 0 and cost.setup >= 0
    steps = 20.0 * FAST.tlf
    assert cost.seconds(steps, 10, 4) == pytest.approx(
        3 * cost.setup + steps * (3 * cost.per_chunk + 10 * cost.per_trial), rel=1e-12
    )
    flights.clear()
    monkeypatch.setattr(probe, "PROBE_TRUTH_STEPS", 10**6)  # more than the run: the run's length at most
    probe.probe_cost(dataclasses.replace(sc, duration=5.0), FAST, chunk=4, trials=10)
    assert max(t for _, t in flights) == pytest.approx(5.0)
    monkeypatch.setattr(probe, "PROBE_TRUTH_STEPS", 1)  # less than one slow step: nothing to time
    assert probe.probe_cost(sc, FAST, chunk=4, trials=10) is None
