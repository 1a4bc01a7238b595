"""Scenario files: the loader that reads YAML into a :class:`~micron_cov.scenario.spec.Scenario`.

A scenario (docs/scenario.md) is read once, validated completely, and turned into
a frozen :class:`Scenario` whose every number is SI. Nothing downstream sees
units or YAML.

The whole file format is the table :data:`SCHEMA` below: every allowed key,
what kind of value it holds, and whether it is required. Validation walks the
document against that table (unknown keys, types, units, signs), then a few
functions check what involves more than one value (rotations, RSAs, times,
events, correlation times).

Extensions to the docs/scenario.md contract (all optional):

* ``instruments:`` -- a path or list of paths to instrument error-model files
  (relative to the scenario's directory) with keys ``name``, ``description``
  and ``errors``; their errors are merged in order and the scenario's own
  ``errors`` override them per leaf key.
* ``output: {units: {system: ..., psi: ..., dv: ..., dr: ..., dr_D: ...}}`` -- display units of
  results, per state (:func:`micron_cov.states.state_units`; :func:`with_units` sets them for one run).
* A triad may be given as one string, meaning the same value on all three axes.
* ``errors.accelerometer.random.correlation_time`` may be a triad (model ``exact``).
* An empty block (``errors:`` with everything commented out) means an absent block.
* Numbers such as ``1e-5`` (no dot) are numbers, as in YAML 1.2, not text.
* ``time.output_step`` -- record results only every output_step (a whole multiple
  of ``time.step``, default ``step``) while still propagating at ``step``: a
  30-day run at 1 s steps need not keep 2.6 million rows.
* ``trajectory`` -- besides ``start``/``segments`` and ``file`` of the contract:
  ``table`` (a turntable at a fixed site turning at a constant ``yaw_rate``) and
  ``scorsby`` (sinusoidal roll, pitch and yaw at a fixed site), and ``max_gap``
  (largest time between two rows of a trajectory ``file``, default 1 s).
  ``time.duration`` is optional with a trajectory (default: the motion's).
  ``trajectory.segments[i].tlf`` -- the truth loop frequency of ``simulate`` in that segment
  (default ``simulation.tlf``; the covariance commands have no truth loop and ignore it).
"""

from __future__ import annotations

import copy
import math
import os
import stat
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..earth import EARTH_MODELS, earth_model
from ..errors import ScenarioError, nearest_name, shorten
from ..frames import euler_to_dcm, nearest_rotation, rotation_defect
from ..models.measurements import MEASUREMENT_REGISTRY, MeasurementSpec, measurement_kind, observation_matrix
from ..models.navigation import VERTICAL_DAMPING, unstable_time_constant
from ..models.registry import REGISTRY, model_class, model_names
from ..sources import BIAS_INSTABILITY_SIGMA, BLOCKS
from ..states import DISPLAY_CHOICES, NAV_STATES, UNIT_SYSTEMS, merge_unit_spec, state_units
from ..trajectory import Scorsby, ScorsbyAxis, Segment, StartState, Trajectory, TrajectoryError, Turntable
from ..units import parse_quantity
from ..vibration import AXES, PENDULUM_K, max_angle_of
from .fields import NOT_A_ROTATION, ORTHONORMAL_TOL, PARALLEL_RSA, POLE_LIMIT, ZERO_LENGTH
from .schema import (
    NONNEG,
    POSITIVE,
    AngularAcceleration,
    Bound,
    Choice,
    Direction,
    Entries,
    ListOf,
    Names,
    Numbers,
    Paths,
    PositiveNumber,
    Quantity,
    SampleTriad,
    Section,
    Sigmas,
    Text,
    Triad,
    check_depth,
    check_sigma,
    describe,
    walk,
)
from .spec import (
    Alignment,
    AttitudeEvent,
    CheckNote,
    Constants,
    FilterSpec,
    ImplementationSpec,
    Scenario,
    SimulationSpec,
    StartNote,
    VibrationSpec,
)
from .trajectory_file import read_trajectory_file
from .yaml_safe import check_path, read_yaml

__all__ = [
    "load_scenario",
    "scenario_from_dict",
    "with_units",
    "SCHEMA",
    "ERRORS",
    "INSTRUMENT",
    "TRAJECTORY",
    "MOTION_KINDS",
    "Quantity",
    "Triad",
    "VIBRATION",
    "vibration_settings",
    "default_arm",
    "FIXED_ERRORS",
    "SIMULATION",
    "SIMULATION_DEFAULTS",
    "simulation_rates",
    "truth_segments",
    "MEASUREMENT",
    "ALIGNMENT",
    "FILTER_STATES_SHORTHAND",
]


# --- limits ------------------------------------------------------------------
MAX_STEPS = 50_000_000  # output steps per run
MAX_UPDATES = 10_000_000  # measurement updates per run, all measurements together (and per alignment)


MAX_TRAJECTORY_BYTES = 256 * 1024 * 1024  # largest trajectory file read [bytes] (4 h at 10 Hz is ~15 MB)


DEFAULT_MAX_GAP = 1.0  # largest time between two rows of a trajectory file [s]

# Physical bounds: a value beyond one is far outside any instrument or vehicle, taken for a mistake
# of units or digits and refused by key (docs/scenario.md, "Physical bounds").
_DEG, _G = math.pi / 180.0, 9.80665
DRIFT_BOUND = Bound(_DEG, "3600 deg/hr", "1 deg/s, far beyond any gyro's drift")
ARO_BOUND = Bound(0.1, "100 mrad", "far beyond any rotor-readout scale factor")
ACCELEROMETER_BOUND = Bound(_G, "1 g", "far beyond any accelerometer's error")
SCALE_FACTOR_BOUND = Bound(0.1, "1e+05 ppm", "10 %, far beyond any accelerometer's scale factor")
PER_G_BOUND = Bound(_DEG / _G, "3600 deg/hr/g", "far beyond any gyro's mass unbalance")
PSI_BOUND = Bound(math.pi, "180 deg", "a half turn")
VELOCITY_ERROR_BOUND = Bound(1000.0, "1000 m/s", "far beyond any initial velocity error")
POSITION_ERROR_BOUND = Bound(1e6, "1000 km", "far beyond any initial position error")
ALTIMETER_BOUND = Bound(1e4, "10 km", "far beyond any altimeter's error")
BODY_RATE_BOUND = Bound(2000.0 * _DEG, "2000 deg/s", "beyond any vehicle's motion or rate gyro's range")
ANGULAR_ACCELERATION_BOUND = Bound(1e5 * _DEG, "1e+05 deg/s^2", "beyond any vehicle's motion")
VEHICLE_ACCELERATION_BOUND = Bound(100.0 * _G, "100 g", "beyond any vehicle's motion or accelerometer's range")
SPEED_BOUND = Bound(1e4, "10 km/s", "beyond any vehicle an inertial navigator flies in")
VIBRATION_BOUND = Bound(100.0 * _G, "100 g", "beyond any vibration a navigator survives")
ARM_BOUND = Bound(100.0, "100 m", "beyond any pendulum a navigator hangs on")

MODELS = model_names()


#: The keys of ``output.units``: a unit system, a group (ψ, δv, δr), or one navigation state
#: (``dr_D``); docs/scenario.md, "output".
OUTPUT_UNITS = Section(
    {
        "system": Choice(UNIT_SYSTEMS),
        **{key: Choice(opts) for key, opts in DISPLAY_CHOICES.items()},
        **{s.name: Choice(DISPLAY_CHOICES[s.name.split("_")[0]]) for s in NAV_STATES},
    }
)


DEFAULTS = {"model": "micron45", "tau": 100.0, "zeta": 0.7}  # tau [s], zeta [-]


# --- the file format ---------------------------------------------------------------
ATTITUDE = Section(
    {
        "C_ML": Numbers((3, 3)),  # case-to-level DCM, rows N, E, D
        "euler": Section(
            {
                "roll": Quantity("angle", required=True),
                "pitch": Quantity("angle", required=True),
                "heading": Quantity("angle", required=True),
            }
        ),  # 3-2-1, NED
    },
    required=True,
    one_of=("C_ML", "euler"),
)


