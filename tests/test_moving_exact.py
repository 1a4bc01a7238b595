"""The exact model along a moving vehicle's trajectory (docs/model.md §7).

Checked against what it was not written from: the laboratory model (a trajectory that never
moves), a DOP853 solution of Ṗ = FP + PFᵀ + Q along each kind of motion, the nonlinear
strapdown navigator of micron_cov.validation.strapdown (second order: halving every error
divides the residual by 4), closed forms, and Monte Carlo of the linear model.

``python tests/test_moving_exact.py`` prints the measured numbers quoted in docs/model.md §7.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from lab import lab_scenario
from test_strapdown import C_MB, CLASSES, EARTHS, MOTIONS, block_max, climb, navigated, scorsby, turn

import micron_cov
from micron_cov import sources as src
from micron_cov.earth import earth_model, sphere, wgs84
from micron_cov.engine.factored import markov_noise
from micron_cov.engine.runner import Run
from micron_cov.models.exact import (
    DRIVEN,
    TV_COLS,
    Exact,
    MovingStep,
    common_balanced_expm,
    magnus_generator,
    magnus_transitions,
)
from micron_cov.models.navigation import gravity_gradient
from micron_cov.trajectory import Segment, StartState, Trajectory, Turntable
from micron_cov.validation.reference import REFERENCE_MOTIONS, ode_covariance
from micron_cov.validation.strapdown import StrapdownErrors

D = math.radians
EARTH = sphere()
R = src.CONSTANT_INDEX
#: Output steps of the reference motions [s].
STEPS = {"turn": 10.0, "rolls": 1.0, "scorsby": 10.0, "flight": 60.0}


def moving(motion, mount=C_MB, **overrides):
    """The laboratory's instruments on a moving vehicle (no loader needed)."""
    lab = lab_scenario(model="exact", **overrides)
    step = min(lab.step, motion.duration)  # one step over a motion shorter than the lab's 60 s
    return dataclasses.replace(
        lab,
        trajectory=motion,
        earth=motion.earth,
        C_MB=np.asarray(mount, float),
        moving=True,
        duration=motion.duration,
        step=step,
    )


def raw_vector(e):
    """The 29 raw constants of one set of injected errors (both MESGs drift alike: ε^L = C_M^L ε)."""
    r = np.zeros(src.N_CONSTANTS)
    r[R["initial.psi"]], r[R["initial.velocity"]], r[R["initial.position"]] = e.psi0, e.dv0, e.dr0
    r[R["mesg1.bias_drift"]] = r[R["mesg2.bias_drift"]] = e.drift
    r[R["accelerometer.bias"]], r[R["accelerometer.scale_factor"]] = e.acc_bias, e.acc_scale
    r[R["altimeter.bias"]] = e.alt_bias
    return r


def response(model, errors, times):
    """Φ(t, 0) x0 of the model at the times for each set of errors: (n, nt, 9)."""
    x = np.stack([model.initial_map(None, 0.0) @ raw_vector(e) for e in errors], axis=1)
    out = [x[:9].T.copy()]
    for a, b in zip(times[:-1], times[1:]):
        x = model.transition(None, a, b - a) @ x
        out.append(x[:9].T.copy())
    return np.stack(out, axis=1)


# --------------------------------------------------------------------------------------------
# The laboratory is the special case
# --------------------------------------------------------------------------------------------


def test_stationary_trajectory_reproduces_the_laboratory():
    """A trajectory that never moves (B = L, the mount = the lab attitude) gives the lab's RMS to 1e-9 of each peak.

    Measured over 3 h with every source of the lab scenario: 3.6e-10 (δv_D), ≤ 1e-10 elsewhere.
    """
    lab = lab_scenario(model="exact", duration=3 * 3600.0)
    table = Turntable(lab.latitude, 0.0, 0.0, lab.duration, earth=earth_model("sphere", lab.constants))
    still = dataclasses.replace(lab, trajectory=table, C_MB=lab.C_ML, moving=True)
    a, b = micron_cov.propagate(lab), micron_cov.propagate(still)
    peak = np.max(a.rms, axis=0)
    assert np.all(np.abs(a.rms - b.rms) <= 1e-9 * peak)
    assert np.all(peak[:9] > 0)


