"""Filter design: the true error covariance of a suboptimal filter against the full truth model.

The physics checked: a filter that keeps every state is the optimal filter (true = believed);
before its first update any filter's true error is the unaided error; the per-source parts of
the true error add up to it; a Monte Carlo of the filter (sampled truth histories, the
filter's own gains) lands in the χ² band of the true σ and not in that of the believed σ; a
filter that ignores sources is optimistic and process noise brings it closer.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner
from lab import ROOT, lab_document

from micron_cov.analysis.filter_design import filter_design, sample_filter
from micron_cov.analysis.montecarlo import rms_band
from micron_cov.analysis.propagate import propagate
from micron_cov.cli import main
from micron_cov.errors import ScenarioError
from micron_cov.scenario.loader import load_scenario, scenario_from_dict
from micron_cov.states import EXACT_STATES, MICRON45_STATES

SHIPPED = ROOT / "scenarios" / "lab_filter_design.yaml"
ALL_STATES = {"micron45": [s.name for s in MICRON45_STATES], "exact": [s.name for s in EXACT_STATES]}
GYRO_BIAS = {
    "micron45": ["drift_B1_N", "drift_B1_E", "drift_B1_D"],
    "exact": ["drift_B1_x", "drift_B1_y", "drift_B1_z"],
}
#: Process noise of the shipped filter: σ growth per hour on ψ and the level velocities.
TUNING = {
    "psi_N": {"sigma": "3 arcsec"},
    "psi_E": {"sigma": "3 arcsec"},
    "psi_D": {"sigma": "30 arcsec"},
    "dv_N": {"sigma": "0.3 ft/s"},
    "dv_E": {"sigma": "0.3 ft/s"},
}
FIXES = [{"type": "position", "sigma": ["30 m", "30 m", "50 m"], "every": "1 hr"}]


def aided_lab(model="micron45", filter_block=None, hours=6, measurements=FIXES, output_step=None):
    """The lab case with hourly position fixes and a filter block (default: navigation + gyro bias)."""
    doc = lab_document()
    doc["model"] = model
    doc["time"]["duration"] = f"{hours} hr"
    if output_step:
        doc["time"]["output_step"] = output_step
    doc["measurements"] = measurements
    doc["filter"] = filter_block or {"states": ["navigation"] + GYRO_BIAS[model]}
    return scenario_from_dict(doc)


def _unaided(scenario):
    """The covariance run of a scenario with its measurements taken away."""
    return propagate(dataclasses.replace(scenario, measurements=()))


def _relative(a, b):
    """Largest |a − b| relative to each column's peak of b."""
    return float(np.max(np.abs(a - b) / np.max(np.abs(b), axis=0)))


@pytest.mark.parametrize("model", ["micron45", "exact"])
def test_a_filter_of_every_state_is_the_optimal_filter(model):
    result = filter_design(aided_lab(model, {"states": ALL_STATES[model]}))
    assert result.filter.optimal and result.filter.size == len(ALL_STATES[model])
    assert len(result.gains) == 6
    assert _relative(result.true_variance, result.believed_variance) < 1e-9
    # the optimal filter's error is the aided covariance run's (an independent formulation: propagate's update path)
    assert _relative(result.true_variance, propagate(result.scenario).variance[:, :9]) < 1e-9
    # and the fixes do something: the horizontal position error after the last fix is far below the unaided one
    unaided = _unaided(result.scenario).rms[-1, 6:8]
    assert np.all(result.true_rms[-1, 6:8] < 0.1 * unaided)


@pytest.mark.parametrize("model", ["micron45", "exact"])
def test_before_the_first_update_the_true_error_is_the_unaided_error(model):
    scenario = aided_lab(model, hours=3, measurements=[{"type": "position", "sigma": "30 m", "at": ["2 hr"]}])
    result = filter_design(scenario)
    unaided = _unaided(scenario).variance[:, :9]
    before = result.times < 2 * 3600 - 1
    assert _relative(result.true_variance[before], unaided[before]) < 1e-9
    after = result.times >= 2 * 3600
    assert np.all(result.true_variance[after][:, 6:8] < unaided[after][:, 6:8])  # horizontal position


