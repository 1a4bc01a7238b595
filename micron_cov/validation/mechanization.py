"""A nonlinear strapdown navigator at rest, to check the linear error model (docs/model.md §2).

No linearisation anywhere: the computer integrates position and velocity in the
earth-fixed, earth-centred frame E (ECEF) with the full equations, gravity at the
*computed* position, exact Coriolis and centrifugal terms and the altimeter
damping of Appendix A in its nonlinear form (the gains of
:class:`~micron_cov.models.navigation.NavigationInputs`, as the linear models
take them); its attitude carries a finite error that grows with a constant drift through the exact attitude kinematics. The
navigation errors it makes are then set against the linear model's deterministic
response ``x(t) = Φ(t) x0`` (:func:`linear_errors`), built from the project's own
model objects (``micron45`` or ``exact``).

Frames. I: inertial, equal to E at t0. E: ECEF, z along the earth's axis, x
through latitude 0, longitude 0; it turns at Ω about z. L: NED at the true site
(latitude φ, longitude 0, radius R, altitude 0), fixed in E; ``C_LE`` maps L to E.
M: the case frame, fixed in E with ``C_ML`` (the scenario's). At rest, a vector
constant in M is constant in L.

Truth. The case sits at ``r0 = R [cos φ, 0, sin φ]`` in E. Its sensed specific
force is ``f = −g_eff(r0)`` (``0 = f + g_eff`` at rest in E), with ``g_eff`` the
plumb-line gravity (gravitation plus centrifugal) of one of two earths:

* ``gravity="plumb"`` (default): the gravitation is ``−μ r/|r|³ + Ω×(Ω×r)``, an
  axisymmetric static field chosen so that ``g_eff(r) = −μ r/|r|³`` exactly. Then
  ``f^L = [0, 0, −g]`` and the gradient of ``g_eff`` at the site is
  ``(g/R) diag(−1, −1, 2)`` in L, exactly the linear model's assumptions
  (3.2-5, f = [0, 0, −g]) with earth rate on.
* ``gravity="point_mass"``: the gravitation of the point mass, ``−μ r/|r|³``; the
  centrifugal ``−Ω×(Ω×r)`` is then part of ``g_eff`` and of ``f``, which the linear
  model neglects (terms of relative size Ω²R/g ≈ 3.4e-3).

``μ = g R²`` in both, so ``|g_eff(r0)| = g`` for ``plumb`` (and for any earth at Ω = 0).

Computer (position as the offset ``d = r̂ − r0`` from the site vector, for round-off;
velocity ``v̂`` relative to E, both in E components)::

    ḋ  = v̂ − k1 e û
    v̂̇ = Ĉ_M^E(t) (f^M + ∇^M) + γ(r̂) − Ω×(Ω×r̂) − 2Ω×v̂ − k2 e û
    e  = (|r̂| − R) − (0 + δh_R),   û = r̂/|r̂|,   r̂ = r0 + d

γ the gravitation of the chosen earth (the computer knows it exactly), ∇^M the
accelerometer bias (case frame), e the computed altitude above the sphere minus the
altimeter's reading (the true altitude 0 plus its bias δh_R, positive up), k1 = 2/τ,
k2 = 2ω_s² + 1/(τξ)². Since e = −(δr_D + δh_R) + O(δ²) and û = −D + O(δ), the down
components linearise to Appendix A's ``δṙ_D = δv_D − k1(δr_D + δh_R)`` and
``δv̇_D = … − k2(δr_D + δh_R)``. Fixed-step RK4 (:func:`micron_cov.numerics.rk4_step`).

Attitude. The MESG computer takes its attitude from rotors it believes inertially
fixed; a drift ε is the rotors' (the platform's) rotation rate, constant in M
(given here in L). Its attitude then is exactly that of a strapdown integration of
the rate ``ω_IM^M − ε^M`` (``ω_IM^M = C_E^M Ω e_z``, constant at rest)::

    Ĉ_M^I(t) = Ĉ_M^I(0) expm([(ω_IM^M − ε^M)×] t),   Ĉ_M^E(t) = C_I^E(t) Ĉ_M^I(t)
    Ĉ_M^I(0) = expm(−[ψ0^E×]) C_M^E

Outputs (L, at the true site). ``ψ = −rotvec(Ĉ_M^E C_E^M)`` (so that
``Ĉ = expm(−[ψ×]) C ≈ (I − [ψ×]) C``: ψ is the rotation from the computer frame to
the platform frame, docs/model.md §1, and the sensed force is resolved with the error
``−ψ × f``), ``δv = C_E^L v̂``, ``δr = C_E^L d``. The ψ-angle relation φ = ψ + δθ
holds with the computer frame at the computed position; resolving ψ in the true L
instead differs by δθ×ψ, second order.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .. import sources as src
from ..discretisation import balanced_expm
from ..models import build_model
from ..models.navigation import NavigationInputs
from ..numerics import rk4_step
from ..rotations import rotation_matrix_of, rotation_vector
from ..units import ARCMIN, ARCSEC, DEG_PER_HR, UG

__all__ = [
    "BLOCKS",
    "DRIFT_CORRELATION_TIME",
    "GRAVITY_MODELS",
    "Agreement",
    "ErrorCase",
    "agreement",
    "gravitation",
    "linear_errors",
    "navigate",
    "raw_constants",
    "reference_cases",
    "site_frame",
]

#: Earth models of :func:`navigate` (see the module docstring).
GRAVITY_MODELS = ("plumb", "point_mass")
#: Correlation time given to the random-drift Markov state of the linear model, so that it
#: holds a constant drift in L [s] (decay over 12 h: 4e-8 of it).
DRIFT_CORRELATION_TIME = 1e12


def _vec(x=(0.0, 0.0, 0.0)):
    return np.asarray(x, float).reshape(3)


@dataclass(frozen=True)
class ErrorCase:
    """One set of navigation error sources (deterministic values, not σ).

    Parameters
    ----------
    psi0 : array_like, shape (3,) [rad]
        Initial misalignment ψ in L (computer to platform frame).
    dv0 : array_like, shape (3,) [m/s]
        Initial velocity error in L.
    dr0 : array_like, shape (3,) [m]
        Initial position error in L (δr_D positive down).
    drift : array_like, shape (3,) [rad/s]
        Platform (rotor) drift rate in L; constant in L and in M at rest.
    acc_bias : array_like, shape (3,) [m/s²]
        Accelerometer bias in the case frame M.
    alt_bias : float [m]
        Altimeter bias δh_R, positive up.
    """

    psi0: np.ndarray = field(default_factory=_vec)
    dv0: np.ndarray = field(default_factory=_vec)
    dr0: np.ndarray = field(default_factory=_vec)
    drift: np.ndarray = field(default_factory=_vec)
    acc_bias: np.ndarray = field(default_factory=_vec)
    alt_bias: float = 0.0

    def __post_init__(self):
        for name in ("psi0", "dv0", "dr0", "drift", "acc_bias"):
            object.__setattr__(self, name, _vec(getattr(self, name)))
        object.__setattr__(self, "alt_bias", float(self.alt_bias))

    def scaled(self, k):
        """The same sources scaled (for the second-order convergence check).

        Parameters
        ----------
        k : float [-]
            Factor on every source.

        Returns
        -------
        ErrorCase
            Every source times ``k``.
        """
        return ErrorCase(
            k * self.psi0, k * self.dv0, k * self.dr0, k * self.drift, k * self.acc_bias, k * self.alt_bias
        )


def site_frame(latitude, radius):
    """The site in E and the L-to-E rotation.

    Parameters
    ----------
    latitude : float [rad]
        Geocentric latitude φ (longitude 0).
    radius : float [m]
        R.

    Returns
    -------
    r0 : ndarray, shape (3,) [m]
        ``R [cos φ, 0, sin φ]`` in E.
    C_LE : ndarray, shape (3, 3)
        Columns: north, east, down of the site in E.
    """
    c, s = np.cos(latitude), np.sin(latitude)
    C_LE = np.array([[-s, 0.0, -c], [0.0, 1.0, 0.0], [c, 0.0, -s]])
    return radius * np.array([c, 0.0, s]), C_LE


def _centripetal(r, earth_rate):
    """Ω×(Ω×r) for Ω = Ω e_z: ``−Ω² (x, y, 0)`` [m/s²], rows of r."""
    out = -(earth_rate**2) * r
    out[..., 2] = 0.0
    return out


def gravitation(r, mu, earth_rate, gravity="plumb"):
    """Gravitation of the chosen earth at points in E.

    Parameters
    ----------
    r : ndarray, shape (..., 3) [m]
        Positions in E.
    mu : float [m³/s²]
        μ = g R².
    earth_rate : float [rad/s]
        Ω.
    gravity : str
        ``"plumb"``: ``−μ r/|r|³ + Ω×(Ω×r)`` (plumb-line gravity exactly radial, of size
        μ/|r|²); ``"point_mass"``: ``−μ r/|r|³``.

    Returns
    -------
    ndarray, shape (..., 3) [m/s²]
        Gravitation in E.
    """
    r = np.asarray(r, float)
    out = -mu * r / np.linalg.norm(r, axis=-1, keepdims=True) ** 3
    if gravity == "plumb":
        out = out + _centripetal(r, earth_rate)
    elif gravity != "point_mass":
        raise ValueError(f"unknown gravity model {gravity!r}; expected one of {', '.join(GRAVITY_MODELS)}")
    return out


def _rotate(axis_rate, t, v):
    """Rows of v turned by expm([w×] t), w the rows of axis_rate, for each time: (nt, n, 3)."""
    rate = np.linalg.norm(axis_rate, axis=1)
    k = np.divide(axis_rate, rate[:, None], out=np.zeros_like(axis_rate), where=rate[:, None] > 0)
    th = np.multiply.outer(t, rate)[..., None]
    kxv, kv = np.cross(k, v), np.sum(k * v, axis=1)[:, None] * k
    return v * np.cos(th) + kxv * np.sin(th) + kv * (1.0 - np.cos(th))


def _earth_to_fixed(angle, v):
    """C_I^E = R_z(−Ωt) applied to vectors v (..., 3) in I; ``angle`` = Ωt broadcasts with ``v[..., 0]``."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1], v[..., 2]], axis=-1)


