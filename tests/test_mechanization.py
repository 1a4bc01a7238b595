"""The linear navigation-error model against a nonlinear navigator at rest (micron_cov.validation.mechanization).

The nonlinear navigator integrates position and velocity in ECEF with exact gravity,
Coriolis and centrifugal terms, a finite attitude error and the nonlinear altimeter
loop; its errors must match the linear model's deterministic response Φ(t) x0 to
second order in the error size (halving the errors divides the residual by 4).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import LAB_C_ML, LAB_LATITUDE, make_scenario
from scipy.optimize import brentq

from micron_cov.frames import transport_matrix
from micron_cov.models.micron45 import Micron45, vertical_gains
from micron_cov.rotations import skew
from micron_cov.scenario.spec import Constants
from micron_cov.states import POS, PSI, VEL
from micron_cov.validation.mechanization import (
    DRIFT_CORRELATION_TIME,
    ErrorCase,
    agreement,
    linear_errors,
    navigate,
    reference_cases,
)

TIMES = np.arange(0.0, 12 * 3600.0 + 1.0, 60.0)  # 12 h, the laboratory run
#: Relative residual below which the halving ratio is not measured: the RK4 floor at a
#: 2-s step is a few 1e-9 of the peak (test_step_floor), so a residual of 1e-7 is ≤ 6 % floor.
FLOOR = 1e-7
#: Absolute residual allowed where the linear response is exactly zero [rad, m/s, m].
ZERO_PEAK = np.array([1e-12, 1e-9, 1e-6])
CONST = Constants()
WS = CONST.schuler_frequency


@pytest.fixture(scope="module")
def no_earth_rate():
    sc = make_scenario(constants=Constants(earth_rate=0.0))
    return sc, agreement(sc, reference_cases(sc.C_ML), TIMES)


@pytest.fixture(scope="module")
def earth_rate():
    sc = make_scenario()  # lab latitude 33.835°, Ω on, plumb-line earth
    return sc, agreement(sc, reference_cases(sc.C_ML), TIMES)


def size(sc, a):
    """Dimensionless size of each case's errors: max(ψ peak [rad], δr peak / R)."""
    return np.maximum(a.peak[:, 0], a.peak[:, 2] / sc.constants.earth_radius)


def trajectory(a, name):
    return a.nonlinear[a.names.index(name)], a.linear[a.names.index(name)]


@pytest.mark.slow
@pytest.mark.parametrize("run", ["no_earth_rate", "earth_rate"])
def test_residual_is_second_order(request, run):
    """Halving every error divides the residual by 4 (measured 3.94–4.05) wherever it stands above the floor."""
    _, a = request.getfixturevalue(run)
    significant = a.relative > FLOOR
    assert significant.sum() >= 22  # 23 of the 42 case-blocks at Ω = 0, 31 with Ω on
    assert np.all(np.abs(a.ratio[significant] - 4.0) < 0.1), a.ratio[significant]
    if run == "earth_rate":  # at Ω = 0 the drift_D, azimuth and vel_D errors are linear to round-off
        assert np.all(significant.any(axis=1))


@pytest.mark.parametrize("run", ["no_earth_rate", "earth_rate"])
@pytest.mark.slow
def test_absolute_agreement(request, run):
    """Each block within 3 s of its peak, s = max(ψ, δr/R) the errors' dimensionless size (measured ≤ 2.5 s)."""
    sc, a = request.getfixturevalue(run)
    bound = 3.0 * size(sc, a)[:, None] * a.peak
    zero = a.peak == 0.0
    assert np.all(a.residual[~zero] <= bound[~zero])
    assert np.all(a.residual <= np.where(zero, ZERO_PEAK[None, :], np.inf))
    # in physical units: the mixed case's position within 0.25 % of its 12-16 km peak
    i = a.names.index("mixed")
    assert a.residual[i, 2] < 2.5e-3 * a.peak[i, 2]


