"""``micron-cov allan``: a CSV of τ and σ, or a rate record, fitted and written as allan.csv,
fragment.yaml and allan.png through the ResultWriter; bad input refused in one line (exit 2)."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from micron_cov.analysis import allan
from micron_cov.cli import main
from micron_cov.scenario.loader import scenario_from_dict

DEG, HR, G = math.pi / 180.0, 3600.0, 9.80665
N, B, TC, K = 0.002 * DEG / 60.0, 0.01 * DEG / HR, 300.0, 2e-4 * DEG / HR / 60.0
DT = 0.1


@pytest.fixture(scope="module")
def record():
    return allan.synthetic_record(400_000, DT, N, B, TC, K, seed=2)


def _adev_csv(path, record):
    tau, adev, _ = allan.allan_deviation(record, DT)
    rows = "\n".join(f"{t:.9g},{a / (DEG / HR):.9g}" for t, a in zip(tau, adev))
    path.write_text("tau [s],adev [deg/hr]\n" + rows + "\n")
    return path


def _levels(path):
    with open(path, newline="") as fh:
        return {r["level"]: r for r in csv.DictReader(fh)}


def _lab(errors):
    return scenario_from_dict(
        {
            "name": "fragment",
            "site": {"latitude": "33.835 deg"},
            "attitude": {"C_ML": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
            "rsa": {"gamma1": [0, 0, -1], "gamma2": [1, 0, 0]},
            "time": {"duration": "1 hr", "step": "60 s"},
            "errors": errors,
        }
    )


def test_a_deviation_csv_is_fitted_and_written_with_the_plot(tmp_path, record):
    src = _adev_csv(tmp_path / "adev.csv", record)
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["allan", str(src), "-o", str(out), "--plot"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == [".micron-cov.json", "allan.csv", "allan.png", "fragment.yaml"]
    assert json.loads((out / ".micron-cov.json").read_text())["command"] == "allan"
    levels = _levels(out / "allan.csv")
    assert list(levels) == ["angle_random_walk", "bias_instability", "correlation_time", "rate_random_walk"]
    arw = levels["angle_random_walk"]
    assert arw["unit"] == "deg/sqrt(hr)" and abs(float(arw["value"]) - 0.002) < 4 * float(arw["sigma"])
    assert float(levels["bias_instability"]["sigma"]) > 0
    fragment = yaml.safe_load((out / "fragment.yaml").read_text())
    sc = _lab(fragment["errors"])  # the fragment is a scenario's errors block as it stands
    assert sc.errors["angle_random_walk"][0] == pytest.approx(float(arw["value_si"]), rel=1e-3)
    assert (out / "allan.png").stat().st_size > 1000


def test_a_rate_record_is_fitted_with_its_sample_interval(tmp_path, record):
    src = tmp_path / "rate.csv"
    np.savetxt(src, record[:200_000] / (DEG / HR), header="rate [deg/hr]", comments="", fmt="%.9g")
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["allan", str(src), "--rate", "--dt", "0.1 s", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert not (out / "allan.png").exists()
    levels = _levels(out / "allan.csv")
    for name, truth in (("angle_random_walk", 0.002), ("bias_instability", 0.01)):
        row = levels[name]
        assert abs(float(row["value"]) - truth) < 4 * float(row["sigma"]), (name, row)


def test_an_accelerometer_deviation_writes_the_velocity_keys(tmp_path):
    x = allan.synthetic_record(200_000, DT, 10e-6 * G, 5e-6 * G, 60.0, seed=5)
    tau, adev, _ = allan.allan_deviation(x, DT)
    src = tmp_path / "acc.csv"
    src.write_text("tau [s],adev [ug]\n" + "\n".join(f"{t},{a / (1e-6 * G)}" for t, a in zip(tau, adev)))
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["allan", str(src), "-o", str(out), "-q"])
    assert result.exit_code == 0 and result.output == ""
    assert "velocity_random_walk" in _levels(out / "allan.csv")
    errors = yaml.safe_load((out / "fragment.yaml").read_text())["errors"]
    assert set(errors) == {"velocity_random_walk", "bias_instability"}


@pytest.mark.parametrize(
    "content, args, expected",
    [
        (None, [], "no such file"),
        ("", [], "empty"),
        ("tau [s],adev [deg/hr]\n1,2\n2,x\n3,4\n", [], "line 3, column 2 (σ): expected a number, got 'x'"),
        ("tau [s],adev [furlongs]\n1,2\n2,3\n3,4\n", [], "expected a rate unit such as deg/hr"),
        ("tau [s],adev [deg/hr]\n1,2\n-2,3\n3,4\n", [], "line 3, column 1 (τ): expected τ > 0"),
        ("tau [s],adev [deg/hr]\n1,2\n2,1\n", [], "expected at least 3 rows"),
        ("tau [s],adev [deg/hr]\n1,2\n2\n3,4\n", [], "line 3: expected 2 column(s)"),
        ("tau [s],adev [deg/hr]\n1,2\n2,1\n4,1\n", ["--dt", "1 s"], "--dt: only a --rate record"),
        ("rate [deg/hr]\n1\n2\n3\n4\n5\n6\n7\n8\n", ["--rate"], "--rate: the record's sample interval is needed"),
        ("rate [deg/hr]\n1\n2\n3\n4\n5\n6\n7\n8\n", ["--rate", "--dt", "-1 s"], "--dt: expected a sample interval > 0"),
        ("rate [deg/hr]\n1\n2\n3\n", ["--rate", "--dt", "1 s"], "expected at least 7 samples"),
    ],
)
def test_bad_input_is_refused_in_one_line_and_writes_nothing(tmp_path, content, args, expected):
    src = tmp_path / "in.csv"
    if content is not None:
        src.write_text(content)
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["allan", str(src), "-o", str(out), *args])
    lines = result.output.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1, result.output
    assert lines[0].startswith("micron-cov: error:") and expected in lines[0], lines[0]
    assert not out.exists()


def test_the_input_is_never_overwritten_by_the_result(tmp_path, record):
    src = _adev_csv(tmp_path / "allan.csv", record)
    before = src.read_text()
    result = CliRunner().invoke(main, ["allan", str(src), "-o", str(tmp_path)])
    assert result.exit_code == 2 and "an input of this run" in result.output, result.output
    assert src.read_text() == before