ERRORS = Section(
    {  # every block of sources.BLOCKS (1σ, >= 0), and the deterministic P_g
        "initial": Section(
            {
                "psi": Triad("angle", NONNEG, bound=PSI_BOUND),  # L
                "velocity": Triad("velocity", NONNEG, bound=VELOCITY_ERROR_BOUND),  # L
                "position": Triad("length", NONNEG, bound=POSITION_ERROR_BOUND),
            },  # L
            word="from_alignment",  # P0 from the alignment block's final covariance
        ),
        "mesg1": Section(
            {
                "bias_drift": Triad("rate", NONNEG, bound=DRIFT_BOUND),
                "aro_scale_factor": Triad("dimensionless", NONNEG, bound=ARO_BOUND),
            }
        ),
        "mesg2": Section(
            {
                "bias_drift": Triad("rate", NONNEG, bound=DRIFT_BOUND),
                "aro_scale_factor": Triad("dimensionless", NONNEG, bound=ARO_BOUND),
            }
        ),
        "mass_unbalance": Section(
            {
                "coefficient": Quantity("rate_per_g", bound=PER_G_BOUND),  # P_g, deterministic, any sign
                "error": Quantity("rate_per_g", NONNEG, bound=PER_G_BOUND),
            }  # δP_g
        ),
        "random_drift": Section(  # L, first-order Markov
            {"sigma": Triad("rate", NONNEG, bound=DRIFT_BOUND), "correlation_time": Triad("time", POSITIVE)}
        ),
        "accelerometer": Section(
            {
                "bias": Triad("acceleration", NONNEG, bound=ACCELEROMETER_BOUND),  # M
                "scale_factor": Triad("dimensionless", NONNEG, bound=SCALE_FACTOR_BOUND),  # M
                "random": Section(  # M, first-order Markov, one correlation time for micron45 (R6)
                    {
                        "sigma": Triad("acceleration", NONNEG, bound=ACCELEROMETER_BOUND),
                        "correlation_time": Triad("time", POSITIVE),
                    }
                ),
            }
        ),
        "altimeter": Section({"bias": Quantity("length", NONNEG, bound=ALTIMETER_BOUND)}),
        # IMU noise as datasheets give it (docs/scenario.md, "IMU noise"); one value or three
        "angle_random_walk": Triad("angle_random_walk", NONNEG),  # M, white rate noise
        "velocity_random_walk": Triad("velocity_random_walk", NONNEG),  # M, white specific-force noise
        "rate_random_walk": Triad("rate_random_walk", NONNEG),  # L, random walk of the drift rate
        "bias_instability": Section(  # B of IEEE Std 952, as a first-order Markov process
            {
                "gyro": Triad("rate", NONNEG),  # L, on states of its own beside the random drift
                "accelerometer": Triad("acceleration", NONNEG),  # M, own states beside the random error
                "correlation_time": Section(
                    {"gyro": Quantity("time", POSITIVE), "accelerometer": Quantity("time", POSITIVE)}
                ),
            }
        ),
    }
)


SITE = Section({"latitude": Quantity("angle", required=True)}, required=True)


def _euler():
    """3-2-1 Euler angles, all three required."""
    return Section(
        {
            "roll": Quantity("angle", required=True),
            "pitch": Quantity("angle", required=True),
            "heading": Quantity("angle", required=True),
        }
    )


SCORSBY_AXIS = Section(
    {
        "amplitude": Quantity("angle", required=True),  # peak excursion
        "period": Quantity("time", POSITIVE, required=True),
        "phase": Quantity("angle"),  # at t = 0, default 0
        "mean": Quantity("angle"),
    }  # centre of the oscillation, default 0
)


TRAJECTORY = Section(
    {
        "start": Section(  # the vehicle at t = 0; every key but latitude defaults to 0
            {
                "latitude": Quantity("angle", required=True),
                "longitude": Quantity("angle"),
                "altitude": Quantity("length"),
                "speed": Quantity("velocity", bound=SPEED_BOUND),
                "heading": Quantity("angle"),
                "pitch": Quantity("angle"),
                "roll": Quantity("angle"),
            }
        ),
        "segments": ListOf(
            Section(
                {
                    "duration": Quantity("time", POSITIVE, required=True),
                    "acceleration": Quantity("acceleration", bound=VEHICLE_ACCELERATION_BOUND),
                    "heading_rate": Quantity("rate", bound=BODY_RATE_BOUND),
                    "pitch_rate": Quantity("rate", bound=BODY_RATE_BOUND),
                    "roll_acceleration": AngularAcceleration(bound=ANGULAR_ACCELERATION_BOUND),
                    "roll_rate": Quantity("rate", bound=BODY_RATE_BOUND),
                    "tlf": Quantity("frequency", POSITIVE),  # simulate's truth loop here (default simulation.tlf)
                },
                required=True,
            )
        ),
        "file": Text(),  # a recorded trajectory (CSV), relative to the scenario's directory
        "max_gap": Quantity("time", POSITIVE),  # with file: largest time between two rows
        "table": Section(  # a turntable: constant yaw rate about the local vertical at a fixed site
            {
                "latitude": Quantity("angle", required=True),
                "longitude": Quantity("angle"),
                "altitude": Quantity("length"),
                "heading": Quantity("angle"),
                "pitch": Quantity("angle"),
                "roll": Quantity("angle"),
                "yaw_rate": Quantity("rate", required=True, bound=BODY_RATE_BOUND),
                "duration": Quantity("time", POSITIVE, required=True),
            }
        ),
        "scorsby": Section(  # sinusoidal roll, pitch and yaw at a fixed site
            {
                "latitude": Quantity("angle", required=True),
                "longitude": Quantity("angle"),
                "altitude": Quantity("length"),
                "roll": SCORSBY_AXIS,
                "pitch": SCORSBY_AXIS,
                "yaw": SCORSBY_AXIS,
                "duration": Quantity("time", POSITIVE, required=True),
            }
        ),
    },
    one_of=("segments", "file", "table", "scorsby"),
)


"""The ``trajectory`` block: exactly one of segments (with start), file, table, scorsby."""


#: The kind of motion each key of :data:`TRAJECTORY` describes.
MOTION_KINDS = {"segments": "segments", "file": "recorded", "table": "turntable", "scorsby": "scorsby"}


# --- the simulation block: loop frequencies of the direct simulation (micron_cov.mcsp) --------------
# --- simulation.vibration: the vibro-pendulous motion of the vibration studies (micron_cov.vibration) --
VIBRATION = Section(
    {
        "frequency": Quantity("frequency", POSITIVE, required=True),
        "max_normal_acceleration": Quantity("acceleration", POSITIVE, bound=VIBRATION_BOUND),
        "moment_arm": Quantity("length", POSITIVE, bound=ARM_BOUND),
        "max_angle": Quantity("angle", POSITIVE),
        "axis": Direction(),  # x | y | z or any 3-vector in B
        "arm": Direction(),
        "phase": Quantity("angle"),  # of the pendulum's sine at t = 0
    },
    one_of=("max_normal_acceleration", "moment_arm"),
)


"""``simulation.vibration``: f_p, a_n,max or LMA, β_max (default k/ω_p², Eq. 2.3-2), pivot axis and arm in B."""


def vibration_settings(block, tlf):
    """The checked pendulum of a walked ``simulation.vibration`` block (docs/mcsp.md, "Vibration").

    Parameters
    ----------
    block : mapping
        Walked :data:`VIBRATION` values (SI): ``frequency`` [Hz], ``max_normal_acceleration``
        [m/s²] or ``moment_arm`` [m], optional ``max_angle`` [rad], ``axis``, ``arm``.
    tlf : float [Hz]
        Truth loop frequency; the vibration must lie below TLF/2.

    Returns
    -------
    dict
        ``frequency`` [Hz], ``moment_arm`` [m], ``max_angle`` [rad], ``axis``, ``arm``
        (defaults: β_max = k/ω_p² with k = 1 s⁻², pivot axis x, arm z: hanging down).

    Raises
    ------
    ScenarioError
        Naming ``simulation.vibration.frequency`` above TLF/2, ``…max_angle`` of 90 deg or
        more, ``…arm`` along the pivot axis.
    """
    path = "simulation.vibration"
    f = block["frequency"]
    if f >= 0.5 * tlf:
        raise ScenarioError(
            f"{path}.frequency",
            f"expected a vibration below TLF/2 ({0.5 * tlf:g} Hz: simulation.tlf {tlf:g} Hz), got {f:g} Hz",
        )
    beta = block.get("max_angle", max_angle_of(f))
    if beta >= math.pi / 2:
        key = "max_angle" if "max_angle" in block else "frequency"
        raise ScenarioError(
            f"{path}.{key}",
            f"expected β_max below 90 deg, got {math.degrees(beta):g} deg "
            f"(β_max = {PENDULUM_K:g} s^-2 / ω_p² unless max_angle is given)",
        )
    axis = block.get("axis", "x")
    arm = block.get("arm", default_arm(axis))
    if abs(_direction(axis) @ _direction(arm)) > 1e-9:
        raise ScenarioError(
            f"{path}.arm", f"expected an arm perpendicular to the pivot axis {_named(axis)}, got {_named(arm)}"
        )
    omega = 2.0 * math.pi * f
    arm_length = block.get("moment_arm")
    if arm_length is None:
        arm_length = block["max_normal_acceleration"] / (omega**2 * beta)  # Eq. (2.3-1)
    elif arm_length * omega**2 * beta > VIBRATION_BOUND.si:  # Eq. (2.3-1): a_n,max of the arm given
        raise ScenarioError(
            f"{path}.moment_arm",
            f"expected at most {VIBRATION_BOUND.si / (omega**2 * beta):.3g} m "
            f"at {f:g} Hz: this arm swings at {arm_length * omega**2 * beta / _G:.3g} g, more than "
            f"{VIBRATION_BOUND.text} ({VIBRATION_BOUND.why})",
        )
    if beta * omega > BODY_RATE_BOUND.si:
        key = "max_angle" if "max_angle" in block else "frequency"
        raise ScenarioError(
            f"{path}.{key}",
            f"expected a swing below {BODY_RATE_BOUND.text} at its peak "
            f"(β_max ω_p), got {math.degrees(beta * omega):.3g} deg/s "
            f"({BODY_RATE_BOUND.why})",
        )
    return {
        "frequency": f,
        "moment_arm": arm_length,
        "max_angle": beta,
        "axis": axis,
        "arm": arm,
        "phase": block.get("phase", 0.0),
    }


