"""Numbers, tables and figures of docs/trajectories.md, "What motion does to the error budget".

    .venv/bin/python docs/figures/make_trajectories.py [--only NAME ...] [--cache DIR] [--step NAME=SECONDS ...]
        [--pyins DIR] [--no-figures]

For every shipped moving scenario (``model: exact``) and, beside it, the stationary
laboratory case (scenarios/lab_anaheim.yaml) run with the exact model at the trajectory's
start latitude over the same duration, it propagates the covariance once with every source
and once per source group (``propagate(scenario, only=[...])``), and prints, per trajectory,
the terminal and peak RMS of the attitude, velocity and position errors (each the RSS of
its three components) per group, moving and stationary, and their ratio. A second
stationary reference, the laboratory case with the case frame at the trajectory's start
attitude C_ML(0), separates what the attitude does from what the motion does.

Writes into docs/figures/: ``traj_NAME_groups.png`` (terminal RMS per group, moving against
stationary) and ``traj_NAME_rms.png`` (the nine RMS histories, moving against stationary).
``--cache DIR`` keeps each run's RMS histories in DIR (npz) and reuses them; ``--step``
replaces a trajectory's ``time.step`` (and prints how far its full run is from the shipped
step's). It first prints the Schuler frequency at Anaheim on the sphere and on WGS 84 and, with
``--pyins DIR`` (a checkout of github.com/nmayorov/pyins, kept outside this repository, with
its dependencies installed), compares ``micron_cov.earth.wgs84()`` with ``pyins.earth``.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import hashlib
import time
from pathlib import Path

import numpy as np

from micron_cov import load_scenario
from micron_cov.analysis.propagate import propagate
from micron_cov.output.plots.layout import pyplot, save
from micron_cov.output.plots.rms import rms_figure
from micron_cov.scenario.loader import scenario_from_dict

HERE = Path(__file__).resolve().parent
SCENARIOS = HERE.parents[1] / "scenarios"
TRAJECTORIES = (
    "turn_5min",
    "trajectory_4",
    "trajectory_4a",
    "scorsby_lab",
    "yaw_rate_lab",
    "van_triangle",
    "flight_4h",
)
#: Source groups of the tables: label -> ``only`` selection (sources.py groups and block keys).
GROUPS = {
    "initial errors": ["initial"],
    "MESG drift": ["mesg1_drift", "mesg2_drift"],
    "ARO": ["aro"],
    "mass unbalance": ["mass_unbalance"],
    "accelerometer bias": ["accelerometer.bias"],
    "scale factor": ["accelerometer.scale_factor"],
    "random drift": ["random_drift"],
    "random accelerometer noise": ["accelerometer.random"],
    "altimeter": ["altimeter"],
}
BLOCKS = {"psi": ("psi_N", "psi_E", "psi_D"), "dv": ("dv_N", "dv_E", "dv_D"), "dr": ("dr_N", "dr_E", "dr_D")}
#: Display of each block: unit label, SI per unit.
DISPLAY = {"psi": ("arcsec", np.pi / 180 / 3600), "dv": ("m/s", 1.0), "dr": ("m", 1.0)}


@dataclasses.dataclass
class Run:
    """RMS histories of one propagation (navigation states only).

    Parameters
    ----------
    times : ndarray, shape (N,) [s]
        Output times.
    variance : dict of str to ndarray, shape (N,) [SI²]
        Variance of each navigation state.
    seconds : float [s]
        Wall time of the propagation (0 when read from the cache).
    """

    times: np.ndarray
    variance: dict
    seconds: float = 0.0

    def block_rms(self, block):
        """RSS of a block's three RMS histories [SI], shape (N,)."""
        return np.sqrt(sum(self.variance[n] for n in BLOCKS[block]))


