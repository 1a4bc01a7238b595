"""The exact model: agreement with micron45 where docs/model.md §4 says the simplifications hold,
its transition matrix against independent formulations, events, and the ARO physics where the
two models legitimately differ."""

from dataclasses import replace

import numpy as np
import pytest
from conftest import LAB_C_ML, make_scenario
from lab import lab_scenario
from scipy.linalg import expm

from micron_cov import sources as src
from micron_cov.analysis.propagate import propagate
from micron_cov.engine.factored import initial_covariance, markov_noise
from micron_cov.engine.runner import Run
from micron_cov.frames import earth_rotation, euler_to_dcm, rsa_at, transport_matrix
from micron_cov.models.exact import Exact, magnus_transition
from micron_cov.models.micron45 import Micron45
from micron_cov.states import EX_ACC_RANDOM, EX_ARO1, EX_DRIFT_B1, EX_DRIFT_B2, N_NAV, NAV, VEL
from micron_cov.units import ARCSEC, DEG_PER_HR, FT, KTS, NM, UG
from micron_cov.validation.direct import propagate_direct
from micron_cov.validation.reference import ode_covariance, ode_transition

G = 9.80665
LEVEL_NORTH = np.eye(3)  # case x north, y east, z down
ATTITUDES = {"lab": LAB_C_ML, "level_north": LEVEL_NORTH}


def lab(C_ML=LAB_C_ML, **kw):
    """The lab case (tests/lab.py) on the exact model."""
    return lab_scenario(C_ML=C_ML, model="exact", **kw)


def assert_nav_close(a, b, rel):
    """Every navigation RMS history of ``a`` within ``rel`` of the peak of both (floor: ``rel`` of
    1 arcsec, 1 kt, 1 nm, so that a state both models leave at zero compares round-off)."""
    for j, unit in zip(range(N_NAV), [ARCSEC] * 3 + [KTS] * 3 + [NM] * 3):
        peak = max(a.rms[:, j].max(), b.rms[:, j].max())
        err = np.max(np.abs(a.rms[:, j] - b.rms[:, j]))
        assert err <= rel * max(peak, unit), f"{a.names[j]}: {err:.3e} vs peak {peak:.3e}"


def correlated_p_raw(scenario, pairs):
    """P_raw where each (key_a, key_b) pair is one shared realisation, axis by axis."""
    sig = np.array([s.sigma for s in src.constant_sources(scenario)])
    p = np.diag(sig**2)
    for ka, kb in pairs:
        ia, ib = src.CONSTANT_INDEX[ka], src.CONSTANT_INDEX[kb]
        p[ia, ib] = p[ib, ia] = np.diag(sig[ia] * sig[ib])
    return p


# --- structure of F --------------------------------------------------------------------


def test_noise_block_is_time_invariant():
    m = Exact(lab())
    nm = np.r_[NAV, EX_ACC_RANDOM, 32:35]
    f0, f1 = m.dynamics(LAB_C_ML, 0.0), m.dynamics(LAB_C_ML, 31000.0)
    assert np.array_equal(f0[np.ix_(nm, nm)], f1[np.ix_(nm, nm)])
    assert not np.allclose(f0[:, EX_DRIFT_B1], f1[:, EX_DRIFT_B1])  # the time-varying part moves


def test_earth_rotation_closed_form_is_expm():
    for t in (0.0, 4000.0, 43200.0):
        for gam in ([0, 0, -1.0], [1.0, 0, 0], [0.3, -0.5, 0.8]):
            closed = earth_rotation(0.59, 7.292115e-5, t) @ np.asarray(gam)
            reference = expm(transport_matrix(0.59, 7.292115e-5) * t) @ np.asarray(gam)
            assert np.allclose(closed, reference, rtol=0, atol=1e-14)