class _Navigator:
    """The computer's equations for a batch of error cases (all in E)."""

    def __init__(self, scenario, cases, gravity):
        site = NavigationInputs.from_scenario(scenario)
        self.R, self.rate, self.gravity = site.radius, site.earth_rate, gravity
        self.mu = site.gravity * site.radius**2
        self.k1, self.k2 = site.gains  # Appendix A, as the linear models take them
        self.r0, self.C_LE = site_frame(site.latitude, site.radius)
        self.C_ME = self.C_LE @ np.asarray(scenario.C_ML, float)
        g_eff = gravitation(self.r0, self.mu, self.rate, gravity) - _centripetal(self.r0, self.rate)
        f_M = self.C_ME.T @ (-g_eff)  # true specific force at rest, case frame
        self.alt_bias = np.array([c.alt_bias for c in cases])
        self.sensed = np.array([f_M + c.acc_bias for c in cases])
        w_IM = self.C_ME.T @ np.array([0.0, 0.0, self.rate])
        self.rates = np.array([w_IM - scenario.C_ML.T @ c.drift for c in cases])  # ω_IM − ε, M
        self.C0 = np.array([rotation_matrix_of(-self.C_LE @ c.psi0) @ self.C_ME for c in cases])  # Ĉ_M^I(0)

    def attitude(self, t):
        """Ĉ_M^E(t) for every case, shape (n, 3, 3)."""
        cols = np.stack(
            [_rotate(self.rates, np.array([t]), np.broadcast_to(e, self.rates.shape))[0] for e in np.eye(3)], axis=-1
        )  # expm([w×]t), columns
        return _earth_to_fixed(self.rate * t, np.swapaxes(self.C0 @ cols, -1, -2)).swapaxes(-1, -2)

    def forcing(self, t):
        """Ĉ_M^E(t) f̃^M at times t, shape (nt, n, 3)."""
        u = _rotate(self.rates, t, self.sensed)
        return _earth_to_fixed(self.rate * t[:, None], np.einsum("nab,tnb->tna", self.C0, u))

    def derivative(self, d, v, force):
        """ḋ and v̂̇ for offsets d and velocities v (n, 3) with the resolved sensed force."""
        r = self.r0 + d
        rho = np.sqrt(np.einsum("ij,ij->i", r, r))[:, None]
        e = (2.0 * d @ self.r0 + np.einsum("ij,ij->i", d, d))[:, None] / (rho + self.R) - self.alt_bias[:, None]
        up = r / rho
        coriolis = np.zeros_like(v)
        coriolis[:, 0], coriolis[:, 1] = -v[:, 1], v[:, 0]
        coriolis *= 2.0 * self.rate
        # gravitation(r) less the centripetal term, as gravitation() computes it (one norm, no calls)
        grav = -self.mu * r / rho**3
        centripetal = _centripetal(r, self.rate)
        if self.gravity == "plumb":
            grav = grav + centripetal
        grav = grav - centripetal
        return v - self.k1 * e * up, force + grav - coriolis - self.k2 * e * up


