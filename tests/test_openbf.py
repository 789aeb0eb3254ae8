"""openBF import: the bundled models load with openBF's meaning of every key and run."""
from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu import ScenarioError, Simulation
from hemo_fmu.model import DISTAL, PROXIMAL
from hemo_fmu.openbf import (load_openbf, openbf_cells, openbf_lookup_table, openbf_wall_thickness,
                             read_yaml)
from hemo_fmu.physics import MMHG, characteristic_impedance
from hemo_fmu.integrators import DEFAULT_INTEGRATOR, INTEGRATORS

DEFAULT_LIMIT = INTEGRATORS[DEFAULT_INTEGRATOR].cfl_limit

DATA = Path(__file__).resolve().parents[1] / "scenarios" / "data"
CCA = DATA / "boileau2015_cca" / "cca.yaml"
IBIF = DATA / "boileau2015_ibif" / "ibif.yaml"
COW = DATA / "alastruey2007_circle_of_willis" / "circle_of_willis.yaml"
RHO = 1060.0


def _at(f, z):
    return float(f(np.array([z]))[0])


def test_yaml_numbers_are_read_as_yaml_1_2():
    # PyYAML alone reads 700.0e3 and 1.8697e9 (no exponent sign) as strings
    data = read_yaml(CCA)
    vessel = data["network"][0]
    assert vessel["E"] == 700.0e3 and vessel["R2"] == 1.8697e9 and vessel["R0"] == 2.6485e-3


def test_cca_maps_every_key():
    m = load_openbf(CCA)
    assert m.name == "cca" and m.write_results == ["P", "Q", "A", "u"]
    assert (m.blood.rho, m.blood.mu) == (1060.0, 4.0e-3)
    v = m.vessels[0]
    assert v.name == "common_carotid_artery" and v.length == pytest.approx(0.126)
    assert v.n_cells == 126  # max(5, ceil(L / 1 mm)), M not given
    A0 = math.pi * 2.6485e-3 ** 2
    assert _at(v.A0_at, 0.05) == pytest.approx(A0)
    assert _at(v.beta_at, 0.05) == pytest.approx(math.sqrt(math.pi) * 0.24e-3 * 700e3 / (A0 * 0.75))
    assert v.gamma == 2.0 and v.p0 == 0.0
    inlet, outlet = m.ports
    assert (inlet.kind, inlet.vessel, inlet.end) == ("flow", v.name, PROXIMAL)
    assert inlet.waveform.source.endswith("cca_inlet.dat") and inlet.waveform.period == pytest.approx(1.1)
    assert (outlet.kind, outlet.end) == ("windkessel", DISTAL)
    assert (outlet.R, outlet.R2, outlet.C) == (2.4875e8, 1.8697e9, 1.7529e-10)
    run = m.run
    assert run.max_cycles == 10 and run.tolerance_mmHg == 1.0
    assert run.cfl == 0.9  # openBF's Ccfl, within the default integrator's limit
    assert run.output_dt == pytest.approx(1.1 / 100)  # jump = 100 points per cycle
    assert [p.name for p in m.probes] == [v.name]


def test_ibif_nodes_become_one_bifurcation():
    m = load_openbf(IBIF)
    assert [(j.name, j.ends) for j in m.junctions] == \
        [("node 2", [("parent", DISTAL), ("d1", PROXIMAL), ("d2", PROXIMAL)])]
    assert [p.vessel for p in m.ports if p.kind == "windkessel"] == ["d1", "d2"]
    assert all(v.gamma == 9.0 for v in m.vessels)


