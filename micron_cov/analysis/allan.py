"""Allan deviation: of a record, of the noise models, and a fit of the models to it (docs/scenario.md, "IMU noise").

An instrument's noise is read off its Allan deviation σ_A(τ). The models micron-cov runs
have these Allan variances (IEEE Std 952-1997, Annex C; SI inside):

* white rate noise (angle random walk N [rad/√s], or velocity random walk [m/s/√s] for an
  accelerometer): ``σ_A² = N²/τ``;
* a random walk of the rate (rate random walk K [rad/s/√s]): ``σ_A² = K² τ/3``;
* bias instability B as the first-order Markov process the models run (σ_M = 1.076 B,
  correlation time T_c; :data:`micron_cov.sources.BIAS_INSTABILITY_SIGMA`):
  ``σ_A² = (2σ_M² T_c/τ) [1 − (T_c/2τ)(3 − 4e^{−τ/T_c} + e^{−2τ/T_c})]``, which peaks at
  0.6174 σ_M = 0.6643 B (the flicker floor of B) at τ = 1.893 T_c.

:func:`allan_deviation` computes the overlapping Allan deviation of a rate record with numpy;
:func:`fit_allan` fits N, B (with T_c) and K to a deviation curve (from a record or from a
CSV of τ and σ, :func:`micron_cov.scenario.allan_file.read_allan_csv`) and states the
uncertainty of each; :func:`scenario_fragment` writes the fitted levels as the scenario's keys;
:func:`synthetic_record` makes a record of known levels (the tests recover them). The figure of
the fitted model over the data is :func:`micron_cov.output.plots.allan.plot_allan`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..dataframes import pandas_module
from ..errors import ArgumentValueError
from ..sources import BIAS_INSTABILITY_SIGMA, MARKOV_ADEV_PEAK_TAU

__all__ = [
    "allan_deviation",
    "allan_variance_model",
    "markov_allan_variance",
    "equivalent_dof",
    "AllanFit",
    "fit_allan",
    "fit_record",
    "scenario_fragment",
    "fit_levels",
    "synthetic_record",
]

_DEG, _HR, _G = math.pi / 180.0, 3600.0, 9.80665


def allan_deviation(rate, dt, taus=None, per_decade=10):
    """Overlapping Allan deviation of a rate (or specific-force) record.

    Parameters
    ----------
    rate : array_like, shape (n,) or (n, k)
        Samples, each the mean over one interval dt [SI: rad/s or m/s²]; k channels at once.
    dt : float [s]
        Sample interval.
    taus : array_like, optional
        Averaging times [s] (rounded to whole multiples m of dt, 1 ≤ m ≤ (n − 1)/2); default
        ``per_decade`` log-spaced values over that range.
    per_decade : int
        Points per decade of the default τ.

    Returns
    -------
    tau : ndarray, shape (p,) [s]
        Averaging times m dt.
    adev : ndarray, shape (p,) or (p, k) [SI]
        σ_A(τ): ``σ_A² = Σ_k (θ_{k+2m} − 2θ_{k+m} + θ_k)² / (2τ²(n − 2m + 1))`` with θ the
        running integral of the record (θ_0 = 0).
    edf : ndarray, shape (p,)
        Equivalent degrees of freedom of each σ_A² (:func:`equivalent_dof`): its relative
        error is √(2/edf).
    """
    x = np.asarray(rate, float)
    one = x.ndim == 1
    x = x.reshape(x.shape[0], -1)
    n = x.shape[0]
    if n < 3 or not dt > 0:
        raise ArgumentValueError(f"allan_deviation: expected at least 3 samples and dt > 0, got {n} and {dt!r}")
    theta = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0) * dt])
    top = (n - 1) // 2
    if taus is None:
        m = np.unique(np.round(np.logspace(0, np.log10(top), max(2, int(per_decade * np.log10(top)) + 1))).astype(int))
    else:
        m = np.unique(np.clip(np.round(np.asarray(taus, float) / dt).astype(int), 1, top))
    out = np.empty((m.size, x.shape[1]))
    for i, k in enumerate(m):
        d = theta[2 * k :] - 2.0 * theta[k:-k] + theta[: -2 * k]
        out[i] = np.sqrt(np.mean(d * d, axis=0) / 2.0) / (k * dt)
    return m * dt, (out[:, 0] if one else out), equivalent_dof(n, m)


def equivalent_dof(n, m):
    """Equivalent degrees of freedom of the overlapping Allan variance at τ = m dt of n rate samples.

    The least of the white, flicker and random-walk rate-noise forms (W. J. Riley, *Handbook of
    Frequency Stability Analysis*, NIST SP 1065, 2008, Table 5, with N = n + 1 phase points): the
    noise behind each τ is not known before the fit, and the least is the honest bound. Its terms
    overlap, so it is far below the n − 2m + 1 terms of the sum (about 3N/2m for white noise).

    Parameters
    ----------
    n : int
        Rate samples.
    m : array_like of int
        Averaging factors (τ = m dt).

    Returns
    -------
    ndarray
        The equivalent degrees of freedom of each σ_A² (at least 1).
    """
    big_n = float(n + 1)
    m = np.asarray(m, float)
    white = (3.0 * (big_n - 1.0) / (2.0 * m) - 2.0 * (big_n - 2.0) / big_n) * 4.0 * m**2 / (4.0 * m**2 + 5.0)
    flicker = np.where(
        m < 2, 2.0 * (big_n - 2.0) ** 2 / (2.3 * big_n - 4.9), 5.0 * big_n**2 / (4.0 * m * (big_n + 3.0 * m))
    )
    walk = (big_n - 2.0) / m * ((big_n - 1.0) ** 2 - 3.0 * m * (big_n - 1.0) + 4.0 * m**2) / (big_n - 3.0) ** 2
    return np.maximum(np.minimum(np.minimum(white, flicker), walk), 1.0)


def markov_allan_variance(tau, sigma, correlation_time):
    """Allan variance of a first-order Markov process of steady-state σ and correlation time T_c.

    Parameters
    ----------
    tau : array_like [s]
        Averaging times.
    sigma : float [SI]
        Steady-state σ.
    correlation_time : float [s]
        T_c.

    Returns
    -------
    ndarray [SI²]
        ``(2σ² T_c/τ) [1 − (T_c/2τ)(3 − 4e^{−τ/T_c} + e^{−2τ/T_c})]``.
    """
    x = np.asarray(tau, float) / float(correlation_time)
    small = x < 1e-4  # the series 2σ²x/3 … avoids the cancellation
    xs = np.where(small, 1.0, x)
    big = (2.0 / xs) * (1.0 - (3.0 - 4.0 * np.exp(-xs) + np.exp(-2.0 * xs)) / (2.0 * xs))
    return sigma**2 * np.where(small, 2.0 * x / 3.0 - x * x / 4.0, big)


def allan_variance_model(tau, white=0.0, bias_instability=0.0, correlation_time=3600.0, random_walk=0.0):
    """Allan variance of the models micron-cov runs (module docstring).

    Parameters
    ----------
    tau : array_like [s]
        Averaging times.
    white : float [SI/√s]
        N (angle or velocity random walk).
    bias_instability : float [SI]
        B; run as the Markov σ_M = 1.076 B with ``correlation_time``.
    correlation_time : float [s]
        T_c of the bias-instability process.
    random_walk : float [SI/s/√s]
        K (rate random walk).

    Returns
    -------
    ndarray [SI²]
        σ_A²(τ).
    """
    tau = np.asarray(tau, float)
    out = white**2 / tau + random_walk**2 * tau / 3.0
    if bias_instability:
        out = out + markov_allan_variance(tau, BIAS_INSTABILITY_SIGMA * bias_instability, correlation_time)
    return out


@dataclass(frozen=True)
class AllanFit:
    """Levels fitted to an Allan deviation (SI) and their 1σ uncertainties.

    Parameters
    ----------
    kind : str
        ``"gyro"`` (rad/s) or ``"accelerometer"`` (m/s²).
    white, bias_instability, random_walk : float
        N [SI/√s] (ARW or VRW), B [SI], K [SI/s/√s].
    correlation_time : float [s]
        T_c of the bias instability's Markov process.
    sigma : dict
        1σ of ``white``, ``bias_instability``, ``random_walk`` (and ``correlation_time``).
    tau : ndarray [s]
        Averaging times of the data fitted.
    adev : ndarray [SI]
        The Allan deviation fitted.
    """

    kind: str
    white: float
    bias_instability: float
    correlation_time: float
    random_walk: float
    sigma: dict = field(default_factory=dict)
    tau: np.ndarray = field(default=None, repr=False)
    adev: np.ndarray = field(default=None, repr=False)

    def model(self, tau):
        """σ_A(τ) of the fitted model.

        Parameters
        ----------
        tau : array_like [s]
            Averaging times.

        Returns
        -------
        ndarray [SI]
            σ_A(τ).
        """
        return np.sqrt(
            allan_variance_model(tau, self.white, self.bias_instability, self.correlation_time, self.random_walk)
        )

    def to_dataframe(self):
        """The levels and their 1σ as a pandas DataFrame (one row per level, SI)."""
        pd = pandas_module("AllanFit.to_dataframe()")

        rows = [
            (k, getattr(self, k), self.sigma.get(k, math.nan))
            for k in ("white", "bias_instability", "correlation_time", "random_walk")
        ]
        return pd.DataFrame(rows, columns=["level", "value_si", "sigma_si"]).set_index("level")


def _nnls_fit(basis, y, w):
    """Non-negative least squares of ``basis c ≈ y`` with row weights w; the active set's covariance."""
    from scipy.optimize import nnls

    a = basis * w[:, None]
    c, _ = nnls(a, y * w)
    active = c > 0
    cov = np.linalg.pinv(a.T @ a)  # a term held at zero keeps the spread of the unconstrained fit
    if np.any(active):
        sub = a[:, active]
        cov[np.ix_(active, active)] = np.linalg.pinv(sub.T @ sub)
    return c, cov, float(np.sum((a @ c - y * w) ** 2))


