"""Monte Carlo against covariance: sampled error histories must match √diag(P) within sampling error.

The statistical tests here are exact, not heuristic. Every state of every
sample is a zero-mean Gaussian (the models are linear, all inputs Gaussian),
so for N independent samples ``N·rms²/σ² ~ χ²_N`` and ``mean ~ N(0, σ²/N)``
at each (time, state) point. Each check below covers K points of one run and
uses, at every point, the two-sided band of level ``1 − 10⁻³/K``; by
Bonferroni's inequality (which needs no independence between the points, and
the points of one history are strongly dependent) a correct covariance fails
the check with probability at most 10⁻³. With the fixed seeds the tests are
deterministic; the false-alarm rate says how unlucky a seed would have to be.
The band is wide enough to be safe and narrow enough to matter: at N = 4000
and K ≈ 3·10⁴ it is ±6 % on the RMS, and the can-fail tests show that a factor
of two in one σ, a missing steady-state start of the Markov states or a
missing raw-constant remap at an attitude change are caught.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import make_scenario
from lab import LAB_ERRORS, lab_scenario

from micron_cov.analysis import montecarlo as mcm
from micron_cov.analysis.montecarlo import monte_carlo, psd_factor, rms_band, sampling_factor
from micron_cov.analysis.propagate import propagate
from micron_cov.discretisation import PIVOT_TOLERANCE, discrete_noise, transition_matrix
from micron_cov.engine import runner
from micron_cov.engine.factored import raw_covariance
from micron_cov.engine.runner import Run
from micron_cov.frames import euler_to_dcm
from micron_cov.models.micron45 import Micron45
from micron_cov.scenario.spec import Constants
from micron_cov.states import M45_ACC_BIAS, VEL
from micron_cov.units import ARCSEC, DEG_PER_HR, FT, UG

#: Family-wise false-alarm rate of every check (Bonferroni over its points).
FALSE_ALARM = 1e-3
NO_EARTH_RATE = Constants(earth_rate=0.0)
WS = NO_EARTH_RATE.schuler_frequency
R_EARTH = NO_EARTH_RATE.earth_radius


def assert_matches_covariance(mc, states=None, false_alarm=FALSE_ALARM):
    """Every (time, state) ensemble RMS inside its band, family-wise false alarm ≤ ``false_alarm``."""
    names = list(states or [s.name for s in mc.states])
    level = mc.familywise_level(false_alarm, names)
    inside = mc.inside(level, names)
    if not inside.all():
        k, j = np.argwhere(~inside)[0]
        col = names.index(names[j])
        cov = mc.cov_rms[k, [s.name for s in mc.states].index(names[col])]
        got = mc.rms[k, [s.name for s in mc.states].index(names[col])]
        pytest.fail(
            f"{np.count_nonzero(~inside)} of {inside.size} points outside the {level:.9f} band; "
            f"first: {names[j]} at t = {mc.times[k]:g} s, MC/cov = {got / cov if cov else np.inf:.4f}"
        )


def assert_rms_is(mc, name, sigma, false_alarm=FALSE_ALARM):
    """The ensemble RMS of one state against a closed-form σ(t), Bonferroni over the output times."""
    level = 1.0 - false_alarm / mc.times.size
    lo, hi = rms_band(sigma, mc.n_samples, level)
    got = mc.rms[:, [s.name for s in mc.states].index(name)]
    tol = 1e-9 * np.max(sigma)
    bad = (got < lo - tol) | (got > hi + tol)
    assert not bad.any(), f"{name}: MC/closed form = {got[bad][0] / sigma[bad][0]:.4f} at t = {mc.times[bad][0]:g} s"


def classical(errors, **kw):
    """A single-source case without earth rate: case axes along N, E, D, 4 h at 60 s."""
    return make_scenario(errors, C_ML=np.eye(3), constants=NO_EARTH_RATE, duration=4 * 3600.0, **kw)


# --- the sampling band itself ----------------------------------------------------


def test_band_covers_its_level_for_direct_gaussian_ensembles():
    """10⁴ ensembles of N = 50 unit Gaussians: the 90 % band misses 10 % of them (binomial 5σ: ±1.5 %)."""
    rng = np.random.default_rng(11)
    rms = np.sqrt(np.mean(rng.standard_normal((10_000, 50)) ** 2, axis=1))
    lo, hi = rms_band(1.0, 50, 0.90)
    outside = np.mean((rms < lo) | (rms > hi))
    assert abs(outside - 0.10) < 5 * np.sqrt(0.1 * 0.9 / 10_000)
    assert abs(np.mean(rms < lo) - 0.05) < 5 * np.sqrt(0.05 * 0.95 / 10_000)


def test_band_tends_to_the_normal_approximation():
    """For large N the chi-square band is σ(1 ± z/√(2N)) to O(1/N)."""
    from scipy.stats import norm

    n, z = 1_000_000, norm.isf(0.005)
    lo, hi = rms_band(2.0, n, 0.99)
    assert lo == pytest.approx(2.0 * (1 - z / np.sqrt(2 * n)), abs=4.0 / n)
    assert hi == pytest.approx(2.0 * (1 + z / np.sqrt(2 * n)), abs=4.0 / n)


def _lab_noise(dt=60.0):
    """Q_k of the lab's Markov sources on the noise subspace (ψ ~ 1e-6 rad beside metres) [SI²]."""
    sc = lab_scenario()
    run = Run(sc, None, None, None)
    f, qc = run.segment_matrices(sc.C_ML, 0.0)
    _, qk = discrete_noise(f, qc, dt)
    return qk[np.ix_(run.idx, run.idx)]


