"""The laboratory scenario of §3.3.3, as the tests use it: loaded from the shipped file.

``scenarios/lab_anaheim.yaml`` (with ``models/mesg_nominal.yaml``) is the one
definition of the lab case: Anaheim, latitude 33.835°, C_ML of Eq. (3.3-8)
orthonormalised, γ1 up, γ2 north, 12 h at 60 s, the stated error levels. The
tests take it from there, as a Scenario (:func:`lab_scenario`) or as the parsed
document (:func:`lab_document`) where a test needs a document to modify.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
from pathlib import Path

import numpy as np

from micron_cov import load_scenario
from micron_cov.scenario.spec import AttitudeEvent

ROOT = Path(__file__).resolve().parents[1]
LAB_FILE = ROOT / "scenarios" / "lab_anaheim.yaml"


@functools.lru_cache(maxsize=1)
def lab_loaded():
    """The lab scenario exactly as ``load_scenario`` reads the shipped file (do not modify)."""
    return load_scenario(LAB_FILE)


def lab_document():
    """The lab case as a fresh, self-contained scenario document (a dict to modify).

    Returns
    -------
    dict
        ``Scenario.document`` of the shipped file: what the YAML loader read,
        with the instrument file's errors merged in, so that
        ``scenario_from_dict(lab_document())`` is the lab scenario.
    """
    return copy.deepcopy(lab_loaded().document)


#: 1σ of every error source of the lab scenario [SI], as loaded.
LAB_ERRORS = {key: np.array(value) for key, value in lab_loaded().errors.items()}


def _errors(given, loaded):
    """``given`` σ's (SI, scalars broadcast over a triad); every source not given is zero."""
    out = {key: np.zeros_like(value) for key, value in loaded.items()}
    for key, value in given.items():
        if key not in out:
            raise KeyError(f"no error source block {key!r}; known: {', '.join(out)}")
        out[key] = np.broadcast_to(np.asarray(value, float), out[key].shape).copy()
    return out


def lab_scenario(**overrides):
    """The lab scenario, with some fields replaced.

    Parameters
    ----------
    **overrides
        Scenario fields (``duration`` [s], ``step`` [s], ``latitude`` [rad],
        ``model``, ``C_ML``, ``gamma1``, ``gamma2``, ``constants``,
        ``mass_unbalance_coefficient`` [rad·s/m], ``tau_vertical`` [s], ``zeta``)
        and: ``errors`` (block key → σ [SI]; blocks not given are zero),
        ``tau_drift`` and ``tau_acc`` [s] (correlation times of the random drift
        and the accelerometer random error), ``events`` ((t [s], C_ML) pairs).

    Returns
    -------
    Scenario
        Named ``lab_anaheim``; with overrides, no longer tied to the file's
        document.
    """
    lab = lab_loaded()
    if not overrides:
        return lab
    fields = {"document": {}, "source": None}
    times = dict(lab.correlation_times)
    for key, value in overrides.items():
        if key == "errors":
            fields["errors"] = _errors(value, lab.errors)
        elif key == "tau_drift":
            times["random_drift"] = np.full(3, float(value))
        elif key == "tau_acc":
            times["accelerometer.random"] = np.full(3, float(value))
        elif key == "events":
            fields["events"] = tuple(AttitudeEvent(t, np.asarray(c, float)) for t, c in value)
        elif key in ("gamma1", "gamma2"):
            fields[key] = np.asarray(value, float) / np.linalg.norm(value)
        elif key == "C_ML":
            fields[key] = np.asarray(value, float)
        else:
            fields[key] = value
    return dataclasses.replace(lab, correlation_times=times, **fields)
