"""The MCSP's loops on compiled kernels (docs/mcsp.md, "Speed").

:func:`fly` flies trials of the mechanization as :func:`micron_cov.mcsp.ensemble.simulate_trials`
does, with the loop bodies in :mod:`micron_cov.mcsp.kernels` (numba). What the trials share is
computed here in numpy, vectorised over all the steps of a block at once: the true motion
(vibration included, through ``motion.state``), C_M^I, C_L^I and f^M at every TLF node and
left limit, the heights at the SLF nodes; the errors at the output times are formed afterwards,
vectorised over trials and times. The driving noise is drawn from each trial's generator in the
numpy path's order and blocks, so a seed gives the same noise on either path.

:func:`use_kernels` chooses the path: the environment variable ``MICRON_COV_KERNELS`` is
``numpy`` (the reference path always), ``numba`` (the kernels whenever they apply) or unset /
``auto`` (the kernels when numba is installed and the run has at least :data:`AMORTISED_STEPS`
truth steps times trials, enough to repay importing numba and loading the cached kernels).
The kernels cover loop rates that are whole multiples of each other; any other run takes the
numpy path.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os

import numpy as np

from ..compile_cache import has_index
from ..earth import ecef_position, ned_to_ecef
from ..errors import ArgumentValueError
from ..rotations import rotation_vector
from ..trajectory import left_limits
from . import kernels
from .batch import matmul, matvec, transpose
from .implementation import mechanization_of
from .loops import stack_errors, start_computers, triads
from .truth import earth_to_inertial

__all__ = [
    "use_kernels",
    "kernels_forced",
    "kernels_cached",
    "fly",
    "earth_constants",
    "AMORTISED_STEPS",
    "KERNELS_VARIABLE",
]

#: The environment variable that selects the path: ``numpy``, ``numba`` or ``auto``.
KERNELS_VARIABLE = "MICRON_COV_KERNELS"
#: Truth steps × trials from which ``auto`` takes the kernels (the numpy path flies ~10⁴ truth
#: steps a second alone; importing numba and loading the cache takes ~0.3 s).
AMORTISED_STEPS = 5000


def _whole(ratio):
    return ratio >= 1 - 1e-12 and abs(ratio - round(ratio)) <= 1e-9 * ratio


def use_kernels(rates, work):
    """Whether a run takes the compiled kernels.

    Parameters
    ----------
    rates : Rates
        Loop frequencies (the kernels need TLF/FLF and FLF/SLF whole).
    work : int
        Truth steps times trials of the run.

    Returns
    -------
    bool
        True for ``MICRON_COV_KERNELS=numba``, or unset/``auto`` with numba installed and
        ``work ≥`` :data:`AMORTISED_STEPS`; False for ``numpy``, or other rates.

    Raises
    ------
    ArgumentValueError
        For another value of the variable.
    """
    choice = os.environ.get(KERNELS_VARIABLE, "auto").strip().lower() or "auto"
    if choice not in ("auto", "numpy", "numba"):
        raise ArgumentValueError(f"{KERNELS_VARIABLE}: expected numpy, numba or auto, got {choice[:40]!r}")
    if rates.truth_segments:  # a truth rate per trajectory segment: the interpolating driver flies it
        return False
    if choice == "numpy" or not (_whole(rates.tlf / rates.flf) and _whole(rates.flf / rates.slf)):
        return False
    if _FORCED is not None:  # a probe flies the path of the run it times (kernels_forced)
        return _FORCED
    if choice == "numba":
        return True
    return work >= AMORTISED_STEPS and importlib.util.find_spec("numba") is not None


_FORCED = None


@contextlib.contextmanager
def kernels_forced(use):
    """Within the block, :func:`use_kernels` answers ``use`` wherever the kernels can fly the rates.

    So that a probe of a few truth steps flies the path of the whole run it times (docs/cli.md,
    "Size limits"); ``MICRON_COV_KERNELS=numpy`` still wins.

    Parameters
    ----------
    use : bool
        The path of the run.

    Yields
    ------
    None
    """
    global _FORCED
    before, _FORCED = _FORCED, bool(use)
    try:
        yield
    finally:
        _FORCED = before


def kernels_cached():
    """Whether numba's cache already holds the kernels (a first run on a machine compiles them).

    Looks for the index files numba writes for :mod:`micron_cov.mcsp.kernels` wherever numba
    keeps that module's cache (:func:`micron_cov.compile_cache.cache_folder`); a cache made for
    another machine or numba is recompiled all the same, so True is a good guess, not a promise.

    Returns
    -------
    bool
    """
    return has_index(kernels.__file__, "kernels.*.nbi")


def earth_constants(earth):
    """The earth model's constants as the kernels take them.

    Parameters
    ----------
    earth : EarthModel
        Sphere or ellipsoid.

    Returns
    -------
    ndarray, shape (8,)
        Ω [rad/s], a [m], e², f, f, m = Ω² a² b / GM, k = b g_p / (a g_e) − 1, g_e [m/s²]
        (the terms of :meth:`EarthModel.radii` and :meth:`EarthModel.gravity`).
    """
    a, f = earth.semi_major_axis, earth.flattening
    b = earth.semi_minor_axis
    k = b * earth.polar_gravity / (a * earth.surface_gravity) - 1.0 if f else 0.0
    m = earth.rate**2 * a**2 * b / earth.gm if f else 0.0
    return np.array([earth.rate, a, earth.eccentricity_squared, f, f, m, k, earth.surface_gravity])


def _shared(motion, C_MB, h, j0, n, per_slow):
    """What every trial shares over TLF steps j0 … j0 + n: the kernels' frames, vectors, C_M^I,
    and the true heights at the block's SLF nodes.

    The states at the nodes are the steps' starts, and their ends but where a segment boundary
    falls on one (:func:`micron_cov.trajectory.left_limits`): those few are evaluated apart. The
    frames are formed by :func:`micron_cov.mcsp.kernels.shared` (as ``TruthLoops._frames`` forms them).
    """
    t = h * np.arange(j0, j0 + n + 1)
    nodes = motion.state(np.minimum(t, motion.duration))
    on = np.zeros(0, np.int64)
    inner = np.asarray(getattr(motion, "boundaries", ()), float)[1:-1]
    if inner.size:
        ends = np.minimum(t[1:], motion.duration)
        on = np.nonzero(np.any(np.abs(ends[:, None] - inner[None, :]) < 1e-9 * max(1.0, motion.duration), axis=1))[0]
    left = left_limits(motion, t[1:][on]) if on.size else nodes
    frames, vectors, C_MI = np.empty((n, 5, 3, 3)), np.empty((n, 2, 3)), np.empty((n + 1, 3, 3))
    kernels.load()[1](
        t,
        motion.earth.rate,
        np.ascontiguousarray(C_MB, float),
        _fields(nodes),
        _fields(left),
        on.astype(np.int64),
        frames,
        vectors,
        C_MI,
    )
    return frames, vectors, C_MI, np.ascontiguousarray(nodes.altitude[::per_slow])


def _fields(state):
    """(latitude, longitude, C_B^L, f^B) of states, contiguous float64, as the kernels take them."""
    return tuple(
        np.ascontiguousarray(np.atleast_1d(x), float).reshape(shape)
        for x, shape in (
            (state.latitude, (-1,)),
            (state.longitude, (-1,)),
            (state.C_BL, (-1, 3, 3)),
            (state.specific_force_body, (-1, 3)),
        )
    )


class NoiseSchedule:
    """Each trial's driving noise per block, drawn in the order of one of the numpy paths.

    Parameters
    ----------
    rngs : list of numpy.random.Generator or None
        One generator per trial (None: no noise).
    context : dict
        Supplies the Markov, walk and white-noise levels (:func:`micron_cov.mcsp.simulate.kernel_context`).
    h : float [s]
        TLF step.
    single : bool
        The order and scaling of :func:`micron_cov.mcsp.simulate` (every process drawn when a
        generator is given); else those of :func:`micron_cov.mcsp.ensemble.simulate_trials`.
    """

    def __init__(self, rngs, context, h, single):
        self.rngs, self.h, self.single = rngs, h, single
        self.beta_d, self.sig_d, self.beta_a, self.sig_a = context["markov"]
        self.walk = context["walk"]
        self.beta_dbi, self.sig_dbi, self.beta_abi, self.sig_abi = context["bias_instability"]
        self.arw, self.vrw = context["white"]
        self.started = (False, False)  # whether a bias instability's process starts off zero (set by fly)
        self._out = None  # the block's array, reused

    def factors(self):
        """e^(−β h) of ∇_r, ε_r, ε_bi and ∇_bi."""
        return [
            np.exp(-np.asarray(b, float) * self.h) for b in (self.beta_a, self.beta_d, self.beta_dbi, self.beta_abi)
        ]

    def _scales(self):
        """Per process (∇_r, ε_r, ε_w, ε_bi, ∇_bi; the numpy paths' order of draws): (σ, the factor
        of σ per step), or None where not drawn."""
        out = []
        for beta, sigma, markov in (
            (self.beta_a, self.sig_a, True),
            (self.beta_d, self.sig_d, True),
            (np.zeros(3), self.walk, False),
            (self.beta_dbi, self.sig_dbi, self.started[0]),
            (self.beta_abi, self.sig_abi, self.started[1]),
        ):
            beta, sigma = np.asarray(beta, float), np.asarray(sigma, float)
            a = np.exp(-beta * self.h)
            # the single path draws every Markov process it runs (the report's always, a bias
            # instability's when it has a level or a start), zero σ or not
            drawn = np.any(sigma) or (self.single and markov)
            out.append((sigma, np.where(beta > 0, np.sqrt(1.0 - a * a), np.sqrt(self.h))) if drawn else None)
        return out

    def rows(self):
        """(7,) int64: the row of :meth:`block`'s array holding each stream (∇_r, ε_r, ε_w, ε_bi,
        ∇_bi, white rate, white Δv); the streams not drawn point at its last row, of zeros."""
        scales = getattr(self, "scales", None) or self._scales()
        self.scales = scales
        self.drawn = [sc is not None for sc in scales] + [bool(np.any(self.arw)), bool(np.any(self.vrw))]
        rows = np.cumsum(self.drawn) - 1
        return np.where(self.drawn, rows, int(np.sum(self.drawn))).astype(np.int64)

    def block(self, n):
        """(T, R + 1, n, 3) noise of the next n TLF steps: the R streams drawn (:meth:`rows`), then
        a row of zeros; (T, 1, 0, 3) when there is none. The array is reused by the next call."""
        if self.rngs is None:
            return np.zeros((0, 1, 0, 3))
        rows = self.rows()
        R = int(np.sum(self.drawn))
        shape = (len(self.rngs), R + 1, n, 3)
        if self._out is None or self._out.shape != shape:
            # one buffer for every block of the run: a fresh one each block paid its page faults
            # (a quarter of the draws' time for 1000 trials); each block is consumed before the next
            self._out = np.empty(shape)
            self._out[:, R] = 0.0
        out = self._out
        h, arw, vrw = self.h, self.arw, self.vrw
        for i, r in enumerate(self.rngs):
            for k, sc in enumerate(self.scales):
                if sc is None:
                    continue
                x = out[i, rows[k]]
                r.standard_normal(out=x)
                if self.single:  # simulate's order: noise · σ · factor
                    x *= sc[0]
                    x *= sc[1]
                else:  # TruthLoops._markov: noise · (σ factor)
                    x *= sc[0] * sc[1]
            if self.drawn[5]:
                x = out[i, rows[5]]
                r.standard_normal(out=x)
                x *= arw / np.sqrt(h)
            if self.drawn[6]:
                x = out[i, rows[6]]
                r.standard_normal(out=x)
                if self.single:
                    x *= vrw / np.sqrt(h)
                    x *= h
                else:
                    x *= vrw * np.sqrt(h)
        return out


def _trial_table(E, P_g):
    """(T, 8, 3) per-trial constants of the kernels."""
    T = len(E["psi0"])
    out = np.zeros((T, 8, 3))
    out[:, 0], out[:, 1] = E["bias_drift1"], E["bias_drift2"]
    out[:, 2, 0] = -(P_g + E["mass_unbalance"])
    out[:, 3], out[:, 4] = 2.0 * E["acc_bias"], E["acc_scale"]
    out[:, 5], out[:, 6] = E["aro1"], E["aro2"]
    out[:, 7, 0] = E["alt_bias"]
    return out


def fly(context, errors, times, rates, redundant_axis_gain, rngs=None, single=False, progress=None):
    """Trials with given errors flown on the kernels (the trial axis first).

    Parameters
    ----------
    context : dict
        The scenario (checked by the caller, :func:`micron_cov.mcsp.simulate.check_simulable`)
        and what the loops take of it (:func:`micron_cov.mcsp.simulate.kernel_context`).
    errors : sequence of TrialErrors
        One per trial.
    times : ndarray, shape (n,) [s]
        Output times (whole multiples of the SLF step).
    rates : Rates
        Loop frequencies (whole multiples).
    redundant_axis_gain : float or None
        k_c of Eq. (C-3); None: the fixed point each step.
    rngs : list of numpy.random.Generator, optional
        Each trial's noise generator; None: no noise.
    single : bool
        Draw the noise, and cut the blocks, as :func:`micron_cov.mcsp.simulate` does.
    progress : callable, optional
        Called with the time flown [s] after each block.

    Returns
    -------
    ndarray, shape (T, n, 9) [rad, m/s, m]
        Signed ψ, δv, δr of every trial in the true L.
    """
    scenario, motion, C_MB = context["scenario"], context["motion"], context["C_MB"]
    earth = motion.earth
    H, h = 1.0 / rates.slf, 1.0 / rates.tlf
    idx = np.rint(np.asarray(times, float) / H).astype(int)  # checked by the caller (output_nodes)
    per_slow, f = rates.truth_per_fast * rates.fast_per_slow, rates.fast_per_slow
    E, T, mech = stack_errors(errors), len(errors), mechanization_of(scenario)
    nav0, gamma0 = start_computers(context, E, rates, redundant_axis_gain)
    nodes = np.unique(idx)
    slot_of = np.full(int(idx.max()) + 1, -1, np.int64)
    slot_of[nodes] = np.arange(len(nodes))
    record = np.zeros((T, len(nodes), 2, 7, 3))
    nav = np.zeros((T, 7, 3))
    nav[:, 0:3], nav[:, 3], nav[:, 4:6], nav[:, 6, 0] = nav0.C_NE, nav0.v, nav0.S, nav0.h
    if slot_of[0] >= 0:
        record[:, 0, 0], record[:, 0, 1, 0:2] = nav, gamma0
    schedule = NoiseSchedule(rngs, context, h, single)
    schedule.started = (bool(np.any(E["drift_bi"])), bool(np.any(E["acc_bi"])))
    rows = schedule.rows()
    state = np.zeros((T, 12, 3))
    state[:, 0:2], state[:, 2], state[:, 3] = gamma0, E["acc_random"], E["random_drift"]
    state[:, 8], state[:, 9] = E["drift_bi"], E["acc_bi"]
    state[:, 6], state[:, 7], state[:, 10], state[:, 11] = schedule.factors()
    k_c = redundant_axis_gain
    prm = np.array(
        [H, nav0.k1, nav0.k2, nav0.P_g, 0.0 if k_c is None else float(k_c), float(k_c is None), float(mech.midpoint)]
        + [float(mech.float32), h, rates.truth_per_fast, f, float(mech.average), mech.pulse, mech.resolution, 0.0]
    )
    constants = earth_constants(earth)
    block, advance = context["block"], kernels.load()[0]
    n_slow, k = int(idx.max()), 0
    table = _trial_table(E, nav0.P_g)
    while k < n_slow:
        m = min(block, n_slow - k)
        frames, vectors, C_MI, heights = _shared(motion, C_MB, h, k * per_slow, m * per_slow, per_slow)
        prm[14] = m
        noise = schedule.block(m * per_slow)
        if noise.shape[0] == 0:
            noise = np.zeros((T, 1, 0, 3))
        slots = slot_of[k : k + m + 1].copy()
        advance(frames, vectors, C_MI, heights, prm, constants, table, noise, rows, state, nav, slots, record)
        k += m
        if progress is not None:
            progress(min(k * H, motion.duration))
    return _errors(earth, motion, nodes, H, record)[:, np.searchsorted(nodes, idx)]


def _errors(earth, motion, nodes, H, record):
    """(T, nodes, 9) ψ, δv, δr of the recorded computer states (as ensemble._errors_now, vectorised)."""
    t = np.minimum(nodes * H, motion.duration)
    state = motion.state(t)
    C_LE = ned_to_ecef(state.latitude, state.longitude)
    C_IL = transpose(earth_to_inertial(earth.rate * t) @ C_LE)
    gamma_L = matvec(C_IL[None, :, None], record[:, :, 1, 0:2])
    C_NE, v, S, h = record[:, :, 0, 0:3], record[:, :, 0, 3], record[:, :, 0, 4:6], record[:, :, 0, 6, 0]
    to_l = matmul(transpose(C_LE)[None], C_NE)
    s = matvec(to_l[:, :, None], S)
    rot = matmul(triads(s[..., 0, :], s[..., 1, :]), transpose(triads(gamma_L[..., 0, :], gamma_L[..., 1, :])))
    lat = np.arcsin(np.clip(-C_NE[..., 2, 2], -1.0, 1.0))
    lon = np.arctan2(-C_NE[..., 1, 2], -C_NE[..., 0, 2])
    r_hat = ecef_position(earth, lat, lon, h)
    r = ecef_position(earth, state.latitude, state.longitude, state.altitude)
    return np.concatenate(
        [
            -rotation_vector(rot),
            matvec(to_l, v) - state.velocity[None],
            matvec(transpose(C_LE)[None], r_hat - r[None]),
        ],
        axis=-1,
    )
