"""The 45-state model against the classical single-source responses (docs/model.md §6).

Earth rate is switched off where the closed form ignores Foucault coupling,
and the case frame is aligned with L so that a case axis is a level axis.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import LAB_C_ML, make_scenario
from lab import lab_scenario

from micron_cov import sources as src
from micron_cov.analysis.propagate import propagate
from micron_cov.discretisation import transition_matrix
from micron_cov.frames import euler_to_dcm, rsa_at
from micron_cov.models import micron45
from micron_cov.scenario.spec import Constants
from micron_cov.states import M45_ACC_RANDOM, MICRON45_STATES
from micron_cov.units import ARCSEC, DEG_PER_HR, UG
from micron_cov.validation.direct import propagate_direct

NO_EARTH_RATE = Constants(earth_rate=0.0)
R = Constants().earth_radius
G = Constants().gravity
WS = np.sqrt(G / R)
MM = 1e-3  # [m]


def level_scenario(errors, **kw):
    """Case axes along N, E, D; spin axes up and north; no earth rate unless asked."""
    kw.setdefault("constants", NO_EARTH_RATE)
    return make_scenario(errors, C_ML=np.eye(3), **kw)


def test_north_accelerometer_bias_gives_schuler_position_error():
    bias = 50 * UG
    r = propagate(level_scenario({"accelerometer.bias": [bias, 0, 0]}, duration=6 * 3600.0))
    t = r.times
    expected = bias / WS**2 * (1 - np.cos(WS * t))
    np.testing.assert_allclose(r.rms_of("dr_N"), expected, rtol=0, atol=1 * MM)
    assert np.max(r.rms[:, 0:3]) == 0.0  # ψ untouched


def test_east_gyro_drift_ramps_psi_and_north_position():
    eps = 0.01 * DEG_PER_HR
    r = propagate(level_scenario({"mesg1.bias_drift": [0, eps, 0]}, duration=6 * 3600.0))
    t = r.times
    np.testing.assert_allclose(r.rms_of("psi_E"), eps * t, rtol=0, atol=1e-6 * ARCSEC)
    expected = R * eps * (t - np.sin(WS * t) / WS)
    np.testing.assert_allclose(r.rms_of("dr_N"), expected, rtol=0, atol=1 * MM)


def test_initial_tilt_gives_schuler_position_error():
    tilt = 20 * ARCSEC
    r = propagate(level_scenario({"initial.psi": [0, tilt, 0]}, duration=6 * 3600.0))
    expected = R * tilt * (1 - np.cos(WS * r.times))
    np.testing.assert_allclose(r.rms_of("dr_N"), expected, rtol=0, atol=1 * MM)
    np.testing.assert_allclose(r.rms_of("psi_E"), tilt, rtol=1e-12)


def horizontal_block(scenario):
    f = micron45.Micron45(scenario).dynamics(scenario.C_ML)
    idx = [3, 4, 6, 7]  # δv_N, δv_E, δr_N, δr_E
    return f[np.ix_(idx, idx)]


def test_schuler_period_without_earth_rate():
    lam = np.linalg.eigvals(horizontal_block(level_scenario({})))
    np.testing.assert_allclose(np.sort(np.abs(lam.imag)), WS, rtol=1e-12)
    assert 2 * np.pi / WS / 60 == pytest.approx(84.45, abs=0.01)  # [min]


@pytest.mark.parametrize("latitude_deg", [0.0, 33.835, 60.0, -45.0])
def test_foucault_split_of_the_schuler_frequency(latitude_deg):
    s = level_scenario({}, latitude=np.radians(latitude_deg), constants=Constants())
    w_d = Constants().earth_rate * np.sin(s.latitude)
    freqs = np.sort(np.abs(np.linalg.eigvals(horizontal_block(s)).imag))
    exact = np.sqrt(WS**2 + w_d**2)
    np.testing.assert_allclose(freqs, np.sort([exact - abs(w_d)] * 2 + [exact + abs(w_d)] * 2), rtol=1e-9)


@pytest.mark.parametrize("latitude_deg, sense", [(33.835, +1.0), (-33.835, -1.0)])
def test_foucault_turns_the_oscillation_clockwise_in_the_north(latitude_deg, sense):
    """A north position error's swing plane turns from N toward E (clockwise from above) at Ω sin φ."""
    s = level_scenario({}, latitude=np.radians(latitude_deg), constants=Constants())
    f = micron45.Micron45(s).dynamics(s.C_ML)
    x = np.zeros(45)
    x[6] = 1000.0
    period = 2 * np.pi / WS
    k = 5  # Schuler periods: the plane turns ~59° at Anaheim, no wrap-around
    x_t = transition_matrix(f, k * period) @ x
    # swing-plane angle measured from north toward east: clockwise seen from above
    angle = np.arctan2(x_t[7], x_t[6])
    w_d = Constants().earth_rate * np.sin(s.latitude)
    assert np.sign(angle) == sense
    assert angle == pytest.approx(w_d * k * period, rel=1e-2)


