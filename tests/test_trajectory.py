"""Segment trajectories and table motions: closed forms checkable by hand, exact derivatives, errors."""

from __future__ import annotations

import numpy as np
import pytest

from micron_cov.earth import sphere, wgs84
from micron_cov.errors import ScenarioError
from micron_cov.trajectory import (
    Scorsby,
    ScorsbyAxis,
    Segment,
    StartState,
    Trajectory,
    TrajectoryError,
    Turntable,
    euler_dcm,
    parse_trajectory,
)

FT = 0.3048
DEG = np.pi / 180
R = 6378137.0
OMEGA = 7.292115e-5


def manoeuvring(earth=None):
    """Every kind of segment: accelerate, climb, turn, roll with an acceleration and a held rate."""
    start = StartState(
        latitude=40 * DEG,
        longitude=-72 * DEG,
        altitude=300.0,
        speed=150.0,
        heading=30 * DEG,
        pitch=2 * DEG,
        roll=1 * DEG,
    )
    segments = [
        Segment(20.0, acceleration=3.0, pitch_rate=0.5 * DEG, roll_acceleration=0.2 * DEG),
        Segment(30.0, heading_rate=3 * DEG, roll_rate=-1 * DEG),
        Segment(25.0, acceleration=-2.0, pitch_rate=-0.4 * DEG, heading_rate=-2 * DEG, roll_acceleration=0.1 * DEG),
    ]
    return Trajectory(start, segments, earth)


def interior_times(traj, n=200):
    """Times inside the segments (central differences never straddle a boundary)."""
    t = np.linspace(0.0, traj.duration, n)
    return t[np.min(np.abs(t[:, None] - traj.boundaries[None, :]), axis=1) > 1e-2]


def test_never_moving_trajectory_is_the_laboratory_exactly():
    traj = Trajectory(StartState(latitude=33.835 * DEG), [Segment(3600.0), Segment(7200.0)])
    s = traj.state(np.linspace(0.0, traj.duration, 50))
    assert np.all(s.velocity == 0.0) and np.all(s.acceleration == 0.0)
    assert np.all(s.specific_force == [0.0, 0.0, -9.80665])
    assert np.all(s.latitude == 33.835 * DEG) and np.all(s.altitude == 0.0)
    assert np.all(s.C_BL == np.eye(3))
    assert np.all(s.transport_rate == 0.0)
    assert np.all(s.omega_ib_body == OMEGA * np.array([np.cos(33.835 * DEG), 0.0, -np.sin(33.835 * DEG)]))
    assert traj.integration_steps == 0


def test_straight_climb_matches_closed_form_position():
    """Due north, θ and V constant: h = h0 + V sinθ t, lat = lat0 + cotθ ln((R+h)/(R+h0)) on the sphere."""
    V, theta, lat0, h0 = 250.0, 1.0 * DEG, 20 * DEG, 1000.0
    traj = Trajectory(StartState(latitude=lat0, altitude=h0, speed=V, pitch=theta), [Segment(7200.0)])
    t = np.linspace(0.0, 7200.0, 101)
    s = traj.state(t)
    h = h0 + V * np.sin(theta) * t
    lat = lat0 + np.log((R + h) / (R + h0)) / np.tan(theta)
    assert np.max(np.abs(s.altitude - h)) < 1e-6
    assert np.max(np.abs(s.latitude - lat)) * R < 1e-5  # 1800 km flown: < 10 µm
    assert np.all(s.longitude == 0.0)
    assert np.all(s.acceleration == 0.0)
    omega_plus = 2 * s.earth_rate + s.transport_rate
    assert s.specific_force == pytest.approx(np.cross(omega_plus, s.velocity) - s.gravity, abs=1e-15)
    assert traj.integration_steps < 200