def navigate(scenario, cases, times, step=2.0, gravity="plumb"):
    """Navigation errors of the nonlinear navigator at rest, for a batch of error cases.

    Parameters
    ----------
    scenario : Scenario
        Supplies the latitude [rad], ``C_ML``, the constants (R [m], g [m/s²], Ω [rad/s]),
        τ [s] and ξ of the vertical channel. Its error σ are not used.
    cases : sequence of ErrorCase
        Error sources, one run each (integrated together).
    times : array_like [s]
        Output times, increasing, each a whole multiple of ``step``.
    step : float [s]
        RK4 step.
    gravity : str
        ``"plumb"`` or ``"point_mass"`` (module docstring).

    Returns
    -------
    ndarray, shape (len(cases), len(times), 9)
        ψ [rad], δv [m/s], δr [m] in L (N, E, D), as the first nine states of the models.

    Raises
    ------
    ValueError
        For an unknown gravity model or output times off the step grid.
    """
    if gravity not in GRAVITY_MODELS:
        raise ValueError(f"unknown gravity model {gravity!r}; expected one of {', '.join(GRAVITY_MODELS)}")
    times = np.asarray(times, float)
    idx = np.rint(times / step).astype(int)
    if np.any(np.abs(idx * step - times) > 1e-9 * max(1.0, times.max())) or np.any(np.diff(idx) < 0):
        raise ValueError("output times must be increasing whole multiples of the step")
    nav = _Navigator(scenario, cases, gravity)
    n_steps = int(idx.max())
    force = nav.forcing(0.5 * step * np.arange(2 * n_steps + 1))
    n = len(cases)
    d = np.array([nav.C_LE @ c.dr0 for c in cases])
    v = np.array([nav.C_LE @ c.dv0 for c in cases])
    out = np.empty((n, len(times), 9))
    want = {}
    for j, k in enumerate(idx):
        want.setdefault(int(k), []).append(j)
    h = step
    for k in range(n_steps + 1):
        for j in want.get(k, ()):
            out[:, j, 3:6] = v @ nav.C_LE
            out[:, j, 6:9] = d @ nav.C_LE
            err = nav.attitude(k * h) @ nav.C_ME.T
            out[:, j, 0:3] = -rotation_vector(err) @ nav.C_LE
        if k == n_steps:
            break
        d, v = rk4_step(lambda y, f: nav.derivative(*y, f), (d, v), h, force[2 * k : 2 * k + 3])
    return out


