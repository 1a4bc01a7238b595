"""Benchmark: the exact model along a moving vehicle, beside a plain expm loop, and its accuracy.

Run from the repository root::

    python benchmarks/moving.py [--quick]

Prints, for the 4-h flight with turns and climbs (60-s output step) and the
Trajectory-4a-like 200 deg/s rolls (31 s, 1-s output step) of
:mod:`micron_cov.validation.reference`, with every error source of the
laboratory scenario on:

1. the CPU time of ``micron_cov.propagate`` (model built fresh, best of 3) and
   its ratio to the goal (5 s for the flight, 1 s for the rolls);
2. the CPU time of a plain loop over the *same* substeps (the same Magnus
   exponent from two F(t) evaluations per substep, so the same accuracy):
   ``scipy.linalg.expm`` of the 70 × 70 Van Loan matrix and ``P ← Φ P Φᵀ + Q`` on
   the full 35-state P, and the speed-up of ``propagate`` over it;
3. both against a DOP853 solve of Ṗ = FP + PFᵀ + Q (rtol 1e-11, restarted at the
   segment boundaries): the largest RMS error of any state relative to its peak
   (skipped with ``--quick``).

Times are the process's CPU time (``time.process_time``, one BLAS thread), so that the
other processes of a shared machine do not enter them as they enter wall time; read
the ratios, which were measured side by side in one run, rather than the seconds.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import numpy as np
import single_thread  # noqa: F401,I001  (one BLAS thread; before numpy)
from scipy.linalg import expm

from micron_cov import load_scenario  # noqa: E402
from micron_cov.analysis.propagate import propagate  # noqa: E402
from micron_cov.engine.factored import markov_noise  # noqa: E402
from micron_cov.engine.runner import Run  # noqa: E402
from micron_cov.models.exact import MovingStep, magnus_generator  # noqa: E402
from micron_cov.validation.reference import REFERENCE_MOTIONS, ode_covariance  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"
CASES = (("flight", 60.0, 5.0), ("rolls", 1.0, 1.0))  # motion, output step [s], goal [s]
C1, C2 = 0.5 - np.sqrt(3.0) / 6.0, 0.5 + np.sqrt(3.0) / 6.0


def scenario(name, step):
    """The laboratory's instruments on a reference motion, case frame = body frame."""
    lab = load_scenario(LAB)
    motion = REFERENCE_MOTIONS[name]()
    return dataclasses.replace(
        lab,
        model="exact",
        trajectory=motion,
        earth=motion.earth,
        C_MB=np.eye(3),
        moving=True,
        duration=motion.duration,
        step=step,
    )


def best_of(fn, repeats=3):
    """Best CPU time [s] of ``fn()`` and its last result."""
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def plain_loop(sc, times):
    """RMS histories by the textbook loop on the substeps ``propagate`` takes; returns (rms, substeps)."""
    run = Run(sc)
    model = run.model
    p = run.initial().covariance()[0]
    qc = markov_noise(model.markov_map(None), run.mvar, run.beta)
    n = p.shape[0]
    grid = MovingStep(model)
    rows, taken = [np.sqrt(np.diag(p))], 0
    for a, b in zip(times[:-1], times[1:]):
        for t0, t1 in grid.pieces(a, b - a):
            k = grid.substeps(t0, t1)
            h = (t1 - t0) / k
            for j in range(k):
                s = t0 + j * h
                omega = magnus_generator(model.dynamics(None, s + C1 * h), model.dynamics(None, s + C2 * h), h)
                big = np.zeros((2 * n, 2 * n))
                big[:n, :n], big[:n, n:], big[n:, n:] = omega, qc * h, -omega.T
                e = expm(big)
                phi = e[:n, :n]
                p = phi @ p @ phi.T + e[:n, n:] @ phi.T
                p = 0.5 * (p + p.T)
            taken += k
        rows.append(np.sqrt(np.maximum(np.diag(p), 0.0)))
    return np.array(rows), taken


def reference(sc, times, rms_scale):
    """RMS histories from DOP853 of the Riccati equation."""
    run = Run(sc)
    p0 = run.initial().covariance()[0]
    qc = markov_noise(run.model.markov_map(None), run.mvar, run.beta)
    p = ode_covariance(
        lambda t: run.model.dynamics(None, t),
        p0,
        qc,
        times,
        rms_scale,
        rtol=1e-11,
        breaks=getattr(sc.trajectory, "boundaries", ()),
    )
    return np.sqrt(np.maximum(np.einsum("kii->ki", p), 0.0))


def relative_error(rms, ref):
    """Largest |RMS − reference| of any state relative to its peak."""
    peak = np.max(ref, axis=0)
    return float(np.max(np.abs(rms - ref) / np.where(peak > 0, peak, 1.0)))


def main(quick=False):
    """Print the table of the module docstring."""
    print("CPU seconds of this process on a shared, loaded machine: compare the ratios, measured side by side")
    for name, step, goal in CASES:
        sc = scenario(name, step)
        t_ours, res = best_of(lambda: propagate(sc))
        t0 = time.process_time()
        plain, taken = plain_loop(sc, res.times)
        t_plain = time.process_time() - t0
        print(f"{name:7s} {sc.duration:7.0f} s, output step {step:g} s, {taken} Magnus substeps")
        print(f"  propagate   {t_ours:7.3f} s   (goal {goal:g} s: {t_ours / goal:5.2f} of it)")
        print(f"  plain loop  {t_plain:7.3f} s   propagate is {t_plain / t_ours:5.1f}x faster")
        print(f"  propagate vs plain loop: {relative_error(res.rms, plain):.1e} of peak")
        if not quick:
            ref = reference(sc, res.times, np.max(res.rms, axis=0) + 1e-30)
            print(
                f"  vs DOP853: propagate {relative_error(res.rms, ref):.1e}, plain loop "
                f"{relative_error(plain, ref):.1e} of peak"
            )


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])
