"""Study files, parameter changes on a Model, features: fast checks without Dask or long runs."""
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu import rows as K
from hemo_fmu.network import build_layout
from hemo_fmu.physics import MMHG
from hemo_fmu.scenario import model_from_dict
from hemo_fmu.study import (ParameterError, StudyError, feature_columns, foot_time, load_study,
                            probe_distance, sample_features, study_from_dict)
from hemo_fmu.study.apply import apply_parameters, apply_run_overrides, resolve_targets
from hemo_fmu.study.features import unwrap_feet
from hemo_fmu.study.runners import ScenarioRunner

SCEN = Path(__file__).resolve().parents[1] / "scenarios"
CCA = SCEN / "cca.toml"


def _cca_dict():
    return tomllib.loads(CCA.read_text())


def _model(data):
    return model_from_dict(data, str(CCA), SCEN)


def _study(params, design="grid", **head):
    return study_from_dict({"study": {"base": str(CCA), "design": design, **head},
                            "parameters": params}, str(SCEN / "x.toml"), SCEN)


def _applied(params, values):
    study = _study(params)
    base = _model(_cca_dict())
    return apply_parameters(base, study, resolve_targets(study, base), values), base


def _same_layout(m1, m2, rtol=1e-14):
    a, b = build_layout(m1), build_layout(m2)
    assert a.n_cells == b.n_cells
    assert np.allclose(a.cp, b.cp, rtol=rtol, atol=0.0)
    assert np.allclose(a.ep, b.ep, rtol=rtol, atol=0.0)


def test_stiffness_scale_equals_scaling_E_in_the_scenario():
    for ptype in ("E", "beta", "stiffness"):
        m, base = _applied([{"name": "s", "type": ptype, "vessels": ["cca"], "values": [1.3]}], {"s": 1.3})
        data = _cca_dict()
        data["vessels"][0]["E"] *= 1.3
        _same_layout(m, _model(data))
    # the base model is untouched
    assert np.allclose(build_layout(base).cp, build_layout(_model(_cca_dict())).cp, rtol=0, atol=0)


@pytest.mark.parametrize("keep, h_factor", [("E_h", 1.0), ("E_h_over_r", 1.1)])
def test_radius_scale_is_the_scenario_with_a_wider_lumen(keep, h_factor):
    m, _ = _applied([{"name": "r", "type": "radius", "keep": keep, "values": [1.1]}], {"r": 1.1})
    data = _cca_dict()
    data["vessels"][0]["A0"] *= 1.1 ** 2
    data["vessels"][0]["h"] *= h_factor
    _same_layout(m, _model(data), rtol=1e-13)


def test_radius_keep_beta_and_wave_speeds():
    m_beta, base = _applied([{"name": "r", "type": "radius", "keep": "beta", "values": [1.2]}], {"r": 1.2})
    lb, lm = build_layout(base), build_layout(m_beta)
    assert np.allclose(lm.cp[K.C_BETA], lb.cp[K.C_BETA], rtol=1e-15)
    assert np.allclose(lm.cp[K.C_A0], 1.44 * lb.cp[K.C_A0], rtol=1e-15)
    assert np.allclose(lm.cp[K.C_C0], math.sqrt(1.2) * lb.cp[K.C_C0], rtol=1e-14)
    m_eh, _ = _applied([{"name": "r", "type": "radius", "values": [1.2]}], {"r": 1.2})
    assert np.allclose(build_layout(m_eh).cp[K.C_C0], lb.cp[K.C_C0] / math.sqrt(1.2), rtol=1e-14)


def test_length_scale_keeps_cell_size_and_probe_fractions():
    m, _ = _applied([{"name": "L", "type": "length", "values": [1.5]}], {"L": 1.5})
    data = _cca_dict()
    data["vessels"][0]["length"] *= 1.5
    for p in data["probes"]:
        p["position"] *= 1.5
    ref = _model(data)
    assert m.vessels[0].n_cells == ref.vessels[0].n_cells == 189
    _same_layout(m, ref)
    assert [p.position for p in m.probes] == pytest.approx([p.position for p in ref.probes], rel=1e-15)


def test_port_and_inflow_parameters():
    params = [{"name": "r1", "type": "R1", "values": [2.0]}, {"name": "r2", "type": "R2", "ports": ["outlet"], "values": [0.5]},
              {"name": "c", "type": "C", "mode": "value", "values": [3e-10]},
              {"name": "q", "type": "inflow", "values": [1.2]}]
    m, base = _applied(params, {"r1": 2.0, "r2": 0.5, "c": 3e-10, "q": 1.2})
    out, out0 = m.ports[1], base.ports[1]
    assert (out.R, out.R2, out.C) == (2.0 * out0.R, 0.5 * out0.R2, 3e-10)
    assert m.ports[0].waveform.scale == 1.2 * base.ports[0].waveform.scale
    m, _ = _applied([{"name": "rt", "type": "R_total", "values": [1.5]}], {"rt": 1.5})
    assert m.ports[1].R == out0.R
    assert m.ports[1].R + m.ports[1].R2 == pytest.approx(1.5 * (out0.R + out0.R2), rel=1e-15)


