"""IMU noise as datasheets give it: angle, velocity and rate random walk, bias instability.

Closed forms of the covariance (Van Loan's Q_k is exact for white noise, so they hold to
round-off), the Allan deviation of each model against its textbook curve, Monte Carlo and the
MCSP against the covariance, and the Allan helper recovering the levels of a record it made.
``python tests/test_imu_noise.py`` prints the numbers.
"""

from __future__ import annotations

import copy
import functools
import math
import pathlib

import numpy as np
import pytest

from micron_cov import load_scenario, propagate
from micron_cov.analysis import allan
from micron_cov.analysis.budget import error_budget
from micron_cov.analysis.montecarlo import monte_carlo, rms_band
from micron_cov.errors import ScenarioError
from micron_cov.models import build_model
from micron_cov.output.plots.allan import plot_allan
from micron_cov.scenario.allan_file import read_allan_csv
from micron_cov.scenario.loader import scenario_from_dict
from micron_cov.sources import BIAS_INSTABILITY_SIGMA, FLICKER_FLOOR, MARKOV_ADEV_PEAK
from micron_cov.units import parse_quantity

HERE = pathlib.Path(__file__).resolve().parent
SHIPPED = HERE.parent / "scenarios" / "lab_anaheim_imu_noise.yaml"
FLIGHT = HERE.parent / "scenarios" / "flight_4h.yaml"
DEG, HR = math.pi / 180.0, 3600.0
R, G = 6378137.0, 9.80665
WS = math.sqrt(G / R)
NO_EARTH_RATE = "1e-13 rad/s"  # Ω must be positive; (Ωt)² ~ 1e-18 of every closed form
C_ML = [[0.816, -0.408, -0.408], [0, -0.707, 0.707], [-0.577, -0.577, -0.577]]


def lab(errors, duration="3 hr", step="60 s", model="micron45", earth_rate=None, events=None):
    doc = {
        "name": "imu_noise",
        "model": model,
        "site": {"latitude": "33.835 deg"},
        "attitude": {"C_ML": C_ML},
        "rsa": {"gamma1": [0, 0, -1], "gamma2": [1, 0, 0]},
        "time": {"duration": duration, "step": step},
        "errors": errors,
    }
    if earth_rate is not None:
        doc["constants"] = {"earth_rate": earth_rate}
    if events is not None:
        doc["events"] = copy.deepcopy(events)
    return scenario_from_dict(doc)


@pytest.mark.parametrize(
    "text, kind, si",
    [
        ("0.002 deg/sqrt(hr)", "angle_random_walk", 0.002 * DEG / 60.0),
        ("0.002 deg/√hr", "angle_random_walk", 0.002 * DEG / 60.0),
        ("0.002 deg/hr^0.5", "angle_random_walk", 0.002 * DEG / 60.0),
        ("0.002 deg/rt-hr", "angle_random_walk", 0.002 * DEG / 60.0),
        ("0.12 deg/hr/sqrt(Hz)", "angle_random_walk", 0.002 * DEG / 60.0),
        ("10 ug/sqrt(Hz)", "velocity_random_walk", 10e-6 * G),
        ("10 µg/√Hz", "velocity_random_walk", 10e-6 * G),
        ("0.01 m/s/√hr", "velocity_random_walk", 0.01 / 60.0),
        ("0.01 ft/s/sqrt(hr)", "velocity_random_walk", 0.01 * 0.3048 / 60.0),
        ("1e-4 deg/hr/sqrt(hr)", "rate_random_walk", 1e-4 * DEG / HR / 60.0),
        ("1e-4 deg/hr/√hr", "rate_random_walk", 1e-4 * DEG / HR / 60.0),
    ],
)
def test_datasheet_units_are_converted_by_the_units_layer(text, kind, si):
    assert parse_quantity(text, kind, "k") == pytest.approx(si, rel=1e-14)


def test_a_wrong_unit_names_the_key():
    with pytest.raises(ScenarioError, match="errors.angle_random_walk.*wrong unit"):
        lab({"angle_random_walk": "0.002 deg/hr"})


# --- closed forms (Ω = 0: one Schuler loop per horizontal channel) -----------------------------


def _schuler(t):
    return np.sin(2 * WS * t) / (4 * WS)


