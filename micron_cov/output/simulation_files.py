"""Result files of the direct simulation: errors.csv, an ensemble's rms.csv, the report's table, summary.json.

Each writer writes one file, at the path it is given (inside a
:class:`~micron_cov.output.outdir.ResultWriter`'s staging directory).
"""

from __future__ import annotations

import platform

import numpy as np

from .. import __version__
from ..mcsp.simulate import NAVIGATION_STATES
from ..scenario.trajectory_file import write_trajectory_file
from ..units import display_factor
from ..vibration import scenario_vibration
from .files import display_columns, inputs_hash, write_csv, write_json

__all__ = [
    "errors_table",
    "write_errors_csv",
    "simulation_summary",
    "write_simulation_summary",
    "ensemble_rms_table",
    "write_ensemble_rms_csv",
    "ensemble_summary",
    "write_ensemble_summary",
    "REPORT_QUANTITIES",
    "report_errors",
    "write_errors_table_csv",
    "simulation_block",
    "write_simulation_outputs",
]


def errors_table(trial, states):
    """Header and rows of ``errors.csv``: signed navigation errors, the columns of ``rms.csv``.

    Parameters
    ----------
    trial : Trial
        One MCSP trial (:func:`micron_cov.mcsp.simulate`).
    states : sequence of StateInfo
        The nine navigation states with their display units (:func:`micron_cov.states.nav_states`).

    Returns
    -------
    header : list of str
        ``t [s]`` then ``STATE [UNIT]``.
    data : ndarray, shape (N, 10)
        Time [s] and the signed errors in display units.
    """
    return display_columns(trial.times, trial.errors, states)


def write_errors_csv(path, trial, states):
    """Write ``errors.csv`` (:func:`errors_table`).

    Parameters
    ----------
    path : path-like
        Destination.
    trial : Trial
        One MCSP trial.
    states : sequence of StateInfo
        Navigation states with display units.
    """
    write_csv(path, *errors_table(trial, states))


def simulation_summary(trial, scenario, states, seed=None):
    """Contents of the ``summary.json`` of ``micron-cov simulate``.

    Parameters
    ----------
    trial : Trial
        One MCSP trial.
    scenario : Scenario
        Its scenario.
    states : sequence of StateInfo
        Navigation states with display units.
    seed : int, optional
        Seed the errors were drawn with (None: none drawn).

    Returns
    -------
    dict
        Name, loop frequencies [Hz], seed, the simulation block as run
        (:func:`simulation_block`), final time, terminal and maximum absolute errors (SI) with
        the time of each maximum, the report's table (:func:`report_errors`), display units
        and the run log.
    """
    names = [s.name for s in states]
    err = np.asarray(trial.errors, float)
    peak = np.argmax(np.abs(err), axis=0)
    return {
        "name": scenario.name,
        "rates_hz": {"tlf": trial.rates.tlf, "flf": trial.rates.flf, "slf": trial.rates.slf},
        "seed": seed,
        "simulation": simulation_block(scenario, trial.rates, seed),
        "t_final_s": float(trial.times[-1]),
        "n_outputs": int(trial.times.size),
        "terminal_error_si": {n: float(err[-1, j]) for j, n in enumerate(names)},
        "max_abs_error_si": {n: float(abs(err[peak[j], j])) for j, n in enumerate(names)},
        "max_abs_error_time_s": {n: float(trial.times[peak[j]]) for j, n in enumerate(names)},
        "report_errors": {
            row["quantity"]: {k: row[k] for k in ("unit", "terminal", "maximum", "time_of_maximum_s")}
            for row in report_errors(trial.times, err)
        },
        "display_units": {s.name: s.unit for s in states},
        "run": {
            "version": __version__,
            "scenario": scenario.source,
            "inputs_sha256": inputs_hash(scenario),
            "python": platform.python_version(),
            "numpy": np.__version__,
        },
    }


def write_simulation_summary(path, trial, scenario, states, seed=None):
    """Write the ``summary.json`` of ``micron-cov simulate`` (:func:`simulation_summary`, indented).

    Parameters
    ----------
    path : path-like
        Destination.
    trial : Trial
        One MCSP trial.
    scenario : Scenario
        Its scenario.
    states : sequence of StateInfo
        Navigation states with display units.
    seed : int, optional
        Seed the errors were drawn with.
    """
    write_json(path, simulation_summary(trial, scenario, states, seed))


def ensemble_rms_table(ensemble, states):
    """Header and rows of an ensemble's ``rms.csv`` (the columns of ``propagate``'s nine navigation states).

    Parameters
    ----------
    ensemble : Ensemble
        From :func:`micron_cov.mcsp.simulate_ensemble`.
    states : sequence of StateInfo
        The nine navigation states with their display units.

    Returns
    -------
    header : list of str
        ``t [s]`` then ``STATE [UNIT]``.
    data : ndarray, shape (N, 10)
        Time [s] and the RMS over trials in display units.
    """
    return display_columns(ensemble.times, ensemble.rms, states)


