"""The linear error model against the nonlinear navigator: the numbers of docs/mechanization.md.

Run from the repository root::

    PYTHONPATH=. python benchmarks/mechanization.py

Prints (as Markdown), for the 12-h laboratory site (latitude 33.835°, C_ML of Eq. 3.3-8
orthonormalised, τ = 100 s, ξ = 0.7) and the error cases of
:func:`micron_cov.validation.mechanization.reference_cases`:

* per case and block (ψ, δv, δr): the linear model's peak, the largest nonlinear − linear
  residual, residual / peak, and the halving ratio (4 = second order), at Ω = 0 and with
  earth rate on (plumb-line earth, exact comparison);
* the same with earth rate on and a true point-mass earth (first-order residual of the
  neglected Ω²R/g terms);
* the miss of three deliberately wrong linear models;
* the RK4 floor (2-s against 1-s step) and the run times.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import numpy as np
import single_thread  # noqa: F401  (one BLAS thread; before numpy)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from conftest import make_scenario  # noqa: E402

from micron_cov.frames import transport_matrix  # noqa: E402
from micron_cov.models.micron45 import Micron45  # noqa: E402
from micron_cov.rotations import skew  # noqa: E402
from micron_cov.scenario.spec import Constants  # noqa: E402
from micron_cov.units import ARCSEC  # noqa: E402
from micron_cov.validation.mechanization import (  # noqa: E402
    DRIFT_CORRELATION_TIME,
    agreement,
    linear_errors,
    navigate,
    reference_cases,
)

TIMES = np.arange(0.0, 12 * 3600.0 + 1.0, 60.0)
UNITS = (("ψ", ARCSEC, "arcsec"), ("δv", 1.0, "m/s"), ("δr", 1.0, "m"))
FLOOR = 1e-7


def fmt(x):
    return "0" if x == 0 else f"{x:.3g}"


def table(a, title):
    """Markdown table of an Agreement."""
    print(f"\n### {title}\n")
    head = (
        ["case"]
        + [f"{b} peak / residual [{u}]" for b, _, u in UNITS]
        + [f"{b} rel" for b, _, _ in UNITS]
        + [f"{b} ratio" for b, _, _ in UNITS]
    )
    print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
    for i, name in enumerate(a.names):
        cells = [name]
        cells += [f"{fmt(a.peak[i, j] / f)} / {fmt(a.residual[i, j] / f)}" for j, (_, f, _) in enumerate(UNITS)]
        cells += ["—" if not a.peak[i, j] > 0 else f"{a.relative[i, j]:.1e}" for j in range(3)]
        cells += [f"{a.ratio[i, j]:.3f}" if a.relative[i, j] > FLOOR else "(floor)" for j in range(3)]
        print("| " + " | ".join(cells) + " |")
    sig = a.relative > FLOOR
    print(
        f"\nhalving ratio over the {sig.sum()} case-blocks above {FLOOR:g} of their peak: "
        f"{a.ratio[sig].min():.3f} … {a.ratio[sig].max():.3f}"
    )


def size_line(a, sc):
    """Largest residual in units of peak × s, s = max(ψ, δr/R) the errors' dimensionless size."""
    size = np.maximum(a.peak[:, 0], a.peak[:, 2] / sc.constants.earth_radius)
    with np.errstate(invalid="ignore"):
        print(
            f"largest residual / (peak × s), s = max(ψ peak, δr peak / R): {np.nanmax(a.relative / size[:, None]):.2f}"
        )


def slip_line(a, sc):
    """Point-mass earth: δv residual against the Schuler phase slip of the centrifugal gradient."""
    c = sc.constants
    eps = c.earth_rate**2 * c.earth_radius / c.gravity
    slip = (1 + np.sin(sc.latitude) ** 2) * eps * c.schuler_frequency * TIMES[-1] / 4
    rows = [a.names.index(k) for k in ("acc_N", "acc_E", "tilt_N", "tilt_E", "vel_E", "pos_N")]
    print(
        f"ε = Ω²R/g = {eps:.3e}; predicted Schuler phase slip (1 + sin²φ) ε ω_s t / 4 at 12 h = {slip:.4f}; "
        f"measured δv residual / peak for acc_N, acc_E, tilt_N, tilt_E, vel_E, pos_N: "
        + ", ".join(f"{a.relative[i, 1]:.4f}" for i in rows)
    )


