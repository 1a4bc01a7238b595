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
from scipy.integrate import DOP853, solve_ivp

from ..trajectory import Scorsby, ScorsbyAxis, Segment, StartState, Trajectory

__all__ = [
    "ode_transition",
    "ode_sensitivities",
    "ode_covariance",
    "turn_motion",
    "roll_motion",
    "scorsby_motion",
    "flight_motion",
    "REFERENCE_MOTIONS",
]


class _Dynamics:
    """F(t) as the solves take it: the left limit at a piece's end, a step's stage times from one call.

    A piece of the solve ends at a break, where F may jump; the step that ends there belongs
    to the piece before it, so F is taken at the last float before the piece's end (its left
    limit there), never at the next piece's values.

    With ``dynamics_at``: F does not depend on the state, and an explicit Runge-Kutta step's
    stage times are known once its size is. At the first stage of each try (time ``t + c₁h``
    past the solver's ``t``) F is evaluated at every stage time of the step and of its dense
    output by one call; a later call at one of those times (to 1e-12 of the time, s: the step
    size is recovered from ``c₁h`` to round-off) takes that F, any other calls ``dynamics``.
    """

    #: Stage times of a DOP853 step and of its dense output, in units of the step from its start.
    FRACTIONS = np.concatenate([DOP853.C[1:], [1.0], DOP853.C_EXTRA])

    def __init__(self, dynamics, dynamics_at=None):
        self.dynamics, self.dynamics_at = dynamics, dynamics_at
        self.last, self.solver, self.times, self.values = np.inf, None, np.empty(0), None

    def piece(self, end):
        """Begin a solve ending at ``end`` [s]; returns the method for solve_ivp."""
        self.last = np.nextafter(float(end), -np.inf)
        self.solver, self.times, self.values = None, np.empty(0), None
        if self.dynamics_at is None:
            return "DOP853"
        dynamics = self

        class Staged(DOP853):
            def __init__(self, *args, **kwargs):
                super().__init__(*args, **kwargs)
                dynamics.solver = self

        return Staged

    def __call__(self, t):
        t = min(float(t), self.last)
        hit = self._cached(t)
        if hit is not None:
            return hit
        start = None if self.solver is None else self.solver.t
        if self.dynamics_at is None or start is None or not t > start:
            return self.dynamics(t)
        self.times = np.minimum(start + (t - start) / DOP853.C[1] * self.FRACTIONS, self.last)
        self.values = self.dynamics_at(self.times)
        hit = self._cached(t)
        return hit if hit is not None else self.dynamics(t)

    def _cached(self, t):
        if not self.times.size:
            return None
        i = int(np.argmin(np.abs(self.times - t)))
        return self.values[i] if abs(self.times[i] - t) <= 1e-12 * max(1.0, abs(t)) else None


def _solve(rhs, y0, t0, times, rtol, atol, dynamics, breaks=()):
    """DOP853 from t0 through ``times``, restarted at every break (F may jump there).

    ``dynamics`` is the :class:`_Dynamics` that ``rhs`` takes F from.
    """
    times = np.asarray(times, float)
    cuts = np.unique(np.concatenate([[t0, times[-1]], np.asarray(breaks, float)]))
    cuts = cuts[(cuts >= t0) & (cuts <= times[-1])]
    out = np.empty((np.size(y0), times.size))
    done = times <= t0
    out[:, done] = np.asarray(y0, float)[:, None]
    y = np.asarray(y0, float)
    for a, b in zip(cuts[:-1], cuts[1:]):
        inside = (times > a) & (times <= b)
        sol = solve_ivp(
            rhs,
            (a, b),
            y,
            method=dynamics.piece(b),
            t_eval=np.unique(np.append(times[inside], b)),
            rtol=rtol,
            atol=atol,
        )
        if not sol.success:
            raise RuntimeError(f"ODE reference failed: {sol.message}")
        out[:, inside] = sol.y[:, : int(inside.sum())]
        y = sol.y[:, -1]
    return out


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
    f_of = _Dynamics(dynamics)

    def rhs(u, y):
        f = f_of(u) * s[None, :] / s[:, None]
        return (f @ y.reshape(n, n)).ravel()

    y = _solve(rhs, np.eye(n).ravel(), t, np.array([t + dt]), rtol, 1e-14, f_of)
    return y[:, -1].reshape(n, n) * s[:, None] / s[None, :]


