"""The MCSP's loops in numpy over a leading trial axis: the reference path (docs/mcsp.md, "Ensembles", "Speed").

:func:`fly` flies trials of the mechanization together, each loop step one array operation for
every trial: :class:`TruthLoops` (truth and fast loops) and
:class:`micron_cov.mcsp.navigator.SlowLoops`. Every product is written element by element
(:mod:`micron_cov.mcsp.batch`), so a trial's numbers do not depend on the trials beside it.
:func:`micron_cov.mcsp.simulate` flies its one trial here (``single``: its own noise order and
block), :func:`micron_cov.mcsp.ensemble.simulate_trials` a chunk; :func:`micron_cov.mcsp.compiled.fly`
is the same algorithm on compiled kernels.
"""

from __future__ import annotations

import numpy as np

from ..earth import ecef_position, ecef_to_geodetic, ned_to_ecef
from ..rotations import cross, rotate_through, rotation_matrix_of, rotation_vector
from ..trajectory import left_limits
from .batch import matmul, matvec, transpose
from .implementation import IDEAL, count_pulses, mechanization_of, quantize_readouts, slow_sum
from .navigator import SlowLoops
from .truth import earth_to_inertial

__all__ = [
    "TruthLoops",
    "fly",
    "stack_errors",
    "initial_batch",
    "start_computers",
    "output_rows",
    "record_errors",
    "project",
    "ordered_sum",
    "triads",
    "FIELDS",
]