def test_coordinated_level_turn_has_no_side_force():
    """Level turn at V, ψ̇, roll φ: f^B − C_L^B (2ω+ρ)×v = [0, Vψ̇ cosφ − g sinφ, −Vψ̇ sinφ − g cosφ]."""
    V, rate = 200.0, 3 * DEG
    g = 9.80665
    for roll in (0.0, 10 * DEG, np.arctan(V * rate / g)):
        traj = Trajectory(
            StartState(latitude=45 * DEG, speed=V, heading=10 * DEG, roll=roll), [Segment(120.0, heading_rate=rate)]
        )
        s = traj.state(np.linspace(0.0, 120.0, 13))
        earth_part = np.einsum("nji,nj->ni", s.C_BL, np.cross(2 * s.earth_rate + s.transport_rate, s.velocity))
        expected = [0.0, V * rate * np.cos(roll) - g * np.sin(roll), -V * rate * np.sin(roll) - g * np.cos(roll)]
        assert s.specific_force_body - earth_part == pytest.approx(np.tile(expected, (13, 1)), abs=1e-12)
        assert np.all(s.altitude == 0.0)
    assert abs(expected[1]) < 1e-14  # the coordinated roll tan φ = Vψ̇/g cancels the side force


def test_flight_due_east_on_the_sphere():
    V, h, lat = 240.0, 10000.0, 50 * DEG
    traj = Trajectory(StartState(latitude=lat, altitude=h, speed=V, heading=90 * DEG), [Segment(1800.0)])
    s = traj.state(np.linspace(0.0, 1800.0, 7))
    assert s.latitude == pytest.approx(lat, abs=1e-14)  # v_N = V cos 90° ~ 1e-14 m/s
    assert s.transport_rate == pytest.approx(np.tile([V / (R + h), 0.0, -V * np.tan(lat) / (R + h)], (7, 1)), abs=1e-18)
    assert s.longitude[-1] == pytest.approx(V * 1800.0 / ((R + h) * np.cos(lat)), rel=1e-12)


@pytest.mark.parametrize("earth", [sphere(), wgs84()], ids=["sphere", "wgs84"])
def test_specific_force_matches_a_finite_difference_of_velocity(earth):
    traj = manoeuvring(earth)
    t = interior_times(traj)
    d = 1e-3
    s = traj.state(t)
    fd = (traj.state(t + d).velocity - traj.state(t - d).velocity) / (2 * d)
    assert np.max(np.abs(fd - s.acceleration)) < 1e-7  # central difference error ~ d²|v'''|
    coriolis = np.cross(2 * s.earth_rate + s.transport_rate, s.velocity)
    assert s.specific_force == pytest.approx(s.acceleration + coriolis - s.gravity, abs=1e-14)
    assert s.gravity[:, 2] == pytest.approx(earth.gravity(s.latitude, s.altitude), abs=0)
    # and the dense position output follows the position equations
    pos = lambda x: np.stack([x.latitude, x.longitude, x.altitude], -1)  # noqa: E731
    fd_pos = (pos(traj.state(t + d)) - pos(traj.state(t - d))) / (2 * d)
    rate = earth.position_rate(s.latitude, s.altitude, s.velocity)
    assert np.max(np.abs(fd_pos[:, :2] - rate[:, :2])) * R < 2e-6  # [m/s]: d² v''/6 and rounding
    assert np.max(np.abs(fd_pos[:, 2] - rate[:, 2])) < 1e-7


@pytest.mark.parametrize("earth", [sphere(), wgs84()], ids=["sphere", "wgs84"])
def test_body_rate_matches_a_finite_difference_of_the_attitude(earth):
    """Ċ_B^L = C_B^L [ω_LB^B ×] with ω_LB^B = ω_IB^B − C_L^B ω_IL."""
    traj = manoeuvring(earth)
    t = interior_times(traj)
    d = 1e-4
    s = traj.state(t)
    dc = (traj.state(t + d).C_BL - traj.state(t - d).C_BL) / (2 * d)
    w = np.einsum("nji,njk->nik", s.C_BL, dc)  # C^T Ċ = [ω_LB ×]
    fd = np.stack([w[:, 2, 1], w[:, 0, 2], w[:, 1, 0]], -1)
    w_lb = s.omega_ib_body - np.einsum("nji,nj->ni", s.C_BL, s.omega_il)
    assert np.max(np.abs(fd - w_lb)) < 1e-9
    assert np.max(np.abs(w + np.swapaxes(w, 1, 2))) < 1e-9  # C^T Ċ is skew: C stays a rotation
    assert np.max(np.abs(w_lb)) > 1e-2


