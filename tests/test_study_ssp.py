"""Studies whose base is an SSP system (.ssd): the SSP runner over the co-simulation master.

Facts asserted:

* a list study (workers=0) gives the features of direct run_cosim runs of the system with the
  same parameter bindings, to round-off (heart.E_max by scale, wk_1.R2 by value, R2 by port);
* raising heart.E_max (contractility) raises the systolic aortic pressure, monotonically;
* a study on a real two-worker LocalCluster completes both samples with the same features as
  in this process.

The FMUs (heart, Windkessel, aortic-bifurcation tree) are built into a temporary folder
(CI has no fmus/); the runs are 1-2 beats of 0.8 s.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from hemo_fmu.cosim import run_cosim
from hemo_fmu.systems.bundled import build_fmus, bundled_system, write_ssp
from hemo_fmu.cosim.ssp import Parameter, read_ssd
from hemo_fmu.cosim.validate import validate
from hemo_fmu.study import StudyError, feature_columns, run_study, sample_features
from hemo_fmu.study.runners import make_runner
from hemo_fmu.study.spec import load_study

T = 0.8
SYSTEM = "heart_aortic_bifurcation"
PROBES = ["aorta", "iliac_1", "iliac_2"]


@pytest.fixture(scope="module")
def ssd(tmp_path_factory):
    fmus = tmp_path_factory.mktemp("ssp_study_fmus")
    build_fmus(bundled_system(SYSTEM), fmus)
    work = tmp_path_factory.mktemp("ssp_study_systems")
    return write_ssp(SYSTEM, work / f"{SYSTEM}.ssd", fmu_dir=fmus, cycles=2)


def _study(tmp_path, ssd, name, params, design="list", run="max_cycles = 2\n"):
    text = f'[study]\nname = "{name}"\nbase = "{ssd}"\ndesign = "{design}"\n\n[run]\n{run}\n'
    for p in params:
        text += "[[parameters]]\n" + "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in p.items())
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def _direct(ssd, overrides, cycles):
    """run_cosim of the .ssd with binding values replaced; features of its last beat (exact rows)."""
    system = read_ssd(ssd)
    system.stop_time = cycles * T
    system.master.record += [f"tree.{p}.Q" for p in PROBES]  # the probe flows (pressures are recorded)
    for (comp, name), value in overrides.items():
        c = system.component(comp)
        params = [p for b in c.bindings for p in b.parameters if p.name == name]
        for p in params:
            p.value = value
        if not params:  # not bound in the .ssd (the FMU's start value): bind it
            c.bindings[0].parameters.append(Parameter(name, "Real", value))
    res = run_cosim(None, None, system=validate(system))
    t = res.t
    last = t >= t[-1] - T - 1e-9
    P = np.column_stack([res[f"tree.{p}.P"][last] for p in PROBES])
    Q = np.column_stack([res[f"tree.{p}.Q"][last] for p in PROBES])
    assert P.shape[0] == round(T / 1e-3) + 1
    return sample_features(t[last] - t[last][0], P, Q, PROBES)


def _base(ssd, comp, name):
    """The system's value of a parameter: its binding, else the FMU's start value."""
    system = read_ssd(ssd)
    bound = [p.value for b in system.component(comp).bindings for p in b.parameters if p.name == name]
    return bound[-1] if bound else float(validate(system).variables[comp][name].start)


LIST = [{"name": "emax", "type": "heart.E_max", "values": [0.85, 1.2]},
        {"name": "r2", "type": "wk_1.R2", "mode": "value", "values": [2.5e8, 3.6e8]},
        {"name": "r2_port", "type": "R2", "ports": ["outlet_2"], "values": [1.1, 0.9]}]


def test_list_study_equals_direct_runs(tmp_path, ssd):
    path = _study(tmp_path, ssd, "ssp_list", LIST)
    runner = make_runner(load_study(path))
    assert runner.kind == "ssp" and runner.probe_names == PROBES
    table = run_study(path, tmp_path / "out", workers=0, progress=False)
    assert table.complete and [r["status"] for r in table] == ["ok", "ok"]
    E0, R2_0 = _base(ssd, "heart", "E_max"), _base(ssd, "wk_2", "R2")
    features = feature_columns(PROBES)
    for row, emax, r2, r2p in zip(table, *(p["values"] for p in LIST)):
        assert row["cycles"] == 2
        assert row["cycle_difference_mmHg"] is not None and math.isfinite(row["cycle_difference_mmHg"])
        direct = _direct(ssd, {("heart", "E_max"): emax * E0, ("wk_1", "R2"): r2,
                               ("wk_2", "R2"): r2p * R2_0}, cycles=2)
        for c in features:
            assert row[c] == pytest.approx(direct[c], rel=1e-9, abs=1e-9), c
    # the two samples differ (the values reached the FMUs)
    assert abs(table[0]["aorta.P_sys_mmHg"] - table[1]["aorta.P_sys_mmHg"]) > 1.0


def test_emax_raises_systolic_pressure(tmp_path, ssd):
    path = _study(tmp_path, ssd, "ssp_emax", [{"name": "emax", "type": "heart.E_max",
                                               "values": [0.7, 1.0, 1.4]}], design="grid")
    table = run_study(path, tmp_path / "out", workers=0, progress=False)
    assert [r["status"] for r in table] == ["ok"] * 3
    p_sys = table.column("aorta.P_sys_mmHg")
    assert np.all(np.diff(p_sys) > 1.0), p_sys  # mmHg, strictly increasing
    assert np.all(np.diff(table.column("aorta.Q_peak_ml_s")) > 0)
    assert np.all(np.isnan(np.load(tmp_path / "out" / "waveforms.npz")["A"]))


def test_bad_ssp_parameters_are_named(tmp_path, ssd):
    for params, needle in (([{"name": "x", "type": "heart.nope", "values": [1.0]}], "nope"),
                           ([{"name": "x", "type": "pump.E_max", "values": [1.0]}], "pump"),
                           ([{"name": "x", "type": "E", "values": [1.0]}], "network-scenario")):
        path = _study(tmp_path, ssd, "bad", params)
        with pytest.raises(StudyError, match=needle):
            make_runner(load_study(path))


@pytest.mark.slow
def test_two_worker_local_cluster(tmp_path, ssd):
    params = [{"name": "emax", "type": "heart.E_max", "values": [0.9, 1.1]}]
    path = _study(tmp_path, ssd, "ssp_dask", params, run="max_cycles = 1\n")
    table = run_study(path, tmp_path / "dask", workers=2, progress=False)
    assert table.complete and [r["status"] for r in table] == ["ok", "ok"]
    assert [r["cycles"] for r in table] == [1, 1]
    local = run_study(path, tmp_path / "local", workers=0, progress=False)
    for a, b in zip(table, local):
        for c in feature_columns(PROBES):
            assert a[c] == pytest.approx(b[c], rel=1e-12), c


def test_an_ssp_study_of_too_many_cycles_is_refused_with_the_estimate(tmp_path, ssd):
    path = _study(tmp_path, ssd, "long", [{"name": "E", "type": "heart.E_max", "values": [1.0]}],
                  run="max_cycles = 1000000000\n")
    with pytest.raises(StudyError, match=r"run\.max_cycles: 1000000000 cycles of 0\.8 s: .* macro steps"):
        make_runner(load_study(path))


def test_an_ssp_sample_over_budget_fails_by_itself(tmp_path, ssd):
    # heart.period scaled by 1e9: two cycles of 8e8 s would be 1.6e12 macro steps
    path = _study(tmp_path, ssd, "period", [{"name": "T", "type": "heart.period", "values": [1e9]}])
    (row,) = run_study(path, tmp_path / "out", workers=0, progress=False)
    assert row["status"] == "invalid"
    assert row["message"].startswith("not run, over budget: DefaultExperiment stopTime:")
    assert "macro steps" in row["message"]
