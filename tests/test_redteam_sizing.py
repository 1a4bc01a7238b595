"""Red team: accepted jobs that were never sized, and physical inputs no navigator has.

Every case here once started and ended in a MemoryError traceback, ran for hours without an
estimate, or was accepted silently. Each must now be refused in one line before anything
large is allocated (or asked for with ``--yes``). To add one, append a row:

* :data:`REFUSED` -- a command line (built in a temporary directory) refused with exit code 2
  and one line ``micron-cov: error: …`` holding every fragment. It runs under the guards of
  :func:`guarded`: the memory cap :data:`MEMORY_CAP`, no array of more than :data:`BIG`
  elements, no list of more than :data:`BIG` chunks, and no covariance run, alignment, Monte
  Carlo, prediction, simulated trial or local dask cluster may start.
* :data:`API_REFUSED` -- a Python call that must raise a given MicronCovError subclass under
  the same guards.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

import micron_cov
from micron_cov.cli import main
from micron_cov.errors import ResourceError, ScenarioError

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = ROOT / "models" / "mesg_nominal.yaml"
BIG = 10_000_000  # elements: no refused run may allocate an array (or list of chunks) this large
MEMORY_CAP = "8GB"  # what a case may plan to use, whatever the machine has
READ = yaml.safe_load


# --- inputs ----------------------------------------------------------------------------
def shipped(name, **changes):
    doc = READ((ROOT / "scenarios" / name).read_text())
    doc["instruments"] = str(NOMINAL)
    doc.update(changes)
    return doc


def lab(**changes):
    return shipped("lab_anaheim.yaml", **{"time": {"duration": "2 hr", "step": "60 s"}, **changes})


def write(tmp, doc, name="hostile.yaml"):
    path = tmp / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False, allow_unicode=True))
    return path


def edited(name, edit, **changes):
    def build(tmp):
        doc = shipped(name, **changes) if name != "lab" else lab(**changes)
        edit(doc)
        return write(tmp, doc)

    return build


def _set(path, value):
    def edit(doc):
        node = doc
        keys = path.split(".")
        for key in keys[:-1]:
            node = node[int(key)] if isinstance(node, list) else node.setdefault(key, {})
        node[keys[-1]] = value

    return edit


def aided(every, duration="2 hr", step="60 s", output_step=None):
    time = {"duration": duration, "step": step, **({"output_step": output_step} if output_step else {})}
    return lambda tmp: write(
        tmp, lab(time=time, measurements=[{"type": "position", "sigma": "100 ft", "every": every}])
    )


def alignment(duration, every):
    def build(tmp):
        doc = shipped("lab_alignment.yaml")
        doc["alignment"]["duration"] = duration
        doc["alignment"]["zero_velocity"]["every"] = every
        doc["alignment"]["output_step"] = duration
        return write(tmp, doc)

    return build


def contradicting_file(tmp):
    """A 1-Hz recording standing still by its velocity while its positions move 100 m a second."""
    rows = [
        "t [s],latitude [deg],longitude [deg],altitude [m],v_N [m/s],v_E [m/s],v_D [m/s],"
        "roll [deg],pitch [deg],heading [deg]"
    ]
    for k in range(20):
        rows.append(f"{k},{30 + k * 100 / 111_000:.9f},-72,0,0,0,0,0,0,0")
    (tmp / "flight.csv").write_text("\n".join(rows) + "\n")
    doc = shipped("trajectory_4a.yaml", time={"step": "1 s"})
    doc["trajectory"] = {"file": "flight.csv"}
    return write(tmp, doc)


SHORT = lambda tmp: write(tmp, lab())  # noqa: E731
LONG_OUTPUT = lambda tmp: write(tmp, lab(time={"duration": "578 day", "step": "1 s"}))  # noqa: E731


# --- command-line cases ----------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """``args(tmp)`` → the arguments after ``micron-cov`` (the scenario built in ``tmp``)."""

    args: Callable
    fragments: tuple
    env: dict = field(default_factory=dict)


def cmd(command, build, *extra):
    return lambda tmp: [command, build(tmp), *extra]


REFUSED = {
    # aided runs: the update records are sized (MICRON_COV_MEMORY honoured)
    "aided_30_days_of_1s_fixes": Case(
        cmd("propagate", aided("1 s", "30 day", "1 s", "1 hr")),
        ("2592000 measurement updates", "needs about"),
        env={"MICRON_COV_MEMORY": "200MB"},
    ),
    "aided_fixes_every_ms": Case(
        cmd("propagate", aided("1e-3 s")), ("7200000 measurement updates", "measurements[0].every")
    ),
    "aided_budget_fixes_every_ms": Case(cmd("budget", aided("1e-3 s")), ("7200000 measurement updates",)),
    "aided_montecarlo_fixes_every_ms": Case(
        cmd("montecarlo", aided("1e-3 s"), "-n", "10"), ("measurement updates fit",)
    ),
    "aided_updates_beyond_the_cap": Case(cmd("check", aided("1e-4 s")), ("measurements[0].every", "1e+07 updates")),
    # alignments: refused by key at load, or sized before they run
    "alignment_every_microsecond_check": Case(
        cmd("check", alignment("1 hr", "1e-6 s")), ("alignment.zero_velocity.every", "1e+07 updates")
    ),
    "alignment_365_days_check": Case(
        cmd("check", alignment("365 day", "1 s")), ("alignment.zero_velocity.every", "1e+07 updates")
    ),
    "alignment_365_days_at_10s_align": Case(
        cmd("align", alignment("365 day", "10 s")),
        ("an alignment of 3153600 steps", "alignment.zero_velocity.every"),
        env={"MICRON_COV_MEMORY": "2GB"},
    ),
    "alignment_365_days_at_10s_propagate": Case(
        cmd("propagate", alignment("365 day", "10 s")),
        ("an alignment of 3153600 steps",),
        env={"MICRON_COV_MEMORY": "2GB"},
    ),
    # trajectories
    "table_of_1e9_s": Case(
        cmd("check", edited("yaw_rate_lab.yaml", _set("trajectory.table.duration", "1e9 s"), time={"step": "100 s"})),
        ("spin-axis grid", "needs about"),
    ),
    "scorsby_period_1e-9_s": Case(
        cmd("check", edited("scorsby_lab.yaml", _set("trajectory.scorsby.roll.period", "1e-9 s"))),
        ("trajectory.scorsby.roll.period", "2000 deg/s"),
    ),
    "roll_rate_1e6": Case(
        cmd("check", edited("trajectory_4a.yaml", _set("trajectory.segments.5.roll_rate", "1e6 deg/s"))),
        ("trajectory.segments[5].roll_rate", "2000 deg/s"),
    ),
    "heading_rate_1e9": Case(
        cmd("check", edited("trajectory_4a.yaml", _set("trajectory.segments.3.heading_rate", "1e9 deg/s"))),
        ("trajectory.segments[3].heading_rate", "2000 deg/s"),
    ),
    "roll_rate_built_up_by_roll_acceleration": Case(
        cmd("check", edited("trajectory_4a.yaml", _set("trajectory.segments.7.duration", "100 s"))),
        ("trajectory.segments[7].roll_acceleration", "roll rate reaches"),
    ),
    "table_yaw_rate_1e6": Case(
        cmd("simulate", edited("yaw_rate_lab.yaml", _set("trajectory.table.yaw_rate", "1e6 deg/s"))),
        ("trajectory.table.yaw_rate", "2000 deg/s"),
    ),
    "acceleration_1000_g": Case(
        cmd("check", edited("trajectory_4a.yaml", _set("trajectory.segments.1.acceleration", "1000 g"))),
        ("trajectory.segments[1].acceleration", "100 g"),
    ),
    "velocity_contradicts_positions": Case(
        cmd("check", contradicting_file), ("trajectory.file", "row 2", "contradict")
    ),
    # absurd instruments and vibration
    "vibration_1e9_g": Case(
        cmd(
            "simulate",
            edited("lab", _set("simulation.vibration", {"frequency": "5 Hz", "max_normal_acceleration": "1e9 g"})),
        ),
        ("simulation.vibration.max_normal_acceleration", "100 g"),
    ),
    "vibration_arm_1e9_m": Case(
        cmd("check", edited("lab", _set("simulation.vibration", {"frequency": "5 Hz", "moment_arm": "1e9 m"}))),
        ("simulation.vibration.moment_arm", "100 m"),
    ),
    "vibration_arm_swinging_at_5e3_g": Case(
        cmd(
            "check",
            edited(
                "lab", _set("simulation.vibration", {"frequency": "30 Hz", "moment_arm": "90 m", "max_angle": "1 deg"})
            ),
        ),
        ("simulation.vibration.moment_arm", "100 g"),
    ),
    "drift_1e30": Case(
        cmd("propagate", edited("lab", _set("errors.random_drift.sigma", "1e30 deg/hr"))),
        ("errors.random_drift.sigma", "3600 deg/hr"),
    ),
    "bias_drift_1e30": Case(
        cmd("check", edited("lab", _set("errors.mesg2.bias_drift", ["0 deg/hr", "1e30 deg/hr", "0 deg/hr"]))),
        ("errors.mesg2.bias_drift[1]", "3600 deg/hr"),
    ),
    "accelerometer_bias_1e9_g": Case(
        cmd("check", edited("lab", _set("errors.accelerometer.bias", "1e9 g"))), ("errors.accelerometer.bias", "1 g")
    ),
    "fixed_drift_1e30": Case(
        cmd("simulate", edited("lab", _set("simulation.errors", {"random_drift": "-1e30 deg/hr"}))),
        ("simulation.errors.random_drift", "3600 deg/hr"),
    ),
    # predict: the campaigns before the Monte Carlo
    "predict_runs_1e9": Case(cmd("predict", SHORT, "-n", "100", "--runs", str(10**9)), ("--runs", "runs fit")),
    # simulate: memory and work before the run
    "simulate_1e12_trials": Case(cmd("simulate", SHORT, "--trials", str(10**12)), ("cannot finish", "--trials")),
    # 10**10: beyond a year on the compiled loops too (10**8 took 91 days there, 579 on the numpy path)
    "simulate_1e10_trials": Case(cmd("simulate", SHORT, "--trials", str(10**10)), ("cannot finish", "--trials")),
    "simulate_1e5_trials_without_yes": Case(cmd("simulate", SHORT, "--trials", str(10**5)), ("--yes", "h")),
    "simulate_one_trial_578_days_at_1s": Case(cmd("simulate", LONG_OUTPUT), ("simulated trial", "time.output_step")),
    "simulate_one_trial_578_days_without_yes": Case(
        cmd(
            "simulate",
            edited("lab", lambda d: None, time={"duration": "578 day", "step": "1 s", "output_step": "1 day"}),
        ),
        ("3.2e+09 truth steps", "--yes"),
    ),
    "simulate_tlf_1e9": Case(
        cmd("simulate", edited("lab", _set("simulation.tlf", "1e9 Hz"))), ("simulation.tlf", "does not fit")
    ),
    "simulate_tlf_1e6_without_yes": Case(
        cmd("simulate", edited("lab", _set("simulation.tlf", "1e6 Hz"))), ("TLF 1e+06 Hz", "--yes")
    ),
    "simulate_workers_10000": Case(
        cmd("simulate", SHORT, "--trials", "4", "--workers", "10000"),
        ("--workers",),
        env={"MICRON_COV_MEMORY": "1000GB"},
    ),  # a large machine: 100 MB a worker
}


def _forbid(name):
    def refused(*args, **kwargs):
        raise AssertionError(f"{name} started on an input that must be refused before it")

    return refused


def _bounded(alloc):
    def guarded(*args, **kwargs):
        shape = args[0] if args else kwargs.get("shape", 0)
        if math.prod(np.atleast_1d(np.asarray(shape, dtype=object)).tolist()) > BIG:
            raise AssertionError(f"allocated an array of shape {shape} before refusing the run")
        return alloc(*args, **kwargs)

    return guarded


@pytest.fixture
def guarded(monkeypatch):
    """No run starts, no large array or chunk list is built; the memory cap is :data:`MEMORY_CAP`.

    The probes fly the numpy path: numba compiling a kernel while numpy's allocators are wrapped
    here could not type them (a first run on a fresh cache compiles inside the probe).
    """
    monkeypatch.setenv("MICRON_COV_KERNELS", "numpy")
    import micron_cov.analysis.alignment as alignment_module
    import micron_cov.analysis.budget as budget
    import micron_cov.analysis.evaluation as evaluation
    import micron_cov.analysis.montecarlo as montecarlo
    import micron_cov.analysis.propagate as propagation
    import micron_cov.engine.runner as runner
    import micron_cov.mcsp as mcsp
    import micron_cov.mcsp.ensemble as ensemble

    monkeypatch.setenv("MICRON_COV_MEMORY", MEMORY_CAP)
    monkeypatch.setattr(runner, "walk", _forbid("a covariance walk"))
    monkeypatch.setattr(alignment_module, "walk", _forbid("an alignment"))
    monkeypatch.setattr(propagation, "walk", _forbid("a propagation"))
    monkeypatch.setattr(budget, "error_budget", _forbid("an error budget"))
    monkeypatch.setattr(montecarlo, "monte_carlo", _forbid("a Monte Carlo run"))
    monkeypatch.setattr(evaluation, "predict_metrics", _forbid("a prediction's sampling"))
    monkeypatch.setattr(mcsp, "simulate", _forbid("a simulated trial"))
    monkeypatch.setattr(ensemble, "fly_chunk", _forbid("a chunk of simulated trials"))
    for name in ("empty", "zeros", "ones", "full", "arange", "linspace"):
        alloc = getattr(np, name)
        if name == "arange":

            def arange(*args, _alloc=alloc, **kwargs):
                if args and all(isinstance(a, (int, float)) for a in args) and len(range(*map(int, args))) > BIG:
                    raise AssertionError(f"np.arange{args} before refusing the run")
                return _alloc(*args, **kwargs)

            monkeypatch.setattr(np, "arange", arange)
        elif name == "linspace":

            def linspace(start, stop, num=50, *args, _alloc=alloc, **kwargs):
                if num > BIG:
                    raise AssertionError(f"np.linspace of {num} points before refusing the run")
                return _alloc(start, stop, num, *args, **kwargs)

            monkeypatch.setattr(np, "linspace", linspace)
        else:
            monkeypatch.setattr(np, name, _bounded(alloc))
    real_chunks = ensemble.trial_chunks

    def chunks(trials, chunk):
        if -(-trials // chunk) > BIG and isinstance(real_chunks(1, 1), list):
            raise AssertionError(f"a list of {-(-trials // chunk)} chunks before refusing the run")
        return real_chunks(trials, chunk)

    monkeypatch.setattr(ensemble, "trial_chunks", chunks)


def assert_refused(result, fragments, tmp):
    stderr = result.stderr
    assert result.exit_code == 2, (result.exit_code, stderr[-3000:], repr(result.exception))
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr[:3000]
    assert lines[0].startswith("micron-cov: error: "), lines[0]
    assert "Traceback" not in stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    assert not (tmp / "out").exists()


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_refused_before_it_starts(tmp_path, guarded, monkeypatch, case):
    spec = REFUSED[case]
    for name, value in spec.env.items():
        monkeypatch.setenv(name, value)
    args = [str(a) for a in spec.args(tmp_path)]
    if "--workers" in args:  # no cluster may start either (dask is in the test extra)
        import distributed

        monkeypatch.setattr(distributed, "LocalCluster", _forbid("a local dask cluster"))
    if args[0] != "check":
        args += ["-o", str(tmp_path / "out")]
    result = CliRunner().invoke(main, args, catch_exceptions=False, input="")
    assert_refused(result, spec.fragments, tmp_path)


# --- the Python API: the same refusals --------------------------------------------------------
def _scenario(build):
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        return micron_cov.load_scenario(build(Path(tmp)))


def _aided_ms():
    return micron_cov.scenario_from_dict(lab(measurements=[{"type": "position", "sigma": "100 ft", "every": "1e-3 s"}]))


def _long_alignment():
    doc = shipped("lab_alignment.yaml")
    doc["alignment"].update(duration="365 day", zero_velocity={"sigma": "1 mm/s", "every": "10 s"}, output_step="1 day")
    return micron_cov.scenario_from_dict(doc)


def _one_trial(scenario, rates=None):
    from micron_cov.mcsp import Rates, draw_errors
    from micron_cov.mcsp import simulate as fly

    return fly(scenario, draw_errors(scenario, 0), rates=rates or Rates())


def _campaigns():
    from micron_cov.analysis.evaluation import campaign_spread

    return campaign_spread(None, 10**9, 2000, 0)


API_REFUSED = {
    "propagate_fixes_every_ms": (lambda: micron_cov.propagate(_aided_ms()), ResourceError, "measurement updates fit"),
    "align_365_days": (
        lambda: __import__("micron_cov.analysis.alignment", fromlist=["align"]).align(_long_alignment()),
        ResourceError,
        "an alignment of",
    ),
    "propagate_after_365_day_alignment": (
        lambda: micron_cov.propagate(_long_alignment()),
        ResourceError,
        "an alignment of",
    ),
    "one_trial_578_days_at_1s": (
        lambda: _one_trial(micron_cov.scenario_from_dict(lab(time={"duration": "578 day", "step": "1 s"}))),
        ResourceError,
        "output times fit",
    ),
    "one_trial_tlf_1e9": (
        lambda: _one_trial(
            micron_cov.scenario_from_dict(lab()), __import__("micron_cov.mcsp", fromlist=["Rates"]).Rates(tlf=1e9)
        ),
        ResourceError,
        "truth block",
    ),
    "campaigns_of_1e9_runs": (_campaigns, ResourceError, "--runs"),
    "drift_1e30": (
        lambda: micron_cov.scenario_from_dict(
            lab(errors={"random_drift": {"sigma": "1e30 deg/hr", "correlation_time": "1 hr"}})
        ),
        ScenarioError,
        "errors.random_drift.sigma",
    ),
}


@pytest.mark.parametrize("case", sorted(API_REFUSED))
def test_api_refuses_before_it_starts(case, monkeypatch):
    import importlib

    loops = importlib.import_module("micron_cov.mcsp.loops")

    call, kind, fragment = API_REFUSED[case]
    monkeypatch.setenv("MICRON_COV_MEMORY", MEMORY_CAP)
    for name in ("empty", "zeros", "ones"):
        monkeypatch.setattr(np, name, _bounded(getattr(np, name)))
    monkeypatch.setattr(loops, "TruthLoops", _forbid("a truth loop"))
    with pytest.raises(kind) as caught:
        call()
    assert fragment in str(caught.value), str(caught.value)


# --- what is asked for starts with --yes; what fits still runs ----------------------------------
def test_long_simulation_asks_and_starts_with_yes(tmp_path, monkeypatch):
    """Above the threshold simulate needs --yes (stdin not a terminal), then runs as before."""
    import micron_cov.resources as resources

    monkeypatch.setattr(resources, "CONFIRM_SECONDS", 0.0)  # every run counts as long
    path = write(tmp_path, lab(time={"duration": "60 s", "step": "60 s"}))
    refused = CliRunner().invoke(main, ["simulate", str(path), "-o", str(tmp_path / "out"), "-q"], input="")
    assert_refused(refused, ("--yes", "a simulation of 1 trial"), tmp_path)
    started = CliRunner().invoke(main, ["simulate", str(path), "-o", str(tmp_path / "out"), "-q", "--yes"])
    assert started.exit_code == 0, started.stderr
    assert (tmp_path / "out" / "errors.csv").exists()


def test_long_alignment_asks_and_starts_with_yes(tmp_path, monkeypatch):
    import micron_cov.resources as resources

    monkeypatch.setattr(resources, "CONFIRM_SECONDS", 0.0)
    doc = shipped("lab_alignment.yaml")
    doc["alignment"].update(duration="10 min", output_step="10 min")
    path = write(tmp_path, doc)
    refused = CliRunner().invoke(main, ["align", str(path), "-o", str(tmp_path / "out"), "-q"], input="")
    assert_refused(refused, ("--yes", "an alignment of 60 steps with 60 measurement updates"), tmp_path)
    started = CliRunner().invoke(main, ["align", str(path), "-o", str(tmp_path / "out"), "-q", "--yes"])
    assert started.exit_code == 0, started.stderr


def test_aided_estimate_counts_the_updates():
    """The estimate grows by the update records: 7200 hourly-scale fixes cost more than none."""
    from micron_cov.resources import UPDATE_BYTES, propagate_estimate

    plain = propagate_estimate(micron_cov.scenario_from_dict(lab()), 45, True)
    fixes = propagate_estimate(_aided_ms(), 45, True)
    assert fixes.bytes - plain.bytes >= 7_200_000 * UPDATE_BYTES
    assert fixes.seconds > plain.seconds


def test_sane_extremes_are_accepted():
    """The bounds are generous: a 30-g vibration, a 1000 deg/s roll, a 100 deg/hr drift load."""
    doc = lab(simulation={"vibration": {"frequency": "5 Hz", "max_normal_acceleration": "30 g"}})
    doc["errors"]["random_drift"]["sigma"] = "100 deg/hr"
    assert micron_cov.scenario_from_dict(doc).errors["random_drift"][0] == pytest.approx(math.radians(100) / 3600)
    roll = copy.deepcopy(shipped("trajectory_4a.yaml"))
    roll["trajectory"]["segments"][5]["roll_rate"] = "1000 deg/s"
    assert micron_cov.scenario_from_dict(roll).moving


def test_trial_chunks_are_lazy():
    from micron_cov.mcsp.ensemble import trial_chunks

    chunks = trial_chunks(10**12, 7)
    assert len(chunks) == -(-(10**12) // 7)
    assert chunks[-1] == ((len(chunks) - 1) * 7, 10**12)
    assert list(trial_chunks(10, 4)) == [(0, 4), (4, 8), (8, 10)]
