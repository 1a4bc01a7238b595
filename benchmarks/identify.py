"""Cost of identify on 10 twelve-hour laboratory runs at 60 s with all 29 constants (goal: under 5 s).

Ten level-case runs of the laboratory case at ten headings (ten attitudes, so
no two runs share a model), six recorded states (δv, δr), made from the model
and written as run files. Timed, best of ``--repeat``: reading the files and
the whole identification (sensitivities of every run, the Kalman-filter
whitening, the least squares over 20 + 10 × 9 parameters, the RTS smoother),
and, side by side in the same run, one propagation of the same scenario for
the ratio (timings on a loaded machine are noisy; the ratio much less).

    PYTHONPATH=. python benchmarks/identify.py [--repeat N]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import single_thread  # noqa: F401  (one BLAS thread; before numpy)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "figures"))

from make_identify_runs import make_runs  # noqa: E402

from micron_cov import load_scenario  # noqa: E402
from micron_cov.analysis.identify import identify  # noqa: E402
from micron_cov.analysis.propagate import propagate  # noqa: E402
from micron_cov.output.identify_files import scenario_of_run  # noqa: E402
from micron_cov.scenario.run_file import read_runs  # noqa: E402

LAB = ROOT / "scenarios" / "lab_anaheim.yaml"
HEADINGS = tuple(range(0, 360, 36))


def best(fn, repeat):
    """Best wall time of ``repeat`` calls [s] and the last result."""
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    scenario = load_scenario(LAB)
    with tempfile.TemporaryDirectory() as tmp:
        make_runs(scenario, tmp, HEADINGS, seed=1)
        paths = sorted(Path(tmp).glob("run_*.csv"))

        def run():
            records = read_runs(paths)
            return identify([(scenario_of_run(scenario, r), r) for r in records])

        t_ident, result = best(run, args.repeat)
        t_prop, _ = best(lambda: propagate(scenario), args.repeat)
    n_est = int(result.estimated.sum())
    print(
        f"identify: {len(paths)} runs of {scenario.duration / 3600:g} hr at {scenario.step:g} s "
        f"({LAB.relative_to(ROOT)}, headings {HEADINGS[0]}..{HEADINGS[-1]} deg), {result.dof} measurements, "
        f"{n_est} parameters (20 shared constants + 9 initial errors per run)"
    )
    print(f"  read + identify            {t_ident:8.3f} s   (goal < 5 s)")
    print(f"  one propagation            {t_prop:8.3f} s   identify = {t_ident / t_prop:5.1f} x one propagation")
    print(
        f"  chi-square {result.chi2:.1f} on {result.dof} dof, p = {result.p_value():.3g}; "
        f"{len(result.combinations())} combinations unresolved"
    )


if __name__ == "__main__":
    main()
