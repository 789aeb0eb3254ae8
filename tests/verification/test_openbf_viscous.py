"""openBF's viscous operator (viscous_term = "openbf", the form of an imported
``visco-elastic: true`` vessel) is openBF 2.8's, and an openBF model uses it.

The reference is written here from openBF's equations (src/solver.jl), with numpy and
scipy: a = C_v dt / dx^2 per cell, the tridiagonal T with diagonal 1 + 2a (the first and
last less a), off-diagonals -a of the neighbour, and the right-hand side
(1 - 2a) Q + a Q of each neighbour (the end cell itself beyond an end), Q1 = T^-1 d; and
C_v = Gamma / (rho sqrt(A0)) with Gamma = b1 / (2 R0) + b0 (src/vessel.jl).
"""
from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
from scipy.linalg import solve_banded

from hemo_fmu import Simulation, core, load_model
from hemo_fmu.rows import C_CV, C_VISC, VISC_OPENBF

from .conftest import REPO


def _openbf_step(Cv, dt, dx, Q):
    a = Cv * dt / (dx * dx)
    upper = -a[1:]
    lower = -a[:-1]
    diag = 1.0 + 2.0 * a
    diag[0] -= a[0]
    diag[-1] -= a[-1]
    d = (1.0 - 2.0 * a) * Q
    d[0] += a[1] * Q[1] + a[0] * Q[0]
    d[1:-1] += a[:-2] * Q[:-2] + a[2:] * Q[2:]
    d[-1] += a[-2] * Q[-2] + a[-1] * Q[-1]
    bands = np.zeros((3, len(Q)))
    bands[0, 1:] = upper
    bands[1] = diag
    bands[2, :-1] = lower
    return solve_banded((1, 1), bands, d)


@pytest.mark.parametrize("n", [2, 3, 126])
def test_one_step_is_openbf_s_to_round_off(n, integrator):
    rng = np.random.default_rng(n)
    Cv = 0.02 + 0.01 * rng.random(n)  # m^2/s: openBF's range for arteries of 1-15 mm
    Q = 1e-6 * (1.0 + rng.standard_normal(n))
    for dt in (1e-6, 1e-4, 1e-2):  # a = C_v dt / dx^2 from 0.02 to 2e4
        got = core.openbf_viscous_step(Cv, dt, 1e-3, Q)
        want = _openbf_step(Cv, dt, 1e-3, Q)
        assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want)), (n, dt)


@pytest.mark.parametrize("m", [1, 7, 49])
def test_a_cosine_decays_by_crank_nicolson_s_factor_with_twice_the_coefficient(m, integrator):
    """Uniform C_v: the cell-centred cosines cos(pi m (i + 1/2) / n) are the eigenvectors of
    the zero-gradient Laplacian, eigenvalue lam = -4 sin^2(pi m / (2n)); one step multiplies
    them by (1 + a lam) / (1 - a lam), Crank-Nicolson for dQ/dt = (2 a / dt) L Q: openBF's
    full coefficient on both halves (twice the Kelvin-Voigt term's).  The flow's sum is kept
    (m >= 1 sums to zero; a constant is kept exactly)."""
    n, dt, dx, cv = 50, 1e-4, 1e-3, 0.03
    a = cv * dt / (dx * dx)
    Q = np.cos(math.pi * m * (np.arange(n) + 0.5) / n)
    lam = -4.0 * math.sin(math.pi * m / (2 * n)) ** 2
    out = core.openbf_viscous_step(np.full(n, cv), dt, dx, Q)
    assert np.max(np.abs(out - (1.0 + a * lam) / (1.0 - a * lam) * Q)) <= 1e-12
    flat = core.openbf_viscous_step(np.full(n, cv), dt, dx, np.full(n, 2e-6))
    assert np.max(np.abs(flat - 2e-6)) <= 1e-18


def test_an_openbf_viscoelastic_model_runs_openbf_s_operator(tmp_path, integrator):
    src = REPO / "scenarios" / "data" / "boileau2015_cca"
    text = (src / "cca.yaml").read_text().replace("gamma_profile: 2", "gamma_profile: 2\n    visco-elastic: true")
    (tmp_path / "cca.yaml").write_text(text)
    shutil.copy(src / "cca_inlet.dat", tmp_path)
    model = load_model(tmp_path / "cca.yaml")
    vessel = model.vessels[0]
    assert vessel.viscous_term == "openbf"
    sim = Simulation(model)
    lay = sim.layout
    assert np.all(lay.cp[C_VISC] == VISC_OPENBF)
    R0 = math.sqrt(vessel.A0_at(0.5 * vessel.length) / math.pi)
    Gamma = 0.00150 / (2.0 * R0) + 0.6
    mid = lay.n_cells // 2
    assert lay.cp[C_CV, mid] == pytest.approx(Gamma / (model.blood.rho * math.sqrt(math.pi * R0 ** 2)), rel=1e-9)
    elastic = Simulation(load_model(src / "cca.yaml"))
    a = sim.advance(0.3, 0.0, 1e-3, 301)
    b = elastic.advance(0.3, 0.0, 1e-3, 301)
    assert np.all(np.isfinite(a))
    # the wall's viscosity smooths the flow waveform: the mid-vessel flow differs
    assert 1e-3 < np.max(np.abs(a[:, 1, 1] - b[:, 1, 1])) / np.max(np.abs(b[:, 1, 1])) < 0.2