def test_rsa_at_is_an_inertially_fixed_vector_seen_from_the_earth():
    """γ(t) keeps its length and its component along the earth axis, obeys γ̇ = −ω × γ, and comes
    back after one sidereal day; all written from the physics, not from frames.earth_rotation."""
    lat, rate = 0.59, 7.292115e-5
    omega = rate * np.array([np.cos(lat), 0.0, -np.sin(lat)])  # earth rate in NED [rad/s]
    day = 2 * np.pi / rate
    for gam in ([0, 0, -1.0], [1.0, 0, 0], np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])):
        gam = np.asarray(gam)
        for t in (1000.0, 4000.0, 43200.0):
            g, h = rsa_at(gam, lat, rate, t), 1.0
            assert abs(np.linalg.norm(g) - 1.0) < 1e-15
            assert abs(g @ omega - gam @ omega) < 1e-15 * rate
            rate_of_change = (rsa_at(gam, lat, rate, t + h) - rsa_at(gam, lat, rate, t - h)) / (2 * h)
            assert np.allclose(
                rate_of_change, -np.cross(omega, g), rtol=0, atol=1e-8 * rate
            )  # finite-difference error ~1e-13
            assert not np.allclose(g, gam, rtol=0, atol=1e-3)  # it moves
        assert np.allclose(rsa_at(gam, lat, rate, day), gam, rtol=0, atol=1e-12)


@pytest.mark.parametrize("angle", [90.0, 70.0])
def test_common_drift_passes_whole(angle):
    """An equal drift on both MESGs is the computer-frame drift: D1 + D2 = I for any RSA pair."""
    a = np.radians(angle)
    sc = make_scenario(gamma1=(0, 0, -1), gamma2=(np.sin(a), 0, -np.cos(a)), model="exact")
    m = Exact(sc)
    for t in (0.0, 20000.0):
        f = m.dynamics(LAB_C_ML, t)
        assert np.allclose(f[0:3, EX_DRIFT_B1] + f[0:3, EX_DRIFT_B2], LAB_C_ML, rtol=0, atol=1e-14)


# --- agreement with micron45 where the simplifications hold (docs/model.md §4) ------------


@pytest.mark.parametrize("attitude", ATTITUDES)
@pytest.mark.parametrize(
    "only", ["initial", "accelerometer.bias", "accelerometer.random", "random_drift", "altimeter", "mass_unbalance"]
)
def test_models_agree_where_simplifications_hold(attitude, only):
    sc = lab(ATTITUDES[attitude])
    ex, m45 = propagate(sc, "exact", only=only), propagate(sc, "micron45", only=only)
    assert ex.rms[:, :N_NAV].max() > 0
    assert_nav_close(ex, m45, 1e-9)


@pytest.mark.parametrize("attitude", ATTITUDES)
def test_models_agree_for_shared_bias_drift(attitude):
    """ε_B2 ≡ ε_B1 (one realisation): γ-dependent drift δP_C vanishes, exact's D1 + D2 = I."""
    sc = lab(ATTITUDES[attitude])
    only = src.select_sources("mesg1.bias_drift,mesg2.bias_drift")
    p_raw = correlated_p_raw(sc, [("mesg1.bias_drift", "mesg2.bias_drift")]) * _mask(sc, only)
    ex, m45 = propagate(sc, "exact", p_raw=p_raw), propagate(sc, "micron45", p_raw=p_raw)
    assert ex.rms_of("dr_E")[-1] > 1000.0  # kilometres of drift error: not a vacuous test
    assert_nav_close(ex, m45, 1e-9)


@pytest.mark.parametrize("attitude", ATTITUDES)
def test_models_agree_for_equal_accelerometer_scale_factors(attitude):
    """k_x ≡ k_y ≡ k_z: K f^M = k f^M, the report's δC_v = k."""
    sc = lab(ATTITUDES[attitude])
    i = src.CONSTANT_INDEX["accelerometer.scale_factor"]
    p_raw = np.zeros((src.N_CONSTANTS, src.N_CONSTANTS))
    p_raw[i, i] = (100e-6) ** 2
    ex, m45 = propagate(sc, "exact", p_raw=p_raw), propagate(sc, "micron45", p_raw=p_raw)
    assert ex.rms_of("psi_D")[-1] > 0.01 * ARCSEC  # P_g ∇ path active
    assert_nav_close(ex, m45, 1e-9)


