"""Benchmark: the cost of an aided covariance run against the unaided one, side by side.

Run from the repository root::

    python benchmarks/aided.py [--repeats N]

The laboratory case (``scenarios/lab_anaheim.yaml``, 12 h at a 60 s step) with a position
fix every 10 s (4320 updates, docs/aided.md), timed beside the same case unaided, each
call alternating with the other and the best of ``N`` kept, so that a loaded machine slows
both alike. Prints

1. the unaided run at its 60 s step (720 steps) and the aided run (the updates split each
   step into six: 4320 steps, 4320 updates), their wall times and their cost per step, and
   the ratio of the costs per step (goal: at most 2);
2. the same for the unaided run at a 10 s step (the aided run's grid, 4320 steps): the ratio
   of the whole calls on one grid;
3. the PSD and symmetry diagnostics of the aided run (smallest eigenvalue of P scaled by
   each state's peak, largest scaled asymmetry, number of checks);
4. what one joined step and update costs (``engine.updates.step_and_update`` on the run's
   final P, Φ and Q_k of the 10 s step) beside one 45 × 45 matrix product.
"""

from __future__ import annotations

import single_thread  # noqa: F401  (one BLAS thread; before numpy)

import argparse
import copy
import time
from dataclasses import replace
from pathlib import Path

from micron_cov import load_scenario
from micron_cov.analysis.propagate import propagate
from micron_cov.io.scenario import scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"


def aided_lab(every="10 s", sigma="30 m"):
    """The lab scenario with a position fix every ``every``."""
    lab = load_scenario(LAB)
    document = copy.deepcopy(lab.document)
    document["measurements"] = [{"type": "position", "sigma": sigma, "every": every}]
    return scenario_from_dict(document, base_dir=LAB.parent, source=str(LAB))


def side_by_side(first, second, repeats):
    """Best wall times [s] of two runs called in turn, and the last result of each."""
    best, results = [float("inf"), float("inf")], [None, None]
    for _ in range(repeats):
        for i, scenario in enumerate((first, second)):
            t0 = time.perf_counter()
            results[i] = propagate(scenario)
            best[i] = min(best[i], time.perf_counter() - t0)
    return best, results


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    lab, aided = load_scenario(LAB), aided_lab()
    propagate(lab)  # imports and unit memo warm
    for label, unaided in (("unaided at 60 s", lab), ("unaided at 10 s", replace(lab, step=10.0))):
        (t_u, t_a), (r_u, r_a) = side_by_side(unaided, aided, args.repeats)
        n_u, n_a = r_u.diagnostics["n_steps"], r_a.diagnostics["n_steps"]
        per_u, per_a = t_u / n_u, t_a / n_a
        print(f"{label}: {n_u} steps {t_u * 1e3:.1f} ms ({per_u * 1e6:.1f} us/step) | aided: {n_a} steps, "
              f"{len(r_a.updates)} updates, {t_a * 1e3:.1f} ms ({per_a * 1e6:.1f} us/step) | "
              f"cost per step aided/unaided {per_a / per_u:.2f}, whole call {t_a / t_u:.2f}")
    d = r_a.diagnostics
    print(f"aided run checks: min scaled eigenvalue {d['min_scaled_eigenvalue']:.2e}, "
          f"symmetry error {d['symmetry_error']:.1e}, {d['psd_checks']} PSD checks, psd {d['psd']}")
    kernel(aided, r_a)


def kernel(scenario, result, number=2000):
    """Time one joined step and update, and one n × n product, on the run's own matrices."""
    import timeit

    from micron_cov.engine.runner import Run
    from micron_cov.engine.updates import step_and_update
    from micron_cov.models.measurements import measurement_noise, observation_matrix

    run = Run(scenario)
    mats = run.transitions(run.plan[0]).coarse(10.0, 1)
    spec = scenario.measurements[0]
    H, R, P = observation_matrix(spec, result.names), measurement_noise(spec), result.covariance
    joined = min(timeit.repeat(lambda: step_and_update(P, mats.phi, mats.q_s, H, R, run.idx), number=number,
                               repeat=3)) / number
    product = min(timeit.repeat(lambda: mats.phi @ P, number=number, repeat=3)) / number
    print(f"one step and update (step_and_update): {joined * 1e6:.1f} us; one {P.shape[0]} x {P.shape[0]} "
          f"product: {product * 1e6:.1f} us")


if __name__ == "__main__":
    main()
