"""The layout fill of the C core (native/core/layout_rows.c, hemo_layout.h).

* The layouts it fills are the ones the Python formulas gave (tests/reference/
  layout_python.npz, recorded by tests/support/layout_cases.py before the formulas moved):
  every array bit for bit, but the entries of libm's pow() and exp() (the power law's A0^m
  and G, Olufsen's exp, Young-Tsai's powers), which may differ from numpy's in the last
  bits on another libm: those within 4 ulp.  Measured on x86-64 glibc: all bit-identical.
* Facts that could fail: c0^2 = G A0^m / (2 rho) per cell for every law; a tapered vessel
  at rest stays at rest (and does not without the balance row); the Young-Tsai
  coefficients of a changed area ratio, rho and mu are their formulas; Gamma(z) scaled to
  its midpoint value, or replaced when uniform; the invalid inputs are refused with one
  line; the fill is reentrant; the primary arrays round-trip through an .npz file.
"""
from __future__ import annotations

import ctypes
import math
import threading

import numpy as np
import pytest

from hemo_fmu import core, ports as P, rows as K
from hemo_fmu.errors import SimulationError
from hemo_fmu.model import Blood, Model, Port, Vessel
from hemo_fmu.network import LayoutParameters, PrimaryLayout, build_layout, probe_arrays
from hemo_fmu.profiles import Linear, RadiusArea
from hemo_fmu.simulation import Simulation
from tests.support import layout_cases as L

REF = np.load(L.REFERENCE)
ULP_TOL = 4 * np.finfo(float).eps  # relative: 4 ulp
# the cases whose rows take libm's pow() or exp() (tube laws; stenoses: Young-Tsai's powers)
LIBM_CASES = {"cca_olufsen", "cca_power", "tree_cca_power", "tree_cca_olufsen", "cca_stenosis",
              "tree_cca_stenosis"}


def _compare(name, arrays):
    """[(array, max relative difference)] of the arrays that are not bit-identical."""
    differ = []
    for key, mine in arrays.items():
        ref = REF[f"{name}/{key}"]
        assert mine.shape == ref.shape, (name, key)
        if np.array_equal(mine, ref, equal_nan=True):
            continue
        assert mine.dtype.kind == "f", (name, key, "integers differ")
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(mine == ref, 0.0, np.abs(mine - ref) / np.abs(ref))
        differ.append((key, float(np.max(rel))))
    return differ


def _check(name, arrays):
    differ = _compare(name, arrays)
    print(f"{name}: {'bit-identical' if not differ else differ}")
    if name in LIBM_CASES:
        assert all(rel <= ULP_TOL for _, rel in differ), differ
    else:
        assert not differ


@pytest.mark.parametrize("name", [n for n, _ in L.model_cases()])
def test_the_fill_gives_the_recorded_python_layout(name):
    make = dict(L.model_cases())[name]
    model = make()
    lay = build_layout(model)
    arrays = L.arrays_of(lay, model)
    arrays["layout_probe_par"] = lay.probe_par  # what Simulation reads: the same numbers
    REF_PROBE = REF[f"{name}/probe_par"]
    assert np.array_equal(arrays.pop("layout_probe_par"), REF_PROBE) or name in LIBM_CASES
    _check(name, arrays)


@pytest.mark.parametrize("case", L.tree_cases(), ids=[c[0] for c in L.tree_cases()])
def test_a_tree_units_parameters_give_the_recorded_python_layout(case):
    name, make, fixed, tunable = case
    unit = L.tree_unit(make, fixed, tunable)
    arrays = L.arrays_of(unit.sim.layout, unit.sim.model)
    _check(name, arrays)
    # the simulation's probe rows are the refilled ones (before the fill they kept the
    # Gamma the network was built with)
    assert unit.sim._pr_par is unit.sim.layout.probe_par
    assert np.allclose(unit.sim._pr_par, REF[f"{name}/probe_par"], rtol=ULP_TOL, atol=0.0)


