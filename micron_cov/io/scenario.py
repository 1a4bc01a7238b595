"""Scenario files: the :class:`Scenario` object and its loader.

A scenario (docs/scenario.md) is read once, validated completely, and turned into
a frozen :class:`Scenario` whose every number is SI. Nothing downstream sees
units or YAML.

The whole file format is the table :data:`SCHEMA` below: every allowed key,
what kind of value it holds, and whether it is required. Validation walks the
document against that table (unknown keys, types, units, signs), then a few
functions check what involves more than one value (rotations, RSAs, times,
events, correlation times).

Extensions to the docs/scenario.md contract (all optional):

* ``instruments:`` -- a path or list of paths to instrument error-model files
  (relative to the scenario's directory) with keys ``name``, ``description``
  and ``errors``; their errors are merged in order and the scenario's own
  ``errors`` override them per leaf key.
* ``output: {units: {psi: ..., dv: ..., dr: ...}}`` -- display units of results.
* A triad may be given as one string, meaning the same value on all three axes.
* ``errors.accelerometer.random.correlation_time`` may be a triad (model ``exact``).
* An empty block (``errors:`` with everything commented out) means an absent block.
* Numbers such as ``1e-5`` (no dot) are numbers, as in YAML 1.2, not text.
* ``time.output_step`` -- record results only every output_step (a whole multiple
  of ``time.step``, default ``step``) while still propagating at ``step``: a
  30-day run at 1 s steps need not keep 2.6 million rows.
"""

from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Mapping

import numpy as np

from ..errors import ArgumentTypeError, ScenarioError
from ..frames import euler_to_dcm, nearest_rotation, rotation_defect
from ..models.registry import model_names
from ..sources import BLOCKS
from ..states import NAV_DEFAULT_UNITS
from .schema import (NONNEG, POSITIVE, Choice, ListOf, Numbers, Paths, PositiveNumber, Quantity, Section, Text,
                     Triad, check_depth, describe, walk)
from .yaml_safe import check_path, read_yaml

__all__ = ["Constants", "AttitudeEvent", "Scenario", "load_scenario", "scenario_from_dict", "require_scenario",
           "SCHEMA", "ERRORS", "INSTRUMENT", "Quantity", "Triad"]

# --- limits ------------------------------------------------------------------
MAX_STEPS = 50_000_000  # output steps per run
POLE_LIMIT = math.pi / 2 - 1e-12  # largest |latitude| accepted [rad]; the level frame is undefined at a pole
ORTHONORMAL_TOL = 1e-12  # largest |CᵀC − I| accepted as a rotation unchanged [-]
NOT_A_ROTATION = 0.05  # largest |CᵀC − I| that is orthonormalised [-]
PARALLEL_RSA = 0.999  # largest |γ1·γ2| accepted [-]
ZERO_LENGTH = 1e-9  # shortest RSA vector accepted before normalisation [-]

MODELS = model_names()
DISPLAY_UNITS = {
    "psi": ("arcsec", "arcmin", "rad", "mrad", "urad", "deg"),
    "dv": ("kts", "ft/s", "m/s"),
    "dr": ("nm", "ft", "m", "km"),
}
DEFAULTS = {"model": "micron45", "tau": 100.0, "zeta": 0.7}  # tau [s], zeta [-]


# --- the file format ---------------------------------------------------------------
ATTITUDE = Section(
    {
        "C_ML": Numbers((3, 3)),  # case-to-level DCM, rows N, E, D
        "euler": Section(
            {"roll": Quantity("angle", required=True), "pitch": Quantity("angle", required=True),
             "heading": Quantity("angle", required=True)}
        ),  # 3-2-1, NED
    },
    required=True,
    one_of=("C_ML", "euler"),
)

