"""What a moving scenario gives besides the RMS numbers: trajectory.csv, trajectory.png, marks, check lines."""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from lab import lab_scenario

from micron_cov.output import tables
from micron_cov.output.plots import BOUNDARY_LABEL, plot_rms, plot_trajectory, rms_figure, trajectory_figure
from micron_cov.scenario.trajectory_file import read_trajectory_file, write_trajectory_file
from micron_cov.trajectory import Segment, StartState, Trajectory, Turntable

HEADER = (
    "t [s],latitude [deg],longitude [deg],altitude [m],v_N [m/s],v_E [m/s],v_D [m/s],"
    "roll [deg],pitch [deg],heading [deg]"
)
V = 200.0  # [m/s]
TURN_RATE = math.radians(3.0)  # [rad/s]
G0 = 9.80665  # [m/s²] the sphere's surface gravity


def flight():
    """Straight, roll in, a level turn of 180 deg, roll out, pull up, climb while accelerating, level off."""
    bank = math.atan(V * TURN_RATE / G0)
    start = StartState(latitude=lab_scenario().latitude, longitude=math.radians(-117.9), altitude=1000.0, speed=V)
    return Trajectory(
        start,
        [
            Segment(60.0),
            Segment(5.0, roll_rate=bank / 5),
            Segment(60.0, heading_rate=TURN_RATE, roll_rate=0.0),
            Segment(5.0, roll_rate=-bank / 5),
            Segment(5.0, roll_rate=0.0, pitch_rate=math.radians(1.0)),
            Segment(120.0, acceleration=0.5),
            Segment(5.0, pitch_rate=math.radians(-1.0)),
        ],
    )


def moving_scenario(motion, step=10.0):
    """The laboratory scenario flown along ``motion`` (as the loader of a moving scenario would set it)."""
    lab = lab_scenario(step=step)
    return dataclasses.replace(
        lab, model="exact", trajectory=motion, C_MB=lab.C_ML, moving=True, duration=motion.duration
    )


def stationary_result(scenario):
    """A stationary covariance run on the moving scenario's time grid, reported as the moving scenario's result.

    The exact model along a trajectory is not part of this module's concern (and may not be
    available); the outputs tested here depend only on the result's times and its scenario.
    """
    from micron_cov.analysis.propagate import propagate

    still = dataclasses.replace(scenario, model="micron45", trajectory=None, C_MB=None, moving=False)
    return dataclasses.replace(propagate(still), scenario=scenario)


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return ",".join(rows[0]), np.array(rows[1:], float)


def expected_columns(motion, times):
    s = motion.state(times)
    return np.column_stack(
        [s.time, np.degrees(s.latitude), np.degrees(s.longitude), s.altitude, s.velocity, np.degrees(s.euler)]
    )


# --- trajectory.csv -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "motion", [flight(), Turntable(0.59, 0.1, math.radians(12.0), 300.0)], ids=["segments", "turntable"]
)
def test_trajectory_csv_holds_the_motion_at_the_times_and_reads_back(tmp_path, motion):
    times = np.linspace(0.0, motion.duration, 53)
    path = write_trajectory_file(tmp_path / "trajectory.csv", motion, times)
    header, data = read_csv(path)
    assert header == HEADER
    np.testing.assert_array_equal(data[:, 0], times)
    np.testing.assert_allclose(data, expected_columns(motion, times), rtol=1e-14, atol=1e-12)
    back = read_trajectory_file(path, max_gap=10.0)
    assert back.duration == pytest.approx(motion.duration, rel=1e-15)
    np.testing.assert_allclose(expected_columns(back, times), data, rtol=1e-12, atol=1e-9)


# --- the CLI ---------------------------------------------------------------------------------------


