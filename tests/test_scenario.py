"""Scenario loader: valid files give the right SI numbers; every malformed input a ScenarioError."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from micron_cov.errors import ScenarioError
from micron_cov.frames import euler_to_dcm, rotation_defect
from micron_cov.scenario.loader import ERRORS, Quantity, Triad, load_scenario, scenario_from_dict
from micron_cov.scenario.spec import AttitudeEvent
from micron_cov.sources import BLOCKS
from micron_cov.units import ARCMIN, ARCSEC, DEG_PER_HR, FT, G0, UG

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))
EQ_3_3_8 = np.array([[0.816, -0.408, -0.408], [0, -0.707, 0.707], [-0.577, -0.577, -0.577]])
DEG = math.pi / 180.0
HR = 3600.0

BASE = {
    "name": "name: test",
    "site": 'site:\n  latitude: "33.835 deg"',
    "attitude": "attitude:\n  C_ML: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]",
    "rsa": "rsa:\n  gamma1: [0, 0, -1]\n  gamma2: [1, 0, 0]",
    "time": 'time:\n  duration: "12 hr"\n  step: "60 s"',
}


def scenario_text(extra="", **sections):
    """A minimal valid scenario; ``section=None`` drops a section, a string replaces it."""
    parts = dict(BASE, **sections)
    body = "\n".join(text for text in parts.values() if text is not None)
    return body + "\n" + textwrap.dedent(extra)


def write(tmp_path, text, name="scenario.yaml"):
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def load(tmp_path, extra="", **sections):
    return load_scenario(write(tmp_path, scenario_text(extra, **sections)))


def error_of(tmp_path, extra="", **sections):
    with pytest.raises(ScenarioError) as info:
        load(tmp_path, extra, **sections)
    return info.value


def assert_error(err, path, *fragments):
    assert err.path == path, str(err)
    for fragment in fragments:
        assert fragment in err.message, str(err)


# --- valid files ---------------------------------------------------------------------------
@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_every_scenario_file_loads(path):
    scenario = load_scenario(path)
    assert scenario.source == str(path)
    assert scenario.name == path.stem
    if not scenario.moving:  # the moving scenarios are checked in tests/test_trajectory_scenario.py
        assert scenario.latitude == pytest.approx(33.835 * DEG, abs=1e-15)
    assert rotation_defect(scenario.C_ML) < 1e-12


def test_scenario_files_exist():
    names = {p.name for p in SCENARIOS}
    assert {
        "lab_anaheim.yaml",
        "fig_3_3_2.yaml",
        "fig_3_3_3.yaml",
        "lab_anaheim_heading_change.yaml",
        "mesg_perfect.yaml",
        "mesg_nominal.yaml",
        "mesg_calibration_only.yaml",
        "mesg_reduced_preload.yaml",
    } <= names


def test_lab_anaheim_si_values():
    s = load_scenario(ROOT / "scenarios" / "lab_anaheim.yaml")
    assert s.model == "micron45"
    assert (s.duration, s.step, s.tau_vertical, s.zeta) == (12 * HR, 60.0, 100.0, 0.7)
    np.testing.assert_array_equal(s.gamma1, [0, 0, -1])
    np.testing.assert_array_equal(s.gamma2, [1, 0, 0])
    e = s.errors
    np.testing.assert_allclose(e["initial.psi"], [20 * ARCSEC, 20 * ARCSEC, 3 * ARCMIN], rtol=1e-15)
    np.testing.assert_allclose(e["initial.velocity"], [0.1 * FT] * 3, rtol=1e-15)
    np.testing.assert_allclose(e["initial.position"], [100 * FT, 100 * FT, 50 * FT], rtol=1e-15)
    for gyro in ("mesg1", "mesg2"):  # from models/mesg_nominal.yaml
        np.testing.assert_allclose(e[f"{gyro}.bias_drift"], [0.01 * DEG_PER_HR] * 3, rtol=1e-15)
        np.testing.assert_allclose(e[f"{gyro}.aro_scale_factor"], [1e-4] * 3, rtol=1e-15)
    np.testing.assert_allclose(e["accelerometer.bias"], [50 * UG] * 3, rtol=1e-15)
    np.testing.assert_allclose(e["accelerometer.scale_factor"], [100e-6] * 3, rtol=1e-15)
    np.testing.assert_allclose(e["accelerometer.random"], [10 * UG] * 3, rtol=1e-15)
    np.testing.assert_allclose(e["random_drift"], [0.002 * DEG_PER_HR] * 3, rtol=1e-15)
    np.testing.assert_allclose(e["mass_unbalance.error"], [0.001 * DEG_PER_HR / G0], rtol=1e-15)
    np.testing.assert_allclose(e["altimeter.bias"], [50 * FT], rtol=1e-15)
    assert s.mass_unbalance_coefficient == pytest.approx(0.1 * DEG_PER_HR / G0, rel=1e-15)
    np.testing.assert_array_equal(s.correlation_times["accelerometer.random"], [600.0] * 3)
    np.testing.assert_array_equal(s.correlation_times["random_drift"], [HR] * 3)
    assert s.events == ()
    assert s.output_units == REPORT_UNITS


def test_every_block_present_with_its_size():
    s = load_scenario(ROOT / "scenarios" / "lab_anaheim.yaml")
    assert set(s.errors) == {b.key for b in BLOCKS}
    for b in BLOCKS:
        assert s.errors[b.key].shape == (b.size,)


def test_errors_table_matches_sources_blocks():
    for b in BLOCKS:
        spec = ERRORS
        for key in b.key.split("."):
            spec = spec.fields[key]
        if b.markov and not b.noise:  # the IMU-noise keys hold their level directly
            spec = spec.fields["sigma"]
        assert isinstance(spec, Triad if b.size == 3 else Quantity), b.key
        assert (spec.kind, spec.sign) == (b.kind, "nonneg"), b.key


def test_fig_3_3_2_drift_exact_in_si():
    s = load_scenario(ROOT / "scenarios" / "fig_3_3_2.yaml")
    expected = 0.005 * math.pi / 180 / 3600
    assert abs(s.errors["mesg1.bias_drift"][0] / expected - 1) < 1e-15
    assert s.duration == 750 * 60.0 and s.step == 60.0
    nonzero = {k for k, v in s.errors.items() if np.any(v != 0)}
    assert nonzero == {"mesg1.bias_drift"}
    np.testing.assert_array_equal(s.errors["mesg1.bias_drift"][1:], 0.0)


def test_fig_3_3_3_only_aro_x():
    s = load_scenario(ROOT / "scenarios" / "fig_3_3_3.yaml")
    nonzero = {k for k, v in s.errors.items() if np.any(v != 0)}
    assert nonzero == {"mesg1.aro_scale_factor"}
    np.testing.assert_allclose(s.errors["mesg1.aro_scale_factor"], [1e-4, 0, 0], rtol=1e-15)
    assert s.duration == 12.5 * HR


def test_heading_change_event():
    s = load_scenario(ROOT / "scenarios" / "lab_anaheim_heading_change.yaml")
    assert len(s.events) == 1 and isinstance(s.events[0], AttitudeEvent)
    assert s.events[0].time == 4 * HR
    np.testing.assert_allclose(s.events[0].C_ML, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


@pytest.mark.parametrize(
    "level, drift, aro",
    [
        ("perfect", 0.0, 0.0),
        ("nominal", 0.0100, 0.100),
        ("calibration_only", 0.0092, 0.078),
        ("reduced_preload", 0.0070, 0.110),
    ],
)
def test_mesg_variation_scenarios_use_table_2_2_1(level, drift, aro):
    s = load_scenario(ROOT / "scenarios" / f"mesg_{level}.yaml")
    for gyro in ("mesg1", "mesg2"):
        np.testing.assert_allclose(s.errors[f"{gyro}.bias_drift"], [drift * DEG_PER_HR] * 3, rtol=1e-15)
        np.testing.assert_allclose(s.errors[f"{gyro}.aro_scale_factor"], [aro * 1e-3] * 3, rtol=1e-15)
    lab = load_scenario(ROOT / "scenarios" / "lab_anaheim.yaml")
    for key in ("accelerometer.bias", "initial.psi", "random_drift", "altimeter.bias"):
        np.testing.assert_array_equal(s.errors[key], lab.errors[key])
    assert "Table 2.2-1" in load_yaml(ROOT / "models" / f"mesg_{level}.yaml")["description"]


def load_yaml(path):
    import yaml

    return yaml.safe_load(path.read_text())


def test_eq_3_3_8_orthonormalised_with_note(tmp_path):
    s = load(
        tmp_path, attitude="attitude:\n  C_ML: [[0.816, -0.408, -0.408], [0, -0.707, 0.707], [-0.577, -0.577, -0.577]]"
    )
    assert rotation_defect(s.C_ML) < 1e-12
    assert np.linalg.det(s.C_ML) == pytest.approx(1.0, abs=1e-12)
    assert np.max(np.abs(s.C_ML - EQ_3_3_8)) < 1e-3
    assert "attitude.C_ML orthonormalised (largest |CᵀC−I| was 1.2e-03)" in s.notes
    # γ1 along the case diagonal (1, 1, 1)/√3 (docs/model.md §5)
    np.testing.assert_allclose(s.C_ML.T @ s.gamma1, np.ones(3) / np.sqrt(3), atol=1e-3)


def test_exact_rotation_is_kept_without_note(tmp_path):
    s = load(tmp_path)
    np.testing.assert_array_equal(s.C_ML, np.eye(3))
    assert not any("orthonormalised" in n for n in s.notes)


def test_euler_heading_90(tmp_path):
    s = load(tmp_path, attitude='attitude:\n  euler: {roll: "0 deg", pitch: "0 deg", heading: "90 deg"}')
    np.testing.assert_allclose(s.C_ML, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


def test_euler_general_matches_frames(tmp_path):
    s = load(tmp_path, attitude='attitude:\n  euler: {roll: "10 deg", pitch: "-5 deg", heading: "200 deg"}')
    np.testing.assert_allclose(s.C_ML, euler_to_dcm(10 * DEG, -5 * DEG, 200 * DEG), atol=1e-15)
    assert rotation_defect(s.C_ML) < 1e-14


def test_rsa_normalised_with_note(tmp_path):
    s = load(tmp_path, rsa="rsa:\n  gamma1: [0, 0, -2]\n  gamma2: [3, 4, 0]")
    np.testing.assert_allclose(s.gamma1, [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(s.gamma2, [0.6, 0.8, 0], atol=1e-15)
    assert "rsa.gamma1 normalised (its length was 2)" in s.notes
    assert "rsa.gamma2 normalised (its length was 5)" in s.notes


def test_non_orthogonal_rsas_noted_for_micron45(tmp_path):
    s = load(tmp_path, rsa="rsa:\n  gamma1: [0, 0, -1]\n  gamma2: [1, 0, -0.1]")
    assert any("orthogonal" in n for n in s.notes)
    s = load(tmp_path, rsa="rsa:\n  gamma1: [0, 0, -1]\n  gamma2: [1, 0, -0.1]", name="model: exact")
    assert not any("orthogonal" in n for n in s.notes)


def test_yaml_1_2_exponent_numbers(tmp_path):
    s = load(
        tmp_path, rsa="rsa:\n  gamma1: [1e-3, 0, -1]\n  gamma2: [1, 0, 1e-3]", extra="vertical_channel: {zeta: 7e-1}\n"
    )
    assert s.zeta == 0.7
    assert s.gamma1[0] == pytest.approx(1e-3, rel=1e-6)


def test_defaults(tmp_path):
    s = load(tmp_path, name=None)
    assert s.name == "scenario"  # the file stem
    assert s.model == "micron45"
    assert (s.tau_vertical, s.zeta) == (100.0, 0.7)
    assert (s.constants.earth_radius, s.constants.gravity, s.constants.earth_rate) == (6378137.0, 9.80665, 7.292115e-5)
    assert s.mass_unbalance_coefficient == 0.0
    assert s.output_units == REPORT_UNITS
    for b in BLOCKS:
        np.testing.assert_array_equal(s.errors[b.key], np.zeros(b.size))
    for key in ("random_drift", "accelerometer.random"):
        assert np.all(np.isinf(s.correlation_times[key]))


def test_constants_override(tmp_path):
    s = load(
        tmp_path,
        extra="""\
        constants:
          earth_radius: "6371 km"
          gravity: "9.81 m/s^2"
          earth_rate: "15 deg/hr"
        """,
    )
    assert s.constants.earth_radius == 6.371e6
    assert s.constants.gravity == 9.81
    assert s.constants.earth_rate == pytest.approx(15 * DEG_PER_HR, rel=1e-15)


def test_single_string_triad_means_all_axes(tmp_path):
    s = load(
        tmp_path,
        extra="""\
        errors:
          accelerometer:
            bias: "50 ug"
            scale_factor: ["100 ppm", "100 ppm", "100 ppm"]
          random_drift: {sigma: "0.002 deg/hr", correlation_time: "1 hr"}
        """,
    )
    np.testing.assert_array_equal(s.errors["accelerometer.bias"], [50 * UG] * 3)
    np.testing.assert_array_equal(s.correlation_times["random_drift"], [HR] * 3)


def test_negative_mass_unbalance_coefficient_allowed(tmp_path):
    s = load(tmp_path, extra='errors:\n  mass_unbalance: {coefficient: "-0.1 deg/hr/g"}\n')
    assert s.mass_unbalance_coefficient == pytest.approx(-0.1 * DEG_PER_HR / G0, rel=1e-15)


def test_accelerometer_correlation_triad(tmp_path):
    extra = """\
        errors:
          accelerometer:
            random: {sigma: "10 ug", correlation_time: ["10 min", "20 min", "30 min"]}
        """
    s = load(tmp_path, extra=extra, name="model: exact")
    np.testing.assert_array_equal(s.correlation_times["accelerometer.random"], [600.0, 1200.0, 1800.0])
    s = load(tmp_path, extra=extra.replace('"20 min", "30 min"', '"600 s", "0.16666666666666 hr"'))
    np.testing.assert_allclose(s.correlation_times["accelerometer.random"], [600.0] * 3, rtol=1e-12)


def test_zero_sigma_needs_no_correlation_time(tmp_path):
    s = load(tmp_path, extra='errors:\n  random_drift: {sigma: "0 deg/hr"}\n')
    assert np.all(np.isinf(s.correlation_times["random_drift"]))


def test_empty_block_means_absent(tmp_path):
    s = load(tmp_path, extra="errors:\n  # everything commented out\nevents:\n")
    assert s.events == ()
    assert all(np.all(v == 0) for v in s.errors.values())


def test_arrays_are_read_only(tmp_path):
    s = load(tmp_path, extra='errors:\n  accelerometer: {bias: "50 ug"}\n')
    with pytest.raises(ValueError):
        s.errors["accelerometer.bias"][0] = 0.0
    with pytest.raises(ValueError):
        s.C_ML[0, 0] = 2.0


#: The display units of every navigation state by default: the report's, the vertical channel in ft.
REPORT_UNITS = {
    **{f"psi_{a}": "arcsec" for a in "NED"},
    **{"dv_N": "kts", "dv_E": "kts", "dv_D": "ft/s"},
    **{"dr_N": "nm", "dr_E": "nm", "dr_D": "ft"},
}


def test_output_units(tmp_path):
    # a group key sets its three states, the vertical one too (files written before per-state units)
    s = load(tmp_path, extra="output:\n  units: {psi: urad, dv: ft/s}\n")
    assert s.output_units == {**REPORT_UNITS, **{f"psi_{a}": "urad" for a in "NED"}, "dv_N": "ft/s", "dv_E": "ft/s"}
    s = load(tmp_path, extra="output:\n  units: {psi: deg, dv: m/s, dr: km}\n")
    assert s.output_units == {
        **{f"psi_{a}": "deg" for a in "NED"},
        **{f"dv_{a}": "m/s" for a in "NED"},
        **{f"dr_{a}": "km" for a in "NED"},
    }
    # a state key overrides its group's, whatever the order
    s = load(tmp_path, extra="output:\n  units: {dr_D: m, dr: ft}\n")
    assert s.output_units == {**REPORT_UNITS, "dr_N": "ft", "dr_E": "ft", "dr_D": "m"}
    # a system: every state of every model (the error sources' states too)
    s = load(tmp_path, extra="output:\n  units: {system: si, dr_N: nm}\n")
    assert [s.output_units[n] for n in ("psi_E", "dv_D", "dr_N", "dr_D", "alt_bias", "drift_B1_N", "dCv")] == [
        "rad",
        "m/s",
        "nm",
        "m",
        "m",
        "rad/s",
        "-",
    ]


@pytest.mark.parametrize(
    ("units", "message"),
    [
        ("{dr_D: mm}", "output.units.dr_D"),
        ("{system: metric}", "output.units.system"),
        ("{dr_Z: m}", "output.units.dr_Z"),
    ],
)
def test_output_units_refused(tmp_path, units, message):
    with pytest.raises(ScenarioError, match=message.replace(".", r"\.")):
        load(tmp_path, extra=f"output:\n  units: {units}\n")


def test_events_sorted_with_note(tmp_path):
    s = load(
        tmp_path,
        extra="""\
        events:
          - at: "6 hr"
            attitude: {euler: {roll: "0 deg", pitch: "0 deg", heading: "180 deg"}}
          - at: "2 hr"
            attitude: {C_ML: [[0, -1, 0], [1, 0, 0], [0, 0, 1]]}
        """,
    )
    assert [e.time for e in s.events] == [2 * HR, 6 * HR]
    np.testing.assert_array_equal(s.events[0].C_ML, [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    np.testing.assert_allclose(s.events[1].C_ML, np.diag([-1.0, -1.0, 1.0]), atol=1e-15)
    assert any("sorted" in n for n in s.notes)


# --- instruments ---------------------------------------------------------------------------
INSTRUMENT_A = """\
name: gyro_a
description: a test MESG
errors:
  mesg1:
    bias_drift: "0.01 deg/hr"
    aro_scale_factor: "0.1 mrad"
  random_drift: {sigma: "0.003 deg/hr"}
