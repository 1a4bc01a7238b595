"""Every shipped scenario gives the numbers it gave before: the golden files of tests/data/golden.

The files hold the variance histories of ``propagate``, the per-source
budgets and a seeded Monte Carlo ensemble, for both models
(``tests/data/golden/make_golden.py`` writes them). A restructuring changes
none of them by more than 1e-12 of each state's peak.
"""

from __future__ import annotations

import importlib.util
import pathlib

import numpy as np
import pytest

HERE = pathlib.Path(__file__).resolve().parent
GOLDEN = HERE / "data" / "golden"
SHIPPED = sorted(p.stem for p in (HERE.parent / "scenarios").glob("*.yaml"))
#: Shipped moving-vehicle scenarios without golden files yet, each with the reason. Their golden
#: files are written once the exact model runs along a trajectory; until then they are held by
#: tests/test_trajectory_scenario.py (they load, and micron45 refuses them).
MOVING = {
    "turn_5min": "moving vehicle: golden file once the exact model runs along a trajectory",
    "trajectory_4": "moving vehicle: golden file once the exact model runs along a trajectory",
    "trajectory_4a": "moving vehicle: golden file once the exact model runs along a trajectory",
    "scorsby_lab": "table motion: golden file once the exact model runs along a trajectory",
    "yaw_rate_lab": "table motion: golden file once the exact model runs along a trajectory",
    "van_triangle": "moving vehicle: golden file once the exact model runs along a trajectory",
    "flight_4h": "moving vehicle: golden file once the exact model runs along a trajectory",
}
SCENARIOS = [name for name in SHIPPED if name not in MOVING]
#: Largest difference accepted, as a fraction of each state's peak over the run [-].
TOLERANCE = 1e-12


def _maker():
    spec = importlib.util.spec_from_file_location("make_golden", GOLDEN / "make_golden.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _worst(new, old):
    """Largest ``|new − old|`` relative to the peak of each column [-]."""
    axis = tuple(range(old.ndim - 1))
    peak = np.max(np.abs(old), axis=axis)
    err = np.max(np.abs(new - old), axis=axis)
    scale = np.where(peak > 0, peak, 1.0)
    return float(np.max(np.where(peak > 0, err / scale, err)))


def test_every_shipped_scenario_has_a_golden_file():
    assert SCENARIOS, "no shipped scenarios found"
    assert sorted(p.stem for p in GOLDEN.glob("*.npz")) == SCENARIOS


def test_every_shipped_scenario_is_golden_or_listed_as_moving():
    golden = {p.stem for p in GOLDEN.glob("*.npz")}
    assert set(MOVING) <= set(SHIPPED), "MOVING names a scenario that is not shipped"
    assert not set(MOVING) & golden, "a scenario in MOVING has a golden file: remove it from MOVING"
    assert all(reason.strip() for reason in MOVING.values())
    assert sorted(golden | set(MOVING)) == SHIPPED


@pytest.mark.parametrize("name", SCENARIOS)
def test_results_unchanged(name):
    old = np.load(GOLDEN / f"{name}.npz")
    new = _maker().results(HERE.parent / "scenarios" / f"{name}.yaml")
    assert sorted(new) == sorted(old.files)
    for key in old.files:
        if key.endswith("/times"):
            np.testing.assert_array_equal(new[key], old[key])
            continue
        assert new[key].shape == old[key].shape, key
        assert _worst(new[key], old[key]) <= TOLERANCE, key
