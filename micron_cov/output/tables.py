"""Terminal tables: what the commands print, as lines of text (the CLI echoes them).

Every function returns a list of str without trailing newlines, so the tables
can be printed, logged or tested without a terminal.
"""

from __future__ import annotations

import numpy as np

from .. import sources as src
from ..durations import duration_text
from ..earth import ecef_position
from ..mcsp.errors import CONSTANT_FIELDS, MARKOV_FIELDS, fixed_errors
from ..models.registry import model_class
from ..trajectory import Scorsby, Trajectory, Turntable
from ..units import display_factor
from ..vibration import scenario_vibration
from .budget_files import budget_table
from .montecarlo_files import FAMILYWISE_FALSE_ALARM, MONTECARLO_BAND_LEVEL
from .simulation_files import report_errors
from .sweep_files import sweep_table

__all__ = [
    "budget_lines",
    "compare_lines",
    "montecarlo_lines",
    "familywise_pass",
    "sweep_lines",
    "source_lines",
    "sweep_key_lines",
    "trajectory_lines",
    "trajectory_summary",
    "segment_text",
    "STANDARD_GRAVITY",
    "SUMMARY_INTERVALS",
    "measurement_lines",
]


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
    lines = [
        f"  {'source':<28} {'share':>6} " + " ".join(f"{h.split(' ')[0]:>9}" for h in header[2:]),
        f"  {'':<28} {'[%]':>6} " + " ".join(f"{h.split(' ')[1]:>9}" for h in header[2:]),
    ]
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
    lines.append(
        f"  {'state':<7} {'unit':<7} {'micron45':>12} {'exact':>12} {'ratio':>7}  "
        f"{'micron45':>12} {'exact':>12} {'ratio':>7}"
    )
    for r in comparison.rows():
        lines.append(
            f"  {r['state']:<7} {r['unit']:<7} {r['terminal_micron45']:12.5g} {r['terminal_exact']:12.5g} "
            f"{_ratio_text(r['terminal_ratio'])}  {r['peak_micron45']:12.5g} {r['peak_exact']:12.5g} "
            f"{_ratio_text(r['peak_ratio'])}"
        )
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
        The family-wise check at :data:`micron_cov.output.montecarlo_files.FAMILYWISE_FALSE_ALARM`.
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
    lines = [
        f"{sc.name}: model {result.model}, N = {result.n_samples}, seed {result.seed}, "
        f"{result.n_steps} steps in {result.wall_time:.2f} s "
        f"({result.samples_steps_per_second:.3g} samples·steps/s)",
        f"  {'state':<7} {'unit':<7} {'MC rms':>11} {'cov rms':>11} {'MC/cov':>7} "
        f"{pct + ' band of MC/cov':>19} {'inside':>7}",
    ]
    for j, s in enumerate(result.states[:9]):
        f = display_factor(s.unit)
        mc, cov = result.rms[-1, j], result.cov_rms[-1, j]
        ratio = mc / cov if cov > 0 else float("nan")
        b_lo, b_hi = (lo[-1, j] / cov, hi[-1, j] / cov) if cov > 0 else (np.nan, np.nan)
        lines.append(
            f"  {s.name:<7} {s.unit:<7} {mc / f:11.5g} {cov / f:11.5g} {ratio:7.4f} "
            f"{b_lo:9.4f} – {b_hi:<7.4f} {100 * inside[:, j].mean():6.1f}%"
        )
    lines.append(
        f"  all {inside.size} (time, state) points: {100 * inside.mean():.2f}% inside the {pct} band; "
        f"family-wise check (false alarm {FAMILYWISE_FALSE_ALARM:g}): "
        f"{'pass' if familywise_pass(result) else 'FAIL'}"
    )
    return lines


