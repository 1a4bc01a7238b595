"""``micron-cov compare`` and its API: both models on one scenario."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from micron_cov.analysis.compare import compare_models, rms_ratio
from micron_cov.analysis.propagate import propagate
from micron_cov.cli import main
from micron_cov.output.compare_files import compare_summary, compare_table
from micron_cov.scenario.loader import load_scenario
from micron_cov.units import NM

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
NAV = ["psi_N", "psi_E", "psi_D", "dv_N", "dv_E", "dv_D", "dr_N", "dr_E", "dr_D"]


@pytest.fixture(scope="module")
def lab():
    return load_scenario(SCENARIOS / "lab_anaheim.yaml")


def test_ratio_is_one_where_models_agree(lab):
    comp = compare_models(lab, only="initial,accelerometer.bias")
    assert np.allclose(comp.ratio(), 1.0, rtol=1e-8, atol=0.0)


def test_table_holds_both_runs_and_their_ratio(lab):
    comp = compare_models(lab, only="aro")
    header, data = compare_table(comp)
    assert header[:4] == ["t [s]", "psi_N micron45 [arcsec]", "psi_N exact [arcsec]", "psi_N ratio [-]"]
    j = header.index("dr_N exact [nm]")
    alone = propagate(lab, model="exact", only="aro")
    assert np.allclose(data[:, j], alone.rms_of("dr_N") / NM, rtol=1e-12, atol=0.0)
    k = header.index("dr_N ratio [-]")
    assert np.allclose(data[1:, k], data[1:, j] / data[1:, j - 1], rtol=1e-12)
    # ARO does not drive ψ in either model: 0/0 is agreement, ratio 1
    assert np.all(data[:, header.index("psi_N ratio [-]")] == 1.0)
    summary = compare_summary(comp)
    assert summary["terminal_ratio"]["dr_N"] == pytest.approx(
        summary["terminal_rms_si"]["exact"]["dr_N"] / summary["terminal_rms_si"]["micron45"]["dr_N"], rel=1e-12
    )
    assert summary["terminal_ratio"]["dr_N"] != pytest.approx(1.0, abs=0.05)  # the ARO finding


def test_rms_ratio_conventions():
    assert np.array_equal(rms_ratio([0.0, 2.0, 1.0], [0.0, 1.0, 0.0])[:2], [1.0, 2.0])
    assert np.isnan(rms_ratio(1.0, 0.0))


@pytest.mark.slow
def test_cli_writes_csv_summary_and_plot(tmp_path):
    out = tmp_path / "cmp"
    res = CliRunner().invoke(main, ["compare", str(SCENARIOS / "fig_3_3_3.yaml"), "-o", str(out), "--plot"])
    assert res.exit_code == 0, res.output
    assert "dr_N" in res.output and "ratio" in res.output
    with open(out / "compare.csv") as fh:
        rows = list(csv.reader(fh))
    assert len(rows[0]) == 1 + 3 * 9 and rows[0][0] == "t [s]"
    assert len(rows) == 1 + 751
    doc = json.loads((out / "summary.json").read_text())
    assert set(doc["terminal_ratio"]) == set(NAV) and doc["models"] == ["micron45", "exact"]
    assert (out / "compare.png").stat().st_size > 10_000


def test_cli_bad_only_writes_nothing(tmp_path):
    out = tmp_path / "cmp"
    res = CliRunner().invoke(main, ["compare", str(SCENARIOS / "fig_3_3_3.yaml"), "-o", str(out), "--only", "mesg3"])
    assert res.exit_code == 2
    assert "--only" in res.output and "Traceback" not in res.output
    assert not out.exists()


def test_cli_scenario_micron45_cannot_run(tmp_path):
    """Unequal accelerometer correlation times suit only the exact model: exit 2, no files."""
    text = (SCENARIOS / "fig_3_3_3.yaml").read_text().replace("model: micron45", "model: exact")
    text += (
        '  accelerometer:\n    random:\n      sigma: "10 ug"\n      correlation_time: ["1 min", "10 min", "100 min"]\n'
    )
    path = tmp_path / "unequal.yaml"
    path.write_text(text)
    out = tmp_path / "cmp"
    res = CliRunner().invoke(main, ["compare", str(path), "-o", str(out)])
    assert res.exit_code == 2, res.output
    assert "correlation_time" in res.output
    assert not out.exists()
