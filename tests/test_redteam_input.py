"""Red team: hostile inputs, each refused with the library's own error, before any work starts.

Every case here was once accepted silently, answered wrongly, blocked, ran for
minutes, or ended in a traceback. To add one, append a row to the table it
belongs to:

* :data:`CLI_CASES` -- a command line (built from a temporary directory) that
  must be refused: exit code 2, one line ``micron-cov: error: …`` holding every
  fragment (the key or option it names), no traceback, no output directory.
  In-process cases run with guards: no propagation, budget or Monte Carlo run
  may start, no array of more than :data:`BIG` elements may be allocated,
  YAML may only be read by the hardened reader, and the memory cap is
  :data:`MEMORY_CAP`.
* :data:`SUBPROCESS_CASES` -- the same, run by the installed ``micron-cov``
  (for inputs that would block or crash the interpreter: FIFOs, deep nesting).
* :data:`API_CASES` -- a Python call that must raise a given MicronCovError subclass.
* :data:`TOO_LARGE_API_CASES` -- a Python call of a run that cannot fit: ResourceError, raised
  before any array of more than :data:`BIG` elements is allocated.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tracemalloc
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

import micron_cov
from micron_cov.cli import main
from micron_cov.errors import MicronCovError, nearest_name

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"
NOMINAL = ROOT / "models" / "mesg_nominal.yaml"
CLI = Path(sys.executable).with_name("micron-cov")
BIG = 10_000_000  # elements: no refused run may allocate an array this large
MEMORY_CAP = "8GB"  # what the in-process cases may plan to use, whatever the machine has
LONGEST_LINE = 400  # characters: no message echoes a huge input whole
READ_LAB = yaml.safe_load  # the guard below forbids yaml.safe_load to the tool, not to the tests


# --- inputs ----------------------------------------------------------------------------
def lab_doc(**changes):
    doc = READ_LAB(LAB.read_text())
    doc["instruments"] = str(NOMINAL)
    doc["time"] = {"duration": "2 hr", "step": "60 s"}
    doc.update(changes)
    return doc


def scenario_file(tmp, name="hostile.yaml", **changes):
    path = tmp / name
    path.write_text(yaml.safe_dump(lab_doc(**changes), sort_keys=False, allow_unicode=True))
    return path


def short_lab(tmp):
    return scenario_file(tmp, "short.yaml")


def fifo(tmp, name="pipe.yaml"):
    path = tmp / name
    os.mkfifo(path)
    return path


def alias_bomb(tmp):
    path = tmp / "bomb.yaml"
    path.write_text(
        "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
        + "".join(f"{c}: &{c} [{', '.join(['*' + p] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
    )
    return path


def deep_list(tmp, depth=5000):
    path = tmp / "deep.yaml"
    path.write_text("errors: " + "[" * depth + "]" * depth + "\n")
    return path


def large_file(tmp, megabytes=2):
    path = tmp / "large.yaml"
    path.write_text("errors:\n" + "# padding\n" * (megabytes * 2**20 // 10))
    return path


def nul_name(tmp):
    path = tmp / "nul_name.yaml"
    path.write_text(
        LAB.read_text().replace("name: lab_anaheim", 'name: "lab\\0anaheim"').replace("../models/", f"{ROOT}/models/")
    )
    return path


def nul_instruments(tmp):
    path = tmp / "nul_instruments.yaml"
    path.write_text(
        LAB.read_text().replace(
            "instruments: ../models/mesg_nominal.yaml", 'instruments: "../models/mesg\\0nominal.yaml"'
        )
    )
    return path


def fifo_instruments(tmp):
    return scenario_file(tmp, instruments=str(fifo(tmp, "instrument_pipe.yaml")))


def long_run(tmp):
    return scenario_file(tmp, "long.yaml", time={"duration": "578 day", "step": "1 s"})


def moving_file(tmp, name="moving.yaml", **trajectory):
    """The laboratory's errors on a moving vehicle (model exact): ``trajectory`` is the block."""
    doc = lab_doc(model="exact", trajectory=trajectory)
    for key in ("site", "attitude", "events"):
        doc.pop(key, None)
    path = tmp / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False, allow_unicode=True))
    return path


