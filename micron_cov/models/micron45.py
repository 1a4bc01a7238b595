"""The report's 45-state model (Table B-1, Fig. B-1, docs/model.md §3).

The stationary MICRON error model is made linear time-invariant by using, as
states, products of constant error coefficients and RSA components. Every
product state obeys one rule: a vector state ``c γ`` moves as ``A (c γ)``, an
outer-product state ``c γa γbᵀ`` as ``A M + M Aᵀ``, with ``A = −[ω×]``.

This module holds the model definition only: F, the noise of the Markov
states, the map ``G`` from the raw constants to the states (rules R1–R6), and
the remap at an attitude change. Propagation lives in :mod:`propagation`.
"""

from __future__ import annotations

import numpy as np

from .. import sources as src
from ..discretisation import transition_matrix
from ..errors import ScenarioError
from ..frames import rsa_at, transport_matrix
from ..states import (
    ACC_BI_STATES_L,
    M45_ACC_BIAS,
    M45_ACC_RANDOM,
    M45_ALT,
    M45_ARO1,
    M45_ARO2,
    M45_ARO_CROSS,
    M45_DCV,
    M45_DPC,
    M45_DPG,
    M45_DRIFT_B1,
    M45_DRIFT_RANDOM,
    MICRON45_STATES,
    N_NAV,
    PSI,
    SYM_PAIRS,
    VEL,
)
from .imu_noise import ImuStates, add_imu_noise_columns
from .navigation import (
    NavigationInputs,
    markov_decay,
    markov_rates,
    navigation_block,
    vertical_gains,  # noqa: F401  (re-exported: Appendix A gains)
)

__all__ = [
    "Micron45",
    "dynamics_matrix",
    "initial_map",
    "markov_map",
    "imu_states",
    "event_map",
    "vertical_gains",
    "product_dynamics",
    "symmetric_product_dynamics",
]

N_STATES = 45
R = src.CONSTANT_INDEX  # offsets of the raw constants in r
#: Rows holding constant error sources: rebuilt from r at an attitude change.
CONSTANT_ROWS = np.r_[9:30, M45_ALT, 37:45]


def product_dynamics(a):
    """Dynamics of a full outer-product state ``M`` stored row-major.

    Parameters
    ----------
    a : ndarray, shape (3, 3) [rad/s]
        ``A = −[ω×]``.

    Returns
    -------
    ndarray, shape (9, 9)
        ``A⊗I + I⊗A``, so that ``vec(Ṁ) = … vec(M)`` for ``Ṁ = A M + M Aᵀ``.
    """
    eye = np.eye(3)
    return np.kron(a, eye) + np.kron(eye, a)


def symmetric_product_dynamics(a):
    """Dynamics of the six unique entries of a symmetric product ``c γ γᵀ``.

    Parameters
    ----------
    a : ndarray, shape (3, 3) [rad/s]
        ``A = −[ω×]``.

    Returns
    -------
    ndarray, shape (6, 6)
        Rows and columns in the order of :data:`SYM_PAIRS` (NN, NE, ND, EE, ED, DD).
    """
    dup = np.zeros((9, 6))
    for p, (i, j) in enumerate(SYM_PAIRS):
        dup[3 * i + j, p] = dup[3 * j + i, p] = 1.0
    pick = np.array([3 * i + j for i, j in SYM_PAIRS])
    return (product_dynamics(a) @ dup)[pick]


