"""What ``micron-cov identify`` reads from a run file and writes: the run's scenario, estimates, the identified scenario.

* :func:`scenario_of_run`: the navigator's scenario at a run's site, attitude and length,
  from the run file's metadata (``latitude``, ``attitude``, ``duration``); what the run does
  not say, the scenario gives (its events inside the run included).
* ``estimates.csv``, ``correlations.csv``, ``summary.json`` and ``identified.yaml``
  (docs/evaluation.md, "Identifying the error model").
"""

from __future__ import annotations

import re

import numpy as np
import yaml

from ..analysis.identify import CHI2_FALSE_ALARM, identified_sigma, run_scenario
from ..errors import ScenarioError, shorten
from ..frames import euler_to_dcm
from ..sources import BLOCKS, CONSTANT_BLOCKS
from ..units import display_factor, parse_quantity
from .files import format_number

__all__ = [
    "IDENTIFY_FILES",
    "run_attitude",
    "run_output_step",
    "scenario_of_run",
    "estimate_rows",
    "write_estimates_csv",
    "write_correlations_csv",
    "identify_summary",
    "identified_document",
    "write_identified_scenario",
    "estimate_lines",
    "combination_lines",
    "identified_levels",
]

#: Every file ``identify`` writes.
IDENTIFY_FILES = ("estimates.csv", "correlations.csv", "summary.json", "identified.yaml")

_ANGLE_WORD = re.compile(r"\b(roll|pitch|heading)\s+([-+]?[0-9.eE+-]+\s*[A-Za-z]+)")


def run_attitude(text, where):
    """The case attitude a run file's ``attitude`` line gives, as a DCM.

    The text names 3-2-1 Euler angles (NED) with units, any of them, in any order:
    ``heading 45 deg``, ``roll 0 deg pitch 0 deg heading 90 deg``; ``level`` is all zero.
    A missing angle is zero.

    Parameters
    ----------
    text : str
        The metadata value.
    where : str
        The run file, for messages.

    Returns
    -------
    ndarray, shape (3, 3)
        C_ML.

    Raises
    ------
    ScenarioError
        If the text names no angle, an angle twice, or holds anything else.
    """
    words = text.strip()
    if words.lower() == "level":
        return np.eye(3)
    angles, rest = {}, _ANGLE_WORD.sub(" ", words).strip(" ,;")
    for name, value in _ANGLE_WORD.findall(words):
        if name in angles:
            raise ScenarioError(f"{where}: attitude", f"'{name}' given twice")
        angles[name] = parse_quantity(value, "angle", f"{where}: attitude {name}")
    if not angles or rest:
        raise ScenarioError(
            f"{where}: attitude",
            f"expected 3-2-1 Euler angles such as 'heading 45 deg' or "
            f"'roll 0 deg pitch 0 deg heading 90 deg', or 'level', "
            f"got '{shorten(words)}'",
        )
    return euler_to_dcm(angles.get("roll", 0.0), angles.get("pitch", 0.0), angles.get("heading", 0.0))


def run_output_step(record, step):
    """The run's sampling interval if its times are equally spaced, else the scenario's step [s].

    Parameters
    ----------
    record : RunRecord
        The run.
    step : float [s]
        The scenario's propagation step.

    Returns
    -------
    float [s]
        A whole multiple of ``step`` (the times must then lie on it; :func:`micron_cov.analysis.identify.run_model`
        says where one does not).
    """
    gaps = np.diff(record.times)
    ratio = gaps[0] / step
    if np.allclose(gaps, gaps[0], rtol=1e-9, atol=1e-9 * step) and abs(ratio - round(ratio)) < 1e-9 * max(1, ratio):
        return float(round(ratio) * step)
    return float(step)


