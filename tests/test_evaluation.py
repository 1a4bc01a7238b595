"""evaluate and predict: the definitions against hand computations, the predicted distribution against
evaluated sampled runs (KS and chi-square at a stated false-alarm rate), and the commands' files and errors."""

from __future__ import annotations

import csv
import json
import math
import re

import numpy as np
import pytest
from click.testing import CliRunner
from lab import LAB_ERRORS, ROOT, lab_scenario

from micron_cov.analysis import evaluation as ev
from micron_cov.analysis.montecarlo import monte_carlo
from micron_cov.cli import main
from micron_cov.errors import ScenarioError
from micron_cov.output.evaluation_files import METRICS_COLUMNS, read_targets, summary_document
from micron_cov.scenario.run_file import RunRecord, read_runs, write_run
from micron_cov.states import NAV_STATES
from micron_cov.units import ARCMIN, FT, HR, NM

NAV = tuple(s.name for s in NAV_STATES)
RATE = NM / HR  # one nm/hr [m/s]
#: False-alarm rate of each distribution test [-]: three tests, family-wise at most 3 %.
FALSE_ALARM = 0.01


# --- definitions against hand computations ------------------------------------------------


def test_line_fit_with_intercept_by_hand():
    """t = 0..3, y = 1, 3, 2, 5: t̄ = 1.5, ȳ = 2.75, Σ dt dy = 5.5, Σ dt² = 5 → slope 1.1, intercept 1.1."""
    slope, intercept = ev.line_fit([0, 1, 2, 3], [1, 3, 2, 5])
    assert slope == pytest.approx(1.1, rel=1e-14) and intercept == pytest.approx(1.1, rel=1e-14)
    slope10, intercept10 = ev.line_fit([10, 11, 12, 13], [1, 3, 2, 5])
    assert slope10 == pytest.approx(1.1, rel=1e-14) and intercept10 == pytest.approx(1.1 - 11, rel=1e-14)


def test_slope_through_the_origin_by_hand():
    """Σ τ y / Σ τ² = (0 + 3 + 4 + 15) / (0 + 1 + 4 + 9) = 11/7, τ counted from the first sample."""
    assert ev.origin_slope([0, 1, 2, 3], [1, 3, 2, 5]) == pytest.approx(11 / 7, rel=1e-14)
    assert ev.origin_slope([5, 6, 7, 8], [1, 3, 2, 5]) == pytest.approx(11 / 7, rel=1e-14)


def test_a_straight_radial_error_gives_its_slope_both_ways():
    t = np.arange(0.0, 4 * HR + 1, 60.0)
    k = 0.25 * RATE * t  # dr_N = 3k, dr_E = -4k: r = 5k
    r = ev.radial_error(3 * k, -4 * k)
    assert ev.line_fit(t, r)[0] == pytest.approx(1.25 * RATE, rel=1e-12)
    assert ev.origin_slope(t, r) == pytest.approx(1.25 * RATE, rel=1e-12)
    offset = r + 100.0  # an initial error moves the origin fit, not the line with intercept
    assert ev.line_fit(t, offset)[0] == pytest.approx(1.25 * RATE, rel=1e-12)
    assert ev.origin_slope(t, offset) > 1.25 * RATE


def test_time_rms_by_hand():
    assert ev.time_rms([0, 1, 2], [3, 3, 3]) == pytest.approx(3.0, rel=1e-15)
    # y = t on [0, 2], trapezoid: ∫ y² ≈ ½(0 + 1) + ½(1 + 4) = 3, over 2 s → √1.5
    assert ev.time_rms([0, 1, 2], [0, 1, 2]) == pytest.approx(math.sqrt(1.5), rel=1e-15)
    # unequal steps: ½·1·(1 + 1) + ½·2·(1 + 4) = 6 over 3 s → √2
    assert ev.time_rms([0, 1, 3], [1, 1, -2]) == pytest.approx(math.sqrt(2.0), rel=1e-15)
    np.testing.assert_allclose(ev.time_rms([0, 1, 2], [[3, 3, 3], [0, 1, 2]]), [3, math.sqrt(1.5)], rtol=1e-15)