def test_segment_boundaries_are_continuous():
    traj = manoeuvring()
    eps = 1e-9
    for tb in traj.boundaries[1:-1]:
        a, b = traj.state(tb - eps), traj.state(tb + eps)
        assert abs(a.latitude - b.latitude) * R < 1e-6 and abs(a.altitude - b.altitude) < 1e-6
        assert a.velocity == pytest.approx(b.velocity, abs=1e-6)
        assert a.euler == pytest.approx(b.euler, abs=1e-9)
        assert a.C_BL == pytest.approx(b.C_BL, abs=1e-9)


def test_speed_and_roll_states():
    traj = manoeuvring()
    s = traj.state(np.array([20.0, 35.0, 50.0, 75.0]))
    speed = np.linalg.norm(s.velocity, axis=1)
    assert speed == pytest.approx([210.0, 210.0, 210.0, 160.0], rel=1e-14)
    roll_rate_after_first = 0.2 * DEG * 20.0
    assert s.euler[0, 0] == pytest.approx(1 * DEG + 0.5 * 0.2 * DEG * 400.0, rel=1e-14)
    assert s.euler_rates[1, 0] == -1 * DEG  # roll_rate holds φ̇ ...
    assert s.euler[2, 0] == pytest.approx(s.euler[0, 0] - 30 * DEG, rel=1e-13)
    assert s.euler_rates[3, 0] == pytest.approx(-1 * DEG + 0.1 * DEG * 25.0, rel=1e-13)  # ... and keeps it
    assert roll_rate_after_first > 0
    assert s.euler[3, 1] == pytest.approx(2 * DEG + 10 * DEG - 10 * DEG, abs=1e-15)
    assert s.euler[3, 2] == pytest.approx(30 * DEG + 90 * DEG - 50 * DEG, rel=1e-14)


def test_vectorised_and_scalar_states_agree():
    traj = manoeuvring()
    many = traj.state(np.array([5.0, 40.0]))
    one = traj.state(40.0)
    assert one.velocity.shape == (3,) and one.C_BL.shape == (3, 3) and one.latitude.shape == ()
    assert one.omega_ib_body == pytest.approx(many.omega_ib_body[1], abs=0)
    assert traj.specific_force(40.0, "B") == pytest.approx(many.specific_force_body[1], abs=0)
    assert traj.position(40.0) == pytest.approx([many.latitude[1], many.longitude[1], many.altitude[1]], abs=0)
    with pytest.raises(ValueError, match="times must lie"):
        traj.state(traj.duration + 1.0)


def test_euler_dcm_is_the_three_two_one_rotation():
    c = euler_dcm(0.3, -0.2, 1.1)
    rz = np.array([[np.cos(1.1), -np.sin(1.1), 0], [np.sin(1.1), np.cos(1.1), 0], [0, 0, 1]])
    ry = np.array([[np.cos(-0.2), 0, np.sin(-0.2)], [0, 1, 0], [-np.sin(-0.2), 0, np.cos(-0.2)]])
    rx = np.array([[1, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]])
    assert c == pytest.approx(rz @ ry @ rx, abs=1e-15)
    # velocity along body x: v_L = C_B^L [V, 0, 0]
    traj = manoeuvring()
    s = traj.state(np.array([10.0, 60.0]))
    along_x = np.einsum("nij,j->ni", s.C_BL, [1.0, 0, 0]) * np.linalg.norm(s.velocity, axis=1)[:, None]
    assert along_x == pytest.approx(s.velocity, abs=1e-12)


