"""One MCSP trial: truth, fast and slow loops along a scenario's motion (docs/mcsp.md).

:func:`simulate` runs the mechanization (the loops of :mod:`micron_cov.mcsp.loops`, or the same on
the compiled kernels of :mod:`micron_cov.mcsp.compiled`) with one set of signed errors and returns the navigation
errors ψ, δv, δr at the output times, resolved in the true L at the true position::

    expm(−[ψ×]) = T̂ Tᵀ          (TRIAD: S_N1 and the S_N1–S_N2 plane's normal, computed
                                  in L through C_E^L C_N̂^E, against the true γ1, γ1×γ2)
    δv^L = C_E^L (C_N̂^E v̂^N − C_L^E v^L),   δr^L = C_E^L (R̂^E − R^E)

ψ so defined is the rotation of the computed spin frame: the in-plane shift of S_N2 that
the redundant-axis control makes (a deformation, not a rotation) is not in it, as in the
linear models (docs/sensing.md).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..dataframes import label, pandas_module, time_index, unit_factors
from ..earth import earth_model
from ..errors import ScenarioError
from ..models.navigation import loop_gains_of
from ..scenario.spec import require_scenario
from ..states import nav_states
from ..trajectory import Turntable
from ..vibration import scenario_vibration, vibrated
from .compiled import fly, use_kernels
from .free_rates import fly_free_trials
from .loops import fly as fly_numpy
from .sizing import check_trial_fits
from .truth_nodes import TruthNodes

__all__ = [
    "Rates",
    "Trial",
    "simulate",
    "motion_of",
    "NAVIGATION_STATES",
    "DEFAULT_RATES",
    "DEFAULT_REDUNDANT_AXIS_GAIN",
    "output_nodes",
    "gains_of",
    "markov_parameters",
]

#: The nine outputs, in order (the navigation states of rms.csv).
NAVIGATION_STATES = ("psi_N", "psi_E", "psi_D", "dv_N", "dv_E", "dv_D", "dr_N", "dr_E", "dr_D")
#: k_c of Eq. (C-3) when none is given (k/(1+k) = 1/2 for orthogonal spin axes); the report gives no value.
DEFAULT_REDUNDANT_AXIS_GAIN = 1.0
_MAX_CHUNK = 1 << 15  # TLF steps handled at once


@dataclass(frozen=True)
class Rates:
    """Loop frequencies of the mechanization: TLF ≥ FLF ≥ SLF, any positive frequencies.

    Whole-multiple ratios fly the nested loops of :mod:`micron_cov.mcsp.loops`; others the
    interpolating driver of :mod:`micron_cov.mcsp.free_rates` (docs/mcsp.md, "Free loop rates").
    A fast loop faster than the truth, or a slow loop faster than the fast loop, is refused:
    the first would sample the truth's interpolation rather than the motion, the second would
    navigate on fractions of one accelerometer increment.

    Parameters
    ----------
    tlf : float [Hz]
        Truth loop frequency.
    flf : float [Hz]
        Fast loop frequency (accelerometer sampling and S-frame projection).
    slf : float [Hz]
        Slow loop frequency (navigation, spin-axis propagation, redundant-axis control).
    truth_segments : tuple of (float, float)
        ``(start [s], TLF [Hz])`` of each trajectory segment when the truth loop runs at a rate
        per segment (``trajectory.segments[i].tlf``; docs/mcsp.md, "Truth rate per segment"):
        the interpolating driver flies it, each segment's truth nodes at its own rate. Empty
        (default): ``tlf`` throughout.
    """

    tlf: float = 64.0
    flf: float = 64.0
    slf: float = 16.0
    truth_segments: tuple = ()

    def __post_init__(self):
        for name in ("tlf", "flf", "slf"):
            value = float(getattr(self, name))
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"{name}: expected a positive frequency, got {value!r}")
            object.__setattr__(self, name, value)
        for high, low in (("tlf", "flf"), ("flf", "slf")):
            if getattr(self, high) / getattr(self, low) < 1 - 1e-12:
                raise ValueError(
                    f"{high}: expected at least {low} ({getattr(self, low):g} Hz), got {getattr(self, high):g} Hz"
                )
        segments = tuple((float(t), float(f)) for t, f in self.truth_segments)
        for i, (_, f) in enumerate(segments):
            if not np.isfinite(f) or f / self.flf < 1 - 1e-12:
                raise ValueError(f"truth_segments[{i}]: expected a TLF of at least flf ({self.flf:g} Hz), got {f:g} Hz")
        if segments:
            TruthNodes(segments)  # starts from 0 and increasing, or ValueError
        object.__setattr__(self, "truth_segments", segments)

    @property
    def whole(self):
        """True when TLF/FLF and FLF/SLF are whole numbers and one TLF holds throughout (the nested loops fly them)."""
        return not self.truth_segments and all(
            _is_whole(a / b) for a, b in ((self.tlf, self.flf), (self.flf, self.slf))
        )

    @property
    def truth_per_fast(self):
        """TLF steps per FLF step (whole-multiple rates; else the nearest whole number)."""
        return int(round(self.tlf / self.flf))

    @property
    def fast_per_slow(self):
        """FLF steps per SLF step (whole-multiple rates; else the nearest whole number)."""
        return int(round(self.flf / self.slf))

    def scaled(self, k):
        """Every frequency times ``k`` (for the convergence checks).

        Parameters
        ----------
        k : float
            Factor > 0.

        Returns
        -------
        Rates
            ``Rates(k tlf, k flf, k slf)``.
        """
        return Rates(k * self.tlf, k * self.flf, k * self.slf, tuple((t, k * f) for t, f in self.truth_segments))


def _is_whole(ratio):
    return abs(ratio - round(ratio)) <= 1e-9 * ratio


DEFAULT_RATES = Rates()


@dataclass(frozen=True)
class Trial:
    """Signed navigation errors of one trial.

    Parameters
    ----------
    times : ndarray, shape (n,) [s]
        Output times.
    errors : ndarray, shape (n, 9) [rad, m/s, m]
        ψ (N, E, D), δv, δr in the true L (:data:`NAVIGATION_STATES`).
    rates : Rates
        The loop frequencies used.
    inputs : TrialErrors
        The injected errors.
    """

    times: np.ndarray
    errors: np.ndarray
    rates: Rates
    inputs: object

    def to_dataframe(self, states=None, display=True):
        """The signed navigation errors as a pandas DataFrame indexed by time [s] (``errors.csv``).

        Parameters
        ----------
        states : sequence of StateInfo, optional
            The nine navigation states with their display units; default
            :func:`micron_cov.states.nav_states` (``nav_states(scenario.output_units)`` gives a
            scenario's).
        display : bool
            Columns ``STATE [UNIT]`` in display units (True) or SI with bare names.

        Returns
        -------
        pandas.DataFrame
            One column per navigation state (:data:`NAVIGATION_STATES` order).
        """
        pd = pandas_module("Trial.to_dataframe()")
        states = nav_states() if states is None else tuple(states)
        return pd.DataFrame(
            self.errors / unit_factors([s.unit for s in states], display),
            index=time_index(pd, self.times),
            columns=[label(s.name, s.unit, display) for s in states],
        )


def motion_of(scenario):
    """The true motion and mount of a scenario (a resting turntable for the laboratory).

    Parameters
    ----------
    scenario : Scenario
        Moving (its ``trajectory``, ``C_MB``) or stationary (latitude, ``C_ML``, duration).

    Returns
    -------
    motion : Motion
        The true motion; the laboratory is a table at rest at longitude 0 (B = L), on the
        sphere of the scenario's constants; with a ``simulation.vibration`` block, the
        vibro-pendulous motion about it (:mod:`micron_cov.vibration`).
    C_MB : ndarray, shape (3, 3)
        Case frame M in B (the laboratory's C_ML).
    """
    if scenario.moving:
        c_mb = np.eye(3) if scenario.C_MB is None else np.asarray(scenario.C_MB, float)
        return vibrated(scenario.trajectory, scenario_vibration(scenario)), c_mb
    earth = earth_model("sphere", scenario.constants)
    table = Turntable(scenario.latitude, 0.0, 0.0, scenario.duration, earth=earth)
    return vibrated(table, scenario_vibration(scenario)), np.asarray(scenario.C_ML, float)


def gains_of(scenario, motion):
    """k1, k2 of the vertical channel at the start point (ω_s² = g(h0)/(√(R_N R_E) + h0)).

    As the covariance model's (:func:`micron_cov.models.navigation.loop_gains_of`): the
    altimeter-damped loop of Appendix A, or (0, 0) for ``vertical_channel.damping: none``.

    Parameters
    ----------
    scenario : Scenario
        Supplies τ, ζ and the damping of the vertical channel.
    motion : Motion
        The true motion (its start point and earth model).

    Returns
    -------
    tuple of float
        (k1 [1/s], k2 [1/s²]).
    """
    s0 = motion.state(0.0)
    r_n, r_e = motion.earth.radii(s0.latitude)
    g0 = float(motion.earth.gravity(s0.latitude, s0.altitude))
    ws = np.sqrt(g0 / (np.sqrt(r_n * r_e) + float(s0.altitude)))
    return loop_gains_of(scenario, ws)


def start_velocity(scenario, s0):
    """The velocity [m/s, L] the navigator starts from before its error: the true one, or zero at rest.

    Parameters
    ----------
    scenario : Scenario
        Its ``simulation.start``: ``truth`` (default) or ``rest``.
    s0 : KinematicState
        The true state at t = 0.

    Returns
    -------
    ndarray, shape (3,) [m/s]
        ``s0.velocity`` (truth), or zeros (rest: the navigator at rest while the truth moves).
    """
    return s0.velocity if scenario.simulation.start == "truth" else np.zeros(3)


__all__ += ["start_velocity"]


def output_nodes(times, slow_step, duration):
    """SLF node index of each output time.

    Parameters
    ----------
    times : array_like [s]
        Output times.
    slow_step : float [s]
        SLF step.
    duration : float [s]
        Length of the motion.

    Returns
    -------
    ndarray of int
        Node indices.

    Raises
    ------
    ValueError
        For times off the SLF grid, decreasing, negative or beyond the motion.
    """
    times = np.asarray(times, float)
    idx = np.rint(times / slow_step).astype(int)
    if (
        np.any(np.abs(idx * slow_step - times) > 1e-9 * max(1.0, float(np.max(times))))
        or np.any(np.diff(idx) < 0)
        or np.any(idx < 0)
    ):
        raise ValueError(f"output times must be increasing whole multiples of the slow-loop step {slow_step:g} s")
    if idx.max() * slow_step > duration * (1 + 1e-12):
        raise ValueError(f"output times must lie within the motion's {duration:g} s")
    return idx


def markov_parameters(scenario):
    """(β_drift, σ_drift, β_acc, σ_acc) of the two Markov processes.

    Parameters
    ----------
    scenario : Scenario
        Supplies the correlation times and σ of ``random_drift`` and ``accelerometer.random``.

    Returns
    -------
    tuple of ndarray, shape (3,)
        β [1/s] (0 for an infinite or zero correlation time) and σ (SI) of each process.
    """
    betas = []
    for key in ("random_drift", "accelerometer.random"):
        tau = np.asarray(scenario.correlation_times.get(key, np.full(3, np.inf)), float)
        betas.append(np.where(np.isfinite(tau) & (tau > 0), 1.0 / np.where(tau > 0, tau, 1.0), 0.0))
    sig = [np.asarray(scenario.errors.get(k, np.zeros(3)), float) for k in ("random_drift", "accelerometer.random")]
    # the bias instabilities and the rate random walk run apart (:func:`bias_instabilities`, :func:`rate_walk`)
    return betas[0], sig[0], betas[1], sig[1]


def bias_instabilities(scenario):
    """(β_gyro, σ_gyro, β_acc, σ_acc) of the bias instabilities' own Markov processes.

    The truth loop runs each beside the report's process of the same sensor, as the covariance
    models run ε_bi beside ε_r and ∇_bi beside ∇_r: the gyro's in L, added to the random drift;
    the accelerometer's in M, added to the random accelerometer error (docs/mcsp.md, "IMU noise").

    Parameters
    ----------
    scenario : Scenario
        Supplies ``errors.bias_instability`` (the Markov σ = 1.076 B, SI) and its correlation times.

    Returns
    -------
    tuple of ndarray, shape (3,)
        β [1/s] and σ of each process (σ zero when the key is not given).
    """
    out = []
    for key in ("bias_instability.gyro", "bias_instability.accelerometer"):
        tau = np.asarray(scenario.correlation_times.get(key, np.full(3, np.inf)), float)
        out.append(np.where(np.isfinite(tau) & (tau > 0), 1.0 / np.where(tau > 0, tau, 1.0), 0.0))
        out.append(np.asarray(scenario.errors.get(key, np.zeros(3)), float))
    return tuple(out)


__all__ += ["bias_instabilities"]


def rate_walk(scenario):
    """The rate random walk's level K per axis of L [rad/s/√s] (zero when not given).

    The truth loop runs it beside the random drift, as the covariance models run ε_w beside ε_r:
    a walk from zero with increments K√h per truth step h, added to the drift rate in L
    (docs/mcsp.md, "IMU noise").

    Parameters
    ----------
    scenario : Scenario
        Supplies ``errors.rate_random_walk``.

    Returns
    -------
    ndarray, shape (3,)
        K of each axis.
    """
    return np.asarray(scenario.errors.get("rate_random_walk", np.zeros(3)), float)


__all__ += ["rate_walk"]


def white_noise(scenario):
    """(ARW, VRW): the white-noise levels of the gyros and the accelerometers per case axis.

    Parameters
    ----------
    scenario : Scenario
        Supplies ``errors.angle_random_walk`` [rad/√s] and ``errors.velocity_random_walk`` [m/s/√s].

    Returns
    -------
    tuple of ndarray, shape (3,)
        The truth loop adds, per truth step h and per axis of M, a rotation of σ N√h to both
        rotors (common, like the random drift) and a Δv of σ VRW√h to each accelerometer.
    """
    return tuple(
        np.asarray(scenario.errors.get(k, np.zeros(3)), float) for k in ("angle_random_walk", "velocity_random_walk")
    )


__all__ += ["white_noise"]


def check_simulable(scenario, where="simulate"):
    """Refuse what the direct simulation would not fly: a scenario it would run as if the key were absent.

    The MCSP flies the unaided mechanization from errors drawn (or fixed) per source, with the
    case fixed in the body; a scenario with ``measurements``, attitude ``events`` or
    ``errors.initial: from_alignment`` is refused by key rather than flown without them
    (docs/mcsp.md).

    Parameters
    ----------
    scenario : Scenario
        The scenario to fly.
    where : str
        The function it was passed to, for a message about its type.

    Returns
    -------
    Scenario
        ``scenario``, unchanged.

    Raises
    ------
    ArgumentTypeError
        If ``scenario`` is not a Scenario.
    ScenarioError
        Naming ``measurements``, ``events`` or ``errors.initial``.
    """
    require_scenario(scenario, where)
    if scenario.measurements:
        raise ScenarioError(
            "measurements",
            "the direct simulation flies the unaided mechanization: it has no "
            "measurement updates (remove the block, or run propagate for the aided covariance)",
        )
    if scenario.events:
        raise ScenarioError(
            "events",
            "the direct simulation does not fly attitude events: the case stays at "
            "attitude.C_ML (remove the block, or run propagate for the covariance through them)",
        )
    if scenario.from_alignment:
        raise ScenarioError(
            "errors.initial",
            "from_alignment: the direct simulation does not start from an "
            "alignment's covariance (give the initial errors' 1σ, or run propagate or montecarlo "
            "for the hand-off)",
        )
    return scenario


__all__ += ["check_simulable"]


def simulate(
    scenario,
    errors,
    times=None,
    rates=DEFAULT_RATES,
    redundant_axis_gain=DEFAULT_REDUNDANT_AXIS_GAIN,
    noise_seed=None,
    progress=None,
):
    """One trial of the direct simulation of the MICRON mechanization.

    Parameters
    ----------
    scenario : Scenario
        Motion (or laboratory), mount, spin axes (L at t = 0), vertical channel, P_g, Markov
        correlation times and σ (the σ only drive the Markov noise when ``noise_seed`` is given).
    errors : TrialErrors
        Signed error values.
    times : array_like, optional [s]
        Output times, whole multiples of the SLF step; default the scenario's output times.
    rates : Rates
        Loop frequencies; rates that are not whole multiples of each other fly
        :func:`micron_cov.mcsp.free_rates.fly_free`.
    redundant_axis_gain : float or None
        k_c of Eq. (C-3); None solves the redundant-axis fixed point every SLF step.
    noise_seed : int or numpy.random.SeedSequence, optional
        Drives the random drift and accelerometer random error (exact discrete Markov noise at
        the TLF); None lets them decay from their initial values.
    progress : callable, optional
        Called with the time flown [s] after each block of slow-loop steps.

    Returns
    -------
    Trial
        The error histories at the output times.

    Raises
    ------
    ValueError
        For output times off the SLF grid or beyond the motion.
    ScenarioError
        For a scenario with measurements, events or ``errors.initial: from_alignment``
        (:func:`check_simulable`).
    ResourceError
        Before anything of its size is allocated, when the trial would not fit in memory
        (:func:`micron_cov.mcsp.sizing.check_trial_fits`).
    """

    check_simulable(scenario, "simulate")
    check_trial_fits(
        int(np.size(times)) if times is not None else int(np.ceil(scenario.n_steps / scenario.output_stride)) + 1, rates
    )
    motion, C_MB = motion_of(scenario)
    times = scenario.output_times() if times is None else np.asarray(times, float)
    H = 1.0 / rates.slf
    idx = output_nodes(times, H, motion.duration)
    per_slow = rates.truth_per_fast * rates.fast_per_slow
    rng = None if noise_seed is None else np.random.default_rng(noise_seed)
    context = kernel_context(scenario, motion, C_MB, max(1, _MAX_CHUNK // per_slow))
    if not rates.whole:  # loops whose nodes do not nest: the interpolating driver, a trial axis of one
        out = fly_free_trials(
            context, [errors], times, rates, redundant_axis_gain, None if rng is None else [rng], progress
        )
        return Trial(times, out[0], rates, errors)
    flyer = fly if use_kernels(rates, per_slow * int(idx.max())) else fly_numpy
    out = flyer(context, [errors], times, rates, redundant_axis_gain, None if rng is None else [rng], True, progress)
    return Trial(times, out[0], rates, errors)


def kernel_context(scenario, motion, C_MB, block):
    """What the compiled loops take of a scenario (:func:`micron_cov.mcsp.compiled.fly`).

    Parameters
    ----------
    scenario : Scenario
        The scenario flown.
    motion : Motion
        Its true motion (:func:`motion_of`).
    C_MB : ndarray, shape (3, 3)
        Its mount.
    block : int
        SLF steps flown per block (the numpy path's, so the noise is drawn alike).

    Returns
    -------
    dict
        ``scenario``, ``motion``, ``C_MB``, ``gains`` (k1, k2), ``markov``
        (:func:`markov_parameters`), ``walk`` (:func:`rate_walk`), ``bias_instability``
        (:func:`bias_instabilities`), ``white``
        (:func:`white_noise`), ``start_velocity`` [m/s, L] and ``block``.
    """
    return {
        "scenario": scenario,
        "motion": motion,
        "C_MB": np.asarray(C_MB, float),
        "gains": gains_of(scenario, motion),
        "markov": markov_parameters(scenario),
        "walk": rate_walk(scenario),
        "bias_instability": bias_instabilities(scenario),
        "white": white_noise(scenario),
        "start_velocity": start_velocity(scenario, motion.state(0.0)),
        "block": int(block),
    }


__all__ += ["kernel_context"]


def with_rates(scenario_rates):
    """:class:`Rates` from a ``(tlf, flf, slf)`` mapping (the scenario's ``simulation`` block).

    Parameters
    ----------
    scenario_rates : mapping
        ``{"tlf": Hz, "flf": Hz, "slf": Hz}``; missing keys take the defaults.

    Returns
    -------
    Rates
        The loop frequencies.
    """
    return dataclasses.replace(DEFAULT_RATES, **dict(scenario_rates))


__all__ += ["with_rates"]