def test_velocity_random_walk_grows_as_vrw_sqrt_t_then_schuler():
    n = 10e-6 * G  # 10 µg/√Hz
    res = propagate(lab({"velocity_random_walk": "10 ug/sqrt(Hz)"}, earth_rate=NO_EARTH_RATE, step="30 s"))
    t = res.times[1:]
    v = res.rms_of("dv_N")[1:] ** 2
    r = res.rms_of("dr_N")[1:] ** 2
    np.testing.assert_allclose(v, n**2 * (t / 2 + _schuler(t)), rtol=1e-9)
    np.testing.assert_allclose(r, n**2 / WS**2 * (t / 2 - _schuler(t)), rtol=1e-8)
    assert res.rms_of("dv_N")[1] / (n * math.sqrt(30.0)) == pytest.approx(1.0, abs=3e-4)  # VRW·√t
    assert np.all(res.rms_of("psi_N") == 0.0)


def test_angle_random_walk_tilts_as_arw_sqrt_t_and_drives_the_schuler_loop_through_g_psi():
    n = 0.002 * DEG / 60.0
    res = propagate(lab({"angle_random_walk": "0.002 deg/sqrt(hr)"}, earth_rate=NO_EARTH_RATE, step="30 s"))
    t = res.times[1:]
    np.testing.assert_allclose(res.rms_of("psi_N")[1:], n * np.sqrt(t), rtol=1e-10)  # ARW·√t
    np.testing.assert_allclose(res.rms_of("psi_D")[1:], n * np.sqrt(t), rtol=1e-10)
    v = res.rms_of("dv_N")[1:] ** 2  # δv̇_N = g ψ_E − ω_s² δr_N
    np.testing.assert_allclose(v, n**2 * G**2 / WS**2 * (t / 2 - _schuler(t)), rtol=1e-8)
    r = res.rms_of("dr_N")[1:] ** 2
    np.testing.assert_allclose(r, n**2 * R**2 * (1.5 * t - 2 * np.sin(WS * t) / WS + _schuler(t)), rtol=1e-7)


def test_rate_random_walk_tilts_as_k_t_to_the_three_halves():
    k = 1e-4 * DEG / HR / 60.0
    res = propagate(lab({"rate_random_walk": "1e-4 deg/hr/sqrt(hr)"}, earth_rate=NO_EARTH_RATE))
    t = res.times[1:]
    np.testing.assert_allclose(res.rms_of("psi_E")[1:], k * np.sqrt(t**3 / 3), rtol=1e-9)


def test_gyro_bias_instability_tilts_as_the_integrated_markov_process():
    b, tc = 0.003 * DEG / HR, 1800.0
    sm = BIAS_INSTABILITY_SIGMA * b
    res = propagate(
        lab(
            {"bias_instability": {"gyro": "0.003 deg/hr", "correlation_time": {"gyro": "30 min"}}},
            earth_rate=NO_EARTH_RATE,
        )
    )
    t = res.times[1:]
    np.testing.assert_allclose(
        res.rms_of("psi_N")[1:] ** 2, 2 * sm**2 * tc**2 * (t / tc - 1 + np.exp(-t / tc)), rtol=1e-9
    )


def test_the_two_models_agree_with_earth_rate_and_the_vertical_channel():
    errors = {
        "angle_random_walk": ["0.001 deg/sqrt(hr)", "0.002 deg/sqrt(hr)", "0.003 deg/sqrt(hr)"],
        "velocity_random_walk": "10 ug/sqrt(Hz)",
        "mass_unbalance": {"coefficient": "0.1 deg/hr/g"},
        "bias_instability": {"gyro": "0.002 deg/hr", "accelerometer": "5 ug"},
    }
    a = propagate(lab(errors, model="micron45")).rms[:, :9]
    b = propagate(lab(errors, model="exact")).rms[:, :9]
    assert np.max(np.abs(a - b) / a.max(axis=0)) < 1e-9


# --- the bias instabilities' own states ε_bi, ∇_bi ------------------------------------------------