def ode_sensitivities(dynamics, psi0, times, absolute, rtol=1e-12, breaks=(), dynamics_at=None):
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
    breaks : sequence of float [s]
        Times where F may jump (a motion's segment boundaries); the solve restarts there.
    dynamics_at : callable, optional
        ``dynamics_at(times)`` → F at several times [1/s], shape (k, n, n): F at a step's
        stage times is then taken from one call (the same solution, less time per step).

    Returns
    -------
    ndarray, shape (N, n, c)
        Ψ at every time.
    """
    n, c = psi0.shape
    s = np.maximum(np.asarray(absolute, float), np.finfo(float).tiny)
    f_of = _Dynamics(dynamics, dynamics_at)

    def rhs(u, y):
        f = f_of(u) * s[None, :] / s[:, None]
        return (f @ y.reshape(n, c)).ravel()

    y = _solve(rhs, (psi0 / s[:, None]).ravel(), float(times[0]), times, rtol, 1e-3 * rtol, f_of, breaks)
    return y.T.reshape(-1, n, c) * s[None, :, None]


def ode_covariance(dynamics, p0, qc, times, absolute, rtol=1e-12, breaks=(), dynamics_at=None):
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
    breaks : sequence of float [s]
        Times where F may jump (a motion's segment boundaries); the solve restarts there.
    dynamics_at : callable, optional
        ``dynamics_at(times)`` → F at several times [1/s], shape (k, n, n): F at a step's
        stage times is then taken from one call (the same solution, less time per step).

    Returns
    -------
    ndarray, shape (N, n, n)
        P at every time.
    """
    n = p0.shape[0]
    s = np.maximum(np.asarray(absolute, float), np.finfo(float).tiny)
    ss = np.outer(s, s)
    q = qc / ss
    f_of = _Dynamics(dynamics, dynamics_at)

    def rhs(u, y):
        f = f_of(u) * s[None, :] / s[:, None]
        p = y.reshape(n, n)
        fp = f @ p
        return (fp + fp.T + q).ravel()

    y = _solve(rhs, (p0 / ss).ravel(), float(times[0]), times, rtol, 1e-3 * rtol, f_of, breaks)
    return y.T.reshape(-1, n, n) * ss[None]


# --- the motions the moving exact model is checked on (docs/model.md §7) -------------------


def turn_motion(earth=None):
    """Level flight at 200 m/s, 45° N, 3 km: straight, a 180° turn right at 3°/s, straight, 90° left, straight (300 s).

    Parameters
    ----------
    earth : EarthModel, optional
        Default the sphere.

    Returns
    -------
    Trajectory
        The motion.
    """
    d = np.radians
    return Trajectory(
        StartState(latitude=d(45), altitude=3000.0, speed=200.0, heading=d(20)),
        [
            Segment(60.0),
            Segment(60.0, heading_rate=d(3)),
            Segment(90.0),
            Segment(30.0, heading_rate=d(-3)),
            Segment(60.0),
        ],
        earth,
    )


def roll_motion(earth=None):
    """Trajectory-4a-like rolls: level at 250 m/s, rolling at 200 deg/s for 30 s after a 1 s spin-up.

    Parameters
    ----------
    earth : EarthModel, optional
        Default the sphere.

    Returns
    -------
    Trajectory
        The motion (31 s).
    """
    d = np.radians
    return Trajectory(
        StartState(latitude=d(35), altitude=6000.0, speed=250.0, heading=d(75)),
        [Segment(1.0, roll_acceleration=d(200)), Segment(30.0, roll_rate=d(200))],
        earth,
    )


def scorsby_motion(duration=300.0, earth=None):
    """Scorsby table at 45° N: roll ±20°/8 s, pitch ±15°/12 s, heading ±25°/10 s about 30°.

    Parameters
    ----------
    duration : float [s]
        Length.
    earth : EarthModel, optional
        Default the sphere.

    Returns
    -------
    Scorsby
        The motion.
    """
    d = np.radians
    return Scorsby(
        d(45),
        0.0,
        ScorsbyAxis(d(20), 8.0),
        ScorsbyAxis(d(15), 12.0, 0.5),
        ScorsbyAxis(d(25), 10.0, 1.0, d(30)),
        duration,
        earth=earth,
    )


def flight_motion(earth=None):
    """A 4-h flight at 220 m/s from 40° N with turns (3°/s, banked), climbs and accelerations.

    Parameters
    ----------
    earth : EarthModel, optional
        Default the sphere.

    Returns
    -------
    Trajectory
        The motion (14 400 s).
    """
    d = np.radians
    legs = [
        Segment(1800.0),
        Segment(5.0, roll_rate=d(6)),
        Segment(30.0, heading_rate=d(3), roll_rate=0.0),
        Segment(5.0, roll_rate=d(-6)),
        Segment(1500.0, roll_rate=0.0),
        Segment(20.0, pitch_rate=d(0.5)),
        Segment(400.0, acceleration=0.2),
        Segment(20.0, pitch_rate=d(-0.5)),
        Segment(2400.0),
        Segment(5.0, roll_rate=d(-6)),
        Segment(60.0, heading_rate=d(-3), roll_rate=0.0),
        Segment(5.0, roll_rate=d(6)),
        Segment(3000.0, roll_rate=0.0),
        Segment(60.0, acceleration=-0.5),
        Segment(20.0, pitch_rate=d(-0.5)),
        Segment(300.0),
        Segment(20.0, pitch_rate=d(0.5)),
        Segment(2000.0),
        Segment(5.0, roll_rate=d(6)),
        Segment(40.0, heading_rate=d(3), roll_rate=0.0),
        Segment(5.0, roll_rate=d(-6)),
    ]
    used = sum(s.duration for s in legs)
    legs.append(Segment(14400.0 - used, roll_rate=0.0))
    return Trajectory(StartState(latitude=d(40), altitude=9000.0, speed=220.0, heading=d(45)), legs, earth)


#: name → builder of the motions above.
REFERENCE_MOTIONS = {"turn": turn_motion, "rolls": roll_motion, "scorsby": scorsby_motion, "flight": flight_motion}
