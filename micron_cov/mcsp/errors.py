"""The signed error values of one MCSP trial (docs/mcsp.md, "Errors").

One :class:`TrialErrors` holds a value (not a σ) for every error source of the
scenario file's ``errors`` block, in the frames of :data:`micron_cov.sources.BLOCKS`:
initial errors in L, instrument errors in the case frame M, the random drift in L.
:func:`draw_errors` draws them from a scenario's 1σ with a seed.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .. import sources as src
from ..errors import require_seed

__all__ = ["TrialErrors", "draw_errors", "raw_constants"]


def _vec(x=(0.0, 0.0, 0.0)):
    return np.asarray(x, float).reshape(3)


@dataclass(frozen=True)
class TrialErrors:
    """Signed error values of one trial.

    Parameters
    ----------
    psi0 : array_like, shape (3,) [rad]
        Initial ψ in L (computer frame to platform frame, ``Ĉ ≈ (I − [ψ×]) C``).
    dv0 : array_like, shape (3,) [m/s]
        Initial velocity error in L.
    dr0 : array_like, shape (3,) [m]
        Initial position error in L (north, east, down).
    bias_drift1, bias_drift2 : array_like, shape (3,) [rad/s]
        Residual case-fixed bias drift of MESG 1 and 2 in M (the rotor's inertial rotation rate).
    aro1, aro2 : array_like, shape (3,) [-]
        ARO scale-factor errors δC_1, δC_2 (M axes): readout ``(I + diag(δC)) γ^M``.
    mass_unbalance : float [rad·s/m]
        Error δP_g of the mass-unbalance coefficient: true drift ``−(P_g + δP_g) f``.
    acc_bias : array_like, shape (3,) [m/s²]
        Accelerometer bias ∇_b in M.
    acc_scale : array_like, shape (3,) [-]
        Accelerometer scale-factor errors (k_x, k_y, k_z) on f^M.
    alt_bias : float [m]
        Altimeter bias δh_R, positive up.
    random_drift : array_like, shape (3,) [rad/s]
        Initial value of the random (Markov) drift ε_r in L, common to both rotors.
    acc_random : array_like, shape (3,) [m/s²]
        Initial value of the accelerometer random (Markov) error ∇_r in M.
    drift_bi : array_like, shape (3,) [rad/s]
        Initial value of the gyro bias instability's Markov process ε_bi in L, beside ε_r.
    acc_bi : array_like, shape (3,) [m/s²]
        Initial value of the accelerometer bias instability's Markov process ∇_bi in M, beside ∇_r.
    """

    psi0: np.ndarray = field(default_factory=_vec)
    dv0: np.ndarray = field(default_factory=_vec)
    dr0: np.ndarray = field(default_factory=_vec)
    bias_drift1: np.ndarray = field(default_factory=_vec)
    bias_drift2: np.ndarray = field(default_factory=_vec)
    aro1: np.ndarray = field(default_factory=_vec)
    aro2: np.ndarray = field(default_factory=_vec)
    mass_unbalance: float = 0.0
    acc_bias: np.ndarray = field(default_factory=_vec)
    acc_scale: np.ndarray = field(default_factory=_vec)
    alt_bias: float = 0.0
    random_drift: np.ndarray = field(default_factory=_vec)
    acc_random: np.ndarray = field(default_factory=_vec)
    drift_bi: np.ndarray = field(default_factory=_vec)
    acc_bi: np.ndarray = field(default_factory=_vec)

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            scalar = f.name in ("mass_unbalance", "alt_bias")
            object.__setattr__(self, f.name, float(value) if scalar else _vec(value))

    def scaled(self, k):
        """The same errors times ``k`` (for the second-order check).

        Parameters
        ----------
        k : float [-]
            Factor on every error.

        Returns
        -------
        TrialErrors
            Every value times ``k``.
        """
        return TrialErrors(**{f.name: k * getattr(self, f.name) for f in dataclasses.fields(self)})


#: TrialErrors field of each constant block of :data:`micron_cov.sources.CONSTANT_BLOCKS`.
CONSTANT_FIELDS = {
    "initial.psi": "psi0",
    "initial.velocity": "dv0",
    "initial.position": "dr0",
    "mesg1.bias_drift": "bias_drift1",
    "mesg1.aro_scale_factor": "aro1",
    "mesg2.bias_drift": "bias_drift2",
    "mesg2.aro_scale_factor": "aro2",
    "mass_unbalance.error": "mass_unbalance",
    "accelerometer.bias": "acc_bias",
    "accelerometer.scale_factor": "acc_scale",
    "altimeter.bias": "alt_bias",
}
#: TrialErrors field of each Markov block (its initial value).
MARKOV_FIELDS = {"random_drift": "random_drift", "accelerometer.random": "acc_random"}
__all__ += ["CONSTANT_FIELDS", "MARKOV_FIELDS"]


def raw_constants(errors):
    """The 29 raw constants ``r`` (order of :data:`micron_cov.sources.CONSTANT_BLOCKS`) of a trial.

    Parameters
    ----------
    errors : TrialErrors
        Signed values.

    Returns
    -------
    ndarray, shape (29,) [SI]
        The vector the linear models' ``initial_map`` takes.
    """
    r = np.zeros(src.N_CONSTANTS)
    for key, name in CONSTANT_FIELDS.items():
        r[src.CONSTANT_INDEX[key]] = getattr(errors, name)
    return r


def draw_errors(scenario, seed):
    """Signed errors drawn from the scenario's 1σ: ``numpy.random.default_rng(SeedSequence(seed))``.

    The 29 constants are drawn first, in the order of ``r``, then the initial values of
    the six Markov states (their steady-state σ), then those of the bias instabilities' own
    processes where given; :func:`micron_cov.mcsp.simulate` then
    drives the Markov processes from a generator spawned off the same seed.

    Parameters
    ----------
    scenario : Scenario
        Supplies ``errors`` (1σ, SI).
    seed : int or numpy.random.SeedSequence
        Non-negative seed, or a seed sequence (one trial of an ensemble).

    Returns
    -------
    TrialErrors
        One draw.
    """
    if not isinstance(seed, np.random.SeedSequence):
        seed = np.random.SeedSequence(require_seed(seed))
    rng = np.random.default_rng(seed)
    values = {}
    for blocks, fields in ((src.CONSTANT_BLOCKS, CONSTANT_FIELDS), (src.MARKOV_BLOCKS, MARKOV_FIELDS)):
        for b in blocks:
            if b.key not in fields:
                continue
            sigma = np.asarray(scenario.errors[b.key], float).reshape(-1)
            x = sigma * rng.standard_normal(b.size)
            values[fields[b.key]] = float(x[0]) if b.size == 1 else x
    # a bias instability starts its own process in its steady state (drawn after the report's
    # sources, so that their draws do not move); white noise and the rate random walk start at zero
    for key, name in (("bias_instability.gyro", "drift_bi"), ("bias_instability.accelerometer", "acc_bi")):
        sigma = np.asarray(scenario.errors.get(key, np.zeros(3)), float)
        if np.any(sigma):
            values[name] = sigma * rng.standard_normal(3)
    return TrialErrors(**values)


def fixed_errors(scenario):
    """The signed errors of the scenario's ``simulation.errors`` block, or None when it has none.

    The block takes the keys of the ``errors`` block with signed values instead of 1σ (a
    Markov block's value is its initial value; no correlation times); every block it does not
    give is zero (docs/mcsp.md, "Errors and outputs").

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario (its typed ``simulation`` block).

    Returns
    -------
    TrialErrors or None
        The fixed values, SI.
    """
    fixed = scenario.simulation.errors
    if fixed is None:
        return None
    values = {}
    for key, name in {**CONSTANT_FIELDS, **MARKOV_FIELDS}.items():
        node = fixed
        for part in key.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if node is not None:
            values[name] = node
    return TrialErrors(**values)


__all__ += ["fixed_errors"]
