"""A truth-loop rate per trajectory segment (docs/mcsp.md, "Truth rate per segment").

The cases fly the first seconds of the 5-min turn compressed as in test_mcsp_free_rates.py (1 s
straight and level, the 2-s roll-in at 6.875 deg/s, 5 s of the 0.75 deg/s turn), each segment's
truth loop at the rate its ``tlf`` gives.
"""

import copy
import functools
from pathlib import Path

import numpy as np
import pytest
import yaml

from micron_cov.errors import ScenarioError
from micron_cov.mcsp import Rates, TrialErrors, draw_errors, free_rates, motion_of, simulate
from micron_cov.mcsp.compiled import use_kernels
from micron_cov.mcsp.ensemble import simulate_trials
from micron_cov.mcsp.sizing import free_block
from micron_cov.mcsp.truth_nodes import TruthNodes, truth_steps
from micron_cov.resources import simulate_estimate
from micron_cov.scenario.loader import scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
SEGMENTS = (
    {"duration": "1 s"},
    {"duration": "2 s", "roll_rate": "6.875 deg/s"},
    {"duration": "5 s", "heading_rate": "0.75 deg/s", "roll_rate": "0 deg/s"},
)


def turn_document(name="perfect", tlfs=(None, None, None), tlf="64 Hz"):
    """The compressed turn's document, ``simulation.tlf`` and each segment's ``tlf`` (None: absent)."""
    doc = yaml.safe_load((ROOT / "scenarios" / f"mesg_study_{name}.yaml").read_text())
    segments = copy.deepcopy(list(SEGMENTS))
    for seg, f in zip(segments, tlfs):
        if f is not None:
            seg["tlf"] = f
    doc["trajectory"]["segments"] = segments
    doc["simulation"] = {"tlf": tlf, "flf": "64 Hz", "slf": "16 Hz"}
    return doc


@functools.cache
def turn(name="perfect", tlfs=(None, None, None), tlf="64 Hz"):
    return scenario_from_dict(turn_document(name, tlfs, tlf), base_dir=ROOT / "scenarios")


def flown(sc, times, errors=None, seed=None):
    errors = TrialErrors() if errors is None else errors
    return simulate(sc, errors, times, rates=Rates(**sc.simulation.rates), noise_seed=seed).errors


def round_off(a, b):
    """Largest |a − b| of ψ, δv, δr over rows and axes."""
    return np.abs(a - b).reshape(-1, 3, 3).max(axis=(0, 2))


def test_the_key_is_read_per_segment_and_every_segment_without_it_takes_simulation_tlf():
    sc = turn(tlfs=(None, "1024 Hz", None))
    assert sc.simulation.truth_segments == ((0.0, 64.0), (1.0, 1024.0), (3.0, 64.0))
    assert Rates(**sc.simulation.rates).truth_segments == sc.simulation.truth_segments
    assert not Rates(**sc.simulation.rates).whole
    assert "truth_segments" not in turn().simulation.rates  # absent everywhere: the rates as before
    # the motion is the same with or without the key (the covariance commands fly it alike)
    t = np.linspace(0.0, 8.0, 17)
    assert np.array_equal(sc.trajectory.state(t).velocity, turn().trajectory.state(t).velocity)


@pytest.mark.parametrize(
    "value, message",
    [
        ("32 Hz", "expected at least simulation.flf (64 Hz), got 32 Hz"),
        ("-5 Hz", "expected a positive frequency"),
        ("3 m", "wrong unit"),
    ],
)
def test_a_bad_segment_tlf_names_its_key_path(value, message):
    doc = turn_document(tlfs=(None, None, value))
    with pytest.raises(ScenarioError, match=r"^trajectory\.segments\[2\]\.tlf: ") as err:
        scenario_from_dict(doc, base_dir=ROOT / "scenarios")
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_vibration_above_half_a_segments_tlf_is_refused_by_that_segments_key():
    doc = turn_document(tlfs=(None, "128 Hz", None), tlf="256 Hz")
    doc["simulation"]["vibration"] = {"frequency": "100 Hz", "max_normal_acceleration": "0.1 g"}
    with pytest.raises(ScenarioError, match=r"^trajectory\.segments\[1\]\.tlf: expected above twice"):
        scenario_from_dict(doc, base_dir=ROOT / "scenarios")


