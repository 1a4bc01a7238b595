"""A scenario with every datasheet noise source (ARW, VRW, rate random walk, both bias
instabilities) runs through every command that takes error sources, each writing its result set."""

from __future__ import annotations

import copy

import pytest
import yaml
from click.testing import CliRunner
from lab import ROOT

from micron_cov.cli import main

NOISE = {
    "angle_random_walk": "0.001 deg/sqrt(hr)",
    "velocity_random_walk": "10 ug/sqrt(Hz)",
    "rate_random_walk": "1e-4 deg/hr/sqrt(hr)",
    "bias_instability": {"gyro": "0.002 deg/hr", "accelerometer": "10 ug"},
}


def _document(**blocks):
    doc = yaml.safe_load((ROOT / "scenarios" / "lab_anaheim.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc["time"] = {"duration": "1 hr", "step": "60 s"}
    doc["errors"].update(copy.deepcopy(NOISE))
    doc.update(blocks)
    return doc


def _write(path, doc):
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _scenarios(tmp):
    filter_doc = yaml.safe_load((ROOT / "scenarios" / "lab_filter_design.yaml").read_text())
    align_doc = yaml.safe_load((ROOT / "scenarios" / "lab_alignment.yaml").read_text())
    return {
        "imu": _write(tmp / "imu.yaml", _document()),
        "short": _write(tmp / "short.yaml", _document(time={"duration": "2 min", "step": "10 s"})),
        "filter": _write(
            tmp / "filter.yaml", _document(measurements=filter_doc["measurements"], filter=filter_doc["filter"])
        ),
        "align": _write(tmp / "align.yaml", _document(alignment=align_doc["alignment"])),
    }


COMMANDS = {
    "propagate": ("imu", []),
    "budget": ("imu", []),
    "montecarlo": ("imu", ["-n", "20", "--seed", "1"]),
    "compare": ("imu", []),
    "sweep": ("imu", ["--set", "errors.angle_random_walk=0.001 deg/sqrt(hr),0.002 deg/sqrt(hr)"]),
    "predict": ("imu", ["-n", "20", "--seed", "1"]),
    "simulate": ("short", ["--seed", "1"]),
    "simulate --trials": ("short", ["--seed", "1", "--trials", "4"]),
    "filter": ("filter", []),
    "align": ("align", []),
}


@pytest.mark.slow
def test_every_command_takes_the_datasheet_noise(tmp_path):
    files = _scenarios(tmp_path)
    runner = CliRunner()
    for name, (which, extra) in COMMANDS.items():
        out = tmp_path / name.replace(" --", "_")
        res = runner.invoke(main, [name.split()[0], str(files[which]), *extra, "-o", str(out), "-q"])
        assert res.exit_code == 0, (name, res.output)
        assert any(p.suffix in (".csv", ".json") for p in out.iterdir()), (name, sorted(out.iterdir()))
    # identify: the simulated trial as a recorded run of the same scenario, the noise taken as known
    res = runner.invoke(
        main, ["identify", str(files["short"]), str(tmp_path / "simulate" / "errors.csv"), "-o", str(tmp_path / "id")]
    )
    assert res.exit_code == 0, res.output
    assert "known noise, not estimated" in res.output, res.output
    assert (tmp_path / "id" / "identified.yaml").exists()
