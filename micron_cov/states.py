"""State tables: every state of every model, its index, name and display unit.

This is the one place where a state is defined. Models import the index
constants from here; result files take their column names and units from here.

The first nine states of every model are the navigation errors, in L (NED):

====  ========  =====================================  =======
 #    name      meaning                                 unit
====  ========  =====================================  =======
 0-2  psi_*     ψ, computer-to-platform misalignment    arcsec
 3-5  dv_*      velocity error                          kts
 6-8  dr_*      position error                          nm
====  ========  =====================================  =======

The MICRON 45-state layout (Table B-1, report numbering = index + 1) follows
in :data:`MICRON45_STATES`; the exact model's 35 states in
:data:`EXACT_STATES`.
"""

from __future__ import annotations

from dataclasses import dataclass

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

#: Default display units of the navigation errors (the report's figure units).
NAV_DEFAULT_UNITS = {"psi": "arcsec", "dv": "kts", "dr": "nm"}

NAV_STATES = (
    tuple(StateInfo(f"psi_{a}", f"misalignment ψ about {a}", "arcsec") for a in LEVEL_AXES)
    + tuple(StateInfo(f"dv_{a}", f"{a} velocity error", "kts") for a in LEVEL_AXES)
    + tuple(StateInfo(f"dr_{a}", f"{a} position error", "nm") for a in LEVEL_AXES)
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
#: that it adds to the random drift or bias instability on ε_r instead of taking its states.
RATE_WALK_STATES = tuple(
    StateInfo(f"drift_walk_{a}", f"rate random walk of the drift, ε_w{a} in L", "deg/hr") for a in LEVEL_AXES
)
N_RATE_WALK = len(RATE_WALK_STATES)


def nav_states(units=None):
    """Navigation state infos with chosen display units.

    Parameters
    ----------
    units : dict, optional
        ``{"psi": unit, "dv": unit, "dr": unit}``; missing keys take
        :data:`NAV_DEFAULT_UNITS`.

    Returns
    -------
    tuple of StateInfo
        The nine navigation states.
    """
    chosen = dict(NAV_DEFAULT_UNITS, **(units or {}))
    return tuple(StateInfo(s.name, s.description, chosen[s.name.split("_")[0]]) for s in NAV_STATES)