@pytest.mark.parametrize("n, k", [(10, 7), (25, 17), (90, 62), (1, 1), (3, 3), (100, 68)])
def test_the_68th_percentile_is_the_ceil_068_n_th_smallest(n, k):
    """k = ⌈0.68 n⌉: 10 → 7, 25 → 17 (0.68·25 is 17.000000000000004 in floating point), 90 → 62."""
    values = np.random.default_rng(n).permutation(np.arange(1.0, n + 1))
    assert ev.report_percentile(values) == k
    assert ev.report_percentile(values) == np.percentile(values, 68, method="inverted_cdf")


def test_the_percentile_leaves_out_missing_values():
    assert ev.report_percentile([np.nan, 5, 1, 2, np.nan]) == 5  # 3 values: ⌈2.04⌉ = 3rd
    assert math.isnan(ev.report_percentile([np.nan]))


def _record(name, t, columns, meta=None):
    states = tuple(columns)
    return RunRecord(name, np.asarray(t, float), states, np.column_stack([columns[s] for s in states]), meta or {})


def test_run_metrics_and_the_cep_median_by_hand():
    t = np.array([0.0, 1.0, 2.0]) * HR
    runs = [
        _record(
            f"r{i}",
            t,
            {
                "dr_N": np.array([0, 1, 2]) * rate * NM,
                "dr_E": np.zeros(3),
                "dv_N": np.full(3, 2 * FT),
                "dv_E": np.array([0, 1, 2]) * FT,
            },
        )
        for i, rate in enumerate((1.0, 2.0, 3.0, 10.0))
    ]
    runs[0] = _record("r0", t, {"dr_N": np.array([0, 1, 2]) * NM, "dr_E": np.zeros(3), "psi_D": [5 * ARCMIN, 0, 0]})
    m = ev.run_metrics(runs)
    np.testing.assert_allclose(m.radial_rate / RATE, [1, 2, 3, 10], rtol=1e-13)
    np.testing.assert_allclose(m.velocity[1:] / FT, [[2, math.sqrt(1.5)]] * 3, rtol=1e-13)
    assert np.isnan(m.velocity[0]).all() and np.isnan(m.tilt).all() and np.isnan(m.vertical_velocity).all()
    assert m.initial_azimuth[0] == pytest.approx(5 * ARCMIN) and np.isnan(m.initial_azimuth[1:]).all()
    s = ev.summarize(m)
    assert s["cep_rate"] / RATE == pytest.approx(2.5, rel=1e-13)  # median of 1, 2, 3, 10
    assert s["velocity_time_rms_68"] / FT == pytest.approx(2.0, rel=1e-13)  # 6 values: 4th of √1.5 ×3, 2 ×3
    assert s["data"]["velocity_time_rms_68"] == 6 and s["runs"] == 4


def test_metadata_azimuth_wins_over_psi_d():
    t = [0.0, 60.0, 120.0]
    rec = _record(
        "a", t, {"dr_N": [0, 1, 2], "dr_E": [0, 0, 0], "psi_D": [1e-3, 0, 0]}, {"initial_azimuth_error": -2e-3}
    )
    assert ev.run_metrics([rec]).initial_azimuth[0] == -2e-3


def test_a_run_without_east_position_is_refused():
    rec = _record("lonely", [0, 1, 2], {"dr_N": [0, 1, 2]})
    assert ev.missing_states(rec) == ["dr_E"]
    with pytest.raises(ScenarioError, match="lonely: missing column dr_E"):
        ev.run_metrics([rec])


def test_targets_pass_fail_and_no_data():
    t = np.array([0.0, 1.0, 2.0]) * HR
    rec = _record(
        "r",
        t,
        {"dr_N": np.array([0, 1.5, 3]) * NM, "dr_E": np.zeros(3), "dv_N": np.full(3, FT), "dv_E": np.full(3, FT)},
    )
    rows = {r["target"]: r for r in ev.check_targets(ev.summarize(ev.run_metrics([rec])))}
    assert rows["cep_rate"]["pass"] is False and rows["cep_rate"]["value"] == pytest.approx(1.5)
    assert rows["velocity_time_rms"]["pass"] is True and rows["velocity_time_rms"]["limit"] == pytest.approx(5)
    assert rows["initial_azimuth"]["pass"] is None and rows["tilt_time_rms"]["pass"] is None