def sweep_lines(points, settings, outputs, at, name, quantity="RMS"):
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
    quantity : str
        What each output is, for the title line (``RMS``; ``|error| of one simulated trial``).

    Returns
    -------
    list of str
        Title, header, one line per point.
    """
    header, rows = sweep_table(points, settings, outputs)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    widths = [min(w, 24) if i < len(settings) else w for i, w in enumerate(widths)]
    ran = sum(p.error is None for p in points)
    lines = [
        f"{name}: {ran} of {len(points)} points ran, {quantity} at the {at}",
        "  " + " ".join(h.rjust(w) for h, w in zip(header[:-1], widths)) + "  error",
    ]
    for row in rows:
        vals = [
            row[i][: widths[i]].rjust(widths[i])
            if i < len(settings)
            else (f"{float(row[i]):.5g}" if row[i] else "-").rjust(widths[i])
            for i in range(len(header) - 1)
        ]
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
    block_of = {n: b for b in src.BLOCKS for n in b.names}
    kinds = {"markov": "Markov", "white": "white", "random_walk": "walk"}
    rows = []
    for s in src.all_sources(scenario):
        b = block_of[s.name]
        sigma = f"{s.sigma / display_factor(s.unit):.6g}"
        rows.append((s.name, s.group, b.key, sigma, s.unit, kinds.get(b.process, "constant"), s.sigma != 0))
    head = ("source", "group", "block key", "1σ", "unit", "kind")
    # every column as wide as its widest entry: every source of every block is a row, so only the σ
    # column's width depends on the scenario; the σ right-aligned against its unit
    w = [max(len(h), *(len(r[j]) for r in rows)) for j, h in enumerate(head)]
    lines = [
        f"  {head[0]:<{w[0]}}  {head[1]:<{w[1]}}  {head[2]:<{w[2]}}  {head[3]:>{w[3]}} {head[4]:<{w[4]}}  {head[5]:<{w[5]}}  non-zero"
    ]
    for name, group, key, sigma, unit, kind, live in rows:
        lines.append(
            f"  {name:<{w[0]}}  {group:<{w[1]}}  {key:<{w[2]}}  {sigma:>{w[3]}} {unit:<{w[4]}}  {kind:<{w[5]}}  {'yes' if live else 'no'}"
        )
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
    lines.append(
        "  —: not in the file, the default applies (attitude.euler.*: a C_ML is converted to its 3-2-1 angles)"
    )
    return lines


#: Standard gravity: the g in which specific forces are shown [m/s²].
STANDARD_GRAVITY = 9.80665
#: Sample intervals over a motion for its summary (Simpson's rule between samples).
SUMMARY_INTERVALS = 4000


def _time_text(t):
    return duration_text(t)


def _summary_times(motion, duration):
    """Sample times and Simpson weights over ``[0, duration]``, knots at the segment boundaries."""
    knots = [0.0, *(float(b) for b in getattr(motion, "boundaries", ()) if 0.0 < b < duration), duration]
    knots = sorted(set(knots))
    times, weights = [], []
    for a, b in zip(knots[:-1], knots[1:]):
        n = 2 * max(1, int(np.ceil(SUMMARY_INTERVALS * (b - a) / duration / 2)))
        t = np.linspace(a, b, n + 1)
        w = np.ones(n + 1)
        w[1:-1:2], w[2:-1:2] = 4.0, 2.0
        times.append(t)
        weights.append(w * (b - a) / (3 * n))
    # just before every interior boundary: the end of the segment that stops there
    before = [k - 1e-9 * max(1.0, duration) for k in knots[1:-1]]
    return np.concatenate(times), np.concatenate(weights), np.array(before)


def trajectory_summary(motion, duration=None):
    """What a motion does, in numbers: distances, altitude range, extreme specific force and body rates.

    The motion is sampled at about :data:`SUMMARY_INTERVALS` intervals with knots at its
    segment boundaries (and just before each, for the end of the segment that stops
    there); the distance along the path is Simpson's rule on the speed |v_L| (exact for
    a segment trajectory, whose speed is linear in each segment).

    Parameters
    ----------
    motion : Motion
        A segment trajectory, table motion or recorded trajectory.
    duration : float, optional [s]
        The part of the motion that is run, ``[0, duration]``; default all of it.

    Returns
    -------
    dict
        ``duration`` [s]; ``distance_along`` [m], ∫|v_L| dt; ``distance_straight`` [m],
        the straight line (earth-fixed chord) from the start to the end position;
        ``altitude`` (min, max) [m]; ``specific_force`` (min, max) of |f| [m/s²];
        ``body_rate`` [rad/s], shape (3,), the largest |ω_IB^B| about each body axis;
        ``body_rate_norm`` [rad/s], the largest |ω_IB^B|; ``start``, ``end``: the
        :class:`~micron_cov.trajectory.KinematicState` at both ends.
    """
    duration = float(motion.duration if duration is None else min(duration, motion.duration))
    t, w, before = _summary_times(motion, duration)
    s = motion.state(t)
    both = motion.state(np.concatenate([t, before])) if before.size else s
    f = np.linalg.norm(both.specific_force, axis=-1)
    rate = np.abs(both.omega_ib_body)
    ends = motion.state(np.array([0.0, duration]))
    ecef = ecef_position(motion.earth, ends.latitude, ends.longitude, ends.altitude)
    return {
        "duration": duration,
        "distance_along": float(w @ np.linalg.norm(s.velocity, axis=-1)),
        "distance_straight": float(np.linalg.norm(ecef[1] - ecef[0])),
        "altitude": (float(both.altitude.min()), float(both.altitude.max())),
        "specific_force": (float(f.min()), float(f.max())),
        "body_rate": rate.max(axis=0),
        "body_rate_norm": float(np.linalg.norm(both.omega_ib_body, axis=-1).max()),
        "start": ends.at_index(0),
        "end": ends.at_index(1),
    }


#: Angles in check's lines are shown to this resolution [deg]: below it a value is the round-off
#: of the motion's integration (a heading of 5.684e-14 deg after a 120-deg turn from 240), shown as 0.
ANGLE_RESOLUTION = 1e-9


def _deg(x):
    return round(float(np.degrees(x)) / ANGLE_RESOLUTION) * ANGLE_RESOLUTION + 0.0


def _heading_text(x):
    return f"{_deg(x) % 360.0 + 0.0:.4g}"


def segment_text(segment, start, end):
    """What one segment of a trajectory does, in display units.

    Parameters
    ----------
    segment : Segment
        The segment (its rates, SI).
    start, end : KinematicState
        The motion at the segment's start and end (speed, angles, altitude: continuous
        across a boundary, so the next segment's start serves as the end).

    Returns
    -------
    str
        E.g. ``turn +3 deg/s, heading 0 → 180 deg; altitude 1000 m`` or
        ``steady at 200 m/s``.
    """
    v0, v1 = (float(np.linalg.norm(x.velocity)) for x in (start, end))
    parts = []
    if segment.acceleration:
        parts.append(f"speed {v0:.4g} → {v1:.4g} m/s ({segment.acceleration:+.4g} m/s^2)")
    if segment.heading_rate:
        parts.append(
            f"turn {_deg(segment.heading_rate):+.4g} deg/s, heading {_heading_text(start.euler[2])} → "
            f"{_heading_text(end.euler[2])} deg"
        )
    if segment.pitch_rate:
        parts.append(
            f"pitch {_deg(segment.pitch_rate):+.4g} deg/s, {_deg(start.euler[1]):.4g} → {_deg(end.euler[1]):.4g} deg"
        )
    roll0, roll1 = _deg(start.euler[0]), _deg(end.euler[0])
    if segment.roll_acceleration:
        parts.append(f"roll {roll0:.4g} → {roll1:.4g} deg ({_deg(segment.roll_acceleration):+.4g} deg/s^2)")
    elif abs(roll1 - roll0) > 1e-9:
        parts.append(f"roll {roll0:.4g} → {roll1:.4g} deg ({_deg(start.euler_rates[0]):+.4g} deg/s)")
    h0, h1 = float(start.altitude), float(end.altitude)
    if abs(h1 - h0) > 1e-6:
        parts.append(f"altitude {h0:.6g} → {h1:.6g} m")
    if not parts:
        parts.append(f"steady at {v0:.4g} m/s" if v0 > 0 else "at rest")
    elif not segment.acceleration and v0 > 0:
        parts.append(f"at {v0:.4g} m/s")
    return "; ".join(parts)


def _kind_lines(motion, duration):
    """The motion's kind and, for a segment trajectory, its start and segments."""
    run = "" if duration >= motion.duration else f" (the run uses 0 to {_time_text(duration)})"
    if isinstance(motion, Trajectory):
        st = motion.start
        count = len(motion.segments)
        lines = [
            f"  trajectory {count} segment{'s' if count != 1 else ''}, {_time_text(motion.duration)}{run}",
            f"  start      latitude {_deg(st.latitude):.6g} deg, longitude {_deg(st.longitude):.6g} deg, "
            f"altitude {st.altitude:.6g} m, speed {st.speed:.6g} m/s, heading {_deg(st.heading):.6g} deg, "
            f"pitch {_deg(st.pitch):.6g} deg, roll {_deg(st.roll):.6g} deg",
            f"  segments   {'#':>3}  {'start':>10}  {'duration':>10}  what it does",
        ]
        b = np.asarray(motion.boundaries, float)
        starts = motion.state(b[:-1])
        ends = motion.state(b[1:])  # speed, angles and altitude are continuous across a boundary
        for i, seg in enumerate(motion.segments):
            lines.append(
                f"             {i:>3}  {_time_text(b[i]):>10}  {_time_text(seg.duration):>10}  "
                f"{segment_text(seg, starts.at_index(i), ends.at_index(i))}"
            )
        return lines
    lat, lon, h = getattr(motion, "site", None) or (None,) * 3
    site = (
        f" at latitude {_deg(lat):.6g} deg, longitude {_deg(lon):.6g} deg, altitude {h:.6g} m"
        if lat is not None
        else ""
    )
    if isinstance(motion, Turntable):
        what = (
            f"turntable{site}: heading rate {_deg(motion.heading_rate):+.6g} deg/s from heading "
            f"{_deg(motion.heading0):.6g} deg, table top pitch {_deg(motion.pitch):.6g} deg, "
            f"roll {_deg(motion.roll):.6g} deg"
        )
    elif isinstance(motion, Scorsby):
        axes = ", ".join(
            f"{name} {_deg(a.amplitude):.4g} deg every {a.period:.4g} s"
            for name, a in zip(("roll", "pitch", "heading"), motion.axes)
            if a.amplitude
        )
        what = f"Scorsby motion{site}: {axes or 'no oscillation'}"
    elif hasattr(motion, "sample_times"):
        n = len(motion.sample_times)
        what = (
            f"recorded trajectory {motion.source or ''}".rstrip()
            + f": {n} samples, largest step {float(np.diff(motion.sample_times).max()):.4g} s"
        )
    else:
        what = type(motion).__name__
    return [f"  trajectory {what}, {_time_text(motion.duration)}{run}"]