def _direction(d):
    """Unit vector of an axis name or a 3-vector."""
    v = np.asarray(AXES[d] if isinstance(d, str) else d, float)
    return v / np.linalg.norm(v)


def _named(d):
    return f"'{d}'" if isinstance(d, str) else "[" + ", ".join(f"{x:g}" for x in d) + "]"


def default_arm(axis):
    """The arm's default direction for a pivot axis: down (z), or x for the axis z.

    Parameters
    ----------
    axis : str or tuple of 3 float
        The pivot axis (a name, or a vector in B).

    Returns
    -------
    str or tuple of 3 float
        ``"z"`` for ``x`` and ``y`` (today's default), ``"x"`` for ``z``; for a vector, the part of z
        perpendicular to it, normalised (``"z"`` itself when the vector is level, ``"x"`` when it
        is vertical).
    """
    if isinstance(axis, str):
        return "x" if axis == "z" else "z"
    n = _direction(axis)
    if n[2] == 0.0:
        return "z"
    down = np.array([0.0, 0.0, 1.0]) - n[2] * n
    if np.linalg.norm(down) < 1e-9:
        return "x"
    return tuple(float(x) for x in down / np.linalg.norm(down))


# --- simulation.errors: fixed signed error values of one trial instead of a draw (micron_cov.mcsp) ------
FIXED_ERRORS = Section(
    {  # the blocks of sources.BLOCKS, signed values (not 1σ); a Markov block's value is its initial value
        "initial": Section(
            {
                "psi": SampleTriad("angle", bound=PSI_BOUND),
                "velocity": SampleTriad("velocity", bound=VELOCITY_ERROR_BOUND),
                "position": SampleTriad("length", bound=POSITION_ERROR_BOUND),
            }
        ),
        "mesg1": Section(
            {
                "bias_drift": SampleTriad("rate", bound=DRIFT_BOUND),
                "aro_scale_factor": SampleTriad("dimensionless", bound=ARO_BOUND),
            }
        ),
        "mesg2": Section(
            {
                "bias_drift": SampleTriad("rate", bound=DRIFT_BOUND),
                "aro_scale_factor": SampleTriad("dimensionless", bound=ARO_BOUND),
            }
        ),
        "mass_unbalance": Section({"error": Quantity("rate_per_g", bound=PER_G_BOUND)}),
        "random_drift": SampleTriad("rate", bound=DRIFT_BOUND),
        "accelerometer": Section(
            {
                "bias": SampleTriad("acceleration", bound=ACCELEROMETER_BOUND),
                "scale_factor": SampleTriad("dimensionless", bound=SCALE_FACTOR_BOUND),
                "random": SampleTriad("acceleration", bound=ACCELEROMETER_BOUND),
            }
        ),
        "altimeter": Section({"bias": Quantity("length", bound=ALTIMETER_BOUND)}),
    }
)


"""``simulation.errors``: the signed values of a single trial's errors (docs/mcsp.md); blocks not given are zero."""


# --- simulation.mechanization, simulation.quantization: the computer's implementation (micron_cov.mcsp) --
PULSE_BOUND = Bound(1.0, "1 m/s", "far beyond any accelerometer's pulse weight")
READOUT_BOUND = Bound(0.01, "10 mrad", "far beyond any rotor readout's resolution")
MECHANIZATION = Section(
    {
        "integration": Choice(("midpoint", "euler")),
        "projection": Choice(("average", "start")),
        "arithmetic": Choice(("float64", "float32")),
    }
)
QUANTIZATION = Section(
    {
        "accelerometer": Quantity("velocity", NONNEG, bound=PULSE_BOUND),
        "readout": Quantity("angle", NONNEG, bound=READOUT_BOUND),
    }
)


def implementation_of(block):
    """The typed implementation of a walked ``simulation`` block (docs/mcsp.md, "Implementation choices").

    Parameters
    ----------
    block : mapping
        Walked :data:`SIMULATION` values (SI).

    Returns
    -------
    ImplementationSpec
        The choices of ``mechanization`` and ``quantization``; absent keys take the defaults.
    """
    mech, quanta = block.get("mechanization", {}), block.get("quantization", {})
    return ImplementationSpec(
        **mech,
        accelerometer_quantum=quanta.get("accelerometer", 0.0),
        readout_quantum=quanta.get("readout", 0.0),
    )


#: ``simulation.start``: the navigator starts with the true velocity, or at zero velocity (docs/mcsp.md).
SIMULATION_STARTS = ("truth", "rest")

SIMULATION = Section(
    {
        "tlf": Quantity("frequency", POSITIVE),
        "flf": Quantity("frequency", POSITIVE),
        "slf": Quantity("frequency", POSITIVE),
        "start": Choice(SIMULATION_STARTS),
        "vibration": VIBRATION,
        "errors": FIXED_ERRORS,
        "mechanization": MECHANIZATION,
        "quantization": QUANTIZATION,
    }
)


"""The ``simulation`` block: truth, fast and slow loop frequencies [Hz] of ``micron-cov simulate``."""


#: Loop frequencies [Hz] when the block (or a key) is absent (docs/mcsp.md).
SIMULATION_DEFAULTS = {"tlf": 64.0, "flf": 64.0, "slf": 16.0}


def simulation_rates(block):
    """Checked loop frequencies of a walked ``simulation`` block: TLF ≥ FLF ≥ SLF, any ratios.

    Rates that are not whole multiples of each other fly the interpolating driver
    (docs/mcsp.md, "Free loop rates"); a fast loop faster than the truth loop, or a slow loop
    faster than the fast loop, is physically meaningless there and refused.

    Parameters
    ----------
    block : mapping
        ``{"tlf": Hz, "flf": Hz, "slf": Hz}`` (SI, as :data:`SIMULATION` converts ``"64 Hz"``);
        missing keys take :data:`SIMULATION_DEFAULTS`.

    Returns
    -------
    dict
        ``{"tlf", "flf", "slf"}`` [Hz].

    Raises
    ------
    ScenarioError
        Naming ``simulation.tlf`` or ``simulation.flf`` when it is below the next slower loop.
    """
    rates = dict(SIMULATION_DEFAULTS, **{k: v for k, v in dict(block).items() if k in SIMULATION_DEFAULTS})
    if "vibration" in block:  # checked here, against the TLF, so that every command refuses a bad one
        vibration_settings(block["vibration"], rates["tlf"])
    for high, low in (("tlf", "flf"), ("flf", "slf")):
        if rates[high] / rates[low] < 1.0 - 1e-12:
            raise ScenarioError(
                f"simulation.{high}", f"expected at least simulation.{low} ({rates[low]:g} Hz), got {rates[high]:g} Hz"
            )
    return rates


# --- the measurements block: updates of an aided covariance run (docs/scenario.md, docs/aided.md) --------
MEASUREMENT = Section(
    {
        "type": Choice(MEASUREMENT_REGISTRY, required=True),  # the registry itself: a kind registered later counts
        "sigma": Sigmas(required=True),  # per axis, or one value for every axis; units of the type
        "axes": Choice(("all", "horizontal")),  # position, velocity, zero_velocity: N, E, D (all) or N, E
        "every": Quantity("time", POSITIVE),  # updates at from + every, from + 2 every, … up to until
        "at": ListOf(Quantity("time", required=True)),  # or a list of times
        "from": Quantity("time"),  # with every; default the start
        "until": Quantity("time"),
    },  # with every; default the end
    required=True,
    one_of=("every", "at"),
)


