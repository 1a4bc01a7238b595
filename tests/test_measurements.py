"""Measurement updates: the Joseph form against filterpy, H of every kind, the measurements block.

The signs of H (docs/aided.md, micron_cov/models/measurements.py) are checked against a
direct evaluation of their definitions: the altitude from the indicated and the altimeter's
altitude, the heading from the navigator's attitude matrix of micron_cov/validation/strapdown.py.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from lab import lab_document

from micron_cov.cli import main
from micron_cov.engine.updates import Update, gain_update, joseph_update
from micron_cov.errors import ScenarioError
from micron_cov.models.measurements import MEASUREMENT_REGISTRY, MeasurementSpec, measurement_noise, observation_matrix
from micron_cov.scenario.loader import scenario_from_dict
from micron_cov.states import EXACT_STATES, MICRON45_STATES

ROOT = Path(__file__).resolve().parents[1]
M45 = [s.name for s in MICRON45_STATES]
EXACT = [s.name for s in EXACT_STATES]


def _random_cov(rng, n):
    A = rng.standard_normal((n, n)) * rng.uniform(0.1, 10.0, n)
    return A @ A.T + 1e-3 * np.eye(n)


# --- joseph_update ------------------------------------------------------------------------
@pytest.mark.parametrize("m", [1, 2, 3])
def test_joseph_update_matches_filterpy(m):
    from filterpy.kalman import KalmanFilter

    rng = np.random.default_rng(12 + m)
    n = 9
    P = _random_cov(rng, n)
    H = rng.standard_normal((m, n))
    R = np.diag(rng.uniform(0.5, 2.0, m))
    kf = KalmanFilter(dim_x=n, dim_z=m)
    kf.x = np.zeros((n, 1))
    kf.P = P.copy()
    kf.H, kf.R = H, R
    kf.update(np.zeros((m, 1)))  # Joseph form: (I-KH)P(I-KH)' + KRK'
    ours = joseph_update(P, H, R)
    assert isinstance(ours, Update)
    np.testing.assert_allclose(np.diag(ours.P), np.diag(kf.P), rtol=1e-12, atol=0)
    np.testing.assert_allclose(ours.K, kf.K, rtol=1e-10, atol=1e-14 * np.abs(kf.K).max())
    np.testing.assert_allclose(ours.S, kf.S, rtol=1e-13)
    assert np.array_equal(ours.P, ours.P.T)


def test_gain_update_with_the_optimal_gain_is_the_optimal_update_and_suboptimal_is_worse():
    rng = np.random.default_rng(3)
    P = _random_cov(rng, 6)
    H = rng.standard_normal((2, 6))
    R = np.diag([0.3, 0.7])
    opt = joseph_update(P, H, R)
    np.testing.assert_allclose(gain_update(P, H, R, opt.K), opt.P, rtol=0, atol=1e-13 * np.abs(opt.P).max())
    worse = gain_update(P, H, R, 0.5 * opt.K)
    assert np.trace(worse) > np.trace(opt.P)
    assert np.all(np.linalg.eigvalsh(worse - opt.P) > -1e-12 * np.abs(opt.P).max())  # the optimum is smallest


def test_fix_on_an_uncorrelated_state_gives_the_textbook_posterior():
    sigma, sigma_p = 300.0, 40.0
    P = np.diag([sigma**2, 5.0, 7.0])
    post = joseph_update(P, [[1.0, 0, 0]], [[sigma_p**2]]).P
    assert post[0, 0] == pytest.approx(1.0 / (sigma**-2 + sigma_p**-2), rel=1e-14)
    assert post[1, 1] == 5.0 and post[2, 2] == 7.0


# --- observation_matrix ------------------------------------------------------------------
def _spec(kind, axes=None, **kw):
    axes = axes or MEASUREMENT_REGISTRY[kind].axes
    return MeasurementSpec(type=kind, axes=axes, sigma=np.ones(len(axes)), times=np.array([60.0]), **kw)


@pytest.mark.parametrize("names", [M45, EXACT], ids=["micron45", "exact"])
def test_every_type_observes_the_named_states(names):
    expected = {
        ("position", ("N", "E", "D")): [{"dr_N": 1}, {"dr_E": 1}, {"dr_D": 1}],
        ("position", ("N", "E")): [{"dr_N": 1}, {"dr_E": 1}],
        ("velocity", ("N", "E", "D")): [{"dv_N": 1}, {"dv_E": 1}, {"dv_D": 1}],
        ("zero_velocity", ("N", "E", "D")): [{"dv_N": 1}, {"dv_E": 1}, {"dv_D": 1}],
        ("zero_velocity", ("N", "E")): [{"dv_N": 1}, {"dv_E": 1}],
        ("altitude", ("D",)): [{"dr_D": -1, "alt_bias": -1}],
        ("heading", ("heading",)): [{"psi_D": -1}],  # latitude 0: no meridian convergence
    }
    assert {kind for kind, _ in expected} == set(MEASUREMENT_REGISTRY)
    for (kind, axes), rows in expected.items():
        H = observation_matrix(_spec(kind, axes), names)
        want = np.zeros((len(rows), len(names)))
        for i, row in enumerate(rows):
            for name, value in row.items():
                want[i, names.index(name)] = value
        assert np.array_equal(H, want), (kind, axes)


def test_heading_row_carries_the_meridian_convergence():
    lat, radius = math.radians(33.835), 6378137.0
    H = observation_matrix(_spec("heading"), M45, latitude=lat, radius=radius)
    assert H[0, M45.index("dr_E")] == pytest.approx(math.tan(lat) / radius, rel=1e-15)


def test_altitude_sign_from_its_definition():
    """z = indicated altitude − altimeter altitude, with ĥ = h − δr_D and h_alt = h + δh_R."""
    rng = np.random.default_rng(1)
    x = rng.standard_normal(len(M45))
    h = 1234.5
    indicated = h - x[M45.index("dr_D")]
    altimeter = h + x[M45.index("alt_bias")]
    H = observation_matrix(_spec("altitude"), M45)
    assert (H @ x)[0] == pytest.approx(indicated - altimeter, rel=1e-13)


def test_heading_sign_from_the_navigators_attitude():
    """The heading of a horizontal body line, from Ĉ_B^N̂ of the nonlinear navigator's definitions."""
    from scipy.linalg import expm

    from micron_cov.earth import ned_to_ecef
    from micron_cov.frames import euler_to_dcm

    lat, lon, radius = math.radians(50.0), 0.3, 6378137.0
    psi = np.array([2e-5, -3e-5, 4e-5])
    dr_E = 150.0
    C_BL = euler_to_dcm(0.1, 0.0, math.radians(30.0))  # rolled, not pitched: the body x axis is horizontal
    skew = np.array([[0, -psi[2], psi[1]], [psi[2], 0, -psi[0]], [-psi[1], psi[0], 0]])
    # the computed position lies dr_E east: its north frame N̂; Ĉ_B^N̂ = C_E^N̂ C_L^E expm(−[ψ×]) C_B^L
    dlon = dr_E / (radius * math.cos(lat))
    C_LE, C_NE = ned_to_ecef(lat, lon), ned_to_ecef(lat, lon + dlon)
    C_hat = C_NE.T @ C_LE @ expm(-skew) @ C_BL
    x_axis = C_hat[:, 0]
    indicated = math.atan2(x_axis[1], x_axis[0])
    true = math.atan2(C_BL[1, 0], C_BL[0, 0])
    x = np.zeros(len(M45))
    x[M45.index("psi_D")], x[M45.index("dr_E")] = psi[2], dr_E
    H = observation_matrix(_spec("heading"), M45, latitude=lat, radius=radius)
    assert (H @ x)[0] == pytest.approx(indicated - true, rel=2e-3)  # first order in ψ and δθ