def _basis(tau, t_c):
    # the Allan variances of unit N², σ_M² and K² at correlation time t_c
    return np.column_stack([1.0 / tau, markov_allan_variance(tau, 1.0, t_c), tau / 3.0])


def _fits_over_grid(tau, y, w, grid):
    # the fit of N², σ_M², K² at each T_c of the grid: (c, cov, weighted residual) each
    return [_nnls_fit(_basis(tau, t_c), y, w) for t_c in grid]


def fit_allan(tau, adev, kind="gyro", edf=None, correlation_times=None, duration=None):
    """Fit N, B (with T_c) and K to an Allan deviation.

    The model's Allan variance is linear in N², σ_M² and K² for a given T_c: for each T_c of
    a log grid (``correlation_times``, default 40 values from the shortest to the longest τ)
    the three are a non-negative least-squares fit of σ_A² with each point weighted by its
    relative error √(2/edf) (20 % where ``edf`` is not given); the weights are taken from the data
    first, then twice from the fitted model (weights from the data pull the fit low), and the T_c
    of the least residual is kept. Uncertainties: the least-squares covariance of the squares,
    scaled by the points per octave of τ (overlapping estimates of neighbouring τ share most of
    their data, so they count as one), σ_M² widened by its spread over the T_c within Δχ² ≤ 1
    of the best and by the sampling error of one realisation of the Markov process over the
    record's length T (relative √(4 T_c/T)), carried to the levels (σ_N = σ_{N²}/2N).

    Parameters
    ----------
    tau : array_like, shape (p,) [s]
        Averaging times.
    adev : array_like, shape (p,) [SI]
        σ_A(τ).
    kind : str
        ``"gyro"`` or ``"accelerometer"`` (names the units of :func:`scenario_fragment`).
    edf : array_like, optional
        Equivalent degrees of freedom of each point's σ_A² (:func:`allan_deviation`'s third
        output, :func:`equivalent_dof`).
    correlation_times : array_like [s], optional
        Grid of T_c to try.
    duration : float [s], optional
        Length of the record (default 2 τ_max, the longest τ an overlapping deviation reaches).

    Returns
    -------
    AllanFit
        The levels (SI) and their 1σ.
    """
    tau = np.asarray(tau, float)
    adev = np.asarray(adev, float)
    ok = np.isfinite(tau) & np.isfinite(adev) & (tau > 0) & (adev > 0)
    tau, adev = tau[ok], adev[ok]
    if tau.size < 3:
        raise ArgumentValueError(f"fit_allan: expected at least 3 points of τ > 0 and σ > 0, got {tau.size}")
    rel = np.full(tau.size, 0.2) if edf is None else np.sqrt(2.0 / np.maximum(np.asarray(edf, float)[ok], 1.0))
    y = adev**2
    grid = (
        np.logspace(np.log10(tau.min()), np.log10(tau.max()), 40)
        if correlation_times is None
        else np.asarray(correlation_times, float)
    )
    w = 1.0 / (y * rel)  # 1/σ of each σ_A², first from the data
    for _ in range(3):  # then from the fitted model: weights from the data pull a fit low
        fits = _fits_over_grid(tau, y, w, grid)
        k = int(np.argmin([f[2] for f in fits]))
        w = 1.0 / (np.maximum(_basis(tau, grid[k]) @ fits[k][0], 1e-3 * y) * rel)
    fits = _fits_over_grid(tau, y, w, grid)
    res_all = np.array([f[2] for f in fits])
    k = int(np.argmin(res_all))
    t_c, (c, cov, res) = float(grid[k]), fits[k]
    per_octave = max(1.0, (tau.size - 1) / max(np.log2(tau.max() / tau.min()), 1e-12))
    dof = max(tau.size - 4, 1)
    scale = per_octave * max(1.0, res / dof)
    cov = cov * scale
    # T_c is chosen, not known: the σ_M² of every T_c within Δχ² ≤ 1 of the best widens its 1σ
    near = (res_all - res) / scale <= 1.0
    spread = np.ptp([f[0][1] for f, keep in zip(fits, near) if keep]) / 2.0
    # one record holds one realisation of the Markov process: its variance is known to √(4 T_c/T)
    record = 2.0 * float(tau.max()) if duration is None else float(duration)
    cov[1, 1] += spread**2 + 4.0 * t_c / record * c[1] ** 2
    levels = np.sqrt(c)
    sig = np.sqrt(np.diag(cov))
    with np.errstate(divide="ignore", invalid="ignore"):
        sig_levels = np.where(levels > 0, sig / (2.0 * levels), np.sqrt(sig))  # at zero: √σ(N²), a bound
    b = levels[1] / BIAS_INSTABILITY_SIGMA
    names = ("white", "bias_instability", "random_walk")
    sigma = {
        names[0]: float(sig_levels[0]),
        names[1]: float(sig_levels[1] / BIAS_INSTABILITY_SIGMA),
        names[2]: float(sig_levels[2]),
    }
    ratio = grid[1] / grid[0] if grid.size > 1 else 1.0
    sigma["correlation_time"] = float(t_c * (ratio - 1.0))  # the grid's resolution
    return AllanFit(kind, float(levels[0]), float(b), float(t_c), float(levels[2]), sigma, tau, adev)


