"""Loop rates that are not whole multiples of each other (docs/mcsp.md, "Free loop rates").

Most cases fly the first 8 s of the perfect-MESG 5-min turn, compressed (1 s straight and level,
the 2-s roll-in, 5 s of the 0.75 deg/s turn): with perfect instruments the navigation error is
the mechanization's alone, and the roll-in and turn give every loop a varying specific force
and attitude to sample.
"""

import dataclasses
import functools
from pathlib import Path

import numpy as np
import pytest
import yaml
from lab import lab_scenario

from micron_cov.errors import ScenarioError
from micron_cov.mcsp import Rates, TrialErrors, draw_errors, free_rates, simulate
from micron_cov.mcsp.ensemble import simulate_trials
from micron_cov.mcsp.free_rates import hermite
from micron_cov.mcsp.sizing import free_block
from micron_cov.scenario.loader import scenario_from_dict, simulation_rates
from micron_cov.scenario.spec import ImplementationSpec

ROOT = Path(__file__).resolve().parents[1]
TIMES = np.arange(0.0, 8.5, 1.0)
SEGMENTS = [
    {"duration": "1 s"},
    {"duration": "2 s", "roll_rate": "6.875 deg/s"},
    {"duration": "5 s", "heading_rate": "0.75 deg/s", "roll_rate": "0 deg/s"},
]


@functools.cache
def short_turn(name="perfect"):
    doc = yaml.safe_load((ROOT / "scenarios" / f"mesg_study_{name}.yaml").read_text())
    doc["trajectory"]["segments"] = SEGMENTS
    return scenario_from_dict(doc, base_dir=ROOT / "scenarios")


@functools.cache
def perfect(tlf, flf, slf):
    """Terminal δv_N, δv_E [m/s], δr_N, δr_E [m] of the error-free short turn."""
    return simulate(short_turn(), TrialErrors(), TIMES, rates=Rates(tlf, flf, slf)).errors[-1, [3, 4, 6, 7]]


def test_rates_need_not_be_whole_multiples():
    assert not Rates(100.0, 60.0, 16.0).whole and Rates(128.0, 64.0, 16.0).whole
    assert simulation_rates({"tlf": 100.0, "flf": 60.0, "slf": 16.0}) == {"tlf": 100.0, "flf": 60.0, "slf": 16.0}


@pytest.mark.parametrize(
    "block, key",
    [({"tlf": 50.0, "flf": 60.0}, "simulation.tlf"), ({"tlf": 100.0, "flf": 60.0, "slf": 64.0}, "simulation.flf")],
)
def test_a_loop_faster_than_the_one_it_samples_is_refused_by_key(block, key):
    with pytest.raises(ScenarioError, match=f"^{key}: expected at least") as err:
        simulation_rates(block)
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="expected at least"):
        Rates(**{"tlf": 64.0, "flf": 64.0, "slf": 16.0, **block})


def test_hermite_interpolant_is_fourth_order_and_exact_for_cubics():
    """Mid-step error of x = sin(1 + t) from its ends and slopes falls 16× per halving (h⁴ / 384 · max|x⁗|)."""

    def mid_error(h, x, dx):
        part, slope = hermite(np.array([0.5]), h, (x(h) - x(0.0))[None], dx(0.0)[None], dx(h)[None])
        return abs(part[0, 0] - (x(0.5 * h) - x(0.0))[0]), abs(slope[0, 0] - dx(0.5 * h)[0])

    def cubic(t):
        return np.array([2.0 * t**3 - t**2 + 3.0 * t, 0.0, 0.0])

    def dcubic(t):
        return np.array([6.0 * t**2 - 2.0 * t + 3.0, 0.0, 0.0])

    assert max(mid_error(0.7, cubic, dcubic)) < 1e-14  # round-off of values ~2
    errors = [
        mid_error(h, lambda t: np.full(3, np.sin(1.0 + t)), lambda t: np.full(3, np.cos(1.0 + t))) for h in (0.2, 0.1)
    ]
    assert errors[0][0] < 0.2**4 / 384 * 1.01
    assert 15.0 < errors[0][0] / errors[1][0] < 17.0


@functools.cache
def _nominal_pair(choice, rates):
    sc = short_turn("nominal")
    spec = ImplementationSpec(**dict(choice))
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, implementation=spec))
    e = draw_errors(sc, 1)
    nested = simulate(sc, e, TIMES[::4], rates=Rates(*rates), noise_seed=5).errors
    with pytest.MonkeyPatch.context() as patch:  # the free driver, on rates that nest
        patch.setattr(Rates, "whole", property(lambda self: False))
        free = simulate(sc, e, TIMES[::4], rates=Rates(*rates), noise_seed=5).errors
    return nested, free


@pytest.mark.parametrize(
    "choice",
    [
        (),
        (("integration", "euler"),),
        (("projection", "start"),),
        (("arithmetic", "float32"),),
        (("accelerometer_quantum", 0.003048),),
        (("readout_quantum", 1e-6),),
    ],
)
def test_the_free_driver_flies_whole_multiples_as_the_nested_loops(choice):
    """On nodes that nest, interpolation lands on the nodes: the nested loops' numbers to round-off.

    Nominal MESG errors with Markov noise, every implementation choice; TLF/FLF 2 and FLF/SLF 2.
    Round-off: ψ 1e-13 rad, δv 1e-11 m/s, δr 5e-8 m (ECEF coordinates of 6.4e6 m hold 1e-9 m).
    """
    nested, free = _nominal_pair(choice, (64.0, 32.0, 16.0))
    assert np.max(np.abs(nested)[:, 3:6]) > 1e-6  # the errors are there to be reproduced
    assert np.all(np.abs(free - nested).reshape(-1, 3, 3).max(axis=(0, 2)) < [1e-13, 1e-11, 5e-8])