def test_a_model_without_the_state_is_refused_naming_the_key():
    with pytest.raises(ScenarioError, match=r"measurements\[2\].*psi_D"):
        observation_matrix(_spec("heading", key="measurements[2]"), M45[3:])


def test_measurement_noise_is_diag_sigma_squared():
    spec = MeasurementSpec("position", ("N", "E"), np.array([3.0, 4.0]), np.array([1.0]))
    assert np.array_equal(measurement_noise(spec), np.diag([9.0, 16.0]))


# --- the measurements block -----------------------------------------------------------------
def _with(*entries, **changes):
    doc = lab_document()
    doc["measurements"] = list(entries)
    doc.update(changes)
    return scenario_from_dict(doc)


def test_block_absent_is_an_empty_tuple():
    doc = lab_document()
    assert scenario_from_dict(doc).measurements == ()


def test_every_from_until_and_at_give_the_times_in_si():
    s = _with(
        {"type": "position", "sigma": ["30 m", "30 m", "50 m"], "every": "1 hr", "from": "1 hr", "until": "5 hr"},
        {"type": "position", "axes": "horizontal", "sigma": "10 m", "at": ["5 hr", "2 hr"]},
        {"type": "altitude", "sigma": "10 ft", "every": "10 s"},
        {"type": "heading", "sigma": "1 arcmin", "at": ["30 min"]},
        {"type": "zero_velocity", "sigma": "0.01 ft/s", "every": "10 min"},
        {"type": "velocity", "sigma": ["0.1 m/s", "0.2 m/s", "0.3 m/s"], "every": "6 hr"},
    )
    fix, horizontal, alt, heading, zupt, vel = s.measurements
    assert fix.axes == ("N", "E", "D") and np.array_equal(fix.sigma, [30.0, 30.0, 50.0])
    assert np.array_equal(fix.times, [7200.0, 10800.0, 14400.0, 18000.0])
    assert horizontal.axes == ("N", "E") and np.array_equal(horizontal.times, [7200.0, 18000.0])
    assert np.array_equal(horizontal.sigma, [10.0, 10.0])
    assert alt.axes == ("D",) and alt.sigma[0] == pytest.approx(3.048) and len(alt.times) == 4320
    assert alt.times[0] == 10.0 and alt.times[-1] == 43200.0
    assert heading.axes == ("heading",) and heading.sigma[0] == pytest.approx(math.radians(1 / 60))
    assert zupt.type == "zero_velocity" and len(zupt.times) == 72
    assert np.array_equal(vel.sigma, [0.1, 0.2, 0.3]) and np.array_equal(vel.times, [21600.0, 43200.0])
    assert [m.key for m in s.measurements] == [f"measurements[{i}]" for i in range(6)]


