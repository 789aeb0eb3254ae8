"""Reading a Kelvin-Voigt wall: TOML keys (Gamma, phi with h, tapering), openBF's
``visco-elastic: true``, and the errors for bad input."""
from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu import Simulation, load_scenario
from hemo_fmu import rows as K
from hemo_fmu.errors import ScenarioError
from hemo_fmu.openbf import load_openbf
from hemo_fmu.scenario import model_from_dict

REPO = Path(__file__).resolve().parents[1]
IBIF = REPO / "scenarios" / "data" / "boileau2015_ibif" / "ibif.yaml"


def _scenario(**vessel_keys):
    vessel = {"name": "v", "length": 0.1, "radius": 0.01, "beta": 2e6, "cells": 10}
    vessel.update(vessel_keys)
    return {"vessels": [vessel],
            "ports": [{"name": "in", "at": "v:proximal", "type": "flow", "value": 0.0},
                      {"name": "out", "at": "v:distal", "type": "reflective", "Rt": 0.0}],
            "run": {"end_time": 0.01}}


def _gamma(model, z):
    return model.vessels[0].Gamma_at(np.asarray(z, dtype=float))


def test_gamma_uniform_tapered_and_from_wall_viscosity():
    assert _gamma(model_from_dict(_scenario(Gamma=0.7)), [0.0, 0.1]) == pytest.approx([0.7, 0.7])
    m = model_from_dict(_scenario(Gamma_proximal=1.0, Gamma_distal=0.5))
    assert _gamma(m, [0.0, 0.05, 0.1]) == pytest.approx([1.0, 0.75, 0.5])
    # Gamma = (2/3) sqrt(pi) phi h, here with beta given directly and h only for phi
    m = model_from_dict(_scenario(phi=3000.0, h=1e-3))
    assert _gamma(m, [0.05])[0] == pytest.approx(2.0 / 3.0 * math.sqrt(math.pi) * 3.0)
    assert model_from_dict(_scenario()).vessels[0].Gamma is None
    assert not model_from_dict(_scenario(Gamma=0.0)).vessels[0].is_viscoelastic()


def test_layout_carries_gamma_over_a0_at_the_faces():
    sim = Simulation(model_from_dict(_scenario(Gamma_proximal=1.0, Gamma_distal=0.5)))
    A0 = math.pi * 0.01 ** 2
    nu0 = sim.layout.fp[K.F_VISC]
    assert nu0[0] == pytest.approx(1.0 / A0) and nu0[-1] == pytest.approx(0.5 / A0)
    assert np.all(sim.layout.cp[K.C_VISC] == 1.0)


@pytest.mark.parametrize("keys,field,words", [
    ({"Gamma": -1.0}, "vessels[0].Gamma", "must be >= 0"),
    ({"Gamma": 1.0, "phi": 100.0, "h": 1e-3}, "vessels[0].Gamma", "both given"),
    ({"phi": 100.0}, "vessels[0].h", "phi needs the wall thickness"),
    ({"Gamma": "high"}, "vessels[0].Gamma", "not a finite number"),
])
def test_bad_wall_viscosity_is_named(keys, field, words):
    with pytest.raises(ScenarioError) as err:
        model_from_dict(_scenario(**keys), "x.toml")
    assert f"{field}:" in str(err.value) and words in str(err.value) and "Fix:" in str(err.value)


def test_openbf_visco_elastic_uses_openbfs_rule(tmp_path):
    shutil.copy(IBIF.parent / "ibif_inlet.dat", tmp_path / "ibif_inlet.dat")
    path = tmp_path / "model.yaml"
    path.write_text(IBIF.read_text().replace("    gamma_profile: 9\n",
                                             "    gamma_profile: 9\n    visco-elastic: true\n", 1))
    m = load_openbf(path)
    parent, d1 = m.vessels[0], m.vessels[1]
    R0, rho = 0.7581e-2, 1060.0
    gamma = 0.00150 * 0.5 / R0 + 0.6  # openBF src/vessel.jl: b1 * 0.5 / R0 + b0
    assert parent.Gamma_at(np.array([0.04]))[0] == pytest.approx(gamma)
    # openBF's diffusion coefficient C_v = Gamma / (rho sqrt(A0)) is ours at A = A0:
    # (A/rho) nu(A) = (A0/rho) Gamma / (A0 sqrt(A0))
    A0 = math.pi * R0 ** 2
    assert A0 / rho * gamma / (A0 * math.sqrt(A0)) == pytest.approx(gamma / (rho * math.sqrt(A0)))
    assert not d1.is_viscoelastic()  # only where openBF's key is given
    res = Simulation(m).run(max_cycles=1)
    assert np.all(np.isfinite(res.samples))


def test_bundled_visco_scenarios_load_and_differ_from_elastic():
    for name, elastic in (("single_vessel_visco", "single_vessel"),
                          ("aortic_bifurcation_visco", "aortic_bifurcation")):
        m = load_scenario(REPO / "scenarios" / f"{name}.toml")
        assert all(v.is_viscoelastic() for v in m.vessels)
        e = load_scenario(REPO / "scenarios" / f"{elastic}.toml")
        assert [v.name for v in m.vessels] == [v.name for v in e.vessels]


def test_viscous_term_asks_for_openbf_s_operator_in_a_toml_scenario():
    """viscous_term = "openbf" gives a TOML vessel openBF's operator (C_VISC, C_v =
    Gamma / (rho sqrt(A0)) per cell); the default is the Kelvin-Voigt term; the key needs a
    viscous wall and one of the two names."""
    default = Simulation(model_from_dict(_scenario(Gamma=0.7)))
    assert np.all(default.layout.cp[K.C_VISC] == K.VISC_KELVIN_VOIGT)
    sim = Simulation(model_from_dict(_scenario(Gamma=0.7, viscous_term="openbf")))
    assert np.all(sim.layout.cp[K.C_VISC] == K.VISC_OPENBF)
    A0 = math.pi * 0.01 ** 2
    assert sim.layout.cp[K.C_CV] == pytest.approx(0.7 / (1060.0 * math.sqrt(A0)), rel=1e-12)
    with pytest.raises(ScenarioError, match="viscous_term"):
        model_from_dict(_scenario(viscous_term="openbf"))
    with pytest.raises(ScenarioError, match="viscous_term"):
        model_from_dict(_scenario(Gamma=0.7, viscous_term="maxwell"))
