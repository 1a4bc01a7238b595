"""The vibro-pendulous motion and the vibration studies (micron_cov.vibration, docs/mcsp.md "Vibration").

The motion is checked against its own definition (finite differences of v_L, position and
C_B^L against dv_L/dt, v_L and ω_IB^B; a_n,max = LMA ω_p² β_max, Eq. 2.3-1); the keys of
``simulation.vibration`` and the shipped scenarios of Table 2.3-1 against the report; the
mechanization's response to vibration against closed forms of its sampling scheme:

* integration gain: the truth loop's trapezoid accelerometer increments integrate a
  sinusoidal acceleration with the gain ``G = (φ_T/2) cot(φ_T/2)``, φ_T = ω h_T, so the
  computed velocity is ``v(0) + G (v(t) − v(0))`` and the position drifts at ``(1 − G) v(0)``;
* sculling: an angular oscillation β about n in phase with a linear one along n × arm
  rectifies into a velocity error at ``βA [(1/4r) Σ_{j<r} (cos jφ_T + cos(j+1)φ_T) − ½]``
  (r TLF steps per FLF step, φ_T = ω h_T; ``−½ βA sin²(ωh_F/2)`` for r = 1);
* aliasing: a vibration above FLF/2 appears in the fast-loop increments at |f − FLF|, with
  the amplitude ``A h_T cos(φ_T/2) sin(rφ_T/2)/sin(φ_T/2)``;
* coning: the MESG attitude is read out, not integrated from rate increments, so a coning
  motion leaves ψ at round-off, where a first-order rate integration drifts at
  ``½ α² Ω (1 − sin(ΩH)/(ΩH))``.

``python tests/test_vibration.py`` prints Table 2.3-2 as docs/mcsp.md quotes it.
"""

from __future__ import annotations

import json
import math
import pathlib

import numpy as np
import pytest
from click.testing import CliRunner

from micron_cov import load_scenario
from micron_cov.cli import main
from micron_cov.earth import ecef_position, ned_to_ecef
from micron_cov.errors import ScenarioError
from micron_cov.mcsp import Rates, TrialErrors, motion_of, simulate
from micron_cov.mcsp.loops import TruthLoops, stack_errors
from micron_cov.mcsp.truth import earth_to_inertial
from micron_cov.rotations import expm_skew
from micron_cov.scenario.loader import scenario_from_dict, vibration_settings
from micron_cov.scenario.yaml_safe import read_yaml
from micron_cov.trajectory import Turntable
from micron_cov.vibration import VibroPendulous, max_angle_of, scenario_vibration

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
G0 = 9.80665
FT = 0.3048
LAT = math.radians(33.835)
#: Table 2.3-1: case, vibration frequency [Hz], max a_n [g], TLF [Hz].
TABLE_2_3_1 = [
    (1, 120, 0.10, 256),
    (2, 120, 0.03, 256),
    (3, 90, 0.10, 256),
    (4, 90, 0.03, 256),
    (5, 60, 0.10, 128),
    (6, 60, 0.03, 128),
    (7, 20, 3.00, 64),
    (8, 5, 2.00, 64),
]
#: Table 2.3-2 as printed: max north, east position error [ft], max north, east velocity error [ft/s].
TABLE_2_3_2 = {
    "baseline": (-0.038, 0.460, 0.012, 0.054),
    1: (-0.100, 0.423, 0.008, 0.036),
    2: (-0.060, 0.368, 0.008, 0.032),
    3: (-0.463, 0.790, -0.039, 0.068),
    4: (-0.161, 0.491, -0.012, 0.042),
    5: (-0.171, 0.545, -0.033, 0.078),
    6: (-0.062, 0.435, 0.014, 0.049),
    7: (-78.195, 78.008, -5.249, 5.875),
    8: (-95.657, 95.514, -10.000, 11.500),
}


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def lab_document(vibration=None, tlf=64, flf=64, duration="30 s"):
    """The shipped baseline's document with a vibration block and loop frequencies."""
    doc = read_yaml(SCENARIOS / "vibration_baseline.yaml")
    doc["simulation"] = {"tlf": f"{tlf} Hz", "flf": f"{flf} Hz", "slf": "16 Hz"}
    doc["time"]["duration"] = duration
    if vibration is not None:
        doc["simulation"]["vibration"] = dict(vibration)
    return doc