@pytest.mark.parametrize("factor", [psd_factor, sampling_factor])
def test_factors_reproduce_the_rank_deficient_badly_scaled_discrete_noise(factor):
    """L Lᵀ = Q_k in correlation scale, for the eigen-factor and the sampling (Cholesky-type) factor."""
    q = _lab_noise()
    lf = factor(q)
    d = np.sqrt(np.diag(q))
    assert np.max(np.abs(lf @ lf.T - q) / np.outer(d, d)) < 1e-10
    assert factor(np.zeros((4, 4))).shape == (4, 0)
    with pytest.raises(ValueError, match="positive semidefinite"):
        factor(np.array([[1.0, 2.0], [2.0, 1.0]]))


@pytest.mark.parametrize("dt", [1.0, 60.0, 600.0])
def test_the_lab_noise_pivots_stand_clear_of_the_tolerance(dt):
    """Every pivot of the lab's Q_k (its correlation form) is kept, far above PIVOT_TOLERANCE.

    A pivot near the tolerance would let round-off decide whether its column is kept, and so the
    samples a seed draws; measured: the smallest is above 1e-7 at these steps.
    """
    q = _lab_noise(dt)
    d = np.sqrt(np.diag(q))
    pivots = np.diag(np.linalg.cholesky(q / np.outer(d, d))) ** 2
    assert pivots.min() > 1e4 * PIVOT_TOLERANCE
    assert sampling_factor(q).shape == q.shape


# --- single classical sources: covariance and closed form ------------------------


def test_north_accelerometer_bias():
    """δr_N = ∇/ω_s² (1 − cos ω_s t), δv_N = ∇/ω_s sin ω_s t; ψ untouched."""
    sig = 50 * UG
    mc = monte_carlo(classical({"accelerometer.bias": [sig, 0, 0]}), 3000, seed=1)
    assert_matches_covariance(mc)
    t = mc.times
    assert_rms_is(mc, "dr_N", sig / WS**2 * np.abs(1 - np.cos(WS * t)))
    assert_rms_is(mc, "dv_N", sig / WS * np.abs(np.sin(WS * t)))
    assert np.all(mc.rms[:, 0:3] == 0.0)


