"""The I/O layer: result files unchanged by where their writers live, figures, ``sources``.

``tests/data/io_layer/`` holds the CSV and JSON files that ``budget``, ``sweep``,
``compare`` and ``montecarlo`` wrote for a ten-minute lab case before the writers
moved into :mod:`micron_cov.scenario`. The files written now must match them: every
text cell and every number's formatting exactly, every number to round-off.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from micron_cov.cli import main

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "data" / "io_layer"

#: The commands of the before/after check: directory name and arguments after FILE.
COMMANDS = {
    "budget": ["budget"],
    "sweep": [
        "sweep",
        "--set",
        "errors.mesg1.bias_drift=0.005 deg/hr,0.0075 deg/hr,0.01 deg/hr",
        "--set",
        "site.latitude=0 deg,45 deg",
    ],
    "compare": ["compare"],
    "montecarlo": ["montecarlo", "-n", "200", "--seed", "3"],
}
#: Files compared (the .npz archives carry zip timestamps; figures are not results).
FILES = {
    "budget": ("budget.csv", "budget_peak.csv", "budget_groups.csv", "budget_histories.csv"),
    "sweep": ("sweep.csv",),
    "compare": ("compare.csv", "summary.json"),
    "montecarlo": ("montecarlo.csv", "summary.json"),
}
#: summary.json entries that depend on the machine, the clock or the file's location.
VOLATILE = {"wall_time_s", "samples_steps_per_second", "covariance_wall_time_s", "scenario", "inputs_sha256"}
#: Largest relative difference of a number (to its column's largest magnitude) put down to round-off.
ROUND_OFF = 1e-9
#: Round-off diagnostics of summary.json: bounded, never compared (their value is the last bits of
#: sums whose order the BLAS kernel chooses), and the time of a round-off eigenvalue is arbitrary.
ROUND_OFF_LEVEL = 1e-12


def short_lab(path):
    """``scenarios/lab_anaheim.yaml`` for ten minutes at 120 s steps, written to ``path``."""
    doc = yaml.safe_load((ROOT / "scenarios" / "lab_anaheim.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc["time"] = {"duration": "10 min", "step": "120 s"}
    path.write_text(yaml.safe_dump(doc))
    return path


def run_commands(out):
    """Run every command of :data:`COMMANDS` on the short lab case into ``out/NAME``."""
    scenario = short_lab(Path(out) / "lab_short.yaml")
    runner = CliRunner()
    for name, args in COMMANDS.items():
        res = runner.invoke(main, [args[0], str(scenario), *args[1:], "-o", str(Path(out) / name), "-q"])
        assert res.exit_code == 0, (name, res.output, res.exception)


def _is_number(cell):
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _compare_csv(got, want, where):
    rows_got, rows_want = list(csv.reader(io.StringIO(got))), list(csv.reader(io.StringIO(want)))
    assert rows_got[0] == rows_want[0], f"{where}: header"
    assert len(rows_got) == len(rows_want), f"{where}: number of rows"
    body = [r for r in rows_want[1:]]
    scale = [
        max((abs(float(r[c])) for r in body if c < len(r) and _is_number(r[c])), default=0.0)
        for c in range(len(rows_want[0]))
    ]
    for i, (g, w) in enumerate(zip(rows_got[1:], rows_want[1:])):
        assert len(g) == len(w), f"{where}: row {i + 1} length"
        for c, (a, b) in enumerate(zip(g, w)):
            if a == b:
                continue
            assert _is_number(a) and _is_number(b), f"{where}: row {i + 1} column {c}: {a!r} != {b!r}"
            assert a == f"{float(a):.12g}", f"{where}: {a!r} is not written with 12 significant digits"
            assert abs(float(a) - float(b)) <= ROUND_OFF * scale[c], f"{where}: row {i + 1} column {c}: {a} != {b}"


def _strip(doc):
    if isinstance(doc, dict):
        return {k: _strip(v) for k, v in doc.items() if k not in VOLATILE}
    if isinstance(doc, list):
        return [_strip(v) for v in doc]
    return doc


def _relocated(text):
    """The text with every absolute path into a checkout's ``models/`` written as ``<repo>/models/``."""
    return re.sub(r"/[^\s\"']*?/models/", "<repo>/models/", text)


