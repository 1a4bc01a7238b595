"""The nonlinear strapdown navigator along a trajectory (micron_cov.validation.strapdown).

Checked against what it was not written from: its own convergence order against the true
motion, the at-rest ECEF navigator of micron_cov.validation.mechanization, a linear ψ-angle
error model written here straight from docs/model.md §7 (second order: halving every error
divides the residual by 4), and closed forms a reviewer can check by hand.

``python tests/test_strapdown.py`` prints the measured numbers quoted in docs/trajectories.md.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from conftest import make_scenario

from micron_cov.earth import sphere, wgs84
from micron_cov.models.micron45 import vertical_gains
from micron_cov.trajectory import Scorsby, ScorsbyAxis, Segment, StartState, Trajectory, Turntable
from micron_cov.validation import mechanization as mech
from micron_cov.validation.strapdown import (
    StrapdownErrors,
    ecef_position,
    ecef_to_geodetic,
    navigate,
)

D = math.radians
G0 = 9.80665
DEG_PER_HR = D(1.0) / 3600.0
BLOCKS = (slice(0, 3), slice(3, 6), slice(6, 9))
EARTH = sphere()
#: The earth models the checks run on, by name (the key of the shared runs below).
EARTHS = {"sphere": EARTH, "wgs84": wgs84()}


# --------------------------------------------------------------------------------------------
# The motions
# --------------------------------------------------------------------------------------------


def turn(earth=EARTH):
    """Level flight at 200 m/s, 45° N: straight, a 180° turn right, straight, a 90° turn left, straight."""
    return Trajectory(
        StartState(latitude=D(45), altitude=3000.0, speed=200.0, heading=D(20)),
        [
            Segment(60.0),
            Segment(60.0, heading_rate=D(3)),
            Segment(90.0),
            Segment(30.0, heading_rate=D(-3)),
            Segment(60.0),
        ],
        earth,
    )


def climb(earth=EARTH):
    """Pull up to 10°, climb while accelerating at 2 m/s², level off, fly on."""
    return Trajectory(
        StartState(latitude=D(30), altitude=500.0, speed=120.0, heading=D(60)),
        [
            Segment(30.0),
            Segment(20.0, pitch_rate=D(0.5)),
            Segment(120.0, acceleration=2.0),
            Segment(20.0, pitch_rate=D(-0.5)),
            Segment(110.0),
        ],
        earth,
    )


def scorsby(duration=300.0, earth=EARTH):
    """Scorsby table at 45° N: roll ±20°/8 s, pitch ±15°/12 s, heading ±25°/10 s."""
    return Scorsby(
        D(45),
        0.0,
        ScorsbyAxis(D(20), 8.0),
        ScorsbyAxis(D(15), 12.0, 0.5),
        ScorsbyAxis(D(25), 10.0, 1.0, D(30)),
        duration,
        earth=earth,
    )


MOTIONS = {"turn": (turn, 0.2), "climb": (climb, 0.2), "scorsby": (scorsby, 0.1)}  # motion, RK4 step [s]
#: Case frame in the body: a general rotation, so that M-frame errors reach every axis.
C_MB = mech.site_frame(0.3, 1.0)[1] @ np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])

#: One error class at a time, at sizes well above the navigator's floor.
CLASSES = {
    "psi": StrapdownErrors(psi0=[1e-3, -1e-3, 3e-3]),
    "dv": StrapdownErrors(dv0=[1.0, -1.0, 0.5]),
    "dr": StrapdownErrors(dr0=[500.0, -500.0, 200.0]),
    "acc_bias": StrapdownErrors(acc_bias=[1e-2, -1e-2, 5e-3]),
    "scale": StrapdownErrors(acc_scale=[1e-3, -1e-3, 5e-4]),
    "drift": StrapdownErrors(drift=[5 * DEG_PER_HR, -5 * DEG_PER_HR, 10 * DEG_PER_HR]),
    "alt_gravity": StrapdownErrors(alt_bias=300.0, gravity_bias=[1e-3, -1e-3, 2e-3]),
}


# --------------------------------------------------------------------------------------------
# The linear ψ-angle model of docs/model.md §7, written independently of the package
# --------------------------------------------------------------------------------------------


def _cross(a, b):
    """a × b along axis 0 (3, ...), written out: numpy.cross's axis handling costs more than the products."""
    a, b = np.broadcast_arrays(a, b)
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def linear_errors(motion, errors, times, C_MB=np.eye(3), tau=100.0, zeta=0.7, gradient="section7", omit=()):
    """§7 integrated with DOP853 along the motion, segment by segment; returns (n, nt, 9).

        ψ̇  = −ω_IL × ψ + ε^L                        ε^L = C_B^L C_M^B ε^M
        δv̇ = −(2ω + ρ) × δv − ψ × f^L + δg^L + δf^L   δf^L = C_B^L C_M^B (∇ + K f^M)
        δṙ = −ρ × δr + δv                            δg^L = (g/r) diag(−1, −1, 2) δr + δg_b
                                                     (wgs84: g diag(−1/(R_N+h), −1/(R_E+h), 2/r), r = √(R_N R_E) + h)
        δṙ_D −= k1 (δr_D + δh_R),  δv̇_D −= k2 (δr_D + δh_R)

    ``gradient="normal"`` replaces the down row of δg by the gradient of the earth model's
    own gravity: δg_D = (∂g/∂φ)/(R_N+h) δr_N − (∂g/∂h) δr_D (central differences).
    ``omit`` drops §7 terms, to show the comparison sees them: ``"rho_position"`` (−ρ × δr),
    ``"rho_coriolis"`` (the ρ of (2ω + ρ)).
    """
    from scipy.integrate import solve_ivp

    errors = list(errors)
    n = len(errors)
    eps_m = np.array([e.drift for e in errors]).T  # (3, n)
    bias_m = np.array([e.acc_bias for e in errors]).T
    scale_m = np.array([e.acc_scale for e in errors]).T
    alt = np.array([e.alt_bias for e in errors])
    g_bias = np.array([e.gravity_bias for e in errors]).T
    s0 = motion.state(0.0)
    r0 = np.sqrt(np.prod(motion.earth.radii(s0.latitude))) + s0.altitude
    k1, k2 = vertical_gains(tau, zeta, math.sqrt(float(s0.gravity[2]) / r0))

    last = [np.inf]  # the last float of the piece being solved: F there is its left limit, not the next segment's

    def rhs(t, y):
        s = motion.state(min(t, last[0]))
        x = y.reshape(9, n)
        psi, dv, dr = x[0:3], x[3:6], x[6:9]
        C_ML = s.C_BL @ C_MB
        f_m = C_ML.T @ s.specific_force
        r_n, r_e = motion.earth.radii(s.latitude)  # both R on the sphere
        g, h = s.gravity[2], s.altitude
        diag = g * np.array([-1.0 / (r_n + h), -1.0 / (r_e + h), 2.0 / (np.sqrt(r_n * r_e) + h)])
        dg = diag[:, None] * dr + g_bias
        if gradient == "normal":
            dg[2] = normal_gravity_gradient(motion.earth, float(s.latitude), float(h)) @ dr + g_bias[2]
        d_psi = -_cross(s.omega_il[:, None], psi) + C_ML @ eps_m
        rho_c = 0.0 if "rho_coriolis" in omit else s.transport_rate
        d_dv = (
            -_cross((2 * s.earth_rate + rho_c)[:, None], dv)
            - _cross(psi, s.specific_force[:, None])
            + dg
            + C_ML @ (bias_m + scale_m * f_m[:, None])
        )
        d_dr = dv - (0.0 if "rho_position" in omit else _cross(s.transport_rate[:, None], dr))
        loop = dr[2] + alt
        d_dr[2] -= k1 * loop
        d_dv[2] -= k2 * loop
        return np.concatenate([d_psi, d_dv, d_dr]).ravel()

    x = np.concatenate(
        [np.array([e.psi0 for e in errors]).T, np.array([e.dv0 for e in errors]).T, np.array([e.dr0 for e in errors]).T]
    ).ravel()
    times = np.asarray(times, float)
    breaks = np.unique(np.concatenate([[0.0, times[-1]], getattr(motion, "boundaries", [])]))
    breaks = breaks[breaks <= times[-1]]
    atol = np.repeat([1e-15, 1e-12, 1e-9], 3 * n)
    out = np.empty((n, len(times), 9))
    out[:, times == 0.0, :] = x.reshape(9, n).T[:, None, :]
    for a, b in zip(breaks[:-1], breaks[1:]):
        inside = (times > a) & (times <= b)
        last[0] = np.nextafter(b, -np.inf)
        sol = solve_ivp(
            rhs,
            (a, b),
            x,
            method="DOP853",
            rtol=1e-11,
            atol=atol,
            t_eval=np.unique(np.append(times[inside], b)),
            max_step=1.0,
        )
        assert sol.status == 0
        out[:, inside, :] = sol.y[:, : inside.sum()].reshape(9, n, -1).transpose(1, 2, 0)
        x = sol.y[:, -1]
    return out


