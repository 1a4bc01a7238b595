"""Ensembles of MCSP trials, vectorised over trials (docs/mcsp.md, "Ensembles").

:func:`simulate_ensemble` flies N trials of the mechanization of :func:`micron_cov.mcsp.simulate`
together: the truth loop's and the navigation computer's state arrays carry a leading
trial axis, so each loop step is one array operation for every trial of a chunk. Trial
``i`` draws its errors from ``SeedSequence(seed, spawn_key=(i,))`` and its Markov noise from
``SeedSequence(seed, spawn_key=(i, 0))``: a trial's numbers do not depend on N or on the
chunk of trials it ran in, and the RMS over trials is accumulated trial by trial in order,
so the result is bit-identical whatever the chunk size, and whatever ran the chunks: a
``runner`` (:mod:`micron_cov.mcsp.distributed`) may fly them on a cluster, each chunk comes
back as its trials' signed errors and the squares are added here, in trial order.

The truth loop runs in fixed blocks of :data:`TRUTH_BLOCK` TLF steps whatever the number of
trials; a chunk of T trials holds about ``T ×`` :func:`trial_bytes` bytes.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..dataframes import TIME_INDEX, label, pandas_module, time_index, unit_factors, xarray_module
from ..earth import ecef_position, ecef_to_geodetic, ned_to_ecef
from ..errors import ArgumentTypeError, require_seed, shorten
from ..rotations import cross, rotate_through, rotation_matrix_of, rotation_vector
from ..states import nav_states
from ..trajectory import left_limits
from .batch import matmul, matvec, transpose
from .compiled import fly, use_kernels
from .errors import draw_errors
from .free_rates import FreeTruthLoops, fly_free
from .implementation import IDEAL, count_pulses, mechanization_of, quantize_readouts, slow_sum
from .navigator import SlowLoops
from .simulate import (
    DEFAULT_RATES,
    DEFAULT_REDUNDANT_AXIS_GAIN,
    bias_instabilities,
    check_simulable,
    gains_of,
    kernel_context,
    markov_parameters,
    motion_of,
    output_nodes,
    rate_walk,
    start_velocity,
    white_noise,
)
from .sizing import block_steps, check_client_fits, check_ensemble_fits, default_chunk
from .truth import earth_to_inertial
from .truth_nodes import truth_nodes

__all__ = [
    "trial_seed",
    "Ensemble",
    "TruthLoops",
    "simulate_trials",
    "trial_chunks",
    "TrialChunks",
    "fly_chunk",
    "fly_serially",
    "simulate_ensemble",
]


_FIELDS = (
    "psi0",
    "dv0",
    "dr0",
    "bias_drift1",
    "bias_drift2",
    "aro1",
    "aro2",
    "mass_unbalance",
    "acc_bias",
    "acc_scale",
    "alt_bias",
    "random_drift",
    "acc_random",
    "drift_bi",
    "acc_bi",
)


def trial_seed(seed, trial):
    """The seed sequence of one trial's error draw.

    Parameters
    ----------
    seed : int
        The ensemble's non-negative seed.
    trial : int
        Trial index (from 0).

    Returns
    -------
    numpy.random.SeedSequence
        ``SeedSequence(seed, spawn_key=(trial,))``; its Markov noise uses ``spawn_key=(trial, 0)``.
    """
    return np.random.SeedSequence(seed, spawn_key=(int(trial),))


@dataclass(frozen=True)
class Ensemble:
    """RMS over the trials of an ensemble (and, when kept, every trial's signed errors).

    Parameters
    ----------
    times : ndarray, shape (n,) [s]
        Output times.
    rms : ndarray, shape (n, 9) [rad, m/s, m]
        √(mean over trials of the squared error) of ψ, δv, δr in the true L.
    trials : int
        Number of trials N.
    seed : int or None
        Ensemble seed (None: errors given).
    rates : Rates
        Loop frequencies.
    chunk : int
        Trials per chunk.
    errors : ndarray, shape (N, n, 9), optional
        Signed errors of every trial (``keep=True``).
    """

    times: np.ndarray
    rms: np.ndarray
    trials: int
    seed: object
    rates: object
    chunk: int
    errors: object = None

    def to_dataframe(self, states=None, display=True):
        """The RMS over trials as a pandas DataFrame indexed by time [s] (the ensemble's ``rms.csv``).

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
            One column per navigation state.
        """
        pd = pandas_module("Ensemble.to_dataframe()")
        states = nav_states() if states is None else tuple(states)
        return pd.DataFrame(
            self.rms / unit_factors([s.unit for s in states], display),
            index=time_index(pd, self.times),
            columns=[label(s.name, s.unit, display) for s in states],
        )

    def to_xarray(self, states=None, display=True):
        """Every trial's signed errors (kept with ``keep=True``) as an xarray DataArray trial × time × state.

        Parameters
        ----------
        states : sequence of StateInfo, optional
            The nine navigation states with their display units; default
            :func:`micron_cov.states.nav_states`.
        display : bool
            Values in each state's display unit (True) or SI.

        Returns
        -------
        xarray.DataArray
            Named ``errors``; dimensions ``trial`` (0 … N−1), ``t [s]``, ``state``; coordinate
            ``unit`` along ``state`` (the display units, or ``"SI"``).

        Raises
        ------
        ValueError
            If the ensemble kept no errors (:func:`simulate_ensemble` without ``keep=True``).
        """
        xr = xarray_module("Ensemble.to_xarray()")
        if self.errors is None:
            raise ValueError("this ensemble kept no trial errors: run simulate_ensemble(..., keep=True)")
        states = nav_states() if states is None else tuple(states)
        errors = np.asarray(self.errors, float)
        coords = {
            "trial": np.arange(errors.shape[0]),
            TIME_INDEX: np.asarray(self.times, float),
            "state": [s.name for s in states],
            "unit": ("state", [s.unit if display else "SI" for s in states]),
        }
        return xr.DataArray(
            errors / unit_factors([s.unit for s in states], display),
            dims=("trial", TIME_INDEX, "state"),
            coords=coords,
            name="errors",
            attrs={"trials": self.trials, **({} if self.seed is None else {"seed": self.seed})},
        )


def _stack(errors):
    """TrialErrors → dict of arrays with a leading trial axis."""
    return {f: np.array([getattr(e, f) for e in errors], float) for f in _FIELDS}


class TruthLoops:
    """The truth and fast loops of T trials along one motion (see :class:`micron_cov.mcsp.truth.TruthLoop`).

    What is common to every trial (the true states, C_M^I, C_L^I, f^M) is computed once per
    block; what differs (drift, readouts, sensed f, Markov processes) carries the trial axis.

    Parameters
    ----------
    motion : Motion
        The true motion.
    C_MB : ndarray, shape (3, 3)
        Case frame in B.
    gammas_L : tuple of ndarray, shape (3,)
        Spin axes in L at t = 0.
    errors : dict of ndarray
        TrialErrors fields, each with a leading trial axis.
    mass_unbalance_coefficient : float [rad·s/m]
        P_g.
    markov : tuple
        ``(beta_drift, sigma_drift, beta_acc, sigma_acc)`` (3,) each.
    rngs : list of numpy.random.Generator or None
        One noise generator per trial; None: the Markov processes decay without noise.
    truth_step : float [s]
        h_T.
    per_fast : int
        TLF steps per FLF step.
    mechanization : Mechanization
        Pulse weight, readout resolution and projection of the fast loop; default the ideal one.
    """

    def __init__(
        self,
        motion,
        C_MB,
        gammas_L,
        errors,
        mass_unbalance_coefficient,
        markov,
        rngs,
        truth_step,
        per_fast,
        mechanization=IDEAL,
    ):
        self.motion, self.C_MB, self.e = motion, np.asarray(C_MB, float), errors
        self.mech, self.pulse_residual = mechanization, np.zeros((len(errors["psi0"]), 3))
        self.h, self.per_fast, self.P_g = float(truth_step), int(per_fast), float(mass_unbalance_coefficient)
        self.rate = motion.earth.rate
        s0 = motion.state(0.0)
        C_LI = ned_to_ecef(s0.latitude, s0.longitude)
        T = len(errors["psi0"])
        g = np.array([C_LI @ (x / np.linalg.norm(x)) for x in gammas_L])
        self.gamma = np.broadcast_to(g, (T, 2, 3)).copy()
        self.beta_d, self.sig_d, self.beta_a, self.sig_a = markov
        self.rngs = rngs
        self.drift_r, self.acc_r = errors["random_drift"].copy(), errors["acc_random"].copy()
        # the bias instabilities' own processes, beside the report's (:meth:`_beside`)
        self.drift_bi, self.acc_bi = errors["drift_bi"].copy(), errors["acc_bi"].copy()

    def _markov(self, n, x, beta, sigma):
        """(T, n + 1, 3) exact samples of first-order Markov processes starting at x."""
        T = len(x)
        quiet = self.rngs is None or not np.any(sigma)
        if quiet and not np.any(x):
            return np.zeros((T, n + 1, 3))  # no initial value and no noise: the processes stay zero
        a = np.exp(-np.asarray(beta, float) * self.h)
        out = np.empty((n + 1, T, 3))  # steps first: each step's trials contiguous
        out[0] = x
        if quiet:
            for j in range(n):
                np.multiply(a, out[j], out=out[j + 1])
            return np.swapaxes(out, 0, 1)
        # β = 0: a random walk whose σ is its level K (increments K√h)
        scale = np.asarray(sigma, float) * np.where(np.asarray(beta, float) > 0, np.sqrt(1.0 - a * a), np.sqrt(self.h))
        noise = np.empty((n, T, 3))
        for i, r in enumerate(self.rngs):
            noise[:, i] = r.standard_normal((n, 3))
        noise *= scale
        for j in range(n):  # x_{j+1} = a x_j + w_j, in order
            np.multiply(a, out[j], out=out[j + 1])
            out[j + 1] += noise[j]
        return np.swapaxes(out, 0, 1)

    def _beside(self, n, name, beta, sigma):
        """A bias instability's own Markov process from its start ``self.<name>``: its samples (and
        the last kept), or None when it is not given (no start, no noise: no draws)."""
        start = getattr(self, name)
        if not (np.any(sigma) or np.any(start)):
            return None
        x = self._markov(n, start, beta, sigma)
        setattr(self, name, x[:, -1].copy())
        return x

    def _frames(self, state, t):
        C_LI = matmul(earth_to_inertial(self.rate * t), ned_to_ecef(state.latitude, state.longitude))
        return matmul(matmul(C_LI, state.C_BL), self.C_MB), C_LI

    def _rotation_vectors(self, C_MI_r, C_MI_l, C_LI_r, C_LI_l, f_r, f_l, drift_r):
        """θ = h/2 (w(t_j) + w(t_{j+1})) of both rotors, (2T, n, 3): rotor 1's trials, then rotor 2's.

        w_i = C_M^I (b_i − (P_g + μ) f^M) + C_L^I ε_r; the sums over the step's two ends of
        what every trial shares (C_M^I, C_M^I f^M) are formed once, not once per trial.
        """
        e = self.e
        C_sum = C_MI_r + C_MI_l  # (n, 3, 3), common to every trial
        f_sum = matvec(C_MI_r, f_r) + matvec(C_MI_l, f_l)
        common = -(self.P_g + e["mass_unbalance"])[:, None, None] * f_sum[None]
        if np.any(drift_r):
            common = common + matvec(C_LI_r[None], drift_r[:, :-1]) + matvec(C_LI_l[None], drift_r[:, 1:])
        bias = np.concatenate([e["bias_drift1"], e["bias_drift2"]])[:, None, :]
        theta = matvec(C_sum[None], bias)
        T = len(common)
        theta[:T] += common
        theta[T:] += common
        theta *= 0.5 * self.h
        return theta

    def _increments(self, f_r, f_l, acc_r):
        """Δv^M of each TLF step (T, n, 3): h/2 (f̃^M(t_j) + f̃^M(t_{j+1}))."""
        e = self.e
        f_sum = (f_r + f_l)[None]  # common to every trial
        dv = f_sum + (2.0 * e["acc_bias"])[:, None] + e["acc_scale"][:, None] * f_sum
        if np.any(acc_r):
            dv += acc_r[:, :-1] + acc_r[:, 1:]
        dv *= 0.5 * self.h
        return dv

    def run(self, j0, n):
        """Advance every trial over TLF steps j0 … j0 + n.

        Parameters
        ----------
        j0 : int
            First TLF node.
        n : int
            TLF steps (a multiple of the TLF steps per SLF step).

        Returns
        -------
        dv_S : ndarray, shape (T, n / per_fast, 3) [m/s]
            S-frame projections of each FLF interval.
        readouts : ndarray, shape (T, 2, n / per_fast + 1, 3) [-]
            γc_1^M, γc_2^M at the FLF nodes.
        gamma : ndarray, shape (T, 2, n / per_fast + 1, 3) [-]
            True spin axes in I at the FLF nodes.
        """
        e = self.e
        t = self.h * np.arange(j0, j0 + n + 1)
        right = self.motion.state(np.minimum(t[:-1], self.motion.duration))
        left = left_limits(self.motion, t[1:])
        acc_r = self._markov(n, self.acc_r, self.beta_a, self.sig_a)
        drift_r = self._markov(n, self.drift_r, self.beta_d, self.sig_d)
        self.acc_r, self.drift_r = acc_r[:, -1].copy(), drift_r[:, -1].copy()
        walk = getattr(self, "walk", None)
        if walk is not None and np.any(walk):  # the rate random walk beside the random drift (β = 0)
            start = getattr(self, "drift_w", None)
            w = self._markov(n, np.zeros_like(self.drift_r) if start is None else start, np.zeros(3), walk)
            self.drift_w = w[:, -1].copy()
            drift_r = drift_r + w
        bi = getattr(self, "bias_instability", None)
        if bi is not None:  # each bias instability beside the report's process of its sensor, with its own β
            drift_bi, acc_bi = self._beside(n, "drift_bi", *bi[:2]), self._beside(n, "acc_bi", *bi[2:])
            drift_r = drift_r if drift_bi is None else drift_r + drift_bi
            acc_r = acc_r if acc_bi is None else acc_r + acc_bi
        C_MI_r, C_LI_r = self._frames(right, t[:-1])
        C_MI_l, C_LI_l = self._frames(left, t[1:])
        f_r = matvec(transpose(self.C_MB)[None], right.specific_force_body)
        f_l = matvec(transpose(self.C_MB)[None], left.specific_force_body)
        theta = self._rotation_vectors(C_MI_r, C_MI_l, C_LI_r, C_LI_l, f_r, f_l, drift_r)
        arw, vrw = getattr(self, "white", None) or (np.zeros(3), np.zeros(3))
        T0 = len(theta) // 2
        if self.rngs is not None and np.any(
            arw
        ):  # white rate noise, constant over each truth step, common to both rotors
            w = np.stack([r.standard_normal((n, 3)) for r in self.rngs]) * (arw / np.sqrt(self.h))
            rot = 0.5 * self.h * (matvec(C_MI_r[None], w) + matvec(C_MI_l[None], w))
            theta[:T0] += rot
            theta[T0:] += rot
        dv_white = None
        if self.rngs is not None and np.any(vrw):  # white specific-force noise: Δv of σ VRW√h per step
            dv_white = np.stack([r.standard_normal((n, 3)) for r in self.rngs]) * (vrw * np.sqrt(self.h))
        C_MI = np.concatenate([C_MI_r, C_MI_l[-1:]])
        T = len(self.gamma)  # both rotors in one scan: (2T, n) rotations
        start = np.concatenate([self.gamma[:, 0], self.gamma[:, 1]])
        gammas = rotate_through(theta, start).reshape(2, T, n + 1, 3).swapaxes(0, 1)
        self.gamma = gammas[:, :, -1].copy()
        k = self.per_fast
        gammas = gammas[:, :, ::k]
        C_IM = transpose(C_MI[::k])
        inc = self._increments(f_r, f_l, acc_r)
        if dv_white is not None:
            inc = inc + dv_white
        dv_M = _ordered_sum(inc.reshape(T, -1, k, 3))
        mech = self.mech
        if mech.pulse:  # the pulse counters, read at each FLF node
            dv_M, self.pulse_residual = count_pulses(dv_M, self.pulse_residual, mech.pulse)
        readouts = matvec(C_IM[None, None], gammas) * (1.0 + np.stack([e["aro1"], e["aro2"]], 1))[:, :, None, :]
        readouts = quantize_readouts(readouts, mech.resolution)
        return _project(readouts, dv_M, mech.average), readouts, gammas


def _project(readouts, dv_M, average=True):
    """Δv^S: each FLF increment projected on the mean of its ends' γc1, γc2, γc1×γc2 (or its start's)."""
    a, b = readouts[:, 0], readouts[:, 1]
    out = np.empty(dv_M.shape)
    for i, u in enumerate((a, b, cross(a, b))):
        if average:
            r = u[:, :-1] + u[:, 1:]
            r *= 0.5
        else:  # projection: start
            r = u[:, :-1]
        out[..., i] = r[..., 0] * dv_M[..., 0] + r[..., 1] * dv_M[..., 1] + r[..., 2] * dv_M[..., 2]
    return out


def _ordered_sum(x):
    """Sum over axis −2 in index order (no pairwise reduction)."""
    out = x[..., 0, :].copy()
    for i in range(1, x.shape[-2]):
        out = out + x[..., i, :]
    return out


def _initial_batch(motion, errors, gammas_L, earth, scenario):
    """The computers' position matrices, heights, velocities and spin axes at t = 0 (T trials)."""
    s0 = motion.state(0.0)
    C_LE = ned_to_ecef(s0.latitude, s0.longitude)
    r = ecef_position(earth, s0.latitude, s0.longitude, s0.altitude) + matvec(C_LE[None], errors["dr0"])
    llh = ecef_to_geodetic(earth, r)
    C_NE = ned_to_ecef(llh[:, 0], llh[:, 1])
    to_n = matmul(transpose(C_NE), C_LE[None])
    tilt = np.array([rotation_matrix_of(-p) for p in errors["psi0"]])
    units = np.array([g / np.linalg.norm(g) for g in gammas_L])
    S = np.stack([matvec(matmul(to_n, tilt), np.broadcast_to(u, (len(tilt), 3))) for u in units], axis=1)
    return C_NE, llh[:, 2], matvec(to_n, start_velocity(scenario, s0)[None] + errors["dv0"]), S


