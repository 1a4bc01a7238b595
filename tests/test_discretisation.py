"""Van Loan's discrete noise against closed forms, the Lyapunov identity and filterpy."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.common import van_loan_discretization
from scipy.linalg import expm, matrix_balance

from conftest import make_scenario
from micron_cov.discretisation import (
    PHI1_NORM, discrete_noise, lyapunov_residual, reachability, sliced_expm, stacked_phi1, transition_matrix,
)
from micron_cov.models.micron45 import Micron45
from micron_cov.engine.factored import markov_noise, markov_variances
from micron_cov.io.scenario import Constants
from micron_cov.units import DEG_PER_HR, UG

R = Constants().earth_radius
G = Constants().gravity
WS = np.sqrt(G / R)


def schuler_channel():
    """[δv, δr] of one level axis, Ω = 0."""
    return np.array([[0.0, -WS**2], [1.0, 0.0]])


@pytest.mark.parametrize("t", [60.0, 600.0, 2532.0, 5067.0, 3 * 3600.0])
def test_white_accelerometer_noise_on_a_schuler_channel(t):
    q = (10 * UG) ** 2 * 1.0  # PSD [m²/s³]
    _, qk = discrete_noise(schuler_channel(), np.diag([q, 0.0]), t)
    var_v = q * (t / 2 + np.sin(2 * WS * t) / (4 * WS))
    var_r = q / WS**2 * (t / 2 - np.sin(2 * WS * t) / (4 * WS))
    assert qk[0, 0] == pytest.approx(var_v, rel=1e-12)
    assert qk[1, 1] == pytest.approx(var_r, rel=1e-11)


@pytest.mark.parametrize("t", [600.0, 5067.0, 4 * 3600.0])
def test_white_gyro_noise_on_a_schuler_channel(t):
    n = (0.001 * DEG_PER_HR) ** 2 * 3600.0  # PSD [rad²/s]
    f = np.array([[0.0, 0.0, 0.0], [G, 0.0, -WS**2], [0.0, 1.0, 0.0]])  # [ψ, δv, δr]
    _, qk = discrete_noise(f, np.diag([n, 0.0, 0.0]), t)
    var_r = R**2 * n * (3 * t / 2 - 2 * np.sin(WS * t) / WS + np.sin(2 * WS * t) / (4 * WS))
    assert qk[2, 2] == pytest.approx(var_r, rel=1e-10)


def state_scale(f):
    """Diagonal similarity that balances F: compare matrices in these scaled states."""
    return matrix_balance(f, permute=False, separate=True)[1][0]


def scaled_transition(phi, d):
    return phi * (1 / d)[:, None] * d[None, :]


def scaled_covariance(p, d):
    return p / np.outer(d, d)


def extended_precision_expm(m, d):
    """expm by scaling, Taylor series and squaring in long double, in balanced states."""
    b = (m * (1 / d)[:, None] * d[None, :]).astype(np.longdouble)
    s = max(0, int(np.ceil(np.log2(max(float(np.max(np.sum(np.abs(b), axis=1))), 1e-300) / 0.05))))
    b = b / (2**s)
    term = np.eye(len(d), dtype=np.longdouble)
    total = term.copy()
    for k in range(1, 25):
        term = term @ b / k
        total = total + term
    for _ in range(s):
        total = total @ total
    return np.asarray(total, float) * d[:, None] / d[None, :]


def lab_matrices():
    s = make_scenario({"random_drift": 0.002 * DEG_PER_HR, "accelerometer.random": [10 * UG, 7 * UG, 3 * UG]})
    model = Micron45(s)
    var, beta = markov_variances(s)
    return model.dynamics(s.C_ML), markov_noise(model.markov_map(s.C_ML), var, beta)


@pytest.mark.parametrize("dt", [1.0, 60.0, 600.0])
def test_van_loan_satisfies_the_lyapunov_identity(dt):
    f, qc = lab_matrices()
    phi, qk = discrete_noise(f, qc, dt)
    d = state_scale(f)
    res = scaled_covariance(lyapunov_residual(f, qc, phi, qk), d)
    size = np.max(np.abs(scaled_covariance(qc, d)))
    assert np.max(np.abs(res)) < 1e-12 * size


def test_van_loan_agrees_with_filterpy():
    f, qc = lab_matrices()
    w, v = np.linalg.eigh(qc)
    gmat = v * np.sqrt(np.clip(w, 0, None))  # G Gᵀ = Q_c
    phi, qk = discrete_noise(f, qc, 60.0)
    phi_fp, qk_fp = van_loan_discretization(f, gmat, 60.0)
    d = state_scale(f)
    assert np.max(np.abs(scaled_transition(phi - phi_fp, d))) < 1e-13
    size = np.max(np.abs(scaled_covariance(qk, d)))
    assert np.max(np.abs(scaled_covariance(qk - qk_fp, d))) < 1e-12 * size


def test_transition_matrix_is_exp_and_keeps_structural_zeros():
    f, _ = lab_matrices()
    phi = transition_matrix(f, 60.0)
    d = state_scale(f)
    reference = scaled_transition(extended_precision_expm(f * 60.0, d), d)
    assert np.max(np.abs(scaled_transition(phi, d) - reference)) < 1e-14
    # scipy's expm of the unbalanced matrix is the less accurate one
    assert np.max(np.abs(scaled_transition(expm(f * 60.0), d) - reference)) < 1e-7
    reach = reachability(f)
    assert np.all(phi[~reach] == 0.0)
    constant = np.flatnonzero(~np.any(f != 0, axis=1))
    assert list(constant) == list(range(36, 45))  # δh_R, ε_B1, δP_g, ∇_b, δC_v: undriven constants
    assert np.array_equal(phi[constant], np.eye(45)[constant])


def test_zero_noise_gives_zero_qk_and_exact_phi():
    f = schuler_channel()
    phi, qk = discrete_noise(f, np.zeros((2, 2)), 100.0)
    assert not np.any(qk)
    np.testing.assert_allclose(phi, [[np.cos(WS * 100), -WS * np.sin(WS * 100)],
                                     [np.sin(WS * 100) / WS, np.cos(WS * 100)]], rtol=1e-13, atol=1e-16)


@pytest.mark.parametrize("size", [1e-3, 0.4, 3.0, 40.0])
def test_stacked_phi1_is_the_block_of_the_augmented_exponential(size):
    """e^A and φ₁(A) of a stack, unscaled and with doublings, against expm([[A, I], [0, 0]]) (badly scaled A)."""
    rng = np.random.default_rng(3)
    n = 9
    d = 2.0 ** rng.integers(-20, 20, n)  # states whose units differ by 12 decades
    a = rng.standard_normal((6, n, n)) * size / n
    a = a * d[:, None] / d[None, :]
    e, phi = stacked_phi1(a)
    for k in range(a.shape[0]):
        z = np.zeros((2 * n, 2 * n))
        z[:n, :n], z[:n, n:] = a[k] / (d[:, None] / d[None, :]), np.eye(n)  # balanced by hand
        ref = expm(z)
        back = d[:, None] / d[None, :]
        assert np.max(np.abs(e[k] / back - ref[:n, :n])) < 1e-13 * max(1.0, np.max(np.abs(ref)))
        assert np.max(np.abs(phi[k] / back - ref[:n, n:])) < 1e-13 * max(1.0, np.max(np.abs(ref)))
    norm = np.max(np.sum(np.abs(a / (d[:, None] / d[None, :])), axis=-2))
    assert norm < PHI1_NORM if size < 0.01 else True  # the smallest stack is taken unscaled, the two largest
    assert norm > 4 * PHI1_NORM if size > 1.0 else True  # by two or more doublings


def test_stacked_phi1_of_zero_is_the_identity():
    e, phi = stacked_phi1(np.zeros((2, 4, 4)))
    assert np.array_equal(e, np.broadcast_to(np.eye(4), (2, 4, 4)))
    assert np.array_equal(phi, e)


@pytest.mark.parametrize("size", [1e-3, 0.5, 30.0])
def test_sliced_expm_is_scipy_expm_to_the_bit(size):
    """Full slices (every Padé degree, with and without squaring) and a stack with a triangular slice."""
    rng = np.random.default_rng(5)
    a = rng.standard_normal((7, 30, 30)) * size / 30
    assert np.array_equal(sliced_expm(a), expm(a))
    a[3] = np.triu(a[3])
    assert np.array_equal(sliced_expm(a), expm(a))