def normal_gravity_gradient(earth, latitude, height):
    """Row of ∂g_D/∂δr from the earth model's gravity: [(∂g/∂φ)/(R_N+h), 0, −∂g/∂h]."""
    dl, dh = 1e-5, 1.0
    r_n, _ = earth.radii(latitude)
    by_lat = (earth.gravity(latitude + dl, height) - earth.gravity(latitude - dl, height)) / (2 * dl) / (r_n + height)
    by_h = (earth.gravity(latitude, height + dh) - earth.gravity(latitude, height - dh)) / (2 * dh)
    return np.array([float(by_lat), 0.0, -float(by_h)])


# --------------------------------------------------------------------------------------------
# Second-order agreement with §7
# --------------------------------------------------------------------------------------------


def block_max(x):
    """Largest |component| per block (ψ, δv, δr) over the run: (n, 3)."""
    return np.stack([np.max(np.abs(x[:, :, s]), axis=(1, 2)) for s in BLOCKS], axis=1)


#: Output step of the shared runs [s]; a check at a coarser step takes every k-th output.
EVERY = 10.0
#: The error-free run, every class at full size, then every class at half size: one navigator
#: run (and one solution of §7) per motion serves every check that picks classes from it.
BATCH = [StrapdownErrors()] + list(CLASSES.values()) + [c.scaled(0.5) for c in CLASSES.values()]


