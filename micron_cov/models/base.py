"""The interface every error model provides to the propagation engine.

A model is bound to one scenario when it is built (see
:mod:`micron_cov.models.registry`) and then answers, for an attitude ``C_ML``
(case-to-level DCM, shape (3, 3)) and a time ``t`` [s] since t0, with the
matrices of the linear error model ``ẋ = F(t) x + B w`` over its states x:

* its states are linear in the 29 raw constants r of :mod:`micron_cov.sources`
  at t0 (``x0 = G r``) plus the 6 Markov sources (directions B);
* between attitude changes ``x(t + Δt) = Φ(t + Δt, t) x(t)`` + Markov noise;
* at an attitude change ``x ← T_x x + T_r r``.

All matrices are SI. The first nine states are always ψ, δv, δr (L frame,
NED) of :mod:`micron_cov.models.navigation`.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

__all__ = ["ErrorModel"]


@runtime_checkable
class ErrorModel(Protocol):
    """A linear covariance error model bound to one scenario.

    Attributes
    ----------
    name : str
        The registry name (``"micron45"``, ``"exact"`` …).
    states : tuple of StateInfo
        One :class:`~micron_cov.states.StateInfo` per state, in order; the first nine are
        the navigation errors ψ_N … δr_D.
    time_invariant : bool
        True if F does not depend on t between attitude changes (then Φ = expm(F Δt)
        and steps may be doubled); False otherwise, and then F's block on the
        navigation and Markov states must still not depend on t (noise never enters
        the time-varying columns).
    """

    name: str
    states: tuple
    time_invariant: bool

    def dynamics(self, C_ML, t):
        """F at an attitude and a time, shape (n, n) [SI].

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM.
        t : float [s]
            Time since t0.
        """

    def transition(self, C_ML, t, dt):
        """Φ(t + Δt, t), shape (n, n), at a fixed attitude.

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM.
        t : float [s]
            Start of the step.
        dt : float [s]
            Step.
        """

    def initial_map(self, C_ML, t):
        """G, shape (n, 29): the states as a linear map of the raw constants.

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM.
        t : float [s]
            Time at which the map is taken.
        """

    def markov_map(self, C_ML):
        """B, shape (n, 6): the directions of the six Markov sources.

        Parameters
        ----------
        C_ML : ndarray, shape (3, 3)
            Case-to-level DCM.
        """

    def event_map(self, C_old, C_new, t):
        """(T_x, T_r), shapes (n, n) and (n, 29): ``x ← T_x x + T_r r`` at an attitude change.

        Parameters
        ----------
        C_old, C_new : ndarray, shape (3, 3)
            Case-to-level DCM before and after.
        t : float [s]
            Time of the change.
        """