def test_truth_nodes_fall_on_every_boundary_each_segment_at_its_own_rate():
    """0.2 s at 64 Hz is 12.8 steps: 12 of 1/64 s and a last of 0.8/64 s, the boundary a node."""
    nodes = TruthNodes(((0.0, 64.0), (0.2, 1024.0), (0.3, 64.0)))
    t = nodes.times(0, 13 + 103 + 3)
    h = nodes.steps(0, 13 + 103 + 3)
    assert t[13] == 0.2 and abs(t[13 + 103] - 0.3) < 1e-16
    assert np.allclose(h[:12], 1 / 64, rtol=0, atol=1e-17) and abs(h[12] - 0.8 / 64) < 1e-15
    assert np.allclose(h[13:115], 1 / 1024, rtol=0, atol=1e-15) and abs(h[115] - 0.4 / 1024) < 1e-14
    assert np.allclose(np.cumsum(h), t[1:] - t[0], rtol=0, atol=1e-15)
    assert [nodes.node_at_or_after(x) for x in (0.0, 0.2, 0.2 + 1e-13, 0.25, 0.3 + 1 / 64)] == [0, 13, 13, 13 + 52, 117]


def test_sizing_counts_each_segments_truth_steps():
    """8 s: 1 s at 64 Hz, 2 s at 1024 Hz, 5 s at 64 Hz is 64 + 2048 + 320 truth steps, not 8 · 64 or 8 · 1024."""
    rates = Rates(**turn(tlfs=(None, "1024 Hz", None)).simulation.rates)
    assert truth_steps(rates, 8.0) == 64 + 2048 + 320
    assert truth_steps(Rates(64.0, 64.0, 16.0), 8.0) == 8.0 * 64  # without the key: duration · TLF, as before
    assert free_block(rates)[0] == 16  # slow steps a block holds: 1024 truth steps at the fastest segment's TLF
    estimate = simulate_estimate(8.0, rates.tlf, 1, 1, 1e6, truth_steps(rates, 8.0))
    assert "the TLF of each segment (2.43e+03 truth steps each)" in estimate.what


def test_a_truth_rate_per_segment_never_takes_the_compiled_kernels(monkeypatch):
    monkeypatch.setenv("MICRON_COV_KERNELS", "numba")
    assert not use_kernels(Rates(64.0, 64.0, 16.0, ((0.0, 64.0), (1.0, 64.0))), 10**9)
    assert use_kernels(Rates(64.0, 64.0, 16.0), 10**9)


@functools.cache
def _nominal_pair():
    """The nominal MESGs with Markov noise flown with each segment's tlf the scenario's, and without the key."""
    with_key, without = turn("nominal", ("64 Hz",) * 3), turn("nominal")
    e = [draw_errors(without, i) for i in range(2)]
    seeds = [np.random.SeedSequence(5, spawn_key=(i, 0)) for i in range(2)]
    times = np.array([0.0, 2.0, 4.0, 8.0])
    nested = flown(without, times, e[0], seeds[0])
    single = flown(with_key, times, e[0], seeds[0])
    many = simulate_trials(with_key, e, times, Rates(**with_key.simulation.rates), noise_seeds=seeds)
    return nested, single, many[0]


def test_segments_all_at_simulation_tlf_fly_as_the_run_without_the_key():
    """Nominal errors and Markov noise: the per-segment nodes are the nested loops' to round-off.

    Round-off: ψ 1e-13 rad, δv 1e-11 m/s, δr 5e-8 m (ECEF coordinates of 6.4e6 m hold 1e-9 m), as
    for the free driver on rates that nest (test_mcsp_free_rates.py); the ensemble's row likewise.
    """
    nested, single, row = _nominal_pair()
    assert np.max(np.abs(nested[:, 3:6])) > 1e-6  # the errors are there to be reproduced
    assert np.all(round_off(single, nested) < [1e-13, 1e-11, 5e-8])
    assert np.all(round_off(row, nested) < [1e-13, 1e-11, 5e-8])