def _thinning(every):
    k = int(round(every / EVERY))
    assert k >= 1 and abs(k * EVERY - every) < 1e-9, every
    return k


def _rows(classes):
    """Rows of ``BATCH[1:]`` of the given classes (taken from CLASSES) at full and at half size."""
    names = list(CLASSES)
    assert all(classes[k] is CLASSES[k] for k in classes), "classes must be taken from CLASSES"
    full = [names.index(k) for k in classes]
    return full, [len(names) + i for i in full]


def _frozen(x):
    x.flags.writeable = False
    return x


@functools.cache
def _navigated(name, earth, velocity_error):
    make, step = MOTIONS[name]
    motion = make(earth=EARTHS[earth])
    times = np.arange(0.0, motion.duration + 1e-9, EVERY)
    nl = navigate(motion, BATCH, times, step, C_MB=C_MB, velocity_error=velocity_error)
    return _frozen(nl[1:] - nl[:1])


def navigated(name, classes, every=10.0, earth="sphere", velocity_error="earth"):
    """The nonlinear navigator along a motion of MOTIONS less its own error-free run, at full and half size.

    Parameters: the motion's name, the classes (from CLASSES), the output step [s] (a multiple
    of EVERY), the earth model's name in EARTHS and navigate's ``velocity_error``. Returns two
    arrays (n, nt, 9). The run is shared by every check of the same motion, earth and δv.
    """
    full, half = _rows(classes)
    nl = _navigated(name, earth, velocity_error)[:, :: _thinning(every)]
    return nl[full], nl[half]


@functools.cache
def _linear(name, earth, gradient, omit):
    make, _ = MOTIONS[name]
    motion = make(earth=EARTHS[earth])
    times = np.arange(0.0, motion.duration + 1e-9, EVERY)
    return _frozen(linear_errors(motion, BATCH[1:], times, C_MB=C_MB, gradient=gradient, omit=omit))


def halving(name, classes=CLASSES, every=10.0, earth="sphere", gradient="section7", omit=(), velocity_error="earth"):
    """Residual |nonlinear − linear| per class and block at full and half size, and the peaks.

    The navigator's own error with no injected error (its RK4 floor) is subtracted first.
    ``earth`` names the earth model (EARTHS).
    """
    nl_full, nl_half = navigated(name, classes, every, earth, velocity_error)
    full, half = _rows(classes)
    li = _linear(name, earth, gradient, tuple(omit))[:, :: _thinning(every)]
    return block_max(nl_full - li[full]), block_max(nl_half - li[half]), block_max(li[full])


