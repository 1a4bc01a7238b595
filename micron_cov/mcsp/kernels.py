"""Compiled loop bodies of the MCSP (numba; docs/mcsp.md, "Speed").

The truth, fast and slow loops of :class:`micron_cov.mcsp.ensemble.TruthLoops` and
:class:`micron_cov.mcsp.navigator.SlowLoops`, written out in scalar arithmetic with every
product and sum in the numpy path's order (no fast-math, no reassociation): a trial's numbers
are those of the vectorised numpy path to round-off in the transcendental functions, and do
not depend on the other trials of the call. What every trial shares (the true frames, f^M,
the heights) is computed by :mod:`micron_cov.mcsp.compiled` in numpy, once per block, and
handed in; the loops over steps and trials are here. One signature (float64 arrays, int64
flags), compiled once and cached on disk (``cache=True``).

Importing this module does not import numba: :func:`load` does, when the kernels are first needed.
"""

from __future__ import annotations

import math

import numpy as np

from ..compile_cache import cached_jit

__all__ = ["load"]

_KERNELS = []  # names of the functions compiled by load(), callees first


def _kernel(func):
    # register a loop body for load(); until then it is plain Python (numba not imported)
    _KERNELS.append(func.__name__)
    return func


def load():
    """The compiled :func:`advance` and :func:`shared`: numba imported, the kernels compiled or
    loaded from its cache.

    Every registered function's module name is rebound to its ``njit(cache=True)`` dispatcher
    (:func:`micron_cov.compile_cache.cached_jit`), so the kernels call each other compiled; the
    first call in a fresh clone compiles them (once, then numba's cache serves every later process).

    Returns
    -------
    tuple of callable
        :func:`advance` and :func:`shared`, compiled.
    """
    names = globals()
    if isinstance(names["advance"], type(load)):
        for name in _KERNELS:
            names[name] = cached_jit(names[name])
    return names["advance"], names["shared"]


@_kernel
def _node_frames(t, rate, lat, lon, C_BL, f_B, C_MB, i, C_MI, C_LI, f_M, o, N, A):
    # compiled._frames of one state into row o: C_L^I = R_z(Ωt) C_L^E, C_M^I = C_L^I C_B^L C_M^B, f^M
    sl, cl, so, co = math.sin(lat[i]), math.cos(lat[i]), math.sin(lon[i]), math.cos(lon[i])
    c, s = math.cos(rate * t[i]), math.sin(rate * t[i])
    N[0, 0], N[1, 0], N[2, 0] = -sl * co, -sl * so, cl
    N[0, 1], N[1, 1], N[2, 1] = -so, co, 0.0
    N[0, 2], N[1, 2], N[2, 2] = -cl * co, -cl * so, -sl
    for q in range(3):  # batch.matmul's order: the products summed over k = 0, 1, 2
        C_LI[o, 0, q] = c * N[0, q] + -s * N[1, q] + 0.0 * N[2, q]
        C_LI[o, 1, q] = s * N[0, q] + c * N[1, q] + 0.0 * N[2, q]
        C_LI[o, 2, q] = 0.0 * N[0, q] + 0.0 * N[1, q] + 1.0 * N[2, q]
    for p in range(3):
        for q in range(3):
            A[p, q] = C_LI[o, p, 0] * C_BL[i, 0, q] + C_LI[o, p, 1] * C_BL[i, 1, q] + C_LI[o, p, 2] * C_BL[i, 2, q]
    for p in range(3):
        for q in range(3):
            C_MI[o, p, q] = A[p, 0] * C_MB[0, q] + A[p, 1] * C_MB[1, q] + A[p, 2] * C_MB[2, q]
        f_M[o, p] = C_MB[0, p] * f_B[i, 0] + C_MB[1, p] * f_B[i, 1] + C_MB[2, p] * f_B[i, 2]