START = {"latitude": "33.9 deg", "speed": "0 m/s", "heading": "0 deg", "pitch": "0 deg", "roll": "0 deg"}


def trajectory_file(tmp, altitude_of_row_3="38"):
    """A vehicle standing still for 2 hr at 1 s, one row's altitude replaced."""
    rows = [f"{t},33.9,-118.0,{altitude_of_row_3 if t == 2 else '38'},0,0,0,0,0,0" for t in range(7201)]
    path = tmp / "trajectory.csv"
    path.write_text(
        "t [s],latitude [deg],longitude [deg],altitude [m],v_N [m/s],v_E [m/s],v_D [m/s],"
        "roll [deg],pitch [deg],heading [deg]\n" + "\n".join(rows) + "\n"
    )
    return path


def run_file(tmp, name="run.csv", meta=(), after_header=(), last_time=3600, value_of_row_2="0.001"):
    """A run file of 4 rows on the laboratory's 60-s grid (dr_N, dr_E in nm)."""
    times = [0, 60, 120, last_time]
    rows = [f"{t},{value_of_row_2 if i == 1 else 0.001 * i},{-0.001 * i}" for i, t in enumerate(times)]
    path = tmp / name
    path.write_text("\n".join([*(f"# {m}" for m in meta), "t [s],dr_N [nm],dr_E [nm]", *after_header, *rows]) + "\n")
    return path


def identify_args(t, *options, run=None):
    return ["identify", short_lab(t), run or run_file(t), *options, "-o", t / "out"]


# --- command-line cases ----------------------------------------------------------------
@dataclass(frozen=True)
class CliCase:
    """A command line that must be refused: ``args(tmp)`` → arguments after ``micron-cov``."""

    args: Callable
    fragments: tuple
    env: dict = field(default_factory=dict)


