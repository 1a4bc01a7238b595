"""The one engine: the run plan, the walk and its consumers, transitions, long runs, time tolerances."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from lab import lab_scenario

from micron_cov import ScenarioError
from micron_cov.analysis import montecarlo as mcm
from micron_cov.analysis.budget import error_budget
from micron_cov.analysis.montecarlo import StepCache, monte_carlo
from micron_cov.analysis.propagate import FactoredConsumer, propagate
from micron_cov.engine.factored import doubling_m, power_and_noise
from micron_cov.engine.plan import CHUNK, Stretch, build_plan, output_grid, stretches, time_tolerance
from micron_cov.engine.runner import Run, walk
from micron_cov.frames import euler_to_dcm
from micron_cov.states import N_NAV
from micron_cov.validation.direct import propagate_direct

TURN = euler_to_dcm(0.0, 0.0, np.radians(90.0))
BACK = euler_to_dcm(0.1, -0.2, np.radians(30.0))


def lab(output_step=None, **kw):
    """The lab scenario, optionally with an output step [s]."""
    return dataclasses.replace(lab_scenario(**kw), output_step=output_step)


def with_events(sc, *times):
    """The scenario with attitude events at ``times`` [s] (alternating attitudes)."""
    return lab(
        sc.output_step,
        duration=sc.duration,
        step=sc.step,
        events=[(t, TURN if i % 2 == 0 else BACK) for i, t in enumerate(times)],
    )


def rel_to_peak(a, b):
    """Largest |a − b| over each column's peak |b| [-]."""
    peak = np.max(np.abs(b), axis=0)
    return float(np.max(np.abs(a - b)[:, peak > 0] / peak[peak > 0]))


class Recorder:
    """A consumer that only notes what the walk hands it."""

    def __init__(self, coarse):
        self.coarse = coarse
        self.times, self.segments, self.events, self.fine_steps = [0.0], [], [], 0

    def begin_segment(self, segment, transitions):
        self.segments.append(segment.index)

    def advance(self, stretch):
        self.times += list(stretch.ends[stretch.record])
        self.fine_steps += stretch.fine_steps

    def event(self, segment, t_x, t_r):
        self.events.append(segment.t1)

    def record(self, t):
        self.times.append(t)


# --- the plan -----------------------------------------------------------------------------


def test_plan_segments_runs_and_records_at_events():
    sc = with_events(lab(600.0, duration=6 * 3600.0), 3600.0, 2 * 3600.0 + 30.0)
    plan = build_plan(sc)
    grid = output_grid(sc)
    assert [(s.t0, s.t1) for s in plan] == [(0.0, 3600.0), (3600.0, 7230.0), (7230.0, 6 * 3600.0)]
    assert [s.record_event for s in plan[:2]] == [True, False]  # 1 hr is an output time, 2 hr 30 s is not
    assert plan[-1].next_C_ML is None and np.array_equal(plan[1].next_C_ML, BACK)
    # the second segment: 60 s steps to 2 hr, one step of 30 s to the event
    assert [(r.dt, r.count) for r in plan[1].runs] == [(60.0, 60), (30.0, 1)]
    # the third: 30 s to the next step time, then 60 s steps
    assert [(r.dt, r.count) for r in plan[2].runs] == [(30.0, 1), (60.0, 239)]
    for seg in plan:
        ends = np.concatenate([r.ends for r in seg.runs])
        assert ends[-1] == seg.t1 and np.all(np.diff(ends) > 0)
        last = seg.runs[-1].record[-1]
        assert last == (seg.next_C_ML is None)  # the row at an event is recorded after the remap
    recorded = sum(int(np.count_nonzero(r.record)) for s in plan for r in s.runs) + sum(s.record_event for s in plan)
    assert recorded == grid.size - 1


def test_output_grid_is_the_scenarios_output_times():
    for kw in (
        {},
        {"output_step": 600.0},
        {"duration": 12 * 3600.0 + 17.0, "output_step": 3600.0},
        {"duration": 7.3, "step": 0.1, "output_step": 0.3},
    ):
        sc = lab(**kw)
        np.testing.assert_array_equal(output_grid(sc), sc.output_times())


def test_stretches_stop_at_snapshots_and_every_chunk():
    sc = lab_scenario(duration=5000 * 60.0)
    run = Run(sc)
    (step_run,) = run.plan[0].runs
    snaps = (600.0, 3000.0 * 60.0)
    fine = list(stretches(step_run, snaps, run.tol))
    assert [s.count for s in fine] == [10, CHUNK - 10, 3000 - CHUNK, 2 * CHUNK - 3000, 5000 - 2 * CHUNK]
    assert [s.t_end for s in fine if s.snapshot] == list(snaps)
    assert sum(s.count for s in fine) == step_run.count
    assert all(s.substeps == 1 for s in fine)


