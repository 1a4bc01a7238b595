"""The navigation computer's implementation choices (docs/mcsp.md, "Implementation choices").

Every case flies the first 64 s of the perfect-MESG 5-min turn (scenarios/mesg_study_perfect.yaml:
straight and level, the 2-s roll-in, 2 s of the turn) with one choice changed: with perfect
instruments the navigation error is the mechanization's alone.
"""

import dataclasses
import functools
import math
from pathlib import Path

import numpy as np
import pytest

from micron_cov import load_scenario
from micron_cov.errors import ScenarioError
from micron_cov.mcsp import Rates, draw_errors, motion_of, simulate
from micron_cov.mcsp.ensemble import simulate_trials
from micron_cov.mcsp.implementation import count_pulses, mechanization_of, quantize_readouts, stored
from micron_cov.scenario.spec import ImplementationSpec

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "mesg_study_perfect.yaml"
TIMES = np.arange(0.0, 65.0, 1.0)
U32 = 2.0**-24  # float32's unit round-off


@functools.cache
def _scenario(**choices):
    sc = load_scenario(SCENARIO)
    spec = ImplementationSpec(**choices)
    return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, implementation=spec))


@functools.cache
def _run(slf=16.0, **choices):
    sc = _scenario(**choices)
    return simulate(sc, draw_errors(sc, 1), TIMES, rates=Rates(64.0, 64.0, slf)).errors


def _horizontal(x, block):
    return np.hypot(x[:, block], x[:, block + 1])


def _order(**choices):
    """(e16 − e32) / (e32 − e64) of the terminal horizontal position: 2^p for a scheme of order p."""
    e = {s: _run(s, **choices)[-1, 6:8] for s in (16.0, 32.0, 64.0)}
    return np.linalg.norm(e[16.0] - e[32.0]) / np.linalg.norm(e[32.0] - e[64.0])


def test_defaults_are_the_ideal_computer():
    sc = load_scenario(SCENARIO)
    assert sc.simulation.implementation == ImplementationSpec() and sc.simulation.implementation.ideal
    assert np.array_equal(_run(), simulate(sc, draw_errors(sc, 1), TIMES, rates=Rates(64.0, 64.0, 16.0)).errors)


def test_euler_is_first_order():
    # done-when of the issue: the ratio of SLF 16 to SLF 32 between 1.6 and 2.5 (measured 2.000)
    ratio = np.linalg.norm(_run(16.0, integration="euler")[-1, 6:8]) / np.linalg.norm(
        _run(32.0, integration="euler")[-1, 6:8]
    )
    assert 1.6 < ratio < 2.5
    assert _order(integration="euler") == pytest.approx(2.0, rel=0.05)
    # and it is the step, not the truth: euler is far above the midpoint scheme at the same rates
    assert np.linalg.norm(_run(16.0, integration="euler")[-1, 6:8]) > 1e3 * np.linalg.norm(_run(16.0)[-1, 6:8])


def test_midpoint_is_second_order():
    assert _order() == pytest.approx(4.0, rel=0.1)  # measured 3.78 (the TLF/FLF part is common to all three)


def test_start_projection_matches_its_closed_form():
    # Γc(t_k) Δv^M instead of the mean of both ends misses (h_F/2) ω × Δv per fast step: the
    # velocity error rate −(h_F/2) C_B^L (ω_IB^B × f^B); after the roll-in (13.75 deg in 2 s)
    # it has left 1.9e-2 m/s, the Schuler and Coriolis couplings < 0.1 % of that in 64 s
    d = _run(projection="start")[-1, 3:6] - _run()[-1, 3:6]
    motion = motion_of(_scenario())[0]
    n = 64 * 1024
    state = motion.state((np.arange(n) + 0.5) / 1024)
    force = np.einsum("nij,nj->ni", state.C_BL, np.cross(state.omega_ib_body, state.specific_force_body))
    predicted = -0.5 / 64.0 * force.sum(axis=0) / 1024
    assert np.linalg.norm(predicted[:2]) > 1e-2
    assert np.linalg.norm(d[:2] - predicted[:2]) < 1e-3 * np.linalg.norm(predicted[:2])


def test_float32_error_grows_as_its_round_off_predicts():
    # the stored C_N^E is rounded every slow step; its increment (the transport rate's turn) is
    # nearly constant, so each rounding errs alike and the position error grows linearly, by at
    # most √3 u R per step (u = 2^-24 of each direction cosine, R the earth's radius)
    f32, f64 = _run(arithmetic="float32"), _run()
    p32, p64 = _horizontal(f32, 6), _horizontal(f64, 6)
    assert p32[-1] > 10.0 * p64[-1]
    R = motion_of(_scenario())[0].earth.semi_major_axis
    per_step = np.diff(p32[32:]).mean() / 16.0  # m per slow step over the second half
    assert 0.05 * U32 * R < per_step < math.sqrt(3.0) * U32 * R  # measured 0.45 u R
    assert p32[-1] < math.sqrt(3.0) * U32 * R * 16.0 * TIMES[-1] * 1.05