def test_turntable_is_at_rest_and_turns_at_its_rate():
    lat = 33.835 * DEG
    table = Turntable(lat, -118 * DEG, heading_rate=12 * DEG, duration=3 * 3600.0)
    t = np.linspace(0.0, 3 * 3600.0, 37)
    s = table.state(t)
    assert np.all(s.velocity == 0.0) and np.all(s.transport_rate == 0.0)
    assert np.all(s.specific_force == [0.0, 0.0, -9.80665])
    earth_in_body = np.einsum("nji,nj->ni", s.C_BL, s.earth_rate)
    assert s.omega_ib_body == pytest.approx(earth_in_body + [0.0, 0.0, 12 * DEG], abs=1e-18)
    assert s.euler[:, 2] == pytest.approx(12 * DEG * t, rel=1e-15)


def test_scorsby_rates_match_a_finite_difference_and_specific_force_is_minus_gravity():
    axes = [ScorsbyAxis(10 * DEG, 8.0, 0.0), ScorsbyAxis(8 * DEG, 6.0, 0.5), ScorsbyAxis(20 * DEG, 10.0, 1.0, 45 * DEG)]
    motion = Scorsby(45 * DEG, 0.0, *axes, duration=60.0, earth=wgs84())
    t = np.linspace(0.1, 59.9, 97)
    d = 1e-4
    s = motion.state(t)
    assert np.all(s.specific_force == -s.gravity) and np.all(s.velocity == 0.0)
    dc = (motion.state(t + d).C_BL - motion.state(t - d).C_BL) / (2 * d)
    w = np.einsum("nji,njk->nik", s.C_BL, dc)
    fd = np.stack([w[:, 2, 1], w[:, 0, 2], w[:, 1, 0]], -1)
    w_lb = s.omega_ib_body - np.einsum("nji,nj->ni", s.C_BL, s.earth_rate)
    assert np.max(np.abs(fd - w_lb)) < 1e-8
    assert s.euler[:, 0] == pytest.approx(10 * DEG * np.sin(2 * np.pi * t / 8.0), abs=1e-15)


# ---------------------------------------------------------------- errors


@pytest.mark.parametrize(
    "segments, key",
    [
        ([Segment(0.0)], "segments[0].duration"),
        ([Segment(10.0), Segment(-1.0)], "segments[1].duration"),
        (
            [Segment(10.0), Segment(10.0, acceleration=-2.0), Segment(10.0, acceleration=-20.0)],
            "segments[2].acceleration",
        ),
        ([Segment(10.0, pitch_rate=5 * DEG), Segment(20.0, pitch_rate=4 * DEG)], "segments[1].pitch_rate"),
        ([Segment(10.0, roll_rate=1 * DEG, roll_acceleration=1 * DEG)], "segments[0].roll_rate"),
        ([Segment(float("nan"))], "segments[0].duration"),
        ([], "segments"),
    ],
)
def test_segment_errors_name_the_segment_and_key(segments, key):
    with pytest.raises(TrajectoryError) as info:
        Trajectory(StartState(speed=100.0), segments)
    assert info.value.path == f"trajectory.{key}"
    assert isinstance(info.value, ScenarioError)


@pytest.mark.parametrize(
    "start, key",
    [
        (StartState(latitude=90 * DEG), "start.latitude"),
        (StartState(speed=-1.0), "start.speed"),
        (StartState(pitch=-90 * DEG), "start.pitch"),
    ],
)
def test_start_errors_name_the_key(start, key):
    with pytest.raises(TrajectoryError) as info:
        Trajectory(start, [Segment(1.0)])
    assert info.value.path == f"trajectory.{key}"


def test_reaching_the_pole_is_an_error_naming_the_segment():
    start = StartState(latitude=89.9 * DEG, speed=300.0)  # ~11 km from the pole, flying north
    with pytest.raises(TrajectoryError, match="pole") as info:
        Trajectory(start, [Segment(60.0), Segment(100.0)])
    assert info.value.path == "trajectory.segments[0]"