def scenario_of_run(scenario, record):
    """The navigator's scenario at a run's site, attitude and duration.

    Parameters
    ----------
    scenario : Scenario
        The navigator's scenario.
    record : RunRecord
        The run (``meta``: ``latitude`` [rad], ``attitude`` text, ``duration`` [s], all optional).

    Returns
    -------
    Scenario
        :func:`micron_cov.analysis.identify.run_scenario` for the run.

    Raises
    ------
    ScenarioError
        If the run starts before t = 0, ends after its stated duration (the scenario's when it states
        none), or names an attitude that does not parse.
    """
    where = record.name
    if record.times[0] < 0:
        raise ScenarioError(
            f"{where}: row 1", f"expected times from the start of navigation (t >= 0), got {record.times[0]:g} s"
        )
    end = float(record.times[-1])
    if "duration" not in record.meta and end > scenario.duration * (1 + 1e-12):  # the scenario's, as documented
        raise ScenarioError(
            f"{where}: row {len(record.times)}",
            f"expected the last time ({end:g} s) inside the "
            f"scenario's time.duration ({scenario.duration:g} s; the run states no duration)",
        )
    duration = float(record.meta.get("duration", end))
    if end > duration * (1 + 1e-12):
        raise ScenarioError(
            f"{where}: duration", f"expected the last time ({end:g} s) inside the duration ({duration:g} s)"
        )
    attitude = record.meta.get("attitude")
    c_ml = run_attitude(attitude, where) if attitude is not None else None
    try:
        return run_scenario(scenario, end, run_output_step(record, scenario.step), record.meta.get("latitude"), c_ml)
    except ScenarioError as exc:  # a value of the run's, checked as the scenario's key: name the run's
        key = {"site": "latitude", "time": "column t", "attitude": "attitude"}.get(re.split(r"[.\[]", exc.path)[0])
        if key == "latitude" and "latitude" not in record.meta or key == "attitude" and attitude is None:
            raise
        raise ScenarioError(
            f"{where}: {key or 'metadata'}", f"{exc.message} (the run's scenario, key {exc.path})"
        ) from None


def estimate_rows(result):
    """One row per estimated parameter: constants from least squares, then the smoothed Markov sources.

    Parameters
    ----------
    result : Identification
        From :func:`micron_cov.analysis.identify.identify`.

    Returns
    -------
    list of tuple
        ``(source, run, kind, unit, prior σ, estimate, posterior σ, √(estimate² + σ²), observable)``,
        values in the unit. ``run`` is the run's name for an initial error of several runs, else
        empty; kind ``constant`` or ``markov`` (a Markov source's estimate is the time-RMS of its
        smoothed history over all runs, its σ the time-RMS of the smoothed σ).
    """
    rows = []
    raw = tuple(s for b in _constant_blocks() for s in b.names)
    names = [r["name"] for r in result.runs]
    for i, unit in enumerate(result.units):
        f = display_factor(unit)
        run = names[result.run[i]] if result.run[i] >= 0 else ""
        rows.append(
            (
                raw[result.source[i]],
                run,
                "constant",
                unit,
                result.prior[i] / f,
                result.estimate[i] / f,
                result.sigma[i] / f,
                float(np.hypot(result.estimate[i], result.sigma[i])) / f,
                bool(result.observable[i]),
            )
        )
    mk = result.markov
    if mk is not None:
        for i, (name, unit) in enumerate(zip(mk.names, mk.units)):
            f = display_factor(unit)
            rows.append(
                (
                    name,
                    "",
                    "markov",
                    unit,
                    mk.prior[i] / f,
                    mk.rms[i] / f,
                    mk.sigma[i] / f,
                    mk.level[i] / f,
                    bool(mk.resolved[i]),
                )
            )
    return rows


def _constant_blocks():
    return CONSTANT_BLOCKS


def write_estimates_csv(path, result):
    """Write ``estimates.csv``: every parameter's prior σ, estimate, posterior σ and ``√(estimate² + σ²)``.

    Parameters
    ----------
    path : path-like
        Destination.
    result : Identification
        The identification.
    """
    with open(path, "w", newline="") as fh:
        fh.write("source,run,kind,unit,prior_sigma,estimate,posterior_sigma,rms_given_runs,observable\n")
        for name, run, kind, unit, *values, obs in estimate_rows(result):
            fh.write(",".join([name, run, kind, unit] + [format_number(v) for v in values] + [str(obs).lower()]) + "\n")


def write_correlations_csv(path, result):
    """Write ``correlations.csv``: the posterior correlation matrix of the 29 constants.

    Parameters
    ----------
    path : path-like
        Destination.
    result : Identification
        The identification.
    """
    corr = result.correlation
    with open(path, "w", newline="") as fh:
        fh.write("source," + ",".join(result.names) + "\n")
        for name, row in zip(result.names, corr):
            fh.write(name + "," + ",".join(format_number(v) for v in row) + "\n")