def test_pulse_quantum_bounds_the_velocity_error():
    # pulses of q carried to the next sample: the integrated Δv^M lags by less than q per case
    # axis, so the velocity error from it stays below √3 q (and shows at that size)
    q = 0.001 * 0.3048
    d = _horizontal(_run(accelerometer_quantum=q) - _run(), 3)
    assert d.max() < math.sqrt(3.0) * q
    assert d.max() > 0.3 * q


def test_readout_resolution_misresolves_at_most_its_size():
    # each direction cosine within δ/2: Δv^S misresolved by at most (√3 δ/2) |f| per unit time
    delta = 5e-6
    d = _horizontal(_run(readout_quantum=delta) - _run(), 3)
    assert 1e-7 < d.max() < math.sqrt(3.0) * 0.5 * delta * 9.81 * TIMES[-1]


def test_kernels():
    counted, r = count_pulses(np.full((5, 3), 0.25), np.zeros(3), 1.0)
    assert np.array_equal(counted[:, 0], [0.0, 0.0, 0.0, 1.0, 0.0]) and np.allclose(r, 0.25)
    assert np.array_equal(quantize_readouts(np.array([0.26, -0.74, 1.0]), 0.5), [0.5, -0.5, 1.0])
    assert stored(1.0 + 2.0**-30, True) == 1.0 and stored(1.0 + 2.0**-30, False) == 1.0 + 2.0**-30
    m = mechanization_of(ImplementationSpec("euler", "start", "float32", 1e-3, 1e-6))
    assert (m.midpoint, m.average, m.float32, m.pulse, m.resolution) == (False, False, True, 1e-3, 1e-6)


def test_ensemble_honours_every_choice():
    # the vectorised path flies the same choices: its trial equals the single trial's to rounding
    choices = dict(
        integration="euler", projection="start", accelerometer_quantum=1e-4, readout_quantum=1e-6, arithmetic="float32"
    )
    sc = _scenario(**choices)
    times = TIMES[:9]
    one = simulate(sc, draw_errors(sc, 1), times, rates=Rates(64.0, 64.0, 16.0)).errors
    both = simulate_trials(sc, [draw_errors(sc, 1)] * 2, times, rates=Rates(64.0, 64.0, 16.0))
    assert np.array_equal(both[0], both[1])
    ideal = simulate(_scenario(), draw_errors(sc, 1), times, rates=Rates(64.0, 64.0, 16.0)).errors
    scale = np.abs(one - ideal).max(axis=0) + 1e-30
    assert np.all(np.abs(both[0] - one).max(axis=0) <= 1e-3 * scale + 1e-9)


BASE = """
name: t
model: exact
site: {latitude: "33 deg"}
attitude: {euler: {roll: "0 deg", pitch: "0 deg", heading: "0 deg"}}
rsa: {gamma1: [0, 0, -1], gamma2: [1, 0, 0]}
time: {duration: "10 s", step: "1 s"}
simulation:
"""


@pytest.mark.parametrize(
    "block, path",
    [
        ("  mechanization: {integration: rk4}", "simulation.mechanization.integration"),
        ("  mechanization: {projection: end}", "simulation.mechanization.projection"),
        ("  mechanization: {arithmetic: float16}", "simulation.mechanization.arithmetic"),
        ("  mechanization: {order: 2}", "simulation.mechanization.order"),
        ('  quantization: {accelerometer: "0.001 ft"}', "simulation.quantization.accelerometer"),
        ('  quantization: {accelerometer: "-1 ft/s"}', "simulation.quantization.accelerometer"),
        ('  quantization: {readout: "1 rad"}', "simulation.quantization.readout"),
        ('  quantization: {gyro: "1 urad"}', "simulation.quantization.gyro"),
    ],
)
def test_bad_keys_name_their_path(block, path, tmp_path):
    (tmp_path / "s.yaml").write_text(BASE + block + "\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "s.yaml")
    assert info.value.path == path


def test_keys_load_into_the_spec(tmp_path):
    text = BASE + (
        "  mechanization: {integration: euler, projection: start, arithmetic: float32}\n"
        '  quantization: {accelerometer: "0.001 ft/s", readout: "0.5 urad"}\n'
    )
    (tmp_path / "s.yaml").write_text(text)
    spec = load_scenario(tmp_path / "s.yaml").simulation.implementation
    assert spec == ImplementationSpec("euler", "start", "float32", pytest.approx(3.048e-4), pytest.approx(5e-7))
