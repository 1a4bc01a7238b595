"""The scenario's ``trajectory`` block (docs/scenario.md, "A moving vehicle"): keys, rules, refusals.

The loader must turn every key into SI, build the same motion that
:mod:`micron_cov.trajectory` builds directly, fill the Scenario fields the moving-vehicle
models read (latitude, C_ML(0) = C_BL(0) C_MB, duration, moving), and refuse every bad
input with one error naming the key: in the library and through the command line.
"""

from __future__ import annotations

import copy
import importlib.util
import math
import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from test_golden import DIRECT_SIMULATION  # the direct-simulation scenarios (tests/test_mcsp_outputs.py)

from micron_cov import load_scenario
from micron_cov.cli import main
from micron_cov.earth import earth_model, sphere, wgs84
from micron_cov.errors import ScenarioError
from micron_cov.frames import euler_to_dcm
from micron_cov.models.registry import REGISTRY, ModelEntry, build_model
from micron_cov.scenario.loader import scenario_from_dict
from micron_cov.scenario.trajectory_file import read_trajectory_file, write_trajectory_file
from micron_cov.trajectory import Scorsby, ScorsbyAxis, Segment, StartState, Trajectory, Turntable, parse_trajectory

ROOT = Path(__file__).resolve().parents[1]
DEG = math.pi / 180
FT = 0.3048

START = {
    "latitude": "30 deg",
    "longitude": "-72 deg",
    "altitude": "1000 ft",
    "speed": "600 ft/s",
    "heading": "45 deg",
    "pitch": "2 deg",
    "roll": "3 deg",
}
SEGMENTS = [
    {
        "duration": "2 s",
        "acceleration": "10 ft/s^2",
        "heading_rate": "0.75 deg/s",
        "pitch_rate": "-0.5 deg/s",
        "roll_acceleration": "2 deg/s^2",
    },
    {"duration": "1 min", "roll_rate": "1 deg/s"},
    {"duration": "30 s"},
]


