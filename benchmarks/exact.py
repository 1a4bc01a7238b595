"""Benchmark: the exact model's 12-h laboratory run, beside micron45's, and its accuracy.

Run from the repository root::

    python benchmarks/exact.py

Prints

1. the wall time of ``propagate(lab, model="exact")`` (model built fresh each
   time, so the closed-form harmonic transition is included) and of the same
   run of micron45, best of 5, and the exact run's ratio to the goal of 3 s;
   the same for the command ``micron-cov propagate --model exact`` with
   start-up;
2. accuracy against a DOP853 solve (rtol 1e-12) of Ṗ = FP + PFᵀ + Q over the
   12 h: the largest error of each navigation RMS history relative to its
   peak, for the harmonic transition (default) and for the Magnus step with
   1, 2 and 4 substeps per 60-s step, with their wall times.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import single_thread  # noqa: F401,I001  (one BLAS thread; before numpy)

from micron_cov import load_scenario  # noqa: E402
from micron_cov.analysis.propagate import propagate  # noqa: E402
from micron_cov.engine.factored import initial_covariance, markov_noise  # noqa: E402
from micron_cov.engine.runner import Run  # noqa: E402
from micron_cov.models.exact import Exact  # noqa: E402
from micron_cov.states import N_NAV, NAV_STATES  # noqa: E402
from micron_cov.validation.reference import ode_covariance  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"
GOAL = 3.0  # [s] the exact 12-h lab run, 60-s output step, 2-core machine


def best_of(fn, repeats=5):
    """Best wall time [s] of ``fn()`` and its last result."""
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def cli_wall_time(path, repeats=3):
    """Best wall time [s] of ``micron-cov propagate FILE --model exact``, start-up included."""
    exe = shutil.which("micron-cov")
    cmd = [exe] if exe else [sys.executable, "-c", "from micron_cov.cli import main; main()"]
    best = np.inf
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.run(
                cmd + ["propagate", str(path), "--model", "exact", "-q", "-o", tmp],
                check=True,
                env=dict(os.environ, PYTHONPATH=str(ROOT)),
            )
            best = min(best, time.perf_counter() - t0)
    return best


def ode_reference(sc, result):
    """Navigation RMS histories from Ṗ = FP + PFᵀ + Q (DOP853, rtol 1e-12) and the solve's wall time."""
    m = Exact(sc)
    run = Run(sc, "exact", None, None)
    p0 = initial_covariance(m, sc, run.p_raw, run.mvar)
    qc = markov_noise(m.markov_map(sc.C_ML), run.mvar, run.beta)
    t0 = time.perf_counter()
    p = ode_covariance(lambda u: m.dynamics(sc.C_ML, u), p0, qc, result.times, result.rms.max(axis=0))
    return np.sqrt(np.maximum(np.einsum("kii->ki", p), 0.0))[:, :N_NAV], time.perf_counter() - t0


def rel_errors(result, ref):
    """Largest |RMS − reference| of each navigation state over the run, relative to its peak."""
    return np.max(np.abs(result.rms[:, :N_NAV] - ref), axis=0) / ref.max(axis=0)


def main():
    sc = load_scenario(LAB)
    print(f"scenario: {LAB.relative_to(ROOT)} ({sc.duration / 3600:g} h, {sc.step:g} s output step)")
    t_ex, res = best_of(lambda: propagate(sc, "exact"))
    t_45, _ = best_of(lambda: propagate(sc, "micron45"))
    print(f"exact    propagate: {t_ex:.4f} s   goal {GOAL:g} s   ratio to goal {t_ex / GOAL:.4f}")
    print(f"micron45 propagate: {t_45:.4f} s   exact/micron45 {t_ex / t_45:.2f}")
    t_cli = cli_wall_time(LAB)
    print(f"micron-cov propagate --model exact (start-up included): {t_cli:.3f} s   ratio to goal {t_cli / GOAL:.3f}")
    ref, t_ode = ode_reference(sc, res)
    print(f"\nreference: DOP853 rtol 1e-12 on Ṗ = FP + PFᵀ + Q, {t_ode:.2f} s")
    names = " ".join(f"{s.name:>8}" for s in NAV_STATES)
    print(f"{'method':<18} {'wall [s]':>9}  max |ΔRMS|/peak: {names}")
    rows = [("harmonic (exact)", t_ex, res)]
    for n in (1, 2, 4):
        t, r = best_of(lambda n=n: propagate(sc, Exact(sc, method="magnus", substeps=n)), repeats=1)
        rows.append((f"magnus, {n} substep" + ("s" if n > 1 else ""), t, r))
    for label, t, r in rows:
        e = rel_errors(r, ref)
        print(f"{label:<18} {t:9.3f}  {e.max():9.2e}        " + " ".join(f"{x:8.1e}" for x in e))


if __name__ == "__main__":
    main()
