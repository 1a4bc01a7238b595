"""The IMU-noise columns of a model's noise directions ``markov_map`` (docs/scenario.md, "IMU noise").

The 15 noise sources after the report's six (:data:`micron_cov.sources.MARKOV_BLOCKS`)
enter every model the same way:

* ``angle_random_walk`` x, y, z: white rate noise n^M of the attitude reference, common to
  both rotors, so ε = (I − γ1γ1ᵀ)n + γ1γ1ᵀn = n and ψ̇ += C_M^L n^M (no state);
* ``velocity_random_walk`` x, y, z: white specific-force noise of each accelerometer,
  δv̇ += C_M^L n^M and, like every accelerometer error, ψ̇ += P_g C_M^L n^M (no state);
* ``rate_random_walk`` N, E, D: a random walk of the drift rate on states of its own, ε_w^L
  (:data:`micron_cov.states.RATE_WALK_STATES`): ε̇_w = w, ψ̇ += ε_w, so that it adds to ε_r;
* ``bias_instability.gyro`` N, E, D: its first-order Markov approximation on states of its own,
  ε_bi^L (:data:`micron_cov.states.GYRO_BI_STATES`), beside the random drift ε_r;
* ``bias_instability.accelerometer`` x, y, z: its first-order Markov approximation on states of
  its own, ∇_bi (:data:`micron_cov.states.ACC_BI_STATES_L` in micron45, which holds ∇_r in L;
  ``ACC_BI_STATES_M`` in the exact model, which holds it in M), beside ∇_r; its noise enters
  along the columns of C_M^L when the model holds ∇_bi in L, along unit vectors when in M.

Each of the last three is appended after the model's states only when the scenario gives it
(non-zero), in that order (:class:`ImuStates`), so the 45 (35) states keep their order and
meaning and a scenario without them is unchanged. Its states are a copy of the report's states
they sit beside (ε_r for the walk and the gyro bias instability, ∇_r for the accelerometer's):
F gains the navigation rows of those states' columns (``F[nav, new] = F[nav, shared]``, which
follows the attitude wherever F does) and its own decay ``F[new, new] = −diag(β)`` (β = 0 for
the walk, 1/T_c of the bias-instability rule for a bias instability; docs/scenario.md, "IMU
noise"); G and an event's T_r gain zero rows (no constant maps onto them), and an event's T_x the
block the shared states get (identity for ε_r, C_new C_oldᵀ for micron45's ∇_r in L). A
bias instability and the report's Markov process beside it are then two independent processes,
each its own row of the budget; either alone is the same process as before on other states.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import sources as src
from ..states import GYRO_BI_STATES, N_NAV, PSI, RATE_WALK_STATES, VEL

__all__ = ["add_imu_noise_columns", "COLUMNS", "ImuStates", "AppendedBlock", "APPENDED_KEYS"]

#: The columns of each IMU-noise block in ``markov_map``.
COLUMNS = {b.key: src.MARKOV_INDEX[b.key] for b in src.MARKOV_BLOCKS[2:]}
#: The IMU-noise keys with states of their own, in the order a model appends them.
APPENDED_KEYS = ("rate_random_walk", "bias_instability.gyro", "bias_instability.accelerometer")


def _given(scenario, key):
    """Whether a scenario gives a non-zero level of an IMU-noise key."""
    level = scenario.errors.get(key)
    return level is not None and bool(np.any(np.asarray(level, float) != 0.0))


@dataclass(frozen=True, eq=False)
class AppendedBlock:
    """Three states an IMU-noise key appends to a model's own.

    Parameters
    ----------
    key : str
        The scenario key (``rate_random_walk``, ``bias_instability.gyro`` …).
    shares : slice
        The model's own states it sits beside (ε_r or ∇_r): its columns of F and its event
        block are theirs.
    rows : slice
        Its own states, after the model's.
    beta : ndarray, shape (3,) [1/s]
        Its decay (0 for the walk).
    states : tuple of StateInfo
        Its state table.
    """

    key: str
    shares: slice
    rows: slice
    beta: np.ndarray
    states: tuple


class ImuStates:
    """The states a scenario's IMU noise appends to one model's (none when it gives none).

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario (its IMU-noise levels and the bias instabilities' correlation times).
    n : int
        The model's own state count (45 or 35).
    drift_rows, acc_rows : slice
        The model's random drift ε_r and random accelerometer states ∇_r.
    acc_states : tuple of StateInfo
        The accelerometer bias instability's states in the model's frame of ∇_r.
    """

    def __init__(self, scenario, n, drift_rows, acc_rows, acc_states):
        shares = {"rate_random_walk": drift_rows, "bias_instability.gyro": drift_rows}
        shares["bias_instability.accelerometer"] = acc_rows
        tables = {"rate_random_walk": RATE_WALK_STATES, "bias_instability.gyro": GYRO_BI_STATES}
        tables["bias_instability.accelerometer"] = tuple(acc_states)
        blocks, start = [], int(n)
        for key in APPENDED_KEYS:
            if not _given(scenario, key):
                continue
            tau = np.asarray(scenario.correlation_times.get(key, np.full(3, np.inf)), float)
            beta = np.where(np.isfinite(tau), 1.0 / tau, 0.0)
            blocks.append(AppendedBlock(key, shares[key], slice(start, start + 3), beta, tables[key]))
            start += 3
        self.n, self.size, self.blocks = int(n), start, tuple(blocks)

    def states(self, own):
        """The model's state table with the appended states after it.

        Parameters
        ----------
        own : tuple of StateInfo
            The model's own states.

        Returns
        -------
        tuple of StateInfo
            ``own`` and each block's states, in :data:`APPENDED_KEYS` order.
        """
        return tuple(own) + tuple(s for b in self.blocks for s in b.states)

    def rows_of(self, key):
        """The states a key appended, or None when the scenario does not give it.

        Parameters
        ----------
        key : str
            One of :data:`APPENDED_KEYS`.

        Returns
        -------
        slice or None
            Its rows.
        """
        return next((b.rows for b in self.blocks if b.key == key), None)

    def dynamics(self, f):
        """F (or a stack of F) over the appended states too (``f`` itself when there are none).

        Parameters
        ----------
        f : ndarray, shape (..., n, n)
            F over the model's own states [1/s].

        Returns
        -------
        ndarray, shape (..., size, size)
            ``F[nav, block] = F[nav, shared]``, ``F[block, block] = −diag(β)``, zero elsewhere.
        """
        if not self.blocks:
            return f
        n = self.n
        out = np.zeros(f.shape[:-2] + (self.size, self.size))
        out[..., :n, :n] = f
        for b in self.blocks:
            out[..., :N_NAV, b.rows] = f[..., :N_NAV, b.shares]  # the shared states' only other rows are their decay
            if np.any(b.beta):
                out[..., b.rows, b.rows] = -np.diag(b.beta)
        return out

    def rows(self, m):
        """A map onto the states (G, T_r, B) with zero rows for the appended states.

        Parameters
        ----------
        m : ndarray, shape (n, k)
            The map.

        Returns
        -------
        ndarray, shape (size, k)
            ``m`` above zero rows (``m`` itself when nothing is appended).
        """
        if not self.blocks:
            return m
        return np.vstack([m, np.zeros((self.size - self.n, m.shape[1]))])

    def event_map(self, t_x, t_r):
        """An event's ``(T_x, T_r)`` over the appended states: each block remapped as its shared states.

        Parameters
        ----------
        t_x : ndarray, shape (n, n)
            New states from old.
        t_r : ndarray, shape (n, 29)
            New states from the raw constants.

        Returns
        -------
        tuple of ndarray
            Shapes (size, size) and (size, 29).
        """
        if not self.blocks:
            return t_x, t_r
        out = np.eye(self.size)
        out[: self.n, : self.n] = t_x
        for b in self.blocks:
            out[b.rows, b.rows] = t_x[b.shares, b.shares]
        return out, self.rows(t_r)


def add_imu_noise_columns(b, C_ML, mass_unbalance_coefficient, acc_in_level, imu):
    """Fill the IMU-noise columns of a noise-direction matrix in place.

    Parameters
    ----------
    b : ndarray, shape (n, 21)
        The model's noise directions over every state (:meth:`ImuStates.rows` appended the
        IMU noise's own); the report's six columns already filled.
    C_ML : ndarray, shape (3, 3) or None
        Case-to-level DCM; None on a moving vehicle, where the white noise of the three
        axes must have one level (then C diag(N²) Cᵀ = N² I and the identity stands for C).
    mass_unbalance_coefficient : float [rad·s/m]
        P_g (the accelerometer's white noise reaches ψ through it).
    acc_in_level : bool
        Whether the model holds its accelerometer states in L (micron45) rather than in M (exact).
    imu : ImuStates or None
        The appended states; a key the scenario does not give (every key, with None) keeps
        zero columns.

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
    for block in () if imu is None else imu.blocks:
        to_level = block.key == "bias_instability.accelerometer" and acc_in_level  # noise in M, states in L
        b[block.rows, COLUMNS[block.key]] = c if to_level else np.eye(3)
    return b