ERRORS = Section(
    {   # every block of sources.BLOCKS (1σ, >= 0), and the deterministic P_g
        "initial": Section(
            {"psi": Triad("angle", NONNEG),  # L
             "velocity": Triad("velocity", NONNEG),  # L
             "position": Triad("length", NONNEG)}  # L
        ),
        "mesg1": Section({"bias_drift": Triad("rate", NONNEG), "aro_scale_factor": Triad("dimensionless", NONNEG)}),
        "mesg2": Section({"bias_drift": Triad("rate", NONNEG), "aro_scale_factor": Triad("dimensionless", NONNEG)}),
        "mass_unbalance": Section(
            {"coefficient": Quantity("rate_per_g"),  # P_g, deterministic, any sign
             "error": Quantity("rate_per_g", NONNEG)}  # δP_g
        ),
        "random_drift": Section(  # L, first-order Markov
            {"sigma": Triad("rate", NONNEG), "correlation_time": Triad("time", POSITIVE)}
        ),
        "accelerometer": Section(
            {"bias": Triad("acceleration", NONNEG),  # M
             "scale_factor": Triad("dimensionless", NONNEG),  # M
             "random": Section(  # M, first-order Markov, one correlation time for micron45 (R6)
                 {"sigma": Triad("acceleration", NONNEG), "correlation_time": Triad("time", POSITIVE)}
             )}
        ),
        "altimeter": Section({"bias": Quantity("length", NONNEG)}),
    }
)

SCHEMA = Section(
    {
        "name": Text(),
        "model": Choice(MODELS),
        "instruments": Paths(),
        "site": Section({"latitude": Quantity("angle", required=True)}, required=True),
        "constants": Section(
            {"earth_radius": Quantity("length", POSITIVE), "gravity": Quantity("acceleration", POSITIVE),
             "earth_rate": Quantity("rate", POSITIVE)}
        ),
        "attitude": ATTITUDE,
        "rsa": Section({"gamma1": Numbers((3,), required=True), "gamma2": Numbers((3,), required=True)},
                       required=True),
        "time": Section({"duration": Quantity("time", POSITIVE, required=True),
                         "step": Quantity("time", POSITIVE, required=True),
                         "output_step": Quantity("time", POSITIVE)}, required=True),  # a multiple of step
        "vertical_channel": Section({"tau": Quantity("time", POSITIVE), "zeta": PositiveNumber()}),
        "errors": ERRORS,
        "events": ListOf(Section({"at": Quantity("time", required=True), "attitude": ATTITUDE}, required=True)),
        "output": Section({"units": Section({key: Choice(opts) for key, opts in DISPLAY_UNITS.items()})}),
    }
)
"""Every key of a scenario file, the kind of its value, and whether it is required."""

INSTRUMENT = Section({"name": Text(), "description": Text(), "errors": replace(ERRORS, required=True)})
"""An instrument error-model file: a name, a description and an errors block."""


@dataclass(frozen=True)
class Constants:
    """Physical constants (docs/model.md §1), each overridable by a scenario.

    Parameters
    ----------
    earth_radius : float [m]
        R.
    gravity : float [m/s²]
        g (magnitude of gravity at the site).
    earth_rate : float [rad/s]
        Ω.
    """

    earth_radius: float = 6378137.0
    gravity: float = 9.80665
    earth_rate: float = 7.292115e-5

    @property
    def schuler_frequency(self):
        """ω_s = sqrt(g/R) [rad/s]."""
        return float(np.sqrt(self.gravity / self.earth_radius))


@dataclass(frozen=True)
class AttitudeEvent:
    """A discrete change of the case attitude.

    Parameters
    ----------
    time : float [s]
        When the case rotates (0 < time < duration).
    C_ML : ndarray, shape (3, 3)
        The new case-to-level DCM (orthonormal).
    """

    time: float
    C_ML: np.ndarray


