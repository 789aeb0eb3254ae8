"""Shared helpers of the verification suite: scenario access, analytic constants, models
built directly in Python, and signal measures (arrival times, forward/backward waves).

Every analytic quantity here is computed from the formulas of the method reference
(the review, with its corrected inverse of the invariants), written out again with numpy rather than
taken from hemo_fmu.physics, so that a mistake in the package cannot cancel itself out.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu import load_scenario
from hemo_fmu.integrators import DEFAULT_INTEGRATOR, INTEGRATORS
from hemo_fmu.profiles import Linear
from hemo_fmu.model import (DISTAL, PROXIMAL, Blood, Model, Port, Probe, RunControls, Vessel,
                            Waveform)

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"


def scenario_path(name: str) -> Path:
    path = SCENARIOS / f"{name}.toml"
    if not path.is_file():
        pytest.fail(f"scenario {path} is missing")
    return path


# --------------------------------------------------------------------------- integrators
# Every verification test runs once per time integrator: the autouse fixture below sets
# the integrator that load() and single_vessel_model() give their models.
_CURRENT = {"integrator": DEFAULT_INTEGRATOR}


@pytest.fixture(autouse=True, params=sorted(INTEGRATORS))
def integrator(request):
    _CURRENT["integrator"] = request.param
    yield request.param
    _CURRENT["integrator"] = DEFAULT_INTEGRATOR


def use_integrator(model: Model, cfl=None) -> Model:
    """Give the model the current test's integrator, at ``cfl`` or the integrator's default."""
    name = _CURRENT["integrator"]
    model.run.integrator = name
    model.run.cfl = INTEGRATORS[name].default_cfl if cfl is None else cfl
    return model


def load(name: str) -> Model:
    return use_integrator(load_scenario(scenario_path(name)))


# --------------------------------------------------------------------------- analytic constants
def wave_speed(A, beta, rho):
    """Moens-Korteweg c = sqrt(beta sqrt(A) / (2 rho)) [m/s] (review notation)."""
    return math.sqrt(beta * math.sqrt(A) / (2.0 * rho))


def impedance(A0, beta, rho):
    """Linear characteristic impedance Z0 = rho c0 / A0 [Pa s m^-3]."""
    return rho * wave_speed(A0, beta, rho) / A0


def tube_pressure(A, A0, beta, p0=0.0):
    """P = p0 + beta (sqrt(A) - sqrt(A0)) [Pa]."""
    return p0 + beta * (np.sqrt(A) - math.sqrt(A0))


@dataclass
class VesselConstants:
    A0: float
    beta: float
    rho: float
    mu: float
    length: float

    @property
    def c0(self):
        return wave_speed(self.A0, self.beta, self.rho)

    @property
    def Z0(self):
        return impedance(self.A0, self.beta, self.rho)


def vessel_constants(model: Model, k: int = 0, z: float = 0.0) -> VesselConstants:
    """A0, beta (at z) and blood constants of vessel k of a model."""
    v = model.vessels[k]
    zz = np.array([z])
    return VesselConstants(A0=float(v.A0_at(zz)[0]), beta=float(v.beta_at(zz)[0]),
                           rho=model.blood.rho, mu=model.blood.mu, length=v.length)


# --------------------------------------------------------------------------- models in Python
def constant(value):
    """A uniform profile, for Vessel.A0 / Vessel.beta."""
    return Linear.uniform(value)


def uniform_vessel(name="v", length=0.1, n_cells=50, A0=2.0e-5, beta=2.0e7, gamma=2.0):
    return Vessel(name=name, length=length, n_cells=n_cells, A0=constant(A0), beta=constant(beta),
                  gamma=gamma)


def single_vessel_model(inlet: Port, outlet: Port, *, length=0.1, n_cells=50, A0=2.0e-5,
                        beta=2.0e7, gamma=2.0, rho=1060.0, mu=0.0, probes=None,
                        end_time=1.0, output_dt=1.0e-3, cfl=None) -> Model:
    """One uniform vessel "v" between two ports, probes at both ends (p0, pL) unless given.

    ``cfl=None`` keeps the current integrator's default."""
    vessel = uniform_vessel("v", length, n_cells, A0, beta, gamma)
    if probes is None:
        probes = [Probe("p0", "v", 0.0), Probe("pL", "v", length)]
    model = Model(name="verification", blood=Blood(rho=rho, mu=mu), vessels=[vessel],
                  ports=[inlet, outlet], probes=probes,
                  run=RunControls(end_time=end_time, output_dt=output_dt))
    return use_integrator(model, cfl)


def flow_port(name, vessel, end, Q):
    return Port(name=name, vessel=vessel, end=end, kind="flow",
                waveform=Waveform("constant", amplitude=float(Q)))


def pressure_port(name, vessel, end, P):
    return Port(name=name, vessel=vessel, end=end, kind="pressure", value=float(P))


def thevenin_port(name, vessel, end, R, P_src, valve=False, open=True):
    return Port(name=name, vessel=vessel, end=end, kind="thevenin", R=float(R),
                P_src=float(P_src), valve=valve, open=open)


def windkessel_port(name, vessel, end, R1, R2, C, P_out=0.0):
    return Port(name=name, vessel=vessel, end=end, kind="windkessel", R=float(R1), R2=float(R2),
                C=float(C), P_out=float(P_out), P_C0=float(P_out))


def reflective_port(name, vessel, end, Rt):
    return Port(name=name, vessel=vessel, end=end, kind="reflective", Rt=float(Rt))


# --------------------------------------------------------------------------- signal measures
def centroid_time(t, signal, threshold=0.25):
    """Arrival time as the centroid of a positive pulse: sum(t s) / sum(s) over s > threshold*max.

    The cut removes the tails that would otherwise weigh on the centroid of a long
    record: friction leaves a slowly decaying pressure plateau behind a pulse (about
    7 % of the peak in the single vessel with A0/4), which is physics, not propagation.
    """
    s = np.asarray(signal, dtype=float)
    s = s - s[0]
    w = np.where(s > threshold * s.max(), s, 0.0)
    return float(np.sum(t * w) / np.sum(w))


def peak_time(t, signal):
    """Time of the maximum, refined by a parabola through the three samples around it."""
    s = np.asarray(signal, dtype=float)
    i = int(np.argmax(s))
    if i == 0 or i == len(s) - 1:
        return float(t[i])
    y0, y1, y2 = s[i - 1], s[i], s[i + 1]
    dt = t[i + 1] - t[i]
    return float(t[i] + 0.5 * dt * (y0 - y2) / (y0 - 2.0 * y1 + y2))


def split_waves(P, Q, Z0, P_ref=0.0):
    """Linear forward/backward pressure waves: P_f = (dP + Z0 Q)/2, P_b = (dP - Z0 Q)/2."""
    dP = np.asarray(P) - P_ref
    return 0.5 * (dP + Z0 * np.asarray(Q)), 0.5 * (dP - Z0 * np.asarray(Q))


def signed_extreme(x):
    """The sample of largest magnitude, with its sign."""
    x = np.asarray(x)
    return float(x[int(np.argmax(np.abs(x)))])


def cell_average_restrict(a, factor):
    """Average groups of ``factor`` fine cells onto the coarse grid (nested uniform grids)."""
    a = np.asarray(a)
    return a.reshape(-1, factor).mean(axis=1)
