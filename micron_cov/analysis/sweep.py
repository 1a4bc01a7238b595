"""Sensitivity sweeps: vary scenario keys, run every point, tabulate the chosen errors.

A sweep edits the parsed scenario document (``Scenario.document``, plain
Python objects) and re-validates every point through the scenario loader, so
a swept value is checked exactly as if it had been written in the file.

``--set`` syntax (:func:`parse_set`)::

    KEY=V1,V2,...          a list:   site.latitude="0 deg,30 deg,60 deg"
    KEY=START:STOP:N       a range:  site.latitude="0 deg:80 deg:9"  (N points, ends included)

``KEY`` is a dotted document path (``site.latitude``, ``time.duration``,
``attitude.euler.heading``, ``errors.mesg1.bias_drift``, ``instruments``); a
triad key sets all three axes, ``KEY[i]`` one axis. Several ``--set`` give the
cartesian product.

A sweep of ``simulation.*`` keys (:data:`SIMULATION_KEYS`: loop rates, the navigation
computer's implementation, the start) flies every point through the direct simulation
(:func:`micron_cov.mcsp.study.simulated_point`) instead of ``propagate``: the mechanization-error
study of docs/mcsp.md.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import sources as src
from ..dataframes import label as frame_label
from ..dataframes import pandas_module
from ..errors import MicronCovError, nearest_name, shorten
from ..frames import nearest_rotation
from ..mcsp.study import simulated_point
from ..scenario.loader import scenario_from_dict
from ..scenario.yaml_safe import check_path, read_yaml
from ..units import display_factor
from .propagate import propagate

__all__ = [
    "SweepError",
    "Setting",
    "SweepPoint",
    "parse_set",
    "apply_setting",
    "sweep_points",
    "sweep_size",
    "run_sweep",
    "SWEEP_KEYS",
    "SIMULATION_KEYS",
    "is_simulation_sweep",
]


class SweepError(MicronCovError, ValueError):
    """A ``--set`` option is malformed or names an unknown key."""


def _error_keys():
    keys = {}
    for b in src.BLOCKS:
        if b.noise:  # the IMU-noise keys hold their level directly
            keys[f"errors.{b.key}"] = b.size
        elif b.markov:
            keys[f"errors.{b.key}.sigma"] = b.size
            keys[f"errors.{b.key}.correlation_time"] = b.size if b.key == "random_drift" else 1
        else:
            keys[f"errors.{b.key}"] = b.size
    keys["errors.mass_unbalance.coefficient"] = 1
    return keys


#: Keys a sweep may set, and how many entries each holds (3: a triad or vector).
SWEEP_KEYS = dict(
    {
        "name": 1,
        "model": 1,
        "instruments": 1,
        "site.latitude": 1,
        "constants.earth_radius": 1,
        "constants.gravity": 1,
        "constants.earth_rate": 1,
        "attitude.euler.roll": 1,
        "attitude.euler.pitch": 1,
        "attitude.euler.heading": 1,
        "rsa.gamma1": 3,
        "rsa.gamma2": 3,
        "time.duration": 1,
        "time.step": 1,
        "vertical_channel.tau": 1,
        "vertical_channel.zeta": 1,
        # the alignment a run starts from (errors.initial: from_alignment, docs/alignment.md)
        "alignment.duration": 1,
        "alignment.zero_velocity.sigma": 3,
        "alignment.zero_velocity.every": 1,
        "alignment.heading.sigma": 1,
        "alignment.heading.every": 1,
    },
    **_error_keys(),
)

#: ``simulation.*`` keys a sweep may set (each one entry); a sweep of any of them runs ``simulate``.
SIMULATION_KEYS = {
    "simulation.tlf": 1,
    "simulation.flf": 1,
    "simulation.slf": 1,
    "simulation.start": 1,
    "simulation.mechanization.integration": 1,
    "simulation.mechanization.projection": 1,
    "simulation.mechanization.arithmetic": 1,
    "simulation.quantization.accelerometer": 1,
    "simulation.quantization.readout": 1,
}

#: Every key ``--set`` takes.
_ALL_KEYS = {**SWEEP_KEYS, **SIMULATION_KEYS}


def is_simulation_sweep(settings):
    """Whether a sweep sets a ``simulation.*`` key (its points then run the direct simulation).

    Parameters
    ----------
    settings : sequence of Setting
        The ``--set`` options.

    Returns
    -------
    bool
        True if any key is one of :data:`SIMULATION_KEYS`.
    """
    return any(s.key in SIMULATION_KEYS for s in settings)


#: Most points one ``START:STOP:N`` range may hold (a product of ranges is bounded by the pre-flight check).
MAX_RANGE_POINTS = 100_000

_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)(?:\[(\d+)\])?$")
_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")


@dataclass(frozen=True)
class Setting:
    """One ``--set``: a key, an optional axis, its values.

    Parameters
    ----------
    key : str
        Dotted document path.
    index : int or None
        Axis of a triad (0, 1, 2), or None for all axes.
    values : tuple
        Document values (strings with units, or numbers for unitless keys).
    """

    key: str
    index: int | None
    values: tuple

    @property
    def label(self):
        """``key`` or ``key[i]``, as the user wrote it."""
        return self.key if self.index is None else f"{self.key}[{self.index}]"


@dataclass
class SweepPoint:
    """One point of a sweep and its outcome.

    Parameters
    ----------
    values : dict
        ``{label: value}`` of the swept keys at this point (document values).
    outputs : dict
        ``{state: RMS [SI]}`` of the chosen states, empty if the point failed.
    error : str or None
        One-line message of the failure.
    result : object
        The propagation :class:`~micron_cov.analysis.propagate.Result` when kept.
    units : dict
        Display unit of each output state.
    """

    values: dict
    outputs: dict = field(default_factory=dict)
    error: str | None = None
    result: object = None
    units: dict = field(default_factory=dict)


def _document_value(text):
    """A number for unitless text (``0.7``), else the stripped string (``"30 deg"``)."""
    text = text.strip()
    try:
        number = float(text)
    except ValueError:
        return text
    return int(number) if re.fullmatch(r"[-+]?\d+", text) else number


def _range_values(text, option):
    """``START:STOP:N`` → N strings with the unit of START (STOP's unit, if any, must match)."""
    parts = text.split(":")
    if len(parts) != 3:
        raise SweepError(f"{option}: a range is START:STOP:N, got {text!r}")
    a, b, n = (p.strip() for p in parts)
    ma, mb = _QUANTITY.match(a), _QUANTITY.match(b)
    if not ma or not mb:
        raise SweepError(f"{option}: range ends must be numbers with a unit, got {a!r} and {b!r}")
    unit_a, unit_b = ma.group(2), mb.group(2)
    if unit_b and unit_a != unit_b:
        raise SweepError(f"{option}: both ends of a range take the same unit, got {unit_a!r} and {unit_b!r}")
    if not re.fullmatch(r"\d+", n) or int(n) < 1:
        raise SweepError(f"{option}: the number of points N must be a positive integer, got {shorten(repr(n))}")
    if len(n) > 12 or int(n) > MAX_RANGE_POINTS:
        raise SweepError(f"{option}: expected at most {MAX_RANGE_POINTS} points in a range, got {shorten(n)}")
    start, stop = float(ma.group(1)), float(mb.group(1))
    if not (np.isfinite(start) and np.isfinite(stop)):
        raise SweepError(f"{option}: range ends must be finite numbers, got {shorten(a)!r} and {shorten(b)!r}")
    points = np.linspace(start, stop, int(n))
    return tuple(_document_value(f"{x:.12g} {unit_a}".strip()) for x in points)


def parse_set(text):
    """Parse one ``--set KEY=VALUES`` option.

    Parameters
    ----------
    text : str
        ``KEY=V1,V2,…`` or ``KEY=START:STOP:N`` (see the module docstring).

    Returns
    -------
    Setting
        The key, axis and values.

    Raises
    ------
    SweepError
        If the syntax is wrong or the key is not a sweepable scenario key.
    """
    option = f"--set {shorten(text)}"
    if "=" not in text:
        raise SweepError(f'{option}: expected KEY=VALUES (e.g. site.latitude="0 deg,30 deg")')
    key_text, value_text = (s.strip() for s in text.split("=", 1))
    match = _KEY.match(key_text)
    if not match:
        raise SweepError(f"{option}: {shorten(key_text)!r} is not a dotted key such as errors.mesg1.bias_drift[0]")
    key, index = match.group(1), match.group(2)
    if key not in _ALL_KEYS:
        close = nearest_name(key, list(_ALL_KEYS))
        hint = f" (did you mean '{close}'?)" if close else ""
        raise SweepError(f"--set: unknown scenario key '{shorten(key)}'{hint}")
    size = _ALL_KEYS[key]
    if index is not None and not 0 <= int(index) < size or (index is not None and size == 1):
        raise SweepError(f"--set: {key} has {size} entr{'y' if size == 1 else 'ies'}; index [{index}] is out of range")
    if not value_text:
        raise SweepError(f"{option}: no values after '='")
    if ":" in value_text and key != "instruments":
        values = _range_values(value_text, option)
    else:
        values = tuple(_document_value(v) for v in value_text.split(","))
        if any(v == "" for v in values):
            raise SweepError(f"{option}: empty value in the list")
    return Setting(key, None if index is None else int(index), values)


def _dcm_to_euler(c):
    """3-2-1 angles [rad] of a case-to-level DCM (inverse of :func:`micron_cov.frames.euler_to_dcm`)."""
    c = np.asarray(c, float)
    return (
        float(np.arctan2(c[2, 1], c[2, 2])),
        float(-np.arcsin(np.clip(c[2, 0], -1.0, 1.0))),
        float(np.arctan2(c[1, 0], c[0, 0])),
    )


def _euler_section(attitude):
    """The attitude section as ``{"euler": {roll, pitch, heading}}``, converting a C_ML once."""
    if "euler" in attitude:
        return dict(attitude)
    if "C_ML" not in attitude:
        return {"euler": {"roll": "0 deg", "pitch": "0 deg", "heading": "0 deg"}}

    angles = np.degrees(_dcm_to_euler(nearest_rotation(attitude["C_ML"])))
    return {"euler": {k: f"{a:.12g} deg" for k, a in zip(("roll", "pitch", "heading"), angles)}}


def _instrument_path(value, base_dir):
    """An instrument file path: as given if it exists, else relative to the scenario's directory."""
    path = Path(check_path(str(value), "--set instruments"))
    for candidate in (path, Path(base_dir or ".") / path):
        if candidate.exists():
            return str(candidate.absolute())
    return str(value)


def _leaf_keys(tree, prefix=()):
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _leaf_keys(v, prefix + (k,))
    else:
        yield prefix


def _apply_instrument(document, value, base_dir):
    """Point ``instruments`` at one file: its errors replace the scenario's for the keys it gives."""
    path = _instrument_path(value, base_dir)
    instrument = read_yaml(path, "instruments") or {}  # the scenario loader's limits, and no FIFOs
    errors = document.get("errors") or {}
    for leaf in _leaf_keys((instrument.get("errors") or {}) if isinstance(instrument, dict) else {}):
        node = errors
        for k in leaf[:-1]:
            node = node.get(k) if isinstance(node, dict) else None
        if isinstance(node, dict):
            node.pop(leaf[-1], None)
    document["errors"] = errors
    document["instruments"] = path


def apply_setting(document, setting, value, base_dir=None):
    """Set one swept value in a scenario document (in place).

    Parameters
    ----------
    document : dict
        Parsed scenario document (modified).
    setting : Setting
        What to set.
    value : str or float
        The document value (``"30 deg"``, ``0.7``).
    base_dir : path-like, optional
        Directory of the scenario file (for relative ``instruments`` paths).

    Raises
    ------
    ScenarioError
        If the instrument file cannot be read.
    """
    key = setting.key
    if key == "instruments":
        _apply_instrument(document, value, base_dir)
        return
    parts = key.split(".")
    if parts[0] == "attitude":
        document["attitude"] = _euler_section(document.get("attitude") or {})
    node = document
    for part in parts[:-1]:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    leaf, size = parts[-1], _ALL_KEYS[key]
    if setting.index is None:
        node[leaf] = [value] * size if size == 3 else value
        return
    old = node.get(leaf)
    if isinstance(old, (list, tuple)) and len(old) == size:
        entries = list(old)
    else:
        zero = _zero_like(value)
        entries = [old if old is not None else zero] * size
    entries[setting.index] = value
    node[leaf] = entries


def _zero_like(value):
    """Zero in the unit of ``value`` (``"0 deg/hr"``), or 0 for a number."""
    if isinstance(value, str):
        m = _QUANTITY.match(value)
        return f"0 {m.group(2)}".strip() if m else value
    return 0


def sweep_points(settings):
    """The cartesian product of the settings' values.

    Parameters
    ----------
    settings : sequence of Setting
        One per ``--set`` (each key at most once).

    Returns
    -------
    list of tuple
        One tuple of values per point, in the order of ``settings``.

    Raises
    ------
    SweepError
        If a key is set twice.
    """
    _require_distinct(settings)
    return list(itertools.product(*(s.values for s in settings)))


def _require_distinct(settings):
    """Refuse a key set twice (its points would overwrite each other's values)."""
    labels = [s.label for s in settings]
    for label in labels:
        if labels.count(label) > 1:
            raise SweepError(f"--set: {label} is given more than once")


def sweep_size(settings):
    """Number of points of a sweep, without listing them.

    Parameters
    ----------
    settings : sequence of Setting
        One per ``--set`` (each key at most once).

    Returns
    -------
    int
        The product of the settings' value counts.

    Raises
    ------
    SweepError
        If a key is set twice.
    """
    _require_distinct(settings)
    return math.prod(len(s.values) for s in settings)


def run_sweep(
    document,
    settings,
    outputs,
    *,
    at="end",
    base_dir=None,
    source=None,
    loader=None,
    model=None,
    keep_results=False,
    progress=None,
    simulate=False,
    trials=1,
    seed=0,
):
    """Run every point of a sweep; a failing point is reported and the others go on.

    Parameters
    ----------
    document : dict
        Parsed scenario document (``Scenario.document``); not modified.
    settings : sequence of Setting
        The swept keys.
    outputs : sequence of str
        State names to tabulate (``dr_N``, ``psi_D`` …).
    at : {"end", "peak"}
        Terminal RMS or peak RMS over the run.
    base_dir : path-like, optional
        Directory of the scenario file.
    source : str, optional
        Label of the scenario file.
    loader : callable, optional
        ``loader(document, base_dir=…, source=…)`` → Scenario; default
        :func:`micron_cov.scenario.loader.scenario_from_dict`.
    model : str, optional
        Model override.
    keep_results : bool
        Keep each point's full :class:`~micron_cov.analysis.propagate.Result`.
    progress : callable, optional
        Called with no argument after each point.
    simulate : bool
        Fly every point through the direct simulation (:func:`micron_cov.mcsp.study.simulated_point`)
        instead of ``propagate``: each output is the |error| of one trial (or the RMS of
        ``trials``), at the end or its peak over the run.
    trials : int
        Trials per simulated point (1: one deterministic trial).
    seed : int
        Seed of the simulated points' error draws (as ``micron-cov simulate --seed``).

    Returns
    -------
    SweepResult
        A list of :class:`SweepPoint`, one per point, in cartesian-product order (with
        :meth:`SweepResult.to_dataframe`).
    """
    if at not in ("end", "peak"):
        raise SweepError(f"--at: expected 'end' or 'peak', got {at!r}")
    if loader is None:
        loader = scenario_from_dict
    points = []
    for values in sweep_points(settings):
        point = SweepPoint({s.label: v for s, v in zip(settings, values)})
        try:
            doc = copy.deepcopy(document)
            for s, v in zip(settings, values):
                apply_setting(doc, s, v, base_dir)
            scenario = loader(doc, base_dir=base_dir, source=source)
            result = simulated_point(scenario, trials, seed) if simulate else propagate(scenario, model=model)
            rms = result.rms[-1] if at == "end" else result.rms.max(axis=0)
            for name in outputs:
                if name not in result.names:
                    raise SweepError(f"--output-state: unknown state '{name}' of model {result.model}")
                point.outputs[name] = float(rms[result.index(name)])
                point.units[name] = result.states[result.index(name)].unit
            point.result = result if keep_results else None
        except SweepError:
            raise
        except (MicronCovError, NotImplementedError, ValueError, ArithmeticError) as exc:
            point.error = " ".join(str(exc).split()) or type(exc).__name__
            point.outputs = {}
        points.append(point)
        if progress is not None:
            progress()
    return SweepResult(points)


__all__ += ["SweepResult"]


class SweepResult(list):
    """The points of a sweep (a list of :class:`SweepPoint`, as :func:`run_sweep` returns it).

    Parameters
    ----------
    points : iterable of SweepPoint
        The points, in cartesian-product order.
    """

    def __init__(self, points=()):
        super().__init__(points)

    def to_dataframe(self, display=True):
        """One row per point (as ``sweep.csv``): the swept values, the outputs and the error.

        Parameters
        ----------
        display : bool
            Output columns ``STATE [UNIT]`` in display units (True) or SI with bare names.

        Returns
        -------
        pandas.DataFrame
            Indexed by ``point`` (0, 1 …); a column per swept key (``site.latitude``,
            ``errors.mesg1.bias_drift[0]``) holding the document value as written
            (``"30 deg"``), a column per output state (NaN where the point failed), and
            ``error`` (None where the point ran, else its one-line message).
        """
        pd = pandas_module("SweepResult.to_dataframe()")
        keys = list(dict.fromkeys(k for p in self for k in p.values))
        units = {}
        for p in self:
            for name, unit in p.units.items():
                units.setdefault(name, unit)
        data = {k: [p.values.get(k) for p in self] for k in keys}
        for name, unit in units.items():
            f = display_factor(unit) if display else 1.0
            data[frame_label(name, unit, display)] = [
                p.outputs[name] / f if name in p.outputs else np.nan for p in self
            ]
        data["error"] = [p.error for p in self]
        return pd.DataFrame(data, index=pd.RangeIndex(len(self), name="point"))
