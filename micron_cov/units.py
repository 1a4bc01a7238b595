"""Units at the edges: parsing quantity strings and converting to display units.

Everything inside micron-cov is SI (rad, m, s, m/s, m/s², rad/s). Units appear
only when a scenario is read (:func:`parse_quantity`) and when results are
written (:func:`to_display`).

Conventions of the quantity strings, chosen for inertial navigation:

* ``g`` is standard gravity (9.80665 m/s²), never the gram: ``"50 ug"`` is
  50 micro-g and ``"0.1 deg/hr/g"`` a mass-unbalance coefficient.
* ``nm`` is the nautical mile (1852 m), never the nanometre; ``kts`` the knot.
* ``ppm``, ``mrad``, ``urad`` are accepted for dimensionless scale factors.

pint parses every unit expression, with a registry of only the units above
(:data:`DEFINITIONS`). Importing pint costs more than a whole laboratory run,
so what pint made of each expression it accepted (SI factor, dimensionality)
is remembered in a small JSON file, ``units-HASH.json`` in the user's cache
directory: ``$MICRON_COV_CACHE_DIR``, else ``$XDG_CACHE_HOME/micron-cov``,
else ``~/.cache/micron-cov``. The hash covers :data:`DEFINITIONS`, the
spelling rewrites and the installed pint, so a change of any of them starts a
new file; refused expressions are never remembered (pint words every error).
``MICRON_COV_CACHE_DIR=""`` turns the file off.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import math
import os
import re
from functools import lru_cache
from pathlib import Path

import numpy as np

from .errors import ScenarioError, nearest_name

__all__ = [
    "parse_quantity",
    "unit_registry",
    "unit_memo_path",
    "DEFINITIONS",
    "DIMENSIONALITY_TEXT",
    "to_display",
    "display_factor",
    "si_unit",
    "display_units",
    "KINDS",
    "ARCSEC",
    "DEG_PER_HR",
    "UG",
    "FT",
    "NM",
    "KTS",
]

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
    "rad": 1.0,
    "mrad": 1e-3,
    "urad": 1e-6,
    "deg": DEG,
    "arcmin": ARCMIN,
    "arcsec": ARCSEC,
    "m/s": 1.0,
    "ft/s": FT,
    "kts": KTS,
    "m": 1.0,
    "km": 1e3,
    "ft": FT,
    "nm": NM,
    "s": 1.0,
    "min": 60.0,
    "hr": HR,
    "deg/hr": DEG_PER_HR,
    "rad/s": 1.0,
    "ug": UG,
    "m/s^2": 1.0,
    "ppm": 1e-6,
    "-": 1.0,
    "deg/hr/g": DEG_PER_HR / G0,
    "rad s/m": 1.0,
    # IMU noise levels (rad/√s, m/s/√s, rad/s/√s inside)
    "deg/sqrt(hr)": DEG / 60.0,
    "ug/sqrt(Hz)": UG,
    "deg/hr/sqrt(hr)": DEG_PER_HR / 60.0,
}

#: The SI unit each display unit is converted to inside micron-cov (:func:`si_unit`).
_SI_UNITS = {
    "rad": "rad",
    "mrad": "rad",
    "urad": "rad",
    "deg": "rad",
    "arcmin": "rad",
    "arcsec": "rad",
    "m/s": "m/s",
    "ft/s": "m/s",
    "kts": "m/s",
    "m": "m",
    "km": "m",
    "ft": "m",
    "nm": "m",
    "s": "s",
    "min": "s",
    "hr": "s",
    "deg/hr": "rad/s",
    "rad/s": "rad/s",
    "ug": "m/s^2",
    "m/s^2": "m/s^2",
    "ppm": "-",
    "-": "-",
    "deg/hr/g": "rad s/m",
    "rad s/m": "rad s/m",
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
    "frequency": ("1/[time]", False, "a frequency such as '64 Hz'"),
    "dimensionless": ("[]", None, "a dimensionless ratio such as '100 ppm' or '0.1 mrad'"),
    "rate_per_g": ("[time]/[length]", True, "a drift per g such as '0.1 deg/hr/g'"),
    # white-noise and random-walk levels as datasheets give them (docs/scenario.md, "IMU noise")
    "angle_random_walk": (
        "1/[time]**0.5",
        True,
        "an angle random walk such as '0.002 deg/sqrt(hr)' or '0.12 deg/hr/sqrt(Hz)'",
    ),
    "velocity_random_walk": (
        "[length]/[time]**1.5",
        False,
        "a velocity random walk such as '10 ug/sqrt(Hz)' or '0.01 ft/s/sqrt(hr)'",
    ),
    "rate_random_walk": ("1/[time]**1.5", True, "a rate random walk such as '1e-4 deg/hr/sqrt(hr)'"),
}

_ANGLE_TOKENS = {
    "rad",
    "mrad",
    "urad",
    "µrad",
    "μrad",
    "deg",
    "degree",
    "degrees",
    "arcsec",
    "arcmin",
    "radian",
    "radians",
    "arcsecond",
    "arcminute",
    "arc_second",
    "arc_minute",
    "angular_second",
    "angular_minute",
    "turn",
    "revolution",
    "cycle",
    "circle",
    "arcdeg",
    "arcdegree",
    "angular_degree",
}
_KNOWN_TOKENS = sorted(
    {
        "rad",
        "mrad",
        "urad",
        "deg",
        "arcsec",
        "arcmin",
        "hr",
        "h",
        "min",
        "s",
        "ms",
        "day",
        "m",
        "km",
        "ft",
        "nm",
        "nmi",
        "kts",
        "knot",
        "g",
        "ug",
        "mg",
        "ppm",
        "ppb",
        "percent",
        "Hz",
    }
)
_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")
_TOKEN = re.compile(r"[A-Za-zµμ_]+")
#: Square roots of a unit as datasheets spell them: ``sqrt(hr)``, ``√hr``, ``√(hr)``, ``rt-hr``, ``rtHz``
#: (each becomes ``(…)**0.5`` before pint reads the expression; ``hr^0.5`` pint reads itself).
_SQRT = re.compile(r"(?:sqrt\s*\(\s*([^()]+?)\s*\)|√\s*\(\s*([^()]+?)\s*\)|√\s*([A-Za-zµμ_]+)|\brt-?([A-Za-zµμ_]+))")


def _roots(unit_text):
    """``unit_text`` with every spelt square root written as a power pint reads."""
    if "sqrt" not in unit_text and "√" not in unit_text and "rt" not in unit_text:
        return unit_text
    return _SQRT.sub(lambda m: f"({next(g for g in m.groups() if g)})**0.5", unit_text)


_REWRITE = {
    "g": "gee",
    "ug": "ugee",
    "µg": "ugee",
    "μg": "ugee",
    "mg": "mgee",
    "ng": "ngee",
    "nm": "nmi",
    "kts": "knot",
    "kt": "knot",
    "µrad": "urad",
    "μrad": "urad",
}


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
hertz = 1 / second = Hz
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


#: pint's spelling of each dimensionality in :data:`KINDS` (tests/test_units.py checks it).
DIMENSIONALITY_TEXT = {
    "[]": "dimensionless",
    "1/[time]": "1 / [time]",
    "[length]/[time]": "[length] / [time]",
    "[length]": "[length]",
    "[length]/[time]**2": "[length] / [time] ** 2",
    "[time]": "[time]",
    "[time]/[length]": "[time] / [length]",
    "1/[time]**0.5": "1 / [time] ** 0.5",
    "[length]/[time]**1.5": "[length] / [time] ** 1.5",
    "1/[time]**1.5": "1 / [time] ** 1.5",
}
_MEMO_LIMIT = 4096  # expressions remembered per file (a scenario has a few dozen)


def unit_memo_path():
    """The file remembering what pint made of each unit expression, or None when turned off.

    Returns
    -------
    pathlib.Path or None
        ``units-HASH.json`` in the cache directory (see the module docstring).
    """
    folder = os.environ.get("MICRON_COV_CACHE_DIR")
    if folder is None:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        folder = os.path.join(base, "micron-cov")
    if not folder:
        return None
    return Path(folder) / f"units-{_memo_key()}.json"


@lru_cache(maxsize=1)
def _memo_key():
    """Hash of everything that decides pint's answers: definitions, rewrites, the installed pint."""
    import importlib.util

    spec = importlib.util.find_spec("pint")
    origin = spec.origin if spec and spec.origin else ""
    try:
        stamp = os.stat(origin).st_mtime_ns if origin else 0
    except OSError:
        stamp = 0
    text = json.dumps([DEFINITIONS, sorted(_REWRITE.items()), origin, stamp])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class _Memo:
    """Unit expression → (SI factor, dimensionality), read once, written back at exit if it grew."""

    def __init__(self):
        self.path = unit_memo_path()
        self.entries = self._read()
        self.added = {}

    def _read(self):
        try:
            data = json.loads(self.path.read_text(encoding="utf-8")) if self.path else {}
        except (OSError, ValueError):
            return {}
        ok = isinstance(data, dict) and all(
            isinstance(v, list) and len(v) == 2 and isinstance(v[0], float) and isinstance(v[1], str)
            for v in data.values()
        )
        return data if ok else {}

    def get(self, unit_text):
        found = self.entries.get(unit_text)
        return None if found is None else (found[0], found[1])

    def add(self, unit_text, factor, dims):
        if self.path is not None and len(self.entries) < _MEMO_LIMIT:
            self.entries[unit_text] = self.added[unit_text] = [factor, dims]

    def save(self):
        """Merge what was added into the file (atomically); a cache that cannot be written is skipped."""
        if not self.added:
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            merged = {**self._read(), **self.added}
            tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps(merged, sort_keys=True), encoding="utf-8")
            os.replace(tmp, self.path)
            self.added = {}
        except OSError:
            pass