CLI_CASES = {
    "only_empty": CliCase(lambda t: ["propagate", short_lab(t), "--only", ""], ("--only", "at least one")),
    "only_commas": CliCase(lambda t: ["propagate", short_lab(t), "--only", ",,"], ("--only", "at least one")),
    "only_huge": CliCase(lambda t: ["propagate", short_lab(t), "--only", "x" * 5000], ("--only", "unknown")),
    "format_huge": CliCase(lambda t: ["propagate", short_lab(t), "--format", "y" * 100_000], ("--format",)),
    "samples_huge": CliCase(lambda t: ["montecarlo", short_lab(t), "-n", "9" * 100_000], ("-n",)),
    "output_state_huge": CliCase(
        lambda t: ["sweep", short_lab(t), "--set", "site.latitude=0 deg,10 deg", "--output-state", "z" * 100_000],
        ("--output-state",),
    ),
    "huge_key": CliCase(lambda t: ["propagate", scenario_file(t, **{"k" * 20_000: 1})], ("unknown key",)),
    "nul_in_name": CliCase(lambda t: ["propagate", nul_name(t)], ("name", "NUL")),
    "nul_in_instruments": CliCase(lambda t: ["propagate", nul_instruments(t)], ("instruments", "NUL")),
    "sweep_instruments_alias_bomb": CliCase(
        lambda t: ["sweep", short_lab(t), "--set", f"instruments={alias_bomb(t)}"], ("instruments", "aliases")
    ),
    "sweep_instruments_large": CliCase(
        lambda t: ["sweep", short_lab(t), "--set", f"instruments={large_file(t)}"], ("instruments", "larger than 1 MB")
    ),
    "sweep_instruments_deep": CliCase(
        lambda t: ["sweep", short_lab(t), "--set", f"instruments={deep_list(t)}"], ("instruments", "nested deeper")
    ),
    "sweep_instruments_nul": CliCase(
        lambda t: ["sweep", short_lab(t), "--set", "instruments=mesg\0nominal.yaml"], ("instruments", "NUL")
    ),
    "sweep_range_1e20": CliCase(
        lambda t: ["sweep", short_lab(t), "--set", "site.latitude=0 deg:80 deg:100000000000000000000"],
        ("--set site.latitude", "at most 100000 points"),
    ),
    "sweep_two_million_points": CliCase(
        lambda t: [
            "sweep",
            short_lab(t),
            "--set",
            "site.latitude=0 deg:80 deg:2000",
            "--set",
            "vertical_channel.zeta=0.1:1:1000",
        ],
        ("sweep of 2000000 points", "--set"),
        env={"MICRON_COV_MEMORY": "2GB"},
    ),
    "sweep_long_without_yes": CliCase(
        lambda t: ["sweep", short_lab(t), "--set", "site.latitude=0 deg:80 deg:100000"], ("--yes",)
    ),
    "sweep_of_578_day_runs": CliCase(
        lambda t: ["sweep", short_lab(t), "--set", "time.duration=1 hr,578 day", "--set", "time.step=1 s"],
        ("time.output_step", "output rows fit"),
    ),
    "propagate_578_days": CliCase(lambda t: ["propagate", long_run(t)], ("time.output_step", "output rows fit")),
    "budget_578_days": CliCase(lambda t: ["budget", long_run(t)], ("time.output_step", "output rows fit")),
    "compare_578_days": CliCase(
        lambda t: ["compare", long_run(t)], ("comparison", "time.output_step", "output rows fit")
    ),
    "montecarlo_1e12_samples": CliCase(
        lambda t: ["montecarlo", short_lab(t), "-n", str(10**12)], ("-n", "samples fit")
    ),
    "montecarlo_1e9_samples_without_yes": CliCase(
        lambda t: ["montecarlo", short_lab(t), "-n", str(10**9)], ("--yes", "days")
    ),
    # positions toward the earth's centre, by key (once: "balancing failed" tracebacks, or silent runs)
    "start_altitude_minus_7000_km": CliCase(
        lambda t: [
            "propagate",
            moving_file(t, start=dict(START, altitude="-7000 km"), segments=[{"duration": "2 hr"}]),
        ],
        ("trajectory.start.altitude", "at least -100 km"),
    ),
    "segment_dives_below_100_km": CliCase(
        lambda t: [
            "propagate",
            moving_file(
                t,
                start=dict(START, speed="3000 m/s"),
                segments=[{"duration": "100 s", "pitch_rate": "-0.85 deg/s"}, {"duration": "7100 s"}],
            ),
        ],
        ("trajectory.segments[0]", "altitude falls below -100 km"),
    ),
    "table_altitude_minus_7000_km": CliCase(
        lambda t: [
            "propagate",
            moving_file(
                t, table={"latitude": "33.9 deg", "yaw_rate": "1 deg/s", "duration": "2 hr", "altitude": "-7000 km"}
            ),
        ],
        ("trajectory.table.altitude", "at least -100 km"),
    ),
    "trajectory_file_row_at_the_centre": CliCase(
        lambda t: ["propagate", moving_file(t, file=str(trajectory_file(t, "-6371000")))],
        ("trajectory.csv", "row 3", "altitude [m]", "at least -100 km"),
    ),
    # a 1σ whose square the covariance cannot hold, by key (once: overflow warnings, "covariance invalid")
    "measurement_sigma_1e300_m": CliCase(
        lambda t: [
            "propagate",
            scenario_file(t, measurements=[{"type": "position", "sigma": "1e300 m", "every": "10 min"}]),
        ],
        ("measurements[0].sigma", "at most 1e+50 m"),
    ),
    "initial_position_sigma_1e300_m": CliCase(
        lambda t: [
            "propagate",
            scenario_file(
                t,
                errors=dict(
                    lab_doc()["errors"],
                    initial={"psi": "20 arcsec", "velocity": "0.1 ft/s", "position": ["1e300 m", "100 ft", "50 ft"]},
                ),
            ),
        ],
        ("errors.initial.position[0]", "at most 1e+50 m"),
    ),
    # identify's options and runs (once: LinAlgError and OverflowError tracebacks, nan accepted)
    "identify_noise_1e-300": CliCase(
        lambda t: identify_args(t, "--noise", "dr=1e-300 ft", "--noise", "dv=1e-300 ft/s"),
        ("--noise dr", "between 1e-09 m and 1e+09 m", "1e-300 ft"),
    ),
    "identify_noise_1e160": CliCase(lambda t: identify_args(t, "--noise", "dv=1e160 ft/s"), ("--noise dv", "between")),
    "identify_threshold_nan": CliCase(lambda t: identify_args(t, "--threshold", "nan"), ("--threshold", "finite")),
    "identify_threshold_inf": CliCase(lambda t: identify_args(t, "--threshold", "inf"), ("--threshold",)),
    "identify_run_longer_than_the_scenario": CliCase(
        lambda t: identify_args(t, run=run_file(t, last_time=3 * 3600)),
        ("run: row 4", "10800 s", "time.duration (7200 s"),
    ),
    "identify_run_at_the_pole": CliCase(
        lambda t: identify_args(t, run=run_file(t, "pole.csv", meta=["latitude: 90 deg"])),
        ("pole: latitude", "strictly between -90 deg and 90 deg"),
    ),
    # run files (once: overflow warnings and a passing -inf; a misleading field count)
    "evaluate_value_overflowing_in_si": CliCase(
        lambda t: ["evaluate", run_file(t, value_of_row_2="1e308"), "-o", t / "out"],
        ("run.csv", "row 2", "dr_N [nm]", "too large"),
    ),
    "evaluate_metadata_after_the_header": CliCase(
        lambda t: ["evaluate", run_file(t, after_header=["# latitude: 30 deg"]), "-o", t / "out"],
        ("run.csv", "line 2", "metadata 'latitude' after the header"),
    ),
}