@_kernel
def shared(t, rate, C_MB, nodes, left, on, frames, vectors, C_MI):
    """What every trial shares over n TLF steps, from the true states (compiled._shared).

    Parameters
    ----------
    t : ndarray, shape (n + 1,) [s]
        The nodes' times (``left``'s are those of the steps in ``on``).
    rate : float [rad/s]
        Ω.
    C_MB : ndarray, shape (3, 3)
        The mount.
    nodes, left : tuple of ndarray
        (latitude, longitude [rad], C_B^L, f^B [m/s²]) at the n + 1 nodes, and the left limits
        at the ends of the steps ``on``.
    on : ndarray of int64
        Steps whose end falls on a segment boundary.
    frames, vectors, C_MI : ndarray
        Outputs, as :func:`advance` takes them.
    """
    n = frames.shape[0]
    C_LI = np.empty((n + 1, 3, 3))
    f_M = np.empty((n + 1, 3))
    N, A = np.empty((3, 3)), np.empty((3, 3))
    for i in range(n + 1):
        _node_frames(t, rate, nodes[0], nodes[1], nodes[2], nodes[3], C_MB, i, C_MI, C_LI, f_M, i, N, A)
    C_MI_l, C_LI_l, f_l = C_MI[1:].copy(), C_LI[1:].copy(), f_M[1:].copy()
    t_l = np.empty(len(on))
    for r in range(len(on)):
        t_l[r] = t[on[r] + 1]
    for r in range(len(on)):
        _node_frames(t_l, rate, left[0], left[1], left[2], left[3], C_MB, r, C_MI_l, C_LI_l, f_l, on[r], N, A)
    for j in range(n):
        for p in range(3):
            for q in range(3):
                frames[j, 0, p, q] = C_MI[j, p, q] + C_MI_l[j, p, q]
                frames[j, 1, p, q], frames[j, 2, p, q] = C_MI[j, p, q], C_MI_l[j, p, q]
                frames[j, 3, p, q], frames[j, 4, p, q] = C_LI[j, p, q], C_LI_l[j, p, q]
            r_ = C_MI[j, p, 0] * f_M[j, 0] + C_MI[j, p, 1] * f_M[j, 1] + C_MI[j, p, 2] * f_M[j, 2]
            l_ = C_MI_l[j, p, 0] * f_l[j, 0] + C_MI_l[j, p, 1] * f_l[j, 1] + C_MI_l[j, p, 2] * f_l[j, 2]
            vectors[j, 0, p], vectors[j, 1, p] = r_ + l_, f_M[j, p] + f_l[j, p]
    C_MI[n] = C_MI_l[n - 1]  # attitude is continuous: the node values (the last one a left limit)


@_kernel
def _cross(a0, a1, a2, b0, b1, b2):
    # rotations.cross: out_i = a_j b_k − a_k b_j
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@_kernel
def _rodrigues(a2):
    # rotations.rodrigues_coefficients of one squared angle
    if a2 < 1e-8:
        return 1.0 - a2 / 6.0 + a2 * a2 / 120.0, 0.5 - a2 / 24.0 + a2 * a2 / 720.0
    a = math.sqrt(a2)
    return math.sin(a) / a, (1.0 - math.cos(a)) / (a * a)


@_kernel
def _rotate(t0, t1, t2, x0, x1, x2):
    # rotations.rotate / rotate_through: x + s θ×x + c θ×(θ×x)
    s, c = _rodrigues(t0 * t0 + t1 * t1 + t2 * t2)
    u0, u1, u2 = _cross(t0, t1, t2, x0, x1, x2)
    w0, w1, w2 = _cross(t0, t1, t2, u0, u1, u2)
    return s * u0 + x0 + c * w0, s * u1 + x1 + c * w1, s * u2 + x2 + c * w2