def dynamics_matrix(inputs, mass_unbalance_coefficient, C_ML, betas):
    """The 45×45 F of Fig. B-1 (stationary laboratory, docs/model.md §3).

    Parameters
    ----------
    inputs : NavigationInputs
        Site (latitude [rad], radius [m], gravity [m/s²], earth rate [rad/s]), specific
        force f^L [m/s²] and the vertical channel's τ [s], ξ [-]; the navigation block
        comes from :func:`micron_cov.models.navigation.navigation_block`.
    mass_unbalance_coefficient : float [rad·s/m]
        P_g.
    C_ML : ndarray, shape (3, 3)
        Case-to-level DCM; its columns are u_x, u_y, u_z of Table B-2.
    betas : ndarray, shape (6,) [1/s]
        Inverse correlation times: random drift N, E, D, then random accelerometer x, y, z
        (which must be equal, rule R6).

    Returns
    -------
    ndarray, shape (45, 45)
        F, SI.
    """
    g, p_g = inputs.gravity, mass_unbalance_coefficient
    a = transport_matrix(inputs.latitude, inputs.earth_rate)
    f = np.zeros((N_STATES, N_STATES))
    # navigation errors (3.2-1 … 3.2-5, Appendix A)
    f[:N_NAV, :N_NAV], f[:N_NAV, M45_ALT] = navigation_block(inputs)
    # drift into ψ (3.3-3 with the products of §3)
    f[PSI, M45_DRIFT_RANDOM] = np.eye(3)
    f[PSI, M45_DRIFT_B1] = np.eye(3)
    for p, (i, j) in enumerate(SYM_PAIRS):
        f[i, M45_DPC.start + p] -= 1.0
        if j != i:
            f[j, M45_DPC.start + p] -= 1.0
    f[2, M45_DPG] = g
    f[PSI, M45_ACC_RANDOM] = p_g * np.eye(3)
    f[PSI, M45_ACC_BIAS] = p_g * np.eye(3)
    f[2, M45_DCV] = -g * p_g
    # acceleration sensing into δv (3.2-13 in the report's resolution)
    u_x, u_y, u_z = C_ML[:, 0], C_ML[:, 1], C_ML[:, 2]
    f[VEL, M45_ACC_RANDOM] = np.eye(3)
    f[VEL, M45_ACC_BIAS] = np.eye(3)
    f[5, M45_DCV] = -g
    f[VEL, M45_ARO1.start + 2] = -g * u_x  # x12 = δC_1D γ1D
    f[VEL, M45_ARO2.start + 2] = -g * u_y  # x15 = δC_2D γ2D
    f[VEL, M45_ARO_CROSS.start + 3] += g * u_z  # x19 = δC_NE γ1E γ2N
    f[VEL, M45_ARO_CROSS.start + 1] -= g * u_z  # x17 = δC_NE γ1N γ2E
    # product states move with the RSAs; Markov states decay
    f[M45_ARO1, M45_ARO1] = a
    f[M45_ARO2, M45_ARO2] = a
    f[M45_ARO_CROSS, M45_ARO_CROSS] = product_dynamics(a)
    f[M45_DPC, M45_DPC] = symmetric_product_dynamics(a)
    f[M45_DRIFT_RANDOM, M45_DRIFT_RANDOM] = markov_decay(betas[:3])
    f[M45_ACC_RANDOM, M45_ACC_RANDOM] = markov_decay(betas[3:])
    return f


def initial_map(C_ML, gamma1, gamma2):
    """The map ``G`` from the raw constants ``r`` to the 45 states (rules R1–R5).

    Parameters
    ----------
    C_ML : ndarray, shape (3, 3)
        Case-to-level DCM.
    gamma1, gamma2 : ndarray, shape (3,)
        RSA unit vectors in L at the time the map is taken.

    Returns
    -------
    ndarray, shape (45, 29)
        ``x = G r`` with ``r`` ordered as :data:`micron_cov.sources.CONSTANT_BLOCKS`.
    """
    c = np.asarray(C_ML, float)
    c2 = c**2  # R2: δC_a = Σ_m C_am² δC_m
    g = np.zeros((N_STATES, src.N_CONSTANTS))
    g[0:9, 0:9] = np.eye(9)
    # R1: vector-like sources
    g[M45_DRIFT_B1, R["mesg1.bias_drift"]] = c
    g[M45_ACC_BIAS, R["accelerometer.bias"]] = c
    # R4: δP_C = ⅓ (1,1,1)·C (ε_B1 − ε_B2), times γ1 γ1ᵀ
    w = c.sum(axis=0) / 3.0
    for p, (i, j) in enumerate(SYM_PAIRS):
        g[M45_DPC.start + p, R["mesg1.bias_drift"]] = gamma1[i] * gamma1[j] * w
        g[M45_DPC.start + p, R["mesg2.bias_drift"]] = -gamma1[i] * gamma1[j] * w
    # R2 and R3: ARO scale factors as L-frame diagonal tensors
    g[M45_ARO1, R["mesg1.aro_scale_factor"]] = np.outer(gamma1, c2[2])
    g[M45_ARO2, R["mesg2.aro_scale_factor"]] = np.outer(gamma2, c2[2])
    h = 0.5 * (c2[0] + c2[1])
    cross = np.outer(gamma1, gamma2).reshape(9)
    g[M45_ARO_CROSS, R["mesg1.aro_scale_factor"]] = np.outer(cross, h)
    g[M45_ARO_CROSS, R["mesg2.aro_scale_factor"]] = np.outer(cross, h)
    # scalars; R2 for the accelerometer scale factors
    g[M45_DPG, R["mass_unbalance.error"]] = 1.0
    g[M45_DCV, R["accelerometer.scale_factor"]] = c2[2]
    g[M45_ALT, R["altimeter.bias"]] = 1.0
    return g