@pytest.mark.parametrize("make, earth", [(turn, EARTH), (climb, wgs84()), (scorsby, EARTH)])
def test_vectorised_dynamics_equal_the_per_time_assembly(make, earth):
    """F(t) built for many times at once equals the lab's assembly (navigation block, source columns) per time."""
    model = Exact(moving(make(earth=earth)))
    times = np.array([3.3, 77.7, 151.2, 250.0])
    for t, fv in zip(times, model.dynamics_at(times)):
        nav = model.navigation_inputs(t)
        c = model.case_attitude(t)
        f = model.constant_dynamics(c, nav)
        f[:9, TV_COLS] = model.coupling(c, t, model.rsa(t), nav.specific_force)
        assert np.allclose(fv, f, rtol=1e-9, atol=1e-12 * np.max(np.abs(f)))


def test_spin_axes_stay_inertially_fixed_flying_east():
    """Due east at constant speed on a parallel ω_IL is constant, so γ^L(t) = expm(−[ω_IL×] t) γ^L(0)."""
    from scipy.linalg import expm

    from micron_cov.rotations import skew

    motion = Trajectory(
        StartState(latitude=D(50), altitude=1000.0, speed=250.0, heading=D(90)), [Segment(3600.0)], EARTH
    )
    model = Exact(moving(motion))
    w = motion.state(0.0).omega_il
    for t in (600.0, 3600.0):
        g1, g2 = model.rsa(t)
        rot = expm(-skew(w) * t)
        assert np.allclose(g1, rot @ model.scenario.gamma1, atol=1e-11)
        assert np.allclose(g2, rot @ model.scenario.gamma2, atol=1e-11)
    # the vertical gains the navigator holds: ω_s² = g(h0)/(R + h0) at the start
    g0 = EARTH.gravity(D(50), 1000.0)
    assert model.loop_gains[1] == pytest.approx(2 * g0 / (EARTH.semi_major_axis + 1000.0) + 1 / 70.0**2, rel=1e-12)


def test_gravity_gradient_rows():
    """Sphere: (g/r) diag(−1, −1, 2). WGS 84: the down row is the normal-gravity gradient, not 2g/r."""
    g = EARTH.gravity(0.3, 500.0)
    r = EARTH.semi_major_axis + 500.0
    assert np.allclose(gravity_gradient(EARTH, 0.3, 500.0), (g / r) * np.diag([-1.0, -1.0, 2.0]), rtol=1e-14)
    e = wgs84()
    G = gravity_gradient(e, D(30), 500.0)
    r_n, r_e = e.radii(D(30))
    gw = e.gravity(D(30), 500.0)
    assert G[0, 0] == pytest.approx(-gw / (r_n + 500.0)) and G[1, 1] == pytest.approx(-gw / (r_e + 500.0))
    free_air = -(e.gravity(D(30), 600.0) - e.gravity(D(30), 400.0)) / 200.0
    assert G[2, 2] == pytest.approx(free_air, rel=1e-9)
    assert 1.002 < G[2, 2] / (2 * gw / (np.sqrt(r_n * r_e) + 500.0)) < 1.005  # 0.34 % above §7's 2g/r at 30° N
    assert G[2, 0] != 0.0 and G[2, 1] == 0.0


# --------------------------------------------------------------------------------------------
# Propagation accuracy against DOP853 of the Riccati equation
# --------------------------------------------------------------------------------------------


def riccati_error(name, motion=None):
    """max over time of |RMS(propagate) − RMS(DOP853 of Ṗ = FP + PFᵀ + Q)| / peak, per state, every source on."""
    motion = REFERENCE_MOTIONS[name]() if motion is None else motion
    sc = moving(motion, step=STEPS[name])
    res = micron_cov.propagate(sc)
    run = Run(sc)
    p0 = run.initial().covariance()[0]
    qc = markov_noise(run.model.markov_map(None), run.mvar, run.beta)
    scale = np.sqrt(np.maximum(np.diag(p0), 1e-30)) + np.max(res.rms, axis=0)
    ref = ode_covariance(
        lambda t: run.model.dynamics(None, t),
        p0,
        qc,
        res.times,
        scale,
        rtol=1e-11,
        breaks=getattr(motion, "boundaries", ()),
        dynamics_at=run.model.dynamics_at,
    )
    rms = np.sqrt(np.maximum(np.einsum("kii->ki", ref), 0.0))
    peak = np.max(rms, axis=0)
    return np.max(np.abs(rms - res.rms), axis=0) / np.where(peak > 0, peak, 1.0), res


