"""Figures and tables of docs/budget.md: the laboratory error budget and the MESG variation study.

    PYTHONPATH=. python docs/figures/make_budget.py

Writes docs/figures/budget_lab.png, budget_lab_histories.png, mesg_levels.png
and docs/figures/budget_tables.md (the tables pasted into docs/budget.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from micron_cov import load_scenario
from micron_cov.analysis.budget import error_budget
from micron_cov.analysis.propagate import propagate
from micron_cov.output.budget_files import budget_table
from micron_cov.output.plots import plot_budget_histories, plot_budget_shares, plot_rms
from micron_cov.units import display_factor

HERE = Path(__file__).resolve().parent
SCENARIOS = HERE.parents[1] / "scenarios"
#: The MESG levels of Table 2.2-1, one scenario each: scenarios/mesg_LEVEL.yaml.
MESG_LEVELS = ("perfect", "nominal", "calibration_only", "reduced_preload")


def _md_row(cells):
    return "| " + " | ".join(cells) + " |"


def budget_markdown(budget, top=12):
    """Largest sources and every group, terminal RMS in display units."""
    header, rows = budget_table(budget)
    _, grows = budget_table(budget, grouped=True)
    share = budget.shares().mean(axis=1)
    gshare = budget.shares(grouped=True).mean(axis=1)
    lines = [_md_row(["source", "mean share"] + header[2:]), _md_row(["---"] * (len(header)))]
    for i in [i for i in budget.order() if budget.sources[i].sigma > 0][:top]:
        lines.append(_md_row([f"`{rows[i][0]}`", f"{100 * share[i]:.1f} %"] + [f"{v:.3g}" for v in rows[i][2:]]))
    lines.append(_md_row(["**total (full run)**", "100 %"] + [f"**{v:.3g}**" for v in rows[-1][2:]]))
    glines = [_md_row(["group", "mean share"] + header[2:]), _md_row(["---"] * len(header))]
    for g in budget.order(grouped=True):
        glines.append(_md_row([grows[g][0], f"{100 * gshare[g]:.1f} %"] + [f"{v:.3g}" for v in grows[g][2:]]))
    return "\n".join(lines), "\n".join(glines)


def mesg_markdown(levels, results, budgets):
    """Terminal RMS of the nine nav errors and the MESG share at each level of Table 2.2-1."""
    states = results["nominal"].states[:9]
    lines = [
        _md_row(
            ["MESG level", "drift [deg/hr]", "ARO [mrad]"]
            + [f"{s.name} [{s.unit}]" for s in states]
            + ["MESG share of dr_E var."]
        ),
        _md_row(["---"] * (4 + len(states))),
    ]
    for level, r in results.items():
        b = budgets[level]
        gs = b.groups()
        var = b.group_variance()[-1]
        mesg = sum(var[gs.index(g)] for g in ("mesg1_drift", "mesg2_drift", "aro") if g in gs)
        j = b.state_names.index("dr_E")
        drift = levels[level].errors["mesg1.bias_drift"][0] / display_factor("deg/hr")
        aro = levels[level].errors["mesg1.aro_scale_factor"][0] / display_factor("mrad")
        lines.append(
            _md_row(
                [level.replace("_", " "), f"{drift:.4f}", f"{aro:.3f}"]
                + [f"{r.rms[-1, k] / display_factor(s.unit):.3g}" for k, s in enumerate(states)]
                + [f"{100 * mesg[j] / b.total[-1, j]:.1f} %"]
            )
        )
    return "\n".join(lines)


def main():
    origin = "scenarios/lab_anaheim.yaml"
    scenario = load_scenario(SCENARIOS / "lab_anaheim.yaml")
    budget = error_budget(scenario, check=True)
    plot_budget_shares(
        HERE / "budget_lab.png", budget, title=f"Laboratory case: share of the 12-hr variance by group ({budget.model})"
    )
    plot_budget_histories(
        HERE / "budget_lab_histories.png", budget, title=f"Laboratory case: largest error sources ({budget.model})"
    )
    src_table, group_table = budget_markdown(budget)
    levels = {level: load_scenario(SCENARIOS / f"mesg_{level}.yaml") for level in MESG_LEVELS}
    level_origin = "scenarios/mesg_*.yaml"
    results = {k: propagate(s) for k, s in levels.items()}
    budgets = {k: error_budget(s) for k, s in levels.items()}
    plot_rms(
        HERE / "mesg_levels.png",
        list(results.values()),
        labels=[k.replace("_", " ") for k in results],
        title=f"Laboratory case over the MESG levels of Table 2.2-1 ({next(iter(results.values())).model})",
    )
    text = "\n\n".join(
        [
            f"Laboratory budget (scenario: {origin}); closure {budget.closure():.1e}",
            src_table,
            group_table,
            f"MESG levels (scenarios: {level_origin})",
            mesg_markdown(levels, results, budgets),
        ]
    )
    (HERE / "budget_tables.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
