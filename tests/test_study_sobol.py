"""Sobol' indices and designs, checked on analytic functions (no solver involved)."""
import math

import numpy as np
import pytest

from hemo_fmu.study import make_design, saltelli_matrices, sobol_indices, study_from_dict, study_sobol_indices
from hemo_fmu.study.sobol import saltelli_split
from support.ishigami import ishigami, ishigami_indices

PI = math.pi


def _study(design="sobol", samples=1024, seed=7, params=None):
    params = params or [{"name": f"x{i + 1}", "type": "E",
                         "distribution": {"kind": "uniform", "low": -PI, "high": PI}} for i in range(3)]
    head = {"base": "none.toml", "design": design}
    if samples is not None:
        head["samples"] = samples
    if seed is not None:
        head["seed"] = seed
    return study_from_dict({"study": head, "parameters": params})


def test_ishigami_indices_match_analytic_values_within_sampling_error():
    N = 2 ** 13
    design = make_design(_study(samples=N, seed=11))
    assert design.n_samples == N * 5
    y = ishigami(design.values)
    fA, fB, fAB = saltelli_split(y, design.blocks, design.parameter_names, N)
    res = sobol_indices(fA, fB, fAB, n_boot=300, seed=1)
    S1_exact, ST_exact = ishigami_indices()
    # the published values (Saltelli et al. 2010 / Sobol' 2001 for a = 7, b = 0.1)
    assert np.allclose(S1_exact, [0.3139, 0.4424, 0.0], atol=1e-4)
    assert np.allclose(ST_exact, [0.5576, 0.4424, 0.2437], atol=1e-4)
    for key, exact in (("S1", S1_exact), ("ST", ST_exact)):
        se = res[f"{key}_conf"] / 1.96
        assert np.all(se < 0.03), (key, se)  # the check is not vacuous
        assert np.all(np.abs(res[key] - exact) < 3.0 * se + 1e-3), (key, res[key], exact, se)
        # scrambled Sobol' points converge faster than the bootstrap (i.i.d.) error says
        assert np.all(np.abs(res[key] - exact) < 0.02), (key, res[key], exact)


def test_indices_of_an_additive_linear_function():
    # f = sum a_i x_i with x_i ~ U(0, 1): S1_i = ST_i = a_i^2 / sum a^2 (no interactions)
    a = np.array([1.0, 2.0, 3.0])
    N = 2 ** 12
    A, B, AB = saltelli_matrices(N, 3, seed=3)
    res = sobol_indices(A @ a, B @ a, AB @ a, n_boot=200)
    exact = a ** 2 / np.sum(a ** 2)
    assert np.allclose(res["S1"], exact, atol=0.03)
    assert np.allclose(res["ST"], exact, atol=0.03)


def test_saltelli_matrices_structure_and_reproducibility():
    A, B, AB = saltelli_matrices(64, 3, seed=5)
    A2, B2, AB2 = saltelli_matrices(64, 3, seed=5)
    assert np.array_equal(A, A2) and np.array_equal(AB, AB2)
    assert not np.array_equal(A, saltelli_matrices(64, 3, seed=6)[0])
    for i in range(3):
        assert np.array_equal(AB[i][:, i], B[:, i])
        others = [j for j in range(3) if j != i]
        assert np.array_equal(AB[i][:, others], A[:, others])
    # Sobol' points in base 2: each coordinate has exactly one point per 1/64 interval
    for col in np.hstack([A, B]).T:
        assert np.array_equal(np.sort(np.floor(col * 64)), np.arange(64))


def test_failed_samples_drop_their_whole_saltelli_row():
    N = 256
    study = _study(samples=N, seed=2)
    design = make_design(study)
    y = ishigami(design.values)
    rows = [{"id": k, "status": "ok", "f": float(v)} for k, v in enumerate(y)]
    rows[2 * N + 5]["status"] = "failed"  # AB_1 of base row 5
    del rows[N + 7]  # B of base row 7 has no result yet
    out = study_sobol_indices(rows, design, ["f"], n_boot=50)
    assert [r["rows_used"] for r in out] == [N - 2] * 3
    assert [r["parameter"] for r in out] == ["x1", "x2", "x3"]


def test_constant_output_gives_nan_indices():
    res = sobol_indices(np.ones(8), np.ones(8), np.ones((2, 8)), n_boot=10)
    assert np.all(np.isnan(res["S1"])) and np.all(np.isnan(res["ST"]))


def test_lhs_is_stratified_and_distributions_map_through_ppf():
    params = [{"name": "u", "type": "E", "distribution": {"kind": "uniform", "low": 2.0, "high": 4.0}},
              {"name": "ln", "type": "R2", "distribution": {"kind": "lognormal", "median": 3.0, "sigma": 0.2}},
              {"name": "nrm", "type": "C", "distribution": {"kind": "normal", "mean": 1.0, "std": 0.1}},
              {"name": "lu", "type": "Rt", "mode": "value",
               "distribution": {"kind": "loguniform", "low": 0.1, "high": 10.0}}]
    design = make_design(_study(design="lhs", samples=200, seed=4, params=params))
    v = design.values
    assert v.shape == (200, 4)
    # one point in each of the 200 equal-probability strata of every parameter
    assert np.array_equal(np.sort(np.floor((v[:, 0] - 2.0) / 2.0 * 200)), np.arange(200))
    assert np.array_equal(np.sort(np.floor(np.log10(v[:, 3]) / 2.0 * 200 + 100)), np.arange(200))
    assert abs(np.median(v[:, 1]) - 3.0) < 0.05
    assert abs(np.mean(v[:, 2]) - 1.0) < 0.01 and abs(np.std(v[:, 2]) - 0.1) < 0.01
    again = make_design(_study(design="lhs", samples=200, seed=4, params=params))
    assert np.array_equal(v, again.values)


def test_grid_and_list_designs():
    params = [{"name": "a", "type": "E", "values": [1.0, 2.0]},
              {"name": "b", "type": "R2", "grid": {"low": 10.0, "high": 30.0, "n": 3}}]
    grid = make_design(_study(design="grid", samples=None, seed=None, params=params))
    assert grid.values.tolist() == [[1, 10], [1, 20], [1, 30], [2, 10], [2, 20], [2, 30]]
    params[1] = {"name": "b", "type": "R2", "values": [5.0, 6.0]}
    lst = make_design(_study(design="list", samples=None, seed=None, params=params))
    assert lst.values.tolist() == [[1, 5], [2, 6]]
    assert lst.sample(1) == {"a": 2.0, "b": 6.0}


def test_sobol_design_needs_a_power_of_two():
    from hemo_fmu.study import StudyError
    with pytest.raises(StudyError, match="power of 2"):
        _study(samples=100)


def test_a_large_mean_does_not_inflate_the_first_order_error():
    # f + 1000 has the same indices; the centred estimator keeps its error as small as for f
    N = 2 ** 10
    A, B, AB = saltelli_matrices(N, 3, seed=9)
    f = lambda u: ishigami(-PI + 2 * PI * u)
    plain = sobol_indices(f(A), f(B), np.array([f(AB[i]) for i in range(3)]), n_boot=200)
    shifted = sobol_indices(f(A) + 1e3, f(B) + 1e3, np.array([f(AB[i]) + 1e3 for i in range(3)]), n_boot=200)
    assert np.allclose(shifted["S1"], plain["S1"], atol=1e-9)
    assert np.allclose(shifted["S1_conf"], plain["S1_conf"], rtol=1e-6)
    assert np.allclose(shifted["ST"], plain["ST"], rtol=1e-9)
