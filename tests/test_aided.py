"""Aided covariance runs: updates through the engine, their closed forms, budgets and Monte Carlo.

docs/aided.md states what these hold: the row at an update time is the posterior, a fix on an
uncorrelated state gives the textbook (σ⁻² + σ_p⁻²)⁻¹, hourly perfect fixes bound the Schuler
growth as the closed form of a periodically reset error predicts, an aided budget closes on the
full run, and a Monte Carlo of the filter with the covariance run's gains matches it.
"""

from __future__ import annotations

import copy
import csv
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from lab import lab_document

from micron_cov import load_scenario
from micron_cov.analysis import aided as aided_module
from micron_cov.analysis.budget import error_budget
from micron_cov.analysis.propagate import propagate
from micron_cov.cli import main
from micron_cov.engine.checks import ROUND_OFF_VARIANCE
from micron_cov.engine.frame_kernel import AMORTISED_UPDATES, KERNEL_ENV, CompiledFrame, use_compiled
from micron_cov.engine.runner import Run
from micron_cov.engine.two_stage import TwoStageFrame
from micron_cov.engine.updates import joseph_update, step_and_update
from micron_cov.errors import ArgumentValueError
from micron_cov.models.measurements import measurement_noise, observation_matrix
from micron_cov.scenario.loader import scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
FIXES = ROOT / "scenarios" / "lab_position_fixes.yaml"


def _lab(measurements, errors=None, **time):
    """The lab document with these measurements (and, if given, only these errors)."""
    doc = lab_document()
    doc["measurements"] = measurements
    if errors is not None:
        doc["errors"] = errors
    doc["time"].update(time)
    return scenario_from_dict(doc)


def _unaided(scenario):
    doc = copy.deepcopy(scenario.document)
    doc.pop("measurements")
    return scenario_from_dict(doc)


def _worst(new, old):
    peak = np.maximum(np.max(np.abs(old), axis=0), np.finfo(float).tiny)
    return float(np.max(np.abs(new - old) / peak))


# --- the update, through the engine ----------------------------------------------------------
def test_step_and_update_is_the_joseph_update_of_the_propagated_covariance():
    rng = np.random.default_rng(5)
    n, idx = 12, np.array([0, 3, 4, 7])
    a = rng.standard_normal((n, n))
    P = a @ a.T
    phi = np.eye(n) + 0.1 * rng.standard_normal((n, n))
    b = rng.standard_normal((idx.size, idx.size))
    q_s = b @ b.T
    q = np.zeros((n, n))
    q[np.ix_(idx, idx)] = q_s
    H = rng.standard_normal((2, n))
    R = np.diag([0.2, 0.5])
    joined = step_and_update(P, phi, q_s, H, R, idx)
    apart = joseph_update(phi @ P @ phi.T + q, H, R)
    scale = np.sqrt(np.outer(np.diag(apart.P), np.diag(apart.P)))
    assert np.max(np.abs(joined.P - apart.P) / scale) < 1e-12
    np.testing.assert_allclose(joined.K, apart.K, rtol=1e-10)


def _block_system(rng, n=12, idx=(0, 3, 4, 7, 9)):
    """A random Φ of the block form (nothing outside idx driven from idx), Q on idx, and a P."""
    idx = np.array(idx)
    rest = np.setdiff1d(np.arange(n), idx)
    phi = np.eye(n) + 0.03 * rng.standard_normal((n, n))
    phi[np.ix_(rest, idx)] = 0.0
    b = rng.standard_normal((idx.size, idx.size))
    a = rng.standard_normal((n, n))
    return phi, 0.1 * b @ b.T, a @ a.T, idx, rest


