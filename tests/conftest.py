"""Shared set-up: one BLAS thread, and scenarios made directly as objects.

:func:`make_scenario` builds a Scenario from SI numbers (every error source not
given is zero); its site, attitude and RSAs default to the laboratory case,
taken from ``scenarios/lab_anaheim.yaml`` (tests/lab.py), the one definition
of that case.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

# The unit memo (micron_cov.units) of a test run lives in a directory of its own, removed at the end;
# subprocesses started by tests inherit it.
if "MICRON_COV_CACHE_DIR" not in os.environ:
    os.environ["MICRON_COV_CACHE_DIR"] = tempfile.mkdtemp(prefix="micron-cov-tests-")
    atexit.register(shutil.rmtree, os.environ["MICRON_COV_CACHE_DIR"], True)

# Small matrices: one BLAS thread, as the CLI runs (threads only add contention on 2 cores).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import signal  # noqa: E402

# A suite started in the background of a script or under nohup inherits SIGINT or SIGHUP as
# ignored, and the CLI rightly keeps an ignored signal ignored: the signal tests would then see
# exit 0. They test the CLI's handling of signals a user sends, so the suite runs with the
# default dispositions whatever started it (child processes inherit them).
for _sig, _default in (
    (signal.SIGINT, signal.default_int_handler),
    (signal.SIGHUP, signal.SIG_DFL),
    (signal.SIGTERM, signal.SIG_DFL),
):
    if signal.getsignal(_sig) == signal.SIG_IGN:
        signal.signal(_sig, _default)

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

threadpool_limits(limits=1, user_api="blas")

from lab import lab_loaded  # noqa: E402

from micron_cov import sources as src  # noqa: E402
from micron_cov.scenario.spec import AttitudeEvent, Constants, Scenario  # noqa: E402

#: The lab case's C_ML (Eq. 3.3-8, orthonormalised) and latitude [rad], as the shipped file gives them.
LAB_C_ML = np.array(lab_loaded().C_ML)
LAB_LATITUDE = lab_loaded().latitude


def make_scenario(
    errors=None,
    *,
    latitude=LAB_LATITUDE,
    C_ML=LAB_C_ML,
    gamma1=(0, 0, -1),
    gamma2=(1, 0, 0),
    duration=12 * 3600.0,
    step=60.0,
    constants=None,
    events=(),
    model="micron45",
    tau_drift=3600.0,
    tau_acc=600.0,
    mass_unbalance_coefficient=0.0,
    tau_vertical=100.0,
    zeta=0.7,
):
    """A Scenario object: ``errors`` maps block keys to σ (SI), all others zero."""
    errs = {b.key: np.zeros(b.size) for b in src.BLOCKS}
    for key, value in (errors or {}).items():
        errs[key] = np.broadcast_to(
            np.asarray(value, float), (src.BLOCKS[[b.key for b in src.BLOCKS].index(key)].size,)
        ).copy()
    return Scenario(
        name="test",
        model=model,
        latitude=latitude,
        constants=constants or Constants(),
        C_ML=np.asarray(C_ML, float),
        gamma1=np.asarray(gamma1, float) / np.linalg.norm(gamma1),
        gamma2=np.asarray(gamma2, float) / np.linalg.norm(gamma2),
        duration=duration,
        step=step,
        tau_vertical=tau_vertical,
        zeta=zeta,
        errors=errs,
        correlation_times={"random_drift": np.full(3, tau_drift), "accelerometer.random": np.full(3, tau_acc)},
        mass_unbalance_coefficient=mass_unbalance_coefficient,
        events=tuple(AttitudeEvent(t, np.asarray(c, float)) for t, c in events),
    )


@pytest.fixture
def scenario_factory():
    return make_scenario


class Work:
    """What a command did, counted instead of timed: bytes read from files opened for reading,
    characters the YAML reader advanced over, YAML events parsed, and propagations started."""

    def __init__(self):
        self.bytes_read = 0
        self.yaml_chars = 0
        self.yaml_events = 0
        self.propagations = 0


@pytest.fixture
def work(monkeypatch):
    """Count the work of whatever the test runs next (see :class:`Work`)."""
    import builtins
    import io

    import yaml

    from micron_cov.analysis import propagate as propagation

    counted = Work()
    real_open = builtins.open

    class CountingReader:
        def __init__(self, stream):
            self._stream = stream

        def read(self, *args):
            data = self._stream.read(*args)
            counted.bytes_read += len(data)
            return data

        def __iter__(self):
            for line in self._stream:
                counted.bytes_read += len(line)
                yield line

        def __enter__(self):
            self._stream.__enter__()
            return self

        def __exit__(self, *exc):
            return self._stream.__exit__(*exc)

        def __getattr__(self, name):
            return getattr(self._stream, name)

    def counting_open(file, mode="r", *args, **kwargs):
        stream = real_open(file, mode, *args, **kwargs)
        return CountingReader(stream) if "r" in mode and "+" not in mode else stream

    def counting_forward(self, length=1):
        counted.yaml_chars += length
        return real_forward(self, length)

    def counting_get_event(self):
        counted.yaml_events += 1
        return real_get_event(self)

    def counting_propagate(*args, **kwargs):
        counted.propagations += 1
        return real_propagate(*args, **kwargs)

    real_forward, real_get_event = yaml.reader.Reader.forward, yaml.parser.Parser.get_event
    real_propagate = propagation.propagate
    monkeypatch.setattr(builtins, "open", counting_open)
    monkeypatch.setattr(io, "open", counting_open)
    monkeypatch.setattr(yaml.reader.Reader, "forward", counting_forward)
    monkeypatch.setattr(yaml.parser.Parser, "get_event", counting_get_event)
    monkeypatch.setattr(propagation, "propagate", counting_propagate)
    return counted


#: Node ids of tests/slow_tests.txt: run by the full suite, left out of the fast lane.
SLOW_LIST = frozenset(
    line.strip()
    for line in (Path(__file__).resolve().parent / "slow_tests.txt").read_text().splitlines()
    if line.strip() and not line.startswith("#")
)


def pytest_collection_modifyitems(config, items):
    """Mark the tests of tests/slow_tests.txt slow (the fast lane leaves them to the full suite)."""
    for item in items:
        if item.nodeid in SLOW_LIST:
            item.add_marker(pytest.mark.slow)