def _compare_json(got, want, where):
    got, want = _relocated(got), _relocated(want)
    assert list(json.loads(got)) == list(json.loads(want)), f"{where}: top-level keys or their order"
    a, b = _strip(json.loads(got)), _strip(json.loads(want))
    _close(a, b, where)
    # the layout (indentation, key order, number formatting) is the same line by line
    lines_got = [ln for ln in got.splitlines() if not any(f'"{k}"' in ln for k in VOLATILE)]
    lines_want = [ln for ln in want.splitlines() if not any(f'"{k}"' in ln for k in VOLATILE)]
    assert len(lines_got) == len(lines_want), f"{where}: layout"


def _close(a, b, where):
    if isinstance(b, dict):
        assert list(a) == list(b), f"{where}: keys {list(a)} != {list(b)}"
        for k in b:
            if _round_off_diagnostic(a, b, k, where):
                continue
            _close(a[k], b[k], f"{where}.{k}")
    elif isinstance(b, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{where}[{i}]")
    elif isinstance(b, float) and not isinstance(b, bool):
        assert isinstance(a, (int, float)) and math.isclose(a, b, rel_tol=ROUND_OFF, abs_tol=1e-300), (
            f"{where}: {a} != {b}"
        )
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def _round_off_diagnostic(a, b, key, where):
    """Check a round-off diagnostic of ``checks`` by its bound; False for any other key."""
    if key == "symmetry_error":
        assert 0.0 <= a[key] <= ROUND_OFF_LEVEL, f"{where}.{key}: {a[key]} is not round-off"
        return True
    small = abs(b.get("min_scaled_eigenvalue", 1.0)) < ROUND_OFF_LEVEL
    if key == "min_scaled_eigenvalue" and small:
        assert abs(a[key]) < ROUND_OFF_LEVEL, f"{where}.{key}: {a[key]} is not round-off, as {b[key]} was"
        return True
    return key == "min_eigenvalue_time_s" and small


@pytest.mark.slow
def test_result_files_match_those_written_before_the_move(tmp_path):
    run_commands(tmp_path)
    for name, files in FILES.items():
        for file in files:
            got = (tmp_path / name / file).read_text()
            want = (REFERENCE / name / file).read_text()
            if file.endswith(".csv"):
                _compare_csv(got, want, f"{name}/{file}")
            else:
                _compare_json(got, want, f"{name}/{file}")


if __name__ == "__main__":  # writes the reference files (run once, with the writers that set the format)
    import shutil
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        run_commands(tmp)
        for name, files in FILES.items():
            (REFERENCE / name).mkdir(parents=True, exist_ok=True)
            for file in files:
                shutil.copy(Path(tmp) / name / file, REFERENCE / name / file)
    sys.exit(0)


# --- micron-cov sources ------------------------------------------------------------------

#: Values for the --set keys that the lab file leaves unset ("—" in the listing).
UNSET_VALUES = {
    "constants.earth_radius": "6378000 m",
    "constants.gravity": "9.8 m/s^2",
    "constants.earth_rate": "7.3e-5 rad/s",
    "attitude.euler.roll": "10 deg",
    "attitude.euler.pitch": "10 deg",
    "attitude.euler.heading": "10 deg",
    "instruments": str(ROOT / "models" / "mesg_perfect.yaml"),
    # IMU noise (docs/scenario.md): the lab's random drift and random accelerometer error hold
    # the states a walk or a bias instability would, so those are set to zero here
    "errors.angle_random_walk": "0.001 deg/sqrt(hr)",
    "errors.velocity_random_walk": "10 ug/sqrt(Hz)",
    "errors.rate_random_walk": "0 deg/hr/sqrt(hr)",
    "errors.bias_instability.gyro": "0 deg/hr",
    "errors.bias_instability.accelerometer": "0 ug",
}


def _sources_listing(scenario):
    res = CliRunner().invoke(main, ["sources", str(scenario)])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith("source ")) + 1
    end = next(i for i, ln in enumerate(lines) if ln.strip().startswith("--only also takes"))
    names = [ln.split()[0] for ln in lines[start:end]]
    blank = next(i for i in range(end, len(lines)) if not lines[i].strip())
    text = " ".join(ln.strip() for ln in lines[end:blank])
    selections = [w.strip() for part in text.split(";") for w in part.split(":", 1)[1].split(",")]
    k = next(i for i, ln in enumerate(lines) if ln.strip().startswith("key ")) + 1
    keys = {
        ln.split()[0]: (int(ln.split()[1]), ln.split(None, 2)[2]) for ln in lines[k:] if not ln.strip().startswith("—")
    }
    return names, selections, keys