#: A gyro bias instability and the random drift beside it, with different correlation times.
GYRO_PAIR = (
    {"random_drift": {"sigma": "0.003 deg/hr", "correlation_time": "2 hr"}},
    {"bias_instability": {"gyro": "0.004 deg/hr", "correlation_time": {"gyro": "20 min"}}},
)
#: An accelerometer bias instability and the random accelerometer error beside it.
ACC_PAIR = (
    {"accelerometer": {"random": {"sigma": "20 ug", "correlation_time": "1 hr"}}},
    {"bias_instability": {"accelerometer": "30 ug", "correlation_time": {"accelerometer": "5 min"}}},
)
#: A case turn at 1 h: ∇_r (and ∇_bi beside it) is remapped C_new C_oldᵀ in micron45's L.
TURN = [{"at": "1 hr", "attitude": {"euler": {"roll": "30 deg", "pitch": "10 deg", "heading": "-20 deg"}}}]


def _merged(*blocks):
    out = {"mass_unbalance": {"coefficient": "0.1 deg/hr/g"}}  # P_g: the accelerometer errors reach ψ
    for block in blocks:
        for key, value in copy.deepcopy(block).items():
            out[key] = {**out.get(key, {}), **value} if isinstance(value, dict) else value
    return out


def _within(new, old, peak, rel=1e-12):
    """|new − old| at most ``rel`` of each navigation state's peak variance (round-off)."""
    worst = np.max(np.abs(np.asarray(new) - np.asarray(old)) / np.where(peak > 0, peak, np.inf))
    assert worst <= rel, f"{worst:.3g} of the peak"


@functools.cache
def _pair_runs(pair, model):
    """propagate and budget of each source alone and of both, 2 hr at 5 min with a case turn."""
    blocks = {"gyro": GYRO_PAIR, "acc": ACC_PAIR}[pair]
    runs = []
    for errors in (_merged(blocks[0]), _merged(blocks[1]), _merged(*blocks)):
        sc = lab(errors, duration="2 hr", step="5 min", model=model, events=TURN)
        runs.append((sc, propagate(sc), error_budget(sc, check=True)))
    return tuple(runs)


@pytest.mark.parametrize("model", ["micron45", "exact"])
@pytest.mark.parametrize("pair", ["gyro", "acc"])
def test_a_bias_instability_beside_the_reports_process_adds_its_covariance(pair, model):
    """Two independent Markov processes: the covariance of both is the sum of each alone's (to
    round-off, 1e-12 of each state's peak), across a case turn."""
    (_, one, _), (_, other, _), (_, both, _) = _pair_runs(pair, model)
    peak = both.variance[:, :9].max(axis=0)
    _within(both.variance[:, :9], one.variance[:, :9] + other.variance[:, :9], peak)
    p = both.covariance[:9, :9] - one.covariance[:9, :9] - other.covariance[:9, :9]
    assert np.max(np.abs(p) / np.sqrt(np.outer(peak, peak))) < 1e-12
    share = one.variance[-1, :9] / both.variance[-1, :9]  # each source a sizeable part of the sum at the end
    assert np.all((share > 0.2) & (share < 0.8)), share


@pytest.mark.parametrize("model", ["micron45", "exact"])
@pytest.mark.parametrize("pair", ["gyro", "acc"])
def test_the_budget_shows_both_and_their_root_sum_square_is_the_total(pair, model):
    (_, one, _), (_, other, _), (_, both, budget) = _pair_runs(pair, model)
    report, datasheet = {
        "gyro": ("random_drift", "bias_instability.gyro"),
        "acc": ("accelerometer.random", "bias_instability.accelerometer"),
    }[pair]
    rows = {key: [i for i, n in enumerate(budget.names) if n.startswith(key + ".")] for key in (report, datasheet)}
    assert all(len(r) == 3 for r in rows.values())
    peak = both.variance[:, :9].max(axis=0)
    for key, alone in ((report, one), (datasheet, other)):  # each row group is its source's own run
        part = budget.variance[:, rows[key]].sum(axis=1)
        _within(part, alone.variance[:, :9], peak)
    rss = np.sqrt(sum(budget.variance[:, r].sum(axis=1) for r in rows.values()))
    np.testing.assert_allclose(rss[1:], both.rms[1:, :9], rtol=1e-9)
    assert budget.diagnostics["closure"] < 1e-12


