"""The direct simulation (MCSP) against pyins' strapdown integrator on the 5-min turn.

pyins (github.com/nmayorov/pyins, an optional dependency of this benchmark only) integrates
the navigation equations with a numba-compiled loop. Both fly ``scenarios/turn_5min.yaml``
at 64 Hz (the MCSP at TLF = FLF = 64 Hz, SLF 16 Hz): pyins from error-free IMU increments of
the same true motion (``pyins.sim.generate_imu``, timed apart), the MCSP its truth, fast and
slow loops. Printed, side by side in one process: pyins' first call (numba compiles its
integrator) and its later ones; the MCSP's first call (numba imported, kernels loaded from the
cache, or compiled when it is cold) and its later ones; 1000 trials of the MCSP ensemble; the
ratios; the error-free position drift of each navigator over the turn (the agreement: both
integrate the same motion to within their algorithms' truncation errors); and where the ensemble's
time goes (the loops' kernel, the noise draws, the rest), beside what numpy takes to draw the same
number of normals: the floor of any path that draws each trial's noise as the numpy path does.

    PYTHONPATH=.:benchmarks python benchmarks/mcsp_vs_pyins.py [--trials 1000] [--cold]

``--cold`` first clears the kernels' cache (``micron_cov/mcsp/__pycache__/kernels.*.nb*``),
so the MCSP's first call compiles them.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import time
from pathlib import Path

import single_thread  # noqa: F401  (one BLAS thread; before numpy)

# isort: split
import numpy as np

from micron_cov import load_scenario
from micron_cov.mcsp import Rates, simulate, simulate_ensemble
from micron_cov.mcsp.errors import TrialErrors
from micron_cov.mcsp.simulate import motion_of

ROOT = Path(__file__).resolve().parents[1]
TURN = ROOT / "scenarios" / "turn_5min.yaml"
RATES = Rates(tlf=64.0, flf=64.0, slf=16.0)


def _pyins(motion):
    """(first call [s], later call [s], IMU generation [s], horizontal drift [m]) of pyins."""
    from pyins import sim, strapdown, transform

    t = np.arange(0.0, motion.duration + 1e-9, 1.0 / RATES.tlf)
    s = motion.state(t)
    lla = np.column_stack([np.degrees(s.latitude), np.degrees(s.longitude), s.altitude])
    rph = np.degrees(s.euler)
    start = time.perf_counter()
    trajectory, imu = sim.generate_imu(t, lla, rph, sensor_type="increment")  # velocity from lla (its WGS84)
    generate = time.perf_counter() - start
    increments = strapdown.compute_increments_from_imu(imu, "increment")
    times = []
    for _ in range(3):
        integrator = strapdown.Integrator(trajectory.iloc[0])
        start = time.perf_counter()
        result = integrator.integrate(increments)
        times.append(time.perf_counter() - start)
    ned = transform.compute_state_difference(result, trajectory)[["north", "east"]].to_numpy()
    return times[0], min(times[1:]), generate, float(np.hypot(*ned[-1]))


@contextlib.contextmanager
def _timed_parts():
    """Time the loops' kernel and the noise draws of the runs inside (seconds, and normals drawn)."""
    from micron_cov.mcsp import compiled

    parts = {"kernel": 0.0, "noise": 0.0, "normals": 0}
    load, block = compiled.kernels.load, compiled.NoiseSchedule.block

    def timed_load():
        advance, shared = load()

        def timed_advance(*args):
            start = time.perf_counter()
            advance(*args)
            parts["kernel"] += time.perf_counter() - start

        return timed_advance, shared

    def timed_block(schedule, n):
        start = time.perf_counter()
        out = block(schedule, n)
        parts["noise"] += time.perf_counter() - start
        parts["normals"] += (out.shape[1] - 1) * out[:, 0].size
        return out

    compiled.kernels.load, compiled.NoiseSchedule.block = timed_load, timed_block
    try:
        yield parts
    finally:
        compiled.kernels.load, compiled.NoiseSchedule.block = load, block


def _normal_cost():
    """Seconds numpy's Generator takes to draw one standard normal (best of three, 10⁷ draws)."""
    rng, out = np.random.default_rng(0), np.empty(10**7)
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        rng.standard_normal(out=out)
        best = min(best, time.perf_counter() - start)
    return best / out.size


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000, help="trials of the ensemble (default 1000)")
    parser.add_argument("--cold", action="store_true", help="clear the kernels' cache first")
    args = parser.parse_args()
    if args.cold:
        for path in (ROOT / "micron_cov" / "mcsp" / "__pycache__").glob("kernels.*.nb*"):
            path.unlink()
    sc = load_scenario(TURN)
    motion, _ = motion_of(sc)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"5-min turn at 64 Hz; load average {load:.1f} on {os.cpu_count()} cores; kernels cache {'cold' if args.cold else 'as found'}"
    )
    zero = TrialErrors()
    times = sc.output_times()
    start = time.perf_counter()
    ours = simulate(sc, zero, times, rates=RATES)
    first = time.perf_counter() - start
    later = []
    for _ in range(3):
        start = time.perf_counter()
        simulate(sc, zero, times, rates=RATES)
        later.append(time.perf_counter() - start)
    one = min(later)
    drift = float(np.hypot(*ours.errors[-1, 6:8]))
    try:
        p_first, p_one, p_gen, p_drift = _pyins(motion)
    except ImportError:
        print("pyins is not installed: pip install it from its source to compare (its numbers skipped)")
        p_first = p_one = p_gen = p_drift = float("nan")
    with _timed_parts() as parts:
        start = time.perf_counter()
        simulate_ensemble(sc, 1, args.trials, times, rates=RATES)
        many = time.perf_counter() - start
    floor = _normal_cost()
    print(f"pyins integrate:  first call {p_first:7.3f} s, later {p_one:7.3f} s   (generate_imu {p_gen:.3f} s)")
    print(f"MCSP simulate:    first call {first:7.3f} s, later {one:7.3f} s")
    print(f"MCSP {args.trials} trials: {many:7.2f} s = {many / args.trials * 1e3:.2f} ms per trial")
    print(
        f"ratios: one trial / pyins {one / p_one:.2f} (goal 2); first calls {first / p_first:.2f}; "
        f"{args.trials} trials / pyins {many / p_one:.0f} (goal 100 for 1000)"
    )
    print(f"error-free horizontal position drift over the turn: pyins {p_drift:.3g} m, MCSP {drift:.3g} m")
    normals = parts["normals"]
    print(
        f"where the {args.trials} trials' time goes: loops' kernel {parts['kernel']:.2f} s, noise draws "
        f"{parts['noise']:.2f} s ({normals / 1e6:.1f} M normals), the rest {many - parts['kernel'] - parts['noise']:.2f} s"
    )
    print(
        f"numpy draws a normal in {floor * 1e9:.1f} ns here: the draws alone cost at least "
        f"{normals * floor:.2f} s, against {100 * p_one:.2f} s for the whole run at 100x pyins"
    )


if __name__ == "__main__":
    main()
