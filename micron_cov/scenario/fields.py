"""The loader's checks of a Scenario's fields, for a Scenario built or replaced in Python.

:func:`micron_cov.scenario.loader.load_scenario` refuses a pole, a matrix that is not a rotation,
parallel spin axes, a non-positive step … by key; a :class:`~micron_cov.scenario.spec.Scenario`
made directly (``Scenario(...)``, ``dataclasses.replace(lab, latitude=math.pi / 2)``) is held to
the same limits by :func:`check_fields`, which ``Scenario.__post_init__`` runs. The messages name
the scenario-file key the field comes from, as the loader's do (the model name is checked where
the model is built, :func:`micron_cov.models.registry.build_model`). Fields the loader only
normalises (a C_ML a little off orthonormal, spin axes of other lengths) are left as given.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ScenarioError, shorten
from ..frames import rotation_defect

#: The loader's limits, which a Scenario made in Python meets too.
POLE_LIMIT = math.pi / 2 - 1e-12  # largest |latitude| accepted [rad]; the level frame is undefined at a pole
ORTHONORMAL_TOL = 1e-12  # largest |CᵀC − I| accepted as a rotation unchanged [-]
NOT_A_ROTATION = 0.05  # largest |CᵀC − I| that is orthonormalised [-]
PARALLEL_RSA = 0.999  # largest |γ1·γ2| accepted [-]
ZERO_LENGTH = 1e-9  # shortest RSA vector accepted before normalisation [-]

__all__ = ["check_fields"]


def check_fields(scenario):
    """Refuse a Scenario whose fields the loader would refuse.

    Parameters
    ----------
    scenario : Scenario
        Any Scenario (the loader's pass unchanged).

    Raises
    ------
    ScenarioError
        Naming the key of the scenario file the field comes from (``site.latitude``,
        ``attitude.C_ML``, ``rsa.gamma2``, ``time.step``, ``errors.…``, ``events[i].at`` …).
    """
    duration, step = _positive(scenario.duration, "time.duration"), _positive(scenario.step, "time.step")
    if step > duration:
        raise ScenarioError(
            "time.step", f"expected a step no longer than the duration ({duration:g} s), got {step:g} s"
        )
    if scenario.output_step is not None:
        _positive(scenario.output_step, "time.output_step")
    latitude = _finite(scenario.latitude, "site.latitude")
    if not scenario.moving and not abs(latitude) < POLE_LIMIT:
        raise ScenarioError(
            "site.latitude",
            f"expected a latitude strictly between -90 deg and 90 deg (the "
            f"north-slaved level frame is undefined at the poles), got "
            f"{math.degrees(latitude)!r} deg",
        )
    _rotation(scenario.C_ML, "mount.C_MB" if scenario.moving and scenario.C_MB is not None else "attitude.C_ML")
    if scenario.C_MB is not None:
        _rotation(scenario.C_MB, "mount.C_MB")
    axes = []
    for name in ("gamma1", "gamma2"):
        vector = np.asarray(getattr(scenario, name), float)
        if vector.shape != (3,) or not np.all(np.isfinite(vector)) or not np.linalg.norm(vector) > ZERO_LENGTH:
            raise ScenarioError(
                f"rsa.{name}",
                f"expected a spin-axis direction (a finite non-zero 3-vector), "
                f"got {shorten(repr(getattr(scenario, name)))}",
            )
        axes.append(vector / np.linalg.norm(vector))
    cosine = float(axes[0] @ axes[1])
    if abs(cosine) > PARALLEL_RSA:
        raise ScenarioError(
            "rsa.gamma2",
            f"expected a spin axis not parallel to gamma1 (|γ1·γ2| <= {PARALLEL_RSA}), got γ1·γ2 = {cosine:.6f}",
        )
    _positive(scenario.tau_vertical, "vertical_channel.tau")
    _positive(scenario.zeta, "vertical_channel.zeta")
    for key, sigma in dict(scenario.errors).items():
        values = np.asarray(sigma, float)
        if not np.all(np.isfinite(values)):
            raise ScenarioError(f"errors.{key}", f"expected finite 1σ values, got {shorten(repr(sigma))}")
    for key, taus in dict(scenario.correlation_times).items():
        values = np.asarray(taus, float)
        if np.any(np.isnan(values)) or np.any(values < 0):
            raise ScenarioError(
                f"errors.{key}.correlation_time", f"expected times of 0 s or more, got {shorten(repr(taus))}"
            )
    for i, event in enumerate(scenario.events):
        at = _finite(getattr(event, "time", math.nan), f"events[{i}].at")
        if not 0 < at < duration:
            raise ScenarioError(
                f"events[{i}].at", f"expected a time inside the run (0 s < at < {duration:g} s), got {at:g} s"
            )
        _rotation(event.C_ML, f"events[{i}].attitude.C_ML")


def _finite(value, key):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(key, f"expected a number, got {shorten(repr(value))}") from None
    if not math.isfinite(value):
        raise ScenarioError(key, f"expected a finite number, got {value!r}")
    return value


def _positive(value, key):
    value = _finite(value, key)
    if not value > 0:
        raise ScenarioError(key, f"expected a positive value, got {value!r}")
    return value


def _rotation(matrix, key):
    """Refuse what the loader refuses as ``not a rotation`` (it orthonormalises anything closer)."""
    try:
        m = np.asarray(matrix, float)
    except (TypeError, ValueError):
        m = None
    if m is None or m.shape != (3, 3) or not np.all(np.isfinite(m)):
        raise ScenarioError(key, f"not a rotation: expected a finite 3 × 3 matrix, got {shorten(repr(matrix))}")
    defect, det = rotation_defect(m), float(np.linalg.det(m))
    if not (det > 0 and defect < NOT_A_ROTATION):
        raise ScenarioError(
            key,
            f"not a rotation: expected an orthonormal matrix with determinant +1 "
            f"(largest |CᵀC−I| below {NOT_A_ROTATION}), got largest |CᵀC−I| "
            f"{defect:.3g} and determinant {det:.6g}",
        )