#: The bias instabilities alone, and the report's processes that ran them before they had their
#: own states: σ_M = 1.076 B and T_c on ε_r and ∇_r.
SHARED_EQUIVALENT = (
    {
        "bias_instability": {
            "gyro": "0.002 deg/hr",
            "accelerometer": "10 ug",
            "correlation_time": {"gyro": "20 min", "accelerometer": "5 min"},
        }
    },
    {
        "random_drift": {"sigma": f"{BIAS_INSTABILITY_SIGMA * 0.002!r} deg/hr", "correlation_time": "20 min"},
        "accelerometer": {"random": {"sigma": f"{BIAS_INSTABILITY_SIGMA * 10!r} ug", "correlation_time": "5 min"}},
    },
)


@pytest.mark.parametrize("model", ["micron45", "exact"])
def test_a_bias_instability_alone_is_the_markov_process_it_was_on_the_shared_states(model):
    """ε_bi (∇_bi) holds the process ε_r (∇_r) held: the navigation covariance, the states' own
    variances and the budget rows agree to round-off (1e-12 of each peak) across a case turn."""
    runs = []
    for errors in SHARED_EQUIVALENT:
        sc = lab(_merged(errors), duration="2 hr", step="5 min", model=model, events=TURN)
        runs.append((propagate(sc), error_budget(sc)))
    (own, own_budget), (shared, shared_budget) = runs
    n = {"micron45": 45, "exact": 35}[model]
    assert len(shared.states) == n and len(own.states) == n + 6
    peak = shared.variance[:, :9].max(axis=0)
    _within(own.variance[:, :9], shared.variance[:, :9], peak)
    p = own.covariance[:9, :9] - shared.covariance[:9, :9]
    assert np.max(np.abs(p) / np.sqrt(np.outer(peak, peak))) < 1e-12
    drift, acc = ("drift_bi", "drift_random"), ("acc_bi", "acc_random")
    axes = ("N", "E", "D") if model == "micron45" else ("x", "y", "z")
    for new, old in [(f"{drift[0]}_{a}", f"{drift[1]}_{a}") for a in "NED"] + [
        (f"{acc[0]}_{a}", f"{acc[1]}_{a}") for a in axes
    ]:
        np.testing.assert_allclose(own.rms_of(new), shared.rms_of(old), rtol=1e-12)
    for new, old in (
        ("bias_instability.gyro.E", "random_drift.E"),
        ("bias_instability.accelerometer.y", "accelerometer.random.y"),
    ):
        a, b = (
            own_budget.variance[:, own_budget.names.index(new)],
            shared_budget.variance[:, shared_budget.names.index(old)],
        )
        _within(a, b, peak)


def test_along_a_trajectory_the_accelerometer_bias_instability_is_its_markov_process():
    """The exact model's Magnus steps along flight_4h (C_M^L(t) in ∇_bi's columns of F): ∇_bi
    alone gives the covariance ∇_r gave with the same process."""
    doc = copy.deepcopy(load_scenario(FLIGHT).document)
    doc["time"]["duration"] = "5 min"
    doc["errors"] = {"bias_instability": {"accelerometer": "50 ug", "correlation_time": {"accelerometer": "2 min"}}}
    own = propagate(scenario_from_dict(copy.deepcopy(doc), base_dir=FLIGHT.parent))
    doc["errors"] = {
        "accelerometer": {"random": {"sigma": f"{BIAS_INSTABILITY_SIGMA * 50!r} ug", "correlation_time": "2 min"}}
    }
    shared = propagate(scenario_from_dict(doc, base_dir=FLIGHT.parent))
    assert [s.name for s in own.states[35:]] == ["acc_bi_x", "acc_bi_y", "acc_bi_z"]
    peak = shared.variance[:, :9].max(axis=0)
    _within(own.variance[:, :9], shared.variance[:, :9], peak)