def lab(vibration=None, **kw):
    """The baseline laboratory as a Scenario."""
    return scenario_from_dict(lab_document(vibration, **kw), base_dir=SCENARIOS)


# --- the motion ------------------------------------------------------------------------------
BASES = {
    "lab": lambda: Turntable(LAT, 0.0, 0.0, 30.0),
    "tilted_turntable": lambda: Turntable(LAT, 0.3, 0.2, 30.0, pitch=0.1, roll=-0.2),
    "turn": lambda: load_scenario(SCENARIOS / "turn_5min.yaml").trajectory,
}


@pytest.mark.parametrize("base", sorted(BASES))
@pytest.mark.parametrize("axis,arm", [("x", "z"), ("z", "x"), ("y", [1.0, 0.0, 1.0])])
def test_derivatives_match_finite_differences(base, axis, arm):
    m = VibroPendulous(BASES[base](), 5.0, 19.6, axis=axis, arm=arm)
    t = np.array([1.3, 7.77, 12.1])
    s = m.state(t)
    dt = 1e-5
    sp, sm = m.state(t + dt), m.state(t - dt)
    a_fd = (sp.velocity - sm.velocity) / (2 * dt)
    np.testing.assert_allclose(a_fd, s.acceleration, atol=1e-6 * np.abs(s.acceleration).max())
    w_lb = s.omega_ib_body - np.einsum("nji,nj->ni", s.C_BL, s.omega_il)
    c_fd = (sp.C_BL - sm.C_BL) / (2 * dt)
    np.testing.assert_allclose(c_fd, s.C_BL @ np.array([_skew(w) for w in w_lb]), atol=1e-8)
    dt = 1e-4  # position: ECEF round-off 1e-9 m
    pos = [ecef_position(m.earth, q.latitude, q.longitude, q.altitude) for q in (m.state(t + dt), m.state(t - dt))]
    v_fd = (pos[0] - pos[1]) / (2 * dt)
    v_e = np.einsum("nij,nj->ni", ned_to_ecef(s.latitude, s.longitude), s.velocity)
    np.testing.assert_allclose(v_fd, v_e, atol=1e-4 * max(1.0, np.abs(v_e).max()))
    np.testing.assert_allclose(s.specific_force_body, np.einsum("nji,nj->ni", s.C_BL, s.specific_force), atol=1e-12)


def test_maximum_normal_acceleration_is_eq_2_3_1():
    """a_n = the pendulum's acceleration along n × arm, relative to the base at rest; max LMA ω_p² β_max."""
    m = VibroPendulous(BASES["lab"](), 20.0, 29.42, axis="x", arm="z")
    assert m.max_normal_acceleration == pytest.approx(29.42 * (2 * math.pi * 20.0) ** 2 * max_angle_of(20.0), rel=1e-15)
    assert m.max_normal_acceleration == pytest.approx(29.42, rel=1e-14)  # β_max = k/ω_p², k = 1 s⁻²
    t = np.linspace(0.0, 0.05, 4001)
    s = m.state(t)
    beta = m.angle(t)[0]
    normal = np.stack([np.zeros_like(beta), -np.cos(beta), -np.sin(beta)], -1)  # n × R_x(β) z
    a_n = np.sum(s.acceleration * normal, axis=1)
    assert np.max(np.abs(a_n)) == pytest.approx(29.42, rel=1e-6)


def test_case_starts_on_the_base_and_swings_about_the_pivot():
    base = BASES["turn"]()
    m = VibroPendulous(base, 5.0, 19.6, max_angle=0.3, axis="x", arm="z")
    s, b = m.state(np.array([0.0, 0.1])), base.state(np.array([0.0, 0.1]))
    np.testing.assert_allclose(s.C_BL[0], b.C_BL[0], atol=1e-15)
    assert np.hypot(s.latitude[0] - b.latitude[0], s.longitude[0] - b.longitude[0]) < 1e-15
    # distance of the case from the pivot (fixed in B0 at −arm from the base point) stays LMA
    for j in range(2):
        pivot = ecef_position(base.earth, b.latitude[j], b.longitude[j], b.altitude[j]) - ned_to_ecef(
            b.latitude[j], b.longitude[j]
        ) @ b.C_BL[j] @ np.array([0.0, 0.0, 19.6])
        case = ecef_position(m.earth, s.latitude[j], s.longitude[j], s.altitude[j])
        assert np.linalg.norm(case - pivot) == pytest.approx(19.6, abs=1e-8)


