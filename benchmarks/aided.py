"""Benchmark: an aided covariance run against filterpy's predict/update loop, side by side.

Run from ``benchmarks/``::

    python aided.py [--runs 3] [--repeats 5]

The laboratory case (``scenarios/lab_anaheim.yaml``, 12 h) with a position fix every 10 s
(4320 updates, docs/aided.md): ``propagate`` of it, the whole call, on the compiled two-stage
frame (``MICRON_COV_KERNEL=numba``) and on the numpy path (``numpy``), against
``filterpy.kalman.KalmanFilter``'s ``predict`` and ``update`` (Joseph form) over the same 45-state
micron45 model: the same Φ and Q_k of the 10-s step (computed once, outside the timed loop), the
same H, R and P₀, the diagonal of P kept at the same output times (every 60 s). The three are
called in turn, best of ``--repeats``, for each of ``--runs`` runs, so that a loaded machine slows
them alike. Prints

* first, the first call of a fresh process on each path (``python -c``, numba's cache in an empty
  folder, then in the same folder again): the compilation once, then what a later process pays to
  load it; the timed runs below exclude both (warm);
* for each run: the three times, per step, and the ratios filterpy / ours (goal: at least 5 on the
  compiled path);
* the agreement of the terminal results: dr_N, dr_E, dv_N and ψ_D of the three to 7 digits, and
  the largest difference of any recorded variance from filterpy's, of each state's peak;
* the PSD and symmetry diagnostics of the compiled run.

Three benchmarks in a row at load average 0.4–1.0 printed ratios 6.86, 6.81, 6.66; 6.46, 6.69, 6.91;
6.32, 6.44, 6.43 (compiled 28.3–35.4 ms against filterpy 192.9–228.1 ms): the goal is met
(docs/aided.md, "Cost").
"""

from __future__ import annotations

import argparse
import copy
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import single_thread  # noqa: F401  (one BLAS thread; before numpy)
from filterpy.kalman import KalmanFilter

from micron_cov import load_scenario
from micron_cov.analysis.propagate import propagate
from micron_cov.engine.frame_kernel import KERNEL_ENV
from micron_cov.engine.runner import Run
from micron_cov.models.measurements import measurement_noise, observation_matrix
from micron_cov.scenario.loader import scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"
#: The goal: the compiled aided run at least this many times faster than filterpy's loop.
GOAL = 5.0
SHOWN = ("dr_N", "dr_E", "dv_N", "psi_D")


def aided_lab(every="10 s", sigma="30 m"):
    """The lab scenario with a position fix every ``every``."""
    lab = load_scenario(LAB)
    document = copy.deepcopy(lab.document)
    document["measurements"] = [{"type": "position", "sigma": sigma, "every": every}]
    return scenario_from_dict(document, base_dir=LAB.parent, source=str(LAB))


class FilterpyLoop:
    """filterpy's KalmanFilter over the engine's own Φ, Q_k (10-s step), H, R and P₀."""

    def __init__(self, scenario):
        run = Run(scenario)
        dt = scenario.measurements[0].times[0]
        mats = run.transitions(run.plan[0]).step(dt)
        n = mats.phi.shape[0]
        self.qk = np.zeros((n, n))
        self.qk[np.ix_(run.idx, run.idx)] = mats.q_s
        self.phi, self.p0 = mats.phi, run.initial().covariance()[0]
        names = [s.name for s in run.model.states]
        spec = scenario.measurements[0]
        self.H, self.R = observation_matrix(spec, names), measurement_noise(spec)
        self.steps = int(round(scenario.duration / dt))
        self.every = int(round(scenario.output_step / dt)) if scenario.output_step else int(round(scenario.step / dt))

    def __call__(self):
        """The rows of diag P at the output times, and the loop's time [s]."""
        kf = KalmanFilter(dim_x=self.phi.shape[0], dim_z=self.H.shape[0])
        kf.F, kf.Q, kf.H, kf.R, kf.P = self.phi, self.qk, self.H, self.R, self.p0.copy()
        z = np.zeros(self.H.shape[0])
        rows = [np.diag(kf.P).copy()]
        t0 = time.perf_counter()
        for k in range(1, self.steps + 1):
            kf.predict()
            kf.update(z)
            if k % self.every == 0:
                rows.append(np.diag(kf.P).copy())
        return np.array(rows), time.perf_counter() - t0