@pytest.mark.parametrize("entry", ["uncorrelated", "correlated"])
@pytest.mark.parametrize("kind", ["selection", "dense on s", "on a constant"])
def test_the_two_stage_frame_is_the_joseph_filter_and_filterpys(kind, entry):
    # the separate-bias form P = [[P̄ + V C Vᵀ, V C], [C Vᵀ, C]] against the dense Joseph steps and filterpy
    from filterpy.kalman import KalmanFilter

    rng = np.random.default_rng(3)
    phi, q_s, P, idx, rest = _block_system(rng)
    n = P.shape[0]
    if entry == "uncorrelated":  # θ = the constants alone; otherwise θ takes y_s at entry too
        P[np.ix_(idx, rest)] = P[np.ix_(rest, idx)] = 0.0
    H = np.zeros((2, n))
    if kind == "selection":
        H[:, idx[1:3]] = np.eye(2)
    else:
        H[:, idx] = rng.standard_normal((2, idx.size))
        if kind == "on a constant":
            H[:, rest[2]] = [1.0, -0.5]
    R = np.diag([0.3, 0.7])
    q = np.zeros((n, n))
    q[np.ix_(idx, idx)] = q_s
    records = []
    frame = TwoStageFrame(P, None, phi, q_s, idx, records.extend)
    assert frame.off == (0 if entry == "uncorrelated" else idx.size)
    steps = [(float(k + 1), (0,) if k % 3 else (), k % 2 == 1) for k in range(40)]
    rows = frame.run(steps, lambda i, t: (H, R, "test", ("a", "b")))
    dense, kf, dense_rows, gains, sigmas = P.copy(), KalmanFilter(dim_x=n, dim_z=2), [], [], []
    kf.x, kf.P, kf.F, kf.Q, kf.H, kf.R = np.zeros((n, 1)), P.copy(), phi, q, H, R
    for _, due, recorded in steps:
        dense = phi @ dense @ phi.T + q
        kf.predict()
        if due:
            up = joseph_update(dense, H, R)
            dense = up.P
            gains.append(up.K)
            sigmas.append(np.sqrt(np.diag(up.S)))
            kf.update(np.zeros((2, 1)))
        if recorded:
            dense_rows.append(np.diag(dense))
    p, raw, _ = frame.covariance()
    scale = np.sqrt(np.outer(np.diag(dense), np.diag(dense)))
    for reference in (dense, kf.P):
        assert np.max(np.abs(p - reference) / scale) < 1e-12
    assert np.array_equal(p, p.T) and np.max(np.abs(raw - raw.T) / scale) < 1e-14
    assert _worst(rows, np.array(dense_rows)) < 1e-12
    assert [r[0] for r in records] == [t for t, due, _ in steps if due]
    assert max(np.max(np.abs(r[4] / sg - 1)) for r, sg in zip(records, sigmas)) < 1e-12
    for r, k in zip(records, gains):
        source, i = r[5]
        np.testing.assert_allclose(source.gain(i), k, rtol=1e-9, atol=1e-11 * np.abs(k).max())


def _dense(scenario, monkeypatch, **options):
    """The same run with the frame refused: every step and update on the dense P."""
    with monkeypatch.context() as m:
        m.setattr(aided_module, "holds_block_form", lambda phi, idx: False)
        return propagate(scenario, **options)


def _same_run(fast, dense, tol=1e-12):
    assert _worst(fast.variance, dense.variance) < tol
    assert [(u.time, u.index) for u in fast.updates] == [(u.time, u.index) for u in dense.updates]
    worst_gain = max(
        np.max(np.abs(f.gain - d.gain)) / np.max(np.abs(d.gain)) for f, d in zip(fast.updates, dense.updates)
    )
    assert worst_gain < 1e-10
    sig = max(np.max(np.abs(f.innovation_sigma / d.innovation_sigma - 1)) for f, d in zip(fast.updates, dense.updates))
    assert sig < 1e-12
    scale = np.sqrt(np.outer(np.diag(dense.covariance), np.diag(dense.covariance)))
    assert np.max(np.abs(fast.covariance - dense.covariance) / np.maximum(scale, 1e-300)) < tol


def test_updates_after_every_step_in_the_constant_frame_equal_the_dense_run(monkeypatch):
    calls = []
    scenario = _lab(
        [
            {"type": "position", "sigma": "30 m", "every": "10 s"},
            {"type": "heading", "sigma": "20 arcsec", "every": "20 s"},
            {"type": "altitude", "sigma": "10 m", "every": "30 s"},
        ],
        duration="1 hr",
    )
    with monkeypatch.context() as m:
        frame_run = TwoStageFrame.run
        m.setattr(
            TwoStageFrame,
            "run",
            lambda self, steps, fixed: (calls.append(len(steps)), frame_run(self, steps, fixed))[1],
        )
        fast = propagate(scenario, snapshots=[1800.0])
    assert sum(calls) == 360  # every step, since each ends at an update
    dense = _dense(scenario, monkeypatch, snapshots=[1800.0])
    _same_run(fast, dense)
    assert fast.diagnostics["psd"] and fast.diagnostics["symmetry_error"] < 1e-14
    p = fast.snapshots[1800.0]
    assert np.max(np.abs(p - dense.snapshots[1800.0])) <= 1e-12 * np.max(np.abs(p))