# --- the keys --------------------------------------------------------------------------------
def test_keys_give_the_pendulum():
    sc = lab({"frequency": "20 Hz", "max_normal_acceleration": "3 g"})
    v = scenario_vibration(sc)
    assert v["frequency"] == 20.0 and v["axis"] == "x" and v["arm"] == "z"
    assert v["max_angle"] == pytest.approx(1.0 / (2 * math.pi * 20) ** 2, rel=1e-15)
    assert v["moment_arm"] == pytest.approx(3 * G0, rel=1e-14)
    motion, _ = motion_of(sc)
    assert isinstance(motion, VibroPendulous) and motion.max_normal_acceleration == pytest.approx(3 * G0, rel=1e-14)
    by_arm = scenario_vibration(lab({"frequency": "20 Hz", "moment_arm": "2 m", "max_angle": "0.01 deg", "axis": "z"}))
    assert by_arm == {
        "frequency": 20.0,
        "moment_arm": 2.0,
        "max_angle": pytest.approx(math.radians(0.01)),
        "axis": "z",
        "arm": "x",
        "phase": 0.0,
    }
    assert not isinstance(motion_of(lab())[0], VibroPendulous)


def test_vibration_applies_to_a_trajectory_too():
    doc = read_yaml(SCENARIOS / "turn_5min.yaml")
    doc["simulation"] = {"vibration": {"frequency": "5 Hz", "moment_arm": "0.5 m", "axis": "y", "arm": "z"}}
    sc = scenario_from_dict(doc, base_dir=SCENARIOS)
    motion, _ = motion_of(sc)
    assert isinstance(motion, VibroPendulous) and motion.base is sc.trajectory
    assert motion.duration == sc.trajectory.duration
    np.testing.assert_array_equal(motion.boundaries, sc.trajectory.boundaries)


@pytest.mark.parametrize(
    "vibration,tlf,key",
    [
        ({"frequency": "40 Hz", "moment_arm": "1 m"}, 64, "simulation.vibration.frequency"),  # above TLF/2
        ({"frequency": "32 Hz", "moment_arm": "1 m"}, 64, "simulation.vibration.frequency"),  # at TLF/2
        ({"frequency": "0 Hz", "moment_arm": "1 m"}, 64, "simulation.vibration.frequency"),
        ({"frequency": "-5 Hz", "moment_arm": "1 m"}, 64, "simulation.vibration.frequency"),
        ({"frequency": "5 Hz", "moment_arm": "0 m"}, 64, "simulation.vibration.moment_arm"),
        ({"frequency": "5 Hz", "max_normal_acceleration": "-1 g"}, 64, "simulation.vibration.max_normal_acceleration"),
        ({"frequency": "5 Hz", "moment_arm": "1 m", "max_angle": "0 deg"}, 64, "simulation.vibration.max_angle"),
        ({"frequency": "5 Hz", "moment_arm": "1 m", "max_angle": "95 deg"}, 64, "simulation.vibration.max_angle"),
        ({"frequency": "0.01 Hz", "moment_arm": "1 m"}, 64, "simulation.vibration.frequency"),  # β_max > 90 deg
        ({"frequency": "5 Hz"}, 64, "simulation.vibration"),  # neither a_n nor LMA
        ({"frequency": "5 Hz", "moment_arm": "1 m", "max_normal_acceleration": "1 g"}, 64, "simulation.vibration"),
        ({"moment_arm": "1 m"}, 64, "simulation.vibration.frequency"),
        ({"frequency": "5 Hz", "moment_arm": "1 m", "freq": 3}, 64, "simulation.vibration.freq"),
        ({"frequency": "5 Hz", "moment_arm": "1 m", "axis": "q"}, 64, "simulation.vibration.axis"),
        ({"frequency": "5 Hz", "moment_arm": "1 m", "axis": "y", "arm": "y"}, 64, "simulation.vibration.arm"),
        ({"frequency": "5 Hz", "moment_arm": "1 ft/s"}, 64, "simulation.vibration.moment_arm"),
    ],
)
def test_bad_vibration_is_refused_naming_the_key(vibration, tlf, key):
    with pytest.raises(ScenarioError) as err:
        lab(vibration, tlf=tlf)
    assert err.value.path == key, str(err.value)


