"""The unit registry: what a scenario may spell, and that it agrees with pint's defaults."""

import math

import pint
import pytest

from micron_cov import units
from micron_cov.errors import ScenarioError


def _names(definitions):
    """Every unit name and alias defined in a pint definitions text (prefixes excluded)."""
    names = []
    for line in definitions.strip().splitlines():
        if line.split("=")[0].strip().endswith("-"):
            continue
        names += [part.strip() for i, part in enumerate(line.split("=")) if i != 1 and part.strip() not in ("_", "")]
    return [n for n in names if not n.startswith("[")]


@pytest.fixture(scope="module")
def full_registry():
    return pint.UnitRegistry()


PINT_NAME = {"gee": (1.0, "standard_gravity"), "ppb": (1e-9, "dimensionless")}  # ours, in pint's spelling


@pytest.mark.parametrize("name", _names(units.DEFINITIONS))
def test_every_unit_equals_pints_default(name, full_registry):
    ours = units.unit_registry().Quantity(1.0, name).to_base_units()
    theirs = full_registry.Quantity(*PINT_NAME.get(name, (1.0, name))).to_base_units()
    assert ours.magnitude == theirs.magnitude
    assert str(ours.dimensionality) == str(theirs.dimensionality)


@pytest.mark.parametrize("text, kind, si", [
    ("20 arcsec", "angle", 20 * math.pi / 180 / 3600),
    ("0.1 mrad", "angle", 1e-4),
    ("0.01 deg/hr", "rate", 0.01 * math.pi / 180 / 3600),
    ("0.1 ft/s", "velocity", 0.03048),
    ("0.2 kts", "velocity", 0.2 * 1852 / 3600),
    ("0.1 nm", "length", 185.2),
    ("50 ug", "acceleration", 50e-6 * 9.80665),
    ("1e-4 m/s^2", "acceleration", 1e-4),
    ("12 hr", "time", 43200.0),
    ("10 min", "time", 600.0),
    ("2 days", "time", 172800.0),
    ("100 ppm", "dimensionless", 1e-4),
    ("5 ppb", "dimensionless", 5e-9),
    ("0.1 deg/hr/g", "rate_per_g", 0.1 * math.pi / 180 / 3600 / 9.80665),
])
def test_parse_quantity_si(text, kind, si):
    assert units.parse_quantity(text, kind, "k") == pytest.approx(si, rel=1e-15)


@pytest.mark.parametrize("text, kind, message", [
    ("5 parsec", "length", "unknown unit 'parsec'"),
    ("10 kg", "length", "unknown unit 'kg'"),
    ("3 arcmn", "angle", "did you mean 'arcmin'"),
    ("3 ft", "angle", "wrong unit"),
    ("3 deg", "length", "wrong unit"),
])
def test_bad_units_refused(text, kind, message):
    with pytest.raises(ScenarioError, match=message):
        units.parse_quantity(text, kind, "k")
