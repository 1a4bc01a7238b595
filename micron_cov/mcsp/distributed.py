"""Ensembles flown on a dask.distributed cluster (docs/mcsp.md, "Running on a cluster").

The chunks of trials of :func:`micron_cov.mcsp.simulate_ensemble` are independent: each is
:func:`micron_cov.mcsp.ensemble.fly_chunk` of the scenario, the seed and a range of trial
indices, and trial i draws from its own seeded streams. :class:`DaskRunner` submits them to a
cluster and hands their signed errors back in chunk order; the sums of squares are added in
this process, trial by trial in trial order, exactly as a run in one process adds them, so the
RMS is bit-identical whatever the chunking and however many workers flew it.

dask is imported only inside these functions: the command line does not load it unless
``--scheduler`` or ``--workers`` is given.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
from dataclasses import dataclass

import numpy
import scipy
import scipy.signal  # noqa: F401 (the Markov processes' filter)

from .. import __version__
from ..errors import MicronCovError, ResourceError, shorten
from ..resources import available_memory, check_local_workers, format_bytes
from . import ensemble  # noqa: F401
from .ensemble import fly_chunk
from .sizing import DEFAULT_CHUNK_BYTES, trial_bytes

__all__ = [
    "ClusterError",
    "ClusterPlan",
    "DaskRunner",
    "parse_scheduler_address",
    "scheduler_timeout",
    "software_versions",
    "prepare_worker",
    "check_worker_versions",
    "worker_chunk",
    "ensemble_cluster",
    "TIMEOUT_ENV",
    "DEFAULT_TIMEOUT",
    "DEFAULT_PORT",
    "WORKER_MEMORY_FRACTION",
    "CHUNKS_PER_THREAD",
    "LOCAL_SCHEDULER_OPTIONS",
    "check_speaks_dask",
    "MAX_HANDSHAKE_BYTES",
]

#: Environment variable: seconds to wait for the scheduler (and for its first worker).
TIMEOUT_ENV = "MICRON_COV_SCHEDULER_TIMEOUT"
#: Seconds to wait for the scheduler when :data:`TIMEOUT_ENV` is not set [s].
DEFAULT_TIMEOUT = 10.0
#: The scheduler's port when an address names none (``dask scheduler``'s default).
DEFAULT_PORT = 8786
#: Share of a worker's memory limit its chunks may take (dask spills at 60 %, pauses at 80 %).
WORKER_MEMORY_FRACTION = 0.5
#: Chunks per worker thread an ensemble is cut into, memory allowing. A chunk costs a fixed part (its
#: loop steps are driven from Python whatever its trials: about one lone trial) plus a small part per
#: trial, so one chunk a thread pays the fixed part once per thread and finishes soonest.
CHUNKS_PER_THREAD = 1

#: Scheduler options of a local cluster: no dashboard, and its HTTP routes (health, metrics) on a free
#: loopback port, not on 8787 (which another cluster on the machine may hold: dask then warns).
LOCAL_SCHEDULER_OPTIONS = {"dashboard": False, "dashboard_address": "127.0.0.1:0"}

_SCHEMES = ("tcp", "tls", "ws", "wss")
_ADDRESS = re.compile(
    r"^(?:(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*)://)?"
    r"(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9])?)"
    r"(?::(?P<port>[0-9]{1,5}))?$"
)
_EXAMPLE = "an address such as tcp://host:8786 or host:8786"


class ClusterError(MicronCovError, RuntimeError):
    """The cluster named by ``--scheduler`` (or started by ``--workers``) cannot fly the ensemble."""


#: Longest host name and label a resolver takes (RFC 1035) [characters].
MAX_HOST, MAX_LABEL = 253, 63


def parse_scheduler_address(text):
    """The scheduler address of ``--scheduler``, checked and completed.

    Parameters
    ----------
    text : str
        ``[tcp|tls|ws|wss://]HOST[:PORT]``; HOST a name, an IPv4 address or ``[IPv6]``.

    Returns
    -------
    str
        ``SCHEME://HOST:PORT`` (scheme tcp and port :data:`DEFAULT_PORT` when not given).

    Raises
    ------
    ClusterError
        Naming ``--scheduler`` and what was expected.
    """
    raw = str(text).strip()
    match = _ADDRESS.match(raw)
    if match is None:
        raise ClusterError(f"--scheduler: expected {_EXAMPLE}, got {shorten(repr(str(text)))}")
    scheme = (match["scheme"] or "tcp").lower()
    if scheme not in _SCHEMES:
        raise ClusterError(
            f"--scheduler: expected one of the schemes {', '.join(s + '://' for s in _SCHEMES)}, "
            f"got {shorten(repr(scheme + '://'))} in {shorten(repr(raw))}"
        )
    port = DEFAULT_PORT if match["port"] is None else int(match["port"])
    if not 1 <= port <= 65535:
        raise ClusterError(f"--scheduler: expected a port from 1 to 65535, got {port} in {shorten(repr(raw))}")
    host = match["host"].strip("[]")
    if len(host) > MAX_HOST or any(len(label) > MAX_LABEL for label in host.split(".")):
        raise ClusterError(
            f"--scheduler: expected a host name of at most {MAX_HOST} characters, each label at most "
            f"{MAX_LABEL} (RFC 1035), got {shorten(repr(match['host']))}"
        )
    return f"{scheme}://{match['host']}:{port}"


def scheduler_timeout(environ=None):
    """Seconds to wait for the scheduler: :data:`TIMEOUT_ENV`, else :data:`DEFAULT_TIMEOUT`.

    Parameters
    ----------
    environ : mapping, optional
        The environment; default ``os.environ``.

    Returns
    -------
    float [s]
        A positive, finite timeout.

    Raises
    ------
    ClusterError
        When the variable is set to anything but a positive number of seconds.
    """
    environ = os.environ if environ is None else environ
    text = environ.get(TIMEOUT_ENV, "").strip()
    if not text:
        return DEFAULT_TIMEOUT
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ClusterError(f"{TIMEOUT_ENV}: expected a positive number of seconds, got {shorten(repr(text))}")
    return value


def software_versions():
    """What must agree between this process and every worker for bit-identical results.

    Returns
    -------
    dict
        Versions of micron-cov, numpy and scipy.
    """
    return {"micron-cov": __version__, "numpy": numpy.__version__, "scipy": scipy.__version__}


def worker_chunk(rates, n_times, trials, workers):
    """Trials per chunk on a cluster: what the smallest worker's threads hold, cut for balance.

    Parameters
    ----------
    rates : Rates
        Loop frequencies.
    n_times : int
        Output times.
    trials : int
        N.
    workers : sequence of tuple
        ``(name, nthreads, memory_limit [bytes])`` of each worker (memory limit 0 or None: none).

    Returns
    -------
    int
        At most what :data:`WORKER_MEMORY_FRACTION` of the smallest worker's limit holds per thread
        (a worker runs one chunk per thread) and :data:`DEFAULT_CHUNK_BYTES`; at most
        N / (:data:`CHUNKS_PER_THREAD` × threads), rounded up; at least 1.

    Raises
    ------
    ResourceError
        Before anything is submitted, when not even one trial fits in a worker's thread.
    """
    per_trial = trial_bytes(rates) + 72 * int(n_times)
    threads = sum(max(1, int(n)) for _, n, _ in workers)
    fit = DEFAULT_CHUNK_BYTES // per_trial
    for name, nthreads, limit in workers:
        if not limit:
            continue
        share = WORKER_MEMORY_FRACTION * float(limit) / max(1, int(nthreads))
        if share < per_trial:
            raise ResourceError(
                f"--trials: one trial needs {format_bytes(per_trial)} in a worker, and worker {shorten(str(name))} "
                f"offers {format_bytes(share)} a thread ({WORKER_MEMORY_FRACTION:.0%} of its memory limit "
                f"{format_bytes(limit)} over {nthreads} threads): not even one trial fits; give the workers more "
                f"memory, or shorten the output grid, or lower the loop frequencies"
            )
        fit = min(fit, int(share // per_trial))
    balance = -(-int(trials) // (CHUNKS_PER_THREAD * max(1, threads)))
    return int(max(1, min(fit, balance, trials)))


class DaskRunner:
    """Fly an ensemble's chunks on a dask.distributed cluster (the ``runner`` of :func:`simulate_ensemble`).

    The scenario travels to every worker once (``Client.scatter``); each chunk is one task
    :func:`micron_cov.mcsp.ensemble.fly_chunk` ``(scenario, seed, start, stop, times, …)``
    and returns its trials' signed errors, shape (stop − start, n, 9). Results are taken in
    chunk order; a chunk's result is released as soon as it has been taken.

    Parameters
    ----------
    client : distributed.Client
        A connected client.
    """

    def __init__(self, client):
        self.client = client

    def __call__(self, scenario, seed, chunks, times, rates, redundant_axis_gain, noise):
        """Submit every chunk and yield their errors in chunk order.

        Parameters
        ----------
        scenario : Scenario
            The scenario.
        seed : int
            The ensemble's seed.
        chunks : sequence of tuple of int
            ``(start, stop)`` of each chunk.
        times : ndarray, shape (n,) [s]
            Output times.
        rates : Rates
            Loop frequencies.
        redundant_axis_gain : float or None
            k_c of Eq. (C-3).
        noise : bool
            Drive the Markov processes with seeded noise.

        Yields
        ------
        ndarray, shape (stop − start, n, 9) [rad, m/s, m]
            Each chunk's signed errors.
        """
        from distributed import CancelledError, KilledWorker

        shared = self.client.scatter(scenario, broadcast=True, hash=False)
        futures = [
            self.client.submit(
                fly_chunk, shared, seed, start, stop, times, rates, redundant_axis_gain, noise, pure=False
            )
            for start, stop in chunks
        ]
        try:
            for i, (start, stop) in enumerate(chunks):
                future, futures[i] = futures[i], None
                try:
                    result = future.result()
                except (KilledWorker, CancelledError) as exc:
                    raise ClusterError(
                        f"--trials: the chunk of trials {start}-{stop - 1} was lost on the cluster "
                        f"({shorten(type(exc).__name__ + ': ' + str(exc))}); a worker may have "
                        f"run out of memory (see its log)"
                    ) from None
                del future
                yield result
        finally:
            pending = [f for f in futures if f is not None]
            if pending:
                self.client.cancel(pending)
            del shared


@dataclass
class ClusterPlan:
    """Where an ensemble flies: a runner for :func:`simulate_ensemble` and the chunk sized for it.

    Parameters
    ----------
    runner : DaskRunner
        The runner.
    chunk : int
        Trials per chunk.
    address : str
        The scheduler's address.
    workers : int
        Workers of the cluster.
    threads : int
        Worker threads of the cluster.
    """

    runner: DaskRunner
    chunk: int
    address: str
    workers: int
    threads: int


@contextlib.contextmanager
def ensemble_cluster(rates, n_times, trials, scheduler=None, workers=None, timeout=None, available=None):
    """Connect to a cluster (or start a local one), check it can fly the ensemble, close it after.

    Everything that can be refused is refused before the first chunk is submitted: the address
    (:func:`parse_scheduler_address`), the memory of a worker (:func:`worker_chunk`; for
    ``workers`` before the local cluster starts), a scheduler that does not answer within
    ``timeout``, one without workers, workers whose :func:`software_versions` differ from this
    process's.

    Parameters
    ----------
    rates : Rates
        Loop frequencies.
    n_times : int
        Output times.
    trials : int
        N.
    scheduler : str, optional
        ``--scheduler ADDRESS`` of a running ``dask scheduler``.
    workers : int, optional
        ``--workers N``: start a ``LocalCluster`` of N single-threaded worker processes, each
        with 1/N of the available memory (:func:`micron_cov.resources.available_memory`).
    timeout : float, optional [s]
        Wait for the scheduler and its first worker; default :func:`scheduler_timeout`.
    available : int, optional
        Memory [bytes] of this machine for ``workers``; default the available memory.

    Yields
    ------
    ClusterPlan
        The runner, the chunk, the address and the cluster's size.

    Raises
    ------
    ClusterError
        For a malformed or unreachable address, a cluster without workers, or workers that run
        other versions.
    ResourceError
        When not even one trial fits in a worker's memory.
    """
    if scheduler is not None and workers is not None:
        raise ClusterError("--workers: not with --scheduler (the cluster at the scheduler has its own workers)")
    if scheduler is None and workers is None:
        raise ClusterError("--scheduler: give --scheduler ADDRESS or --workers N to run on a cluster")
    if workers is not None and (int(workers) != workers or workers < 1):
        raise ClusterError(f"--workers: expected a positive integer, got {shorten(repr(workers))}")
    timeout = scheduler_timeout() if timeout is None else float(timeout)
    with contextlib.ExitStack() as stack:
        if workers is not None:
            client = stack.enter_context(_local_cluster(rates, n_times, trials, int(workers), available))
        else:
            client = stack.enter_context(_remote_client(parse_scheduler_address(scheduler), timeout))
        info = _worker_info(client)
        chunk = worker_chunk(rates, n_times, trials, info)
        check_worker_versions(client)
        yield ClusterPlan(
            DaskRunner(client),
            chunk,
            client.scheduler_info(n_workers=0)["address"],
            len(info),
            sum(n for _, n, _ in info),
        )


#: Largest first message accepted from a peer as a dask handshake [bytes] (a scheduler's is about 60).
MAX_HANDSHAKE_BYTES = 1 << 16


def check_speaks_dask(address, timeout):
    """Refuse, within ``timeout``, a peer at a ``tcp://`` address that does not open with a dask handshake.

    A dask scheduler writes its handshake (an 8-byte length, then the frames of a small mapping
    holding ``python`` and ``compression``) as soon as a connection is accepted. Anything else
    that answers at the address — an HTTP server (which waits for a request), a server that
    says nothing, one that sends other bytes — is refused here, before a dask client is made
    (which could wait past the timeout, or try to allocate what a garbage length says). Other
    schemes (tls, ws, wss) are left to the client.

    Parameters
    ----------
    address : str
        ``SCHEME://HOST:PORT`` (:func:`parse_scheduler_address`).
    timeout : float [s]
        The whole wait: connecting, and reading the handshake.

    Raises
    ------
    ClusterError
        Naming ``--scheduler``, the address and what answered (nothing, silence, other bytes).
    """
    import socket
    import struct
    import time

    scheme, rest = address.split("://", 1)
    if scheme != "tcp":
        return
    host, port = rest.rsplit(":", 1)
    host = host[1:-1] if host.startswith("[") else host
    deadline = time.monotonic() + timeout
    wait = f"within {timeout:g} s ({TIMEOUT_ENV} sets the wait)"
    try:
        sock = socket.create_connection((host, int(port)), timeout=timeout)
    except (OSError, UnicodeError):  # refused, unreachable, unresolvable (a name IDNA cannot encode)
        raise ClusterError(f"--scheduler: no scheduler answered at {shorten(address)} {wait}") from None
    with sock:

        def read(n):
            data = b""
            while len(data) < n:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError
                sock.settimeout(left)
                part = sock.recv(n - len(data))
                if not part:
                    raise ConnectionError
                data += part
            return data

        head = b""
        try:
            head = read(8)
            (size,) = struct.unpack("Q", head)
            if not 0 < size <= MAX_HANDSHAKE_BYTES:
                raise ValueError
            body = read(size)
            message = _handshake(body)
        except TimeoutError:
            raise ClusterError(
                f"--scheduler: {address} accepted the connection but sent no dask handshake "
                f"{wait}: not a dask scheduler"
            ) from None
        except OSError:  # closed or reset
            raise ClusterError(
                f"--scheduler: {address} closed the connection without a dask handshake: not a dask scheduler"
            ) from None
        except ValueError:
            raise ClusterError(
                f"--scheduler: {address} does not speak the dask protocol (it sent "
                f"{shorten(repr(head), 40)}…): not a dask scheduler"
            ) from None
    if not (isinstance(message, dict) and "python" in message and "compression" in message):
        raise ClusterError(
            f"--scheduler: {address} does not speak the dask protocol (its first message is not "
            f"a dask handshake): not a dask scheduler"
        )


def _handshake(body):
    """The message of a dask handshake's frames; ValueError for anything else."""
    from distributed.protocol import loads
    from distributed.protocol.utils import unpack_frames

    try:
        return loads(unpack_frames(body))
    except Exception:  # noqa: BLE001 (whatever garbage makes the decoder raise)
        raise ValueError("not a dask message") from None


@contextlib.contextmanager
def _remote_client(address, timeout):
    from distributed import Client

    check_speaks_dask(address, timeout)
    try:
        client = Client(address, timeout=timeout, set_as_default=False)
    except Exception:  # noqa: BLE001 (whatever a peer that passed the handshake still makes the client raise)
        raise ClusterError(
            f"--scheduler: no scheduler answered at {address} within {timeout:g} s ({TIMEOUT_ENV} sets the wait)"
        ) from None
    try:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except (OSError, TimeoutError):
            raise ClusterError(
                f"--scheduler: the scheduler at {address} has no worker after {timeout:g} s "
                f"(start some: dask worker {address})"
            ) from None
        yield client
    finally:
        client.close()


@contextlib.contextmanager
def _local_cluster(rates, n_times, trials, workers, available):
    memory = (available_memory() if available is None else int(available)) // workers
    worker_chunk(rates, n_times, trials, [(f"{i + 1} of {workers}", 1, memory) for i in range(workers)])
    check_local_workers(workers, available)  # the cores and each worker process's own memory
    import logging
    import signal

    from distributed import Client, LocalCluster

    # dask's own warnings (a cancelled chunk, a nanny killing a busy worker) are not the user's business:
    # what fails is reported by this command in one line; errors still print
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        scheduler_kwargs=dict(LOCAL_SCHEDULER_OPTIONS),
        memory_limit=memory,
        silence_logs=logging.ERROR,
    )
    pids = {}
    try:
        client = Client(cluster, set_as_default=False)
        try:
            client.wait_for_workers(workers)
            pids = client.run(os.getpid)
            yield client
        except KeyboardInterrupt:  # Ctrl-C, SIGTERM, SIGHUP: the workers hold nothing to keep; end them now
            logging.getLogger("distributed").setLevel(logging.CRITICAL)  # their scattered scenario is lost: wanted
            for pid in pids.values():  # (closing would wait for the chunks they are flying, then kill them)
                with contextlib.suppress(OSError):
                    os.kill(pid, signal.SIGKILL)
            raise
        finally:
            client.close()
    finally:
        cluster.close()


