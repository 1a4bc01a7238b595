"""The vertical channel with the altimeter read as a measurement instead of the damping loop.

docs/aided.md ("The altimeter: a measurement or the damping loop"): a scenario with an
``altitude`` measurement runs the pure inertial vertical channel (its gains zero) by default,
``vertical_channel.damping: altimeter`` keeps the loop of Appendix A, and an undamped channel
without altitude updates is noted, or refused when it would blow up. Undamped,
δr̈_D = 2(g/r) δr_D grows as cosh(t/τ_s), τ_s = √(r/(2g)); with altitude updates every 10 s
it stays bounded below the altimeter's σ.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner
from lab import lab_document
from scipy.linalg import expm

from micron_cov.analysis.propagate import propagate
from micron_cov.cli import main
from micron_cov.engine.updates import joseph_update
from micron_cov.errors import ScenarioError
from micron_cov.models import build_model
from micron_cov.models.navigation import loop_gains_of, unstable_time_constant
from micron_cov.scenario.loader import VERTICAL_GROWTH_LIMIT, scenario_from_dict

FT = 0.3048
SIGMA_R, SIGMA_V, SIGMA_ALT = 50 * FT, 0.1 * FT, 10 * FT


def _vertical_only(duration="1 hr", **extra):
    """The lab site without earth rate and with only a vertical position and velocity error."""
    doc = lab_document()
    doc["errors"] = {"initial": {"position": ["0 ft", "0 ft", "50 ft"], "velocity": ["0 ft/s", "0 ft/s", "0.1 ft/s"]}}
    doc["constants"] = {"earth_rate": "1e-12 rad/s"}
    doc["time"]["duration"] = duration
    doc.update(extra)
    return doc


def _tau_s(scenario):
    return unstable_time_constant(scenario.constants.earth_radius, scenario.constants.gravity)


# --- the setting -------------------------------------------------------------------------------
def test_the_damping_default_follows_the_altitude_measurement():
    plain = scenario_from_dict(lab_document())
    assert plain.vertical_damping == "altimeter"
    assert loop_gains_of(plain, 1.2e-3) == pytest.approx((2.0 / 100.0, 2 * 1.2e-3**2 + 1.0 / (100.0 * 0.7) ** 2))
    doc = lab_document()
    doc["measurements"] = [{"type": "altitude", "sigma": "10 ft", "every": "10 s"}]
    aided = scenario_from_dict(doc)
    assert aided.vertical_damping == "none"
    assert loop_gains_of(aided, 1.2e-3) == (0.0, 0.0)
    assert any("undamped" in note for note in aided.notes)
    doc["vertical_channel"] = {"damping": "altimeter"}
    both = scenario_from_dict(doc)
    assert both.vertical_damping == "altimeter"
    assert any("stays on" in note for note in both.notes)


@pytest.mark.parametrize("model", ["micron45", "exact"])
def test_undamped_means_no_loop_in_F(model):
    doc = lab_document()
    doc["vertical_channel"] = {"damping": "none"}
    doc["time"]["duration"] = "1 hr"
    undamped = build_model(scenario_from_dict(doc), model)
    damped = build_model(scenario_from_dict(lab_document()), model)
    names = [s.name for s in undamped.states]
    d_r, d_v, alt = names.index("dr_D"), names.index("dv_D"), names.index("alt_bias")
    c_ml = scenario_from_dict(lab_document()).C_ML
    f_u, f_d = undamped.dynamics(c_ml, 0.0), damped.dynamics(c_ml, 0.0)
    assert f_u[d_r, d_r] == 0.0 and f_u[d_r, alt] == 0.0 and f_u[d_v, alt] == 0.0
    assert f_u[d_v, d_r] == pytest.approx(2 * 9.80665 / 6378137.0, rel=1e-12)  # the gravity gradient alone
    assert f_d[d_r, d_r] == pytest.approx(-2.0 / 100.0) and f_d[d_r, alt] == pytest.approx(-2.0 / 100.0)
    other = np.ones_like(f_u, dtype=bool)
    other[[d_r, d_v, d_r, d_v], [d_r, d_r, alt, alt]] = False
    np.testing.assert_array_equal(f_u[other], f_d[other])  # nothing else changes


def test_an_undamped_channel_that_would_blow_up_is_refused():
    doc = _vertical_only("12 hr", vertical_channel={"damping": "none"})
    with pytest.raises(ScenarioError, match="vertical_channel.damping.*cosh"):
        scenario_from_dict(doc)
    short = scenario_from_dict(_vertical_only("1 hr", vertical_channel={"damping": "none"}))
    assert any("without altitude updates" in note for note in short.notes)
    # altitude updates every 30 min keep a 12-hour run inside the limit; every 2 hours do not
    doc = _vertical_only("12 hr", measurements=[{"type": "altitude", "sigma": "10 ft", "every": "30 min"}])
    assert scenario_from_dict(doc).vertical_damping == "none"
    doc["measurements"][0]["every"] = "2 hr"
    with pytest.raises(ScenarioError, match="^measurements: .*longest stretch without an altitude update"):
        scenario_from_dict(doc)
    tau_s = _tau_s(short)
    assert math.cosh(7200 / tau_s) > VERTICAL_GROWTH_LIMIT > math.cosh(1800 / tau_s)


def test_check_refuses_in_one_line(tmp_path):
    import yaml

    path = tmp_path / "undamped.yaml"
    path.write_text(yaml.safe_dump(_vertical_only("12 hr", vertical_channel={"damping": "none"})))
    out = CliRunner().invoke(main, ["check", str(path)])
    assert out.exit_code == 2
    assert len(out.output.strip().splitlines()) == 1 and "vertical_channel.damping" in out.output
    assert list(tmp_path.iterdir()) == [path]


# --- the physics ---------------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["micron45", "exact"])
def test_undamped_vertical_error_grows_as_the_closed_form(model):
    """δr_D(t) = δr_D(0) cosh(t/τ_s) + δv_D(0) τ_s sinh(t/τ_s), independent initial errors."""
    scenario = scenario_from_dict(_vertical_only("1 hr", vertical_channel={"damping": "none"}))
    result = propagate(scenario, model=model)
    t, tau_s = result.times, _tau_s(scenario)
    assert tau_s == pytest.approx(570.3, abs=0.05)
    c, s = np.cosh(t / tau_s), np.sinh(t / tau_s)
    var_r = SIGMA_R**2 * c**2 + (SIGMA_V * tau_s) ** 2 * s**2
    var_v = (SIGMA_R / tau_s) ** 2 * s**2 + SIGMA_V**2 * c**2
    np.testing.assert_allclose(result.variance[:, result.index("dr_D")], var_r, rtol=1e-9)
    np.testing.assert_allclose(result.variance[:, result.index("dv_D")], var_v, rtol=1e-9)
    assert math.sqrt(var_r[-1]) > 250 * SIGMA_R  # it does blow up: cosh(3600/570) = 277
    damped = propagate(scenario_from_dict(_vertical_only("1 hr")), model=model)
    assert np.max(damped.variance[:, damped.index("dr_D")]) < 2 * SIGMA_R**2  # the loop holds it


def _two_state_loop(scenario, step, times):
    """The textbook loop of the undamped channel alone, x = (δr_D, δv_D), z = −δr_D + v."""
    g, r = scenario.constants.gravity, scenario.constants.earth_radius
    phi = expm(np.array([[0.0, 1.0], [2 * g / r, 0.0]]) * step)
    P, H, R = np.diag([SIGMA_R**2, SIGMA_V**2]), np.array([[-1.0, 0.0]]), np.array([[SIGMA_ALT**2]])
    out, t = [P[0, 0]], 0.0
    for t_next in times[1:]:
        while t < t_next - 1e-9:
            P = phi @ P @ phi.T
            t += step
            P = joseph_update(P, H, R).P
        out.append(P[0, 0])
    return np.array(out)


@pytest.mark.parametrize("model", ["micron45", "exact"])
def test_altitude_updates_every_10_s_hold_the_undamped_channel(model):
    """Undamped channel, altitude updates every 10 s (10 ft): the run equals the two-state textbook
    loop at every output row, and σ_r settles below the altimeter's σ on the steady state of the
    unstable mode u (growth a = e^{Δt/τ_s} per interval, no process noise): P_u⁺ = a² P_u⁺ R /
    (a² P_u⁺ + R), so P_u⁺ = (1 − a⁻²) R, while the stable mode dies out."""
    doc = _vertical_only("1 hr", measurements=[{"type": "altitude", "sigma": "10 ft", "every": "10 s"}])
    doc["time"].update(step="10 s", output_step="60 s")
    scenario = scenario_from_dict(doc)
    assert scenario.vertical_damping == "none"
    result = propagate(scenario, model=model)
    var = result.variance[:, result.index("dr_D")]
    expected = _two_state_loop(scenario, 10.0, result.times)
    np.testing.assert_allclose(var, expected, rtol=1e-9)
    late = np.sqrt(var[result.times >= 600.0])
    assert np.all(late < SIGMA_ALT) and np.all(np.diff(late) <= 0)
    limit = SIGMA_ALT * math.sqrt(1.0 - math.exp(-2 * 10.0 / _tau_s(scenario)))
    assert late[-1] == pytest.approx(limit, rel=1e-3)  # 0.566 m


def test_altitude_updates_bound_the_lab_vertical_channel_for_12_hours():
    """The full lab navigator (every source but the altimeter bias, earth rate on), undamped, with
    altitude updates every 10 s: σ_r stays below the altimeter's σ for 12 hours (the same
    navigator undamped without updates is refused: test above)."""
    doc = lab_document()
    doc["errors"]["altimeter"] = {"bias": "0 ft"}
    doc["time"].update(step="10 s", output_step="10 min")
    doc["measurements"] = [{"type": "altitude", "sigma": "10 ft", "every": "10 s"}]
    result = propagate(scenario_from_dict(doc))
    sigma = np.sqrt(result.variance[:, result.index("dr_D")])
    assert np.all(sigma[result.times >= 600.0] < SIGMA_ALT)
    assert sigma[-1] > 0.2 * SIGMA_ALT
    assert result.diagnostics["psd"] and result.diagnostics["n_updates"] == 4320


# --- micron-cov check reads the blocks back -------------------------------------------------------
ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def _check(name):
    out = CliRunner().invoke(main, ["check", str(ROOT / "scenarios" / f"{name}.yaml")])
    assert out.exit_code == 0, out.output
    return out.output.splitlines()


def test_check_lists_measurements_with_their_updates():
    lines = _check("van_triangle_aided")
    assert "  damping    none: the pure inertial vertical channel (gains zero; tau, zeta unused)" in lines
    assert "  measurements 2" in lines
    assert any(
        line.split()
        == ["measurements[0]", "altitude", "D,", "sigma", "3.048", "m,", "1440", "updates,", "10", "s", "to", "4", "hr"]
        for line in lines
    )
    assert any(line.split()[:5] == ["measurements[1]", "velocity", "N,E,", "sigma", "0.03048"] for line in lines)
    assert "  measurements none (unaided)" in _check("lab_anaheim")
    assert "  damping    altimeter loop (Appendix A)" in _check("lab_anaheim")


def test_check_lists_the_alignment_and_the_filter():
    lines = _check("lab_alignment")
    head = next(line for line in lines if line.startswith("  alignment"))
    assert "1 hr" in head and "step 10 s" in head and "errors.initial: from_alignment" in head
    assert any(
        line.split()[:6] == ["alignment.zero_velocity", "zero_velocity", "N,E,D,", "sigma", "0.001", "m/s,"]
        and "360 updates" in line
        for line in lines
    )
    assert any(line.strip().startswith("starts from") and "psi [3600, 3600, 3600] arcsec" in line for line in lines)
    lines = _check("lab_filter_design")
    assert any(line.startswith("  filter     12 states: psi_N") and "drift_B1_D" in line for line in lines)
    assert any("psi_D: σ grows 30 arcsec per hr" in line for line in lines)
    assert any(
        line.split()[:4] == ["measurements[0]", "position", "N,E,D,", "sigma"]
        and "[30, 30, 50] m" in line
        and "12 updates, 1 hr to 12 hr" in line
        for line in lines
    )
