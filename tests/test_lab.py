"""The tests' lab case (tests/lab.py): the shipped file, and overrides that reach the right field.

``scenarios/lab_anaheim.yaml`` is the one definition of the laboratory case; its
numbers are held by the golden files (tests/test_golden.py). Here: the file is
the §3.3.3 geometry with every error source present, and every override of
:func:`lab.lab_scenario` changes its own field and nothing else.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from lab import LAB_ERRORS, lab_document, lab_loaded, lab_scenario

from micron_cov import sources as src
from micron_cov.scenario.loader import scenario_from_dict
from micron_cov.scenario.spec import Scenario
from micron_cov.units import DEG_PER_HR, FT


def test_the_file_is_the_section_3_3_3_case():
    lab = lab_loaded()
    assert lab.name == "lab_anaheim" and lab.model == "micron45"
    assert lab.latitude == pytest.approx(np.radians(33.835), rel=1e-15)
    assert np.array_equal(lab.gamma1, [0, 0, -1]) and np.array_equal(lab.gamma2, [1, 0, 0])  # up, north
    assert np.allclose(lab.C_ML.T @ lab.C_ML, np.eye(3), rtol=0, atol=1e-15)
    assert np.allclose(
        lab.C_ML, [[0.816, -0.408, -0.408], [0, -0.707, 0.707], [-0.577, -0.577, -0.577]], rtol=0, atol=2e-3
    )  # Eq. (3.3-8) as printed, orthonormalised
    assert (lab.duration, lab.step) == (12 * 3600.0, 60.0)
    assert set(lab.errors) == {b.key for b in src.BLOCKS}
    report = {b.key for b in src.BLOCKS if b.group != "imu_noise"}  # the IMU noise: lab_anaheim_imu_noise.yaml
    assert all(np.all(v > 0) for k, v in lab.errors.items() if k in report), (
        "the lab case has every source on every axis"
    )


def test_the_document_loads_to_the_same_scenario():
    again = scenario_from_dict(lab_document())
    for f in dataclasses.fields(Scenario):
        if f.name in ("notes", "document", "source"):
            continue
        a, b = getattr(again, f.name), getattr(lab_loaded(), f.name)
        if isinstance(a, dict):
            assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a), f.name
        else:
            assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b, f.name


OVERRIDES = {
    "duration": (3600.0, lambda s: s.duration == 3600.0),
    "step": (10.0, lambda s: s.step == 10.0),
    "latitude": (0.5, lambda s: s.latitude == 0.5),
    "model": ("exact", lambda s: s.model == "exact"),
    "C_ML": (np.eye(3), lambda s: np.array_equal(s.C_ML, np.eye(3))),
    "gamma2": ((0, 2, 0), lambda s: np.array_equal(s.gamma2, [0, 1, 0])),
    "tau_drift": (7200.0, lambda s: np.array_equal(s.correlation_times["random_drift"], [7200.0] * 3)),
    "tau_acc": (60.0, lambda s: np.array_equal(s.correlation_times["accelerometer.random"], [60.0] * 3)),
    "events": (((100.0, np.eye(3)),), lambda s: len(s.events) == 1 and s.events[0].time == 100.0),
    "mass_unbalance_coefficient": (0.0, lambda s: s.mass_unbalance_coefficient == 0.0),
}


@pytest.mark.parametrize("name", sorted(OVERRIDES))
def test_an_override_changes_its_field_only(name):
    value, holds = OVERRIDES[name]
    changed, lab = lab_scenario(**{name: value}), lab_loaded()
    assert holds(changed) and not holds(lab)
    touched = {"tau_drift": "correlation_times", "tau_acc": "correlation_times"}.get(name, name)
    for f in dataclasses.fields(Scenario):
        if f.name in (touched, "notes", "document", "source"):
            continue
        a, b = getattr(changed, f.name), getattr(lab, f.name)
        if isinstance(a, dict):
            assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a), f.name
        else:
            assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b, f.name


def test_errors_override_sets_the_given_blocks_and_zeroes_the_rest():
    s = lab_scenario(errors={"altimeter.bias": 25 * FT, "mesg1.bias_drift": 0.02 * DEG_PER_HR})
    assert np.array_equal(s.errors["altimeter.bias"], [25 * FT])
    assert np.array_equal(s.errors["mesg1.bias_drift"], [0.02 * DEG_PER_HR] * 3)
    assert all(not np.any(v) for k, v in s.errors.items() if k not in ("altimeter.bias", "mesg1.bias_drift"))
    assert all(np.array_equal(LAB_ERRORS[k], v) for k, v in lab_loaded().errors.items())  # the file is untouched
    with pytest.raises(KeyError, match="altimeter.bais"):
        lab_scenario(errors={"altimeter.bais": 1.0})
