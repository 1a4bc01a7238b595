"""The raw error sources: one independent random quantity per scenario σ.

Every σ in a scenario's ``errors`` block is one raw source: a random constant
(the 29 constants below) or a first-order Markov process (6). Their names are
the scenario key plus, for a triad, the axis (``mesg1.bias_drift.x``,
``random_drift.N``, ``altimeter.bias``); the contract is in docs/scenario.md.

The raw constants form the vector ``r`` with diagonal covariance ``P_raw``
(rule R5 of docs/model.md §3); each model maps ``r`` to its states with a matrix
``G``. The order of :data:`CONSTANT_BLOCKS` is the order of ``r``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Block", "Source", "BLOCKS", "CONSTANT_BLOCKS", "MARKOV_BLOCKS", "constant_sources",
           "markov_sources", "all_sources", "select_sources", "N_CONSTANTS", "N_MARKOV"]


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
    """

    key: str
    size: int
    frame: str | None
    kind: str
    group: str
    markov: bool
    unit: str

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
)
CONSTANT_BLOCKS = tuple(b for b in BLOCKS if not b.markov)
MARKOV_BLOCKS = tuple(b for b in BLOCKS if b.markov)
N_CONSTANTS = sum(b.size for b in CONSTANT_BLOCKS)  # 29
N_MARKOV = sum(b.size for b in MARKOV_BLOCKS)  # 6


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
            tau = float(taus[i]) if taus is not None else float("nan")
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
    """The 6 Markov sources (random drift N, E, D; accelerometer random x, y, z).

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
    """Resolve ``--only`` names to a set of source names.

    Parameters
    ----------
    selection : str or sequence of str
        Comma-separated names: sources (``mesg1.bias_drift.x``), block keys
        (``accelerometer.bias``), key prefixes (``mesg1``) or group names (``aro``).

    Returns
    -------
    frozenset of str
        The selected source names.

    Raises
    ------
    ValueError
        If a name matches nothing (the message suggests the nearest).
    """
    from .errors import nearest_name

    if isinstance(selection, str):
        selection = [s for s in selection.split(",")]
    names, prefixes = source_names()
    groups = {b.group for b in BLOCKS}
    chosen = set()
    for item in (s.strip() for s in selection):
        if not item:
            continue
        hit = {n for n in names if n == item or n.startswith(item + ".")}
        if item in groups:
            hit |= {n for b in BLOCKS if b.group == item for n in b.names}
        if not hit:
            close = nearest_name(item, list(names) + list(prefixes))
            hint = f" (did you mean '{close}'?)" if close else ""
            raise ValueError(f"unknown error source '{item}'{hint}")
        chosen |= hit
    return frozenset(chosen)