"""
INSTRUMENT_B = """\
name: gyro_b
description: a second instrument
errors:
  mesg1:
    aro_scale_factor: "0.2 mrad"
  accelerometer:
    bias: "30 ug"
"""


def test_instruments_merge_and_override(tmp_path, monkeypatch):
    write(tmp_path, INSTRUMENT_A, "models/a.yaml")
    write(tmp_path, INSTRUMENT_B, "models/b.yaml")
    path = write(
        tmp_path,
        scenario_text("""\
        instruments: [../models/a.yaml, ../models/b.yaml]
        errors:
          mesg1:
            bias_drift: ["0.02 deg/hr", "0.01 deg/hr", "0.01 deg/hr"]
          random_drift: {correlation_time: "1 hr"}
        """),
        "scenarios/s.yaml",
    )
    monkeypatch.chdir(tmp_path / "models")  # relative to the scenario's directory, not the cwd
    s = load_scenario(path)
    np.testing.assert_allclose(s.errors["mesg1.bias_drift"], np.array([0.02, 0.01, 0.01]) * DEG_PER_HR, rtol=1e-15)
    np.testing.assert_allclose(s.errors["mesg1.aro_scale_factor"], [2e-4] * 3, rtol=1e-15)  # b after a
    np.testing.assert_allclose(s.errors["accelerometer.bias"], [30 * UG] * 3, rtol=1e-15)
    np.testing.assert_allclose(s.errors["random_drift"], [0.003 * DEG_PER_HR] * 3, rtol=1e-15)
    np.testing.assert_array_equal(s.correlation_times["random_drift"], [HR] * 3)
    assert "instruments" not in s.document
    assert s.document["errors"]["mesg1"]["aro_scale_factor"] == "0.2 mrad"
    assert s.document["errors"]["random_drift"] == {"sigma": "0.003 deg/hr", "correlation_time": "1 hr"}
    assert any("gyro_a" in n for n in s.notes) and any("gyro_b" in n for n in s.notes)


def test_document_is_self_contained(tmp_path):
    s = load_scenario(ROOT / "scenarios" / "lab_anaheim.yaml")
    again = scenario_from_dict(s.document, base_dir=tmp_path)
    for key in s.errors:
        np.testing.assert_array_equal(again.errors[key], s.errors[key])
    np.testing.assert_array_equal(again.C_ML, s.C_ML)


def test_scenario_from_dict_does_not_modify_input():
    document = load_yaml(ROOT / "scenarios" / "lab_anaheim.yaml")
    snapshot = repr(document)
    scenario_from_dict(document, base_dir=ROOT / "scenarios", source="x")
    assert repr(document) == snapshot


def test_models_files_match_table_2_2_1():
    import yaml

    expected = {
        "perfect": ("0", "0"),
        "nominal": ("0.0100", "0.100"),
        "calibration_only": ("0.0092", "0.078"),
        "reduced_preload": ("0.0070", "0.110"),
    }
    for level, (drift, aro) in expected.items():
        doc = yaml.safe_load((ROOT / "models" / f"mesg_{level}.yaml").read_text())
        assert set(doc) == {"name", "description", "errors"}
        for gyro in ("mesg1", "mesg2"):
            assert doc["errors"][gyro]["bias_drift"] == [f"{drift} deg/hr"] * 3
            assert doc["errors"][gyro]["aro_scale_factor"] == [f"{aro} mrad"] * 3


def test_instrument_missing_file(tmp_path):
    err = error_of(tmp_path, "instruments: nowhere.yaml\n")
    assert_error(err, "instruments", "file not found", "nowhere.yaml")


def test_instrument_with_scenario_keys_refused(tmp_path):
    write(tmp_path, INSTRUMENT_A + 'site: {latitude: "10 deg"}\n', "a.yaml")
    err = error_of(tmp_path, "instruments: a.yaml\n")
    assert_error(err, "instruments.site", "unknown key", "a.yaml")


def test_instrument_bad_value_names_the_file(tmp_path):
    write(tmp_path, INSTRUMENT_A, "a.yaml")
    write(tmp_path, INSTRUMENT_B.replace('"30 ug"', '["30 ug", "30 ug", "30 m"]'), "b.yaml")
    err = error_of(tmp_path, "instruments: [a.yaml, b.yaml]\n")
    assert_error(err, "instruments[1].errors.accelerometer.bias[2]", "wrong unit", "b.yaml")


def test_instrument_not_a_mapping(tmp_path):
    write(tmp_path, "- 1\n- 2\n", "a.yaml")
    assert_error(error_of(tmp_path, "instruments: [a.yaml]\n"), "instruments[0]", "expected", "a list of 2 items")


# --- whole-file errors ---------------------------------------------------------------------
def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "absent.yaml")
    assert_error(info.value, "", "file not found", "absent.yaml")


def test_directory_instead_of_file(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path)
    assert_error(info.value, "", "expected a YAML file")


def test_invalid_yaml_reports_line(tmp_path):
    path = write(tmp_path, 'name: x\nsite:\n  latitude: ["33 deg"\ntime: 1\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert_error(info.value, "", "invalid YAML", "line 4")


def test_not_utf8(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_bytes(b"name: \xff\xfe\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert_error(info.value, "", "UTF-8")


@pytest.mark.parametrize(
    "text, found", [("- a\n- b\n", "a list of 2 items"), ("", "nothing"), ("just text\n", "the text 'just text'")]
)
def test_document_not_a_mapping(tmp_path, text, found):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, text))
    assert_error(info.value, "", "expected a mapping at the top level", found)


def test_two_documents_refused(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, scenario_text() + "---\nname: b\n"))
    assert_error(info.value, "", "invalid YAML", "single document")


def test_duplicate_key_refused(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, scenario_text() + "name: again\n"))
    assert_error(info.value, "", "duplicate key 'name'", "line 12")


def test_deep_nesting_refused(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, "name: " + "[" * 30 + "]" * 30 + "\n"))
    assert_error(info.value, "", "nested deeper than 20")


def test_very_deep_nesting_does_not_overflow_the_stack(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, "name: " + "[" * 100_000 + "]" * 100_000 + "\n"))
    assert_error(info.value, "", "nested deeper than 20")


def test_deep_nesting_refused_for_dicts():
    document = {"name": "x"}
    node = document
    for _ in range(30):
        node["errors"] = {}
        node = node["errors"]
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(document)
    assert "nested deeper than 20" in info.value.message
    assert info.value.path.startswith("errors.errors")


def test_alias_bomb_refused(tmp_path):
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, 10):  # 9**10 strings once expanded
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, "\n".join(lines) + "\n"))
    assert_error(info.value, "", "refused", "aliases expanded")


def test_too_many_aliases_refused(tmp_path):
    text = scenario_text('errors:\n  altimeter: {bias: &b "1 ft"}\nlist: [' + ", ".join(["*b"] * 101) + "]\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, text))
    assert_error(info.value, "", "refused", "more than 100 YAML aliases")


def test_alias_expansion_refused(tmp_path):
    items = ", ".join(['"x"'] * 1000)
    lines = [f"a0: &a0 [{items}]", "a1: &a1 [" + ", ".join(["*a0"] * 50) + "]", "a2: [*a1, *a1, *a1]"]
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, "\n".join(lines) + "\n"))
    assert_error(info.value, "", "refused", "more than 100000 values with aliases expanded")


def test_recursive_alias_refused(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, "name: &x [*x]\n"))
    assert_error(info.value, "", "refused", "alias")


def test_a_few_aliases_are_fine(tmp_path):
    s = load(
        tmp_path,
        extra="""\
        errors:
          mesg1: {bias_drift: &drift "0.01 deg/hr"}
          mesg2: {bias_drift: *drift}
        """,
    )
    np.testing.assert_array_equal(s.errors["mesg2.bias_drift"], s.errors["mesg1.bias_drift"])


def test_oversize_file_refused(tmp_path):
    path = write(tmp_path, scenario_text() + ("# padding padding padding padding padding padding\n" * 22_000))
    assert path.stat().st_size > 2**20
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert_error(info.value, "", "larger than 1 MB")


def test_huge_integer_literal_names_its_key(tmp_path):
    err = error_of(tmp_path, rsa="rsa:\n  gamma1: [" + "9" * 5000 + ", 0, 0]\n  gamma2: [1, 0, 0]")
    assert_error(err, "rsa.gamma1[0]", "finite number", "5000 digits")


# --- key errors ------------------------------------------------------------------------------
def test_unknown_top_level_key_with_suggestion(tmp_path):
    err = error_of(tmp_path, 'atitude:\n  euler: {roll: "0 deg", pitch: "0 deg", heading: "0 deg"}\n')
    assert_error(err, "atitude", "unknown key (did you mean 'attitude'?)")


def test_unknown_nested_key_with_suggestion(tmp_path):
    err = error_of(tmp_path, 'errors:\n  mesg1:\n    bias_drfit: "0.01 deg/hr"\n')
    assert str(err) == "errors.mesg1.bias_drfit: unknown key (did you mean 'bias_drift'?)"


def test_unknown_key_without_close_match_lists_keys(tmp_path):
    err = error_of(tmp_path, 'errors:\n  altimeter:\n    zzz: "1 ft"\n')
    assert_error(err, "errors.altimeter.zzz", "unknown key; expected one of: bias")


def test_unknown_key_in_event(tmp_path):
    err = error_of(
        tmp_path,
        'events:\n  - {at: "1 hr", attitude: {euler: {roll: "0 deg", pitch: "0 deg", '
        'heading: "0 deg"}}, when: "2 hr"}\n',
    )
    assert_error(err, "events[0].when", "unknown key")


def test_non_text_key(tmp_path):
    err = error_of(tmp_path, "1: one\n")
    assert_error(err, "", "keys that are text", "the number 1")


def test_missing_required_section(tmp_path):
    assert_error(error_of(tmp_path, site=None), "site", "missing", "latitude")
    assert_error(error_of(tmp_path, time='time:\n  duration: "1 hr"'), "time.step", "missing", "a time such as")


def test_missing_event_attitude(tmp_path):
    assert_error(error_of(tmp_path, 'events:\n  - at: "1 hr"\n'), "events[0].attitude", "missing")


# --- value errors ---------------------------------------------------------------------------
def test_missing_unit(tmp_path):
    err = error_of(tmp_path, time='time:\n  duration: 12\n  step: "60 s"')
    assert_error(err, "time.duration", "missing unit", "a time such as")


def test_missing_unit_in_string(tmp_path):
    err = error_of(tmp_path, 'errors:\n  accelerometer:\n    bias: ["50 ug", "50", "50 ug"]\n')
    assert_error(err, "errors.accelerometer.bias[1]", "missing unit")


def test_wrong_unit(tmp_path):
    err = error_of(tmp_path, time='time:\n  duration: "12 hr"\n  step: "60 m"')
    assert_error(err, "time.step", "wrong unit", "'60 m'")


def test_misspelt_unit_with_suggestion(tmp_path):
    err = error_of(tmp_path, 'errors:\n  initial:\n    psi: ["20 arcsec", "20 arcsek", "3 arcmin"]\n')
    assert_error(err, "errors.initial.psi[1]", "unknown unit 'arcsek'", "did you mean 'arcsec'?")


def test_negative_sigma(tmp_path):
    err = error_of(tmp_path, 'errors:\n  accelerometer:\n    bias: ["50 ug", "-50 ug", "50 ug"]\n')
    assert_error(err, "errors.accelerometer.bias[1]", ">= 0", "'-50 ug'")


def test_negative_scalar_sigma(tmp_path):
    err = error_of(tmp_path, 'errors:\n  altimeter: {bias: "-50 ft"}\n')
    assert_error(err, "errors.altimeter.bias", ">= 0")


@pytest.mark.parametrize(
    "matrix, found",
    [
        ("[[1, 0, 0], [0, 1, 0], [0, 0, -1]]", "determinant -1"),  # a reflection
        ("[[1, 0.2, 0], [0, 1, 0], [0, 0, 1]]", "largest |CᵀC−I| 0.2"),
        ("[[0, 0, 0], [0, 0, 0], [0, 0, 0]]", "determinant 0"),
    ],
)
def test_non_rotation_attitude(tmp_path, matrix, found):
    err = error_of(tmp_path, attitude=f"attitude:\n  C_ML: {matrix}")
    assert_error(err, "attitude.C_ML", "not a rotation", found)


def test_event_non_rotation(tmp_path):
    err = error_of(tmp_path, 'events:\n  - {at: "1 hr", attitude: {C_ML: [[2, 0, 0], [0, 1, 0], [0, 0, 1]]}}\n')
    assert_error(err, "events[0].attitude.C_ML", "not a rotation")


def test_both_c_ml_and_euler(tmp_path):
    err = error_of(
        tmp_path,
        attitude="attitude:\n  C_ML: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n"
        '  euler: {roll: "0 deg", pitch: "0 deg", heading: "0 deg"}',
    )
    assert_error(err, "attitude", "exactly one of C_ML or euler", "both")


def test_neither_c_ml_nor_euler(tmp_path):
    assert_error(error_of(tmp_path, attitude="attitude: {}"), "attitude", "exactly one", "neither")


def test_euler_angle_missing(tmp_path):
    err = error_of(tmp_path, attitude='attitude:\n  euler: {roll: "0 deg", heading: "0 deg"}')
    assert_error(err, "attitude.euler.pitch", "missing", "an angle")


def test_zero_rsa(tmp_path):
    err = error_of(tmp_path, rsa="rsa:\n  gamma1: [0, 0, 0]\n  gamma2: [1, 0, 0]")
    assert_error(err, "rsa.gamma1", "non-zero vector", "length 0")


def test_parallel_rsas(tmp_path):
    err = error_of(tmp_path, rsa="rsa:\n  gamma1: [0, 0, -1]\n  gamma2: [0.01, 0, 1]")
    assert_error(err, "rsa.gamma2", "not parallel", "γ1·γ2 = -0.99995")


@pytest.mark.parametrize("step", ['"0 s"', '"-60 s"'])
def test_non_positive_step(tmp_path, step):
    err = error_of(tmp_path, time=f'time:\n  duration: "12 hr"\n  step: {step}')
    assert_error(err, "time.step", "expected a positive time")


def test_step_longer_than_duration(tmp_path):
    err = error_of(tmp_path, time='time:\n  duration: "1 hr"\n  step: "2 hr"')
    assert_error(err, "time.step", "no longer than the duration (3600 s)", "7200 s")


def test_too_many_steps(tmp_path):
    err = error_of(tmp_path, time='time:\n  duration: "1000 hr"\n  step: "1e-3 s"')
    assert_error(err, "time.step", "at most 5e+07 steps")


@pytest.mark.parametrize("at", ['"13 hr"', '"0 s"', '"12 hr"', '"-1 hr"'])
def test_event_outside_the_run(tmp_path, at):
    err = error_of(tmp_path, f"events:\n  - at: {at}\n    attitude: {{C_ML: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}}\n")
    assert_error(err, "events[0].at", "inside the run (0 s < at < 43200 s)")


def test_duplicate_event_times(tmp_path):
    err = error_of(
        tmp_path,
        """\
        events:
          - {at: "2 hr", attitude: {C_ML: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}}
          - {at: "120 min", attitude: {C_ML: [[0, -1, 0], [1, 0, 0], [0, 0, 1]]}}
        """,
    )
    assert_error(err, "events[1].at", "one event per time", "7200 s")


def test_unequal_accelerometer_correlation_times_for_micron45(tmp_path):
    err = error_of(
        tmp_path,
        """\
        errors:
          accelerometer:
            random: {sigma: "10 ug", correlation_time: ["10 min", "20 min", "10 min"]}
        """,
    )
    assert_error(err, "errors.accelerometer.random.correlation_time", "micron45", "R6", "1200 s")


@pytest.mark.parametrize("block", ["random_drift", "accelerometer.random"])
def test_sigma_without_correlation_time(tmp_path, block):
    sigma = '"0.002 deg/hr"' if block == "random_drift" else '["0 ug", "10 ug", "0 ug"]'
    body = (
        f"  random_drift:\n    sigma: {sigma}\n"
        if block == "random_drift"
        else f"  accelerometer:\n    random:\n      sigma: {sigma}\n"
    )
    err = error_of(tmp_path, "errors:\n" + body)
    assert_error(err, f"errors.{block}.correlation_time", "nonzero sigma needs a correlation time")


def test_non_positive_correlation_time(tmp_path):
    err = error_of(
        tmp_path, 'errors:\n  random_drift: {sigma: "0.002 deg/hr", correlation_time: ["1 hr", "0 hr", "1 hr"]}\n'
    )
    assert_error(err, "errors.random_drift.correlation_time[1]", "positive time")


def test_bool_where_number(tmp_path):
    assert_error(
        error_of(tmp_path, "vertical_channel: {zeta: true}\n"),
        "vertical_channel.zeta",
        "expected a number",
        "the boolean true",
    )
    err = error_of(tmp_path, rsa="rsa:\n  gamma1: [0, 0, yes]\n  gamma2: [1, 0, 0]")
    assert_error(err, "rsa.gamma1[2]", "expected a number", "boolean")


def test_bool_where_quantity(tmp_path):
    err = error_of(tmp_path, "errors:\n  altimeter: {bias: true}\n")
    assert_error(err, "errors.altimeter.bias", "a length such as", "bool")


def test_quoted_number_where_number(tmp_path):
    err = error_of(tmp_path, 'vertical_channel: {zeta: "0.7"}\n')
    assert_error(err, "vertical_channel.zeta", "expected a number", "remove the quotes")


def test_nan_string(tmp_path):
    err = error_of(tmp_path, time='time:\n  duration: "nan s"\n  step: "60 s"')
    assert_error(err, "time.duration", "'nan s'")


@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf", "1.0e+999"])
def test_nan_and_inf_numbers(tmp_path, value):
    err = error_of(tmp_path, f"vertical_channel: {{zeta: {value}}}\n")
    assert_error(err, "vertical_channel.zeta", "finite number")


def test_infinite_quantity(tmp_path):
    err = error_of(tmp_path, time='time:\n  duration: "1e999 hr"\n  step: "60 s"')
    assert_error(err, "time.duration", "not finite")


def test_non_positive_zeta(tmp_path):
    assert_error(error_of(tmp_path, "vertical_channel: {zeta: 0}\n"), "vertical_channel.zeta", "positive number")


def test_giant_integers_do_not_crash(tmp_path):
    err = error_of(tmp_path, rsa="rsa:\n  gamma1: [1" + "0" * 400 + ", 0, 0]\n  gamma2: [1, 0, 0]")
    assert_error(err, "rsa.gamma1[0]", "finite number", "digits")
    document = load_yaml(ROOT / "scenarios" / "fig_3_3_2.yaml")
    document["time"]["duration"] = 10**5000
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(document)
    assert_error(info.value, "time.duration", "missing unit", "digits")
    document["time"]["duration"] = "1" + "0" * 5000 + " s"
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(document)
    assert info.value.path == "time.duration"


@pytest.mark.parametrize(
    "extra, path",
    [
        ('errors:\n  accelerometer:\n    bias: ["50 ug", "50 ug"]\n', "errors.accelerometer.bias"),
        ('errors:\n  initial:\n    psi: ["1 arcsec", "1 arcsec", "1 arcsec", "1 arcsec"]\n', "errors.initial.psi"),
    ],
)
def test_triad_of_wrong_length(tmp_path, extra, path):
    assert_error(error_of(tmp_path, extra), path, "expected a list of 3 values", "a list of")


def test_matrix_of_wrong_shape(tmp_path):
    err = error_of(tmp_path, attitude="attitude:\n  C_ML: [[1, 0, 0], [0, 1], [0, 0, 1]]")
    assert_error(err, "attitude.C_ML[1]", "a list of 3 numbers", "a list of 2 items")
    err = error_of(tmp_path, rsa="rsa:\n  gamma1: [0, -1]\n  gamma2: [1, 0, 0]")
    assert_error(err, "rsa.gamma1", "a list of 3 numbers")


def test_mapping_where_list_expected(tmp_path):
    err = error_of(tmp_path, 'events: {at: "1 hr"}\n')
    assert_error(err, "events", "expected a list", "a mapping")


@pytest.mark.parametrize("latitude", ['"90 deg"', '"-90 deg"', '"91 deg"', '"1.6 rad"'])
def test_latitude_out_of_range(tmp_path, latitude):
    err = error_of(tmp_path, site=f"site:\n  latitude: {latitude}")
    assert_error(err, "site.latitude", "strictly between -90 deg and 90 deg")


def test_latitude_near_pole_allowed(tmp_path):
    assert load(tmp_path, site='site:\n  latitude: "89.999 deg"').latitude == pytest.approx(89.999 * DEG, abs=1e-15)


def test_wrong_model_with_suggestion(tmp_path):
    err = error_of(tmp_path, name="model: micron54")
    assert_error(err, "model", "expected one of micron45, exact", "did you mean 'micron45'?")


def test_wrong_output_unit_with_suggestion(tmp_path):
    err = error_of(tmp_path, "output:\n  units: {psi: arcsecs}\n")
    assert_error(err, "output.units.psi", "arcsec, arcmin", "did you mean 'arcsec'?")
    err = error_of(tmp_path, "output:\n  units: {dr: NM}\n")
    assert_error(err, "output.units.dr", "nm, ft, m, km", "did you mean 'nm'?")


def test_name_must_be_text(tmp_path):
    assert_error(error_of(tmp_path, name="name: 123"), "name", "expected text", "the number 123")


def test_mass_unbalance_coefficient_wrong_unit(tmp_path):
    err = error_of(tmp_path, 'errors:\n  mass_unbalance: {coefficient: "0.1 deg/hr"}\n')
    assert_error(err, "errors.mass_unbalance.coefficient", "wrong unit", "deg/hr/g")


def test_non_positive_constant(tmp_path):
    err = error_of(tmp_path, 'constants: {gravity: "0 m/s^2"}\n')
    assert_error(err, "constants.gravity", "positive acceleration")


def test_section_of_wrong_type(tmp_path):
    assert_error(error_of(tmp_path, 'errors: "none"\n'), "errors", "expected a mapping with keys initial")


def test_split_modules_keep_the_public_names():
    from micron_cov.scenario import loader as module
    from micron_cov.scenario import schema, yaml_safe
    from micron_cov.scenario.loader import load_scenario, scenario_from_dict  # noqa: F401
    from micron_cov.scenario.spec import AttitudeEvent, Constants, Scenario, require_scenario  # noqa: F401 (the names are there)

    assert module.Quantity is schema.Quantity and module.Triad is schema.Triad
    assert yaml_safe.parse_yaml("a: 1e-5\n") == {"a": 1e-5}  # YAML 1.2 floats
    with pytest.raises(ScenarioError, match="duplicate key 'a'"):
        yaml_safe.parse_yaml("a: 1\na: 2\n")
    with pytest.raises(ScenarioError, match="rsa.gamma1: missing"):
        schema.walk({}, module.SCHEMA.fields["rsa"], "rsa")