@pytest.mark.slow
def test_closed_forms_without_earth_rate(no_earth_rate):
    """docs/model.md §6 at Ω = 0 from the nonlinear navigator alone: the signs of −ψ×f and δg."""
    sc, a = no_earth_rate
    t, R, g = a.times, CONST.earth_radius, CONST.gravity
    cases = reference_cases(sc.C_ML)
    s = size(sc, a)
    checks = {  # case: (state index, closed form)
        "acc_N": (6, (LAB_C_ML @ cases["acc_N"].acc_bias)[0] / WS**2 * (1 - np.cos(WS * t))),
        "tilt_E": (6, R * cases["tilt_E"].psi0[1] * (1 - np.cos(WS * t))),
        "tilt_N": (7, -R * cases["tilt_N"].psi0[0] * (1 - np.cos(WS * t))),
        "drift_E": (6, R * cases["drift_E"].drift[1] * (t - np.sin(WS * t) / WS)),
        "drift_N": (7, -R * cases["drift_N"].drift[0] * (t - np.sin(WS * t) / WS)),
    }
    for name, (j, closed) in checks.items():
        nl, _ = trajectory(a, name)
        i = a.names.index(name)
        assert np.max(np.abs(nl[:, j] - closed)) < 3.0 * s[i] * np.max(np.abs(closed)), name
    nl, _ = trajectory(a, "drift_E")
    assert np.allclose(nl[:, 1], cases["drift_E"].drift[1] * t, rtol=1e-12, atol=0.0)  # ψ_E = ε t exactly
    nl, _ = trajectory(a, "azimuth")
    assert np.max(np.abs(nl[:, 3:9])) < 1e-6  # f vertical: an azimuth error moves nothing at Ω = 0
    # altimeter: the computed altitude h settles where g − gR²/(R+h)² = k2 (h − δh_R), with the
    # vertical velocity error k1 (h − δh_R) up; linearised: δr_D → −k2 δh_R / (k2 − 2ω_s²),
    # 1.5 % beyond −δh_R (Appendix A's loop)
    k1, k2 = vertical_gains(sc.tau_vertical, sc.zeta, WS)
    nl, _ = trajectory(a, "alt")
    dh = cases["alt"].alt_bias
    h = brentq(lambda h: g - g * R**2 / (R + h) ** 2 - k2 * (h - dh), 0.0, 2 * dh, xtol=1e-12)
    assert nl[-1, 8] == pytest.approx(-h, rel=1e-9)
    assert nl[-1, 5] == pytest.approx(-k1 * (h - dh), rel=1e-9)
    i = a.names.index("alt")
    assert nl[-1, 8] == pytest.approx(-k2 * dh / (k2 - 2 * WS**2), rel=3.0 * s[i])


@pytest.mark.slow
def test_foucault_turn_is_clockwise(earth_rate):
    """An initial north position error swings in a plane that turns north→east at Ω sin φ."""
    _, a = earth_rate
    t = a.times
    nl, _ = trajectory(a, "pos_N")
    d = reference_cases(LAB_C_ML)["pos_N"].dr0[0]
    wd = CONST.earth_rate * np.sin(LAB_LATITUDE)
    w1 = np.hypot(WS, wd)
    z = d * np.exp(1j * wd * t) * (np.cos(w1 * t) - 1j * wd / w1 * np.sin(w1 * t))
    # the closed form leaves out the vertical loop, which the east swing reaches through
    # 2Ω_N δv_E and which damps it by ~3 % in 12 h: measured 1.1e-2 d
    assert np.max(np.abs(nl[:, 6] - z.real)) < 2e-2 * d
    assert np.max(np.abs(nl[:, 7] - z.imag)) < 2e-2 * d
    k = np.rint(np.arange(1, 9) * 2 * np.pi / w1 / 60.0).astype(int)  # whole Schuler swings
    assert np.all(nl[k, 7] > 0.9 * d * np.sin(wd * t[k]))  # east, i.e. clockwise seen from above


class _Altered:
    """Micron45 with F edited: a deliberately wrong linear model."""

    time_invariant = True

    def __init__(self, scenario, edit):
        sc = dataclasses.replace(
            scenario,
            correlation_times={**scenario.correlation_times, "random_drift": np.full(3, DRIFT_CORRELATION_TIME)},
        )
        self.base, self.edit, self.lat = Micron45(sc), edit, scenario.latitude

    def dynamics(self, C_ML, t=0.0):
        f = self.base.dynamics(C_ML, t)
        self.edit(f, self.lat)
        return f

    def initial_map(self, C_ML, t):
        return self.base.initial_map(C_ML, t)

    def markov_map(self, C_ML):
        return self.base.markov_map(C_ML)


def _flip_omega_d(f, lat):
    a = transport_matrix(-lat, CONST.earth_rate)  # Ω_D → −Ω_D, Ω_N kept
    f[PSI, PSI], f[VEL, VEL] = a, 2 * a


def _flip_psi_cross_f(f, lat):
    f[VEL, PSI] = -skew([0.0, 0.0, -CONST.gravity])  # +ψ×f


def _drop_vertical_gradient(f, lat):
    f[5, 8] -= 2 * WS**2  # δg_D = 0 instead of 2ω_s² δr_D


