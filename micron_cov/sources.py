"""The raw error sources: one independent random quantity per scenario σ.

Every σ in a scenario's ``errors`` block is one raw source: a random constant
(the 29 constants below) or a noise source: a first-order Markov process (6, and
the 6 of ``bias_instability``), a white noise (``angle_random_walk``,
``velocity_random_walk``: 6) or a random walk (``rate_random_walk``: 3). Their names are
the scenario key plus, for a triad, the axis (``mesg1.bias_drift.x``,
``random_drift.N``, ``altimeter.bias``); the contract is in docs/scenario.md.

The raw constants form the vector ``r`` with diagonal covariance ``P_raw``
(rule R5 of docs/model.md §3); each model maps ``r`` to its states with a matrix
``G``. The order of :data:`CONSTANT_BLOCKS` is the order of ``r``.

The noise sources (:data:`MARKOV_BLOCKS`, the columns of a model's ``markov_map``) each
drive the states along one direction ``b`` with a white noise of spectral density ``q``
and start with the variance ``v0`` along it (:func:`noise_parameters`):

* ``markov``: ``ẋ = −βx + w`` on a Markov state, ``q = 2σ²β``, ``v0 = σ²`` (steady state);
* ``white``: white noise straight on ψ̇ or δv̇ (no state), ``q = N²``, ``v0 = 0``;
* ``random_walk``: ``ẋ = w`` on a state with β = 0, ``q = K²``, ``v0 = 0``.

The IMU-noise blocks (docs/scenario.md, "IMU noise") come after the report's blocks, so
the order of every earlier source, and every number of a scenario without them, is unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ArgumentTypeError, CovarianceError, SelectionError, nearest_name, shorten

__all__ = [
    "Block",
    "Source",
    "BLOCKS",
    "CONSTANT_BLOCKS",
    "MARKOV_BLOCKS",
    "constant_sources",
    "markov_sources",
    "all_sources",
    "select_sources",
    "require_raw_covariance",
    "N_CONSTANTS",
    "N_MARKOV",
    "N_REPORT_MARKOV",
    "MARKOV_PROCESSES",
    "noise_parameters",
    "BIAS_INSTABILITY_SIGMA",
]


@dataclass(frozen=True)
class Block:
    """A scenario key that holds one or three σ values.

    Parameters
    ----------
    key : str
        Dotted key below ``errors`` (``mesg1.bias_drift``).
    size : int
        1 for a scalar, 3 for a triad.
    frame : str or None
        ``"L"`` (axes N, E, D), ``"M"`` (axes x, y, z) or None for a scalar.
    kind : str
        Quantity kind for :func:`micron_cov.units.parse_quantity`.
    group : str
        Budget group (``initial``, ``mesg1_drift``, ``aro`` …).
    markov : bool
        True for a first-order Markov process, False for a random constant.
    unit : str
        Display unit of its σ.
    noise : str
        For a noise source (``markov`` True): ``"markov"``, ``"white"`` or ``"random_walk"``
        (module docstring); ``""`` for a constant.
    """

    key: str
    size: int
    frame: str | None
    kind: str
    group: str
    markov: bool
    unit: str
    noise: str = ""

    @property
    def process(self):
        """``"constant"``, ``"markov"``, ``"white"`` or ``"random_walk"``."""
        if not self.markov:
            return "constant"
        return self.noise or "markov"

    @property
    def names(self):
        """Source names of the block's members (``key.axis`` or ``key``)."""
        if self.size == 1:
            return (self.key,)
        axes = ("N", "E", "D") if self.frame == "L" else ("x", "y", "z")
        return tuple(f"{self.key}.{a}" for a in axes)