def test_east_gyro_drift():
    """ψ_E = ε t, δr_N = R ε (t − sin(ω_s t)/ω_s)."""
    eps = 0.01 * DEG_PER_HR
    mc = monte_carlo(classical({"mesg1.bias_drift": [0, eps, 0]}), 3000, seed=2)
    assert_matches_covariance(mc)
    t = mc.times
    assert_rms_is(mc, "psi_E", eps * t)
    assert_rms_is(mc, "dr_N", R_EARTH * eps * np.abs(t - np.sin(WS * t) / WS))


def test_initial_tilt():
    """ψ_E constant, δr_N = R ψ_E0 (1 − cos ω_s t)."""
    psi = 20 * ARCSEC
    mc = monte_carlo(classical({"initial.psi": [0, psi, 0]}), 3000, seed=3)
    assert_matches_covariance(mc)
    assert_rms_is(mc, "psi_E", np.full(mc.times.size, psi))
    assert_rms_is(mc, "dr_N", R_EARTH * psi * np.abs(1 - np.cos(WS * mc.times)))


# --- noise, mixed scenario, events -------------------------------------------------


@pytest.mark.slow
def test_markov_drift_and_accelerometer_noise():
    """Random drift (1 h) and accelerometer noise (10 min): discrete noise factor and steady-state start."""
    sc = make_scenario({"random_drift": 0.002 * DEG_PER_HR, "accelerometer.random": 10 * UG}, duration=6 * 3600.0)
    mc = monte_carlo(sc, 4000, seed=4)
    assert_matches_covariance(mc)
    j = [s.name for s in mc.states].index("acc_random_N")
    assert mc.cov_rms[-1, j] == pytest.approx(mc.cov_rms[0, j], rel=1e-9)  # stationary


@pytest.fixture(scope="module")
def lab_mc():
    return monte_carlo(lab_scenario(), 8000, seed=5)


@pytest.mark.slow
def test_lab_scenario(lab_mc):
    """Every source of the lab case at once, 12 h, all 45 states."""
    assert_matches_covariance(lab_mc)
    assert 0.9 < lab_mc.inside_fraction(0.99) <= 1.0


def test_ensemble_mean_is_zero_within_its_band(lab_mc):
    """|mean| ≤ z σ/√N at every (time, state), Bonferroni over all of them."""
    level = lab_mc.familywise_level(FALSE_ALARM, [s.name for s in lab_mc.states])
    assert lab_mc.mean_inside(level).all()


def _heading_change():
    return lab_scenario(duration=8 * 3600.0, events=[(4 * 3600.0, euler_to_dcm(0.0, 0.0, np.radians(90.0)))])


@pytest.mark.slow
def test_attitude_change_remaps_with_the_raw_constants():
    """micron45 heading change at 4 h: x ← T_x x + T_r r with r carried beside x."""
    mc = monte_carlo(_heading_change(), 3000, seed=6)
    assert_matches_covariance(mc)


def test_full_raw_covariance():
    """A non-diagonal P_raw: the two MESGs' bias drifts correlated 0.8, tilt ψ_E with accelerometer x −0.95."""
    from micron_cov.sources import CONSTANT_INDEX as IX

    drift, tilt, bias = 0.01 * DEG_PER_HR, 20 * ARCSEC, 50 * UG
    sc = make_scenario(
        {
            "mesg1.bias_drift": drift,
            "mesg2.bias_drift": drift,
            "initial.psi": [0, tilt, 0],
            "accelerometer.bias": [bias, 0, 0],
        },
        duration=4 * 3600.0,
    )
    p_raw = raw_covariance(sc)
    d1, d2 = IX["mesg1.bias_drift"], IX["mesg2.bias_drift"]
    p_raw[d1, d2] = p_raw[d2, d1] = 0.8 * drift**2 * np.eye(3)
    psi_e, acc_x = IX["initial.psi"].start + 1, IX["accelerometer.bias"].start
    p_raw[psi_e, acc_x] = p_raw[acc_x, psi_e] = -0.95 * tilt * bias
    mc = monte_carlo(sc, 3000, seed=7, p_raw=p_raw)
    assert mc.diagnostics["raw_rank"] == 8
    assert_matches_covariance(mc)


