"""Properties of the figures a reviewer reads: bands, legends, ticks, titles, bins and update marks."""

from __future__ import annotations

import numpy as np
import pytest
from lab import lab_scenario

from micron_cov.output.plots import pyplot  # matplotlib is a dependency: no skip without it


@pytest.fixture
def close_all():
    yield
    pyplot().close("all")


def _states():
    from lab import lab_loaded

    from micron_cov.states import nav_states

    return nav_states(lab_loaded().output_units)


def test_an_ensemble_figure_draws_the_sampling_band_around_sigma(close_all):
    from micron_cov.output.plots import ensemble_figure

    times = np.linspace(0.0, 300.0, 11)
    sigma = np.outer(np.linspace(1.0, 2.0, 11), np.arange(1, 10)) * 1e-5
    band = (0.7 * sigma, 1.3 * sigma, 0.99)
    fig = ensemble_figure(times, sigma, _states(), "ens", sigma=sigma, trials=20, band=band)
    from micron_cov.units import display_factor

    for j, (ax, state) in enumerate(zip(fig.axes[:9], _states())):
        fills = [c for c in ax.collections if c.get_label().startswith("99% sampling band")]
        assert len(fills) == 1
        top = fills[0].get_paths()[0].vertices[:, 1].max()
        assert top == pytest.approx(1.3 * sigma[:, j].max() / display_factor(state.unit))


def test_offsets_become_a_multiplier_in_the_axis_label(close_all):
    from micron_cov.output.plots.layout import readable_ticks

    plt = pyplot()
    fig, (small, plain) = plt.subplots(1, 2)
    small.plot([0, 1], [0, 3e-6])
    small.set_ylabel("nm")
    readable_ticks(small.yaxis)
    plain.plot([0, 1], [0, 0.03])
    plain.set_ylabel("nm")
    readable_ticks(plain.yaxis)
    fig.canvas.draw()
    for ax in (small, plain):
        assert ax.yaxis.get_offset_text().get_text() == ""
    assert small.get_ylabel() == "10⁻⁶ nm"
    assert plain.get_ylabel() == "nm"  # 0.01 … 0.03 read as they are
    labels = [t.get_text() for t in plain.get_yticklabels()]
    assert "0.03" in labels or "0.030" in labels


def test_log_ticks_are_plain_numbers(close_all):
    from micron_cov.output.plots.layout import readable_log_ticks

    plt = pyplot()
    fig, ax = plt.subplots()
    ax.semilogy([0, 1], [2.6, 60.0])
    readable_log_ticks(ax.yaxis)
    fig.canvas.draw()
    texts = [t.get_text() for t in ax.get_yticklabels() + ax.get_yticklabels(minor=True) if t.get_text()]
    assert texts and not any("10^" in t or "times" in t or "×" in t for t in texts)
    assert "10" in texts and "50" in texts


def test_dense_updates_are_one_density_strip_per_panel(close_all):
    from types import SimpleNamespace

    from micron_cov.output.plots.rms import UPDATE_LABEL, mark_updates

    plt = pyplot()
    fig, axes = plt.subplots(1, 3)
    updates = [SimpleNamespace(time=10.0 * k) for k in range(1, 1441)]
    assert mark_updates(axes, updates, 3600.0) == 1440
    for ax in axes:
        marks = [c for c in ax.collections]
        assert len(marks) == 1 and not ax.get_lines()
    labels = axes[0].get_legend_handles_labels()[1]
    assert labels == [f"{UPDATE_LABEL}s: 1440, every 10 s"]


def test_histogram_bins_follow_the_stated_rule():
    from micron_cov.analysis import evaluation as ev

    rng = np.random.default_rng(1)
    values = np.abs(rng.normal(size=2000))
    edges = ev.histogram_edges(values)
    expected = np.histogram_bin_edges(values, bins="auto", range=(0.0, values.max()))
    assert len(edges) == len(expected) and len(edges) - 1 > 20
    assert len(ev.histogram_edges(np.abs(rng.normal(size=10**6)))) - 1 == ev.MAX_BINS


def test_the_budget_histories_legend_is_outside_the_panels(close_all):
    from micron_cov.analysis.budget import error_budget
    from micron_cov.output.plots.budget import budget_histories_figure

    budget = error_budget(lab_scenario(duration=3600.0))
    fig = budget_histories_figure(budget)
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert all(ax.get_legend() is None for ax in panels)
    assert len(fig.legends) == 1
    fig.canvas.draw()
    box = fig.legends[0].get_window_extent()
    for ax in panels:
        assert not box.overlaps(ax.get_window_extent())
    assert "micron45" in fig.get_suptitle()