def test_vertical_channel_damping_and_undamped_instability():
    s = level_scenario({})
    k1, k2 = micron45.vertical_gains(s.tau_vertical, s.zeta, WS)
    f = micron45.Micron45(s).dynamics(s.C_ML)
    vert = f[np.ix_([5, 8], [5, 8])]
    lam = np.linalg.eigvals(vert)
    wn = 1 / (s.tau_vertical * s.zeta)
    np.testing.assert_allclose(np.abs(lam), wn, rtol=1e-12)
    np.testing.assert_allclose(-lam.real / np.abs(lam), s.zeta, rtol=1e-12)
    # without the altimeter loop the channel diverges as cosh(t/τ_v), τ_v = sqrt(R/2g)
    undamped = vert.copy()
    undamped[0, 1] += k2
    undamped[1, 1] += k1
    tau_v = np.sqrt(R / (2 * G))
    assert tau_v == pytest.approx(570, abs=1)
    t = 3000.0
    phi = transition_matrix(undamped, t)
    assert phi[1, 1] == pytest.approx(np.cosh(t / tau_v), rel=1e-10)


def test_product_states_follow_the_rsas_for_hours():
    """x(t) = Φ(t) G(γ0) r has product states equal to G(γ(t)) r: the one rule of §3."""
    s = make_scenario({})
    model = micron45.Micron45(s)
    rng = np.random.default_rng(1)
    r = rng.standard_normal(src.N_CONSTANTS) * 1e-5
    x = model.initial_map(s.C_ML, 0.0) @ r
    steps, dt = 438, 60.0
    t = steps * dt
    phi = transition_matrix(model.dynamics(s.C_ML), dt)
    x_t = x
    for _ in range(steps):
        x_t = phi @ x_t
    direct = model.initial_map(s.C_ML, t) @ r
    rows = micron45.CONSTANT_ROWS
    np.testing.assert_allclose(x_t[rows], direct[rows], rtol=0, atol=1e-13 * np.max(np.abs(direct)))
    # and the RSAs really moved: γ1 left the vertical by Ω cos φ t
    g1 = rsa_at(s.gamma1, s.latitude, s.constants.earth_rate, t)
    assert np.degrees(np.arccos(-g1[2])) > 50


def test_event_remap_equals_building_at_the_new_attitude():
    """T P_z(C_old) Tᵀ = P_z(C_new) at the same instant (zero-length propagation)."""
    s = lab_scenario()
    model = micron45.Micron45(s)
    t = 3.1 * 3600.0
    c_new = euler_to_dcm(0.1, -0.2, 1.3)
    p_raw = np.diag(np.array([x.sigma for x in src.constant_sources(s)]) ** 2)
    mvar = np.array([x.sigma for x in src.markov_sources(s)]) ** 2

    def augmented(c):
        g = model.initial_map(c, t)
        b = model.markov_map(c)
        top = np.hstack([g @ p_raw @ g.T + (b * mvar) @ b.T, g @ p_raw])
        return np.vstack([top, np.hstack([p_raw @ g.T, p_raw])])

    t_x, t_r = model.event_map(s.C_ML, c_new, t)
    t_z = np.eye(45 + src.N_CONSTANTS)
    t_z[:45, :45], t_z[:45, 45:] = t_x, t_r
    before, after = augmented(s.C_ML), augmented(c_new)
    # navigation initial conditions stay as they were (their rows of G are not rebuilt)
    remapped = t_z @ before @ t_z.T
    np.testing.assert_allclose(remapped, after, rtol=0, atol=1e-15 * np.max(np.abs(after)))
    assert np.max(np.abs(t_x[M45_ACC_RANDOM, M45_ACC_RANDOM] - c_new @ s.C_ML.T)) == 0


def assert_same_histories(a, b, rtol):
    scale = np.max(a.variance, axis=0)
    scale[scale == 0] = 1.0
    assert np.max(np.abs(a.variance - b.variance) / scale) < rtol


