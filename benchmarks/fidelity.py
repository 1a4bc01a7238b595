"""How far the report's 45-state model is from the exact model: the numbers and figures of docs/fidelity.md.

Run from the repository root::

    python benchmarks/fidelity.py

Prints (as Markdown) and writes to ``docs/figures/``:

* ``fidelity.csv`` and two tables: terminal and peak RMS ratio exact/micron45 of
  each navigation state over the 12-h laboratory run, one row per error-source
  class (each class alone, then all sources);
* the ARO difference split into its parts: micron45, then the exact model with
  the report's C_M^L resolution only, the physical projection only, the
  redundant-axis term only, and projection + redundant axis (the exact model);
* Fig. 3.3-2 and Fig. 3.3-3 of the report with both models, the ψ ramp rates,
  the spacing of the RMS ripple and the peaks set against the report's axes;
* PNG figures ``fidelity_lab.png``, ``fidelity_aro_split.png``,
  ``fidelity_bias_drift.png``, ``fig_3_3_2.png``, ``fig_3_3_3.png``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import single_thread  # noqa: F401  (one BLAS thread; before numpy)

from micron_cov import load_scenario  # noqa: E402
from micron_cov.analysis.compare import rms_ratio  # noqa: E402
from micron_cov.analysis.propagate import propagate  # noqa: E402
from micron_cov.models.exact import Exact  # noqa: E402
from micron_cov.output.files import write_csv
from micron_cov.output.plots import plot_rms, time_axis
from micron_cov.states import N_NAV, NAV_STATES  # noqa: E402
from micron_cov.units import ARCSEC, DEG_PER_HR, display_factor  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
NAMES = [s.name for s in NAV_STATES]

#: Error-source classes of the laboratory scenario: (label, --only selection).
CLASSES = (
    ("initial conditions", "initial"),
    ("MESG 1 bias drift", "mesg1.bias_drift"),
    ("MESG 2 bias drift", "mesg2.bias_drift"),
    ("both bias drifts (independent)", "mesg1.bias_drift,mesg2.bias_drift"),
    ("ARO scale factors (both MESGs)", "aro"),
    ("mass unbalance δP_g", "mass_unbalance"),
    ("random drift", "random_drift"),
    ("accelerometer bias", "accelerometer.bias"),
    ("accelerometer scale factor (independent axes)", "accelerometer.scale_factor"),
    ("accelerometer random", "accelerometer.random"),
    ("altimeter bias", "altimeter"),
    ("all sources", None),
)

#: ARO parts: label and the exact model's aro_terms (None: micron45 itself).
ARO_PARTS = (
    ("micron45 (report resolution, L-diagonal tensors R2/R3)", None),
    ("exact, report's C_M^L resolution", ("report",)),
    ("exact, projection through C_S^L only", ("projection",)),
    ("exact, redundant-axis term only", ("redundant_axis",)),
    ("exact: projection + redundant axis", ("projection", "redundant_axis")),
)

#: Fig. 3.3-2's axis tops as the OCR prints them (docs/model.md §5), in the figure's units.
FIG_332_AXES = {"dv_N": 0.6, "dv_E": 0.3, "dr_N": 0.24, "dr_E": 3.0}


def nav_ratios(ex, m45):
    """Terminal and peak RMS ratio exact/micron45 per navigation state."""
    a, b = m45.rms[:, :N_NAV], ex.rms[:, :N_NAV]
    return rms_ratio(b[-1], a[-1]), rms_ratio(b.max(axis=0), a.max(axis=0))


def markdown_table(rows, header):
    """A Markdown table from rows of (label, values...)."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for label, vals in rows:
        out.append(f"| {label} | " + " | ".join("—" if not np.isfinite(v) else f"{v:.4g}" for v in vals) + " |")
    return "\n".join(out)


