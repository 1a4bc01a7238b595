"""Benchmark: the cost of an aided covariance run against the unaided one, side by side.

Run from ``benchmarks/``::

    python aided.py [--runs 3] [--repeats 5]

The laboratory case (``scenarios/lab_anaheim.yaml``, 12 h at a 60 s step) with a position
fix every 10 s (4320 updates, docs/aided.md), timed beside the same case unaided, each
call alternating with the other and the best of ``--repeats`` kept, so that a loaded
machine slows both alike. Prints, for each of ``--runs`` runs, one line with

* the unaided run at its 60 s step (720 steps): wall time and cost per step;
* the aided run (the updates split each step into six: 4320 steps, 4320 updates): wall
  time and cost per step;
* their ratio per step (goal: at most 2) and of the whole calls;

then whether the goal is met in every run, the same ratio against the unaided run at a
10 s step (the aided run's grid, 4320 steps: the whole calls on one grid), the PSD and
symmetry diagnostics of the aided run, and what one step and fix in the two-stage frame
(``engine.two_stage.TwoStageFrame``, a batch of 32 with its conditioning) and a step there
without a fix cost beside the dense ``engine.updates.step_and_update`` and one 45 × 45 product.
"""

from __future__ import annotations

import argparse
import copy
import time
from dataclasses import replace
from pathlib import Path

import single_thread  # noqa: F401  (one BLAS thread; before numpy)

from micron_cov import load_scenario
from micron_cov.analysis.propagate import propagate
from micron_cov.scenario.loader import scenario_from_dict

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
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    lab, aided = load_scenario(LAB), aided_lab()
    propagate(lab), propagate(aided)  # imports and unit memo warm
    ratios = []
    for run in range(1, args.runs + 1):
        (t_u, t_a), (r_u, r_a) = side_by_side(lab, aided, args.repeats)
        ratios.append(report(f"run {run}: unaided at 60 s", t_u, t_a, r_u, r_a))
    verdict = "met" if max(ratios) <= GOAL else "not met"
    print(f"goal: aided cost per step <= {GOAL:g} x unaided; ratios {', '.join(f'{r:.2f}' for r in ratios)}: {verdict}")
    (t_u, t_a), (r_u, r_a) = side_by_side(replace(lab, step=10.0), aided, args.repeats)
    report("unaided at 10 s", t_u, t_a, r_u, r_a)
    d = r_a.diagnostics
    print(
        f"aided run checks: min scaled eigenvalue {d['min_scaled_eigenvalue']:.2e}, "
        f"symmetry error {d['symmetry_error']:.1e}, {d['psd_checks']} PSD checks, psd {d['psd']}"
    )
    kernel(aided, r_a)


#: The issue's goal: an aided run's cost per step within this factor of the unaided run's.
GOAL = 2.0


def report(label, t_u, t_a, r_u, r_a):
    """Print one side-by-side line and return the ratio of the costs per step."""
    n_u, n_a = r_u.diagnostics["n_steps"], r_a.diagnostics["n_steps"]
    per_u, per_a = t_u / n_u, t_a / n_a
    print(
        f"{label}: {n_u} steps {t_u * 1e3:.1f} ms ({per_u * 1e6:.1f} us/step) | aided: {n_a} steps, "
        f"{len(r_a.updates)} updates, {t_a * 1e3:.1f} ms ({per_a * 1e6:.1f} us/step) | "
        f"cost per step aided/unaided {per_a / per_u:.2f}, whole call {t_a / t_u:.2f}"
    )
    return per_a / per_u


def kernel(scenario, result, number=64):
    """Time a step and fix in the two-stage frame (32 at a time, conditioning included), the dense one, one n × n product."""
    import timeit

    from micron_cov.engine.runner import Run
    from micron_cov.engine.two_stage import TwoStageFrame
    from micron_cov.engine.updates import step_and_update
    from micron_cov.models.measurements import measurement_noise, observation_matrix

    run = Run(scenario)
    mats = run.transitions(run.plan[0]).step(10.0)
    spec = scenario.measurements[0]
    H, R, P = observation_matrix(spec, result.names), measurement_noise(spec), result.covariance
    frame = TwoStageFrame(P, None, mats.phi, mats.q_s, run.idx, lambda records: None)
    steps = [(10.0 * (k + 1), (0,), False) for k in range(TwoStageFrame.BATCH)]
    fixed = lambda i, t: (H, R, spec.type, tuple(spec.axes))

    def best(f, n):
        return min(timeit.repeat(f, number=n, repeat=3)) / n

    bare = [(t, (), False) for t, _, _ in steps]
    framed = best(lambda: frame.run(steps, fixed), number) / len(steps)
    stepped = best(lambda: frame.run(bare, fixed), number) / len(steps)
    joined = best(lambda: step_and_update(P, mats.phi, mats.q_s, H, R, run.idx), 2000)
    product = best(lambda: mats.phi @ P, 2000)
    print(
        f"one step and fix: in the two-stage frame {framed * 1e6:.1f} us (a step without a fix there "
        f"{stepped * 1e6:.1f} us), dense (step_and_update) {joined * 1e6:.1f} us; "
        f"one {P.shape[0]} x {P.shape[0]} product: {product * 1e6:.1f} us"
    )


if __name__ == "__main__":
    main()