def write_ensemble_rms_csv(path, ensemble, states):
    """Write an ensemble's ``rms.csv`` (:func:`ensemble_rms_table`, 12 significant digits).

    Parameters
    ----------
    path : path-like
        Destination.
    ensemble : Ensemble
        The ensemble.
    states : sequence of StateInfo
        Navigation states with display units.
    """
    write_csv(path, *ensemble_rms_table(ensemble, states))


def ensemble_summary(ensemble, scenario, states, wall_time=None):
    """Contents of the ``summary.json`` of ``micron-cov simulate --trials N``.

    Parameters
    ----------
    ensemble : Ensemble
        The ensemble.
    scenario : Scenario
        Its scenario.
    states : sequence of StateInfo
        Navigation states with display units.
    wall_time : float, optional [s]
        Wall time of the run.

    Returns
    -------
    dict
        Name, ``trials``, seed, loop frequencies [Hz], trials per chunk, final time,
        ``terminal_rms_si`` and ``peak_rms_si`` (SI), display units and the run log.
    """
    names = [s.name for s in states]
    rms = np.asarray(ensemble.rms, float)
    rates = ensemble.rates
    return {
        "name": scenario.name,
        "trials": int(ensemble.trials),
        "seed": ensemble.seed,
        "rates_hz": {"tlf": rates.tlf, "flf": rates.flf, "slf": rates.slf},
        "chunk": int(ensemble.chunk),
        "t_final_s": float(ensemble.times[-1]),
        "n_outputs": int(ensemble.times.size),
        "terminal_rms_si": {n: float(rms[-1, j]) for j, n in enumerate(names)},
        "peak_rms_si": {n: float(rms[:, j].max()) for j, n in enumerate(names)},
        "display_units": {s.name: s.unit for s in states},
        "run": {
            "version": __version__,
            "scenario": scenario.source,
            "inputs_sha256": inputs_hash(scenario),
            "wall_time_s": None if wall_time is None else round(float(wall_time), 6),
            "python": platform.python_version(),
            "numpy": np.__version__,
        },
    }


def write_ensemble_summary(path, ensemble, scenario, states, wall_time=None):
    """Write the ``summary.json`` of an ensemble (:func:`ensemble_summary`, indented).

    Parameters
    ----------
    path : path-like
        Destination.
    ensemble : Ensemble
        The ensemble.
    scenario : Scenario
        Its scenario.
    states : sequence of StateInfo
        Navigation states with display units.
    wall_time : float, optional [s]
        Wall time of the run.
    """
    write_json(path, ensemble_summary(ensemble, scenario, states, wall_time))


#: The quantities of the report's MCSP tables: name, unit, how each is formed from the nine errors.
#: "radial" is Table 2.2-2's: the horizontal magnitude √(N² + E²) (its rows give exactly that).
REPORT_QUANTITIES = (
    ("north position error", "ft", ("dr_N",)),
    ("east position error", "ft", ("dr_E",)),
    ("radial position error", "ft", ("dr_N", "dr_E")),
    ("north velocity error", "ft/s", ("dv_N",)),
    ("east velocity error", "ft/s", ("dv_E",)),
    ("radial velocity error", "ft/s", ("dv_N", "dv_E")),
)


def report_errors(times, errors):
    """Terminal and maximum errors as the report's MCSP tables give them (ft, ft/s).

    Tables 2.2-2 and 2.4-3 give the terminal north, east (and in 2.2-2 radial) position and
    velocity errors of one trial, Table 2.3-2 the maximum: here the signed value where the
    magnitude is largest over the output times (the radial ones are magnitudes).

    Parameters
    ----------
    times : ndarray, shape (n,) [s]
        Output times.
    errors : ndarray, shape (n, 9) [rad, m/s, m]
        Signed ψ, δv, δr in L (:data:`micron_cov.mcsp.NAVIGATION_STATES` order).

    Returns
    -------
    list of dict
        One per :data:`REPORT_QUANTITIES` row: ``quantity``, ``unit``, ``terminal``, ``maximum``
        (display unit) and ``time_of_maximum_s`` [s].
    """
    errors = np.asarray(errors, float)
    rows = []
    for quantity, unit, parts in REPORT_QUANTITIES:
        cols = errors[:, [NAVIGATION_STATES.index(p) for p in parts]] / display_factor(unit)
        value = cols[:, 0] if len(parts) == 1 else np.hypot(cols[:, 0], cols[:, 1])
        k = int(np.argmax(np.abs(value)))
        rows.append(
            {
                "quantity": quantity,
                "unit": unit,
                "terminal": float(value[-1]),
                "maximum": float(value[k]),
                "time_of_maximum_s": float(times[k]),
            }
        )
    return rows


