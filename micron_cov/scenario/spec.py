"""The typed scenario: frozen values, all in SI, that every analysis reads.

:class:`Scenario` and the specifications it holds (:class:`Constants`, :class:`AttitudeEvent`,
:class:`Alignment`, :class:`FilterSpec`, and the measurement specifications of
:mod:`micron_cov.models.measurements`) are what a scenario file means once read: no units, no
YAML, no raw document walked again. :mod:`micron_cov.scenario.loader` builds them from a file;
a Scenario made in Python (``dataclasses.replace`` of a loaded one) meets the same limits
(:mod:`micron_cov.scenario.fields`). Nothing here imports above the numerics floor.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..errors import ArgumentTypeError
from ..states import state_units
from .fields import check_fields

__all__ = [
    "CheckNote",
    "StartNote",
    "Alignment",
    "Constants",
    "AttitudeEvent",
    "Scenario",
    "require_scenario",
    "FilterSpec",
    "ImplementationSpec",
    "SimulationSpec",
    "VibrationSpec",
]


@dataclass(frozen=True)
class Alignment:
    """A stationary alignment at the scenario's site and attitude (docs/alignment.md).

    Parameters
    ----------
    duration : float [s]
        Length of the alignment.
    step : float [s]
        Its propagation step: the zero-velocity update interval.
    output_step : float [s]
        Its output step, a whole multiple of ``step``.
    measurements : tuple of MeasurementSpec
        The zero-velocity updates (``alignment.zero_velocity``) and the optional heading aid.
    initial : mapping of str to ndarray
        1σ it starts from, ``"initial.psi"``, ``"initial.velocity"``, ``"initial.position"``
        (each shape (3,), in L, SI).
    """

    duration: float
    step: float
    output_step: float
    measurements: tuple
    initial: Mapping[str, np.ndarray]


@dataclass(frozen=True)
class Constants:
    """Physical constants (docs/model.md §1), each overridable by a scenario.

    Parameters
    ----------
    earth_radius : float [m]
        R.
    gravity : float [m/s²]
        g (magnitude of gravity at the site).
    earth_rate : float [rad/s]
        Ω.
    """

    earth_radius: float = 6378137.0
    gravity: float = 9.80665
    earth_rate: float = 7.292115e-5

    @property
    def schuler_frequency(self):
        """ω_s = sqrt(g/R) [rad/s]."""
        return float(np.sqrt(self.gravity / self.earth_radius))


@dataclass(frozen=True)
class AttitudeEvent:
    """A discrete change of the case attitude.

    Parameters
    ----------
    time : float [s]
        When the case rotates (0 < time < duration).
    C_ML : ndarray, shape (3, 3)
        The new case-to-level DCM (orthonormal).
    """

    time: float
    C_ML: np.ndarray


@dataclass(frozen=True)
class VibrationSpec:
    """The vibro-pendulous motion of ``simulation.vibration`` (docs/mcsp.md, "Vibration"), checked.

    Parameters
    ----------
    frequency : float [Hz]
        f_p, below TLF/2.
    moment_arm : float [m]
        L, the pendulum's arm (given, or from a_n,max = L ω_p² β_max, Eq. 2.3-1).
    max_angle : float [rad]
        β_max, below 90 deg (default k/ω_p², Eq. 2.3-2).
    axis : str or tuple of 3 float
        The pivot axis in B (``"x"``, ``"y"``, ``"z"`` or a vector, not normalised).
    arm : str or tuple of 3 float
        The direction the arm hangs along at β = 0, perpendicular to ``axis``.
    phase : float [rad]
        Phase of the pendulum's sine at t = 0: ``β = β_max sin(ω_p t + phase)`` (default 0).
    """

    frequency: float
    moment_arm: float
    max_angle: float
    axis: str | tuple
    arm: str | tuple
    phase: float = 0.0


@dataclass(frozen=True)
class ImplementationSpec:
    """The navigation computer's implementation: ``simulation.mechanization`` and ``.quantization``.

    The defaults are the ideal computer ``micron-cov simulate`` flies without the keys
    (docs/mcsp.md, "Implementation choices").

    Parameters
    ----------
    integration : str
        Slow loop: ``"midpoint"`` (second order) or ``"euler"`` (first order).
    projection : str
        Fast loop: ``"average"`` (Δv^S on the mean of the interval's end readouts) or ``"start"``
        (on the readouts at the interval's start).
    arithmetic : str
        ``"float64"`` or ``"float32"``: the word the computer stores its navigation quantities in.
    accelerometer_quantum : float [m/s]
        Δv pulse weight of each accelerometer (0: no quantization).
    readout_quantum : float [rad]
        Resolution of each direction-cosine component of the MESG readouts γc (0: none).
    """

    integration: str = "midpoint"
    projection: str = "average"
    arithmetic: str = "float64"
    accelerometer_quantum: float = 0.0
    readout_quantum: float = 0.0

    @property
    def ideal(self):
        """Whether every choice is the default (the computer of the covariance models' scheme)."""
        return self == ImplementationSpec()


@dataclass(frozen=True)
class SimulationSpec:
    """The ``simulation`` block: how ``micron-cov simulate`` flies the mechanization, parsed once.

    Parameters
    ----------
    tlf, flf, slf : float [Hz]
        Truth, fast and slow loop frequencies (TLF ≥ FLF ≥ SLF, whole ratios; default 64, 64, 16).
    vibration : VibrationSpec or None
        The pendulum, or None for no vibration.
    errors : mapping or None
        ``simulation.errors``: the signed values of a single trial's errors as the file gives
        them (nested by block key, SI), or None to draw them from the scenario's 1σ.
    given : bool
        Whether the file has a ``simulation`` block at all.
    implementation : ImplementationSpec
        ``simulation.mechanization`` and ``simulation.quantization`` (default: the ideal computer).
    start : str
        ``"truth"``: the navigator starts with the true velocity; ``"rest"``: at zero velocity
        (plus the initial velocity error) while the truth moves.
    truth_segments : tuple of (float, float)
        ``(start [s], TLF [Hz])`` of each trajectory segment when any gives
        ``trajectory.segments[i].tlf`` (the others take ``tlf``); empty: ``tlf`` throughout.
    """

    tlf: float = 64.0
    flf: float = 64.0
    slf: float = 16.0
    vibration: VibrationSpec | None = None
    errors: Mapping | None = None
    given: bool = False
    implementation: ImplementationSpec = field(default_factory=ImplementationSpec)
    start: str = "truth"
    truth_segments: tuple = ()

    @property
    def rates(self):
        """``{"tlf", "flf", "slf"}`` [Hz], and ``truth_segments`` when the truth rate is given per segment."""
        rates = {"tlf": self.tlf, "flf": self.flf, "slf": self.slf}
        return {**rates, "truth_segments": self.truth_segments} if self.truth_segments else rates


class CheckNote(str):
    """A loader's note that records what it did to a value, not something to act on.

    ``micron-cov check`` prints it and ``summary.json`` keeps it (``notes``), as every note;
    the commands that run a scenario do not print it on every run (``Scenario.run_notes``).
    An orthonormalised ``C_ML`` (the report's Eq. 3.3-8 is orthonormal to three decimals), a
    normalised spin axis, events sorted by time and the instrument file the errors came from
    are such notes.
    """

    __slots__ = ()


class StartNote(str):
    """A loader's note on how the navigation run starts (``errors.initial: from_alignment``).

    The runs that start from it print it (propagate, budget …: it says what they compute) and
    ``check`` prints it; ``align``, which computes the alignment that start comes from, does not
    (:attr:`Scenario.align_notes`).
    """

    __slots__ = ()


@dataclass(frozen=True)
class Scenario:
    """A validated scenario, all in SI.

    Parameters
    ----------
    name : str
        Free text.
    model : str
        ``"micron45"`` or ``"exact"``.
    latitude : float [rad]
        Site latitude.
    constants : Constants
        R, g, Ω.
    C_ML : ndarray, shape (3, 3)
        Case-to-level DCM at t0 (orthonormal).
    gamma1, gamma2 : ndarray, shape (3,)
        Unit RSA vectors in L at t0.
    duration : float [s]
        Length of the run.
    step : float [s]
        Propagation step (of micron45), and the output step unless ``output_step`` is given.
    tau_vertical : float [s]
        Vertical-channel time constant τ (Appendix A).
    zeta : float [-]
        Vertical-channel damping ratio ξ.
    vertical_damping : str
        ``vertical_channel.damping``: ``"altimeter"`` (the loop of Appendix A with τ, ξ) or
        ``"none"`` (the pure inertial vertical channel, its gains zero). The loader's default
        is ``"none"`` when the file has an ``altitude`` measurement (the altimeter is then read
        by the updates instead of the loop), ``"altimeter"`` otherwise; a Scenario built
        directly keeps ``"altimeter"`` unless given.
    errors : mapping of str to ndarray
        1σ of every block of :data:`micron_cov.sources.BLOCKS`, keyed by block key
        (``"mesg1.bias_drift"`` …), SI, zeros where the scenario gives none. Every
        value is a read-only array of shape ``(block.size,)``: (3,) for a triad,
        (1,) for a scalar such as ``"altimeter.bias"``.
    correlation_times : mapping of str to ndarray [s]
        ``"random_drift"`` and ``"accelerometer.random"``: three correlation times each
        (read-only, shape (3,)); ``inf`` where the file gives none, which it may only
        do when that block's σ is zero (the process is absent).
    mass_unbalance_coefficient : float [rad·s/m]
        P_g, deterministic (deg/hr per g in the file).
    events : tuple of AttitudeEvent
        Sorted by time, each inside the run.
    output_units : mapping of str to str
        Display unit per state (:func:`micron_cov.states.state_units` of the file's
        ``output.units``): every navigation state (default arcsec, kts, nm, with dv_D in ft/s and
        dr_D in ft), and any other state not shown in its table's unit. A mapping of group keys
        (``{"dr": "m"}``) or a ``system`` is accepted too and read the same way.
    notes : tuple of str
        What the loader did that the user should know (orthonormalised C_ML …); the
        :class:`CheckNote` ones are printed by ``check`` only (:attr:`run_notes`: the others).
    document : dict
        The parsed document with the instrument files' errors merged into its
        ``errors`` and the ``instruments`` key removed, so that it is
        self-contained: ``scenario_from_dict(s.document)`` rebuilds the scenario.
    source : str or None
        Path of the file it came from.
    output_step : float or None [s]
        Output step, a whole multiple of ``step``; None means ``step``.
    trajectory : Motion or None
        The true motion of a moving vehicle (a :class:`micron_cov.trajectory.Trajectory`,
        ``Turntable``, ``Scorsby`` or :class:`micron_cov.scenario.trajectory_file.RecordedTrajectory`,
        each with ``duration`` [s] and ``state(t)``); None for the stationary laboratory.
    earth : EarthModel or None
        The earth the motion happens on (:func:`micron_cov.earth.earth_model`); None means
        the sphere of ``constants``.
    C_MB : ndarray, shape (3, 3) or None
        The mount: case frame M to body frame B (orthonormal); None means identity. The case
        attitude is C_ML(t) = C_BL(t) C_MB, and ``C_ML`` above is C_ML(0).
    moving : bool
        True when ``trajectory`` is given. Then ``latitude`` is the start latitude,
        ``duration`` the motion's (or ``time.duration`` if shorter) and ``events`` is empty.
    measurements : tuple of MeasurementSpec
        The ``measurements`` block (:class:`micron_cov.models.measurements.MeasurementSpec`,
        in the file's order, every time inside the run); empty for an unaided run.
    alignment : Alignment or None
        The ``alignment`` block (a stationary scenario only); None when absent.
    from_alignment : bool
        ``errors.initial: from_alignment``: the run starts from the alignment's final
        covariance (:func:`micron_cov.analysis.alignment.handoff_covariance`), and the
        ``initial.*`` entries of ``errors`` are zero.
    filter : FilterSpec or None
        The filter model of ``micron-cov filter`` (the ``filter`` block); None without one.
    simulation : SimulationSpec
        The ``simulation`` block of ``micron-cov simulate`` (loop rates, vibration, fixed errors).

    Raises
    ------
    ScenarioError
        On construction (and ``dataclasses.replace``), for fields the loader would refuse: a
        latitude at a pole, a C_ML that is not a rotation, parallel spin axes, a non-positive
        step … (:func:`micron_cov.scenario.fields.check_fields`), naming the file's key.
    """

    name: str
    model: str
    latitude: float
    constants: Constants
    C_ML: np.ndarray
    gamma1: np.ndarray
    gamma2: np.ndarray
    duration: float
    step: float
    tau_vertical: float
    zeta: float
    errors: Mapping[str, np.ndarray]
    correlation_times: Mapping[str, np.ndarray]
    mass_unbalance_coefficient: float = 0.0
    events: tuple = ()
    output_units: Mapping[str, str] = field(default_factory=state_units)
    notes: tuple = ()
    document: dict = field(default_factory=dict)
    source: str | None = None
    output_step: float | None = None
    trajectory: object | None = None
    earth: object | None = None
    C_MB: np.ndarray | None = None
    moving: bool = False
    measurements: tuple = ()
    alignment: Alignment | None = None
    from_alignment: bool = False
    filter: object | None = None
    vertical_damping: str = "altimeter"
    simulation: SimulationSpec = field(default_factory=SimulationSpec)

    def __post_init__(self):
        check_fields(self)  # a Scenario made or replaced in Python meets the loader's limits

    @property
    def run_notes(self):
        """The loader's notes a run prints: every note but the :class:`CheckNote` ones ``check`` prints."""
        return tuple(note for note in self.notes if not isinstance(note, CheckNote))

    @property
    def align_notes(self):
        """The notes ``align`` prints: :attr:`run_notes` but the :class:`StartNote` ones."""
        return tuple(note for note in self.run_notes if not isinstance(note, StartNote))

    @property
    def n_steps(self):
        """Number of propagation steps (the last one may be shorter if the step does not divide the duration)."""
        return int(np.ceil(self.duration / self.step - 1e-9))

    @property
    def output_stride(self):
        """Propagation steps per output step (1 unless ``output_step`` is given)."""
        if self.output_step is None:
            return 1
        return max(1, int(round(self.output_step / self.step)))

    def step_times(self):
        """Propagation times [s] at ``step``, t0 = 0 included, the duration included."""
        times = np.arange(self.n_steps + 1, dtype=float) * self.step
        times[-1] = self.duration
        return times

    def output_times(self):
        """Output times [s]: every ``output_stride``-th propagation time, t0 and the duration included."""
        times = self.step_times()
        stride = self.output_stride
        if stride == 1:
            return times
        out = times[::stride]
        return out if out[-1] == times[-1] else np.append(out, times[-1])


def require_scenario(obj, where):
    """Refuse anything but a :class:`Scenario` with the library's own error.

    Parameters
    ----------
    obj : object
        What the caller passed as a scenario.
    where : str
        The function or argument it was passed to, for the message.

    Returns
    -------
    Scenario
        ``obj``, unchanged.

    Raises
    ------
    ArgumentTypeError
        If ``obj`` is not a Scenario (a path is pointed to :func:`load_scenario`).
    """
    if isinstance(obj, Scenario):
        return obj
    hint = " (load it first with micron_cov.load_scenario)" if isinstance(obj, (str, os.PathLike)) else ""
    raise ArgumentTypeError(f"{where}: expected a Scenario, got {type(obj).__name__}{hint}")


@dataclass(frozen=True)
class FilterSpec:
    """The ``filter`` block: which states the filter models and how it is tuned (docs/scenario.md).

    Parameters
    ----------
    states : tuple of str
        The filter's states (names of :mod:`micron_cov.states`), ``navigation`` expanded.
    process_noise : mapping of str to float [SI²/s]
        White-noise density added on a filter state (``σ² / per`` of the file's entry).
    initial_sigma : mapping of str to float [SI]
        Initial 1σ of a filter state, replacing the truth model's.
    """

    states: tuple
    process_noise: Mapping[str, float]
    initial_sigma: Mapping[str, float]