def test_independent_bias_drifts_differ():
    """Where the report's δP_C averaging does not hold, the models must differ (a finding)."""
    sc = lab()
    ex, m45 = propagate(sc, "exact", only="mesg1.bias_drift"), propagate(sc, "micron45", only="mesg1.bias_drift")
    assert abs(ex.rms_of("psi_D")[-1] / m45.rms_of("psi_D")[-1] - 1.0) > 0.1


def _mask(scenario, only):
    keep = np.array([s.name in only for s in src.constant_sources(scenario)], float)
    return np.outer(keep, keep)


# --- the transition matrix -------------------------------------------------------------


def _scales(m):
    """Typical size of each exact state [SI], for the ODE reference."""
    return np.r_[
        [ARCSEC] * 3,
        [0.1 * FT] * 3,
        [100 * FT] * 3,
        [0.01 * DEG_PER_HR] * 6,
        [1e-4] * 6,
        1e-3 * DEG_PER_HR / G,
        [50 * UG] * 3,
        [1e-4] * 3,
        50 * FT,
        [10 * UG] * 3,
        [0.002 * DEG_PER_HR] * 3,
    ]


def _rel(a, b, scale):
    """Largest entry error in units of the states' scales (Φ_ij s_j / s_i)."""
    return float(np.max(np.abs(a - b) * scale[None, :] / scale[:, None]))


@pytest.mark.parametrize("t", [0.0, 15000.0, 41000.0])
def test_transition_against_ode(t):
    m = Exact(lab())
    s = _scales(m)
    ref = ode_transition(lambda u: m.dynamics(LAB_C_ML, u), t, 60.0, scale=s)
    assert _rel(m.transition(LAB_C_ML, t, 60.0), ref, s) < 1e-10
    mag = magnus_transition(lambda u: m.dynamics(LAB_C_ML, u), t, 60.0, substeps=2)
    assert _rel(mag, ref, s) < 1e-6


def test_magnus_is_fourth_order():
    m = Exact(lab())
    s = _scales(m)
    exact = m.transition(LAB_C_ML, 5000.0, 60.0)
    errs = [_rel(magnus_transition(lambda u: m.dynamics(LAB_C_ML, u), 5000.0, 60.0, n), exact, s) for n in (2, 4)]
    assert 13.0 < errs[0] / errs[1] < 19.0  # 2⁴ = 16


@pytest.mark.slow
def test_covariance_against_ode_over_lab_run():
    """Factored propagation of the 12-h lab run vs a DOP853 solve of Ṗ = FP + PFᵀ + Q (rtol 1e-12)."""
    sc = lab()
    res = propagate(sc, "exact")
    m = Exact(sc)
    run = Run(sc, "exact", None, None)
    p0 = initial_covariance(m, sc, run.p_raw, run.mvar)
    qc = markov_noise(m.markov_map(LAB_C_ML), run.mvar, run.beta)
    p = ode_covariance(lambda u: m.dynamics(LAB_C_ML, u), p0, qc, res.times, res.rms.max(axis=0))
    rms = np.sqrt(np.maximum(np.einsum("kii->ki", p), 0.0))
    peak = res.rms.max(axis=0)
    assert np.max(np.abs(rms - res.rms)[:, :N_NAV] / peak[:N_NAV]) < 1e-9


def test_propagate_matches_direct():
    sc = lab(events=[(4 * 3600.0, euler_to_dcm(0.0, 0.0, np.radians(90.0)))], duration=6 * 3600.0)
    assert_nav_close(propagate(sc, "exact"), propagate_direct(sc, "exact"), 1e-10)


# --- events --------------------------------------------------------------------------------


