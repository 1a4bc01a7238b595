"""The laboratory scenario of §3.3.3 with the project's stated error levels, built without YAML.

The one builder of the lab case for the tests. Anaheim, latitude 33.835°, C_ML of
Eq. (3.3-8) orthonormalised, γ1 up, γ2 north, 12 h at 60 s; the same numbers as
``scenarios/lab_anaheim.yaml`` with ``models/mesg_nominal.yaml`` (tests/test_lab.py
checks that they agree).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from conftest import make_scenario
from micron_cov.units import ARCMIN, ARCSEC, DEG_PER_HR, FT, G0, UG

#: 1σ of every error source of the lab scenario [SI].
LAB_ERRORS = {
    "initial.psi": [20 * ARCSEC, 20 * ARCSEC, 3 * ARCMIN],
    "initial.velocity": 0.1 * FT,
    "initial.position": [100 * FT, 100 * FT, 50 * FT],
    "mesg1.bias_drift": 0.01 * DEG_PER_HR,
    "mesg1.aro_scale_factor": 0.1e-3,
    "mesg2.bias_drift": 0.01 * DEG_PER_HR,
    "mesg2.aro_scale_factor": 0.1e-3,
    "mass_unbalance.error": 0.001 * DEG_PER_HR / G0,
    "random_drift": 0.002 * DEG_PER_HR,
    "accelerometer.bias": 50 * UG,
    "accelerometer.scale_factor": 100e-6,
    "accelerometer.random": 10 * UG,
    "altimeter.bias": 50 * FT,
}
#: P_g, the deterministic axial mass-unbalance coefficient [rad·s/m] (0.1 deg/hr/g).
LAB_MASS_UNBALANCE = 0.1 * DEG_PER_HR / G0
#: Correlation times of the random drift and of the accelerometer random error [s].
LAB_TAU_DRIFT, LAB_TAU_ACC = 3600.0, 600.0


def lab_scenario(**overrides):
    """The lab scenario as a Scenario object.

    Parameters
    ----------
    **overrides
        Keyword arguments of ``conftest.make_scenario`` (``errors``, ``duration`` [s],
        ``step`` [s], ``C_ML``, ``latitude`` [rad], ``events``, ``model``, ``tau_drift`` [s] …)
        replacing the lab values.

    Returns
    -------
    Scenario
        Named ``lab_anaheim``.
    """
    kw = dict(tau_drift=LAB_TAU_DRIFT, tau_acc=LAB_TAU_ACC, mass_unbalance_coefficient=LAB_MASS_UNBALANCE)
    kw.update(overrides)
    errors = kw.pop("errors", LAB_ERRORS)
    sc = make_scenario({k: np.asarray(v, float) for k, v in errors.items()}, **kw)
    return dataclasses.replace(sc, name="lab_anaheim")