def test_the_shipped_targets_file_is_table_4_1_1(tmp_path):
    targets = read_targets(ROOT / "models" / "n57a_targets.yaml")
    assert [(t.key, t.statistic) for t in targets] == [(t.key, t.statistic) for t in ev.DEFAULT_TARGETS]
    for got, want in zip(targets, ev.DEFAULT_TARGETS):
        assert got.value == pytest.approx(want.value, rel=1e-14)
    (tmp_path / "t.yaml").write_text('targets:\n  cep_rate: "0.5 nm/hr"\n')
    only = read_targets(tmp_path / "t.yaml")
    assert len(only) == 1 and only[0].value == pytest.approx(0.5 * RATE)


@pytest.mark.parametrize(
    "text, expected",
    [
        ('targets:\n  cep_rat: "1 nm/hr"\n', "targets.cep_rat: unknown target (did you mean 'cep_rate'?)"),
        ('targets:\n  cep_rate: "1 arcmin"\n', "targets.cep_rate: wrong unit"),
        ("targets:\n  cep_rate: 1\n", "targets.cep_rate: missing unit"),
        ('targets:\n  cep_rate: "-1 nm/hr"\n', "expected a positive value"),
        ("goals: {}\n", "unknown key"),
        ("targets: {}\n", "expected a mapping"),
    ],
)
def test_bad_targets_files(tmp_path, text, expected):
    (tmp_path / "t.yaml").write_text(text)
    with pytest.raises(ScenarioError, match=re.escape(expected)):
        read_targets(tmp_path / "t.yaml")


def test_histograms_count_every_run_by_group():
    m = ev.RunMetrics(
        ("a", "b", "c"),
        ("lab_stationary", "van_moving", "shock"),
        ("lab, stationary", "van, moving", "lab, environmental"),
        np.array([1, 2, 3.0]) * RATE,
        np.zeros(3),
        np.array([[1, 2], [3, 4], [5, np.nan]]) * FT,
        np.full(3, np.nan),
        np.full((3, 2), np.nan),
        np.full(3, np.nan),
        np.full(3, HR),
    )
    h = ev.histograms(m, bins=4)
    assert set(h) == {"radial_error_rate", "velocity_time_rms"}  # no azimuth data: no histogram
    assert sum(sum(c) for c in h["radial_error_rate"]["counts"].values()) == 3
    assert sum(sum(c) for c in h["velocity_time_rms"]["counts"].values()) == 5
    assert h["velocity_time_rms"]["counts"]["van, moving"] == [0, 0, 1, 1]  # edges 0, 1.25, 2.5, 3.75, 5


def test_the_order_statistic_interval_of_the_median():
    """Uniform values: the interval is the Beta((M+1)/2, (M+1)/2) quantiles themselves."""
    from scipy.stats import beta

    values = np.linspace(0.0, 1.0, 200001)
    lo, hi = ev.median_interval(values, 9, 0.90)
    np.testing.assert_allclose([lo, hi], beta.ppf([0.05, 0.95], 5, 5), atol=1e-5)


# --- predicted from the model --------------------------------------------------------------

SHORT = dict(duration=4 * HR)


def _scenario(kind):
    if kind == "lab":
        return lab_scenario(**SHORT)
    if kind == "attitude change":
        return lab_scenario(events=((2 * HR, np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]])),), **SHORT)
    from micron_cov import load_scenario

    if kind == "aided":  # the samples corrected with the filter's gains
        return lab_scenario(
            measurements=load_scenario(ROOT / "scenarios" / "lab_position_fixes.yaml").measurements, **SHORT
        )
    if kind == "from an alignment":  # the samples start from the alignment's covariance of [x; r]
        return load_scenario(ROOT / "scenarios" / "lab_alignment.yaml")
    return load_scenario(ROOT / "scenarios" / "turn_5min.yaml")  # moving: the exact model, per-step Φ and Q