def test_sparser_fixes_in_and_out_of_the_frame_equal_the_dense_run(monkeypatch):
    # fixes every 30 s at a 10-s grid: steps without a fix inside the frame's runs; then fixes every
    # 2 min (a gap of 12 steps, pushed by doubling on the dense P) and every 10 s again (the frame re-entered)
    calls = []
    scenario = _lab(
        [
            {"type": "position", "sigma": "30 m", "every": "30 s", "until": "20 min"},
            {"type": "velocity", "sigma": "0.05 m/s", "every": "2 min", "from": "20 min", "until": "40 min"},
            {"type": "position", "sigma": "30 m", "every": "10 s", "from": "40 min"},
        ],
        duration="1 hr",
        step="10 s",
    )
    with monkeypatch.context() as m:
        frame_run = TwoStageFrame.run
        m.setattr(
            TwoStageFrame,
            "run",
            lambda self, steps, fixed: (calls.append(sum(bool(d) for _, d, _ in steps)), frame_run(self, steps, fixed))[
                1
            ],
        )
        fast = propagate(scenario)
    assert len(fast.updates) == 40 + 10 + 120 and sum(calls) == 40 + 120  # the 2-min fixes on the dense P
    _same_run(fast, _dense(scenario, monkeypatch))
    assert fast.diagnostics["psd"] and fast.diagnostics["symmetry_error"] < 1e-14


def test_more_updates_at_one_step_than_a_batch_holds_equal_the_dense_run(monkeypatch):
    # 33 position fixes at every step: the frame conditions them in a batch large enough for one step
    scenario = _lab(
        [{"type": "position", "sigma": "30 m", "every": "60 s"}] * (TwoStageFrame.BATCH + 1), duration="10 min"
    )
    _same_run(propagate(scenario), _dense(scenario, monkeypatch))


def test_a_fix_gains_every_state_outside_the_noise_subspace():
    # why an aided run carries P (docs/aided.md): the factored e = A r + w would need cov w on every state
    scenario = _lab([{"type": "position", "sigma": "30 m", "every": "10 s"}], duration="10 min")
    gain = propagate(scenario).updates[-1].gain
    rest = np.setdiff1d(np.arange(gain.shape[0]), Run(scenario).idx)
    assert rest.size == 30 and np.all(np.any(gain[rest] != 0, axis=1))


def test_the_walk_hands_an_aided_lab_run_its_stretches_not_one_per_update(monkeypatch):
    scenario = _lab([{"type": "position", "sigma": "30 m", "every": "10 s"}], duration="2 hr")
    seen = []
    advance = aided_module.AidedConsumer.advance
    monkeypatch.setattr(
        aided_module.AidedConsumer,
        "advance",
        lambda self, stretch: (seen.append(stretch.count), advance(self, stretch))[1],
    )
    result = propagate(scenario)
    assert len(result.updates) == 720 and sum(seen) == 720
    assert len(seen) <= 2  # the updates are applied inside the stretches (engine/plan.py CHUNK steps at most)


def test_the_budget_of_a_fix_after_every_step_closes_with_the_frames_gains():
    scenario = _lab(
        [
            {"type": "position", "sigma": "30 m", "every": "10 s"},
            {"type": "heading", "sigma": "20 arcsec", "every": "20 s"},
        ],
        duration="1 hr",
        output_step="5 min",
    )
    budget = error_budget(scenario, check=True)
    assert budget.diagnostics["n_updates"] == 540 and budget.times.size == 13
    assert budget.diagnostics["closure"] < 1e-9


def test_frequent_updates_across_an_attitude_event_equal_the_dense_run(monkeypatch):
    doc = lab_document()
    doc["time"]["duration"] = "1 hr"
    doc["events"] = [{"at": "30 min", "attitude": {"euler": {"roll": "0 deg", "pitch": "0 deg", "heading": "90 deg"}}}]
    doc["measurements"] = [{"type": "position", "sigma": "30 m", "every": "10 s"}]
    scenario = scenario_from_dict(doc)
    _same_run(propagate(scenario), _dense(scenario, monkeypatch))


