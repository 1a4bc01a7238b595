"""Red team: every writing command against its own inputs, and every printing command into a closed pipe.

* :data:`OWN_INPUT_CASES` -- a command whose output directory holds one of its
  own inputs (a scenario, trajectory, run, metrics or identified file) that the
  run would overwrite, or that the previous result set there names and a new
  set would remove: refused before any computation, exit code 2, one line
  naming the input, nothing written anywhere (docs/cli.md, "Your inputs").
  Each case builds its directory in ``tmp_path`` and returns the command line
  and the path the message must name.
* :data:`PIPE_CASES` -- a command whose stdout is a pipe nobody reads
  (``micron-cov states | head -1``): exit code 0 or 141, nothing on stderr.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from micron_cov.cli import main

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"
EXE = Path(sys.executable).parent / "micron-cov"
MANIFEST = ".micron-cov.json"
TIMEOUT = 120.0  # [s] far above what these runs need, even on a loaded machine


def cli(*args):
    """Run micron-cov inside the test process."""
    return CliRunner().invoke(main, [str(a) for a in args])


def snapshot(directory):
    """Every entry under ``directory`` (hidden ones too) with its bytes."""
    return {
        str(p.relative_to(directory)): (p.read_bytes() if p.is_file() and not p.is_symlink() else None)
        for p in sorted(Path(directory).rglob("*"))
    }


def scenario_doc(name="lab_anaheim", **time_keys):
    """A shipped scenario's document (its instrument file made absolute), with a short ``time``."""
    doc = yaml.safe_load((ROOT / "scenarios" / f"{name}.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc["time"] = time_keys or {"duration": "2 hr", "step": "60 s"}
    return doc


def write(path, doc):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def lab(tmp_path, file="lab.yaml", **time_keys):
    return write(tmp_path / file, scenario_doc(**time_keys))


def fake_set(directory, command, files, directories=()):
    """A result set's manifest in ``directory``: as the command would have left it."""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / MANIFEST).write_text(
        json.dumps(
            {
                "tool": "micron-cov",
                "format": 1,
                "version": "0.1.0",
                "command": command,
                "run_id": "0" * 32,
                "written_utc": "2026-01-01T00:00:00+00:00",
                "complete": True,
                "files": sorted(files),
                "directories": sorted(directories),
            }
        )
    )


def simulated(tmp_path, out="sim"):
    """A real ``simulate`` result set of 2 minutes at rest: its errors.csv is a run file."""
    out = tmp_path / out
    result = cli("simulate", lab(tmp_path, "sim.yaml", duration="120 s", step="1 s"), "-o", out, "-q")
    assert result.exit_code == 0, result.output
    return out


def identified(tmp_path, shipped="lab_anaheim"):
    """An ``identify`` result set whose identified.yaml is the next command's scenario."""
    out = tmp_path / "id"
    write(out / "identified.yaml", scenario_doc(shipped, duration="2 hr", step="60 s"))
    (out / "estimates.csv").write_text("source\n")
    fake_set(out, "identify", ["estimates.csv", "identified.yaml"])
    return out


def recorded_trajectory(path, rows=121):
    """A trajectory file at 1 s: a vehicle standing at 33.9 N (positions and velocity agree)."""
    head = "t [s],latitude [deg],longitude [deg],altitude [m],v_N [m/s],v_E [m/s],v_D [m/s],roll [deg],pitch [deg],heading [deg]"
    body = [f"{t},33.9,-118.0,38.0,0.0,0.0,0.0,0.0,0.0,{10 + t * 1e-3:.6f}" for t in range(rows)]
    path.write_text("\n".join([head, *body]) + "\n")
    return path


def flight_beside_its_recording(directory):
    """X/flight.yaml flying X/trajectory.csv (a relative file name, as a user writes it)."""
    doc = scenario_doc(duration="120 s", step="1 s", output_step="10 s")
    for key in ("site", "attitude", "events"):
        doc.pop(key, None)
    doc.update(model="exact", trajectory={"file": "trajectory.csv"})
    directory.mkdir(parents=True, exist_ok=True)
    recorded_trajectory(directory / "trajectory.csv")
    return write(directory / "flight.yaml", doc)


# --- the table ------------------------------------------------------------------------------
OWN_INPUT_CASES = {}


def own_input(case):
    OWN_INPUT_CASES[case.__name__] = case
    return case


@own_input
def propagate_over_its_trajectory_file(tmp_path):
    """`propagate X/flight.yaml -o X`: X/trajectory.csv would become the run's resample."""
    x = tmp_path / "X"
    return ["propagate", flight_beside_its_recording(x), "-o", x], x / "trajectory.csv"


@own_input
def simulate_over_its_trajectory_file(tmp_path):
    x = tmp_path / "X"
    return ["simulate", flight_beside_its_recording(x), "-o", x], x / "trajectory.csv"


@own_input
def evaluate_over_its_run_file(tmp_path):
    """`evaluate d/metrics.csv -o d`: the recorded run would be replaced by the metrics table."""
    d = tmp_path / "d"
    d.mkdir()
    os.replace(simulated(tmp_path) / "errors.csv", d / "metrics.csv")
    return ["evaluate", d / "metrics.csv", "-o", d], d / "metrics.csv"


@own_input
def evaluate_removes_the_run_it_evaluates(tmp_path):
    """`simulate lab.yaml -o o; evaluate o/errors.csv -o o`: the new set would replace the run."""
    o = simulated(tmp_path, "o")
    return ["evaluate", o / "errors.csv", "-o", o], o / "errors.csv"


@own_input
def evaluate_through_a_symbolic_link_to_the_run(tmp_path):
    o = simulated(tmp_path, "o")
    (tmp_path / "run.csv").symlink_to(o / "errors.csv")
    return ["evaluate", tmp_path / "run.csv", "-o", o], o / "errors.csv"


@own_input
def evaluate_into_a_symbolic_link_to_the_run_directory(tmp_path):
    o = simulated(tmp_path, "o")
    (tmp_path / "alias").symlink_to(o)
    return ["evaluate", o / "errors.csv", "-o", tmp_path / "alias"], tmp_path / "alias" / "errors.csv"


@own_input
def evaluate_over_a_hard_link_of_its_run(tmp_path):
    """A name the run writes that is the input itself under another name: the same file, refused."""
    o = simulated(tmp_path, "o")
    (tmp_path / "d").mkdir()
    os.link(o / "errors.csv", tmp_path / "d" / "summary.json")
    return ["evaluate", o / "errors.csv", "-o", tmp_path / "d"], tmp_path / "d" / "summary.json"


@own_input
def evaluate_over_the_prediction_it_is_against(tmp_path):
    """`evaluate RUN --against p -o p`: p/metrics.csv is read, and evaluate writes metrics.csv."""
    o = simulated(tmp_path, "o")
    p = tmp_path / "p"
    result = cli("predict", lab(tmp_path, duration="120 s", step="10 s"), "-n", "4", "-o", p, "-q")
    assert result.exit_code == 0, result.output
    return ["evaluate", o / "errors.csv", "--against", p, "-o", p], p / "metrics.csv"


@own_input
def identify_removes_the_run_it_identifies_from(tmp_path):
    o = simulated(tmp_path, "o")
    return ["identify", lab(tmp_path), o / "errors.csv", "-o", o], o / "errors.csv"


@own_input
def identify_over_its_identified_scenario(tmp_path):
    """Identifying again from identified.yaml, into its directory: identify writes identified.yaml."""
    o = simulated(tmp_path, "o")
    out = identified(tmp_path)
    return ["identify", out / "identified.yaml", o / "errors.csv", "-o", out], out / "identified.yaml"


def _from_identified(command, *args, shipped="lab_anaheim"):
    def case(tmp_path):
        out = identified(tmp_path, shipped)
        return [command, out / "identified.yaml", *args, "-o", out], out / "identified.yaml"

    case.__name__ = f"{command}_removes_the_identified_scenario_it_runs"
    return own_input(case)


_from_identified("propagate")
_from_identified("budget")
_from_identified("compare")
_from_identified("montecarlo", "-n", "4")
_from_identified("predict", "-n", "4")
_from_identified("sweep", "--set", "site.latitude=0 deg,30 deg")
_from_identified("align", shipped="lab_alignment")
_from_identified("filter", shipped="lab_filter_design")


@own_input
def propagate_removes_the_sweep_points_holding_its_scenario(tmp_path):
    """A scenario inside a sweep's points/ directory: a new set into the sweep's DIR would remove points/."""
    out = tmp_path / "sweep"
    point = lab(out / "points" / "000_lat_0", "scenario.yaml")
    (out / "sweep.csv").write_text("latitude\n")
    fake_set(out, "sweep", ["points", "sweep.csv"], directories=["points"])
    return ["propagate", point, "-o", out], point


#: The cases of the fast lane, one of each kind (an input overwritten, one removed with the previous set);
#: the others, alike, run in the full suite.
FAST_OWN_INPUT_CASES = {
    "propagate_over_its_trajectory_file",
    "evaluate_removes_the_run_it_evaluates",
    "budget_removes_the_identified_scenario_it_runs",
}


@pytest.mark.parametrize(
    "case",
    [pytest.param(c, marks=[] if c in FAST_OWN_INPUT_CASES else [pytest.mark.slow]) for c in sorted(OWN_INPUT_CASES)],
)
def test_a_command_never_overwrites_or_removes_its_own_input(case, tmp_path, work):
    """Refused up front: exit 2, one line naming the input, not a byte changed, no run started."""
    args, named = OWN_INPUT_CASES[case](tmp_path)
    before, started = snapshot(tmp_path), work.propagations
    result = cli(*args)
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 2, result.output
    assert len(lines) == 1 and lines[0].startswith("micron-cov: error: output directory "), result.stderr
    assert str(named) in lines[0] and "input" in lines[0], lines[0]
    assert snapshot(tmp_path) == before
    assert work.propagations == started


@pytest.mark.slow
def test_the_same_command_into_another_directory_still_runs(tmp_path):
    """The refusal is about the directory, not the input: `-o` elsewhere publishes as usual."""
    o = simulated(tmp_path, "o")
    result = cli("evaluate", o / "errors.csv", "-o", tmp_path / "e", "-q")
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (tmp_path / "e").iterdir()) == [MANIFEST, "metrics.csv", "summary.json"]