@pytest.mark.slow
@pytest.mark.parametrize("name", ["turn", "rolls"])
def test_covariance_matches_the_riccati_solution(name):
    """Magnus steps with Van Loan Q_k: ≤ 1e-6 of each state's peak (measured 1.1e-8 turn, 1.6e-11 rolls).

    The Scorsby table and the 4-h flight are held the same way as shipped scenarios
    (tests/test_shipped_trajectories.py: scorsby_lab, flight_4h).
    """
    err, res = riccati_error(name)
    assert np.all(err < 1e-6), (name, err.max())
    assert np.max(res.rms[:, :9]) > 0


def test_no_single_q_k_on_a_moving_vehicle():
    """With Markov noise there is no one Q_k per step size on a moving vehicle: asking for it is refused."""
    run = Run(moving(REFERENCE_MOTIONS["rolls"](), step=1.0))
    seg = run.plan[0]
    with pytest.raises(NotImplementedError, match="push_noise"):
        run.transitions(seg).step(1.0)


def test_substeps_follow_the_largest_rate():
    """200 deg/s rolls: one substep per MAGNUS_ANGLE of rotation (bounded work); straight flight: the 10-s cap."""
    from micron_cov.models import exact

    rolls = REFERENCE_MOTIONS["rolls"]()
    step = MovingStep(Exact(moving(rolls)))
    n = step.substeps(10.0, 11.0)
    rate = np.max(np.linalg.norm(rolls.state(np.linspace(10.0, 11.0, 9)).omega_ib_body, axis=-1))
    assert n == math.ceil(rate / exact.MAGNUS_ANGLE - 1e-9)
    flight = REFERENCE_MOTIONS["flight"]()
    assert MovingStep(Exact(moving(flight))).substeps(100.0, 160.0) == 6
    # a step across a segment boundary is cut there
    assert MovingStep(Exact(moving(rolls))).pieces(0.5, 1.0) == [(0.5, 1.0), (1.0, 1.5)]


def _extended_expm(m):
    """expm of a balanced matrix in long double (scaling 2^-8, Taylor to degree 30, squaring)."""
    x = np.asarray(m, np.longdouble) / 2**8
    e, term = np.eye(m.shape[0], dtype=np.longdouble), np.eye(m.shape[0], dtype=np.longdouble)
    for k in range(1, 31):
        term = term @ x / k
        e = e + term
    for _ in range(8):
        e = e @ e
    return e


@pytest.mark.parametrize("name", ["rolls", "flight"])
def test_structured_transitions_are_the_exponential_of_the_magnus_exponent(name):
    """Φ from the navigation-and-Markov block and φ₁ equals expm of the full 35 × 35 Magnus exponent.

    F's rows outside :data:`DRIVEN` (the raw constants) are zero and its Markov rows diagonal, so the
    structured Φ is exact; both ways of getting the block (Van Loan's noise exponential, or its own)
    agree with an extended-precision exponential of the balanced exponent to 4e-16, as the 35 × 35
    exponential does, and the constant states' rows are unit rows exactly.
    """
    from scipy.linalg.lapack import dgebal

    motion = REFERENCE_MOTIONS[name]()
    run = Run(moving(motion, step=STEPS[name]))
    model = run.model
    h = np.full(6, 10.0 if name == "flight" else 0.02)
    t = np.linspace(0.0, 0.9 * motion.duration, h.size)
    a1, a2 = model.dynamics_at(t + (0.5 - np.sqrt(3) / 6) * h), model.dynamics_at(t + (0.5 + np.sqrt(3) / 6) * h)
    others = np.setdiff1d(np.arange(35), DRIVEN)
    markov = DRIVEN[9:]
    assert not np.any(a1[:, others]) and not np.any(a2[:, others])
    assert np.array_equal(
        a1[:, markov][:, :, markov], np.broadcast_to(np.diag(np.diagonal(a1[0][np.ix_(markov, markov)])), (6, 6, 6))
    )
    assert not np.any(a1[:, markov][:, :, np.setdiff1d(np.arange(35), markov)])
    hs = h[:, None, None]
    omega = magnus_generator(a1, a2, hs)
    block = common_balanced_expm(omega[:, DRIVEN][:, :, DRIVEN])  # what Van Loan's exponential holds
    own, shared = magnus_transitions(a1, a2, hs), magnus_transitions(a1, a2, hs, block)
    full = common_balanced_expm(omega)
    scale = dgebal(np.array(np.sum(np.abs(omega), axis=0), order="F"), scale=1, permute=0)[3]
    ratio = scale[None, :] / scale[:, None]
    for k in range(h.size):
        ref = _extended_expm(omega[k] * ratio)
        for phi in (own[k], shared[k], full[k]):
            assert np.max(np.abs(phi * ratio - ref)) < 4e-16
        assert np.array_equal(own[k][others], np.eye(35)[others])
        assert np.array_equal(shared[k][others], np.eye(35)[others])
    # the steps with Markov noise take the block from Van Loan's exponential, those without compute it
    qc = markov_noise(model.markov_map(None), run.mvar, run.beta)
    assert np.array_equal(run.idx, DRIVEN)
    with_noise = MovingStep(model, qc[np.ix_(run.idx, run.idx)], run.idx)(t[1], STEPS[name])[0]
    without = MovingStep(model)(t[1], STEPS[name])[0]
    assert np.max(np.abs((with_noise - without) * ratio)) < 1e-14


