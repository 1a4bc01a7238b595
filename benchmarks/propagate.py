"""Benchmark: the laboratory run, and micron-cov's propagation loop against filterpy's.

Run from the repository root::

    python benchmarks/propagate.py

Prints

1. the wall time of ``micron-cov propagate scenarios/lab_anaheim.yaml``
   (start-up included; goal: under 1.5 s on a 2-core machine);
2. the propagation loop over the same Φ and Q_k, micron-cov's factored
   doubling propagation against ``filterpy.kalman.KalmanFilter.predict``, both
   timed in this one run (goal: micron-cov at least 3× faster; micron-cov's
   loop is its whole call minus a one-step call of the same scenario, which
   holds the set-up, Φ, Q_k and the PSD checks; the whole call is printed
   too), and how far
   the two RMS histories are apart (must be under 1e-12 relative) — for the
   12-h run and for a 30-day run, where plain ``P ← ΦPΦᵀ + Q`` in double
   precision starts to lose digits that the factored form keeps.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import single_thread  # noqa: F401  (one BLAS thread; before numpy)
from filterpy.kalman import KalmanFilter

from micron_cov import load_scenario
from micron_cov.analysis.propagate import propagate
from micron_cov.discretisation import discrete_noise
from micron_cov.engine.factored import initial_covariance
from micron_cov.engine.runner import Run

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"


def cli_wall_time(repeats=3):
    """Best wall time [s] of the whole command, start-up included."""
    exe = shutil.which("micron-cov")
    cmd = [exe] if exe else [sys.executable, "-c", "from micron_cov.cli import main; main()"]
    best = np.inf
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            t0 = time.perf_counter()
            subprocess.run(cmd + ["propagate", str(LAB), "-o", f"{tmp}/{i}", "-q"], check=True)
            best = min(best, time.perf_counter() - t0)
    return best


def filterpy_loop(scenario):
    """Variances from KalmanFilter.predict with the same Φ and Q_k, and the loop's time [s]."""
    run = Run(scenario)
    f, qc = run.segment_matrices(scenario.C_ML, 0.0)
    phi, qk = discrete_noise(f, qc, scenario.step)
    kf = KalmanFilter(dim_x=phi.shape[0], dim_z=1)
    kf.F, kf.Q = phi, qk
    kf.P = initial_covariance(run.model, scenario, run.p_raw, run.mvar)
    n = scenario.n_steps
    out = np.empty((n + 1, phi.shape[0]))
    out[0] = np.diag(kf.P)
    t0 = time.perf_counter()
    for k in range(n):
        kf.predict()
        out[k + 1] = np.diag(kf.P)
    return out, time.perf_counter() - t0


def extended_precision_reference(scenario):
    """The same P ← ΦPΦᵀ + Q_k loop in long double: which of the two double-precision results is nearer."""
    run = Run(scenario)
    f, qc = run.segment_matrices(scenario.C_ML, 0.0)
    phi, qk = (m.astype(np.longdouble) for m in discrete_noise(f, qc, scenario.step))
    p = initial_covariance(run.model, scenario, run.p_raw, run.mvar).astype(np.longdouble)
    out = [np.diag(p).astype(float)]
    for _ in range(scenario.n_steps):
        p = phi @ p @ phi.T + qk
        out.append(np.diag(p).astype(float))
    return np.array(out)


def relative_difference(a, b):
    scale = np.max(np.abs(b), axis=0)
    scale[scale == 0] = 1.0
    return float(np.max(np.abs(a - b) / scale))


def best_of(fn, repeats):
    best, value = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - t0)
    return value, best


def fixed_cost(scenario, repeats):
    """Time [s] of a one-step run of the same scenario: set-up, Φ and Q_k, the PSD checks, the result.

    Subtracting it from a whole call leaves what the loop over the steps costs.
    """
    one_step = replace(scenario, duration=scenario.step, output_step=None, events=())
    return best_of(lambda: propagate(one_step), repeats)[1]


def compare(label, scenario, repeats, reference=False):
    ours, t_total = best_of(lambda: propagate(scenario), repeats)
    t_fixed = fixed_cost(scenario, repeats)
    t_ours = t_total - t_fixed
    theirs, t_theirs = filterpy_loop(scenario)
    for _ in range(repeats - 1):
        t_theirs = min(t_theirs, filterpy_loop(scenario)[1])
    rel = relative_difference(ours.variance, theirs)
    steps = scenario.n_steps
    print(f"{label}: {steps} steps")
    print(
        f"  micron-cov propagate   {t_total * 1e3:9.2f} ms  the whole call; a one-step call (set-up, Φ, Q_k, "
        f"checks) takes {t_fixed * 1e3:.2f} ms"
    )
    print(
        f"  micron-cov loop        {t_ours * 1e3:9.2f} ms  ({t_ours / steps * 1e6:6.2f} µs/step: whole call minus one-step call)"
    )
    print(f"  filterpy predict loop  {t_theirs * 1e3:9.2f} ms  ({t_theirs / steps * 1e6:6.2f} µs/step, loop only)")
    print(
        f"  loop speed-up {t_theirs / t_ours:5.1f}x (goal >= 3x); whole call against filterpy's loop alone "
        f"{t_theirs / t_total:4.1f}x"
    )
    print(f"  largest variance difference {rel:.1e} of each state's peak")
    if reference:
        ref = extended_precision_reference(scenario)
        print(
            f"  against the long-double loop: micron-cov {relative_difference(ours.variance, ref):.1e}, "
            f"filterpy {relative_difference(theirs, ref):.1e}"
        )
    return t_theirs / t_ours, rel


def main():
    lab = load_scenario(LAB)
    wall = cli_wall_time()
    print(f"micron-cov propagate {LAB.relative_to(ROOT)}: {wall:.2f} s wall, start-up included (goal < 1.5 s)")
    compare("laboratory run, 12 hr at 60 s", lab, repeats=7, reference=True)
    compare("30 days at 60 s", replace(lab, duration=30 * 86400.0), repeats=2)


if __name__ == "__main__":
    main()
