"""Study parameter types Gamma (Kelvin-Voigt wall) and stenosis (throat area ratio)."""
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu import Simulation, load_scenario
from hemo_fmu.physics import MMHG
from hemo_fmu.study import ParameterError, StudyError, study_from_dict
from hemo_fmu.study.apply import apply_parameters, resolve_targets

SCEN = Path(__file__).resolve().parents[1] / "scenarios"


def _applied(base_name, params, values):
    base_path = SCEN / f"{base_name}.toml"
    study = study_from_dict({"study": {"base": str(base_path), "design": "grid"},
                             "parameters": params}, str(SCEN / "x.toml"), SCEN)
    base = load_scenario(base_path)
    return apply_parameters(base, study, resolve_targets(study, base), values), base


def test_gamma_values_and_scale():
    m, base = _applied("cca", [{"name": "g", "type": "Gamma", "values": [0.5, 1.0]}], {"g": 0.5})
    assert m.vessels[0].Gamma_at(np.array([0.0, 0.1])) == pytest.approx([0.5, 0.5])
    assert base.vessels[0].Gamma is None  # the base is not modified
    m, base = _applied("single_vessel_visco", [{"name": "g", "type": "Gamma", "mode": "scale",
                                                "values": [2.0]}], {"g": 2.0})
    assert m.vessels[0].Gamma_at(np.array([1.0]))[0] == pytest.approx(2 * 0.674)
    with pytest.raises(ParameterError, match="elastic wall"):
        _applied("cca", [{"name": "g", "type": "Gamma", "mode": "scale", "values": [2.0]}], {"g": 2.0})


def test_stenosis_severity_changes_the_drop():
    params = [{"name": "ratio", "type": "stenosis", "values": [0.5, 0.1]}]
    drops = []
    for ratio in (0.5, 0.1):
        m, _ = _applied("cca_stenosis", params, {"ratio": ratio})
        assert m.stenoses[0].area_ratio == pytest.approx(ratio)
        m.run.max_cycles = 2
        res = Simulation(m).run()
        drops.append(np.mean(res.probe("upstream") - res.probe("downstream")) / MMHG)
    assert drops[1] > 5 * drops[0] > 0.0
    with pytest.raises(ParameterError, match="outside"):
        _applied("cca_stenosis", params, {"ratio": 1.5})


def test_stenosis_parameter_errors_name_the_field():
    with pytest.raises(StudyError, match=r"parameters\[0\].stenoses"):
        _applied("cca", [{"name": "r", "type": "stenosis", "values": [0.5]}], {"r": 0.5})
    with pytest.raises(StudyError, match=r"parameters\[0\].ports"):
        _applied("cca_stenosis", [{"name": "r", "type": "stenosis", "ports": ["inlet"],
                                   "values": [0.5]}], {"r": 0.5})
