"""Display units per state and per run: ``output.units`` and ``--units`` in every file, table and figure.

Every writer takes its units from its result's states (``engine.runner.display_states``), so the
checks here read what the commands wrote: each column's unit from its header, and the numbers
against the run in SI.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from lab import lab_document, lab_scenario

from micron_cov.analysis.propagate import propagate
from micron_cov.cli import main
from micron_cov.scenario.loader import load_scenario, with_units
from micron_cov.states import NAV_STATES, parse_unit_spec
from micron_cov.units import FT, KTS, NM, display_factor, si_unit

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"
#: Every unit a state is shown in under ``--units si``.
SI = {"s", "rad", "m/s", "m", "rad/s", "m/s^2", "-", "rad s/m"}
#: The report's units a ``--units si`` run must not show.
NOT_SI = ("arcsec", "arcmin", "kts", "nm", "ft", "ft/s", "mrad", "deg/hr", "ug", "ppm")
#: Files that keep units of their own: the true motion (an input format) and the report's MCSP table.
OWN_UNITS = {"trajectory.csv", "errors_table.csv"}
HEADER_UNIT = re.compile(r"^(.*) \[([^\]]*)\]$")
NAV = [s.name for s in NAV_STATES]


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def read_table(path):
    """``{column name without its unit: (unit or None, cells)}`` of a CSV, in column order."""
    rows = list(csv.reader(Path(path).read_text().splitlines()))
    table = {}
    for c, head in enumerate(rows[0]):
        m = HEADER_UNIT.match(head)
        name, unit = (m.group(1), m.group(2)) if m else (head, None)
        table[name] = (unit, [r[c] if c < len(r) else "" for r in rows[1:]])
    return table


def si_values(unit, cells):
    """The numbers of a column in SI (NaN for an empty cell)."""
    factor = display_factor(unit)
    return np.array([float(x) * factor if x != "" else np.nan for x in cells])


def state_of(name):
    """The navigation state a column shows (``dr_D mc`` → ``dr_D``, ``position_D`` → ``dr_D``), or None."""
    head = name.split(" ")[0]
    if name.endswith(" ratio"):  # compare's ratio of two models [-]
        return None
    if head in NAV:
        return head
    aided = {"position": "dr", "velocity": "dv", "altitude": "dr_D", "heading": "psi_D"}
    kind, _, axis = head.partition("_")
    if kind in aided:
        return aided[kind] if "_" in aided[kind] else f"{aided[kind]}_{axis}"
    return None


def csv_files(out):
    return sorted(p for p in Path(out).rglob("*.csv") if p.name not in OWN_UNITS)


def assert_same_in_si(out_a, out_b):
    """Two runs of one command wrote the same numbers: every file, column by column, in SI."""
    files = csv_files(out_a)
    assert [p.relative_to(out_a) for p in files] == [p.relative_to(out_b) for p in csv_files(out_b)]
    for path in files:
        a, b = read_table(path), read_table(Path(out_b) / path.relative_to(out_a))
        assert list(a) == list(b), path
        for name, (unit, cells) in a.items():
            unit_b, cells_b = b[name]
            if unit is None or unit == "s" and name.startswith("t"):
                assert cells == cells_b, (path, name)
                continue
            x, y = si_values(unit, cells), si_values(unit_b, cells_b)
            scale = np.nanmax(np.abs(x)) if np.any(np.isfinite(x)) else 1.0
            np.testing.assert_allclose(y, x, rtol=0, atol=1e-10 * max(scale, 1e-300), err_msg=f"{path}: {name}")


def state_units_written(out):
    """``(file, column, state, unit)`` of every navigation-state column of every CSV in ``out``."""
    found = []
    for path in csv_files(out):
        for name, (unit, _) in read_table(path).items():
            state = state_of(name)
            if state is not None and unit is not None:
                found.append((path.name, name, state, unit))
    return found


# --- the laboratory run: the numbers against the SI result ---------------------------------------


def test_propagate_units_si_writes_si_in_every_file(tmp_path):
    out = tmp_path / "si"
    res = run("propagate", LAB, "--units", "si", "--format", "csv,json,npz", "-o", out)
    assert res.exit_code == 0, res.output
    written = sorted(p.name for p in out.iterdir())
    assert written == [".micron-cov.json", "covariance.npz", "rms.csv", "rms.json", "summary.json"]
    result = propagate(load_scenario(LAB))  # SI
    table = read_table(out / "rms.csv")
    assert list(table) == ["t", *result.names]
    for j, name in enumerate(result.names):
        unit, cells = table[name]
        assert unit in SI and unit == si_unit(result.states[j].unit), name
        np.testing.assert_allclose(np.array(cells, float), result.rms[:, j], rtol=1e-11, atol=0, err_msg=name)
    doc = json.loads((out / "rms.json").read_text())
    for j, name in enumerate(result.names):
        assert doc["states"][name]["unit"] in SI, name
        np.testing.assert_allclose(doc["states"][name]["rms"], result.rms[:, j], rtol=1e-11, atol=0)
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["display_units"].values()) <= SI and list(summary["display_units"]) == list(result.names)
    with np.load(out / "covariance.npz") as npz:  # closed here: a file left to the collector warns in a later test
        assert set(npz["display_units"].tolist()) <= SI
    lines = [ln for ln in res.output.splitlines() if ln.startswith("  ") and ln.split()[0] in NAV]
    assert [ln.split()[1] for ln in lines] == ["rad"] * 3 + ["m/s"] * 3 + ["m"] * 3, res.output


def test_the_vertical_channel_is_in_feet_by_default(tmp_path):
    out = tmp_path / "lab"
    assert run("propagate", LAB, "-o", out, "-q").exit_code == 0
    table = read_table(out / "rms.csv")
    result = propagate(load_scenario(LAB))
    units = {name: table[name][0] for name in NAV}
    assert units == {**dict.fromkeys(NAV[:3], "arcsec"), "dv_N": "kts", "dv_E": "kts", "dv_D": "ft/s"} | {
        "dr_N": "nm",
        "dr_E": "nm",
        "dr_D": "ft",
    }
    for name, factor in (("dv_D", FT), ("dr_D", FT), ("dr_N", NM), ("dv_E", KTS)):
        np.testing.assert_allclose(
            np.array(table[name][1], float) * factor, result.rms_of(name), rtol=1e-11, atol=0, err_msg=name
        )
    assert 40 < float(table["dr_D"][1][-1]) < 70  # some 52 ft: no longer 0.0086 nm


def test_a_state_override_changes_that_state_alone(tmp_path):
    out = tmp_path / "one"
    assert run("propagate", LAB, "--units", "dr_D=m,dv=m/s", "-o", out, "-q").exit_code == 0
    table = read_table(out / "rms.csv")
    assert [table[n][0] for n in NAV] == ["arcsec"] * 3 + ["m/s"] * 3 + ["nm", "nm", "m"]
    result = propagate(load_scenario(LAB))
    np.testing.assert_allclose(np.array(table["dr_D"][1], float), result.rms_of("dr_D"), rtol=1e-11, atol=0)
    assert table["alt_bias"][0] == "ft"  # an error-source state keeps its table's unit


def test_the_option_lays_over_the_scenarios_own_units(tmp_path):
    doc = lab_document()
    doc["output"] = {"units": {"psi": "deg", "dr_D": "m"}}
    path = tmp_path / "own.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    assert run("propagate", path, "--units", "dr=ft", "-o", out, "-q").exit_code == 0
    table = read_table(out / "rms.csv")
    # the option's group key takes the group's three states, the file's psi stays
    assert [table[n][0] for n in NAV] == ["deg"] * 3 + ["kts", "kts", "ft/s"] + ["ft"] * 3
    assert run("propagate", path, "--units", "si,dr_N=nm", "-o", tmp_path / "si", "-q").exit_code == 0
    table = read_table(tmp_path / "si" / "rms.csv")
    assert [table[n][0] for n in NAV] == ["rad"] * 3 + ["m/s"] * 3 + ["nm", "m", "m"]  # a system replaces the file's


def test_with_units_keeps_the_choice_in_the_document():
    lab = load_scenario(LAB)
    si = with_units(lab, parse_unit_spec("si"))
    assert si.document["output"]["units"] == {"system": "si"}
    assert si.output_units["dr_D"] == "m" and si.output_units["alt_bias"] == "m"
    assert lab.output_units["dr_D"] == "ft"  # the scenario given is not changed
    np.testing.assert_array_equal(propagate(si).rms, propagate(lab).rms)  # display only: the numbers are SI


# --- the option's error paths ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        ("metric", "expected a unit system (report or si) or KEY=UNIT"),
        ("dr=mm", "dr: expected one of nm, ft, m, km, got 'mm'"),
        ("dr_D=m/s", "dr_D: expected one of nm, ft, m, km"),
        ("dz=m", "unknown group or state 'dz'"),
        ("alt_bias=m", "unknown group or state 'alt_bias'"),
        ("si,report", "a unit system given twice"),
        ("dr=m,dr=ft", "dr given twice"),
        ("", "expected a unit system"),
        (",", "expected a unit system"),
    ],
)
def test_a_bad_units_option_is_one_line_naming_it(tmp_path, value, expected):
    out = tmp_path / "out"
    res = run("propagate", LAB, "--units", value, "-o", out)
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("micron-cov: error: --units: ") and expected in lines[0], res.output
    assert not out.exists()


def test_a_bad_units_option_is_refused_before_the_file_is_read(tmp_path):
    res = run("budget", tmp_path / "missing.yaml", "--units", "dr=parsec")
    assert res.exit_code == 2 and "--units" in res.output and "missing.yaml" not in res.output


def test_every_command_with_results_takes_the_option():
    for command in ("propagate", "budget", "montecarlo", "sweep", "compare", "align", "filter", "simulate"):
        res = run(command, "--help")
        assert "--units SPEC" in res.output, command


# --- every writer family ------------------------------------------------------------------------------------


def _short(tmp_path, name="lab.yaml", base=None, **changes):
    doc = lab_document() if base is None else yaml.safe_load((ROOT / "scenarios" / base).read_text())
    if base is not None:
        doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc.update(changes)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc))
    return path


def _aided(tmp_path):
    measurements = [
        {"type": "position", "sigma": ["100 ft", "100 ft", "50 ft"], "every": "5 min"},
        {"type": "altitude", "sigma": "10 ft", "every": "2 min"},
    ]
    time = {"duration": "10 min", "step": "60 s"}
    return _short(tmp_path, "aided.yaml", time=time, measurements=measurements), ["propagate"]


def _alignment(tmp_path):
    path = _short(tmp_path, "al.yaml", base="lab_alignment.yaml", time={"duration": "4 min", "step": "120 s"})
    doc = yaml.safe_load(path.read_text())
    doc["alignment"].update({"duration": "5 min", "heading": {"sigma": "30 arcsec", "every": "60 s"}})
    path.write_text(yaml.safe_dump(doc))
    return path, ["align"]


FAMILIES = {
    "budget": lambda p: (_short(p, time={"duration": "10 min", "step": "120 s"}), ["budget"]),
    "montecarlo": lambda p: (
        _short(p, time={"duration": "10 min", "step": "120 s"}),
        ["montecarlo", "-n", "50", "--seed", "3"],
    ),
    "compare": lambda p: (_short(p, time={"duration": "10 min", "step": "120 s"}), ["compare"]),
    "sweep": lambda p: (
        _short(p, time={"duration": "10 min", "step": "120 s"}),
        ["sweep", "--set", "site.latitude=0 deg,45 deg"],
    ),
    "simulate": lambda p: (
        _short(
            p,
            time={"duration": "2 min", "step": "30 s"},
            simulation={"tlf": "8 Hz", "flf": "8 Hz", "slf": "4 Hz"},
        ),
        ["simulate", "--seed", "3"],
    ),
    "simulate ensemble": lambda p: (
        _short(
            p,
            time={"duration": "2 min", "step": "30 s"},
            simulation={"tlf": "8 Hz", "flf": "8 Hz", "slf": "4 Hz"},
        ),
        ["simulate", "--seed", "3", "--trials", "3"],
    ),
    "updates": _aided,
    "align": _alignment,
    "filter": lambda p: (
        _short(p, "fd.yaml", base="lab_filter_design.yaml", time={"duration": "2 hr", "step": "60 s"}),
        ["filter"],
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("family", list(FAMILIES))
def test_every_writer_family_honours_the_option(tmp_path, family):
    path, args = FAMILIES[family](tmp_path)
    runs = {}
    for label, extra in (("default", []), ("si", ["--units", "si"]), ("one", ["--units", "dr_D=m,dv=m/s"])):
        out = tmp_path / label
        res = run(args[0], path, *args[1:], *extra, "-o", out)
        assert res.exit_code == 0, (family, label, res.output)
        runs[label] = (out, res.output)
    seen = state_units_written(runs["si"][0])
    assert seen, f"{family}: no state column found"
    assert all(unit in SI for *_, unit in seen), [s for s in seen if s[3] not in SI]
    for file, column, state, unit in state_units_written(runs["one"][0]):
        want = "m" if state == "dr_D" else "m/s" if state.startswith("dv") else None
        if want:
            assert unit == want, (file, column, unit)
        else:
            assert unit in ("arcsec", "arcmin", "nm"), (file, column, unit)  # the others as by default
    for file, column, state, unit in state_units_written(runs["default"][0]):
        if state in ("dv_D", "dr_D"):
            assert unit in ("ft/s", "ft"), (file, column, unit)  # the vertical channel in feet by default
    assert_same_in_si(runs["default"][0], runs["si"][0])
    assert_same_in_si(runs["default"][0], runs["one"][0])
    for summary in runs["si"][0].rglob("summary.json"):
        units = json.loads(summary.read_text()).get("display_units", {})
        assert set(units.values()) <= SI, (summary, units)
    # the terminal tables: no report unit in an SI run (the notes and the report's own MCSP table aside)
    text = runs["si"][1].split("the report's table")[0]
    shown = [ln for ln in text.splitlines() if not ln.startswith(("note:", "wrote "))]
    words = {w.strip("[](),") for ln in shown for w in ln.split()}
    assert not words & set(NOT_SI), (family, words & set(NOT_SI), text)


@pytest.mark.slow
def test_every_figure_is_labelled_in_the_units_of_the_run(tmp_path, monkeypatch):
    import matplotlib.figure

    labels = []

    def record(fig, path, *args, **kwargs):  # the labels are what is checked: no need to render the pixels
        labels.extend((Path(path).name, ax.get_ylabel()) for ax in fig.axes if ax.get_ylabel())
        Path(path).write_bytes(b"")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", record)
    for family in ("budget", "montecarlo", "compare", "sweep", "align", "filter", "simulate ensemble"):
        here = tmp_path / family.replace(" ", "_")
        here.mkdir()
        path, args = FAMILIES[family](here)
        res = run(args[0], path, *args[1:], "--units", "si", "--plot", "-o", here / "out", "-q")
        assert res.exit_code == 0, (family, res.output)
    res = run("propagate", LAB, "--units", "si", "--plot", "-o", tmp_path / "lab", "-q")
    assert res.exit_code == 0, res.output
    figures = {name for name, _ in labels}
    assert {"rms.png", "budget_histories.png", "montecarlo.png", "alignment.png"} <= figures, figures
    for name, label in labels:
        words = {w.strip("[](),") for w in label.split()}
        assert not words & set(NOT_SI), (name, label)


def test_the_rms_figure_labels_each_panel_in_its_states_unit():
    from micron_cov.output.plots.layout import pyplot
    from micron_cov.output.plots.rms import rms_figure

    result = propagate(with_units(lab_scenario(duration=3600.0), parse_unit_spec("dr_D=m,psi=deg")))
    fig = rms_figure(result)
    try:
        ylabels = [ax.get_ylabel() for ax in fig.axes if ax.get_ylabel()]
        assert ylabels == ["deg"] * 3 + ["kts", "kts", "ft/s"] + ["nm", "nm", "m"]
        # the curve is in the unit of its label: dr_D in m
        j = result.index("dr_D")
        panel = [ax for ax in fig.axes if ax.get_ylabel()][j]
        np.testing.assert_allclose(panel.lines[0].get_ydata(), result.rms[:, j], rtol=1e-12)
    finally:
        pyplot().close(fig)


def test_si_covers_the_states_imu_noise_appends(tmp_path):
    """The bias instabilities' own states (and the walk's) are in SI under ``--units si`` too."""
    out = tmp_path / "imu"
    assert (
        run("propagate", ROOT / "scenarios" / "lab_anaheim_imu_noise.yaml", "--units", "si", "-o", out, "-q").exit_code
        == 0
    )
    table = read_table(out / "rms.csv")
    appended = {n: u for n, (u, _) in table.items() if n.startswith(("drift_bi", "acc_bi", "drift_walk"))}
    assert appended and set(appended.values()) <= {"rad/s", "m/s^2"}, appended
