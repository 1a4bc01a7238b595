"""Cost of the direct simulation (MCSP): one trial and an ensemble of the 5-min turn.

The scenario is ``scenarios/turn_5min.yaml`` at FLF 64 Hz, SLF 16 Hz, TLF 64 Hz (the MICRON
rates). Times one trial (:func:`micron_cov.mcsp.simulate`, goal under 2 s), one trial of
vibration case 1 (``scenarios/vibration_case_1.yaml``: 30 s at TLF 256 Hz, goal under 2 s) and N trials
vectorised over trials (:func:`micron_cov.mcsp.simulate_ensemble`, default chunk), reports
trials per second and the time 1000 trials would take (goal under 60 s), and the load
average of the machine, since the numbers mean little on a loaded machine. ``--table C1,C2,…``
also times the ensemble at each chunk size (the table the default chunk was chosen from).

    PYTHONPATH=.:benchmarks python benchmarks/mcsp.py [--trials N] [--chunk C] [--table C1,C2,...]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import single_thread  # noqa: F401  (one BLAS thread; before numpy)

from micron_cov import load_scenario
from micron_cov.mcsp import Rates, draw_errors, simulate, simulate_ensemble
from micron_cov.scenario.loader import SIMULATION, simulation_rates
from micron_cov.scenario.schema import walk

ROOT = Path(__file__).resolve().parents[1]
TURN = ROOT / "scenarios" / "turn_5min.yaml"
VIBRATION = ROOT / "scenarios" / "vibration_case_1.yaml"  # 120 Hz, 0.1 g, 30 s at TLF 256 Hz (Table 2.3-1)
RATES = Rates(tlf=64.0, flf=64.0, slf=16.0)
ONE_TRIAL_GOAL = 2.0  # [s]
THOUSAND_GOAL = 60.0  # [s] for 1000 trials


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=500, help="trials of the ensemble run (default 500)")
    parser.add_argument("--chunk", type=int, default=None, help="trials per chunk (default: memory-bounded)")
    parser.add_argument("--table", default=None, help="comma-separated chunk sizes to time N trials at")
    args = parser.parse_args()
    sc = load_scenario(TURN)
    times = sc.output_times()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"scenario {sc.name}: {times[-1]:g} s, TLF {RATES.tlf:g} Hz, FLF {RATES.flf:g} Hz, SLF {RATES.slf:g} Hz; "
        f"load average {load:.1f} on {os.cpu_count()} cores (timings on a loaded machine are pessimistic)"
    )
    start = time.perf_counter()
    simulate(sc, draw_errors(sc, 1), times, rates=RATES)
    one = time.perf_counter() - start
    print(f"one trial:      {one:7.2f} s   goal < {ONE_TRIAL_GOAL:g} s: {'met' if one < ONE_TRIAL_GOAL else 'NOT met'}")
    vib = load_scenario(VIBRATION)
    vib_rates = Rates(**simulation_rates(walk(vib.document.get("simulation", {}), SIMULATION, "simulation")))
    start = time.perf_counter()
    simulate(vib, draw_errors(vib, 1), vib.output_times(), rates=vib_rates)
    one_vib = time.perf_counter() - start
    print(
        f"vibration case 1 ({vib.output_times()[-1]:g} s at TLF {vib_rates.tlf:g} Hz), one trial: {one_vib:7.2f} s   "
        f"goal < {ONE_TRIAL_GOAL:g} s: {'met' if one_vib < ONE_TRIAL_GOAL else 'NOT met'}"
    )
    start = time.perf_counter()
    ens = simulate_ensemble(sc, 1, args.trials, times, rates=RATES, chunk=args.chunk)
    many = time.perf_counter() - start
    rate = args.trials / many
    thousand = 1000.0 / rate
    print(
        f"{args.trials} trials:    {many:7.2f} s   ({ens.chunk} per chunk) = {rate:.3g} trials/s, "
        f"{many / args.trials * 1e3:.1f} ms per trial ({one / (many / args.trials):.1f}x one trial alone)"
    )
    print(
        f"1000 trials:    {thousand:7.1f} s (extrapolated)   goal < {THOUSAND_GOAL:g} s: "
        f"{'met' if thousand < THOUSAND_GOAL else 'NOT met'}"
    )
    for chunk in [int(c) for c in args.table.split(",")] if args.table else []:
        start = time.perf_counter()
        simulate_ensemble(sc, 1, args.trials, times, rates=RATES, chunk=chunk)
        many = time.perf_counter() - start
        print(
            f"chunk {chunk:5d}:    {many:7.2f} s = {many / args.trials * 1e3:.1f} ms per trial, "
            f"1000 trials {1000.0 * many / args.trials:.1f} s (load average {os.getloadavg()[0]:.1f})"
        )


if __name__ == "__main__":
    main()