def test_circle_of_willis_openbf_defaults():
    m = load_openbf(COW)
    assert len(m.vessels) == 33 and len(m.junctions) == 18
    # no inlet_file: openBF's default <project_name>_inlet.dat beside the model
    assert m.ports[0].waveform.source.endswith("circle_of_willis_inlet.dat")
    # "gamma profile" (with a space, as this file writes it) is read
    assert all(v.gamma == 9.0 for v in m.vessels)
    aorta = m.vessels[0]
    # no h0: openBF's rule h0 = R0 (a exp(b R0) + c exp(d R0)); 1.398 mm for R0 = 12 mm
    h0 = float(openbf_wall_thickness(0.012))
    assert h0 == pytest.approx(0.012 * (0.2802 * math.exp(-505.3 * 0.012) + 0.1324 * math.exp(-11.14 * 0.012)))
    assert h0 == pytest.approx(1.398e-3, abs=1e-6)
    A0 = math.pi * 0.012 ** 2
    assert _at(aorta.beta_at, 0.02) == pytest.approx(math.sqrt(math.pi) * h0 * 400e3 / (A0 * 0.75))
    # M: openBF's max(M, 5, ceil(L / 1 mm)): basilar M = 28 for 29 mm -> 29, ACoA M = 5 for 3 mm
    cells = {v.name: v.n_cells for v in m.vessels}
    assert cells["22-Basilar"] == 29 and cells["31-ACoA"] == 5 and cells["1-Ascendingaorta"] == 40
    # R1 without R2: R1 is the total; series = rho c0 / A0, R2 = total - series
    wk = {p.vessel: p for p in m.ports if p.kind == "windkessel"}
    assert len(wk) == 11
    t = wk["8-Thoracicaorta"]
    v8 = next(v for v in m.vessels if v.name == "8-Thoracicaorta")
    Z0 = characteristic_impedance(_at(v8.A0_at, v8.length), _at(v8.beta_at, v8.length), RHO)
    assert t.R == pytest.approx(Z0) and t.R + t.R2 == pytest.approx(1.8e8) and t.C == 3.87e-9
    assert m.run.max_cycles == 100 and m.write_results == ["P", "Q", "u"]


def test_inlet_file_lookup_matches_openbf_where_times_step_back():
    data = np.loadtxt(COW.parent / "circle_of_willis_inlet.dat")
    t, q = data.T
    assert np.any(np.diff(t) < 0)  # the digitised file does step back
    T, Q = openbf_lookup_table(t, q)
    assert np.all(np.diff(T) > 0)

    def openbf(x):  # boundary_conditions.jl inlet_from_data, in file order
        for i in range(len(t) - 1):
            if t[i] <= x <= t[i + 1]:
                return q[i] + (x - t[i]) * (q[i + 1] - q[i]) / (t[i + 1] - t[i])

    xs = np.concatenate([np.linspace(0, 1, 3001), t[1:-1] + 1e-7, t[1:-1] - 1e-7])
    err = max(abs(np.interp(x, T, Q) - openbf(x)) for x in xs)
    assert err < 1e-12 * q.max()
    # a sorted file is left alone
    assert openbf_lookup_table(np.array([0.0, 1.0]), np.array([1.0, 2.0]))[0].tolist() == [0.0, 1.0]


def test_mesh_rule():
    assert openbf_cells(0.003, 5) == 5 and openbf_cells(0.029, 28) == 29
    assert openbf_cells(0.01) == 10 and openbf_cells(0.002) == 5 and openbf_cells(0.01, 40) == 40


@pytest.mark.parametrize("path,cycle_time", [(CCA, 1.1), (IBIF, 1.1), (COW, 1.0)])
def test_bundled_models_run_a_cycle(path, cycle_time):
    m = load_openbf(path)
    res = Simulation(m).run(max_cycles=1)
    assert res.cycles == 1 and res.times[-1] == pytest.approx(cycle_time)
    p = res.samples[:, :, 0] / MMHG
    assert np.all(np.isfinite(res.samples)) and p.max() > 20.0


# ---------------------------------------------------------------------- errors
def _variant(tmp_path, edit):
    """A copy of ibif.yaml (with its inlet file) changed by ``edit(text) -> text``."""
    shutil.copy(IBIF.parent / "ibif_inlet.dat", tmp_path / "ibif_inlet.dat")
    path = tmp_path / "model.yaml"
    path.write_text(edit(IBIF.read_text()))
    return path


def _error(path):
    with pytest.raises(ScenarioError) as err:
        load_openbf(path)
    return str(err.value)