class Altered:
    """micron45 with F edited (a deliberately wrong linear model)."""

    time_invariant = True

    def __init__(self, sc, edit):
        taus = {**sc.correlation_times, "random_drift": np.full(3, DRIFT_CORRELATION_TIME)}
        self.base, self.edit, self.sc = Micron45(dataclasses.replace(sc, correlation_times=taus)), edit, sc

    def dynamics(self, C, t=0.0):
        f = self.base.dynamics(C, t)
        self.edit(f, self.sc)
        return f

    def initial_map(self, C, t):
        return self.base.initial_map(C, t)

    def markov_map(self, C):
        return self.base.markov_map(C)


def flip_omega_d(f, sc):
    a = transport_matrix(-sc.latitude, sc.constants.earth_rate)
    f[0:3, 0:3], f[3:6, 3:6] = a, 2 * a


def flip_psi_cross_f(f, sc):
    f[3:6, 0:3] = -skew([0.0, 0.0, -sc.constants.gravity])


def drop_vertical_gradient(f, sc):
    f[5, 8] -= 2 * sc.constants.gravity / sc.constants.earth_radius


def mirrors(sc, a):
    print("\n### Deliberately wrong linear models (Ω on): largest δr miss [m]\n")
    print("| wrong model | case | δr peak | residual, right model | miss, wrong model |\n|---|---|---|---|---|")
    cases = reference_cases(sc.C_ML)
    for label, edit, case in (
        ("Ω_D sign flipped (A and 2A)", flip_omega_d, "pos_N"),
        ("+ψ×f instead of −ψ×f", flip_psi_cross_f, "tilt_E"),
        ("δg_D = 0 instead of 2ω_s² δr_D", drop_vertical_gradient, "alt"),
    ):
        i = a.names.index(case)
        wrong = linear_errors(sc, [cases[case]], TIMES, model=Altered(sc, edit))[0]
        miss = np.max(np.abs(a.nonlinear[i][:, 6:9] - wrong[:, 6:9]))
        print(f"| {label} | {case} | {fmt(a.peak[i, 2])} | {fmt(a.residual[i, 2])} | {fmt(miss)} |")


def step_floor():
    sc = make_scenario(constants=Constants(earth_rate=0.0))
    cs = reference_cases(sc.C_ML)
    names = ("alt", "pos_D", "vel_D", "tilt_E", "drift_E")
    times = np.arange(0.0, 2 * 3600.0 + 1.0, 60.0)
    coarse = navigate(sc, [cs[k] for k in names], times, step=2.0)
    fine = navigate(sc, [cs[k] for k in names], times, step=1.0)
    rel = np.max(np.abs(coarse - fine)[:, :, 3:9], axis=(1, 2)) / np.max(np.abs(fine[:, :, 3:9]), axis=(1, 2))
    print("\n### RK4 floor: |δv, δr (2-s step) − (1-s step)| / peak over 2 h, Ω = 0\n")
    print(" ".join(f"{k} {r:.1e};" for k, r in zip(names, rel)))


def main():
    timings = {}
    runs = {}
    for label, kw in (
        ("Ω = 0, plumb-line earth (exact comparison)", {"constants": Constants(earth_rate=0.0)}),
        ("Ω on, plumb-line earth (exact comparison)", {}),
        ("Ω on, point-mass earth (centripetal terms the linear model neglects)", {}),
    ):
        sc = make_scenario(**kw)
        t0 = time.perf_counter()
        grav = "point_mass" if "point-mass" in label else "plumb"
        a = agreement(sc, reference_cases(sc.C_ML), TIMES, gravity=grav)
        timings[label] = time.perf_counter() - t0
        runs[label] = (sc, a)
        table(a, f"{label}: 12 h at latitude 33.835°, RK4 step 2 s")
        (slip_line if grav == "point_mass" else size_line)(a, sc)
    sc, a = runs["Ω on, plumb-line earth (exact comparison)"]
    t0 = time.perf_counter()
    ex = linear_errors(sc, [reference_cases(sc.C_ML)["mixed"]], TIMES, model="exact")[0]
    i = a.names.index("mixed")
    print(
        f"\nexact model (harmonic Φ) vs micron45, mixed case: largest |difference| / peak "
        f"{np.max(np.abs(ex - a.linear[i]) / np.repeat(a.peak[i], 3)):.1e} "
        f"({time.perf_counter() - t0:.2f} s)"
    )
    mirrors(sc, a)
    step_floor()
    print("\n### Run times (nonlinear batch of 28 runs, 21 600 RK4 steps, plus the linear response)\n")
    for label, t in timings.items():
        print(f"- {label}: {t:.2f} s")


if __name__ == "__main__":
    main()