@pytest.mark.parametrize("model, n", [("micron45", 45), ("exact", 35)])
def test_the_imu_noise_states_are_appended_in_key_order_only_when_given(model, n):
    errors = {
        "rate_random_walk": "1e-4 deg/hr/sqrt(hr)",
        "bias_instability": {"gyro": "0.002 deg/hr", "accelerometer": "5 ug"},
    }
    names = [s.name for s in build_model(lab(errors, model=model), model).states[n:]]
    acc = ["acc_bi_N", "acc_bi_E", "acc_bi_D"] if model == "micron45" else ["acc_bi_x", "acc_bi_y", "acc_bi_z"]
    assert names == ["drift_walk_N", "drift_walk_E", "drift_walk_D", "drift_bi_N", "drift_bi_E", "drift_bi_D"] + acc
    only_acc = build_model(lab({"bias_instability": {"accelerometer": "5 ug"}}, model=model), model)
    assert [s.name for s in only_acc.states[n:]] == acc
    assert len(build_model(lab({"angle_random_walk": "0.001 deg/sqrt(hr)"}, model=model), model).states) == n


def test_monte_carlo_of_both_processes_of_each_sensor_sits_in_the_chi2_band():
    """Sampled errors with a random drift, a gyro bias instability, a random accelerometer error
    and an accelerometer bias instability, across a case turn, against √diag(P)."""
    sc = lab(_merged(*GYRO_PAIR, *ACC_PAIR), duration="2 hr", step="10 min", events=TURN)
    mc = monte_carlo(sc, 400, seed=11)
    sigma = propagate(sc).rms[:, :9]
    level = 1.0 - 1e-3 / sigma[1:].size
    lo, hi = rms_band(sigma[1:], mc.n_samples, level)
    assert np.all((mc.rms[1:, :9] >= lo) & (mc.rms[1:, :9] <= hi))


# --- the rate random walk's own states ε_w ----------------------------------------------------------


@pytest.mark.parametrize("model, n", [("micron45", 45), ("exact", 35)])
def test_the_walk_has_states_of_its_own_after_the_models_states_only_when_given(model, n):
    plain = build_model(lab({"angle_random_walk": "0.002 deg/sqrt(hr)"}, model=model), model)
    walk = build_model(lab({"rate_random_walk": "1e-4 deg/hr/sqrt(hr)"}, model=model), model)
    assert len(plain.states) == n and len(walk.states) == n + 3
    assert walk.states[:n] == plain.states  # the report's (the exact model's) states keep order and meaning
    assert [s.name for s in walk.states[n:]] == ["drift_walk_N", "drift_walk_E", "drift_walk_D"]


@pytest.mark.parametrize("model", ["micron45", "exact"])
def test_a_walk_and_a_gyro_bias_instability_add_their_tilt_variances(model):
    """ψ variance of RRW alone K²t³/3; with BI on ε_r beside it, the sum of the two closed forms."""
    k = 1e-4 * DEG / HR / 60.0
    b, tc = 0.003 * DEG / HR, 1800.0
    sm = BIAS_INSTABILITY_SIGMA * b
    walk = {"rate_random_walk": "1e-4 deg/hr/sqrt(hr)"}
    both = {**walk, "bias_instability": {"gyro": "0.003 deg/hr", "correlation_time": {"gyro": "30 min"}}}
    alone = propagate(lab(walk, earth_rate=NO_EARTH_RATE, model=model))
    t = alone.times[1:]
    np.testing.assert_allclose(alone.rms_of("psi_E")[1:] ** 2, k**2 * t**3 / 3, rtol=1e-9)
    res = propagate(lab(both, earth_rate=NO_EARTH_RATE, model=model))
    markov = 2 * sm**2 * tc**2 * (t / tc - 1 + np.exp(-t / tc))
    for state in ("psi_N", "psi_E"):
        np.testing.assert_allclose(res.rms_of(state)[1:] ** 2, k**2 * t**3 / 3 + markov, rtol=1e-9)
    np.testing.assert_allclose(res.rms_of("drift_walk_N")[1:] ** 2, k**2 * t, rtol=1e-9)  # ε_w: K²t


def test_the_two_models_agree_with_the_walk_beside_the_bias_instability():
    errors = {
        "rate_random_walk": ["1e-4 deg/hr/sqrt(hr)", "2e-4 deg/hr/sqrt(hr)", "3e-4 deg/hr/sqrt(hr)"],
        "bias_instability": {"gyro": "0.002 deg/hr", "accelerometer": "5 ug"},
        "mass_unbalance": {"coefficient": "0.1 deg/hr/g"},
    }
    a = propagate(lab(errors, model="micron45")).rms[:, :9]
    b = propagate(lab(errors, model="exact")).rms[:, :9]
    assert np.max(np.abs(a - b) / a.max(axis=0)) < 1e-9


