"""What the commands print, as a reader reads it: durations in their best unit, notes once, no round-off residue."""

from __future__ import annotations

from pathlib import Path

import yaml
from click.testing import CliRunner

from micron_cov.cli import main

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


def table(out):
    """The lines of a command's output but the loader's notes."""
    return [line for line in out.stdout.splitlines() if not line.startswith("note: ")]


def run(*args, **kwargs):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False, **kwargs)


def lab_file(tmp_path, **changes):
    """The lab scenario with top-level keys replaced, its instrument file by absolute path."""
    doc = yaml.safe_load((SCENARIOS / "lab_anaheim.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc.update(changes)
    path = tmp_path / "lab.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False, allow_unicode=True))
    return path


# --- durations ---------------------------------------------------------------------------------
def test_a_five_minute_run_reads_in_minutes(tmp_path):
    out = run("propagate", lab_file(tmp_path, time={"duration": "5 min", "step": "60 s"}), "-o", tmp_path / "o")
    assert out.exit_code == 0, out.output
    title, header = table(out)[:2]
    assert ", 5 min, 5 steps in " in title and " hr" not in title, title
    assert header.endswith("at [min]"), header  # the peak times in the unit of the run
    assert "0.0833333" not in out.stdout


def test_the_laboratory_run_reads_in_hours(tmp_path):
    out = run("propagate", SCENARIOS / "lab_anaheim.yaml", "-o", tmp_path / "o")
    title, header = table(out)[:2]
    assert ": model micron45, 45 states, 12 hr, 720 steps in " in title
    assert header.endswith("at [hr]")


def test_check_reads_durations_and_times_in_their_best_unit():
    out = run("check", SCENARIOS / "lab_alignment.yaml")
    assert "  alignment  1 hr at the site and attitude, step 10 s, output every 1 min;" in out.stdout
    out = run("check", SCENARIOS / "flight_4h.yaml")
    assert "               1        10 s        32 s  speed 0 → 80 m/s" in out.stdout
    assert "min  " not in out.stdout.split("segments")[1].split("\n")[1]


def test_an_estimate_reads_hr_not_h(tmp_path):
    out = run(
        "simulate",
        lab_file(tmp_path, time={"duration": "12 hr", "step": "60 s"}),
        "-o",
        tmp_path / "o",
        "--trials",
        "100000",
        input="",
    )
    assert out.exit_code == 2
    assert "a simulation of 100000 trials of 12 hr at TLF 64 Hz" in out.stderr, out.stderr
    assert "expected to take about " in out.stderr and " h and " not in out.stderr


# --- notes a user cannot act on: printed once, by check ---------------------------------------
def test_a_laboratory_run_prints_no_note_check_prints_and_summary_keeps_them(tmp_path):
    import json

    out = run("propagate", SCENARIOS / "lab_anaheim.yaml", "-o", tmp_path / "o")
    assert "orthonormalised" not in out.output and "instrument model" not in out.output, out.output
    notes = json.loads((tmp_path / "o" / "summary.json").read_text())["notes"]
    assert "attitude.C_ML orthonormalised (largest |CᵀC−I| was 1.2e-03)" in notes
    assert any(note.startswith("errors from instrument model") for note in notes)
    checked = run("check", SCENARIOS / "lab_anaheim.yaml").stdout
    assert "note: attitude.C_ML orthonormalised (largest |CᵀC−I| was 1.2e-03)" in checked


def test_a_note_on_what_a_run_computes_is_still_printed_by_the_run(tmp_path):
    out = run("propagate", SCENARIOS / "lab_alignment.yaml", "-o", tmp_path / "o")
    assert "note: errors.initial: from_alignment: the run starts from the covariance" in out.stdout
    assert "orthonormalised" not in out.stdout


def test_align_does_not_print_the_note_on_how_the_run_after_it_starts(tmp_path):
    """from_alignment says how propagate's run starts; align computes that alignment and prints no
    note, check still does."""
    out = run("align", SCENARIOS / "lab_alignment.yaml", "-o", tmp_path / "a")
    assert out.exit_code == 0, out.output
    assert "note:" not in out.stdout and out.stdout.startswith("lab_alignment alignment: model micron45"), out.stdout
    checked = run("check", SCENARIOS / "lab_alignment.yaml").stdout
    assert "note: errors.initial: from_alignment: the run starts from the covariance" in checked


# --- numbers to their display precision; RMS without a sign ----------------------------------
def test_check_shows_a_round_off_residue_of_a_heading_as_zero():
    out = run("check", SCENARIOS / "van_triangle.yaml").stdout
    assert "turn +6 deg/s, heading 240 → 0 deg; at 20 m/s" in out
    assert "heading 0 → 120 deg" in out
    assert "e-14" not in out and "e-15" not in out
    assert "roll 50 → 0 deg (+400 deg/s^2)" in run("check", SCENARIOS / "trajectory_4a.yaml").stdout


def test_an_ensembles_rms_table_has_no_sign_and_one_trials_errors_keep_theirs(tmp_path):
    scenario = SCENARIOS / "vibration_baseline.yaml"
    ensemble = run("simulate", scenario, "-o", tmp_path / "e", "--trials", "2", "--seed", "1").stdout
    rows = ensemble.split("RMS of 2 trials")[1].splitlines()[2:8]
    assert len(rows) == 6 and not any("+" in row or " -" in row for row in rows), rows
    assert "maximum: the largest value" in ensemble
    one = run("simulate", scenario, "-o", tmp_path / "o", "--seed", "1").stdout
    rows = one.split("the report's table")[1].splitlines()[2:8]
    assert all(row.count("+") + row.count("-") >= 2 for row in rows), rows


# --- simulate says how long it will take before it starts -------------------------------------
def test_simulate_says_how_long_before_it_starts(tmp_path, monkeypatch):
    import click

    import micron_cov.mcsp as mcsp
    from micron_cov.mcsp import probe

    slow = probe.ProbeCost(0.05, 0.0, 0.0, 0.0)  # as if timed: 1920 truth steps, 96 s: announced, not asked
    monkeypatch.setattr(probe, "probe_cost", lambda *a: slow)
    order = []
    real = mcsp.simulate

    def traced(*args, **kwargs):
        order.append("work")
        return real(*args, **kwargs)

    monkeypatch.setattr(mcsp, "simulate", traced)
    real_echo = click.echo
    monkeypatch.setattr(
        click, "echo", lambda message=None, *a, **k: (order.append(str(message)), real_echo(message, *a, **k))
    )
    out = run("simulate", SCENARIOS / "vibration_baseline.yaml", "-o", tmp_path / "o", "--seed", "1", input="")
    assert out.exit_code == 0, out.output
    announced = [i for i, m in enumerate(order) if m.startswith("note: a simulation of 1 trial of 30 s")]
    assert announced and announced[0] < order.index("work"), order[:3]
    assert "is expected to take about " in order[announced[0]]
    quiet = run("simulate", SCENARIOS / "vibration_baseline.yaml", "-o", tmp_path / "q", "-q", input="")
    assert "expected to take" not in quiet.output


def test_simulate_times_its_estimate_refuses_what_cannot_finish_and_asks_above_the_threshold(tmp_path, monkeypatch):
    """The time simulate states is the probe's (here a probe that says 0.5 s per truth step of a chunk and 0.5 s more per trial): a 30-s
    run at 64 Hz (1920 truth steps) then takes 32 min, above the 10-min threshold: asked
    (refused without --yes, stdin not a terminal), run with --yes; 100 000 trials at that cost
    cannot finish, refused even with --yes. A run that does not fit in memory is refused before
    any probe flies."""
    from micron_cov.mcsp import probe

    monkeypatch.setattr(probe, "probe_cost", lambda *a: probe.ProbeCost(0.5, 0.5, 0.0, 0.0))
    path = SCENARIOS / "vibration_baseline.yaml"
    asked = run("simulate", path, "-o", tmp_path / "a", "--seed", "1", input="")
    assert asked.exit_code == 2 and "is expected to take about 32 min" in asked.stderr and "--yes" in asked.stderr
    assert not (tmp_path / "a").exists()
    never = run("simulate", path, "-o", tmp_path / "n", "--trials", "100000", "--yes", input="")
    assert never.exit_code == 2 and "it cannot finish" in never.stderr, never.stderr

    def forbidden(*a):
        raise AssertionError("a probe before the memory check")

    monkeypatch.setattr(probe, "probe_cost", forbidden)
    monkeypatch.setenv("MICRON_COV_MEMORY", "8GB")
    huge = lab_file(tmp_path, time={"duration": "500 d", "step": "1 s"})  # 4.3e7 output rows of one trial
    small = run("simulate", huge, "-o", tmp_path / "m", "--yes", input="")
    assert small.exit_code == 2 and "of memory" in small.stderr, small.stderr


def test_the_main_help_names_more_than_a_laboratory_scenario():
    text = " ".join(run("--help").stdout.split())
    assert "a laboratory scenario" not in text
    for word in ("trajectory", "aided runs", "MCSP", "evaluate, predict, identify"):
        assert word in text, word


# --- tables ------------------------------------------------------------------------------------
def test_the_sources_table_keeps_its_columns_for_the_longest_names_and_units():
    """Every row of `sources` starts each column where its header does, the longest source name
    (bias_instability.accelerometer.x) and unit (deg/hr/sqrt(hr)) included: at least two blanks
    between a column's widest entry and the next column."""
    out = run("sources", SCENARIOS / "lab_anaheim_imu_noise.yaml")
    assert out.exit_code == 0, out.output
    lines = out.output.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith("source "))
    end = next(i for i, ln in enumerate(lines) if ln.strip().startswith("--only also takes"))
    header, rows = lines[start], lines[start + 1 : end]
    assert len(rows) == 50 and any(r.split()[0] == "bias_instability.accelerometer.x" for r in rows)
    assert any(r.split()[4] == "deg/hr/sqrt(hr)" for r in rows)
    for word in ("group", "block key", "unit", "kind", "non-zero"):
        at = header.index(word)
        for row in rows:  # a left-aligned column: its entry starts there, after a blank
            assert row[at - 1] == " " and row[at] != " ", (word, row)
    sigma_end = header.index("1σ") + len("1σ")
    assert all(row[sigma_end - 1] != " " and row[sigma_end] == " " for row in rows)  # σ right-aligned