@pytest.mark.parametrize("law", ["elastic", "olufsen", "power"])
def test_the_rest_wave_speed_is_the_law_of_every_cell(law):
    model = L._load("circle_of_willis")
    for v in model.vessels:
        v.law = law
        if law == "power":  # m = rho c0^2 / (p0 - P_collapse) of a few (at p0 = 0 it is
            v.p0 = 1.3e4    # 20-200, and A0^m underflows: a model's problem, not the fill's)
    model.blood.rho = 1043.0
    lay = build_layout(model)
    cp = lay.cp
    assert np.all(np.isfinite(cp)) and np.all(np.isfinite(lay.ep))
    c2 = cp[K.C_BETA] * cp[K.C_A0] ** cp[K.C_M] / (2.0 * model.blood.rho)
    assert np.allclose(cp[K.C_C0] ** 2, c2, rtol=1e-13, atol=0.0)
    assert np.allclose(cp[K.C_SQRTA0], cp[K.C_A0] ** cp[K.C_M], rtol=1e-13, atol=0.0)
    ep = lay.ep  # and at the ends, from the end faces
    assert np.allclose(ep[P.E_C0] ** 2, ep[P.E_BETA] * ep[P.E_A0] ** ep[P.E_M] / (2.0 * model.blood.rho),
                       rtol=1e-13, atol=0.0)
    expected_m = {"elastic": 0.5, "olufsen": -0.5}.get(law)
    if expected_m is not None:
        assert np.all(cp[K.C_M] == expected_m)
    else:  # the power law's m = rho c0^2 / (p0 - P_collapse)
        for v, vessel in enumerate(model.vessels):
            s = lay.cells_of(vessel.name)
            m = model.blood.rho * cp[K.C_C0, s] ** 2 / (vessel.p0 - vessel.P_collapse)
            assert np.allclose(cp[K.C_M, s], m, rtol=1e-13)


def _tapered_model(n_cells=40):
    """One strongly tapered vessel closed at both ends (no flow in or out)."""
    vessel = Vessel(name="t", length=0.2, n_cells=n_cells,
                    A0=RadiusArea(Linear(6e-3, 2.5e-3)), beta=Linear(2.0e7, 9.0e7))
    ports = [Port(name="in", vessel="t", end="proximal", kind="flow", value=0.0),
             Port(name="out", vessel="t", end="distal", kind="flow", value=0.0)]
    model = Model(name="taper", blood=Blood(), vessels=[vessel], ports=ports)
    model.run.end_time = 0.05
    model.run.initial = "rest"
    return model


def _rest_drift(sim, t_end=0.05):
    sim.advance(t_end)
    lay = sim.layout
    return (float(np.max(np.abs(sim.A - lay.cp[K.C_A0]) / lay.cp[K.C_A0])),
            float(np.max(np.abs(sim.Q))))


def test_a_tapered_vessel_at_rest_stays_at_rest():
    sim = Simulation(_tapered_model())
    assert np.all(sim.layout.cp[K.C_TAPER] == 1.0) and np.any(sim.layout.cp[K.C_BAL] != 0.0)
    dA, Q = _rest_drift(sim)
    assert dA < 1e-12 and Q < 1e-15, (dA, Q)
    # without the rest-state balance the taper source moves it: the check can fail
    bare = Simulation(_tapered_model())
    bare.layout.cp[K.C_BAL] = 0.0
    dA0, Q0 = _rest_drift(bare)
    assert dA0 > 1e3 * max(dA, 1e-16) and Q0 > 1e-12, (dA0, Q0)


