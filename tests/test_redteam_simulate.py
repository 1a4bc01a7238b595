"""Red team: keys the direct simulation and the Python API once accepted and then did not use.

Every row was once accepted silently and flown as if the key were absent (``simulate`` with
attitude events or ``errors.initial: from_alignment``, a measurement at 1e-9 s dropped), or
accepted by the API where the loader refuses it (a latitude at the pole, a C_ML of zeros, 2.9
trials run as 2). Each is now refused by key: on the command line in one line, exit code 2,
nothing written; in Python with the package's typed error.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from lab import lab_document, lab_loaded

from micron_cov import propagate, scenario_from_dict
from micron_cov.cli import main
from micron_cov.errors import ArgumentTypeError, MicronCovError, ScenarioError
from micron_cov.mcsp import Rates, TrialErrors, simulate, simulate_ensemble, simulate_trials

FAST = Rates(8.0, 8.0, 4.0)
HEADING_180 = {"euler": {"roll": "0 deg", "pitch": "0 deg", "heading": "180 deg"}}
ALIGNMENT = {
    "duration": "1 min",
    "zero_velocity": {"sigma": "1 mm/s", "every": "10 s"},
    "initial": {"psi": "1 deg", "velocity": "0.1 ft/s", "position": "100 ft"},
}


def short(**changes):
    """The lab case for 1 min at 30-s steps, 8/8/4 Hz loops, with top-level keys changed."""
    doc = lab_document()
    doc["time"] = {"duration": "1 min", "step": "30 s"}
    doc["simulation"] = {"tlf": "8 Hz", "flf": "8 Hz", "slf": "4 Hz"}
    for key, value in changes.items():
        if key == "initial":
            doc["errors"]["initial"] = value
        else:
            doc[key] = value
    return doc


#: name → (document, the key the refusal names, a fragment of its message)
SIMULATE_CASES = {
    "a 180-deg heading change at 10 s": (
        short(events=[{"at": "10 s", "attitude": HEADING_180}]),
        "events",
        "does not fly attitude events",
    ),
    "errors.initial: from_alignment": (
        short(alignment=ALIGNMENT, initial="from_alignment"),
        "errors.initial",
        "does not start from an alignment's covariance",
    ),
    "position fixes": (
        short(measurements=[{"type": "position", "sigma": "10 m", "every": "30 s"}]),
        "measurements",
        "no measurement updates",
    ),
}


def one_line(res, key, out):
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"micron-cov: error: {key}") and "Traceback" not in res.output, (
        res.output
    )
    assert not out.exists()
    return lines[0]


@pytest.mark.parametrize("name", SIMULATE_CASES)
@pytest.mark.parametrize("trials", ["1", "3"])
def test_simulate_refuses_a_key_it_would_not_fly(tmp_path, name, trials):
    doc, key, says = SIMULATE_CASES[name]
    path, out = tmp_path / "s.yaml", tmp_path / "out"
    path.write_text(yaml.safe_dump(doc))
    res = CliRunner().invoke(main, ["simulate", str(path), "-o", str(out), "--trials", trials])
    assert says in one_line(res, key, out)


@pytest.mark.parametrize("name", SIMULATE_CASES)
def test_the_api_refuses_what_simulate_refuses(name):
    doc, key, says = SIMULATE_CASES[name]
    sc = scenario_from_dict(copy.deepcopy(doc))
    times = np.array([0.0, 30.0, 60.0])
    calls = (
        lambda: simulate(sc, TrialErrors(), times, rates=FAST),
        lambda: simulate_trials(sc, [TrialErrors()], times, rates=FAST),
        lambda: simulate_ensemble(sc, 0, 2, times, rates=FAST),
    )
    for call in calls:
        with pytest.raises(ScenarioError, match=says) as caught:
            call()
        assert caught.value.path == key


#: name → the measurement's times that would fall on t = 0 (the state at 0 s, where no update is made)
EARLY = {
    "at 1e-9 s": {"at": ["1e-9 s"]},
    "at 1e-12 s": {"at": ["1e-12 s", "30 s"]},
    "every 1e-9 s until 1e-9 s": {"every": "1e-9 s", "until": "1e-9 s"},
}


@pytest.mark.parametrize("name", EARLY)
@pytest.mark.parametrize("command", ["check", "propagate"])
def test_a_measurement_at_the_start_is_refused_by_key_as_an_event_there_is(tmp_path, name, command):
    times = EARLY[name]
    doc = short(measurements=[{"type": "position", "sigma": "10 m", **times}])
    path, out = tmp_path / "m.yaml", tmp_path / "out"
    path.write_text(yaml.safe_dump(doc))
    res = CliRunner().invoke(main, [command, str(path)] + (["-o", str(out)] if command != "check" else []))
    key = "measurements[0].at" if "at" in times else "measurements[0].every"
    assert "inside the run" in one_line(res, key, out)


def test_a_measurement_just_after_the_tolerance_is_applied():
    doc = short(measurements=[{"type": "position", "sigma": "10 m", "at": ["1e-6 s"]}])
    result = propagate(scenario_from_dict(doc))
    assert [u.time for u in result.updates] == [pytest.approx(1e-6, abs=1e-12)]


@pytest.mark.parametrize("trials", [2.9, 2.0, "3", True, None])
def test_an_ensemble_of_a_count_that_is_not_a_whole_number_is_refused(trials):
    sc = scenario_from_dict(short())
    with pytest.raises(ArgumentTypeError, match="trials: expected a whole number"):
        simulate_ensemble(sc, 0, trials, np.array([0.0, 30.0]), rates=FAST)


#: name → (fields replaced in the lab Scenario, the key the refusal names)
API_SCENARIOS = {
    "latitude at the pole": ({"latitude": math.pi / 2}, "site.latitude"),
    "latitude nan": ({"latitude": math.nan}, "site.latitude"),
    "C_ML of zeros": ({"C_ML": np.zeros((3, 3))}, "attitude.C_ML"),
    "C_ML a reflection": ({"C_ML": -np.eye(3)}, "attitude.C_ML"),
    "parallel spin axes": ({"gamma2": np.array([0.0, 0.0, -1.0])}, "rsa.gamma2"),
    "a zero spin axis": ({"gamma1": np.zeros(3)}, "rsa.gamma1"),
    "a zero step": ({"step": 0.0}, "time.step"),
    "a step longer than the run": ({"step": 2e5}, "time.step"),
    "an unknown model": ({"model": "micron46"}, "model"),
    "a negative tau": ({"tau_vertical": -1.0}, "vertical_channel.tau"),
    "an event after the end": ({"events": (("EVENT", 5e4),)}, "events[0].at"),
}


@pytest.mark.parametrize("name", API_SCENARIOS)
def test_a_scenario_made_in_python_meets_the_loaders_limits(name):
    from micron_cov.scenario.spec import AttitudeEvent

    fields, key = API_SCENARIOS[name]
    lab = lab_loaded()
    if "events" in fields:
        fields = {"events": (AttitudeEvent(fields["events"][0][1], lab.C_ML),)}
    with pytest.raises(ScenarioError) as caught:
        propagate(dataclasses.replace(lab, **fields))
    assert caught.value.path == key and isinstance(caught.value, MicronCovError)


def test_every_shipped_scenario_still_loads():
    from pathlib import Path

    from micron_cov import load_scenario

    for path in sorted((Path(__file__).resolve().parents[1] / "scenarios").glob("*.yaml")):
        assert load_scenario(path).name