@_kernel
def _turn_position(C, t0, t1, t2, out):
    # navigator.SlowLoops._turn_position: out = C rotation_matrix(θ); out may be C (row p of out is
    # row p of C times the rotation)
    a2 = t0 * t0 + t1 * t1 + t2 * t2
    s, c = _rodrigues(a2)
    d = 1.0 - c * a2
    r00, r01, r02 = c * (t0 * t0) + d, c * (t0 * t1) - s * t2, c * (t0 * t2) + s * t1
    r10, r11, r12 = c * (t1 * t0) + s * t2, c * (t1 * t1) + d, c * (t1 * t2) - s * t0
    r20, r21, r22 = c * (t2 * t0) - s * t1, c * (t2 * t1) + s * t0, c * (t2 * t2) + d
    for p in range(3):
        c0, c1, c2 = C[p, 0], C[p, 1], C[p, 2]
        out[p, 0] = c0 * r00 + c1 * r10 + c2 * r20
        out[p, 1] = c0 * r01 + c1 * r11 + c2 * r21
        out[p, 2] = c0 * r02 + c1 * r12 + c2 * r22


@_kernel
def _rates(C, h, v, earth, out):
    # navigator.SlowLoops.rates of one computer: out rows w_ie, w_en, and out[2, 2] = g
    rate, a, e2, flat, f, m, k, g0 = earth[0], earth[1], earth[2], earth[3], earth[4], earth[5], earth[6], earth[7]
    lat = math.asin(min(max(-C[2, 2], -1.0), 1.0))
    lon = math.atan2(-C[1, 2], -C[0, 2])
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    for j in range(3):
        out[0, j] = rate * C[2, j]
    vE0 = C[0, 0] * v[0] + C[0, 1] * v[1] + C[0, 2] * v[2]
    vE1 = C[1, 0] * v[0] + C[1, 1] * v[1] + C[1, 2] * v[2]
    vE2 = C[2, 0] * v[0] + C[2, 1] * v[1] + C[2, 2] * v[2]
    v_n = -sl * co * vE0 - sl * so * vE1 + cl * vE2
    v_e = -so * vE0 + co * vE1
    if flat == 0.0:
        r_n, r_e = a, a
    else:
        w2 = 1.0 - e2 * (sl * sl)
        r_e = a / math.sqrt(w2)
        r_n = r_e * (1.0 - e2) / w2
    rho_n, rho_e = v_e / (r_e + h), -v_n / (r_n + h)
    p0 = -rho_n * sl * co - rho_e * so
    p1 = -rho_n * sl * so + rho_e * co
    p2 = rho_n * cl
    for j in range(3):
        out[1, j] = C[0, j] * p0 + C[1, j] * p1 + C[2, j] * p2
    out[1, 2] = -out[0, 2]
    if flat == 0.0:
        r = a / (a + h)
        g = g0 * (r * r)
    else:
        s2 = sl * sl
        on_surface = g0 * (1.0 + k * s2) / math.sqrt(1.0 - e2 * s2)
        r = h / a
        g = on_surface * (1.0 - 2.0 * (1.0 + f + m - 2.0 * f * s2) * h / a + 3.0 * (r * r))
    out[2, 0], out[2, 1], out[2, 2] = 0.0, 0.0, g


@_kernel
def _resolve(S, dv0, dv1, dv2):
    # navigator.SlowLoops.resolve: C_S^N Δv^S through the non-orthogonal basis (Cramer)
    a0, a1, a2 = S[0, 0], S[0, 1], S[0, 2]
    b0, b1, b2 = S[1, 0], S[1, 1], S[1, 2]
    c0, c1, c2 = _cross(a0, a1, a2, b0, b1, b2)
    bc0, bc1, bc2 = _cross(b0, b1, b2, c0, c1, c2)
    ca0, ca1, ca2 = _cross(c0, c1, c2, a0, a1, a2)
    det = a0 * bc0 + a1 * bc1 + a2 * bc2
    return (
        (dv0 * bc0 + dv1 * ca0 + dv2 * c0) / det,
        (dv0 * bc1 + dv1 * ca1 + dv2 * c1) / det,
        (dv0 * bc2 + dv1 * ca2 + dv2 * c2) / det,
    )


