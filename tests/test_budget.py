"""Error budgets: one pass against the full run, against single-source runs, across events."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import make_scenario
from lab import lab_scenario

from micron_cov import sources as src
from micron_cov.analysis.budget import error_budget, markov_stack_diagonals
from micron_cov.analysis.propagate import propagate
from micron_cov.engine.factored import doubling_m
from micron_cov.frames import euler_to_dcm
from micron_cov.units import ARCSEC, DEG_PER_HR

#: Round-off floor of a contribution, relative to the state's total peak variance:
#: the only= runs take Φ from a different exponential (no Markov noise), whose
#: ~1e-16 entries give "zero" states variances of order 1e-40 instead of 0.
FLOOR = 1e-15

HEADING_EVENTS = ((2.5 * 3600.0 + 30.0, euler_to_dcm(0.1, -0.2, 1.0)), (4 * 3600.0, euler_to_dcm(0.0, 0.0, np.pi / 2)))


@pytest.mark.parametrize("model", ["micron45", "exact"])
@pytest.mark.parametrize("events", [(), HEADING_EVENTS], ids=["static", "events"])
def test_contributions_add_up_to_the_full_run(model, events):
    b = error_budget(lab_scenario(events=events, duration=6 * 3600.0, model=model), check=True)
    run = propagate(lab_scenario(events=events, duration=6 * 3600.0, model=model))
    assert b.model == run.model == model  # each model is tested, none silently dropped
    full = run.variance[:, :9]
    scale = full.max(axis=0)
    assert np.all(np.abs(b.total - full) <= 1e-9 * scale)
    live = full > 1e-6 * scale
    assert np.all(np.abs(b.total - full)[live] <= 1e-9 * full[live])
    assert b.closure() < 1e-9
    assert b.full is not None and np.allclose(b.full, full, rtol=1e-13, atol=0)


@pytest.mark.parametrize("model", ["micron45", pytest.param("exact", marks=pytest.mark.slow)])
@pytest.mark.parametrize("events", [(), HEADING_EVENTS], ids=["static", "events"])
def test_each_row_is_a_single_source_run(model, events):
    scenario = lab_scenario(events=events, duration=5 * 3600.0, model=model)
    b = error_budget(scenario)
    peak_total = b.total.max(axis=0)
    checked = 0
    for i, s in enumerate(b.sources):
        if s.sigma == 0.0:
            assert not np.any(b.variance[:, i])
            continue
        alone = propagate(scenario, only=[s.name]).variance[:, :9]
        scale = np.maximum(alone.max(axis=0), FLOOR * peak_total)
        assert np.all(np.abs(b.variance[:, i] - alone) <= 1e-9 * scale), s.name
        checked += 1
    assert checked == 35  # every σ of the lab case is non-zero (P_g is not a source)


@pytest.mark.parametrize("group", ["initial", "aro", "accelerometer", "random_drift", "mesg1"])
def test_groups_are_the_sum_of_their_members_and_a_group_run(group):
    scenario = lab_scenario(events=HEADING_EVENTS, duration=5 * 3600.0)
    b = error_budget(scenario)
    members = src.select_sources(group)
    rows = [i for i, s in enumerate(b.sources) if s.name in members]
    by_members = b.variance[:, rows].sum(axis=1)
    alone = propagate(scenario, only=group).variance[:, :9]
    scale = np.maximum(alone.max(axis=0), FLOOR * b.total.max(axis=0))
    assert np.all(np.abs(by_members - alone) <= 1e-9 * scale)
    if group in b.groups():
        grouped = b.group_variance()[:, b.groups().index(group)]
        assert np.allclose(grouped, by_members, rtol=1e-12, atol=0)


def test_markov_source_matches_the_closed_form_at_the_start():
    # a random drift about north starts in steady state and is integrated by ψ:
    # for t ≪ τ and t ≪ Schuler/Earth periods, var ψ_N ≈ σ² t².
    sigma, tau = 0.002 * DEG_PER_HR, 3600.0
    b = error_budget(make_scenario({"random_drift": [sigma, 0, 0]}, duration=300.0, step=10.0, tau_drift=tau))
    i = b.names.index("random_drift.N")
    t = b.times
    # exact for a first-order Markov input integrated once: 2σ²τ² (t/τ − 1 + e^{−t/τ})
    expected = 2 * sigma**2 * tau**2 * (t / tau - 1 + np.exp(-t / tau))
    psi_n = np.sqrt(b.variance[:, i, 0])
    assert np.max(np.abs(psi_n - np.sqrt(expected))) < 1e-3 * ARCSEC


def test_stacked_markov_diagonals_are_the_per_source_recursion():
    """Shared powers and square-root factors against M ← Φ M Φᵀ + Q, member by member."""
    rng = np.random.default_rng(7)
    s = 6
    phi = np.eye(s) + 0.05 * rng.standard_normal((s, s))
    a = rng.standard_normal((3, s, s))
    q = a @ np.swapaxes(a, 1, 2)
    m0 = 0.5 * q[::-1]
    m0[1] = np.outer(a[1][:, 0], a[1][:, 0])  # rank one, as a Markov source starts
    diag, m_end = markov_stack_diagonals(phi, q, m0, 37)
    for j in range(3):
        single = doubling_m(phi, q[j], m0[j], 37)
        scale = np.abs(single).max(axis=(1, 2))[:, None]
        assert np.all(np.abs(diag[:, j] - np.diagonal(single, axis1=1, axis2=2)) <= 1e-12 * scale)
        m = m0[j]
        for _ in range(37):
            m = phi @ m @ phi.T + q[j]
        assert np.allclose(m_end[j], m, rtol=1e-10, atol=0)


# --- command line -------------------------------------------------------------------


@pytest.fixture
def lab_file(monkeypatch, tmp_path):
    """A scenario path whose loading returns the lab object with HEADING_EVENTS (no shipped file has them)."""
    import micron_cov.scenario.loader as scenario_module

    scenario = lab_scenario(events=HEADING_EVENTS, duration=6 * 3600.0)
    monkeypatch.setattr(scenario_module, "load_scenario", lambda path: scenario)
    path = tmp_path / "lab.yaml"
    path.write_text("name: lab\n")
    return path, scenario


def _read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def test_budget_command_writes_the_contract(lab_file, tmp_path):
    from micron_cov.cli import main

    path, scenario = lab_file
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["budget", str(path), "-o", str(out)])
    assert res.exit_code == 0, res.output
    rows = _read_csv(out / "budget.csv")
    assert rows[0][:2] == ["source", "group"]
    assert rows[0][2:] == [
        f"{n} [{u}]"
        for n, u in zip(
            ["psi_N", "psi_E", "psi_D", "dv_N", "dv_E", "dv_D", "dr_N", "dr_E", "dr_D"],
            ["arcsec"] * 3 + ["kts", "kts", "ft/s"] + ["nm", "nm", "ft"],  # the vertical channel in ft
        )
    ]
    assert [r[0] for r in rows[1:-1]] == [
        s.name for s in src.all_sources(scenario) if s.group != "imu_noise" or s.sigma != 0
    ]  # IMU noise: only when given
    assert rows[-1][:2] == ["total", ""]
    values = np.array([[float(x) for x in r[2:]] for r in rows[1:-1]])
    total = np.array([float(x) for x in rows[-1][2:]])
    assert np.allclose(np.sqrt((values**2).sum(axis=0)), total, rtol=1e-9, atol=0)
    full = propagate(scenario)
    nm, kts = 1852.0, 1852.0 / 3600.0
    assert abs(total[7] - full.rms_of("dr_E")[-1] / nm) < 1e-9 * total[7]
    assert abs(total[4] - full.rms_of("dv_E")[-1] / kts) < 1e-9 * total[4]
    peak = _read_csv(out / "budget_peak.csv")
    assert np.all(np.array([[float(x) for x in r[2:]] for r in peak[1:-1]]) >= values * (1 - 1e-12))
    groups = _read_csv(out / "budget_groups.csv")
    assert {r[0] for r in groups[1:-1]} == {b.group for b in src.BLOCKS} - {"imu_noise"}  # no IMU noise given
    with np.load(out / "budget_histories.npz") as h:
        assert h["rms"].shape == (scenario.output_times().size, 35, 9)
    assert "sum of the contributions' variances vs the full run" in res.output
    assert "mesg1.bias_drift" in res.output


@pytest.mark.slow
def test_budget_plot_files(lab_file, tmp_path):
    from micron_cov.cli import main

    path, _ = lab_file
    res = CliRunner().invoke(main, ["budget", str(path), "-o", str(tmp_path / "o"), "--plot", "-q"])
    assert res.exit_code == 0, res.output
    for name in ("budget.png", "budget_histories.png"):
        assert (tmp_path / "o" / name).stat().st_size > 10000
    assert res.output == ""


def test_propagate_only_matches_the_budget_rows(lab_file, tmp_path):
    from micron_cov.cli import main

    path, _ = lab_file
    runner = CliRunner()
    assert runner.invoke(main, ["budget", str(path), "-o", str(tmp_path / "b"), "-q"]).exit_code == 0
    rows = {r[0]: r for r in _read_csv(tmp_path / "b" / "budget.csv")}
    header = _read_csv(tmp_path / "b" / "budget.csv")[0]
    from micron_cov.units import display_factor

    for name in ("mesg1.bias_drift.x", "initial.psi.D", "accelerometer.random.y", "altimeter.bias"):
        out = tmp_path / name
        res = runner.invoke(main, ["propagate", str(path), "-o", str(out), "--only", name, "-q"])
        assert res.exit_code == 0, res.output
        terminal = json.loads((out / "summary.json").read_text())["terminal_rms_si"]
        for col, h in enumerate(header[2:], start=2):
            state, unit = h.split(" ")
            expected = terminal[state] / display_factor(unit[1:-1])
            budget_value = float(rows[name][col])
            floor = 1e-12 * float(rows["total"][col])  # round-off of the only= run's Φ (see FLOOR)
            assert abs(budget_value - expected) <= 1e-9 * abs(expected) + floor, (name, state)
