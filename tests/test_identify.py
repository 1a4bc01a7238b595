"""identify: the error sources estimated from runs made from the model.

Synthetic runs come from the linear model itself (:func:`synthetic_values`):
the 29 raw constants injected (drawn from the scenario's σ, so that the
posterior is exactly Gaussian around them), the Markov part sampled with
the exact discrete noise of each step and a white measurement noise.
Statistical assertions use fixed seeds; each states its false-alarm rate
(the probability that a correct implementation fails with a fresh seed).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from micron_cov import load_scenario
from micron_cov.analysis import identify as idn
from micron_cov.cli import main
from micron_cov.frames import euler_to_dcm
from micron_cov.output.identify_files import run_attitude, scenario_of_run
from micron_cov.scenario.loader import scenario_from_dict
from micron_cov.scenario.run_file import RunRecord, read_run, write_run
from micron_cov.sources import N_REPORT_MARKOV, markov_sources

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"
STATES = ("dv_N", "dv_E", "dv_D", "dr_N", "dr_E", "dr_D")
HOURS = 6.0
G = 9.80665


@pytest.fixture(scope="module")
def lab():
    return load_scenario(LAB)


def level_run(scenario, heading_deg=0.0, hours=HOURS, states=STATES):
    """The RunModel of a level-case run at a heading, sampled every 60 s."""
    sc = idn.run_scenario(scenario, hours * 3600.0, 60.0, C_ML=euler_to_dcm(0.0, 0.0, np.radians(heading_deg)))
    return idn.run_model(sc, sc.output_times(), states, name=f"h{heading_deg:g}")


def information_of(rms):
    """The identification of runs from their models alone (zero data: only J matters)."""
    rows = []
    for rm in rms:
        a, w = idn.whiten(rm, np.zeros(rm.d.shape[:2]), idn.measurement_variances(rm.states))
        rows.append((a, w, rm.name))
    return idn.solve(rows, rms[0].prior)


def binomial_band(n, p, false_alarm):
    """Two-sided band of a binomial count with the given false-alarm rate."""
    from scipy.stats import binom

    return binom.ppf(0.5 * false_alarm, n, p), binom.isf(0.5 * false_alarm, n, p)


# --- recovery within the reported σ ---------------------------------------------------------


@pytest.mark.slow
def test_observable_sources_recovered_within_their_sigma_68_percent_of_the_time(lab):
    """Over 300 seeds each observable source lies within its posterior 1σ about 68.27 % of the time.

    Two level runs at headings 0° and 90°: the instrument constants shared, each run with its own
    initial errors. The injected constants are drawn from the prior, so ``(r̂ − r)/σ`` is exactly
    N(0, 1) for every parameter when the estimate and σ are right. Per parameter the count inside
    1σ is binomial; the band has a family-wise false-alarm rate of 1e-3 over the parameters
    (Bonferroni). A σ off by 20 % moves the coverage to 58 % or 76 % and fails.
    """
    rms = [level_run(lab, 0.0), level_run(lab, 90.0)]
    seeds, rng = 300, np.random.default_rng(20261216)
    columns, names, source, run = idn.parameter_layout([rm.name for rm in rms])
    truth = np.zeros((len(names), seeds))
    shared = rms[0].prior[:, None] * rng.standard_normal((29, seeds))
    rows = []
    for rm, col in zip(rms, columns):
        r_true = shared.copy()
        r_true[idn.PER_RUN] = rm.prior[idn.PER_RUN, None] * rng.standard_normal((idn.PER_RUN.size, seeds))
        truth[col] = r_true
        r_var = idn.measurement_variances(rm.states)
        y = idn.synthetic_values(rm, r_true, r_var, rng)
        rows.append(idn.whiten(rm, y, r_var))
    hits, z_all, chi2 = None, [], []
    for k in range(seeds):
        res = idn.solve([(a, w[:, k], rm.name) for (a, w), rm in zip(rows, rms)], rms[0].prior)
        obs = res.observable
        z = (res.estimate - truth[:, k])[obs] / res.sigma[obs]
        hits = (np.abs(z) <= 1.0).astype(int) if hits is None else hits + (np.abs(z) <= 1.0)
        z_all.append(z)
        chi2.append(res.chi2)
    assert res.names == names and obs.sum() >= 20
    lo, hi = binomial_band(seeds, 0.6827, 1e-3 / obs.sum())
    assert np.all((hits >= lo) & (hits <= hi)), (hits, lo, hi)
    # pooled: the mean square of the normalised errors is 1 (sources correlated: a loose 4-sigma band)
    z_all = np.array(z_all)
    assert abs((z_all**2).mean() - 1.0) < 4.0 * np.sqrt(2.0 / seeds), (z_all**2).mean()
    # the chi-square of runs that follow the model: mean = dof within 4 standard errors (false alarm 6e-5)
    dof = res.dof
    assert abs(np.mean(chi2) - dof) < 4.0 * np.sqrt(2.0 * dof / seeds), (np.mean(chi2), dof)


def test_estimates_recover_injected_constants_of_one_draw(lab):
    """One draw: every observable constant within 4 posterior σ (false alarm about 6e-5 per source)."""
    rm = level_run(lab, 0.0)
    rng = np.random.default_rng(7)
    r = rm.prior * rng.standard_normal(29)
    r_var = idn.measurement_variances(rm.states)
    a, w = idn.whiten(rm, idn.synthetic_values(rm, r, r_var, rng), r_var)
    res = idn.solve([(a, w, "run")], rm.prior)
    obs = res.observable
    assert np.all(np.abs(res.estimate - r)[obs] <= 4.0 * res.sigma[obs])
    assert np.all(res.sigma <= rm.prior * (1 + 1e-9))  # data never widen the prior
    assert res.explained()


# --- what the runs cannot separate ----------------------------------------------------------


def test_at_rest_north_bias_and_east_tilt_are_the_unseparated_pair(lab):
    """At rest ``δv̇_N = g ψ_E + ∇_N``: the combination ∇_N = −g ψ_E is what the Gramian leaves unresolved.

    In prior units its information is below the threshold and it lies in the span of the reported
    combinations, while the opposite combination ∇_N = +g ψ_E is determined a hundred times better.
    """
    res = information_of([level_run(lab, 0.0)])
    jt = res.prior[:, None] * res.information * res.prior[None, :]
    i, j = res.names.index("initial.psi.E"), res.names.index("accelerometer.bias.x")  # level case: x is north

    def unit(sign):
        d = np.zeros(29)
        d[i], d[j] = 1.0, sign * G
        u = d / np.where(res.prior > 0, res.prior, 1.0)
        return u / np.linalg.norm(u)

    pair, other = unit(-1.0), unit(+1.0)
    assert pair @ jt @ pair < res.threshold
    assert other @ jt @ other > 100 * res.threshold
    unresolved = np.array([v for v, lam in zip(res.eigenvectors.T, res.eigenvalues) if lam < res.threshold]).T
    assert len(res.combinations()) == unresolved.shape[1]
    assert np.linalg.norm(unresolved.T @ pair) > 0.99
    assert abs(res.correlation[i, j]) > 0.2  # the posterior ties the two


@pytest.fixture(scope="module")
def one_run(lab):
    """The identification of one level run at heading 0 (its information alone): 12 directions it does not see."""
    return information_of([level_run(lab, 0.0)])


def prior_unit_information(res):
    return res.prior[:, None] * res.information * res.prior[None, :]


def with_eigenbasis(res, lam, vec):
    """The identification with another eigendecomposition (what another BLAS kernel hands back)."""
    from dataclasses import replace

    return replace(res, eigenvalues=lam, eigenvectors=vec)


def test_at_rest_north_bias_and_east_tilt_are_one_canonical_combination(one_run):
    """The unresolved pair ∇_N = −g ψ_E is one printed combination: led by the north bias, the east tilt beside it.

    In the canonical basis the combination led by ``accelerometer.bias.x`` names the tilt and nothing
    else, and its weights in SI units are in the ratio of δv̇_N = g ψ_E + ∇_N: ∇_N / ψ_E = −g to 1e-6.
    """
    res = one_run
    i, j = res.names.index("initial.psi.E"), res.names.index("accelerometer.bias.x")
    combo = next(c for c in res.combinations() if c["leading"] == "accelerometer.bias.x")
    assert combo["below_round_off"] and combo["eigenvalue"] == 0.0 and combo["posterior_ratio"] == 1.0
    assert [n for n, _ in combo["terms"]] == ["accelerometer.bias.x", "initial.psi.E"]
    v = combo["vector"]
    assert v[j] * res.prior[j] / (v[i] * res.prior[i]) == pytest.approx(-G, rel=1e-6)


def test_unresolved_combinations_are_unit_null_vectors_spanning_the_null_space(one_run):
    """Every combination below round-off is a unit vector with J̃ v ≈ 0; together they span the null space.

    J̃ is the prior-unit information; ``|J̃ v|`` is held to the round-off tolerance (5e-7 here against
    a largest eigenvalue of 2e5), and the projector of the canonical basis equals that of the
    eigenvectors with eigenvalue below it to 1e-10. Each combination leads with its own source, has
    weight 0 on the others' leading sources and a positive leading weight; they come in the order
    of their leading sources. A combination of a distinct eigenvalue is that eigenvector.
    """
    res = one_run
    jt = prior_unit_information(res)
    combos = res.combinations()
    null = [c for c in combos if c["below_round_off"]]
    assert len(null) == 12 and len(combos) == 14 and combos[:12] == null
    tol = res.round_off
    assert 0 < tol < 1e-11 * res.eigenvalues[-1]
    basis = np.array([c["vector"] for c in null]).T
    assert np.allclose(np.linalg.norm(basis, axis=0), 1.0, rtol=0, atol=1e-12)
    assert np.all(np.linalg.norm(jt @ basis, axis=0) <= tol)
    eig = res.eigenvectors[:, res.eigenvalues <= tol]
    assert eig.shape[1] == 12
    assert np.abs(basis @ np.linalg.pinv(basis) - eig @ eig.T).max() < 1e-10
    lead = [res.names.index(c["leading"]) for c in null]
    assert lead == sorted(set(lead))
    assert np.all(basis[lead, np.arange(12)] > 0)
    off = basis[lead].copy()
    np.fill_diagonal(off, 0.0)
    assert np.abs(off).max() < 1e-12
    for c in combos[12:]:
        k = int(np.argmin(np.abs(res.eigenvalues - c["eigenvalue"])))
        assert c["eigenvalue"] == pytest.approx(res.eigenvalues[k], rel=1e-12) and c["eigenvalue"] > tol
        assert abs(res.eigenvectors[:, k] @ c["vector"]) == pytest.approx(1.0, abs=1e-12)
        assert c["posterior_ratio"] == pytest.approx(1.0 / np.sqrt(1.0 + res.eigenvalues[k]), rel=1e-12)


def test_printed_combinations_do_not_depend_on_the_eigenbasis_round_off_picks(one_run):
    """Another eigenbasis of the same null space, or J̃ off by round-off, prints the same lines.

    What another BLAS kernel does: the 12 eigenvalues of the null space come out in another order
    and sign, their eigenvectors in another basis of it. Here (a) the null space's eigenvectors are
    turned by random rotations, their eigenvalues permuted and negated, and (b) J̃ is perturbed by
    symmetric noise of 10 ε λ_max and decomposed again; the printed lines stay what they were, and
    no eigenvalue is printed as a negative number.
    """
    from micron_cov.output.identify_files import combination_lines

    res = one_run
    printed = combination_lines(res, top=20)
    assert not any("λ = -" in line for line in printed) and sum(line.startswith("  λ ≈ 0  ") for line in printed) == 12
    rng = np.random.default_rng(18)
    est = np.flatnonzero(res.prior > 0)
    null = np.flatnonzero(np.abs(res.eigenvalues) < 1e-11 * res.eigenvalues[-1])
    assert null.size == 12
    jt = prior_unit_information(res)[np.ix_(est, est)]
    for _ in range(3):
        lam, vec = res.eigenvalues.copy(), res.eigenvectors.copy()
        turn = np.linalg.qr(rng.standard_normal((null.size, null.size)))[0]
        vec[:, null] = vec[:, null] @ turn
        lam[null] = -rng.permutation(lam[null])
        assert combination_lines(with_eigenbasis(res, lam, vec), top=20) == printed
        noise = rng.standard_normal(jt.shape)
        lam, v_est = np.linalg.eigh(jt + 10 * np.finfo(float).eps * res.eigenvalues[-1] * 0.5 * (noise + noise.T))
        vec = np.zeros_like(res.eigenvectors)
        vec[est] = v_est
        assert combination_lines(with_eigenbasis(res, lam, vec), top=20) == printed


def test_canonical_basis_is_fixed_by_the_subspace_ties_to_the_first_source():
    """canonical_basis: the same vectors from any basis of a subspace; an exact tie goes to the first parameter.

    The subspace of ``e0 − e1``, ``e2 − e3`` and ``e4 + e5 + e6`` has equal weights on 0 and 1 (and on 2
    and 3): the pivots are 0, 2 and 4 and the vectors ``(e0 − e1)/√2``, ``(e2 − e3)/√2`` and
    ``(e4 + e5 + e6)/√3`` whatever basis, rotation or 1e-13 round-off it is given in.
    """
    n = 8
    e = np.eye(n)
    span = np.array([e[0] - e[1], e[2] - e[3], e[4] + e[5] + e[6]]).T
    expected = span / np.linalg.norm(span, axis=0)
    rng = np.random.default_rng(3)
    for _ in range(5):
        given = span @ rng.standard_normal((3, 3)) + 1e-13 * rng.standard_normal((n, 3))
        basis, pivots = idn.canonical_basis(given)
        assert pivots.tolist() == [0, 2, 4]
        assert np.abs(basis - expected).max() < 1e-11


def test_runs_at_several_attitudes_separate_more(lab):
    """Runs at more headings: the shared constants' σ no larger, drifts and biases smaller, fewer unresolved.

    Each run has its own initial errors, so more runs add parameters, yet the number of
    combinations left unresolved falls (14 → 12 → 11 for 1, 2 and 4 headings).
    """
    sets = [information_of([level_run(lab, h) for h in hs]) for hs in ((0.0,), (0.0, 90.0), (0.0, 90.0, 180.0, 270.0))]
    shared = [np.flatnonzero(r.run == -1) for r in sets]
    for before, after, sb, sa in zip(sets, sets[1:], shared, shared[1:]):
        by_name = {before.names[i]: before.sigma[i] for i in sb}
        for i in sa:
            assert after.sigma[i] <= by_name[after.names[i]] * (1 + 1e-9), after.names[i]
        assert len(after.combinations()) < len(before.combinations())
    for name in ("accelerometer.bias.y", "mesg1.bias_drift.x", "mesg1.bias_drift.z"):
        one, four = (r.sigma[r.names.index(name)] for r in (sets[0], sets[2]))
        assert four < 0.8 * one, name


def test_attitude_event_in_one_run_separates_more(lab):
    """The heading change of lab_anaheim_heading_change within one 12-hr run: fewer unresolved combinations,
    the accelerometer bias and the east tilt better separated than in the run without it."""
    turned = load_scenario(ROOT / "scenarios" / "lab_anaheim_heading_change.yaml")
    plain = idn.run_scenario(lab, 12 * 3600.0, 60.0)
    event = idn.run_scenario(turned, 12 * 3600.0, 60.0)
    assert len(event.events) == 1 and not plain.events
    a = information_of([idn.run_model(plain, plain.output_times(), STATES)])
    b = information_of([idn.run_model(event, event.output_times(), STATES)])
    assert len(b.combinations()) < len(a.combinations())
    for name in ("accelerometer.bias.x", "accelerometer.scale_factor.z", "initial.psi.E"):
        k = a.names.index(name)
        assert b.sigma[k] < 0.9 * a.sigma[k], name


# --- the chi-square test and the smoother ---------------------------------------------------


def test_chi_square_reports_a_run_the_model_cannot_explain(lab):
    """A velocity error the model has no source for (a 0.05 ft/s sinusoid of 3 hr period) fails the test."""
    rm = level_run(lab, 0.0)
    rng = np.random.default_rng(3)
    r_var = idn.measurement_variances(rm.states)
    y = idn.synthetic_values(rm, rm.prior * rng.standard_normal(29), r_var, rng)
    a, w = idn.whiten(rm, y, r_var)
    assert idn.solve([(a, w, "good")], rm.prior).explained()
    bad = y.copy()
    bad[:, 0] += 0.05 * 0.3048 * np.sin(2 * np.pi * rm.times / 10800.0)
    a, w = idn.whiten(rm, bad, r_var)
    res = idn.solve([(a, w, "bad")], rm.prior)
    assert not res.explained()
    assert res.p_value() < 1e-6


def test_chi_square_is_two_sided_a_model_that_overstates_the_noise_is_reported(lab):
    """Runs whose measurement noise is a third of what the model says fit too well: the lower tail flags it."""
    rm = level_run(lab, 0.0)
    rng = np.random.default_rng(5)
    r_var = idn.measurement_variances(rm.states)
    y = idn.synthetic_values(rm, rm.prior * rng.standard_normal(29), r_var / 9.0, rng)
    a, w = idn.whiten(rm, y, r_var)
    res = idn.solve([(a, w, "quiet")], rm.prior)
    assert res.verdict() == "overstated" and not res.explained()
    assert res.p_value_low() < 1e-6 and res.p_value() > 0.5
    a, w = idn.whiten(rm, idn.synthetic_values(rm, rm.prior * rng.standard_normal(29), r_var, rng), r_var)
    assert idn.solve([(a, w, "true")], rm.prior).verdict() == "explained"


def test_smoother_follows_the_markov_sources(lab):
    """Over 40 seeds the RTS smoother's errors on the sampled Markov sources, in its own σ, have unit RMS.

    The band (±20 %) is about five standard errors of a mean square of 40 × 361 correlated samples.
    """
    rm = level_run(lab, 0.0)
    seeds, rng = 40, np.random.default_rng(11)
    r = rm.prior[:, None] * rng.standard_normal((29, seeds))
    r_var = idn.measurement_variances(rm.states)
    y, truth = idn.synthetic_values(rm, r, r_var, rng, with_markov=True)
    _, _, hist = idn.whiten(rm, y, r_var, keep=True)
    mean, sigma = idn.smooth_history(rm, hist, np.vstack([-r, np.eye(seeds)]))
    z = (mean - truth) / sigma[:, :, None]
    assert np.all(np.abs(np.sqrt((z**2).mean(axis=(0, 2))) - 1.0) < 0.2)
    one, one_sigma = idn.smooth_markov(rm, y[:, :, 0], r_var, r[:, 0])
    assert np.allclose(one, mean[:, :, 0], rtol=1e-9, atol=1e-12 * np.abs(mean).max())
    assert np.allclose(one_sigma, sigma)
    prior = np.array([s.sigma for s in markov_sources(lab)[:N_REPORT_MARKOV]])  # the report's Markov sources
    assert np.all(sigma[-1] < prior)  # the runs resolve every Markov source somewhat


def test_identified_level_is_rms_given_the_runs(lab):
    """The identified σ is √(estimate² + posterior σ²), at most √(estimate² + prior σ²)."""
    res = information_of([level_run(lab, 0.0)])
    res.estimate[:] = np.linspace(0, 1, 29) * res.prior
    level = idn.identified_sigma(res)
    assert np.allclose(level, np.hypot(res.estimate, res.sigma))
    assert np.all(level <= np.hypot(res.estimate, res.prior) * (1 + 1e-12))


def test_run_off_the_grid_is_named(lab):
    sc = idn.run_scenario(lab, 3600.0, 60.0)
    times = sc.output_times().copy()
    times[5] += 7.0
    with pytest.raises(idn.ScenarioError, match=r"run: row 6"):
        idn.run_model(sc, times, STATES)


# --- run-file metadata ------------------------------------------------------------------------


def test_run_attitude_text():
    assert np.allclose(run_attitude("level", "f"), np.eye(3))
    assert np.allclose(run_attitude("heading 90 deg", "f"), euler_to_dcm(0, 0, np.pi / 2))
    assert np.allclose(
        run_attitude("roll 1 deg pitch 2 deg heading 30 deg", "f"), euler_to_dcm(*np.radians([1, 2, 30]))
    )
    for bad in ("north up", "heading 90", "heading 90 deg heading 10 deg", "heading 90 deg and more"):
        with pytest.raises(idn.ScenarioError, match="attitude"):
            run_attitude(bad, "f")


def test_scenario_of_run_takes_site_attitude_and_duration(lab):
    times = np.arange(0.0, 7201.0, 120.0)
    rec = RunRecord(
        "r",
        times,
        ("dr_N",),
        np.zeros((times.size, 1)),
        {"latitude": np.radians(45.0), "attitude": "heading 90 deg", "duration": 7200.0},
    )
    sc = scenario_of_run(lab, rec)
    assert sc.duration == 7200.0 and sc.output_step == 120.0
    assert np.isclose(sc.latitude, np.radians(45.0))
    assert np.allclose(sc.C_ML, euler_to_dcm(0, 0, np.pi / 2))
    assert sc.errors["accelerometer.bias"][0] == lab.errors["accelerometer.bias"][0]


# --- the command ------------------------------------------------------------------------------


def write_runs(directory, scenario, headings, seed=5, hours=2.0):
    rng = np.random.default_rng(seed)
    r = None
    paths = []
    for h in headings:
        rm = level_run(scenario, h, hours)
        r = rm.prior * rng.standard_normal(29) if r is None else r
        y = idn.synthetic_values(rm, r, idn.measurement_variances(rm.states), rng)
        meta = {"type": "lab_stationary", "attitude": f"heading {h:g} deg", "duration": hours * 3600.0}
        path = Path(directory) / f"run_{h:03.0f}.csv"
        write_run(path, RunRecord(path.stem, rm.times, rm.states, y, meta), units={"t": "hr", "dr": "ft", "dv": "ft/s"})
        paths.append(str(path))
    return paths


def test_cli_writes_estimates_and_an_identified_scenario_propagate_runs(lab, tmp_path):
    runs = write_runs(tmp_path, lab, (0.0, 90.0))
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["identify", str(LAB), *runs, "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert "chi-square:" in res.output and "the model explains the runs" in res.output
    assert "combinations the runs cannot separate" in res.output
    for name in ("estimates.csv", "correlations.csv", "summary.json", "identified.yaml"):
        assert (out / name).is_file()
    lines = (out / "estimates.csv").read_text().splitlines()
    assert lines[0] == "source,run,kind,unit,prior_sigma,estimate,posterior_sigma,rms_given_runs,observable"
    assert len(lines) == 1 + 20 + 2 * 9 + 6  # shared constants, each run's initial errors, Markov sources
    corr = np.loadtxt(out / "correlations.csv", delimiter=",", skiprows=1, usecols=range(1, 39))
    assert np.allclose(np.diag(corr)[np.diag(corr) != 0], 1.0) and np.allclose(corr, corr.T)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["chi2"]["dof"] == 2 * 121 * 6 and summary["chi2"]["explained"]
    # the null space printed as such, its dimension, tolerance and gap in summary.json, no negative λ
    unresolved, null = summary["unresolved"], summary["null_space"]
    assert null["dimension"] == sum(u["below_round_off"] for u in unresolved) > 0
    assert all(u["eigenvalue"] == 0.0 for u in unresolved[: null["dimension"]])
    assert all(u["eigenvalue"] > null["round_off"] for u in unresolved[null["dimension"] :])
    assert null["dimension"] == 9 and null["next_eigenvalue"] > 5 * null["round_off"] > 0  # 2.9e-6 against 4.1e-7
    assert "λ = -" not in res.output and "  λ ≈ 0  " in res.output
    ident = load_scenario(out / "identified.yaml")
    est = [row.split(",") for row in lines[1:]]
    bias = next(r for r in est if r[0] == "accelerometer.bias.y")
    assert np.isclose(ident.errors["accelerometer.bias"][1] / 9.80665e-6, float(bias[7]), rtol=1e-9)
    pos = [float(r[7]) for r in est if r[0] == "initial.position.N"]  # one per run: pooled as an RMS
    assert len(pos) == 2
    assert np.isclose(ident.errors["initial.position"][0] / 0.3048, np.sqrt(np.mean(np.square(pos))), rtol=1e-9)
    prop = CliRunner().invoke(main, ["propagate", str(out / "identified.yaml"), "-o", str(tmp_path / "p")])
    assert prop.exit_code == 0, prop.output
    assert (tmp_path / "p" / "rms.csv").is_file()


def test_cli_bad_run_is_one_line_and_writes_nothing(lab, tmp_path):
    runs = write_runs(tmp_path, lab, (0.0,))
    text = Path(runs[0]).read_text().replace("# attitude: heading 0 deg", "# attitude: sideways")
    bad = tmp_path / "bad.csv"
    bad.write_text(text)
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["identify", str(LAB), str(bad), "-o", str(out)])
    assert res.exit_code == 2
    assert "bad: attitude" in res.output and "Traceback" not in res.output
    assert not out.exists()
    res = CliRunner().invoke(main, ["identify", str(LAB), runs[0], "--noise", "dr=-1 ft", "-o", str(out)])
    assert res.exit_code == 2 and "--noise dr" in res.output
    assert not out.exists()


def test_written_run_reads_back_on_the_grid(lab, tmp_path):
    """A run written in hours (12 digits) still lands on the 60 s grid."""
    path = write_runs(tmp_path, lab, (0.0,), hours=12.0)[0]
    rec = read_run(path)
    sc = scenario_of_run(lab, rec)
    rm = idn.run_model(sc, rec.times, rec.states)
    assert rm.d.shape == (721, 6, 29)


def test_cli_refuses_a_moving_scenario_and_a_run_off_the_grid(lab, tmp_path):
    runs = write_runs(tmp_path, lab, (0.0,))
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["identify", str(ROOT / "scenarios" / "flight_4h.yaml"), runs[0], "-o", str(out)])
    assert res.exit_code == 2 and "trajectory" in res.output and not out.exists()
    rec = read_run(runs[0])
    shifted = RunRecord(
        "shifted", rec.times + 30.0, rec.states, rec.values, dict(rec.meta, duration=rec.times[-1] + 30.0)
    )
    write_run(tmp_path / "shifted.csv", shifted)
    res = CliRunner().invoke(main, ["identify", str(LAB), str(tmp_path / "shifted.csv"), "-o", str(out)])
    assert res.exit_code == 2 and "shifted: row" in res.output and "grid" in res.output
    assert not out.exists()


def test_filter_whitening_is_exact_generalised_least_squares(lab):
    """On a 1-hr run with an attitude event the estimate, covariance and χ² equal those of the dense
    generalised least squares with the Markov covariance of every pair of times formed explicitly."""
    turned = load_scenario(ROOT / "scenarios" / "lab_anaheim_heading_change.yaml")
    doc = dict(turned.document, events=[dict(turned.document["events"][0], at="30 min")])
    from micron_cov.scenario.loader import scenario_from_dict

    sc = idn.run_scenario(scenario_from_dict(doc), 3600.0, 120.0)
    rm = idn.run_model(sc, sc.output_times(), STATES)
    r_var = idn.measurement_variances(rm.states)
    rng = np.random.default_rng(2)
    y = idn.synthetic_values(rm, rm.prior * rng.standard_normal(29), r_var, rng)
    # the Markov part's covariance at each measurement and the transitions between measurements
    s = rm.c.shape[1]
    p, acc, cov_at, trans = rm.m0.copy(), np.eye(s), [], []
    for item in rm.steps:
        if item[0] == "measure":
            cov_at.append(p.copy())
            trans.append(acc)
            acc = np.eye(s)
        else:
            p = item[1] @ p @ item[1].T + (item[2] if item[0] == "step" else 0.0)
            acc = item[1] @ acc
    n_t, m = y.shape
    sigma = np.zeros((n_t * m, n_t * m))
    for i in range(n_t):
        phi = np.eye(s)
        for j in range(i, n_t):
            if j > i:
                phi = trans[j] @ phi
            block = rm.c @ phi @ cov_at[i] @ rm.c.T
            sigma[j * m : (j + 1) * m, i * m : (i + 1) * m] = block
            sigma[i * m : (i + 1) * m, j * m : (j + 1) * m] = block.T
    sigma += np.diag(np.tile(r_var, n_t))
    d = rm.d.reshape(n_t * m, 29)
    yv = y.reshape(-1)
    p_raw = np.diag(rm.prior**2)
    info = np.linalg.inv(p_raw) + d.T @ np.linalg.solve(sigma, d)
    r_dense = np.linalg.solve(info, d.T @ np.linalg.solve(sigma, yv))
    chi2_dense = yv @ np.linalg.solve(sigma + d @ p_raw @ d.T, yv)
    a, w = idn.whiten(rm, y, r_var)
    res = idn.solve([(a, w, "run")], rm.prior)
    assert np.allclose(res.estimate / rm.prior, r_dense / rm.prior, rtol=0, atol=1e-7)
    cov_dense = np.linalg.inv(info)
    assert np.allclose(
        res.covariance / np.outer(rm.prior, rm.prior), cov_dense / np.outer(rm.prior, rm.prior), rtol=0, atol=1e-7
    )
    assert np.isclose(res.chi2, chi2_dense, rtol=1e-8)


def test_a_combination_spread_thinly_names_its_largest_terms(lab):
    """A null direction with no weight of 0.2 (spread over many runs' initial errors) is not an empty line."""
    rm = level_run(lab, 0.0, hours=1.0)
    rng = np.random.default_rng(2)
    r_var = idn.measurement_variances(rm.states)
    a, w = idn.whiten(rm, idn.synthetic_values(rm, rm.prior * rng.standard_normal(29), r_var, rng), r_var)
    res = idn.solve([(a, w, "run")], rm.prior)
    est = np.flatnonzero(res.prior > 0)
    n_est = res.eigenvectors.shape[1]
    spread = np.zeros((29, n_est))
    spread[est, 0] = 1.0
    spread[est[1], 0] = -1.08
    spread[est[2], 0] = 1.06
    spread[:, 0] /= np.linalg.norm(spread[:, 0])  # every weight below COMBINATION_WEIGHT
    lam = np.r_[0.0, np.full(n_est - 1, 10.0)]
    combos = with_eigenbasis(res, lam, spread).combinations()
    assert len(combos) == 1
    terms = combos[0]["terms"]
    assert len(terms) == idn.SPREAD_TERMS
    assert [n for n, _ in terms[:2]] == [res.names[est[1]], res.names[est[2]]]
    assert terms[0][1] == pytest.approx(
        1.08 / np.linalg.norm(np.r_[np.ones(est.size - 2), 1.08, 1.06])
    )  # the sign of the largest weight made positive
    assert all(abs(w_) < idn.COMBINATION_WEIGHT for _, w_ in terms)


@pytest.mark.parametrize(
    "break_it, expected",
    [
        (lambda t: t.replace("dr_N [ft]", "dr_N [furlong/fortnight]"), "column 'dr_N [furlong/fortnight]'"),
        (lambda t: t.replace("dv_E [ft/s]", "dv_E [ft]"), "column 'dv_E [ft]': cannot use the unit [ft]"),
        (lambda t: "\n".join(t.splitlines()[:5]) + "\n", "too few rows"),
        (
            lambda t: t.replace("# duration: 2 hr", "# duration: 1 hr"),
            "expected the last time (7200 s) inside the duration",
        ),
        (lambda t: t.replace("\n0,", "\n-0.5,", 1), "expected times from the start of navigation"),
        (lambda t: t.replace("# duration: 2 hr", "# duration: 2 parsec"), "metadata duration"),
    ],
)
def test_cli_bad_run_file_names_the_problem_exit_2_nothing_written(lab, tmp_path, break_it, expected):
    runs = write_runs(tmp_path, lab, (0.0, 90.0))
    bad = Path(runs[1])
    bad.write_text(break_it(bad.read_text()))
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["identify", str(LAB), *runs, "-o", str(out)])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and "run_090" in lines[0] and expected in lines[0], lines
    assert not out.exists()


