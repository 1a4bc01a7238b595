"""Figure and table of docs/montecarlo.md: the lab case, 10 000 samples, seed 1.

    PYTHONPATH=. python docs/figures/make_montecarlo.py

Reads scenarios/lab_anaheim.yaml. Writes
docs/figures/montecarlo_lab.png (what ``micron-cov montecarlo … --plot``
draws) and docs/figures/montecarlo_lab.txt (what it prints).
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))

from micron_cov import load_scenario  # noqa: E402
from micron_cov.analysis.montecarlo import monte_carlo  # noqa: E402
from micron_cov.output.montecarlo_files import MONTECARLO_BAND_LEVEL as BAND_LEVEL  # noqa: E402
from micron_cov.output.plots import plot_montecarlo  # noqa: E402
from micron_cov.output.tables import montecarlo_lines  # noqa: E402

N_SAMPLES, SEED = 10_000, 1


def main():
    result = monte_carlo(load_scenario(ROOT / "scenarios" / "lab_anaheim.yaml"), N_SAMPLES, SEED)
    plot_montecarlo(
        HERE / "montecarlo_lab.png",
        result,
        level=BAND_LEVEL,
        title=f"lab case, micron45: ensemble RMS of {N_SAMPLES} sampled histories against √diag(P)",
    )
    text = "\n".join(montecarlo_lines(result, BAND_LEVEL)) + "\n"
    (HERE / "montecarlo_lab.txt").write_text(text)
    print(text, end="")


if __name__ == "__main__":
    main()
