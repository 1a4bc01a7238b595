"""Units at the edges: parsing quantity strings and converting to display units.

Everything inside micron-cov is SI (rad, m, s, m/s, m/s², rad/s). Units appear
only when a scenario is read (:func:`parse_quantity`) and when results are
written (:func:`to_display`).

Conventions of the quantity strings, chosen for inertial navigation:

* ``g`` is standard gravity (9.80665 m/s²), never the gram: ``"50 ug"`` is
  50 micro-g and ``"0.1 deg/hr/g"`` a mass-unbalance coefficient.
* ``nm`` is the nautical mile (1852 m), never the nanometre; ``kts`` the knot.
* ``ppm``, ``mrad``, ``urad`` are accepted for dimensionless scale factors.
"""

from __future__ import annotations

import math
import re
from functools import lru_cache

import numpy as np

from .errors import ScenarioError, nearest_name

__all__ = ["parse_quantity", "unit_registry", "DEFINITIONS", "to_display", "display_factor", "KINDS", "ARCSEC", "DEG_PER_HR", "UG", "FT", "NM", "KTS"]

# SI value of one display unit -- written out so that writing results needs no
# unit library, and so that tests can state tolerances in physical units.
ARCSEC = math.pi / 180.0 / 3600.0  # [rad]
ARCMIN = math.pi / 180.0 / 60.0  # [rad]
DEG = math.pi / 180.0  # [rad]
DEG_PER_HR = math.pi / 180.0 / 3600.0  # [rad/s]
G0 = 9.80665  # [m/s^2] standard gravity (unit "g")
UG = 1e-6 * G0  # [m/s^2]
FT = 0.3048  # [m]
NM = 1852.0  # [m]
KTS = NM / 3600.0  # [m/s]
HR = 3600.0  # [s]

_DISPLAY = {
    "rad": 1.0, "mrad": 1e-3, "urad": 1e-6, "deg": DEG, "arcmin": ARCMIN, "arcsec": ARCSEC,
    "m/s": 1.0, "ft/s": FT, "kts": KTS,
    "m": 1.0, "km": 1e3, "ft": FT, "nm": NM,
    "s": 1.0, "min": 60.0, "hr": HR,
    "deg/hr": DEG_PER_HR, "rad/s": 1.0,
    "ug": UG, "m/s^2": 1.0,
    "ppm": 1e-6, "-": 1.0,
    "deg/hr/g": DEG_PER_HR / G0, "rad s/m": 1.0,
}

#: What each kind of quantity must be, as a pint dimensionality, and whether an
#: angle unit must (True), may (None) or must not (False) appear in it.
KINDS = {
    "angle": ("[]", True, "an angle such as '20 arcsec', '3 arcmin', '0.1 mrad'"),
    "rate": ("1/[time]", True, "an angular rate such as '0.01 deg/hr'"),
    "velocity": ("[length]/[time]", False, "a velocity such as '0.1 ft/s' or '0.2 kts'"),
    "length": ("[length]", False, "a length such as '100 ft', '0.1 nm', '30 m'"),
    "acceleration": ("[length]/[time]**2", False, "an acceleration such as '50 ug' or '1e-4 m/s^2'"),
    "time": ("[time]", False, "a time such as '60 s', '10 min', '12 hr'"),
    "dimensionless": ("[]", None, "a dimensionless ratio such as '100 ppm' or '0.1 mrad'"),
    "rate_per_g": ("[time]/[length]", True, "a drift per g such as '0.1 deg/hr/g'"),
}

_ANGLE_TOKENS = {"rad", "mrad", "urad", "µrad", "deg", "degree", "degrees", "arcsec", "arcmin", "radian", "radians"}
_KNOWN_TOKENS = sorted(
    {"rad", "mrad", "urad", "deg", "arcsec", "arcmin", "hr", "h", "min", "s", "ms", "day",
     "m", "km", "ft", "nm", "nmi", "kts", "knot", "g", "ug", "mg", "ppm", "ppb", "percent"}
)
_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")
_TOKEN = re.compile(r"[A-Za-zµμ_]+")
_REWRITE = {"g": "gee", "ug": "ugee", "µg": "ugee", "μg": "ugee", "mg": "mgee", "ng": "ngee",
            "nm": "nmi", "kts": "knot", "kt": "knot", "µrad": "urad", "μrad": "urad"}


#: The units a scenario may spell, as pint definitions. Each line but ``ppb``
#: (which pint lacks) copies pint's own default definition, the same chain of
#: factors, so the SI values agree to the last bit; pint's full default
#: registry takes some 0.25 s to build on every command, this one a few
#: milliseconds.
#: ``tests/test_units.py`` checks every name here against pint's defaults.
DEFINITIONS = """
pico- = 1e-12 = p-
nano- = 1e-9 = n-
micro- = 1e-6 = µ- = μ- = u- = mu- = mc-
milli- = 1e-3 = m-
centi- = 1e-2 = c-
kilo- = 1e3 = k-
pi = 3.1415926535897932384626433832795028841971693993751 = π
meter = [length] = m = metre
second = [time] = s = sec
radian = [] = rad
turn = 2 * π * radian = _ = revolution = cycle = circle
degree = π / 180 * radian = deg = arcdeg = arcdegree = angular_degree
arcminute = degree / 60 = arcmin = arc_minute = angular_minute
arcsecond = arcminute / 60 = arcsec = arc_second = angular_second
percent = 0.01 = %
ppm = 1e-6
minute = 60 * second = min
hour = 60 * minute = h = hr
day = 24 * hour = d
yard = 0.9144 * meter = yd = international_yard
foot = yard / 3 = ft = international_foot = feet = international_feet
inch = yard / 36 = in = international_inch = inches = international_inches
mile = 1760 * yard = mi = international_mile
nautical_mile = 1852 * meter = nmi
knot = nautical_mile / hour = kn = kt = knot_international = international_knot
mile_per_hour = mile / hour = mph = MPH
foot_per_second = foot / second = fps
gee = 9.80665 * meter / second ** 2
ppb = 1e-9
"""


