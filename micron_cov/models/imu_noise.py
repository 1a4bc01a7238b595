"""The IMU-noise columns of a model's noise directions ``markov_map`` (docs/scenario.md, "IMU noise").

The 15 noise sources after the report's six (:data:`micron_cov.sources.MARKOV_BLOCKS`)
enter every model the same way:

* ``angle_random_walk`` x, y, z: white rate noise n^M of the attitude reference, common to
  both rotors, so ε = (I − γ1γ1ᵀ)n + γ1γ1ᵀn = n and ψ̇ += C_M^L n^M (no state);
* ``velocity_random_walk`` x, y, z: white specific-force noise of each accelerometer,
  δv̇ += C_M^L n^M and, like every accelerometer error, ψ̇ += P_g C_M^L n^M (no state);
* ``rate_random_walk`` N, E, D: a random walk of the drift rate, on the random-drift
  states ε_r^L with β = 0;
* ``bias_instability.gyro`` N, E, D: its first-order Markov approximation, on ε_r^L;
* ``bias_instability.accelerometer`` x, y, z: its first-order Markov approximation, on
  ∇_r (in M: the columns of C_M^L when the model holds ∇_r in L, unit vectors when in M).

ε_r and ∇_r each hold one process: the scenario loader refuses a second one on the same
states and gives the states the decay of the one it holds (docs/scenario.md).
"""

from __future__ import annotations

import numpy as np

from .. import sources as src
from ..states import PSI, VEL

__all__ = ["add_imu_noise_columns", "COLUMNS"]

#: First column of each IMU-noise block in ``markov_map``.
COLUMNS = {b.key: src.MARKOV_INDEX[b.key] for b in src.MARKOV_BLOCKS[2:]}


def add_imu_noise_columns(b, C_ML, mass_unbalance_coefficient, drift_rows, acc_rows, acc_in_level):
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
    b[drift_rows, COLUMNS["rate_random_walk"]] = np.eye(3)
    b[drift_rows, COLUMNS["bias_instability.gyro"]] = np.eye(3)
    b[acc_rows, COLUMNS["bias_instability.accelerometer"]] = c if acc_in_level else np.eye(3)
    return b