@pytest.mark.parametrize(
    "events",
    [
        (),
        ((4 * 3600.0, euler_to_dcm(0, 0, np.pi / 2)),),
        ((4 * 3600.0 + 30.0, euler_to_dcm(0.2, 0.1, 2.0)), (9 * 3600.0, LAB_C_ML)),
    ],
)
def test_factored_propagation_equals_the_textbook_loop(events):
    """P = Ψ P_raw Ψᵀ + M by doubling against P ← Φ P Φᵀ + Q_k step by step, events included."""
    s = lab_scenario(events=events)
    assert_same_histories(propagate(s), propagate_direct(s), 1e-10)


def test_null_attitude_change_changes_nothing():
    plain = propagate(lab_scenario())
    same = propagate(lab_scenario(events=((5 * 3600.0, LAB_C_ML),)))
    assert_same_histories(plain, same, 1e-12)


def test_an_event_changes_the_error_sources_not_the_navigation_state():
    s = lab_scenario(events=((6 * 3600.0, euler_to_dcm(0, 0, np.pi / 2)),))
    r = propagate(s)
    k = int(np.argmin(np.abs(r.times - 6 * 3600.0)))
    plain = propagate(lab_scenario())
    # navigation variances continuous through the event, sources rebuilt
    np.testing.assert_allclose(r.variance[k, :9], plain.variance[k, :9], rtol=1e-12)
    assert not np.allclose(r.variance[k + 1 :, 6:8], plain.variance[k + 1 :, 6:8], rtol=1e-3)


def test_thirty_days_keep_p_symmetric_and_psd():
    s = lab_scenario(duration=30 * 86400.0, step=600.0, events=((10 * 86400.0, euler_to_dcm(0.3, 0.0, 1.0)),))
    r = propagate(s)
    d = r.diagnostics
    assert d["psd"] and d["min_scaled_eigenvalue"] > -1e-12 and d["symmetry_error"] < 1e-12
    p = r.covariance
    assert np.array_equal(p, p.T)
    scale = 1 / np.sqrt(np.maximum(np.diag(p), 1e-300))
    assert np.linalg.eigvalsh(p * scale[:, None] * scale[None, :])[0] > -1e-10
    assert np.all(np.isfinite(r.variance))


def test_only_keeps_one_source():
    s = lab_scenario()
    one = propagate(s, only="mesg1.bias_drift.x")
    alone = propagate(
        make_scenario(
            {"mesg1.bias_drift": [0.01 * DEG_PER_HR, 0, 0]}, mass_unbalance_coefficient=s.mass_unbalance_coefficient
        )
    )
    assert_same_histories(one, alone, 1e-13)


def test_state_table_matches_table_b1():
    names = [s.name for s in MICRON45_STATES]
    assert len(names) == len(set(names)) == 45
    assert names[9] == "dC1D_g1N" and names[15] == "dCNE_g1N_g2N" and names[24] == "dPC_g1N_g1N"
    assert names[30:33] == ["acc_random_N", "acc_random_E", "acc_random_D"]
    assert names[36] == "alt_bias" and names[40] == "dPg" and names[44] == "dCv"


def test_shared_realisation_cancels_dpc_in_both_formulations():
    """ε_B2 ≡ ε_B1 (fully correlated raw constants): δP_C = 0 exactly, and both propagations agree.

    The textbook loop sums the cancelling terms and leaves round-off of either sign; its PSD check
    judges such a state against the size of the terms that cancel, not against its own zero.
    """
    s = lab_scenario(duration=6 * 3600.0, events=((3 * 3600.0, euler_to_dcm(0, 0, 1.0)),))
    p = np.diag([x.sigma for x in src.constant_sources(s)]) ** 2
    i1, i2 = src.CONSTANT_INDEX["mesg1.bias_drift"], src.CONSTANT_INDEX["mesg2.bias_drift"]
    sd = np.sqrt(np.diag(p))
    for a, b in zip(range(i1.start, i1.stop), range(i2.start, i2.stop)):
        p[a, b] = p[b, a] = sd[a] * sd[b]
    factored, direct = propagate(s, p_raw=p), propagate_direct(s, p_raw=p)
    independent = propagate(s)
    dpc = slice(24, 30)
    live = np.ones(45, bool)
    live[dpc] = False
    scale = np.maximum(np.max(factored.variance[:, live], axis=0), 1e-300)
    assert np.max(np.abs(factored.variance[:, live] - direct.variance[:, live]) / scale) < 1e-10
    assert np.max(direct.variance[:, dpc]) < 1e-24 * np.max(independent.variance[:, dpc])
    assert np.max(factored.variance[:, dpc]) < 1e-24 * np.max(independent.variance[:, dpc])
