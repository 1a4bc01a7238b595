"""The laboratory case and the four MESG levels of Table 2.2-1 as Scenario objects.

Uses scenarios/lab_anaheim.yaml and models/mesg_*.yaml through the YAML loader
when both are present; otherwise builds the same scenarios directly (the
numbers of MODEL.md §5 and of the issue), so the figures can be made before
the loader lands.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from micron_cov import sources as src
from micron_cov.frames import nearest_rotation
from micron_cov.scenario import Constants, Scenario
from micron_cov.units import ARCMIN, ARCSEC, DEG_PER_HR, FT, G0, UG

ROOT = Path(__file__).resolve().parents[2]

#: Table 2.2-1: residual bias drift [deg/hr] and ARO scale factor [mrad], every axis of both MESGs.
MESG_LEVELS = {
    "perfect": (0.0, 0.0),
    "nominal": (0.0100, 0.100),
    "calibration_only": (0.0092, 0.078),
    "reduced_preload": (0.0070, 0.110),
}


def _built(drift=0.01, aro=0.1, name="lab_anaheim"):
    """The lab scenario with MESG bias drift ``drift`` [deg/hr] and ARO ``aro`` [mrad] on every axis."""
    sig = {
        "initial.psi": [20 * ARCSEC, 20 * ARCSEC, 3 * ARCMIN], "initial.velocity": [0.1 * FT] * 3,
        "initial.position": [100 * FT, 100 * FT, 50 * FT],
        "mesg1.bias_drift": [drift * DEG_PER_HR] * 3, "mesg2.bias_drift": [drift * DEG_PER_HR] * 3,
        "mesg1.aro_scale_factor": [aro * 1e-3] * 3, "mesg2.aro_scale_factor": [aro * 1e-3] * 3,
        "mass_unbalance.error": [0.001 * DEG_PER_HR / G0], "random_drift": [0.002 * DEG_PER_HR] * 3,
        "accelerometer.bias": [50 * UG] * 3, "accelerometer.scale_factor": [100e-6] * 3,
        "accelerometer.random": [10 * UG] * 3, "altimeter.bias": [50 * FT],
    }
    errors = {b.key: np.asarray(sig.get(b.key, np.zeros(b.size)), float) for b in src.BLOCKS}
    c_ml = nearest_rotation([[0.816, -0.408, -0.408], [0, -0.707, 0.707], [-0.577, -0.577, -0.577]])
    return Scenario(
        name=name, model="micron45", latitude=np.radians(33.835), constants=Constants(), C_ML=c_ml,
        gamma1=np.array([0.0, 0.0, -1.0]), gamma2=np.array([1.0, 0.0, 0.0]), duration=12 * 3600.0, step=60.0,
        tau_vertical=100.0, zeta=0.7, errors=errors,
        correlation_times={"random_drift": np.full(3, 3600.0), "accelerometer.random": np.full(3, 600.0)},
        mass_unbalance_coefficient=0.1 * DEG_PER_HR / G0)


def _from_yaml(name):
    from micron_cov.scenario import load_scenario

    path = ROOT / "scenarios" / f"{name}.yaml"
    if not path.exists():
        return None
    try:
        return load_scenario(path)
    except NotImplementedError:
        return None


def lab():
    """The laboratory scenario; second value says where it came from."""
    s = _from_yaml("lab_anaheim")
    return (s, "scenarios/lab_anaheim.yaml") if s is not None else (_built(), "built in lab_scenarios.py")


def mesg_levels():
    """``{level: Scenario}`` for the four MESG levels of Table 2.2-1; second value: the origin."""
    out, origin = {}, "scenarios/mesg_*.yaml"
    for level, (drift, aro) in MESG_LEVELS.items():
        s = _from_yaml(f"mesg_{level}")
        if s is None:
            s, origin = _built(drift, aro, f"mesg_{level}"), "built in lab_scenarios.py"
        out[level] = s
    return out, origin
