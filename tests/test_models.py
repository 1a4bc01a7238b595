"""The model interface, the registry, and the navigation block written once (docs/model.md §2, §7)."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import click
import numpy as np
import pytest
from click.testing import CliRunner
from conftest import make_scenario
from lab import lab_scenario
from scipy.linalg import expm

import micron_cov
from micron_cov import sources as src
from micron_cov.analysis.compare import compare_models, default_pair
from micron_cov.cli import main
from micron_cov.errors import ScenarioError
from micron_cov.frames import transport_matrix
from micron_cov.models import ErrorModel, build_model, model_class, model_names, registry
from micron_cov.models.navigation import (
    NavigationInputs,
    inertial_block,
    markov_decay,
    markov_rates,
    navigation_block,
    transport_rate,
    vertical_gains,
)
from micron_cov.rotations import skew
from micron_cov.scenario.loader import SCHEMA
from micron_cov.scenario.spec import Constants
from micron_cov.states import (
    EX_ACC_RANDOM,
    EX_ALT,
    EX_DRIFT_RANDOM,
    M45_ACC_RANDOM,
    M45_ALT,
    M45_DRIFT_RANDOM,
    N_NAV,
    NAV,
    NAV_STATES,
    POS,
    PSI,
    VEL,
    StateInfo,
)
from micron_cov.units import FT, UG
from micron_cov.validation.reference import ode_transition

PACKAGE = Path(micron_cov.__file__).resolve().parent
ALT_COLUMN = {"micron45": M45_ALT, "exact": EX_ALT}
MARKOV_ROWS = {"micron45": (M45_DRIFT_RANDOM, M45_ACC_RANDOM), "exact": (EX_DRIFT_RANDOM, EX_ACC_RANDOM)}


def short_lab(**kw):
    return lab_scenario(duration=2 * 3600.0, **kw)


# --- the interface ---------------------------------------------------------------------


@pytest.mark.parametrize("name", model_names())
def test_every_registered_model_satisfies_the_protocol(name):
    sc = short_lab()
    m = build_model(sc, name)
    assert isinstance(m, ErrorModel) and m.name == name
    n, C = len(m.states), sc.C_ML
    assert [s.name for s in m.states[:N_NAV]] == [s.name for s in NAV_STATES]
    f = m.dynamics(C, 600.0)
    phi = m.transition(C, 600.0, 60.0)
    assert f.shape == phi.shape == (n, n)
    g, b = m.initial_map(C, 0.0), m.markov_map(C)
    assert g.shape == (n, src.N_CONSTANTS) and b.shape == (n, src.N_MARKOV)
    # Φ against an ODE solve of Φ̇ = FΦ, entries in units of each state's 1σ at t0
    sigma = [s.sigma for s in src.constant_sources(sc)], [s.sigma for s in src.markov_sources(sc)]
    scale = np.sqrt(((g * sigma[0]) ** 2).sum(axis=1) + ((b * sigma[1]) ** 2).sum(axis=1))
    scale = np.where(scale > 0, scale, 1.0)
    ref = ode_transition(lambda u: m.dynamics(C, u), 600.0, 60.0, scale=scale)
    assert np.max(np.abs(phi - ref) * scale[None, :] / scale[:, None]) < 1e-9
    t_x, t_r = m.event_map(C, C, 600.0)
    assert t_x.shape == (n, n) and t_r.shape == (n, src.N_CONSTANTS)
    res = micron_cov.propagate(sc, model=name, only="initial,accelerometer.bias,altimeter")
    assert res.model == name and res.rms.shape == (sc.n_steps + 1, n)
    assert np.all(np.isfinite(res.rms)) and res.rms_of("dr_N")[-1] > 100 * FT


def test_an_object_without_transition_is_not_a_model():
    class NoTransition:
        name, states, time_invariant = "x", (), True

        def dynamics(self, C_ML, t):
            return None

        def initial_map(self, C_ML, t):
            return None

        def markov_map(self, C_ML):
            return None

        def event_map(self, C_old, C_new, t):
            return None

    assert not isinstance(NoTransition(), ErrorModel)


# --- one list of names -------------------------------------------------------------------


def _model_choices(command):
    return [p.type.choices for p in command.params if p.name == "model" and isinstance(p.type, click.Choice)]


def test_cli_and_schema_choices_are_the_registry():
    names = list(model_names())
    assert names[:2] == ["micron45", "exact"]
    with_model = {cmd: _model_choices(c) for cmd, c in main.commands.items() if _model_choices(c)}
    assert {"propagate", "budget", "sweep", "montecarlo", "check", "states"} <= set(with_model)
    for choices in with_model.values():
        assert [list(c) for c in choices] == [names]
    assert tuple(SCHEMA.fields["model"].options) == model_names()
    assert default_pair() == tuple(names[:2])


@pytest.mark.parametrize("name", model_names())
def test_states_command_lists_each_registered_model(name):
    res = CliRunner().invoke(main, ["states", "--model", name])
    assert res.exit_code == 0, res.output
    table = model_class(name).states
    assert res.output.splitlines()[0] == f"{name}: {len(table)} states"
    assert all(s.name in res.output for s in table)


def test_states_command_rejects_an_unregistered_model():
    res = CliRunner().invoke(main, ["states", "--model", "micron46"])
    assert res.exit_code == 2 and "micron45" in res.output


def test_no_other_list_of_model_names_in_the_package():
    """No tuple or list literal in the package holds two model names except the registry's table."""
    names = set(model_names())
    found = []
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
                words = {e.value for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)}
                if len(words & names) >= 2:
                    found.append(f"{path.relative_to(PACKAGE)}:{node.lineno}")
    assert found == []


