"""A stenosis: a two-end node whose total pressure drops by the Young-Tsai law.

Between the ends 1 (upstream) and 2 (downstream) of two vessels, with the flow
Q = q_1 through it (q_e is the flow out of vessel e into the node, in each end's
outward orientation, as in junctions.py), the element asks for

    q_1 + q_2 = 0                                   (no volume is stored)
    H_1 - H_2 = R_v Q + R_t |Q| Q + L dQ/dt         (Young & Tsai 1973)

with H = P + rho u^2 / 2 (so that R_v = R_t = 0 is exactly the junction's conjunction)
and the coefficients of the unobstructed vessel (A0, r0 = sqrt(A0/pi), D0 = 2 r0) and
the stenosis (length L_s, throat area A_s):

    R_v = K_v mu / (2 pi r0^3),          K_v = 32 (L_s / D0) (A0 / A_s)^2 by default,
    R_t = K_t rho / (2 A0^2) (A0 / A_s - 1)^2,   K_t = 1.52 by default.

and the inertance of the flow through it, L = K_u rho L_s / A0 (K_u = 1.2 by default;
0 makes the element quasi-steady).  Like a junction, it is solved by Newton on the two ends' areas with the
outgoing invariants w_1, w_2 fixed, the 2 x 2 Jacobian solved exactly: the solver core's
solve_stenosis (native/core/stenosis.c).  The coefficients are the core's too
(native/core/layout_rows.c); this module calls them.
"""
from __future__ import annotations


import numpy as np

from . import core
KT_DEFAULT = 1.52
KU_DEFAULT = 1.2  # Young and Tsai's inertance coefficient


def young_tsai_coefficients(A0, A_s, length, mu, rho, Kv=None, Kt=KT_DEFAULT):
    """(R_v [Pa s m^-3], R_t [Pa s^2 m^-6]) of the Young-Tsai drop R_v Q + R_t |Q| Q: the
    core's hemo_young_tsai_coefficients (native/core/layout_rows.c)."""
    return core.young_tsai_coefficients(A0, A_s, length, mu, rho, Kv, Kt)


def young_tsai_inertance(A0, length, rho, Ku=KU_DEFAULT):
    """L [Pa s^2 m^-3] of the drop's unsteady part L dQ/dt: K_u rho L_s / A0 (the core's
    hemo_young_tsai_inertance)."""
    return core.young_tsai_inertance(A0, length, rho, Ku)


def young_tsai_drop(Q, Rv, Rt):
    """The pressure drop [Pa] at flow Q [m^3/s] (numpy; for callers outside the kernel)."""
    return Rv * np.asarray(Q) + Rt * np.abs(Q) * np.asarray(Q)