def _earth_text(earth):
    if earth.flattening == 0.0:
        return (
            f"{earth.name}, R = {earth.semi_major_axis:.10g} m, g = {earth.surface_gravity:.10g} m/s^2, "
            f"Ω = {earth.rate:.10g} rad/s"
        )
    return (
        f"{earth.name}, a = {earth.semi_major_axis:.10g} m, f = 1/{1 / earth.flattening:.12g}, "
        f"Ω = {earth.rate:.10g} rad/s"
    )


def trajectory_lines(scenario):
    """What ``micron-cov check`` prints about the motion of a moving scenario.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario; a stationary one (``trajectory`` None) gives no lines.

    Returns
    -------
    list of str
        The motion's kind; for a segment trajectory its start and one line per segment
        (index, start, duration, what it does); the duration, the distance along the
        path and from start to end, the altitude range, the extreme specific force
        |f| [g] and body rates [deg/s] (:func:`trajectory_summary`), and the earth model.
    """
    motion = scenario.trajectory
    if motion is None:
        return []
    duration = min(float(scenario.duration), motion.duration)
    s = trajectory_summary(motion, duration)
    (h_lo, h_hi), (f_lo, f_hi), w = s["altitude"], s["specific_force"], np.degrees(s["body_rate"])
    g = STANDARD_GRAVITY
    return [
        *_kind_lines(motion, duration),
        f"  distance   {s['distance_along'] / 1000:.6g} km along the path, {s['distance_straight'] / 1000:.6g} km "
        f"from start to end (straight line), over {_time_text(duration)}",
        f"  altitude   {h_lo:.6g} to {h_hi:.6g} m",
        f"  force      |f| {f_lo / g:.5g} to {f_hi / g:.5g} g ({f_lo:.6g} to {f_hi:.6g} m/s^2; g = {g} m/s^2)",
        f"  body rate  largest |ω_IB| about x {w[0]:.4g}, y {w[1]:.4g}, z {w[2]:.4g} deg/s; "
        f"|ω_IB| up to {np.degrees(s['body_rate_norm']):.4g} deg/s",
        f"  earth      {_earth_text(motion.earth)}",
    ]


