"""Ctrl-C on a real ``python -m micron_cov`` process: exit 130, one line, nothing left behind.

Each test waits for a sign that the process is where the interrupt should
hit — a ``progress:`` line on stderr (propagating) or the staging directory
(writing, ``out/.micron-cov.stage-*``) — before it sends SIGINT, so that the tests are deterministic.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT = 60.0  # [s] far above the few seconds these runs need


def long_scenario(tmp_path, time_keys):
    doc = yaml.safe_load((ROOT / "scenarios" / "lab_anaheim.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc["time"] = time_keys
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def start(args, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [sys.executable, "-m", "micron_cov", *map(str, args)],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def finish(proc):
    try:
        out, err = proc.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    return proc.returncode, out, err


def assert_nothing_left(tmp_path, name="out"):
    assert not (tmp_path / name).exists()
    assert not list(tmp_path.rglob(".*"))  # no staging directory, no manifest
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.yaml"]


def test_ctrl_c_while_propagating(tmp_path):
    path = long_scenario(tmp_path, {"duration": "30 day", "step": "1 s", "output_step": "1 hr"})
    proc = start(["propagate", path, "-o", tmp_path / "out", "--progress"], tmp_path)
    first = proc.stderr.readline()  # blocks until the run reports progress
    assert first.startswith("progress:"), first
    proc.send_signal(signal.SIGINT)
    code, out, err = finish(proc)
    assert code == 130
    lines = [line for line in err.splitlines() if not line.startswith("progress:")]
    assert lines == ["micron-cov: interrupted; no results written"]
    assert "Traceback" not in err and out == ""
    assert_nothing_left(tmp_path)


def test_ctrl_c_while_writing(tmp_path):
    # one day at 1 s with every row kept: ~4 million numbers of CSV, seconds of writing
    path = long_scenario(tmp_path, {"duration": "1 day", "step": "1 s"})
    proc = start(["propagate", path, "-o", tmp_path / "out", "--format", "csv,json"], tmp_path)
    deadline = time.monotonic() + TIMEOUT
    while not list(tmp_path.glob("out/.micron-cov.stage-*")):  # the staging directory exists only while writing
        if proc.poll() is not None or time.monotonic() > deadline:
            pytest.fail(f"the run ended (or hung) before it started writing: {proc.communicate()}")
        time.sleep(0.001)
    proc.send_signal(signal.SIGINT)
    code, out, err = finish(proc)
    assert code == 130, err
    assert err.strip() == "micron-cov: interrupted; no results written"
    assert_nothing_left(tmp_path)


def short_lab(tmp_path):
    """The laboratory case for 1 min at 30-s steps, 8/8/4-Hz loops: a fraction of a second for any command."""
    doc = yaml.safe_load((ROOT / "scenarios" / "lab_anaheim.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc["time"] = {"duration": "1 min", "step": "30 s"}
    doc["simulation"] = {"tlf": "8 Hz", "flf": "8 Hz", "slf": "4 Hz"}
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


#: command → its arguments after FILE; each writes into -o DIR and then ends
ENDING = {"simulate": ["--trials", "2"], "predict": ["--runs", "3"], "propagate": []}


@pytest.mark.parametrize(
    "command, signum", [("simulate", signal.SIGTERM), ("predict", signal.SIGHUP), ("propagate", signal.SIGINT)]
)
def test_a_signal_while_the_process_shuts_down_gives_the_line_and_the_code(tmp_path, command, signum):
    """After the command has published its results, the interpreter still shuts down (atexit handlers,
    a dask cluster closing, modules torn down): a signal then is the documented line and 128 + signum,
    never the raw signal's kill (exit -15, no line) nor a traceback. The shutdown is held open here by
    an atexit handler that marks its start and then sleeps."""
    marker, out = tmp_path / "shutting-down", tmp_path / "out"
    probe = (
        f"import atexit, pathlib, time\natexit.register(time.sleep, {TIMEOUT})\n"
        f"atexit.register(pathlib.Path({str(marker)!r}).touch)\n"
        "from micron_cov.cli import main\nmain(prog_name='micron-cov')\n"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-c", probe, command, str(short_lab(tmp_path)), "-o", str(out), "-q", *ENDING[command]],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + TIMEOUT
    while not marker.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"the command ended (or hung) before its shutdown: {proc.communicate()}")
        time.sleep(0.005)
    proc.send_signal(signum)
    code, stdout, err = finish(proc)
    how = "interrupted" if signum == signal.SIGINT else f"interrupted by {signal.Signals(signum).name}"
    assert code == 128 + signum, (code, err)
    assert err.strip().splitlines() == [f"micron-cov: {how} after the results were written to {out}"], err
    assert (out / "summary.json").exists() and stdout == ""


def _children(pid):
    """Processes whose parent is ``pid`` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


@pytest.mark.slow
@pytest.mark.parametrize(
    "signum", [signal.SIGTERM, signal.SIGINT]
)  # SIGHUP takes SIGTERM's handler (terminating_signals)
def test_a_signal_while_local_workers_fly_chunks_is_one_line_and_leaves_no_process(tmp_path, signum):
    """--workers 2: the one documented line (no dask warnings: a cancelled chunk, a nanny waiting for a busy
    worker, lost scattered data), nothing written, and every worker process gone."""
    path = short_lab(tmp_path)
    doc = yaml.safe_load(path.read_text())
    doc["time"] = {"duration": "10 min", "step": "30 s"}
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    proc = start(["simulate", path, "-o", tmp_path / "out", "--trials", "2000", "--workers", "2"], tmp_path)
    deadline = time.monotonic() + TIMEOUT
    while not list(tmp_path.glob("out/.micron-cov.stage-*")):  # the cluster is up: the chunks go out next
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"the run ended (or hung) before its cluster started: {proc.communicate()}")
        time.sleep(0.005)
    time.sleep(3.0)  # into the chunks (scattering the scenario and submitting them takes a moment)
    children = _children(proc.pid)
    proc.send_signal(signum)
    code, out, err = finish(proc)
    how = "interrupted" if signum == signal.SIGINT else f"interrupted by {signal.Signals(signum).name}"
    lines = [line for line in err.strip().splitlines() if not line.startswith("note: a simulation of")]  # its estimate
    assert code == 128 + signum and lines == [f"micron-cov: {how}; no results written"], err
    assert out == "" and not (tmp_path / "out").exists()
    deadline = time.monotonic() + TIMEOUT
    while any(Path(f"/proc/{pid}").exists() for pid in children) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert children and not [pid for pid in children if Path(f"/proc/{pid}").exists()], children
