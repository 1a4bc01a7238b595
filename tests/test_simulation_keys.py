"""The keys of how a trial starts and swings: ``simulation.start``, ``simulation.vibration.axis``
as a vector, ``simulation.vibration.phase`` and the magnitude-along-a-direction form of
``simulation.errors`` (docs/mcsp.md, "Sample inputs", "Vibration").

* ``start: rest`` differs from ``start: truth`` by the initial velocity only: on the pendulum
  of case 8 (error-free) the difference of the two error histories is ``−v(0)`` in velocity and
  ``−v(0) t`` in position, up to the Coriolis and Schuler terms of that velocity error over the
  2 s flown (closed form below);
* an axis vector is normalised: ``[2, 0, 0]`` flies the motion of ``x`` bit for bit;
* ``phase: 90 deg`` is the cosine swing: it starts at β_max, at rest.
"""

from __future__ import annotations

import functools
import math
import pathlib

import numpy as np
import pytest

from micron_cov.errors import ScenarioError
from micron_cov.mcsp import Rates, TrialErrors, motion_of, simulate
from micron_cov.mcsp.ensemble import simulate_trials
from micron_cov.mcsp.errors import fixed_errors
from micron_cov.scenario.loader import scenario_from_dict
from micron_cov.scenario.yaml_safe import read_yaml

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "scenarios"
G0 = 9.80665
EARTH_RATE = 7.292115e-5  # [rad/s]
RATES = Rates(tlf=64, flf=64, slf=16)


def doc_of(simulation, duration="2 s"):
    """The shipped vibration baseline (laboratory at rest, nominal errors) with a simulation block."""
    doc = read_yaml(SCENARIOS / "vibration_baseline.yaml")
    doc["time"]["duration"] = duration
    doc["time"]["step"] = "0.25 s"
    doc["simulation"] = {"tlf": "64 Hz", "flf": "64 Hz", "slf": "16 Hz", **simulation}
    return doc


def load(simulation, duration="2 s"):
    return scenario_from_dict(doc_of(simulation, duration), base_dir=SCENARIOS)


CASE_8 = {"frequency": "5 Hz", "max_normal_acceleration": "2 g"}


# --- refusals: one line naming the key ------------------------------------------------------
@pytest.mark.parametrize(
    "simulation, key",
    [
        ({"start": "moving"}, "simulation.start"),
        ({"start": 1}, "simulation.start"),
        ({"vibration": {**CASE_8, "axis": "w"}}, "simulation.vibration.axis"),
        ({"vibration": {**CASE_8, "axis": [0, 0, 0]}}, "simulation.vibration.axis"),
        ({"vibration": {**CASE_8, "axis": [1, 2]}}, "simulation.vibration.axis"),
        ({"vibration": {**CASE_8, "axis": [1, "a", 0]}}, "simulation.vibration.axis[1]"),
        ({"vibration": {**CASE_8, "axis": [1, 1, 0], "arm": "x"}}, "simulation.vibration.arm"),
        ({"vibration": {**CASE_8, "arm": [0, 0, 0]}}, "simulation.vibration.arm"),
        ({"vibration": {**CASE_8, "phase": "90"}}, "simulation.vibration.phase"),
        ({"vibration": {**CASE_8, "phase": "90 m"}}, "simulation.vibration.phase"),
        (
            {"errors": {"mesg1": {"bias_drift": {"magnitude": "0.01 deg/hr"}}}},
            "simulation.errors.mesg1.bias_drift.direction",
        ),
        (
            {"errors": {"mesg1": {"bias_drift": {"magnitude": "0.01 deg/hr", "direction": [0, 0, 0]}}}},
            "simulation.errors.mesg1.bias_drift.direction",
        ),
        (
            {"errors": {"mesg1": {"bias_drift": {"magnitude": "-1 deg/hr", "direction": [1, 0, 0]}}}},
            "simulation.errors.mesg1.bias_drift.magnitude",
        ),
        (
            {"errors": {"mesg1": {"bias_drift": {"size": "1 deg/hr", "direction": [1, 0, 0]}}}},
            "simulation.errors.mesg1.bias_drift.size",
        ),
        (
            {"errors": {"mesg1": {"bias_drift": {"magnitude": "1e9 deg/hr", "direction": [1, 0, 0]}}}},
            "simulation.errors.mesg1.bias_drift[0]",
        ),
    ],
)
def test_bad_values_are_refused_naming_the_key(simulation, key):
    with pytest.raises(ScenarioError) as err:
        load(simulation)
    assert err.value.path == key, str(err.value)


# --- simulation.errors: a magnitude along a direction -----------------------------------------
def test_magnitude_along_a_direction_is_that_vector():
    sc = load({"errors": {"mesg2": {"aro_scale_factor": {"magnitude": "0.3 mrad", "direction": [1, -2, 2]}}}})
    np.testing.assert_allclose(fixed_errors(sc).aro2, 1e-4 * np.array([1.0, -2.0, 2.0]), rtol=1e-15, atol=0)