# --- the direct simulation (micron-cov simulate, micron-cov check) -----------------------------------
__all__ += ["report_error_lines", "simulation_lines"]


def report_error_lines(times, errors, title="the report's table", signed=True):
    """The terminal and maximum errors of one trial as the report's MCSP tables give them.

    Parameters
    ----------
    times : ndarray, shape (n,) [s]
        Output times.
    errors : ndarray, shape (n, 9) [rad, m/s, m]
        Signed navigation errors (:data:`micron_cov.mcsp.NAVIGATION_STATES` order).
    title : str
        First line.
    signed : bool
        Signed errors (one trial) show their sign, ``+`` included; an RMS (``False``) has none.

    Returns
    -------
    list of str
        A title, a header and one line per quantity of
        :data:`micron_cov.output.simulation_files.REPORT_QUANTITIES` (ft, ft/s).
    """
    maximum = "signed value at the largest magnitude" if signed else "the largest value"
    sign = "+" if signed else ""
    lines = [
        f"  {title} (ft, ft/s; maximum: {maximum}):",
        f"    {'quantity':<24}{'unit':<6}{'terminal':>12}{'maximum':>12}{'at [s]':>10}",
    ]
    for row in report_errors(times, errors):
        lines.append(
            f"    {row['quantity']:<24}{row['unit']:<6}{row['terminal']:>{sign}12.4g}{row['maximum']:>{sign}12.4g}"
            f"{row['time_of_maximum_s']:>10.6g}"
        )
    return lines