def run_cli(monkeypatch, tmp_path, scenario, *args):
    """``micron-cov propagate`` of ``scenario``: the loader and the propagation are replaced.

    The loader of moving scenarios and the exact model along a trajectory are built
    elsewhere, so the file is not read and the propagation returns a stationary run on
    the scenario's time grid; everything the command then writes is the real thing.
    """
    import micron_cov.analysis.propagate
    import micron_cov.scenario.loader
    from micron_cov.cli import main

    result = stationary_result(scenario) if scenario.moving else None
    monkeypatch.setattr(micron_cov.scenario.loader, "load_scenario", lambda path: scenario)
    if result is not None:
        monkeypatch.setattr(micron_cov.analysis.propagate, "propagate", lambda *a, **k: result)
    out = tmp_path / "out"
    res = CliRunner().invoke(
        main, ["propagate", str(tmp_path / "any.yaml"), "-o", str(out), *args], catch_exceptions=False
    )
    assert res.exit_code == 0, res.output
    return out, result, res.output


@pytest.mark.slow
def test_propagate_of_a_moving_scenario_writes_trajectory_csv_and_png(monkeypatch, tmp_path):
    motion = flight()
    scenario = moving_scenario(motion)
    out, result, output = run_cli(monkeypatch, tmp_path, scenario, "--plot")
    assert sorted(p.name for p in out.iterdir()) == [
        ".micron-cov.json",
        "rms.csv",
        "rms.png",
        "summary.json",
        "trajectory.csv",
        "trajectory.png",
    ]
    assert set(json.loads((out / ".micron-cov.json").read_text())["files"]) >= {"trajectory.csv", "trajectory.png"}
    header, data = read_csv(out / "trajectory.csv")
    assert header == HEADER
    np.testing.assert_array_equal(data[:, 0], result.times)
    assert data[-1, 0] == motion.duration and len(data) == len(np.loadtxt(out / "rms.csv", delimiter=",", skiprows=1))
    np.testing.assert_allclose(data, expected_columns(motion, result.times), rtol=1e-14, atol=1e-12)
    assert (out / "trajectory.png").stat().st_size > 20_000
    assert "trajectory.csv" in output and "trajectory.png" in output


def test_propagate_without_plot_writes_no_trajectory_png(monkeypatch, tmp_path):
    out, _, _ = run_cli(monkeypatch, tmp_path, moving_scenario(flight()), "-q")
    assert sorted(p.name for p in out.iterdir()) == [".micron-cov.json", "rms.csv", "summary.json", "trajectory.csv"]


def test_a_stationary_scenario_writes_no_trajectory_files(monkeypatch, tmp_path):
    out, _, _ = run_cli(monkeypatch, tmp_path, lab_scenario(duration=3600.0), "--plot", "-q")
    names = sorted(p.name for p in out.iterdir())
    assert names == [".micron-cov.json", "rms.csv", "rms.png", "summary.json"]


# --- the summary and the check lines ---------------------------------------------------------------


def transport_bound(latitude, speed):
    """Largest size of the Coriolis and transport-rate terms ((2Ω + ρ) × v) [m/s²] and of ω + ρ [rad/s]."""
    rho = speed * (1.0 + abs(math.tan(latitude))) / 6378137.0
    return (2 * 7.292115e-5 + rho) * speed, 7.292115e-5 + rho


def test_straight_segment_distance_is_speed_times_time():
    T = 600.0  # due north: along a meridian, a great circle (a constant heading otherwise is a rhumb line)
    motion = Trajectory(StartState(latitude=0.6, altitude=500.0, speed=V), [Segment(T)])
    s = tables.trajectory_summary(motion)
    assert s["duration"] == T
    assert s["distance_along"] == pytest.approx(V * T, rel=1e-12)
    chord = V * T * (1 - (V * T) ** 2 / (24 * (6378137.0 + 500.0) ** 2))  # a great-circle arc's chord
    assert s["distance_straight"] == pytest.approx(chord, rel=1e-10)
    assert s["altitude"] == pytest.approx((500.0, 500.0), abs=1e-6)
    half = tables.trajectory_summary(motion, duration=T / 2)
    assert half["duration"] == T / 2 and half["distance_along"] == pytest.approx(V * T / 2, rel=1e-12)


