"""The unit registry: what a scenario may spell, and that it agrees with pint's defaults."""

import json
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


@pytest.mark.parametrize(
    "text, kind, si",
    [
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
    ],
)
def test_parse_quantity_si(text, kind, si):
    assert units.parse_quantity(text, kind, "k") == pytest.approx(si, rel=1e-15)


@pytest.mark.parametrize(
    "text, kind, message",
    [
        ("5 parsec", "length", "unknown unit 'parsec'"),
        ("10 kg", "length", "unknown unit 'kg'"),
        ("3 arcmn", "angle", "did you mean 'arcmin'"),
        ("3 ft", "angle", "wrong unit"),
        ("3 deg", "length", "wrong unit"),
        ("1 ft//s", "velocity", "not a unit operator"),  # pint would read floor division as /
        ("0.01 deg//hr", "rate", "not a unit operator"),
    ],
)
def test_bad_units_refused(text, kind, message):
    with pytest.raises(ScenarioError, match=message):
        units.parse_quantity(text, kind, "k")


def test_dimensionality_texts_are_pints():
    for dims, text in units.DIMENSIONALITY_TEXT.items():
        got = "dimensionless" if dims == "[]" else str(units.unit_registry().get_dimensionality(dims))
        assert got == text
    assert {dims for dims, _, _ in units.KINDS.values()} <= set(units.DIMENSIONALITY_TEXT)


# --- the memo of pint's answers -----------------------------------------------------------------
@pytest.fixture
def fresh_memo(tmp_path, monkeypatch):
    """An empty memo directory, and no expression remembered in this process."""
    monkeypatch.setenv("MICRON_COV_CACHE_DIR", str(tmp_path))
    for cached in (units._memo, units._unit_si):
        cached.cache_clear()
    yield tmp_path
    for cached in (units._memo, units._unit_si):
        cached.cache_clear()


def test_a_parsed_unit_is_remembered_and_read_back_without_pint(fresh_memo, monkeypatch):
    assert units.parse_quantity("0.1 deg/hr/g", "rate_per_g", "k") == pytest.approx(4.94372370900905e-08, rel=1e-15)
    units._memo().save()
    memo = json.loads(units.unit_memo_path().read_text())
    assert set(memo) == {"deg/hr/g"} and memo["deg/hr/g"][1] == "[time] / [length]"
    # a new process: nothing in memory, and pint cannot be reached
    units._memo.cache_clear(), units._unit_si.cache_clear()
    monkeypatch.setattr(units, "unit_registry", lambda: pytest.fail("pint was asked again"))
    assert units.parse_quantity("0.2 deg/hr/g", "rate_per_g", "k") == pytest.approx(9.8874474180181e-08, rel=1e-15)


def test_a_missing_units_library_is_not_reported_as_an_unknown_unit(fresh_memo, monkeypatch):
    def no_pint():
        raise ModuleNotFoundError("No module named 'pint'")

    monkeypatch.setattr(units, "unit_registry", no_pint)
    with pytest.raises(ModuleNotFoundError, match="pint"):  # not "unknown unit 'deg' (did you mean 'deg'?)"
        units.parse_quantity("33.8 deg", "angle", "site.latitude")


def test_a_refused_unit_is_never_remembered(fresh_memo):
    with pytest.raises(ScenarioError, match="unknown unit 'parsec'"):
        units.parse_quantity("5 parsec", "length", "k")
    with pytest.raises(ScenarioError, match="wrong unit"):
        units.parse_quantity("5 ft", "angle", "k")  # ft is remembered: a fact about ft, not a verdict
    units._memo().save()
    assert set(json.loads(units.unit_memo_path().read_text())) == {"ft"}


def test_a_damaged_memo_is_ignored(fresh_memo):
    path = units.unit_memo_path()
    path.write_text('{"ft": [1.0, "[time]"], "m": "junk"}')  # one bad entry spoils the file
    assert units.parse_quantity("2 ft", "length", "k") == pytest.approx(0.6096, rel=1e-15)
    path.write_text("not json")
    units._memo.cache_clear(), units._unit_si.cache_clear()
    assert units.parse_quantity("2 ft", "length", "k") == pytest.approx(0.6096, rel=1e-15)


def test_the_memo_file_changes_with_the_definitions(fresh_memo, monkeypatch):
    before = units.unit_memo_path()
    units._memo_key.cache_clear()
    monkeypatch.setattr(units, "DEFINITIONS", units.DEFINITIONS.replace("ppb = 1e-9", "ppb = 1e-6"))
    try:
        assert units.unit_memo_path() != before
    finally:
        units._memo_key.cache_clear()


def test_an_empty_cache_dir_turns_the_memo_off(fresh_memo, monkeypatch):
    monkeypatch.setenv("MICRON_COV_CACHE_DIR", "")
    assert units.unit_memo_path() is None
    assert units.parse_quantity("3 ft", "length", "k") == pytest.approx(0.9144, rel=1e-15)
    units._memo().save()
    assert list(fresh_memo.iterdir()) == []


def test_every_angle_name_of_the_registry_is_an_angle():
    """Each spelling the registry defines for an angle (radian, turn, degree, arcminute, arcsecond) reads as one."""
    from micron_cov.units import DEFINITIONS, parse_quantity

    angles = ("radian", "turn", "degree", "arcminute", "arcsecond")
    names = set()
    for line in DEFINITIONS.splitlines():
        parts = [p.strip() for p in line.split("=")]
        if parts and parts[0] in angles:
            names.update(p for p in parts[2:] if p and p != "_")
            names.add(parts[0])
    assert {"arcsec", "arcmin", "deg", "rad", "revolution"} <= names
    for name in sorted(names):
        assert parse_quantity(f"1 {name}", "angle", "x") > 0, name