@_kernel
def _turn_spin_axes(S, r, f0, f1, f2, P_g, dt, out):
    # navigator.SlowLoops._turn_spin_axes: rotate(−(ω_ie + ω_en + P_g f) dt, S)
    t0 = -(r[0, 0] + r[1, 0] + P_g * f0) * dt
    t1 = -(r[0, 1] + r[1, 1] + P_g * f1) * dt
    t2 = -(r[0, 2] + r[1, 2] + P_g * f2) * dt
    for i in range(2):
        out[i, 0], out[i, 1], out[i, 2] = _rotate(t0, t1, t2, S[i, 0], S[i, 1], S[i, 2])


@_kernel
def _acceleration(r, v, e, k2, out):
    # navigator.SlowLoops._acceleration: g − (2ω_ie + ω_en) × v, k2 e on the vertical
    c0, c1, c2 = _cross(2.0 * r[0, 0] + r[1, 0], 2.0 * r[0, 1] + r[1, 1], 2.0 * r[0, 2] + r[1, 2], v[0], v[1], v[2])
    out[0], out[1], out[2] = r[2, 0] - c0, r[2, 1] - c1, r[2, 2] - c2 + k2 * e


@_kernel
def _slow_step(C, h, v, S, dv, alt0, alt1, target, prm, earth, work):
    """One SLF step of one computer (navigator.SlowLoops.step, for one trial); C, v, S updated in
    place, h returned. ``work``: the scratch arrays, allocated once by :func:`advance` (a view
    taken here each step cost a tenth of the step)."""
    r0, rm, acc, S_mid, C_mid, vm = work
    H, k1, k2, P_g, k_c, kc_none, midpoint, float32 = prm[0], prm[1], prm[2], prm[3], prm[4], prm[5], prm[6], prm[7]
    _rates(C, h, v, earth, r0)
    e0 = h - alt0
    if midpoint == 0.0:  # integration: euler
        f0, f1, f2 = _resolve(S, dv[0], dv[1], dv[2])
        _turn_spin_axes(S, r0, f0 / H, f1 / H, f2 / H, P_g, H, S_mid)
        _copy23(S_mid, S)
        h_new = h + H * (-v[2] - k1 * e0)
        _acceleration(r0, v, e0, k2, acc)
        for j in range(3):
            v[j] = v[j] + (f0, f1, f2)[j] + H * acc[j]
        _turn_position(C, H * r0[1, 0], H * r0[1, 1], H * r0[1, 2], C)
        h = h_new
    else:
        g0, g1, g2 = _resolve(S, dv[0], dv[1], dv[2])
        _turn_spin_axes(S, r0, g0 / H, g1 / H, g2 / H, P_g, 0.5 * H, S_mid)
        f0, f1, f2 = _resolve(S_mid, dv[0], dv[1], dv[2])
        _acceleration(r0, v, e0, k2, acc)
        for j in range(3):
            vm[j] = v[j] + 0.5 * ((f0, f1, f2)[j] + H * acc[j])
        h_mid = h + 0.5 * H * (-v[2] - k1 * e0)
        _turn_position(C, 0.5 * H * r0[1, 0], 0.5 * H * r0[1, 1], 0.5 * H * r0[1, 2], C_mid)
        e_mid = h_mid - 0.5 * (alt0 + alt1)
        _rates(C_mid, h_mid, vm, earth, rm)
        _turn_spin_axes(S, rm, f0 / H, f1 / H, f2 / H, P_g, H, S_mid)
        _copy23(S_mid, S)
        _acceleration(rm, vm, e_mid, k2, acc)
        for j in range(3):
            v[j] = v[j] + (f0, f1, f2)[j] + H * acc[j]
        h = h + H * (-vm[2] - k1 * e_mid)
        _turn_position(C, H * rm[1, 0], H * rm[1, 1], H * rm[1, 2], C)
    _redundant_axis(S, target, k_c, kc_none)
    if float32 != 0.0:
        for p in range(3):
            v[p] = np.float64(np.float32(v[p]))
            for q in range(3):
                C[p, q] = np.float64(np.float32(C[p, q]))
        for p in range(2):
            for q in range(3):
                S[p, q] = np.float64(np.float32(S[p, q]))
        h = np.float64(np.float32(h))
    return h