# --------------------------------------------------------------------------------------------
# Against the nonlinear strapdown navigator: second order
# --------------------------------------------------------------------------------------------

SD_CLASSES = {k: v for k, v in CLASSES.items() if k != "alt_gravity"}


def halving(name, classes=SD_CLASSES, earth="sphere", every=10.0, velocity_error="earth"):
    """Residual |nonlinear − Φ x0| per class and block at full and half size, and the linear peaks.

    ``name`` is a motion of tests/test_strapdown.py's MOTIONS (the navigator's run along it is
    shared with those checks), ``earth`` an earth model's name there (EARTHS).
    """
    make, _ = MOTIONS[name]
    motion = make(earth=EARTHS[earth])
    times = np.arange(0.0, motion.duration + 1e-9, every)
    model = Exact(moving(motion, mass_unbalance_coefficient=0.0, tau_vertical=100.0, zeta=0.7))
    full = list(classes.values())
    lin = response(model, full, times)
    nl_full, nl_half = navigated(name, classes, every, earth, velocity_error)
    return block_max(nl_full - lin), block_max(nl_half - 0.5 * lin), block_max(lin)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(MOTIONS))
def test_second_order_agreement_with_the_strapdown_navigator(name):
    """Φ(t) x0 per error class: halving every error divides the residual by 4 (measured 4.00-4.01) in δv and δr.

    Classes: initial ψ, δv, δr, accelerometer bias, scale factor and MESG drift (ψ only the drift
    reaches through the model; the ψ of the ψ class is the navigator's floor, 1.6e-8 of its peak).
    """
    full, half, peak = halving(name)
    ratio = full[:, 1:] / half[:, 1:]
    assert np.all(np.abs(ratio - 4.0) < 0.1), (name, ratio)
    assert np.all(full[:, 1:] < 1e-2 * peak[:, 1:])
    drift = list(SD_CLASSES).index("drift")
    assert abs(full[drift, 0] / half[drift, 0] - 4.0) < 0.1


@pytest.mark.slow
def test_first_order_residual_of_the_rocket_runs_is_the_propagation_substep(monkeypatch):
    """Trajectory 4a: the accelerometer classes' halving ratios (3.82 bias, 3.86 scale factor in δv)
    come from Φ x0's own Magnus substeps, not from the navigator or a term §7 lacks.

    At the check's 1-s output steps the substeps of straight flight are the whole second, and
    Φ x0 is 1.3e-8 of peak off an independent DOP853 solution of §7 (tests/test_strapdown.py);
    the navigator's step halved leaves the ratios unchanged. With substeps 8× shorter (and at most
    0.05 s) the residual is second order: every ratio is 4.00.
    """
    from test_shipped_trajectories import ACCELEROMETER
    from test_shipped_trajectories import halving as shipped_halving

    from micron_cov.models import exact

    monkeypatch.setattr(exact, "MAGNUS_ANGLE", exact.MAGNUS_ANGLE / 8)
    monkeypatch.setattr(exact, "MAGNUS_MAX_STEP", 0.05)
    full, half, _ = shipped_halving("trajectory_4a")
    rows = [list(SD_CLASSES).index(k) for k in ACCELEROMETER]
    ratio = full[rows, 1:] / half[rows, 1:]
    assert np.all(np.abs(ratio - 4.0) < 0.02), ratio