def identify_summary(result, scenario_source=None, runs=()):
    """The ``summary.json`` document of an identification.

    Parameters
    ----------
    result : Identification
        The identification.
    scenario_source : str, optional
        The scenario file.
    runs : sequence of str
        The run files.

    Returns
    -------
    dict
        χ² test, unresolved combinations (:meth:`Identification.combinations`) and the null space's
        dimension, round-off tolerance and the next eigenvalue above it, per-run χ², estimates (SI),
        wall time.
    """
    p = result.p_value()
    combos = result.combinations()
    above = result.eigenvalues[result.eigenvalues > result.round_off]
    return {
        "command": "identify",
        "scenario": scenario_source,
        "run_files": list(runs),
        "chi2": {
            "value": result.chi2,
            "dof": result.dof,
            "residual_part": result.chi2_residual,
            "prior_part": result.chi2 - result.chi2_residual,
            "p_value": p,
            "p_value_low": result.p_value_low(),
            "false_alarm": CHI2_FALSE_ALARM,
            "two_sided": True,
            "verdict": result.verdict(),
            "explained": result.explained(),
        },
        "runs": [dict(r, chi2_per_measurement=r["chi2"] / max(r["measurements"], 1)) for r in result.runs],
        "separation_threshold": result.threshold,
        "unresolved": [
            {
                "eigenvalue": c["eigenvalue"],
                "below_round_off": c["below_round_off"],
                "posterior_ratio": c["posterior_ratio"],
                "leading": c["leading"],
                "terms": [{"source": n, "weight": w} for n, w in c["terms"]],
            }
            for c in combos
        ],
        "null_space": {
            "dimension": int(sum(c["below_round_off"] for c in combos)),
            "round_off": result.round_off,
            "next_eigenvalue": float(above[0]) if above.size else None,
            "form": "reduced over the sources: each combination led by its own source, zero weight on "
            "the others' leading sources, unit length, leading weight positive",
        },
        "estimates_si": [
            {
                "source": r[0],
                "run": r[1],
                "kind": r[2],
                "prior_sigma": r[4] * display_factor(r[3]),
                "estimate": r[5] * display_factor(r[3]),
                "posterior_sigma": r[6] * display_factor(r[3]),
                "rms_given_runs": r[7] * display_factor(r[3]),
                "observable": r[8],
            }
            for r in estimate_rows(result)
        ],
        "identified_si": dict(zip(_raw_names(), identified_levels(result))),
        "identified_level": "sqrt(E[x^2 | runs]): sqrt(estimate^2 + posterior_sigma^2), averaged over the runs "
        "for an initial error; a Markov source: sqrt(mean(smoothed^2 + smoothed sigma^2))",
        "wall_time_s": result.wall_time,
    }


def identified_document(scenario, result):
    """The scenario document with every σ replaced by its identified level.

    Parameters
    ----------
    scenario : Scenario
        The navigator's scenario (its ``document`` is self-contained).
    result : Identification
        The identification.

    Returns
    -------
    dict
        A scenario document :func:`micron_cov.scenario.loader.scenario_from_dict` accepts.
    """
    import copy

    units = {s: b.unit for b in BLOCKS for s in b.names}
    levels = {n: (v / display_factor(units[n]), units[n]) for n, v in zip(_raw_names(), identified_levels(result))}
    doc = copy.deepcopy(scenario.document)
    doc["name"] = f"{scenario.name}_identified"
    errors = doc.setdefault("errors", {})
    for block in BLOCKS:
        if block.noise:
            continue  # IMU noise: known noise to identify, never estimated; the document keeps its levels
        texts = [f"{format_number(levels[n][0])} {levels[n][1]}" for n in block.names]
        parts = block.key.split(".")
        node = errors
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        value = texts if block.size == 3 else texts[0]
        if block.markov:
            entry = node.setdefault(parts[-1], {})
            entry["sigma"] = value
        else:
            node[parts[-1]] = value
    return doc


def _raw_names():
    return tuple(s for b in BLOCKS for s in b.names)


