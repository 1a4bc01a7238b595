"""``micron-cov sweep`` of ``simulation.*`` keys: the mechanization-error study (docs/cli.md, "sweep").

The sweep flies the first 32 s of the perfect-MESG 5-min turn (scenarios/mesg_study_perfect.yaml:
straight and level at 600 ft/s) over integration × SLF: with perfect instruments each point's
error is the mechanization's alone, so the table shows each scheme's order.
"""

import csv
import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from micron_cov import load_scenario
from micron_cov.analysis.sweep import parse_set, run_sweep
from micron_cov.cli import main
from micron_cov.mcsp import Rates, draw_errors, simulate
from micron_cov.scenario.spec import ImplementationSpec
from micron_cov.scenario.yaml_safe import read_yaml

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "mesg_study_perfect.yaml"


def _short(tmp_path):
    doc = read_yaml(SCENARIO)
    doc["instruments"] = str(ROOT / "models" / "mesg_perfect.yaml")
    doc["time"] = {"duration": "32 s", "step": "1 s"}
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The CLI's sweep.csv of integration × slf (16, 32, 64 Hz) by point, and its directory (one run)."""
    tmp_dir = tmp_path_factory.mktemp("study")
    path = _short(tmp_dir)
    out = tmp_dir / "sweep"
    result = CliRunner().invoke(
        main,
        [
            "sweep",
            str(path),
            "--set",
            "simulation.mechanization.integration=euler,midpoint",
            "--set",
            "simulation.slf=16 Hz,32 Hz,64 Hz",
            "--output-state",
            "dr_N,dr_E",
            "-o",
            str(out),
            "--quiet",
        ],
    )
    assert result.exit_code == 0, result.output
    with open(out / "sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    table = {(r["simulation.mechanization.integration"], r["simulation.slf"]): r for r in rows}
    return table, out


def _horizontal(row):
    return float(np.hypot(float(row["dr_N [ft]"]), float(row["dr_E [ft]"])))


def test_sweep_table_shows_euler_first_order(study):
    table, _ = study
    euler = [_horizontal(table["euler", f"{f} Hz"]) for f in (16, 32, 64)]
    midpoint = [_horizontal(table["midpoint", f"{f} Hz"]) for f in (16, 32, 64)]
    # first order: each doubling of the SLF halves the error (2 within 10 %: the midpoint part is
    # below 1 % of it)
    assert 1.8 < euler[0] / euler[1] < 2.2 and 1.8 < euler[1] / euler[2] < 2.2
    # the second-order scheme is at least 100 times smaller at every rate
    assert all(m < e / 100 for m, e in zip(midpoint, euler))


def test_sweep_point_is_the_simulate_run(study, tmp_path):
    table, out = study
    sc = load_scenario(_short(tmp_path))
    spec = dataclasses.replace(sc.simulation, slf=32.0, implementation=ImplementationSpec(integration="euler"))
    sc = dataclasses.replace(sc, simulation=spec)
    trial = simulate(sc, draw_errors(sc, 0), rates=Rates(64, 64, 32), noise_seed=np.random.SeedSequence(0).spawn(1)[0])
    ft = 0.3048
    row = table["euler", "32 Hz"]
    assert abs(float(row["dr_N [ft]"]) - abs(trial.errors[-1, 6]) / ft) < 1e-9 * abs(trial.errors[-1, 6] / ft)
    points = sorted(p.name for p in (out / "points").iterdir())
    assert len(points) == 6 and all((out / "points" / p / "errors.csv").exists() for p in points)


def test_peak_is_at_least_the_terminal_error(tmp_path):
    path = _short(tmp_path)
    doc = read_yaml(path)
    doc["time"] = {"duration": "8 s", "step": "1 s"}
    settings = [parse_set("simulation.mechanization.integration=euler")]
    end, peak = (run_sweep(doc, settings, ["dv_N", "dr_N"], at=at, simulate=True)[0] for at in ("end", "peak"))
    assert end.error is None and peak.error is None
    assert peak.outputs["dv_N"] >= end.outputs["dv_N"] > 0


def test_simulation_options_refused_where_they_do_not_apply(tmp_path):
    path = _short(tmp_path)
    runner = CliRunner()
    lab = str(ROOT / "scenarios" / "lab_anaheim.yaml")
    result = runner.invoke(
        main, ["sweep", lab, "--set", "site.latitude=10 deg", "--trials", "3", "-o", str(tmp_path / "a")]
    )
    assert result.exit_code == 2 and "--trials: only for a simulated sweep" in result.output
    result = runner.invoke(
        main, ["sweep", str(path), "--set", "simulation.slf=16 Hz", "--model", "exact", "-o", str(tmp_path / "b")]
    )
    assert result.exit_code == 2 and "--model: not for a simulated sweep" in result.output
    result = runner.invoke(main, ["sweep", str(path), "--set", "simulation.mechanization.integraton=euler"])
    assert result.exit_code == 2 and "did you mean 'simulation.mechanization.integration'" in result.output