def markov_map(C_ML, mass_unbalance_coefficient=0.0, imu=None):
    """Directions of the noise sources in the 45-state space.

    Parameters
    ----------
    C_ML : ndarray, shape (3, 3)
        Case-to-level DCM.
    mass_unbalance_coefficient : float [rad·s/m]
        P_g: the velocity random walk reaches ψ through it, as every accelerometer error does.
    imu : ImuStates, optional
        The states the scenario's IMU noise appends (rate random walk, bias instabilities),
        whose columns go on them; without it their columns are zero.

    Returns
    -------
    ndarray, shape (45 + appended, 21)
        Columns: random drift N, E, D (unit vectors on ε_r), then random
        accelerometer x, y, z (the columns of C_ML on ∇_r, rule R1), then the IMU noise
        (:func:`micron_cov.models.imu_noise.add_imu_noise_columns`: white noise on ψ and δv,
        the rate random walk and the bias instabilities on their own states).
    """
    b = np.zeros((N_STATES, src.N_MARKOV))
    b[M45_DRIFT_RANDOM, 0:3] = np.eye(3)
    b[M45_ACC_RANDOM, 3:6] = np.asarray(C_ML, float)
    b = b if imu is None else imu.rows(b)
    return add_imu_noise_columns(b, C_ML, mass_unbalance_coefficient, True, imu)


def imu_states(scenario):
    """The states a scenario's IMU noise appends to the 45 (:class:`~micron_cov.models.imu_noise.ImuStates`).

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.

    Returns
    -------
    ImuStates
        ε_w, ε_bi, ∇_bi (in L, as ∇_r) where given.
    """
    return ImuStates(scenario, N_STATES, M45_DRIFT_RANDOM, M45_ACC_RANDOM, ACC_BI_STATES_L)


def event_map(C_old, C_new, gamma1, gamma2):
    """Exact remap of the augmented state at an attitude change (§3.3.2).

    Parameters
    ----------
    C_old, C_new : ndarray, shape (3, 3)
        Case-to-level DCM before and after.
    gamma1, gamma2 : ndarray, shape (3,)
        RSA unit vectors in L at the event (unchanged by it).

    Returns
    -------
    T_x : ndarray, shape (45, 45)
        New states from old states: identity on the navigation errors and ε_r,
        ``C_new C_oldᵀ`` on ∇_r, zero on the constant-source rows.
    T_r : ndarray, shape (45, 29)
        New constant-source states from the raw constants (``G`` at the new attitude).
    """
    t_x = np.eye(N_STATES)
    t_x[CONSTANT_ROWS] = 0.0
    t_x[M45_ACC_RANDOM, M45_ACC_RANDOM] = C_new @ C_old.T
    t_r = np.zeros((N_STATES, src.N_CONSTANTS))
    t_r[CONSTANT_ROWS] = initial_map(C_new, gamma1, gamma2)[CONSTANT_ROWS]
    return t_x, t_r