def test_the_young_tsai_rows_are_the_formula_at_the_parameters():
    unit = L.tree_unit(lambda: L._load("cca_stenosis"), {"blood.rho": 1030.0, "blood.mu": 3.1e-3},
                       {"$0.area_ratio": 0.3})
    st = unit.base_model.stenoses[0]
    ep, lay = unit.sim.layout.ep, unit.sim.layout
    e = lay.node_end[lay.node_ptr[len(unit.base_model.junctions)]]
    rho, mu, A0 = 1030.0, 3.1e-3, st.A0
    A_s = 0.3 * A0
    r0 = math.sqrt(A0 / math.pi)
    Kv = 32.0 * st.length / (2.0 * r0) * (A0 / A_s) ** 2 if st.Kv is None else st.Kv
    Rv = Kv * mu / (2.0 * math.pi * r0 ** 3)
    Rt = st.Kt * rho / (2.0 * A0 ** 2) * (A0 / A_s - 1.0) ** 2
    assert ep[P.E_STEN, e] == 1.0 and np.count_nonzero(ep[P.E_STEN]) == 1
    assert math.isclose(ep[P.E_STEN_RV, e], Rv, rel_tol=1e-14)
    assert math.isclose(ep[P.E_STEN_RT, e], Rt, rel_tol=1e-14)
    assert math.isclose(ep[P.E_STEN_L, e], st.Ku * rho * st.length / A0, rel_tol=1e-14)
    Q = 5e-6  # the drop at a test flow: R_v Q + R_t |Q| Q
    drop = ep[P.E_STEN_RV, e] * Q + ep[P.E_STEN_RT, e] * Q * Q
    assert math.isclose(drop, Rv * Q + Rt * Q * Q, rel_tol=1e-14)
    # a stiffer throat between steps: the rows follow
    unit.set(f"{st.name}.area_ratio", 0.6)
    unit.apply_pending()
    assert ep[P.E_STEN_RT, e] < Rt / 10


def test_gamma_is_scaled_to_its_midpoint_value_or_replaced_when_uniform():
    model = L._tapered_gamma()
    tapered = L._tapered(model)[0]
    unit = L.tree_unit(lambda: model, {}, {"@0.Gamma": 3500.0, "#0.Gamma": 3000.0})
    lay = unit.sim.layout
    v = lay.vessel_index[tapered.name]
    f = np.arange(lay.vstart[v] + v, lay.vstart[v] + v + lay.vn[v] + 1)
    gamma = lay.fp[K.F_VISC, f] * lay.fp[K.F_A0, f]  # Gamma(z) at the faces
    z = np.linspace(0.0, tapered.length, lay.vn[v] + 1)
    assert math.isclose(np.interp(0.5 * tapered.length, z, gamma), 3500.0, rel_tol=1e-12)
    assert math.isclose(gamma[-1] / gamma[0], 4500.0 / 2000.0, rel_tol=1e-12)  # its shape kept
    assert np.all(lay.cp[K.C_VISC, lay.cells_of(tapered.name)] == K.VISC_KELVIN_VOIGT)
    first = lay.cells_of(model.vessels[0].name)  # openBF's term, uniform: replaced
    cv = lay.cp[K.C_CV, first] * model.blood.rho * np.sqrt(lay.cp[K.C_A0, first])
    assert np.allclose(cv, 3000.0, rtol=1e-14)
    unit.set(f"{tapered.name}.Gamma", 0.0)  # 0: an elastic wall
    unit.apply_pending()
    assert np.all(lay.fp[K.F_VISC, f] == 0.0) and np.all(lay.cp[K.C_VISC, lay.cells_of(tapered.name)] == 0)


def _fill(primary, params, **change):
    p = dict(params.arrays())
    p.update(change)
    lay_cp = np.zeros((K.N_CELL_PARAMS, primary.cell_A0.shape[0]))
    lay_fp = np.zeros((K.N_FACE_PARAMS, primary.face_A0.shape[0]))
    ep = primary.end_rows.copy()
    pp = np.zeros((primary.probe_vessel.shape[0], K.N_PROBE_PAR))
    ev = np.zeros((2, ep.shape[1]))
    core.layout_fill(primary.arrays(), p, lay_cp, lay_fp, ep, pp, ev)
    return lay_cp, lay_fp, ep, pp, ev