@pytest.mark.parametrize(
    "edit, case, block",
    [(_flip_omega_d, "pos_N", POS), (_flip_psi_cross_f, "tilt_E", POS), (_drop_vertical_gradient, "alt", POS)],
)
def test_wrong_signs_are_caught(earth_rate, edit, case, block):
    """The comparison can fail: a linear model with a wrong sign misses by far more than the bound."""
    sc, a = earth_rate
    i = a.names.index(case)
    wrong = linear_errors(sc, [reference_cases(sc.C_ML)[case]], TIMES, model=_Altered(sc, edit))[0]
    miss = np.max(np.abs(a.nonlinear[i][:, block] - wrong[:, block]))
    assert miss > 100 * a.residual[i, 2]
    assert miss > 0.01 * a.peak[i, 2]


def test_exact_model_gives_the_same_response(earth_rate):
    """The exact model's Φ (harmonic, time-varying) gives micron45's response for these sources."""
    sc, a = earth_rate
    i = a.names.index("mixed")
    ex = linear_errors(sc, [reference_cases(sc.C_ML)["mixed"]], TIMES[::30], model="exact")[0]
    scale = np.repeat(a.peak[i], 3)
    assert np.all(np.abs(ex - a.linear[i][::30]) <= 1e-9 * scale)


@pytest.mark.slow
def test_point_mass_earth_shows_the_neglected_centripetal_terms():
    """A true point mass with Ω on: the linear model's f = [0,0,−g], δg = (g/R)diag(−1,−1,2) miss Ω²R/g terms.

    The residual is first order in the errors (ratio 2: a model difference, not
    linearisation). It is the Schuler phase slip of the neglected centrifugal gradient
    Ω² diag(sin²φ, 1, ·) in L: Δω/ω_s = −(1 + sin²φ) ε/4 averaged over the Foucault-coupled
    north and east swings, ε = Ω²R/g ≈ 3.4e-3, so δv misses by (1 + sin²φ) ε ω_s t / 4 of its
    amplitude (0.061 at 12 h; measured 0.057–0.059).
    """
    sc = make_scenario()
    names = ("acc_N", "tilt_E", "pos_N", "drift_E")
    cases = {k: v for k, v in reference_cases(sc.C_ML).items() if k in names}
    a = agreement(sc, cases, TIMES, step=10.0, gravity="point_mass")
    eps = CONST.earth_rate**2 * CONST.earth_radius / CONST.gravity
    rel = a.relative[:, 1:]  # δv, δr
    assert np.all(rel > 0.1 * eps) and np.all(rel < eps * (1 + WS * TIMES[-1]))
    assert np.all(np.abs(a.ratio[:, 1:] - 2.0) < 0.15)  # measured 2.00–2.12
    slip = (1 + np.sin(LAB_LATITUDE) ** 2) * eps * WS * TIMES[-1] / 4
    schuler = [a.names.index(k) for k in ("acc_N", "tilt_E", "pos_N")]  # δv peak = swing amplitude
    assert np.all(np.abs(a.relative[schuler, 1] / slip - 1.0) < 0.15)


@pytest.mark.slow
def test_step_floor():
    """The RK4 floor at a 2-s step: a 1-s step changes the vertical cases by < 1e-8 of their peak."""
    sc = make_scenario(constants=Constants(earth_rate=0.0))
    cases = [reference_cases(sc.C_ML)[k] for k in ("alt", "pos_D", "vel_D")]
    times = np.arange(0.0, 2 * 3600.0 + 1.0, 60.0)
    coarse, fine = navigate(sc, cases, times, step=2.0), navigate(sc, cases, times, step=1.0)
    peak = np.max(np.abs(fine[:, :, 3:9]), axis=(1, 2))
    assert np.all(np.max(np.abs(coarse - fine)[:, :, 3:9], axis=(1, 2)) < 1e-8 * peak)


def test_errors_round_trip_and_bad_input():
    """Zero errors stay zero; bad options raise ValueError naming them."""
    sc = make_scenario()
    out = navigate(sc, [ErrorCase()], TIMES[:61], step=2.0)
    assert np.max(np.abs(out[..., 0:3])) < 1e-15 and np.max(np.abs(out[..., 6:9])) < 1e-7  # round-off
    with pytest.raises(ValueError, match="gravity"):
        navigate(sc, [ErrorCase()], TIMES[:3], gravity="oblate")
    with pytest.raises(ValueError, match="multiples of the step"):
        navigate(sc, [ErrorCase()], [0.0, 61.0], step=2.0)
