"""Terminal tables: what the commands print, as lines of text (the CLI echoes them).

Every function returns a list of str without trailing newlines, so the tables
can be printed, logged or tested without a terminal.
"""

from __future__ import annotations

import numpy as np

from ..units import display_factor
from .results import FAMILYWISE_FALSE_ALARM, MONTECARLO_BAND_LEVEL, budget_table, sweep_table

__all__ = ["budget_lines", "compare_lines", "montecarlo_lines", "familywise_pass", "sweep_lines",
           "source_lines", "sweep_key_lines"]


def budget_lines(budget, top):
    """Sources and groups of an error budget, largest mean variance share first.

    Parameters
    ----------
    budget : Budget
        From :func:`micron_cov.analysis.budget.error_budget`.
    top : int
        Source rows shown (the others are counted).

    Returns
    -------
    list of str
        Header, unit line, the sources, the total of the full run, the groups.
    """
    header, rows = budget_table(budget)
    share = budget.shares().mean(axis=1)
    lines = [f"  {'source':<28} {'share':>6} " + " ".join(f"{h.split(' ')[0]:>9}" for h in header[2:]),
             f"  {'':<28} {'[%]':>6} " + " ".join(f"{h.split(' ')[1]:>9}" for h in header[2:])]
    order = [i for i in budget.order() if budget.sources[i].sigma > 0]
    for i in order[:top]:
        lines.append(f"  {rows[i][0]:<28} {100 * share[i]:6.2f} " + " ".join(f"{v:9.3g}" for v in rows[i][2:]))
    if len(order) > top:
        lines.append(f"  … {len(order) - top} smaller sources in budget.csv")
    lines.append(f"  {'total (full run)':<28} {100.0:6.2f} " + " ".join(f"{v:9.3g}" for v in rows[-1][2:]))
    _, grows = budget_table(budget, grouped=True)
    gshare = budget.shares(grouped=True).mean(axis=1)
    lines.append("  by group:")
    for g in budget.order(grouped=True):
        if gshare[g] > 0:
            lines.append(f"  {grows[g][0]:<28} {100 * gshare[g]:6.2f} " + " ".join(f"{v:9.3g}" for v in grows[g][2:]))
    return lines


def _ratio_text(x):
    return f"{x:7.3f}" if x == x else f"{'n/a':>7}"


def compare_lines(comparison, title=None):
    """Terminal and peak RMS of each model and their ratios (exact / micron45).

    Parameters
    ----------
    comparison : Comparison
        Both runs (:func:`micron_cov.analysis.compare.compare_models`).
    title : str, optional
        First line.

    Returns
    -------
    list of str
        The table, one line per navigation state.
    """
    lines = [title] if title else []
    lines.append(f"  {'':<7} {'':<7} {'terminal RMS':^33}  {'peak RMS':^33}")
    lines.append(f"  {'state':<7} {'unit':<7} {'micron45':>12} {'exact':>12} {'ratio':>7}  "
                 f"{'micron45':>12} {'exact':>12} {'ratio':>7}")
    for r in comparison.rows():
        lines.append(f"  {r['state']:<7} {r['unit']:<7} {r['terminal_micron45']:12.5g} {r['terminal_exact']:12.5g} "
                     f"{_ratio_text(r['terminal_ratio'])}  {r['peak_micron45']:12.5g} {r['peak_exact']:12.5g} "
                     f"{_ratio_text(r['peak_ratio'])}")
    return lines


def familywise_pass(result):
    """True when every navigation (time, state) point is inside its Bonferroni band.

    Parameters
    ----------
    result : MonteCarloResult
        A Monte Carlo run.

    Returns
    -------
    bool
        The family-wise check at :data:`micron_cov.io.results.FAMILYWISE_FALSE_ALARM`.
    """
    nav = [s.name for s in result.states[:9]]
    return bool(result.inside(result.familywise_level(FAMILYWISE_FALSE_ALARM), nav).all())