def fit_record(rate, dt, kind="gyro", per_decade=10):
    """:func:`fit_allan` of the overlapping Allan deviation of a record.

    Parameters
    ----------
    rate : array_like, shape (n,) [SI]
        Rate (rad/s) or specific-force (m/s²) samples.
    dt : float [s]
        Sample interval.
    kind : str
        ``"gyro"`` or ``"accelerometer"``.
    per_decade : int
        τ points per decade.

    Returns
    -------
    AllanFit
        With the record's deviation as its data.
    """
    tau, adev, edf = allan_deviation(rate, dt, per_decade=per_decade)
    return fit_allan(tau, adev, kind, edf, duration=np.shape(rate)[0] * dt)


def fit_levels(fit):
    """The fitted levels in datasheet units, with their 1σ: the rows of ``allan.csv``.

    Parameters
    ----------
    fit : AllanFit
        A fit of a gyro or of an accelerometer.

    Returns
    -------
    list of tuple
        ``(level, value, sigma, unit, value_si, sigma_si)`` for the white noise
        (``angle_random_walk`` [deg/sqrt(hr)] or ``velocity_random_walk`` [ug/sqrt(Hz)]),
        ``bias_instability`` [deg/hr or ug], its ``correlation_time`` [s] and the random walk
        (``rate_random_walk`` [deg/hr/sqrt(hr)], or the accelerometer's
        ``acceleration_random_walk`` [ug/sqrt(s)], which has no scenario key).
    """
    if fit.kind == "gyro":
        names = ("angle_random_walk", "bias_instability", "correlation_time", "rate_random_walk")
        units = (
            ("deg/sqrt(hr)", _DEG / 60.0),
            ("deg/hr", _DEG / _HR),
            ("s", 1.0),
            ("deg/hr/sqrt(hr)", _DEG / _HR / 60.0),
        )
    else:
        names = ("velocity_random_walk", "bias_instability", "correlation_time", "acceleration_random_walk")
        units = (("ug/sqrt(Hz)", 1e-6 * _G), ("ug", 1e-6 * _G), ("s", 1.0), ("ug/sqrt(s)", 1e-6 * _G))
    keys = ("white", "bias_instability", "correlation_time", "random_walk")
    out = []
    for name, key, (unit, scale) in zip(names, keys, units):
        value, sigma = float(getattr(fit, key)), float(fit.sigma.get(key, math.nan))
        out.append((name, value / scale, sigma / scale, unit, value, sigma))
    return out


