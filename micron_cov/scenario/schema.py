"""The schema types of scenario files and the walk that checks a document against them.

A schema is a tree of :class:`Section` and :class:`ListOf` whose leaves are
value specifications (:class:`Quantity`, :class:`Triad`, :class:`Numbers`,
:class:`PositiveNumber`, :class:`Text`, :class:`Choice`, :class:`Paths`).
:func:`walk` checks a parsed document against it (unknown keys with the
nearest valid name, required keys, types, units, signs) and returns the values
converted to SI; :func:`describe` says in a few words what was found instead.
The scenario's own table is :data:`micron_cov.scenario.loader.SCHEMA`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError, nearest_name, shorten
from ..units import KINDS, parse_quantity
from .yaml_safe import MAX_DEPTH

__all__ = [
    "Spec",
    "Quantity",
    "AngularAcceleration",
    "Triad",
    "SampleTriad",
    "Direction",
    "Numbers",
    "PositiveNumber",
    "Text",
    "Choice",
    "Paths",
    "Section",
    "ListOf",
    "Sigmas",
    "Names",
    "Entries",
    "ANY",
    "NONNEG",
    "POSITIVE",
    "Bound",
    "walk",
    "describe",
    "join_path",
    "check_depth",
    "check_sigma",
    "MAX_SIGMA",
]

ANY, NONNEG, POSITIVE = "any", "nonneg", "positive"

#: Largest 1σ accepted [SI units of its kind]: the covariance holds σ², grown by the run; 1e50 leaves
#: some 200 decades below the float's overflow, and is beyond anything physical in every kind.
MAX_SIGMA = 1e50
_SI_UNITS = {
    "angle": "rad",
    "rate": "rad/s",
    "velocity": "m/s",
    "length": "m",
    "acceleration": "m/s^2",
    "time": "s",
    "frequency": "Hz",
    "dimensionless": "",
    "rate_per_g": "rad/s per m/s^2",
}


def check_sigma(si, kind, path, value):
    """Refuse a 1σ too large for the covariance to hold (:data:`MAX_SIGMA`), naming ``path``.

    Parameters
    ----------
    si : float
        The 1σ [SI].
    kind : str
        Its quantity kind (``length`` …).
    path : str
        Key path for the message.
    value : object
        What the user wrote, echoed (shortened).

    Returns
    -------
    float
        ``si``.
    """
    if abs(si) > MAX_SIGMA:
        unit = _SI_UNITS.get(kind, "")
        raise ScenarioError(
            path,
            f"expected a 1σ of at most {MAX_SIGMA:g}{' ' + unit if unit else ''}, got "
            f"{shorten(repr(value))} (the covariance holds its square: far beyond any instrument "
            f"or reference)",
        )
    return si


@dataclass(frozen=True)
class Bound:
    """The largest magnitude a quantity may have: beyond it the input is taken for a mistake (docs/scenario.md).

    Parameters
    ----------
    si : float [SI]
        The bound.
    text : str
        It as written in messages and the documentation (``"3600 deg/hr"``).
    why : str
        What it is beyond, for the message (``"far beyond any gyro"``).
    """

    si: float
    text: str
    why: str

    def check(self, si, value, path):
        """Refuse ``|si| > self.si``, naming ``path``.

        Parameters
        ----------
        si : float [SI]
            The converted value.
        value : object
            The value as written, for the message.
        path : str
            Its key path.
        """
        if abs(si) > self.si:
            raise ScenarioError(
                path, f"expected at most {self.text} in magnitude ({self.why}), got {shorten(repr(value))}"
            )


# --- value specifications -------------------------------------------------------
class Spec:
    """What one key of a schema holds; the leaf specifications below derive from it."""

    def expects(self):
        """What the key must hold, in words, for messages.

        Returns
        -------
        str
            E.g. ``an angle such as '30 deg'``.
        """
        raise NotImplementedError

    def convert(self, value, path):
        """Check one document value and convert it to SI.

        Parameters
        ----------
        value : object
            The value as parsed.
        path : str
            Its dotted key path, for messages.

        Returns
        -------
        object
            The converted value.

        Raises
        ------
        ScenarioError
            Naming ``path`` and what was expected.
        """
        raise NotImplementedError


@dataclass(frozen=True)
class Quantity(Spec):
    """One quantity string of a :data:`micron_cov.units.KINDS` kind.

    Parameters
    ----------
    kind : str
        Quantity kind (``angle``, ``rate`` …).
    sign : str
        ``any``, ``nonneg`` or ``positive``.
    required : bool
        Whether the key must be given.
    bound : Bound, optional
        The largest magnitude accepted (docs/scenario.md, "Physical bounds").
    """

    kind: str
    sign: str = ANY
    required: bool = False
    bound: Bound | None = None

    def expects(self):
        return KINDS[self.kind][2]

    def convert(self, value, path):
        return _quantity(value, self.kind, self.sign, path, self.bound)


@dataclass(frozen=True)
class AngularAcceleration(Spec):
    """One angular acceleration such as ``"400 deg/s^2"`` (a rate per time unit, squared).

    Parameters
    ----------
    required : bool
        Whether the key must be given.
    bound : Bound, optional
        The largest magnitude accepted (docs/scenario.md, "Physical bounds").
    """

    required: bool = False
    bound: Bound | None = None

    def expects(self):
        return "an angular acceleration such as '400 deg/s^2'"

    def convert(self, value, path):
        si = _angular_acceleration(value, path, self.expects())
        if self.bound is not None:
            self.bound.check(si, value, path)
        return si


@dataclass(frozen=True)
class Triad(Spec):
    """Three quantity strings (one per axis), or one string for all three axes.

    Parameters
    ----------
    kind : str
        Quantity kind.
    sign : str
        ``any``, ``nonneg`` or ``positive``.
    required : bool
        Whether the key must be given.
    bound : Bound, optional
        The largest magnitude accepted (docs/scenario.md, "Physical bounds").
    """

    kind: str
    sign: str = ANY
    required: bool = False
    bound: Bound | None = None

    def expects(self):
        return f"a list of 3 values, each {KINDS[self.kind][2]} (or one value for all three axes)"

    def convert(self, value, path):
        return _triad(value, self.kind, self.sign, path, self.bound)


@dataclass(frozen=True)
class SampleTriad(Triad):
    """A :class:`Triad` of signed sample values, or a magnitude along a direction.

    The second form, ``{magnitude: "0.01 deg/hr", direction: [1, -1, 1]}``, is the vector of that
    length along the (normalised) direction: the report's sample inputs given as magnitudes
    (docs/mcsp.md, "Sample inputs").

    Parameters
    ----------
    kind : str
        Quantity kind.
    sign : str
        ``any``, ``nonneg`` or ``positive`` (of the triad's components; a magnitude is ≥ 0).
    required : bool
        Whether the key must be given.
    bound : Bound, optional
        The largest magnitude accepted per component (docs/scenario.md, "Physical bounds").
    """

    def expects(self):
        return super().expects() + ", or a mapping {magnitude: VALUE, direction: [3 numbers]}"

    def convert(self, value, path):
        if not isinstance(value, dict):
            return super().convert(value, path)
        for key in value:
            if key not in ("magnitude", "direction"):
                raise ScenarioError(join_path(path, key), "unknown key; expected one of: magnitude, direction")
        for key in ("magnitude", "direction"):
            if key not in value:
                raise ScenarioError(join_path(path, key), f"missing: expected {self.expects()}")
        size = _quantity(value["magnitude"], self.kind, NONNEG, join_path(path, "magnitude"))
        unit = _unit_vector(value["direction"], join_path(path, "direction"))
        out = size * unit
        if self.bound is not None:
            for i, x in enumerate(out):
                self.bound.check(float(x), value["magnitude"], f"{path}[{i}]")
        return out


@dataclass(frozen=True)
class Direction(Spec):
    """A direction: one of the axis names ``x``, ``y``, ``z``, or a list of 3 numbers (not all zero).

    Parameters
    ----------
    required : bool
        Whether the key must be given.

    Notes
    -----
    A name is kept as the name; a list becomes a tuple of 3 floats as given (the user of the
    direction normalises it).
    """

    required: bool = False

    def expects(self):
        return "one of 'x', 'y', 'z', or a list of 3 numbers (a vector, not all zero)"

    def convert(self, value, path):
        if isinstance(value, str):
            if value in ("x", "y", "z"):
                return value
            raise ScenarioError(path, f"expected {self.expects()}, got {describe(value)}")
        if not isinstance(value, list):
            raise ScenarioError(path, f"expected {self.expects()}, got {describe(value)}")
        _unit_vector(value, path)
        return tuple(float(x) for x in _numbers(value, (3,), path))


def _unit_vector(value, path):
    """The unit vector of a list of 3 finite numbers, not all zero."""
    v = _numbers(value, (3,), path)
    norm = float(np.linalg.norm(v))
    if not norm > 0 or not math.isfinite(norm):
        raise ScenarioError(path, f"expected a vector of non-zero finite length, got {shorten(repr(value))}")
    return v / norm


@dataclass(frozen=True)
class Numbers(Spec):
    """Bare numbers in a nested list of ``shape`` (3,) or (3, 3).

    Parameters
    ----------
    shape : tuple of int
        (3,) or (3, 3).
    required : bool
        Whether the key must be given.
    """

    shape: tuple
    required: bool = False

    def expects(self):
        return "a list of 3 numbers" if len(self.shape) == 1 else "a 3x3 matrix: a list of 3 rows of 3 numbers"

    def convert(self, value, path):
        return _numbers(value, self.shape, path)


@dataclass(frozen=True)
class PositiveNumber(Spec):
    """A bare positive number (no unit).

    Parameters
    ----------
    required : bool
        Whether the key must be given.
    """

    required: bool = False

    def expects(self):
        return "a positive number without a unit, such as 0.7"

    def convert(self, value, path):
        return _positive_number(value, path)


@dataclass(frozen=True)
class Text(Spec):
    """Free text (no NUL characters).

    Parameters
    ----------
    required : bool
        Whether the key must be given.
    """

    required: bool = False

    def expects(self):
        return "text"

    def convert(self, value, path):
        return _text(value, path)


@dataclass(frozen=True)
class Choice(Spec):
    """One of a few words.

    Parameters
    ----------
    options : tuple of str
        The allowed words.
    required : bool
        Whether the key must be given.
    """

    options: tuple
    required: bool = False

    def expects(self):
        return "one of " + ", ".join(f"'{o}'" for o in self.options)

    def convert(self, value, path):
        return _choice(value, self.options, path)


@dataclass(frozen=True)
class Paths(Spec):
    """A file path, or a list of file paths; converted to a list of (key path, file path).

    Parameters
    ----------
    required : bool
        Whether the key must be given.
    """

    required: bool = False

    def expects(self):
        return "a file path or a list of file paths"

    def convert(self, value, path):
        return _paths(value, path)


@dataclass(frozen=True)
class Sigmas(Spec):
    """1σ values of a kind decided by a sibling key (a measurement's ``type``): one quantity
    string, or a list of 1 to ``max_items`` of them. Checked here for shape only; the caller
    converts each item with :func:`micron_cov.units.parse_quantity` once it knows the kind.

    Parameters
    ----------
    max_items : int
        Longest list accepted.
    required : bool
        Whether the key must be given.
    """

    max_items: int = 3
    required: bool = False

    def expects(self):
        return "a 1σ value such as '30 m', or a list of one per measured axis"

    def convert(self, value, path):
        if isinstance(value, list):
            if not 1 <= len(value) <= self.max_items:
                raise ScenarioError(path, f"expected {self.expects()}, got {describe(value)}")
            for i, item in enumerate(value):
                if isinstance(item, (list, dict)) or item is None:
                    raise ScenarioError(f"{path}[{i}]", f"expected a 1σ value such as '30 m', got {describe(item)}")
            return list(value)
        if isinstance(value, dict) or value is None:
            raise ScenarioError(path, f"expected {self.expects()}, got {describe(value)}")
        return value


@dataclass(frozen=True)
class Names(Spec):
    """One word, or a list of words (names checked by the caller); converted to a tuple of (key path, word).

    Parameters
    ----------
    required : bool
        Whether the key must be given.
    """

    required: bool = False

    def expects(self):
        return "a name or a list of names"

    def convert(self, value, path):
        items = (
            [(path, value)]
            if isinstance(value, str)
            else ([(f"{path}[{i}]", v) for i, v in enumerate(value)] if isinstance(value, list) else None)
        )
        if not items:
            raise ScenarioError(path, f"expected {self.expects()}, got {describe(value)}")
        for key, word in items:
            if not isinstance(word, str) or not word.strip():
                raise ScenarioError(key, f"expected a name, got {describe(word)}")
        return tuple((key, word.strip()) for key, word in items)


@dataclass(frozen=True)
class Entries(Spec):
    """A mapping whose keys are names the caller checks (state names …); the values are kept as parsed.

    Parameters
    ----------
    required : bool
        Whether the key must be given.
    """

    required: bool = False

    def expects(self):
        return "a mapping of names to values"

    def convert(self, value, path):
        if not isinstance(value, dict):
            raise ScenarioError(path, f"expected {self.expects()}, got {describe(value)}")
        for key in value:
            if not isinstance(key, str):
                raise ScenarioError(path, f"expected names as keys, got {describe(key)}")
        return dict(value)


@dataclass(frozen=True)
class Section(Spec):
    """A mapping with the keys of ``fields``.

    Parameters
    ----------
    fields : dict
        Key to specification.
    required : bool
        Whether the key must be given.
    one_of : tuple of str
        Keys of which exactly one must be given.
    word : str or None
        A word accepted in place of the mapping (``errors.initial: from_alignment``),
        returned as it is.
    """

    fields: dict
    required: bool = False
    one_of: tuple = ()
    word: str | None = None

    def expects(self):
        keys = "a mapping with keys " + ", ".join(self.fields)
        return keys if self.word is None else f"{keys}, or the word '{self.word}'"


@dataclass(frozen=True)
class ListOf(Spec):
    """A list whose every item is ``item``.

    Parameters
    ----------
    item : object
        Specification of every item.
    required : bool
        Whether the key must be given.
    """

    item: object
    required: bool = False

    def expects(self):
        return "a list"


# --- walking the schema ---------------------------------------------------------------
def walk(value, spec, path):
    """Check ``value`` against ``spec`` and return it converted.

    Parameters
    ----------
    value : object
        Part of a parsed document.
    spec : Section, ListOf or a value specification
        What it must be.
    path : str
        Its dotted key path, for messages.

    Returns
    -------
    object
        Sections as dicts of their present keys, lists as lists, leaves in SI.

    Raises
    ------
    ScenarioError
        Naming the key path and what was expected.
    """
    if isinstance(spec, Section):
        return _walk_section(value, spec, path)
    if isinstance(spec, ListOf):
        if not isinstance(value, list):
            raise ScenarioError(path, f"expected a list, got {describe(value)}")
        return [walk(item, spec.item, f"{path}[{i}]") for i, item in enumerate(value)]
    return spec.convert(value, path)


def _walk_section(value, spec, path):
    if spec.word is not None and value == spec.word:
        return value
    if not isinstance(value, dict):
        raise ScenarioError(path, f"expected {spec.expects()}, got {describe(value)}")
    for key in value:
        _check_key(key, spec, path)
    given = [key for key in spec.one_of if key in value]
    if spec.one_of and len(given) != 1:
        found = "both" if given else "neither"
        raise ScenarioError(path, f"expected exactly one of {' or '.join(spec.one_of)}, got {found}")
    out = {}
    for key, sub in spec.fields.items():
        sub_path = join_path(path, key)
        present = value.get(key) is not None or (key in value and not isinstance(sub, (Section, ListOf)))
        if present:
            out[key] = walk(value[key], sub, sub_path)
        elif sub.required:
            raise ScenarioError(sub_path, f"missing: expected {sub.expects()}")
    return out


def _check_key(key, spec, path):
    if not isinstance(key, str):
        raise ScenarioError(path, f"expected keys that are text ({', '.join(spec.fields)}), got {describe(key)}")
    if key not in spec.fields:
        close = nearest_name(key, spec.fields) if isinstance(key, str) else None
        hint = f" (did you mean '{close}'?)" if close else f"; expected one of: {', '.join(spec.fields)}"
        raise ScenarioError(join_path(path, key), f"unknown key{hint}")


def join_path(path, key):
    """``path.key`` (``key`` alone at the top), a long key shortened, a non-text key described.

    Parameters
    ----------
    path : str
        Dotted key path of the parent.
    key : object
        The key.

    Returns
    -------
    str
        The dotted path of the child.
    """
    key = shorten(key) if isinstance(key, str) else f"<{type(key).__name__} key>"
    return f"{path}.{key}" if path else key


def describe(value):
    """A short description of a found value, for error messages (never a huge repr).

    Parameters
    ----------
    value : object
        What the document holds.

    Returns
    -------
    str
        ``the number 3``, ``the text '…'`` (at most about 60 characters), ``a list of 2 items`` …
    """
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
        return f"the text {shorten(value)!r}"
    if isinstance(value, list):
        return f"a list of {len(value)} item{'s' if len(value) != 1 else ''}"
    if isinstance(value, dict):
        return "a mapping"
    return f"a value of type {type(value).__name__}"


# --- leaf converters -------------------------------------------------------------------
def _quantity(value, kind, sign, path, bound=None):
    """SI value of one quantity string, checked for sign (and magnitude, with a :class:`Bound`)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**15:
        raise ScenarioError(path, f"missing unit: expected {KINDS[kind][2]}, got {describe(value)}")
    si = parse_quantity(value, kind, path)
    if sign == NONNEG and si < 0:
        raise ScenarioError(path, f"expected a 1σ value >= 0, got {shorten(repr(value))}")
    if sign == NONNEG:
        check_sigma(si, kind, path, value)
    if sign == POSITIVE and not si > 0:
        raise ScenarioError(path, f"expected a positive {kind}, got {shorten(repr(value))}")
    if bound is not None:
        bound.check(si, value, path)
    return si


def _angular_acceleration(value, path, expects):
    """SI value [rad/s²] of ``"N ANGLE/TIME^2"``: the rate ``N ANGLE/TIME`` divided by one TIME."""
    if isinstance(value, str):
        head, slash, tail = value.rpartition("/")
        tail = tail.strip()
        for power in ("^2", "**2", "²"):
            if slash and tail.endswith(power) and tail[: -len(power)].strip():
                unit = tail[: -len(power)].strip()
                try:
                    rate = parse_quantity(f"{head}/{unit}", "rate", path)
                    per = parse_quantity(f"1 {unit}", "time", path)
                except ScenarioError:
                    break
                return rate / per
    raise ScenarioError(path, f"expected {expects}, got {describe(value)}")


def _triad(value, kind, sign, path, bound=None):
    """Three SI values [SI], from a list of three strings or one string for all axes."""
    if not isinstance(value, list):
        return np.full(3, _quantity(value, kind, sign, path, bound))
    if len(value) != 3:
        raise ScenarioError(
            path, f"expected a list of 3 values (one per axis) or one value for all three, got {describe(value)}"
        )
    return np.array([_quantity(item, kind, sign, f"{path}[{i}]", bound) for i, item in enumerate(value)])


def _numbers(value, shape, path):
    """Nested list of bare numbers of ``shape`` as a float array."""
    if not shape:
        return _number(value, path)
    what = "numbers" if len(shape) == 1 else f"rows of {shape[1]} numbers"
    if not isinstance(value, list) or len(value) != shape[0]:
        raise ScenarioError(path, f"expected a list of {shape[0]} {what}, got {describe(value)}")
    return np.array([_numbers(item, shape[1:], f"{path}[{i}]") for i, item in enumerate(value)])


def _number(value, path):
    """A finite bare number (bool and text refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        hint = " (remove the quotes)" if isinstance(value, str) and _looks_numeric(value) else ""
        raise ScenarioError(path, f"expected a number, got {describe(value)}{hint}")
    try:
        number = float(value)
    except OverflowError:
        raise ScenarioError(path, f"expected a finite number, got {describe(value)}") from None
    if not math.isfinite(number):
        raise ScenarioError(path, f"expected a finite number, got {describe(value)}")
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
        raise ScenarioError(path, f"expected a positive number, got {describe(value)}")
    return number


def _text(value, path):
    if not isinstance(value, str):
        raise ScenarioError(path, f"expected text (quote it), got {describe(value)}")
    if "\0" in value:
        raise ScenarioError(path, f"expected text without NUL characters, got {shorten(repr(value))}")
    return value


def _choice(value, options, path):
    if isinstance(value, str) and value in options:
        return value
    close = nearest_name(value, options) if isinstance(value, str) else None
    hint = f" (did you mean '{close}'?)" if close else ""
    raise ScenarioError(path, f"expected one of {', '.join(options)}, got {describe(value)}{hint}")


def _paths(value, path):
    """[(key path, file path)] from one path or a list of paths."""
    items = [(path, value)] if not isinstance(value, list) else [(f"{path}[{i}]", v) for i, v in enumerate(value)]
    for where, item in items:
        if not isinstance(item, str) or not item.strip():
            raise ScenarioError(where, f"expected a file path, got {describe(item)}")
        if "\0" in item:
            raise ScenarioError(where, f"expected a file path, got {shorten(repr(item))} (it holds a NUL character)")
    return items


def check_depth(value, path, depth=1):
    """Refuse documents nested deeper than MAX_DEPTH (also catches self-referencing dicts).

    Parameters
    ----------
    value : object
        A parsed document or part of it.
    path : str
        Its dotted key path.
    depth : int
        Its nesting level (1 at the top).

    Raises
    ------
    ScenarioError
        If anything lies deeper than :data:`micron_cov.scenario.yaml_safe.MAX_DEPTH`.
    """
    if depth > MAX_DEPTH:
        raise ScenarioError(path, f"nested deeper than {MAX_DEPTH} levels; a scenario needs at most 7")
    if isinstance(value, dict):
        for key, sub in value.items():
            check_depth(sub, join_path(path, key), depth + 1)
    elif isinstance(value, list):
        for i, sub in enumerate(value):
            check_depth(sub, f"{path}[{i}]", depth + 1)