@functools.cache
def _perfect(tlfs, tlf="64 Hz"):
    """δv (N, E, D) [m/s] of the error-free turn at 1, 3 and 8 s."""
    return flown(turn("perfect", tlfs, tlf), np.array([0.0, 1.0, 3.0, 8.0]))[1:, 3:6]


def test_a_fast_truth_loop_in_the_roll_in_gives_the_fast_runs_error_and_the_quiet_segments_lose_nothing():
    """Roll-in at 1024 Hz, the level second and the turn at 64: the all-1024 run's δv where it matters.

    Measured δv_N at 3 s (the roll-in's end): −1.3939e-8 (all 64), −7.6628e-9 (all 1024),
    −7.6628e-9 m/s (roll-in at 1024); δv_D 1.716e-5, 1.147e-5, 1.147e-5 m/s. The level first
    second at 64 Hz is the all-64 run's to round-off (3e-14 m/s; nested loops against the
    interpolating driver); at 8 s, after the 5-s turn at 64 Hz, δv stays within 0.5 % of the
    all-1024 run's distance from the all-64 run (δv_N 1.6093e-8 against 1.6121e-8 and 1.0370e-8).
    """
    low, high = _perfect((None, None, None)), _perfect((None, None, None), "1024 Hz")
    mix = _perfect((None, "1024 Hz", None))
    assert np.max(np.abs(mix[0] - low[0])) < 1e-13
    assert np.all(np.abs(low[1:] - high[1:]) > 1e-9)  # the TLF matters from the roll-in on
    assert np.all(np.abs(mix[1:] - high[1:]) < 0.01 * np.abs(low[1:] - high[1:]))


def test_a_block_holds_no_more_truth_steps_than_sizing_plans_across_short_last_steps(monkeypatch):
    steps = []
    original = free_rates.FreeTruthLoops.steps

    def counted(self, j0, n):
        steps.append(n)
        return original(self, j0, n)

    monkeypatch.setattr(free_rates.FreeTruthLoops, "steps", counted)
    rates = Rates(64.0, 64.0, 16.0, ((0.0, 64.0), (0.3, 1000.0), (0.7, 64.0), (1.1, 250.0)))  # 17 slow steps a block
    sc = turn(tlfs=(None, "1024 Hz", None))
    simulate(sc, TrialErrors(), [0.0, 3.0], rates)
    assert len(steps) > 1 and max(steps) <= free_block(rates)[1]


def test_each_truth_step_scales_the_markov_factors_and_the_noise_by_its_own_length():
    """1 s: 0.5 s at 64 Hz, 0.5 s at 1024 Hz (32 + 512 steps) of the free driver's truth loop alone.

    Without noise ∇_r decays as exp(−β t) at the last node whatever the steps (one h for all would
    give exp(−8.5 β)); a rate random walk of level K reaches variance K² t (one h of 1/64 s for all
    would give 8.5 K² t): 400 trials, the sample variance within 30 % (its σ is 7 %).
    """
    sc = turn()
    motion, C_MB = motion_of(sc)
    nodes = TruthNodes(((0.0, 64.0), (0.5, 1024.0)))
    T, beta = 400, np.full(3, 0.5)
    errors = free_rates.stack_errors([TrialErrors(acc_random=[1e-3, 0.0, 0.0])] * T)
    rngs = [np.random.default_rng(i) for i in range(T)]
    zero = np.zeros(3)
    truth = free_rates.FreeTruthLoops(
        motion, C_MB, (sc.gamma1, sc.gamma2), errors, 0.0, (zero, zero, beta, zero), rngs, 1 / 64, nodes=nodes
    )
    truth.walk = np.full(3, 1e-6)
    steps = truth.steps(0, 32 + 512)
    assert steps.t[-1] == 1.0
    assert np.allclose(truth.acc_r[:, 0], 1e-3 * np.exp(-0.5), rtol=1e-12, atol=0)
    variance = np.mean(truth.drift_w**2) / 1e-12
    assert 0.7 < variance < 1.3
