"""The physics of 1D blood flow in (A, Q): tube law, wave speed, Riemann invariants.

Every equation of the method reference lives here exactly once, as a small
numba-compiled function that the time-step kernel, the ports and the junctions
all call (numba inlines them), and that plain Python code can call too.

Units are SI throughout: A [m^2], Q [m^3/s], P [Pa], beta [Pa/m], rho [kg/m^3].

Tube law (review eq. "constitutive pressure", with the optional reference
state of the review's benchmark (pressure P_d at area A_d) folded into the offset ``p0``)::

    P = p0 + beta * (sqrt(A) - sqrt(A0)),     p0 = P_ext + P_d

With a reference state (P_d, A_d), A0 is A_d and beta is the benchmark's
beta/A_d; with P_d = 0 this is the review's law.
"""
from __future__ import annotations

import math

import numba

from .units import MMHG  # noqa: F401  (the unit constants live in units.py)


@numba.njit(cache=True, inline="always")
def pressure(A, beta, sqrt_A0, p0):
    """Transmural tube law P(A) [Pa]."""
    return p0 + beta * (math.sqrt(A) - sqrt_A0)


@numba.njit(cache=True, inline="always")
def area_from_pressure(P, beta, sqrt_A0, p0):
    """Inverse tube law A(P) [m^2]; returns a non-positive value when P collapses the vessel."""
    s = sqrt_A0 + (P - p0) / beta
    if s <= 0.0:
        return -1.0
    return s * s


@numba.njit(cache=True, inline="always")
def wave_speed(A, beta, rho):
    """Moens-Korteweg celerity c = sqrt(beta sqrt(A) / (2 rho)) [m/s]."""
    return math.sqrt(beta * math.sqrt(A) / (2.0 * rho))


@numba.njit(cache=True, inline="always")
def area_from_invariants(w_out, w_in, beta, rho):
    """Exact inverse of the invariants for the area (the review prints it 4 times too large: its
    earlier form with 1024 is the right one).

    With W1 = u + 4c and W2 = u - 4c, 4c = (W1 - W2)/2 and c = k A^(1/4),
    k = sqrt(beta/(2 rho)), so A = (W1 - W2)^4 / 1024 * (rho/beta)^2.
    ``w_out - w_in`` plays the role of W1 - W2 (both in one orientation).
    """
    d = w_out - w_in
    r = rho / beta
    return d * d * d * d / 1024.0 * r * r


def characteristic_impedance(A0, beta, rho):
    """rho c0 / A0 [Pa s m^-3]: the resistance that absorbs an incident wave."""
    return rho * math.sqrt(beta * math.sqrt(A0) / (2.0 * rho)) / A0


def beta_from_wall(E, h, A0, nu=0.5):
    """beta = sqrt(pi) h E / (A0 (1 - nu^2)) [Pa/m] (review, constitutive equation)."""
    return math.sqrt(math.pi) * h * E / (A0 * (1.0 - nu * nu))


def gamma_from_wall_viscosity(phi, h):
    """Kelvin-Voigt wall coefficient Gamma = (2/3) sqrt(pi) phi h [Pa s m] from the wall
    viscosity phi [Pa s] and thickness h [m] (Alastruey et al. 2011)."""
    return 2.0 / 3.0 * math.sqrt(math.pi) * phi * h


def friction_coefficient(gamma, mu, rho):
    """K_R = 2 pi (gamma + 2) mu / rho [m^2/s] for the profile gamma (8 pi mu / rho at gamma = 2)."""
    return 2.0 * math.pi * (gamma + 2.0) * mu / rho


def invariants(A, Q, beta, rho):
    """Riemann invariants (W1, W2) = (u + 4c, u - 4c) [m/s] of a state (A, Q)."""
    u = Q / A
    c = math.sqrt(beta * math.sqrt(A) / (2.0 * rho))
    return u + 4.0 * c, u - 4.0 * c


def state_from_invariants(W1, W2, beta, rho):
    """(A, Q) from (W1, W2): the exact inverse (see area_from_invariants)."""
    A = (W1 - W2) ** 4 / 1024.0 * (rho / beta) ** 2
    return A, A * 0.5 * (W1 + W2)