"""One entry of the ``measurements`` list."""


# --- the alignment block: a stationary alignment before the run (docs/alignment.md) ------------
ALIGNMENT = Section(
    {
        "duration": Quantity("time", POSITIVE, required=True),
        "zero_velocity": Section(
            {"sigma": Sigmas(required=True), "every": Quantity("time", POSITIVE, required=True)}, required=True
        ),  # N, E, D zero-velocity updates; every is the alignment's step
        "heading": Section(
            {"sigma": Quantity("angle", POSITIVE, required=True), "every": Quantity("time", POSITIVE, required=True)}
        ),  # optional heading aid
        "initial": replace(ERRORS.fields["initial"], required=True, word=None),  # σ the alignment starts from
        "output_step": Quantity("time", POSITIVE),
    },  # rows of alignment.csv, a multiple of zero_velocity.every
)


"""The ``alignment`` block: duration, zero-velocity updates, an optional heading aid, the starting σ."""


SCHEMA = Section(
    {
        "name": Text(),
        "model": Choice(REGISTRY),  # the registry itself: a model registered later counts
        "instruments": Paths(),
        "site": replace(SITE, required=False),  # required unless trajectory is given
        "constants": Section(
            {
                "earth_radius": Quantity("length", POSITIVE),
                "gravity": Quantity("acceleration", POSITIVE),
                "earth_rate": Quantity("rate", POSITIVE),
            }
        ),
        "attitude": replace(ATTITUDE, required=False),  # required unless trajectory is given
        "trajectory": TRAJECTORY,  # a moving vehicle, instead of site and attitude
        "earth": Choice(EARTH_MODELS),  # with a trajectory: sphere (default) or wgs84
        "mount": Section({"C_MB": Numbers((3, 3)), "euler": _euler()}, one_of=("C_MB", "euler")),  # M in B
        "rsa": Section({"gamma1": Numbers((3,), required=True), "gamma2": Numbers((3,), required=True)}, required=True),
        "time": Section(
            {
                "duration": Quantity("time", POSITIVE),  # required unless trajectory is given
                "step": Quantity("time", POSITIVE, required=True),
                "output_step": Quantity("time", POSITIVE),
            },
            required=True,
        ),  # a multiple of step
        "vertical_channel": Section(
            {"tau": Quantity("time", POSITIVE), "zeta": PositiveNumber(), "damping": Choice(VERTICAL_DAMPING)}
        ),  # default: none with altitude updates
        "errors": ERRORS,
        "events": ListOf(Section({"at": Quantity("time", required=True), "attitude": ATTITUDE}, required=True)),
        "output": Section({"units": OUTPUT_UNITS}),
        "simulation": SIMULATION,  # loop frequencies of micron-cov simulate
        "measurements": ListOf(MEASUREMENT),  # measurement updates (an aided run)
        "alignment": ALIGNMENT,  # a stationary alignment before the run (micron-cov align, from_alignment)
        "filter": Section(
            {
                "states": Names(required=True),  # the filter model of micron-cov filter
                "process_noise": Entries(),
                "initial_sigma": Entries(),
            }
        ),
    }
)


"""Every key of a scenario file, the kind of its value, and whether it is required."""


INSTRUMENT = Section({"name": Text(), "description": Text(), "errors": replace(ERRORS, required=True)})


"""An instrument error-model file: a name, a description and an errors block."""


# --- entry points ------------------------------------------------------------------
def load_scenario(path):
    """Read, validate and convert a scenario file.

    Parameters
    ----------
    path : str or path-like
        YAML file written to docs/scenario.md.

    Returns
    -------
    Scenario
        The validated scenario, ``source`` = ``str(path)``.

    Raises
    ------
    ScenarioError
        With the key path and what was expected, for any malformed input; with an
        empty path for whole-file problems (missing, unreadable, not a regular file,
        too large, invalid YAML).
    ArgumentTypeError
        If ``path`` is not a str or path-like.
    """
    path = check_path(path, "load_scenario")
    document = read_yaml(path, "")
    return scenario_from_dict(document, base_dir=Path(path).parent, source=str(path))


def with_units(scenario, units):
    """The scenario with the display units ``units`` laid over its own (``--units``).

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    units : mapping of str to str
        A unit choice as ``output.units`` holds it (:func:`micron_cov.states.parse_unit_spec` reads
        one from text): with a ``system`` it replaces the scenario's, else its keys are added
        (:func:`micron_cov.states.merge_unit_spec`).

    Returns
    -------
    Scenario
        Equal but for ``output_units`` and the ``output.units`` of its ``document`` (so that an
        analysis that rebuilds the scenario from its document, such as ``sweep``, keeps them).

    Raises
    ------
    ScenarioError
        For a key or unit the scenario's ``output.units`` would refuse, naming ``output.units``.
    """
    document = copy.deepcopy(scenario.document)
    output = document.get("output") if isinstance(document.get("output"), dict) else {}
    own = output.get("units") if isinstance(output.get("units"), dict) else {}
    chosen = merge_unit_spec(own, dict(units))
    try:
        resolved = state_units(chosen)
    except ValueError as exc:
        raise ScenarioError("output.units", str(exc)) from None
    document["output"] = {**output, "units": chosen}
    return replace(scenario, output_units=resolved, document=document)


def scenario_from_dict(document, base_dir=None, source=None):
    """Validate and convert an already parsed scenario document.

    Parameters
    ----------
    document : dict
        The YAML document as Python objects. It is not modified.
    base_dir : path-like, optional
        Directory that relative ``instruments`` paths are resolved against
        (default: the current directory).
    source : str, optional
        Label of where the document came from.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        With the key path and what was expected.
    """
    if not isinstance(document, dict):
        raise ScenarioError(
            "", f"expected a mapping at the top level (keys {', '.join(SCHEMA.fields)}), got {describe(document)}"
        )
    check_depth(document, "", 1)
    own = walk(document, SCHEMA, "")
    notes = []
    merged = _merge_instruments(document, own.get("instruments"), base_dir, notes)
    values = walk(merged, SCHEMA, "") if "instruments" in own else own
    return _build(values, merged, source, notes, base_dir)


# --- instrument files ------------------------------------------------------------------
def _merge_instruments(document, paths, base_dir, notes):
    """A copy of ``document`` with the instruments' errors merged under its own errors."""
    merged = copy.deepcopy(document)
    if paths is None:
        return merged
    errors = {}
    for where, file in paths:
        instrument = _load_instrument(file, where, base_dir)
        errors = _deep_merge(errors, instrument.get("errors") or {})
        notes.append(
            CheckNote(
                f"errors from instrument model {file}" + (f" ({instrument['name']})" if instrument.get("name") else "")
            )
        )
    merged["errors"] = _deep_merge(errors, document.get("errors") or {})
    del merged["instruments"]
    return merged


def _load_instrument(file, where, base_dir):
    """The validated document of one instrument error-model file."""
    path = Path(check_path(file, where))
    if not path.is_absolute():
        path = Path(base_dir if base_dir is not None else Path.cwd()) / path
    document = read_yaml(path, where)
    if not isinstance(document, dict):
        raise ScenarioError(where, f"expected {path} to hold {INSTRUMENT.expects()}, got {describe(document)}")
    try:
        check_depth(document, where, 1)
        walk(document, INSTRUMENT, where)
    except ScenarioError as exc:
        raise ScenarioError(exc.path, f"{exc.message} (in {path})") from None
    return document


def _deep_merge(base, override):
    """``base`` updated by ``override`` per leaf key (mappings merge, anything else replaces)."""
    out = copy.deepcopy(base)
    for key, value in override.items():
        if value is None:
            continue
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


