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
    return subprocess.Popen([sys.executable, "-m", "micron_cov", *map(str, args)], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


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