def raw_constants(case):
    """The 29 raw constants ``r`` of :mod:`micron_cov.sources` that hold an error case.

    Parameters
    ----------
    case : ErrorCase
        Error sources.

    Returns
    -------
    r : ndarray, shape (29,) [SI]
        Initial ψ, δv, δr (L), accelerometer bias (M) and altimeter bias; every other raw
        constant zero.
    drift : ndarray, shape (3,) [rad/s]
        The drift in L, for the random-drift Markov state (N, E, D).
    """
    r = np.zeros(src.N_CONSTANTS)
    ix = src.CONSTANT_INDEX
    r[ix["initial.psi"]] = case.psi0
    r[ix["initial.velocity"]] = case.dv0
    r[ix["initial.position"]] = case.dr0
    r[ix["accelerometer.bias"]] = case.acc_bias
    r[ix["altimeter.bias"]] = case.alt_bias
    return r, case.drift.copy()


def linear_errors(scenario, cases, times, model="micron45"):
    """The linear model's deterministic response ``x(t) = Φ(t, 0) x0`` for error cases.

    ``x0 = G r + B_drift ε^L``: G the model's ``initial_map`` at t0, r from
    :func:`raw_constants`, B_drift the random-drift columns of its ``markov_map``, the
    drift's correlation time set to :data:`DRIFT_CORRELATION_TIME` (a constant drift in L)
    and P_g set to 0 (no mass unbalance). Φ from ``expm(F Δt)`` (time-invariant models)
    or the model's ``transition`` over each output interval.

    Parameters
    ----------
    scenario : Scenario
        The scenario (latitude, C_ML, constants, vertical channel).
    cases : sequence of ErrorCase
        Error sources.
    times : array_like [s]
        Output times, increasing, from 0 or later.
    model : str or model object
        ``"micron45"`` or ``"exact"``; a model object (one with ``dynamics``) is used as it
        is, so build it from a scenario with a long random-drift correlation time and P_g = 0.

    Returns
    -------
    ndarray, shape (len(cases), len(times), 9)
        ψ [rad], δv [m/s], δr [m] in L.
    """
    times = np.asarray(times, float)
    taus = dict(scenario.correlation_times)
    taus["random_drift"] = np.full(3, DRIFT_CORRELATION_TIME)
    sc = dataclasses.replace(scenario, correlation_times=taus, mass_unbalance_coefficient=0.0)
    m = build_model(sc, model)
    C = np.asarray(sc.C_ML, float)
    G, B = m.initial_map(C, 0.0), m.markov_map(C)
    x = np.array([G @ r + B[:, 0:3] @ drift for r, drift in map(raw_constants, cases)]).T
    out = np.empty((len(cases), len(times), 9))
    cache, t = {}, 0.0
    for j, tj in enumerate(times):
        dt = float(tj - t)
        if dt > 0.0:
            if m.time_invariant:
                key = round(dt, 9)
                if key not in cache:
                    cache[key] = balanced_expm(m.dynamics(C, t) * dt)
                phi = cache[key]
            else:
                phi = m.transition(C, t, dt)
            x = phi @ x
        t = float(tj)
        out[:, j, :] = x[:9].T
    return out