@pytest.mark.parametrize(
    "kind", ["lab", "attitude change", "aided", "from an alignment", pytest.param("moving", marks=pytest.mark.slow)]
)
def test_sampled_histories_are_the_montecarlo_samples(kind):
    """Same seed, same streams: the RMS of the histories is monte_carlo's ensemble RMS."""
    scenario = _scenario(kind)
    times, h = ev.sample_histories(scenario, 300, 5)
    mc = monte_carlo(scenario, 300, 5)
    np.testing.assert_allclose(times, mc.times, rtol=0, atol=0)
    rms = np.sqrt(np.mean(h**2, axis=0))
    np.testing.assert_allclose(rms, mc.rms[:, :9], rtol=1e-12, atol=1e-12 * mc.rms[:, :9].max())


def test_predicted_metrics_equal_the_evaluation_of_the_written_runs(tmp_path):
    scenario = lab_scenario(**SHORT)
    times, h = ev.sample_histories(scenario, 5, 11)
    predicted = ev.predict_metrics(scenario, 5, 11)
    paths = [write_run(tmp_path / f"s{i}.csv", RunRecord(f"s{i}", times, NAV, h[i])) for i in range(5)]
    measured = ev.run_metrics(read_runs(paths))
    for name in ("radial_rate", "radial_rate_origin", "velocity", "vertical_velocity", "tilt", "initial_azimuth"):
        np.testing.assert_allclose(getattr(measured, name), getattr(predicted, name), rtol=1e-9)


@pytest.fixture(scope="module")
def predicted():
    return ev.predict_metrics(lab_scenario(**SHORT), 2000, 1)


def _measured(scenario, tmp_path, n=200, seed=2):
    times, h = ev.sample_histories(scenario, n, seed)
    types = [["lab_stationary", "van_stationary", "van_moving"][i % 3] for i in range(n)]
    paths = [
        write_run(
            tmp_path / f"run_{i:03d}.csv",
            RunRecord(f"run_{i:03d}", times, NAV, h[i], {"type": types[i]}),
            {"t": "hr", "dv": "ft/s"},
        )
        for i in range(n)
    ]
    return ev.run_metrics(read_runs(paths))


@pytest.mark.slow
def test_evaluated_sampled_runs_reproduce_the_prediction(tmp_path, predicted):
    """200 runs sampled with another seed, written, read and evaluated: KS and chi-square accept.

    Each test rejects a correct model with probability FALSE_ALARM; seeded, so deterministic.
    """
    tests = ev.distribution_tests(_measured(lab_scenario(**SHORT), tmp_path), predicted)
    assert tests["radial_rate_ks"]["p"] > FALSE_ALARM, tests
    assert tests["velocity_N_chi2"]["p"] > FALSE_ALARM and tests["velocity_N_chi2"]["dof"] == 9, tests
    assert tests["velocity_E_chi2"]["p"] > FALSE_ALARM, tests


@pytest.mark.slow
def test_runs_of_a_worse_navigator_are_told_apart(tmp_path, predicted):
    """The same tests reject runs whose every error source is 1.5 times the model's."""
    worse = lab_scenario(errors={k: 1.5 * v for k, v in LAB_ERRORS.items()}, **SHORT)
    tests = ev.distribution_tests(_measured(worse, tmp_path), predicted)
    assert tests["radial_rate_ks"]["p"] < FALSE_ALARM, tests
    assert tests["velocity_N_chi2"]["p"] < FALSE_ALARM and tests["velocity_E_chi2"]["p"] < FALSE_ALARM, tests


def test_the_campaign_spread_brackets_the_median_and_matches_the_order_statistics(predicted):
    spread = ev.campaign_spread(predicted, 90, campaigns=4000, seed=3)
    cep = ev.summarize(predicted)["cep_rate"]
    lo, hi = spread["ranges"]["cep_rate"]
    assert lo < cep < hi
    a_lo, a_hi = spread["median_interval"]["cep_rate"]
    width = hi - lo
    assert abs(a_lo - lo) < 0.1 * width and abs(a_hi - hi) < 0.1 * width
    assert spread == ev.campaign_spread(predicted, 90, campaigns=4000, seed=3)  # seeded


# --- the commands -------------------------------------------------------------------------