@pytest.mark.parametrize(
    "noise, expected",
    [
        ("dr=1 parsec", "--noise dr"),
        ("dr=1 ft/s", "--noise dr"),
        ("dr_X=1 ft", "dr_X"),
        ("dr", "--noise"),
    ],
)
def test_cli_bad_noise_is_one_line(lab, tmp_path, noise, expected):
    runs = write_runs(tmp_path, lab, (0.0,))
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["identify", str(LAB), runs[0], "--noise", noise, "-o", str(out)])
    assert res.exit_code == 2 and expected in res.output and "Traceback" not in res.output, res.output
    assert len(res.output.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_a_run_the_model_cannot_explain_is_reported_not_raised(lab, tmp_path):
    """0.05 ft/s of unmodelled velocity error: exit 0, the χ² verdict printed and in summary.json, the files written."""
    runs = write_runs(tmp_path, lab, (0.0, 90.0))
    rec = read_run(runs[1])
    values = rec.values.copy()
    values[:, rec.states.index("dv_N")] += 0.05 * 0.3048 * np.sin(2 * np.pi * rec.times / 3600.0)
    write_run(
        runs[1],
        RunRecord(rec.name, rec.times, rec.states, values, rec.meta),
        units={"t": "hr", "dr": "ft", "dv": "ft/s"},
    )
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["identify", str(LAB), *runs, "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert "the model does NOT explain the runs" in res.output and "largest misfit: run run_090" in res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["chi2"]["explained"] is False and summary["chi2"]["p_value"] < 1e-6
    assert (out / "identified.yaml").is_file()


def imu_noise_lab(lab, arw="0.005 deg/sqrt(hr)", vrw="30 ug/sqrt(Hz)"):
    """The laboratory case with white gyro and accelerometer noise added (a datasheet's ARW, VRW)."""
    doc = dict(lab.document, errors=dict(lab.document["errors"], angle_random_walk=arw, velocity_random_walk=vrw))
    return scenario_from_dict(doc, source=lab.source)


def test_white_imu_noise_enters_the_noise_model_and_the_constants_keep_their_statistics(lab):
    """A 2-h level run with ARW 0.005 deg/√hr and VRW 30 µg/√Hz (the VRW alone gives 0.06 ft/s
    of velocity error after 1 h, 6 times the default 0.01 ft/s measurement noise).

    Identify takes the white noises as known process noise: with them in the filter's Q, the
    normalised errors ``(r̂ − r)/σ`` of the observable constants over 40 draws have unit mean
    square and χ² has mean dof (the prior-drawn constants make both exact); the same data
    whitened by the model without the noise miss by far (χ² about twice dof), so the test
    fails if identify dropped the noise. Bands: 4 standard errors of each mean (false alarm
    about 1e-4 each; sources correlated, so the z² band is loose).
    """
    noisy = imu_noise_lab(lab)
    sc = idn.run_scenario(noisy, 2 * 3600.0, 60.0)
    rm = idn.run_model(sc, sc.output_times(), STATES)
    quiet = idn.run_scenario(lab, 2 * 3600.0, 60.0)
    rm0 = idn.run_model(quiet, quiet.output_times(), STATES)
    assert np.array_equal(rm.d, rm0.d)  # white noise adds no constant: Ψ is the same
    seeds, rng = 40, np.random.default_rng(20260507)
    r = rm.prior[:, None] * rng.standard_normal((29, seeds))
    r_var = idn.measurement_variances(rm.states)
    y = idn.synthetic_values(rm, r, r_var, rng)
    (a, w), (a0, w0) = idn.whiten(rm, y, r_var), idn.whiten(rm0, y, r_var)
    z, chi2, chi2_without = [], [], []
    for k in range(seeds):
        res = idn.solve([(a, w[:, k], "run")], rm.prior)
        obs = res.observable
        z.append((res.estimate - r[:, k])[obs] / res.sigma[obs])
        chi2.append(res.chi2)
        chi2_without.append(idn.solve([(a0, w0[:, k], "run")], rm.prior).chi2)
    z = np.concatenate(z)
    assert obs.sum() >= 10
    assert abs((z**2).mean() - 1.0) < 4.0 * np.sqrt(2.0 / z.size), (z**2).mean()
    dof = res.dof
    assert abs(np.mean(chi2) - dof) < 4.0 * np.sqrt(2.0 * dof / seeds), (np.mean(chi2), dof)
    assert np.mean(chi2_without) > 1.5 * dof, (np.mean(chi2_without), dof)


def test_imu_noise_scenario_runs_through_identify_and_keeps_its_levels(lab, tmp_path):
    """The shipped IMU-noise scenario (ARW, VRW, both bias instabilities) identifies from a run
    of the laboratory case: exit 0, the known noises named, the identified scenario keeping
    their levels unchanged (they are not estimated) and loading again."""
    runs = write_runs(tmp_path, lab, (0.0,))
    out = tmp_path / "out"
    imu_file = ROOT / "scenarios" / "lab_anaheim_imu_noise.yaml"
    res = CliRunner().invoke(main, ["identify", str(imu_file), runs[0], "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert (
        "known noise, not estimated: angle_random_walk, velocity_random_walk, bias_instability.gyro, "
        "bias_instability.accelerometer" in res.output
    )
    given = load_scenario(imu_file)
    back = load_scenario(out / "identified.yaml")
    for key in ("angle_random_walk", "velocity_random_walk", "bias_instability.gyro"):
        assert np.allclose(back.errors[key], given.errors[key], rtol=1e-9), key


def test_a_bias_instability_beside_the_random_drift_is_known_noise_and_the_drift_is_smoothed(lab, tmp_path):
    """The gyro bias instability on its own states ε_bi beside the random drift: identify names it
    as known noise, keeps its level, and still smooths the random drift (its prior σ)."""
    text = (ROOT / "scenarios" / "lab_anaheim_imu_noise.yaml").read_text(encoding="utf-8")
    text = text.replace("../models/", f"{ROOT / 'models'}/").replace(
        "  angle_random_walk:",
        '  random_drift: {sigma: "0.003 deg/hr", correlation_time: "2 hr"}\n  angle_random_walk:',
    )
    path = tmp_path / "both.yaml"
    path.write_text(text, encoding="utf-8")
    runs = write_runs(tmp_path, lab, (0.0,))
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["identify", str(path), runs[0], "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert "bias_instability.gyro" in res.output.split("known noise, not estimated:")[1].splitlines()[0]
    back = load_scenario(out / "identified.yaml")
    given = load_scenario(path)
    assert np.allclose(back.errors["bias_instability.gyro"], given.errors["bias_instability.gyro"], rtol=1e-9)
    assert np.all(back.errors["random_drift"] > 0)