def test_a_fix_on_an_uncorrelated_state_gives_the_textbook_posterior():
    """Only a vertical position error and an azimuth error, no earth rate: dr_D and psi_D are then
    uncorrelated with every other measured state, so each fix gives (σ⁻² + σ_p⁻²)⁻¹ exactly, and
    the whole posterior is the Joseph update of the unaided prior at that time."""
    sigma_p, sigma_h = 3.0, math.radians(1 / 60)
    doc = lab_document()
    doc["errors"] = {"initial": {"position": ["0 ft", "0 ft", "50 ft"], "psi": ["0 arcsec", "0 arcsec", "3 arcmin"]}}
    doc["constants"] = {"earth_rate": "1e-12 rad/s"}
    doc["time"]["duration"] = "1 hr"
    doc["measurements"] = [
        {"type": "position", "sigma": f"{sigma_p} m", "at": ["10 min"]},
        {"type": "heading", "sigma": "1 arcmin", "at": ["20 min"]},
    ]
    aided = scenario_from_dict(doc)
    prior = propagate(_unaided(aided), snapshots=(600.0,))
    post = propagate(aided, snapshots=(600.0,))
    k, j = int(np.searchsorted(post.times, 600.0)), int(np.searchsorted(post.times, 1200.0))
    for name, row, sigma in (("dr_D", k, sigma_p), ("psi_D", j, sigma_h)):
        var = prior.variance[row, prior.index(name)]
        assert var > 0
        assert post.variance[row, post.index(name)] == pytest.approx(1.0 / (1.0 / var + sigma**-2), rel=1e-12), name
        assert post.variance[row - 1, post.index(name)] == pytest.approx(
            prior.variance[row - 1, prior.index(name)], rel=1e-12
        )  # the row before: prior
    spec = aided.measurements[0]
    expected = joseph_update(prior.snapshots[600.0], observation_matrix(spec, post.names), measurement_noise(spec)).P
    scale = np.sqrt(np.maximum(np.outer(np.diag(expected), np.diag(expected)), 1e-300))
    assert np.max(np.abs(post.snapshots[600.0] - expected) / scale) < 1e-12
    assert [u.type for u in post.updates] == ["position", "heading"]
    var = prior.variance[k, prior.index("dr_D")]
    assert post.updates[0].innovation_sigma[2] == pytest.approx(math.sqrt(var + sigma_p**2), rel=1e-12)


def _reference(scenario, model=None):
    """The textbook loop P ← Φ P Φᵀ + Q_k over every step end and update time, Joseph at the updates."""
    run = Run(scenario, model)
    tr = run.transitions(run.plan[0])
    P = run.initial().covariance()[0]
    names = [s.name for s in run.model.states]
    updates = {}
    for i, m in enumerate(scenario.measurements):
        for t in m.times:
            updates.setdefault(round(float(t), 6), []).append(i)
    ends = np.union1d(scenario.step_times(), np.array(sorted(updates)))
    out, t0 = {0.0: np.diag(P).copy()}, 0.0
    for t in ends[1:]:
        mats = tr.step(float(t - t0))
        P = mats.phi @ P @ mats.phi.T + mats.q
        for i in updates.get(round(float(t), 6), []):
            m = scenario.measurements[i]
            P = joseph_update(P, observation_matrix(m, names, scenario.latitude), measurement_noise(m)).P
        out[round(float(t), 6)] = np.diag(P).copy()
        t0 = t
    return np.array([out[round(float(t), 6)] for t in scenario.output_times()])


@pytest.mark.parametrize(
    "times, kinds",
    [
        ({"every": "25 s"}, (("position", "30 m"), ("heading", "20 arcsec"))),
        ({"at": ["90 s", "137 s", "1 hr", "3599.5 s"]}, (("position", "30 m"), ("heading", "20 arcsec"))),
        ({"every": "150 s"}, (("zero_velocity", "0.01 ft/s"), ("altitude", "10 ft"))),
    ],
    ids=["regular-off-grid", "irregular", "zero-velocity-and-altitude"],
)
def test_updates_off_the_step_grid_split_the_steps_and_rows_are_posterior(times, kinds):
    scenario = _lab([dict({"type": kind, "sigma": sigma}, **times) for kind, sigma in kinds], duration="2 hr")
    result = propagate(scenario)
    assert np.array_equal(result.times, scenario.output_times())
    assert len(result.updates) == 2 * len(scenario.measurements[0].times)
    assert _worst(result.variance, _reference(scenario)) < 1e-10


def test_updates_beside_an_attitude_event_remap_with_the_raw_constants():
    doc = lab_document()
    doc["time"]["duration"] = "2 hr"
    doc["events"] = [{"at": "1 hr", "attitude": {"euler": {"roll": "0 deg", "pitch": "0 deg", "heading": "90 deg"}}}]
    doc["measurements"] = [{"type": "position", "sigma": "30 m", "every": "20 min"}]
    scenario = scenario_from_dict(doc)
    budget = error_budget(scenario, check=True)
    assert budget.diagnostics["closure"] < 1e-9
    unaided = propagate(_unaided(scenario))
    aided = propagate(scenario)
    assert np.all(aided.variance[-1, 6:9] < unaided.variance[-1, 6:9])