def write_errors_table_csv(path, times, errors):
    """Write ``errors_table.csv``: :func:`report_errors`, one row per quantity, 6 significant digits.

    Parameters
    ----------
    path : path-like
        Destination.
    times : ndarray, shape (n,) [s]
        Output times.
    errors : ndarray, shape (n, 9) [rad, m/s, m]
        Signed navigation errors.
    """
    with open(path, "w", newline="") as fh:
        fh.write("quantity,unit,terminal,maximum,time of maximum [s]\n")
        for row in report_errors(times, errors):
            fh.write(
                f"{row['quantity']},{row['unit']},{row['terminal']:.6g},{row['maximum']:.6g},"
                f"{row['time_of_maximum_s']:.6g}\n"
            )


def simulation_block(scenario, rates, seed=None):
    """The ``simulation`` block as run: loop frequencies, vibration, seed and how the errors were drawn.

    Parameters
    ----------
    scenario : Scenario
        The scenario (its ``simulation.vibration``, when present).
    rates : Rates
        Loop frequencies used.
    seed : int, optional
        Seed of the draw.

    Returns
    -------
    dict
        ``rates_hz``; ``vibration`` (``frequency_hz``, ``max_normal_acceleration_m_s2``,
        ``moment_arm_m``, ``max_angle_rad``, ``axis``, ``arm``, ``phase_rad``) or None; ``start``
        (``truth`` or ``rest``, ``simulation.start``); ``seed``; ``truth_segments`` (``start_s``,
        ``tlf_hz`` of each trajectory segment) when ``trajectory.segments[i].tlf`` is given;
        ``error_draw``: ``seeded: …`` (the errors drawn from the scenario's 1σ with
        ``numpy.random.default_rng(SeedSequence(seed))``) or ``fixed: …`` (the signed values
        of ``simulation.errors``); ``implementation`` (the choices of
        ``simulation.mechanization`` and ``simulation.quantization``) when any is not the default.
    """
    vib = scenario_vibration(scenario)
    if vib is not None:
        omega = 2.0 * np.pi * vib["frequency"]
        vib = {
            "frequency_hz": vib["frequency"],
            "max_normal_acceleration_m_s2": float(vib["moment_arm"] * omega**2 * vib["max_angle"]),
            "moment_arm_m": vib["moment_arm"],
            "max_angle_rad": vib["max_angle"],
            "axis": vib["axis"],
            "arm": vib["arm"],
            "phase_rad": vib["phase"],
        }
    fixed = scenario.simulation.errors is not None
    draw = (
        "fixed: the signed values of simulation.errors (blocks not given zero); "
        if fixed
        else "seeded: every error drawn from the scenario's 1σ, SeedSequence(seed); "
    )
    block = {
        "rates_hz": {"tlf": rates.tlf, "flf": rates.flf, "slf": rates.slf},
        "vibration": vib,
        "start": scenario.simulation.start,
        "seed": seed,
        "error_draw": draw + "Markov noise from SeedSequence(seed).spawn(1)[0]",
    }
    if getattr(rates, "truth_segments", ()):  # trajectory.segments[i].tlf: the truth rate of each segment
        block["truth_segments"] = [{"start_s": t, "tlf_hz": f} for t, f in rates.truth_segments]
    impl = scenario.simulation.implementation
    if not impl.ideal:  # simulation.mechanization, simulation.quantization as run (SI)
        block["implementation"] = {
            "integration": impl.integration,
            "projection": impl.projection,
            "arithmetic": impl.arithmetic,
            "accelerometer_quantum_m_s": impl.accelerometer_quantum,
            "readout_quantum_rad": impl.readout_quantum,
        }
    return block


def write_simulation_outputs(writer, trial, scenario, states, seed, motion):
    """Write every file of a single ``micron-cov simulate`` trial through a ResultWriter.

    Parameters
    ----------
    writer : ResultWriter
        The open output directory.
    trial : Trial
        The trial.
    scenario : Scenario
        Its scenario.
    states : sequence of StateInfo
        Navigation states with display units.
    seed : int
        Seed of the draw.
    motion : Motion
        The true motion flown (with the vibration, when the scenario has one).

    Returns
    -------
    list of str
        The files written, in order.
    """
    write_errors_csv(writer.path("errors.csv"), trial, states)
    write_errors_table_csv(writer.path("errors_table.csv"), trial.times, trial.errors)
    write_trajectory_file(writer.path("trajectory.csv"), motion, trial.times)
    write_simulation_summary(writer.path("summary.json"), trial, scenario, states, seed)
    return ["errors.csv", "errors_table.csv", "trajectory.csv", "summary.json"]