# --- building the Scenario ---------------------------------------------------------------
def _build(values, document, source, notes, base_dir=None):
    """The Scenario from walked ``values`` (checks that involve several values happen here)."""
    model = values.get("model", DEFAULTS["model"])
    constants = Constants(**values.get("constants", {}))
    simulation = _simulation(values)  # checked here so that every command refuses a bad block
    if "trajectory" in values:
        place = _moving(values, constants, document, base_dir, notes)
    else:
        place = _stationary(values, notes)
    duration, step, output_step = _time(values["time"], place.pop("motion_duration"))
    measurements = _measurements(values.get("measurements", []), model, duration, place.get("trajectory"))
    gamma1, gamma2 = _rsa(values["rsa"], model, notes)
    errors, taus = _errors(values.get("errors", {}), model)
    if "trajectory" in values:
        for key in ("angle_random_walk", "velocity_random_walk"):
            if np.ptp(errors[key]) > 0:
                raise ScenarioError(
                    f"errors.{key}",
                    "a moving vehicle needs one value for the three axes (the case "
                    "turns, so per-axis white noise would change with time in L; "
                    'docs/scenario.md, "IMU noise")',
                )
    vertical = values.get("vertical_channel", {})
    units = state_units(values.get("output", {}).get("units", {}))
    alignment = _alignment(values.get("alignment"), place, notes)
    from_alignment = _from_alignment(values, notes)
    damping = _vertical_damping(vertical, measurements, duration, constants, notes)
    return Scenario(
        name=values.get("name", Path(source).stem if source else "unnamed"),
        model=model,
        constants=constants,
        gamma1=gamma1,
        gamma2=gamma2,
        duration=duration,
        step=step,
        tau_vertical=vertical.get("tau", DEFAULTS["tau"]),
        zeta=vertical.get("zeta", DEFAULTS["zeta"]),
        errors=errors,
        correlation_times=taus,
        mass_unbalance_coefficient=values.get("errors", {}).get("mass_unbalance", {}).get("coefficient", 0.0),
        events=_events(values.get("events", []), duration, notes),
        output_units=units,
        notes=tuple(notes),
        document=document,
        source=source,
        output_step=output_step,
        measurements=measurements,
        alignment=alignment,
        from_alignment=from_alignment,
        filter=_filter(values.get("filter"), model),
        vertical_damping=damping,
        simulation=simulation,
        **place,
    )


def _simulation(values):
    """The typed ``simulation`` block: rates checked, the pendulum checked against the TLF."""
    block = values.get("simulation", {})
    rates = simulation_rates(block)
    segments = truth_segments(values.get("trajectory", {}).get("segments", ()), rates)
    vibration = block.get("vibration")
    if vibration is not None:
        vibration = VibrationSpec(**vibration_settings(vibration, rates["tlf"]))
        for i, (_, tlf) in enumerate(segments):
            if vibration.frequency >= 0.5 * tlf:
                raise ScenarioError(
                    f"trajectory.segments[{i}].tlf",
                    f"expected above twice simulation.vibration.frequency ({2 * vibration.frequency:g} Hz), "
                    f"got {tlf:g} Hz",
                )
    return SimulationSpec(
        **rates,
        truth_segments=segments,
        vibration=vibration,
        errors=block.get("errors"),
        given="simulation" in values,
        implementation=implementation_of(block),
        start=block.get("start", "truth"),
    )


def truth_segments(segments, rates):
    """``(start [s], TLF [Hz])`` of each trajectory segment when any gives ``tlf``; else ().

    Parameters
    ----------
    segments : sequence of mapping
        Walked ``trajectory.segments`` (SI: ``duration`` [s], ``tlf`` [Hz] where given).
    rates : mapping
        Checked loop frequencies (:func:`simulation_rates`): a segment without ``tlf`` takes
        ``tlf``; every segment's must be at least ``flf``.

    Returns
    -------
    tuple of (float, float)
        The truth loop's rate per segment (docs/mcsp.md, "Truth rate per segment").

    Raises
    ------
    ScenarioError
        Naming ``trajectory.segments[i].tlf`` below ``simulation.flf``.
    """
    if not any("tlf" in seg for seg in segments):
        return ()
    out, start = [], 0.0
    for i, seg in enumerate(segments):
        tlf = seg.get("tlf", rates["tlf"])
        if tlf / rates["flf"] < 1.0 - 1e-12:
            raise ScenarioError(
                f"trajectory.segments[{i}].tlf",
                f"expected at least simulation.flf ({rates['flf']:g} Hz), got {tlf:g} Hz",
            )
        out.append((start, float(tlf)))
        start += seg["duration"]
    return tuple(out)


def _missing(key, spec):
    return ScenarioError(key, f"missing: expected {spec.expects()}")


def _stationary(values, notes):
    """Latitude and C_ML of the laboratory (site and attitude); earth and mount belong to a trajectory."""
    for key in ("site", "attitude"):
        if key not in values:
            raise _missing(key, SCHEMA.fields[key])
    for key in ("earth", "mount"):
        if key in values:
            raise ScenarioError(
                key,
                "applies only to a moving vehicle: give a trajectory block, or remove "
                f"'{key}' (the laboratory uses site, attitude and constants)",
            )
    return {
        "latitude": _latitude(values["site"]["latitude"]),
        "C_ML": _attitude(values["attitude"], "attitude", notes),
        "motion_duration": None,
    }


def _moving(values, constants, document, base_dir, notes):
    """The motion, its earth and mount, and what the stationary fields become at t0 (TRAJ interface)."""
    for key in ("site", "attitude"):
        if key in values:
            raise ScenarioError(
                key,
                f"not allowed beside trajectory: the trajectory gives the position and "
                f"the body attitude (the mount gives the case in the body); remove '{key}'",
            )
    if values.get("events"):
        raise ScenarioError(
            "events",
            "not allowed beside trajectory: the trajectory moves the body and the "
            "mount fixes the case in it; remove the attitude events",
        )
    earth = earth_model(values.get("earth", "sphere"), constants)
    c_mb = _attitude(values["mount"], "mount", notes, key="C_MB") if "mount" in values else _frozen(np.eye(3))
    motion = _motion(values["trajectory"], earth, document, base_dir)
    state = motion.state(0.0)
    return {
        "latitude": float(state.latitude),
        "C_ML": _frozen(state.C_BL @ c_mb),
        "trajectory": motion,
        "earth": earth,
        "C_MB": c_mb,
        "moving": True,
        "motion_duration": motion.duration,
    }


def _motion(block, earth, document, base_dir):
    """The motion object a ``trajectory`` block describes (all values already SI)."""
    kind = next(key for key in MOTION_KINDS if key in block)
    for key, only in (("start", "segments"), ("max_gap", "file")):
        if key in block and kind != only:
            raise ScenarioError(f"trajectory.{key}", f"belongs with trajectory.{only}, not trajectory.{kind}")
    if kind == "segments":
        if "start" not in block:
            raise _missing("trajectory.start", TRAJECTORY.fields["start"])
        _segment_bounds(block["start"], block["segments"])
        return Trajectory(
            StartState(**block["start"]),
            [Segment(**{k: v for k, v in seg.items() if k != "tlf"}) for seg in block["segments"]],  # tlf: simulate's
            earth,
            path="trajectory",
        )
    if kind == "file":
        return _recorded(block, earth, document, base_dir)
    if kind == "table":
        t = block[kind]
        return Turntable(
            t["latitude"],
            t.get("longitude", 0.0),
            t["yaw_rate"],
            t["duration"],
            heading=t.get("heading", 0.0),
            pitch=t.get("pitch", 0.0),
            roll=t.get("roll", 0.0),
            altitude=t.get("altitude", 0.0),
            earth=earth,
            path="trajectory.table",
        )
    t = block[kind]
    for axis in ("roll", "pitch", "yaw"):
        if axis in t:
            _scorsby_rate(t[axis], f"trajectory.scorsby.{axis}")
    axes = [ScorsbyAxis(**t[axis]) if axis in t else ScorsbyAxis() for axis in ("roll", "pitch", "yaw")]
    return Scorsby(
        t["latitude"],
        t.get("longitude", 0.0),
        *axes,
        t["duration"],
        altitude=t.get("altitude", 0.0),
        earth=earth,
        path="trajectory.scorsby",
    )


def _segment_bounds(start, segments):
    """Refuse segments whose roll rate or speed, carried over from segment to segment, leaves its bound."""
    roll_rate, speed = 0.0, start.get("speed", 0.0)
    for i, seg in enumerate(segments):
        roll_rate = (
            seg["roll_rate"] if "roll_rate" in seg else roll_rate + seg.get("roll_acceleration", 0.0) * seg["duration"]
        )
        speed += seg.get("acceleration", 0.0) * seg["duration"]
        for value, bound, key, shown in (
            (
                roll_rate,
                BODY_RATE_BOUND,
                "roll_acceleration",
                f"the roll rate reaches {math.degrees(roll_rate):.3g} deg/s",
            ),
            (speed, SPEED_BOUND, "acceleration", f"the speed reaches {speed:.3g} m/s"),
        ):
            if abs(value) > bound.si:
                raise ScenarioError(
                    f"trajectory.segments[{i}].{key}",
                    f"{shown} by the end of the segment, more than {bound.text} ({bound.why})",
                )


def _scorsby_rate(axis, path):
    """Refuse a Scorsby axis whose peak rate 2π·amplitude/period exceeds :data:`BODY_RATE_BOUND`, naming its period."""
    rate = 2.0 * math.pi * abs(axis["amplitude"]) / axis["period"]
    if rate > BODY_RATE_BOUND.si:
        shortest = 2.0 * math.pi * abs(axis["amplitude"]) / BODY_RATE_BOUND.si
        raise ScenarioError(
            f"{path}.period",
            f"expected a period of at least {shortest:.3g} s: an amplitude of "
            f"{math.degrees(abs(axis['amplitude'])):g} deg turns at "
            f"{math.degrees(rate):.3g} deg/s at its peak, more than "
            f"{BODY_RATE_BOUND.text} ({BODY_RATE_BOUND.why})",
        )