def _refuse_work(name):
    def refused(*args, **kwargs):
        raise AssertionError(f"{name} started on an input that must be refused before it")

    return refused


def _bounded(alloc):
    def guarded(shape, *args, **kwargs):
        if math.prod(np.atleast_1d(np.asarray(shape, dtype=object)).tolist()) > BIG:
            raise AssertionError(f"allocated an array of shape {shape} before refusing the run")
        return alloc(shape, *args, **kwargs)

    return guarded


@pytest.fixture
def guarded(monkeypatch):
    """No run starts, no large array is allocated, YAML goes through the hardened reader only."""
    import micron_cov.analysis.budget as budget
    import micron_cov.analysis.compare as compare
    import micron_cov.analysis.evaluation as evaluation
    import micron_cov.analysis.montecarlo as montecarlo
    import micron_cov.analysis.propagate as propagation
    import micron_cov.analysis.sweep as sweep

    monkeypatch.setenv("MICRON_COV_MEMORY", MEMORY_CAP)
    monkeypatch.setenv("MICRON_COV_KERNELS", "numpy")  # numba cannot compile against the wrapped allocators
    # where each is defined and wherever a module took it at its import (imported first, so that none
    # takes the refusing stand-in for good)
    for module in (propagation, budget, compare, evaluation, montecarlo, sweep):
        monkeypatch.setattr(module, "propagate", _refuse_work("a propagation"))
    monkeypatch.setattr(budget, "error_budget", _refuse_work("an error budget"))
    monkeypatch.setattr(montecarlo, "monte_carlo", _refuse_work("a Monte Carlo run"))
    monkeypatch.setattr(yaml, "safe_load", _refuse_work("yaml.safe_load (not the hardened reader)"))
    for name in ("empty", "zeros", "ones"):
        monkeypatch.setattr(np, name, _bounded(getattr(np, name)))
    original_arange = np.arange

    def arange(*args, **kwargs):
        if len(args) == 1 and isinstance(args[0], (int, float)) and args[0] > BIG:
            raise AssertionError(f"np.arange({args[0]}) before refusing the run")
        return original_arange(*args, **kwargs)

    monkeypatch.setattr(np, "arange", arange)


def assert_one_line_refusal(code, stderr, fragments, tmp):
    assert code == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr[:2000]
    line = lines[0]
    assert line.startswith("micron-cov: error: "), line
    assert "Traceback" not in stderr
    assert len(line) <= LONGEST_LINE, f"{len(line)} characters: {line[:200]}…"
    for fragment in fragments:
        assert fragment in line, line
    assert not (tmp / "out").exists()


@pytest.mark.parametrize("case", sorted(CLI_CASES))
def test_cli_refuses(tmp_path, guarded, monkeypatch, case):
    spec = CLI_CASES[case]
    for name, value in spec.env.items():
        monkeypatch.setenv(name, value)
    args = [str(a) for a in spec.args(tmp_path)]
    if args[0] in ("propagate", "budget", "compare", "montecarlo", "sweep"):
        args += ["-o", str(tmp_path / "out")]
    result = CliRunner().invoke(main, args, catch_exceptions=False)
    assert_one_line_refusal(result.exit_code, result.stderr, spec.fragments, tmp_path)


