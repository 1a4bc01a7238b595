"""Regenerate docs/figures/lab_anaheim_rms.png and the fig_3_3_2 / fig_3_3_3 figures of the README.

Run from the repository root: ``python docs/figures/make_lab_figure.py``.
"""

from pathlib import Path

from micron_cov import load_scenario, propagate
from micron_cov.output.plots import plot_rms

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent

for name in ("lab_anaheim", "fig_3_3_2", "fig_3_3_3"):
    scenario = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    plot_rms(
        HERE / f"{name}_rms.png", propagate(scenario), title=f"{name}: micron45, RMS errors (scenarios/{name}.yaml)"
    )
    print("wrote", HERE / f"{name}_rms.png")