def _recorded(block, earth, document, base_dir):
    """A recorded trajectory file: checked like instrument files, its errors under ``trajectory.file``."""
    where = "trajectory.file"
    path = Path(check_path(block["file"], where))
    if not path.is_absolute():
        path = Path(base_dir if base_dir is not None else Path.cwd()) / path
    _check_regular_file(path, where)
    try:
        motion = read_trajectory_file(path, earth, block.get("max_gap", DEFAULT_MAX_GAP))
    except TrajectoryError as exc:
        raise ScenarioError(where, f"{exc.path}: {exc.message}") from None
    document["trajectory"]["file"] = str(path.resolve())  # the document stays self-contained
    return motion


def _check_regular_file(path, where):
    """Refuse a missing file, a directory, a FIFO or device, and a file too large, before opening it."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise ScenarioError(where, f"file not found: {shorten(str(path))}") from None
    except OSError as exc:
        raise ScenarioError(where, f"cannot read {shorten(str(path))}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(info.st_mode):
        kind = "a directory" if stat.S_ISDIR(info.st_mode) else "not a regular file (a FIFO, socket or device)"
        raise ScenarioError(where, f"expected a trajectory file (CSV), got {kind}: {shorten(str(path))}")
    if info.st_size > MAX_TRAJECTORY_BYTES:
        raise ScenarioError(
            where, f"file too large: {info.st_size} bytes (at most {MAX_TRAJECTORY_BYTES}): {shorten(str(path))}"
        )


def _frozen(array):
    out = np.array(array, dtype=float)
    out.setflags(write=False)
    return out


def _latitude(latitude):
    """Latitude [rad], strictly inside (−90°, 90°): the north-slaved frame is undefined at a pole."""
    if not abs(latitude) < POLE_LIMIT:
        raise ScenarioError(
            "site.latitude",
            f"expected a latitude strictly between -90 deg and 90 deg, at most "
            f"{math.degrees(POLE_LIMIT)!r} deg from the equator (the north-slaved "
            f"level frame is undefined at the poles), got "
            f"{math.degrees(latitude)!r} deg",
        )
    return latitude


def _time(section, motion_duration=None):
    """Duration and step [s], the step no longer than the run and not too many steps.

    With a trajectory (``motion_duration`` [s] given) the duration is optional: default the
    motion's, and never longer.
    """
    step = section["step"]
    duration = section.get("duration")
    if motion_duration is None and duration is None:
        raise _missing("time.duration", SCHEMA.fields["time"].fields["duration"])
    if motion_duration is not None:
        if duration is not None and duration > motion_duration * (1 + 1e-12):
            raise ScenarioError(
                "time.duration",
                f"expected at most the trajectory's duration ({motion_duration:g} s), got {duration:g} s",
            )
        duration = motion_duration if duration is None else duration
    if step > duration:
        raise ScenarioError(
            "time.step", f"expected a step no longer than the duration ({duration:g} s), got {step:g} s"
        )
    if duration / step > MAX_STEPS:
        raise ScenarioError(
            "time.step",
            f"expected at most {MAX_STEPS:.0e} steps, got {duration / step:.3g} ({duration:g} s / {step:g} s)",
        )
    return duration, step, _output_step(section.get("output_step"), duration, step)


def _output_step(output_step, duration, step):
    """The output step [s]: None if not given, else a whole multiple of the step within the run."""
    if output_step is None:
        return None
    ratio = output_step / step
    if not (ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) <= 1e-9 * max(ratio, 1.0)):
        raise ScenarioError(
            "time.output_step",
            f"expected a whole multiple of time.step ({step:g} s), got {output_step:g} s ({ratio:.6g} steps)",
        )
    if output_step > duration * (1 + 1e-12):
        raise ScenarioError(
            "time.output_step",
            f"expected an output step no longer than the duration ({duration:g} s), got {output_step:g} s",
        )
    return float(round(ratio) * step)


def _attitude(section, path, notes, key="C_ML"):
    """A DCM (orthonormal) from a matrix under ``key`` or 3-2-1 Euler angles [rad]."""
    if "euler" in section:
        angles = section["euler"]
        return _frozen(euler_to_dcm(angles["roll"], angles["pitch"], angles["heading"]))
    matrix, path = section[key], f"{path}.{key}"
    worst = np.unravel_index(int(np.argmax(np.abs(matrix))), matrix.shape)
    if abs(matrix[worst]) > 1 + NOT_A_ROTATION:
        raise ScenarioError(
            path,
            f"not a rotation: expected direction cosines between -1 and 1, "
            f"got {matrix[worst]:.6g} at [{worst[0]}][{worst[1]}]",
        )
    defect, det = rotation_defect(matrix), float(np.linalg.det(matrix))
    if not (det > 0 and defect < NOT_A_ROTATION):
        raise ScenarioError(
            path,
            f"not a rotation: expected an orthonormal matrix with determinant +1 "
            f"(largest |CᵀC−I| below {NOT_A_ROTATION}), got largest |CᵀC−I| "
            f"{defect:.3g} and determinant {det:.6g}",
        )
    if defect > ORTHONORMAL_TOL:
        matrix = nearest_rotation(matrix)
        notes.append(CheckNote(f"{path} orthonormalised (largest |CᵀC−I| was {defect:.1e})"))
    return _frozen(matrix)


def _rsa(section, model, notes):
    """Unit γ1, γ2 in L; refuses zero-length and parallel spin axes."""
    unit = {}
    for key in ("gamma1", "gamma2"):
        vector, path = section[key], f"rsa.{key}"
        largest = float(np.max(np.abs(vector)))
        norm = largest * float(np.linalg.norm(vector / largest)) if largest > 0 else 0.0  # no overflow
        if not norm > ZERO_LENGTH:
            raise ScenarioError(path, f"expected a spin-axis direction (a non-zero vector), got length {norm:.3g}")
        if abs(norm - 1.0) > 1e-12:
            notes.append(CheckNote(f"{path} normalised (its length was {norm:.6g})"))
        unit[key] = _frozen((vector / largest) / (norm / largest))
    cosine = float(unit["gamma1"] @ unit["gamma2"])
    if abs(cosine) > PARALLEL_RSA:
        raise ScenarioError(
            "rsa.gamma2",
            f"expected a spin axis not parallel to gamma1 (|γ1·γ2| <= {PARALLEL_RSA}), got γ1·γ2 = {cosine:.6f}",
        )
    if model == "micron45" and abs(cosine) > 1e-9:
        notes.append(f"rsa: γ1·γ2 = {cosine:.3g}; model micron45 assumes orthogonal spin axes (Eq. 3.2-14)")
    return unit["gamma1"], unit["gamma2"]


def _errors(section, model):
    """σ of every block [SI] and the Markov correlation times [s]."""
    errors, taus = {}, {}
    for block in BLOCKS:
        node = _get(section, block.key)
        if block.key in IMU_NOISE_TAUS:
            continue  # the IMU-noise blocks: _imu_noise
        if block.markov:
            node = node or {}
            taus[block.key] = _correlation_times(node, block, model)
            node = node.get("sigma")
        sigma = np.zeros(block.size) if node is None else np.reshape(node, block.size)
        errors[block.key] = _frozen(sigma)
    for block in BLOCKS:
        if block.key in IMU_NOISE_TAUS:
            continue
        if block.markov and np.any(errors[block.key] != 0) and not np.all(np.isfinite(taus[block.key])):
            raise ScenarioError(
                f"errors.{block.key}.correlation_time",
                "missing: a nonzero sigma needs a correlation time such as '10 min' or '1 hr'",
            )
    _imu_noise(section, errors, taus)
    return errors, taus


#: The IMU-noise blocks: the key of a Markov block's correlation time and its default [s]
#: (None: a white noise or a random walk). docs/scenario.md, "IMU noise".
IMU_NOISE_TAUS = {
    "angle_random_walk": None,
    "velocity_random_walk": None,
    "rate_random_walk": None,
    "bias_instability.gyro": ("bias_instability.correlation_time.gyro", 3600.0),
    "bias_instability.accelerometer": ("bias_instability.correlation_time.accelerometer", 3600.0),
}


def _imu_noise(section, errors, taus):
    """σ of the IMU-noise blocks [SI] and their correlation times [s].

    White noise has no state; the rate random walk and each bias instability have their own
    (ε_w, ε_bi, ∇_bi, which the model appends when the key is given), beside the report's Markov
    states ε_r, ∇_r, so every combination of keys runs. Bias instability B becomes the Markov
    σ = 1.076 B (:data:`micron_cov.sources.BIAS_INSTABILITY_SIGMA`) with the stated correlation
    time (docs/scenario.md, "IMU noise").
    """
    for key, tau_spec in IMU_NOISE_TAUS.items():
        node = _get(section, key)
        sigma = np.zeros(3) if node is None else np.reshape(np.asarray(node, float), -1) * np.ones(3)
        if tau_spec is None:
            taus[key] = _frozen(np.full(3, np.inf))  # no correlation time: white or a random walk
        else:
            tau = _get(section, tau_spec[0])
            taus[key] = _frozen(np.full(3, tau_spec[1] if tau is None else float(tau)))
            sigma = BIAS_INSTABILITY_SIGMA * sigma
        errors[key] = _frozen(sigma)


def _correlation_times(node, block, model):
    """Three correlation times [s]; inf where none is given; one value for micron45's accelerometer (R6)."""
    taus = node.get("correlation_time")
    if taus is None:
        return _frozen(np.full(3, np.inf))
    equal = np.allclose(taus, taus[0], rtol=1e-12, atol=0.0)
    if model == "micron45" and block.key == "accelerometer.random" and not equal:
        raise ScenarioError(
            f"errors.{block.key}.correlation_time",
            f"model micron45 needs one correlation time for all three axes (docs/model.md rule R6), "
            f"got {', '.join(f'{t:g} s' for t in taus)}; give one value or use model: exact",
        )
    return _frozen(taus)


