"""Every shipped scenario gives the numbers it gave before: the golden files of tests/data/golden.

The files hold the variance histories of ``propagate``, the per-source
budgets and a seeded Monte Carlo ensemble, for both models
(``tests/data/golden/make_golden.py`` writes them). A restructuring changes
none of them by more than :data:`TOLERANCE` of each state's peak.

How the tolerance was chosen: every golden quantity of every shipped scenario
was computed under OpenBLAS's Haswell and Prescott kernels, each with one and
two BLAS threads, and the four compared pairwise. The largest difference,
:data:`KERNEL_SPREAD`, is the round-off that the order of BLAS's sums leaves;
:data:`TOLERANCE` stands 40 times above it, and a failure says how the
difference compares with it.
"""

from __future__ import annotations

import importlib.util
import pathlib

import numpy as np
import pytest

HERE = pathlib.Path(__file__).resolve().parent
GOLDEN = HERE / "data" / "golden"
#: Shipped scenarios without golden files, each with the reason (golden files hold covariance runs).
DIRECT_SIMULATION = {
    name: "direct-simulation scenarios: checked in tests/test_vibration.py"
    for name in ["vibration_baseline"] + [f"vibration_case_{i}" for i in range(1, 9)]
}
DIRECT_SIMULATION.update(
    {
        name: "direct-simulation scenarios of §2.2 and §2.4: checked in tests/test_mcsp_outputs.py"
        for name in [f"mesg_study_{k}" for k in ("perfect", "nominal", "calibration_only", "reduced_preload")]
        + [f"high_roll_{t}_{k}" for t in ("4", "4a") for k in ("perfect", "nominal")]
    }
)
DIRECT_SIMULATION.update(
    {
        name: "direct-simulation scenarios with the report's deterministic sample inputs: benchmarks/report_readings.py"
        for name in [f"report_mesg_{k}" for k in ("nominal", "calibration_only", "reduced_preload")]
        + ["report_high_roll_4a_nominal", "report_vibration_case_7", "report_vibration_case_8"]
    }
)
#: Shipped scenarios that start from their alignment (errors.initial: from_alignment), which Monte Carlo
#: refuses: their alignment and propagate are checked in tests/test_alignment.py.
ALIGNMENT_HANDOFF = {"lab_alignment": "starts from its alignment: checked in tests/test_alignment.py"}
#: Shipped filter-design scenarios (micron-cov filter): checked in tests/test_filter_design.py.
FILTER_DESIGN = {"lab_filter_design": "a filter-design scenario: checked in tests/test_filter_design.py"}
SHIPPED = sorted(
    p.stem
    for p in (HERE.parent / "scenarios").glob("*.yaml")
    if p.stem not in {**DIRECT_SIMULATION, **ALIGNMENT_HANDOFF, **FILTER_DESIGN}
)
#: Shipped moving-vehicle scenarios without golden files yet, each with the reason (none now: the
#: exact model's propagate, budget and Monte Carlo along every shipped motion are held, over the
#: span ``make_golden.MOVING_SPANS`` gives).
MOVING = {}
SCENARIOS = [name for name in SHIPPED if name not in MOVING]
#: Largest difference between OpenBLAS kernels (Haswell, Prescott) and thread counts (1, 2) seen
#: in any golden quantity, as a fraction of each state's peak [-] (flight_4h's final covariance;
#: its variances 1.9e-13, budgets 1.8e-13, Monte Carlo RMS 7.8e-14).
KERNEL_SPREAD = 2.4e-13
#: Largest difference accepted, as a fraction of each state's peak over the run [-].
TOLERANCE = 1e-11


def _maker():
    spec = importlib.util.spec_from_file_location("make_golden", GOLDEN / "make_golden.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _worst(new, old, peak_variance=None):
    """Largest ``|new − old|`` relative to each state's peak, and the column where it is [-].

    A history (time first, state last) is held to each column's peak; a covariance ``P_ij`` to
    ``√(peak_i peak_j)``, the peaks of the two states' variances over the run.
    """
    if peak_variance is None:
        axis = tuple(range(old.ndim - 1))
        peak = np.max(np.abs(old), axis=axis)
        err = np.max(np.abs(new - old), axis=axis)
    else:
        peak = np.sqrt(np.outer(peak_variance, peak_variance))
        err = np.abs(new - old)
    rel = np.where(peak > 0, err / np.where(peak > 0, peak, 1.0), err)
    where = np.unravel_index(int(np.argmax(rel)), rel.shape)
    return float(rel[where]), where


def _verdict(key, worst, where):
    """What a golden difference means, in one message."""
    if worst <= 10 * KERNEL_SPREAD:
        meaning = "within what other BLAS kernels and thread counts produce"
    else:
        meaning = (
            f"{worst / KERNEL_SPREAD:.0f}× the {KERNEL_SPREAD:.1e} that other BLAS kernels and thread counts "
            "produce: a change of numbers, not round-off (regenerate with make_golden.py only when it is "
            "intended and explained)"
        )
    return (
        f"{key} at index {tuple(int(i) for i in where)}: {worst:.2e} of the state's peak > {TOLERANCE:.0e}; {meaning}"
    )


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
        with np.load(GOLDEN / f"{name}.npz") as old:  # closed: a file left to the collector warns later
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
    with np.load(GOLDEN / f"{name}.npz") as npz:  # read whole and closed: no file left to the collector
        old = {key: npz[key] for key in npz.files}
    new = _maker().results(HERE.parent / "scenarios" / f"{name}.yaml")
    assert sorted(new) == sorted(old)
    for key in old:
        if key.endswith("/times"):
            np.testing.assert_array_equal(new[key], old[key])
            continue
        assert new[key].shape == old[key].shape, key
        peak = (
            np.max(old[key.replace("final_covariance", "variance")], axis=0)
            if key.endswith("/final_covariance")
            else None
        )
        worst, where = _worst(new[key], old[key], peak)
        assert worst <= TOLERANCE, _verdict(key, worst, where)


def test_a_golden_difference_is_explained():
    """The message names the quantity, the size against the tolerance, and what other machines produce."""
    old = np.array([[1.0, 2.0], [3.0, 4.0]])
    worst, where = _worst(old * (1 + np.array([[0.0, 0.0], [0.0, 5e-9]])), old)
    assert worst == pytest.approx(5e-9) and where == (1,)
    message = _verdict("exact/variance", worst, where)
    assert "exact/variance at index (1,): 5.00e-09 of the state's peak > 1e-11" in message
    assert "a change of numbers" in message
    assert "within what other BLAS kernels" in _verdict("exact/variance", 2 * KERNEL_SPREAD, (0,))
    cov = np.array([[4.0, 1e-3], [1e-3, 1e-6]])
    bumped = cov + np.array([[0.0, 2e-14], [2e-14, 0.0]])
    assert _worst(bumped, cov, np.array([4.0, 1e-6]))[0] == pytest.approx(2e-14 / 2e-3)
