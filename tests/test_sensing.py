"""Physics checks of the first-order sensing/drift terms against the direct simulation."""

import numpy as np
import pytest

from micron_cov.frames import euler_to_dcm, nearest_rotation
from micron_cov.models import sensing as S
from micron_cov.units import DEG_PER_HR, UG
from micron_cov.validation import simulation as sim

G = 9.80665
C_LAB = nearest_rotation([[0.816, -0.408, -0.408], [0.0, -0.707, 0.707], [-0.577, -0.577, -0.577]])
G1_LAB = np.array([0.0, 0.0, -1.0])
G2_LAB = np.array([1.0, 0.0, 0.0])
F_LAB = np.array([0.0, 0.0, -G])
ARO_LAB = np.array([1e-4, 0.0, 0.0])  # 0.1 mrad x scale factor, MESG 1
ZERO = np.zeros(3)


def _lab_m():
    return C_LAB.T @ G1_LAB, C_LAB.T @ G2_LAB, C_LAB.T @ F_LAB


def _rsa_pair(rng, angle_deg):
    a = rng.normal(size=3)
    a /= np.linalg.norm(a)
    b = rng.normal(size=3)
    b -= (a @ b) * a
    b /= np.linalg.norm(b)
    ang = np.radians(angle_deg)
    return a, np.cos(ang) * a + np.sin(ang) * b


def _attitude(rng):
    return euler_to_dcm(*rng.uniform(-np.pi, np.pi, 3))


# --- structure -------------------------------------------------------------------------


def test_spin_to_level_inverts_projection():
    rng = np.random.default_rng(0)
    g1L, g2L = _rsa_pair(rng, 70.0)
    C = _attitude(rng)
    g1, g2 = C.T @ g1L, C.T @ g2L
    f_L = rng.normal(size=3) * G
    f_S = S.spin_frame_matrix(g1, g2) @ (C.T @ f_L)
    assert np.allclose(S.spin_to_level(C, g1, g2) @ f_S, f_L, rtol=0, atol=1e-9 * UG)


def test_spin_to_level_is_rotation_for_orthogonal_rsas():
    g1, g2, _ = _lab_m()
    CSL = S.spin_to_level(C_LAB, g1, g2)
    assert np.allclose(CSL.T @ CSL, np.eye(3), atol=1e-12)
    assert np.allclose(CSL[:, 0], G1_LAB, atol=1e-12) and np.allclose(CSL[:, 1], G2_LAB, atol=1e-12)


# --- laboratory numbers (docs/model.md §2) --------------------------------------------------


def test_lab_projection_alone_is_vertical():
    g1, g2, f = _lab_m()
    J1, _ = S.aro_projection_jacobians(C_LAB, g1, g2, f)
    expected = np.array([0.0, 0.0, -G * 1e-4 / 3.0])  # −3.333e-5 g: readout length error
    assert np.allclose(J1 @ ARO_LAB, expected, rtol=0, atol=1e-4 * UG)
    nl = sim.projection_error(C_LAB, G1_LAB, G2_LAB, F_LAB, ARO_LAB, ZERO, redundant_axis=False)
    assert np.allclose(nl, expected, rtol=0, atol=1e-3 * UG)


def test_lab_report_resolution():
    g1, g2, f = _lab_m()
    J1, _ = S.aro_report_jacobians(C_LAB, g1, g2, f)
    # C_M^L δC_M^S f^M with δC_M^S f = (g·1e-4/3) [1, 0, 0]ᵀ read as M components:
    # (g·1e-4/3) × (case x axis in L) = [√2/(3√3), 0, −1/(3√3)]·1e-4 g = [2.722e-5, 0, −1.925e-5] g
    expected = G * 1e-4 * np.array([np.sqrt(2.0), 0.0, -1.0]) / (3.0 * np.sqrt(3.0))
    assert np.allclose(J1 @ ARO_LAB, expected, rtol=0, atol=1e-4 * UG)
    assert np.allclose(J1 @ ARO_LAB / G, [2.72e-5, 0.0, -1.92e-5], rtol=0, atol=0.01e-5)