@pytest.fixture(scope="module", params=list(MOTIONS))
def measured(request):
    return request.param, halving(request.param)


@pytest.mark.slow
def test_second_order_agreement_with_section_7(measured):
    """Per class alone: halving every error divides the residual by 4 (measured 4.00-4.01) in each block it reaches.

    ψ is reached only by the drift: the ψ-angle's evolution does not depend on δv or δr at
    all (the nonlinear residual is round-off there), so those blocks are not ratios.
    """
    name, (full, half, peak) = measured
    significant = (peak > 0) & (full > 1e-6 * peak)
    ratio = full / np.where(half > 0, half, np.nan)
    assert np.all(np.abs(ratio[significant] - 4.0) < 0.1), (name, ratio)
    assert np.all(significant[:, 1:]), (name, full / peak)  # every class reaches δv and δr
    assert significant[list(CLASSES).index("drift"), 0]
    # a second-order fraction of the response: below 1 % of the peak (measured ≤ 0.75 %, the drift
    # class whose ψ reaches 1e-2 rad; ≤ 0.2 % for the others)
    reached = peak > 0
    assert np.all(full[reached] < 1e-2 * peak[reached]), (name, full[reached] / peak[reached])
    assert np.all(full[peak == 0] < 1e-12)


@pytest.mark.slow
def test_section_7_gravity_gradient_on_wgs84():
    """On WGS 84 §7's δg_D = 2(g/r) δr_D leaves a first-order residual; the normal-gravity gradient removes it.

    The climb on WGS 84: with §7's δg the residual of the classes that move δr halves only
    (δv ratios 1.7-2.5, at 0.7-4e-4 of the δv peak); with δg_D = (∂g/∂φ)/(R_N+h) δr_N − (∂g/∂h) δr_D
    of the normal gravity every ratio is 4.00. At 30° N the free-air gradient −∂g/∂h is 0.34 %
    above §7's 2g/r, and the latitude term (∂g/∂φ)/(R_N+h), absent from §7, is 0.23 % of it.
    """
    classes = {k: CLASSES[k] for k in ("dv", "dr", "acc_bias")}
    full, half, peak = halving("climb", classes, earth="wgs84", gradient="normal")
    significant = (peak > 0) & (full > 1e-6 * peak)
    assert np.all(significant[:, 1:])
    assert np.all(np.abs(full[significant] / half[significant] - 4.0) < 0.1)
    full, half, peak = halving("climb", classes, earth="wgs84")
    ratio = full[:, 1] / half[:, 1]  # δv
    assert np.all(ratio < 3.0), ratio


@pytest.mark.parametrize("omit, cls", [("rho_position", "dr"), ("rho_coriolis", "dv")])
@pytest.mark.slow
def test_dropping_a_transport_term_is_caught(omit, cls):
    """Without −ρ × δr, or the ρ of the Coriolis term, the residual on the turn is first order (ratio 2.00-2.02), 37-60x larger."""
    right, _, peak = halving("turn", {cls: CLASSES[cls]}, every=30.0)
    wrong, wrong_half, _ = halving("turn", {cls: CLASSES[cls]}, every=30.0, omit=(omit,))
    assert np.max(wrong[0, 1:] / right[0, 1:]) > 10.0
    assert np.any(np.abs(wrong[0, 1:] / wrong_half[0, 1:] - 2.0) < 0.2)


@pytest.mark.slow
def test_velocity_error_is_the_earth_frame_difference():
    """§7's δv is C_E^L (v̂^E − v^E); the component difference v̂^N − v^L misses it at first order by δθ × v.

    On the turn (200 m/s), for an initial δr and an accelerometer bias: the earth-frame δv
    agrees to second order (ratio 4.00, 1.9e-4 and 1.6e-5 of the peak), the component
    difference only to first order (ratio 2.01, 1.6e-2 and 1.9e-3).
    """
    classes = {k: CLASSES[k] for k in ("dr", "acc_bias")}
    right, right_half, peak = halving("turn", classes, every=30.0)
    wrong, wrong_half, _ = halving("turn", classes, every=30.0, velocity_error="components")
    assert np.all(np.abs(right[:, 1] / right_half[:, 1] - 4.0) < 0.1)
    assert np.all(np.abs(wrong[:, 1] / wrong_half[:, 1] - 2.0) < 0.1)
    assert np.all(wrong[:, 1] > 10 * right[:, 1])


