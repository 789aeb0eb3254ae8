"""The physics of 1D blood flow in (A, Q): tube laws, wave speed, Riemann invariants.

The solver core (native/core/tube_law.h) evaluates the tube law point by point inside
the time loop; hemo_fmu.core calls those same functions from Python.  This module holds
what the Python side computes itself: the wall formulas of the profiles and the tube law on
numpy arrays for the steady mean state and the recorded fields.  The laws' parameters
and the friction coefficient (what the layout's rows hold) are the core's
(native/core/layout_rows.c, hemo_layout.h): ``law_parameters`` and
``friction_coefficient`` call them.

Units are SI throughout: A [m^2], Q [m^3/s], P [Pa], beta [Pa/m], rho [kg/m^3].

Tube laws.  The three laws a vessel can have (``law = "elastic" | "olufsen" | "power"``)
are one family with an exponent m and a stiffness G [Pa m^(-2m)]::

    P = p0 + (G / (2m)) (A^m - A0^m)  =  p0 + (rho c0^2 / m) ((A/A0)^m - 1)
    c^2 = (A/rho) dP/dA = G A^m / (2 rho)          (so c = c0 (A/A0)^(m/2))

with p0 = P_ext + P_d the pressure at which A = A0 (the review's benchmark reference
state (P_d, A_d) folded in: A0 is then A_d and beta the benchmark's beta/A_d):

* elastic (the review's law): m = 1/2, G = beta, so P = p0 + beta (sqrt(A) - sqrt(A0))
  and c0^2 = beta sqrt(A0) / (2 rho);
* olufsen (Olufsen's empirical stiffness, as svOneDSolver's): m = -1/2,
  P = p0 + (4/3) (Eh/r0) (1 - sqrt(A0/A)), Eh/r0 = k1 exp(k2 r0) + k3, so
  c0^2 = (2/3) (Eh/r0) / rho and G = (4/3) (Eh/r0) sqrt(A0);
* power (Nektar++'s "Power" law for veins): c0 from beta as for the elastic law and
  m = b/2 = rho c0^2 / (p0 - P_collapse), so that P -> P_collapse as A -> 0: the vessel
  runs below its reference area down towards the collapse pressure.

For the whole family, with the exponent written out once:

* Riemann invariants W = u +- (2/m) c, exact (the integral of c/A dA);
* their inverse c = m (W1 - W2) / 4, A = (2 rho c^2 / G)^(1/m);
* the pressure part of the momentum flux (1/rho) int_0^A a dP/da da = G A^(m+1) / (2 rho (m+1)).

The elastic law's exponent m = 1/2 takes square roots instead of a power, so the
elastic law costs what it did before the family; the arrays carry G where the
elastic law has beta and A0^m where it has sqrt(A0).
"""
from __future__ import annotations

import math

import numpy as np

from . import core
from .units import MMHG  # noqa: F401  (the unit constants live in units.py)

#: Exponent m of the elastic law (P linear in sqrt(A)).
ELASTIC_M = 0.5
#: Exponent m of Olufsen's law (P linear in 1/sqrt(A)).
OLUFSEN_M = -0.5
TUBE_LAWS = ("elastic", "olufsen", "power")
#: Olufsen's stiffness constants in SI: k1 = 2e7 g/(cm s^2) = 2e6 Pa, k2 = -22.53 1/cm =
#: -2253 1/m, k3 = 8.65e5 g/(cm s^2) = 8.65e4 Pa (Olufsen et al. 2000, svOneDSolver's defaults).
OLUFSEN_K1, OLUFSEN_K2, OLUFSEN_K3 = 2.0e6, -2253.0, 8.65e4
#: Nektar++'s default collapse pressure of its power law: -10 mmHg [Pa].
POWER_P_COLLAPSE = -10.0 * MMHG