class Micron45:
    """The 45-state model bound to one scenario.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario (its accelerometer correlation times must be equal).

    Raises
    ------
    ValueError
        If the accelerometer correlation times differ (rule R6).
    """

    name = "micron45"
    #: The report's 45 states; an instance given a rate random walk or a bias instability has
    #: their own states after them (:func:`imu_states`).
    states = MICRON45_STATES
    time_invariant = True

    def __init__(self, scenario):
        taus = np.asarray(scenario.correlation_times["accelerometer.random"], float)
        if not np.allclose(taus, taus[0], rtol=1e-12, atol=0.0):
            raise ValueError("micron45 needs one accelerometer correlation time (rule R6)")
        self.scenario = scenario
        self.navigation = NavigationInputs.from_scenario(scenario)
        self.betas = markov_rates(scenario.correlation_times)
        self.imu = imu_states(scenario)
        self.states = self.imu.states(MICRON45_STATES)

    @classmethod
    def from_scenario(cls, scenario):
        """The registry's builder: the model, with rule R6's failure as a scenario error.

        Parameters
        ----------
        scenario : Scenario
            A loaded scenario.

        Returns
        -------
        Micron45
            The model bound to the scenario.

        Raises
        ------
        ScenarioError
            At ``errors.accelerometer.random.correlation_time`` if the three correlation times differ.
        """
        try:
            return cls(scenario)
        except ValueError as exc:
            raise ScenarioError("errors.accelerometer.random.correlation_time", str(exc)) from None

    def navigation_inputs(self, t):
        """The inputs of the navigation block at a time (the laboratory site, at rest).

        Parameters
        ----------
        t : float [s]
            Time since t0 (the stationary laboratory's inputs do not depend on it).

        Returns
        -------
        NavigationInputs
            Site, specific force and vertical channel.
        """
        return self.navigation

    def rsa(self, t):
        """RSA unit vectors in L at a time.

        Parameters
        ----------
        t : float [s]
            Time since t0.

        Returns
        -------
        gamma1, gamma2 : ndarray, shape (3,)
            ``expm(A t) γ(0)`` for each spin axis.
        """
        s = self.scenario
        lat, rate = s.latitude, s.constants.earth_rate
        return rsa_at(s.gamma1, lat, rate, t), rsa_at(s.gamma2, lat, rate, t)

    def dynamics(self, C_ML, t=0.0):
        """F for an attitude (see :func:`dynamics_matrix`).

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM.
        t : float [s]
            Ignored: the model is time-invariant.

        Returns
        -------
        ndarray, shape (n, n): 45, and the IMU noise's own states
            F [SI].
        """
        f = dynamics_matrix(self.navigation_inputs(t), self.scenario.mass_unbalance_coefficient, C_ML, self.betas)
        return self.imu.dynamics(f)

    def transition(self, C_ML, t, dt):
        """Φ(t + Δt, t) = expm(F Δt) (the model is time-invariant; balanced, structural zeros kept).

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM.
        t : float [s]
            Start of the step (ignored).
        dt : float [s]
            Step.

        Returns
        -------
        ndarray, shape (n, n)
            Transition matrix.
        """
        return transition_matrix(self.dynamics(C_ML, t), dt)

    def initial_map(self, C_ML, t):
        """``G`` at an attitude and a time (see :func:`initial_map`).

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM.
        t : float [s]
            Time, which fixes the RSAs γ(t).

        Returns
        -------
        ndarray, shape (n, 29)
            States as a linear map of the raw constants (zero rows for the IMU noise's states).
        """
        return self.imu.rows(initial_map(C_ML, *self.rsa(t)))

    def markov_map(self, C_ML):
        """Markov directions (see :func:`markov_map`).

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM.

        Returns
        -------
        ndarray, shape (n, 21)
            One column per noise source.
        """
        return markov_map(C_ML, self.scenario.mass_unbalance_coefficient, self.imu)

    def event_map(self, C_old, C_new, t):
        """Remap at an attitude change (see :func:`event_map`).

        Parameters
        ----------
        C_old, C_new : ndarray, shape (3, 3)
            Case-to-level DCM before and after.
        t : float [s]
            Time of the change.

        Returns
        -------
        T_x, T_r : ndarray
            ``x ← T_x x + T_r r``.
        """
        return self.imu.event_map(*event_map(C_old, C_new, *self.rsa(t)))