def test_coarse_stretches_join_the_steps_between_output_times():
    sc = lab(600.0, duration=2 * 3600.0 + 90.0)
    run = Run(sc)
    parts = [s for r in run.plan[0].runs for s in stretches(r, (), run.tol, coarse=True)]
    assert [(s.substeps, s.count, s.dt) for s in parts] == [(10, 12, 60.0), (1, 1, 60.0), (1, 1, 30.0)]
    assert sum(s.fine_steps for s in parts) == sc.n_steps
    np.testing.assert_array_equal(parts[0].ends, np.arange(1, 13) * 600.0)


# --- the walk -------------------------------------------------------------------------------


@pytest.mark.parametrize("coarse", [False, True])
def test_a_consumer_sees_every_output_time_exactly_once(coarse):
    sc = with_events(lab(600.0, duration=4 * 3600.0), 3600.0, 5430.0, 7200.0 + 1e-9)
    run = Run(sc)
    seen = Recorder(coarse)
    n_steps = walk(run, seen, snapshots=(1800.0, 7200.0))
    np.testing.assert_array_equal(np.array(seen.times), run.grid)
    assert seen.segments == [0, 1, 2, 3]
    assert seen.events == [3600.0, 5430.0, 7200.0]  # the last one moved onto its step time
    assert seen.fine_steps == n_steps == 240 + 1


def test_factored_consumer_snapshots_match_the_run():
    sc = with_events(lab(1200.0, duration=3 * 3600.0), 3600.0)
    res = propagate(sc, snapshots=[0.0, 3600.0, 6000.0, 3 * 3600.0])
    assert sorted(res.snapshots) == [0.0, 3600.0, 6000.0, 10800.0]
    for t, p in res.snapshots.items():
        np.testing.assert_allclose(np.diag(p), res.variance[int(np.searchsorted(res.times, t))], rtol=1e-12, atol=0.0)
    assert isinstance(FactoredConsumer(Run(sc)).coarse, bool)


# --- transitions ----------------------------------------------------------------------------


def test_a_stretch_pushed_by_doubling_equals_step_by_step():
    sc = lab(1800.0, duration=6 * 3600.0)
    run = Run(sc)
    seg = run.plan[0]
    tr = run.transitions(seg)
    (stretch,) = list(stretches(seg.runs[0], (), run.tol, coarse=True))
    assert stretch.substeps == 30 and stretch.count == 12
    psi0 = run.model.initial_map(sc.C_ML, 0.0)
    groups, psi = tr.push(stretch, psi0.copy(), np.ones(psi0.shape[1], bool))
    phi = tr.step(60.0).phi
    ref, stack = psi0.copy(), []
    for j in range(stretch.fine_steps):
        ref = phi @ ref
        if (j + 1) % 30 == 0:
            stack.append(ref.copy())
    stack = np.array(stack).transpose(1, 0, 2)  # (n, 12, c)
    scale = np.max(np.abs(stack), axis=1, keepdims=True)
    scale[scale == 0] = 1.0
    for rows, cols, part in groups:
        assert np.max(np.abs(part - stack[np.ix_(rows, np.arange(12), cols)]) / scale[np.ix_(rows, [0], cols)]) < 1e-12
    assert np.max(np.abs(psi - ref) / scale[:, 0]) < 1e-12


@pytest.mark.parametrize("steps", [1, 2, 37, 3600])
def test_power_and_noise_equal_l_steps(steps):
    sc = lab_scenario()
    run = Run(sc)
    fine = run.transitions(run.plan[0]).step(1.0)
    phi_l, q_l = power_and_noise(fine.phi_s, fine.q_s, steps)
    phi, q = np.eye(fine.phi_s.shape[0]), np.zeros_like(fine.q_s)
    for _ in range(steps):
        phi, q = fine.phi_s @ phi, fine.phi_s @ q @ fine.phi_s.T + fine.q_s
    d = np.sqrt(np.diag(q))
    keep = d > 0
    assert np.max(np.abs(phi_l - phi)) < 1e-12 * max(1.0, np.max(np.abs(phi)))
    assert np.max(np.abs(q_l - q)[np.ix_(keep, keep)] / np.outer(d[keep], d[keep])) < 1e-11
    np.testing.assert_array_equal(q_l, q_l.T)
    # the coarse M step equals L fine M steps
    m0 = np.diag(np.linspace(1.0, 2.0, phi.shape[0]))
    coarse = doubling_m(phi_l, q_l, m0, 3)[-1]
    fine_m = doubling_m(fine.phi_s, fine.q_s, m0, 3 * steps)[-1]
    dm = np.sqrt(np.diag(fine_m))
    assert np.max(np.abs(coarse - fine_m) / np.outer(dm, dm)) < 1e-10


def test_budget_and_direct_walk_coarse_and_fine_alike():
    sc = with_events(lab(900.0, duration=4 * 3600.0), 5400.0)
    res = propagate(sc)
    budget = error_budget(sc)
    assert rel_to_peak(budget.total, res.variance[:, :N_NAV]) < 1e-10
    assert rel_to_peak(propagate_direct(sc).variance[:, :N_NAV], res.variance[:, :N_NAV]) < 1e-9


