"""The navigation computer's implementation in the MCSP (docs/mcsp.md, "Implementation choices").

The scenario's ``simulation.mechanization`` and ``simulation.quantization`` (a
:class:`~micron_cov.scenario.spec.ImplementationSpec`) are resolved once, before a run, into a
:class:`Mechanization`: plain flags and numbers that the truth, fast and slow loops test, never
a mapping looked up per step. The kernels below act element by element, so a trial's numbers
do not depend on how many trials share a step (:mod:`micron_cov.mcsp.ensemble`):

* :func:`stored`: a value as the computer's word holds it (float32: rounded to nearest, kept
  in a float64 array);
* :func:`count_pulses`: accelerometer pulse counters, the residual below one pulse carried to
  the next sample;
* :func:`quantize_readouts`: each direction cosine of a rotor readout to the readout resolution;
* :func:`slow_sum`: the fast loop's Δv^S accumulated over a slow interval in the computer's word.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scenario.spec import ImplementationSpec

__all__ = ["Mechanization", "IDEAL", "mechanization_of", "stored", "count_pulses", "quantize_readouts", "slow_sum"]


@dataclass(frozen=True)
class Mechanization:
    """The implementation choices of one run, resolved to flags and numbers.

    Parameters
    ----------
    midpoint : bool
        Slow loop by the explicit midpoint method (second order); False: Euler (first order).
    average : bool
        Fast loop projects Δv^M on the mean of the interval's end readouts; False: on the
        readouts at the interval's start.
    float32 : bool
        The computer stores its navigation quantities in float32 (else float64).
    pulse : float [m/s]
        Δv pulse weight of each accelerometer (0: none).
    resolution : float [rad]
        Readout resolution of each direction cosine of γc (0: none).
    """

    midpoint: bool = True
    average: bool = True
    float32: bool = False
    pulse: float = 0.0
    resolution: float = 0.0


#: The ideal computer: what ``simulate`` flies when the scenario names no choice.
IDEAL = Mechanization()


def mechanization_of(scenario):
    """The :class:`Mechanization` of a scenario's ``simulation`` block.

    Parameters
    ----------
    scenario : Scenario or ImplementationSpec
        A scenario (its ``simulation.implementation``) or the spec itself.

    Returns
    -------
    Mechanization
        Its choices as flags and numbers.
    """
    spec = scenario if isinstance(scenario, ImplementationSpec) else scenario.simulation.implementation
    return Mechanization(
        midpoint=spec.integration == "midpoint",
        average=spec.projection == "average",
        float32=spec.arithmetic == "float32",
        pulse=float(spec.accelerometer_quantum),
        resolution=float(spec.readout_quantum),
    )


def stored(x, float32):
    """``x`` as the computer stores it.

    Parameters
    ----------
    x : float or ndarray
        A navigation quantity (any shape).
    float32 : bool
        Round to the nearest float32 (else unchanged).

    Returns
    -------
    float or ndarray
        Same type and shape, float64 values (float32-representable when ``float32``).
    """
    if not float32:
        return x
    if np.ndim(x) == 0:
        return float(np.float32(x))
    return np.asarray(x, np.float32).astype(np.float64)


def count_pulses(dv, residual, pulse):
    """Accelerometer pulse counters: each interval's Δv in whole pulses, the rest carried on.

    The counter of each axis emits a pulse each time its integrated Δv passes one more pulse
    weight q: interval i gives ``q floor((r + Δv_i)/q)`` and leaves ``r ← r + Δv_i − that`` in
    [0, q). The integrated output thus lags the integrated input by less than q per axis, at
    every sample.

    Parameters
    ----------
    dv : ndarray, shape (..., n, 3) [m/s]
        Δv^M of n consecutive fast intervals (any leading axes: trials).
    residual : ndarray, shape (..., 3) [m/s]
        The counters' residuals before the first interval.
    pulse : float [m/s]
        Pulse weight q > 0.

    Returns
    -------
    counted : ndarray, shape (..., n, 3) [m/s]
        The quantized Δv^M.
    residual : ndarray, shape (..., 3) [m/s]
        The residuals after the last interval.
    """
    counted = np.empty(np.shape(dv))
    r = np.array(residual, float)
    for i in range(counted.shape[-2]):  # in order: the carry is sequential
        x = r + dv[..., i, :]
        c = pulse * np.floor(x / pulse)
        counted[..., i, :] = c
        r = x - c
    return counted, r


def quantize_readouts(readouts, resolution):
    """Rotor readouts γc as the readout words hold them.

    Each direction cosine of γc_i^M (its component on a case axis, an angle's sine to first
    order) is rounded to the nearest multiple of the resolution (half-way values to even).

    Parameters
    ----------
    readouts : ndarray, shape (..., 3) [-]
        γc components in M.
    resolution : float [rad]
        The readout's least significant bit (0: unchanged).

    Returns
    -------
    ndarray, shape (..., 3) [-]
        The quantized readouts.
    """
    if not resolution:
        return readouts
    return resolution * np.round(np.asarray(readouts) / resolution)


def slow_sum(dv_S):
    """Δv^S accumulated over each slow interval in float32, in order.

    Each fast increment is rounded to float32 and added to the float32 accumulator (each sum
    rounded), as a computer with a float32 word accumulates it.

    Parameters
    ----------
    dv_S : ndarray, shape (..., f, 3) [m/s]
        The f fast increments of each slow interval.

    Returns
    -------
    ndarray, shape (..., 3) [m/s]
        The sums (float64 array of float32 values).
    """
    terms = np.asarray(dv_S, np.float32)
    out = terms[..., 0, :].copy()
    for i in range(1, terms.shape[-2]):
        out = out + terms[..., i, :]
    return out.astype(np.float64)