def test_values_that_cannot_be_applied_raise_parameter_errors():
    with pytest.raises(ParameterError, match="> 0"):
        _applied([{"name": "s", "type": "E", "values": [-1.0]}], {"s": -1.0})
    with pytest.raises(ParameterError, match="R2"):
        _applied([{"name": "r2", "type": "R2", "mode": "value", "values": [-1.0]}], {"r2": -1.0})


def test_run_overrides_remesh_and_set_controls():
    study = _study([{"name": "s", "type": "E", "values": [1.0]}])
    study.run = {"cell_size": 4e-3, "max_cycles": 3, "tolerance": 0.5}
    m = apply_run_overrides(_model(_cca_dict()), study.run)
    data = _cca_dict()
    data["vessels"][0]["cell_size"] = 4e-3
    _same_layout(m, _model(data))
    assert (m.run.max_cycles, m.run.tolerance_mmHg) == (3, 0.5)


def test_study_file_errors_name_the_field_and_the_fix(tmp_path):
    def err(params, match, design="grid", **head):
        with pytest.raises(StudyError, match=match) as exc:
            study = _study(params, design=design, **head)
            ScenarioRunner(study)
        assert "Fix:" in str(exc.value)

    err([{"name": "s", "type": "Young", "values": [1.0]}], "type")
    err([{"name": "s", "type": "E", "values": [1.0], "colour": 1}], "unknown key")
    err([{"name": "s", "type": "E", "vessels": ["aorta"], "values": [1.0]}], "matches no vessel")
    err([{"name": "s", "type": "Rt", "values": [1.0]}], "no reflective port")
    err([{"name": "s", "type": "heart.E_max", "values": [1.0]}], "SSP system")
    err([{"name": "s", "type": "E", "distribution": {"kind": "uniform", "low": 1, "high": 2}}], "takes values")
    err([{"name": "s", "type": "E", "values": [1.0]}], "seed", design="lhs", samples=4)
    err([{"name": "s", "type": "E", "values": [1.0, 2.0]}, {"name": "t", "type": "R2", "values": [1.0]}],
        "different lengths", design="list")
    err([{"name": "s", "type": "E", "values": [1.0]}, {"name": "s", "type": "R2", "values": [1.0]}], "used twice")
    err([{"name": "s", "type": "E", "group": "carotids", "values": [1.0]}], "unknown group")


def test_example_study_files_load():
    for name, n in (("study_cca.toml", 4), ("study_cca_sobol.toml", 64 * 7),
                    ("study_cca_stenosis.toml", 6)):
        from hemo_fmu.study import make_design
        study = load_study(SCEN / name)
        ScenarioRunner(study)
        assert make_design(study).n_samples == n


# ---------------------------------------------------------------------- features
def _ramp(n=1000, T=1.0, t0=0.3):
    t = np.arange(n) * T / n
    P = np.where(t < t0, 80.0, 0.0)
    rise = (t >= t0) & (t < t0 + 0.1)
    P[rise] = 80.0 + 400.0 * (t[rise] - t0)
    fall = t >= t0 + 0.1
    P[fall] = 120.0 - 40.0 * (t[fall] - t0 - 0.1) / (T - t0 - 0.1)
    return t, P


def test_foot_time_of_a_ramp_is_its_corner():
    t, P = _ramp(t0=0.3037)
    assert foot_time(P, 1.0) == pytest.approx(0.3037, abs=1e-9)
    # the upstroke across the end of the period: the foot is defined modulo T
    t, P = _ramp(t0=0.3)
    P = np.roll(P, 650)  # foot at 0.95, peak at 1.05 = 0.05 of the next period
    assert foot_time(P, 1.0) % 1.0 == pytest.approx(0.95, abs=1e-9)
    assert math.isnan(foot_time(np.full(100, 80.0), 1.0))


def test_feet_are_unwrapped_against_the_first_probe():
    assert unwrap_feet([0.98, 0.01, 0.5], 1.0) == pytest.approx([0.98, 1.01, 0.5])
    assert unwrap_feet([0.02, 0.99], 1.0) == pytest.approx([0.02, -0.01])