def test_non_multiple_rates_fall_between_their_whole_neighbours():
    """TLF 100, FLF 60, SLF 16 beside 64/64/16 and 128/64/16: δr agrees to 0.1 % (the SLF's share), δv to 2×.

    Measured: δr_N −3.4171e-5, −3.4166e-5, −3.4176e-5 m; δv_N 1.70e-8, 1.47e-8, 1.04e-8 m/s.
    """
    free = perfect(100.0, 60.0, 16.0)
    for whole in (perfect(64.0, 64.0, 16.0), perfect(128.0, 64.0, 16.0)):
        assert np.all(np.abs(free[2:] / whole[2:] - 1.0) < 1e-3)
        assert np.all(np.abs(free[:2]) < 2.0 * np.abs(whole[:2]) + 1e-9)


def test_a_non_multiple_truth_rate_converges_at_the_trapezoid_order():
    """δv against TLF 2048 at FLF 64, SLF 16: 4× per doubling of a non-multiple TLF, and h_T² from TLF 128.

    Measured δv_E: 4.69e-9, 1.17e-9 m/s at TLF 100, 200; 2.86e-9 at TLF 128 (= 4.69e-9 (100/128)²):
    the interpolation adds nothing visible to the trapezoid's own error.
    """
    ref = perfect(2048.0, 64.0, 16.0)
    d = {t: np.abs(perfect(t, 64.0, 16.0) - ref)[:2] for t in (100.0, 128.0, 200.0)}
    assert np.all((3.6 < d[100.0] / d[200.0]) & (d[100.0] / d[200.0] < 4.4))
    assert np.all(np.abs(d[100.0] * (100.0 / 128.0) ** 2 / d[128.0] - 1.0) < 0.05)


def test_slow_nodes_between_fast_nodes_keep_the_slow_loops_h_squared_law():
    """FLF 240 Hz, SLF 16 (whole), 18 and 28 Hz (not): δr SLF² the same within 0.5 %.

    Measured: δr_N SLF² −8.7536e-3, −8.7550e-3, −8.7558e-3 m/s².
    """
    k = {s: perfect(240.0, 240.0, s)[2:] * s * s for s in (16.0, 18.0, 28.0)}
    for s in (18.0, 28.0):
        assert np.all(np.abs(k[s] / k[16.0] - 1.0) < 5e-3)


def test_non_multiple_rates_converge_at_second_order():
    """Every rate doubled (100/60/16 → 200/120/32 Hz): δv and δr fall 4× (measured 4.00, 4.00, 4.00, 4.00)."""
    ratio = perfect(100.0, 60.0, 16.0) / perfect(200.0, 120.0, 32.0)
    assert np.all((3.8 < ratio) & (ratio < 4.2))


def test_error_free_at_rest_stays_at_round_off():
    """The laboratory at rest, no errors, TLF 100, FLF 60, SLF 16: 20 s at the nested loops' round-off bounds."""
    trial = simulate(
        lab_scenario(model="exact", duration=20.0, step=10.0), TrialErrors(), [0.0, 10.0, 20.0], Rates(100, 60, 16)
    )
    peak = np.abs(trial.errors).reshape(3, 3, 3).max(axis=(0, 2))
    assert np.all(peak < [1e-12, 1e-7, 1e-6])


def test_the_ensemble_flies_each_trial_as_simulate_does():
    """Three drawn trials with Markov noise at TLF 100, FLF 60, SLF 16: each row its lone trial's to round-off.

    The lone trial sets up and records in scalar arithmetic, the ensemble element by element: ψ
    1e-15 rad, δv 1e-12 m/s, δr 1e-8 m (ECEF coordinates of 6.4e6 m hold 1e-9 m).
    """
    sc = short_turn("nominal")
    errors = [draw_errors(sc, i) for i in range(3)]
    seeds = [np.random.SeedSequence(9, spawn_key=(i, 0)) for i in range(3)]
    rates = Rates(100.0, 60.0, 16.0)
    many = simulate_trials(sc, errors, TIMES[::4], rates, noise_seeds=seeds)
    for i in range(3):
        one = simulate(sc, errors[i], TIMES[::4], rates, noise_seed=seeds[i]).errors
        assert np.all(np.abs(many[i] - one).reshape(-1, 3, 3).max(axis=(0, 2)) < [1e-15, 1e-12, 1e-8])


def test_a_block_never_holds_more_truth_steps_than_sizing_plans(monkeypatch):
    steps = []
    original = free_rates.FreeTruthLoops.steps

    def counted(self, j0, n):
        steps.append(n)
        return original(self, j0, n)

    monkeypatch.setattr(free_rates.FreeTruthLoops, "steps", counted)
    rates = Rates(250.0, 60.0, 16.0)  # 4 blocks of 4 slow steps
    simulate(lab_scenario(model="exact", duration=12.0, step=1.0), TrialErrors(), [0.0, 12.0], rates)
    assert len(steps) > 1 and max(steps) <= free_block(rates)[1]