def _write_campaign(tmp_path, n=6):
    times, h = ev.sample_histories(lab_scenario(duration=HR), n, 4)
    return [
        str(
            write_run(
                tmp_path / f"r{i}.csv", RunRecord(f"r{i}", times, NAV[3:], h[i, :, 3:], {"type": "lab_stationary"})
            )
        )
        for i in range(n)
    ]


def test_evaluate_writes_the_contract_files(tmp_path):
    runs = _write_campaign(tmp_path)
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["evaluate", *runs, "-o", str(out), "--plot"])
    assert result.exit_code == 0, result.output
    assert "CEP rate" in result.output and "pass" in result.output
    with open(out / "metrics.csv") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == METRICS_COLUMNS and tuple(rows[0][:4]) == (
        "run",
        "radial_error_rate [nm/hr]",
        "velocity_time_rms_N [ft/s]",
        "velocity_time_rms_E [ft/s]",
    )
    assert [r[0] for r in rows[1:]] == [f"r{i}" for i in range(6)]
    assert all(r[6] == "" for r in rows[1:])  # no psi columns: no tilt
    doc = json.loads((out / "summary.json").read_text())
    assert doc["runs"] == 6
    measured = ev.run_metrics(read_runs(runs))
    assert doc["cep_rate_nm_per_hr"] == pytest.approx(np.median(measured.radial_rate) / RATE, rel=1e-14)
    assert doc["velocity_time_rms_68_ft_per_s"] == pytest.approx(ev.report_percentile(measured.velocity) / FT)
    assert doc["tilt_time_rms_68_arcmin"] is None
    assert (out / "evaluation.png").stat().st_size > 0


@pytest.mark.parametrize(
    "break_it, expected",
    [
        (lambda p: p.write_text(p.read_text().replace("dr_E [nm]", "dr_X [nm]")), "column 'dr_X [nm]'"),
        (
            lambda p: p.write_text(
                p.read_text().replace("dr_E [nm]", "dv_D [kts]", 1).replace(",dv_D [ft/s]", ",dr_U [m]")
            ),
            "unknown column",
        ),
        (lambda p: p.write_text("\n".join(p.read_text().splitlines()[:3]) + "\n"), "too few rows"),
        (lambda p: p.write_text(p.read_text().replace("t [s]", "t [parsec]")), "cannot use the unit [parsec]"),
    ],
)
def test_evaluate_bad_run_file_is_one_line_exit_2_nothing_written(tmp_path, break_it, expected):
    runs = _write_campaign(tmp_path, 3)
    from pathlib import Path

    break_it(Path(runs[1]))
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["evaluate", *runs, "-o", str(out)])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"micron-cov: error: {runs[1]}") and expected in lines[0], lines
    assert not out.exists()


def test_evaluate_refuses_a_run_without_the_radial_error(tmp_path):
    path = tmp_path / "v.csv"
    path.write_text("t [s],dv_N [ft/s],dr_N [nm]\n0,0,0\n60,1,1\n120,2,2\n")
    result = CliRunner().invoke(main, ["evaluate", str(path), "-o", str(tmp_path / "out")])
    assert result.exit_code == 2 and "missing column dr_E" in result.output and str(path) in result.output
    assert not (tmp_path / "out").exists()


def test_predict_writes_the_same_files_deterministically(tmp_path):
    scenario = tmp_path / "short.yaml"
    text = (ROOT / "scenarios" / "lab_anaheim.yaml").read_text().replace('"12 hr"', '"1 hr"')
    scenario.write_text(text.replace("../models/", str(ROOT / "models") + "/"))
    outs = []
    for k in range(2):
        out = tmp_path / f"p{k}"
        result = CliRunner().invoke(
            main, ["predict", str(scenario), "-n", "40", "--runs", "9", "--seed", "3", "-o", str(out)]
        )
        assert result.exit_code == 0, result.output
        assert "9-run campaigns" in result.output and "order-statistic interval" in result.output
        outs.append(out)
    assert (outs[0] / "metrics.csv").read_bytes() == (outs[1] / "metrics.csv").read_bytes()
    doc = json.loads((outs[0] / "summary.json").read_text())
    assert doc["runs"] == 40 and doc["prediction"]["samples"] == 40 and doc["campaign"]["runs"] == 9
    assert set(doc["campaign"]["ranges"]) >= {"cep_rate_nm_per_hr", "velocity_time_rms_68_ft_per_s"}
    with open(outs[0] / "metrics.csv") as fh:
        assert tuple(next(csv.reader(fh))) == METRICS_COLUMNS