@pytest.mark.slow
def test_second_order_on_wgs84_with_the_normal_gravity_gradient():
    """The climb on WGS 84 (where §7's 2g/r would leave a first-order residual): every ratio 4.00."""
    classes = {k: SD_CLASSES[k] for k in ("dv", "dr", "acc_bias")}
    full, half, peak = halving("climb", classes, earth="wgs84")
    assert np.all(np.abs(full[:, 1:] / half[:, 1:] - 4.0) < 0.1)


@pytest.mark.slow
def test_the_findings_are_seen(monkeypatch):
    """What the comparison would catch: §7's 2(g/r) δr_D on WGS 84, and δv taken as v̂^N − v^L (both first order)."""
    from micron_cov.models import exact

    def section_7(earth, latitude, height):
        r_n, r_e = earth.radii(latitude)
        g = earth.gravity(latitude, height)
        out = np.zeros(np.shape(latitude) + (3, 3))
        out[..., 0, 0], out[..., 1, 1] = -g / (r_n + height), -g / (r_e + height)
        out[..., 2, 2] = 2 * g / (np.sqrt(r_n * r_e) + height)
        return out

    classes = {k: SD_CLASSES[k] for k in ("dv", "dr", "acc_bias")}
    with monkeypatch.context() as m:
        m.setattr(exact, "gravity_gradients", section_7)
        full, half, _ = halving("climb", classes, earth="wgs84")
    assert np.all(full[:, 1] / half[:, 1] < 3.0)  # δv: first order
    classes = {k: SD_CLASSES[k] for k in ("dr", "acc_bias")}
    full, half, _ = halving("turn", classes, every=30.0, velocity_error="components")
    assert np.all(np.abs(full[:, 1] / half[:, 1] - 2.0) < 0.1)


# --------------------------------------------------------------------------------------------
# Closed forms
# --------------------------------------------------------------------------------------------


def test_azimuth_error_under_horizontal_acceleration():
    """ψ_D under a constant north acceleration a at the equator: cross-track δv_E = −ψ_D a t (to 1e-3)."""
    a, psi_d = 4.0, 1e-3
    motion = Trajectory(StartState(latitude=0.0, speed=50.0), [Segment(30.0, acceleration=a)], EARTH)
    t = np.arange(0.0, 31.0, 5.0)
    out = response(Exact(moving(motion)), [StrapdownErrors(psi0=[0.0, 0.0, psi_d])], t)[0]
    assert np.allclose(out[1:, 4], -psi_d * a * t[1:], rtol=1e-3, atol=0.0)
    assert np.all(np.abs(out[1:, 3]) < 0.01 * np.abs(out[1:, 4]))


def test_half_turn_reverses_a_case_fixed_bias():
    """A bias along body x: 20 s north build δv_N = 20 b; a 180° turn adds δv_E = 20 b/π; 20 s south undo δv_N."""
    b = 1e-2
    motion = Trajectory(
        StartState(latitude=0.0, speed=100.0),
        [Segment(20.0), Segment(10.0, heading_rate=math.pi / 10.0), Segment(20.0)],
        EARTH,
    )
    out = response(
        Exact(moving(motion)), [StrapdownErrors(acc_bias=C_MB.T @ [b, 0.0, 0.0])], np.array([0.0, 20.0, 30.0, 50.0])
    )[0]
    built = 20.0 * b
    assert out[1, 3] == pytest.approx(built, rel=2e-3)
    assert out[2, 3] == pytest.approx(built, rel=2e-3)
    assert out[2, 4] == pytest.approx(built / math.pi, rel=2e-3)
    assert abs(out[3, 3]) < 2e-3 * built
    assert out[3, 4] == pytest.approx(built / math.pi, rel=2e-3)