def _get(section, dotted):
    """``section['a']['b']`` for ``'a.b'``, None if any level is absent."""
    for key in dotted.split("."):
        if not isinstance(section, dict) or key not in section:
            return None
        section = section[key]
    return section


def _events(items, duration, notes):
    """AttitudeEvents sorted by time, each inside the run, no two at one time."""
    events = []
    for i, item in enumerate(items):
        at = item["at"]
        if not 0 < at < duration:
            raise ScenarioError(
                f"events[{i}].at", f"expected a time inside the run (0 s < at < {duration:g} s), got {at:g} s"
            )
        events.append((at, i, _attitude(item["attitude"], f"events[{i}].attitude", notes)))
    ordered = sorted(events, key=lambda e: e[0])
    for (t0, i0, _), (t1, i1, _) in zip(ordered, ordered[1:]):
        if t0 == t1:
            raise ScenarioError(
                f"events[{max(i0, i1)}].at",
                f"expected one event per time, got two at {t1:g} s (events[{min(i0, i1)}] and events[{max(i0, i1)}])",
            )
    if [e[1] for e in ordered] != list(range(len(events))):
        notes.append(CheckNote("events sorted by time (the file lists them out of order)"))
    return tuple(AttitudeEvent(at, matrix) for at, _, matrix in ordered)


# --- measurements ------------------------------------------------------------------------
#: Largest speed at which a zero-velocity update is accepted [m/s].
REST_SPEED = 1e-6


def _measurements(items, model, duration, motion):
    """MeasurementSpecs of the walked ``measurements`` list, every time inside the run."""
    specs, left = [], MAX_UPDATES
    for i, item in enumerate(items):
        key = f"measurements[{i}]"
        kind = item["type"]
        axes = _measurement_axes(item, kind, key)
        spec = MeasurementSpec(
            type=kind,
            axes=axes,
            sigma=_frozen(_measurement_sigma(item["sigma"], kind, axes, key)),
            times=_frozen(_measurement_times(item, duration, key, left)),
            key=key,
            times_key=f"{key}.at" if "at" in item else f"{key}.every",
        )
        left -= len(spec.times)
        states = getattr(model_class(model), "states", None)
        if states is not None:  # the model has the states the measurement needs (or the key is named)
            observation_matrix(spec, [s.name for s in states])
        if spec.kind.at_rest and motion is not None:
            _check_at_rest(spec, motion)
        specs.append(spec)
    return tuple(specs)


def _measurement_axes(item, kind, key):
    options = measurement_kind(kind, key).axis_options
    if "axes" not in item:
        return options[0]
    if len(options) == 1:
        raise ScenarioError(f"{key}.axes", f"a {kind} measurement has one axis ({options[0][0]}); remove 'axes'")
    return options[0] if item["axes"] == "all" else options[1]


def _measurement_sigma(value, kind, axes, key):
    """σ per axis [SI], each > 0, from one value or one per axis."""
    items = value if isinstance(value, list) else [value] * len(axes)
    if len(items) != len(axes):
        raise ScenarioError(
            f"{key}.sigma",
            f"expected one value per measured axis ({', '.join(axes)}) or one value for all, got {describe(value)}",
        )
    sigma = []
    for j, item in enumerate(items):
        where = f"{key}.sigma[{j}]" if isinstance(value, list) else f"{key}.sigma"
        si = parse_quantity(item, measurement_kind(kind, key).quantity, where)
        if not (si > 0 and math.isfinite(si)):
            raise ScenarioError(
                where,
                f"expected a positive finite 1σ (a reference with no error is a limit, "
                f"not a value: give a small σ), got {shorten(repr(item))}",
            )
        sigma.append(check_sigma(si, measurement_kind(kind, key).quantity, where, item))
    return np.array(sigma)


def _update_limit(count, left, where, run="a run"):
    """Refuse ``count`` more updates when only ``left`` of :data:`MAX_UPDATES` remain (before any time is built)."""
    if count > left:
        others = "" if left == MAX_UPDATES else f" with the measurements before it ({MAX_UPDATES - left} updates)"
        raise ScenarioError(where, f"expected at most {MAX_UPDATES:.0e} updates in {run}{others}, got {count:.3g}")


def _measurement_times(item, duration, key, left=MAX_UPDATES):
    """Update times [s]: sorted, distinct, inside the run (0 < t <= duration)."""
    if "at" in item:
        for name in ("from", "until"):
            if name in item:
                raise ScenarioError(f"{key}.{name}", "belongs with 'every', not with 'at' (list only the times)")
        times = np.array(item["at"], dtype=float)
        for j, t in enumerate(times):
            if not 0 < t <= duration * (1 + 1e-12):
                raise ScenarioError(
                    f"{key}.at[{j}]",
                    f"expected a time inside the run (0 s < t <= {duration:g} s; "
                    f"the state at 0 s is errors.initial), got {t:g} s",
                )
        order = np.sort(times)
        same = np.flatnonzero(np.diff(order) == 0)
        if same.size:
            raise ScenarioError(f"{key}.at", f"expected distinct times, got {order[same[0]]:g} s twice")
        return np.minimum(order, duration)
    every = item["every"]
    start, end = item.get("from", 0.0), item.get("until", duration)
    if not 0 <= start < duration:
        raise ScenarioError(
            f"{key}.from", f"expected a time inside the run (0 s <= from < {duration:g} s), got {start:g} s"
        )
    if not start < end <= duration * (1 + 1e-12):
        raise ScenarioError(
            f"{key}.until",
            f"expected a time after from ({start:g} s) and not after the end of the "
            f"run ({duration:g} s), got {end:g} s",
        )
    if every > (end - start) * (1 + 1e-12):
        span = "the run" if end - start == duration else f"from-until ({end - start:g} s)"
        raise ScenarioError(
            f"{key}.every",
            f"expected an interval no longer than {span} ({end - start:g} s), got {every:g} s: it gives no update",
        )
    count = (end - start) / every * (1 + 1e-12)
    _update_limit(count, left, f"{key}.every")
    count = int(math.floor(count))
    return np.minimum(start + every * np.arange(1, count + 1), min(end, duration))


def _check_at_rest(spec, motion):
    """Refuse a zero-velocity update at a time the vehicle moves."""
    speed = np.linalg.norm(np.atleast_2d(motion.state(spec.times).velocity), axis=-1)
    moving = np.flatnonzero(speed > REST_SPEED)
    if moving.size:
        j = int(moving[0])
        raise ScenarioError(
            spec.key,
            f"zero-velocity updates need the vehicle at rest; at t = {spec.times[j]:g} s "
            f"it moves at {speed[j]:.3g} m/s (use type: velocity with a reference, "
            f"or times when it stands still)",
        )


# --- alignment ------------------------------------------------------------------------------
#: Largest growth of the undamped vertical channel's σ, cosh(gap/τ_s), a run may have between
#: altitude updates (a thousandfold: 50 ft become 8 nm, far outside the small-error model).
VERTICAL_GROWTH_LIMIT = 1e3