# --- the closed form of a periodically reset Schuler error --------------------------------------
def _reset_closed_form(times, q, ws, every):
    """σ_r² of ẍ = −ω_s² x + w (PSD q) with perfect position fixes every ``every`` [s].

    Between fixes, from (x, v) = (0, v) with Var v = V: P_rr = V sin²/ω² + (q/ω²)(τ/2 − sin 2ωτ/(4ω)),
    P_rv = V sin cos/ω + q sin²/(2ω²), P_vv = V cos² + q (τ/2 + sin 2ωτ/(4ω)); a perfect fix leaves
    V = P_vv − P_rv²/P_rr (docs/aided.md)."""

    def grown(V, tau):
        s, c, s2 = math.sin(ws * tau), math.cos(ws * tau), math.sin(2 * ws * tau) / (4 * ws)
        return (
            V * s * s / ws**2 + q / ws**2 * (tau / 2 - s2),
            V * s * c / ws + q * s * s / (2 * ws**2),
            V * c * c + q * (tau / 2 + s2),
        )

    after = [0.0]  # Var v after each fix
    out = np.empty(len(times))
    for k, t in enumerate(times):
        n = int(np.floor(t / every + 1e-9))
        while len(after) <= n:
            prr, prv, pvv = grown(after[-1], every)
            after.append(pvv - prv**2 / prr)
        out[k] = grown(after[n], t - n * every)[0]
    return out


def test_hourly_perfect_fixes_bound_the_schuler_growth_as_the_reset_closed_form():
    """White accelerometer noise (a Markov process of 1 s correlation time, PSD q = 2σ²τ_c) on a
    laboratory without earth rate: each horizontal channel is ẍ = −ω_s² x + w, and perfect hourly
    fixes bound σ_r to the closed form of a periodically reset error."""
    sigma, tau_c, every = 1e-3, 1.0, 3600.0
    errors = {"accelerometer": {"random": {"sigma": f"{sigma} m/s^2", "correlation_time": f"{tau_c} s"}}}
    doc = lab_document()
    doc["errors"] = errors
    doc["constants"] = {"earth_rate": "1e-12 rad/s"}
    doc["time"] = {"duration": "4 hr", "step": "10 s", "output_step": "60 s"}
    doc["measurements"] = [{"type": "position", "sigma": "1 mm", "every": "1 hr"}]
    aided = scenario_from_dict(doc)
    result = propagate(aided)
    unaided = propagate(_unaided(aided))
    ws = aided.constants.schuler_frequency
    expected = _reset_closed_form(result.times, 2 * sigma**2 * tau_c, ws, every)
    peak = expected.max()
    for name in ("dr_N", "dr_E"):
        got = result.variance[:, result.index(name)]
        assert np.max(np.abs(got - expected)) < 2e-3 * peak, name
        assert unaided.variance[-2, unaided.index(name)] > 2 * got.max()  # it keeps growing without the fixes
    first = _reset_closed_form(np.array([every - 60.0]), 2 * sigma**2 * tau_c, ws, every)[0]
    assert result.variance[:60, result.index("dr_N")].max() <= first * (1 + 2e-3)


# --- long runs: symmetric and PSD to round-off -----------------------------------------------------
def test_frequent_updates_keep_p_symmetric_psd_over_12_hours():
    scenario = _lab(
        [
            {"type": "position", "sigma": "30 m", "every": "60 s"},
            {"type": "heading", "sigma": "10 arcsec", "every": "60 s"},
            {"type": "velocity", "axes": "horizontal", "sigma": "0.01 m/s", "every": "2 min"},
        ]
    )
    result = propagate(scenario)
    d = result.diagnostics
    assert d["method"] == "aided" and d["n_updates"] == 720 + 720 + 360
    assert d["psd"] and d["min_scaled_eigenvalue"] > -1e-12 and d["symmetry_error"] < 1e-14
    assert d["psd_checks"] >= 720 // aided_module.FRAME_CHECK_EVERY  # every so many of the 720 update times
    p = result.covariance
    assert np.array_equal(p, p.T)


def test_a_state_without_variance_touched_by_round_off_is_not_judged_against_it():
    """Zero accelerometer scale factors: the update leaves ±1e-46 on δC_v, which is not a PSD failure."""
    doc = lab_document()
    doc["errors"]["accelerometer"]["scale_factor"] = "0 ppm"
    doc["measurements"] = [{"type": "position", "axes": "horizontal", "sigma": "30 m", "every": "20 min"}]
    result = propagate(scenario_from_dict(doc))
    d = result.diagnostics
    assert d["psd"] and d["min_scaled_eigenvalue"] > -1e-12
    k = result.index("dCv")
    assert np.max(np.abs(result.variance[:, k])) <= ROUND_OFF_VARIANCE  # unexcited, to round-off


@pytest.mark.slow
def test_updates_every_10_s_for_12_hours_stay_psd():
    scenario = _lab([{"type": "position", "sigma": "30 m", "every": "10 s"}])
    d = propagate(scenario).diagnostics
    assert d["n_updates"] == 4320 and d["min_scaled_eigenvalue"] > -1e-12 and d["symmetry_error"] < 1e-14