def test_unknown_model_is_a_scenario_error():
    with pytest.raises(ScenarioError, match="expected one of micron45, exact"):
        build_model(short_lab(), "micron46")


def test_compare_takes_registry_names():
    sc = short_lab()
    comp = compare_models(sc, only="accelerometer.bias", models=("exact", "micron45"))
    assert comp.models == ("exact", "micron45") and comp.baseline is comp.exact
    np.testing.assert_allclose(comp.ratio(), 1.0, rtol=1e-8)
    with pytest.raises(ScenarioError):
        compare_models(sc, models=("micron45", "micron46"))
    with pytest.raises(ValueError):
        compare_models(sc, models=("exact", "exact"))


# --- the navigation block ------------------------------------------------------------------


def test_navigation_block_at_rest_is_section_2_and_both_models_use_it():
    sc = lab_scenario()
    nav = NavigationInputs.from_scenario(sc)
    g, r = sc.constants.gravity, sc.constants.earth_radius
    ws = np.sqrt(g / r)
    k1, k2 = vertical_gains(sc.tau_vertical, sc.zeta, ws)
    assert (k1, k2) == pytest.approx((2 / 100.0, 2 * ws**2 + 1 / (100.0 * 0.7) ** 2), rel=1e-15)
    # §2 written out by hand
    a = transport_matrix(sc.latitude, sc.constants.earth_rate)
    expected = np.zeros((9, 9))
    expected[PSI, PSI], expected[VEL, VEL] = a, 2 * a
    expected[VEL, PSI] = [[0, g, 0], [-g, 0, 0], [0, 0, 0]]  # −ψ × f = [g ψ_E, −g ψ_N, 0]
    expected[VEL, POS] = ws**2 * np.diag([-1.0, -1.0, 2.0])
    expected[POS, VEL] = np.eye(3)
    expected[5, 8] -= k2
    expected[8, 8] = -k1
    block, alt = navigation_block(nav)
    np.testing.assert_allclose(block, expected, rtol=1e-15, atol=0)
    assert np.array_equal(alt, [0, 0, 0, 0, 0, -k2, 0, 0, -k1])
    betas = markov_rates(sc.correlation_times)
    for name in ("micron45", "exact"):
        f = build_model(sc, name).dynamics(sc.C_ML, 1000.0)
        assert np.array_equal(f[NAV, NAV], block), name
        assert np.array_equal(f[NAV, ALT_COLUMN[name]], alt), name
        drift, acc = MARKOV_ROWS[name]
        assert np.array_equal(f[drift, drift], markov_decay(betas[:3]))
        assert np.array_equal(f[acc, acc], markov_decay(betas[3:]))


