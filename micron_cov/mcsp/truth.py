"""Truth loop and fast loop of the MCSP (docs/mcsp.md, "Truth loop", "Fast loop").

Truth loop (TLF, step h_T). The motion's ``state(t)`` gives the true position, velocity,
attitude C_B^L, f^B at every TLF node. The case attitude in inertial space is
``C_M^I = C_E^I(t) C_L^E(φ, λ) C_B^L C_M^B`` (I = E at t = 0, ``C_E^I = R_z(Ωt)``). The two
rotor spin axes γ_i^I are inertially fixed except for their residual drift::

    γ̇_i^I = w_i × γ_i^I,   w_i = C_M^I (ε_Bi^M − (P_g + δP_g) f^M) + C_L^I ε_r^L

integrated per TLF step as an exact rotation by ``θ = h_T (w(t_j) + w(t_{j+1}⁻))/2`` (second
order). The ARO readouts are ``γc_i^M = (I + diag(δC_i)) C_I^M γ_i^I`` (Eq. 3.3-2, not
renormalised). The accelerometers measure ``f̃^M = f^M + ∇_b + ∇_r + K f^M``.

Fast loop (FLF, step h_F = r_TF h_T). Each FLF interval's accelerometer increment
``Δv^M = Σ h_T (f̃^M(t_j) + f̃^M(t_{j+1}⁻))/2`` (trapezoid over the TLF samples) is projected
on the S frame of the readouts, ``Δv^S = ½(Γc(t_k) + Γc(t_{k+1})) Δv^M`` with
``Γc = [γc1; γc2; γc1×γc2]`` (Eq. 3.2-6); the slow loop receives their sum over its
interval. With a :class:`~micron_cov.mcsp.implementation.Mechanization` the increments are
counted in pulses, the readouts quantized and the projection may take the start's readouts
alone (docs/mcsp.md, "Implementation choices"). Rates and specific force may jump at a segment boundary: a step that ends on one
takes the left limit (``state`` 1e-9 s earlier).

The loops themselves fly in :mod:`micron_cov.mcsp.loops` (:class:`~micron_cov.mcsp.loops.TruthLoops`,
a trial axis first, one trial or many) and, on compiled kernels, :mod:`micron_cov.mcsp.kernels`;
this module keeps the frame they share, C_E^I.
"""

from __future__ import annotations

import numpy as np

__all__ = ["earth_to_inertial"]


def earth_to_inertial(angle):
    """C_E^I = R_z(Ωt) for earth angles Ωt.

    Parameters
    ----------
    angle : ndarray, shape (n,) [rad]
        Ωt.

    Returns
    -------
    ndarray, shape (n, 3, 3)
        Earth-to-inertial rotations (I = E at t = 0).
    """
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(np.shape(angle) + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1], out[..., 2, 2] = c, -s, s, c, 1.0
    return out
