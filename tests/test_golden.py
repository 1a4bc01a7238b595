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
#: Shipped scenarios without golden files, each with the reason (golden files hold covariance runs).
DIRECT_SIMULATION = {name: "direct-simulation scenarios: checked in tests/test_vibration.py"
                     for name in ["vibration_baseline"] + [f"vibration_case_{i}" for i in range(1, 9)]}
DIRECT_SIMULATION.update({name: "direct-simulation scenarios of §2.2 and §2.4: checked in tests/test_mcsp_outputs.py"
                          for name in [f"mesg_study_{k}" for k in ("perfect", "nominal", "calibration_only",
                                                                   "reduced_preload")]
                          + [f"high_roll_{t}_{k}" for t in ("4", "4a") for k in ("perfect", "nominal")]})
#: Shipped scenarios that start from their alignment (errors.initial: from_alignment), which Monte Carlo
#: refuses: their alignment and propagate are checked in tests/test_alignment.py.
ALIGNMENT_HANDOFF = {"lab_alignment": "starts from its alignment: checked in tests/test_alignment.py"}
#: Shipped filter-design scenarios (micron-cov filter): checked in tests/test_filter_design.py.
FILTER_DESIGN = {"lab_filter_design": "a filter-design scenario: checked in tests/test_filter_design.py"}
SHIPPED = sorted(p.stem for p in (HERE.parent / "scenarios").glob("*.yaml")
                 if p.stem not in {**DIRECT_SIMULATION, **ALIGNMENT_HANDOFF, **FILTER_DESIGN})
#: Shipped moving-vehicle scenarios without golden files yet, each with the reason (none now: the
#: exact model's propagate, budget and Monte Carlo along every shipped motion are held, over the
#: span ``make_golden.MOVING_SPANS`` gives).
MOVING = {}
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
    assert not MOVING, "every shipped scenario, moving ones included, has a golden file"
    assert sorted(p.stem for p in GOLDEN.glob("*.npz")) == SHIPPED


@pytest.mark.slow
def test_moving_golden_files_hold_the_exact_model_over_their_span():
    """micron45 refuses a trajectory: a moving scenario's file holds the exact model only, up to its span."""
    maker = _maker()
    assert set(maker.MOVING_SPANS) == {n for n in SHIPPED if maker.load(HERE.parent / "scenarios" / f"{n}.yaml").moving}
    for name in maker.MOVING_SPANS:
        old = np.load(GOLDEN / f"{name}.npz")
        assert {k.split("/")[0] for k in old.files} == {"exact"}, name
        scenario = maker.load(HERE.parent / "scenarios" / f"{name}.yaml")
        assert old["exact/times"][-1] == scenario.duration, name


def test_every_shipped_scenario_is_golden_or_listed_as_moving():
    golden = {p.stem for p in GOLDEN.glob("*.npz")}
    assert set(MOVING) <= set(SHIPPED), "MOVING names a scenario that is not shipped"
    assert not set(MOVING) & golden, "a scenario in MOVING has a golden file: remove it from MOVING"
    assert all(reason.strip() for reason in MOVING.values())
    assert sorted(golden | set(MOVING)) == SHIPPED


#: Moving scenarios held in the full suite only (each takes 0.5-3 s to recompute; the fast lane keeps
#: trajectory_4a, the 200 deg/s rolls, and every stationary scenario).
LONG = ("scorsby_lab", "yaw_rate_lab", "van_triangle", "flight_4h", "van_triangle_aided", "trajectory_4", "turn_5min")


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in LONG else n for n in SCENARIOS])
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