@pytest.mark.parametrize("name", ["micron45", "exact"])
def test_models_take_the_site_and_specific_force_from_their_inputs(name):
    """Not constants inside the models: new inputs change F's navigation block and nothing else there."""
    sc = lab_scenario()
    m = build_model(sc, name)
    before = m.dynamics(sc.C_ML, 0.0)
    moved = dataclasses.replace(
        m.navigation_inputs(0.0), specific_force=[0.5, -0.3, -9.0], transport_rate=[1e-5, -2e-5, 3e-6], radius=7e6
    )
    m.navigation_inputs = lambda t: moved
    after = m.dynamics(sc.C_ML, 0.0)
    np.testing.assert_array_equal(after[NAV, NAV], navigation_block(moved)[0])
    assert np.array_equal(after[VEL, PSI], skew([0.5, -0.3, -9.0]))
    assert not np.array_equal(before[NAV, NAV], after[NAV, NAV])


# --- transport-rate terms against the nonlinear NED equations ---------------------------------

R0, G0, OMEGA = 6378137.0, 9.80665, 7.292115e-5
MU = G0 * R0**2


def _c_le(lat, lon):
    """C_L^E: columns north, east, down of the point, in ECEF."""
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    return np.array([[-sl * co, -so, -cl * co], [-sl * so, co, -cl * so], [cl, 0.0, -sl]])


def _to_ecef(x):
    lat, lon, h, v = x[0], x[1], x[2], x[3:]
    r = (R0 + h) * np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    return r, _c_le(lat, lon) @ v


def _from_ecef(r, v):
    lat, lon = np.arctan2(r[2], np.hypot(r[0], r[1])), np.arctan2(r[1], r[0])
    return np.r_[lat, lon, np.linalg.norm(r) - R0, _c_le(lat, lon).T @ v]


def _ned_rates(x, f_e):
    """The nonlinear NED navigation equations over a sphere (no centripetal term, as the linear model)."""
    lat, h, v = x[0], x[2], x[3:]
    r = R0 + h
    w = OMEGA * np.array([np.cos(lat), 0.0, -np.sin(lat)])
    rho = np.array([v[1] / r, -v[0] / r, -v[1] * np.tan(lat) / r])
    f_l = _c_le(lat, x[1]).T @ f_e
    dv = f_l - np.cross(2 * w + rho, v) + np.array([0.0, 0.0, MU / r**2])
    return np.r_[v[0] / r, v[1] / (r * np.cos(lat)), -v[2], dv]


def _errors(x, xh):
    """ψ-formulation δr, δv: ECEF differences resolved in the true L."""
    (r, v), (rh, vh) = _to_ecef(x), _to_ecef(xh)
    c = _c_le(x[0], x[1]).T
    return np.r_[c @ (rh - r), c @ (vh - v)]


def _error_rate(x, dr, dv, f_e, h=0.5):
    """d/dt (δr, δv) along both trajectories of the NED equations, by a central difference in time."""
    r, v = _to_ecef(x)
    c = _c_le(x[0], x[1])
    xh = _from_ecef(r + c @ dr, v + c @ dv)
    xd, xhd = _ned_rates(x, f_e), _ned_rates(xh, f_e)
    return (_errors(x + h * xd, xh + h * xhd) - _errors(x - h * xd, xh - h * xhd)) / (2 * h)


def _linearised_columns(x, f_e):
    """Columns of ∂(δv̇, δṙ)/∂(δv, δr) by ± perturbations (second order cancels), in F's order."""
    cols = []
    for k, size in [(3, 10.0), (4, 10.0), (5, 10.0), (0, 1000.0), (1, 1000.0), (2, 1000.0)]:
        e = np.zeros(6)
        e[k] = size
        rate = (_error_rate(x, e[:3], e[3:], f_e) - _error_rate(x, -e[:3], -e[3:], f_e)) / (2 * size)
        cols.append(np.r_[rate[3:], rate[:3]])  # (δv̇, δṙ), as F's rows 3..8
    return np.array(cols).T  # rows δv, δr; columns δv, δr