@pytest.mark.parametrize("model", ["micron45", "exact"])
def test_the_sources_shares_of_the_true_error_add_up_to_it(model):
    result = filter_design(aided_lab(model, {"states": ["navigation"] + GYRO_BIAS[model], "process_noise": TUNING}))
    budget = result.budget
    assert budget.closure() < 1e-9
    scale = np.max(result.true_variance, axis=0)
    assert np.all(budget.variance >= -1e-12 * scale)
    names = budget.names
    fix = names.index("measurements[0].position")
    assert names[-1] == "measurements[0].position" and budget.variance.shape[1] == 36
    after = result.times >= 3600
    assert np.all(budget.variance[after][:, fix, 6:9] > 0)  # the fixes' own noise enters after the first fix
    assert np.all(budget.variance[~after][:, fix] == 0)


#: The lab's initial σ, given to the filter itself so that its gains do not depend on the truth's sources.
NAV_SIGMA = {
    "psi_N": "20 arcsec",
    "psi_E": "20 arcsec",
    "psi_D": "3 arcmin",
    "dv_N": "0.1 ft/s",
    "dv_E": "0.1 ft/s",
    "dv_D": "0.1 ft/s",
    "dr_N": "100 ft",
    "dr_E": "100 ft",
    "dr_D": "50 ft",
}


@pytest.mark.parametrize("model", ["micron45", "exact"])
@pytest.mark.parametrize("block", ["mesg1", "random_drift"])
@pytest.mark.slow
def test_a_sources_share_is_the_true_error_of_that_source_alone(model, block):
    """With gains that do not depend on the truth's sources (a navigation filter with its own P0 and Q),
    a source's share plus the fixes' noise is the true error of a truth that has only that source."""
    tuning = {"states": "navigation", "initial_sigma": NAV_SIGMA, "process_noise": TUNING}
    full = filter_design(aided_lab(model, tuning, hours=4))
    doc = lab_document()
    doc.update(model=model, measurements=FIXES, filter=tuning)
    doc["time"]["duration"] = "4 hr"
    doc["errors"] = {
        block: doc["errors"][block],
        "mass_unbalance": {"coefficient": doc["errors"]["mass_unbalance"]["coefficient"]},
    }
    alone = filter_design(scenario_from_dict(doc))
    for a, b in zip(full.gains, alone.gains):
        assert np.array_equal(a.K, b.K)
    rows = [i for i, n in enumerate(full.budget.names) if n.startswith(block + ".")]
    assert len(rows) == (6 if block == "mesg1" else 3)  # bias drift and ARO, or the three Markov axes
    rows.append(full.budget.names.index("measurements[0].position"))
    share = full.budget.variance[:, rows].sum(axis=1)
    assert _relative(share, alone.true_variance) < 1e-9


def test_ignoring_sources_is_optimistic_and_process_noise_brings_the_filter_closer():
    bare = filter_design(aided_lab(filter_block={"states": ["navigation"] + GYRO_BIAS["micron45"]}, hours=12))
    tuned = filter_design(
        aided_lab(filter_block={"states": ["navigation"] + GYRO_BIAS["micron45"], "process_noise": TUNING}, hours=12)
    )
    level = slice(0, 2)  # psi_N, psi_E
    horizontal = slice(6, 8)  # dr_N, dr_E
    for part in (level, horizontal):
        assert np.all(bare.true_rms[-1, part] > 2 * bare.believed_rms[-1, part])
    bare_ratio, tuned_ratio = (np.max((r.true_rms / r.believed_rms)[1:, horizontal]) for r in (bare, tuned))
    assert tuned_ratio < 0.5 * bare_ratio
    assert np.all(tuned.true_rms[-1, horizontal] < bare.true_rms[-1, horizontal])  # and the tuned filter is better


#: The exact model's transitions are formed every step: its Monte Carlo runs take a few seconds.
MC_MODELS = ["micron45", pytest.param("exact", marks=pytest.mark.slow)]


@pytest.mark.parametrize("model", MC_MODELS)
@pytest.mark.slow
def test_monte_carlo_of_the_suboptimal_filter_is_inside_the_band_of_the_true_sigma(model):
    scenario = aided_lab(
        model, {"states": ["navigation"] + GYRO_BIAS[model], "process_noise": TUNING}, output_step="10 min"
    )
    result = filter_design(scenario)
    sample = _inside_the_true_band(result)
    # the band has power: the filter's belief is far outside it
    rows = slice(1, None)
    lo_b, hi_b = rms_band(result.believed_rms[rows], sample.n_samples, 1 - 1e-3 / sample.rms[rows].size)
    assert np.mean((sample.rms[rows] >= lo_b) & (sample.rms[rows] <= hi_b)) < 0.5


@pytest.mark.parametrize("model", MC_MODELS)
@pytest.mark.slow
def test_monte_carlo_of_the_optimal_filter_is_inside_the_band_of_its_sigma(model):
    result = filter_design(aided_lab(model, {"states": ALL_STATES[model]}, output_step="10 min"))
    _inside_the_true_band(result)


