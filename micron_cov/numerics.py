"""Fixed-step integration, written once: the classical fourth-order Runge-Kutta step.

The nonlinear reference navigators (:mod:`micron_cov.validation.mechanization` at rest,
:mod:`micron_cov.validation.strapdown` along a trajectory) integrate a state of several
arrays with inputs sampled at a step's start, middle and end.
"""

from __future__ import annotations

__all__ = ["rk4_step"]


def _ahead(y, k, h):
    """``y + h k`` part by part; a part given as None starts at zero (its value is ``h k``)."""
    return tuple(h * r if x is None else x + h * r for x, r in zip(y, k))


def rk4_step(derivative, y, h, inputs):
    """One classical RK4 step of a state held as a tuple of arrays.

    Parameters
    ----------
    derivative : callable
        ``derivative(y, u)`` → tuple of the rates of the parts of ``y``, with the input ``u``.
    y : tuple
        The state at the step's start, part by part; a part None stands for zero there (a
        quantity integrated from zero over each step, such as an attitude increment, which
        ``derivative`` may then evaluate faster).
    h : float
        The step.
    inputs : tuple
        ``(u_start, u_middle, u_end)``: the inputs at t, t + h/2 and t + h.

    Returns
    -------
    tuple
        The state at t + h, ``y + h/6 (k1 + 2(k2 + k3) + k4)`` part by part.
    """
    start, middle, end = inputs
    k1 = derivative(y, start)
    k2 = derivative(_ahead(y, k1, 0.5 * h), middle)
    k3 = derivative(_ahead(y, k2, 0.5 * h), middle)
    k4 = derivative(_ahead(y, k3, h), end)
    return _ahead(y, tuple(a + 2.0 * (b + c) + d for a, b, c, d in zip(k1, k2, k3, k4)), h / 6.0)