def _triads(a, b):
    """Orthonormal frames (columns) of primary vectors and the normals of the (a, b) planes."""
    u1 = a / _norm(a)[:, None]
    u3 = cross(a, b)
    u3 = u3 / _norm(u3)[:, None]
    return np.stack([u1, cross(u3, u1), u3], axis=-1)


def _norm(x):
    return np.sqrt(x[..., 0] * x[..., 0] + x[..., 1] * x[..., 1] + x[..., 2] * x[..., 2])


def _errors_now(earth, state, gamma_L, nav):
    """(T, 9) ψ, δv, δr of every computer against one true state."""
    C_LE = ned_to_ecef(state.latitude, state.longitude)
    to_l = matmul(C_LE.T[None], nav.C_NE)
    s = matvec(to_l[:, None], nav.S)
    rot = matmul(_triads(s[:, 0], s[:, 1]), transpose(_triads(gamma_L[:, 0], gamma_L[:, 1])))
    lat, lon, _ = SlowLoops.position(nav.C_NE)
    r_hat = ecef_position(earth, lat, lon, nav.h)
    r = ecef_position(earth, state.latitude, state.longitude, state.altitude)
    return np.concatenate(
        [-rotation_vector(rot), matvec(to_l, nav.v) - state.velocity[None], matvec(C_LE.T[None], r_hat - r[None])],
        axis=1,
    )


