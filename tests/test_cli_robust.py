"""The command line on hard inputs: hostile files, bad options, failed runs, interrupts, formats.

Every failure must be one line on stderr naming the key or option, exit code
2 (130 for Ctrl-C), and leave no file behind; every success must write
results that agree with the covariance they came from.
"""

from __future__ import annotations

import copy
import json
import math
import os
import signal
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from micron_cov.cli import main
from micron_cov.cli.check import euler_angles
from micron_cov.frames import euler_to_dcm
from micron_cov.scenario.yaml_safe import MAX_BYTES, MAX_PARSED_NODES
from micron_cov.units import ARCSEC, NM

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def lab_document():
    return yaml.safe_load(LAB.read_text())


def write_doc(path, document):
    """A scenario file beside ``path`` whose instrument path still resolves."""
    document = copy.deepcopy(document)
    if "instruments" in document:
        document["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def short_lab(tmp_path, **time_keys):
    doc = lab_document()
    doc["time"] = time_keys or {"duration": "2 hr", "step": "60 s"}
    return write_doc(tmp_path / "short.yaml", doc)


def assert_refused(result, tmp_path, *fragments):
    """Exit 2, one line on stderr with every fragment, nothing written into tmp_path/out."""
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("micron-cov: error: "), result.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    assert "Traceback" not in result.output
    assert not (tmp_path / "out").exists()
    assert not list(tmp_path.glob(".out.tmp-*"))


# --- check ------------------------------------------------------------------------------------
def test_check_reads_the_lab_scenario_back(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run("check", ROOT / "scenarios" / "lab_anaheim_heading_change.yaml")
    assert result.exit_code == 0, result.output
    out = result.stdout
    for fragment in [
        "model      micron45, 45 states",
        "latitude 33.835000 deg",
        "3-2-1 roll -135 deg, pitch 35.2644 deg, heading 0 deg",
        "gamma1 = [0, 0, -1] (L), gamma2 = [1, 0, 0] (L), angle 90 deg",
        "0 to 12 hr, step 1 min (720 steps), output every 1 min (721 rows)",
        "tau 100 s, zeta 0.7",
        "35 non-zero",
        "mesg1.bias_drift.x             0.01 deg/hr",  # from the instrument file
        "initial.psi.D                  180 arcsec",  # "3 arcmin" read back in arcsec
        "random_drift.N                 0.002 deg/hr, correlation time 1 hr",
        "accelerometer.random.z         10 ug, correlation time 10 min",
        "mass_unbalance.coefficient     0.1 deg/hr/g (deterministic P_g)",
        "[0] at 4 hr",
        "heading 90 deg",
        "note: attitude.C_ML orthonormalised",
        "valid",
    ]:
        assert fragment in out, fragment
    assert list(tmp_path.iterdir()) == []  # check writes nothing


def test_check_euler_angles_invert_the_scenario_convention():
    rng = np.random.default_rng(7)
    for roll, pitch, heading in rng.uniform([-math.pi, -1.5, -math.pi], [math.pi, 1.5, math.pi], (50, 3)):
        got = euler_angles(euler_to_dcm(roll, pitch, heading))
        np.testing.assert_allclose(got, (roll, pitch, heading), rtol=0, atol=1e-3 * ARCSEC)


def test_check_refuses_a_bad_file_with_the_key(tmp_path):
    doc = lab_document()
    doc["time"]["stpe"] = doc["time"].pop("step")
    result = run("check", write_doc(tmp_path / "bad.yaml", doc))
    assert_refused(result, tmp_path, "time.stpe: unknown key (did you mean 'step'?)")


# --- hostile files: refused fast, by key where there is one -------------------------------------
HOSTILE = {
    "ten_million_lines": (lambda: "\n" * 10_000_000, "larger than 1 MB"),
    "many_short_lines": (lambda: "#\n" * 400_000, "more than 50000"),
    "dense_megabyte": (lambda: "".join(f"k{i}: [1, 2, 3]\n" for i in range(40_000)), "more than 20000 YAML values"),
    "deep_nesting": (lambda: "a: " + "[" * 10_000 + "]" * 10_000 + "\n", "nested deeper than 20"),
    "billion_laughs": (
        lambda: (
            "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
            + "".join(f"{c}: &{c} [{', '.join(['*' + p] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
        ),
        "aliases expanded",
    ),
    "python_object": (
        lambda: "name: !!python/object/apply:os.system ['echo owned']\n",
        "could not determine a constructor",
    ),
    "binary_junk": (lambda: "\x00\x01\x02\xff", "invalid YAML"),
    "top_level_list": (lambda: "- 1\n- 2\n", "expected a mapping at the top level"),
    "empty": (lambda: "", "expected a mapping at the top level"),
}


def assert_little_work(work, what):
    """Refused before any propagation, having read at most one file's limit and parsed at most the
    loader's node limit (a YAML value is at most two parser events: start and end)."""
    assert work.propagations == 0, what
    assert work.bytes_read <= 2 * (MAX_BYTES + 1), f"{what}: read {work.bytes_read} bytes"
    assert work.yaml_chars <= MAX_BYTES, f"{what}: scanned {work.yaml_chars} characters"
    assert work.yaml_events <= 2 * MAX_PARSED_NODES + 10, f"{what}: parsed {work.yaml_events} YAML events"


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_file_refused_after_bounded_work(tmp_path, case, work):
    make, fragment = HOSTILE[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(make(), encoding="utf-8", errors="surrogateescape")
    result = run("propagate", path, "-o", tmp_path / "out")
    assert_refused(result, tmp_path, fragment)
    assert_little_work(work, case)


def _with(path_keys, value):
    doc = lab_document()
    node = doc
    for key in path_keys[:-1]:
        node = node[key]
    node[path_keys[-1]] = value
    return doc


NUMERIC = {
    "giant_float_quantity": (("time", "duration"), "1e999 hr", "time.duration", "not finite"),
    "giant_float_number": (("rsa", "gamma1"), [1e999, 0, 0], "rsa.gamma1[0]", "finite number"),
    "five_thousand_digits": (("rsa", "gamma1"), "BIG", "rsa.gamma1[0]", "5000 digits"),
    "nan_number": (("vertical_channel", "zeta"), float("nan"), "vertical_channel.zeta", "finite number"),
    "inf_number": (
        ("attitude", "C_ML"),
        [[float("inf"), 0, 0], [0, 1, 0], [0, 0, 1]],
        "attitude.C_ML[0][0]",
        "finite number",
    ),
    "nan_deg_string": (("site", "latitude"), "nan deg", "site.latitude", "expected an angle"),
    "inf_string": (("time", "step"), "inf s", "time.step", "expected a time"),
    "huge_rsa": (("rsa", "gamma1"), [0, 0, -1e300], None, None),  # valid: normalised without overflow
    "negative_sigma": (("errors", "altimeter", "bias"), "-50 ft", "errors.altimeter.bias", ">= 0"),
    "misspelt_unit": (("errors", "accelerometer", "bias"), "50 ugg", "errors.accelerometer.bias", "did you mean"),
}


@pytest.mark.parametrize("case", sorted(NUMERIC))
def test_bad_numbers_name_their_key(tmp_path, case, work):
    keys, value, where, fragment = NUMERIC[case]
    doc = _with(keys, 0 if value == "BIG" else value)
    path = write_doc(tmp_path / "s.yaml", doc)
    if value == "BIG":  # a literal no float or default-limited int can hold
        text = path.read_text().replace("gamma1:\n  - 0\n", "gamma1:\n  - " + "9" * 5000 + "\n", 1)
        path.write_text(text.replace("gamma1: 0", "gamma1: [" + "9" * 5000 + ", 0, 0]"))
    result = run("propagate", path, "-o", tmp_path / "out", "-q")
    if where is None:
        assert result.exit_code == 0, result.output
        assert json.loads((tmp_path / "out" / "summary.json").read_text())["checks"]["psd"]
        assert work.propagations == 1
        return
    assert_refused(result, tmp_path, f"error: {where}: ", fragment)
    assert_little_work(work, case)
    assert work.yaml_events < 1000  # one pass over a scenario of a few hundred values


def test_yaml_special_floats_refused_by_key(tmp_path):
    text = (
        LAB.read_text()
        .replace("zeta: 0.7", "zeta: .nan")
        .replace("../models/mesg_nominal.yaml", str(ROOT / "models" / "mesg_nominal.yaml"))
    )
    path = tmp_path / "s.yaml"
    path.write_text(text)
    assert_refused(run("propagate", path, "-o", tmp_path / "out"), tmp_path, "vertical_channel.zeta", "finite")
    path.write_text(text.replace("zeta: .nan", "zeta: -.inf"))
    assert_refused(run("propagate", path, "-o", tmp_path / "out"), tmp_path, "vertical_channel.zeta", "finite")


# --- options ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "args, fragment",
    [
        (("--snapshots", "13 hr"), "--snapshots[0]: expected a time inside the run"),
        (("--snapshots", "1 hr,2 parsec"), "--snapshots[1]"),
        (("--snapshots", "3600"), "--snapshots[0]: missing unit"),
        (("--format", "npy"), "--format: expected csv, json or npz, got 'npy' (did you mean 'npz'?)"),
        (("--only", "mesg3"), "--only"),
    ],
)
def test_bad_options_refused(tmp_path, args, fragment):
    path = short_lab(tmp_path, duration="12 hr", step="10 min")
    assert_refused(run("propagate", path, "-o", tmp_path / "out", *args), tmp_path, fragment)


def test_covariance_failure_exits_2_and_writes_nothing(tmp_path, monkeypatch):
    from micron_cov.engine import transitions

    real = transitions.discrete_noise

    def broken(f, qc, dt):  # a discretisation that injects negative variance
        phi, qk = real(f, qc, dt)
        return phi, qk - 1e3 * np.abs(qk).max() * np.eye(len(qk))

    monkeypatch.setattr(transitions, "discrete_noise", broken)
    result = run("propagate", short_lab(tmp_path), "-o", tmp_path / "out")
    assert_refused(result, tmp_path, "covariance invalid at t = ")


# --- formats ------------------------------------------------------------------------------------
def test_npz_snapshots_agree_with_the_rms_history(tmp_path):
    path = short_lab(tmp_path, duration="12 hr", step="60 s", output_step="10 min")
    out = tmp_path / "res"
    result = run("propagate", path, "-o", out, "--format", "csv,json", "--snapshots", "1h, 6 hr,21600 s,43200 s", "-q")
    assert result.exit_code == 0, result.output
    assert result.stdout == ""
    with np.load(out / "covariance.npz") as z:
        np.testing.assert_array_equal(z["times"], [3600.0, 21600.0, 43200.0])
        cov, names, units = z["covariance"], list(z["states"]), list(z["units"])
    assert cov.shape == (3, 45, 45) and names[6] == "dr_N" and units[:9] == ["rad"] * 3 + ["m/s"] * 3 + ["m"] * 3
    np.testing.assert_array_equal(cov, np.swapaxes(cov, 1, 2))
    table = np.loadtxt(out / "rms.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[:, 0], np.arange(73) * 600.0)
    for k, t in enumerate([3600.0, 21600.0, 43200.0]):
        row = table[np.flatnonzero(table[:, 0] == t)[0]]
        np.testing.assert_allclose(np.sqrt(cov[k, 0, 0]), row[1] * ARCSEC, rtol=1e-11)  # psi_N [arcsec]
        np.testing.assert_allclose(np.sqrt(cov[k, 6, 6]), row[7] * NM, rtol=1e-11)  # dr_N [nm]
        assert np.linalg.eigvalsh(cov[k] / np.sqrt(np.outer(np.diag(cov[k]), np.diag(cov[k])) + 1e-300)).min() > -1e-9
    doc = json.loads((out / "rms.json").read_text())
    np.testing.assert_allclose(doc["states"]["dr_N"]["rms"], table[:, 7], rtol=1e-11)
    assert doc["states"]["dr_N"]["unit"] == "nm"


def test_summary_run_log(tmp_path):
    result = run("propagate", short_lab(tmp_path), "-o", tmp_path / "res", "-q")
    assert result.exit_code == 0
    summary = json.loads((tmp_path / "res" / "summary.json").read_text())
    log = summary["run"]
    assert set(log) >= {
        "version",
        "model",
        "scenario",
        "inputs_sha256",
        "wall_time_s",
        "command",
        "started_utc",
        "python",
        "numpy",
    }
    assert log["command"].startswith("micron-cov ") and log["started_utc"].endswith("+00:00")
    assert summary["checks"]["psd"] and abs(summary["checks"]["min_scaled_eigenvalue"]) < 1e-12
    assert 0 <= summary["checks"]["symmetry_error"] < 1e-12


def test_two_runs_give_byte_identical_results(tmp_path):
    path = short_lab(tmp_path)
    for name in ("a", "b"):
        assert run("propagate", path, "-o", tmp_path / name, "--format", "csv,json", "-q").exit_code == 0
    for file in ("rms.csv", "rms.json"):
        assert (tmp_path / "a" / file).read_bytes() == (tmp_path / "b" / file).read_bytes()


def test_output_step_records_fewer_rows_of_the_same_run(tmp_path):
    fine, coarse = tmp_path / "fine", tmp_path / "coarse"
    assert run("propagate", short_lab(tmp_path, duration="2 hr", step="60 s"), "-o", fine, "-q").exit_code == 0
    assert (
        run(
            "propagate", short_lab(tmp_path, duration="2 hr", step="60 s", output_step="15 min"), "-o", coarse, "-q"
        ).exit_code
        == 0
    )
    a = np.loadtxt(fine / "rms.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(coarse / "rms.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(b[:, 0], np.arange(9) * 900.0)
    np.testing.assert_array_equal(b, a[::15])
    assert json.loads((coarse / "summary.json").read_text())["checks"]["n_steps"] == 120  # still 60 s steps


def test_output_step_must_be_a_multiple_of_step(tmp_path):
    path = short_lab(tmp_path, duration="2 hr", step="60 s", output_step="90 s")
    assert_refused(
        run("propagate", path, "-o", tmp_path / "out"),
        tmp_path,
        "time.output_step: expected a whole multiple of time.step (60 s)",
    )


# --- interrupts inside the process ---------------------------------------------------------------
def test_interrupt_while_writing_leaves_nothing(tmp_path, monkeypatch):
    from micron_cov.output import results as output

    def half_written(path, result, extra=None, run=None):
        Path(path).write_text('{"model": "micr')
        raise KeyboardInterrupt

    monkeypatch.setattr(output, "write_summary", half_written)
    target = tmp_path / "new" / "deeper" / "out"
    result = run("propagate", short_lab(tmp_path), "-o", target)
    assert result.exit_code == 130
    assert result.stderr.strip() == "micron-cov: interrupted; no results written"
    assert not (tmp_path / "new").exists()  # not even the parents it created


def test_interrupt_while_writing_keeps_old_results(tmp_path, monkeypatch):
    from micron_cov.output import results as output

    path = short_lab(tmp_path)
    assert run("propagate", path, "-o", tmp_path / "res", "-q").exit_code == 0
    before = {p.name: p.read_bytes() for p in (tmp_path / "res").iterdir()}

    def interrupted(path, result, extra=None, run=None):
        raise KeyboardInterrupt

    monkeypatch.setattr(output, "write_summary", interrupted)
    assert run("propagate", path, "-o", tmp_path / "res", "--format", "csv,json").exit_code == 130
    assert {p.name: p.read_bytes() for p in (tmp_path / "res").iterdir()} == before
    assert not list(tmp_path.glob(".res.tmp-*"))


def test_sigint_during_the_final_move_is_held_until_the_files_are_complete(tmp_path, monkeypatch):
    from micron_cov.output import outdir as output

    real_replace = os.replace

    def replace_after_ctrl_c(src, dst):
        os.kill(os.getpid(), signal.SIGINT)  # arrives in the middle of the commit
        real_replace(src, dst)

    monkeypatch.setattr(output.os, "replace", replace_after_ctrl_c)
    result = run("propagate", short_lab(tmp_path), "-o", tmp_path / "res")
    assert result.exit_code == 130
    assert result.stderr.strip() == f"micron-cov: interrupted after the results were written to {tmp_path / 'res'}"
    assert sorted(p.name for p in (tmp_path / "res").iterdir()) == [".micron-cov.json", "rms.csv", "summary.json"]
    json.loads((tmp_path / "res" / "summary.json").read_text())
    assert not list(tmp_path.glob(".res.tmp-*"))
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


# --- progress -----------------------------------------------------------------------------------
def test_progress_bar_only_on_a_terminal_and_only_after_a_second(monkeypatch):
    import io
    import sys

    from micron_cov.cli import progress as progress_module

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    clock = [0.0]
    monkeypatch.setattr(progress_module.time, "perf_counter", lambda: clock[0])
    for stream, quiet, expect_bar in [
        (Terminal(), False, True),
        (io.StringIO(), False, False),
        (Terminal(), True, False),
    ]:
        monkeypatch.setattr(sys, "stdout", stream)
        clock[0] = 0.0
        with progress_module.RunProgress(3600.0, None, quiet) as progress:
            progress(360.0)
            assert stream.getvalue() == ""  # a short run never shows a bar
            clock[0] = 1.5
            progress(1800.0)
            progress(3600.0)
        assert ("propagating" in stream.getvalue() and "100%" in stream.getvalue()) == expect_bar, stream.getvalue()
        if not expect_bar:
            assert stream.getvalue() == ""


def test_forced_progress_off_a_terminal_prints_lines_on_stderr(tmp_path):
    result = run("propagate", short_lab(tmp_path), "-o", tmp_path / "out", "--progress", "-q")
    assert result.exit_code == 0 and result.stdout == ""
    assert result.stderr.startswith("progress: ") and "of 2 hr" in result.stderr