#: The navigation-error blocks of the nine outputs: (name, slice).
BLOCKS = (("psi", slice(0, 3)), ("dv", slice(3, 6)), ("dr", slice(6, 9)))


def reference_cases(C_ML):
    """The single-source checks and a mixed case, at the sizes of docs/mechanization.md.

    Sizes are of the order of the laboratory budget's 1σ (tests/lab.py) for the horizontal
    sources; the vertical ones (δr_D, δv_D, δh_R) are taken larger, so that their
    second-order residual stands well above the RK4 floor at a 2-s step.

    Parameters
    ----------
    C_ML : ndarray, shape (3, 3)
        Case-to-level DCM; accelerometer biases are given along N or E and mapped into M.

    Returns
    -------
    dict of str to ErrorCase
        ``acc_N``, ``acc_E`` (100 µg), ``drift_N``, ``drift_E``, ``drift_D`` (0.01 deg/hr),
        ``tilt_N``, ``tilt_E`` (20 arcsec), ``azimuth`` (3 arcmin), ``vel_E`` (0.1 m/s),
        ``vel_D`` (0.1 m/s), ``pos_N`` (100 m), ``pos_D`` (300 m), ``alt`` (δh_R 300 m) and
        ``mixed`` (all of them at once, signs mixed).
    """
    c = np.asarray(C_ML, float)
    acc, drift, tilt = 100 * UG, 0.01 * DEG_PER_HR, 20 * ARCSEC
    cases = {
        "acc_N": ErrorCase(acc_bias=c.T @ [acc, 0.0, 0.0]),
        "acc_E": ErrorCase(acc_bias=c.T @ [0.0, acc, 0.0]),
        "drift_N": ErrorCase(drift=[drift, 0.0, 0.0]),
        "drift_E": ErrorCase(drift=[0.0, drift, 0.0]),
        "drift_D": ErrorCase(drift=[0.0, 0.0, drift]),
        "tilt_N": ErrorCase(psi0=[tilt, 0.0, 0.0]),
        "tilt_E": ErrorCase(psi0=[0.0, tilt, 0.0]),
        "azimuth": ErrorCase(psi0=[0.0, 0.0, 3 * ARCMIN]),
        "vel_E": ErrorCase(dv0=[0.0, 0.1, 0.0]),
        "vel_D": ErrorCase(dv0=[0.0, 0.0, 0.1]),
        "pos_N": ErrorCase(dr0=[100.0, 0.0, 0.0]),
        "pos_D": ErrorCase(dr0=[0.0, 0.0, 300.0]),
        "alt": ErrorCase(alt_bias=300.0),
    }
    cases["mixed"] = ErrorCase(
        psi0=[tilt, -tilt, 3 * ARCMIN],
        dv0=[0.1, -0.1, 0.1],
        dr0=[100.0, -100.0, 300.0],
        drift=[drift, -drift, drift],
        acc_bias=c.T @ [-acc, acc, 0.0],
        alt_bias=-300.0,
    )
    return cases