def test_every_rms_title_names_the_model(close_all):
    from micron_cov import propagate
    from micron_cov.output.plots.rms import rms_figure

    fig = rms_figure(propagate(lab_scenario(duration=3600.0)))
    assert "micron45" in fig.get_suptitle()
    assert all(ax.get_legend() is None for ax in fig.axes)  # the legend sits outside the panels


def test_trajectory_axes_state_their_units(close_all):
    from micron_cov.output.plots.trajectory import trajectory_figure
    from micron_cov.trajectory import Segment, StartState, Trajectory

    motion = Trajectory(StartState(latitude=0.6, longitude=0.2, speed=20.0, heading=0.0), [Segment(600.0)])
    fig = trajectory_figure(motion, title="van (micron45)")
    track, alt, speed, *_ = fig.axes
    assert track.get_ylabel() == "north of the start [km]"
    assert alt.get_ylabel() == "altitude [km]"  # the track's length unit
    assert speed.get_ylabel() == "speed [m/s]"


def _metrics(n, rng, group="lab, stationary"):
    from micron_cov.analysis import evaluation as ev
    from micron_cov.units import HR

    nm_hr, ft = 1852.0 / 3600.0, 0.3048
    return ev.RunMetrics(
        tuple(f"r{k}" for k in range(n)),
        ("lab_stationary",) * n,
        (group,) * n,
        np.abs(rng.normal(0.6, 0.3, n)) * nm_hr,
        np.zeros(n),
        np.abs(rng.normal(2.5, 1.0, (n, 2))) * ft,
        np.full(n, np.nan),
        np.full((n, 2), np.nan),
        np.full(n, np.nan),
        np.full(n, HR),
    )


def test_evaluate_against_draws_the_prediction_beside_the_runs(close_all):
    from micron_cov.analysis import evaluation as ev
    from micron_cov.output.evaluation_files import against_document, summary_document
    from micron_cov.output.plots.evaluation import evaluation_figure

    rng = np.random.default_rng(2)
    measured, predicted = _metrics(90, rng), _metrics(2000, rng, "predicted")
    document = summary_document(measured, ev.DEFAULT_TARGETS)
    document["against"] = against_document(measured, predicted, "out/predict")
    fig = evaluation_figure(document, predicted=ev.histogram_values(predicted), model="micron45")
    for ax in fig.axes:
        labels = [line.get_label() for line in ax.get_lines()]
        assert any(label.startswith("predicted, scaled to ") for label in labels)
        assert any(label.startswith("predicted median") or label.startswith("predicted 68 %") for label in labels)
    assert "micron45" in fig.get_suptitle()


def test_a_sweep_whose_errors_span_decades_is_drawn_on_a_log_axis(tmp_path, close_all, monkeypatch):
    """A first-order loop's 26 ft beside a second-order one's 0.0004 ft: a linear axis would show one
    curve at zero. Within a factor 100 the axis stays linear."""
    import matplotlib.figure

    from micron_cov.analysis.sweep import SweepPoint, parse_set
    from micron_cov.output.plots.sweep import plot_sweep

    scales = []
    monkeypatch.setattr(
        matplotlib.figure.Figure,
        "savefig",
        lambda fig, path, *a, **k: scales.append([ax.get_yscale() for ax in fig.axes if ax.get_ylabel()]),
    )
    settings = [
        parse_set("simulation.slf=16 Hz,32 Hz"),
        parse_set("simulation.mechanization.integration=euler,midpoint"),
    ]
    label = [s.label for s in settings]
    values = {
        ("16 Hz", "euler"): 7.9,
        ("32 Hz", "euler"): 3.9,
        ("16 Hz", "midpoint"): 1.2e-4,
        ("32 Hz", "midpoint"): 3e-5,
    }
    points = [
        SweepPoint({label[0]: f, label[1]: i}, {"dr_N": v, "dr_E": v / 2}, units={"dr_N": "ft", "dr_E": "ft"})
        for (f, i), v in values.items()
    ]
    plot_sweep(tmp_path / "a.png", points, settings, ["dr_N", "dr_E"])
    close = [SweepPoint(p.values, {"dr_N": 1.0 + k, "dr_E": 2.0}, units=p.units) for k, p in enumerate(points)]
    plot_sweep(tmp_path / "b.png", close, settings, ["dr_N", "dr_E"])
    assert scales == [["log", "log"], ["linear", "linear"]], scales
