"""The exact model on every shipped moving scenario (docs/model.md §7).

Two checks per scenario in ``scenarios/``:

1. the propagated RMS histories, every source on, against a DOP853 solution of
   Ṗ = FP + PFᵀ + Q (rtol 1e-11, restarted at the motion's segment boundaries): at most
   1e-6 of each state's peak;
2. the model's deterministic response Φ(t, 0) x0 against the nonlinear strapdown navigator
   (:func:`micron_cov.validation.strapdown.navigate`) with the same injected errors, one
   class at a time (initial ψ, δv, δr; accelerometer bias; scale factor; MESG drift):
   halving the errors divides the residual by 4 (second order).

The multi-hour scenarios are checked on a representative span (:data:`SPANS`): DOP853 of the
35-state Riccati equation and the RK4 navigator are far slower than the propagation.

``python tests/test_shipped_trajectories.py`` prints the measured numbers quoted in
docs/model.md §7 (``--whole`` adds DOP853 over the whole multi-hour runs, several minutes).
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np
import pytest
from test_moving_exact import SD_CLASSES, response
from test_strapdown import block_max

import micron_cov
from micron_cov import load_scenario
from micron_cov.engine.factored import markov_noise
from micron_cov.engine.runner import Run
from micron_cov.models.exact import Exact
from micron_cov.validation.reference import ode_covariance
from micron_cov.validation.strapdown import StrapdownErrors, navigate

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"

#: Span of each scenario checked against DOP853 [s] (None: the whole run) and why.
SPANS = {
    "turn_5min": (None, "whole run"),
    "trajectory_4": (None, "whole run"),
    "trajectory_4a": (None, "whole run"),
    "scorsby_lab": (600.0, "first 10 min (60 Scorsby periods; the motion is periodic)"),
    "yaw_rate_lab": (600.0, "first 10 min (20 table turns; the motion is steady)"),
    "van_triangle": (3600.0, "first lap: drive-off and three 120-deg corners"),
    "flight_4h": (1800.0, "first 30 min: take-off, climbing 180-deg turn, climb to cruise"),
}

#: The accelerometer classes, sized per scenario in :data:`HALVING`.
ACCELEROMETER = ("acc_bias", "scale")

#: Span [s], output step [s], navigator RK4 step [s], accelerometer error size (× the classes of
#: tests/test_moving_exact.py) and tolerance on the ratio 4 of the second-order check. On the
#: 30-s rocket runs a residual linear in the errors, ~1e-8 of the peak (it does not shrink
#: with the navigator's step), stands beside the second-order one of the accelerometer
#: classes: their errors are twenty times larger and the ratio is held to 4 ± 0.35.
HALVING = {
    "turn_5min": (300.0, 10.0, 0.2, 1.0, 0.1),
    "trajectory_4": (30.0, 1.0, 0.01, 20.0, 0.35),
    "trajectory_4a": (30.0, 1.0, 0.005, 20.0, 0.35),
    "scorsby_lab": (300.0, 10.0, 0.1, 1.0, 0.1),
    "yaw_rate_lab": (600.0, 10.0, 0.1, 1.0, 0.1),
    "van_triangle": (300.0, 10.0, 0.2, 1.0, 0.1),  # drive-off, straight, the first corner at 6 deg/s
    "flight_4h": (300.0, 10.0, 0.2, 1.0, 0.1),  # take-off, rotation, climb and the climbing left turn
}


def shipped(name, duration=None):
    """The shipped scenario, cut to ``duration`` [s] (None: as shipped)."""
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    return sc if duration is None else dataclasses.replace(sc, duration=float(duration))


def riccati_error(name, whole=False):
    """Per state: max over the span (or the whole run) of |RMS(propagate) − RMS(DOP853)| / peak; and the result."""
    sc = shipped(name, None if whole else SPANS[name][0])
    res = micron_cov.propagate(sc)
    run = Run(sc)
    p0 = run.initial().covariance()[0]
    qc = markov_noise(run.model.markov_map(None), run.mvar, run.beta)
    scale = np.sqrt(np.maximum(np.diag(p0), 1e-30)) + np.max(res.rms, axis=0)
    ref = ode_covariance(
        lambda t: run.model.dynamics(None, t),
        p0,
        qc,
        res.times,
        scale,
        rtol=1e-11,
        breaks=getattr(sc.trajectory, "boundaries", ()),
        dynamics_at=run.model.dynamics_at,
    )
    rms = np.sqrt(np.maximum(np.einsum("kii->ki", ref), 0.0))
    peak = np.max(rms, axis=0)
    return np.max(np.abs(rms - res.rms), axis=0) / np.where(peak > 0, peak, 1.0), res


def classes(name):
    """The error classes of the second-order check, the accelerometer ones sized for the scenario."""
    size = HALVING[name][3]
    return [c.scaled(size if k in ACCELEROMETER else 1.0) for k, c in SD_CLASSES.items()]


@functools.cache
def navigated(name):
    """The nonlinear navigator's errors less its error-free run: the classes at full, then at half size.

    Remembered: the navigator does not depend on the exact model, so a check that alters the
    model's substeps (tests/test_moving_exact.py) reuses the run.
    """
    span, every, step, _, _ = HALVING[name]
    sc = shipped(name)
    times = np.arange(0.0, span + 1e-9, every)
    full = classes(name)
    nl = navigate(
        sc.trajectory,
        [StrapdownErrors()] + full + [c.scaled(0.5) for c in full],
        times,
        step,
        C_MB=sc.C_MB,
        tau_vertical=sc.tau_vertical,
        zeta=sc.zeta,
    )
    nl = nl[1:] - nl[:1]
    nl.flags.writeable = False
    return nl


def halving(name):
    """Residual |nonlinear − Φ x0| per class and block (ψ, δv, δr) at full and half size, and the linear peaks."""
    span, every, _, _, _ = HALVING[name]
    sc = shipped(name)
    times = np.arange(0.0, span + 1e-9, every)
    model = Exact(dataclasses.replace(sc, mass_unbalance_coefficient=0.0, duration=span))
    lin = response(model, classes(name), times)
    nl = navigated(name)
    n = len(lin)
    return block_max(nl[:n] - lin), block_max(nl[n:] - 0.5 * lin), block_max(lin)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SPANS))
def test_covariance_matches_the_riccati_solution(name):
    """Every source on: propagate within 1e-6 of each state's peak of DOP853 (measured: docs/model.md §7)."""
    err, res = riccati_error(name)
    assert np.all(err < 1e-6), (name, err.max())
    assert np.max(res.rms[:, :9]) > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", list(HALVING))
