"""Run files: what read_run accepts, what it refuses (file, row and column named), and the round trip."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from micron_cov.errors import ArgumentTypeError, MicronCovError
from micron_cov.scenario.run_file import MIN_ROWS, RunFileError, RunRecord, read_run, read_runs, write_run
from micron_cov.units import ARCMIN, FT, NM

GOOD = """\
# type: lab_stationary
# latitude: 33.835 deg
# attitude: heading 45 deg
# duration: 4 hr
# initial_azimuth_error: 5 arcmin
t [hr],dr_N [nm],dr_E [nm],dv_N [ft/s],dv_E [ft/s]
0,0,0,0.5,-0.5
1,0.5,0.25,1.0,2.0
2,1.0,0.5,1.5,-2.0
"""


def _file(tmp_path, text, name="run.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _error(tmp_path, text):
    with pytest.raises(RunFileError) as info:
        read_run(_file(tmp_path, text))
    return str(info.value)


def test_a_good_file_reads_into_si(tmp_path):
    run = read_run(_file(tmp_path, GOOD, "lab_07.csv"))
    assert run.name == "lab_07"
    assert run.states == ("dr_N", "dr_E", "dv_N", "dv_E")
    np.testing.assert_allclose(run.times, [0.0, 3600.0, 7200.0], rtol=0, atol=0)
    np.testing.assert_allclose(run.column("dr_N"), [0.0, 0.5 * NM, NM], rtol=1e-15)
    np.testing.assert_allclose(run.column("dv_E"), [-0.5 * FT, 2 * FT, -2 * FT], rtol=1e-15)
    assert run.column("psi_D") is None
    assert run.meta["type"] == "lab_stationary" and run.run_type == "lab_stationary"
    assert run.group == "lab, stationary"
    assert run.meta["latitude"] == pytest.approx(math.radians(33.835), rel=1e-14)
    assert run.meta["duration"] == 4 * 3600.0
    assert run.meta["initial_azimuth_error"] == pytest.approx(5 * ARCMIN, rel=1e-14)
    assert run.meta["attitude"] == "heading 45 deg"


def test_a_file_without_metadata_is_a_run_file(tmp_path):
    """The errors.csv of micron-cov simulate: no metadata lines, t [s], the nine states."""
    header = "t [s]," + ",".join(f"{s} [{u}]" for s, u in (("psi_N", "arcsec"), ("dv_N", "kts"), ("dr_N", "nm")))
    run = read_run(_file(tmp_path, header + "\n0,1,2,3\n60,1,2,3\n120,1,2,3\n"))
    assert run.meta == {} and run.run_type == "unspecified" and run.group == "unspecified"
    assert run.states == ("psi_N", "dv_N", "dr_N")


def test_round_trip_in_other_units(tmp_path):
    rng = np.random.default_rng(3)
    times = np.arange(0.0, 4 * 3600.0 + 1, 60.0)
    states = ("psi_N", "psi_E", "psi_D", "dv_N", "dv_E", "dv_D", "dr_N", "dr_E", "dr_D")
    values = rng.standard_normal((times.size, 9)) * np.array([1e-5] * 3 + [0.5] * 3 + [1e3] * 3)
    meta = {
        "type": "van_moving",
        "latitude": 0.59,
        "duration": 14400.0,
        "test": "47K",
        "note": "a note: with colon",
        "initial_azimuth_error": 1.2e-3,
    }
    record = RunRecord("van_01", times, states, values, meta)
    for units in (None, {"t": "hr", "dr": "ft", "dv": "ft/s", "psi": "arcmin"}):
        back = read_run(write_run(tmp_path / "van_01.csv", record, units))
        assert back.states == states and back.name == "van_01"
        np.testing.assert_allclose(back.times, times, rtol=1e-11)
        np.testing.assert_allclose(back.values, values, rtol=1e-11, atol=0)
        assert back.meta.keys() == meta.keys() and back.meta["note"] == "a note: with colon"
        for key in ("latitude", "duration", "initial_azimuth_error"):
            assert back.meta[key] == pytest.approx(meta[key], rel=1e-11)


def test_write_refuses_unknown_metadata(tmp_path):
    record = RunRecord("x", np.arange(3.0), ("dr_N",), np.zeros((3, 1)), {"colour": "red"})
    with pytest.raises(ValueError, match="colour"):
        write_run(tmp_path / "x.csv", record)


def test_read_runs_keeps_order_and_refuses_duplicate_names(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    one, two = _file(tmp_path / "a", GOOD, "r1.csv"), _file(tmp_path / "b", GOOD, "r2.csv")
    assert [r.name for r in read_runs([two, one])] == ["r2", "r1"]
    same = _file(tmp_path / "b", GOOD, "r1.csv")
    with pytest.raises(RunFileError, match="second run named 'r1'"):
        read_runs([one, same])
    with pytest.raises(RunFileError, match="no run files"):
        read_runs([])


# --- bad input: file, row and column named ----------------------------------------------


@pytest.mark.parametrize(
    "text, expected",
    [
        # columns
        ("t [s],dr_N [nm],dr_X [nm]\n0,0,0\n1,1,1\n2,2,2\n", "line 1, column 'dr_X [nm]': unknown column 'dr_X'"),
        ("t [s],dr_N [nm],dr_N [ft]\n0,0,0\n1,1,1\n2,2,2\n", "column 'dr_N [ft]': column 'dr_N' appears twice"),
        ("t [s]\n0\n1\n2\n", "missing columns"),
        ("dr_N [nm],t [s]\n0,0\n1,1\n2,2\n", "column 'dr_N [nm]': the first column must be the time"),
        ("t [s],dr_N\n0,0\n1,1\n2,2\n", "column 'dr_N': expected a column such as"),
        ("t [s],dr_N [nm],dr_E [nm]\n0,0,0\n1,1\n2,2,2\n", "row 2 (line 3): expected 3 values, found 2"),
        # units
        ("t [s],dr_N [parsec]\n0,0\n1,1\n2,2\n", "column 'dr_N [parsec]': cannot use the unit [parsec]"),
        ("t [s],dr_N [ft/s]\n0,0\n1,1\n2,2\n", "column 'dr_N [ft/s]': cannot use the unit [ft/s]: wrong unit"),
        ("t [m],dr_N [nm]\n0,0\n1,1\n2,2\n", "column 't [m]': cannot use the unit [m]"),
        ("t [s],psi_N [m]\n0,0\n1,1\n2,2\n", "column 'psi_N [m]'"),
        (
            "t [s],dv_N [ft/]\n0,0\n1,1\n2,2\n",
            "column 'dv_N [ft/]': cannot use the unit [ft/]: cannot read the unit of '1 ft/'",
        ),
        ("t [s],dv_N [3 ft/s]\n0,0\n1,1\n2,2\n", "column 'dv_N [3 ft/s]': cannot use the unit [3 ft/s]"),
        ("t [s],dv_N [ft/s; x]\n0,0\n1,1\n2,2\n", "cannot use the unit [ft/s; x]: unknown unit 'x' in '1 ft/s; x'"),
        ("t [s],dv_N [m/s/s]\n0,0\n1,1\n2,2\n", "cannot use the unit [m/s/s]: wrong unit: expected a velocity"),
        ("t [s],dv_N []\n0,0\n1,1\n2,2\n", "column 'dv_N []': expected a column such as 'dr_N [nm]'"),
        # values
        ("t [s],dr_N [nm]\n0,0\n1,x\n2,2\n", "row 2 (line 3), column 'dr_N [nm]': expected a number, got 'x'"),
        ("t [s],dr_N [nm]\n0,0\n1,nan\n2,2\n", "row 2 (line 3), column 'dr_N [nm]': value is not finite"),
        ("t [s],dr_N [nm]\n0,0\n1,1\ninf,2\n", "row 3 (line 4), column 't [s]': value is not finite"),
        ("t [s],dr_N [nm]\n0,0\n1,\n2,2\n", "row 2 (line 3), column 'dr_N [nm]': expected a number, got ''"),
        ("t [s],dr_N [nm]\n0,0\n1,1 # late comment\n2,2\n", "row 2 (line 3), column 'dr_N [nm]': expected a number"),
        # times
        ("t [s],dr_N [nm]\n0,0\n2,1\n1,2\n", "row 3 (line 4), column 't [s]': times not sorted (earlier than row 2)"),
        ("t [s],dr_N [nm]\n0,0\n1,1\n1,2\n", "row 3 (line 4), column 't [s]': duplicate time (the same as row 2)"),
        # rows
        ("t [s],dr_N [nm]\n0,0\n1,1\n", f"too few rows: expected at least {MIN_ROWS}"),
        ("t [s],dr_N [nm]\n", "too few rows"),
        ("# type: lab_stationary\n", "expected a header line"),
        ("", "expected a header line"),
        # metadata
        ("# colour: red\nt [s],dr_N [nm]\n0,0\n1,1\n2,2\n", "line 1: unknown metadata key 'colour'"),
        ("# latitdue: 30 deg\nt [s],dr_N [nm]\n0,0\n1,1\n2,2\n", "did you mean 'latitude'?"),
        ("# latitude: 30\nt [s],dr_N [nm]\n0,0\n1,1\n2,2\n", "line 1: metadata latitude: missing unit"),
        ("# duration: 4 furlongs\nt [s],dr_N [nm]\n0,0\n1,1\n2,2\n", "line 1: metadata duration: unknown unit"),
        ("# latitude: 100 deg\nt [s],dr_N [nm]\n0,0\n1,1\n2,2\n", "beyond ±90 deg"),
        ("# type: lab stationary\nt [s],dr_N [nm]\n0,0\n1,1\n2,2\n", "metadata 'type' must be one word"),
        ("# type:\nt [s],dr_N [nm]\n0,0\n1,1\n2,2\n", "metadata 'type' has no value"),
        ("# type: a\n# type: b\nt [s],dr_N [nm]\n0,0\n1,1\n2,2\n", "line 2: metadata 'type' given twice"),
        ("# just a remark\nt [s],dr_N [nm]\n0,0\n1,1\n2,2\n", "line 1: expected a metadata line '# key: value'"),
    ],
)
def test_bad_input_names_file_row_and_column(tmp_path, text, expected):
    message = _error(tmp_path, text)
    assert message.startswith(str(tmp_path / "run.csv"))
    assert expected in message, message
    assert "\n" not in message
    assert not message.rstrip().endswith(":"), message  # never an empty detail


def test_blank_lines_and_whitespace_are_accepted(tmp_path):
    run = read_run(_file(tmp_path, "# type: shock\n\n t [s] , dr_N [ nm ]\n0, 0\n\n60 ,1\n120,2\n"))
    np.testing.assert_allclose(run.column("dr_N"), [0, NM, 2 * NM])


def test_a_bad_row_among_many_is_found(tmp_path):
    """The fast path reads the whole table at once; the slow path still names the one bad value."""
    rows = [f"{i},{0.001 * i}" for i in range(2000)]
    rows[1500] = "1500,1e400"
    message = _error(tmp_path, "t [s],dr_E [m]\n" + "\n".join(rows) + "\n")
    assert "row 1501 (line 1502), column 'dr_E [m]': value is not finite" in message


def test_files_that_are_not_run_files(tmp_path):
    with pytest.raises(RunFileError, match="run file not found"):
        read_run(tmp_path / "absent.csv")
    with pytest.raises(RunFileError, match="got a directory"):
        read_run(tmp_path)
    (tmp_path / "latin1.csv").write_bytes(b"t [s],dr_N [nm]\n0,0\xe9\n")
    with pytest.raises(RunFileError, match="expected UTF-8"):
        read_run(tmp_path / "latin1.csv")
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    with pytest.raises(RunFileError, match="regular file"):
        read_run(fifo)
    with pytest.raises(ArgumentTypeError):
        read_run(42)


def test_the_error_is_a_user_error():
    assert issubclass(RunFileError, MicronCovError)