def test_transport_rate_terms_match_the_nonlinear_ned_equations():
    lat, h = np.radians(52.0), 3000.0
    v_l = np.array([180.0, 220.0, -4.0])  # ~ 550 kts, climbing
    f_l = np.array([0.4, -0.7, -9.6])
    x = np.r_[lat, np.radians(10.0), h, v_l]
    f_e = _c_le(lat, x[1]) @ f_l
    r = R0 + h
    rho = transport_rate(v_l, lat, r)
    nav = NavigationInputs(lat, r, MU / r**2, OMEGA, f_l, transport_rate=rho)
    numeric = _linearised_columns(x, f_e)
    block = inertial_block(nav)[3:9, 3:9]
    scale = np.linalg.norm(rho)  # size of the transport-rate terms [1/s]
    assert scale > 3e-5
    # measured: 9e-11 on the δv columns (round-off of ECEF differences), 1e-12 on the δr columns
    np.testing.assert_allclose(block[:, :3], numeric[:, :3], rtol=0, atol=1e-5 * scale)
    np.testing.assert_allclose(block[:, 3:], numeric[:, 3:], rtol=0, atol=1e-7 * scale)
    # the check can fail: the at-rest block (ρ = 0) misses by the transport-rate terms
    at_rest = inertial_block(dataclasses.replace(nav, transport_rate=np.zeros(3)))[3:9, 3:9]
    assert np.max(np.abs(at_rest - numeric)) > 0.5 * scale


def test_psi_block_turns_with_the_frame_rate_of_the_ned_equations():
    """L turns relative to E at ρ along the NED equations (Ċ_L^E = C_L^E [ρ×]), so ω_IL = ω + ρ in ψ̇ = −ω_IL × ψ."""
    lat, v_l = np.radians(-35.0), np.array([-120.0, 250.0, 3.0])
    x = np.r_[lat, np.radians(-70.0), 500.0, v_l]
    xd, h = _ned_rates(x, np.zeros(3)), 0.5
    c_dot = (_c_le(*(x + h * xd)[:2]) - _c_le(*(x - h * xd)[:2])) / (2 * h)
    rho = transport_rate(v_l, lat, R0 + 500.0)
    np.testing.assert_allclose(c_dot, _c_le(lat, x[1]) @ skew(rho), rtol=0, atol=1e-6 * np.linalg.norm(rho))
    nav = NavigationInputs(lat, R0 + 500.0, G0, OMEGA, [0.0, 0.0, -G0], transport_rate=rho)
    w_il = nav.earth_rate_vector + rho
    assert np.array_equal(inertial_block(nav)[PSI, PSI], -skew(w_il))


def test_transport_rate_formula():
    """ρ of docs/model.md §7: north velocity tilts L about −E, east velocity about N and, at latitude, −D."""
    rho = transport_rate([100.0, 0.0, 0.0], 0.5, 7e6)
    np.testing.assert_allclose(rho, [0.0, -100.0 / 7e6, 0.0])
    rho = transport_rate([0.0, 100.0, 0.0], 0.5, 7e6)
    np.testing.assert_allclose(rho, [100.0 / 7e6, 0.0, -100.0 * np.tan(0.5) / 7e6])


# --- a third model is one class and one registry line ---------------------------------------------


class Toy:
    """Navigation errors, accelerometer bias and random error in L, random drift and altimeter: 19 states."""

    name = "toy"
    states = (
        NAV_STATES
        + tuple(
            StateInfo(f"{k}_{a}", k, "ug" if k != "eps" else "deg/hr") for k in ("bias", "eps", "rand") for a in "NED"
        )
        + (StateInfo("dh_R", "altimeter bias", "ft"),)
    )
    time_invariant = True
    BIAS, EPS, RAND, ALT = slice(9, 12), slice(12, 15), slice(15, 18), 18

    def __init__(self, scenario):
        self.scenario = scenario
        self.nav = NavigationInputs.from_scenario(scenario)
        self.betas = markov_rates(scenario.correlation_times)

    def dynamics(self, C_ML, t):
        f = np.zeros((19, 19))
        f[NAV, NAV], f[NAV, self.ALT] = navigation_block(self.nav)
        f[VEL, self.BIAS] = f[VEL, self.RAND] = f[PSI, self.EPS] = np.eye(3)
        f[self.EPS, self.EPS] = markov_decay(self.betas[:3])
        f[self.RAND, self.RAND] = markov_decay(self.betas[3:])
        return f

    def transition(self, C_ML, t, dt):
        return expm(self.dynamics(C_ML, t) * dt)

    def initial_map(self, C_ML, t):
        g = np.zeros((19, src.N_CONSTANTS))
        g[NAV, :9] = np.eye(9)
        g[self.BIAS, src.CONSTANT_INDEX["accelerometer.bias"]] = C_ML
        g[self.ALT, src.CONSTANT_INDEX["altimeter.bias"]] = 1.0
        return g

    def markov_map(self, C_ML):
        b = np.zeros((19, src.N_MARKOV))
        b[self.EPS, 0:3] = np.eye(3)
        b[self.RAND, 3:6] = C_ML
        return b

    def event_map(self, C_old, C_new, t):
        t_x = np.eye(19)
        t_x[self.BIAS] = 0.0
        t_x[self.RAND, self.RAND] = C_new @ C_old.T
        return t_x, self.initial_map(C_new, t) * np.isin(np.arange(19), np.r_[9:12])[:, None]


