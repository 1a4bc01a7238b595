"""Long and stiff runs: P stays finite, symmetric PSD, and right.

Stiff correlation times against closed forms and against a second
discretisation, σ from 1e-12 to 1e3 of nominal (RMS is linear in σ), latitudes
0 to ±89.9° against the closed-form rotation of an initial azimuth error, and
a 30-day run at 1 s steps against the same run at 60 s steps.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import make_scenario
from lab import lab_scenario

from micron_cov import CovarianceError, propagate
from micron_cov.discretisation import discrete_noise, stiff_halvings
from micron_cov.units import ARCMIN, ARCSEC, DEG_PER_HR, NM, UG
from micron_cov.validation.direct import propagate_direct

DAY = 86400.0
NAV = slice(0, 9)


def assert_valid(result):
    d = result.diagnostics
    assert d["psd"] and -1e-12 < d["min_scaled_eigenvalue"] <= 1.0
    assert 0.0 <= d["symmetry_error"] < 1e-12
    assert np.all(np.isfinite(result.variance)) and np.all(result.variance >= 0)


# --- the discretisation of a stiff Markov process ------------------------------------------------
@pytest.mark.parametrize("beta_dt", [1e-3, 0.5, 1.0, 3.0, 60.0, 3600.0, 1e5])
def test_markov_discrete_noise_closed_form(beta_dt):
    beta, sigma = 1.0 / 600.0, 10 * UG
    dt = beta_dt / beta
    phi, qk = discrete_noise(np.array([[-beta]]), np.array([[2 * sigma**2 * beta]]), dt)
    assert phi[0, 0] == pytest.approx(math.exp(-beta_dt), rel=1e-12, abs=1e-300)
    assert qk[0, 0] == pytest.approx(sigma**2 * -math.expm1(-2 * beta_dt), rel=1e-12)


@pytest.mark.parametrize("beta_dt", [0.1, 1.0, 60.0, 3600.0])
def test_integrated_markov_discrete_noise_closed_form(beta_dt):
    """x1' = x2, x2' = -β x2 + w: a velocity error driven by a Markov accelerometer error."""
    beta, q = 1.0, 2.0 * (10 * UG) ** 2
    dt = beta_dt / beta
    phi, qk = discrete_noise(np.array([[0.0, 1.0], [0.0, -beta]]), np.array([[0.0, 0.0], [0.0, q]]), dt)
    e1, e2 = -math.expm1(-beta_dt), -math.expm1(-2 * beta_dt)
    want = np.array(
        [
            [q / beta**2 * (dt - 2 * e1 / beta + e2 / (2 * beta)), q / beta * (e1 / beta - e2 / (2 * beta))],
            [q / beta * (e1 / beta - e2 / (2 * beta)), q * e2 / (2 * beta)],
        ]
    )
    np.testing.assert_allclose(qk, want, rtol=1e-9)
    np.testing.assert_allclose(phi, [[1.0, e1 / beta], [0.0, math.exp(-beta_dt)]], rtol=1e-12, atol=1e-300)


def test_stiff_steps_are_halved_only_when_needed():
    assert stiff_halvings(np.array([[-1.0 / 3600.0]]), 60.0) == 0
    assert stiff_halvings(np.array([[-1.0]]), 1.0) == 0
    assert stiff_halvings(np.array([[-1.0]]), 60.0) == 6  # 60 / 2**6 < 1


# --- correlation times from seconds to weeks ---------------------------------------------------------
@pytest.mark.parametrize("tau", [1.0, 10.0, 14 * DAY])
def test_correlation_time_extremes(tau):
    """A 60 s step (halved for τ = 1 s) against 1 s steps recorded every 60 s, and the direct P loop."""
    coarse = lab_scenario(duration=2 * 3600.0, step=60.0, tau_drift=tau, tau_acc=tau)
    fine = dataclasses.replace(coarse, step=1.0, output_step=60.0)
    a, b = propagate(coarse), propagate(fine)
    assert_valid(a)
    assert_valid(b)
    np.testing.assert_array_equal(a.times, b.times)
    np.testing.assert_allclose(a.rms[:, NAV], b.rms[:, NAV], rtol=1e-8, atol=0)
    direct = propagate_direct(coarse)
    np.testing.assert_allclose(a.rms[:, NAV], direct.rms[:, NAV], rtol=1e-8)


def test_second_correlation_time_with_ten_minute_steps():
    """β Δt = 600: the step that used to break PSD; the Markov states sit at their steady state."""
    s = lab_scenario(duration=12 * 3600.0, step=600.0, tau_drift=1.0, tau_acc=1.0)
    r = propagate(s)
    assert_valid(r)
    np.testing.assert_allclose(r.rms_of("acc_random_N")[1:], r.rms_of("acc_random_N")[0], rtol=1e-9)


# --- σ from 1e-12 to 1e3 of nominal ------------------------------------------------------------------
@pytest.mark.parametrize("factor", [1e-12, 1e-6, 1e3])
def test_rms_is_linear_in_sigma(factor):
    nominal = lab_scenario(duration=6 * 3600.0, step=60.0, events=[(3 * 3600.0, np.eye(3))])
    scaled = dataclasses.replace(nominal, errors={k: v * factor for k, v in nominal.errors.items()})
    a, b = propagate(nominal), propagate(scaled)
    assert_valid(b)
    live = a.rms[-1] > 0
    np.testing.assert_allclose(b.rms[:, live], factor * a.rms[:, live], rtol=1e-9)
    assert b.diagnostics["min_scaled_eigenvalue"] == pytest.approx(a.diagnostics["min_scaled_eigenvalue"], abs=1e-13)


# --- latitudes 0 to ±89.9° ---------------------------------------------------------------------------
@pytest.mark.parametrize("latitude_deg", [0.0, 45.0, 89.9, -89.9])
def test_azimuth_error_rotates_with_the_earth(latitude_deg):
    """ψ̇ = −ω×ψ: an initial azimuth error σ gives ψ_D = σ |cos²φ cos Ωt + sin²φ|."""
    phi, sigma = math.radians(latitude_deg), 3 * ARCMIN
    s = make_scenario({"initial.psi": [0, 0, sigma]}, latitude=phi, duration=DAY, step=600.0)
    r = propagate(s)
    assert_valid(r)
    omega_t = s.constants.earth_rate * r.times
    want = sigma * np.abs(np.cos(phi) ** 2 * np.cos(omega_t) + np.sin(phi) ** 2)
    np.testing.assert_allclose(r.rms_of("psi_D"), want, rtol=0, atol=1e-9 * ARCSEC)


@pytest.mark.parametrize("latitude_deg", [0.0, 89.9, -89.9])
def test_full_lab_at_extreme_latitudes_stays_valid(latitude_deg):
    r = propagate(lab_scenario(latitude=math.radians(latitude_deg), duration=DAY, step=60.0))
    assert_valid(r)
    assert 1e-3 * NM < r.rms_of("dr_N")[-1] < 1e3 * NM


# --- a run that cannot keep P valid stops --------------------------------------------------------------
def test_indefinite_raw_covariance_is_refused():
    s = lab_scenario(duration=3600.0, step=60.0)
    p_raw = np.diag(np.full(29, 1e-10))
    p_raw[0, 1] = p_raw[1, 0] = 1e-9  # correlation 10: not a covariance
    with pytest.raises(CovarianceError, match="not positive semi-definite"):
        propagate(s, p_raw=p_raw)


# --- 30 days at 1 s ----------------------------------------------------------------------------------------
@pytest.mark.slow
def test_thirty_days_at_one_second_steps():
    """2.6 million steps recorded hourly, against the same run at 60 s steps (both exact discretisations).

    A few sources keep the test fast; benchmarks/long_run.py times the full laboratory case.
    """
    errors = {
        "initial.psi": 20 * ARCSEC,
        "mesg1.bias_drift": 0.01 * DEG_PER_HR,
        "random_drift": 0.002 * DEG_PER_HR,
        "accelerometer.random": 10 * UG,
    }
    fine = dataclasses.replace(make_scenario(errors, duration=30 * DAY, step=1.0), output_step=3600.0)
    coarse = dataclasses.replace(fine, step=60.0)
    a = propagate(fine)
    assert a.diagnostics["n_steps"] == 30 * 86400 and a.times.size == 30 * 24 + 1
    assert_valid(a)
    b = propagate(coarse)
    np.testing.assert_array_equal(a.times, b.times)
    np.testing.assert_allclose(a.rms[:, NAV], b.rms[:, NAV], rtol=1e-8)
