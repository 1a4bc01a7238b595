"""Side by side: an MCSP ensemble in one process and on a local dask cluster of 2 workers.

The scenario is ``scenarios/turn_5min.yaml`` at FLF 64 Hz, SLF 16 Hz, TLF 64 Hz, N trials
(default 1000). One round flies the ensemble in this process (:func:`micron_cov.mcsp.simulate_ensemble`,
its default memory-bounded chunk), then on a ``LocalCluster`` of W single-threaded worker
processes (what ``micron-cov simulate --workers W`` starts, in its smaller chunks; the
cluster's start-up is timed apart), then in this process in the cluster's chunks (to tell the
chunk's cost from the parallel gain); checks the three RMS arrays are bit-identical and prints
the ratios of the wall times.
Rounds alternate the two, so a loaded machine slows both alike; the ratio, not the seconds, is
the result, and it cannot exceed the number of cores the workers really get.

    PYTHONPATH=. python benchmarks/mcsp_dask.py [--trials N] [--workers W] [--rounds R]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np
import single_thread  # noqa: F401  (one BLAS thread; before numpy)

from micron_cov import load_scenario
from micron_cov.mcsp import Rates, simulate_ensemble
from micron_cov.mcsp.distributed import ensemble_cluster

ROOT = Path(__file__).resolve().parents[1]
TURN = ROOT / "scenarios" / "turn_5min.yaml"
RATES = Rates(tlf=64.0, flf=64.0, slf=16.0)


def one_round(sc, times, trials, workers):
    """Wall times [s] of (serial, serial in the cluster's chunks, cluster start-up, on the cluster),
    whether the three RMS agree bit for bit, and the two chunks."""
    start = time.perf_counter()
    serial = simulate_ensemble(sc, 1, trials, times, rates=RATES)
    t_serial = time.perf_counter() - start
    start = time.perf_counter()
    with ensemble_cluster(RATES, times.size, trials, workers=workers) as plan:
        t_start = time.perf_counter() - start
        start = time.perf_counter()
        flown = simulate_ensemble(sc, 1, trials, times, rates=RATES, chunk=plan.chunk, runner=plan.runner)
        t_cluster = time.perf_counter() - start
    start = time.perf_counter()
    small = simulate_ensemble(sc, 1, trials, times, rates=RATES, chunk=plan.chunk)
    t_small = time.perf_counter() - start
    same = np.array_equal(serial.rms, flown.rms) and np.array_equal(small.rms, flown.rms)
    return t_serial, t_small, t_start, t_cluster, same, serial.chunk, flown.chunk


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000, help="trials of each ensemble (default 1000)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes of the local cluster (default 2)")
    parser.add_argument("--rounds", type=int, default=1, help="alternating rounds (default 1)")
    args = parser.parse_args()
    sc = load_scenario(TURN)
    times = sc.output_times()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"scenario {sc.name}: {times[-1]:g} s, TLF {RATES.tlf:g} Hz, FLF {RATES.flf:g} Hz, SLF {RATES.slf:g} Hz; "
        f"{args.trials} trials; load average {load:.1f} on {os.cpu_count()} cores "
        f"(timings on a loaded machine are pessimistic)"
    )
    rounds = [one_round(sc, times, args.trials, args.workers) for _ in range(args.rounds)]
    serial, small, start, cluster = (statistics.median(r[i] for r in rounds) for i in range(4))
    same = all(r[4] for r in rounds)
    print(f"one process:            {serial:7.2f} s  ({rounds[0][5]} trials a chunk)")
    print(f"one process:            {small:7.2f} s  ({rounds[0][6]} trials a chunk, the cluster's)")
    print(
        f"{args.workers} workers (local):      {cluster:7.2f} s  ({rounds[0][6]} trials a chunk; "
        f"cluster start-up {start:.2f} s more)"
    )
    print(
        f"ratio one process / {args.workers} workers: {serial / cluster:.2f} (with start-up "
        f"{serial / (cluster + start):.2f}; in the same chunks {small / cluster:.2f}); "
        f"RMS bit-identical (all three): {'yes' if same else 'NO'}"
    )
    print(f"load average after: {os.getloadavg()[0] if hasattr(os, 'getloadavg') else float('nan'):.1f}")


if __name__ == "__main__":
    main()