def simulate_trials(
    scenario,
    errors,
    times=None,
    rates=DEFAULT_RATES,
    redundant_axis_gain=DEFAULT_REDUNDANT_AXIS_GAIN,
    noise_seeds=None,
    progress=None,
):
    """Trials with given errors flown together (one chunk; the trial axis first).

    Parameters
    ----------
    scenario : Scenario
        As :func:`micron_cov.mcsp.simulate`.
    errors : sequence of TrialErrors
        One per trial.
    times : array_like, optional [s]
        Output times (whole multiples of the SLF step); default the scenario's.
    rates : Rates
        Loop frequencies; rates that are not whole multiples of each other fly
        :func:`micron_cov.mcsp.free_rates.fly_free`.
    redundant_axis_gain : float or None
        k_c of Eq. (C-3); None: the fixed point each step.
    noise_seeds : sequence of SeedSequence, optional
        One Markov-noise seed per trial; None: the Markov processes decay without noise.
    progress : callable, optional
        Called with the time flown [s] after each block of slow-loop steps.

    Returns
    -------
    ndarray, shape (T, n, 9) [rad, m/s, m]
        Signed ψ, δv, δr of every trial in the true L.

    Raises
    ------
    ScenarioError
        For a scenario with measurements, events or ``errors.initial: from_alignment``
        (:func:`micron_cov.mcsp.simulate.check_simulable`).
    """
    check_simulable(scenario, "simulate_trials")
    motion, C_MB = motion_of(scenario)
    earth = motion.earth
    times = scenario.output_times() if times is None else np.asarray(times, float)
    H = 1.0 / rates.slf
    idx = output_nodes(times, H, motion.duration)
    per_slow = rates.truth_per_fast * rates.fast_per_slow
    E = _stack(errors)
    T = len(errors)
    rngs = None if noise_seeds is None else [np.random.default_rng(s) for s in noise_seeds]
    if T and use_kernels(rates, T * per_slow * int(idx.max())):
        context = kernel_context(scenario, motion, C_MB, block_steps(rates) // per_slow)
        return fly(context, errors, times, rates, redundant_axis_gain, rngs)
    mech = mechanization_of(scenario)
    gammas_L = (scenario.gamma1, scenario.gamma2)
    args = (motion, C_MB, gammas_L, E, scenario.mass_unbalance_coefficient, markov_parameters(scenario), rngs)
    args += (1.0 / rates.tlf, rates.truth_per_fast, mech)
    truth = TruthLoops(*args) if rates.whole else FreeTruthLoops(*args, nodes=truth_nodes(rates))
    truth.white = white_noise(scenario)
    truth.walk = rate_walk(scenario)
    truth.bias_instability = bias_instabilities(scenario)
    nav = SlowLoops(
        earth,
        gains_of(scenario, motion),
        scenario.mass_unbalance_coefficient,
        H,
        redundant_axis_gain,
        *_initial_batch(motion, E, gammas_L, earth, scenario),
        mech,
    )
    want = {}
    for j, k in enumerate(idx):
        want.setdefault(int(k), []).append(j)
    out = np.empty((T, len(times), 9))
    s0 = motion.state(0.0)
    C_MI0 = ned_to_ecef(s0.latitude, s0.longitude) @ s0.C_BL @ C_MB
    g0 = [
        quantize_readouts((1.0 + E[a]) * (C_MI0.T @ truth.gamma[0, i])[None], mech.resolution)
        for i, a in enumerate(("aro1", "aro2"))
    ]
    nav.redundant_axis(np.sum(g0[0] * g0[1], axis=1) if T else np.zeros(0))
    nav.store()
    _record(want, 0, out, earth, motion, truth.gamma, nav)
    if not rates.whole:  # loops whose nodes do not nest: the interpolating driver
        record = lambda k, gamma: _record(want, k, out, earth, motion, gamma, nav)  # noqa: E731
        fly_free(truth, nav, rates, motion, E["alt_bias"], int(idx.max()), record, progress)
        return out
    f = rates.fast_per_slow
    n_slow, k = int(idx.max()), 0
    block = block_steps(rates) // per_slow
    while k < n_slow:
        m = min(block, n_slow - k)
        dv_S, readouts, gammas = truth.run(k * per_slow, m * per_slow)
        blocks = dv_S.reshape(T, m, f, 3)
        dv_slow = slow_sum(blocks) if mech.float32 else _ordered_sum(blocks)
        r = readouts[:, :, ::f]
        targets = r[:, 0, :, 0] * r[:, 1, :, 0] + r[:, 0, :, 1] * r[:, 1, :, 1] + r[:, 0, :, 2] * r[:, 1, :, 2]
        heights = motion.state(np.minimum(H * np.arange(k, k + m + 1), motion.duration)).altitude
        for i in range(m):
            alt = (heights[i] + E["alt_bias"], heights[i + 1] + E["alt_bias"])
            nav.step(dv_slow[:, i], alt, targets[:, i + 1])
            _record(want, k + i + 1, out, earth, motion, gammas[:, :, (i + 1) * f], nav)
        k += m
        if progress is not None:
            progress(min(k * H, motion.duration))
    return out


def _record(want, k, out, earth, motion, gamma_I, nav):
    rows = want.get(k)
    if not rows:
        return
    t = min(k * nav.H, motion.duration)
    state = motion.state(t)
    C_IL = (earth_to_inertial(np.array([earth.rate * t]))[0] @ ned_to_ecef(state.latitude, state.longitude)).T
    e = _errors_now(earth, state, matvec(C_IL[None, None], gamma_I), nav)
    for j in rows:
        out[:, j] = e


def trial_chunks(trials, chunk):
    """The chunks of an ensemble: consecutive trial ranges, in trial order.

    Parameters
    ----------
    trials : int
        N.
    chunk : int
        Trials per chunk (the last may hold fewer).

    Returns
    -------
    TrialChunks
        A sequence of ``(start, stop)``, one per chunk: trials ``start … stop − 1``, made as it is
        read (never a list of every chunk: an ensemble of 10¹² trials has 10¹¹ of them).
    """
    return TrialChunks(int(trials), int(chunk))


class TrialChunks(Sequence):
    """The chunks of :func:`trial_chunks` as a sequence computed on demand (length, index, iteration).

    Parameters
    ----------
    trials : int
        N.
    chunk : int
        Trials per chunk, at least 1.
    """

    def __init__(self, trials, chunk):
        if chunk < 1:
            raise ValueError(f"chunk: expected at least 1, got {chunk}")
        self.trials, self.chunk = trials, chunk

    def __len__(self):
        return -(-self.trials // self.chunk)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError("chunk index out of range")
        start = i * self.chunk
        return start, min(self.trials, start + self.chunk)

    def __eq__(self, other):
        return list(self) == list(other) if isinstance(other, (list, tuple, TrialChunks)) else NotImplemented

    def __repr__(self):
        return f"TrialChunks(trials={self.trials}, chunk={self.chunk})"


def fly_chunk(
    scenario,
    seed,
    start,
    stop,
    times,
    rates=DEFAULT_RATES,
    redundant_axis_gain=DEFAULT_REDUNDANT_AXIS_GAIN,
    noise=True,
    progress=None,
):
    """The signed errors of one chunk of an ensemble's trials (what a cluster's worker computes).

    Parameters
    ----------
    scenario : Scenario
        Motion, instruments and 1σ errors.
    seed : int
        The ensemble's seed; trial i draws from :func:`trial_seed` ``(seed, i)``.
    start, stop : int
        Trials ``start … stop − 1``.
    times : ndarray, shape (n,) [s]
        Output times.
    rates : Rates
        Loop frequencies.
    redundant_axis_gain : float or None
        k_c of Eq. (C-3).
    noise : bool
        Drive the Markov processes with seeded noise (``SeedSequence(seed, spawn_key=(i, 0))``).
    progress : callable, optional
        Called with the time the chunk has flown [s] after each block of slow-loop steps.

    Returns
    -------
    ndarray, shape (stop − start, n, 9) [rad, m/s, m]
        Signed ψ, δv, δr of each trial in the true L; a trial's rows do not depend on the chunk.
    """
    ids = range(int(start), int(stop))
    errs = [draw_errors(scenario, trial_seed(seed, i)) for i in ids]
    seeds = [np.random.SeedSequence(seed, spawn_key=(i, 0)) for i in ids] if noise else None
    return simulate_trials(scenario, errs, times, rates, redundant_axis_gain, seeds, progress)


def fly_serially(
    scenario,
    seed,
    chunks,
    times,
    rates=DEFAULT_RATES,
    redundant_axis_gain=DEFAULT_REDUNDANT_AXIS_GAIN,
    noise=True,
    flown=None,
):
    """Fly the chunks one after the other in this process (the default runner of :func:`simulate_ensemble`).

    Parameters
    ----------
    scenario : Scenario
        Motion, instruments and 1σ errors.
    seed : int
        The ensemble's seed.
    chunks : sequence of tuple of int
        ``(start, stop)`` of each chunk (:func:`trial_chunks`).
    times : ndarray, shape (n,) [s]
        Output times.
    rates : Rates
        Loop frequencies.
    redundant_axis_gain : float or None
        k_c of Eq. (C-3).
    noise : bool
        Drive the Markov processes with seeded noise.
    flown : callable, optional
        Called as ``flown(start, stop, t)`` while chunk ``start … stop − 1`` flies: the time it
        has reached [s], after each block of slow-loop steps.

    Yields
    ------
    ndarray, shape (stop − start, n, 9) [rad, m/s, m]
        :func:`fly_chunk` of each chunk, in the order of ``chunks``.
    """
    for start, stop in chunks:
        tick = None if flown is None else (lambda t, a=start, b=stop: flown(a, b, t))
        yield fly_chunk(scenario, seed, start, stop, times, rates, redundant_axis_gain, noise, tick)


def _count(value, name):
    """``value`` as an int when it is a whole number (an int, or an integral numpy integer); else refused."""
    import numbers

    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return int(value)
    raise ArgumentTypeError(f"{name}: expected a whole number (an int), got {shorten(repr(value))}")


def simulate_ensemble(
    scenario,
    seed,
    trials,
    times=None,
    rates=DEFAULT_RATES,
    redundant_axis_gain=DEFAULT_REDUNDANT_AXIS_GAIN,
    chunk=None,
    keep=False,
    noise=True,
    available=None,
    runner=None,
    progress=None,
    flown=None,
):
    """N seeded trials in chunks, vectorised over the trials of a chunk; the RMS over trials.

    Parameters
    ----------
    scenario : Scenario
        Motion, instruments and 1σ errors.
    seed : int
        Non-negative seed; trial i uses :func:`trial_seed` ``(seed, i)``.
    trials : int
        N ≥ 1.
    times : array_like, optional [s]
        Output times; default the scenario's.
    rates : Rates
        Loop frequencies.
    redundant_axis_gain : float or None
        k_c of Eq. (C-3).
    chunk : int, optional
        Trials flown together; default as many as :data:`DEFAULT_CHUNK_BYTES` holds.
    keep : bool
        Keep every trial's signed errors (``Ensemble.errors``).
    noise : bool
        Drive the Markov processes with seeded noise (else they decay from their draws).
    available : int, optional
        Memory [bytes] the run may use; default :func:`micron_cov.resources.available_memory`.
    runner : callable, optional
        Where the chunks fly: called as :func:`fly_serially` is (the default, this process) and
        yielding each chunk's :func:`fly_chunk` in chunk order;
        :class:`micron_cov.mcsp.distributed.DaskRunner` sends them to a cluster. A runner other
        than the default checks the memory where the chunks run; this process then checks only
        what it holds (the sums, one chunk's errors and the kept errors).
    progress : callable, optional
        Called with no argument after each chunk has been added to the sums.
    flown : callable, optional
        Called as ``flown(start, stop, t)`` while the chunk of trials ``start … stop − 1`` flies in
        this process (the default runner): the time it has reached [s], after each block of
        slow-loop steps. A cluster's chunks fly elsewhere and report only through ``progress``.

    Returns
    -------
    Ensemble
        RMS over trials (and the errors when kept); identical for every ``chunk`` and runner:
        the squares are added trial by trial in trial order, here, whatever ran the chunks.

    Raises
    ------
    ResourceError
        Before anything is allocated, when the run would not fit in memory.
    ScenarioError
        For a scenario with measurements, events or ``errors.initial: from_alignment``
        (:func:`micron_cov.mcsp.simulate.check_simulable`).
    ArgumentTypeError
        For N or a chunk that is not a whole number (``2.9``, ``"3"``, True).
    ValueError
        For N < 1 or a chunk < 1.
    """
    check_simulable(scenario, "simulate_ensemble")
    trials = _count(trials, "trials")
    seed = require_seed(seed)
    if trials < 1:
        raise ValueError(f"trials: expected at least 1, got {trials}")
    times = scenario.output_times() if times is None else np.asarray(times, float)
    chunk = default_chunk(rates, times.size, trials) if chunk is None else min(_count(chunk, "chunk"), trials)
    if chunk < 1:
        raise ValueError(f"chunk: expected at least 1, got {chunk}")
    if runner is None:
        runner = fly_serially if flown is None else functools.partial(fly_serially, flown=flown)
        check_ensemble_fits(times.size, trials, chunk, rates, keep, available)
    else:
        check_client_fits(times.size, trials, chunk, keep, available)
    sumsq = np.zeros((times.size, 9))
    kept = np.empty((trials, times.size, 9)) if keep else None
    chunks = trial_chunks(trials, chunk)
    results = runner(scenario, seed, chunks, times, rates, redundant_axis_gain, noise)
    try:
        for (start, stop), out in zip(chunks, results):
            out = np.asarray(out)
            if out.shape != (stop - start, times.size, 9):
                raise RuntimeError(f"chunk of trials {start}-{stop - 1}: got errors of shape {out.shape}")
            for j, e in enumerate(out):  # trial by trial, in order: the sum does not depend on the chunk
                sumsq += e * e
                if keep:
                    kept[start + j] = e
            if progress is not None:
                progress()
    finally:
        getattr(results, "close", lambda: None)()  # a runner's pending chunks are cancelled on an error
    return Ensemble(times, np.sqrt(sumsq / trials), trials, seed, rates, chunk, kept)
