"""The laboratory scenario for the benchmark and documentation scripts.

Prefers ``scenarios/lab_anaheim.yaml`` (and ``fig_3_3_2.yaml``, ``fig_3_3_3.yaml``); builds the
same scenarios with ``tests/conftest.make_scenario`` where a file is missing.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _fallback(name):
    sys.path.insert(0, str(ROOT / "tests"))
    from conftest import make_scenario  # noqa: E402

    from micron_cov.units import ARCSEC, DEG_PER_HR, FT, UG

    g = 9.80665
    if name == "fig_3_3_2":
        return make_scenario({"mesg1.bias_drift": [0.005 * DEG_PER_HR, 0, 0]}, duration=750 * 60.0)
    if name == "fig_3_3_3":
        return make_scenario({"mesg1.aro_scale_factor": [1e-4, 0, 0]}, duration=750 * 60.0)
    errors = {
        "initial.psi": [20 * ARCSEC, 20 * ARCSEC, 180 * ARCSEC], "initial.velocity": 0.1 * FT,
        "initial.position": [100 * FT, 100 * FT, 50 * FT],
        "mesg1.bias_drift": 0.01 * DEG_PER_HR, "mesg2.bias_drift": 0.01 * DEG_PER_HR,
        "mesg1.aro_scale_factor": 1e-4, "mesg2.aro_scale_factor": 1e-4,
        "mass_unbalance.error": 0.001 * DEG_PER_HR / g, "random_drift": 0.002 * DEG_PER_HR,
        "accelerometer.bias": 50 * UG, "accelerometer.scale_factor": 100e-6, "accelerometer.random": 10 * UG,
        "altimeter.bias": 50 * FT,
    }
    return make_scenario(errors, mass_unbalance_coefficient=0.1 * DEG_PER_HR / g)


def scenario(name="lab_anaheim"):
    """A shipped scenario by name, or its built equivalent.

    Parameters
    ----------
    name : str
        ``lab_anaheim``, ``fig_3_3_2`` or ``fig_3_3_3``.

    Returns
    -------
    Scenario
        The scenario, and where it came from (a path or ``"built"``).
    """
    path = ROOT / "scenarios" / f"{name}.yaml"
    if path.exists():
        from micron_cov.scenario import load_scenario

        try:
            return load_scenario(path), str(path.relative_to(ROOT))
        except NotImplementedError:
            pass
    return _fallback(name), "built with tests/conftest.make_scenario"