def test_a_registered_third_model_runs_through_propagate(monkeypatch):
    monkeypatch.setitem(registry.REGISTRY, "toy", registry.ModelEntry("toy", Toy, "a test model"))
    assert model_names()[-1] == "toy"
    errors = {
        "initial.psi": 20e-6,
        "initial.position": 30.0,
        "accelerometer.bias": 50 * UG,
        "accelerometer.random": 10 * UG,
        "random_drift": 1e-8,
        "altimeter.bias": 15.0,
    }
    sc = make_scenario(errors, duration=4 * 3600.0, constants=Constants(), events=[(2 * 3600.0, np.eye(3))])
    toy = micron_cov.propagate(dataclasses.replace(sc, model="toy"))
    assert isinstance(build_model(sc, "toy"), ErrorModel) and toy.model == "toy"
    ref = micron_cov.propagate(sc, model="micron45")
    peak = ref.rms[:, :N_NAV].max(axis=0)
    assert np.all(peak > 0)
    assert np.all(np.abs(toy.rms[:, :N_NAV] - ref.rms[:, :N_NAV]) <= 1e-9 * peak)


# --- the recipe of a new model: its module and one registry line, nothing else -------------------


class _ToyModel:
    """A toy error model: the report's model under another name, built only through the registry."""

    name = "toy45"

    def __init__(self, scenario):
        self._inner = build_model(dataclasses.replace(scenario, model="micron45"), "micron45")
        self.states = self._inner.states

    def dynamics(self, C_ML, t):
        return self._inner.dynamics(C_ML, t)

    def transition(self, C_ML, t, dt):
        return self._inner.transition(C_ML, t, dt)

    def initial_map(self, C_ML, t):
        return self._inner.initial_map(C_ML, t)

    def markov_map(self, C_ML):
        return self._inner.markov_map(C_ML)

    def event_map(self, C_old, C_new, t):
        return self._inner.event_map(C_old, C_new, t)

    def __getattr__(self, name):  # whatever else the engine reads of a model (its noise columns …)
        return getattr(self._inner, name)


def test_a_model_registered_in_one_line_runs_through_the_loader_and_propagate(monkeypatch):
    """docs/architecture.md's recipe: a class and one ModelEntry; the loader, build_model and
    propagate take it with no other file touched, and it gives what the model it wraps gives."""
    from lab import lab_document

    from micron_cov.scenario.loader import scenario_from_dict

    monkeypatch.setitem(registry.REGISTRY, "toy45", registry.ModelEntry("toy45", _ToyModel, "a toy model"))
    assert "toy45" in model_names()
    document = lab_document()
    document["model"] = "toy45"
    document["time"] = {"duration": "1 hr", "step": "60 s"}
    toy = micron_cov.propagate(scenario_from_dict(document, base_dir=Path(__file__).resolve().parents[1] / "scenarios"))
    document["model"] = "micron45"
    ref = micron_cov.propagate(scenario_from_dict(document, base_dir=Path(__file__).resolve().parents[1] / "scenarios"))
    assert toy.model == "toy45"
    np.testing.assert_array_equal(toy.variance, ref.variance)


def test_an_unregistered_model_is_refused_by_the_loader():
    from lab import lab_document

    from micron_cov.scenario.loader import scenario_from_dict

    document = lab_document()
    document["model"] = "toy45"
    with pytest.raises(ScenarioError, match="model"):
        scenario_from_dict(document, base_dir=Path(__file__).resolve().parents[1] / "scenarios")
