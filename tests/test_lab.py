"""The tests' lab builder (tests/lab.py) and the shipped lab scenario file are the same case.

Every field of the Scenario that reaches a model is compared, so a number changed in
``scenarios/lab_anaheim.yaml``, ``models/mesg_nominal.yaml`` or ``tests/lab.py`` alone, or
a new Scenario field that the builder does not set, fails here.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from lab import lab_scenario
from micron_cov import load_scenario
from micron_cov import sources as src
from micron_cov.io.scenario import Scenario

LAB_FILE = Path(__file__).resolve().parents[1] / "scenarios" / "lab_anaheim.yaml"
#: Fields that say where a scenario came from, not what it is.
BOOKKEEPING = {"notes", "document", "source"}
#: Unit conversions of the file ("0.1 deg/hr/g", "33.835 deg") against SI products in Python: round-off only.
RTOL = 4e-16


@pytest.fixture(scope="module")
def pair():
    return lab_scenario(), load_scenario(LAB_FILE)


def _close(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and np.allclose(a, b, rtol=RTOL, atol=0.0)


def test_every_error_sigma_agrees(pair):
    built, loaded = pair
    assert set(built.errors) == set(loaded.errors) == {b.key for b in src.BLOCKS}
    for key in built.errors:
        assert _close(built.errors[key], loaded.errors[key]), f"{key}: {built.errors[key]} vs {loaded.errors[key]}"
    assert all(np.any(v > 0) for k, v in loaded.errors.items()), "the lab case has every source"


def test_correlation_times_and_mass_unbalance_agree(pair):
    built, loaded = pair
    assert set(built.correlation_times) == set(loaded.correlation_times)
    for key in built.correlation_times:
        assert _close(built.correlation_times[key], loaded.correlation_times[key]), key
    assert _close(built.mass_unbalance_coefficient, loaded.mass_unbalance_coefficient)
    assert loaded.mass_unbalance_coefficient > 0


def test_site_attitude_rsas_and_time_agree(pair):
    built, loaded = pair
    assert _close(built.latitude, loaded.latitude)
    assert _close(built.C_ML, loaded.C_ML)
    assert _close(built.gamma1, loaded.gamma1) and _close(built.gamma2, loaded.gamma2)
    assert (built.duration, built.step, built.output_step) == (loaded.duration, loaded.step, loaded.output_step)
    assert (built.tau_vertical, built.zeta) == (loaded.tau_vertical, loaded.zeta)
    assert built.constants == loaded.constants


def test_every_other_field_agrees(pair):
    """Name, model, events, output units and any field added to Scenario later."""
    built, loaded = pair
    compared = {"errors", "correlation_times", "mass_unbalance_coefficient", "latitude", "C_ML", "gamma1",
                "gamma2", "duration", "step", "output_step", "tau_vertical", "zeta", "constants"}
    for f in dataclasses.fields(Scenario):
        if f.name in BOOKKEEPING | compared:
            continue
        a, b = getattr(built, f.name), getattr(loaded, f.name)
        if isinstance(a, np.ndarray):
            assert _close(a, b), f.name
        else:
            assert a == b, f"{f.name}: {a!r} vs {b!r}"


def test_the_comparison_sees_a_change():
    """One σ off by one part in 10¹⁵ more than round-off is a disagreement."""
    built = lab_scenario()
    errors = dict(built.errors, **{"altimeter.bias": built.errors["altimeter.bias"] * (1 + 1e-14)})
    assert not _close(dataclasses.replace(built, errors=errors).errors["altimeter.bias"],
                      load_scenario(LAB_FILE).errors["altimeter.bias"])
