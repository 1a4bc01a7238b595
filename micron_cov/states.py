"""State tables: every state of every model, its index, name and display unit.

This is the one place where a state is defined. Models import the index
constants from here; result files take their column names and units from here.

The first nine states of every model are the navigation errors, in L (NED):

====  ========  =====================================  ====================
 #    name      meaning                                 unit
====  ========  =====================================  ====================
 0-2  psi_*     ψ, computer-to-platform misalignment    arcsec
 3-5  dv_*      velocity error                          kts (dv_D: ft/s)
 6-8  dr_*      position error                          nm (dr_D: ft)
====  ========  =====================================  ====================

Display units are chosen per state (:func:`state_units`): a scenario's
``output.units`` and the ``--units`` option name a unit system (``report``,
``si``), a group (``psi``, ``dv``, ``dr``) or one state (``dr_D``).

The MICRON 45-state layout (Table B-1, report numbering = index + 1) follows
in :data:`MICRON45_STATES`; the exact model's 35 states in
:data:`EXACT_STATES`.
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import nearest_name
from .units import display_units, si_unit

__all__ = [
    "StateInfo",
    "NAV_STATES",
    "MICRON45_STATES",
    "EXACT_STATES",
    "PSI",
    "VEL",
    "POS",
    "NAV",
    "N_NAV",
    "NAV_DEFAULT_UNITS",
    "VERTICAL_DEFAULT_UNITS",
    "DISPLAY_CHOICES",
    "UNIT_SYSTEMS",
    "NAV_GROUPS",
    "state_units",
    "display_state_infos",
    "merge_unit_spec",
    "describe_units",
    "parse_unit_spec",
    "M45_ARO1",
    "M45_ARO2",
    "M45_ARO_CROSS",
    "M45_DPC",
    "M45_ACC_RANDOM",
    "M45_DRIFT_RANDOM",
    "M45_ALT",
    "M45_DRIFT_B1",
    "M45_DPG",
    "M45_ACC_BIAS",
    "M45_DCV",
    "SYM_PAIRS",
    "EX_DRIFT_B1",
    "EX_DRIFT_B2",
    "EX_ARO1",
    "EX_ARO2",
    "EX_DPG",
    "EX_ACC_BIAS",
    "EX_ACC_SF",
    "EX_ALT",
    "EX_ACC_RANDOM",
    "EX_DRIFT_RANDOM",
    "RATE_WALK_STATES",
    "N_RATE_WALK",
    "GYRO_BI_STATES",
    "ACC_BI_STATES_L",
    "ACC_BI_STATES_M",
]

LEVEL_AXES = ("N", "E", "D")
CASE_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class StateInfo:
    """One state of a model.

    Parameters
    ----------
    name : str
        Column name in result files (``psi_N``, ``dCNE_g1N_g2E`` …).
    description : str
        What the state is.
    unit : str
        Display unit (see :func:`micron_cov.units.display_factor`).
    """

    name: str
    description: str
    unit: str


# --- navigation errors (both models) ---------------------------------------
PSI = slice(0, 3)
VEL = slice(3, 6)
POS = slice(6, 9)
NAV = slice(0, 9)
N_NAV = 9

#: Default display units of each group of navigation errors (the report's figure units) ...
NAV_DEFAULT_UNITS = {"psi": "arcsec", "dv": "kts", "dr": "nm"}
#: ... but for the vertical channel, whose errors are feet where the horizontal ones are nautical
#: miles (0.0086 nm is 52 ft); the report tabulates vertical errors in ft and ft/s.
VERTICAL_DEFAULT_UNITS = {"dv_D": "ft/s", "dr_D": "ft"}
#: The navigation groups, in state order: ``psi`` (ψ), ``dv`` (δv), ``dr`` (δr).
NAV_GROUPS = ("psi", "dv", "dr")
#: Display units each group's states may take (``output.units`` and ``--units``), the default first.
DISPLAY_CHOICES = {
    "psi": ("arcsec", "arcmin", "rad", "mrad", "urad", "deg"),
    "dv": ("kts", "ft/s", "m/s"),
    "dr": ("nm", "ft", "m", "km"),
}
#: The named unit systems: ``report``, the defaults above (every other state as its model's table
#: gives it); ``si``, every state of every model in SI (rad, m/s, m, rad/s, m/s^2, - …).
UNIT_SYSTEMS = ("report", "si")


def _nav_default(name):
    return VERTICAL_DEFAULT_UNITS.get(name, NAV_DEFAULT_UNITS[name.split("_")[0]])


NAV_STATES = (
    tuple(StateInfo(f"psi_{a}", f"misalignment ψ about {a}", _nav_default(f"psi_{a}")) for a in LEVEL_AXES)
    + tuple(StateInfo(f"dv_{a}", f"{a} velocity error", _nav_default(f"dv_{a}")) for a in LEVEL_AXES)
    + tuple(StateInfo(f"dr_{a}", f"{a} position error", _nav_default(f"dr_{a}")) for a in LEVEL_AXES)
)

# --- the report's 45-state model (Table B-1) -------------------------------
M45_ARO1 = slice(9, 12)  # δC_1D γ1 (N, E, D)
M45_ARO2 = slice(12, 15)  # δC_2D γ2 (N, E, D)
M45_ARO_CROSS = slice(15, 24)  # δC_NE γ1 γ2ᵀ, row-major (NN, NE, ND, EN, …)
M45_DPC = slice(24, 30)  # δP_C γ1 γ1ᵀ, symmetric (NN, NE, ND, EE, ED, DD)
M45_ACC_RANDOM = slice(30, 33)  # ∇_r in L, Markov
M45_DRIFT_RANDOM = slice(33, 36)  # ε_r in L, Markov
M45_ALT = 36  # δh_R, altimeter bias (positive up)
M45_DRIFT_B1 = slice(37, 40)  # ε_B1 in L
M45_DPG = 40  # δP_g
M45_ACC_BIAS = slice(41, 44)  # ∇_b in L
M45_DCV = 44  # δC_v, "vertical" accelerometer scale factor

#: (row, column) of the six unique entries of a symmetric 3×3 product state.
SYM_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))

MICRON45_STATES = (
    NAV_STATES
    + tuple(StateInfo(f"dC1D_g1{a}", f"ARO: δC_1D γ1{a}", "mrad") for a in LEVEL_AXES)
    + tuple(StateInfo(f"dC2D_g2{a}", f"ARO: δC_2D γ2{a}", "mrad") for a in LEVEL_AXES)
    + tuple(
        StateInfo(f"dCNE_g1{a}_g2{b}", f"ARO cross term: δC_NE γ1{a} γ2{b}", "mrad")
        for a in LEVEL_AXES
        for b in LEVEL_AXES
    )
    + tuple(
        StateInfo(
            f"dPC_g1{LEVEL_AXES[i]}_g1{LEVEL_AXES[j]}",
            f"γ-dependent bias drift: δP_C γ1{LEVEL_AXES[i]} γ1{LEVEL_AXES[j]}",
            "deg/hr",
        )
        for i, j in SYM_PAIRS
    )
    + tuple(StateInfo(f"acc_random_{a}", f"random accelerometer error ∇_r{a} (Markov)", "ug") for a in LEVEL_AXES)
    + tuple(StateInfo(f"drift_random_{a}", f"random drift ε_r{a} (Markov)", "deg/hr") for a in LEVEL_AXES)
    + (StateInfo("alt_bias", "altimeter bias δh_R (positive up)", "ft"),)
    + tuple(StateInfo(f"drift_B1_{a}", f"case-fixed bias drift of MESG 1, ε_B1{a} in L", "deg/hr") for a in LEVEL_AXES)
    + (StateInfo("dPg", "axial mass-unbalance coefficient error δP_g", "deg/hr/g"),)
    + tuple(StateInfo(f"acc_bias_{a}", f"accelerometer bias ∇_b{a} in L", "ug") for a in LEVEL_AXES)
    + (StateInfo("dCv", "'vertical' accelerometer scale factor δC_v", "ppm"),)
)

# --- the exact model (docs/model.md §4) ------------------------------------------
EX_DRIFT_B1 = slice(9, 12)  # ε_B1 in M
EX_DRIFT_B2 = slice(12, 15)  # ε_B2 in M
EX_ARO1 = slice(15, 18)  # δC_1 in M (x, y, z)
EX_ARO2 = slice(18, 21)  # δC_2 in M
EX_DPG = 21  # δP_g
EX_ACC_BIAS = slice(22, 25)  # ∇_b in M
EX_ACC_SF = slice(25, 28)  # K = diag(k_x, k_y, k_z), M
EX_ALT = 28  # δh_R
EX_ACC_RANDOM = slice(29, 32)  # ∇_r in M, Markov
EX_DRIFT_RANDOM = slice(32, 35)  # ε_r in L, Markov

EXACT_STATES = (
    NAV_STATES
    + tuple(StateInfo(f"drift_B1_{a}", f"case-fixed bias drift of MESG 1 about case {a}", "deg/hr") for a in CASE_AXES)
    + tuple(StateInfo(f"drift_B2_{a}", f"case-fixed bias drift of MESG 2 about case {a}", "deg/hr") for a in CASE_AXES)
    + tuple(StateInfo(f"aro1_{a}", f"ARO scale factor of MESG 1, case {a}", "mrad") for a in CASE_AXES)
    + tuple(StateInfo(f"aro2_{a}", f"ARO scale factor of MESG 2, case {a}", "mrad") for a in CASE_AXES)
    + (StateInfo("dPg", "axial mass-unbalance coefficient error δP_g", "deg/hr/g"),)
    + tuple(StateInfo(f"acc_bias_{a}", f"accelerometer bias, case {a}", "ug") for a in CASE_AXES)
    + tuple(StateInfo(f"acc_sf_{a}", f"accelerometer scale factor, case {a}", "ppm") for a in CASE_AXES)
    + (StateInfo("alt_bias", "altimeter bias δh_R (positive up)", "ft"),)
    + tuple(StateInfo(f"acc_random_{a}", f"random accelerometer error, case {a} (Markov)", "ug") for a in CASE_AXES)
    + tuple(StateInfo(f"drift_random_{a}", f"random drift ε_r{a} in L (Markov)", "deg/hr") for a in LEVEL_AXES)
)

assert len(MICRON45_STATES) == 45 and len(EXACT_STATES) == 35

# --- the rate random walk's own states (both models, only when the scenario gives one) -----------
#: ε_w in L: the random walk of the drift rate (``errors.rate_random_walk``), ε̇_w = w. Appended
#: after a model's states (45 → 48, 35 → 38) only when the scenario gives a non-zero walk, so
#: that it adds to the random drift on ε_r (and a gyro bias instability on ε_bi) instead of taking its states.
RATE_WALK_STATES = tuple(
    StateInfo(f"drift_walk_{a}", f"rate random walk of the drift, ε_w{a} in L", "deg/hr") for a in LEVEL_AXES
)
N_RATE_WALK = len(RATE_WALK_STATES)

# --- the bias instabilities' own states (both models, only when the scenario gives one) ----------
#: ε_bi in L: the gyro bias instability's first-order Markov process (``errors.bias_instability.gyro``),
#: beside the random drift ε_r (it enters ψ̇ as ε_r does). Appended after the model's states
#: (and ε_w) only when the scenario gives a non-zero gyro bias instability.
GYRO_BI_STATES = tuple(
    StateInfo(f"drift_bi_{a}", f"gyro bias instability ε_bi{a} in L (Markov)", "deg/hr") for a in LEVEL_AXES
)
#: ∇_bi of the micron45 model, in L as its ∇_r (rule R1): the accelerometer bias instability's
#: Markov process (``errors.bias_instability.accelerometer``), beside ∇_r.
ACC_BI_STATES_L = tuple(
    StateInfo(f"acc_bi_{a}", f"accelerometer bias instability ∇_bi{a} in L (Markov)", "ug") for a in LEVEL_AXES
)
#: ∇_bi of the exact model, in M as its ∇_r.
ACC_BI_STATES_M = tuple(
    StateInfo(f"acc_bi_{a}", f"accelerometer bias instability, case {a} (Markov)", "ug") for a in CASE_AXES
)


NAV_NAMES = tuple(s.name for s in NAV_STATES)
#: Default display unit of every state of every model, by name (the two tables agree on shared names),
#: the states IMU noise appends included (their names are the same in both models).
_TABLE_UNITS = {
    s.name: s.unit
    for s in (*MICRON45_STATES, *EXACT_STATES, *RATE_WALK_STATES, *GYRO_BI_STATES, *ACC_BI_STATES_L, *ACC_BI_STATES_M)
}


def _group_states(group):
    return tuple(n for n in NAV_NAMES if n.split("_")[0] == group)


def _check_unit(key, unit):
    """``unit`` if ``key`` (a group or a state name) may be shown in it, else ValueError."""
    if key in DISPLAY_CHOICES or key in NAV_NAMES:
        choices = DISPLAY_CHOICES[key.split("_")[0]]
    else:  # another state: any display unit of the same SI unit as its table's
        si = si_unit(_TABLE_UNITS[key])
        choices = tuple(u for u in display_units() if _si_or_none(u) == si)
    if not isinstance(unit, str) or unit not in choices:
        raise ValueError(f"{key}: expected one of {', '.join(choices)}, got {unit!r}")
    return unit


def _si_or_none(unit):
    try:
        return si_unit(unit)
    except ValueError:
        return None


def state_units(units=None):
    """Display unit of every navigation state, and of any other state the choice names.

    Parameters
    ----------
    units : mapping of str to str, optional
        What a scenario's ``output.units`` holds: ``system`` (one of :data:`UNIT_SYSTEMS`,
        default ``report``), group keys (``psi``, ``dv``, ``dr``: the group's three states) and
        state keys (``dr_D``, or any state of a model's table). A system sets every state, then
        group keys, then state keys override it. A mapping this function returned gives itself back.

    Returns
    -------
    dict of str to str
        State name → display unit: the nine navigation states, in their order, then any other
        state that is not shown in its table's unit (under ``si``, every state of every model).

    Raises
    ------
    ValueError
        For an unknown system, key or unit (the message names the key).
    """
    units = dict(units or {})
    system = units.pop("system", "report")
    if system not in UNIT_SYSTEMS:
        raise ValueError(f"system: expected one of {', '.join(UNIT_SYSTEMS)}, got {system!r}")
    if system == "si":
        chosen = {n: si_unit(u) for n, u in _TABLE_UNITS.items()}
        chosen = {**{n: chosen[n] for n in NAV_NAMES}, **chosen}
    else:
        chosen = {s.name: s.unit for s in NAV_STATES}
    for key in sorted(units, key=lambda k: k not in DISPLAY_CHOICES):  # groups first
        if key not in DISPLAY_CHOICES and key not in _TABLE_UNITS:
            raise ValueError(f"unknown state or group {key!r}")
        unit = _check_unit(key, units[key])
        for name in _group_states(key) if key in DISPLAY_CHOICES else (key,):
            chosen[name] = unit
    return chosen


def display_state_infos(states, units=None):
    """``states`` with the display units :func:`state_units` gives for ``units``.

    Parameters
    ----------
    states : sequence of StateInfo
        A model's states (its table's units).
    units : mapping of str to str, optional
        As for :func:`state_units` (a scenario's ``output_units``).

    Returns
    -------
    tuple of StateInfo
        The same states; a state the mapping does not name keeps its table's unit.
    """
    chosen = state_units(units)
    return tuple(
        s if chosen.get(s.name, s.unit) == s.unit else StateInfo(s.name, s.description, chosen[s.name]) for s in states
    )


def nav_states(units=None):
    """Navigation state infos with chosen display units.

    Parameters
    ----------
    units : mapping of str to str, optional
        As for :func:`state_units`: ``{"dr": "m"}``, ``{"system": "si"}``, ``{"dr_D": "m"}`` or a
        scenario's ``output_units``; missing keys take the defaults (:data:`NAV_DEFAULT_UNITS`,
        :data:`VERTICAL_DEFAULT_UNITS`).

    Returns
    -------
    tuple of StateInfo
        The nine navigation states.
    """
    return display_state_infos(NAV_STATES, units)


def describe_units(units=None):
    """The display units of :func:`state_units` in a few words, for ``micron-cov check``.

    Parameters
    ----------
    units : mapping of str to str, optional
        As for :func:`state_units`.

    Returns
    -------
    str
        ``psi in arcsec, dv in kts (dv_D in ft/s), dr in nm (dr_D in ft)``, then the other states
        not shown in their table's unit (``other states in SI`` when every one of them is).
    """
    chosen = state_units(units)
    parts = []
    for group in NAV_GROUPS:
        names = _group_states(group)
        first = chosen[names[0]]
        odd = [f"{n} in {chosen[n]}" for n in names[1:] if chosen[n] != first]
        parts.append(f"{group} in {first}" + (f" ({', '.join(odd)})" if odd else ""))
    others = {n: u for n, u in chosen.items() if n not in NAV_NAMES and u != _TABLE_UNITS[n]}
    if others and all(u == si_unit(_TABLE_UNITS[n]) for n, u in others.items()):
        parts.append("other states in SI")
    elif others:
        parts.append(", ".join(f"{n} in {u}" for n, u in others.items()))
    return ", ".join(parts)


def merge_unit_spec(base, override):
    """A unit choice ``override`` laid over ``base`` (both as ``output.units`` holds them).

    Parameters
    ----------
    base : mapping of str to str
        The scenario's own choice.
    override : mapping of str to str
        The choice for one run (``--units``). With a ``system`` it replaces ``base``; otherwise its
        keys are added, and a group key drops ``base``'s keys of that group's states.

    Returns
    -------
    dict of str to str
        The choice of the run.
    """
    if "system" in override:
        return dict(override)
    groups = [g for g in override if g in DISPLAY_CHOICES]
    kept = {k: v for k, v in base.items() if not (k in NAV_NAMES and k.split("_")[0] in groups)}
    return {**kept, **override}


def parse_unit_spec(text):
    """The unit choice of a ``--units`` value.

    Parameters
    ----------
    text : str
        ``ITEM[,ITEM…]``, each item a system (``si``, ``report``) or ``KEY=UNIT`` with KEY a group
        (``psi``, ``dv``, ``dr``) or a navigation state (``dr_D``): ``si``, ``dr=m,dv=m/s``,
        ``si,dr_N=nm``. At most one system, each key once.

    Returns
    -------
    dict of str to str
        As ``output.units`` holds it (``{"system": "si", "dr_N": "nm"}``).

    Raises
    ------
    ValueError
        A one-line message naming the item at fault.
    """
    keys = (*DISPLAY_CHOICES, *NAV_NAMES)
    spec = {}
    items = [item.strip() for item in str(text).split(",")]
    if not any(items):
        raise ValueError(f"expected a unit system ({' or '.join(UNIT_SYSTEMS)}) or KEY=UNIT items, got {text!r}")
    for item in items:
        key, sep, unit = (part.strip() for part in item.partition("="))
        if not sep:
            if key.lower() not in UNIT_SYSTEMS:
                close = nearest_name(key, (*UNIT_SYSTEMS, *keys))
                hint = f" (did you mean '{close}'?)" if close else ""
                raise ValueError(
                    f"expected a unit system ({' or '.join(UNIT_SYSTEMS)}) or KEY=UNIT, got {item!r}{hint}"
                )
            key, unit = "system", key.lower()
        elif key not in keys:
            close = nearest_name(key, keys)
            hint = f" (did you mean '{close}'?)" if close else ""
            raise ValueError(
                f"unknown group or state {key!r} in {item!r}: expected psi, dv, dr or a state such as dr_D{hint}"
            )
        if key in spec:
            raise ValueError(f"{'a unit system' if key == 'system' else key} given twice in {text!r}")
        if key != "system":
            _check_unit(key, unit)
        spec[key] = unit
    return spec