def test_schuler_modulated_at_the_transport_rate_flying_east():
    """Due east at 250 m/s, 45° N: the Schuler swing of δr_N(0) = d turns at Ω_F = Ω sin φ + V tan φ/r.

    z = δr_N + i δr_E ≈ d e^{iΩ_F t}(cos ω_1 t − i (Ω_D/ω_1) sin ω_1 t), ω_1 = √(ω_s² + Ω_D²)
    (tests/test_strapdown.py); over 3 h to 1.5 % of d (the vertical loop), 29 % with Ω_F = Ω sin φ.
    """
    V, lat, T, d = 250.0, D(45), 3 * 3600.0, 100.0
    motion = Trajectory(StartState(latitude=lat, speed=V, heading=D(90)), [Segment(T)], EARTH)
    t = np.arange(0.0, T + 1.0, 60.0)
    out = response(Exact(moving(motion, mount=np.eye(3))), [StrapdownErrors(dr0=[d, 0.0, 0.0])], t)[0]
    r, rate = EARTH.semi_major_axis, EARTH.rate
    omega_d = rate * math.sin(lat)
    w1 = math.hypot(math.sqrt(EARTH.surface_gravity / r), omega_d)

    def closed(omega_f):
        z = d * np.exp(1j * omega_f * t) * (np.cos(w1 * t) - 1j * omega_d / w1 * np.sin(w1 * t))
        return max(np.max(np.abs(out[:, 6] - z.real)), np.max(np.abs(out[:, 7] - z.imag))) / d

    assert closed(omega_d + V * math.tan(lat) / r) < 0.015
    assert closed(omega_d) > 0.2


# --------------------------------------------------------------------------------------------
# Monte Carlo of the linear model along a trajectory
# --------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_monte_carlo_along_a_turn_stays_in_its_band():
    """2000 samples of every constant source along the turn: the ensemble RMS inside its χ² band (family-wise 1e-3)."""
    from micron_cov.analysis.montecarlo import monte_carlo

    sc = moving(REFERENCE_MOTIONS["turn"](), step=10.0)
    constants = [s.name for s in src.constant_sources(sc)]
    mc = monte_carlo(sc, 2000, seed=7, only=constants)
    names = [s.name for s in mc.states[:9]]
    level = mc.familywise_level(1e-3, names)
    assert mc.inside(level, names).all()
    assert mc.mean_inside(level, names).all()
    assert np.max(mc.cov_rms[:, :9]) > 0


def _print_measurements():  # pragma: no cover - the numbers of docs/model.md §7
    for name in REFERENCE_MOTIONS:
        err, _ = riccati_error(name)
        print(f"Riccati (DOP853) vs propagate, {name:8s}: max error / peak {err.max():.2e}")
    from unittest import mock

    from micron_cov.models import exact

    for name in MOTIONS:
        full, half, peak = halving(name)
        for i, cls in enumerate(SD_CLASSES):
            print(
                f"  {name:8s} {cls:9s} "
                + "  ".join(f"{peak[i, j]:9.3e} {full[i, j]:9.2e} {full[i, j] / half[i, j]:5.2f}" for j in range(3))
            )

    classes = {k: SD_CLASSES[k] for k in ("dv", "dr", "acc_bias")}
    for label, patch in (("wgs84 climb, normal gradient", None), ("wgs84 climb, 2g/r", True)):
        with mock.patch.object(exact, "gravity_gradients", _section_7_gradient) if patch else _nothing():
            full, half, peak = halving("climb", classes, earth="wgs84")
        print(
            f"  {label}: dv residual/peak {np.max(full[:, 1] / peak[:, 1]):.1e}, ratios "
            + " ".join(f"{r:.2f}" for r in full[:, 1] / half[:, 1])
        )
    full, half, peak = halving(
        "turn", {k: SD_CLASSES[k] for k in ("dr", "acc_bias")}, every=30.0, velocity_error="components"
    )
    print(
        "  turn, dv = v^N - v^L: dv residual/peak",
        " ".join(f"{x:.1e}" for x in full[:, 1] / peak[:, 1]),
        "ratios",
        " ".join(f"{r:.2f}" for r in full[:, 1] / half[:, 1]),
    )


def _section_7_gradient(earth, latitude, height):  # pragma: no cover - for _print_measurements
    r_n, r_e = earth.radii(latitude)
    g = earth.gravity(latitude, height)
    out = np.zeros(np.shape(latitude) + (3, 3))
    out[..., 0, 0], out[..., 1, 1] = -g / (r_n + height), -g / (r_e + height)
    out[..., 2, 2] = 2 * g / (np.sqrt(r_n * r_e) + height)
    return out


class _nothing:  # pragma: no cover - a context that does nothing
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


if __name__ == "__main__":  # pragma: no cover
    _print_measurements()