def stationary(moving, c_ml=None):
    """The laboratory case, ``model: exact``, at the moving scenario's start latitude and duration.

    Parameters
    ----------
    moving : Scenario
        A shipped moving scenario.
    c_ml : ndarray, shape (3, 3), optional
        Case attitude to put the laboratory in (default: the laboratory's Eq. 3.3-8).

    Returns
    -------
    Scenario
        The stationary reference.
    """
    lab = load_scenario(SCENARIOS / "lab_anaheim.yaml")
    doc = copy.deepcopy(lab.document)
    doc["model"] = "exact"
    doc["name"] = f"lab_at_{moving.name}"
    doc["site"] = {"latitude": f"{float(np.degrees(moving.latitude))!r} deg"}
    doc["time"] = {"duration": f"{float(moving.duration)!r} s", "step": f"{float(moving.step)!r} s"}
    if moving.output_step is not None:
        doc["time"]["output_step"] = f"{float(moving.output_step)!r} s"
    scenario = scenario_from_dict(doc, source=str(SCENARIOS / "lab_anaheim.yaml"))
    if c_ml is not None:
        scenario = dataclasses.replace(scenario, C_ML=np.array(c_ml), name=f"{doc['name']}_start_attitude")
    return scenario


def run(scenario, only, cache):
    """Propagate (or read from the cache): the nine navigation variances, and the Result (None if cached)."""
    key = hashlib.sha1(f"{scenario.name}|{scenario.step}|{scenario.duration}|{only}".encode()).hexdigest()[:16]
    path = Path(cache) / f"{scenario.name}_{key}.npz" if cache else None
    if path is not None and path.exists():
        data = np.load(path)
        return Run(data["times"], {n: data[n] for n in data.files if n != "times"}), None
    start = time.perf_counter()
    result = propagate(scenario, only=only)
    seconds = time.perf_counter() - start
    names = [n for b in BLOCKS.values() for n in b]
    out = Run(result.times, {n: result.variance[:, result.index(n)] for n in names}, seconds)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, times=out.times, **out.variance)
    return out, result


def runs_of(scenario, cache, by_budget=False):
    """Every group's run and the full run; the full run's Result for the figures.

    With ``by_budget`` the constant sources' groups come from one error-budget pass
    (:func:`constant_groups`), the random drift from its own run and the random accelerometer
    noise is what the full run has beyond them (the sources are independent, so variances add).
    """
    full, full_result = run(scenario, None, cache)
    if not by_budget:
        return full, full_result, {label: run(scenario, only, cache)[0] for label, only in GROUPS.items()}
    found = constant_groups(scenario, cache)
    found["random drift"] = run(scenario, GROUPS["random drift"], cache)[0]
    rest = {n: np.maximum(v - sum(g.variance[n] for g in found.values()), 0.0) for n, v in full.variance.items()}
    found["random accelerometer noise"] = Run(full.times, rest)
    return full, full_result, {label: found[label] for label in GROUPS}


MARKOV_GROUPS = ("random drift", "random accelerometer noise")


def constant_groups(scenario, cache):
    """The constant sources' groups from one :func:`error_budget` pass (Markov sources set to zero)."""
    from micron_cov.analysis.budget import error_budget

    labels = [g for g in GROUPS if g not in MARKOV_GROUPS]
    key = hashlib.sha1(f"budget|{scenario.name}|{scenario.step}|{scenario.duration}".encode()).hexdigest()[:16]
    path = Path(cache) / f"{scenario.name}_budget_{key}.npz" if cache else None
    if path is not None and path.exists():
        data = np.load(path)
        return {g: Run(data["times"], {n: data[f"{g}|{n}"] for b in BLOCKS.values() for n in b}) for g in labels}
    errors = dict(scenario.errors)
    for block in ("random_drift", "accelerometer.random"):
        errors[block] = np.zeros_like(errors[block])
    budget = error_budget(dataclasses.replace(scenario, errors=errors))
    out = {}
    for g in labels:
        rows = [
            i
            for i, s in enumerate(budget.sources)
            if any(s.group == o or s.name.startswith(o + ".") for o in GROUPS[g])
        ]
        var = budget.variance[:, rows, :].sum(axis=1)
        out[g] = Run(budget.times, {n: var[:, j] for j, n in enumerate(budget.state_names)})
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, times=budget.times, **{f"{g}|{n}": r.variance[n] for g, r in out.items() for n in r.variance})
    return out