def test_settings_check_against_the_given_tlf():
    block = {"frequency": 100.0, "moment_arm": 1.0}
    assert vibration_settings(block, 256.0)["max_angle"] == pytest.approx(max_angle_of(100.0))
    with pytest.raises(ScenarioError, match="TLF/2"):
        vibration_settings(block, 128.0)


@pytest.mark.parametrize("command", ["simulate", "check", "propagate"])
def test_cli_refuses_bad_vibration_with_one_line(tmp_path, command):
    doc = lab_document({"frequency": "40 Hz", "max_normal_acceleration": "0.1 g"})
    import yaml

    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc).replace("../models/", f"{SCENARIOS.parent}/models/"))
    out = tmp_path / "out"
    args = [command, str(path)] + (["-o", str(out)] if command != "check" else [])
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2, res.output
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "simulation.vibration.frequency" in lines[0], res.output
    assert "Traceback" not in res.output
    assert not out.exists()


# --- the shipped scenarios -------------------------------------------------------------------
def test_shipped_scenarios_follow_table_2_3_1():
    base = load_scenario(SCENARIOS / "vibration_baseline.yaml")
    assert scenario_vibration(base) is None and base.duration == 30.0
    assert base.document["simulation"]["tlf"] == "64 Hz"
    for case, hz, g, tlf in TABLE_2_3_1:
        sc = load_scenario(SCENARIOS / f"vibration_case_{case}.yaml")
        v = scenario_vibration(sc)
        motion, _ = motion_of(sc)
        assert sc.duration == 30.0
        assert v["frequency"] == hz
        assert motion.max_normal_acceleration == pytest.approx(g * G0, rel=1e-12)
        assert v["max_angle"] == pytest.approx(1.0 / (2 * math.pi * hz) ** 2, rel=1e-15)
        assert sc.document["simulation"] == dict(sc.document["simulation"], tlf=f"{tlf} Hz", flf="64 Hz", slf="16 Hz")
        # the nominal MESG residuals and the baseline's every other error level
        for key, sigma in base.errors.items():
            np.testing.assert_array_equal(sc.errors[key], sigma, err_msg=key)
    assert sorted(p.stem for p in SCENARIOS.glob("vibration_*.yaml")) == sorted(
        ["vibration_baseline"] + [f"vibration_case_{c}" for c, *_ in TABLE_2_3_1]
    )


@pytest.mark.slow
@pytest.mark.parametrize("name", ["vibration_baseline", "vibration_case_1", "vibration_case_7"])
def test_shipped_scenarios_run_with_simulate(tmp_path, name):
    out = tmp_path / name
    res = CliRunner().invoke(
        main, ["simulate", str(SCENARIOS / f"{name}.yaml"), "-o", str(out), "--seed", "1", "--quiet"]
    )
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary and (out / "errors.csv").exists()


# --- the mechanization's response: closed forms of its sampling scheme -------------------------
def error_free(scenario, rates):
    """ψ, δv, δr (n, 9) of the error-free mechanization at every SLF node."""
    times = np.arange(0.0, scenario.duration + 1e-9, 1.0 / 16.0)
    return times, simulate(scenario, TrialErrors(), times, rates=rates).errors


def integration_gain(omega, truth_step):
    """G = (φ/2) cot(φ/2), φ = ω h_T: trapezoid sum of a sinusoid over its exact integral."""
    phi = omega * truth_step
    return 0.5 * phi / math.tan(0.5 * phi)


def sculling_rate(beta, accel, omega, truth_step, per_fast):
    """Velocity error rate [m/s²] of the in-phase angular (β) and linear (A) oscillations, along θ × f."""
    phi = omega * truth_step
    c = np.cos(phi * np.arange(per_fast + 1))
    return beta * accel * ((c[:-1] + c[1:]).sum() / (4.0 * per_fast) - 0.5)