def identified_levels(result):
    """The identified σ of all 35 raw sources [SI], in the order of :data:`micron_cov.sources.BLOCKS`.

    Parameters
    ----------
    result : Identification
        The identification.

    Returns
    -------
    ndarray, shape (35,) [SI]
        The 29 constants' ``√E[r² | runs]`` (:func:`micron_cov.analysis.identify.identified_sigma`),
        then the Markov sources' levels (their prior σ when no smoother ran).
    """
    markov = result.markov.level if result.markov is not None else np.zeros(6)
    return np.concatenate([identified_sigma(result), markov])


def write_identified_scenario(path, scenario, result):
    """Write ``identified.yaml``: the scenario with the identified error levels, ready for ``propagate``.

    Parameters
    ----------
    path : path-like
        Destination.
    scenario : Scenario
        The navigator's scenario.
    result : Identification
        The identification.
    """
    doc = identified_document(scenario, result)
    head = (
        f"# {scenario.name} with the error levels identified by micron-cov identify:\n"
        f"# every sigma is sqrt(estimate^2 + posterior sigma^2) (a Markov source: of its smoothed history)\n"
    )
    with open(path, "w") as fh:
        fh.write(head)
        yaml.safe_dump(doc, fh, sort_keys=False, default_flow_style=None, allow_unicode=True, width=1000)


def estimate_lines(result, per_run_limit=2):
    """The terminal table of the estimates.

    Parameters
    ----------
    result : Identification
        The identification.
    per_run_limit : int
        Up to this many runs every run's initial errors have their own rows; with more, one row per
        initial error gives the RMS over the runs of the estimates and of the posterior σ.

    Returns
    -------
    list of str
        Header and one line per source (sources of zero prior σ left out).
    """
    lines = [f"  {'source':<36} {'unit':<9} {'prior σ':>10} {'estimate':>11} {'posterior σ':>11} {'observable':>10}"]
    rows = estimate_rows(result)
    many = len(result.runs) > per_run_limit
    pooled = {}
    for name, run, kind, unit, prior, est, sig, _, obs in rows:
        if prior == 0:
            continue
        if run and many:
            pooled.setdefault((name, unit, prior), []).append((est, sig, obs))
            continue
        label = f"{name}@{run}" if run else name
        tag = ("yes" if obs else "no") if kind == "constant" else ("smoothed" if obs else "prior")
        lines.append(f"  {label:<36} {unit:<9} {prior:10.4g} {est:11.4g} {sig:11.4g} {tag:>10}")
    for (name, unit, prior), vals in pooled.items():
        v = np.array([(e, s) for e, s, _ in vals])
        rms_e, rms_s = np.sqrt((v**2).mean(axis=0))
        n_obs = sum(o for _, _, o in vals)
        label = f"{name} (rms of {len(vals)} runs)"
        lines.append(f"  {label:<36} {unit:<9} {prior:10.4g} {rms_e:11.4g} {rms_s:11.4g} {f'{n_obs}/{len(vals)}':>10}")
    return lines


def combination_lines(result, top=6):
    """Terminal lines of the combinations the runs cannot separate.

    Parameters
    ----------
    result : Identification
        The identification.
    top : int
        Largest number of combinations printed.

    Returns
    -------
    list of str
        One line per combination, its terms ``weight × source/σ`` (the leading source first); an
        information below round-off as ``λ ≈ 0``, never as the signed round-off; a last line on the
        round-off tolerance when any is.
    """
    combos = result.combinations()
    lines = []
    for c in combos[:top]:
        terms = " ".join(f"{w:+.2f}·{n}" for n, w in c["terms"])
        lam = "λ ≈ 0" if c["below_round_off"] else f"λ = {c['eigenvalue']:.2e}"
        lines.append(f"  {lam:<13}  σ_post/σ_prior = {c['posterior_ratio']:.3f}:  {terms}")
    if len(combos) > top:
        lines.append(f"  … and {len(combos) - top} more (summary.json)")
    null = sum(c["below_round_off"] for c in combos)
    if null:
        above = result.eigenvalues[result.eigenvalues > result.round_off]
        gap = f"; the next λ is {above[0]:.2g}" if above.size else ""
        lines.append(
            f"  λ ≈ 0: below the round-off tolerance {result.round_off:.2g}{gap}; these {null} are a basis "
            f"reduced over the sources, each led by its own source, with no weight on the others' leading "
            f"sources"
        )
    return lines