def figure_result(scenario, result):
    """The full Result of a scenario for :func:`rms_figure` (propagated again if it came from the cache)."""
    return result if result is not None else propagate(scenario)


def fmt(value):
    """Three significant digits, plain notation where readable."""
    if value == 0:
        return "0"
    return f"{value:.3g}" if 1e-3 <= abs(value) < 1e5 else f"{value:.2e}"


def ratio(a, b):
    """a/b as text (— where b is zero)."""
    return "—" if b == 0 else f"{a / b:.3g}"


def stat(run_, block, which):
    """Terminal or peak of a block's RSS RMS, in its display unit."""
    y = run_.block_rms(block) / DISPLAY[block][1]
    return float(y[-1] if which == "terminal" else y.max())


def table(name, moving, lab, rest, which):
    """Markdown table of one trajectory: per group, moving, stationary and their ratio."""
    head = ["source"]
    for b in BLOCKS:
        unit = DISPLAY[b][0]
        head += [f"{b} moving [{unit}]", "lab", "×"]
    if which == "terminal":
        head += ["× rest at C_ML(0) (ψ / v / r)"]
    lines = [
        f"**{name}**, {which} RMS (RSS of the three components):",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    rows = list(GROUPS) + ["all sources"]
    for g in rows:
        m = moving[1][g] if g in GROUPS else moving[0]
        s = lab[1][g] if g in GROUPS else lab[0]
        r = rest[1][g] if g in GROUPS else rest[0]
        cells = [f"**{g}**" if g == "all sources" else g]
        for b in BLOCKS:
            vm, vs = stat(m, b, which), stat(s, b, which)
            cells += [fmt(vm), fmt(vs), ratio(vm, vs)]
        if which == "terminal":
            cells += [" / ".join(ratio(stat(m, b, which), stat(r, b, which)) for b in BLOCKS)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def additivity(full, groups):
    """Largest relative gap between the full run's variance and the sum of the group variances."""
    worst = 0.0
    for n, v in full.variance.items():
        total = sum(g.variance[n] for g in groups.values())
        scale = max(float(v.max()), 1e-300)
        worst = max(worst, float(np.max(np.abs(total - v))) / scale)
    return worst


def step_change(fine, coarse):
    """Largest |RMS difference| between two runs on the same output grid, over each state's peak RMS."""
    if not np.allclose(fine.times, coarse.times):
        raise ValueError("the two runs have different output times")
    worst = 0.0
    for n, v in fine.variance.items():
        a, b = np.sqrt(v), np.sqrt(coarse.variance[n])
        worst = max(worst, float(np.max(np.abs(a - b))) / max(float(a.max()), 1e-300))
    return worst


def plot_groups(path, name, moving, lab):
    """Horizontal bars: terminal RMS per group, moving against stationary, one panel per block."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharey=True, constrained_layout=True)
    labels = list(GROUPS)
    y = np.arange(len(labels))
    for ax, b in zip(axes, BLOCKS):
        vm = np.array([stat(moving[g], b, "terminal") for g in labels])
        vs = np.array([stat(lab[g], b, "terminal") for g in labels])
        floor = max(vm.max(), vs.max()) * 1e-7
        ax.barh(y - 0.2, np.maximum(vm, floor), height=0.4, label="moving", color="C3")
        ax.barh(y + 0.2, np.maximum(vs, floor), height=0.4, label="stationary lab", color="C0")
        for offset, values in ((-0.2, vm), (0.2, vs)):
            for k in np.flatnonzero(values < floor):
                ax.text(
                    floor * 1.5,
                    y[k] + offset,
                    "0" if values[k] == 0 else "< 1e-7 of the largest",
                    va="center",
                    fontsize=6.5,
                    color="0.3",
                )
        ax.set_xscale("log")
        ax.set_xlim(left=floor)
        ax.set_title(
            {"psi": "attitude ψ", "dv": "velocity δv", "dr": "position δr"}[b] + f" [{DISPLAY[b][0]}]", fontsize=10
        )
        ax.grid(True, axis="x", alpha=0.3)
    axes[0].set_yticks(y, labels)
    axes[0].invert_yaxis()
    axes[0].legend(fontsize=8, loc="lower right")
    fig.suptitle(f"{name} (exact): terminal RMS per source group (RSS of the three components)")
    save(fig, path)


def schuler_at_anaheim(latitude_deg=33.835):
    """Print ω_s = √(g/r) at Anaheim on the sphere and on WGS 84 (r = R_N, R_E, √(R_N R_E))."""
    from micron_cov.earth import sphere, wgs84

    ball, ellipsoid, lat = sphere(), wgs84(), np.radians(latitude_deg)
    w_sphere = np.sqrt(ball.surface_gravity / ball.semi_major_axis)
    print(
        f"Schuler at {latitude_deg} deg, h = 0: sphere g {ball.surface_gravity:.6f} m/s^2, r {ball.semi_major_axis:.1f} m, "
        f"omega_s {w_sphere:.6e} rad/s, period {2 * np.pi / w_sphere / 60:.3f} min"
    )
    r_n, r_e = (float(r) for r in ellipsoid.radii(lat))
    g = float(ellipsoid.gravity(lat, 0.0))
    for label, r in (("R_N", r_n), ("R_E", r_e), ("sqrt(R_N R_E)", np.sqrt(r_n * r_e))):
        w = np.sqrt(g / r)
        print(
            f"  wgs84 g {g:.6f} m/s^2, r = {label} {r:.1f} m: omega_s {w:.6e} rad/s, period {2 * np.pi / w / 60:.3f} "
            f"min, {100 * (w / w_sphere - 1):+.3f} % against the sphere"
        )


def against_pyins(checkout):
    """Print micron_cov.earth.wgs84() against pyins.earth (a pyins checkout outside this repository)."""
    import sys

    from micron_cov.earth import wgs84

    sys.path.insert(0, str(checkout))
    import pyins
    import pyins.earth as pe

    ellipsoid = wgs84()
    print(f"pyins {pyins.__version__} from {pyins.__file__}")
    print(f"E2: micron-cov f(2-f) {ellipsoid.eccentricity_squared:.16e}, pyins {pe.E2:.16e}")
    grid = np.linspace(-89.9, 89.9, 3597)
    r_n, r_e = ellipsoid.radii(np.radians(grid))
    p_n, p_e, _ = pe.principal_radii(grid, 0.0)
    print(
        f"latitude grid of {grid.size}, h = 0: largest relative radius difference R_N "
        f"{np.max(np.abs(r_n / p_n - 1)):.1e}, R_E {np.max(np.abs(r_e / p_e - 1)):.1e}; largest gravity difference "
        f"{np.max(np.abs(ellipsoid.gravity(np.radians(grid), 0.0) - pe.gravity(grid, 0.0))):.1e} m/s^2"
    )
    print("| latitude | h = 1 km | h = 10 km |  (micron-cov − pyins normal gravity, mGal)")
    for lat in (0.0, 33.835, 45.0, 60.0, 89.9):
        d = [(float(ellipsoid.gravity(np.radians(lat), h)) - float(pe.gravity(lat, h))) * 1e5 for h in (1e3, 1e4)]
        print(f"| {lat:g}° | {d[0]:+.2f} mGal | {d[1]:+.2f} mGal |")
    lat = np.radians(33.835)
    ours = float(ellipsoid.gravity(lat, -0.5) - ellipsoid.gravity(lat, 0.5)) * 1e5
    theirs = float(pe.gravity(33.835, -0.5) - pe.gravity(33.835, 0.5)) * 1e5
    print(
        f"free-air gradient at 33.835 deg: micron-cov {ours:.5f} mGal/m, pyins {theirs:.5f} mGal/m; "
        f"pyins g there {float(pe.gravity(33.835, 0.0)):.6f} m/s^2"
    )


def main(argv=None):
    """Run every trajectory and its references, print the tables, write the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=list(TRAJECTORIES))
    parser.add_argument("--cache", default=None)
    parser.add_argument("--step", nargs="*", default=[], help="NAME=SECONDS")
    parser.add_argument("--no-figures", action="store_true")
    parser.add_argument(
        "--by-budget", nargs="*", default=[], help="trajectories whose constant groups come from one error-budget pass"
    )
    parser.add_argument(
        "--check-budget",
        nargs="*",
        default=[],
        help="trajectories on which to compare the budget way with one run per group",
    )
    parser.add_argument("--pyins", default=None, help="a pyins checkout to compare the earth model with")
    args = parser.parse_args(argv)
    schuler_at_anaheim()
    if args.pyins:
        against_pyins(args.pyins)
    print()
    steps = dict(item.split("=") for item in args.step)
    for name in args.only:
        moving_sc = load_scenario(SCENARIOS / f"{name}.yaml")
        shipped = moving_sc
        if name in steps:
            moving_sc = dataclasses.replace(moving_sc, step=float(steps[name]))
        lab_sc = stationary(moving_sc)
        rest_sc = stationary(moving_sc, c_ml=moving_sc.C_ML)
        t0 = time.perf_counter()
        m_full, m_result, m_groups = runs_of(moving_sc, args.cache, by_budget=name in args.by_budget)
        t_moving = time.perf_counter() - t0
        s_full, s_result, s_groups = runs_of(lab_sc, args.cache)
        r_full, _, r_groups = runs_of(rest_sc, args.cache)
        out = moving_sc.output_step or moving_sc.step
        print(
            f"## {name}: {moving_sc.duration:g} s, step {moving_sc.step:g} s, output every {out:g} s, "
            f"earth {moving_sc.earth.name if moving_sc.earth else 'sphere'}, start latitude "
            f"{np.degrees(moving_sc.latitude):.4f} deg; moving runs {t_moving:.0f} s wall "
            f"(full run {m_full.seconds:.0f} s)"
        )
        print(
            f"sum of group variances vs full run, largest gap / peak: moving {additivity(m_full, m_groups):.1e}, "
            f"lab {additivity(s_full, s_groups):.1e}"
        )
        if name in steps:
            print(
                f"time.step {moving_sc.step:g} s against the shipped {shipped.step:g} s, all sources: largest RMS "
                f"difference / state peak {step_change(run(shipped, None, args.cache)[0], m_full):.1e}"
            )
        if name in args.check_budget:
            other = runs_of(moving_sc, args.cache, by_budget=name not in args.by_budget)[2]
            gap = max(
                float(np.max(np.abs(np.sqrt(m_groups[g].variance[n]) - np.sqrt(other[g].variance[n]))))
                / float(np.sqrt(m_full.variance[n]).max())
                for g in GROUPS
                for n in m_full.variance
            )
            print(
                f"groups from one error-budget pass against one run per group: largest RMS difference / "
                f"the full run's state peak {gap:.1e}"
            )
        if name in args.by_budget:
            print(
                "constant sources' groups from one error-budget pass, random drift from its own run, random "
                "accelerometer noise the full run's remainder"
            )
        for which in ("terminal", "peak"):
            print()
            print(table(name, (m_full, m_groups), (s_full, s_groups), (r_full, r_groups), which))
        states = [n for b in BLOCKS.values() for n in b]
        print()
        print(
            "per state, terminal RMS moving / lab (all sources): "
            + ", ".join(f"{n} {np.sqrt(m_full.variance[n][-1]) / np.sqrt(s_full.variance[n][-1]):.3g}" for n in states)
        )
        print(flush=True)
        if not args.no_figures:
            plot_groups(HERE / f"traj_{name}_groups.png", name, m_groups, s_groups)
            fig = rms_figure(
                [figure_result(moving_sc, m_result), figure_result(lab_sc, s_result)],
                labels=[f"{name} (moving)", "stationary lab, same latitude and duration"],
                title=f"{name} (exact): RMS errors, moving against the stationary laboratory case",
            )
            save(fig, HERE / f"traj_{name}_rms.png")


if __name__ == "__main__":
    main()