@pytest.mark.parametrize(
    "args, expected",
    [
        (["-n", "1"], "-n: expected an integer of at least 2"),
        (["--runs", "0"], "--runs: expected an integer of at least 1"),
        (["--seed", "-1"], "--seed: expected a non-negative integer"),
    ],
)
def test_predict_bad_options(tmp_path, args, expected):
    result = CliRunner().invoke(
        main, ["predict", str(ROOT / "scenarios" / "lab_anaheim.yaml"), *args, "-o", str(tmp_path / "out")]
    )
    assert result.exit_code == 2 and expected in result.output
    assert not (tmp_path / "out").exists()


def test_summary_document_nan_is_null():
    m = ev.RunMetrics(
        ("a",),
        ("x",),
        ("x",),
        np.array([RATE]),
        np.array([RATE]),
        np.full((1, 2), np.nan),
        np.full(1, np.nan),
        np.full((1, 2), np.nan),
        np.full(1, np.nan),
        np.full(1, HR),
    )
    doc = summary_document(m, ev.DEFAULT_TARGETS)
    json.dumps(doc, allow_nan=False)
    assert doc["velocity_time_rms_68_ft_per_s"] is None and doc["cep_rate_nm_per_hr"] == pytest.approx(1.0)


@pytest.mark.slow
def test_the_ks_false_alarm_rate_is_what_it_says(predicted):
    """60 campaigns of 90 runs from the model itself: at α = 0.05 the KS test rejects about 3 of them.

    The count is Binomial(60, 0.05) for a calibrated test; 10 or more has probability 0.002.
    """
    scenario = lab_scenario(**SHORT)
    rejected = 0
    for seed in range(10, 70):
        times, h = ev.sample_histories(scenario, 90, seed)
        runs = ev.history_metrics(times, h, [str(i) for i in range(90)])
        rejected += ev.distribution_tests(runs, predicted)["radial_rate_ks"]["p"] < 0.05
    assert rejected < 10


def test_metrics_csv_reads_back_and_evaluate_against_a_prediction(tmp_path):
    from micron_cov.output.evaluation_files import read_metrics_csv, write_metrics_csv

    predicted = ev.predict_metrics(lab_scenario(duration=HR), 300, 8)
    write_metrics_csv(tmp_path / "metrics.csv", predicted)
    back = read_metrics_csv(tmp_path)
    for name in (
        "radial_rate",
        "radial_rate_origin",
        "velocity",
        "vertical_velocity",
        "tilt",
        "initial_azimuth",
        "duration",
    ):
        np.testing.assert_allclose(getattr(back, name), getattr(predicted, name), rtol=1e-11)
    runs = _write_campaign(tmp_path, 30)
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["evaluate", *runs, "-o", str(out), "--against", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "predicted" in result.output and "KS radial error rate p = " in result.output
    doc = json.loads((out / "summary.json").read_text())
    assert doc["against"]["runs"] == 300 and doc["against"]["tests"]["radial_rate_ks"]["p"] > FALSE_ALARM
    assert doc["against"]["figures"]["cep_rate_nm_per_hr"] == pytest.approx(
        np.median(predicted.radial_rate) / RATE, rel=1e-11
    )


def test_a_bad_metrics_file_for_against(tmp_path):
    (tmp_path / "metrics.csv").write_text("run,radial_error_rate [nm/hr]\nx,1\n")
    runs = _write_campaign(tmp_path, 3)
    result = CliRunner().invoke(main, ["evaluate", *runs, "-o", str(tmp_path / "out"), "--against", str(tmp_path)])
    assert result.exit_code == 2 and "missing column(s) velocity_time_rms_N [ft/s]" in result.output
    assert not (tmp_path / "out").exists()