# --- budgets ----------------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["micron45", "exact"])
def test_aided_budget_closes_on_the_full_run(model):
    from micron_cov import load_scenario

    scenario = load_scenario(FIXES)
    budget = error_budget(scenario, model=model, check=True)
    assert budget.diagnostics["method"] == "aided budget"
    assert budget.closure() < 1e-9
    assert budget.names[-1] == "measurements[0].position" and "measurement" in budget.groups()
    fix = budget.variance[:, -1, 6]
    assert fix[0] == 0.0 and fix[-1] > 0.0  # the fixes' own noise is a share of the position error after them


def test_aided_budget_of_a_constant_is_the_run_with_only_that_constant_under_the_same_gains():
    """With fixed gains the error is linear in each source: zeroing every source but one in the budget
    pass is what a source's row means. Checked on the heading-only case, where one source remains."""
    errors = {"initial": {"psi": ["0 arcsec", "0 arcsec", "3 arcmin"]}}
    scenario = _lab([{"type": "heading", "sigma": "1 arcmin", "every": "1 hr"}], errors, duration="3 hr")
    budget = error_budget(scenario, check=True)
    names = list(budget.names)
    psi_row = budget.variance[:, names.index("initial.psi.D"), 2]
    noise_row = budget.variance[:, names.index("measurements[0].heading"), 2]
    assert np.allclose(psi_row + noise_row, budget.full[:, 2], rtol=1e-12, atol=0)


# --- Monte Carlo of the filter -------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("model", ["micron45", "exact"])
def test_monte_carlo_of_the_optimal_filter_matches_the_covariance(model):
    from micron_cov import load_scenario
    from micron_cov.analysis.montecarlo import monte_carlo

    doc = copy.deepcopy(load_scenario(FIXES).document)
    doc["time"]["duration"] = "3 hr"
    doc["measurements"] = [
        {"type": "position", "sigma": ["100 ft", "100 ft", "50 ft"], "every": "30 min"},
        {"type": "velocity", "sigma": "0.05 ft/s", "every": "45 min"},
    ]
    scenario = scenario_from_dict(doc, base_dir=FIXES.parent)
    mc = monte_carlo(scenario, 2000, seed=21, model=model)
    names = [s.name for s in mc.states][:9]
    level = mc.familywise_level(1e-3, names)
    inside = mc.inside(level, names)
    assert inside.all(), f"{np.count_nonzero(~inside)} points outside the band"
    # without the corrections the samples would spread as the unaided run does
    unaided = propagate(_unaided(scenario), model=model)
    assert np.all(mc.rms[-1, 6:8] < 0.5 * unaided.rms[-1, 6:8])


# --- the command line --------------------------------------------------------------------------
@pytest.mark.slow
def test_propagate_writes_updates_csv_and_marks_the_plot(tmp_path):
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["propagate", str(FIXES), "-o", str(out), "--plot", "-q"])
    assert res.exit_code == 0, res.output
    with open(out / "updates.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t [s]", "type", "position_N [nm]", "position_E [nm]", "position_D [ft]"]  # dr_D's unit
    assert [float(r[0]) for r in rows[1:]] == [3600.0 * k for k in range(1, 13)]
    assert all(r[1] == "position" and all(float(x) > 0 for x in r[2:]) for r in rows[1:])
    with open(out / "rms.csv") as fh:
        table = list(csv.reader(fh))
    header, data = table[0], np.array(table[1:], float)
    k = int(np.flatnonzero(data[:, 0] == 3600.0)[0])
    j = header.index("dr_N [nm]")
    assert data[k, j] < 0.1 * data[k - 1, j]  # the row at the fix is the posterior
    assert (out / "rms.png").stat().st_size > 0


def test_plot_marks_every_update_time():
    from micron_cov import load_scenario
    from micron_cov.output.plots.rms import UPDATE_LABEL, rms_figure

    result = propagate(load_scenario(FIXES))
    fig = rms_figure(result)
    marks = [c for c in fig.axes[0].collections if c.get_label() == UPDATE_LABEL]
    assert len(marks) == 1 and len(marks[0].get_segments()) == 12
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_budget_command_on_an_aided_scenario(tmp_path):
    out = tmp_path / "b"
    res = CliRunner().invoke(main, ["budget", str(FIXES), "-o", str(out), "-q"])
    assert res.exit_code == 0, res.output
    text = (out / "budget.csv").read_text()
    assert "measurements[0].position,measurement," in text


