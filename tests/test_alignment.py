"""Stationary alignment: levelling and gyrocompassing limits, the hand-off to a run, bad input.

docs/alignment.md. The closed forms are checked twice: the code's limits against the
textbook formulas (σ_a/g, ε_E/(Ω cos φ) with the tilt coupling), and the covariance run
against the limits, in arcsec.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import pathlib

import numpy as np
import pytest
from click.testing import CliRunner

from micron_cov import sources as src
from micron_cov.analysis.alignment import align, alignment_scenario, run_start
from micron_cov.analysis.budget import error_budget
from micron_cov.analysis.montecarlo import monte_carlo
from micron_cov.analysis.propagate import propagate
from micron_cov.cli import main
from micron_cov.engine.factored import raw_covariance
from micron_cov.engine.runner import Run, walk
from micron_cov.engine.updates import joseph_update
from micron_cov.errors import ScenarioError
from micron_cov.models.measurements import measurement_noise, observation_matrix
from micron_cov.scenario.loader import load_scenario, scenario_from_dict
from micron_cov.validation.direct import DirectConsumer

ROOT = pathlib.Path(__file__).resolve().parent.parent
ARCSEC = math.pi / (180.0 * 3600.0)
DEG_PER_HR = math.pi / (180.0 * 3600.0)
G0, EARTH_RATE, RADIUS = 9.80665, 7.292115e-5, 6378137.0
FT = 0.3048

#: A navigator whose gyro drift is constant in L: case axes on N, E, D, MESG 1 spin axis down, and
#: MESG 1 and 2 drifts of one realisation (p_raw below), so the polar term δP_C (rule R4) is zero.
TEXTBOOK = {
    "name": "textbook",
    "model": "micron45",
    "site": {"latitude": "45 deg"},
    "attitude": {"C_ML": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
    "rsa": {"gamma1": [0, 0, -1], "gamma2": [1, 0, 0]},
    "time": {"duration": "2 hr", "step": "60 s"},
    "errors": {
        "initial": "from_alignment",
        "mesg1": {"bias_drift": "0.01 deg/hr"},
        "mesg2": {"bias_drift": "0.01 deg/hr"},
        "accelerometer": {"bias": "50 ug"},
    },
    "alignment": {
        "duration": "1 hr",
        "zero_velocity": {"sigma": "1 mm/s", "every": "10 s"},
        "initial": {
            "psi": ["1 deg", "1 deg", "10 deg"],
            "velocity": "0.1 ft/s",
            "position": ["100 ft", "100 ft", "50 ft"],
        },
        "output_step": "60 s",
    },
}


def textbook(**alignment):
    doc = copy.deepcopy(TEXTBOOK)
    doc["alignment"].update(alignment)
    return scenario_from_dict(doc)


def one_realisation(scenario):
    """P_raw with MESG 1 and MESG 2 bias drifts fully correlated per axis (ε_B1 = ε_B2)."""
    p = raw_covariance(alignment_scenario(scenario))
    names = [s.name for s in src.constant_sources(scenario)]
    for axis in "xyz":
        i, j = names.index(f"mesg1.bias_drift.{axis}"), names.index(f"mesg2.bias_drift.{axis}")
        p[i, j] = p[j, i] = math.sqrt(p[i, i] * p[j, j])
    return p


@pytest.fixture(scope="module")
def aligned():
    s = textbook()
    return s, align(s, p_raw=one_realisation(s))


def test_limits_are_the_textbook_closed_forms(aligned):
    s, a = aligned
    phi = s.latitude
    tilt = math.hypot(50e-6, 100 * FT / RADIUS)  # σ_a/g with the position error's gravity tilt σ_r/R
    eps = 0.01 * DEG_PER_HR
    gyro = math.hypot(eps / (EARTH_RATE * math.cos(phi)), math.tan(phi) * tilt)
    assert a.limits["tilt_N"] == pytest.approx(tilt, rel=1e-9)
    assert a.limits["gyrocompass"] == pytest.approx(gyro, rel=1e-9)
    assert a.limits["gyrocompass"] / ARCSEC == pytest.approx(194.2139, abs=1e-4)
    # the starting σ is information too: combined harmonically
    assert a.limits["psi_D"] == pytest.approx((gyro**-2 + math.radians(10) ** -2) ** -0.5, rel=1e-9)


def test_tilt_reaches_sigma_a_over_g(aligned):
    _, a = aligned
    for name in ("psi_N", "psi_E"):
        assert abs(a.rms_of(name)[-1] - a.limits[name]) < 0.01 * ARCSEC, name
    assert a.rms_of("psi_N")[0] == pytest.approx(math.radians(1.0))


def test_azimuth_reaches_the_gyrocompass_limit(aligned):
    _, a = aligned
    final = a.rms_of("psi_D")[-1]
    assert abs(final - a.limits["psi_D"]) < 0.1 * ARCSEC
    above = (a.rms_of("psi_D") - a.limits["psi_D"]) / ARCSEC
    assert above[int(np.searchsorted(a.times, 300.0))] > 1.0  # it converges: 1.3 arcsec above after 5 min,
    assert above[int(np.searchsorted(a.times, 540.0))] < 0.1  # within 0.1 arcsec after 9 min (docs/alignment.md)
    assert a.diagnostics["psd"] and a.diagnostics["n_updates"] == 360


def test_perfect_zero_velocity_updates_reach_the_limits_at_once():
    s = textbook(zero_velocity={"sigma": "1e-3 mm/s", "every": "10 s"}, duration="20 min")
    a = align(s, p_raw=one_realisation(s))
    at_5min = int(np.searchsorted(a.times, 300.0))
    for name in ("psi_N", "psi_E", "psi_D"):
        assert abs(a.rms_of(name)[at_5min] - a.limits[name]) < 0.1 * ARCSEC, name
        assert abs(a.rms_of(name)[-1] - a.limits[name]) < 0.01 * ARCSEC, name
    assert a.rms_of("dv_N")[-1] < 1e-6  # the velocity error held below the update σ
    assert a.diagnostics["psd"]


def test_a_noisier_update_leaves_the_azimuth_further_from_its_limit(aligned):
    s, a = aligned
    coarse = textbook(zero_velocity={"sigma": "10 mm/s", "every": "10 s"})
    b = align(coarse, p_raw=one_realisation(coarse))
    at_5min = int(np.searchsorted(a.times, 300.0))
    assert b.rms_of("psi_D")[at_5min] > a.rms_of("psi_D")[at_5min] + 10 * ARCSEC  # slower to converge
    assert abs(b.rms_of("psi_D")[-1] - b.limits["psi_D"]) < 0.1 * ARCSEC  # to the same limit
    assert b.limits == a.limits  # the limit depends on the instruments, not on the updates


def test_a_heading_aid_bounds_the_azimuth():
    s = textbook(heading={"sigma": "20 arcsec", "every": "60 s"})
    a = align(s, p_raw=one_realisation(s))
    assert a.rms_of("psi_D")[-1] < 20 * ARCSEC / math.sqrt(2)  # many 20-arcsec fixes, well below one


def direct_from(scenario, joint):
    """The textbook loop P_z ← Φ_z P_z Φ_zᵀ + Q_k started from an explicitly given P_z."""
    run = Run(dataclasses.replace(scenario, from_alignment=False))
    consumer = DirectConsumer(run)
    consumer.big = joint.copy()
    consumer.rows = [np.diag(joint)[: consumer.n].copy()]
    walk(run, consumer)
    return np.array(consumer.rows)


@pytest.mark.parametrize("model, with_event", [("micron45", False), ("micron45", True), ("exact", True)])
def test_handoff_reproduces_a_run_started_from_the_full_p0(model, with_event):
    doc = copy.deepcopy(TEXTBOOK)
    doc["errors"].update(
        {
            "mesg1": {"bias_drift": "0.01 deg/hr", "aro_scale_factor": "0.1 mrad"},
            "random_drift": {"sigma": "0.002 deg/hr", "correlation_time": "1 hr"},
            "accelerometer": {"bias": "50 ug", "random": {"sigma": "10 ug", "correlation_time": "10 min"}},
        }
    )
    if with_event:  # an attitude change remaps the constant sources through T_r
        doc["events"] = [
            {"at": "1 hr", "attitude": {"euler": {"roll": "0 deg", "pitch": "0 deg", "heading": "90 deg"}}}
        ]
    doc["model"] = model
    s = scenario_from_dict(doc)
    result = propagate(s)
    expected = direct_from(s, align(s).joint)
    peak = expected.max(axis=0)
    assert np.all(peak[:9] > 0)
    worst = np.abs(result.variance - expected).max(axis=0)
    assert np.all(worst <= 1e-9 * peak + 1e-30), result.names[int(np.argmax(worst / (peak + 1e-30)))]


def test_the_analysis_aligns_and_the_engine_is_handed_the_start():
    s = textbook()
    with pytest.raises(ValueError, match="starts from its alignment.*joint0"):
        Run(s)  # never silently from the scenario's sources
    joint = run_start(s)
    assert np.array_equal(joint, align(s).joint)
    run = Run(s, joint0=joint)
    n = len(run.model.states)
    d = np.sqrt(np.diag(joint)[:n])  # P0 = L_x L_xᵀ (a rank-revealing factor): 1e-9 of √(P_ii P_jj)
    assert np.all(np.abs(run.initial().covariance()[0] - joint[:n, :n]) <= 1e-9 * np.outer(d, d))
    with pytest.raises(ValueError, match="joint0 must be"):
        Run(s, joint0=joint[:-1, :-1])
    assert run_start(dataclasses.replace(s, from_alignment=False)) is None
    with pytest.raises(TypeError, match="expected a Scenario"):
        run_start("scenarios/lab_alignment.yaml")


def test_the_handoff_carries_the_correlations():
    s = load_scenario(ROOT / "scenarios" / "lab_alignment.yaml")
    s = dataclasses.replace(s, duration=3 * 3600.0)
    joint = align(s).joint
    result = propagate(s)
    diagonal = direct_from(s, np.diag(np.diag(joint)))  # the same σ, no correlations
    assert result.variance[0] == pytest.approx(diagonal[0], rel=1e-12)
    psi_n = result.index("psi_N")
    assert math.sqrt(result.variance[-1, psi_n]) < 0.8 * math.sqrt(diagonal[-1, psi_n])


def test_lab_alignment_prints_its_azimuth():
    s = load_scenario(ROOT / "scenarios" / "lab_alignment.yaml")
    a = align(s)
    final = a.rms_of("psi_D")[-1] / (60 * ARCSEC)
    assert 2.0 < final < 4.0  # docs/alignment.md: inside the N57A's 4-min target
    assert a.rms_of("psi_N")[-1] / ARCSEC == pytest.approx(10.72, abs=0.01)
    terminal = propagate(s).terminal_rms_si()  # docs/alignment.md: the 12-hour run from the alignment
    assert terminal["psi_N"] / ARCSEC == pytest.approx(212.32, abs=0.01)
    assert terminal["dr_E"] / 1852.0 == pytest.approx(3.5455, abs=1e-4)


# --- the command and bad input ---------------------------------------------------------------
def test_align_command_writes_its_files(tmp_path):
    out = tmp_path / "al"
    r = CliRunner().invoke(main, ["align", str(ROOT / "scenarios" / "lab_alignment.yaml"), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "limit" in r.output and "psi_D [arcmin]" in r.output
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["alignment.csv", "summary.json"]
    header = (out / "alignment.csv").read_text().splitlines()[0]
    assert header.startswith("t [s],psi_N [arcsec],psi_E [arcsec],psi_D [arcsec]")
    assert len((out / "alignment.csv").read_text().splitlines()) == 1 + 61


def write(tmp_path, doc):
    import yaml

    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


BAD = [
    (lambda d: d["alignment"]["zero_velocity"].update(sigma="0 mm/s"), "alignment.zero_velocity.sigma"),
    (lambda d: d["alignment"]["zero_velocity"].update(every="2 hr"), "alignment.zero_velocity.every"),
    (lambda d: d["alignment"].update(duration="55 s"), "alignment.duration"),
    (lambda d: d["alignment"].update(heading={"sigma": "1 arcmin", "every": "15 s"}), "alignment.heading.every"),
    (lambda d: d["alignment"].pop("initial"), "alignment.initial"),
    (lambda d: d["alignment"].update(speed="1 m/s"), "alignment.speed"),
    (lambda d: d.pop("alignment"), "errors.initial"),
    (lambda d: d["errors"].update(initial="from_alignmnet"), "errors.initial"),
]


@pytest.mark.parametrize("spoil, key", BAD)
def test_bad_alignment_input_names_the_key(tmp_path, spoil, key):
    doc = copy.deepcopy(TEXTBOOK)
    spoil(doc)
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(doc)
    assert info.value.path == key
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["align", str(write(tmp_path, doc)), "-o", str(out)])
    assert r.exit_code == 2 and key in r.output and not out.exists()


def test_a_moving_scenario_is_refused_for_alignment():
    doc = copy.deepcopy(TEXTBOOK)
    for key in ("site", "attitude"):
        doc.pop(key)
    doc["trajectory"] = {"table": {"latitude": "45 deg", "yaw_rate": "1 deg/s", "duration": "2 hr"}}
    with pytest.raises(ScenarioError, match="at rest") as info:
        scenario_from_dict(doc)
    assert info.value.path == "alignment"


@pytest.mark.parametrize("with_event", [False, True])
def test_budget_from_the_alignment_is_the_residual_and_the_markov_sources(with_event):
    s = load_scenario(ROOT / "scenarios" / "lab_alignment.yaml")
    doc = copy.deepcopy(s.document)
    doc["time"]["duration"] = "2 hr"
    if with_event:
        doc["events"] = [
            {"at": "1 hr", "attitude": {"euler": {"roll": "0 deg", "pitch": "0 deg", "heading": "90 deg"}}}
        ]
    s = scenario_from_dict(doc)
    budget = error_budget(s, check=True)
    assert budget.names[0] == "alignment_residual" and budget.sources[0].group == "initial"
    assert budget.names[1:] == tuple(m.name for m in src.markov_sources(s)[: src.N_REPORT_MARKOV])  # no IMU noise
    assert budget.closure() < 1e-9  # the rows sum to the run from the alignment
    at_start = budget.variance[0]
    assert np.all(at_start[1:] == 0)  # the Markov rows hold only the noise after the hand-off
    np.testing.assert_allclose(at_start[0], np.diag(align(s).covariance)[:9], rtol=1e-12)


@pytest.mark.parametrize("aided, with_event", [(False, False), (True, True)])
@pytest.mark.slow
def test_montecarlo_from_the_alignment_matches_the_covariance(aided, with_event):
    """Samples drawn from the alignment's joint P_z ([x; r] = L ξ), corrected with the covariance
    run's gains when aided: the ensemble RMS lies in the χ² band of propagate's σ (family-wise 1e-3)."""
    s = aided_from_alignment("micron45", with_event)
    if not aided:
        s = dataclasses.replace(s, measurements=())
    mc = monte_carlo(s, 2000, 5)
    names = [m.name for m in mc.states][:9]
    inside = mc.inside(mc.familywise_level(1e-3, names), names)
    assert inside.all(), f"{np.count_nonzero(~inside)} points outside the band"
    np.testing.assert_allclose(mc.rms[0, :9] ** 2, np.diag(align(s).covariance)[:9], rtol=0.15)


def test_align_without_an_alignment_block_is_one_line(tmp_path):
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["align", str(ROOT / "scenarios" / "lab_anaheim.yaml"), "-o", str(out)])
    assert r.exit_code == 2 and "alignment" in r.output and not out.exists()


@pytest.mark.slow
def test_long_alignment_with_frequent_updates_stays_psd():
    s = load_scenario(ROOT / "scenarios" / "lab_alignment.yaml")
    doc = copy.deepcopy(s.document)
    doc["alignment"].update(duration="4 hr", zero_velocity={"sigma": "1 mm/s", "every": "1 s"})
    a = align(scenario_from_dict(doc))
    assert a.diagnostics["n_updates"] == 4 * 3600
    assert a.diagnostics["psd"] and a.diagnostics["min_scaled_eigenvalue"] > -1e-12
    assert np.array_equal(a.joint, a.joint.T)
    assert np.linalg.eigvalsh(a.joint).min() > -1e-12 * np.abs(np.diag(a.joint)).max()


# --- an aided run from its alignment ------------------------------------------------------------
class AidedDirect(DirectConsumer):
    """The textbook loop on z = [x; r] from an explicitly given P_z, with every measurement's
    Joseph update at its time, after the step that reaches it: the navigation filter's gain K of
    the state x (K = P_x Hᵀ S⁻¹) acts on x alone, the raw constants r are not estimated, so
    z ← A_z z − [K; 0] v with A_z = [[I − K H, 0], [0, I]] (as the aided run carries E[x rᵀ])."""

    def __init__(self, run, joint):
        super().__init__(run)
        self.big = joint.copy()
        self.rows = [np.diag(joint)[: self.n].copy()]
        names = [s.name for s in run.model.states]
        self.pending = sorted((float(t), i) for i, m in enumerate(run.scenario.measurements) for t in m.times)
        self.h = [
            np.hstack([observation_matrix(m, names, run.scenario.latitude), np.zeros((m.size, 29))])
            for m in run.scenario.measurements
        ]

    def advance(self, stretch):
        n = self.n
        qk = self.transitions.step(stretch.dt).q
        phi_z = np.eye(self.big.shape[0])
        for j, phi in enumerate(self.transitions.each_step(stretch)):
            phi_z[:n, :n] = phi
            big = phi_z @ self.big @ phi_z.T
            big[:n, :n] += qk
            while self.pending and self.pending[0][0] <= float(stretch.ends[j]) + 1e-6:
                i = self.pending.pop(0)[1]
                h, r = self.h[i], measurement_noise(self.run.scenario.measurements[i])
                gain = np.zeros((big.shape[0], h.shape[0]))
                gain[:n] = joseph_update(big[:n, :n], h[:, :n], r).K
                a_z = np.eye(big.shape[0]) - gain @ h
                big = a_z @ big @ a_z.T + gain @ r @ gain.T
            self.big = 0.5 * (big + big.T)
            if stretch.record[j]:
                self.rows.append(np.diag(self.big)[:n].copy())


def aided_from_alignment(model="micron45", with_event=False):
    doc = copy.deepcopy(TEXTBOOK)
    doc["errors"].update(
        {
            "random_drift": {"sigma": "0.002 deg/hr", "correlation_time": "1 hr"},
            "accelerometer": {
                "bias": "50 ug",
                "scale_factor": "100 ppm",
                "random": {"sigma": "10 ug", "correlation_time": "10 min"},
            },
            "altimeter": {"bias": "50 ft"},
        }
    )
    doc["measurements"] = [
        {"type": "position", "axes": "horizontal", "sigma": "30 m", "every": "20 min"},
        {"type": "heading", "sigma": "20 arcsec", "every": "30 min"},
    ]
    if with_event:
        doc["events"] = [
            {"at": "1 hr", "attitude": {"euler": {"roll": "0 deg", "pitch": "0 deg", "heading": "90 deg"}}}
        ]
    doc["model"] = model
    return scenario_from_dict(doc)


@pytest.mark.parametrize("model, with_event", [("micron45", False), ("micron45", True), ("exact", False)])
def test_an_aided_run_from_the_alignment_is_the_textbook_loop_from_its_covariance(model, with_event):
    s = aided_from_alignment(model, with_event)
    result = propagate(s)
    assert len(result.updates) == 6 + 4
    run = Run(dataclasses.replace(s, from_alignment=False))
    reference = AidedDirect(run, align(s).joint)
    walk(run, reference)
    expected = np.array(reference.rows)
    peak = expected.max(axis=0)
    worst = np.abs(result.variance - expected).max(axis=0)
    assert np.all(worst <= 1e-9 * peak + 1e-30), result.names[int(np.argmax(worst / (peak + 1e-30)))]
    unaided = propagate(dataclasses.replace(s, measurements=()))
    assert result.variance[-1, result.index("dr_N")] < 0.1 * unaided.variance[-1, unaided.index("dr_N")]


@pytest.mark.parametrize("with_event", [False, True])
def test_budget_of_an_aided_run_from_the_alignment_closes(with_event):
    s = aided_from_alignment("micron45", with_event)
    budget = error_budget(s, check=True)
    assert budget.names[0] == "alignment_residual"
    assert budget.names[1:7] == tuple(m.name for m in src.markov_sources(s)[: src.N_REPORT_MARKOV])
    assert budget.names[7:] == ("measurements[0].position", "measurements[1].heading")
    assert budget.closure() < 1e-9
    np.testing.assert_allclose(budget.variance[0, 0], np.diag(align(s).covariance)[:9], rtol=1e-12)
    assert np.all(budget.variance[0, 1:] == 0)
    fixes = budget.variance[-1, budget.names.index("measurements[0].position"), 6]  # the fixes' share of dr_N
    assert fixes > 0.1 * budget.full[-1, 6]  # at a fix the fixes' own noise is a large share of dr_N