def test_second_order_agreement_with_the_strapdown_navigator(name):
    """Halving every error class divides |nonlinear − Φ x0| by 4 in δv and δr (and ψ for the drift)."""
    tol = HALVING[name][-1]
    full, half, peak = halving(name)
    ratio = full[:, 1:] / half[:, 1:]
    assert np.all(np.abs(ratio - 4.0) < tol), (name, ratio)
    assert np.all(full[:, 1:] < 1e-2 * peak[:, 1:])
    drift = list(SD_CLASSES).index("drift")
    assert abs(full[drift, 0] / half[drift, 0] - 4.0) < tol


def _print_measurements(whole=False):  # pragma: no cover - the numbers of docs/model.md §7
    print("propagate vs DOP853 of the Riccati equation, every source on (max |ΔRMS| / peak over the states)")
    for name, (span, why) in SPANS.items():
        err, res = riccati_error(name)
        print(f"  {name:14s} {res.times[-1]:7.0f} s ({why}): {err.max():.1e}", flush=True)
        if whole and span is not None:
            err, res = riccati_error(name, whole=True)
            print(f"  {name:14s} {res.times[-1]:7.0f} s (whole run): {err.max():.1e}", flush=True)
    print("halving ratios |nonlinear − Φ x0| full / half, blocks ψ δv δr (residual / linear peak at full size)")
    for name in HALVING:
        full, half, peak = halving(name)
        for i, cls in enumerate(SD_CLASSES):
            print(
                f"  {name:14s} {cls:9s} " + "  ".join(_ratio(full[i, j], half[i, j], peak[i, j]) for j in range(3)),
                flush=True,
            )


def _ratio(full, half, peak):  # pragma: no cover - for _print_measurements
    """``ratio (residual / peak)``; a block the class does not reach in the model prints as ``-``."""
    return f"{full / half:5.2f} ({full / peak:.0e})" if peak > 0 else "    -         "


if __name__ == "__main__":  # pragma: no cover
    import sys

    _print_measurements(whole="--whole" in sys.argv[1:])