@dataclass(frozen=True)
class Scenario:
    """A validated scenario, all in SI.

    Parameters
    ----------
    name : str
        Free text.
    model : str
        ``"micron45"`` or ``"exact"``.
    latitude : float [rad]
        Site latitude.
    constants : Constants
        R, g, Ω.
    C_ML : ndarray, shape (3, 3)
        Case-to-level DCM at t0 (orthonormal).
    gamma1, gamma2 : ndarray, shape (3,)
        Unit RSA vectors in L at t0.
    duration : float [s]
        Length of the run.
    step : float [s]
        Propagation step (of micron45), and the output step unless ``output_step`` is given.
    tau_vertical : float [s]
        Vertical-channel time constant τ (Appendix A).
    zeta : float [-]
        Vertical-channel damping ratio ξ.
    errors : mapping of str to ndarray
        1σ of every block of :data:`micron_cov.sources.BLOCKS`, keyed by block key
        (``"mesg1.bias_drift"`` …), SI, zeros where the scenario gives none. Every
        value is a read-only array of shape ``(block.size,)``: (3,) for a triad,
        (1,) for a scalar such as ``"altimeter.bias"``.
    correlation_times : mapping of str to ndarray [s]
        ``"random_drift"`` and ``"accelerometer.random"``: three correlation times each
        (read-only, shape (3,)); ``inf`` where the file gives none, which it may only
        do when that block's σ is zero (the process is absent).
    mass_unbalance_coefficient : float [rad·s/m]
        P_g, deterministic (deg/hr per g in the file).
    events : tuple of AttitudeEvent
        Sorted by time, each inside the run.
    output_units : mapping of str to str
        Display units of ``psi``, ``dv``, ``dr`` (default arcsec, kts, nm).
    notes : tuple of str
        What the loader did that the user should know (orthonormalised C_ML …).
    document : dict
        The parsed document with the instrument files' errors merged into its
        ``errors`` and the ``instruments`` key removed, so that it is
        self-contained: ``scenario_from_dict(s.document)`` rebuilds the scenario.
    source : str or None
        Path of the file it came from.
    output_step : float or None [s]
        Output step, a whole multiple of ``step``; None means ``step``.
    """

    name: str
    model: str
    latitude: float
    constants: Constants
    C_ML: np.ndarray
    gamma1: np.ndarray
    gamma2: np.ndarray
    duration: float
    step: float
    tau_vertical: float
    zeta: float
    errors: Mapping[str, np.ndarray]
    correlation_times: Mapping[str, np.ndarray]
    mass_unbalance_coefficient: float = 0.0
    events: tuple = ()
    output_units: Mapping[str, str] = field(default_factory=lambda: {"psi": "arcsec", "dv": "kts", "dr": "nm"})
    notes: tuple = ()
    document: dict = field(default_factory=dict)
    source: str | None = None
    output_step: float | None = None
    trajectory: object | None = None
    earth: object | None = None
    C_MB: np.ndarray | None = None
    moving: bool = False

    @property
    def n_steps(self):
        """Number of propagation steps (the last one may be shorter if the step does not divide the duration)."""
        return int(np.ceil(self.duration / self.step - 1e-9))

    @property
    def output_stride(self):
        """Propagation steps per output step (1 unless ``output_step`` is given)."""
        if self.output_step is None:
            return 1
        return max(1, int(round(self.output_step / self.step)))

    def step_times(self):
        """Propagation times [s] at ``step``, t0 = 0 included, the duration included."""
        times = np.arange(self.n_steps + 1, dtype=float) * self.step
        times[-1] = self.duration
        return times

    def output_times(self):
        """Output times [s]: every ``output_stride``-th propagation time, t0 and the duration included."""
        times = self.step_times()
        stride = self.output_stride
        if stride == 1:
            return times
        out = times[::stride]
        return out if out[-1] == times[-1] else np.append(out, times[-1])




# --- entry points ------------------------------------------------------------------
def load_scenario(path):
    """Read, validate and convert a scenario file.

    Parameters
    ----------
    path : str or path-like
        YAML file written to docs/scenario.md.

    Returns
    -------
    Scenario
        The validated scenario, ``source`` = ``str(path)``.

    Raises
    ------
    ScenarioError
        With the key path and what was expected, for any malformed input; with an
        empty path for whole-file problems (missing, unreadable, not a regular file,
        too large, invalid YAML).
    ArgumentTypeError
        If ``path`` is not a str or path-like.
    """
    path = check_path(path, "load_scenario")
    document = read_yaml(path, "")
    return scenario_from_dict(document, base_dir=Path(path).parent, source=str(path))