# ---- the tube law on numpy arrays (per-cell rows, steady states, recorded fields); m may
# differ between the entries (vessels of different laws)
def area_powers(A, m):
    """area_power on arrays: A^m, square roots where m = +-1/2."""
    A = np.asarray(A, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(m == 0.5, np.sqrt(A), np.where(m == -0.5, 1.0 / np.sqrt(A), A ** m))


def pressures(A, G, A0m, p0, m):
    """pressure on arrays [Pa]."""
    return p0 + G / (2.0 * m) * (area_powers(A, m) - A0m)


def areas_from_powers(s, m):
    """A from s = A^m on arrays (NaN where s <= 0: no area has that pressure)."""
    s = np.asarray(s, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        A = np.where(m == 0.5, s * s, np.where(m == -0.5, 1.0 / (s * s), s ** (1.0 / m)))
    return np.where(s > 0.0, A, np.nan)


def areas_from_pressures(P, G, A0m, p0, m):
    """area_from_pressure on arrays [m^2] (NaN where the law has no area for P)."""
    return areas_from_powers(A0m + (2.0 * m) * (P - p0) / G, m)


def areas_shifted(A, dP, G, m):
    """The areas whose pressure is higher by dP: A^m moves by 2m dP / G (the law is linear
    in A^m)."""
    return areas_from_powers(area_powers(A, m) + (2.0 * m) * dP / G, m)


def wave_speeds_squared(A, G, m, rho):
    """c^2 = G A^m / (2 rho) on arrays [m^2/s^2]."""
    return G * area_powers(A, m) / (2.0 * rho)


def olufsen_stiffness(r0, k1=OLUFSEN_K1, k2=OLUFSEN_K2, k3=OLUFSEN_K3):
    """Olufsen's empirical wall stiffness Eh/r0 = k1 exp(k2 r0) + k3 [Pa] (r0 [m]), on arrays
    like r0: the core's hemo_olufsen_stiffness, the one the olufsen law's rows take."""
    r0 = np.asarray(r0, dtype=float)
    return np.array([core.olufsen_stiffness(x, k1, k2, k3) for x in r0.ravel()],
                    dtype=float).reshape(r0.shape)


def law_parameters(law, A0, beta, rho, p0=0.0, k1=OLUFSEN_K1, k2=OLUFSEN_K2, k3=OLUFSEN_K3,
                   P_collapse=POWER_P_COLLAPSE):
    """(m, G, A0^m, c0) of a tube law at rest areas A0 [m^2] (numpy arrays like A0 and beta
    broadcast together): the core's hemo_law_parameters (native/core/layout_rows.c), the
    one implementation of the formulas above that the layout's rows are filled with.

    ``beta`` [Pa/m] is the elastic stiffness (elastic and power laws; unused by olufsen),
    k1, k2, k3 Olufsen's constants, P_collapse [Pa] the power law's collapse pressure."""
    if law not in TUBE_LAWS:
        raise ValueError(f"unknown tube law {law!r}: use one of {', '.join(TUBE_LAWS)}")
    A0 = np.asarray(A0, dtype=float)
    beta = np.zeros(()) if beta is None else np.asarray(beta, dtype=float)
    A0, beta = np.broadcast_arrays(A0, beta)
    out = core.law_parameters(TUBE_LAWS.index(law), A0.ravel(), beta.ravel(), rho, p0, k1, k2,
                              k3, P_collapse)
    return tuple(x.reshape(A0.shape) for x in out)


def characteristic_impedance(A0, beta, rho):
    """rho c0 / A0 [Pa s m^-3]: the resistance that absorbs an incident wave (c0 from beta:
    the elastic and power laws' rest wave speed, and an olufsen vessel's beta is the elastic
    one of its rest wave speed; c0 the elastic law's of law_parameters)."""
    c0 = float(law_parameters("elastic", A0, beta, rho)[3])
    return rho * c0 / A0


def beta_from_wall(E, h, A0, nu=0.5):
    """beta = sqrt(pi) h E / (A0 (1 - nu^2)) [Pa/m] (review, constitutive equation)."""
    return math.sqrt(math.pi) * h * E / (A0 * (1.0 - nu * nu))


def gamma_from_wall_viscosity(phi, h):
    """Kelvin-Voigt wall coefficient Gamma = (2/3) sqrt(pi) phi h [Pa s m] from the wall
    viscosity phi [Pa s] and thickness h [m] (Alastruey et al. 2011)."""
    return 2.0 / 3.0 * math.sqrt(math.pi) * phi * h


def friction_coefficient(gamma, mu, rho):
    """K_R = 2 pi (gamma + 2) mu / rho [m^2/s] for the profile gamma (8 pi mu / rho at gamma = 2):
    the core's hemo_friction_coefficient."""
    return core.friction_coefficient(gamma, mu, rho)