def scenario_fragment(gyro=None, accelerometer=None):
    """The fitted levels as the scenario's ``errors`` keys, in datasheet units (YAML text).

    Parameters
    ----------
    gyro, accelerometer : AllanFit, optional
        Fits of a gyro and of an accelerometer record.

    Returns
    -------
    str
        An ``errors:`` block with ``angle_random_walk``, ``rate_random_walk``,
        ``velocity_random_walk`` and ``bias_instability`` (with its correlation times);
        an accelerometer's random walk has no scenario key and is given as a comment.
    """
    lines, bi, taus = ["errors:"], [], []
    if gyro is not None:
        lines.append(
            f'  angle_random_walk: "{gyro.white / (_DEG / 60.0):.4g} deg/sqrt(hr)"'
            f"  # ± {gyro.sigma['white'] / (_DEG / 60.0):.2g}"
        )
        lines.append(
            f'  rate_random_walk: "{gyro.random_walk / (_DEG / _HR / 60.0):.4g} deg/hr/sqrt(hr)"'
            f"  # ± {gyro.sigma['random_walk'] / (_DEG / _HR / 60.0):.2g}"
        )
        bi.append(
            f'    gyro: "{gyro.bias_instability / (_DEG / _HR):.4g} deg/hr"'
            f"  # ± {gyro.sigma['bias_instability'] / (_DEG / _HR):.2g}"
        )
        taus.append(f'      gyro: "{gyro.correlation_time:.4g} s"')
    if accelerometer is not None:
        a = accelerometer
        lines.append(
            f'  velocity_random_walk: "{a.white / (1e-6 * _G):.4g} ug/sqrt(Hz)"'
            f"  # ± {a.sigma['white'] / (1e-6 * _G):.2g}"
        )
        lines.append(f"  # acceleration random walk {a.random_walk:.3g} m/s^2/sqrt(s) (no scenario key)")
        bi.append(
            f'    accelerometer: "{a.bias_instability / (1e-6 * _G):.4g} ug"'
            f"  # ± {a.sigma['bias_instability'] / (1e-6 * _G):.2g}"
        )
        taus.append(f'      accelerometer: "{a.correlation_time:.4g} s"')
    if bi:
        lines += ["  bias_instability:", *bi, "    correlation_time:", *taus]
    return "\n".join(lines) + "\n"


