"""Budget and Monte Carlo along a trajectory, every source on, Markov ones included.

On a moving vehicle Φ and Q_k differ at every fine step. The budget gives each
Markov source its own Q_k per step (Magnus Van Loan with that source's density
alone; Q_k is linear in the density), so its contributions close exactly on
``propagate``; the sampler draws each step's noise with that step's own factor,
so its ensemble lies in its χ² band. Both run from the CLI on every shipped
moving scenario.
"""

from __future__ import annotations

import copy
import json
import pathlib

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from test_golden import DIRECT_SIMULATION  # the direct-simulation scenarios (tests/test_mcsp_outputs.py)

import micron_cov
from micron_cov import sources as src
from micron_cov.analysis.budget import error_budget
from micron_cov.analysis.montecarlo import monte_carlo, rms_band
from micron_cov.cli import main
from micron_cov.engine.factored import markov_noise
from micron_cov.engine.plan import stretches
from micron_cov.engine.runner import Run

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "scenarios"
MOVING = (
    "turn_5min",
    "trajectory_4",
    "trajectory_4a",
    "scorsby_lab",
    "yaw_rate_lab",
    "van_triangle",
    "flight_4h",
    "van_triangle_aided",
)
#: Closure of the budget on propagate, relative to each state's peak variance [-].
CLOSURE = 1e-9
FALSE_ALARM = 1e-3


def shortened(name, duration):
    """A shipped scenario cut to ``duration`` (a ``time.duration`` override)."""
    scenario = micron_cov.load_scenario(SCENARIOS / f"{name}.yaml")
    document = copy.deepcopy(scenario.document)
    document.setdefault("time", {})["duration"] = duration
    return micron_cov.scenario_from_dict(document, base_dir=SCENARIOS)


@pytest.fixture(scope="module")
def turn():
    """The 5-min turn up to 70 s: straight, the roll-in and 8 s of the 0.75 deg/s turn."""
    return shortened("turn_5min", "70 s")


@pytest.fixture(scope="module")
def turn_budget(turn):
    return error_budget(turn, check=True)


@pytest.mark.slow
def test_every_shipped_moving_scenario_is_listed():
    moving = {p.stem for p in SCENARIOS.glob("*.yaml") if micron_cov.load_scenario(p).moving}
    assert moving - set(DIRECT_SIMULATION) == set(MOVING)


def test_source_noise_sums_to_the_step_noise(turn):
    """Σ_j Q_k^j = Q_k at every fine step of a moving stretch (Q_k is linear in the density)."""
    run = Run(turn)
    seg = run.plan[0]
    tr = run.transitions(seg)
    assert tr.moving
    stretch = next(iter(stretches(seg.runs[0], (), run.tol)))
    s = run.idx
    b = run.model.markov_map(seg.C_ML)[s]
    markov = np.flatnonzero(run.mvar > 0)
    assert markov.size == src.N_REPORT_MARKOV  # the report's Markov sources (no IMU noise here)
    qcs = np.array([markov_noise(b[:, [j]], run.mvar[[j]], run.beta[[j]]) for j in markov])
    n = 0
    for (_, q), q_j in zip(tr.each_noise(stretch), tr.each_source_noise(stretch, qcs)):
        scale = np.sqrt(np.outer(np.diag(q), np.diag(q)))
        worst = np.max(np.abs(q_j.sum(axis=0) - q)[scale > 0] / scale[scale > 0])
        assert worst < 1e-12, worst
        assert np.all(np.diagonal(q_j, axis1=1, axis2=2) >= 0.0)
        n += 1
    assert n == stretch.fine_steps > 0


def test_budget_closes_along_a_turn(turn_budget):
    """Σ of all 35 sources' contributions = propagate's diagonal, Markov sources included."""
    assert turn_budget.closure() <= CLOSURE, turn_budget.closure()
    markov = [
        i for i, s in enumerate(turn_budget.sources) if s.name.startswith(("random_drift", "accelerometer.random"))
    ]
    assert len(markov) == src.N_REPORT_MARKOV
    assert np.all(turn_budget.variance[-1, markov].max(axis=1) > 0)  # every Markov source reaches the navigation errors