def source_classes(sc):
    """Both models for every error-source class; print and write the ratio tables."""
    term_rows, peak_rows, csv_rows = [], [], []
    for i, (label, only) in enumerate(CLASSES):
        ex, m45 = propagate(sc, "exact", only=only), propagate(sc, "micron45", only=only)
        term, peak = nav_ratios(ex, m45)
        term_rows.append((label, term))
        peak_rows.append((label, peak))
        for j, name in enumerate(NAMES):
            f = display_factor(ex.states[j].unit)
            csv_rows.append(
                [
                    i,
                    j,
                    m45.rms[-1, j] / f,
                    ex.rms[-1, j] / f,
                    term[j],
                    m45.rms[:, j].max() / f,
                    ex.rms[:, j].max() / f,
                    peak[j],
                ]
            )
        if only is None:
            plot_rms(
                FIGURES / "fidelity_lab.png",
                [m45, ex],
                labels=["micron45", "exact"],
                title="Laboratory run, all sources: micron45 vs exact",
            )
        if only == "mesg1.bias_drift,mesg2.bias_drift":
            plot_rms(
                FIGURES / "fidelity_bias_drift.png",
                [m45, ex],
                labels=["micron45", "exact"],
                title="Laboratory run, independent bias drifts of both MESGs: micron45 vs exact",
            )
    write_csv(
        FIGURES / "fidelity.csv",
        [
            "class",
            "state",
            "terminal micron45",
            "terminal exact",
            "terminal ratio",
            "peak micron45",
            "peak exact",
            "peak ratio",
        ],
        np.array(csv_rows, float),
    )
    header = ["error source class"] + NAMES
    print("### Terminal RMS ratio exact / micron45 (12-h laboratory run)\n")
    print(markdown_table(term_rows, header))
    print("\n### Peak RMS ratio exact / micron45\n")
    print(markdown_table(peak_rows, header))
    print("\n(class numbers in fidelity.csv: " + "; ".join(f"{i} {c[0]}" for i, c in enumerate(CLASSES)) + ")")


def level_case(sc):
    """The classes that differ, for a level, north-pointing case (C_ML = I): which differences are the attitude's."""
    from dataclasses import replace

    level = replace(sc, C_ML=np.eye(3), events=())
    rows_t, rows_p = [], []
    for label, only in CLASSES:
        if only in ("mesg1.bias_drift", "mesg2.bias_drift", "aro", "accelerometer.scale_factor", None):
            term, peak = nav_ratios(propagate(level, "exact", only=only), propagate(level, "micron45", only=only))
            rows_t.append((label, term))
            rows_p.append((label, peak))
    print("\n### Level, north-pointing case (C_ML = I, same RSAs): terminal RMS ratio exact / micron45\n")
    print(markdown_table(rows_t, ["error source class"] + NAMES))
    print("\n(peak RMS ratio)\n")
    print(markdown_table(rows_p, ["error source class"] + NAMES))


def aro_split(sc):
    """The ARO class with each part of the exact model's ARO term switched on alone."""
    runs = []
    for label, terms in ARO_PARTS:
        model = "micron45" if terms is None else Exact(sc, aro_terms=terms)
        runs.append((label, propagate(sc, model, only="aro")))
    base = runs[0][1]
    print("\n### ARO scale factors, both MESGs: parts of the difference (12-h laboratory run)\n")
    rows = []
    for label, r in runs:
        term, peak = nav_ratios(r, base)
        rows.append(
            (
                label,
                [
                    r.rms[-1, 6] / display_factor("nm"),
                    term[6],
                    peak[6],
                    r.rms[-1, 7] / display_factor("nm"),
                    term[7],
                    peak[7],
                    r.rms[:, 3].max() / display_factor("kts"),
                    peak[3],
                    r.rms[:, 5].max() / display_factor("kts"),
                    peak[5],
                ],
            )
        )
    print(
        markdown_table(
            rows,
            [
                "ARO model",
                "dr_N end [nm]",
                "ratio",
                "peak ratio",
                "dr_E end [nm]",
                "ratio",
                "peak ratio",
                "dv_N peak [kts]",
                "ratio",
                "dv_D peak [kts]",
                "ratio",
            ],
        )
    )
    plot_rms(
        FIGURES / "fidelity_aro_split.png",
        [r for _, r in runs],
        labels=[lbl for lbl, _ in runs],
        title="ARO scale factors (both MESGs, 0.1 mrad per axis): the parts of the exact term",
    )


def ripple_period(times, y):
    """Median spacing [min] of the local maxima of an RMS history (rectified Schuler: ≈ 42 min)."""
    k = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    return float(np.median(np.diff(times[k]))) / 60.0 if k.size > 2 else float("nan")