def test_fourth_order_convergence():
    """With no injected error the navigator's own error falls 16x per halved step (Scorsby and a manoeuvre)."""
    short = Trajectory(
        StartState(latitude=D(40), altitude=1000.0, speed=200.0, heading=D(10)),
        [
            Segment(5.0),
            Segment(10.0, heading_rate=D(6), roll_rate=D(3)),
            Segment(5.0, acceleration=3.0, pitch_rate=D(2)),
        ],
        EARTH,
    )
    for motion, steps in ((scorsby(20.0), (0.4, 0.2, 0.1)), (short, (1.0, 0.5, 0.25))):
        err = np.array(
            [block_max(navigate(motion, [StrapdownErrors()], [motion.duration], h, C_MB=C_MB))[0] for h in steps]
        )
        ratio = err[:-1] / err[1:]
        assert np.all(np.abs(ratio - 16.0) < 2.0), (type(motion).__name__, err, ratio)


def test_at_rest_agrees_with_the_ecef_navigator():
    """On the sphere at rest it matches mechanization.navigate for the same errors, to round-off.

    Both are exact nonlinear navigators on the same earth (plumb-line gravity exactly radial,
    centripetal terms neglected alike), so only their round-off separates them, and the floor of
    that is the ECEF position's: N = 600 steps of unit round-off u = 2⁻⁵³ of R, N u R = 4.2e-7 m,
    then ω_s N u R = 5.2e-10 m/s and N u = 6.7e-14 rad. Measured over 20 min, 14 cases, under
    OpenBLAS's Haswell and Prescott kernels: at most 1.7e-15 rad, 1.1e-11 m/s, 1.3e-8 m, a 30×
    margin or more under each floor (the smallest δr peak is 0.95 m, so relative to the peaks
    the δr round-off reaches 1.4e-8: a relative bound would say nothing of the numerics).
    """
    sc = make_scenario()
    const = sc.constants
    earth = sphere(const.earth_radius, const.gravity, const.earth_rate)
    table = Turntable(sc.latitude, 0.0, 0.0, 1200.0, earth=earth)  # body = L, M in B by C_ML
    C = np.asarray(sc.C_ML)
    cases = mech.reference_cases(C)
    times = np.arange(0.0, 1201.0, 300.0)
    ref = mech.navigate(sc, list(cases.values()), times, step=2.0)
    ours = navigate(
        table,
        [
            StrapdownErrors(
                psi0=c.psi0, dv0=c.dv0, dr0=c.dr0, acc_bias=c.acc_bias, drift=C.T @ c.drift, alt_bias=c.alt_bias
            )
            for c in cases.values()
        ],
        times,
        2.0,
        C_MB=C,
        tau_vertical=sc.tau_vertical,
        zeta=sc.zeta,
    )
    diff, peak = block_max(ours - ref), block_max(ref)
    radius, schuler = const.earth_radius, np.sqrt(const.gravity / const.earth_radius)
    floor = 600 * 2.0**-53 * np.array([1.0, schuler * radius, radius])  # ψ [rad], δv [m/s], δr [m]
    assert np.all(diff < 1e-10 * peak + floor), (diff, peak, floor)


def test_azimuth_error_under_acceleration():
    """ψ_D under a constant north acceleration a: cross-track δv_E = −ψ_D a t (measured to 3e-4).

    At the equator heading north f^L = [a, 0, −g + V²/r] exactly (no Coriolis on v), so
    δv̇_E = −(ψ × f)_E = −ψ_D a; the earth rate turns ψ_D into a tilt ψ_E = Ω ψ_D t, seen only
    north (δv_N = g Ω ψ_D t²/2).
    """
    a, psi_d = 4.0, 1e-3
    motion = Trajectory(StartState(latitude=0.0, speed=50.0), [Segment(30.0, acceleration=a)], EARTH)
    t = np.arange(5.0, 31.0, 5.0)
    out = navigate(motion, [StrapdownErrors(psi0=[0.0, 0.0, psi_d])], t, 0.1, C_MB=C_MB)[0]
    assert np.allclose(out[:, 4], -psi_d * a * t, rtol=1e-3, atol=0.0)
    assert np.all(np.abs(out[:, 3]) < 0.01 * np.abs(out[:, 4]))
    # the sign is the point: the opposite azimuth error gives the opposite drift
    flipped = navigate(motion, [StrapdownErrors(psi0=[0.0, 0.0, -psi_d])], t, 0.1, C_MB=C_MB)[0]
    assert np.allclose(flipped[:, 4], psi_d * a * t, rtol=1e-3)