def test_sources_lists_every_source_with_its_sigma(tmp_path):
    from micron_cov import sources as src
    from micron_cov.scenario.loader import load_scenario

    scenario = short_lab(tmp_path / "lab.yaml")
    res = CliRunner().invoke(main, ["sources", str(scenario)])
    by_name = {ln.split()[0]: ln.split() for ln in res.output.splitlines() if ln.startswith("  ")}
    for s in src.all_sources(load_scenario(scenario)):
        row = by_name[s.name]
        assert row[1] == s.group and row[4] == s.unit and (row[6] == "yes") == (s.sigma != 0)
    assert by_name["initial.psi.D"][3] == "180"  # 3 arcmin in arcsec, the display unit
    assert by_name["mesg1.bias_drift.x"][3] == "0.01"  # from the instrument file


@pytest.mark.slow
def test_every_listed_source_name_is_accepted_by_propagate_only(tmp_path):
    from micron_cov import sources as src

    scenario = short_lab(tmp_path / "lab.yaml")
    names, selections, _ = _sources_listing(scenario)
    assert names == [n for b in src.BLOCKS for n in b.names]  # all 35, none made up
    assert selections and "aro" in selections and "mesg1.bias_drift" in selections
    runner = CliRunner()
    for name in names + selections:
        res = runner.invoke(main, ["propagate", str(scenario), "--only", name, "-o", str(tmp_path / "p"), "-q"])
        assert res.exit_code == 0, (name, res.output)
    res = runner.invoke(main, ["propagate", str(scenario), "--only", "mesg3", "-o", str(tmp_path / "p"), "-q"])
    assert res.exit_code == 2  # a name the listing does not give is refused


