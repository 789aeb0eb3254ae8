"""Unit facts of the tube law and the port laws (the solver core's own functions, through
hemo_fmu.core) and of physics.py: exact inverses and residuals of the solved laws."""
import math

import numpy as np
from hypothesis import given, settings, strategies as st

from hemo_fmu import core, physics

ELASTIC = 0.5


def _invariants(A, Q, beta, rho):
    """(W1, W2) = u +- 4c of the elastic law (c from the core)."""
    c = core.wave_speed(A, beta, rho, ELASTIC)
    return Q / A + 4.0 * c, Q / A - 4.0 * c

RHO = 1060.0
areas = st.floats(1e-7, 1e-3)
betas = st.floats(1e5, 1e9)
speeds = st.floats(-0.5, 0.5)  # fraction of c: subsonic states


@settings(deadline=None)
@given(areas, betas, speeds)
def test_invariants_inverse_is_exact(A, beta, frac):
    c = core.wave_speed(A, beta, RHO, ELASTIC)
    Q = frac * c * A
    W1, W2 = _invariants(A, Q, beta, RHO)
    A2 = core.area_from_invariants(W1, W2, beta, RHO, ELASTIC)
    Q2 = A2 * 0.5 * (W1 + W2)
    assert math.isclose(A2, A, rel_tol=1e-12)
    assert math.isclose(Q2, Q, rel_tol=1e-9, abs_tol=1e-12 * c * A)


@settings(deadline=None)  # a test of numbers, not of time
@given(areas, betas)
def test_compiled_inverse_matches_errata_formula(A, beta):
    # A = (W1 - W2)^4 / 1024 (rho/beta)^2 (the review's printed /4 form is off by 4)
    W1, W2 = _invariants(A, 0.0, beta, RHO)
    assert math.isclose(core.area_from_invariants(W1, W2, beta, RHO, ELASTIC), A, rel_tol=1e-12)
    assert not math.isclose(((W1 - W2) / 4) ** 4 * (RHO / beta) ** 2, A, rel_tol=0.5)


def test_beta_and_friction_formulas():
    A0, E, h = 2.2e-5, 700e3, 0.3e-3
    assert math.isclose(physics.beta_from_wall(E, h, A0), math.sqrt(math.pi) * h * E / (A0 * 0.75))
    assert math.isclose(physics.friction_coefficient(2, 4e-3, RHO), 8 * math.pi * 4e-3 / RHO)
    assert math.isclose(physics.friction_coefficient(9, 4e-3, RHO), 22 * math.pi * 4e-3 / RHO)
    # the review's CCA table: R1 = 3.38e8 equals rho c0 / A0
    beta = physics.beta_from_wall(E, h, A0)
    assert math.isclose(physics.characteristic_impedance(A0, beta, RHO), 3.38e8, rel_tol=0.01)


@settings(max_examples=200, deadline=None)
@given(areas, betas, speeds, st.floats(1e6, 1e10), st.floats(-0.5, 2.0))
def test_thevenin_solution_satisfies_law_and_invariant(A0, beta, frac, R, dp_rel):
    # source pressures the tube law can reach: P > -beta sqrt(A0) is the collapse limit
    dp = dp_rel * beta * math.sqrt(A0)
    k = math.sqrt(beta / (2 * RHO))
    c0 = k * A0 ** 0.25
    w = 4 * c0 + frac * c0  # outgoing invariant slightly off rest
    p0 = 0.0
    p_src = dp
    a = core.area_for_thevenin(p_src, R, w, k, beta, math.sqrt(A0), p0, A0, ELASTIC)
    assert a > 0
    q_out = a * (w - 4 * k * a ** 0.25)
    P = p0 + beta * (math.sqrt(a) - math.sqrt(A0))
    # Newton stops on a relative area step of 1e-13: the residual scales with beta sqrt(A0)
    assert abs(P - R * q_out - p_src) <= 1e-9 * (beta * math.sqrt(A0) + abs(p_src) + R * abs(q_out))


@settings(max_examples=200, deadline=None)
@given(areas, betas, st.floats(-0.3, 0.3))
def test_flow_port_solution_carries_the_flow(A0, beta, frac):
    k = math.sqrt(beta / (2 * RHO))
    c0 = k * A0 ** 0.25
    w = 4 * c0
    q_target = frac * c0 * A0
    a = core.area_for_outward_flow(q_target, w, k, A0, ELASTIC)
    assert a > 0
    assert math.isclose(a * (w - 4 * k * a ** 0.25), q_target, rel_tol=1e-9, abs_tol=1e-15)
    # subsonic branch: |u| < c
    assert abs(q_target / a) < k * a ** 0.25


def test_flow_port_refuses_a_flow_beyond_choking():
    A0, beta = 3.22e-4, 1.87e6
    k = math.sqrt(beta / (2 * RHO))
    w = 4 * k * A0 ** 0.25
    # q = A (w - 4 k A^1/4) has its maximum at A^1/4 = w / (5k); ask for more
    a_max = (w / (5 * k)) ** 4
    q_max = a_max * (w - 4 * k * a_max ** 0.25)
    assert core.area_for_outward_flow(1.01 * q_max, w, k, A0, ELASTIC) < 0