def test_half_turn_reverses_a_case_fixed_bias():
    """A bias b along body x: 20 s north build δv_N = 20 b; a 180° turn in 10 s adds δv_E = 20 b/π; 20 s south undo δv_N.

    Closed form δv^L = ∫ C_B^L b^B dt at the equator (no Coriolis on δv horizontally), Schuler
    terms (ω_s t)² ≈ 4e-3 neglected: measured to 1.2e-3 of 20 b.
    """
    b = 1e-2
    motion = Trajectory(
        StartState(latitude=0.0, speed=100.0),
        [Segment(20.0), Segment(10.0, heading_rate=math.pi / 10.0), Segment(20.0)],
        EARTH,
    )
    out = navigate(motion, [StrapdownErrors(acc_bias=C_MB.T @ [b, 0.0, 0.0])], [20.0, 30.0, 50.0], 0.05, C_MB=C_MB)[0]
    built = 20.0 * b
    assert out[0, 3] == pytest.approx(built, rel=2e-3)
    assert out[1, 3] == pytest.approx(built, rel=2e-3)  # ∫cos ψ over the half turn is zero
    assert out[1, 4] == pytest.approx(built / math.pi, rel=2e-3)
    assert abs(out[2, 3]) < 2e-3 * built  # reversed: flying south takes it back out
    assert out[2, 4] == pytest.approx(built / math.pi, rel=2e-3)


@pytest.mark.slow
def test_schuler_modulated_at_the_transport_rate_flying_east():
    """Due east at V on a parallel: the Schuler swing of an initial δr_N = d turns at Ω_F = Ω sin φ + V tan φ/r.

    With ρ = [V/r, 0, −V tan φ/r], z = δr_N + i δr_E obeys (horizontal, vertical loop left
    out) z̈ + 2i ω_IL,D ż + (ω_s² − (2ω_D + ρ_D) ρ_D) z = 0, whose roots are
    i(Ω_F ± ω_1), ω_1 = sqrt(ω_s² + Ω_D²): the Schuler frequency of rest, modulated at
    Ω_F = −ω_IL,D = Ω sin φ + V tan φ/r. From z(0) = d, ż(0) = −iρ_D d:

        z(t) = d e^{iΩ_F t} (cos ω_1 t − i (Ω_D/ω_1) sin ω_1 t),   Ω_D = Ω sin φ

    Measured over 3 h at 250 m/s, 45° N: 0.8 % of d (the vertical loop, reached through
    (2ω + ρ)_N δv_E); with the rest's Ω_F = Ω sin φ instead, 29 %.
    """
    V, lat, T, d = 250.0, D(45), 3 * 3600.0, 100.0
    motion = Trajectory(StartState(latitude=lat, speed=V, heading=D(90)), [Segment(T)], EARTH)
    t = np.arange(0.0, T + 1.0, 60.0)
    out = navigate(motion, [StrapdownErrors(dr0=[d, 0.0, 0.0])], t, 3.0)[0]
    r, rate = EARTH.semi_major_axis, EARTH.rate
    omega_d = rate * math.sin(lat)
    w1 = math.hypot(math.sqrt(G0 / r), omega_d)

    def closed(omega_f):
        z = d * np.exp(1j * omega_f * t) * (np.cos(w1 * t) - 1j * omega_d / w1 * np.sin(w1 * t))
        return max(np.max(np.abs(out[:, 6] - z.real)), np.max(np.abs(out[:, 7] - z.imag))) / d

    assert closed(omega_d + V * math.tan(lat) / r) < 0.015
    assert closed(omega_d) > 0.2