def _vertical_damping(block, measurements, duration, constants, notes):
    """``vertical_channel.damping``: explicit, else ``none`` with altitude updates, else ``altimeter``.

    An undamped channel without altitude updates over a stretch of the run long enough for its
    σ to grow more than :data:`VERTICAL_GROWTH_LIMIT`-fold is refused; a shorter one is noted.
    """
    altitude = [m for m in measurements if m.kind.altimeter]
    damping = block.get("damping", "none" if altitude else "altimeter")
    if damping == "altimeter":
        if altitude:
            notes.append(
                "vertical_channel.damping: altimeter with altitude measurements: the loop of Appendix A "
                "stays on and the updates read the same altimeter as well (omit 'damping' to let the "
                "updates replace the loop)"
            )
        return damping
    tau_s = unstable_time_constant(constants.earth_radius, constants.gravity)
    stops = np.unique(np.concatenate([[0.0, duration]] + [m.times for m in altitude]))
    gap = float(np.max(np.diff(stops)))
    growth = math.cosh(min(gap / tau_s, 700.0))
    where = "vertical_channel.damping" if "damping" in block else "measurements"
    if growth > VERTICAL_GROWTH_LIMIT:
        what = "the run" if not altitude else "the longest stretch without an altitude update"
        raise ScenarioError(
            where,
            f"the undamped vertical channel grows as cosh(t/{tau_s:.0f} s): over {what} "
            f"({gap:g} s) its σ would grow {growth:.3g}-fold (limit "
            f"{VERTICAL_GROWTH_LIMIT:g}); add altitude updates or use damping: altimeter",
        )
    if not altitude:
        notes.append(
            f"vertical_channel.damping: none without altitude updates: the vertical channel is undamped "
            f"(σ grows as cosh(t/{tau_s:.0f} s), {growth:.3g}-fold by the end)"
        )
    elif "damping" not in block:
        notes.append(
            "vertical channel undamped: the altitude measurements read the altimeter in place of the "
            "damping loop (vertical_channel.damping: none; docs/aided.md)"
        )
    return damping


def _alignment(block, place, notes):
    """The :class:`Alignment` of a walked ``alignment`` block (None if absent); refused on a moving vehicle."""
    if block is None:
        return None
    if place.get("moving"):
        raise ScenarioError(
            "alignment",
            "a stationary alignment needs the navigator at rest at site and attitude: "
            "remove 'alignment' or the trajectory",
        )
    duration = block["duration"]
    zv = block["zero_velocity"]
    step = zv["every"]
    if step > duration * (1 + 1e-12):
        raise ScenarioError(
            "alignment.zero_velocity.every",
            f"expected an interval no longer than alignment.duration ({duration:g} s), got {step:g} s",
        )
    n = duration / step
    if abs(n - round(n)) > 1e-9 * n:
        raise ScenarioError(
            "alignment.duration",
            f"expected a whole multiple of alignment.zero_velocity.every "
            f"({step:g} s), got {duration:g} s ({n:.6g} intervals)",
        )
    _update_limit(n, MAX_UPDATES, "alignment.zero_velocity.every", "an alignment")
    axes = measurement_kind("zero_velocity").axes
    specs = [
        MeasurementSpec(
            "zero_velocity",
            axes,
            _frozen(_measurement_sigma(zv["sigma"], "zero_velocity", axes, "alignment.zero_velocity")),
            _frozen(step * np.arange(1, round(n) + 1)),
            "alignment.zero_velocity",
        )
    ]
    if "heading" in block:
        every = block["heading"]["every"]
        ratio = every / step
        if not (ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) <= 1e-9 * ratio) or every > duration * (1 + 1e-12):
            raise ScenarioError(
                "alignment.heading.every",
                f"expected a whole multiple of "
                f"alignment.zero_velocity.every ({step:g} s) within "
                f"alignment.duration ({duration:g} s), got {every:g} s",
            )
        times = every * np.arange(1, int(round(n) // round(ratio)) + 1)
        sigma = check_sigma(block["heading"]["sigma"], "angle", "alignment.heading.sigma", block["heading"]["sigma"])
        specs.append(MeasurementSpec("heading", ("heading",), _frozen([sigma]), _frozen(times), "alignment.heading"))
    output_step = block.get("output_step", step)
    ratio = output_step / step
    if not (ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) <= 1e-9 * ratio) or output_step > duration * (1 + 1e-12):
        raise ScenarioError(
            "alignment.output_step",
            f"expected a whole multiple of alignment.zero_velocity.every "
            f"({step:g} s) within alignment.duration ({duration:g} s), "
            f"got {output_step:g} s",
        )
    initial = {
        f"initial.{key}": _frozen(np.reshape(block["initial"].get(key, np.zeros(3)), 3))
        for key in ("psi", "velocity", "position")
    }
    if np.max(initial["initial.psi"]) > math.radians(5.0):
        notes.append(
            "alignment.initial.psi above 5 deg: the linear error model holds for small angles only (docs/alignment.md)"
        )
    return Alignment(duration, step, float(round(ratio) * step), tuple(specs), initial)


def _from_alignment(values, notes):
    """Whether ``errors.initial`` is ``from_alignment``; refused without an ``alignment`` block."""
    if values.get("errors", {}).get("initial") != "from_alignment":
        return False
    if "alignment" not in values:
        raise ScenarioError(
            "errors.initial",
            "from_alignment needs an alignment block (docs/alignment.md), "
            "or give the initial sigmas psi, velocity, position",
        )
    notes.append(
        StartNote(
            f"errors.initial: from_alignment: the run starts from the covariance at the end of the "
            f"{values['alignment']['duration'] / 60:g}-min alignment (micron-cov align)"
        )
    )
    return True


# --- the filter block (micron-cov filter) --------------------------------------------------

#: The word that stands for the nine navigation states in ``filter.states``.
FILTER_STATES_SHORTHAND = "navigation"


#: Quantity kind of a state's value, by its display unit (micron_cov.states).
_STATE_KINDS = {
    "arcsec": "angle",
    "kts": "velocity",
    "nm": "length",
    "mrad": "dimensionless",
    "deg/hr": "rate",
    "ug": "acceleration",
    "ft": "length",
    "ft/s": "velocity",
    "deg/hr/g": "rate_per_g",
    "ppm": "dimensionless",
    "m": "length",
    "m/s": "velocity",
    "rad": "angle",
}


DEFAULT_NOISE_INTERVAL = 3600.0  # [s] ``per`` of a process_noise entry when not given


def _filter(block, model):
    """FilterSpec of a walked ``filter`` block, its names checked against the model's states."""
    if block is None:
        return None

    infos = {s.name: s for s in model_class(model).states}
    options = list(infos) + [FILTER_STATES_SHORTHAND]
    states = []
    for key, name in block["states"]:
        if name == FILTER_STATES_SHORTHAND:
            states.extend(n for n in list(infos)[:9] if n not in states)
            continue
        if name not in infos:
            close = nearest_name(name, options)
            hint = f" (did you mean '{close}'?)" if close else f"; see micron-cov states --model {model}"
            raise ScenarioError(key, f"unknown state {shorten(repr(name))} of model {model}{hint}")
        if name not in states:
            states.append(name)
    missing = [n for n in list(infos)[:9] if n not in states]
    if missing:
        raise ScenarioError(
            "filter.states",
            f"expected the nine navigation states among the filter's states "
            f"(add '{FILTER_STATES_SHORTHAND}'); missing {', '.join(missing)}",
        )
    noise = {
        name: _noise_density(value, f"filter.process_noise.{name}", _state_kind(name, states, infos, "process_noise"))
        for name, value in block.get("process_noise", {}).items()
    }
    sigma = {}
    for name, value in block.get("initial_sigma", {}).items():
        kind = _state_kind(name, states, infos, "initial_sigma")
        sigma[name] = walk(value, Quantity(kind, NONNEG), f"filter.initial_sigma.{name}")
    return FilterSpec(tuple(states), noise, sigma)


def _state_kind(name, states, infos, key):
    """Quantity kind of a filter state named under ``filter.KEY``; a state the filter lacks is an error."""
    if name not in states:
        close = nearest_name(name, states)
        hint = f" (did you mean '{close}'?)" if close else "; name one of the states listed in filter.states"
        raise ScenarioError(f"filter.{key}.{shorten(name)}", f"not a state of the filter{hint}")
    return _STATE_KINDS[infos[name].unit]


def _noise_density(value, path, kind):
    """σ²/per [SI²/s] of a ``{sigma, per}`` entry: white noise that grows the state's σ by ``sigma`` every ``per``."""
    spec = Section({"sigma": Quantity(kind, NONNEG, required=True), "per": Quantity("time", POSITIVE)})
    entry = walk(value, spec, path)
    return entry["sigma"] ** 2 / entry.get("per", DEFAULT_NOISE_INTERVAL)