# --- long runs ------------------------------------------------------------------------------


@pytest.mark.slow
def test_thirty_days_at_one_second_agrees_with_sixty_second_steps():
    day = 86400.0
    fine = lab(3600.0, duration=30 * day, step=1.0)
    coarse = lab(3600.0, duration=30 * day, step=60.0)
    a, b = propagate(fine), propagate(coarse)
    assert a.diagnostics["n_steps"] == 30 * 86400
    np.testing.assert_array_equal(a.times, b.times)
    assert rel_to_peak(a.rms[:, :N_NAV], b.rms[:, :N_NAV]) < 1e-9
    assert a.diagnostics["min_scaled_eigenvalue"] > -1e-12
    assert a.diagnostics["symmetry_error"] < 1e-12
    # the work is proportional to the output rows: every stretch joins 3600 steps
    run, seen = Run(fine), Recorder(True)
    walk(run, seen)
    parts = [s for seg in run.plan for r in seg.runs for s in stretches(r, (), run.tol, coarse=True)]
    assert sum(s.count for s in parts) == 720 and {s.substeps for s in parts} == {3600}


def test_monte_carlo_keeps_at_most_a_chunk_of_per_step_transitions():
    sc = lab_scenario(duration=3 * 3600.0, step=4.0, model="exact")
    run = Run(sc, "exact")
    assert not run.model.time_invariant and sc.n_steps > CHUNK
    cache = StepCache(np.arange(len(run.model.states)))
    seg = run.plan[0]
    tr = run.transitions(seg)
    for part in stretches(seg.runs[0], (), run.tol):
        assert len(list(cache.steps(tr, part))) == part.count
    assert cache.kept_steps <= CHUNK


def test_monte_carlo_is_bit_identical_when_transitions_are_formed_again(monkeypatch):
    """Two chunks of samples over a time-varying run longer than the kept transitions: the same numbers."""
    sc = with_events(lab(None, duration=2 * 3600.0, step=30.0, model="exact"), 3600.0)
    monkeypatch.setattr(mcm, "BLOCK", 10)
    kept = monte_carlo(sc, 20, seed=3, chunk=10)
    monkeypatch.setattr(mcm, "CHUNK", 16)
    formed_again = monte_carlo(sc, 20, seed=3, chunk=10)
    one_chunk = monte_carlo(sc, 20, seed=3, chunk=20)
    np.testing.assert_array_equal(formed_again.rms, kept.rms)
    np.testing.assert_array_equal(formed_again.mean, kept.mean)
    np.testing.assert_array_equal(one_chunk.rms, kept.rms)
    assert kept.n_steps == 240


# --- time tolerances ------------------------------------------------------------------------


@pytest.mark.parametrize("step", [1e-9, 1e-10, 3e-13])
def test_steps_of_a_nanosecond_and_less_work(step):
    sc = lab_scenario(duration=1000 * step, step=step)
    res = propagate(sc)
    assert res.times.size == 1001 and res.diagnostics["n_steps"] == 1000
    assert rel_to_peak(propagate_direct(sc).variance, res.variance) < 1e-9
    assert rel_to_peak(res.variance[-1:], res.variance[:1]) < 1e-6  # a microsecond changes nothing much


def test_an_event_within_the_tolerance_of_a_step_time_is_at_that_step_time():
    base = lab_scenario(duration=2 * 3600.0)
    tol = time_tolerance(base.step, base.duration)
    exact = propagate(with_events(base, 3600.0))
    for t in (3600.0 + 0.5 * tol, 3600.0 - 0.5 * tol):
        res = propagate(with_events(base, t))
        np.testing.assert_array_equal(res.variance, exact.variance)


@pytest.mark.parametrize("where", ["start", "end"])
def test_an_event_within_the_tolerance_of_the_start_or_the_end_is_refused(where):
    base = lab_scenario(duration=3600.0)
    tol = time_tolerance(base.step, base.duration)
    t = 0.5 * tol if where == "start" else base.duration - 0.5 * tol
    sc = with_events(base, 1800.0, t) if where == "end" else with_events(base, t, 1800.0)
    with pytest.raises(ScenarioError, match=r"events\[(0|1)\]\.at") as info:
        propagate(sc)
    assert info.value.args and (f"events[{1 if where == 'end' else 0}].at" in str(info.value))


def test_two_events_within_the_tolerance_are_refused():
    base = lab_scenario(duration=3600.0)
    tol = time_tolerance(base.step, base.duration)
    with pytest.raises(ScenarioError, match=r"events\[1\]\.at"):
        propagate(with_events(base, 1000.0, 1000.0 + 0.5 * tol))


def test_stretch_times_its_fine_steps_from_the_run_start():
    part = Stretch(10.0 + 5 * 0.1, 0.1, 1, np.array([10.6, 10.7]), np.array([True, False]), False, 10.0, 5)
    assert part.step_start(1) == 10.0 + 6 * 0.1 and part.t_end == 10.7