def _inside_the_true_band(result, n=2000, seed=12):
    """The ensemble RMS of the filter's navigation error inside the χ² band of the true σ at every point."""
    sample = sample_filter(result, n, seed=seed)
    rows = slice(1, None)  # at t0 the filter's error is the sampled initial error itself
    points = sample.rms[rows].size
    lo, hi = rms_band(result.true_rms[rows], n, 1 - 1e-3 / points)  # family-wise false alarm 1e-3
    assert np.all((sample.rms[rows] >= lo) & (sample.rms[rows] <= hi))
    return sample


def moving_turn(filter_block):
    """The shipped 5-min turn (exact model, 1 s steps) with position fixes every minute and velocity every 30 s."""
    import yaml

    doc = yaml.safe_load((ROOT / "scenarios" / "turn_5min.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc["measurements"] = [
        {"type": "position", "sigma": "30 m", "every": "60 s"},
        {"type": "velocity", "sigma": "0.1 m/s", "every": "30 s"},
    ]
    doc["filter"] = filter_block
    return scenario_from_dict(doc)


@pytest.mark.slow
@pytest.mark.parametrize("optimal", [True, False])
def test_on_a_moving_vehicle_the_filter_design_holds(optimal):
    block = (
        {"states": ALL_STATES["exact"]}
        if optimal
        else {"states": ["navigation"] + GYRO_BIAS["exact"], "process_noise": TUNING}
    )
    result = filter_design(moving_turn(block))
    assert len(result.gains) == 10  # the 60-s and 30-s updates coincide every minute: one joint update there
    assert result.budget.closure() < 1e-9
    if optimal:
        assert _relative(result.true_variance, result.believed_variance) < 1e-9
    else:
        assert np.max(result.true_rms[-1] / result.believed_rms[-1]) > 2
    _inside_the_true_band(result)


@pytest.mark.parametrize("model", MC_MODELS)
@pytest.mark.slow
def test_through_an_attitude_change_the_truth_follows_the_event_and_the_band_holds(model):
    """The shipped heading change at 4 hr, fixes after it: before the first fix the true error is the
    unaided run's (events and all); the Monte Carlo of the filter stays in the band of the true σ."""
    import yaml

    doc = yaml.safe_load((ROOT / "scenarios" / "lab_anaheim_heading_change.yaml").read_text())
    doc.update(
        instruments=str(ROOT / "models" / "mesg_nominal.yaml"),
        model=model,
        measurements=[{"type": "position", "sigma": "30 m", "at": ["5 hr", "6 hr", "7 hr"]}],
        filter={"states": ["navigation"] + GYRO_BIAS[model], "process_noise": TUNING},
    )
    doc["time"].update(duration="8 hr", output_step="10 min")
    scenario = scenario_from_dict(doc)
    result = filter_design(scenario)
    unaided = _unaided(scenario).variance[:, :9]
    before = result.times < 5 * 3600 - 1
    assert _relative(result.true_variance[before], unaided[before]) < 1e-9
    assert result.budget.closure() < 1e-9
    _inside_the_true_band(result)


def test_monte_carlo_sampler_reproduces_a_seed():
    result = filter_design(aided_lab(hours=2))
    a, b = sample_filter(result, 50, seed=3), sample_filter(result, 50, seed=3)
    assert np.array_equal(a.rms, b.rms) and a.rms.shape == result.true_rms.shape


def test_initial_sigma_override_changes_the_belief_not_the_truth_before_updates():
    scenario = aided_lab(
        filter_block={"states": "navigation", "initial_sigma": {"psi_D": "10 arcmin"}},
        hours=2,
        measurements=[{"type": "position", "sigma": "30 m", "at": ["1 hr"]}],
    )
    result = filter_design(scenario)
    assert result.believed_rms[0, 2] == pytest.approx(10 * np.pi / 180 / 60, rel=1e-12)
    assert result.true_rms[0, 2] == pytest.approx(3 * np.pi / 180 / 60, rel=1e-12)


# --- bad input ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "block, key, words",
    [
        ({"states": ["navigation", "drfit_B1_N"]}, "filter.states[1]", "did you mean 'drift_B1_N'"),
        ({"states": "navigaton"}, "filter.states", "did you mean 'navigation'"),
        ({"states": ["psi_N", "psi_E"]}, "filter.states", "navigation states"),
        ({"states": 3}, "filter.states", "a name or a list of names"),
        (
            {"states": "navigation", "process_noise": {"drift_B1_N": {"sigma": "0.001 deg/hr"}}},
            "filter.process_noise.drift_B1_N",
            "not a state of the filter",
        ),
        (
            {"states": "navigation", "process_noise": {"dv_N": {"sigma": "3 arcsec"}}},
            "filter.process_noise.dv_N.sigma",
            "velocity",
        ),
        (
            {"states": "navigation", "process_noise": {"dv_N": {"sigm": "0.1 ft/s"}}},
            "filter.process_noise.dv_N.sigm",
            "did you mean 'sigma'",
        ),
        ({"states": "navigation", "initial_sigma": {"dr_N": "-3 m"}}, "filter.initial_sigma.dr_N", ">= 0"),
        ({"state": "navigation"}, "filter.state", "did you mean 'states'"),
    ],
)
def test_a_bad_filter_block_names_its_key(block, key, words):
    doc = lab_document()
    doc["filter"] = block
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(doc)
    assert err.value.path == key and words in err.value.message