def test_table_errors():
    with pytest.raises(TrajectoryError) as info:
        Turntable(0.5, 0.0, 0.1, duration=0.0)
    assert info.value.path == "turntable.duration"
    with pytest.raises(TrajectoryError) as info:
        Scorsby(0.5, 0.0, ScorsbyAxis(), ScorsbyAxis(1.0, 5.0, mean=0.6), ScorsbyAxis(), duration=10.0)
    assert info.value.path == "scorsby.pitch.amplitude"
    with pytest.raises(TrajectoryError) as info:
        Scorsby(0.5, 0.0, ScorsbyAxis(0.1, 0.0), ScorsbyAxis(), ScorsbyAxis(), duration=10.0)
    assert info.value.path == "scorsby.roll.period"


# ---------------------------------------------------------------- the scenario block


CONTRACT_EXAMPLE = {
    "start": {
        "latitude": "30 deg",
        "longitude": "-72 deg",
        "altitude": "0 ft",
        "speed": "0 ft/s",
        "heading": "45 deg",
        "pitch": "0 deg",
        "roll": "0 deg",
    },
    "segments": [
        {"duration": "2 s"},
        {"duration": "5.5 s", "acceleration": "120 ft/s^2"},
        {"duration": "3.5 s"},
        {"duration": "4 s", "pitch_rate": "11.25 deg/s"},
    ],
}


def test_the_contract_example_parses_and_flies():
    traj = parse_trajectory(CONTRACT_EXAMPLE)
    assert traj.duration == pytest.approx(15.0)
    s = traj.state(np.array([2.0, 7.5, 11.0, 15.0]))
    assert np.linalg.norm(s.velocity, axis=1) == pytest.approx([0.0, 660 * FT, 660 * FT, 660 * FT], abs=1e-12)
    assert s.euler[-1, 1] == pytest.approx(45 * DEG, rel=1e-14)
    # during the acceleration f^B ≈ [V̇, 0, −g]
    assert traj.specific_force(5.0, "B") == pytest.approx([120 * FT, 0.0, -9.80665], abs=2e-2)
    # the pull-up climbs: h(15) = ∫ V sin θ dt = V (1 − cos 45°)/θ̇
    assert s.altitude[-1] == pytest.approx(660 * FT * (1 - np.cos(45 * DEG)) / (11.25 * DEG), rel=1e-9)


@pytest.mark.parametrize(
    "change, key, match",
    [
        ({"segments": [{"duration": "2 s", "acceleraton": "1 m/s^2"}]}, "segments[0].acceleraton", "acceleration"),
        ({"segments": [{"duration": "2 m"}]}, "segments[0].duration", "wrong unit"),
        ({"segments": [{"acceleration": "2 m/s^2"}]}, "segments[0].duration", "missing"),
        (
            {"segments": [{"duration": "2 s", "roll_acceleration": "2 deg/s"}]},
            "segments[0].roll_acceleration",
            "angular acceleration",
        ),
        ({"start": {"latitude": "30"}}, "start.latitude", "missing unit"),
        ({"start": {"heading": "30 deg", "yaw": "1 deg"}}, "start.yaw", "unknown key"),
        ({"segments": []}, "segments", "non-empty"),
        ({"site": {}}, "site", "unknown key"),
    ],
)
def test_parse_errors_name_the_key(change, key, match):
    block = {**CONTRACT_EXAMPLE, **change}
    with pytest.raises(ScenarioError, match=match) as info:
        parse_trajectory(block)
    assert info.value.path == f"trajectory.{key}"


def test_roll_acceleration_units():
    traj = parse_trajectory({"start": {}, "segments": [{"duration": "2 s", "roll_acceleration": "3 deg/s^2"}]})
    assert traj.state(2.0).euler[0] == pytest.approx(0.5 * 3 * DEG * 4.0, rel=1e-14)


# ---------------------------------------------------------------- recorded trajectory files

from micron_cov.scenario.trajectory_file import TrajectoryFileError, read_trajectory_file, write_trajectory_file  # noqa: E402