def synthetic_record(
    n, dt, white=0.0, bias_instability=0.0, correlation_time=3600.0, random_walk=0.0, seed=0, channels=1
):
    """A rate record of the models' noise with known levels, sampled exactly.

    Each sample is the mean over its interval of: white noise of level N (σ N/√dt), the Markov
    process of bias instability B (σ_M = 1.076 B, exact AR(1) at dt), and a random walk of
    level K (increments σ K√dt). (The Markov and random-walk values are taken at the samples,
    not averaged over them; the difference is below the white term's at every τ ≥ dt.)

    Parameters
    ----------
    n : int
        Samples.
    dt : float [s]
        Interval.
    white, bias_instability, correlation_time, random_walk : float [SI]
        N, B, T_c, K.
    seed : int
        For ``numpy.random.default_rng``.
    channels : int
        Independent channels (columns).

    Returns
    -------
    ndarray, shape (n,) or (n, channels) [SI]
        The record.
    """
    rng = np.random.default_rng(seed)
    out = white / np.sqrt(dt) * rng.standard_normal((n, channels))
    if bias_instability:
        s = BIAS_INSTABILITY_SIGMA * bias_instability
        a = math.exp(-dt / correlation_time)
        from scipy.signal import lfilter

        drive = s * math.sqrt(1.0 - a * a) * rng.standard_normal((n, channels))
        drive[0] = s * rng.standard_normal(channels)
        out += lfilter([1.0], [1.0, -a], drive, axis=0)
    if random_walk:
        out += np.cumsum(random_walk * np.sqrt(dt) * rng.standard_normal((n, channels)), axis=0)
    return out[:, 0] if channels == 1 else out


def correlation_time_of_floor(tau_min):
    """T_c of the Markov process whose Allan deviation peaks at ``tau_min``.

    Parameters
    ----------
    tau_min : float [s]
        τ of the Allan-deviation floor.

    Returns
    -------
    float [s]
        τ_min / 1.8926.
    """
    return float(tau_min) / MARKOV_ADEV_PEAK_TAU


__all__ += ["correlation_time_of_floor"]