def test_filter_states_are_checked_against_the_truth_model_run():
    scenario = aided_lab("micron45")
    with pytest.raises(ScenarioError) as err:
        filter_design(scenario, model="exact")
    assert err.value.path == "filter.states[9]" and "did you mean 'drift_B1_x'" in err.value.message


@pytest.mark.parametrize("model", ["micron45", "exact"])
def test_update_times_off_the_steps_split_them_as_propagate_does(model):
    """An update at 90 s with 60-s steps: the plan splits the step, and the optimal filter is propagate's aided run."""
    scenario = aided_lab(
        model,
        {"states": ALL_STATES[model]},
        hours=1,
        measurements=[{"type": "position", "sigma": "30 m", "at": ["90 s", "1530 s"]}],
    )
    result = filter_design(scenario)
    assert len(result.gains) == 2
    assert _relative(result.true_variance, propagate(scenario).variance[:, :9]) < 1e-9
    assert np.all(result.true_variance[-1, 6:8] < _unaided(scenario).variance[-1, 6:8])


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda doc: doc.pop("filter"), "filter: missing"),
        (lambda doc: doc["filter"].update(states=["navigation", "drift_B1_X"]), "filter.states[1]: unknown state"),
    ],
)
def test_the_command_refuses_in_one_line_and_writes_nothing(tmp_path, edit, words):
    import yaml

    doc = yaml.safe_load(SHIPPED.read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    edit(doc)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["filter", str(path), "-o", str(out)])
    assert res.exit_code == 2, res.output
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in res.output
    assert not out.exists() or not any(out.iterdir())


# --- the command --------------------------------------------------------------------------


@pytest.mark.slow
def test_the_command_writes_true_and_believed_sigma_and_the_budget(tmp_path):
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["filter", str(SHIPPED), "-o", str(out), "--plot"])
    assert res.exit_code == 0, res.output
    assert {p.name for p in out.iterdir()} >= {"rms.csv", "filter_rms.csv", "budget.csv", "summary.json", "filter.png"}
    true = np.loadtxt(out / "rms.csv", delimiter=",", skiprows=1)
    believed = np.loadtxt(out / "filter_rms.csv", delimiter=",", skiprows=1)
    header = (out / "rms.csv").read_text().splitlines()[0]
    assert header == (out / "filter_rms.csv").read_text().splitlines()[0]
    assert header.split(",")[:4] == ["t [s]", "psi_N [arcsec]", "psi_E [arcsec]", "psi_D [arcsec]"]
    assert true.shape == believed.shape == (721, 10)
    budget = (out / "budget.csv").read_text().splitlines()
    assert budget[0] == "source,group," + ",".join(header.split(",")[1:])
    total = np.array(budget[-1].split(",")[2:], float)
    np.testing.assert_allclose(total, true[-1, 1:], rtol=1e-10)
    shares = np.array([row.split(",")[2:] for row in budget[1:-1]], float)
    np.testing.assert_allclose(np.sqrt(np.sum(shares**2, axis=0)), total, rtol=1e-8)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_filter_states"] == 12 and summary["n_truth_states"] == 45
    assert len(summary["update_times_s"]) == 12
    assert summary["checks"]["closure"] < 1e-9
    assert "largest true/believed" in res.output and "dr_N" in res.output


def test_the_shipped_scenario_is_a_filter_design_case():
    scenario = load_scenario(SHIPPED)
    assert scenario.filter.states[9:] == tuple(GYRO_BIAS["micron45"])
    assert scenario.measurements[0].type == "position" and scenario.measurements[0].times.size == 12