@dataclass(frozen=True)
class Agreement:
    """Nonlinear navigator against the linear model, per case and block (ψ, δv, δr).

    Parameters
    ----------
    names : tuple of str
        Case names.
    peak : ndarray, shape (n, 3) [rad, m/s, m]
        Largest |component| of the linear response over the run, per block.
    residual : ndarray, shape (n, 3) [rad, m/s, m]
        Largest |nonlinear − linear| component over the run, at the cases' sizes.
    residual_half : ndarray, shape (n, 3) [rad, m/s, m]
        The same with every error halved.
    times : ndarray, shape (nt,) [s]
        Output times.
    nonlinear, linear : ndarray, shape (n, nt, 9) [rad, m/s, m]
        The two error histories at the cases' sizes (ψ, δv, δr in L).
    """

    names: tuple
    peak: np.ndarray
    residual: np.ndarray
    residual_half: np.ndarray
    times: np.ndarray
    nonlinear: np.ndarray
    linear: np.ndarray

    @property
    def relative(self):
        """``residual / peak`` [-] (nan where the block's peak is zero)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.peak > 0, self.residual / self.peak, np.nan)

    @property
    def ratio(self):
        """``residual / residual_half`` [-]: 4 for a second-order residual, 2 for a first-order one."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.residual_half > 0, self.residual / self.residual_half, np.nan)


def agreement(scenario, cases, times, step=2.0, gravity="plumb", model="micron45"):
    """Run the nonlinear navigator and the linear model on error cases at full and half size.

    Parameters
    ----------
    scenario : Scenario
        Site, attitude, constants, vertical channel.
    cases : mapping of str to ErrorCase
        Named error cases.
    times : array_like [s]
        Output times (multiples of ``step``) over which the peaks are taken.
    step : float [s]
        RK4 step of :func:`navigate`.
    gravity : str
        Earth model of :func:`navigate`.
    model : str or model object
        Linear model of :func:`linear_errors`.

    Returns
    -------
    Agreement
        Peaks and residuals per case and block.
    """
    names = tuple(cases)
    full = [cases[k] for k in names]
    batch = full + [c.scaled(0.5) for c in full]
    nl = navigate(scenario, batch, times, step=step, gravity=gravity)
    li = linear_errors(scenario, batch, times, model=model)
    n = len(names)

    def block_max(x):
        return np.stack([np.max(np.abs(x[:, :, sl]), axis=(1, 2)) for _, sl in BLOCKS], axis=1)

    diff = block_max(nl - li)
    return Agreement(names, block_max(li[:n]), diff[:n], diff[n:], np.asarray(times, float), nl[:n], li[:n])
