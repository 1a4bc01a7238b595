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
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Mapping

import numpy as np
import yaml

from ..errors import ScenarioError, nearest_name
from ..frames import euler_to_dcm, nearest_rotation, rotation_defect
from ..models.registry import model_names
from ..sources import BLOCKS
from ..states import NAV_DEFAULT_UNITS
from ..units import KINDS, parse_quantity

__all__ = ["Constants", "AttitudeEvent", "Scenario", "load_scenario", "scenario_from_dict", "SCHEMA"]

# --- limits ------------------------------------------------------------------
MAX_BYTES = 1024 * 1024  # largest scenario or instrument file [bytes] (a scenario is a few kB)
MAX_LINES = 50_000  # lines per file, counted before parsing
MAX_PARSED_NODES = 20_000  # YAML nodes composed per file before aliases (a scenario has a few hundred)
MAX_INT_DIGITS = 400  # longer integer literals exceed any float (1.8e308); kept as a marker, never converted
MAX_DEPTH = 20  # deepest nesting of mappings and lists (a scenario needs 7)
MAX_ALIASES = 100  # YAML aliases per file
MAX_NODES = 100_000  # YAML nodes per file, aliases expanded (billion laughs)
MAX_STEPS = 50_000_000  # output steps per run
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
ANY, NONNEG, POSITIVE = "any", "nonneg", "positive"


# --- value specifications -------------------------------------------------------
@dataclass(frozen=True)
class Quantity:
    """One quantity string of a :data:`micron_cov.units.KINDS` kind; ``sign`` is any, nonneg or positive."""

    kind: str
    sign: str = ANY
    required: bool = False

    def expects(self):
        return KINDS[self.kind][2]

    def convert(self, value, path):
        return _quantity(value, self.kind, self.sign, path)


@dataclass(frozen=True)
class Triad:
    """Three quantity strings (one per axis), or one string for all three axes."""

    kind: str
    sign: str = ANY
    required: bool = False

    def expects(self):
        return f"a list of 3 values, each {KINDS[self.kind][2]} (or one value for all three axes)"

    def convert(self, value, path):
        return _triad(value, self.kind, self.sign, path)


@dataclass(frozen=True)
class Numbers:
    """Bare numbers in a nested list of ``shape`` (3,) or (3, 3)."""

    shape: tuple
    required: bool = False

    def expects(self):
        return "a list of 3 numbers" if len(self.shape) == 1 else "a 3x3 matrix: a list of 3 rows of 3 numbers"

    def convert(self, value, path):
        return _numbers(value, self.shape, path)


@dataclass(frozen=True)
class PositiveNumber:
    """A bare positive number (no unit)."""

    required: bool = False

    def expects(self):
        return "a positive number without a unit, such as 0.7"

    def convert(self, value, path):
        return _positive_number(value, path)


@dataclass(frozen=True)
class Text:
    """Free text."""

    required: bool = False

    def expects(self):
        return "text"

    def convert(self, value, path):
        return _text(value, path)


@dataclass(frozen=True)
class Choice:
    """One of a few words."""

    options: tuple
    required: bool = False

    def expects(self):
        return "one of " + ", ".join(f"'{o}'" for o in self.options)

    def convert(self, value, path):
        return _choice(value, self.options, path)


@dataclass(frozen=True)
class Paths:
    """A file path, or a list of file paths; converted to a list of (key path, file path)."""

    required: bool = False

    def expects(self):
        return "a file path or a list of file paths"

    def convert(self, value, path):
        return _paths(value, path)


@dataclass(frozen=True)
class Section:
    """A mapping with the keys of ``fields``; ``one_of``: keys of which exactly one must be given."""

    fields: dict
    required: bool = False
    one_of: tuple = ()

    def expects(self):
        return "a mapping with keys " + ", ".join(self.fields)