# --- a closed pipe --------------------------------------------------------------------------
PIPE_CASES = {
    "states": ["states"],
    "states_exact": ["states", "--model", "exact"],
    "sources": ["sources", LAB],
    "check": ["check", LAB],
    "help": ["--help"],
    "version": ["--version"],
    "command_help": ["propagate", "--help"],
}


def _into_a_closed_pipe(args, cwd):
    """Run the real executable with stdout a pipe whose reader has already gone."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        proc = subprocess.run(
            [str(EXE), *map(str, args)], stdout=write_end, stderr=subprocess.PIPE, text=True, cwd=cwd, timeout=TIMEOUT
        )
    finally:
        os.close(write_end)
    return proc.returncode, proc.stderr


@pytest.mark.parametrize(
    "case", [pytest.param(c, marks=[] if c == "states" else [pytest.mark.slow]) for c in sorted(PIPE_CASES)]
)
def test_output_into_a_closed_pipe_ends_quietly(case, tmp_path):
    """`micron-cov states | head -1`: exit 0 or the shell's 141, nothing on stderr."""
    code, err = _into_a_closed_pipe(PIPE_CASES[case], tmp_path)
    assert (code in (0, 141), err) == (True, "")


@pytest.mark.slow
def test_a_run_printing_into_a_closed_pipe_keeps_its_results(tmp_path):
    """The results are published before the summary is printed: the closed pipe changes nothing of them."""
    code, err = _into_a_closed_pipe(["propagate", lab(tmp_path), "-o", tmp_path / "out"], tmp_path)
    assert (code in (0, 141), err) == (True, "")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [MANIFEST, "rms.csv", "summary.json"]