HEADER = "t [s],latitude [deg],longitude [deg],altitude [m],v_N [m/s],v_E [m/s],v_D [m/s],roll [deg],pitch [deg],heading [deg]"


def round_trip(traj, tmp_path, rate=10.0, earth=None):
    file = write_trajectory_file(tmp_path / "flight.csv", traj, np.arange(0.0, traj.duration + 1e-9, 1.0 / rate))
    return read_trajectory_file(file, earth)


def test_recorded_smooth_segment_at_10_hz(tmp_path):
    """One segment (no jumps): the splines reproduce f^L to 1e-6 m/s² (0.1 µg) and ω_IB^B to 1e-12 rad/s."""
    traj = Trajectory(
        StartState(latitude=0.7, speed=150.0, heading=0.5, pitch=0.05, roll=0.1),
        [Segment(60.0, acceleration=2.0, heading_rate=3 * DEG, pitch_rate=0.2 * DEG, roll_acceleration=0.5 * DEG)],
    )
    rec = round_trip(traj, tmp_path)
    t = np.linspace(0.0, 60.0, 3001)
    a, b = traj.state(t), rec.state(t)
    assert np.max(np.linalg.norm(a.specific_force - b.specific_force, axis=1)) < 1e-6
    assert np.max(np.linalg.norm(a.omega_ib_body - b.omega_ib_body, axis=1)) < 1e-12  # Euler angles quadratic in t
    assert np.max(np.abs(a.latitude - b.latitude)) * R < 1e-6
    assert np.max(np.abs(a.altitude - b.altitude)) < 1e-6
    assert np.max(np.abs(a.C_BL - b.C_BL)) < 1e-12


@pytest.mark.parametrize("earth", [sphere(), wgs84()], ids=["sphere", "wgs84"])
def test_recorded_manoeuvre_at_10_hz(tmp_path, earth):
    """Across segment boundaries the spline cannot follow the jumps in acceleration and Euler rate;
    the error dies out within two seconds (0.27 per sample)."""
    traj = manoeuvring(earth)
    rec = round_trip(traj, tmp_path, earth=earth)
    t = np.linspace(0.0, traj.duration, 5001)
    a, b = traj.state(t), rec.state(t)
    distance = np.min(np.abs(t[:, None] - traj.boundaries[None, 1:-1]), axis=1)
    df = np.linalg.norm(a.specific_force - b.specific_force, axis=1)
    dw = np.linalg.norm(a.omega_ib_body - b.omega_ib_body, axis=1)
    assert df[distance > 2.0].max() < 1e-6 and dw[distance > 2.0].max() < 1e-11
    assert df[distance > 1.0].max() < 5e-5 and dw[distance > 1.0].max() < 5e-7
    assert np.max(np.abs(a.latitude - b.latitude)) * R < 1e-6
    assert df.max() > 1.0  # near the jumps the error is real: the bounds above are not vacuous


def test_recorded_turntable_is_at_rest_exactly(tmp_path):
    table = Turntable(0.6, 2.0, heading_rate=12 * DEG, duration=60.0)
    rec = round_trip(table, tmp_path)
    s = rec.state(np.linspace(0.0, 60.0, 601))
    assert np.all(s.velocity == 0.0) and np.all(s.specific_force == -s.gravity)
    assert s.euler_rates[:, 2] == pytest.approx(12 * DEG, rel=1e-12)


def test_recorded_units_and_time_origin(tmp_path):
    file = tmp_path / "units.csv"
    file.write_text(
        "t [min],heading [rad],latitude [deg],longitude [deg],altitude [ft],v_N [kts],v_E [m/s],"
        "v_D [ft/s],roll [deg],pitch [arcmin]\n"
        "1,0,10,20,1000,0,0,0,0,60\n2,0,10,20,1000,0,0,0,0,60\n\n"
    )
    rec = read_trajectory_file(file, max_gap=60.0)
    assert rec.duration == pytest.approx(60.0)
    s = rec.state(0.0)
    assert s.altitude == pytest.approx(304.8) and s.euler[1] == pytest.approx(1 * DEG)


