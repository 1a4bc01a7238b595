"""``micron-cov propagate`` end to end: files, contract, and every bad-input path."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from micron_cov.cli import main
from micron_cov.states import MICRON45_STATES

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"
DATA = Path(__file__).parent / "data"

NAV_UNITS = {"rad", "mrad", "urad", "deg", "arcmin", "arcsec", "m/s", "ft/s", "kts", "m", "km", "ft", "nm"}


def run(args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def test_lab_run_writes_the_contract(tmp_path):
    out = tmp_path / "lab"
    res = run(["propagate", LAB, "-o", out, "--plot"])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [".micron-cov.json", "rms.csv", "rms.png", "summary.json"]
    with open(out / "rms.csv") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header[0] == "t [s]"
    assert [h.split(" [")[0] for h in header[1:]] == [s.name for s in MICRON45_STATES]
    assert all(h.split("[")[1].rstrip("]") in NAV_UNITS for h in header[1:10])
    assert len(rows) == 1 + 721
    assert float(rows[-1][0]) == 43200.0
    # at least 10 significant digits
    assert all(len(v.replace(".", "").replace("-", "").split("e")[0].lstrip("0")) >= 10 for v in rows[-1][1:10])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["model"] == "micron45" and summary["n_states"] == 45
    assert summary["t_final_s"] == 43200.0
    assert set(summary["terminal_rms_si"]) == {s.name for s in MICRON45_STATES}
    assert summary["checks"]["psd"] is True
    assert "terminal" in res.output and "dr_E" in res.output


def si_columns(path):
    """A result CSV's numbers in SI, each column converted by the unit its header names."""
    from micron_cov.units import display_factor

    header = Path(path).read_text().splitlines()[0].split(",")
    factors = [display_factor(h.split(" [")[1].rstrip("]")) for h in header]
    return np.loadtxt(path, delimiter=",", skiprows=1) * np.array(factors)


def test_lab_run_matches_the_reference_file(tmp_path):
    """Golden output: the laboratory run against tests/data/lab_anaheim_rms.csv (every 30 min)."""
    out = tmp_path / "lab"
    assert run(["propagate", LAB, "-o", out, "-q"]).exit_code == 0
    got = si_columns(out / "rms.csv")[::30]
    ref = si_columns(DATA / "lab_anaheim_rms.csv")  # written with dv_D in kts, dr_D in nm
    assert got.shape == ref.shape
    scale = np.max(np.abs(ref), axis=0)
    scale[scale == 0] = 1.0
    assert np.max(np.abs(got - ref) / scale) < 1e-9


def test_only_runs_a_single_source(tmp_path):
    out = tmp_path / "one"
    assert run(["propagate", LAB, "-o", out, "--only", "mesg1.bias_drift.x", "-q"]).exit_code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["only"] == ["mesg1.bias_drift.x"]
    assert summary["terminal_rms_si"]["dr_E"] > 0 and summary["terminal_rms_si"]["acc_bias_N"] == 0


def test_reruns_are_byte_identical(tmp_path):
    for name in ("a", "b"):
        assert run(["propagate", LAB, "-o", tmp_path / name, "-q"]).exit_code == 0
    assert (tmp_path / "a" / "rms.csv").read_bytes() == (tmp_path / "b" / "rms.csv").read_bytes()


LAB_TEXT = LAB.read_text()


def replaced(old, new):
    assert old in LAB_TEXT, old
    return LAB_TEXT.replace(old, new, 1)


