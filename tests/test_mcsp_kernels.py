"""The compiled MCSP loops against the numpy reference path (docs/mcsp.md, "Speed").

Each case flies a few seconds of a scenario twice, ``MICRON_COV_KERNELS=numba`` and ``=numpy``:
the kernels follow the vectorised path operation by operation, so the signed errors agree to
1e-12 of each state's peak (what the kernels may differ by: the libm transcendental functions
against numpy's, and sums of exact zeros the numpy path skips). The first test in a fresh clone
compiles the kernels (~20 s, once; later runs load them from numba's cache).
"""

import dataclasses
import functools
from pathlib import Path

import numpy as np
import pytest

from micron_cov import load_scenario
from micron_cov.mcsp import Rates, draw_errors, simulate, simulate_ensemble
from micron_cov.mcsp.compiled import KERNELS_VARIABLE, use_kernels
from micron_cov.mcsp.ensemble import simulate_trials
from micron_cov.scenario.spec import ImplementationSpec

ROOT = Path(__file__).resolve().parents[1] / "scenarios"
RATES = Rates(64.0, 64.0, 16.0)
TIMES = np.arange(0.0, 6.25, 0.25)  # across no boundary: 6 s of straight flight …
TURN_TIMES = np.arange(60.0, 64.25, 0.25)  # … and the 2-s roll-in (boundaries at 60 s and 62 s)


@functools.cache
def _scenario(name, start="truth", **choices):
    sc = load_scenario(ROOT / name)
    spec = ImplementationSpec(**choices)
    return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, implementation=spec, start=start))


def _trials(monkeypatch, path, sc, times, rates=RATES, noise=True, n=2):
    monkeypatch.setenv(KERNELS_VARIABLE, path)
    errs = [draw_errors(sc, i) for i in range(n)]
    seeds = [np.random.SeedSequence(7, spawn_key=(i, 0)) for i in range(n)] if noise else None
    return simulate_trials(sc, errs, times, rates, noise_seeds=seeds)


def _agree(a, b, rel=1e-12):
    peak = np.abs(b).max(axis=(0, 1))
    assert np.all(np.abs(a - b).max(axis=(0, 1)) <= rel * peak), np.abs(a - b).max(axis=(0, 1)) / peak


@pytest.mark.parametrize(
    "choices",
    [
        {},
        {"integration": "euler"},
        {"projection": "start"},
        {"arithmetic": "float32"},
        {"accelerometer_quantum": 1e-4},
        {"readout_quantum": 1e-6},
    ],
    ids=["ideal", "euler", "start", "float32", "pulses", "readouts"],
)
def test_kernels_fly_the_implementation_choices_as_numpy(monkeypatch, choices):
    sc = _scenario("turn_5min.yaml", **choices)
    times = np.concatenate([TIMES, TURN_TIMES])
    _agree(_trials(monkeypatch, "numba", sc, times), _trials(monkeypatch, "numpy", sc, times))


def test_kernels_fly_white_noise_and_rest_start_as_numpy(monkeypatch):
    # ARW and VRW drawn per trial in the numpy path's order; the navigator started at rest
    sc = _scenario("lab_anaheim_imu_noise.yaml", start="rest")
    _agree(_trials(monkeypatch, "numba", sc, TIMES), _trials(monkeypatch, "numpy", sc, TIMES))


@functools.cache
def _every_process():
    # lab_anaheim's random drift and random accelerometer error with both bias instabilities beside
    # them (correlation times of their own), a rate random walk and white noise: the seven streams
    sc = load_scenario(ROOT / "lab_anaheim.yaml")
    noise = load_scenario(ROOT / "lab_anaheim_imu_noise.yaml")
    keys = ("bias_instability.gyro", "bias_instability.accelerometer", "angle_random_walk", "velocity_random_walk")
    errors = {**sc.errors, **{k: noise.errors[k] for k in keys}, "rate_random_walk": np.full(3, 1e-8)}
    taus = {**sc.correlation_times, "bias_instability.gyro": np.full(3, 1200.0)}
    taus["bias_instability.accelerometer"] = np.full(3, 300.0)
    return dataclasses.replace(sc, errors=errors, correlation_times=taus)


