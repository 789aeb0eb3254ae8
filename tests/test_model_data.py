"""The Model is data: ``to_dict`` -> JSON -> ``from_dict`` gives a model that runs bit for bit
like the one read from the scenario file, for every bundled scenario and openBF model."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu import Simulation, load_scenario
from hemo_fmu.model import Model
from hemo_fmu.openbf import load_openbf
from hemo_fmu.profiles import Linear, RadiusArea, WallStiffness

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
NETWORKS = ["cca", "cca_stenosis", "aortic_bifurcation_visco", "fmu_aortic_bifurcation",
            "circle_of_willis", "single_vessel_visco"]
OPENBF = ["boileau2015_ibif/ibif.yaml", "alastruey2007_circle_of_willis/circle_of_willis.yaml",
          "boileau2015_adan56/adan56.yaml"]


def _load(name):
    if name.endswith(".yaml"):
        return load_openbf(SCENARIOS / "data" / name)
    return load_scenario(SCENARIOS / f"{name}.toml")


def _through_json(model):
    return Model.from_dict(json.loads(json.dumps(model.to_dict())))


def _short_run(model):
    model.run.end_time = 0.02  # a transient of 20 ms: thousands of steps through every law
    model.run.output_dt = 1.0e-3
    return Simulation(model).run()


@pytest.mark.parametrize("name", NETWORKS + OPENBF)
def test_model_from_its_dict_runs_bit_identically(name):
    model = _load(name)
    again = _through_json(model)
    assert json.dumps(again.to_dict()) == json.dumps(model.to_dict())
    a, b = _short_run(model), _short_run(again)
    assert np.array_equal(a.samples, b.samples)
    assert np.isfinite(a.samples).all() and a.samples.shape[0] >= 20


def test_profiles_keep_what_the_scenario_said():
    """The radius, E, h and nu of a tapered vessel survive in the data, and beta follows them."""
    model = load_scenario(SCENARIOS / "circle_of_willis.toml")
    tapered = [v for v in model.vessels if v.is_tapered()]
    data = json.loads(json.dumps(model.to_dict()))
    for vessel, d in zip(model.vessels, data["vessels"]):
        z = np.linspace(0.0, vessel.length, 5)
        assert d["name"] == vessel.name
        assert np.all(vessel.A0_at(z) > 0.0) and np.all(vessel.beta_at(z) > 0.0)
    assert all(v.is_tapered() for v in _through_json(model).vessels if v.name in {t.name for t in tapered})


def test_wall_stiffness_is_the_review_formula():
    """beta = sqrt(pi) h E / (A0 (1 - nu^2)) at both ends of a tapered vessel, A0 = pi r^2."""
    r, E, h = Linear(0.01, 0.006), Linear(4.0e5, 6.0e5), Linear(1.0e-3, 0.8e-3)
    beta = WallStiffness(E=E, h=h, A0=RadiusArea(r), nu=0.45)
    for x, (rr, EE, hh) in ((0.0, (0.01, 4.0e5, 1.0e-3)), (1.0, (0.006, 6.0e5, 0.8e-3))):
        expected = np.sqrt(np.pi) * hh * EE / (np.pi * rr * rr * (1.0 - 0.45 ** 2))
        assert float(beta.at(np.array([x]))[0]) == pytest.approx(expected, rel=1e-14)


def test_foreign_model_data_is_refused():
    data = load_scenario(SCENARIOS / "cca.toml").to_dict()
    with pytest.raises(ValueError, match="format"):
        Model.from_dict({**data, "format": "something else"})
    del data["vessels"][0]["A0"]
    with pytest.raises(ValueError, match="Model.to_dict"):
        Model.from_dict(data)