def test_on_a_moving_vehicle_the_walk_has_its_states_and_grows_as_k2_t():
    """The exact model along flight_4h's trajectory (Magnus steps on 38 states): ε_w's variance is
    K²t, and the walk adds tilt variance to every navigation error."""
    doc = copy.deepcopy(load_scenario(FLIGHT).document)
    doc["time"]["duration"] = "10 min"
    plain = propagate(scenario_from_dict(copy.deepcopy(doc), base_dir=FLIGHT.parent))
    doc["errors"]["rate_random_walk"] = "0.05 deg/hr/sqrt(hr)"
    res = propagate(scenario_from_dict(doc, base_dir=FLIGHT.parent))
    k = 0.05 * DEG / HR / 60.0
    assert len(plain.states) == 35 and len(res.states) == 38
    np.testing.assert_allclose(res.rms_of("drift_walk_E")[1:] ** 2, k**2 * res.times[1:], rtol=1e-9)
    assert np.all(res.rms[-1, :2] > plain.rms[-1, :2])


#: The scenario contract's example ("IMU noise as datasheets give it"), exactly as the contract
#: writes it; the test below checks the copy against the contract when it is at hand.
CONTRACT_EXAMPLE = """\
errors:
  angle_random_walk: "0.001 deg/sqrt(hr)"      # white rate noise of the attitude reference
  velocity_random_walk: "10 ug/sqrt(Hz)"       # white specific-force noise of each accelerometer
  rate_random_walk: "1e-4 deg/hr/sqrt(hr)"     # random walk of the drift rate
  bias_instability:                            # the flicker floor, as its stated approximation
    gyro: "0.002 deg/hr"
    accelerometer: "5 ug"
"""
#: The users' reference that states the contract's example (docs/scenario.md, "IMU noise as datasheets give it").
SCENARIO_DOC = HERE.parent / "docs" / "scenario.md"
LAB_HEAD = """\
name: contract_imu_noise
model: {model}
site:
  latitude: "33.835 deg"
attitude:
  C_ML: [[0.816, -0.408, -0.408], [0, -0.707, 0.707], [-0.577, -0.577, -0.577]]
rsa:
  gamma1: [0, 0, -1]
  gamma2: [1, 0, 0]
time:
  duration: "2 hr"
  step: "5 min"
"""


def test_the_docs_state_the_contracts_example_as_the_tests_run_it():
    text = SCENARIO_DOC.read_text(encoding="utf-8")
    section = text[text.index("#### IMU noise as datasheets give it") :]
    block = section[section.index("```yaml\n") + 8 :]
    assert block[: block.index("```")] == CONTRACT_EXAMPLE


@pytest.mark.parametrize("model", ["micron45", "exact"])
def test_the_contracts_example_runs_propagate_budget_and_monte_carlo(tmp_path, model):
    path = tmp_path / "contract.yaml"
    path.write_text(LAB_HEAD.format(model=model) + CONTRACT_EXAMPLE, encoding="utf-8")
    sc = load_scenario(path)
    res = propagate(sc)
    assert len(res.states) == {"micron45": 54, "exact": 44}[model]  # ε_w, ε_bi, ∇_bi after the model's states
    budget = error_budget(sc, check=True)
    for name in ("rate_random_walk.N", "bias_instability.gyro.E", "angle_random_walk.x", "velocity_random_walk.z"):
        assert name in budget.names
    assert budget.diagnostics["closure"] < 1e-12
    mc = monte_carlo(sc, 1000, seed=3)
    sigma = res.rms[:, :9]
    level = 1.0 - 1e-3 / sigma[1:].size
    lo, hi = rms_band(sigma[1:], mc.n_samples, level)
    assert np.all((mc.rms[1:, :9] >= lo) & (mc.rms[1:, :9] <= hi))


# --- every analysis -------------------------------------------------------------------------------


