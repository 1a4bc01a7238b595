"""Tight-tolerance ODE references for time-varying models (checks, not production).

The exact model's transition matrix and covariance are checked against
direct integrations of

* ``Φ̇ = F(t) Φ`` (or ``Ψ̇ = F(t) Ψ`` for the sensitivities to the raw constants),
* ``Ṗ = F(t) P + P F(t)ᵀ + Q_c``,

with scipy's DOP853 at ``rtol = 1e-12``. The states differ in scale by many
orders of magnitude, so each is integrated in units of its own scale
(``absolute`` below) and the absolute tolerance is set per entry from it.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["ode_transition", "ode_sensitivities", "ode_covariance"]


def _solve(rhs, y0, t0, times, rtol, atol):
    sol = solve_ivp(rhs, (t0, float(times[-1])), y0, method="DOP853", t_eval=times, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"ODE reference failed: {sol.message}")
    return sol.y


def ode_transition(dynamics, t, dt, scale=None, rtol=1e-12):
    """Φ(t + Δt, t) of ẋ = F(t)x by DOP853.

    Parameters
    ----------
    dynamics : callable
        ``dynamics(t)`` → F(t) [1/s], shape (n, n).
    t : float [s]
        Start.
    dt : float [s]
        Step.
    scale : ndarray, shape (n,), optional
        Typical size of each state [SI]; the integration runs on ``x / scale``.
        Default: ones.
    rtol : float
        Relative tolerance.

    Returns
    -------
    ndarray, shape (n, n)
        The transition matrix.
    """
    n = dynamics(t).shape[0]
    s = np.ones(n) if scale is None else np.asarray(scale, float)

    def rhs(u, y):
        f = dynamics(u) * s[None, :] / s[:, None]
        return (f @ y.reshape(n, n)).ravel()

    y = _solve(rhs, np.eye(n).ravel(), t, np.array([t + dt]), rtol, 1e-14)
    return y[:, -1].reshape(n, n) * s[:, None] / s[None, :]


def ode_sensitivities(dynamics, psi0, times, absolute, rtol=1e-12):
    """Ψ(t) = ∂x/∂r from Ψ̇ = F(t)Ψ at the given times, by DOP853.

    Parameters
    ----------
    dynamics : callable
        ``dynamics(t)`` → F(t) [1/s], shape (n, n).
    psi0 : ndarray, shape (n, c)
        Ψ at ``times[0]`` (columns weighted by each constant's σ make every
        entry a physical size).
    times : ndarray, shape (N,) [s]
        Output times, increasing.
    absolute : ndarray, shape (n,)
        Scale of each row of Ψ [SI]; the absolute tolerance is ``1e-3 rtol`` of it.
    rtol : float
        Relative tolerance.

    Returns
    -------
    ndarray, shape (N, n, c)
        Ψ at every time.
    """
    n, c = psi0.shape
    s = np.maximum(np.asarray(absolute, float), np.finfo(float).tiny)

    def rhs(u, y):
        f = dynamics(u) * s[None, :] / s[:, None]
        return (f @ y.reshape(n, c)).ravel()

    y = _solve(rhs, (psi0 / s[:, None]).ravel(), float(times[0]), times, rtol, 1e-3 * rtol)
    return y.T.reshape(-1, n, c) * s[None, :, None]


def ode_covariance(dynamics, p0, qc, times, absolute, rtol=1e-12):
    """P(t) from Ṗ = F(t)P + PF(t)ᵀ + Q_c at the given times, by DOP853.

    Parameters
    ----------
    dynamics : callable
        ``dynamics(t)`` → F(t) [1/s], shape (n, n).
    p0 : ndarray, shape (n, n)
        P at ``times[0]`` [SI²].
    qc : ndarray, shape (n, n)
        White-noise spectral density [SI²/s].
    times : ndarray, shape (N,) [s]
        Output times, increasing.
    absolute : ndarray, shape (n,)
        RMS scale of each state [SI]; P is integrated as ``P_ij / (s_i s_j)``.
    rtol : float
        Relative tolerance.

    Returns
    -------
    ndarray, shape (N, n, n)
        P at every time.
    """
    n = p0.shape[0]
    s = np.maximum(np.asarray(absolute, float), np.finfo(float).tiny)
    ss = np.outer(s, s)
    q = qc / ss

    def rhs(u, y):
        f = dynamics(u) * s[None, :] / s[:, None]
        p = y.reshape(n, n)
        fp = f @ p
        return (fp + fp.T + q).ravel()

    y = _solve(rhs, (p0 / ss).ravel(), float(times[0]), times, rtol, 1e-3 * rtol)
    return y.T.reshape(-1, n, n) * ss[None]