@lru_cache(maxsize=1)
def unit_registry():
    """The pint registry of :data:`DEFINITIONS`, built once, on the first parse.

    Returns
    -------
    pint.UnitRegistry
        The registry every quantity string is parsed with (``--help`` never
        builds it).
    """
    import pint

    ureg = pint.UnitRegistry(None)
    ureg.load_definitions(DEFINITIONS.strip().splitlines())
    return ureg


@lru_cache(maxsize=4096)
def _unit_si(unit_text):
    """SI factor and dimensionality of a unit expression (cached)."""
    ureg = unit_registry()
    rewritten = _TOKEN.sub(lambda m: _REWRITE.get(m.group(0), m.group(0)), unit_text)
    quantity = ureg.Quantity(1.0, rewritten).to_base_units()
    return float(quantity.magnitude), str(quantity.dimensionality)


def _suggest(word):
    close = nearest_name(word, _KNOWN_TOKENS)
    return f" (did you mean '{close}'?)" if close else ""


def parse_quantity(value, kind, path):
    """Parse a quantity string into its SI value.

    Parameters
    ----------
    value : str
        Number and unit, e.g. ``"0.005 deg/hr"``.
    kind : str
        One of :data:`KINDS` (``angle``, ``rate``, ``velocity``, ``length``,
        ``acceleration``, ``time``, ``dimensionless``, ``rate_per_g``).
    path : str
        Key path of the value, used in error messages.

    Returns
    -------
    float
        The value in SI (rad, rad/s, m/s, m, m/s², s, -, rad·s/m).

    Raises
    ------
    ScenarioError
        If the value is not a string with a number and a unit of the right kind,
        or is not finite.
    """
    dims, needs_angle, example = KINDS[kind]
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise ScenarioError(path, f"expected {example}, got {type(value).__name__}")
    if not isinstance(value, str):
        raise ScenarioError(path, f"missing unit: expected {example}, got the bare number {_show_number(value)}")
    if len(value) > 200:
        raise ScenarioError(path, f"quantity string too long ({len(value)} characters)")
    match = _NUMBER.match(value)
    if not match:
        raise ScenarioError(path, f"expected {example}, got {value!r}")
    number_text, unit_text = match.groups()
    if not unit_text:
        raise ScenarioError(path, f"missing unit: expected {example}, got {value!r}")
    number = float(number_text)
    tokens = _TOKEN.findall(unit_text)
    try:
        factor, found_dims = _unit_si(unit_text)
    except Exception as exc:  # pint raises several types for bad expressions
        unknown = next((t for t in tokens if _is_undefined(t)), None)
        if unknown is not None:
            raise ScenarioError(path, f"unknown unit '{unknown}' in {value!r}{_suggest(unknown)}") from None
        raise ScenarioError(path, f"cannot read the unit of {value!r}: {exc}") from None
    has_angle = any(t in _ANGLE_TOKENS for t in tokens)
    wanted = unit_registry().get_dimensionality(dims) if dims != "[]" else None
    dims_ok = (found_dims == "dimensionless") if wanted is None else (found_dims == str(wanted))
    if not dims_ok or (needs_angle is True and not has_angle) or (needs_angle is False and has_angle):
        odd = next((t for t in tokens if t not in _KNOWN_TOKENS and t not in _ANGLE_TOKENS), None)
        hint = _suggest(odd) if odd else ""
        raise ScenarioError(path, f"wrong unit: expected {example}, got {value!r}{hint}")
    si = number * factor
    if not math.isfinite(si):
        raise ScenarioError(path, f"value is not finite: {value!r}")
    return si


def _show_number(value):
    """A bare number for a message; never formats a huge integer (Python refuses > 4300 digits)."""
    if isinstance(value, int) and abs(value) >= 10**15:
        return f"(an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits)"
    return repr(value)


def _is_undefined(token):
    try:
        _unit_si(token)
        return False
    except Exception:
        return True


def display_factor(unit):
    """SI value of one display unit.

    Parameters
    ----------
    unit : str
        A display unit spelt as in result files (``arcsec``, ``kts``, ``nm`` …).

    Returns
    -------
    float
        How many SI units one display unit is.
    """
    try:
        return _DISPLAY[unit]
    except KeyError:
        raise ValueError(f"unknown display unit {unit!r}; known: {', '.join(_DISPLAY)}") from None


def to_display(value_si, unit):
    """Convert SI values to a display unit.

    Parameters
    ----------
    value_si : array_like
        Values in SI.
    unit : str
        Display unit (see :func:`display_factor`).

    Returns
    -------
    ndarray or float
        The values in ``unit``.
    """
    return np.asarray(value_si) / display_factor(unit)


def display_units():
    """All display-unit spellings, in a stable order.

    Returns
    -------
    tuple of str
        The keys accepted by :func:`display_factor`.
    """
    return tuple(_DISPLAY)