def test_event_of_zero_rotation_changes_nothing():
    base = lab(duration=6 * 3600.0)
    same = lab(duration=6 * 3600.0, events=[(2 * 3600.0, LAB_C_ML)])
    a, b = propagate(base, "exact"), propagate(same, "exact")
    assert np.allclose(a.variance, b.variance, rtol=1e-12, atol=0.0)


@pytest.mark.slow
def test_event_equals_remainder_at_new_attitude():
    """After an event the run continues from P(t_e) with F(t) at the new attitude."""
    t_e, c_new = 3 * 3600.0, euler_to_dcm(0.1, -0.2, np.radians(120.0))
    sc = lab(duration=5 * 3600.0, events=[(t_e, c_new)])
    with_event = propagate(sc, "exact")
    before = propagate(lab(duration=5 * 3600.0), "exact", snapshots=[t_e])
    m = Exact(sc)
    run = Run(sc, "exact", None, None)
    qc = markov_noise(m.markov_map(c_new), run.mvar, run.beta)
    k = with_event.times >= t_e - 1e-9
    p = ode_covariance(
        lambda u: m.dynamics(c_new, u), before.snapshots[t_e], qc, with_event.times[k], with_event.rms.max(axis=0)
    )
    rms = np.sqrt(np.maximum(np.einsum("kii->ki", p), 0.0))
    peak = with_event.rms.max(axis=0)[:N_NAV]
    assert np.max(np.abs(rms[:, :N_NAV] - with_event.rms[k, :N_NAV]) / peak) < 1e-9
    # and the rotation matters: the run without the event ends elsewhere
    assert abs(before.rms_of("dr_N")[-1] / with_event.rms_of("dr_N")[-1] - 1.0) > 0.01


# --- Markov states with their own correlation times -------------------------------------


def test_unequal_accelerometer_correlation_times():
    """Each accelerometer axis keeps its own correlation time: axis by axis it is micron45 with that τ."""
    taus = np.array([60.0, 600.0, 6000.0])
    sc = replace(
        lab(duration=4 * 3600.0), correlation_times={"random_drift": np.full(3, 3600.0), "accelerometer.random": taus}
    )
    with pytest.raises(ValueError):
        Micron45(sc)
    res = propagate(sc, "exact", only="accelerometer.random")
    assert np.allclose(res.rms[:, EX_ACC_RANDOM], 10 * UG, rtol=1e-9, atol=0.0)  # stationary: σ throughout
    for axis, tau in zip("xyz", taus):
        one = replace(
            sc, correlation_times={"random_drift": np.full(3, 3600.0), "accelerometer.random": np.full(3, tau)}
        )
        name = f"accelerometer.random.{axis}"
        assert_nav_close(propagate(sc, "exact", only=name), propagate(one, "micron45", only=name), 1e-9)


# --- where the models legitimately differ: ARO (docs/model.md §2) ------------------------------


def _aro_df(model, C_ML=LAB_C_ML):
    """δf^L [g] at t = 0 from a 0.1 mrad x-scale-factor error on MESG 1."""
    r = np.zeros(src.N_CONSTANTS)
    r[src.CONSTANT_INDEX["mesg1.aro_scale_factor"].start] = 1e-4
    x = model.initial_map(C_ML, 0.0) @ r
    return (model.dynamics(C_ML, 0.0) @ x)[VEL] / G


def test_aro_specific_force_lab():
    sc = lab()
    assert np.allclose(_aro_df(Exact(sc)), [-4.714e-5, 0.0, -3.333e-5], rtol=0, atol=0.001e-5)
    assert np.allclose(_aro_df(Micron45(sc)), [2.722e-5, 0.0, -1.925e-5], rtol=0, atol=0.001e-5)
    # split: the report's resolution alone is micron45 at t = 0; the projection alone is vertical
    assert np.allclose(_aro_df(Exact(sc, aro_terms=("report",))), _aro_df(Micron45(sc)), rtol=0, atol=1e-15)
    assert np.allclose(_aro_df(Exact(sc, aro_terms=("projection",))), [0.0, 0.0, -1e-4 / 3], rtol=0, atol=1e-12)
    assert np.allclose(
        _aro_df(Exact(sc, aro_terms=("redundant_axis",))), [-np.sqrt(2) / 3 * 1e-4, 0, 0], rtol=0, atol=1e-12
    )