# --- cases run by the installed command (they would block or crash an interpreter) ---------
SUBPROCESS_CASES = {
    "fifo_scenario": CliCase(lambda t: ["propagate", fifo(t)], ("FIFO", "pipe.yaml")),
    "fifo_instruments": CliCase(lambda t: ["propagate", fifo_instruments(t)], ("instruments", "FIFO")),
    "fifo_sweep_instruments": CliCase(
        lambda t: ["sweep", short_lab(t), "--set", f"instruments={fifo(t)}"], ("instruments", "FIFO")
    ),
    "device_scenario": CliCase(lambda t: ["propagate", "/dev/zero"], ("character device", "/dev/zero")),
    "deep_sweep_instruments": CliCase(
        lambda t: ["sweep", short_lab(t), "--set", f"instruments={deep_list(t)}"], ("instruments", "nested deeper")
    ),
}


@pytest.mark.parametrize("case", sorted(SUBPROCESS_CASES))
def test_installed_cli_refuses(tmp_path, case):
    spec = SUBPROCESS_CASES[case]
    args = [str(a) for a in spec.args(tmp_path)] + ["-o", str(tmp_path / "out")]
    env = dict(os.environ, MICRON_COV_MEMORY=MEMORY_CAP, **spec.env)
    done = subprocess.run(
        [str(CLI), *args], capture_output=True, text=True, timeout=60, env=env, stdin=subprocess.DEVNULL
    )
    assert_one_line_refusal(done.returncode, done.stderr, spec.fragments, tmp_path)


# --- API cases ---------------------------------------------------------------------------
def _lab():
    return micron_cov.scenario_from_dict(lab_doc())


API_CASES = {
    "only_typo": (lambda: micron_cov.propagate(_lab(), only=["mesg9"]), ValueError, "did you mean 'mesg1'"),
    "only_empty_list": (lambda: micron_cov.propagate(_lab(), only=[]), ValueError, "at least one"),
    "only_not_text": (lambda: micron_cov.propagate(_lab(), only=[3]), TypeError, "only"),
    "p_raw_nan": (lambda: micron_cov.propagate(_lab(), p_raw=np.full((29, 29), np.nan)), ArithmeticError, "p_raw"),
    "propagate_text": (lambda: micron_cov.propagate("garbage"), TypeError, "expected a Scenario"),
    "load_none": (lambda: micron_cov.load_scenario(None), TypeError, "load_scenario"),
    "latitude_near_pole": (
        lambda: micron_cov.scenario_from_dict(lab_doc(site={"latitude": "-89.99999999999 deg"})),
        ValueError,
        "got -89.99999999999",
    ),
    "snapshots_text": (lambda: micron_cov.propagate(_lab(), snapshots=["1h"]), ValueError, "snapshots"),
    "snapshots_one_number": (lambda: micron_cov.propagate(_lab(), snapshots=3600), TypeError, "snapshots"),
    "align_text": (lambda: _align("x"), TypeError, "expected a Scenario"),
    "montecarlo_seed_negative": (lambda: _monte_carlo(_lab(), 10, seed=-1), ValueError, "seed"),
    "montecarlo_seed_text": (lambda: _monte_carlo(_lab(), 10, seed="abc"), ValueError, "seed"),
    "predict_seed_negative": (lambda: _predict(_lab(), 10, seed=-1), ValueError, "seed"),
    "start_below_the_centre": (lambda: _start(altitude=-7e6), ValueError, "start.altitude"),
    "draw_errors_seed_negative": (lambda: _draw(_lab(), -1), ValueError, "seed must be a non-negative integer"),
    "draw_errors_seed_text": (lambda: _draw(_lab(), "abc"), ValueError, "seed must be a non-negative integer"),
    "ensemble_seed_negative": (lambda: _ensemble(_lab(), -1), ValueError, "seed must be a non-negative integer"),
    "identify_threshold_nan": (lambda: _identify(math.nan), ValueError, "threshold must be a finite number"),
    "scheduler_host_too_long": (
        lambda: _scheduler("tcp://" + "a" * 100_000 + ":8786"),
        RuntimeError,
        "expected a host name of at most 253 characters",
    ),
}