def test_bad_input():
    """Output times off the step grid or beyond the motion, and unknown options, are refused."""
    motion = scorsby(10.0)
    with pytest.raises(ValueError, match="multiples of the step"):
        navigate(motion, [StrapdownErrors()], [0.0, 0.15], 0.1)
    with pytest.raises(ValueError, match="within the motion"):
        navigate(motion, [StrapdownErrors()], [0.0, 20.0], 0.1)
    with pytest.raises(ValueError, match="velocity_error"):
        navigate(motion, [StrapdownErrors()], [0.0], 0.1, velocity_error="body")


def test_initial_errors_are_carried_exactly():
    """At t = 0 the outputs are the injected ψ0, δv0, δr0 (the initialisation inverts the output definitions)."""
    e = StrapdownErrors(psi0=[1e-3, -2e-3, 3e-3], dv0=[0.5, -0.2, 0.1], dr0=[800.0, -300.0, 50.0])
    out = navigate(climb(), [e], [0.0], 0.2, C_MB=C_MB)[0, 0]
    assert np.allclose(out, np.concatenate([e.psi0, e.dv0, e.dr0]), rtol=0.0, atol=1e-9)


def test_ecef_round_trip():
    """Geodetic → ECEF → geodetic on WGS 84 and the sphere, to round-off."""
    from micron_cov.earth import wgs84

    lat, lon, h = np.array([0.0, 0.5, 1.2, -1.5]), np.array([0.1, -2.0, 3.0, 0.0]), np.array([0.0, 1e4, -100.0, 3e5])
    for earth in (wgs84(), EARTH):
        back = ecef_to_geodetic(earth, ecef_position(earth, lat, lon, h))
        assert np.allclose(back, np.stack([lat, lon, h], -1), rtol=0.0, atol=1e-9)


def _print_measurements():  # pragma: no cover - the numbers of docs/trajectories.md
    print("convergence (no injected error): max |error| per block psi [rad], dv [m/s], dr [m] at the end")
    short = Trajectory(
        StartState(latitude=D(40), altitude=1000.0, speed=200.0, heading=D(10)),
        [
            Segment(5.0),
            Segment(10.0, heading_rate=D(6), roll_rate=D(3)),
            Segment(5.0, acceleration=3.0, pitch_rate=D(2)),
        ],
        EARTH,
    )
    for motion, steps in ((scorsby(20.0), (0.4, 0.2, 0.1)), (short, (1.0, 0.5, 0.25)), (turn(), (0.4, 0.2, 0.1))):
        for h in steps:
            e = block_max(navigate(motion, [StrapdownErrors()], [motion.duration], h, C_MB=C_MB))[0]
            print(
                f"  {type(motion).__name__:10s} {motion.duration:5.0f} s  h = {h:5.2f} s  "
                + "  ".join(f"{x:9.2e}" for x in e)
            )
    print("halving: per block psi, dv, dr: linear peak, |nonlinear - linear|, ratio full/half")
    for m in MOTIONS:
        f, h, p = halving(m)
        for i, cls in enumerate(CLASSES):
            print(
                f"  {m:8s} {cls:11s} "
                + "  ".join(f"{p[i, j]:9.3e} {f[i, j]:9.2e} {f[i, j] / h[i, j]:5.2f}" for j in range(3))
            )

    print("variants on the turn / climb: residual / peak (dv, dr) and ratio full/half")
    variants = (
        ("turn", ("dr", "acc_bias"), {"velocity_error": "components"}, "dv = v^N - v^L"),
        ("turn", ("dr",), {"omit": ("rho_position",)}, "without -rho x dr"),
        ("turn", ("dv",), {"omit": ("rho_coriolis",)}, "without rho in Coriolis"),
        ("climb", ("dv", "dr", "acc_bias"), {"earth": "wgs84"}, "wgs84, section 7 dg"),
        ("climb", ("dv", "dr", "acc_bias"), {"earth": "wgs84", "gradient": "normal"}, "wgs84, normal dg"),
    )
    for m, names, kw, label in variants:
        f, h, p = halving(m, {k: CLASSES[k] for k in names}, every=30.0, **kw)
        for i, cls in enumerate(names):
            print(
                f"  {label:24s} {cls:9s} "
                + "  ".join(f"{f[i, j] / p[i, j]:9.2e} {f[i, j] / h[i, j]:5.2f}" for j in (1, 2))
            )


if __name__ == "__main__":  # pragma: no cover
    _print_measurements()