BAD_INPUTS = {
    "invalid YAML": ("name: [unclosed\n", "line"),
    "unknown key": (replaced("site:", "stie:"), "did you mean 'site'"),
    "misspelt nested key": (replaced("latitude:", "lattitude:"), "site.lattitude"),
    "missing unit": (replaced('bias: "50 ft"', "bias: 50"), "errors.altimeter.bias"),
    "wrong unit": (replaced('duration: "12 hr"', 'duration: "12 ft"'), "time.duration"),
    "misspelt unit": (replaced('bias: "50 ug"', 'bias: "50 ugg"'), "errors.accelerometer.bias"),
    "negative sigma": (replaced('bias: "50 ft"', 'bias: "-50 ft"'), "errors.altimeter.bias"),
    "not a rotation": (replaced("[0, -0.707, 0.707]", "[0, -0.707, 0.3]"), "attitude.C_ML"),
    "zero RSA": (replaced("gamma2: [1, 0, 0]", "gamma2: [0, 0, 0]"), "rsa.gamma2"),
    "non-positive step": (replaced('step: "60 s"', 'step: "0 s"'), "time.step"),
    "event outside the run": (
        LAB_TEXT + 'events:\n  - at: "13 hr"\n    attitude:\n'
        '      euler: {roll: "0 deg", pitch: "0 deg", heading: "90 deg"}\n',
        "events[0].at",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_is_one_line_exit_2_and_writes_nothing(case, tmp_path):
    text, fragment = BAD_INPUTS[case]
    scenario = tmp_path / "scenarios" / "bad.yaml"
    scenario.parent.mkdir()
    scenario.write_text(text)
    (tmp_path / "models").symlink_to(ROOT / "models")
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["propagate", str(scenario), "-o", str(out)])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("micron-cov: error:"), res.output
    assert fragment in lines[0]
    assert "Traceback" not in res.output
    assert not out.exists()
    assert list(tmp_path.glob(".out.tmp-*")) == []


def test_missing_file(tmp_path):
    res = CliRunner().invoke(main, ["propagate", str(tmp_path / "nope.yaml"), "-o", str(tmp_path / "out")])
    assert res.exit_code == 2
    assert "nope.yaml" in res.output and not (tmp_path / "out").exists()


def test_unknown_only_source_suggests(tmp_path):
    res = CliRunner().invoke(main, ["propagate", str(LAB), "-o", str(tmp_path / "o"), "--only", "mesg1.bias_drfit"])
    assert res.exit_code == 2 and "did you mean 'mesg1.bias_drift'" in res.output
    assert not (tmp_path / "o").exists()


def test_console_script_help_and_states():
    exe = Path(sys.executable).parent / "micron-cov"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-c", "from micron_cov.cli import main; main()"]
    for args in (["--help"], ["propagate", "--help"], ["states", "--help"]):
        out = subprocess.run(cmd + args, capture_output=True, text=True, check=True).stdout
        assert "Usage:" in out
    table = subprocess.run(cmd + ["states"], capture_output=True, text=True, check=True).stdout
    assert "45 states" in table and "dCNE_g1E_g2N" in table


@pytest.mark.slow
def test_a_rerun_removes_its_own_stale_files_and_keeps_others(tmp_path):
    out = tmp_path / "lab"
    assert run(["propagate", LAB, "-o", out, "--plot", "--format", "csv,npz", "--snapshots", "6h", "-q"]).exit_code == 0
    assert (out / "rms.png").exists() and (out / "covariance.npz").exists()
    (out / "my_notes.txt").write_text("kept")
    assert run(["propagate", LAB, "-o", out, "-q"]).exit_code == 0
    assert sorted(p.name for p in out.iterdir()) == [".micron-cov.json", "my_notes.txt", "rms.csv", "summary.json"]


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["propagate"], "Missing argument 'FILE'"),
        (["propagate", str(LAB), "--model", "exakt"], "'exakt' is not one of"),
        (["propagate", str(LAB), "--bogus"], "No such option '--bogus'"),
        (["nosuch"], "No such command 'nosuch'"),
    ],
)
def test_command_line_mistakes_are_one_line_exit_2(args, fragment, tmp_path):
    res = CliRunner().invoke(
        main, args + ["-o", str(tmp_path / "o")] if args[0] == "propagate" and len(args) > 1 else args
    )
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("micron-cov: error:") and fragment in lines[0], res.output
    assert "micron-cov" in lines[0].split("(see")[1] and "--help" in lines[0]
    assert not (tmp_path / "o").exists()


def test_the_psd_line_says_round_off_instead_of_printing_its_digits():
    """Round-off figures (whose digits the BLAS kernel picks) are named as such; real ones printed."""
    from micron_cov.cli.common import psd_text

    line = psd_text({"min_scaled_eigenvalue": -1.6e-15, "symmetry_error": 3.3e-16})
    assert line == "  P symmetric PSD: min scaled eigenvalue and asymmetry at round-off (|x| < 1e-12)"
    line = psd_text({"min_scaled_eigenvalue": 1.01e-05, "symmetry_error": 2.2e-16})
    assert line == "  P symmetric PSD: min scaled eigenvalue 1.01e-05, asymmetry at round-off (|x| < 1e-12)"
    assert (
        psd_text({"min_scaled_eigenvalue": -2e-9, "symmetry_error": 0.0}, asymmetry=False)
        == "  P symmetric PSD: min scaled eigenvalue -2.00e-09"
    )