@lru_cache(maxsize=1)
def _memo():
    memo = _Memo()
    atexit.register(memo.save)
    return memo


@lru_cache(maxsize=4096)
def _unit_si(unit_text):
    """SI factor and dimensionality of a unit expression: remembered, else parsed by pint."""
    found = _memo().get(unit_text)
    if found is not None:
        return found
    factor, dims = _pint_unit_si(unit_text)
    _memo().add(unit_text, factor, dims)
    return factor, dims


def _pint_unit_si(unit_text):
    """SI factor and dimensionality of a unit expression, parsed by pint."""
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
    unit_text = _roots(unit_text)
    if "//" in unit_text:  # pint reads it as floor division, i.e. '/': a typo must not pass
        raise ScenarioError(path, f"cannot read the unit of {value!r}: '//' is not a unit operator (write '/')")
    tokens = _TOKEN.findall(unit_text)
    try:
        factor, found_dims = _unit_si(unit_text)
    except ImportError:  # pint missing is a broken installation, not a bad unit
        raise
    except Exception as exc:  # pint raises several types for bad expressions
        unknown = next((t for t in tokens if _is_undefined(t)), None)
        if unknown is not None:
            raise ScenarioError(path, f"unknown unit '{unknown}' in {value!r}{_suggest(unknown)}") from None
        raise ScenarioError(path, f"cannot read the unit of {value!r}: {exc}") from None
    has_angle = any(t in _ANGLE_TOKENS for t in tokens)
    dims_ok = found_dims == DIMENSIONALITY_TEXT[dims]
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
        _pint_unit_si(token)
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


def si_unit(display_unit):
    """The SI unit that a display unit is converted to inside micron-cov.

    Parameters
    ----------
    display_unit : str
        A unit accepted by :func:`display_factor` (a state's display unit).

    Returns
    -------
    str
        ``rad``, ``m/s``, ``m``, ``s``, ``rad/s``, ``m/s^2``, ``-`` or ``rad s/m``.
    """
    try:
        return _SI_UNITS[display_unit]
    except KeyError:
        raise ValueError(f"no SI unit known for the display unit {display_unit!r}") from None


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