def test_sample_features_of_synthetic_waves():
    n, T = 1000, 1.0
    t = np.arange(n + 1) * T / n
    _, P1 = _ramp(n, T, 0.30)
    _, P2 = _ramp(n, T, 0.32)
    P = np.column_stack([np.append(P1, P1[0]), np.append(P2, P2[0])]) * MMHG
    Q = np.column_stack([5e-6 + 1e-6 * np.sin(2 * np.pi * t)] * 2)
    from hemo_fmu.study.spec import PWVPair
    f = sample_features(t, P, Q, ["a", "b"], [PWVPair("ab", "a", "b", distance=0.1)])
    assert set(f) == set(feature_columns(["a", "b"], [PWVPair("ab", "a", "b")]))
    assert f["a.P_sys_mmHg"] == pytest.approx(120.0, rel=1e-9)
    assert f["a.P_dia_mmHg"] == pytest.approx(80.0, rel=1e-12)
    assert f["a.PP_mmHg"] == pytest.approx(40.0, rel=1e-9)
    assert f["a.P_mean_mmHg"] == pytest.approx(np.mean(P1), rel=1e-12)
    assert f["a.Q_mean_ml_s"] == pytest.approx(5.0, rel=1e-9)
    assert f["a.Q_peak_ml_s"] == pytest.approx(6.0, rel=1e-5)
    assert f["b.t_foot_s"] - f["a.t_foot_s"] == pytest.approx(0.02, abs=1e-9)
    assert f["pwv.ab_m_s"] == pytest.approx(0.1 / 0.02, rel=1e-6)


def test_probe_distance_follows_the_vessels_through_junctions():
    ves = lambda name, L: {"name": name, "length": L, "A0": 3e-4, "beta": 1e6, "cells": 10}
    data = {"vessels": [ves("aorta", 0.2), ves("left", 0.1), ves("right", 0.15)],
            "ports": [{"name": "in", "at": "aorta:proximal", "type": "flow", "value": 1e-5},
                      {"name": "l", "at": "left:distal", "type": "reflective", "Rt": 0.0},
                      {"name": "r", "at": "right:distal", "type": "reflective", "Rt": 0.0}],
            "junctions": [{"name": "bif", "ends": ["aorta:distal", "left:proximal", "right:proximal"]}],
            "probes": [{"name": "a", "vessel": "aorta", "position": 0.05},
                       {"name": "a2", "vessel": "aorta", "position": 0.15},
                       {"name": "l", "vessel": "left", "position": 0.1},
                       {"name": "r", "vessel": "right", "position": 0.05}],
            "run": {"period": 1.0}}
    m = model_from_dict(data)
    assert probe_distance(m, "a", "a2") == pytest.approx(0.10)
    assert probe_distance(m, "a", "l") == pytest.approx(0.25)
    assert probe_distance(m, "l", "r") == pytest.approx(0.15)
    assert probe_distance(m, "r", "a") == pytest.approx(0.20)


def test_foot_to_foot_pwv_is_the_wave_speed_in_a_long_non_reflecting_vessel():
    from hemo_fmu.simulation import Simulation
    from hemo_fmu.study.spec import PWVPair
    pwv = []
    for s in (1.0, 2.0):
        data = {"vessels": [{"name": "v", "length": 1.0, "A0": 3e-4, "beta": 1.5e6 * s, "cell_size": 5e-3}],
                "ports": [{"name": "in", "at": "v:proximal", "type": "flow",
                           "waveform": {"kind": "half_sine", "amplitude": 1e-4, "duration": 0.2, "period": 1.0}},
                          {"name": "out", "at": "v:distal", "type": "reflective", "Rt": 0.0}],
                "probes": [{"name": "a", "vessel": "v", "position": 0.2}, {"name": "b", "vessel": "v", "position": 0.8}],
                "run": {"period": 1.0, "max_cycles": 2}}
        m = model_from_dict(data)
        r = Simulation(m).run()
        f = sample_features(r.times - r.times[0], r.samples[:, :, 0], r.samples[:, :, 1], ["a", "b"],
                            [PWVPair("ab", "a", "b")], lambda a, b: probe_distance(m, a, b))
        c0 = math.sqrt(1.5e6 * s * math.sqrt(3e-4) / (2 * 1060.0))
        assert f["pwv.ab_m_s"] == pytest.approx(c0, rel=0.03)  # the foot travels at c0 (u = 0 there)
        pwv.append(f["pwv.ab_m_s"])
    assert pwv[1] / pwv[0] == pytest.approx(math.sqrt(2.0), rel=0.02)


def test_a_cfl_override_above_the_limit_is_refused_before_running():
    from hemo_fmu.integrators import DEFAULT_INTEGRATOR, INTEGRATORS
    study = _study([{"name": "s", "type": "E", "values": [1.0]}])
    study.run = {"cfl": INTEGRATORS[DEFAULT_INTEGRATOR].cfl_limit * 1.5}
    with pytest.raises(StudyError, match="run.cfl"):
        ScenarioRunner(study)