def report_figure(path, results, labels, title, axis_tops=None):
    """The report's figure layout with both models and, dashed, the report's axis tops."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = (("psi", "ψ"), ("dv", "velocity error"), ("dr", "position error"))
    axes_names = {"N": "north", "E": "east", "D": "down"}
    fig, axes = plt.subplots(3, 3, figsize=(12, 8.5), sharex=True, constrained_layout=True)
    for res, label in zip(results, labels):
        t, tlabel = time_axis(res.times)
        for i, (prefix, what) in enumerate(rows):
            for j, a in enumerate("NED"):
                name, ax = f"{prefix}_{a}", axes[i, j]
                unit = res.states[res.index(name)].unit
                ax.plot(t, res.rms_of(name) / display_factor(unit), lw=1.2, label=label)
                ax.set_title(f"RMS {axes_names[a]} {what}", fontsize=10)
                ax.set_ylabel(unit)
                ax.grid(True, alpha=0.3)
                if i == 2:
                    ax.set_xlabel(tlabel)
    for name, top in (axis_tops or {}).items():
        ax = axes[{"psi": 0, "dv": 1, "dr": 2}[name.split("_")[0]], "NED".index(name[-1])]
        ax.axhline(top, color="k", ls="--", lw=0.9, label="report's axis top")
        ax.legend(fontsize=7)
    for ax in axes.flat:
        ax.set_ylim(bottom=0)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report_figures():
    """Fig. 3.3-2 and Fig. 3.3-3 with both models; ramp rates, ripple, peaks against the axes."""
    for fig, what, tops in (
        ("fig_3_3_2", "0.005 deg/hr case-x drift of MESG 1", FIG_332_AXES),
        ("fig_3_3_3", "0.1 mrad x-scale-factor ARO error of MESG 1", None),
    ):
        origin = f"scenarios/{fig}.yaml"
        sc = load_scenario(ROOT / origin)
        ex, m45 = propagate(sc, "exact"), propagate(sc, "micron45")
        report_figure(
            FIGURES / f"{fig}.png",
            [m45, ex],
            ["micron45", "exact"],
            f"Fig. {fig[4:].replace('_', '.')}: {what} — micron45 vs exact",
            tops,
        )
        print(f"\n### {fig} ({origin}, {sc.duration / 60:g} min)\n")
        hdr = [
            "model",
            "ψ_N rate 1st h [deg/hr]",
            "ψ_D rate 1st h [deg/hr]",
            "dv_N peak [kts]",
            "dv_E peak [kts]",
            "dr_N peak [nm]",
            "dr_E peak [nm]",
            "dr_E at 12 h [nm]",
            "dv_N ripple [min]",
            "dr_N ripple [min]",
        ]
        rows = []
        k = int(np.searchsorted(sc.output_times(), 3600.0))
        for label, r in (("micron45", m45), ("exact", ex)):
            rate = [r.rms_of(n)[k] / 3600.0 / DEG_PER_HR for n in ("psi_N", "psi_D")]
            peaks = [
                r.rms_of(n).max() / display_factor(u)
                for n, u in (("dv_N", "kts"), ("dv_E", "kts"), ("dr_N", "nm"), ("dr_E", "nm"))
            ]
            at12 = [r.rms_of("dr_E")[int(np.searchsorted(r.times, 12 * 3600.0))] / display_factor("nm")]
            rip = [ripple_period(r.times, r.rms_of(n)) for n in ("dv_N", "dr_N")]
            rows.append((label, rate + peaks + at12 + rip))
        if tops:
            rows.append(
                (
                    "report's axis top",
                    [np.nan, np.nan] + [tops[n] for n in ("dv_N", "dv_E", "dr_N", "dr_E")] + [np.nan, 42.0, np.nan],
                )
            )
        print(markdown_table(rows, hdr))
        psi_peak = max(r.rms[:, 0:3].max() for r in (ex, m45)) / ARCSEC
        print(f"\nlargest ψ RMS of either model: {psi_peak:.3g} arcsec")


def main():
    FIGURES.mkdir(parents=True, exist_ok=True)
    sc = load_scenario(ROOT / "scenarios" / "lab_anaheim.yaml")
    print("laboratory scenario: scenarios/lab_anaheim.yaml\n")
    source_classes(sc)
    level_case(sc)
    aro_split(sc)
    report_figures()


if __name__ == "__main__":
    main()
