"""Sweeps: --set parsing, document edits, points reaching the model, failures, CLI errors."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from lab import lab_document, lab_scenario

from micron_cov.analysis.propagate import propagate
from micron_cov.analysis.sweep import SweepError, apply_setting, parse_set, run_sweep, sweep_points
from micron_cov.errors import ScenarioError
from micron_cov.frames import euler_to_dcm
from micron_cov.scenario.loader import scenario_from_dict


def _short(duration="2 hr"):
    d = lab_document()
    d["time"]["duration"] = duration
    return d


# --- syntax -------------------------------------------------------------------------


def test_list_and_range_syntax():
    s = parse_set("site.latitude=0 deg,30 deg, 60 deg")
    assert s.key == "site.latitude" and s.index is None and s.values == ("0 deg", "30 deg", "60 deg")
    r = parse_set("site.latitude=0 deg:80 deg:9")
    assert r.values == tuple(f"{x:g} deg" for x in np.linspace(0, 80, 9))
    assert parse_set("vertical_channel.zeta=0.5,0.7").values == (0.5, 0.7)
    a = parse_set("errors.mesg1.bias_drift[2]=0.001 deg/hr:0.003 deg/hr:3")
    assert a.index == 2 and a.label == "errors.mesg1.bias_drift[2]"
    assert len(sweep_points([a, r])) == 27


@pytest.mark.parametrize(
    "text, words",
    [
        ("site.latitude", "KEY=VALUES"),
        ("site.latitude=", "no values"),
        ("site.lattitude=3 deg", "did you mean 'site.latitude'"),
        ("errors.mesg1.bias_drift[3]=1 deg/hr", "out of range"),
        ("site.latitude[0]=1 deg", "out of range"),
        ("site.latitude=0 deg:80 rad:9", "same unit"),
        ("site.latitude=0 deg:80 deg:many", "positive integer"),
        ("site.latitude=0 deg:80 deg", "START:STOP:N"),
        ("site.latitude=1 deg,,2 deg", "empty value"),
    ],
)
def test_bad_set_syntax_names_the_option(text, words):
    with pytest.raises(SweepError, match=words.replace("[", r"\[").replace("(", r"\(")):
        parse_set(text)


# --- document edits -----------------------------------------------------------------


def test_triad_axis_and_all_axes():
    doc, lab = lab_document(), lab_document()
    apply_setting(doc, parse_set("errors.mesg1.bias_drift[0]=0.5 deg/hr"), "0.5 deg/hr")
    assert doc["errors"]["mesg1"]["bias_drift"] == ["0.5 deg/hr"] + lab["errors"]["mesg1"]["bias_drift"][1:]
    apply_setting(doc, parse_set("errors.accelerometer.bias[1]=5 ug"), "5 ug")
    assert doc["errors"]["accelerometer"]["bias"] == ["50 ug", "5 ug", "50 ug"]
    apply_setting(doc, parse_set("errors.mesg2.bias_drift=1 deg/hr"), "1 deg/hr")
    assert doc["errors"]["mesg2"]["bias_drift"] == ["1 deg/hr"] * 3
    del doc["errors"]["altimeter"]
    apply_setting(doc, parse_set("errors.altimeter.bias=5 ft"), "5 ft")
    assert doc["errors"]["altimeter"]["bias"] == "5 ft"
    assert lab_document() == lab  # the lab case itself is untouched


def test_heading_on_a_C_ML_scenario_keeps_roll_and_pitch():
    doc = lab_document()
    apply_setting(doc, parse_set("attitude.euler.heading=90 deg"), "90 deg")
    assert set(doc["attitude"]) == {"euler"}
    base = scenario_from_dict(lab_document()).C_ML
    turned = scenario_from_dict(doc).C_ML
    rz = euler_to_dcm(0.0, 0.0, np.radians(90.0))
    h0 = np.arctan2(base[1, 0], base[0, 0])
    # same roll and pitch, heading replaced: C_new = R_z(90° − h0) C_old
    assert np.allclose(turned, euler_to_dcm(0, 0, np.radians(90.0) - h0) @ base, atol=1e-12)
    assert np.allclose(rz @ euler_to_dcm(0, 0, -h0) @ base, turned, atol=1e-12)


def test_instrument_file_replaces_the_scenario_values(tmp_path):
    (tmp_path / "m.yaml").write_text(
        'name: test\nerrors:\n  mesg1:\n    bias_drift: ["0.007 deg/hr", "0.007 deg/hr", "0.007 deg/hr"]\n'
    )
    doc = lab_document()
    apply_setting(doc, parse_set("instruments=m.yaml"), "m.yaml", base_dir=tmp_path)
    assert "bias_drift" not in doc["errors"]["mesg1"] and doc["errors"]["mesg1"]["aro_scale_factor"]
    assert doc["instruments"] == str((tmp_path / "m.yaml").absolute())
    with pytest.raises(ScenarioError, match="instruments"):
        apply_setting(lab_document(), parse_set("instruments=nope.yaml"), "nope.yaml", tmp_path)


# --- running points ------------------------------------------------------------------


def test_swept_sigma_reaches_the_model_linearly():
    settings = [parse_set("errors.mesg1.bias_drift=0.01 deg/hr,0.02 deg/hr")]
    doc = _short()
    doc["errors"]["mesg1"].pop("aro_scale_factor")
    for block in ("mesg2", "initial", "random_drift", "accelerometer", "altimeter", "mass_unbalance"):
        doc["errors"].pop(block)
    pts = run_sweep(doc, settings, ["dr_E", "psi_N"])
    assert [p.error for p in pts] == [None, None]
    # only MESG 1 drift is left: every RMS scales with its σ
    assert pts[1].outputs["dr_E"] == pytest.approx(2 * pts[0].outputs["dr_E"], rel=1e-12)
    direct = propagate(scenario_from_dict(doc)).rms_of("psi_N")[-1]
    assert pts[0].outputs["psi_N"] == pytest.approx(direct, rel=1e-12)


def test_latitude_sweep_moves_the_foucault_period():
    """North accelerometer bias: the Schuler velocity oscillation turns from north to east at Ω sin φ."""
    doc = {**lab_document(), "attitude": {"euler": {"roll": "0 deg", "pitch": "0 deg", "heading": "0 deg"}}}
    doc["errors"] = {"accelerometer": {"bias": ["50 ug", "0 ug", "0 ug"]}}
    doc["time"]["duration"] = "16 hr"
    pts = run_sweep(doc, [parse_set("site.latitude=30 deg,60 deg")], ["dv_N"], keep_results=True)
    measured = [_foucault_period(p.result) for p in pts]
    omega = 7.292115e-5
    for lat, period in zip((30.0, 60.0), measured):
        assert period == pytest.approx(2 * np.pi / (omega * np.sin(np.radians(lat))), rel=0.02)
    assert measured[0] / measured[1] == pytest.approx(np.sin(np.radians(60)) / np.sin(np.radians(30)), rel=0.02)


def _foucault_period(result):
    """2π / (rate at which the Schuler velocity swings from north to east), from the RMS histories."""
    t, vn, ve = result.times, result.rms_of("dv_N"), result.rms_of("dv_E")
    sc = result.scenario.constants
    w = int(round(2 * np.pi / sc.schuler_frequency / (t[1] - t[0])))
    n = t.size // w
    k = (vn**2 + ve**2)[: n * w].reshape(n, w).argmax(axis=1) + np.arange(n) * w  # Schuler peaks
    angle = np.arctan2(ve[k], vn[k])  # rises as Ω sinφ t up to π/2
    leg = np.flatnonzero(angle < 1.3)
    leg = leg[leg < np.argmax(angle)]
    assert leg.size >= 4
    return 2 * np.pi / np.polyfit(t[k][leg], angle[leg], 1)[0]


def test_a_failing_point_does_not_stop_the_rest():
    settings = [parse_set("site.latitude=10 deg,20 furlongs,30 deg,40")]
    pts = run_sweep(_short(duration="1 hr"), settings, ["dr_N"])
    assert [p.error is None for p in pts] == [True, False, True, False]
    assert "site.latitude" in pts[1].error and "furlongs" in pts[1].error
    assert "missing unit" in pts[3].error
    assert pts[0].outputs["dr_N"] != pts[2].outputs["dr_N"]


def test_unimplemented_loader_is_a_point_error():
    def loader(document, base_dir=None, source=None):
        raise NotImplementedError

    pts = run_sweep(_short(), [parse_set("site.latitude=1 deg")], ["dr_N"], loader=loader)
    assert pts[0].error == "NotImplementedError"


def test_a_swept_point_is_the_scenario_with_that_value():
    """Each point, run from the edited document, equals the lab Scenario with the field replaced."""
    pts = run_sweep(_short(), [parse_set("site.latitude=20 deg,40 deg")], ["dr_N", "psi_D"])
    for p, lat in zip(pts, (20.0, 40.0)):
        assert p.error is None
        direct = propagate(lab_scenario(latitude=np.radians(lat), duration=2 * 3600.0))
        assert p.outputs["dr_N"] == pytest.approx(direct.rms_of("dr_N")[-1], rel=1e-12)
        assert p.outputs["psi_D"] == pytest.approx(direct.rms_of("psi_D")[-1], rel=1e-12)
    assert pts[0].outputs["dr_N"] != pytest.approx(pts[1].outputs["dr_N"], rel=1e-3)


# --- command line -------------------------------------------------------------------


@pytest.fixture
def lab_file(tmp_path):
    """The lab case, one hour long, as a scenario file."""
    doc = _short(duration="1 hr")
    path = tmp_path / "lab.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _invoke(*args):
    from micron_cov.cli import main

    return CliRunner().invoke(main, ["sweep", *map(str, args)])


@pytest.mark.slow
def test_sweep_command_table_csv_and_plot(lab_file, tmp_path):
    out = tmp_path / "s"
    res = _invoke(
        lab_file,
        "--set",
        "site.latitude=0 deg:60 deg:3",
        "--set",
        "errors.mesg1.bias_drift[0]=0.01 deg/hr,0.02 deg/hr",
        "-o",
        out,
        "--plot",
        "--output-state",
        "dr_N,dr_E",
        "--at",
        "peak",
    )
    assert res.exit_code == 0, res.output
    rows = list(csv.reader((out / "sweep.csv").read_text().splitlines()))
    assert rows[0] == ["site.latitude", "errors.mesg1.bias_drift[0]", "dr_N [nm]", "dr_E [nm]", "error"]
    assert len(rows) == 7 and all(r[-1] == "" for r in rows[1:])
    assert (out / "sweep.png").stat().st_size > 10000
    assert "6 of 6 points ran" in res.output


def test_sweep_command_reports_failed_points_and_exits_0(lab_file, tmp_path):
    res = _invoke(lab_file, "--set", "site.latitude=10 deg,10 parsecs", "-o", tmp_path / "f", "-q")
    assert res.exit_code == 0, res.output
    rows = list(csv.reader((tmp_path / "f" / "sweep.csv").read_text().splitlines()))
    assert rows[1][-1] == "" and "parsecs" in rows[2][-1]


@pytest.mark.parametrize(
    "args, words",
    [
        (["--set", "site.latitude"], "--set site.latitude: expected KEY=VALUES"),
        (["--set", "site.latitud=1 deg"], "unknown scenario key 'site.latitud'"),
        (["--set", "site.latitude=1 deg:2 deg:x"], "positive integer"),
        (["--set", "site.latitude=1 furlong"], "no sweep point ran; first error: site.latitude"),
        (["--set", "site.latitude=1 deg", "--output-state", "dr_X"], "unknown state 'dr_X'"),
        (["--set", "site.latitude=1 deg", "--set", "site.latitude=2 deg"], "more than once"),
    ],
)
def test_cli_errors_are_one_line_and_exit_2(lab_file, tmp_path, args, words):
    out = tmp_path / "never"
    res = _invoke(lab_file, *args, "-o", out)
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("micron-cov: error:") and words in lines[0], res.output
    assert "Traceback" not in res.output and not out.exists()


def test_a_run_from_an_alignment_sweeps_the_alignment():
    # the alignment's length: the run starts from the alignment's final azimuth σ, which shrinks with it
    import copy

    from micron_cov import load_scenario
    from micron_cov.analysis.alignment import align

    folder = Path(__file__).resolve().parents[1] / "scenarios"
    doc = copy.deepcopy(load_scenario(folder / "lab_alignment.yaml").document)
    doc["time"].update({"duration": "2 min", "step": "60 s"})
    pts = run_sweep(doc, [parse_set("alignment.duration=15 min,60 min")], ["psi_D"], base_dir=folder)
    assert [p.error for p in pts] == [None, None]
    for point, length in zip(pts, ("15 min", "60 min")):
        aligned = copy.deepcopy(doc)
        aligned["alignment"]["duration"] = length
        scenario = scenario_from_dict(aligned, base_dir=folder)
        run = propagate(scenario).rms_of("psi_D")
        assert point.outputs["psi_D"] == pytest.approx(run[-1], rel=1e-12)
        assert run[0] == pytest.approx(align(scenario).rms_of("psi_D")[-1], rel=1e-12)  # the hand-off
    assert pts[1].outputs["psi_D"] < 0.95 * pts[0].outputs["psi_D"]