def test_kernels_fly_both_markov_processes_of_each_sensor_as_numpy(monkeypatch):
    # ε_r and ε_bi (and ε_w) summed in L, ∇_r and ∇_bi in M, each with its own start and stream
    sc = _every_process()
    e = draw_errors(sc, 0)
    assert np.all(e.drift_bi != 0) and np.all(e.acc_bi != 0) and np.all(e.random_drift != 0)
    _agree(_trials(monkeypatch, "numba", sc, TIMES), _trials(monkeypatch, "numpy", sc, TIMES))
    _agree(_trials(monkeypatch, "numba", sc, TIMES, noise=False), _trials(monkeypatch, "numpy", sc, TIMES, noise=False))
    # one trial draws in simulate()'s order (every Markov process it runs, its own blocks) on both paths
    one = []
    for path in ("numba", "numpy"):
        monkeypatch.setenv(KERNELS_VARIABLE, path)
        one.append(simulate(sc, e, TIMES, rates=RATES, noise_seed=3).errors[None])
    _agree(*one)


def test_kernels_fly_vibration_as_numpy(monkeypatch):
    # vibration case 1: 120 Hz coning of the case, TLF 256 Hz (the motion's state, numpy, feeds both)
    sc = _scenario("vibration_case_1.yaml")
    rates, times = Rates(256.0, 64.0, 16.0), np.arange(0.0, 2.25, 0.25)
    _agree(_trials(monkeypatch, "numba", sc, times, rates), _trials(monkeypatch, "numpy", sc, times, rates))


def test_kernels_carry_the_noise_across_truth_blocks_as_numpy(monkeypatch):
    # 130 s at TLF 8 Hz: 1040 truth steps, past the first block of 1024 (sizing.TRUTH_BLOCK), so
    # the second block's noise is drawn into the buffer the first one used (compiled.NoiseSchedule)
    sc = _scenario("lab_anaheim.yaml")
    rates, times = Rates(8.0, 8.0, 2.0), np.arange(0.0, 131.0, 10.0)
    _agree(_trials(monkeypatch, "numba", sc, times, rates), _trials(monkeypatch, "numpy", sc, times, rates))


def test_one_trial_on_the_kernels_is_the_batch_path_of_one(monkeypatch):
    # simulate() is the batch formulation of one trial on either path (mcsp/loops.py, its own noise
    # order and blocks): the kernels' trial is simulate_trials' of one, and the numpy simulate()'s
    sc = _scenario("turn_5min.yaml")
    monkeypatch.setenv(KERNELS_VARIABLE, "numba")
    one = simulate(sc, draw_errors(sc, 0), TURN_TIMES, rates=RATES).errors
    assert np.array_equal(one, _trials(monkeypatch, "numba", sc, TURN_TIMES, noise=False, n=1)[0])
    monkeypatch.setenv(KERNELS_VARIABLE, "numpy")
    _agree(one[None], simulate(sc, draw_errors(sc, 0), TURN_TIMES, rates=RATES).errors[None])


def test_ensemble_on_the_kernels_is_identical_across_chunks(monkeypatch):
    sc = _scenario("turn_5min.yaml")
    monkeypatch.setenv(KERNELS_VARIABLE, "numba")
    a = simulate_ensemble(sc, 3, 3, TIMES, rates=RATES, chunk=1, keep=True)
    b = simulate_ensemble(sc, 3, 3, TIMES, rates=RATES, chunk=3, keep=True)
    assert np.array_equal(a.errors, b.errors) and np.array_equal(a.rms, b.rms)


def test_the_switch(monkeypatch):
    monkeypatch.setenv(KERNELS_VARIABLE, "numpy")
    assert not use_kernels(RATES, 10**9)
    monkeypatch.setenv(KERNELS_VARIABLE, "numba")
    assert use_kernels(RATES, 1)
    monkeypatch.setenv(KERNELS_VARIABLE, "auto")
    assert use_kernels(RATES, 10**6) and not use_kernels(RATES, 100)  # short runs stay in numpy
    monkeypatch.setenv(KERNELS_VARIABLE, "fortran")
    with pytest.raises(ValueError, match=KERNELS_VARIABLE):
        use_kernels(RATES, 1)