def test_aro_response_fig_3_3_3():
    """ARO errors do not drive ψ (both models); the early north velocity scales as δf_N: −√3 ×."""
    sc = make_scenario({"mesg1.aro_scale_factor": [1e-4, 0, 0]}, duration=3600.0, model="exact")
    ex, m45 = propagate(sc, "exact"), propagate(sc, "micron45")
    assert ex.rms[:, 0:3].max() == 0.0 and m45.rms[:, 0:3].max() == 0.0
    t = 300.0  # 5 min: γ has moved 0.02 rad, δf still its t = 0 value to ~1 %
    k = int(np.searchsorted(ex.times, t))
    ratio = ex.rms_of("dv_N")[k] / m45.rms_of("dv_N")[k]
    assert ratio == pytest.approx(np.sqrt(3.0), rel=0.02)  # 4.714 / 2.722
    # Schuler response to the exact model's constant north δf = −(√2/3) g δC: δv_N = δf sin(ω_s t)/ω_s
    ws = np.sqrt(G / 6378137.0)
    assert ex.rms_of("dv_N")[k] == pytest.approx(np.sqrt(2) / 3 * 1e-4 * G * np.sin(ws * t) / ws, rel=0.01)


def test_aro_terms_validated():
    sc = lab()
    with pytest.raises(ValueError, match="unknown ARO term"):
        Exact(sc, aro_terms=("projektion",))
    with pytest.raises(ValueError, match="pick one"):
        Exact(sc, aro_terms=("report", "projection"))
    assert np.all(Exact(sc, aro_terms=()).dynamics(LAB_C_ML, 0.0)[:, EX_ARO1] == 0.0)


@pytest.mark.parametrize("model", ["micron45", "exact"])
def test_correlated_p_raw_factored_matches_direct(model):
    """Correlated raw constants through an attitude change: Ψ L form (L Lᵀ = P_raw) vs P_z ← T P_z Tᵀ."""
    sc = lab(duration=3 * 3600.0, events=[(3600.0, euler_to_dcm(0.0, 0.3, np.radians(45.0)))])
    p_raw = correlated_p_raw(
        sc, [("mesg1.bias_drift", "mesg2.bias_drift"), ("mesg1.aro_scale_factor", "mesg2.aro_scale_factor")]
    )
    i, j = src.CONSTANT_INDEX["mesg1.bias_drift"], src.CONSTANT_INDEX["mesg2.bias_drift"]
    p_raw[i, j] *= 0.5  # partly shared: no state cancels to zero, so the direct form stays PSD too
    p_raw[j, i] *= 0.5
    assert_nav_close(propagate(sc, model, p_raw=p_raw), propagate_direct(sc, model, p_raw=p_raw), 1e-9)


@pytest.mark.slow
def test_magnus_run_within_a_millionth_of_exact():
    """The Magnus method with 2 substeps per 60-s step: RMS histories within 1e-6 of the closed form
    (benchmarks/exact.py measures the same over 12 h)."""
    sc = lab(duration=4 * 3600.0)
    exact = propagate(sc, "exact")
    magnus = propagate(sc, Exact(sc, method="magnus", substeps=2))
    assert magnus.model == "exact"
    assert_nav_close(magnus, exact, 1e-6)
    one = propagate(sc, Exact(sc, method="magnus", substeps=1))
    err = max(np.max(np.abs(one.rms[:, j] - exact.rms[:, j])) / exact.rms[:, j].max() for j in range(N_NAV))
    assert 1e-9 < err  # one substep is measurably off: the test above is not vacuous