# --- simulation.vibration.axis as a vector, and the phase -------------------------------------
@pytest.mark.parametrize("name, vector", [("x", [2, 0, 0]), ("y", [0, 0.5, 0])])
def test_axis_vector_is_normalised_and_equals_the_named_axis(name, vector):
    t = np.linspace(0.0, 2.0, 41)
    named = motion_of(load({"vibration": {**CASE_8, "axis": name}}))[0].state(t)
    given = motion_of(load({"vibration": {**CASE_8, "axis": vector}}))[0].state(t)
    for field in ("latitude", "longitude", "altitude", "velocity", "C_BL", "omega_ib_body", "specific_force"):
        assert np.array_equal(getattr(named, field), getattr(given, field)), field


def test_a_skew_axis_swings_about_that_axis():
    """Pivot [1, -1, 0] (a level line NW–SE), arm down: at β = 0 the case moves along n × arm, to the SW."""
    motion = motion_of(load({"vibration": {**CASE_8, "axis": [1, -1, 0]}}))[0]
    s = motion.state(np.array([0.0]))
    v = s.velocity[0]
    v_peak = 2 * G0 / (2 * math.pi * 5)  # a_n,max / ω_p at β = 0
    np.testing.assert_allclose(v, v_peak * np.array([-1.0, -1.0, 0.0]) / math.sqrt(2), atol=1e-9)


def test_phase_90_deg_is_the_cosine_swing():
    motion = motion_of(load({"vibration": {**CASE_8, "phase": "90 deg"}}))[0]
    t = np.linspace(0.0, 1.0, 101)
    beta, beta_dot, _ = motion.angle(t)
    w = 2 * math.pi * 5
    # sin(x + π/2) against cos x: round-off of x ≤ 31 rad, a few 1e-15 of the amplitude
    np.testing.assert_allclose(beta, motion.max_angle * np.cos(w * t), rtol=0, atol=1e-13 * motion.max_angle)
    np.testing.assert_allclose(
        beta_dot, -motion.max_angle * w * np.sin(w * t), rtol=0, atol=1e-13 * motion.max_angle * w
    )
    # starts at the largest angle, at rest (relative to the laboratory: only the earth's rate)
    assert np.linalg.norm(motion.state(np.array([0.0])).velocity) < 1e-9


# --- simulation.start: rest ------------------------------------------------------------------
@functools.cache
def _pendulum_trials():
    """Case 8's pendulum, error-free, 2 s: the navigator started from the truth and at rest."""
    out = {}
    for start in ("truth", "rest"):
        sc = load({"start": start, "vibration": CASE_8})
        trial = simulate(sc, TrialErrors(), rates=RATES)
        out[start] = (sc, trial.times, trial.errors)
    return out


def test_rest_start_differs_by_the_initial_velocity():
    """δv_rest − δv_truth = −v(0) and δr_rest − δr_truth = −v(0) t, to the Coriolis term.

    The navigator's error equations are linear in the velocity error; the difference of the two
    runs is the free response to δv(0) = −v(0) (0.624 m/s east): over t = 2 s the Coriolis term
    2Ω × δv changes it by at most 2 Ω |v(0)| t = 1.8e-4 m/s (velocity) and Ω |v(0)| t² = 1.8e-4 m
    (position); gravity and Schuler terms are (t/84 min)² smaller. The tolerance, 3e-4, is above
    both and a thousandth of what it checks.
    """
    runs = _pendulum_trials()
    sc, t, truth = runs["truth"]
    rest = runs["rest"][2]
    v0 = motion_of(sc)[0].state(np.array([0.0])).velocity[0]
    assert np.linalg.norm(v0) == pytest.approx(2 * G0 / (2 * math.pi * 5), rel=1e-9)
    diff = rest - truth
    np.testing.assert_allclose(diff[:, 3:6], -np.broadcast_to(v0, (len(t), 3)), rtol=0, atol=3e-4)
    np.testing.assert_allclose(diff[:, 6:9], -np.outer(t, v0), rtol=0, atol=3e-4)
    assert np.abs(diff[:, :3]).max() < 1e-12  # the attitude does not depend on the start velocity


def test_rest_start_ensemble_equals_the_single_trial():
    sc, _, _ = _pendulum_trials()["rest"]
    single = _pendulum_trials()["rest"][2]
    batch = simulate_trials(sc, [TrialErrors()], rates=RATES)[0]
    # the two arrangements differ by round-off: ψ of unit vectors, δr of ECEF positions of 6.4e6 m
    tol = np.repeat([1e-12, 1e-10, 1e-8], 3)  # [rad, m/s, m]
    assert np.all(np.abs(batch - single) <= tol)
    assert np.abs(single[:, 4]).max() > 0.6  # the rest start's −v(0) east is there


def test_truth_start_is_the_default():
    assert load({}).simulation.start == "truth"
    assert load({"start": "rest"}).simulation.start == "rest"