@pytest.mark.slow
def test_trapezoid_increments_give_the_integration_gain():
    """20 Hz, 3 g (case 7), TLF 64 Hz: δv_E = (G − 1)(v_E(t) − v_E(0)) and δr_E drifts at (1 − G) v_E(0)."""
    vib = {"frequency": "20 Hz", "max_normal_acceleration": "3 g"}
    rates = Rates(64, 64, 16)
    sc = lab(vib, duration="10 s")
    t, e = error_free(sc, rates)
    _, e0 = error_free(lab(duration="10 s"), rates)
    motion, _ = motion_of(sc)
    v_true = motion.state(t).velocity[:, 1]
    G = integration_gain(motion.omega, 1 / 64)
    np.testing.assert_allclose(e[:, 4] - e0[:, 4], (G - 1.0) * (v_true - v_true[0]), atol=1e-4 * abs(v_true[0]))
    drift = (e[-1, 7] - e0[-1, 7]) / t[-1]
    assert drift == pytest.approx((1.0 - G) * v_true[0], rel=1e-4)
    assert abs(v_true[0]) == pytest.approx(3 * G0 / motion.omega, rel=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("tlf", [64, 256])
def test_sculling_rectifies_into_the_closed_form_velocity_drift(tlf):
    """Swing about the vertical (axis z, arm north): β about z, f along east, in phase: δv_N drifts."""
    vib = {"frequency": "20 Hz", "max_normal_acceleration": "3 g", "axis": "z", "arm": "x"}
    rates = Rates(tlf, 64, 16)
    t, e = error_free(lab(vib, tlf=tlf, duration="10 s"), rates)
    _, e0 = error_free(lab(tlf=tlf, duration="10 s"), rates)
    omega, beta = 2 * math.pi * 20, max_angle_of(20.0)
    expected = sculling_rate(beta, 3 * G0, omega, 1 / tlf, tlf // 64)
    # plus the Coriolis term of the computed velocity's mean east error (1 − G) v_E(0), v_E(0) = LMA β_max ω
    coriolis = -2 * 7.292115e-5 * math.sin(LAT) * (1 - integration_gain(omega, 1 / tlf)) * 3 * G0 / omega
    rate = np.polyfit(t, e[:, 3] - e0[:, 3], 1)[0]
    # direction: θ × f = β ẑ × (−A sin ŷ) = +βA sin² x̂ (north); the computed product falls short
    assert rate == pytest.approx(expected + coriolis, rel=2e-4)
    assert abs(expected) > 1e-4 and abs(coriolis) < 2e-2 * abs(expected)  # well above the error-free floor
    if tlf == 64:
        assert expected == pytest.approx(-0.5 * beta * 3 * G0 * math.sin(omega / 128) ** 2, rel=1e-12)


def test_vibration_above_half_the_flf_aliases_in_the_fast_loop():
    """120 Hz at TLF 256, FLF 64 Hz: the increments Δv^M oscillate at |120 − 128| = 8 Hz."""
    motion = VibroPendulous(Turntable(LAT, 0.0, 0.0, 2.0), 120.0, 0.1 * G0, axis="z", arm="x")
    loop = TruthLoops(
        motion,
        np.eye(3),
        (np.array([0, 0, -1.0]), np.array([1.0, 0, 0])),
        stack_errors([TrialErrors()]),
        0.0,
        (np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)),
        None,
        1 / 256,
        4,
    )
    dv_S, readouts, _ = loop.run(0, 512)
    # Δv^S = ½(Γc_k + Γc_k+1) Δv^M, Γc = [γc1; γc2; γc1×γc2]: the increments back, exactly (Γc ≈ a rotation)
    g1, g2 = readouts[0, 0], readouts[0, 1]
    basis = np.stack([g1, g2, np.cross(g1, g2)], axis=1)
    dv_M = np.linalg.solve(0.5 * (basis[:-1] + basis[1:]), dv_S[0][..., None])[..., 0]
    t = np.arange(128) / 64.0
    omega, h_T, r = motion.omega, 1 / 256, 4
    phi = omega * h_T
    amp = 0.1 * G0 * h_T * math.cos(phi / 2) * math.sin(r * phi / 2) / math.sin(phi / 2)
    expected = -amp * np.sin(omega * (t + 1 / 128))  # f_y^M = LMA β̈ = −A sin ω t
    np.testing.assert_allclose(dv_M[:, 1], expected, atol=1e-5 * abs(amp))
    spectrum = np.abs(np.fft.rfft(dv_M[:, 1]))
    assert np.fft.rfftfreq(128, 1 / 64)[np.argmax(spectrum)] == pytest.approx(8.0)


def first_order_attitude(motion, step, n):
    """C_B^I after n steps of C ← C expm([Δθ×]), Δθ = ∫ ω_IB^B dt (exact), no coning term."""
    nodes, weights = np.polynomial.legendre.leggauss(8)
    s0 = motion.state(0.0)
    C = ned_to_ecef(s0.latitude, s0.longitude) @ s0.C_BL
    for k in range(n):
        tau = k * step + 0.5 * step * (nodes + 1.0)
        dtheta = 0.5 * step * weights @ motion.state(tau).omega_ib_body
        C = C @ expm_skew(dtheta)
    s = motion.state(n * step)
    true = (
        earth_to_inertial(np.array([motion.earth.rate * n * step]))[0] @ ned_to_ecef(s.latitude, s.longitude) @ s.C_BL
    )
    return C, true


@pytest.mark.slow
def test_coning_leaves_the_read_out_attitude_exact():
    """Roll α sin Ωt and pitch α cos Ωt (quadrature): a first-order rate integration at the SLF drifts at
    ½ α² Ω (1 − sinc ΩH) about the cone's axis; the MESG readouts leave ψ at round-off."""
    alpha, period, H, duration = math.radians(1.0), 0.5, 1 / 16, 10.0
    doc = lab_document(duration=f"{duration} s")
    for key in ("site", "attitude", "simulation"):
        doc.pop(key, None)
    doc.update(
        {
            "model": "exact",
            "mount": {"C_MB": np.eye(3).tolist()},
            "trajectory": {
                "scorsby": {
                    "latitude": "33.835 deg",
                    "roll": {"amplitude": "1 deg", "period": f"{period} s", "phase": "0 deg"},
                    "pitch": {"amplitude": "1 deg", "period": f"{period} s", "phase": "90 deg"},
                    "duration": f"{duration} s",
                }
            },
        }
    )
    doc["time"].pop("duration")
    # P_g off: its compensation uses the fast loop's f̂, which the coning perturbs (ψ_D 1.4e-11 rad in 10 s)
    doc["errors"]["mass_unbalance"]["coefficient"] = "0 deg/hr/g"
    sc = scenario_from_dict(doc, base_dir=SCENARIOS)
    Omega = 2 * math.pi / period
    C, true = first_order_attitude(sc.trajectory, H, int(duration / H))
    err = C.T @ true  # body-frame error rotation
    drift = np.array([err[2, 1] - err[1, 2], err[0, 2] - err[2, 0], err[1, 0] - err[0, 1]]) / 2 / duration
    classical = 0.5 * alpha**2 * Omega * (1 - math.sin(Omega * H) / (Omega * H))
    assert abs(drift[2]) == pytest.approx(classical, rel=2e-3)
    t, e = error_free(sc, Rates(64, 64, 16))
    assert np.max(np.abs(e[:, 0:3])) < 1e-13  # round-off; the first-order integration: 1.9e-3 rad


def table_2_3_2(seed=1):
    """Our Table 2.3-2: (case, max N, E position [ft], max N, E velocity [ft/s]) signed at the |max|."""
    from micron_cov.mcsp import draw_errors

    rows = []
    for name in ["baseline"] + [c for c, *_ in TABLE_2_3_1]:
        sc = load_scenario(SCENARIOS / f"vibration_{name if name == 'baseline' else f'case_{name}'}.yaml")
        rates = Rates(**{k: float(v.split()[0]) for k, v in sc.document["simulation"].items() if k != "vibration"})
        trial = simulate(sc, draw_errors(sc, seed), rates=rates, noise_seed=np.random.SeedSequence(seed).spawn(1)[0])
        picks = []
        for j, unit in ((6, FT), (7, FT), (3, FT), (4, FT)):
            col = trial.errors[:, j]
            picks.append(col[np.argmax(np.abs(col))] / unit)
        rows.append((name, *picks))
    return rows


if __name__ == "__main__":
    print("case      ours: maxN dr  maxE dr   maxN dv  maxE dv  | report: maxN dr  maxE dr  maxN dv  maxE dv")
    for name, *ours in table_2_3_2():
        rep = TABLE_2_3_2[name]
        print(f"{name!s:9s} " + " ".join(f"{x:+9.3f}" for x in ours) + "  | " + " ".join(f"{x:+9.3f}" for x in rep))