def test_each_noise_source_is_a_budget_row_and_the_budget_closes():
    sc = load_scenario(SHIPPED)
    budget = error_budget(sc, check=True)
    for name in (
        "angle_random_walk.x",
        "velocity_random_walk.z",
        "bias_instability.gyro.N",
        "bias_instability.accelerometer.y",
    ):
        assert name in budget.names
    assert not any(n.startswith("rate_random_walk") for n in budget.names)  # not given: no row
    assert budget.diagnostics["closure"] < 1e-12


def test_a_scenario_without_imu_noise_keeps_its_budget_rows():
    sc = load_scenario(HERE.parent / "scenarios" / "fig_3_3_2.yaml")
    assert len(error_budget(sc).names) == 35


def test_monte_carlo_sits_in_the_chi2_band_of_the_covariance():
    errors = {
        "angle_random_walk": "0.01 deg/sqrt(hr)",
        "velocity_random_walk": "30 ug/sqrt(Hz)",
        "rate_random_walk": "0.01 deg/hr/sqrt(hr)",
        "bias_instability": {
            "gyro": "0.01 deg/hr",
            "accelerometer": "20 ug",
            "correlation_time": {"gyro": "20 min", "accelerometer": "5 min"},
        },
    }
    sc = lab(errors, duration="2 hr", step="5 min")
    mc = monte_carlo(sc, 2000, seed=7)
    sigma = mc.covariance_rms[:, :9] if hasattr(mc, "covariance_rms") else propagate(sc).rms[:, :9]
    level = 1.0 - 1e-3 / sigma[1:].size
    lo, hi = rms_band(sigma[1:], mc.n_samples, level)
    rms = mc.rms[1:, :9]
    assert np.all((rms >= lo) & (rms <= hi))


# --- Allan deviation ----------------------------------------------------------------------------


def test_allan_deviation_of_each_model_follows_its_textbook_curve():
    dt, n = 0.1, 400_000
    N, K, B, tc = 1e-5, 1e-8, 3e-6, 60.0
    cases = (
        ("white", dict(white=N), lambda t: N / np.sqrt(t)),
        ("random walk", dict(random_walk=K), lambda t: K * np.sqrt(t / 3)),
        (
            "markov",
            dict(bias_instability=B, correlation_time=tc),
            lambda t: np.sqrt(allan.markov_allan_variance(t, BIAS_INSTABILITY_SIGMA * B, tc)),
        ),
    )
    for name, levels, curve in cases:
        x = allan.synthetic_record(n, dt, seed=11, channels=4, **levels)
        tau, adev, count = allan.allan_deviation(x, dt, taus=[1.0, 10.0, 100.0, 1000.0])
        ratio = adev / curve(tau)[:, None]
        tol = 4 * np.sqrt(2.0 * tau / (n * dt))[:, None] + 0.02  # the estimate's spread, 4σ
        assert np.all(np.abs(ratio - 1) < tol), (name, ratio)


def test_the_markov_peak_is_the_flicker_floor_of_b():
    t = np.logspace(0, 4, 4001)
    sig = np.sqrt(allan.markov_allan_variance(t, 1.0, 100.0))
    assert sig.max() == pytest.approx(MARKOV_ADEV_PEAK, rel=1e-6)
    assert t[np.argmax(sig)] / 100.0 == pytest.approx(1.8926, rel=2e-3)
    b = 2.0
    model = np.sqrt(allan.allan_variance_model(t, bias_instability=b, correlation_time=100.0))
    assert model.max() == pytest.approx(FLICKER_FLOOR * b, rel=1e-6)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_helper_recovers_the_levels_of_a_record_it_made(seed):
    dt = 0.1
    N, B, K, tc = 0.002 * DEG / 60.0, 0.01 * DEG / HR, 2e-4 * DEG / HR / 60.0, 300.0
    fit = allan.fit_record(allan.synthetic_record(2_000_000, dt, N, B, tc, K, seed=seed), dt)
    for key, truth in (("white", N), ("bias_instability", B), ("random_walk", K)):
        assert abs(getattr(fit, key) - truth) < 3 * fit.sigma[key], (
            key,
            getattr(fit, key) / truth,
            fit.sigma[key] / truth,
        )


