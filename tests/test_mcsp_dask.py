"""Ensembles of the direct simulation on a dask.distributed cluster (docs/mcsp.md, "Running on a cluster").

The cluster is started here: a ``LocalCluster`` of two single-threaded in-process workers on
tcp (so the command line can be pointed at its scheduler). What is proven: the RMS (and every
trial's errors) flown on the cluster equal the run in one process bit for bit, whatever the
chunk; ``rms.csv`` is byte-identical; every bad option or unusable cluster is one line naming
the option, exit code 2, nothing written; the command line does not import dask unless asked.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import dask
import distributed
import numpy as np
import pytest
from click.testing import CliRunner
from test_mcsp_ensemble import DEG_PER_HR, FAST, short_lab, short_turn

from micron_cov.cli import main
from micron_cov.errors import ResourceError
from micron_cov.mcsp import simulate_ensemble
from micron_cov.mcsp.distributed import (
    LOCAL_SCHEDULER_OPTIONS,
    TIMEOUT_ENV,
    WORKER_MEMORY_FRACTION,
    ClusterError,
    DaskRunner,
    check_worker_versions,
    parse_scheduler_address,
    scheduler_timeout,
    software_versions,
    worker_chunk,
)
from micron_cov.mcsp.sizing import check_client_fits, trial_bytes

LOCAL = LOCAL_SCHEDULER_OPTIONS  # no scheduler on port 8787: another cluster on the machine may hold it
NOISY = {"random_drift": [0.01 * DEG_PER_HR] * 3, "accelerometer.random": [1e-4] * 3}


@pytest.fixture(scope="module")
def cluster():
    """Two single-threaded in-process workers on tcp; closed (client first) when the module is done."""
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=False,
        protocol="tcp",
        dashboard_address=None,
        scheduler_kwargs=LOCAL,
    ) as local:
        with distributed.Client(local, set_as_default=False) as client:
            client.wait_for_workers(2)
            yield client


def run(*args, env=None):
    return CliRunner().invoke(main, [str(a) for a in args], env=env)


def unused_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def one_line_refusal(res, option, out):
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and option in lines[0] and "Traceback" not in res.output, res.output
    assert not out.exists()
    return lines[0]


# --------------------------------------------------------------------------------------------
# Bit-identity
# --------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_an_ensemble_on_the_cluster_is_bit_identical_to_one_process_whatever_the_chunk(cluster):
    sc, times = short_turn(**NOISY)
    serial = simulate_ensemble(sc, 11, 5, times, rates=FAST, keep=True)
    assert serial.chunk == 5  # one chunk here; the cluster runs 5, 3 and 2 chunks
    for chunk in (1, 2, 3):
        done = []
        ens = simulate_ensemble(
            sc,
            11,
            5,
            times,
            rates=FAST,
            chunk=chunk,
            keep=True,
            runner=DaskRunner(cluster),
            progress=lambda: done.append(1),
        )
        assert np.array_equal(ens.errors, serial.errors) and np.array_equal(ens.rms, serial.rms)
        assert ens.chunk == chunk and len(done) == -(-5 // chunk)
    assert np.all(serial.rms[1:] > 0) and not np.array_equal(serial.errors[0], serial.errors[1])
    other = simulate_ensemble(sc, 12, 5, times, rates=FAST, chunk=2, runner=DaskRunner(cluster))
    assert not np.array_equal(other.rms, serial.rms)  # the seed reaches the workers


@pytest.mark.slow
def test_the_command_writes_the_same_bytes_on_a_cluster(cluster, tmp_path):
    path = short_lab(tmp_path)
    here, there = tmp_path / "here", tmp_path / "there"
    assert run("simulate", path, "-o", here, "--seed", "4", "--trials", "9").exit_code == 0
    res = run("simulate", path, "-o", there, "--seed", "4", "--trials", "9", "--scheduler", cluster.scheduler.address)
    assert res.exit_code == 0, res.output
    assert "on 2 workers (2 threads) of tcp://127.0.0.1:" in res.output
    assert (there / "rms.csv").read_bytes() == (here / "rms.csv").read_bytes()
    a, b = (json.loads((d / "summary.json").read_text()) for d in (here, there))
    assert a["terminal_rms_si"] == b["terminal_rms_si"] and a["peak_rms_si"] == b["peak_rms_si"]
    assert (a["chunk"], b["chunk"]) == (9, 5)  # 9 trials over 2 threads, one chunk a thread: 5 and 4


@pytest.mark.slow
def test_workers_start_a_local_cluster_with_the_same_bytes(tmp_path):
    path = short_lab(tmp_path)
    here, there = tmp_path / "here", tmp_path / "there"
    assert run("simulate", path, "-o", here, "--trials", "5", "-q").exit_code == 0
    res = run("simulate", path, "-o", there, "--trials", "5", "--workers", "2")
    assert res.exit_code == 0, res.output
    assert "on 2 workers (2 threads)" in res.output
    assert (there / "rms.csv").read_bytes() == (here / "rms.csv").read_bytes()


# --------------------------------------------------------------------------------------------
# Chunks and memory on the workers
# --------------------------------------------------------------------------------------------


def test_the_chunk_fits_the_smallest_worker_and_balances_the_threads():
    per_trial = trial_bytes(FAST) + 72 * 101
    big = 10**12
    assert worker_chunk(FAST, 101, 1000, [("a", 1, big), ("b", 1, big)]) == 500  # one chunk a thread
    assert worker_chunk(FAST, 101, 3, [("a", 4, big)]) == 1
    small = int(10.5 * per_trial / WORKER_MEMORY_FRACTION)  # 10 trials in one thread, 5 in each of two
    assert worker_chunk(FAST, 101, 1000, [("a", 1, big), ("b", 1, small)]) == 10
    assert worker_chunk(FAST, 101, 1000, [("a", 2, small)]) == 5
    assert worker_chunk(FAST, 101, 1000, [("a", 1, 0), ("b", 1, None)]) == 500  # no limit given
    with pytest.raises(ResourceError, match=r"--trials: one trial needs .* not even one trial fits"):
        worker_chunk(FAST, 101, 1000, [("a", 1, big), ("b", 2, int(1.5 * per_trial / WORKER_MEMORY_FRACTION))])


def test_what_this_process_holds_of_an_ensemble_flown_elsewhere_is_checked():
    per_trial = 72 * 101  # one trial's errors at 101 output times
    check_client_fits(101, 10**6, 100, available=102 * per_trial)  # the sums and one chunk, whatever N
    with pytest.raises(ResourceError, match="a chunk of at most 100 trials would fit"):
        check_client_fits(101, 10**6, 101, available=102 * per_trial)
    with pytest.raises(ResourceError, match=r"at most 10 trials would fit with every trial's errors kept"):
        check_client_fits(101, 11, 5, keep=True, available=17 * per_trial)
    check_client_fits(101, 10, 5, keep=True, available=17 * per_trial)
    sc, times = short_turn()
    with pytest.raises(ResourceError):  # before a chunk is submitted
        simulate_ensemble(sc, 0, 3, times, rates=FAST, runner=lambda *a: pytest.fail("submitted"), available=100)


def test_workers_without_the_memory_for_one_trial_are_refused_before_the_cluster_starts(tmp_path):
    out = tmp_path / "out"
    res = run(
        "simulate",
        short_lab(tmp_path),
        "-o",
        out,
        "--trials",
        "50",
        "--workers",
        "2",
        env={"MICRON_COV_MEMORY": "100000"},
    )
    line = one_line_refusal(res, "--trials", out)
    assert "not even one trial fits" in line and "worker 1 of 2" in line


def test_a_scheduler_whose_workers_lack_the_memory_is_refused_before_a_chunk_is_sent(tmp_path):
    quiet = {f"distributed.worker.memory.{k}": False for k in ("target", "spill", "pause", "terminate")}
    with (
        dask.config.set(quiet),
        distributed.LocalCluster(  # a 64-kiB worker, not paused for exceeding it
            n_workers=1,
            threads_per_worker=1,
            processes=False,
            protocol="tcp",
            dashboard_address=None,
            scheduler_kwargs=LOCAL,
            memory_limit="64 kiB",
        ) as small,
    ):
        out = tmp_path / "out"
        res = run("simulate", short_lab(tmp_path), "-o", out, "--trials", "5", "--scheduler", small.scheduler_address)
        assert "not even one trial fits" in one_line_refusal(res, "--trials", out)


# --------------------------------------------------------------------------------------------
# Bad input: one line naming the option, exit 2, nothing written
# --------------------------------------------------------------------------------------------


def test_an_unreachable_scheduler_is_one_line_after_the_timeout(tmp_path):
    out = tmp_path / "out"
    address = f"tcp://127.0.0.1:{unused_port()}"
    res = run(
        "simulate", short_lab(tmp_path), "-o", out, "--trials", "3", "--scheduler", address, env={TIMEOUT_ENV: "0.5"}
    )
    line = one_line_refusal(res, "--scheduler", out)
    assert f"no scheduler answered at {address} within 0.5 s" in line and TIMEOUT_ENV in line


class NotAScheduler:
    """A server on 127.0.0.1 that is not a dask scheduler; it stops when the test leaves it, or after 30 s.

    ``http``: an HTTP server (it waits for a request, as HTTP servers do); ``garbage``: it sends
    bytes that are not dask's framing on every connection; ``framed``: a plausible 8-byte length,
    then bytes that are no dask message; ``silent``: it accepts and says nothing.
    """

    LIFETIME = 30.0

    def __init__(self, kind):
        import http.server
        import threading

        self.kind, self.conns = kind, []
        if kind == "http":

            class Quiet(http.server.BaseHTTPRequestHandler):
                def log_message(self, *args):
                    pass

            self.http = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
            self.port = self.http.server_address[1]
            self.thread = threading.Thread(target=self.http.serve_forever, kwargs={"poll_interval": 0.05})
        else:
            self.http, self.sock = None, socket.socket()
            self.sock.bind(("127.0.0.1", 0))
            self.sock.listen(8)
            self.sock.settimeout(0.05)
            self.port = self.sock.getsockname()[1]
            self.thread = threading.Thread(target=self._serve)
        self.stop = threading.Event()
        self.timer = threading.Timer(self.LIFETIME, self.stop.set)

    def _serve(self):
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            self.conns.append(conn)
            if self.kind == "garbage":
                conn.sendall(bytes(range(256)) * 4)
            elif self.kind == "framed":
                conn.sendall((40).to_bytes(8, "little") + bytes(range(200, 240)))

    def __enter__(self):
        self.thread.start()
        self.timer.start()
        return f"tcp://127.0.0.1:{self.port}"

    def __exit__(self, *exc):
        self.stop.set()
        self.timer.cancel()
        if self.http is not None:
            self.http.shutdown()
            self.http.server_close()
        self.thread.join()
        for conn in self.conns:
            conn.close()
        if self.http is None:
            self.sock.close()


@pytest.mark.parametrize(
    "kind, says",
    [
        ("http", "sent no dask handshake within 1 s"),
        ("silent", "sent no dask handshake within 1 s"),
        ("garbage", "does not speak the dask protocol"),
        ("framed", "does not speak the dask protocol"),
    ],
)
def test_a_server_that_is_not_a_scheduler_is_one_line_within_the_wait(tmp_path, kind, says):
    """Whatever answers at the address, the command ends in one line within the stated wait (here 1 s)."""
    out = tmp_path / "out"
    path = short_lab(tmp_path)
    with NotAScheduler(kind) as address:
        try:
            done = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "micron_cov",
                    "simulate",
                    str(path),
                    "-o",
                    str(out),
                    "--trials",
                    "3",
                    "--scheduler",
                    address,
                ],
                capture_output=True,
                text=True,
                timeout=30,
                env={**os.environ, TIMEOUT_ENV: "1"},
            )
        except subprocess.TimeoutExpired:
            pytest.fail(f"still running 30 s after a 1-s wait for {kind} at {address}")
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and not done.stdout, done.stderr[-2000:]
    assert lines[0].startswith(f"micron-cov: error: --scheduler: {address} ") and says in lines[0], lines[0]
    assert "not a dask scheduler" in lines[0] and not out.exists()


@pytest.mark.slow
def test_a_scheduler_without_workers_is_one_line(tmp_path):
    with distributed.LocalCluster(
        n_workers=0, processes=False, protocol="tcp", dashboard_address=None, scheduler_kwargs=LOCAL
    ) as empty:
        out = tmp_path / "out"
        res = run(
            "simulate",
            short_lab(tmp_path),
            "-o",
            out,
            "--trials",
            "3",
            "--scheduler",
            empty.scheduler_address,
            env={TIMEOUT_ENV: "0.5"},
        )
        assert "has no worker" in one_line_refusal(res, "--scheduler", out)


@pytest.mark.parametrize(
    "address",
    [
        "",
        "tcp://",
        "http://host:8786",
        "host:port",
        "host:0",
        "host:70000",
        "tcp://host:8786/path",
        "-host",
        "inproc://x",
        "two words",
    ],
)
def test_a_malformed_address_is_one_line(tmp_path, address):
    out = tmp_path / "out"
    res = run("simulate", short_lab(tmp_path), "-o", out, "--trials", "3", "--scheduler", address)
    assert "--scheduler: expected" in one_line_refusal(res, "--scheduler", out)


def test_addresses_are_completed_with_scheme_and_port():
    assert parse_scheduler_address("node7") == "tcp://node7:8786"
    assert parse_scheduler_address(" 10.0.0.5:9000 ") == "tcp://10.0.0.5:9000"
    assert parse_scheduler_address("TLS://head.example.org") == "tls://head.example.org:8786"
    assert parse_scheduler_address("tcp://[::1]:8786") == "tcp://[::1]:8786"
    with pytest.raises(ClusterError, match="--scheduler"):
        parse_scheduler_address("ucx://node7:8786")


@pytest.mark.parametrize("workers", ["0", "-1", "two", "1.5", ""])
def test_workers_must_be_a_positive_integer(tmp_path, workers):
    out = tmp_path / "out"
    res = run("simulate", short_lab(tmp_path), "-o", out, "--trials", "3", "--workers", workers)
    assert "--workers: expected a positive integer" in one_line_refusal(res, "--workers", out)


def test_the_api_refuses_what_the_command_refuses():
    from micron_cov.mcsp.distributed import ensemble_cluster

    for kwargs, option in (
        ({"workers": 0}, "--workers: expected a positive integer"),
        ({"workers": 2, "scheduler": "node7"}, "--workers: not with --scheduler"),
        ({}, "--scheduler: give --scheduler ADDRESS or --workers N"),
        ({"scheduler": "http://node7"}, "--scheduler: expected one of the schemes"),
    ):
        with pytest.raises(ClusterError, match=option):
            with ensemble_cluster(FAST, 11, 10, **kwargs):
                pytest.fail("a cluster was made")


def test_workers_and_scheduler_together_are_one_line(tmp_path):
    out = tmp_path / "out"
    res = run(
        "simulate",
        short_lab(tmp_path),
        "-o",
        out,
        "--trials",
        "3",
        "--workers",
        "2",
        "--scheduler",
        "tcp://127.0.0.1:8786",
    )
    assert "not with --scheduler" in one_line_refusal(res, "--workers", out)


def test_a_cluster_for_one_trial_is_one_line(tmp_path):
    out = tmp_path / "out"
    res = run("simulate", short_lab(tmp_path), "-o", out, "--workers", "2")
    assert "only for an ensemble" in one_line_refusal(res, "--workers", out)


@pytest.mark.parametrize("text", ["0", "-3", "soon", "nan", "inf"])
def test_a_bad_timeout_is_one_line(tmp_path, text):
    out = tmp_path / "out"
    res = run(
        "simulate",
        short_lab(tmp_path),
        "-o",
        out,
        "--trials",
        "3",
        "--scheduler",
        "tcp://127.0.0.1:8786",
        env={TIMEOUT_ENV: text},
    )
    one_line_refusal(res, TIMEOUT_ENV, out)
    assert scheduler_timeout({TIMEOUT_ENV: " 2.5 "}) == 2.5 and scheduler_timeout({}) == 10.0


def test_workers_with_other_versions_are_refused(cluster):
    class OtherNumpy:  # what Client.run returns when a worker has another numpy
        def run(self, function):
            return {"tcp://10.0.0.9:4000": dict(function(), numpy="0.0.1")}  # function: prepare_worker

    with pytest.raises(ClusterError, match=r"worker tcp://10.0.0.9:4000 runs numpy 0.0.1 \(here .*\): results would"):
        check_worker_versions(OtherNumpy())
    check_worker_versions(cluster)  # the same process: the same versions
    assert set(software_versions()) == {"micron-cov", "numpy", "scipy"}


# --------------------------------------------------------------------------------------------
# Start-up
# --------------------------------------------------------------------------------------------


def test_the_command_line_does_not_import_dask_unless_asked():
    probe = (
        "import sys\nfrom micron_cov.cli import main\n"
        "try:\n    main(['simulate', '--help'])\nexcept SystemExit:\n    pass\n"
        "try:\n    main(['simulate', 'missing.yaml', '--trials', '3', '--scheduler', 'http://x'])\n"
        "except SystemExit:\n    pass\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert done.stdout.strip().splitlines()[-1] == "[]", done.stdout
    assert "--scheduler: expected" in done.stderr