BLOCKS = (
    Block("initial.psi", 3, "L", "angle", "initial", False, "arcsec"),
    Block("initial.velocity", 3, "L", "velocity", "initial", False, "ft/s"),
    Block("initial.position", 3, "L", "length", "initial", False, "ft"),
    Block("mesg1.bias_drift", 3, "M", "rate", "mesg1_drift", False, "deg/hr"),
    Block("mesg1.aro_scale_factor", 3, "M", "dimensionless", "aro", False, "mrad"),
    Block("mesg2.bias_drift", 3, "M", "rate", "mesg2_drift", False, "deg/hr"),
    Block("mesg2.aro_scale_factor", 3, "M", "dimensionless", "aro", False, "mrad"),
    Block("mass_unbalance.error", 1, None, "rate_per_g", "mass_unbalance", False, "deg/hr/g"),
    Block("accelerometer.bias", 3, "M", "acceleration", "accelerometer", False, "ug"),
    Block("accelerometer.scale_factor", 3, "M", "dimensionless", "accelerometer", False, "ppm"),
    Block("altimeter.bias", 1, None, "length", "altimeter", False, "ft"),
    Block("random_drift", 3, "L", "rate", "random_drift", True, "deg/hr"),
    Block("accelerometer.random", 3, "M", "acceleration", "accelerometer", True, "ug"),
    # IMU noise as datasheets give it (docs/scenario.md, "IMU noise"); after the report's blocks
    Block("angle_random_walk", 3, "M", "angle_random_walk", "imu_noise", True, "deg/sqrt(hr)", "white"),
    Block("velocity_random_walk", 3, "M", "velocity_random_walk", "imu_noise", True, "ug/sqrt(Hz)", "white"),
    Block("rate_random_walk", 3, "L", "rate_random_walk", "imu_noise", True, "deg/hr/sqrt(hr)", "random_walk"),
    Block("bias_instability.gyro", 3, "L", "rate", "imu_noise", True, "deg/hr", "markov"),
    Block("bias_instability.accelerometer", 3, "M", "acceleration", "imu_noise", True, "ug", "markov"),
)
CONSTANT_BLOCKS = tuple(b for b in BLOCKS if not b.markov)
MARKOV_BLOCKS = tuple(b for b in BLOCKS if b.markov)
N_CONSTANTS = sum(b.size for b in CONSTANT_BLOCKS)  # 29
N_MARKOV = sum(b.size for b in MARKOV_BLOCKS)  # 21: the report's 6, then 15 of IMU noise
#: The report's Markov sources (random drift, random accelerometer error): the first columns.
N_REPORT_MARKOV = 6
#: Bias instability's first-order Markov approximation: the Markov σ is this times the
#: coefficient B (IEEE Std 952), so that the process's Allan-deviation peak (0.61736 σ at
#: τ = 1.8926 T_c) equals the flicker floor 0.66428 B (docs/scenario.md, "IMU noise").
FLICKER_FLOOR = 0.6642825  # √(2 ln 2 / π)
MARKOV_ADEV_PEAK = 0.6173643  # max over τ of σ_A(τ)/σ of a first-order Markov process
MARKOV_ADEV_PEAK_TAU = 1.8926178  # τ/T_c at that maximum
BIAS_INSTABILITY_SIGMA = FLICKER_FLOOR / MARKOV_ADEV_PEAK


def block_offsets(blocks):
    """Offset of each block key in the stacked vector of ``blocks``.

    Parameters
    ----------
    blocks : sequence of Block
        Blocks in stacking order.

    Returns
    -------
    dict
        ``{key: slice}`` into the stacked vector.
    """
    out, start = {}, 0
    for b in blocks:
        out[b.key] = slice(start, start + b.size)
        start += b.size
    return out


CONSTANT_INDEX = block_offsets(CONSTANT_BLOCKS)
MARKOV_INDEX = block_offsets(MARKOV_BLOCKS)
#: The process of each noise column, in the order of :data:`MARKOV_BLOCKS`.
MARKOV_PROCESSES = tuple(b.process for b in MARKOV_BLOCKS for _ in range(b.size))


@dataclass(frozen=True)
class Source:
    """One raw error source.

    Parameters
    ----------
    name : str
        ``mesg1.bias_drift.x`` and the like.
    group : str
        Budget group.
    sigma : float [SI]
        1σ value (steady-state RMS for a Markov process).
    unit : str
        Display unit of ``sigma``.
    markov : bool
        True for a Markov process.
    correlation_time : float [s]
        Correlation time of a Markov process (``nan`` for a constant).
    index : int
        Position in the constant vector ``r`` or in the Markov vector.
    """

    name: str
    group: str
    sigma: float
    unit: str
    markov: bool
    correlation_time: float
    index: int


def _sources(scenario, blocks, index):
    out = []
    for b in blocks:
        sig = np.asarray(scenario.errors[b.key], float).reshape(-1)
        taus = scenario.correlation_times.get(b.key) if b.markov else None
        for i, name in enumerate(b.names):
            tau = float(taus[i]) if taus is not None else float("inf" if b.noise else "nan")
            out.append(Source(name, b.group, float(sig[i]), b.unit, b.markov, tau, index[b.key].start + i))
    return tuple(out)


def constant_sources(scenario):
    """The 29 raw constants of a scenario, in the order of ``r``.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.

    Returns
    -------
    tuple of Source
        All constants, zero σ included.
    """
    return _sources(scenario, CONSTANT_BLOCKS, CONSTANT_INDEX)


def markov_sources(scenario):
    """The noise sources: the report's 6 Markov sources (random drift N, E, D; accelerometer
    random x, y, z), then the 15 of IMU noise (angle and velocity random walk, rate random
    walk, bias instability of the gyros and of the accelerometers).

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.

    Returns
    -------
    tuple of Source
        All Markov sources, zero σ included.
    """
    return _sources(scenario, MARKOV_BLOCKS, MARKOV_INDEX)