def simulation_lines(scenario):
    """What ``micron-cov simulate`` will run from a scenario's ``simulation`` block (none: no lines).

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.

    Returns
    -------
    list of str
        The loop frequencies with their ratios and, with ``simulation.vibration``, the
        pendulum (f_p, a_n,max, LMA, β_max, pivot axis, arm); empty when the scenario has no
        ``simulation`` block.
    """
    spec = scenario.simulation
    if not spec.given:
        return []
    r = spec.rates
    lines = [
        f"  simulation TLF {r['tlf']:g} Hz, FLF {r['flf']:g} Hz, SLF {r['slf']:g} Hz "
        f"(TLF/FLF {r['tlf'] / r['flf']:g}, FLF/SLF {r['flf'] / r['slf']:g}); "
        + ("errors fixed by simulation.errors" if spec.errors is not None else "errors drawn from the 1σ (--seed)")
    ]
    if spec.truth_segments:  # trajectory.segments[i].tlf
        rates = ", ".join(f"{f:g}" for _, f in spec.truth_segments)
        lines.append(f"             truth loop per trajectory segment: {rates} Hz")
    vib = scenario_vibration(scenario)
    if vib is None:
        lines.append("             no vibration")
    else:
        a_n = vib["moment_arm"] * (2.0 * np.pi * vib["frequency"]) ** 2 * vib["max_angle"]
        lines.append(
            f"             vibration {vib['frequency']:g} Hz, a_n,max {a_n / STANDARD_GRAVITY:.6g} g, "
            f"LMA {vib['moment_arm']:.6g} m, beta_max {vib['max_angle']:.4g} rad, "
            f"pivot axis {_direction_text(vib['axis'])}, arm {_direction_text(vib['arm'])}"
            + (f", phase {np.degrees(vib['phase']):.6g} deg" if vib["phase"] else "")
        )
    impl = spec.implementation
    if not impl.ideal:
        lines.append(
            f"             computer: {impl.integration} slow loop, {impl.projection} projection, "
            f"{impl.arithmetic}; Δv pulse {impl.accelerometer_quantum:g} m/s, "
            f"readout resolution {impl.readout_quantum:g} rad"
        )
    if spec.start != "truth":
        lines.append("             navigator starts at rest (simulation.start: rest; the truth moves)")
    lines += _fixed_error_lines(scenario)
    return lines


def _direction_text(d):
    """An axis name as itself, a vector as ``[1, -1, 0]``."""
    return d if isinstance(d, str) else "[" + ", ".join(f"{x:.6g}" for x in d) + "]"