class _TimeVarying(Micron45):
    """micron45 with a 6-h modulation of the accelerometer-bias coupling: a genuinely time-varying model."""

    time_invariant = False

    def dynamics(self, C_ML, t=0.0):
        f = super().dynamics(C_ML, t)
        f[VEL, M45_ACC_BIAS] *= 1.0 + 0.5 * np.sin(2 * np.pi * t / 21600.0)
        return f

    def transition(self, C_ML, t, dt):
        return transition_matrix(self.dynamics(C_ML, t + 0.5 * dt), dt)


@pytest.mark.slow
def test_time_varying_model_path(monkeypatch):
    """Per-step transitions and Van Loan noise on the noise subspace, as propagation steps them."""
    monkeypatch.setattr(runner, "build_model", lambda scenario, name=None: _TimeVarying(scenario))
    sc = lab_scenario(duration=6 * 3600.0)
    mc = monte_carlo(sc, 2000, seed=8)
    assert_matches_covariance(mc)


def test_exact_model():
    """The exact model's sampled histories against its own covariance."""
    sc = lab_scenario(duration=4 * 3600.0, model="exact")
    mc = monte_carlo(sc, 2000, seed=9)
    assert mc.covariance.model == "exact"
    assert_matches_covariance(mc)


# --- the check can fail ---------------------------------------------------------------


def _with_covariance(mc, scenario, **kw):
    return dataclasses.replace(mc, covariance=propagate(scenario, **kw))


def test_check_fails_when_one_sigma_is_halved_in_the_covariance_only():
    """North accelerometer bias at σ against a covariance at σ/2: MC/cov = 2 at every driven point."""
    sig = 50 * UG
    mc = monte_carlo(classical({"accelerometer.bias": [sig, 0, 0]}), 3000, seed=1)
    wrong = _with_covariance(mc, classical({"accelerometer.bias": [sig / 2, 0, 0]}))
    with pytest.raises(pytest.fail.Exception, match="outside"):
        assert_matches_covariance(wrong, ["dr_N", "dv_N"])


def test_check_fails_for_one_halved_source_of_the_mixed_lab_case(lab_mc):
    """Halving only the altimeter bias in the covariance (it sets the damped δr_D) is caught."""
    errors = dict(LAB_ERRORS, **{"altimeter.bias": 25 * FT})
    wrong = _with_covariance(lab_mc, lab_scenario(errors=errors))
    with pytest.raises(pytest.fail.Exception, match="dr_D"):
        assert_matches_covariance(wrong, ["dr_D"])


def test_check_fails_without_the_steady_state_start(monkeypatch):
    """Markov states started at zero instead of in their steady state: caught."""
    real = mcm._initial_factors

    def cold_start(run):
        g, r_factor, m_factor = real(run)
        return g, r_factor, 0.0 * m_factor

    monkeypatch.setattr(mcm, "_initial_factors", cold_start)
    sc = make_scenario({"random_drift": 0.002 * DEG_PER_HR, "accelerometer.random": 10 * UG}, duration=2 * 3600.0)
    with pytest.raises(pytest.fail.Exception, match="outside"):
        assert_matches_covariance(monte_carlo(sc, 2000, seed=4))


def test_check_fails_without_the_raw_constants_at_an_attitude_change(monkeypatch):
    """Rebuilding the constant-source states from zero instead of r at the event: caught."""
    real = Micron45.event_map

    def forgetful(self, c_old, c_new, t):
        t_x, t_r = real(self, c_old, c_new, t)
        return t_x, 0.0 * t_r

    monkeypatch.setattr(Micron45, "event_map", forgetful)
    mc_wrong = monte_carlo(_heading_change(), 2000, seed=6)
    monkeypatch.undo()
    wrong = _with_covariance(mc_wrong, _heading_change())
    with pytest.raises(pytest.fail.Exception, match="outside"):
        assert_matches_covariance(wrong)


# --- determinism ------------------------------------------------------------------------