def noise_parameters(sources):
    """What the engine needs of each noise source: the Van Loan pair and the start.

    The engine's noise density is ``Q_c = Σ 2 v_j β_j b_j b_jᵀ``
    (:func:`micron_cov.engine.factored.markov_noise`) and its start ``Σ v0_j b_j b_jᵀ``.
    A first-order Markov source has ``v = v0 = σ²`` and ``β = 1/T_c``; a white noise of
    level N (``angle_random_walk``, ``velocity_random_walk``) and a random walk of level K
    (``rate_random_walk``) have ``2 v β = N²`` (``v = N²/2``, ``β = 1 s⁻¹``) and ``v0 = 0``:
    they start at zero and their density is the square of their level.

    Parameters
    ----------
    sources : sequence of Source
        Noise sources (:func:`markov_sources`).

    Returns
    -------
    var : ndarray [SI²]
        ``v`` of each source.
    beta : ndarray [1/s]
        ``β`` of each source (the noise formula's; a random walk's state does not decay).
    start : ndarray [SI²]
        ``v0`` of each source.
    """
    var, beta, start = [], [], []
    for s in sources:
        process = MARKOV_PROCESSES[s.index]
        if process == "markov":
            var.append(s.sigma**2)
            beta.append(1.0 / s.correlation_time)
            start.append(s.sigma**2)
        else:
            var.append(0.5 * s.sigma**2)
            beta.append(1.0)
            start.append(0.0)
    return np.array(var), np.array(beta), np.array(start)


def all_sources(scenario):
    """Constants then Markov sources.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.

    Returns
    -------
    tuple of Source
        ``constant_sources + markov_sources``.
    """
    return constant_sources(scenario) + markov_sources(scenario)


def source_names():
    """Every valid source name, and every group or block prefix.

    Returns
    -------
    tuple of str, tuple of str
        Source names; selectable prefixes (``mesg1``, ``accelerometer.bias``, group names).
    """
    names = tuple(n for b in BLOCKS for n in b.names)
    prefixes = set()
    for b in BLOCKS:
        parts = b.key.split(".")
        prefixes.update(".".join(parts[: i + 1]) for i in range(len(parts)))
        prefixes.add(b.group)
    return names, tuple(sorted(prefixes))


def select_sources(selection):
    """Resolve ``--only`` names (or the API's ``only``) to a set of source names.

    Parameters
    ----------
    selection : str or iterable of str
        Names: sources (``mesg1.bias_drift.x``), block keys (``accelerometer.bias``),
        key prefixes (``mesg1``) or group names (``aro``); a str is split at commas.

    Returns
    -------
    frozenset of str
        The selected source names (never empty).

    Raises
    ------
    SelectionError
        If no name is given, a name is empty, or a name matches nothing (the
        message suggests the nearest). It is a ValueError.
    ArgumentTypeError
        If ``selection`` or one of its items is not text.
    """
    if isinstance(selection, str):
        selection = selection.split(",")
    elif isinstance(selection, (bytes, dict)) or not hasattr(selection, "__iter__"):
        raise ArgumentTypeError(f"only: expected source names (a str or a list of str), got {type(selection).__name__}")
    items = list(selection)
    if not items or all(isinstance(s, str) and not s.strip() for s in items):
        raise SelectionError("expected at least one error source name (e.g. mesg1.bias_drift.x, aro), got none")
    names, prefixes = source_names()
    chosen = set()
    for position, item in enumerate(items):
        if not isinstance(item, str):
            raise ArgumentTypeError(
                f"only: expected source names (str), got {type(item).__name__} at position {position}"
            )
        item = item.strip()
        if not item:
            raise SelectionError(f"empty source name at position {position + 1} of the list")
        hit = _matching(item, names)
        if not hit:
            close = nearest_name(item, list(names) + list(prefixes))
            hint = f" (did you mean '{close}'?)" if close else ""
            raise SelectionError(f"unknown error source '{shorten(item)}'{hint}")
        chosen |= hit
    return frozenset(chosen)


def _matching(item, names):
    """Source names that ``item`` selects: the name itself, a key prefix, or a group."""
    hit = {n for n in names if n == item or n.startswith(item + ".")}
    return hit | {n for b in BLOCKS if b.group == item for n in b.names}


def require_raw_covariance(p_raw):
    """A covariance of the 29 raw constants given through the API, checked for shape and finiteness.

    Parameters
    ----------
    p_raw : array_like, shape (29, 29)
        Covariance of the raw constants [SI²].

    Returns
    -------
    ndarray, shape (29, 29)
        As floats.

    Raises
    ------
    CovarianceError
        If it is not numeric, not 29 × 29, or holds NaN or infinite entries
        (positive semi-definiteness is checked when it is factored).
    """
    try:
        p = np.asarray(p_raw, dtype=float)
    except (TypeError, ValueError):
        raise CovarianceError(
            0.0, f"p_raw: expected a {N_CONSTANTS} x {N_CONSTANTS} matrix of numbers, got {type(p_raw).__name__}"
        ) from None
    if p.shape != (N_CONSTANTS, N_CONSTANTS):
        raise CovarianceError(0.0, f"p_raw: expected shape ({N_CONSTANTS}, {N_CONSTANTS}), got {p.shape}")
    bad = int(np.count_nonzero(~np.isfinite(p)))
    if bad:
        raise CovarianceError(0.0, f"p_raw: expected finite entries, got {bad} NaN or infinite of {p.size}")
    return p
