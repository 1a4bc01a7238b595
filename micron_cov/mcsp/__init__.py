"""MCSP: the direct, deterministic simulation of the MICRON mechanization (docs/mcsp.md).

A truth loop (TLF) flies the scenario's motion and carries the two MESG rotors with their
residual drift and attitude-readout errors; a fast loop (FLF) projects the accelerometer
increments on the S frame of the readouts; a slow loop (SLF) resolves them in the
free-azimuth navigation frame through the non-orthogonal C_N^S, navigates on the earth
model with the altimeter-damped vertical channel, propagates the spin-axis estimates and
runs the redundant-axis control of Appendix C. :func:`simulate` runs one trial with given
signed errors (:class:`TrialErrors`, or :func:`draw_errors` from the scenario's 1σ).
"""

from .errors import TrialErrors, draw_errors, raw_constants
from .simulate import DEFAULT_RATES, NAVIGATION_STATES, Rates, Trial, motion_of, simulate, with_rates

__all__ = [
    "TrialErrors",
    "draw_errors",
    "raw_constants",
    "Rates",
    "DEFAULT_RATES",
    "NAVIGATION_STATES",
    "Trial",
    "simulate",
    "motion_of",
    "with_rates",
]
from .ensemble import Ensemble, simulate_ensemble, simulate_trials, trial_seed

__all__ += ["Ensemble", "simulate_ensemble", "simulate_trials", "trial_seed"]