def test_lab_projection_plus_redundant_axis():
    g1, g2, f = _lab_m()
    nl = sim.projection_error(C_LAB, G1_LAB, G2_LAB, F_LAB, ARO_LAB, ZERO)
    assert np.allclose(nl, np.array([-4.714e-5, 0.0, -3.333e-5]) * G, rtol=0, atol=0.01 * UG)
    # first order: −(√2/3)·1e-4 g north = −4.7140e-5 g, −1e-4/3 g down
    expected = np.array([-np.sqrt(2.0) / 3.0, 0.0, -1.0 / 3.0]) * 1e-4 * G
    R1, _ = S.aro_redundant_axis_jacobians(C_LAB, g1, g2, f)
    # orthogonal RSAs: δf_RA = −Δ (γ1·f) b2 = −(δγ1·γ2) g north
    delta = (ARO_LAB * g1) @ g2
    assert np.allclose(R1 @ ARO_LAB, -delta * G * G2_LAB, rtol=0, atol=1e-6 * UG)
    J1, _ = S.aro_jacobians(C_LAB, g1, g2, f)
    assert np.allclose(J1 @ ARO_LAB, expected, rtol=0, atol=1e-6 * UG)
    assert np.allclose(J1 @ ARO_LAB, nl, rtol=0, atol=0.002 * UG)  # second-order residue


def test_lab_appendix_c_loop_matches_closed_form():
    a = sim.projection_error(C_LAB, G1_LAB, G2_LAB, F_LAB, ARO_LAB, ZERO)
    b = sim.projection_error(C_LAB, G1_LAB, G2_LAB, F_LAB, ARO_LAB, ZERO, loop_gain=1.0)
    assert np.allclose(a, b, rtol=0, atol=1e-6 * UG)
    rng = np.random.default_rng(3)
    g1L, g2L = _rsa_pair(rng, 110.0)
    C = _attitude(rng)
    f_L, a1, a2 = rng.normal(size=3) * G, rng.normal(size=3) * 1e-4, rng.normal(size=3) * 1e-4
    a = sim.projection_error(C, g1L, g2L, f_L, a1, a2)
    b = sim.projection_error(C, g1L, g2L, f_L, a1, a2, loop_gain=0.5)
    assert np.allclose(a, b, rtol=0, atol=1e-6 * UG)


def test_lab_first_order_error_is_second_order():
    g1, g2, f = _lab_m()
    J1, _ = S.aro_jacobians(C_LAB, g1, g2, f)
    err = []
    for scale in (1e-4, 5e-5):
        aro = np.array([scale, 0.0, 0.0])
        err.append(np.linalg.norm(sim.projection_error(C_LAB, G1_LAB, G2_LAB, F_LAB, aro, ZERO) - J1 @ aro))
    assert err[0] < 0.002 * UG  # ≈ 1.6e-3 µg at 0.1 mrad
    assert err[0] / err[1] == pytest.approx(4.0, rel=0.02)


# --- random geometries -----------------------------------------------------------------


@pytest.mark.parametrize("orthogonal", [True, False])
def test_aro_first_order_matches_nonlinear(orthogonal):
    rng = np.random.default_rng(11 if orthogonal else 12)
    for _ in range(40):
        g1L, g2L = _rsa_pair(rng, 90.0 if orthogonal else rng.uniform(60.0, 120.0))
        C = _attitude(rng)
        g1, g2 = C.T @ g1L, C.T @ g2L
        f_L = rng.normal(size=3) * G
        a1, a2 = rng.normal(size=3) * 1e-5, rng.normal(size=3) * 1e-5
        J1, J2 = S.aro_jacobians(C, g1, g2, C.T @ f_L)
        first = J1 @ a1 + J2 @ a2
        nl = sim.projection_error(C, g1L, g2L, f_L, a1, a2)
        assert np.linalg.norm(first - nl) <= 1e-4 * np.linalg.norm(nl)
        # the projection term alone misses the RA response by a first-order amount
        P1, P2 = S.aro_projection_jacobians(C, g1, g2, C.T @ f_L)
        nl0 = sim.projection_error(C, g1L, g2L, f_L, a1, a2, redundant_axis=False)
        assert np.linalg.norm(P1 @ a1 + P2 @ a2 - nl0) <= 1e-4 * np.linalg.norm(nl0)


def test_aro_redundant_axis_nonorthogonal_is_not_orthogonal_formula():
    """For c ≠ 0 the S_N2 motion (Δ/s²)(γ1 − cγ2) and the tilted third axis matter."""
    rng = np.random.default_rng(5)
    g1L, g2L = _rsa_pair(rng, 65.0)
    C = _attitude(rng)
    g1, g2 = C.T @ g1L, C.T @ g2L
    f_L = rng.normal(size=3) * G
    a1 = rng.normal(size=3) * 1e-5
    CSL = S.spin_to_level(C, g1, g2)
    naive = -((a1 * g1) @ g2) * (g1 @ (C.T @ f_L)) * CSL[:, 1]
    ra_nl = sim.projection_error(C, g1L, g2L, f_L, a1, ZERO) - sim.projection_error(
        C, g1L, g2L, f_L, a1, ZERO, redundant_axis=False
    )
    R1, _ = S.aro_redundant_axis_jacobians(C, g1, g2, C.T @ f_L)
    assert np.linalg.norm(R1 @ a1 - ra_nl) <= 1e-4 * np.linalg.norm(ra_nl)
    assert np.linalg.norm(naive - ra_nl) > 0.1 * np.linalg.norm(ra_nl)