@dataclass(frozen=True)
class ListOf:
    """A list whose every item is ``item``."""

    item: object
    required: bool = False

    def expects(self):
        return "a list"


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
        empty path for whole-file problems (missing, unreadable, too large, invalid YAML).
    """
    document = _read_yaml(path, "")
    return scenario_from_dict(document, base_dir=Path(path).parent, source=str(path))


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
                                f"got {_describe(document)}")
    _check_depth(document, "", 1)
    own = _walk(document, SCHEMA, "")
    notes = []
    merged = _merge_instruments(document, own.get("instruments"), base_dir, notes)
    values = _walk(merged, SCHEMA, "") if "instruments" in own else own
    return _build(values, merged, source, notes)


# --- reading YAML safely ---------------------------------------------------------
class _LimitError(yaml.MarkedYAMLError):
    """A YAML file exceeds one of the loader's limits."""


class _Loader(yaml.SafeLoader):
    """SafeLoader with limits on nesting and aliases, no duplicate keys, and YAML 1.2 floats."""

    yaml_implicit_resolvers = {
        first: [r for r in resolvers if r[0] != "tag:yaml.org,2002:float"]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0
        self._aliases = 0
        self._nodes = 0

    def compose_node(self, parent, index):
        mark = self.peek_event().start_mark
        self._nodes += 1
        if self._nodes > MAX_PARSED_NODES:
            raise _LimitError(None, None, f"more than {MAX_PARSED_NODES} YAML values; a scenario has a few hundred",
                              mark)
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise _LimitError(None, None, f"more than {MAX_ALIASES} YAML aliases", mark)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _LimitError(None, None, f"nested deeper than {MAX_DEPTH} levels", mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge" or not isinstance(key_node, yaml.ScalarNode):
                continue
            if key_node.value in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key '{key_node.value}'", key_node.start_mark)
            seen.add(key_node.value)
        return super().construct_mapping(node, deep=deep)


    def construct_yaml_int(self, node):
        """An integer; one too long to be a finite float becomes a :class:`_HugeInt` marker, never converted."""
        digits = len(node.value.replace("_", "").lstrip("+-"))
        if digits > MAX_INT_DIGITS:
            return _HugeInt.marker(digits, node.value.startswith("-"))
        return super().construct_yaml_int(node)


class _HugeInt(int):
    """Stands for an integer literal of ``digits`` digits (> MAX_INT_DIGITS) without converting it.

    Its value is ±10**MAX_INT_DIGITS, which no float holds, so every check that
    needs a finite number refuses it with the key path; ``digits`` keeps the
    length for the message.
    """

    digits = 0

    @classmethod
    def marker(cls, digits, negative):
        value = cls(-(10**MAX_INT_DIGITS) if negative else 10**MAX_INT_DIGITS)
        value.digits = digits
        return value


_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                    |[-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


def _read_yaml(path, where):
    """Parse one YAML file into Python objects; ``where`` is the key path used in errors."""
    path = Path(path)
    try:
        with open(path, "rb") as stream:
            data = stream.read(MAX_BYTES + 1)
    except FileNotFoundError:
        raise ScenarioError(where, f"file not found: {path}") from None
    except IsADirectoryError:
        raise ScenarioError(where, f"expected a YAML file, got the directory {path}") from None
    except OSError as exc:
        raise ScenarioError(where, f"cannot read {path}: {exc.strerror or exc}") from None
    if len(data) > MAX_BYTES:
        raise ScenarioError(where, f"{path} is larger than {MAX_BYTES // 2**20} MB; a scenario is a few kB")
    lines = data.count(b"\n")
    if lines > MAX_LINES:
        raise ScenarioError(where, f"{path} has {lines} lines, more than {MAX_LINES}; a scenario is a few hundred")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ScenarioError(where, f"expected UTF-8 text in {path}, got byte {data[exc.start]:#04x} "
                                   f"at offset {exc.start}") from None
    return _parse_yaml(text, path, where)


def _parse_yaml(text, path, where):
    try:
        loader = _Loader(text)  # the reader already refuses control characters here
    except yaml.reader.ReaderError as exc:
        raise ScenarioError(where, f"invalid YAML in {path} at character {exc.position}: "
                                   f"control character #x{exc.character:04x} is not allowed") from None
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _measure(node, 1, {})
        return loader.construct_document(node)
    except _LimitError as exc:
        raise ScenarioError(where, f"refused {path}{_at(exc.problem_mark)}: {exc.problem}") from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = f"{exc.context}, {exc.problem}" if exc.context else exc.problem
        raise ScenarioError(where, f"invalid YAML in {path}{_at(mark)}: {what}") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(where, f"invalid YAML in {path}: {exc}") from None
    except ScenarioError:
        raise
    except ValueError as exc:  # e.g. an integer longer than Python converts
        raise ScenarioError(where, f"cannot read a value in {path}: {exc}") from None
    finally:
        loader.dispose()


def _at(mark):
    return f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""


def _measure(node, depth, memo):
    """Expanded (size, height) of a composed YAML node, counting an alias at every use."""
    key = id(node)
    if key in memo and memo[key] is None:
        raise _LimitError(None, None, "a YAML alias refers to its own ancestor", node.start_mark)
    if key not in memo:
        memo[key] = None
        children = node.value if isinstance(node, yaml.SequenceNode) else (
            [n for pair in node.value for n in pair] if isinstance(node, yaml.MappingNode) else [])
        size, height = 1, 0
        for child in children:
            child_size, child_height = _measure(child, depth + 1, memo)
            size, height = size + child_size, max(height, child_height + 1)
        memo[key] = (size, height)
    size, height = memo[key]
    if depth + height > MAX_DEPTH:
        raise _LimitError(None, None, f"nested deeper than {MAX_DEPTH} levels (aliases expanded)", node.start_mark)
    if size > MAX_NODES:
        raise _LimitError(None, None, f"more than {MAX_NODES} values with aliases expanded", node.start_mark)
    return size, height


def _check_depth(value, path, depth):
    """Refuse documents nested deeper than MAX_DEPTH (also catches self-referencing dicts)."""
    if depth > MAX_DEPTH:
        raise ScenarioError(path, f"nested deeper than {MAX_DEPTH} levels; a scenario needs at most 7")
    if isinstance(value, dict):
        for key, sub in value.items():
            _check_depth(sub, _join(path, key), depth + 1)
    elif isinstance(value, list):
        for i, sub in enumerate(value):
            _check_depth(sub, f"{path}[{i}]", depth + 1)


# --- walking the schema ---------------------------------------------------------------
def _walk(value, spec, path):
    """Check ``value`` against ``spec`` and return it converted (sections as dicts of present keys)."""
    if isinstance(spec, Section):
        return _walk_section(value, spec, path)
    if isinstance(spec, ListOf):
        if not isinstance(value, list):
            raise ScenarioError(path, f"expected a list, got {_describe(value)}")
        return [_walk(item, spec.item, f"{path}[{i}]") for i, item in enumerate(value)]
    return spec.convert(value, path)


def _walk_section(value, spec, path):
    if not isinstance(value, dict):
        raise ScenarioError(path, f"expected {spec.expects()}, got {_describe(value)}")
    for key in value:
        _check_key(key, spec, path)
    given = [key for key in spec.one_of if key in value]
    if spec.one_of and len(given) != 1:
        found = "both" if given else "neither"
        raise ScenarioError(path, f"expected exactly one of {' or '.join(spec.one_of)}, got {found}")
    out = {}
    for key, sub in spec.fields.items():
        sub_path = _join(path, key)
        present = value.get(key) is not None or (key in value and not isinstance(sub, (Section, ListOf)))
        if present:
            out[key] = _walk(value[key], sub, sub_path)
        elif sub.required:
            raise ScenarioError(sub_path, f"missing: expected {sub.expects()}")
    return out


def _check_key(key, spec, path):
    if not isinstance(key, str):
        raise ScenarioError(path, f"expected keys that are text ({', '.join(spec.fields)}), got {_describe(key)}")
    if key not in spec.fields:
        close = nearest_name(key, spec.fields) if isinstance(key, str) else None
        hint = f" (did you mean '{close}'?)" if close else f"; expected one of: {', '.join(spec.fields)}"
        raise ScenarioError(_join(path, key), f"unknown key{hint}")


def _join(path, key):
    key = key if isinstance(key, str) else f"<{type(key).__name__} key>"
    return f"{path}.{key}" if path else key


def _describe(value):
    """A short description of a found value, for error messages (never a huge repr)."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, int):
        if abs(value) < 10**15:
            return f"the number {value}"
        digits = getattr(value, "digits", 0) or int(value.bit_length() * math.log10(2)) + 1
        return f"an integer of about {digits} digits"
    if isinstance(value, float):
        return f"the number {value!r}"
    if isinstance(value, str):
        return f"the text {value if len(value) <= 60 else value[:57] + '...'!r}"
    if isinstance(value, list):
        return f"a list of {len(value)} item{'s' if len(value) != 1 else ''}"
    if isinstance(value, dict):
        return "a mapping"
    return f"a value of type {type(value).__name__}"


# --- leaf converters -------------------------------------------------------------------
def _quantity(value, kind, sign, path):
    """SI value of one quantity string, checked for sign."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**15:
        raise ScenarioError(path, f"missing unit: expected {KINDS[kind][2]}, got {_describe(value)}")
    si = parse_quantity(value, kind, path)
    if sign == NONNEG and si < 0:
        raise ScenarioError(path, f"expected a 1σ value >= 0, got {value!r}")
    if sign == POSITIVE and not si > 0:
        raise ScenarioError(path, f"expected a positive {kind}, got {value!r}")
    return si


def _triad(value, kind, sign, path):
    """Three SI values [SI], from a list of three strings or one string for all axes."""
    if not isinstance(value, list):
        return np.full(3, _quantity(value, kind, sign, path))
    if len(value) != 3:
        raise ScenarioError(path, f"expected a list of 3 values (one per axis) or one value for all three, "
                                  f"got {_describe(value)}")
    return np.array([_quantity(item, kind, sign, f"{path}[{i}]") for i, item in enumerate(value)])


def _numbers(value, shape, path):
    """Nested list of bare numbers of ``shape`` as a float array."""
    if not shape:
        return _number(value, path)
    what = "numbers" if len(shape) == 1 else f"rows of {shape[1]} numbers"
    if not isinstance(value, list) or len(value) != shape[0]:
        raise ScenarioError(path, f"expected a list of {shape[0]} {what}, got {_describe(value)}")
    return np.array([_numbers(item, shape[1:], f"{path}[{i}]") for i, item in enumerate(value)])


def _number(value, path):
    """A finite bare number (bool and text refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        hint = " (remove the quotes)" if isinstance(value, str) and _looks_numeric(value) else ""
        raise ScenarioError(path, f"expected a number, got {_describe(value)}{hint}")
    try:
        number = float(value)
    except OverflowError:
        raise ScenarioError(path, f"expected a finite number, got {_describe(value)}") from None
    if not math.isfinite(number):
        raise ScenarioError(path, f"expected a finite number, got {_describe(value)}")
    return number


def _looks_numeric(text):
    try:
        float(text)
        return True
    except ValueError:
        return False


def _positive_number(value, path):
    number = _number(value, path)
    if not number > 0:
        raise ScenarioError(path, f"expected a positive number, got {_describe(value)}")
    return number


def _text(value, path):
    if not isinstance(value, str):
        raise ScenarioError(path, f"expected text (quote it), got {_describe(value)}")
    return value


def _choice(value, options, path):
    if isinstance(value, str) and value in options:
        return value
    close = nearest_name(value, options) if isinstance(value, str) else None
    hint = f" (did you mean '{close}'?)" if close else ""
    raise ScenarioError(path, f"expected one of {', '.join(options)}, got {_describe(value)}{hint}")


def _paths(value, path):
    """[(key path, file path)] from one path or a list of paths."""
    items = [(path, value)] if not isinstance(value, list) else [(f"{path}[{i}]", v) for i, v in enumerate(value)]
    for where, item in items:
        if not isinstance(item, str) or not item.strip():
            raise ScenarioError(where, f"expected a file path, got {_describe(item)}")
    return items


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
    path = Path(file)
    if not path.is_absolute():
        path = Path(base_dir if base_dir is not None else Path.cwd()) / path
    document = _read_yaml(path, where)
    if not isinstance(document, dict):
        raise ScenarioError(where, f"expected {path} to hold {INSTRUMENT.expects()}, got {_describe(document)}")
    try:
        _check_depth(document, where, 1)
        _walk(document, INSTRUMENT, where)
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
    if not abs(latitude) < math.pi / 2 - 1e-12:
        raise ScenarioError("site.latitude", f"expected a latitude strictly between -90 deg and 90 deg "
                                             f"(the north-slaved level frame is undefined at the poles), "
                                             f"got {math.degrees(latitude):.12g} deg")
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
