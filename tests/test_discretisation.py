"""Van Loan's discrete noise against closed forms, the Lyapunov identity and filterpy."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_scenario
from filterpy.common import van_loan_discretization
from scipy.linalg import expm, matrix_balance

from micron_cov.discretisation import (
    PHI1_NORM,
    discrete_noise,
    lyapunov_residual,
    psd_factor,
    reachability,
    sampling_factor,
    stacked_phi1,
    transition_matrix,
)
from micron_cov.engine.factored import markov_noise, markov_variances
from micron_cov.models.micron45 import Micron45
from micron_cov.scenario.spec import Constants
from micron_cov.units import DEG_PER_HR, UG

R = Constants().earth_radius
G = Constants().gravity
WS = np.sqrt(G / R)


def schuler_channel():
    """[δv, δr] of one level axis, Ω = 0."""
    return np.array([[0.0, -(WS**2)], [1.0, 0.0]])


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
    f = np.array([[0.0, 0.0, 0.0], [G, 0.0, -(WS**2)], [0.0, 1.0, 0.0]])  # [ψ, δv, δr]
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
    np.testing.assert_allclose(
        phi,
        [[np.cos(WS * 100), -WS * np.sin(WS * 100)], [np.sin(WS * 100) / WS, np.cos(WS * 100)]],
        rtol=1e-13,
        atol=1e-16,
    )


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


# --- the sampling factor: a Cholesky-type factor, continuous in M ----------------------------------


def _three_alike_axes():
    """Drift and tilt of three alike axes: a correlation matrix with two triple eigenvalues (1 ± ρ)."""
    c = np.kron(np.array([[1.0, 0.8], [0.8, 1.0]]), np.eye(3))
    d = np.array([1e-8, 1e-8, 1e-8, 3e-5, 3e-5, 3e-5])
    return c * np.outer(d, d)


def test_sampling_factor_of_a_pair_is_the_closed_form():
    """[[σ₁², ρσ₁σ₂], [ρσ₁σ₂, σ₂²]] → L = [[σ₁, 0], [ρσ₂, σ₂√(1 − ρ²)]], whatever the scales."""
    s1, s2, rho = 3e-6, 4e3, 0.6
    m = np.array([[s1 * s1, rho * s1 * s2], [rho * s1 * s2, s2 * s2]])
    want = np.array([[s1, 0.0], [rho * s2, s2 * np.sqrt(1 - rho * rho)]])
    np.testing.assert_allclose(sampling_factor(m), want, rtol=1e-15, atol=0.0)


def test_sampling_factor_is_continuous_where_the_eigen_factor_turns():
    """Round-off changes of M (1e-14 of it) move the sampling factor by round-off, the eigen-factor by O(1).

    The reason a seed drew other samples on another BLAS kernel: the eigenvectors of a repeated
    eigenvalue are any basis of its eigenspace, and the last bit of M picks one.
    """
    m = _three_alike_axes()
    scale = np.sqrt(np.outer(np.diag(m), np.diag(m)))
    m1, m2 = (m + 0.5 * (e + e.T) * scale for e in np.random.default_rng(1).standard_normal((2, 6, 6)) * 1e-14)
    a, b = sampling_factor(m1), sampling_factor(m2)
    assert np.max(np.abs(a - b) / np.sqrt(np.diag(m))[:, None]) < 1e-12
    ea, eb = psd_factor(m1), psd_factor(m2)
    assert (
        np.max(np.abs(ea - eb) / np.sqrt(np.diag(m))[:, None]) > 1e-3
    )  # the eigen-factor's basis turned (its L Lᵀ did not)
    assert np.max(np.abs(ea @ ea.T - eb @ eb.T) / scale) < 1e-12


def test_sampling_factor_drops_a_state_fixed_by_the_states_before_it():
    """Rank 2 of 3 (x₃ = x₁ − 2 x₂): the third column goes, L Lᵀ = M to round-off, and a round-off
    change of M keeps the width (so a seed draws as many numbers)."""
    a = np.array([[1.0, 0.0], [0.5, 2.0], [0.0, -4.0]]) * np.array([[1e-6], [1e-6], [1e-6]])
    a[2] = a[0] - 2 * a[1]
    m = a @ a.T
    f = sampling_factor(m, 0.0, 1e-9)
    assert f.shape == (3, 2)
    np.testing.assert_allclose(f @ f.T, m, rtol=0.0, atol=1e-14 * np.abs(m).max())
    noise = np.random.default_rng(2).standard_normal(m.shape) * 1e-16 * np.abs(m).max()
    assert sampling_factor(m + 0.5 * (noise + noise.T), 0.0, None).shape == (3, 2)
    assert np.all(f[:2][np.triu_indices(2, 1)] == 0.0)  # lower trapezoidal: state 1 only in column 1


def test_sampling_factor_keeps_states_of_zero_variance_as_zero_rows():
    m = np.diag([4.0, 0.0, 9.0])
    f = sampling_factor(m)
    np.testing.assert_array_equal(f, [[2.0, 0.0], [0.0, 0.0], [0.0, 3.0]])


@pytest.mark.parametrize(
    "m",
    [
        np.array([[1.0, 2.0], [2.0, 1.0]]),
        np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]]),
        np.diag([1.0, -1e-3]),
    ],
)
def test_sampling_factor_refuses_what_is_not_psd(m):
    with pytest.raises(ValueError, match="negative variance|positive semidefinite"):
        sampling_factor(m)