def write_rows(tmp_path, rows, header=HEADER):
    file = tmp_path / "bad.csv"
    file.write_text(header + "\n" + "\n".join(rows) + "\n")
    return file


GOOD = ["0,30,-72,0,0,0,0,0,0,45", "0.1,30,-72,0,0,0,0,0,0,45", "0.2,30,-72,0,0,0,0,0,0,45"]


@pytest.mark.parametrize(
    "rows, header, where, match",
    [
        (GOOD[:1] + GOOD[2:] + GOOD[1:2], HEADER, "row 3 (line 4), column 't [s]'", "not sorted"),
        (GOOD[:2] + GOOD[1:2], HEADER, "row 3 (line 4), column 't [s]'", "duplicate time"),
        (GOOD[:2] + ["5,30,-72,0,0,0,0,0,0,45"], HEADER, "row 3 (line 4), column 't [s]'", "gap of 4.9 s"),
        (
            GOOD[:1] + ["0.1,30,-72,0,nan,0,0,0,0,45"] + GOOD[2:],
            HEADER,
            "row 2 (line 3), column 'v_N [m/s]'",
            "not finite",
        ),
        (
            GOOD[:1] + ["0.1,30,-72,0,fast,0,0,0,0,45"] + GOOD[2:],
            HEADER,
            "row 2 (line 3), column 'v_N [m/s]'",
            "expected a number",
        ),
        (
            GOOD[:1] + ["0.1,30,-72,0,0,0,0,0,90,45"] + GOOD[2:],
            HEADER,
            "row 2 (line 3), column 'pitch [deg]'",
            "pitch reaches",
        ),
        (
            GOOD[:1] + ["0.1,-90,-72,0,0,0,0,0,0,45"] + GOOD[2:],
            HEADER,
            "row 2 (line 3), column 'latitude [deg]'",
            "pole",
        ),
        (GOOD[:1] + ["0.1,30,-72,0,0,0,0,0,45"] + GOOD[2:], HEADER, "row 2 (line 3)", "expected 10 values"),
        (GOOD, HEADER.replace(",heading [deg]", ""), "line 1", "missing column.*heading"),
        (
            GOOD,
            HEADER.replace("heading [deg]", "heding [deg]"),
            "line 1, column 'heding [deg]'",
            "unknown column 'heding' \\(did you mean 'heading'",
        ),
        (
            GOOD,
            HEADER.replace("altitude [m]", "altitude [mtrs]"),
            "line 1, column 'altitude [mtrs]'",
            "cannot use the unit",
        ),
        (GOOD, HEADER.replace("altitude [m]", "altitude [s]"), "line 1, column 'altitude [s]'", "wrong unit"),
        (GOOD, HEADER.replace("altitude [m]", "altitude"), "line 1, column 'altitude'", "in brackets"),
        (GOOD, HEADER.replace("roll [deg]", "pitch [deg]"), "line 1, column 'pitch [deg]'", "twice"),
        (GOOD[:1], HEADER, "", "at least 2 rows"),
    ],
)
def test_bad_trajectory_files_name_file_row_and_column(tmp_path, rows, header, where, match):
    file = write_rows(tmp_path, rows, header)
    with pytest.raises(TrajectoryFileError, match=match) as info:
        read_trajectory_file(file)
    assert info.value.path.startswith(str(file))
    assert where in info.value.path
    assert isinstance(info.value, ScenarioError)


def test_gap_limit_is_a_parameter_and_missing_file_is_an_error(tmp_path):
    file = write_rows(tmp_path, GOOD[:2] + ["5,30,-72,0,0,0,0,0,0,45"])
    assert read_trajectory_file(file, max_gap=10.0).duration == pytest.approx(5.0)
    with pytest.raises(TrajectoryFileError, match="cannot read") as info:
        read_trajectory_file(tmp_path / "absent.csv")
    assert "absent.csv" in info.value.path
