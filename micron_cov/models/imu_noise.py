"""The IMU-noise columns of a model's noise directions ``markov_map`` (docs/scenario.md, "IMU noise").

The 15 noise sources after the report's six (:data:`micron_cov.sources.MARKOV_BLOCKS`)
enter every model the same way:

* ``angle_random_walk`` x, y, z: white rate noise n^M of the attitude reference, common to
  both rotors, so ε = (I − γ1γ1ᵀ)n + γ1γ1ᵀn = n and ψ̇ += C_M^L n^M (no state);
* ``velocity_random_walk`` x, y, z: white specific-force noise of each accelerometer,
  δv̇ += C_M^L n^M and, like every accelerometer error, ψ̇ += P_g C_M^L n^M (no state);
* ``rate_random_walk`` N, E, D: a random walk of the drift rate on states of its own, ε_w^L
  (:data:`micron_cov.states.RATE_WALK_STATES`), appended after the model's states only when
  the scenario gives a walk: ε̇_w = w, ψ̇ += ε_w, so that it adds to whatever ε_r holds;
* ``bias_instability.gyro`` N, E, D: its first-order Markov approximation, on ε_r^L;
* ``bias_instability.accelerometer`` x, y, z: its first-order Markov approximation, on
  ∇_r (in M: the columns of C_M^L when the model holds ∇_r in L, unit vectors when in M).

ε_r and ∇_r each hold one process (the random drift or the gyro bias instability; the random
accelerometer error or its bias instability): the scenario loader refuses a second one on the
same states and gives the states the decay of the one it holds (docs/scenario.md).

The walk's states ε_w: F gains three zero rows and the columns ``F[ψ, ε_w] = I``; G, the
event's T_r gain zero rows and T_x an identity block (ε_w is in L, which an attitude change
leaves alone). :func:`with_rate_walk` and the ``pad_*`` helpers do this for both models, so the
45 (35) states keep their order and meaning and a scenario without a walk is unchanged.
"""

from __future__ import annotations

import numpy as np

from .. import sources as src
from ..states import N_RATE_WALK, PSI, RATE_WALK_STATES, VEL

__all__ = [
    "add_imu_noise_columns",
    "COLUMNS",
    "has_rate_walk",
    "with_rate_walk",
    "pad_dynamics",
    "pad_rows",
    "pad_event_map",
]

#: First column of each IMU-noise block in ``markov_map``.
COLUMNS = {b.key: src.MARKOV_INDEX[b.key] for b in src.MARKOV_BLOCKS[2:]}


def has_rate_walk(scenario):
    """Whether a scenario gives a non-zero rate random walk (then its model has ε_w).

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.

    Returns
    -------
    bool
        True if any axis of ``errors.rate_random_walk`` is non-zero.
    """
    level = scenario.errors.get("rate_random_walk")
    return level is not None and bool(np.any(np.asarray(level, float) != 0.0))


def with_rate_walk(states, scenario):
    """A model's state table, with ε_w appended when the scenario gives a walk.

    Parameters
    ----------
    states : tuple of StateInfo
        The model's own states (45 or 35).
    scenario : Scenario
        A loaded scenario.

    Returns
    -------
    tuple of StateInfo
        ``states`` or ``states + RATE_WALK_STATES``.
    """
    return tuple(states) + (RATE_WALK_STATES if has_rate_walk(scenario) else ())


def pad_dynamics(f):
    """F (or a stack of F) with the walk's states appended: zero rows, ``F[ψ, ε_w] = I``.

    Parameters
    ----------
    f : ndarray, shape (..., n, n)
        F over the model's own states [1/s].

    Returns
    -------
    ndarray, shape (..., n + 3, n + 3)
        F over the states and ε_w.
    """
    n = f.shape[-1]
    out = np.zeros(f.shape[:-2] + (n + N_RATE_WALK, n + N_RATE_WALK))
    out[..., :n, :n] = f
    out[..., PSI, n:] = np.eye(N_RATE_WALK)
    return out


def pad_rows(m):
    """A map onto the states (G, T_r, B) with zero rows for ε_w appended.

    Parameters
    ----------
    m : ndarray, shape (n, k)
        The map.

    Returns
    -------
    ndarray, shape (n + 3, k)
        ``m`` above three zero rows.
    """
    return np.vstack([m, np.zeros((N_RATE_WALK, m.shape[1]))])


def pad_event_map(t_x, t_r):
    """An event's ``(T_x, T_r)`` with ε_w appended: it keeps its value (identity), no T_r.

    Parameters
    ----------
    t_x : ndarray, shape (n, n)
        New states from old.
    t_r : ndarray, shape (n, 29)
        New states from the raw constants.

    Returns
    -------
    tuple of ndarray
        Shapes (n + 3, n + 3) and (n + 3, 29).
    """
    n = t_x.shape[0]
    out = np.eye(n + N_RATE_WALK)
    out[:n, :n] = t_x
    return out, pad_rows(t_r)


def add_imu_noise_columns(b, C_ML, mass_unbalance_coefficient, drift_rows, acc_rows, acc_in_level, walk_rows=None):
    """Fill the IMU-noise columns of a noise-direction matrix in place.

    Parameters
    ----------
    b : ndarray, shape (n, 21)
        The model's noise directions; the report's six columns already filled.
    C_ML : ndarray, shape (3, 3) or None
        Case-to-level DCM; None on a moving vehicle, where the white noise of the three
        axes must have one level (then C diag(N²) Cᵀ = N² I and the identity stands for C).
    mass_unbalance_coefficient : float [rad·s/m]
        P_g (the accelerometer's white noise reaches ψ through it).
    drift_rows : slice
        The random-drift states ε_r^L.
    acc_rows : slice
        The random accelerometer states ∇_r.
    acc_in_level : bool
        Whether the model holds ∇_r in L (micron45) rather than in M (exact).
    walk_rows : slice, optional
        The walk's states ε_w (:func:`pad_rows` appended them); None when the scenario gives
        no walk, and then its columns stay zero.

    Returns
    -------
    ndarray
        ``b``.
    """
    c = np.eye(3) if C_ML is None else np.asarray(C_ML, float)
    arw, vrw = COLUMNS["angle_random_walk"], COLUMNS["velocity_random_walk"]
    b[PSI, arw] = c
    b[VEL, vrw] = c
    b[PSI, vrw] = float(mass_unbalance_coefficient) * c
    if walk_rows is not None:
        b[walk_rows, COLUMNS["rate_random_walk"]] = np.eye(3)
    b[drift_rows, COLUMNS["bias_instability.gyro"]] = np.eye(3)
    b[acc_rows, COLUMNS["bias_instability.accelerometer"]] = c if acc_in_level else np.eye(3)
    return b