def test_invalid_inputs_are_refused_with_one_line():
    model = L._load("cca_stenosis")
    primary, params = PrimaryLayout.from_model(model), LayoutParameters.of_model(model)
    bad = [
        ({"rho": 0.0}, "blood.rho: must be a positive number"),
        ({"mu": -1.0}, "blood.mu: must be a number >= 0"),
        ({"beta_scale": np.array([1.0, 0.0])}, "vessel 1: its beta scale must be a positive number"),
        ({"beta_scale": np.array([np.nan, 1.0])}, "vessel 0: its beta scale"),
        ({"Gamma": np.array([-1.0, 0.0])}, "vessel 0: its Gamma must be a number >= 0"),
        ({"area_ratio": np.array([1.5])}, "stenosis 0: its area ratio A_s / A0 must be in (0, 1]"),
        ({"area_ratio": np.array([0.0])}, "stenosis 0: its area ratio"),
    ]
    for change, message in bad:
        with pytest.raises(core.LayoutInvalid) as exc:
            _fill(primary, params, **change)
        assert str(exc.value).startswith(message) and "\n" not in str(exc.value), (change, exc.value)
    negative = PrimaryLayout.from_arrays(dict(primary.arrays(), cell_beta=-primary.cell_beta))
    with pytest.raises(core.LayoutInvalid, match="vessel 0: its stiffness beta .* not a positive"):
        _fill(negative, params)
    # the tapered vessel with another law, as build_layout says it (the vessel by name)
    tapered = _tapered_model()
    tapered.vessels[0].law = "olufsen"
    with pytest.raises(SimulationError, match="vessel 't': a tapered vessel with the 'olufsen' "
                       "tube law is not supported .* Fix: "):
        build_layout(tapered)
    with pytest.raises(SimulationError, match="stenosis 's': its area_ratio|area_ratio"):
        Simulation(model).set_stenosis(model.stenoses[0].name, 1.5)


def test_the_message_fits_the_callers_buffer_and_may_be_absent():
    model = L._load("cca")
    primary, params = PrimaryLayout.from_model(model), LayoutParameters.of_model(model)
    lib = core.library()
    p, kept = core._primary_struct(primary.arrays())
    par, kept_par = core._params_struct(**dict(params.arrays(), rho=-1.0))
    out = [np.zeros((K.N_CELL_PARAMS, primary.cell_A0.shape[0])),
           np.zeros((K.N_FACE_PARAMS, primary.face_A0.shape[0])), primary.end_rows.copy(),
           np.zeros((primary.probe_vessel.shape[0], K.N_PROBE_PAR)), np.zeros((2, 2))]
    ptrs = [a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in out]
    small = ctypes.create_string_buffer(b"\xff" * 12, 12)
    assert lib.hemo_layout_fill(ctypes.byref(p), ctypes.byref(par), *ptrs, small, 12) == 1
    assert small.raw[11] == 0 and small.value == b"blood.rho: "
    assert lib.hemo_layout_fill(ctypes.byref(p), ctypes.byref(par), *ptrs, None, 0) == 1
    del kept, kept_par


def test_the_fill_is_reentrant():
    model = L._load(L.ADAN)
    primary, params = PrimaryLayout.from_model(model), LayoutParameters.of_model(model)
    expected = _fill(primary, params)
    results = [None] * 4

    def work(k):
        for _ in range(5):
            results[k] = _fill(primary, params)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        assert all(np.array_equal(a, b) for a, b in zip(r, expected))


def test_the_primary_arrays_round_trip_through_a_file(tmp_path):
    """What a native FMU carries: the arrays of arrays(), float64 / int64, C-ordered."""
    model = L._tapered_gamma()
    primary = PrimaryLayout.from_model(model)
    arrays = primary.arrays()
    for name, a in arrays.items():
        assert a.dtype in (np.float64, np.int64) and a.flags.c_contiguous, name
    for name in core.PRIMARY_FIELDS:
        assert name in arrays
    np.savez(tmp_path / "primary.npz", **arrays)
    with np.load(tmp_path / "primary.npz") as data:
        again = PrimaryLayout.from_arrays({k: data[k] for k in data.files})
    a, b = build_layout(model), build_layout(model, primary=again)
    for name in ("cp", "fp", "ep", "probe_par", "end_visc"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_probe_arrays_of_extra_points_are_the_core_rows():
    model = L._load("aortic_bifurcation_visco")
    lay = build_layout(model)
    mids = L.midpoints(model)
    idx, w, par = probe_arrays(lay, model, mids)
    assert np.array_equal(idx, lay.probe_cells) and np.array_equal(w, lay.probe_weights)
    assert np.array_equal(par, lay.probe_par)
    assert np.all(par[:, K.PR_VISC_TERM] == K.VISC_KELVIN_VOIGT) and np.all(par[:, K.PR_VISC_K] > 0)