@pytest.mark.parametrize("edit,field,key", [
    (lambda s: s.replace("  jump: 100", "  jump: 100\n  Cfl: 0.5"), "solver.Cfl", "Cfl"),
    (lambda s: "output_directory: results\n" + s, "output_directory", "output_directory"),
    (lambda s: s.replace("    gamma_profile: 9\n", "    gamma_profile: 9\n    initial_pressure: 0.0\n", 1),
     "network[0] (parent).initial_pressure", "initial_pressure"),
    (lambda s: s.replace("  mu: 4.0e-3", "  mu: 4.0e-3\n  nu: 0.5"), "blood.nu", "nu"),
])
def test_unsupported_key_is_an_error_naming_it(tmp_path, edit, field, key):
    text = _error(_variant(tmp_path, edit))
    assert f"{field}:" in text and f"openBF key {key!r} is not supported" in text


def test_outlet_parameters_on_an_inner_vessel_are_an_error(tmp_path):
    path = _variant(tmp_path, lambda s: s.replace("    gamma_profile: 9\n", "    gamma_profile: 9\n    Rt: 0.5\n", 1))
    text = _error(path)
    assert "network[0] (parent).Rt" in text and "not an outlet" in text


def test_missing_inlet_file_is_named(tmp_path):
    path = tmp_path / "model.yaml"
    path.write_text(IBIF.read_text())
    assert "ibif_inlet.dat" in _error(path) and "not found" in _error(path)


def test_inlet_must_be_node_1(tmp_path):
    text = _error(_variant(tmp_path, lambda s: s.replace("sn: 1", "sn: 7")))
    assert "node 1" in text


def test_rp_rd_taper_and_default_wall(tmp_path):
    def edit(s):
        s = s.replace("    R0: 0.7581e-2\n    h0: 0.9e-3\n", "    Rp: 0.8e-2\n    Rd: 0.7e-2\n", 1)
        return s.replace("  Ccfl: 0.9", "  Ccfl: 0.2")
    m = load_openbf(_variant(tmp_path, edit))
    v = m.vessels[0]
    assert v.is_tapered()
    assert _at(v.A0_at, 0.0) == pytest.approx(math.pi * 0.8e-2 ** 2)
    assert _at(v.A0_at, v.length) == pytest.approx(math.pi * 0.7e-2 ** 2)
    h_d = float(openbf_wall_thickness(0.7e-2))
    assert _at(v.beta_at, v.length) == pytest.approx(math.sqrt(math.pi) * h_d * 500e3 / (math.pi * 0.7e-2 ** 2 * 0.75))
    assert m.run.cfl == 0.2  # a Ccfl below the limit is kept


def test_a_ccfl_above_the_integrators_limit_is_clamped_to_it(tmp_path):
    m = load_openbf(_variant(tmp_path, lambda s: s.replace("  Ccfl: 0.9", "  Ccfl: 1.0")))
    assert m.run.cfl == DEFAULT_LIMIT and m.run.integrator == DEFAULT_INTEGRATOR


def test_impedance_matching_keeps_the_total_and_false_is_accepted_anywhere(tmp_path):
    def edit(s):
        s = s.replace("inlet_impedance_matching: false", "inlet_impedance_matching: true", 1)
        return s.replace("    gamma_profile: 9\n", "    gamma_profile: 9\n    inlet_impedance_matching: false\n", 1)
    m = load_openbf(_variant(tmp_path, edit))
    d1, d2 = [p for p in m.ports if p.kind == "windkessel"]
    v = m.vessels[1]
    Z0 = characteristic_impedance(_at(v.A0_at, v.length), _at(v.beta_at, v.length), RHO)
    assert d1.R == pytest.approx(Z0) and d1.R + d1.R2 == pytest.approx(6.8123e7 + 3.1013e9)
    assert (d2.R, d2.R2) == (6.8123e7, 3.1013e9)  # false: as given


def test_declared_outlet_must_match_its_parameters(tmp_path):
    path = _variant(tmp_path, lambda s: s.replace("    R1: 6.8123e7\n", "    outlet: wk2\n    R1: 6.8123e7\n", 1))
    text = _error(path)
    assert "network[1] (d1).R2" in text and "wk2" in text
