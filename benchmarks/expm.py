"""Benchmark: scipy's public expm of a stack beside the private-kernel loop it replaced.

Run from the repository root::

    PYTHONPATH=. python benchmarks/expm.py [--quick]

The exact model exponentiates stacks of Magnus and Van Loan matrices
(:func:`micron_cov.models.exact.common_balanced_expm`) with the public
``scipy.linalg.expm``, which takes a (k, n, n) stack (SciPy ≥ 1.9). Before, micron-cov
called scipy's compiled kernels (``pick_pade_structure``, ``pade_UV_calc`` of the private
module ``scipy.linalg._matfuncs_expm``) on each slice itself, to skip expm's per-slice
dispatch. That loop is rebuilt here only, to measure it; if the private module is gone
the script says so and times the public path alone.

Prints, for the moving cases of ``benchmarks/moving.py`` (the 4-h flight, 60-s output
step, and the 200 deg/s rolls, 1-s output step) and the shipped ``trajectory_4a`` and
``flight_4h`` scenarios, measured side by side in one run (a stationary run, as
``benchmarks/exact.py`` times, exponentiates no stack: the harmonic transition and the
time-invariant Magnus step take other paths):

1. the stacks one ``propagate`` exponentiates (recorded once): the CPU time of each path
   over all of them (best of 3), the ratio, and whether the two agree to the bit;
2. ``propagate`` with each path in place (best of 3, the paths alternating), the ratio.

Times are the process's CPU time (one BLAS thread): read the ratios.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import single_thread  # noqa: F401,I001  (one BLAS thread; before numpy)
from moving import CASES, ROOT, scenario  # noqa: E402  (benchmarks/moving.py)
from scipy.linalg import expm

from micron_cov import load_scenario  # noqa: E402
from micron_cov.analysis.propagate import propagate  # noqa: E402
from micron_cov.models import exact  # noqa: E402

#: Shipped moving scenarios of the exact model (Trajectory 4a's rolls; the 4-h flight, the slowest golden run).
SHIPPED = ("trajectory_4a", "flight_4h")


def private_kernels():
    """scipy's two compiled expm kernels, or None and why not (a SciPy without the private module)."""
    try:
        from scipy.linalg._matfuncs_expm import pade_UV_calc, pick_pade_structure
    except ImportError as exc:
        return None, str(exc)
    return (pick_pade_structure, pade_UV_calc), ""


def private_expm(stack, kernels):
    """The loop micron-cov ran until it used only public interfaces: expm's kernels on each full slice."""
    a = np.ascontiguousarray(stack, dtype=float)
    full = np.any(np.tril(a, -1), axis=(-2, -1)) & np.any(np.triu(a, 1), axis=(-2, -1))
    if a.ndim != 3 or a.shape[-1] < 2 or not np.all(full):
        return expm(a)
    pick, pade = kernels
    out = np.empty_like(a)
    work = np.empty((5,) + a.shape[1:])
    for i in range(a.shape[0]):
        work[0] = a[i]
        m, s = pick(work)
        if m < 0 or pade(work, m) != 0:
            out[i] = expm(a[i])
            continue
        e = work[0]
        for _ in range(s):
            e = e @ e
        out[i] = e
    return out


def cases():
    """(label, scenario) of every case."""
    out = [(f"{name} ({step:g} s output)", scenario(name, step)) for name, step, _ in CASES]
    return out + [(f"scenarios/{name}.yaml", load_scenario(ROOT / "scenarios" / f"{name}.yaml")) for name in SHIPPED]


def run(sc, path):
    """One propagate with ``path`` as the exact model's expm; its variances."""
    exact.expm = path
    try:
        return propagate(sc).variance
    finally:
        exact.expm = expm


def recorded_stacks(sc):
    """Every stack one propagate hands to expm, in order."""
    stacks = []

    def keep(a):
        stacks.append(np.array(a))
        return expm(a)

    run(sc, keep)
    return stacks


def cpu(fn, repeat):
    """Best CPU time [s] of ``repeat`` calls."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def main(quick=False):
    """Print the table of the module docstring."""
    repeat = 1 if quick else 3
    kernels, why = private_kernels()
    print("CPU seconds of this process on a shared, loaded machine: compare the ratios, measured side by side")
    if kernels is None:
        print(f"private kernels unavailable ({why}): the public path alone")
    for label, sc in cases():
        stacks = recorded_stacks(sc)
        shapes = sorted({s.shape[1:] for s in stacks})
        print(
            f"{label}: {len(stacks)} stacks, {sum(len(s) for s in stacks)} matrices of "
            + ", ".join(f"{a} × {b}" for a, b in shapes)
        )
        t_pub = cpu(lambda: [expm(s) for s in stacks], repeat)
        line = f"  expm of the stacks   public {t_pub:7.3f} s"
        if kernels is not None:
            t_priv = cpu(lambda: [private_expm(s, kernels) for s in stacks], repeat)
            same = all(np.array_equal(expm(s), private_expm(s, kernels)) for s in stacks)
            line += (
                f"   private loop {t_priv:7.3f} s   public/private {t_pub / t_priv:5.2f}"
                f"   {'bit-identical' if same else 'DIFFERENT BITS'}"
            )
        print(line)
        best_pub = best_priv = np.inf
        for _ in range(repeat):  # alternate the two, so that the machine's load falls on both alike
            t0 = time.process_time()
            v_pub = run(sc, expm)
            best_pub = min(best_pub, time.process_time() - t0)
            if kernels is not None:
                t0 = time.process_time()
                v_priv = run(sc, lambda a: private_expm(a, kernels))
                best_priv = min(best_priv, time.process_time() - t0)
        line = f"  propagate            public {best_pub:7.3f} s"
        if kernels is not None:
            line += (
                f"   private loop {best_priv:7.3f} s   public/private {best_pub / best_priv:5.2f}"
                f"   {'bit-identical' if np.array_equal(v_pub, v_priv) else 'DIFFERENT BITS'}"
            )
        print(line)


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])