def require_scenario(obj, where):
    """Refuse anything but a :class:`Scenario` with the library's own error.

    Parameters
    ----------
    obj : object
        What the caller passed as a scenario.
    where : str
        The function or argument it was passed to, for the message.

    Returns
    -------
    Scenario
        ``obj``, unchanged.

    Raises
    ------
    ArgumentTypeError
        If ``obj`` is not a Scenario (a path is pointed to :func:`load_scenario`).
    """
    if isinstance(obj, Scenario):
        return obj
    hint = " (load it first with micron_cov.load_scenario)" if isinstance(obj, (str, os.PathLike)) else ""
    raise ArgumentTypeError(f"{where}: expected a Scenario, got {type(obj).__name__}{hint}")


def scenario_from_dict(document, base_dir=None, source=None):
    """Validate and convert an already parsed scenario document.

    Parameters
    ----------
    document : dict
        The YAML document as Python objects. It is not modified.
    base_dir : path-like, optional
        Directory that relative ``instruments`` paths are resolved against
        (default: the current directory).
    source : str, optional
        Label of where the document came from.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        With the key path and what was expected.
    """
    if not isinstance(document, dict):
        raise ScenarioError("", f"expected a mapping at the top level (keys {', '.join(SCHEMA.fields)}), "
                                f"got {describe(document)}")
    check_depth(document, "", 1)
    own = walk(document, SCHEMA, "")
    notes = []
    merged = _merge_instruments(document, own.get("instruments"), base_dir, notes)
    values = walk(merged, SCHEMA, "") if "instruments" in own else own
    return _build(values, merged, source, notes)


# --- instrument files ------------------------------------------------------------------
def _merge_instruments(document, paths, base_dir, notes):
    """A copy of ``document`` with the instruments' errors merged under its own errors."""
    merged = copy.deepcopy(document)
    if paths is None:
        return merged
    errors = {}
    for where, file in paths:
        instrument = _load_instrument(file, where, base_dir)
        errors = _deep_merge(errors, instrument.get("errors") or {})
        notes.append(f"errors from instrument model {file}" +
                     (f" ({instrument['name']})" if instrument.get("name") else ""))
    merged["errors"] = _deep_merge(errors, document.get("errors") or {})
    del merged["instruments"]
    return merged


def _load_instrument(file, where, base_dir):
    """The validated document of one instrument error-model file."""
    path = Path(check_path(file, where))
    if not path.is_absolute():
        path = Path(base_dir if base_dir is not None else Path.cwd()) / path
    document = read_yaml(path, where)
    if not isinstance(document, dict):
        raise ScenarioError(where, f"expected {path} to hold {INSTRUMENT.expects()}, got {describe(document)}")
    try:
        check_depth(document, where, 1)
        walk(document, INSTRUMENT, where)
    except ScenarioError as exc:
        raise ScenarioError(exc.path, f"{exc.message} (in {path})") from None
    return document


def _deep_merge(base, override):
    """``base`` updated by ``override`` per leaf key (mappings merge, anything else replaces)."""
    out = copy.deepcopy(base)
    for key, value in override.items():
        if value is None:
            continue
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


# --- building the Scenario ---------------------------------------------------------------
def _build(values, document, source, notes):
    """The Scenario from walked ``values`` (checks that involve several values happen here)."""
    model = values.get("model", DEFAULTS["model"])
    duration, step, output_step = _time(values["time"])
    gamma1, gamma2 = _rsa(values["rsa"], model, notes)
    errors, taus = _errors(values.get("errors", {}), model)
    vertical = values.get("vertical_channel", {})
    units = dict(NAV_DEFAULT_UNITS, **values.get("output", {}).get("units", {}))
    return Scenario(
        name=values.get("name", Path(source).stem if source else "unnamed"),
        model=model,
        latitude=_latitude(values["site"]["latitude"]),
        constants=Constants(**values.get("constants", {})),
        C_ML=_attitude(values["attitude"], "attitude", notes),
        gamma1=gamma1,
        gamma2=gamma2,
        duration=duration,
        step=step,
        tau_vertical=vertical.get("tau", DEFAULTS["tau"]),
        zeta=vertical.get("zeta", DEFAULTS["zeta"]),
        errors=errors,
        correlation_times=taus,
        mass_unbalance_coefficient=values.get("errors", {}).get("mass_unbalance", {}).get("coefficient", 0.0),
        events=_events(values.get("events", []), duration, notes),
        output_units=units,
        notes=tuple(notes),
        document=document,
        source=source,
        output_step=output_step,
    )