def _worker_info(client):
    workers = client.scheduler_info(n_workers=-1)["workers"]
    return [(name, int(w.get("nthreads", 1)), w.get("memory_limit")) for name, w in sorted(workers.items())]


def prepare_worker():
    """Load on a worker what a chunk needs (so the first chunk does not pay the imports); its versions.

    Returns
    -------
    dict
        :func:`software_versions` of the worker.
    """
    return software_versions()


def check_worker_versions(client):
    """Refuse workers whose :func:`software_versions` differ from this process's.

    Each worker runs :func:`prepare_worker` (and so has loaded what a chunk needs).

    Parameters
    ----------
    client : distributed.Client
        A connected client (its ``run`` calls a function on every worker).

    Raises
    ------
    ClusterError
        Naming the worker and the versions that differ, or saying the workers cannot import micron-cov.
    """
    here = software_versions()
    try:
        there = client.run(prepare_worker)
    except Exception as exc:  # noqa: BLE001 (a worker that cannot import micron-cov, whatever it raises)
        raise ClusterError(
            f"--scheduler: the workers cannot run micron-cov {here['micron-cov']} "
            f"({shorten(type(exc).__name__ + ': ' + str(exc))}); install it on every worker"
        ) from None
    for name, versions in sorted(there.items()):
        differ = [f"{k} {versions.get(k)} (here {v})" for k, v in here.items() if versions.get(k) != v]
        if differ:
            raise ClusterError(
                f"--scheduler: worker {shorten(name)} runs {', '.join(differ)}: results would not be "
                f"bit-identical to a run here; install the same versions on every worker"
            )