def test_the_fragment_is_a_scenario_block_and_the_plot_is_written(tmp_path):
    dt = 0.1
    g = allan.fit_record(allan.synthetic_record(200_000, dt, 1e-5, 3e-6, 60.0, seed=4), dt)
    a = allan.fit_record(allan.synthetic_record(200_000, dt, 1e-4, 5e-5, 60.0, seed=5), dt, kind="accelerometer")
    import yaml

    fragment = yaml.safe_load(allan.scenario_fragment(g, a))
    sc = lab(fragment["errors"])
    assert sc.errors["angle_random_walk"][0] == pytest.approx(g.white, rel=1e-3)
    plot_allan(g, tmp_path / "allan.png")
    assert (tmp_path / "allan.png").stat().st_size > 1000
    csv = tmp_path / "adev.csv"
    csv.write_text("tau [s],adev [deg/hr]\n" + "\n".join(f"{t},{s / (DEG / HR)}" for t, s in zip(g.tau, g.adev)))
    tau, adev, kind = read_allan_csv(csv)
    assert kind == "gyro" and np.allclose(adev, g.adev) and np.allclose(tau, g.tau)


# --- the MCSP ---------------------------------------------------------------------------------------


@pytest.mark.slow
def test_the_direct_simulation_samples_the_white_noise_and_the_walk_at_its_truth_step():
    """200 trials of the nonlinear mechanization, 10 min at rest at 4 Hz, against the covariance:
    each bias instability runs beside the report's Markov process of its sensor."""

    from micron_cov.mcsp import Rates, simulate_ensemble

    errors = {
        "angle_random_walk": "0.05 deg/sqrt(hr)",
        "velocity_random_walk": "100 ug/sqrt(Hz)",
        "bias_instability": {
            "gyro": "0.5 deg/hr",
            "accelerometer": "50 ug",
            "correlation_time": {"gyro": "5 min", "accelerometer": "2 min"},
        },
        "rate_random_walk": "0.5 deg/hr/sqrt(hr)",
        "random_drift": {"sigma": "0.5 deg/hr", "correlation_time": "1 hr"},
        "accelerometer": {"random": {"sigma": "50 ug", "correlation_time": "30 min"}},
    }
    sc = lab(errors, duration="10 min", step="30 s", model="exact")
    times = sc.output_times()
    ens = simulate_ensemble(sc, 2027, 200, times, rates=Rates(4.0, 4.0, 4.0), redundant_axis_gain=None)
    sigma = propagate(sc).rms[:, :9]
    level = 1.0 - 1e-3 / sigma[1:].size
    lo, hi = rms_band(sigma[1:], 200, level)
    tol = 1e-6 * sigma.max(axis=0)
    assert np.all((ens.rms[1:] >= lo - tol) & (ens.rms[1:] <= hi + tol)), ens.rms[1:] / sigma[1:]


if __name__ == "__main__":
    for f in (test_velocity_random_walk_grows_as_vrw_sqrt_t_then_schuler,):
        f()


@pytest.mark.slow
def test_the_stated_uncertainty_is_the_spread_between_records():
    """Over 20 synthetic 4-h records the normalised errors (fit − truth)/σ of the white level N, the
    bias instability B and the random walk K have an RMS near 1 (0.5-1.6: 20 draws give it to about
    ±0.3 at 2σ). Measured 1.10, 0.72, 0.69. With the terms of the overlapping sum taken as each
    point's degrees of freedom and no sampling error of the Markov realisation, they were 0.4, 3.2, 6."""
    deg_hr = DEG / HR
    N, B, tc = 0.002 * DEG / 60.0, 0.05 * deg_hr, 120.0
    z = {"white": [], "bias_instability": [], "random_walk": []}
    for seed in range(20):
        x = allan.synthetic_record(144_000, 0.1, white=N, bias_instability=B, correlation_time=tc, seed=100 + seed)
        fit = allan.fit_record(x, 0.1)
        for key, truth in (("white", N), ("bias_instability", B), ("random_walk", 0.0)):
            z[key].append((getattr(fit, key) - truth) / fit.sigma[key])
    rms = {k: float(np.sqrt(np.mean(np.square(v)))) for k, v in z.items()}
    assert all(0.5 < r < 1.6 for r in rms.values()), rms