def _fixed_error_lines(scenario):
    """The non-zero values of ``simulation.errors``, one line per block, in display units."""
    fixed = fixed_errors(scenario)
    if fixed is None:
        return []
    units = {b.key: b.unit for b in (*src.CONSTANT_BLOCKS, *src.MARKOV_BLOCKS)}
    lines = []
    for key, name in {**CONSTANT_FIELDS, **MARKOV_FIELDS}.items():
        value = np.atleast_1d(getattr(fixed, name))
        if np.any(value != 0):
            shown = ", ".join(f"{x / display_factor(units[key]):+.6g}" for x in value)
            lines.append(f"             fixed {key:<26} [{shown}] {units[key]}")
    return lines or ["             fixed errors: every value zero"]


def _times_text(times):
    """Count and first/last time of a measurement's updates."""
    times = np.asarray(times, float)
    if times.size == 0:
        return "no updates"
    span = (
        f"at {_time_text(float(times[0]))}"
        if times.size == 1
        else f"{_time_text(float(times[0]))} to {_time_text(float(times[-1]))}"
    )
    return f"{times.size} update{'s' if times.size != 1 else ''}, {span}"


def _measurement_text(spec):
    unit = spec.kind.unit  # the display unit of its σ
    sigma = np.asarray(spec.sigma, float) / display_factor(unit)
    shown = f"{sigma[0]:.6g}" if np.all(sigma == sigma[0]) else "[" + ", ".join(f"{s:.6g}" for s in sigma) + "]"
    return f"{spec.type} {','.join(spec.axes)}, sigma {shown} {unit}, {_times_text(spec.times)}"


def measurement_lines(scenario):
    """The measurements, the alignment and the filter block of a scenario, as ``micron-cov check`` prints them.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.

    Returns
    -------
    list of str
        The vertical channel's damping; one line per measurement (type, axes, σ in m, m/s or
        arcsec, number of updates, first and last time [display time unit]); with an
        ``alignment`` block its duration, updates and starting σ and whether the run starts
        from it; with a ``filter`` block its states, process noise and initial σ overrides.
    """
    lines = []
    damping = scenario.vertical_damping
    lines.append(
        "  damping    "
        + (
            "altimeter loop (Appendix A)"
            if damping == "altimeter"
            else "none: the pure inertial vertical channel (gains zero; tau, zeta unused)"
        )
    )
    measurements = scenario.measurements
    lines.append(f"  measurements {len(measurements)}" if measurements else "  measurements none (unaided)")
    for spec in measurements:
        lines.append(f"    {spec.key:<24} {_measurement_text(spec)}")
    lines += _alignment_lines(scenario)
    lines += _filter_lines(scenario)
    return lines


def _alignment_lines(scenario):
    block = scenario.alignment
    if block is None:
        return []
    start = block.initial
    lines = [
        f"  alignment  {_time_text(block.duration)} at the site and attitude, step {_time_text(block.step)}, "
        f"output every {_time_text(block.output_step)}; the run "
        + (
            "starts from its final covariance (errors.initial: from_alignment)"
            if scenario.from_alignment
            else "does not use it (errors.initial is typed)"
        )
    ]
    for spec in block.measurements:
        lines.append(f"    {spec.key:<24} {_measurement_text(spec)}")
    psi = np.asarray(start["initial.psi"], float) / display_factor("arcsec")
    vel = np.asarray(start["initial.velocity"], float)
    pos = np.asarray(start["initial.position"], float)
    fmt = lambda v: ", ".join(f"{x:.6g}" for x in v)  # noqa: E731
    lines.append(f"    {'starts from':<24} psi [{fmt(psi)}] arcsec, velocity [{fmt(vel)}] m/s, position [{fmt(pos)}] m")
    return lines


def _filter_lines(scenario):
    spec = scenario.filter
    if spec is None:
        return []

    units = {s.name: s.unit for s in getattr(model_class(scenario.model), "states", ())}
    lines = [f"  filter     {len(spec.states)} states: {', '.join(spec.states)}"]

    def shown(name, value):
        unit = units.get(name)
        return f"{value:.6g} SI" if unit is None else f"{value / display_factor(unit):.6g} {unit}"

    for name, q in spec.process_noise.items():
        lines.append(
            f"    {'process noise':<24} {name}: σ grows {shown(name, float(np.sqrt(q * 3600.0)))} "
            f"per hr (density {q:.6g} SI²/s)"
        )
    for name, sigma in spec.initial_sigma.items():
        lines.append(f"    {'initial sigma':<24} {name}: {shown(name, float(sigma))}")
    return lines