def test_budget_closes_along_a_scorsby_motion():
    """The Scorsby table motion (three axes oscillating), 3 min of 1-s steps, output every minute."""
    budget = error_budget(shortened("scorsby_lab", "3 min"), check=True)
    assert budget.closure() <= CLOSURE, budget.closure()
    assert budget.total[-1].min() > 0


@pytest.mark.parametrize("name", ["random_drift.N", "random_drift.D", "accelerometer.random.x", "mesg1.bias_drift.z"])
def test_budget_row_is_the_run_of_that_source_alone(turn, turn_budget, name):
    alone = micron_cov.propagate(turn, only=[name]).variance[:, :9]
    row = turn_budget.variance[:, turn_budget.names.index(name)]
    peak = alone.max(axis=0)
    assert np.all(peak > 0)
    assert np.max(np.abs(row - alone) / peak) <= CLOSURE


@pytest.fixture(scope="module")
def turn_ensemble(turn):
    return monte_carlo(turn, 2000, seed=11)


def test_monte_carlo_along_a_turn_is_inside_its_band(turn_ensemble):
    """All sources on: every (time, navigation state) ensemble RMS inside its family-wise χ² band."""
    mc = turn_ensemble
    names = [s.name for s in mc.states[:9]]
    level = mc.familywise_level(FALSE_ALARM, names)
    inside = mc.inside(level, names)
    assert inside.all(), f"{np.count_nonzero(~inside)} of {inside.size} points outside"
    assert mc.diagnostics["noise_rank"] > 0  # the Markov noise was sampled


def test_the_band_would_notice_a_wrong_covariance(turn_ensemble):
    """The same band around a σ 15 % too large (or too small) leaves points out: the check can fail."""
    mc = turn_ensemble
    level = mc.familywise_level(FALSE_ALARM)
    for factor in (0.85, 1.15):
        lo, hi = rms_band(factor * mc.cov_rms[1:, :9], mc.n_samples, level)
        assert not np.all((mc.rms[1:, :9] >= lo) & (mc.rms[1:, :9] <= hi)), factor


def test_monte_carlo_along_a_turn_is_chunk_independent(turn):
    """Blocks have their own streams: the chunk changes nothing, to the bit, with per-step noise factors."""
    short = shortened("turn_5min", "64 s")
    a = monte_carlo(short, 2000, seed=5, chunk=2000)
    b = monte_carlo(short, 2000, seed=5, chunk=1000)
    np.testing.assert_array_equal(a.rms, b.rms)
    np.testing.assert_array_equal(a.mean, b.mean)


def _short_copy(name, tmp_path):
    """A self-contained YAML copy of a shipped moving scenario, two output steps long."""
    scenario = micron_cov.load_scenario(SCENARIOS / f"{name}.yaml")
    document = copy.deepcopy(scenario.document)
    document.setdefault("time", {})["duration"] = f"{2 * (scenario.output_step or scenario.step):g} s"
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


@pytest.mark.slow
@pytest.mark.parametrize("name", MOVING)
def test_cli_budget_and_montecarlo_run_on_every_moving_scenario(name, tmp_path):
    path = _short_copy(name, tmp_path)
    res = CliRunner().invoke(main, ["budget", str(path), "-o", str(tmp_path / "b"), "-q"])
    assert res.exit_code == 0, res.output
    rows = (tmp_path / "b" / "budget.csv").read_text().splitlines()
    assert len(rows) >= 1 + 35
    markov = [r for r in rows if r.startswith(("random_drift.", "accelerometer.random."))]
    assert len(markov) == src.N_REPORT_MARKOV  # the Markov sources have their rows along the motion
    res = CliRunner().invoke(
        main, ["montecarlo", str(path), "-n", "50", "--seed", "3", "-o", str(tmp_path / "m"), "-q"]
    )
    assert res.exit_code == 0, res.output
    summary = json.loads((tmp_path / "m" / "summary.json").read_text())
    assert summary["n_samples"] == 50 and summary["model"] == "exact"
    assert summary["t_final_s"] == pytest.approx(micron_cov.load_scenario(path).duration)
