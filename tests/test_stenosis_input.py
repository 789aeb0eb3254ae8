"""Reading [[stenoses]]: keys, defaults, and errors that name the field."""
from __future__ import annotations

import math

import pytest

from hemo_fmu import Simulation
from hemo_fmu import ports as P
from hemo_fmu.errors import ScenarioError, SimulationError
from hemo_fmu.scenario import model_from_dict


def _scenario(**stenosis):
    st = {"name": "s", "ends": ["a:distal", "b:proximal"], "length": 0.01, "area_ratio": 0.25}
    st.update(stenosis)
    st = {k: v for k, v in st.items() if v is not None}
    vessel = lambda n: {"name": n, "length": 0.05, "A0": 2e-5, "beta": 4e7, "cells": 10}
    return {"vessels": [vessel("a"), vessel("b")], "stenoses": [st],
            "ports": [{"name": "in", "at": "a:proximal", "type": "flow", "value": 1e-6},
                      {"name": "out", "at": "b:distal", "type": "reflective", "Rt": 0.0}],
            "run": {"end_time": 0.01}}


def test_defaults_and_coefficients_in_the_layout():
    m = model_from_dict(_scenario())
    st = m.stenoses[0]
    assert st.A_s == pytest.approx(0.25 * 2e-5) and st.Kv is None and st.Kt == 1.52
    sim = Simulation(m)
    e = sim.layout.end_index("a", "distal")
    r0 = math.sqrt(2e-5 / math.pi)
    Kv = 32.0 * 0.01 / (2 * r0) * 16.0
    assert sim.layout.ep[P.E_STEN, e] == 1.0
    assert sim.layout.ep[P.E_STEN_RV, e] == pytest.approx(Kv * 4e-3 / (2 * math.pi * r0 ** 3))
    assert sim.layout.ep[P.E_STEN_RT, e] == pytest.approx(1.52 * 1060 / (2 * 4e-10) * 9.0)
    sim.set_stenosis("s", 0.5)  # severity is changeable between steps
    assert sim.layout.ep[P.E_STEN_RT, e] == pytest.approx(1.52 * 1060 / (2 * 4e-10) * 1.0)
    with pytest.raises(SimulationError, match="outside"):
        sim.set_stenosis("s", 1.5)


def test_explicit_throat_area_and_coefficients():
    st = model_from_dict(_scenario(area_ratio=None, A_s=1e-5, Kv=100.0, Kt=2.0)).stenoses[0]
    assert (st.A_s, st.Kv, st.Kt) == (1e-5, 100.0, 2.0)


@pytest.mark.parametrize("keys,field,words", [
    ({"area_ratio": 1.5}, "stenoses[0].area_ratio", "exceeds"),
    ({"A_s": 1e-5}, "stenoses[0].A_s", "both given"),
    ({"ends": ["a:distal"]}, "stenoses[0].ends", "two ends"),
    ({"ends": ["a:distal", "a:distal"]}, "stenoses[0].ends", "twice"),
    ({"ends": ["a:distal", "c:proximal"]}, "stenoses[0].ends[1].end", "unknown vessel"),
    ({"ends": ["a:distal", "a:proximal"]}, "stenoses[0].ends", "already used"),
    ({"length": None}, "stenoses[0].length", "missing"),
    ({"Kt": -1.0}, "stenoses[0].Kt", ">= 0"),
])
def test_bad_stenosis_is_named(keys, field, words):
    with pytest.raises(ScenarioError) as err:
        model_from_dict(_scenario(**keys), "x.toml")
    text = str(err.value)
    assert f"{field}:" in text and words in text and "Fix:" in text, text