def _draw(scenario, seed):
    from micron_cov.mcsp import draw_errors

    return draw_errors(scenario, seed)


def _ensemble(scenario, seed):
    from micron_cov.mcsp import simulate_ensemble

    return simulate_ensemble(scenario, seed, 2)


def _identify(threshold):
    from micron_cov.analysis.identify import identify

    return identify([], threshold=threshold)


def _scheduler(address):
    from micron_cov.mcsp.distributed import parse_scheduler_address

    return parse_scheduler_address(address)


def _align(scenario):
    from micron_cov.analysis.alignment import align

    return align(scenario)


def _predict(scenario, n_samples, seed):
    from micron_cov.analysis.evaluation import predict_metrics

    return predict_metrics(scenario, n_samples, seed)


def _start(**start):
    from micron_cov.trajectory import Segment, StartState, Trajectory

    return Trajectory(
        StartState(
            **dict(
                dict(latitude=0.6, longitude=0.0, altitude=0.0, speed=0.0, heading=0.0, pitch=0.0, roll=0.0), **start
            )
        ),
        [Segment(duration=10.0)],
    )


def test_a_figure_that_cannot_be_computed_never_passes():
    """A summary figure of ±inf or nan has no verdict (None), never a pass."""
    from micron_cov.analysis.evaluation import DEFAULT_TARGETS, check_targets

    figures = {
        "cep_rate": -math.inf,
        "cep_rate_origin": math.inf,
        "velocity_time_rms_68": math.nan,
        "vertical_velocity_time_rms_68": 0.0,
        "tilt_time_rms_68": -math.inf,
        "initial_azimuth_68": math.inf,
    }
    verdicts = {row["target"]: row["pass"] for row in check_targets(figures, DEFAULT_TARGETS)}
    assert verdicts == {
        "cep_rate": None,
        "velocity_time_rms": None,
        "vertical_velocity": True,
        "tilt_time_rms": None,
        "initial_azimuth": None,
    }


def test_a_comment_among_a_run_files_rows_is_skipped(tmp_path):
    """A `#` line after the header is a comment: the run reads as without it (rows counted without it)."""
    from micron_cov.scenario.run_file import read_run

    plain = read_run(run_file(tmp_path, "plain.csv"))
    commented = read_run(run_file(tmp_path, "commented.csv", after_header=["# recorder restarted", "#"]))
    np.testing.assert_array_equal(commented.times, plain.times)
    np.testing.assert_array_equal(commented.values, plain.values)


@pytest.mark.parametrize("case", sorted(API_CASES))
def test_api_refuses(case):
    call, kind, fragment = API_CASES[case]
    with pytest.raises(MicronCovError) as caught:
        call()
    assert isinstance(caught.value, kind), type(caught.value).__mro__
    assert fragment in str(caught.value), str(caught.value)


def test_only_group_in_the_api_is_the_cli_selection():
    scenario = _lab()
    by_list = micron_cov.propagate(scenario, only=["mesg1"])
    by_text = micron_cov.propagate(scenario, only="mesg1")
    assert by_list.only == by_text.only == {n for n in by_text.only if n.startswith("mesg1.")}
    assert len(by_list.only) == 6
    assert by_list.rms_of("dr_N")[-1] > 0
    np.testing.assert_array_equal(by_list.variance, by_text.variance)


def test_huge_correlation_time_runs_without_warnings():
    doc = lab_doc()
    doc["errors"]["random_drift"]["correlation_time"] = "1e300 s"
    scenario = micron_cov.scenario_from_dict(doc)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = micron_cov.propagate(scenario)
    assert np.all(np.isfinite(result.variance))


def test_nearest_name_of_a_huge_word_costs_little():
    tracemalloc.start()
    try:
        assert nearest_name("x" * 100_000, ["site", "time", "errors"]) is None
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000, f"{peak} bytes to compare one word"