def timed(kernel, scenario):
    """One propagate call on a path: the result and its wall time [s]."""
    os.environ[KERNEL_ENV] = kernel
    t0 = time.perf_counter()
    result = propagate(scenario)
    return result, time.perf_counter() - t0


FIRST_CALL = """
import sys, time; sys.path[:0] = [{bench!r}, {root!r}]
import single_thread
t0 = time.perf_counter()
from aided import aided_lab, propagate
scenario = aided_lab()
t1 = time.perf_counter()
propagate(scenario)
print(f"{{time.perf_counter() - t1:.2f}}")
"""


def first_calls():
    """The first propagate call of a fresh process [s]: numpy; numba with a cold cache; with it warm."""
    code = FIRST_CALL.format(bench=str(ROOT / "benchmarks"), root=str(ROOT))
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        for label, kernel in (("numpy", "numpy"), ("numba, cold cache", "numba"), ("numba, warm cache", "numba")):
            env = dict(os.environ, NUMBA_CACHE_DIR=cache, **{KERNEL_ENV: kernel})
            done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            out[label] = float(done.stdout.split()[-1])
    return out


def peak_difference(ours, theirs):
    """Largest difference of two variance histories, of each state's peak."""
    peak = np.max(np.abs(theirs), axis=0)
    peak[peak == 0] = 1.0
    return float(np.max(np.abs(ours - theirs) / peak))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    first = first_calls()
    print(
        "first call in a fresh process (numba's import and compilation or cache load included): "
        + ", ".join(f"{k} {v:.2f} s" for k, v in first.items())
    )
    scenario = aided_lab()
    loop = FilterpyLoop(scenario)
    timed("numba", scenario), timed("numpy", scenario), loop()  # warm: imports, unit memo, the compiled loop
    ratios = []
    for run in range(1, args.runs + 1):
        best = {"numba": np.inf, "numpy": np.inf, "filterpy": np.inf}
        for _ in range(args.repeats):
            for kernel in ("numba", "numpy"):
                result, dt = timed(kernel, scenario)
                best[kernel] = min(best[kernel], dt)
                if kernel == "numba":
                    compiled = result
                else:
                    reference = result
            rows, dt = loop()
            best["filterpy"] = min(best["filterpy"], dt)
        steps = compiled.diagnostics["n_steps"]
        ratios.append(best["filterpy"] / best["numba"])
        print(
            f"run {run}: {steps} steps, {len(compiled.updates)} updates | compiled {best['numba'] * 1e3:.1f} ms "
            f"({best['numba'] / steps * 1e6:.1f} us/step) | numpy path {best['numpy'] * 1e3:.1f} ms "
            f"({best['numpy'] / steps * 1e6:.1f} us/step) | filterpy predict/update {best['filterpy'] * 1e3:.1f} ms "
            f"({best['filterpy'] / steps * 1e6:.1f} us/step) | filterpy/compiled {ratios[-1]:.2f}, "
            f"filterpy/numpy {best['filterpy'] / best['numpy']:.2f}"
        )
    verdict = "met" if min(ratios) >= GOAL else "not met"
    print(
        f"goal: compiled at least {GOAL:g}x faster than filterpy; ratios {', '.join(f'{r:.2f}' for r in ratios)}: {verdict}"
    )
    index = {name: i for i, name in enumerate(compiled.names)}
    for label, var in (("compiled", compiled.variance[-1]), ("numpy", reference.variance[-1]), ("filterpy", rows[-1])):
        print(f"  terminal sigma [SI] {label:>8}: " + ", ".join(f"{s} {np.sqrt(var[index[s]]):.7g}" for s in SHOWN))
    print(
        f"  largest variance difference from filterpy, of each state's peak: compiled "
        f"{peak_difference(compiled.variance, rows):.1e}, numpy {peak_difference(reference.variance, rows):.1e}; "
        f"compiled from numpy {peak_difference(compiled.variance, reference.variance):.1e}"
    )
    d = compiled.diagnostics
    print(
        f"compiled run checks: min scaled eigenvalue {d['min_scaled_eigenvalue']:.2e}, "
        f"symmetry error {d['symmetry_error']:.1e}, {d['psd_checks']} PSD checks, psd {d['psd']}"
    )


if __name__ == "__main__":
    main()