def test_level_coordinated_turn_specific_force_and_body_rate():
    lat, h = 0.6, 0.0
    g = G0  # at h = 0 on the sphere
    bank = math.atan(V * TURN_RATE / g)
    motion = Trajectory(
        StartState(latitude=lat, altitude=h, speed=V, roll=bank), [Segment(90.0, heading_rate=TURN_RATE)]
    )
    s = tables.trajectory_summary(motion)
    f_bound, w_bound = transport_bound(lat, V)
    want = g * math.sqrt(1 + (V * TURN_RATE / g) ** 2)
    assert abs(want - g) > 50 * f_bound  # the check can tell a turn from straight flight
    assert s["specific_force"][0] == pytest.approx(want, abs=f_bound)
    assert s["specific_force"][1] == pytest.approx(want, abs=f_bound)
    assert s["body_rate_norm"] == pytest.approx(TURN_RATE, abs=w_bound)
    # coordinated: the yaw and pitch rates are ψ̇ cos φ and ψ̇ sin φ, no roll rate
    np.testing.assert_allclose(
        s["body_rate"], [0.0, TURN_RATE * math.sin(bank), TURN_RATE * math.cos(bank)], atol=w_bound
    )
    assert s["distance_along"] == pytest.approx(V * 90.0, rel=1e-12)
    radius = V / TURN_RATE  # 90 s at 3 deg/s: an arc of 270 deg, whose chord is 2 r sin(135 deg)
    assert s["distance_straight"] == pytest.approx(2 * radius * math.sin(math.radians(135.0)), rel=2e-3)


def test_check_lines_of_a_flight():
    motion = flight()
    scenario = moving_scenario(motion)
    lines = tables.trajectory_lines(scenario)
    text = "\n".join(lines)
    s = tables.trajectory_summary(motion)
    assert lines[0] == "  trajectory 7 segments, 260 s"
    rows = [line for line in lines if line.startswith("             ")]
    assert len(rows) == 7
    assert [r.split()[0] for r in rows] == [str(i) for i in range(7)]
    durations = [" ".join(r.split()[3:5]) for r in rows]
    assert durations == ["1 min", "5 s", "1 min", "5 s", "5 s", "2 min", "5 s"]  # each in the unit that reads best
    assert "turn +3 deg/s, heading 0 → 180 deg" in rows[2]
    assert "speed 200 → 260 m/s (+0.5 m/s^2)" in rows[5]
    assert rows[0].endswith("steady at 200 m/s")
    # distance: 60 s + 5 + 60 + 5 + 5 at 200 m/s, 120 s from 200 to 260 m/s, 5 s at 260 m/s
    distance = 200.0 * 135 + 0.5 * (200 + 260) * 120 + 260.0 * 5
    assert s["distance_along"] == pytest.approx(distance, rel=1e-12)
    assert f"{distance / 1000:.6g} km along the path" in text
    f_bound, _ = transport_bound(scenario.latitude, 260.0)
    g_1000 = G0 * (6378137.0 / (6378137.0 + 1000.0)) ** 2
    turn = g_1000 * math.sqrt(1 + (V * TURN_RATE / g_1000) ** 2)
    assert s["specific_force"][1] == pytest.approx(turn, abs=f_bound)
    # the push-over at -1 deg/s and 260 m/s unloads the vehicle most as it levels off: |f| = g(h) - V |θ̇|
    g_top = G0 * (6378137.0 / (6378137.0 + s["altitude"][1])) ** 2
    assert s["specific_force"][0] == pytest.approx(g_top - 260.0 * math.radians(1.0), abs=f_bound)
    assert s["altitude"][0] == pytest.approx(1000.0, abs=1e-9)
    assert f"|f| {s['specific_force'][0] / G0:.5g} to {s['specific_force'][1] / G0:.5g} g" in text
    assert "earth      sphere, R = 6378137 m" in text