def test_a_rebuilt_document_gives_the_same_measurements():
    s = _with({"type": "position", "sigma": "30 m", "every": "1 hr"})
    again = scenario_from_dict(s.document)
    assert np.array_equal(again.measurements[0].times, s.measurements[0].times)


BAD = {
    "unknown key": (
        {"type": "position", "sigma": "30 m", "every": "1 hr", "evry": "2 hr"},
        "measurements[0].evry: unknown key",
    ),
    "unknown type": ({"type": "gps", "sigma": "30 m", "every": "1 hr"}, "measurements[0].type"),
    "no type": ({"sigma": "30 m", "every": "1 hr"}, "measurements[0].type: missing"),
    "no sigma": ({"type": "position", "every": "1 hr"}, "measurements[0].sigma: missing"),
    "zero sigma": ({"type": "position", "sigma": "0 m", "every": "1 hr"}, "measurements[0].sigma: expected a positive"),
    "negative sigma": (
        {"type": "position", "sigma": ["30 m", "-1 m", "5 m"], "every": "1 hr"},
        "measurements[0].sigma[1]: expected a positive",
    ),
    "wrong unit": ({"type": "velocity", "sigma": "30 m", "every": "1 hr"}, "measurements[0].sigma"),
    "two sigmas for three axes": (
        {"type": "position", "sigma": ["30 m", "30 m"], "every": "1 hr"},
        "measurements[0].sigma: expected one value per measured axis",
    ),
    "neither every nor at": ({"type": "position", "sigma": "30 m"}, "measurements[0]: expected exactly one of"),
    "both every and at": (
        {"type": "position", "sigma": "30 m", "every": "1 hr", "at": ["1 hr"]},
        "measurements[0]: expected exactly one of",
    ),
    "interval longer than the run": (
        {"type": "position", "sigma": "30 m", "every": "13 hr"},
        "measurements[0].every: expected an interval no longer than the run",
    ),
    "time after the run": (
        {"type": "position", "sigma": "30 m", "at": ["1 hr", "13 hr"]},
        "measurements[0].at[1]: expected a time inside the run",
    ),
    "negative time": ({"type": "position", "sigma": "30 m", "at": ["-1 hr"]}, "measurements[0].at[0]"),
    "time zero": ({"type": "position", "sigma": "30 m", "at": ["0 s"]}, "measurements[0].at[0]"),
    "until after the run": (
        {"type": "position", "sigma": "30 m", "every": "1 hr", "until": "20 hr"},
        "measurements[0].until",
    ),
    "from after until": (
        {"type": "position", "sigma": "30 m", "every": "1 hr", "from": "5 hr", "until": "4 hr"},
        "measurements[0].until",
    ),
    "from outside the run": (
        {"type": "position", "sigma": "30 m", "every": "1 hr", "from": "-1 hr"},
        "measurements[0].from",
    ),
    "from with at": ({"type": "position", "sigma": "30 m", "at": ["1 hr"], "from": "1 hr"}, "measurements[0].from"),
    "duplicate times": ({"type": "position", "sigma": "30 m", "at": ["1 hr", "60 min"]}, "measurements[0].at"),
    "axes on altitude": (
        {"type": "altitude", "sigma": "3 m", "every": "1 hr", "axes": "horizontal"},
        "measurements[0].axes",
    ),
    "unknown axes": ({"type": "position", "sigma": "3 m", "every": "1 hr", "axes": "vertical"}, "measurements[0].axes"),
    "not a mapping": ("position", "measurements[0]: expected a mapping"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_measurements_name_the_key(case):
    entry, message = BAD[case]
    with pytest.raises(ScenarioError) as info:
        _with(entry)
    assert message in str(info.value), str(info.value)


def test_zero_velocity_during_motion_is_refused():
    from micron_cov.scenario.yaml_safe import read_yaml

    path = ROOT / "scenarios" / "van_triangle.yaml"
    doc = read_yaml(path, "")
    doc["measurements"] = [{"type": "zero_velocity", "sigma": "0.01 m/s", "at": ["5 s"]}]
    with pytest.raises(ScenarioError, match=r"measurements\[0\]: zero-velocity updates need the vehicle at rest"):
        scenario_from_dict(doc, base_dir=path.parent)
    doc["measurements"] = [{"type": "velocity", "sigma": "0.01 m/s", "at": ["5 s"]}]
    assert scenario_from_dict(doc, base_dir=path.parent).measurements[0].type == "velocity"


def test_cli_bad_measurement_is_one_line_exit_2_and_writes_nothing(tmp_path):
    text = (ROOT / "scenarios" / "lab_anaheim.yaml").read_text()
    text += 'measurements:\n  - type: position\n    sigma: "0 m"\n    every: "1 hr"\n'
    scenario = tmp_path / "scenarios" / "bad.yaml"
    scenario.parent.mkdir()
    scenario.write_text(text)
    (tmp_path / "models").symlink_to(ROOT / "models")
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["propagate", str(scenario), "-o", str(out)])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and "measurements[0].sigma" in lines[0], res.output
    assert not out.exists()


# --- a new kind is one record -----------------------------------------------------------------
def test_a_kind_registered_in_the_registry_alone_runs_an_aided_propagate(monkeypatch, tmp_path):
    """A toy kind observing δv_N only, added to MEASUREMENT_REGISTRY and nowhere else: the loader,
    ``check``, the aided run and ``updates.csv`` take it, and its one update is the scalar closed form
    σ⁺² = σ⁻² R / (σ⁻² + R) with the innovation σ √(σ⁻² + R)."""
    import yaml

    from micron_cov.analysis.propagate import propagate
    from micron_cov.models.measurements import MeasurementKind, Term
    from micron_cov.units import display_factor

    toy = MeasurementKind("north_velocity", ("N",), (Term("dv_{axis}"),), "velocity", "m/s", "dv")
    monkeypatch.setitem(MEASUREMENT_REGISTRY, toy.name, toy)  # removed again after the test
    doc = lab_document()
    doc["time"] = {"duration": "10 min", "step": "60 s"}
    free = propagate(scenario_from_dict(doc))
    doc["measurements"] = [{"type": "north_velocity", "sigma": "0.05 m/s", "at": ["5 min"]}]
    aided = propagate(scenario_from_dict(doc))

    k, n = int(np.flatnonzero(aided.times == 300.0)[0]), aided.names.index("dv_N")
    prior, r = free.variance[k, n], 0.05**2
    assert aided.variance[k, n] == pytest.approx(prior * r / (prior + r), rel=1e-9)
    np.testing.assert_allclose(aided.variance[:k], free.variance[:k], rtol=1e-9, atol=0)  # no update before
    (update,) = aided.updates
    assert update.type == "north_velocity" and update.axes == ("N",)
    assert update.innovation_sigma[0] == pytest.approx(math.sqrt(prior + r), rel=1e-9)
    assert np.flatnonzero(update.H[0]).tolist() == [n] and update.H[0, n] == 1.0

    scenario = tmp_path / "toy.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    res = CliRunner().invoke(main, ["check", str(scenario)])
    assert res.exit_code == 0 and "north_velocity N, sigma 0.05 m/s, 1 update, at 5 min" in res.output, res.output
    res = CliRunner().invoke(main, ["propagate", str(scenario), "-o", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    unit = aided.scenario.output_units["dv_N"]
    header, row = (tmp_path / "out" / "updates.csv").read_text().splitlines()
    assert header == f"t [s],type,north_velocity_N [{unit}]"
    t, kind, sigma = row.split(",")
    assert (float(t), kind) == (300.0, "north_velocity")
    assert float(sigma) * display_factor(unit) == pytest.approx(math.sqrt(prior + r), rel=1e-9)


def test_an_unregistered_kind_is_refused_and_the_toy_kind_is_gone():
    assert "north_velocity" not in MEASUREMENT_REGISTRY
    with pytest.raises(
        ScenarioError,
        match=r"measurements\[0\].type: expected one of position, velocity, "
        r"zero_velocity, altitude, heading, got the text 'north_velocity'",
    ):
        _with({"type": "north_velocity", "sigma": "0.05 m/s", "at": ["5 min"]})


def _kind_cases(path, kinds):
    """``(line, text)`` where a module tells kinds apart by name: ``x.type == 'heading'``, ``x.type in (…)``,
    or a dict keyed by kind names only (a parallel table of the registry)."""
    import ast

    def names(node):
        if isinstance(node, ast.Constant) and node.value in kinds:
            return {node.value}
        if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
            return set().union(*(names(e) for e in node.elts)) if node.elts else set()
        return set()

    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            typed = any(isinstance(s, ast.Attribute) and s.attr in ("type", "kind") for s in sides)
            if typed and any(names(s) for s in sides):
                found.append((node.lineno, ast.unparse(node)))
        elif isinstance(node, ast.Dict) and len(node.keys) >= 2 and all(k is not None and names(k) for k in node.keys):
            found.append((node.lineno, ast.unparse(node)[:60]))
    return found


def test_no_module_but_the_registry_tells_measurement_kinds_apart_by_name(tmp_path):
    package = ROOT / "micron_cov"
    home = package / "models" / "measurements.py"
    kinds = set(MEASUREMENT_REGISTRY)
    found = [
        f"{path.relative_to(ROOT)}:{line}: {text}"
        for path in sorted(package.rglob("*.py"))
        if path != home
        for line, text in _kind_cases(path, kinds)
    ]
    assert not found, "special cases of a measurement kind outside its record:\n" + "\n".join(found)
    probe = tmp_path / "probe.py"  # the check can fail
    probe.write_text(
        'if spec.type == "heading": pass\nU = {"position": "m", "altitude": "m"}\nx = u.type in ("a", "altitude")\n'
    )
    assert [line for line, _ in _kind_cases(probe, kinds)] == [1, 2, 3]