@_kernel
def _copy23(a, b):
    # b[:2] = a[:2] element by element (a slice assignment makes views)
    for p in range(2):
        for q in range(3):
            b[p, q] = a[p, q]


@_kernel
def _redundant_axis(S, target, k_c, kc_none):
    # navigator.SlowLoops.redundant_axis of one computer
    d = S[0, 0] * S[1, 0] + S[0, 1] * S[1, 1] + S[0, 2] * S[1, 2]
    if kc_none != 0.0:
        w0, w1, w2 = S[1, 0] - d * S[0, 0], S[1, 1] - d * S[0, 1], S[1, 2] - d * S[0, 2]
        n = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        w0, w1, w2 = w0 / n, w1 / n, w2 / n
        q = math.sqrt(1.0 - target * target)
        S[1, 0], S[1, 1], S[1, 2] = target * S[0, 0] + q * w0, target * S[0, 1] + q * w1, target * S[0, 2] + q * w2
    else:
        k = k_c / (1.0 - d * d)
        g = (k / (1.0 + k)) * (target - d)
        s0, s1, s2 = S[1, 0] + g * S[0, 0], S[1, 1] + g * S[0, 1], S[1, 2] + g * S[0, 2]
        n = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        S[1, 0], S[1, 1], S[1, 2] = s0 / n, s1 / n, s2 / n


@_kernel
def _readouts(C_MI, node, gamma, aro, resolution, out):
    # TruthLoops.run: γc = (C_I^M γ^I)(1 + δC), quantized; out (2, 3)
    for i in range(2):
        for p in range(3):
            x = C_MI[node, 0, p] * gamma[i, 0] + C_MI[node, 1, p] * gamma[i, 1] + C_MI[node, 2, p] * gamma[i, 2]
            x = x * (1.0 + aro[i, p])
            if resolution != 0.0:
                x = resolution * np.rint(x / resolution)
            out[i, p] = x