#: The fields of :class:`micron_cov.mcsp.errors.TrialErrors` the loops take, each stacked over trials.
FIELDS = (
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


def stack_errors(errors):
    """TrialErrors → dict of arrays with a leading trial axis.

    Parameters
    ----------
    errors : sequence of TrialErrors
        One per trial.

    Returns
    -------
    dict of ndarray
        Each of :data:`FIELDS`, the trial axis first.
    """
    return {f: np.array([getattr(e, f) for e in errors], float) for f in FIELDS}


class TruthLoops:
    """The truth and fast loops of T trials along one motion (:mod:`micron_cov.mcsp.truth`'s equations).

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
    single : bool
        Draw and scale the noise as :func:`micron_cov.mcsp.simulate` does: every Markov process
        run is drawn when there are generators (zero σ or not), its noise N·σ·factor, and the
        white Δv (N·VRW/√h)·h.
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
        single=False,
    ):
        self.motion, self.C_MB, self.e = motion, np.asarray(C_MB, float), errors
        self.single = bool(single)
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
        # the IMU noise (set from the scenario by the drivers): white (ARW, VRW), rate random walk, bias instabilities
        self.white, self.walk, self.drift_w, self.bias_instability = (np.zeros(3), np.zeros(3)), np.zeros(3), None, None

    @classmethod
    def from_context(cls, context, errors, rates, rngs=None, **options):
        """The truth of a scenario's trials, its IMU noise set.

        Parameters
        ----------
        context : dict
            :func:`micron_cov.mcsp.simulate.kernel_context` of the scenario.
        errors : dict of ndarray
            :func:`stack_errors` of the trials.
        rates : Rates
            Loop frequencies (h_T = 1/TLF).
        rngs : list of numpy.random.Generator, optional
            Each trial's noise generator; None: no noise.
        **options
            Further keywords of the class (``single``; ``nodes`` of the free driver's).

        Returns
        -------
        TruthLoops
            At t = 0.
        """
        scenario = context["scenario"]
        truth = cls(
            context["motion"], context["C_MB"], (scenario.gamma1, scenario.gamma2), errors,
            scenario.mass_unbalance_coefficient, context["markov"], rngs, 1.0 / rates.tlf, rates.truth_per_fast,
            mechanization_of(scenario), **options,
        )  # fmt: skip
        truth.white, truth.walk, truth.bias_instability = context["white"], context["walk"], context["bias_instability"]
        return truth

    def _markov(self, n, x, beta, sigma, h):
        """(T, n + 1, 3) exact samples of first-order Markov processes starting at x, steps h (a float, or (n,))."""
        T = len(x)
        quiet = self.rngs is None or not (np.any(sigma) or self.single)
        if quiet and not np.any(x):
            return np.zeros((T, n + 1, 3))  # no initial value and no noise: the processes stay zero
        beta = np.asarray(beta, float)
        per_step = np.ndim(h) > 0  # a factor exp(−β h_j) and a √h_j per step (truth nodes per segment)
        a = np.exp(-beta[None] * h[:, None]) if per_step else np.exp(-beta * h)
        out = np.empty((n + 1, T, 3))  # steps first: each step's trials contiguous
        out[0] = x
        if quiet:
            for j in range(n):
                np.multiply(a[j] if per_step else a, out[j], out=out[j + 1])
            return np.swapaxes(out, 0, 1)
        # β = 0: a random walk whose σ is its level K (increments K√h)
        factor = np.where(beta > 0, np.sqrt(1.0 - a * a), np.sqrt(h)[:, None] if per_step else np.sqrt(h))
        if per_step:
            factor = factor[:, None]
        noise = np.empty((n, T, 3))
        for i, r in enumerate(self.rngs):
            noise[:, i] = r.standard_normal((n, 3))
        if self.single:  # simulate's order: N σ factor
            noise *= np.asarray(sigma, float)
            noise *= factor
        else:
            noise *= np.asarray(sigma, float) * factor
        for j in range(n):  # x_{j+1} = a x_j + w_j, in order
            np.multiply(a[j] if per_step else a, out[j], out=out[j + 1])
            out[j + 1] += noise[j]
        return np.swapaxes(out, 0, 1)

    def _beside(self, n, name, beta, sigma, h):
        """A bias instability's own Markov process from its start ``self.<name>``: its samples (and
        the last kept), or None when it is not given (no start, no noise: no draws)."""
        start = getattr(self, name)
        if not (np.any(sigma) or np.any(start)):
            return None
        x = self._markov(n, start, beta, sigma, h)
        setattr(self, name, x[:, -1].copy())
        return x

    def _drive(self, t, h, hb):
        """What every loop takes of the truth over the steps between nodes t: the Markov processes,
        the frames, f^M and the spin axes' rotations (white rate noise included).

        ``h`` is the step (a float, or each step's length (n,)); ``hb`` the same broadcast over
        (…, n, 3). Returns ∇_r (T, n + 1, 3), C_M^I at the steps' starts and ends (n, 3, 3),
        f^M there (n, 3) and θ (2T, n, 3).
        """
        n = len(t) - 1
        right = self.motion.state(np.minimum(t[:-1], self.motion.duration))
        left = left_limits(self.motion, t[1:])
        acc_r = self._markov(n, self.acc_r, self.beta_a, self.sig_a, h)
        drift_r = self._markov(n, self.drift_r, self.beta_d, self.sig_d, h)
        self.acc_r, self.drift_r = acc_r[:, -1].copy(), drift_r[:, -1].copy()
        if np.any(self.walk):  # the rate random walk beside the random drift (β = 0)
            start = np.zeros_like(self.drift_r) if self.drift_w is None else self.drift_w
            w = self._markov(n, start, np.zeros(3), self.walk, h)
            self.drift_w = w[:, -1].copy()
            drift_r = drift_r + w
        bi = self.bias_instability
        if bi is not None:  # each bias instability beside the report's process of its sensor, with its own β
            drift_bi, acc_bi = self._beside(n, "drift_bi", *bi[:2], h), self._beside(n, "acc_bi", *bi[2:], h)
            drift_r = drift_r if drift_bi is None else drift_r + drift_bi
            acc_r = acc_r if acc_bi is None else acc_r + acc_bi
        C_MI_r, C_LI_r = self._frames(right, t[:-1])
        C_MI_l, C_LI_l = self._frames(left, t[1:])
        f_r = matvec(transpose(self.C_MB)[None], right.specific_force_body)
        f_l = matvec(transpose(self.C_MB)[None], left.specific_force_body)
        theta = self._rotation_vectors(C_MI_r, C_MI_l, C_LI_r, C_LI_l, f_r, f_l, drift_r, hb)
        arw = self.white[0]
        if self.rngs is not None and np.any(arw):  # white rate noise, constant over each truth step, both rotors
            w = np.stack([r.standard_normal((n, 3)) for r in self.rngs]) * (arw / np.sqrt(hb))
            rot = 0.5 * hb * (matvec(C_MI_r[None], w) + matvec(C_MI_l[None], w))
            T = len(self.gamma)
            theta[:T] += rot
            theta[T:] += rot
        return acc_r, C_MI_r, C_MI_l, f_r, f_l, theta

    def _frames(self, state, t):
        """C_M^I and C_L^I (n, 3, 3) at given states."""
        C_LI = matmul(earth_to_inertial(self.rate * t), ned_to_ecef(state.latitude, state.longitude))
        return matmul(matmul(C_LI, state.C_BL), self.C_MB), C_LI

    def _rotation_vectors(self, C_MI_r, C_MI_l, C_LI_r, C_LI_l, f_r, f_l, drift_r, hb):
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
        theta *= 0.5 * hb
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
        acc_r, C_MI_r, C_MI_l, f_r, f_l, theta = self._drive(t, self.h, self.h)
        vrw = self.white[1]
        dv_white = None
        if self.rngs is not None and np.any(vrw):  # white specific-force noise: Δv of σ VRW√h per step
            dv_white = np.stack([r.standard_normal((n, 3)) for r in self.rngs])
            if self.single:  # simulate's order: f̃ + N VRW/√h over the step
                dv_white *= vrw / np.sqrt(self.h)
                dv_white *= self.h
            else:
                dv_white *= vrw * np.sqrt(self.h)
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
        dv_M = ordered_sum(inc.reshape(T, -1, k, 3))
        mech = self.mech
        if mech.pulse:  # the pulse counters, read at each FLF node
            dv_M, self.pulse_residual = count_pulses(dv_M, self.pulse_residual, mech.pulse)
        readouts = matvec(C_IM[None, None], gammas) * (1.0 + np.stack([e["aro1"], e["aro2"]], 1))[:, :, None, :]
        readouts = quantize_readouts(readouts, mech.resolution)
        return project(readouts, dv_M, mech.average), readouts, gammas


def project(readouts, dv_M, average=True):
    """Δv^S: each fast increment projected on the mean of its ends' γc1, γc2, γc1×γc2 (or its start's).

    Parameters
    ----------
    readouts : ndarray, shape (T, 2, m + 1, 3) [-]
        γc_1^M, γc_2^M at the fast nodes.
    dv_M : ndarray, shape (T, m, 3) [m/s]
        The accelerometer increments of the fast intervals.
    average : bool
        Project on the mean of each interval's ends (``projection: average``) or on its start.

    Returns
    -------
    ndarray, shape (T, m, 3) [m/s]
        Δv^S of each interval.
    """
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


def ordered_sum(x):
    """Sum over axis −2 in index order (no pairwise reduction: a sum does not depend on the blocks).

    Parameters
    ----------
    x : ndarray, shape (..., m, 3)
        Terms.

    Returns
    -------
    ndarray, shape (..., 3)
        ``((x_0 + x_1) + x_2) + …``.
    """
    out = x[..., 0, :].copy()
    for i in range(1, x.shape[-2]):
        out = out + x[..., i, :]
    return out


def initial_batch(motion, errors, gammas_L, earth, velocity):
    """The computers' position matrices, heights, velocities and spin axes at t = 0 (T trials).

    Parameters
    ----------
    motion : Motion
        The true motion.
    errors : dict of ndarray
        :func:`stack_errors` of the trials (ψ0, δv0, δr0 used).
    gammas_L : tuple of ndarray, shape (3,)
        Spin axes in L at t = 0.
    earth : EarthModel
        The computer's earth.
    velocity : ndarray, shape (3,) [m/s]
        The start velocity in L (:func:`micron_cov.mcsp.simulate.start_velocity`).

    Returns
    -------
    tuple of ndarray
        C_N^E (T, 3, 3), h (T,) [m], v^N (T, 3) [m/s], S_N1, S_N2 (T, 2, 3).
    """
    s0 = motion.state(0.0)
    C_LE = ned_to_ecef(s0.latitude, s0.longitude)
    r = ecef_position(earth, s0.latitude, s0.longitude, s0.altitude) + matvec(C_LE[None], errors["dr0"])
    llh = ecef_to_geodetic(earth, r)
    C_NE = ned_to_ecef(llh[:, 0], llh[:, 1])
    to_n = matmul(transpose(C_NE), C_LE[None])
    tilt = np.array([rotation_matrix_of(-p) for p in errors["psi0"]])
    units = np.array([g / np.linalg.norm(g) for g in gammas_L])
    S = np.stack([matvec(matmul(to_n, tilt), np.broadcast_to(u, (len(tilt), 3))) for u in units], axis=1)
    return C_NE, llh[:, 2], matvec(to_n, velocity[None] + errors["dv0"]), S


def triads(a, b):
    """Orthonormal frames (columns) of primary vectors and the normals of the (a, b) planes.

    Parameters
    ----------
    a, b : ndarray, shape (..., 3)
        Primary and secondary vectors.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Columns a/|a|, (a × b) × a normalised, a × b normalised.
    """
    u1 = a / _norm(a)[..., None]
    u3 = cross(a, b)
    u3 = u3 / _norm(u3)[..., None]
    return np.stack([u1, cross(u3, u1), u3], axis=-1)


def _norm(x):
    # |x| over the last axis, written element by element
    return np.sqrt(x[..., 0] * x[..., 0] + x[..., 1] * x[..., 1] + x[..., 2] * x[..., 2])


def _errors_now(earth, state, gamma_L, nav):
    """(T, 9) ψ, δv, δr of every computer against one true state."""
    C_LE = ned_to_ecef(state.latitude, state.longitude)
    to_l = matmul(C_LE.T[None], nav.C_NE)
    s = matvec(to_l[:, None], nav.S)
    rot = matmul(triads(s[:, 0], s[:, 1]), transpose(triads(gamma_L[:, 0], gamma_L[:, 1])))
    lat, lon, _ = SlowLoops.position(nav.C_NE)
    r_hat = ecef_position(earth, lat, lon, nav.h)
    r = ecef_position(earth, state.latitude, state.longitude, state.altitude)
    return np.concatenate(
        [-rotation_vector(rot), matvec(to_l, nav.v) - state.velocity[None], matvec(C_LE.T[None], r_hat - r[None])],
        axis=1,
    )


def fly(context, errors, times, rates, redundant_axis_gain, rngs=None, single=False, progress=None):
    """Trials with given errors flown together in numpy (the trial axis first).

    Parameters
    ----------
    context : dict
        The scenario (checked by the caller, :func:`micron_cov.mcsp.simulate.check_simulable`)
        and what the loops take of it (:func:`micron_cov.mcsp.simulate.kernel_context`; its
        ``block``: SLF steps per block of the truth loop).
    errors : sequence of TrialErrors
        One per trial.
    times : ndarray, shape (n,) [s]
        Output times (whole multiples of the SLF step).
    rates : Rates
        Loop frequencies.
    redundant_axis_gain : float or None
        k_c of Eq. (C-3); None: the fixed point each step.
    rngs : list of numpy.random.Generator, optional
        Each trial's noise generator; None: no noise.
    single : bool
        Draw the noise as :func:`micron_cov.mcsp.simulate` does (:class:`TruthLoops`).
    progress : callable, optional
        Called with the time flown [s] after each block.

    Returns
    -------
    ndarray, shape (T, n, 9) [rad, m/s, m]
        Signed ψ, δv, δr of every trial in the true L.
    """
    motion, E, T = context["motion"], stack_errors(errors), len(errors)
    earth, H = motion.earth, 1.0 / rates.slf
    idx = np.rint(np.asarray(times, float) / H).astype(int)  # checked by the caller (output_nodes)
    per_slow = rates.truth_per_fast * rates.fast_per_slow
    truth = TruthLoops.from_context(context, E, rates, rngs, single=single)
    mech = truth.mech
    nav, _ = start_computers(context, E, rates, redundant_axis_gain)
    want, out = output_rows(idx), np.empty((T, len(times), 9))
    record_errors(want, 0, out, earth, motion, truth.gamma, nav)
    f = rates.fast_per_slow
    n_slow, k = int(idx.max()), 0
    block = context["block"]
    while k < n_slow:
        m = min(block, n_slow - k)
        dv_S, readouts, gammas = truth.run(k * per_slow, m * per_slow)
        blocks = dv_S.reshape(T, m, f, 3)
        dv_slow = slow_sum(blocks) if mech.float32 else ordered_sum(blocks)
        r = readouts[:, :, ::f]
        targets = r[:, 0, :, 0] * r[:, 1, :, 0] + r[:, 0, :, 1] * r[:, 1, :, 1] + r[:, 0, :, 2] * r[:, 1, :, 2]
        heights = motion.state(np.minimum(H * np.arange(k, k + m + 1), motion.duration)).altitude
        for i in range(m):
            alt = (heights[i] + E["alt_bias"], heights[i + 1] + E["alt_bias"])
            nav.step(dv_slow[:, i], alt, targets[:, i + 1])
            record_errors(want, k + i + 1, out, earth, motion, gammas[:, :, (i + 1) * f], nav)
        k += m
        if progress is not None:
            progress(min(k * H, motion.duration))
    return out


def start_computers(context, errors, rates, redundant_axis_gain):
    """The navigation computers of T trials at t = 0, and the true spin axes in I there.

    Parameters
    ----------
    context : dict
        :func:`micron_cov.mcsp.simulate.kernel_context` of the scenario.
    errors : dict of ndarray
        :func:`stack_errors` of the trials.
    rates : Rates
        Loop frequencies (H = 1/SLF).
    redundant_axis_gain : float or None
        k_c of Eq. (C-3); None: the fixed point each step.

    Returns
    -------
    nav : SlowLoops
        The computers, their first redundant-axis pass (on the readouts at t = 0) and storage done.
    gamma : ndarray, shape (2, 3) [-]
        The true spin axes in I at t = 0 (every trial's).
    """
    scenario, motion, C_MB = context["scenario"], context["motion"], context["C_MB"]
    earth, mech = motion.earth, mechanization_of(scenario)
    gammas_L = (scenario.gamma1, scenario.gamma2)
    nav = SlowLoops(
        earth, context["gains"], scenario.mass_unbalance_coefficient, 1.0 / rates.slf, redundant_axis_gain,
        *initial_batch(motion, errors, gammas_L, earth, context["start_velocity"]), mech,
    )  # fmt: skip
    s0 = motion.state(0.0)
    C_LI0 = ned_to_ecef(s0.latitude, s0.longitude)
    gamma0 = np.array([C_LI0 @ (x / np.linalg.norm(x)) for x in gammas_L])
    C_MI0 = C_LI0 @ s0.C_BL @ C_MB
    g0 = [
        quantize_readouts((1.0 + errors[a]) * (C_MI0.T @ gamma0[i])[None], mech.resolution)
        for i, a in enumerate(("aro1", "aro2"))
    ]
    nav.redundant_axis(np.sum(g0[0] * g0[1], axis=1) if len(errors["psi0"]) else np.zeros(0))
    nav.store()
    return nav, gamma0


def output_rows(idx):
    """The output rows of each SLF node.

    Parameters
    ----------
    idx : ndarray of int, shape (n,)
        SLF node of each output time.

    Returns
    -------
    dict of int to list of int
        Node → the rows that want it (in order).
    """
    want = {}
    for j, k in enumerate(idx):
        want.setdefault(int(k), []).append(j)
    return want


def record_errors(want, k, out, earth, motion, gamma_I, nav):
    """The errors of every computer at SLF node ``k`` into the rows of ``out`` that want it.

    Parameters
    ----------
    want : dict of int to list of int
        Output rows of each SLF node.
    k : int
        The node.
    out : ndarray, shape (T, n, 9)
        Filled in place [rad, m/s, m].
    earth : EarthModel
        The computers' earth.
    motion : Motion
        The true motion.
    gamma_I : ndarray, shape (T, 2, 3)
        The true spin axes in I at the node.
    nav : SlowLoops
        The computers.
    """
    rows = want.get(k)
    if not rows:
        return
    t = min(k * nav.H, motion.duration)
    state = motion.state(t)
    C_IL = (earth_to_inertial(np.array([earth.rate * t]))[0] @ ned_to_ecef(state.latitude, state.longitude)).T
    e = _errors_now(earth, state, matvec(C_IL[None, None], gamma_I), nav)
    for j in rows:
        out[:, j] = e