def _frozen(array):
    out = np.array(array, dtype=float)
    out.setflags(write=False)
    return out


def _latitude(latitude):
    """Latitude [rad], strictly inside (−90°, 90°): the north-slaved frame is undefined at a pole."""
    if not abs(latitude) < POLE_LIMIT:
        raise ScenarioError("site.latitude", f"expected a latitude strictly between -90 deg and 90 deg, at most "
                                             f"{math.degrees(POLE_LIMIT)!r} deg from the equator (the north-slaved "
                                             f"level frame is undefined at the poles), got "
                                             f"{math.degrees(latitude)!r} deg")
    return latitude


def _time(section):
    """Duration and step [s], the step no longer than the run and not too many steps."""
    duration, step = section["duration"], section["step"]
    if step > duration:
        raise ScenarioError("time.step", f"expected a step no longer than the duration ({duration:g} s), "
                                         f"got {step:g} s")
    if duration / step > MAX_STEPS:
        raise ScenarioError("time.step", f"expected at most {MAX_STEPS:.0e} steps, got {duration / step:.3g} "
                                         f"({duration:g} s / {step:g} s)")
    return duration, step, _output_step(section.get("output_step"), duration, step)


def _output_step(output_step, duration, step):
    """The output step [s]: None if not given, else a whole multiple of the step within the run."""
    if output_step is None:
        return None
    ratio = output_step / step
    if not (ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) <= 1e-9 * max(ratio, 1.0)):
        raise ScenarioError("time.output_step", f"expected a whole multiple of time.step ({step:g} s), "
                                                f"got {output_step:g} s ({ratio:.6g} steps)")
    if output_step > duration * (1 + 1e-12):
        raise ScenarioError("time.output_step", f"expected an output step no longer than the duration "
                                                f"({duration:g} s), got {output_step:g} s")
    return float(round(ratio) * step)


def _attitude(section, path, notes):
    """C_ML (orthonormal) from a C_ML matrix or 3-2-1 Euler angles [rad]."""
    if "euler" in section:
        angles = section["euler"]
        return _frozen(euler_to_dcm(angles["roll"], angles["pitch"], angles["heading"]))
    matrix, path = section["C_ML"], f"{path}.C_ML"
    worst = np.unravel_index(int(np.argmax(np.abs(matrix))), matrix.shape)
    if abs(matrix[worst]) > 1 + NOT_A_ROTATION:
        raise ScenarioError(path, f"not a rotation: expected direction cosines between -1 and 1, "
                                  f"got {matrix[worst]:.6g} at [{worst[0]}][{worst[1]}]")
    defect, det = rotation_defect(matrix), float(np.linalg.det(matrix))
    if not (det > 0 and defect < NOT_A_ROTATION):
        raise ScenarioError(path, f"not a rotation: expected an orthonormal matrix with determinant +1 "
                                  f"(largest |CᵀC−I| below {NOT_A_ROTATION}), got largest |CᵀC−I| "
                                  f"{defect:.3g} and determinant {det:.6g}")
    if defect > ORTHONORMAL_TOL:
        matrix = nearest_rotation(matrix)
        notes.append(f"{path} orthonormalised (largest |CᵀC−I| was {defect:.1e})")
    return _frozen(matrix)