def golden_moving():
    """The shipped moving scenarios, as the golden-file maker holds them (``MOVING_SPANS``)."""
    spec = importlib.util.spec_from_file_location("golden_maker", ROOT / "tests" / "data" / "golden" / "make_golden.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.MOVING_SPANS


def moving_document(**trajectory):
    """The laboratory document turned into a moving one (model exact, no site or attitude)."""
    doc = yaml.safe_load((ROOT / "scenarios" / "lab_anaheim.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc["model"] = "exact"
    del doc["site"], doc["attitude"]
    doc["time"] = {"step": "1 s"}
    doc["trajectory"] = trajectory or {"start": dict(START), "segments": copy.deepcopy(SEGMENTS)}
    return doc


def write(path, document):
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


# --- keys to SI ---------------------------------------------------------------------------------
def test_every_key_is_parsed_to_si():
    doc = moving_document()
    doc["earth"] = "wgs84"
    doc["mount"] = {"euler": {"roll": "10 deg", "pitch": "-20 deg", "heading": "90 deg"}}
    sc = scenario_from_dict(doc)
    m = sc.trajectory
    assert isinstance(m, Trajectory)
    s = m.start  # hand-computed: 1 ft = 0.3048 m, 1 deg = π/180 rad
    assert (s.latitude, s.longitude, s.heading, s.pitch, s.roll) == pytest.approx(
        (30 * DEG, -72 * DEG, 45 * DEG, 2 * DEG, 3 * DEG), rel=1e-15
    )
    assert s.altitude == pytest.approx(304.8, rel=1e-15)
    assert s.speed == pytest.approx(182.88, rel=1e-15)
    a, b, c = m.segments
    assert a.duration == 2.0 and b.duration == 60.0 and c.duration == 30.0
    assert a.acceleration == pytest.approx(3.048, rel=1e-15)
    assert a.heading_rate == pytest.approx(0.75 * DEG, rel=1e-15)
    assert a.pitch_rate == pytest.approx(-0.5 * DEG, rel=1e-15)
    assert a.roll_acceleration == pytest.approx(2 * DEG, rel=1e-15)
    assert a.roll_rate is None and b.roll_rate == pytest.approx(DEG, rel=1e-15) and c.roll_rate is None
    assert sc.earth == wgs84() and m.earth == wgs84()
    np.testing.assert_allclose(sc.C_MB, euler_to_dcm(10 * DEG, -20 * DEG, 90 * DEG), atol=1e-15)
    assert sc.duration == 92.0 and m.duration == 92.0


def test_roll_acceleration_units():
    for text, si in (("400 deg/s^2", 400 * DEG), ("1 rad/s**2", 1.0), ("60 deg/min^2", DEG / 60)):
        doc = moving_document()
        doc["trajectory"]["segments"][0]["roll_acceleration"] = text
        assert scenario_from_dict(doc).trajectory.segments[0].roll_acceleration == pytest.approx(si, rel=1e-14)


def test_motion_matches_the_trajectory_module_built_directly():
    sc = scenario_from_dict(moving_document())
    start = StartState(30 * DEG, -72 * DEG, 1000 * FT, 600 * FT, 45 * DEG, 2 * DEG, 3 * DEG)
    direct = Trajectory(
        start,
        [Segment(2.0, 10 * FT, 0.75 * DEG, -0.5 * DEG, 2 * DEG), Segment(60.0, roll_rate=DEG), Segment(30.0)],
        sphere(),
    )
    parsed = parse_trajectory({"start": START, "segments": SEGMENTS}, sphere())
    t = np.linspace(0.0, 92.0, 47)
    ours = sc.trajectory.state(t)
    for other in (direct, parsed):
        theirs = other.state(t)
        for name in (
            "latitude",
            "longitude",
            "altitude",
            "velocity",
            "euler",
            "specific_force_body",
            "omega_ib_body",
            "C_BL",
        ):
            np.testing.assert_allclose(getattr(ours, name), getattr(theirs, name), rtol=1e-13, atol=1e-13, err_msg=name)
    np.testing.assert_array_equal(sc.trajectory.boundaries, [0.0, 2.0, 62.0, 92.0])


def test_table_motions_match_the_classes():
    table = scenario_from_dict(
        moving_document(
            table={
                "latitude": "33.835 deg",
                "longitude": "-117.9 deg",
                "altitude": "50 m",
                "heading": "30 deg",
                "pitch": "1 deg",
                "roll": "-2 deg",
                "yaw_rate": "12 deg/s",
                "duration": "3 hr",
            }
        )
    )
    direct = Turntable(
        33.835 * DEG, -117.9 * DEG, 12 * DEG, 3 * 3600.0, heading=30 * DEG, pitch=DEG, roll=-2 * DEG, altitude=50.0
    )
    scorsby = scenario_from_dict(
        moving_document(
            scorsby={
                "latitude": "33.835 deg",
                "roll": {"amplitude": "10 deg", "period": "10 s"},
                "pitch": {"amplitude": "5 deg", "period": "8 s", "phase": "90 deg", "mean": "1 deg"},
                "yaw": {"amplitude": "3 deg", "period": "20 s"},
                "duration": "4 hr",
            }
        )
    )
    direct_s = Scorsby(
        33.835 * DEG,
        0.0,
        ScorsbyAxis(10 * DEG, 10.0),
        ScorsbyAxis(5 * DEG, 8.0, 90 * DEG, DEG),
        ScorsbyAxis(3 * DEG, 20.0),
        4 * 3600.0,
    )
    t = np.linspace(0.0, 3 * 3600.0, 101)
    for sc, other in ((table, direct), (scorsby, direct_s)):
        assert type(sc.trajectory) is type(other)
        ours, theirs = sc.trajectory.state(t), other.state(t)
        np.testing.assert_allclose(ours.euler, theirs.euler, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(ours.omega_ib_body, theirs.omega_ib_body, rtol=1e-14, atol=1e-18)
        np.testing.assert_array_equal(ours.velocity, 0.0)
    assert table.duration == 3 * 3600.0 and scorsby.duration == 4 * 3600.0
    assert scorsby.trajectory.state(2.0).euler[1] == pytest.approx(DEG + 5 * DEG * math.cos(math.pi / 2), abs=1e-15)


# --- the Scenario fields of the moving-vehicle interface -------------------------------------------
def test_interface_fields():
    doc = moving_document()
    doc["mount"] = {"C_MB": euler_to_dcm(0.1, 0.2, 0.3).tolist()}
    sc = scenario_from_dict(doc)
    s0 = sc.trajectory.state(0.0)
    assert sc.moving is True and sc.events == ()
    assert sc.latitude == s0.latitude == pytest.approx(30 * DEG, rel=1e-15)
    np.testing.assert_allclose(sc.C_ML, s0.C_BL @ sc.C_MB, atol=1e-15)
    np.testing.assert_allclose(
        sc.C_ML, euler_to_dcm(3 * DEG, 2 * DEG, 45 * DEG) @ euler_to_dcm(0.1, 0.2, 0.3), atol=1e-15
    )
    assert sc.duration == sc.trajectory.duration == 92.0
    assert sc.earth.name == "sphere"
    assert sc.earth == earth_model("sphere", sc.constants)
    np.testing.assert_allclose(sc.gamma1, [0, 0, -1]) and np.testing.assert_allclose(sc.gamma2, [1, 0, 0])


def test_sphere_takes_the_scenario_constants():
    doc = moving_document()
    doc["constants"] = {"earth_radius": "6371 km", "gravity": "9.8 m/s^2", "earth_rate": "7.3e-5 rad/s"}
    sc = scenario_from_dict(doc)
    assert sc.earth == sphere(6371e3, 9.8, 7.3e-5) and sc.trajectory.earth == sc.earth


def test_shorter_duration_is_kept_and_stationary_has_no_motion():
    doc = moving_document()
    doc["time"]["duration"] = "1 min"
    assert scenario_from_dict(doc).duration == 60.0
    lab = load_scenario(ROOT / "scenarios" / "lab_anaheim.yaml")
    assert lab.moving is False and lab.trajectory is None and lab.earth is None and lab.C_MB is None


def test_never_moving_trajectory_is_the_laboratory_case():
    """Speed 0, no rates, B = L, mount = the lab attitude: latitude and C_ML are the lab's exactly."""
    lab = load_scenario(ROOT / "scenarios" / "lab_anaheim.yaml")
    doc = moving_document(start={"latitude": "33.835 deg"}, segments=[{"duration": "12 hr"}])
    doc["mount"] = {"C_MB": lab.C_ML.tolist()}
    doc["time"] = {"step": "60 s"}
    sc = scenario_from_dict(doc)
    assert sc.latitude == lab.latitude
    np.testing.assert_array_equal(sc.C_ML, lab.C_ML)
    assert sc.duration == lab.duration and sc.n_steps == lab.n_steps
    np.testing.assert_array_equal(sc.trajectory.state(np.array([0.0, 43200.0])).velocity, 0.0)


def test_document_rebuilds_the_motion(tmp_path):
    sc = scenario_from_dict(moving_document())
    again = scenario_from_dict(sc.document)
    t = np.linspace(0, 92, 9)
    np.testing.assert_array_equal(again.trajectory.state(t).latitude, sc.trajectory.state(t).latitude)


def test_recorded_trajectory_file_is_relative_to_the_scenario(tmp_path, monkeypatch):
    flown = parse_trajectory({"start": START, "segments": SEGMENTS})
    (tmp_path / "data").mkdir()
    write_trajectory_file(tmp_path / "data" / "flight.csv", flown, np.arange(0.0, 92.01, 0.1))
    path = write(tmp_path / "moving.yaml", moving_document(file="data/flight.csv"))
    monkeypatch.chdir(ROOT)  # not the scenario's directory
    sc = load_scenario(path)
    direct = read_trajectory_file(tmp_path / "data" / "flight.csv")
    t = np.linspace(0, 92, 23)
    np.testing.assert_array_equal(sc.trajectory.state(t).euler, direct.state(t).euler)
    assert sc.duration == pytest.approx(92.0, abs=1e-9)
    assert Path(sc.document["trajectory"]["file"]).is_absolute()
    assert scenario_from_dict(sc.document).duration == sc.duration


# --- refusals, through the command line -------------------------------------------------------------
def _set(doc, dotted, value):
    keys = dotted.split(".")
    for key in keys[:-1]:
        doc = doc[int(key)] if isinstance(doc, list) else doc.setdefault(key, {})
    if value is _DELETE:
        del doc[keys[-1]]
    elif isinstance(doc, list):
        doc[int(keys[-1])] = value
    else:
        doc[keys[-1]] = value


_DELETE = object()

#: (id, edits of the moving document, key path the one-line error must name, a fragment of it)
BAD = [
    ("site", {"site": {"latitude": "30 deg"}}, "site:", "not allowed beside trajectory"),
    (
        "attitude",
        {"attitude": {"euler": {"roll": "0 deg", "pitch": "0 deg", "heading": "0 deg"}}},
        "attitude:",
        "not allowed beside trajectory",
    ),
    ("events", {"events": [{"at": "10 s", "attitude": {"C_ML": np.eye(3).tolist()}}]}, "events:", "not allowed"),
    ("longer", {"time.duration": "2 min"}, "time.duration:", "at most the trajectory's duration"),
    ("rsa", {"rsa": _DELETE}, "rsa:", "missing"),
    ("zero duration", {"trajectory.segments.1.duration": "0 s"}, "trajectory.segments[1].duration:", "positive"),
    ("negative duration", {"trajectory.segments.0.duration": "-2 s"}, "trajectory.segments[0].duration:", "positive"),
    (
        "negative speed",
        {"trajectory.segments.1.acceleration": "-20 ft/s^2"},
        "trajectory.segments[1].acceleration:",
        "speed goes negative",
    ),
    ("negative start speed", {"trajectory.start.speed": "-1 ft/s"}, "trajectory.start.speed:", ">= 0"),
    ("pitch 90", {"trajectory.segments.1.pitch_rate": "2 deg/s"}, "trajectory.segments[1].pitch_rate:", "90 deg"),
    ("start pitch 90", {"trajectory.start.pitch": "90 deg"}, "trajectory.start.pitch:", "90 deg"),
    (
        "pole",
        {
            "trajectory.start.latitude": "89.99 deg",
            "trajectory.start.heading": "0 deg",
            "trajectory.start.pitch": "0 deg",
        },
        "trajectory.segments[",
        "pole",
    ),
    ("start at pole", {"trajectory.start.latitude": "90 deg"}, "trajectory.start.latitude:", "pole"),
    (
        "roll rate and acceleration",
        {"trajectory.segments.0.roll_rate": "1 deg/s"},
        "trajectory.segments[0].roll_rate:",
        "not both",
    ),
    (
        "unknown segment key",
        {"trajectory.segments.2.rol_rate": "1 deg/s"},
        "trajectory.segments[2].rol_rate:",
        "did you mean 'roll_rate'",
    ),
    (
        "bad angular acceleration",
        {"trajectory.segments.0.roll_acceleration": "2 deg/s"},
        "trajectory.segments[0].roll_acceleration:",
        "angular acceleration",
    ),
    ("missing unit", {"trajectory.start.altitude": 1000}, "trajectory.start.altitude:", "missing unit"),
    (
        "two kinds",
        {"trajectory.table": {"latitude": "30 deg", "yaw_rate": "1 deg/s", "duration": "1 s"}},
        "trajectory:",
        "exactly one of",
    ),
    ("no start", {"trajectory.start": _DELETE}, "trajectory.start:", "missing"),
    ("max_gap with segments", {"trajectory.max_gap": "2 s"}, "trajectory.max_gap:", "trajectory.file"),
    ("earth", {"earth": "flat"}, "earth:", "sphere"),
    ("mount", {"mount": {"C_MB": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}}, "mount.C_MB:", "not a rotation"),
    ("micron45", {"model": "micron45"}, "trajectory:", "stationary"),
]


@pytest.fixture
def refused(tmp_path):
    def check(doc, path, fragment, commands=("check", "propagate")):
        file = write(tmp_path / "bad.yaml", doc)
        before = sorted(p.name for p in tmp_path.iterdir())
        for command in commands:
            args = (command, file) if command == "check" else (command, file, "-o", tmp_path / "out")
            result = run(*args)
            assert result.exit_code == 2, (command, result.output)
            lines = result.stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("micron-cov: error: "), result.stderr
            assert path in lines[0] and fragment in lines[0], lines[0]
            assert "Traceback" not in result.output
            assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written

    return check


@pytest.mark.parametrize("edits, path, fragment", [pytest.param(*b[1:], id=b[0]) for b in BAD])
def test_bad_moving_scenario_is_refused(refused, edits, path, fragment):
    doc = moving_document()
    for key, value in edits.items():
        _set(doc, key, value)
    refused(doc, path, fragment)


def test_pole_error_is_an_error_of_the_trajectory_module():
    doc = moving_document(start={"latitude": "89.99 deg", "speed": "600 ft/s"}, segments=[{"duration": "10 min"}])
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(doc)
    assert info.value.path == "trajectory.segments[0]" and "t = " in info.value.message


@pytest.mark.parametrize("key", ["earth", "mount"])
def test_earth_and_mount_need_a_trajectory(refused, key):
    doc = yaml.safe_load((ROOT / "scenarios" / "lab_anaheim.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc[key] = "wgs84" if key == "earth" else {"C_MB": np.eye(3).tolist()}
    refused(doc, f"{key}:", "only to a moving vehicle")


@pytest.mark.parametrize("key, message", [("site", "missing"), ("attitude", "missing"), ("time.duration", "missing")])
def test_stationary_still_needs_site_attitude_and_duration(refused, key, message):
    doc = yaml.safe_load((ROOT / "scenarios" / "lab_anaheim.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    _set(doc, key, _DELETE)
    refused(doc, f"{key}:", message)


@pytest.mark.parametrize(
    "block, path",
    [
        ({"latitude": "30 deg", "duration": "1 hr"}, "trajectory.table.yaw_rate:"),
        ({"latitude": "95 deg", "yaw_rate": "1 deg/s", "duration": "1 hr"}, "trajectory.table.latitude:"),
        ({"latitude": "30 deg", "yaw_rate": "1 deg/s", "duration": "0 s"}, "trajectory.table.duration:"),
    ],
)
def test_bad_table_is_refused(refused, block, path):
    refused(moving_document(table=block), path, "")


@pytest.mark.parametrize(
    "edit, path",
    [
        ({"roll": {"amplitude": "10 deg", "period": "0 s"}}, "trajectory.scorsby.roll.period:"),
        ({"pitch": {"amplitude": "90 deg", "period": "10 s"}}, "trajectory.scorsby.pitch.amplitude:"),
        ({"yaw": {"period": "10 s"}}, "trajectory.scorsby.yaw.amplitude:"),
        ({"heading": {"amplitude": "1 deg", "period": "10 s"}}, "trajectory.scorsby.heading:"),
    ],
)
def test_bad_scorsby_is_refused(refused, edit, path):
    refused(moving_document(scorsby={"latitude": "30 deg", "duration": "1 hr", **edit}), path, "")


HEADER = "t [s],latitude [deg],longitude [deg],altitude [m],v_N [m/s],v_E [m/s],v_D [m/s],roll [deg],pitch [deg],heading [deg]"


def _row(t, lat=30.0):
    return f"{t},{lat},-72,0,0,0,0,0,0,0"


@pytest.mark.parametrize(
    "text, fragments",
    [
        (HEADER + "\n" + "\n".join(_row(t) for t in (0, 1, 0.5, 2)), ["row 3", "column 't [s]'", "not sorted"]),
        (HEADER + "\n" + "\n".join(_row(t) for t in (0, 1, 5)), ["row 3", "column 't [s]'", "gap"]),
        (
            HEADER.replace(",heading [deg]", "") + "\n0,30,-72,0,0,0,0,0,0\n1,30,-72,0,0,0,0,0,0",
            ["missing column", "heading"],
        ),
        (HEADER.replace("roll [deg]", "rol [deg]") + "\n" + _row(0) + "\n" + _row(1), ["unknown column 'rol'", "roll"]),
        (
            HEADER + "\n" + _row(0) + "\n" + "1,nan,-72,0,0,0,0,0,0,0",
            ["row 2", "column 'latitude [deg]'", "not finite"],
        ),
        (HEADER + "\n" + _row(0) + "\n" + _row(1, lat=90), ["row 2", "column 'latitude [deg]'", "pole"]),
    ],
)
def test_bad_trajectory_file_is_refused(tmp_path, refused, text, fragments):
    (tmp_path / "flight.csv").write_text(text + "\n")
    file = write(tmp_path / "bad.yaml", moving_document(file="flight.csv"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(file)
    assert info.value.path == "trajectory.file"
    assert "flight.csv" in info.value.message
    for fragment in fragments:
        assert fragment in info.value.message, info.value.message
    refused(moving_document(file=str(tmp_path / "flight.csv")), "trajectory.file:", fragments[-1])


def test_trajectory_file_must_be_a_regular_file(tmp_path, refused):
    (tmp_path / "adir").mkdir()
    refused(moving_document(file=str(tmp_path / "adir")), "trajectory.file:", "a directory")
    refused(moving_document(file=str(tmp_path / "absent.csv")), "trajectory.file:", "file not found")
    refused(moving_document(file="a\0b.csv"), "trajectory.file:", "NUL")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_trajectory_file_fifo_is_refused_unopened(tmp_path, refused):
    os.mkfifo(tmp_path / "pipe.csv")
    refused(moving_document(file=str(tmp_path / "pipe.csv")), "trajectory.file:", "not a regular file")


# --- models that cannot move ------------------------------------------------------------------------
def test_micron45_refuses_a_moving_scenario():
    sc = scenario_from_dict(moving_document())
    with pytest.raises(ScenarioError) as info:
        build_model(sc, "micron45")
    assert info.value.path == "trajectory" and "micron45" in info.value.message
    assert not REGISTRY["micron45"].moving


def test_every_model_without_the_moving_flag_refuses(monkeypatch):
    class Still:
        states = ()

        def __init__(self, scenario):
            self.scenario = scenario

    monkeypatch.setitem(REGISTRY, "still", ModelEntry("still", Still, "test", moving=False))
    monkeypatch.setitem(REGISTRY, "mover", ModelEntry("mover", Still, "test", moving=True))
    sc = scenario_from_dict(moving_document())
    with pytest.raises(ScenarioError) as info:
        build_model(sc, "still")
    assert info.value.path == "trajectory"
    assert isinstance(build_model(sc, "mover"), Still)
    lab = load_scenario(ROOT / "scenarios" / "lab_anaheim.yaml")
    assert isinstance(build_model(lab, "still"), Still)  # a stationary scenario suits every model


def test_check_with_micron45_refuses_a_shipped_moving_scenario(tmp_path):
    result = run("check", ROOT / "scenarios" / "trajectory_4.yaml", "--model", "micron45")
    assert result.exit_code == 2
    assert result.stderr.strip().startswith("micron-cov: error: trajectory:")
    assert len(result.stderr.strip().splitlines()) == 1


# --- the shipped moving scenarios ---------------------------------------------------------------------
MOVING = sorted(golden_moving())


@pytest.mark.parametrize("name", MOVING)
def test_shipped_moving_scenario_loads_and_checks(name):
    path = ROOT / "scenarios" / f"{name}.yaml"
    sc = load_scenario(path)
    assert sc.moving and sc.model == "exact" and sc.duration == pytest.approx(sc.trajectory.duration)
    assert any("mesg_nominal" in note for note in sc.notes)
    lab = load_scenario(ROOT / "scenarios" / "lab_anaheim.yaml")
    for key, sigma in lab.errors.items():  # the laboratory case's error levels
        np.testing.assert_array_equal(sc.errors[key], sigma, err_msg=key)
    result = run("check", path)
    assert result.exit_code == 0, result.output
    for fragment in (
        "earth",
        "mount      C_MB",
        "trajectory ",
        "case at t0",
        "distance",
        "force",
        "body rate",
        f"{path}: valid",
    ):
        assert fragment in result.output


@pytest.mark.slow
def test_shipped_moving_scenarios_are_all_listed():
    shipped = {p.stem for p in (ROOT / "scenarios").glob("*.yaml")}
    moving = {name for name in shipped if load_scenario(ROOT / "scenarios" / f"{name}.yaml").moving}
    assert moving - set(DIRECT_SIMULATION) == set(MOVING)  # those: tests/test_mcsp_outputs.py


def _state(name, t):
    return load_scenario(ROOT / "scenarios" / f"{name}.yaml").trajectory.state(np.asarray(t, float))


def test_trajectory_4_follows_table_2_4_1():
    s = _state("trajectory_4", [0.0, 2.0, 7.5, 15.0, 21.0, 25.0, 30.0])
    np.testing.assert_allclose(np.linalg.norm(s.velocity, axis=1) / FT, [0, 0, 660, 660, 660, 660, 660], atol=1e-9)
    np.testing.assert_allclose(np.degrees(s.euler[:, 1]), [0, 0, 0, 45, 45, 0, 0], atol=1e-12)
    np.testing.assert_allclose(np.degrees(s.euler[:, 2]), 45.0, atol=1e-12)
    np.testing.assert_allclose(s.euler[:, 0], 0.0)


def test_trajectory_4a_rolls_140_deg_and_back():
    s = _state("trajectory_4a", [14.0, 14.5, 14.7, 15.2, 20.8, 22.0, 30.0])
    np.testing.assert_allclose(np.degrees(s.euler[:, 0]), [0, 50, 90, 140, 140, 0, 0], atol=1e-9)
    np.testing.assert_allclose(np.degrees(s.euler_rates[:, 0]), [0, 200, 200, 0, 0, 0, 0], atol=1e-9)
    four = _state("trajectory_4", [15.0, 25.0, 30.0])
    late = _state("trajectory_4a", [15.0, 25.0, 30.0])
    np.testing.assert_allclose(late.euler[:, 1:], four.euler[:, 1:], atol=1e-12)  # same pitch and heading
    np.testing.assert_allclose(late.altitude, four.altitude, atol=1e-6)


def test_turn_5min_is_figure_2_2_1():
    s = _state("turn_5min", np.linspace(0, 300, 61))
    np.testing.assert_allclose(s.altitude, 24000 * FT, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(s.velocity, axis=1), 600 * FT, rtol=1e-12)
    assert np.max(np.degrees(s.euler_rates[:, 2])) == pytest.approx(0.75, rel=1e-12)
    assert np.degrees(s.euler[-1, 2] - s.euler[0, 2]) == pytest.approx(90.0, abs=1e-9)
    mid = _state("turn_5min", 120.0)  # in the turn: coordinated, no side force
    sideslip_force = mid.specific_force_body[1]
    assert abs(sideslip_force) < 0.01


def test_table_tests_of_chapter_4():
    yaw = load_scenario(ROOT / "scenarios" / "yaw_rate_lab.yaml")
    assert yaw.duration == 3 * 3600.0 and yaw.trajectory.heading_rate == pytest.approx(12 * DEG, rel=1e-15)
    scorsby = load_scenario(ROOT / "scenarios" / "scorsby_lab.yaml")
    assert scorsby.duration == 4 * 3600.0
    lab = load_scenario(ROOT / "scenarios" / "lab_anaheim.yaml")
    for sc in (yaw, scorsby):
        assert sc.latitude == lab.latitude
        np.testing.assert_allclose(sc.C_MB, lab.C_ML, atol=1e-15)  # the lab case on the table


def test_van_and_flight_end_at_rest_after_4_hours():
    for name in ("van_triangle", "flight_4h"):
        sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
        assert sc.duration == 4 * 3600.0 and sc.earth.name == "wgs84"
        end = sc.trajectory.state(sc.duration)
        assert np.linalg.norm(end.velocity) < 1e-9
        assert np.all(sc.trajectory.state(np.linspace(0, sc.duration, 2001)).altitude >= 0.0)