# --- the compiled two-stage frame (engine/frame_kernel.py) against the numpy path ------------------
def _same_on_either_path(fast, ref, tol=1e-12):
    """Rows, final P, gains and innovation σ of two paths equal: P to ``tol`` of each state's peak."""
    assert _worst(fast.variance, ref.variance) < tol
    peak = np.max(np.abs(ref.variance), axis=0)
    scale = np.sqrt(np.outer(peak, peak))
    assert np.max(np.abs(fast.covariance - ref.covariance) / np.maximum(scale, 1e-300)) < tol
    assert [(u.time, u.index) for u in fast.updates] == [(u.time, u.index) for u in ref.updates]
    sig = max(np.max(np.abs(f.innovation_sigma / d.innovation_sigma - 1)) for f, d in zip(fast.updates, ref.updates))
    assert sig < 1e-12
    for f, d in zip(fast.updates[:: max(1, len(ref.updates) // 50)], ref.updates[:: max(1, len(ref.updates) // 50)]):
        assert np.max(np.abs(f.gain - d.gain)) < 1e-10 * np.max(np.abs(d.gain))


def _on(kernel, scenario, monkeypatch, **options):
    """propagate on one path of the two-stage frame (MICRON_COV_KERNEL)."""
    with monkeypatch.context() as m:
        m.setenv(KERNEL_ENV, kernel)
        return propagate(scenario, **options)


@pytest.mark.slow  # in a fresh clone this test compiles the loop (once: numba's cache keeps it)
def test_the_compiled_frame_is_the_numpy_frame_on_the_aided_lab_case(monkeypatch):
    # the laboratory case with a fix every 10 s for 12 h (4320 updates, benchmarks/aided.py): every
    # row, the final P, every gain and innovation σ, and the PSD diagnostics as reported
    scenario = _lab([{"type": "position", "sigma": "30 m", "every": "10 s"}])
    calls = []
    with monkeypatch.context() as m:
        compiled_run = CompiledFrame.run_stretch
        m.setattr(CompiledFrame, "run_stretch", lambda self, *a: (calls.append(1), compiled_run(self, *a))[1])
        fast = _on("numba", scenario, monkeypatch, snapshots=[21600.0])
    assert calls  # the compiled loop carried the frame
    numpy_run = _on("numpy", scenario, monkeypatch, snapshots=[21600.0])
    assert len(fast.updates) == 4320
    _same_on_either_path(fast, numpy_run)
    p, ref = fast.snapshots[21600.0], numpy_run.snapshots[21600.0]
    peak = np.max(numpy_run.variance, axis=0)
    scale = np.sqrt(np.outer(peak, peak))
    assert np.max(np.abs(p - ref) / scale) < 1e-12
    for key in ("psd", "psd_checks", "n_updates", "n_steps"):
        assert fast.diagnostics[key] == numpy_run.diagnostics[key]
    assert abs(fast.diagnostics["min_scaled_eigenvalue"]) < 1e-12 and fast.diagnostics["symmetry_error"] < 1e-14


def test_the_compiled_frame_carries_the_raw_constants_across_an_attitude_event(monkeypatch):
    # E[y rᵀ] rides in the loop (the D columns of V and cov(θ, r)) and the frame is left before the event
    doc = lab_document()
    doc["time"]["duration"] = "1 hr"
    doc["events"] = [{"at": "30 min", "attitude": {"euler": {"roll": "0 deg", "pitch": "0 deg", "heading": "90 deg"}}}]
    doc["measurements"] = [
        {"type": "position", "sigma": "30 m", "every": "10 s"},
        {"type": "velocity", "sigma": "0.05 m/s", "axes": "horizontal", "every": "30 s"},
    ]
    scenario = scenario_from_dict(doc)
    _same_on_either_path(_on("numba", scenario, monkeypatch), _on("numpy", scenario, monkeypatch))


@pytest.mark.parametrize("entry", ["uncorrelated", "correlated"])
def test_the_compiled_frame_is_the_numpy_frame_on_a_block_system(entry):
    # θ = y_c, or [y_s(0); y_c] when the frame is entered with y_s correlated with the constants
    rng = np.random.default_rng(11)
    n, idx = 12, np.array([0, 3, 4, 7, 9])
    phi, q, P, _, _ = _block_system(rng, n, tuple(idx))
    if entry == "uncorrelated":
        rest = np.setdiff1d(np.arange(n), idx)
        P[np.ix_(idx, rest)] = P[np.ix_(rest, idx)] = 0.0
    H = np.zeros((2, n))
    H[0, 3], H[1, 4] = 1.0, 1.0
    R = np.diag([0.3, 0.5])
    fixed = lambda i, t: (H, R, "position", ("N", "E"))
    steps = [(float(k + 1), (0,) if k % 3 else (), k % 2 == 0) for k in range(40)]
    out = []
    for frame_type in (TwoStageFrame, CompiledFrame):
        records = []
        frame = frame_type(P, None, phi, q, idx, records.extend)
        rows = frame.run(steps, fixed)
        out.append((rows, frame.covariance()[0], records))
    (rows, p, recs), (rows_c, p_c, recs_c) = out
    assert _worst(rows_c, rows) < 1e-12
    assert np.max(np.abs(p_c - p)) < 1e-12 * np.max(np.abs(p))
    assert len(recs_c) == len(recs) == 26
    for a, b in zip(recs, recs_c):
        assert np.allclose(b[4], a[4], rtol=1e-12, atol=0)  # innovation σ
        ga, gb = a[5][0].gain(a[5][1]), b[5][0].gain(b[5][1])
        assert np.max(np.abs(gb - ga)) < 1e-10 * np.max(np.abs(ga))


def test_an_aided_trajectory_run_is_the_same_on_either_path(monkeypatch):
    # a moving vehicle's model varies in time: the frame is not used, both paths push the dense P
    doc = copy.deepcopy(load_scenario(ROOT / "scenarios" / "van_triangle_aided.yaml").document)
    doc["time"]["duration"] = "10 min"
    scenario = scenario_from_dict(doc, base_dir=ROOT / "scenarios")
    fast, ref = _on("numba", scenario, monkeypatch), _on("numpy", scenario, monkeypatch)
    assert len(ref.updates) > 0
    _same_on_either_path(fast, ref)


def test_the_kernel_switch_refuses_a_value_it_does_not_know(monkeypatch):
    monkeypatch.setenv(KERNEL_ENV, "fast")
    with pytest.raises(ArgumentValueError, match="MICRON_COV_KERNEL: expected auto, numba or numpy, got 'fast'"):
        use_compiled(10)
    monkeypatch.setenv(KERNEL_ENV, "auto")
    assert not use_compiled(AMORTISED_UPDATES - 1) and use_compiled(AMORTISED_UPDATES)
    monkeypatch.setenv(KERNEL_ENV, "numpy")
    assert not use_compiled(10**9)


def _short_fixes(tmp_path, model="micron45"):
    """lab_position_fixes.yaml cut to 20 minutes with a fix every 10 s (120 updates), as a file."""
    text = FIXES.read_text().replace("../models/", f"{(ROOT / 'models').as_posix()}/")
    text = text.replace('duration: "12 hr"', 'duration: "20 min"').replace('every: "1 hr"', 'every: "10 s"')
    text = text.replace("model: micron45", f"model: {model}")
    path = tmp_path / "fixes.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("cached", [False, True])
def test_a_first_aided_run_on_the_compiled_frame_says_it_compiles_the_loop(tmp_path, monkeypatch, cached):
    # the CLI's note, as simulate's for its kernels: only where numba's cache lacks the loop
    from micron_cov.engine import frame_kernel

    monkeypatch.setenv(KERNEL_ENV, "numba")
    monkeypatch.setattr(frame_kernel, "frame_kernel_cached", lambda: cached)
    path = _short_fixes(tmp_path)
    res = CliRunner().invoke(main, ["propagate", str(path), "-o", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    assert ("compiling the aided run's loop" in res.output) is not cached, res.output
    quiet = CliRunner().invoke(main, ["propagate", str(path), "-o", str(tmp_path / "q"), "-q"])
    assert quiet.exit_code == 0 and "compiling" not in quiet.output


@pytest.mark.parametrize(
    ("kernel", "model", "said"), [("numba", "micron45", True), ("numpy", "micron45", False), ("numba", "exact", False)]
)
def test_the_compile_note_only_where_the_run_takes_the_compiled_frame(
    tmp_path, monkeypatch, capsys, kernel, model, said
):
    # the numpy path chosen, or a time-varying model (the frame is not used): nothing to compile, no note
    from micron_cov.cli.preflight import note_first_compile
    from micron_cov.engine import frame_kernel

    monkeypatch.setenv(KERNEL_ENV, kernel)
    monkeypatch.setattr(frame_kernel, "frame_kernel_cached", lambda: False)
    note_first_compile(load_scenario(_short_fixes(tmp_path, model)), None, False)
    assert ("compiling the aided run's loop" in capsys.readouterr().err) is said


def test_the_cache_check_finds_the_loop_once_it_is_compiled(tmp_path, monkeypatch):
    # numba writes the loop's index file where frame_kernel_cached looks, no older than the source
    from micron_cov.engine.frame_kernel import frame_kernel_cached

    monkeypatch.setenv(KERNEL_ENV, "numba")
    propagate(load_scenario(_short_fixes(tmp_path)))  # compiles the loop, or loads it
    assert frame_kernel_cached()