def test_check_lines_of_a_turntable_and_of_the_laboratory():
    table = Turntable(0.59, 0.0, math.radians(12.0), 3 * 3600.0)
    lines = tables.trajectory_lines(moving_scenario(table, step=60.0))
    assert lines[0].startswith("  trajectory turntable at latitude 33.8")
    assert "heading rate +12 deg/s" in lines[0] and lines[0].endswith(", 3 hr")
    assert not any("segments" in line for line in lines)
    assert "0 km along the path, 0 km from start to end" in "\n".join(lines)
    assert "z 12 deg/s" in "\n".join(lines)
    assert tables.trajectory_lines(lab_scenario()) == []


# --- figures ---------------------------------------------------------------------------------------


def boundary_marks(ax):
    """x of the dashed boundary lines of a panel."""
    return sorted(
        float(line.get_xdata()[0])
        for line in ax.get_lines()
        if line.get_linestyle() == "--" and line.get_color() == "tab:purple"
    )


def legend_labels(fig):
    return [label for ax in fig.axes for label in ax.get_legend_handles_labels()[1]]


@pytest.mark.slow
def test_trajectory_figure_marks_the_boundaries(tmp_path):
    motion = flight()
    fig = trajectory_figure(motion, title="flight")
    try:
        track, *time_panels = fig.axes
        inner = list(motion.boundaries[1:-1])  # s: the figure's time axis is in s for 260 s
        for ax in time_panels:
            assert boundary_marks(ax) == pytest.approx(inner)
        assert [ax.get_title() for ax in time_panels] == ["altitude", "speed |v|", "roll", "pitch", "heading"]
        dots = [line for line in track.get_lines() if line.get_label() == BOUNDARY_LABEL]
        assert len(dots) == 1 and len(dots[0].get_xdata()) == len(inner)
        assert legend_labels(fig).count(BOUNDARY_LABEL) == 2  # once on the track, once on the time panels
        assert track.get_xlabel() == "east of the start [km]"
    finally:
        from micron_cov.output.plots import pyplot

        pyplot().close(fig)
    path = plot_trajectory(tmp_path / "trajectory.png", motion, title="flight")
    assert path.stat().st_size > 20_000


@pytest.mark.slow
def test_rms_figure_marks_the_segment_boundaries_once(tmp_path):
    motion = flight()
    result = stationary_result(moving_scenario(motion))
    from micron_cov.output.plots import pyplot

    fig = rms_figure(result)
    try:
        assert len(fig.axes) == 9
        for ax in fig.axes:
            assert boundary_marks(ax) == pytest.approx(list(motion.boundaries[1:-1]))
        assert legend_labels(fig).count(BOUNDARY_LABEL) == 1
    finally:
        pyplot().close(fig)
    still = rms_figure(dataclasses.replace(result, scenario=lab_scenario(step=10.0)))
    try:
        assert all(boundary_marks(ax) == [] for ax in still.axes)
        assert BOUNDARY_LABEL not in legend_labels(still)
    finally:
        pyplot().close(still)
    assert plot_rms(tmp_path / "rms.png", result).stat().st_size > 20_000


def test_ground_track_in_distance_then_in_degrees_for_long_flights():
    from micron_cov.output.plots import LONG_FLIGHT, ground_track

    for T, unit in ((30.0, "m"), (600.0, "km"), (3000.0, "deg")):  # 6 km, 120 km, 600 km due east
        motion = Trajectory(StartState(latitude=0.6, longitude=0.2, speed=V, heading=math.pi / 2), [Segment(T)])
        state = motion.state(np.linspace(0.0, T, 11))
        east, north, got = ground_track(motion, state)
        assert got == unit
        if unit == "deg":
            assert V * T > LONG_FLIGHT
            np.testing.assert_allclose(east, np.degrees(state.longitude), rtol=1e-15)
            np.testing.assert_allclose(north, np.degrees(state.latitude), rtol=1e-15)
        else:
            scale = 1000.0 if unit == "km" else 1.0
            assert east[-1] * scale == pytest.approx(V * T, rel=1e-10)  # due east: along the parallel
            assert abs(north).max() * scale < 1e-9 * V * T