# --- drift under redundant-axis control ------------------------------------------------

RATE = 0.2 * DEG_PER_HR  # ψ ≈ 1e-4 rad after 100 s: linear to ~1e-4
T, DT, KC = 100.0, 0.1, 1e3


def _psi_rate(C, g1L, g2L, dP1, dP2):
    return sim.redundant_axis_drift(C, g1L, g2L, dP1, dP2, T, DT, KC) / T


def _check_rate(C, g1L, g2L, dP1, dP2, scale):
    g1, g2 = C.T @ g1L, C.T @ g2L
    D1, D2 = S.drift_maps(g1, g2)
    eps = C @ (D1 @ dP1 + D2 @ dP2)
    psi = _psi_rate(C, g1L, g2L, dP1, dP2)
    assert np.linalg.norm(psi - eps) <= 1e-3 * scale
    return eps


def test_drift_orthogonal_only_two_components_matter():
    g1, g2, _ = _lab_m()
    u = np.cross(g1, g2)
    # MESG 1 about its own axis, MESG 2 off MESG 1's axis: no rotation of the computed frame
    for dP1, dP2 in ((RATE * g1, ZERO), (ZERO, RATE * g2), (ZERO, RATE * u)):
        assert np.linalg.norm(_psi_rate(C_LAB, G1_LAB, G2_LAB, dP1, dP2)) <= 1e-3 * RATE
    # MESG 1 off its axis: full; MESG 2 about MESG 1's axis: full
    for dP1, dP2 in ((RATE * g2, ZERO), (RATE * u, ZERO), (ZERO, RATE * g1)):
        eps = _check_rate(C_LAB, G1_LAB, G2_LAB, dP1, dP2, RATE)
        assert np.linalg.norm(eps) == pytest.approx(RATE, rel=1e-12)
    # Eq. 3.2-14 itself: the case-x drift of Fig. 3.3-2
    D1, D2 = S.drift_maps(g1, g2)
    assert np.allclose(D1, np.eye(3) - np.outer(g1, g1), atol=1e-12)
    assert np.allclose(D2, np.outer(g1, g1), atol=1e-12)
    _check_rate(C_LAB, G1_LAB, G2_LAB, np.array([RATE, 0, 0]), ZERO, RATE)


@pytest.mark.parametrize("angle", [60.0, 75.0, 105.0, 120.0])
def test_drift_nonorthogonal_general_form(angle):
    rng = np.random.default_rng(int(angle))
    g1L, g2L = _rsa_pair(rng, angle)
    C = _attitude(rng)
    dP1, dP2 = rng.normal(size=3) * RATE, rng.normal(size=3) * RATE
    _check_rate(C, g1L, g2L, dP1, dP2, RATE)
    # a drift of MESG 2 about its own axis does nothing, but Eq. 3.2-14 as printed
    # gives it c·RATE along γ1
    g1, g2 = C.T @ g1L, C.T @ g2L
    assert np.linalg.norm(_psi_rate(C, g1L, g2L, ZERO, RATE * g2)) <= 1e-3 * RATE
    eps_314 = C @ (np.outer(g1, g1) @ (RATE * g2))
    assert np.linalg.norm(eps_314) == pytest.approx(abs(g1 @ g2) * RATE, rel=1e-9)
    assert np.linalg.norm(eps_314) > 0.25 * RATE
    # MESG 1 drifting toward MESG 2 (about γ1×γ2): the general form adds c/s² along γ1
    u = np.cross(g1, g2) / np.linalg.norm(np.cross(g1, g2))
    eps_u = _check_rate(C, g1L, g2L, RATE * u, ZERO, RATE)
    assert np.allclose(eps_u, RATE * C @ u, rtol=0, atol=1e-3 * RATE)  # u·γ2 = 0: no c-term
    v = g2 - (g1 @ g2) * g1
    v /= np.linalg.norm(v)
    c, s2 = g1 @ g2, 1.0 - (g1 @ g2) ** 2
    eps_v = _check_rate(C, g1L, g2L, RATE * v, ZERO, RATE)
    assert np.allclose(eps_v, RATE * C @ (v + (c * np.sqrt(s2) / s2) * g1), rtol=0, atol=1e-3 * RATE)