def test_long_run_needs_yes_and_starts_with_it(tmp_path, monkeypatch):
    import micron_cov.resources as resources

    monkeypatch.setattr(resources, "CONFIRM_SECONDS", 0.0)  # every run counts as long
    path = short_lab(tmp_path)
    refused = CliRunner().invoke(main, ["propagate", str(path), "-o", str(tmp_path / "out"), "-q"])
    assert_one_line_refusal(refused.exit_code, refused.stderr, ("--yes",), tmp_path)
    started = CliRunner().invoke(main, ["propagate", str(path), "-o", str(tmp_path / "out"), "-q", "--yes"])
    assert started.exit_code == 0, started.stderr
    assert (tmp_path / "out" / "summary.json").exists()


def test_long_compare_needs_yes_and_starts_with_it(tmp_path, monkeypatch):
    import micron_cov.resources as resources

    monkeypatch.setattr(resources, "CONFIRM_SECONDS", 0.0)
    path = short_lab(tmp_path)
    refused = CliRunner().invoke(main, ["compare", str(path), "-o", str(tmp_path / "out"), "-q"])
    assert_one_line_refusal(
        refused.exit_code, refused.stderr, ("a comparison of micron45 and exact", "--yes"), tmp_path
    )
    started = CliRunner().invoke(main, ["compare", str(path), "-o", str(tmp_path / "out"), "-q", "--yes"])
    assert started.exit_code == 0, started.stderr
    assert (tmp_path / "out" / "compare.csv").exists()


# --- runs that cannot fit, refused by the API as by the command line ------------------------------
def _long_lab():
    return micron_cov.scenario_from_dict(lab_doc(time={"duration": "578 day", "step": "1 s"}))


def _budget(scenario):
    from micron_cov.analysis.budget import error_budget

    return error_budget(scenario)


def _monte_carlo(scenario, n_samples, seed=0):
    from micron_cov.analysis.montecarlo import monte_carlo

    return monte_carlo(scenario, n_samples, seed)


def _compare(scenario):
    from micron_cov.analysis.compare import compare_models

    return compare_models(scenario)


TOO_LARGE_API_CASES = {
    "propagate_578_days": (lambda: micron_cov.propagate(_long_lab()), "output rows fit"),
    "budget_578_days": (lambda: _budget(_long_lab()), "output rows fit"),
    "compare_578_days": (lambda: _compare(_long_lab()), "output rows fit"),
    "montecarlo_578_days": (lambda: _monte_carlo(_long_lab(), 100), "output rows fit"),
    "montecarlo_1e12_samples": (lambda: _monte_carlo(_lab(), 10**12), "samples fit"),
}


@pytest.mark.parametrize("case", sorted(TOO_LARGE_API_CASES))
def test_api_refuses_what_cannot_fit(case, monkeypatch):
    """A run too large for memory raises ResourceError from the API too, before any large array exists."""
    from micron_cov.errors import ResourceError

    call, fragment = TOO_LARGE_API_CASES[case]
    monkeypatch.setenv("MICRON_COV_MEMORY", MEMORY_CAP)
    monkeypatch.setenv("MICRON_COV_KERNELS", "numpy")  # numba cannot compile against the wrapped allocators
    for name in ("empty", "zeros", "ones", "arange"):
        monkeypatch.setattr(np, name, _bounded_any(getattr(np, name)))
    with pytest.raises(ResourceError) as caught:
        call()
    assert fragment in str(caught.value), str(caught.value)
    assert "needs about" in str(caught.value) and "available" in str(caught.value)


def _bounded_any(alloc):
    """``alloc`` refusing any array of more than :data:`BIG` elements (shape or arange length)."""

    def guarded(*args, **kwargs):
        if alloc is np.arange:
            size = len(range(*(int(a) for a in args))) if args and all(isinstance(a, int) for a in args) else 0
        else:
            size = math.prod(np.atleast_1d(np.asarray(args[0] if args else kwargs["shape"], dtype=object)).tolist())
        if size > BIG:
            raise AssertionError(f"allocated an array of {size} elements before refusing the run")
        return alloc(*args, **kwargs)

    return guarded


def test_api_runs_what_fits_under_the_same_cap(monkeypatch):
    """The check is no blanket refusal: the 2-h laboratory run fits under the cap and runs."""
    monkeypatch.setenv("MICRON_COV_MEMORY", MEMORY_CAP)
    assert micron_cov.propagate(_lab()).rms_of("dr_N")[-1] > 0
