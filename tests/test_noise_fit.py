"""From simulation back to covariance: equivalent white noise of an ensemble (micron_cov.mcsp.noise_fit).

The synthetic ensemble is the laboratory at rest with a known angle random walk (0.01 deg/√hr)
and velocity random walk (50 µg/√Hz) and nothing else, which the MCSP samples at the truth step
(docs/mcsp.md, "Errors and outputs"); fitted against the same scenario without them, the fit
must recover both levels within its stated (bootstrap) uncertainty, and ``propagate`` of the
scenario with the written fragment merged must put the ensemble's RMS inside its χ² band over
the fitted span.
"""

from __future__ import annotations

import functools
import math
import pathlib

import numpy as np
import pytest
from click.testing import CliRunner

from micron_cov.analysis.montecarlo import rms_band
from micron_cov.analysis.propagate import propagate
from micron_cov.cli import main
from micron_cov.mcsp import Rates
from micron_cov.mcsp.ensemble import simulate_ensemble
from micron_cov.mcsp.noise_fit import FIT_STATES, fit_white_noise, noise_fragment
from micron_cov.scenario.loader import scenario_from_dict
from micron_cov.scenario.yaml_safe import read_yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
ARW = math.radians(0.01) / 60.0  # 0.01 deg/√hr [rad/√s]
VRW = 50e-6 * 9.80665  # 50 µg/√Hz [m/s/√s]
TRIALS = 60
STATES = ("psi_N", "psi_E", "psi_D", "dv_N", "dv_E", "dv_D", "dr_N", "dr_E", "dr_D")


def doc(noise=True, instruments=None):
    """The laboratory at rest, perfect MESGs, 2 min at 4 Hz loops; optionally ARW and VRW."""
    d = read_yaml(ROOT / "scenarios" / "vibration_baseline.yaml")
    d["name"] = "lab_noise"
    d["instruments"] = instruments or [str(ROOT / "models" / "mesg_perfect.yaml")]
    d["errors"] = {"angle_random_walk": "0.01 deg/sqrt(hr)", "velocity_random_walk": "50 ug/sqrt(Hz)"} if noise else {}
    d["time"] = {"duration": "120 s", "step": "4 s"}
    d["simulation"] = {"tlf": "4 Hz", "flf": "4 Hz", "slf": "4 Hz"}
    return d


@functools.cache
def _fitted():
    truth = scenario_from_dict(doc(True), base_dir=ROOT / "scenarios")
    bare = scenario_from_dict(doc(False), base_dir=ROOT / "scenarios")
    ens = simulate_ensemble(truth, 7, TRIALS, rates=Rates(4, 4, 4), keep=True)
    return bare, ens, fit_white_noise(bare, ens.times, ens.errors)


def test_known_levels_are_recovered_within_their_uncertainty():
    _, _, fit = _fitted()
    assert abs(fit.angle_random_walk - ARW) < 3 * fit.angle_random_walk_sigma
    assert abs(fit.velocity_random_walk - VRW) < 3 * fit.velocity_random_walk_sigma
    # the stated uncertainty is that of 60 trials (~1/√(2N) = 9 %), not a band wide enough for anything
    assert fit.angle_random_walk_sigma < 0.2 * ARW and fit.velocity_random_walk_sigma < 0.25 * VRW


def test_fragment_carries_the_fit_into_propagate_inside_the_chi2_band(tmp_path):
    bare, ens, fit = _fitted()
    (tmp_path / "noise_fit.yaml").write_text(noise_fragment(fit, "lab_noise"), encoding="utf-8")
    merged = doc(False, instruments=[str(ROOT / "models" / "mesg_perfect.yaml"), str(tmp_path / "noise_fit.yaml")])
    sc = scenario_from_dict(merged, base_dir=ROOT / "scenarios")
    assert sc.errors["angle_random_walk"][0] == pytest.approx(fit.angle_random_walk, rel=1e-5)
    result = propagate(sc)
    assert np.allclose(result.times, ens.times)
    cols = [STATES.index(s) for s in FIT_STATES]
    sigma = result.rms[1:, [result.index(s) for s in FIT_STATES]]
    rms = ens.rms[1:, cols]
    level = 1 - 1e-3 / sigma.size  # Bonferroni over the grid: a correct σ fails anywhere with p ≤ 1e-3
    lo, hi = rms_band(sigma, TRIALS, level)
    assert np.all((rms >= lo) & (rms <= hi))
    # the same check catches a level off by a factor of 2 (σ 40 % low on the random walks)
    lo2, hi2 = rms_band(sigma / 2, TRIALS, level)
    assert not np.all((rms >= lo2) & (rms <= hi2))


def test_command_writes_the_fragment_and_refuses_a_single_trial(tmp_path):
    path = tmp_path / "lab_noise.yaml"
    import yaml

    path.write_text(yaml.safe_dump(doc(True)), encoding="utf-8")
    runner = CliRunner()
    bad = runner.invoke(main, ["simulate", str(path), "--fit-noise", "-o", str(tmp_path / "one"), "-q"])
    assert bad.exit_code == 2 and "--fit-noise" in bad.output and not (tmp_path / "one").exists()
    out = tmp_path / "ens"
    ok = runner.invoke(main, ["simulate", str(path), "--trials", "5", "--fit-noise", "-o", str(out), "--yes"])
    assert ok.exit_code == 0, ok.output
    assert "equivalent white noise" in ok.output
    text = (out / "noise_fit.yaml").read_text(encoding="utf-8")
    assert "angle_random_walk" in text and "velocity_random_walk" in text