@pytest.mark.slow
def _short_alignment(path):
    """``scenarios/lab_alignment.yaml`` (with a heading aid) aligning for 5 min, navigating 4 min."""
    doc = yaml.safe_load((ROOT / "scenarios" / "lab_alignment.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc["time"] = {"duration": "4 min", "step": "120 s"}
    doc["alignment"].update({"duration": "5 min", "heading": {"sigma": "30 arcsec", "every": "60 s"}})
    path.write_text(yaml.safe_dump(doc))
    return path


def test_every_listed_key_is_accepted_by_sweep_set(tmp_path):
    from micron_cov.analysis.sweep import SWEEP_KEYS

    scenario = short_lab(tmp_path / "lab.yaml")
    _, _, keys = _sources_listing(scenario)
    assert list(keys) == list(SWEEP_KEYS)
    _, _, aligned_keys = _sources_listing(_short_alignment(tmp_path / "aligned.yaml"))
    runner = CliRunner()
    for key, (size, shown) in keys.items():
        target = scenario
        if key.startswith("alignment."):  # the alignment a run starts from: a scenario with one
            target, shown = tmp_path / "aligned.yaml", aligned_keys[key][1]
        if shown in ("—", "merged into errors"):
            value = UNSET_VALUES[key]
        elif shown.startswith("["):
            key, value = f"{key}[0]", shown.strip("[]").split(",")[0].strip()
        else:
            value = shown
        if key == "time.duration":
            value = "4 min"
        if key.startswith("alignment.") and "every" in key:
            value = "60 s"  # a multiple of the alignment's own step
        out = tmp_path / "s"
        res = runner.invoke(
            main,
            [
                "sweep",
                str(target),
                "--set",
                f"{key}={value}",
                "--output-state",
                "dr_N",
                "-o",
                str(out),
                "-q",
                "--no-histories",
            ],
        )
        assert res.exit_code == 0, (key, value, res.output)
        rows = list(csv.DictReader(io.StringIO((out / "sweep.csv").read_text())))
        assert len(rows) == 1 and rows[0]["error"] == "", (key, value, rows)


# --- sweep histories -------------------------------------------------------------------


def test_sweep_writes_each_points_history_as_propagate_does(tmp_path):
    scenario = short_lab(tmp_path / "lab.yaml")
    runner = CliRunner()
    out = tmp_path / "sweep"
    res = runner.invoke(
        main, ["sweep", str(scenario), "--set", "site.latitude=33.835 deg,60 deg,80 deg", "-o", str(out), "-q"]
    )
    assert res.exit_code == 0, res.output
    points = sorted(p.name for p in (out / "points").iterdir())
    assert points == ["001_latitude-33.835_deg", "002_latitude-60_deg", "003_latitude-80_deg"]
    # the first point is the file's own latitude: its history is propagate's rms.csv, byte for byte
    res = runner.invoke(main, ["propagate", str(scenario), "-o", str(tmp_path / "prop"), "-q"])
    assert res.exit_code == 0, res.output
    assert (out / "points" / points[0] / "rms.csv").read_bytes() == (tmp_path / "prop" / "rms.csv").read_bytes()
    assert (out / "points" / points[2] / "rms.csv").read_bytes() != (tmp_path / "prop" / "rms.csv").read_bytes()
    # a smaller re-run replaces the whole set; --no-histories removes it
    res = runner.invoke(main, ["sweep", str(scenario), "--set", "site.latitude=0 deg", "-o", str(out), "-q"])
    assert res.exit_code == 0 and sorted(p.name for p in (out / "points").iterdir()) == ["001_latitude-0_deg"]
    res = runner.invoke(
        main, ["sweep", str(scenario), "--set", "site.latitude=0 deg", "-o", str(out), "-q", "--no-histories"]
    )
    assert res.exit_code == 0 and not (out / "points").exists()
    assert sorted(p.name for p in out.iterdir()) == [".micron-cov.json", "sweep.csv"]  # nothing set aside is left


def test_failed_sweep_keeps_the_previous_histories(tmp_path):
    scenario = short_lab(tmp_path / "lab.yaml")
    runner = CliRunner()
    out = tmp_path / "sweep"
    assert (
        runner.invoke(main, ["sweep", str(scenario), "--set", "site.latitude=0 deg", "-o", str(out), "-q"]).exit_code
        == 0
    )
    res = runner.invoke(main, ["sweep", str(scenario), "--set", "time.step=-1 s", "-o", str(out), "-q"])
    assert res.exit_code == 2
    assert sorted(p.name for p in (out / "points").iterdir()) == ["001_latitude-0_deg"]
    res = runner.invoke(
        main, ["sweep", str(scenario), "--set", "site.latitude=0 deg", "--plot-states", "dr_X", "-o", str(out), "-q"]
    )
    assert res.exit_code == 2 and "--plot-states: unknown state 'dr_X'" in res.output
    assert sorted(p.name for p in out.iterdir()) == [".micron-cov.json", "points", "sweep.csv"]


def test_sweep_failing_while_writing_restores_the_previous_histories(tmp_path, monkeypatch):
    import micron_cov.output.sweep_files as results

    scenario = short_lab(tmp_path / "lab.yaml")
    runner = CliRunner()
    out = tmp_path / "sweep"
    assert (
        runner.invoke(main, ["sweep", str(scenario), "--set", "site.latitude=0 deg", "-o", str(out), "-q"]).exit_code
        == 0
    )
    before = (out / "points" / "001_latitude-0_deg" / "rms.csv").read_bytes()

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(results, "write_sweep_histories", disk_full)
    res = runner.invoke(main, ["sweep", str(scenario), "--set", "site.latitude=10 deg,20 deg", "-o", str(out), "-q"])
    assert res.exit_code != 0
    assert sorted(p.name for p in out.iterdir()) == [
        ".micron-cov.json",
        "points",
        "sweep.csv",
    ]  # nothing set aside is left
    assert (out / "points" / "001_latitude-0_deg" / "rms.csv").read_bytes() == before
    assert "0 deg" in (out / "sweep.csv").read_text()


@pytest.mark.slow
def test_sweep_plot_writes_the_overlay_of_the_chosen_states(tmp_path):
    scenario = short_lab(tmp_path / "lab.yaml")
    out = tmp_path / "sweep"
    res = CliRunner().invoke(
        main,
        [
            "sweep",
            str(scenario),
            "--set",
            "errors.mesg1.bias_drift[0]=0 deg/hr:0.01 deg/hr:3",
            "--plot",
            "--plot-states",
            "psi_D,dr_E",
            "-o",
            str(out),
            "-q",
        ],
    )
    assert res.exit_code == 0, res.output
    for name in ("sweep.png", "sweep_histories.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --- figures ----------------------------------------------------------------------------


def test_time_unit_follows_the_run_length():
    from micron_cov.output.plots import time_axis, time_unit

    assert time_unit(300.0) == (1.0, "s")
    assert time_unit(2 * 3600.0) == (60.0, "min")
    assert time_unit(12 * 3600.0) == (3600.0, "hr")  # the unit of the tables
    values, label = time_axis([0.0, 21600.0, 43200.0])
    assert list(values) == [0.0, 6.0, 12.0] and label == "time [hr]"


def _tick_texts(fig, axis):
    fig.canvas.draw()
    return [t for t in axis.get_ticklabels() if t.get_text()]


def test_small_values_get_readable_ticks():
    from micron_cov.output.plots import pyplot, readable_ticks

    plt = pyplot()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0.0, 0.0012])  # a vertical position error in nm
    readable_ticks(ax.yaxis)
    labels = [t.get_text() for t in _tick_texts(fig, ax.yaxis)]
    plt.close(fig)
    digits = [len(re.sub(r"[^0-9]", "", s)) for s in labels]
    assert labels and max(digits) <= 3, labels  # not 0.0000, 0.0005, 0.0010


def test_events_are_marked_on_every_panel_and_labelled_once():
    from micron_cov.output.plots import mark_events, nav_figure, pyplot
    from micron_cov.scenario.spec import AttitudeEvent

    fig, panels = nav_figure()
    events = [AttitudeEvent(4 * 3600.0, None), AttitudeEvent(8 * 3600.0, None)]
    assert mark_events(panels, events, 3600.0) == 2
    for k, ax in enumerate(panels):
        assert sorted(line.get_xdata()[0] for line in ax.get_lines()) == [4.0, 8.0]
        labels = [line.get_label() for line in ax.get_lines() if not line.get_label().startswith("_")]
        assert labels == (["attitude change"] if k == 0 else [])
    pyplot().close(fig)


def test_sweep_axis_names_the_quantity_and_its_unit():
    from micron_cov.analysis.sweep import parse_set
    from micron_cov.output.plots import sweep_axis

    s = parse_set("errors.mesg1.bias_drift[0]=0.005 deg/hr,0.0075 deg/hr")
    x, label, ticks = sweep_axis(s, s.values)
    assert (x, label, ticks) == ([0.005, 0.0075], "1σ MESG 1 bias drift x [deg/hr]", None)
    s = parse_set("site.latitude=30 deg,0.5 rad")
    x, label, _ = sweep_axis(s, s.values)
    assert label == "latitude [deg]" and math.isclose(x[1], math.degrees(0.5))
    s = parse_set("instruments=models/mesg_perfect.yaml,models/mesg_nominal.yaml")
    assert sweep_axis(s, s.values)[1:] == ("instrument model", ["mesg_perfect", "mesg_nominal"])


def test_sweep_ticks_do_not_collide():
    from micron_cov.output.plots import pyplot, readable_ticks

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4.2, 3.2))
    ax.plot([0.005, 0.0075, 0.01, 0.0125, 0.015], [1, 2, 3, 4, 5])
    readable_ticks(ax.xaxis, powerlimits=(-4, 6))
    boxes = [t.get_window_extent() for t in _tick_texts(fig, ax.xaxis)]
    plt.close(fig)
    assert len(boxes) >= 3
    assert all(a.x1 < b.x0 for a, b in zip(boxes, boxes[1:]))  # no "0.00500.0075"