def _rsa(section, model, notes):
    """Unit γ1, γ2 in L; refuses zero-length and parallel spin axes."""
    unit = {}
    for key in ("gamma1", "gamma2"):
        vector, path = section[key], f"rsa.{key}"
        largest = float(np.max(np.abs(vector)))
        norm = largest * float(np.linalg.norm(vector / largest)) if largest > 0 else 0.0  # no overflow
        if not norm > ZERO_LENGTH:
            raise ScenarioError(path, f"expected a spin-axis direction (a non-zero vector), got length {norm:.3g}")
        if abs(norm - 1.0) > 1e-12:
            notes.append(f"{path} normalised (its length was {norm:.6g})")
        unit[key] = _frozen((vector / largest) / (norm / largest))
    cosine = float(unit["gamma1"] @ unit["gamma2"])
    if abs(cosine) > PARALLEL_RSA:
        raise ScenarioError("rsa.gamma2", f"expected a spin axis not parallel to gamma1 (|γ1·γ2| <= {PARALLEL_RSA}), "
                                          f"got γ1·γ2 = {cosine:.6f}")
    if model == "micron45" and abs(cosine) > 1e-9:
        notes.append(f"rsa: γ1·γ2 = {cosine:.3g}; model micron45 assumes orthogonal spin axes (Eq. 3.2-14)")
    return unit["gamma1"], unit["gamma2"]


def _errors(section, model):
    """σ of every block [SI] and the Markov correlation times [s]."""
    errors, taus = {}, {}
    for block in BLOCKS:
        node = _get(section, block.key)
        if block.markov:
            node = node or {}
            taus[block.key] = _correlation_times(node, block, model)
            node = node.get("sigma")
        sigma = np.zeros(block.size) if node is None else np.reshape(node, block.size)
        errors[block.key] = _frozen(sigma)
    for block in BLOCKS:
        if block.markov and np.any(errors[block.key] != 0) and not np.all(np.isfinite(taus[block.key])):
            raise ScenarioError(f"errors.{block.key}.correlation_time",
                                "missing: a nonzero sigma needs a correlation time such as '10 min' or '1 hr'")
    return errors, taus


def _correlation_times(node, block, model):
    """Three correlation times [s]; inf where none is given; one value for micron45's accelerometer (R6)."""
    taus = node.get("correlation_time")
    if taus is None:
        return _frozen(np.full(3, np.inf))
    equal = np.allclose(taus, taus[0], rtol=1e-12, atol=0.0)
    if model == "micron45" and block.key == "accelerometer.random" and not equal:
        raise ScenarioError(f"errors.{block.key}.correlation_time",
                            f"model micron45 needs one correlation time for all three axes (docs/model.md rule R6), "
                            f"got {', '.join(f'{t:g} s' for t in taus)}; give one value or use model: exact")
    return _frozen(taus)


def _get(section, dotted):
    """``section['a']['b']`` for ``'a.b'``, None if any level is absent."""
    for key in dotted.split("."):
        if not isinstance(section, dict) or key not in section:
            return None
        section = section[key]
    return section


def _events(items, duration, notes):
    """AttitudeEvents sorted by time, each inside the run, no two at one time."""
    events = []
    for i, item in enumerate(items):
        at = item["at"]
        if not 0 < at < duration:
            raise ScenarioError(f"events[{i}].at", f"expected a time inside the run (0 s < at < {duration:g} s), "
                                                   f"got {at:g} s")
        events.append((at, i, _attitude(item["attitude"], f"events[{i}].attitude", notes)))
    ordered = sorted(events, key=lambda e: e[0])
    for (t0, i0, _), (t1, i1, _) in zip(ordered, ordered[1:]):
        if t0 == t1:
            raise ScenarioError(f"events[{max(i0, i1)}].at", f"expected one event per time, got two at {t1:g} s "
                                                             f"(events[{min(i0, i1)}] and events[{max(i0, i1)}])")
    if [e[1] for e in ordered] != list(range(len(events))):
        notes.append("events sorted by time (the file lists them out of order)")
    return tuple(AttitudeEvent(at, matrix) for at, _, matrix in ordered)