def montecarlo_lines(result, level=MONTECARLO_BAND_LEVEL):
    """Terminal ensemble and covariance RMS of the navigation errors, and the band check.

    Parameters
    ----------
    result : MonteCarloResult
        A Monte Carlo run.
    level : float
        Band level [-].

    Returns
    -------
    list of str
        Run line, the table, the all-points line.
    """
    sc = result.scenario
    lo, hi = result.band(level)
    inside = result.inside(level, [s.name for s in result.states[:9]])
    pct = f"{100 * level:g}%"
    lines = [f"{sc.name}: model {result.model}, N = {result.n_samples}, seed {result.seed}, "
             f"{result.n_steps} steps in {result.wall_time:.2f} s "
             f"({result.samples_steps_per_second:.3g} samples·steps/s)",
             f"  {'state':<7} {'unit':<7} {'MC rms':>11} {'cov rms':>11} {'MC/cov':>7} "
             f"{pct + ' band of MC/cov':>19} {'inside':>7}"]
    for j, s in enumerate(result.states[:9]):
        f = display_factor(s.unit)
        mc, cov = result.rms[-1, j], result.cov_rms[-1, j]
        ratio = mc / cov if cov > 0 else float("nan")
        b_lo, b_hi = (lo[-1, j] / cov, hi[-1, j] / cov) if cov > 0 else (np.nan, np.nan)
        lines.append(f"  {s.name:<7} {s.unit:<7} {mc / f:11.5g} {cov / f:11.5g} {ratio:7.4f} "
                     f"{b_lo:9.4f} – {b_hi:<7.4f} {100 * inside[:, j].mean():6.1f}%")
    lines.append(f"  all {inside.size} (time, state) points: {100 * inside.mean():.2f}% inside the {pct} band; "
                 f"family-wise check (false alarm {FAMILYWISE_FALSE_ALARM:g}): "
                 f"{'pass' if familywise_pass(result) else 'FAIL'}")
    return lines


def sweep_lines(points, settings, outputs, at, name):
    """The sweep table: swept values, the RMS of each output state, errors.

    Parameters
    ----------
    points : sequence of SweepPoint
        From :func:`micron_cov.analysis.sweep.run_sweep`.
    settings : sequence of Setting
        The swept keys.
    outputs : sequence of str
        Output state names.
    at : {"end", "peak"}
        Which RMS the points hold (for the title line).
    name : str
        Scenario name (for the title line).

    Returns
    -------
    list of str
        Title, header, one line per point.
    """
    header, rows = sweep_table(points, settings, outputs)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    widths = [min(w, 24) if i < len(settings) else w for i, w in enumerate(widths)]
    ran = sum(p.error is None for p in points)
    lines = [f"{name}: {ran} of {len(points)} points ran, RMS at the {at}",
             "  " + " ".join(h.rjust(w) for h, w in zip(header[:-1], widths)) + "  error"]
    for row in rows:
        vals = [row[i][:widths[i]].rjust(widths[i]) if i < len(settings) else
                (f"{float(row[i]):.5g}" if row[i] else "-").rjust(widths[i]) for i in range(len(header) - 1)]
        lines.append("  " + " ".join(vals) + ("  " + row[-1] if row[-1] else ""))
    return lines


def source_lines(scenario):
    """Every raw error source of a scenario: name, group, block key, 1σ in display units, non-zero.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.

    Returns
    -------
    list of str
        Header and one line per source, in the order of ``propagate --only``'s names.
    """
    from .. import sources as src

    block_of = {n: b for b in src.BLOCKS for n in b.names}
    lines = [f"  {'source':<30} {'group':<15} {'block key':<27} {'1σ':>12} {'unit':<9} {'kind':<8} non-zero"]
    for s in src.all_sources(scenario):
        b = block_of[s.name]
        kind = "Markov" if s.markov else "constant"
        lines.append(f"  {s.name:<30} {s.group:<15} {b.key:<27} {s.sigma / display_factor(s.unit):12.6g} "
                     f"{s.unit:<9} {kind:<8} {'yes' if s.sigma != 0 else 'no'}")
    return lines


def _document_value(document, key):
    """The value of a dotted key in a scenario document as text, or ``—`` when the file leaves it unset."""
    node = document
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return "—"
        node = node[part]
    if isinstance(node, (list, tuple)):
        return "[" + ", ".join(map(str, node)) + "]"
    return str(node)


def sweep_key_lines(keys, document=None):
    """The keys ``sweep --set`` accepts, how many entries each holds and its value in a scenario.

    Parameters
    ----------
    keys : dict
        ``{key: size}`` as :data:`micron_cov.analysis.sweep.SWEEP_KEYS`.
    document : dict, optional
        A scenario's merged document (``Scenario.document``) for the value column.

    Returns
    -------
    list of str
        Header and one line per key: the key, ``1`` or ``3`` (``KEY[0]`` … ``KEY[2]``
        set one entry), the value in the scenario (``—``: not in the file, the default applies).
    """
    width = max(len(k) for k in keys) + 1
    lines = [f"  {'key':<{width}} {'entries':>7}  value in this scenario"]
    for key, size in keys.items():
        value = "merged into errors" if key == "instruments" else _document_value(document or {}, key)
        lines.append(f"  {key:<{width}} {size:>7}  {value}")
    lines.append("  —: not in the file, the default applies (attitude.euler.*: a C_ML is converted to its 3-2-1 angles)")
    return lines