def _short():
    return lab_scenario(duration=3600.0, events=[(1800.0, euler_to_dcm(0.0, 0.0, np.radians(45.0)))])


def test_same_seed_same_bits_whatever_the_chunk():
    """2500 samples (a partial last block) in chunks of 1000 or 5000: identical bits; another seed differs."""
    sc = _short()
    a = monte_carlo(sc, 2500, seed=12, chunk=1000)
    b = monte_carlo(sc, 2500, seed=12, chunk=5000)
    c = monte_carlo(sc, 2500, seed=12)
    d = monte_carlo(sc, 2500, seed=13)
    assert np.array_equal(a.rms, b.rms) and np.array_equal(a.mean, b.mean)
    assert np.array_equal(a.rms, c.rms)
    assert not np.array_equal(a.rms[1:, :9], d.rms[1:, :9])


def test_progress_reports_every_chunk():
    seen = []
    monte_carlo(_short(), 2500, seed=1, chunk=1000, progress=seen.append)
    assert seen == [1000, 2000, 2500]


@pytest.mark.parametrize(
    "kw, match",
    [({"n_samples": 1}, "n_samples"), ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"), ({"chunk": 0}, "chunk")],
)
def test_bad_arguments(kw, match):
    args = dict(n_samples=10, seed=0) | kw
    with pytest.raises(ValueError, match=match):
        monte_carlo(_short(), **args)


# --- command line -------------------------------------------------------------------------


@pytest.fixture
def cli(monkeypatch):
    """The CLI with the scenario loader replaced by a short lab case (the YAML loader is separate)."""
    import micron_cov.scenario.loader as scenario_module
    from micron_cov.cli import main

    monkeypatch.setattr(scenario_module, "load_scenario", lambda path: lab_scenario(duration=2 * 3600.0))

    def invoke(*args):
        return CliRunner().invoke(main, ["montecarlo", "lab.yaml", *args])

    return invoke


@pytest.mark.slow
def test_cli_writes_the_table_summary_and_figure(cli, tmp_path):
    import json

    out = tmp_path / "mc"
    res = cli("-n", "500", "--seed", "3", "-o", str(out), "--plot")
    assert res.exit_code == 0, res.output
    header = (out / "montecarlo.csv").read_text().splitlines()[0].split(",")
    assert header[:5] == [
        "t [s]",
        "psi_N mc [arcsec]",
        "psi_N cov [arcsec]",
        "psi_N band_lo [arcsec]",
        "psi_N band_hi [arcsec]",
    ]
    assert len(header) == 1 + 4 * 9 and header[-1] == "dr_D band_hi [ft]"
    data = np.loadtxt(out / "montecarlo.csv", delimiter=",", skiprows=1)
    assert data.shape == (121, 37)
    assert np.all(data[:, 3::4] <= data[:, 2::4]) and np.all(data[:, 2::4] <= data[:, 4::4])
    doc = json.loads((out / "summary.json").read_text())
    assert (doc["n_samples"], doc["seed"], doc["model"]) == (500, 3, "micron45")
    assert 0.5 < doc["fraction_inside_band"] <= 1.0 and doc["familywise"]["rms_all_inside"]
    assert doc["samples_steps_per_second"] > 0 and doc["wall_time_s"] > 0
    assert (out / "montecarlo.png").stat().st_size > 10_000
    again = tmp_path / "again"
    assert cli("-n", "500", "--seed", "3", "-o", str(again), "-q").output == ""
    assert (again / "montecarlo.csv").read_bytes() == (out / "montecarlo.csv").read_bytes()


@pytest.mark.parametrize(
    "args, option",
    [
        (["-n", "1"], "-n"),
        (["-n", "many"], "-n"),
        (["--seed", "-3"], "--seed"),
        (["--seed", "x"], "--seed"),
        (["--only", "mesg9"], "--only"),
    ],
)
def test_cli_rejects_bad_options_in_one_line(cli, tmp_path, args, option):
    out = tmp_path / "bad"
    res = cli(*args, "-o", str(out))
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"micron-cov: error: {option}")
    assert not out.exists()
