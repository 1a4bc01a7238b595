"""Every result's ``to_dataframe()`` (and ``to_xarray()``): layout, units and values, on small runs.

Each frame is checked against the result's own arrays: in SI (``display=False``) the values are
the arrays, in display units they are the arrays divided by the unit's SI value as
:mod:`micron_cov.units` defines it (ARCSEC, NM, KTS, FT …), never by the factor the method used.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import subprocess
import sys

import numpy as np
import pytest
from lab import ROOT, lab_document, lab_scenario

import micron_cov
from micron_cov.analysis.evaluation import DEFAULT_TARGETS, STATISTICS, sample_histories
from micron_cov.analysis.filter_design import sample_filter
from micron_cov.analysis.identify import measurement_variances, run_model, run_scenario, synthetic_values
from micron_cov.dataframes import MissingExtraError
from micron_cov.mcsp import Rates
from micron_cov.scenario.run_file import RunRecord
from micron_cov.sources import constant_sources
from micron_cov.states import NAV_STATES, nav_states
from micron_cov.units import ARCMIN, ARCSEC, DEG_PER_HR, FT, HR, KTS, NM

NAV = tuple(s.name for s in NAV_STATES)
#: SI value of the display unit of each navigation state at the lab scenario's defaults.
LAB_UNIT = {"psi": ("arcsec", ARCSEC), "dv": ("kts", KTS), "dr": ("nm", NM)}
#: ... but for the vertical channel, in feet.
LAB_VERTICAL_UNIT = {"dv_D": ("ft/s", FT), "dr_D": ("ft", FT)}
RATES = Rates(16, 16, 4)


def _unit(name):
    return LAB_VERTICAL_UNIT.get(name, LAB_UNIT[name.split("_")[0]])


def _assert_state_columns(display, si, names, arrays, fmt="{name}", times=None):
    """``display`` and ``si`` frames hold ``arrays[:, j]`` per state (``fmt`` names the column)."""
    for j, name in enumerate(names):
        unit, factor = _unit(name)
        col = fmt.format(name=name)
        np.testing.assert_array_equal(si[col].to_numpy(), arrays[:, j])
        np.testing.assert_allclose(display[f"{col} [{unit}]"].to_numpy() * factor, arrays[:, j], rtol=1e-13, atol=0)
    if times is not None:
        for frame in (display, si):
            assert frame.index.name == "t [s]"
            np.testing.assert_array_equal(frame.index.to_numpy(), times)


# --- small runs, each made once -------------------------------------------------------


@functools.lru_cache(maxsize=1)
def short_lab():
    """The lab case for 2 hr, a row every 30 min."""
    return lab_scenario(duration=2 * HR, output_step=1800.0)


@functools.lru_cache(maxsize=1)
def budget():
    return micron_cov.error_budget(short_lab())


@functools.lru_cache(maxsize=1)
def montecarlo():
    return micron_cov.monte_carlo(short_lab(), 50, seed=1)


@functools.lru_cache(maxsize=1)
def filter_run():
    return micron_cov.filter_design(micron_cov.load_scenario(ROOT / "scenarios" / "lab_filter_design.yaml"))


@functools.lru_cache(maxsize=1)
def ensemble():
    short = lab_scenario(duration=60.0, step=30.0)
    return micron_cov.simulate_ensemble(short, seed=2, trials=3, rates=RATES, keep=True)


@functools.lru_cache(maxsize=1)
def identification():
    lab = lab_scenario()
    scenario = run_scenario(lab, 2 * HR, 600.0)
    states = ("dv_N", "dv_E", "dr_N", "dr_E")
    rng = np.random.default_rng(4)
    prior = np.array([s.sigma for s in constant_sources(scenario)])
    model = run_model(scenario, scenario.output_times(), states)
    values = synthetic_values(model, prior * rng.standard_normal(prior.size), measurement_variances(states), rng)
    return micron_cov.identify([(scenario, RunRecord("run_a", scenario.output_times(), states, values))])


# --- the package ------------------------------------------------------------------------


def test_dir_lists_the_public_names_imported_on_first_use():
    names = dir(micron_cov)
    for name in (
        "load_scenario",
        "propagate",
        "error_budget",
        "monte_carlo",
        "run_sweep",
        "compare_models",
        "simulate",
        "simulate_ensemble",
        "align",
        "filter_design",
        "run_metrics",
        "predict_metrics",
        "identify",
        "Result",
        "ScenarioError",
        "__version__",
    ):
        assert name in names and name in micron_cov.__all__, name
    assert "_LAZY" not in names
    for name in micron_cov.__all__:
        assert callable(getattr(micron_cov, name)) or name == "__version__", name
    assert micron_cov.error_budget.__module__ == "micron_cov.analysis.budget"
    assert micron_cov.simulate.__module__ == "micron_cov.mcsp.simulate"


def test_import_and_dir_load_nothing_heavy():
    code = (
        "import sys, micron_cov; names = dir(micron_cov); "
        "print(sorted(m for m in ('numpy', 'pandas', 'xarray', 'micron_cov.analysis', 'micron_cov.mcsp') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("module, extra", [("pandas", "pandas"), ("xarray", "xarray")])
def test_a_missing_extra_is_named(monkeypatch, module, extra):
    monkeypatch.setitem(sys.modules, module, None)  # import pandas / xarray now raises ImportError
    method = budget().to_dataframe if module == "pandas" else budget().to_xarray
    with pytest.raises(
        ImportError,
        match=rf"needs {module}, an optional extra of micron-cov: "
        rf"pip install 'micron-cov\[{extra}\]'",
    ) as info:
        method()
    assert isinstance(info.value, MissingExtraError) and isinstance(info.value, micron_cov.MicronCovError)


def test_result_frame_without_pandas_names_the_extra(monkeypatch):
    result = micron_cov.propagate(lab_scenario(duration=600.0))
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(MissingExtraError, match=r"Result\.to_dataframe\(\) needs pandas"):
        result.to_dataframe()


# --- covariance results ----------------------------------------------------------------------


def test_result_frame():
    result = micron_cov.propagate(short_lab())
    display, si = result.to_dataframe(), result.to_dataframe(display=False)
    assert display.shape == si.shape == (5, 45)
    assert list(si.columns) == list(result.names)
    assert list(display.columns)[:9] == [f"{n} [{_unit(n)[0]}]" for n in NAV]
    _assert_state_columns(display, si, NAV, result.rms[:, :9], times=result.times)


def test_budget_frames_at_the_end_and_the_peak():
    b = budget()
    end, si = b.to_dataframe(), b.to_dataframe(display=False)
    assert end.shape == (35, 10) and end.index.name == "source" and list(end.index) == list(b.names)
    assert list(end.columns) == ["group"] + [f"{n} [{_unit(n)[0]}]" for n in NAV]
    assert list(si.columns) == ["group"] + list(NAV)
    assert list(end["group"]) == [s.group for s in b.sources]
    _assert_state_columns(end, si, NAV, b.rms("end"))
    peak = b.to_dataframe(at="peak", display=False)
    np.testing.assert_array_equal(peak[list(NAV)].to_numpy(), b.rms("peak"))
    grouped = b.to_dataframe(grouped=True)
    assert grouped.index.name == "group" and tuple(grouped.index) == b.groups() and "group" not in grouped.columns
    np.testing.assert_allclose(
        grouped["psi_D [arcsec]"].to_numpy() * ARCSEC, b.rms("end", grouped=True)[:, 2], rtol=1e-13
    )
    # the squares of the rows add up to the run's variance
    np.testing.assert_allclose((si[list(NAV)].to_numpy() ** 2).sum(axis=0), b.total[-1], rtol=1e-12)


def test_budget_history_frame_and_xarray():
    b = budget()
    history = b.to_dataframe(at="history", display=False)
    assert history.shape == (5 * 35, 9) and list(history.index.names) == ["t [s]", "source"]
    one = history.xs("mesg1.bias_drift.x", level="source")
    j = b.names.index("mesg1.bias_drift.x")
    np.testing.assert_array_equal(one.index.to_numpy(), b.times)
    np.testing.assert_array_equal(one.to_numpy(), np.sqrt(b.variance[:, j, :]))
    shown = b.to_dataframe(at="history").xs(b.times[-1], level="t [s]")
    np.testing.assert_allclose(shown["dr_N [nm]"].to_numpy() * NM, b.rms("end")[:, 6], rtol=1e-13)
    with pytest.raises(ValueError, match="at must be"):
        b.to_dataframe(at="middle")
    xa = b.to_xarray()
    assert xa.dims == ("t [s]", "source", "state") and xa.shape == (5, 35, 9) and xa.name == "rms"
    assert list(xa["unit"].values) == [_unit(n)[0] for n in NAV] and list(xa["state"].values) == list(NAV)
    np.testing.assert_allclose(xa.sel(state="psi_D").values * ARCSEC, np.sqrt(b.variance[:, :, 2]), rtol=1e-13)
    xs = b.to_xarray(display=False, grouped=True)
    assert xs.dims == ("t [s]", "group", "state") and set(xs["unit"].values) == {"SI"}
    np.testing.assert_array_equal(xs.values, np.sqrt(b.group_variance()))


def test_montecarlo_frame():
    mc = montecarlo()
    display, si = mc.to_dataframe(), mc.to_dataframe(display=False)
    assert display.shape == (5, 9 * 5)
    assert list(si.columns)[:5] == ["psi_N mc", "psi_N cov", "psi_N band_lo", "psi_N band_hi", "psi_N mean"]
    lo, hi = mc.band(0.99)
    for what, values in (("mc", mc.rms), ("cov", mc.cov_rms), ("band_lo", lo), ("band_hi", hi), ("mean", mc.mean)):
        _assert_state_columns(display, si, NAV, values[:, :9], fmt="{name} " + what, times=mc.times)
    one = mc.to_dataframe(level=0.9, states=["dr_N"], display=False)
    assert list(one.columns) == ["dr_N mc", "dr_N cov", "dr_N band_lo", "dr_N band_hi", "dr_N mean"]
    np.testing.assert_array_equal(one["dr_N band_hi"].to_numpy(), mc.band(0.9)[1][:, 6])


def test_sweep_frame_with_a_failed_point():
    document = lab_document()
    document["time"] = {"duration": "1 hr", "step": "60 s"}
    settings = [
        micron_cov.parse_set("site.latitude=0 deg,95 deg"),
        micron_cov.parse_set("errors.mesg1.bias_drift[0]=0.01 deg/hr,0.02 deg/hr"),
    ]
    points = micron_cov.run_sweep(document, settings, ["psi_D", "dr_E"], base_dir=ROOT / "scenarios")
    assert isinstance(points, list) and len(points) == 4
    display, si = points.to_dataframe(), points.to_dataframe(display=False)
    assert display.index.name == "point" and list(display.index) == [0, 1, 2, 3]
    assert list(display.columns) == [
        "site.latitude",
        "errors.mesg1.bias_drift[0]",
        "psi_D [arcsec]",
        "dr_E [nm]",
        "error",
    ]
    assert list(si.columns) == ["site.latitude", "errors.mesg1.bias_drift[0]", "psi_D", "dr_E", "error"]
    assert list(display["site.latitude"]) == ["0 deg", "0 deg", "95 deg", "95 deg"]
    assert list(display["errors.mesg1.bias_drift[0]"]) == ["0.01 deg/hr", "0.02 deg/hr"] * 2
    for i, p in enumerate(points):
        if p.error is None:
            assert si.loc[i, "psi_D"] == p.outputs["psi_D"]
            assert display.loc[i, "dr_E [nm]"] * NM == pytest.approx(p.outputs["dr_E"], rel=1e-13)
            assert not isinstance(display.loc[i, "error"], str)
        else:
            assert np.isnan(display.loc[i, "psi_D [arcsec]"]) and display.loc[i, "error"] == p.error
    assert [p.error is None for p in points] == [True, True, False, False]


def test_compare_frame():
    comparison = micron_cov.compare_models(short_lab())
    display, si = comparison.to_dataframe(), comparison.to_dataframe(display=False)
    assert display.shape == (5, 27)
    assert list(si.columns)[:3] == ["psi_N micron45", "psi_N exact", "psi_N ratio [-]"]
    _assert_state_columns(
        display, si, NAV, comparison.baseline.rms[:, :9], fmt="{name} micron45", times=comparison.times
    )
    _assert_state_columns(display, si, NAV, comparison.candidate.rms[:, :9], fmt="{name} exact")
    np.testing.assert_array_equal(si[[f"{n} ratio [-]" for n in NAV]].to_numpy(), comparison.ratio())
    np.testing.assert_array_equal(display[[f"{n} ratio [-]" for n in NAV]].to_numpy(), comparison.ratio())


def test_alignment_frame():
    alignment = micron_cov.align(micron_cov.load_scenario(ROOT / "scenarios" / "lab_alignment.yaml"))
    display, si = alignment.to_dataframe(), alignment.to_dataframe(display=False)
    assert display.shape == si.shape == (alignment.times.size, len(alignment.states))
    assert list(si.columns) == list(alignment.names)
    assert list(display.columns) == [f"{s.name} [{s.unit}]" for s in alignment.states]
    _assert_state_columns(display, si, NAV, alignment.rms[:, :9], times=alignment.times)


def test_filter_frames():
    result = filter_run()
    display, si = result.to_dataframe(), result.to_dataframe(display=False)
    assert display.shape == (result.times.size, 18)
    assert list(si.columns)[:2] == ["psi_N true", "psi_N believed"]
    units = {s.name: s.unit for s in result.states}
    assert all(units[n] == _unit(n)[0] for n in NAV)  # the scenario keeps the default units
    _assert_state_columns(display, si, NAV, result.true_rms, fmt="{name} true", times=result.times)
    _assert_state_columns(display, si, NAV, result.believed_rms, fmt="{name} believed")
    sample = sample_filter(result, 20, seed=1)
    shown, raw = sample.to_dataframe(states=result.states), sample.to_dataframe(display=False)
    assert shown.shape == (sample.times.size, 18) and list(raw.columns)[:2] == ["psi_N rms", "psi_N mean"]
    _assert_state_columns(shown, raw, NAV, sample.rms, fmt="{name} rms", times=sample.times)
    _assert_state_columns(shown, raw, NAV, sample.mean, fmt="{name} mean")


# --- evaluate, predict, identify ------------------------------------------------------------

METRIC_COLUMNS = (
    ("radial_error_rate", "nm/hr", NM / HR, "radial_rate"),
    ("velocity_time_rms_N", "ft/s", FT, ("velocity", 0)),
    ("velocity_time_rms_E", "ft/s", FT, ("velocity", 1)),
    ("radial_error_rate_origin", "nm/hr", NM / HR, "radial_rate_origin"),
    ("vertical_velocity_time_rms", "ft/s", FT, "vertical_velocity"),
    ("tilt_time_rms_N", "arcmin", ARCMIN, ("tilt", 0)),
    ("tilt_time_rms_E", "arcmin", ARCMIN, ("tilt", 1)),
    ("initial_azimuth_error", "arcmin", ARCMIN, "initial_azimuth"),
    ("duration", "hr", HR, "duration"),
)


def _metric(metrics, field):
    if isinstance(field, tuple):
        return getattr(metrics, field[0])[:, field[1]]
    return getattr(metrics, field)


def test_evaluate_metrics_frame(tmp_path):
    from micron_cov.scenario.run_file import write_run

    times, histories = sample_histories(dataclasses.replace(short_lab(), output_step=600.0), 3, seed=5)
    paths = [
        write_run(tmp_path / f"r{i}.csv", RunRecord(f"r{i}", times, NAV[3:], h[:, 3:], {"type": "scorsby"}))
        for i, h in enumerate(histories)
    ]  # no ψ: the tilts and the azimuth are NaN
    metrics = micron_cov.run_metrics(micron_cov.read_runs(paths))
    display, si = metrics.to_dataframe(), metrics.to_dataframe(display=False)
    assert display.index.name == "run" and list(display.index) == ["r0", "r1", "r2"]
    assert list(display.columns) == [f"{n} [{u}]" for n, u, _, _ in METRIC_COLUMNS] + ["type", "group"]
    assert list(si.columns) == [n for n, _, _, _ in METRIC_COLUMNS] + ["type", "group"]
    for name, unit, factor, field in METRIC_COLUMNS:
        np.testing.assert_array_equal(si[name].to_numpy(), _metric(metrics, field))
        np.testing.assert_allclose(display[f"{name} [{unit}]"].to_numpy() * factor, _metric(metrics, field), rtol=1e-13)
    assert np.isnan(si["tilt_time_rms_N"]).all() and list(si["type"]) == ["scorsby"] * 3
    assert list(si["group"]) == list(metrics.groups)


def test_predict_metrics_and_summary_frames():
    metrics = micron_cov.predict_metrics(dataclasses.replace(short_lab(), output_step=600.0), 30, seed=1)
    frame = metrics.to_dataframe()
    assert frame.shape == (30, 11) and frame.index[0] == "sample_00001" and set(frame["type"]) == {"predicted"}
    summary = metrics.summary_dataframe()
    assert list(summary.index) == [s.key for s in STATISTICS]
    assert list(summary.columns) == ["label", "unit", "value", "target", "pass"]
    si = metrics.summary_dataframe(display=False)
    assert "unit" not in si.columns
    cep = next(s for s in STATISTICS if s.key == "cep_rate")
    assert si.loc["cep_rate", "value"] == float(np.median(metrics.radial_rate))
    assert summary.loc["cep_rate", "value"] * (NM / HR) == pytest.approx(si.loc["cep_rate", "value"], rel=1e-13)
    assert summary.loc["cep_rate", "unit"] == cep.unit == "nm/hr"
    assert summary.loc["cep_rate", "target"] == pytest.approx(1.0) and si.loc["cep_rate", "target"] == NM / HR
    assert np.isnan(summary.loc["cep_rate_origin", "target"]) and summary.loc["cep_rate_origin", "pass"] is None
    assert summary.loc["cep_rate", "pass"] == (si.loc["cep_rate", "value"] <= NM / HR)
    strict = metrics.summary_dataframe(targets=[dataclasses.replace(DEFAULT_TARGETS[0], value=0.0)])
    assert strict.loc["cep_rate", "pass"] is False
    assert strict["target"].notna().sum() == 1


def test_identification_frames():
    ident = identification()
    display, si = ident.to_dataframe(), ident.to_dataframe(display=False)
    n_markov = len(ident.markov.names)
    assert display.shape == (29 + n_markov, 9) and display.index.name == "parameter"
    assert list(display.index[:29]) == list(ident.names)
    assert list(display.columns) == [
        "source",
        "run",
        "kind",
        "unit",
        "prior_sigma",
        "estimate",
        "posterior_sigma",
        "rms_given_runs",
        "observable",
    ]
    assert "unit" not in si.columns
    constants = si.iloc[:29]
    np.testing.assert_array_equal(constants["prior_sigma"].to_numpy(), ident.prior)
    np.testing.assert_array_equal(constants["estimate"].to_numpy(), ident.estimate)
    np.testing.assert_array_equal(constants["posterior_sigma"].to_numpy(), ident.sigma)
    np.testing.assert_array_equal(constants["observable"].to_numpy(), ident.observable)
    assert display.loc["initial.psi.D", "unit"] == "arcsec" and display.loc["mesg1.bias_drift.x", "unit"] == "deg/hr"
    assert display.loc["initial.psi.D", "estimate"] * ARCSEC == pytest.approx(
        si.loc["initial.psi.D", "estimate"], rel=1e-13
    )
    assert display.loc["mesg1.bias_drift.x", "posterior_sigma"] * DEG_PER_HR == pytest.approx(
        si.loc["mesg1.bias_drift.x", "posterior_sigma"], rel=1e-13
    )
    markov = si.iloc[29:]
    assert set(markov["kind"]) == {"markov"} and set(constants["kind"]) == {"constant"}
    np.testing.assert_array_equal(markov["estimate"].to_numpy(), ident.markov.rms)
    corr = ident.correlation_dataframe()
    assert corr.shape == (29, 29) and list(corr.columns) == list(ident.names)
    np.testing.assert_array_equal(corr.to_numpy(), ident.correlation)


# --- the MCSP ---------------------------------------------------------------------------------


def test_trial_frame():
    short = lab_scenario(duration=60.0, step=30.0)
    trial = micron_cov.simulate(short, micron_cov.draw_errors(short, 1), rates=RATES)
    display, si = trial.to_dataframe(), trial.to_dataframe(display=False)
    assert display.shape == (3, 9) and list(si.columns) == list(NAV)
    _assert_state_columns(display, si, NAV, trial.errors, times=trial.times)
    feet = trial.to_dataframe(states=nav_states({"dr": "ft", "dv": "ft/s"}))
    np.testing.assert_allclose(feet["dr_N [ft]"].to_numpy() * FT, trial.errors[:, 6], rtol=1e-13)
    np.testing.assert_allclose(feet["dv_E [ft/s]"].to_numpy() * FT, trial.errors[:, 4], rtol=1e-13)


def test_ensemble_frame_and_xarray():
    ens = ensemble()
    display, si = ens.to_dataframe(), ens.to_dataframe(display=False)
    assert display.shape == (3, 9)
    _assert_state_columns(display, si, NAV, ens.rms, times=ens.times)
    xa = ens.to_xarray()
    assert xa.dims == ("trial", "t [s]", "state") and xa.shape == (3, 3, 9) and xa.name == "errors"
    np.testing.assert_array_equal(xa["trial"].values, [0, 1, 2])
    np.testing.assert_allclose(xa.sel(state="dv_N").values * KTS, ens.errors[:, :, 3], rtol=1e-13)
    np.testing.assert_array_equal(ens.to_xarray(display=False).values, ens.errors)
    # the RMS over the kept trials is the ensemble's RMS
    np.testing.assert_allclose(np.sqrt((ens.to_xarray(display=False) ** 2).mean("trial")).values, ens.rms, rtol=1e-12)
    with pytest.raises(ValueError, match="keep=True"):
        dataclasses.replace(ens, errors=None).to_xarray()


def test_allan_fit_frame():
    from micron_cov.analysis.allan import fit_record, synthetic_record

    n, b = 2e-6, 1e-6
    fit = fit_record(synthetic_record(20_000, 0.1, white=n, bias_instability=b, seed=1), 0.1)
    frame = fit.to_dataframe()
    assert list(frame.index) == ["white", "bias_instability", "correlation_time", "random_walk"]
    assert frame.loc["white", "value_si"] == fit.white and frame.loc["white", "sigma_si"] == fit.sigma["white"]


def test_noise_fit_frame():
    from micron_cov.mcsp.noise_fit import NoiseFit

    fit = NoiseFit(math.radians(1e-3) / 60.0, 4.8 * 9.80665e-6, 1e-6, 5e-6, (1.0, 300.0), 50, 0.38)
    frame = fit.to_dataframe()
    assert list(frame.index) == ["angle_random_walk", "velocity_random_walk"]
    np.testing.assert_allclose(frame["value"], [1e-3, 4.8], rtol=1e-14)
    assert list(frame["unit"]) == ["deg/sqrt(hr)", "ug/sqrt(Hz)"]
    assert frame.loc["velocity_random_walk", "sigma_si"] == 5e-6