@_kernel
def advance(frames, vectors, C_MI, heights, prm, earth, trial, noise, rows, state, nav, slots, record):
    """Fly T trials over one block of m SLF steps (the truth, fast and slow loops).

    Parameters
    ----------
    frames : ndarray, shape (n, 5, 3, 3)
        Per TLF step j: C_M^I(t_j) + C_M^I(t_{j+1}), C_M^I(t_j), C_M^I(t_{j+1}), C_L^I(t_j),
        C_L^I(t_{j+1}) (left limits at the step's end).
    vectors : ndarray, shape (n, 2, 3)
        Per TLF step: C_M^I f^M summed over the step's ends, and f^M(t_j) + f^M(t_{j+1}).
    C_MI : ndarray, shape (n + 1, 3, 3)
        C_M^I at the TLF nodes.
    heights : ndarray, shape (m + 1,) [m]
        True altitude at the SLF nodes.
    prm : ndarray, shape (15,)
        H, k1, k2, P_g, k_c, (k_c is None), midpoint, float32, h_T, TLF per FLF, FLF per SLF,
        average, pulse, resolution, m (flags as 0.0 / 1.0).
    earth : ndarray, shape (8,)
        Ω, a, e², f, f, m, k, g0 of the computer's earth model (:func:`micron_cov.mcsp.compiled.earth_constants`).
    trial : ndarray, shape (T, 8, 3)
        Per trial: bias drift 1, 2; −(P_g + δP_g) (column 0); 2 ∇_b; K; δC_1, δC_2;
        altimeter bias (column 0).
    noise : ndarray, shape (T, R + 1, n or 0, 3)
        Per TLF step, the streams drawn (``rows``) and a row of zeros; an empty third axis: none.
    rows : ndarray of int64, shape (7,)
        The row of ``noise`` of the driving noise of ∇_r and ε_r, the rate walk's increment, the
        driving noise of ε_bi and ∇_bi, the white rate [rad/s] and the white Δv [m/s].
    state : ndarray, shape (T, 12, 3)
        Truth state carried across blocks: γ_1, γ_2 (I), ∇_r, ε_r, ε_w, pulse residual; rows 6,
        7: the Markov factors e^(−β h) of ∇_r and ε_r; rows 8, 9: ε_bi, ∇_bi; rows 10, 11: their
        factors. Updated in place.
    nav : ndarray, shape (T, 7, 3)
        Computer state: C_N^E (rows 0–2), v (3), S_N1, S_N2 (4, 5), h (row 6, column 0). Updated.
    slots : ndarray of int64, shape (m + 1,)
        Row of ``record`` for each SLF node of the block (−1: not recorded).
    record : ndarray, shape (T, rows, 2, 7, 3)
        Computer state (as ``nav``) and true γ^I (rows 0, 1 of the second half) at recorded nodes.
    """
    T = trial.shape[0]
    h_T, k, f = prm[8], int(prm[9]), int(prm[10])
    average, pulse, resolution, m, float32 = prm[11], prm[12], prm[13], int(prm[14]), prm[7]
    half = 0.5 * h_T
    noisy = noise.shape[2] > 0
    drawn = np.zeros(7, np.bool_)  # the streams drawn: noise rows other than the last (zeros)
    for r in range(7):
        drawn[r] = noisy and rows[r] != noise.shape[1] - 1
    r_state = np.array([2, 3, 4, 8, 9])  # state rows of ∇_r, ε_r, ε_w, ε_bi, ∇_bi (the order of rows) …
    r_factor = np.array([6, 7, 0, 10, 11])  # … and of their factors e^(−β h) (ε_w: none)
    live = np.zeros(5, np.int64)  # a trial's processes that move: drawn, or off zero (a zero one stays zero)
    work = (np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3), np.zeros((2, 3)), np.zeros((3, 3)), np.zeros(3))
    start_ro, end_ro = np.empty((2, 3)), np.empty((2, 3))
    dv_M, dv_slow, dv_S = np.empty(3), np.empty(3), np.empty(3)
    com, th, ar, dr, el, aend = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for t in range(T):
        g, residual = state[t, 0:2], state[t, 5]
        C, v, S = nav[t, 0:3], nav[t, 3], nav[t, 4:6]
        h = nav[t, 6, 0]
        mu, alt = trial[t, 2, 0], trial[t, 7, 0]
        nlive = 0
        for r in range(5):
            if (
                drawn[r]
                or state[t, r_state[r], 0] != 0.0
                or state[t, r_state[r], 1] != 0.0
                or state[t, r_state[r], 2] != 0.0
            ):
                live[nlive] = r
                nlive += 1
        aro = trial[t, 5:7]
        _readouts(C_MI, 0, g, aro, resolution, start_ro)
        j = 0
        for i in range(m):
            for q in range(f):
                for jj in range(k):
                    for p in range(3):  # the Markov processes at the step's start and end (rows 2, 3, 4, 8, 9)
                        ar[p] = state[t, 2, p] + state[t, 9, p]
                        dr[p] = (state[t, 3, p] + state[t, 4, p]) + state[t, 8, p]
                        for q_ in range(nlive):  # x ← a x (+ its noise where the stream is drawn)
                            r = live[q_]
                            x = state[t, r_state[r], p]
                            if r != 2:
                                x = state[t, r_factor[r], p] * x
                            if drawn[r]:
                                x = x + noise[t, rows[r], j, p]
                            state[t, r_state[r], p] = x
                        el[p] = (state[t, 3, p] + state[t, 4, p]) + state[t, 8, p]
                        aend[p] = state[t, 2, p] + state[t, 9, p]
                    for p in range(3):  # common to both rotors: −(P_g + δP_g) C_M^I f^M + C_L^I ε_r
                        c = mu * vectors[j, 0, p]
                        c = c + (frames[j, 3, p, 0] * dr[0] + frames[j, 3, p, 1] * dr[1] + frames[j, 3, p, 2] * dr[2])
                        com[p] = c + (
                            frames[j, 4, p, 0] * el[0] + frames[j, 4, p, 1] * el[1] + frames[j, 4, p, 2] * el[2]
                        )
                    for r in range(2):  # θ = h/2 (w(t_j) + w(t_{j+1})), the rotor turned by it
                        b0, b1, b2 = trial[t, r, 0], trial[t, r, 1], trial[t, r, 2]
                        for p in range(3):
                            x = (
                                frames[j, 0, p, 0] * b0 + frames[j, 0, p, 1] * b1 + frames[j, 0, p, 2] * b2 + com[p]
                            ) * half
                            if drawn[5]:
                                w0, w1, w2 = noise[t, rows[5], j, 0], noise[t, rows[5], j, 1], noise[t, rows[5], j, 2]
                                rr = frames[j, 1, p, 0] * w0 + frames[j, 1, p, 1] * w1 + frames[j, 1, p, 2] * w2
                                ll = frames[j, 2, p, 0] * w0 + frames[j, 2, p, 1] * w1 + frames[j, 2, p, 2] * w2
                                x = x + half * (rr + ll)
                            th[p] = x
                        state[t, r, 0], state[t, r, 1], state[t, r, 2] = _rotate(
                            th[0], th[1], th[2], state[t, r, 0], state[t, r, 1], state[t, r, 2]
                        )
                    for p in range(3):  # the accelerometers' Δv^M of the step, summed in order
                        fs = vectors[j, 1, p]
                        x = (fs + trial[t, 3, p] + trial[t, 4, p] * fs + (ar[p] + aend[p])) * half
                        if drawn[6]:
                            x = x + noise[t, rows[6], j, p]
                        dv_M[p] = x if jj == 0 else dv_M[p] + x
                    j += 1
                if pulse != 0.0:  # the pulse counters, read at each FLF node
                    for p in range(3):
                        x = residual[p] + dv_M[p]
                        c = pulse * math.floor(x / pulse)
                        dv_M[p] = c
                        residual[p] = x - c
                _readouts(C_MI, j, g, aro, resolution, end_ro)
                _project(start_ro, end_ro, dv_M, average, dv_S)
                for p in range(3):  # the slow loop's sum, in the computer's word
                    if float32 != 0.0:
                        term = np.float32(dv_S[p])
                        dv_slow[p] = term if q == 0 else np.float64(np.float32(np.float32(dv_slow[p]) + term))
                    else:
                        dv_slow[p] = dv_S[p] if q == 0 else dv_slow[p] + dv_S[p]
                _copy23(end_ro, start_ro)
            target = end_ro[0, 0] * end_ro[1, 0] + end_ro[0, 1] * end_ro[1, 1] + end_ro[0, 2] * end_ro[1, 2]
            h = _slow_step(C, h, v, S, dv_slow, heights[i] + alt, heights[i + 1] + alt, target, prm, earth, work)
            row = slots[i + 1]
            if row >= 0:
                record[t, row, 0, 0:3] = C
                record[t, row, 0, 3] = v
                record[t, row, 0, 4:6] = S
                record[t, row, 0, 6, 0] = h
                record[t, row, 1, 0:2] = g
        nav[t, 6, 0] = h


@_kernel
def _project(start, end, dv, average, out):
    # ensemble._project: Δv^M on the mean of the ends' γc1, γc2, γc1×γc2 (or on the start's)
    s2 = _cross(start[0, 0], start[0, 1], start[0, 2], start[1, 0], start[1, 1], start[1, 2])
    e2 = _cross(end[0, 0], end[0, 1], end[0, 2], end[1, 0], end[1, 1], end[1, 2])
    for i in range(3):
        if i < 2:
            u0, u1, u2 = start[i, 0], start[i, 1], start[i, 2]
            w0, w1, w2 = end[i, 0], end[i, 1], end[i, 2]
        else:
            u0, u1, u2 = s2
            w0, w1, w2 = e2
        if average != 0.0:
            u0, u1, u2 = (u0 + w0) * 0.5, (u1 + w1) * 0.5, (u2 + w2) * 0.5
        out[i] = u0 * dv[0] + u1 * dv[1] + u2 * dv[2]
