"""Sobol' sensitivity indices from Saltelli's design (see sampling.py for the design).

With f_A, f_B the outputs on the rows of A and B and f_ABi those on AB_i
(A with column i from B), all of length N:

* total variance   V    = Var([f_A, f_B])  (the 2N outputs, population variance)
* first order      S_i  = (1/N) sum_j (f_B,j - m) (f_ABi,j - f_A,j) / V,  m = mean([f_A, f_B])
                          (Saltelli et al. 2010, Comput. Phys. Commun. 181:259, table 2 (b))
* total effect     ST_i = (1/(2N)) sum_j (f_A,j - f_ABi,j)^2 / V
                          (Jansen 1999, Comput. Phys. Commun. 117:35; Saltelli 2010 table 2 (f))

The outputs are centred first (f - mean([f_A, f_B]) in S_i): the estimator is
unbiased for any shift of f, but its variance grows with mean(f)^2, and a
pressure of 100 +- 10 mmHg would otherwise need ~100 times more samples.

Confidence half-widths are bootstrap estimates: the rows j are resampled with
replacement ``n_boot`` times (seeded), and ``conf = z * std`` of the
bootstrapped indices with z the normal quantile of the confidence level
(0.95 -> 1.96), as in SALib.

In a study, a base row j is used for a feature only if all its d + 2 samples
(A_j, B_j, AB_1j, ..., AB_dj) succeeded and gave a finite value; the rest are
dropped together, so a failed sample never biases the estimators, and the
number of rows used is reported.
"""
from __future__ import annotations

import math

import numpy as np


def _indices(fA, fB, fABi, V):
    m = 0.5 * (np.mean(fA, axis=-1, keepdims=True) + np.mean(fB, axis=-1, keepdims=True))
    S1 = np.mean((fB - m) * (fABi - fA), axis=-1) / V
    ST = 0.5 * np.mean((fA - fABi) ** 2, axis=-1) / V
    return S1, ST


def sobol_indices(fA, fB, fAB, n_boot=1000, confidence=0.95, seed=0):
    """First-order (Saltelli 2010) and total (Jansen) indices with bootstrap confidence.

    fA, fB: shape (N,); fAB: shape (d, N).  Returns a dict of arrays of length d:
    S1, S1_conf, ST, ST_conf (NaN when the output does not vary).
    """
    from scipy import stats
    fA, fB = np.asarray(fA, dtype=float), np.asarray(fB, dtype=float)
    fAB = np.atleast_2d(np.asarray(fAB, dtype=float))
    d, n = fAB.shape
    nan = np.full(d, math.nan)
    if n < 2:
        return {"S1": nan, "S1_conf": nan, "ST": nan, "ST_conf": nan}
    V = np.var(np.concatenate([fA, fB]))
    if not V > 0:
        return {"S1": nan, "S1_conf": nan, "ST": nan, "ST_conf": nan}
    S1, ST = _indices(fA, fB, fAB, V)
    z = stats.norm.ppf(0.5 + confidence / 2.0)
    rng = np.random.default_rng(seed)
    r = rng.integers(0, n, size=(n_boot, n))
    Vb = np.var(np.concatenate([fA[r], fB[r]], axis=1), axis=1)
    S1_conf, ST_conf = np.empty(d), np.empty(d)
    with np.errstate(divide="ignore", invalid="ignore"):
        for i in range(d):
            s1b, stb = _indices(fA[r], fB[r], fAB[i][r], Vb)
            S1_conf[i] = z * np.nanstd(s1b, ddof=1)
            ST_conf[i] = z * np.nanstd(stb, ddof=1)
    return {"S1": S1, "S1_conf": S1_conf, "ST": ST, "ST_conf": ST_conf}


def saltelli_split(values, blocks, parameter_names, base_size):
    """(fA, fB, fAB) from study outputs in design order, NaN where a sample has no value."""
    values = np.asarray(values, dtype=float)
    n, d = base_size, len(parameter_names)
    if values.shape[0] != n * (d + 2):
        raise ValueError(f"{values.shape[0]} outputs for a Saltelli design of N = {n}, d = {d}")
    expected = ["A"] * n + ["B"] * n + [f"AB:{p}" for p in parameter_names for _ in range(n)]
    if blocks is not None and list(blocks) != expected:
        raise ValueError("the samples are not in Saltelli order [A; B; AB_1; ...; AB_d]")
    return values[:n], values[n:2 * n], values[2 * n:].reshape(d, n)


def study_sobol_indices(rows, design, features, n_boot=1000, confidence=0.95, seed=0):
    """Indices for each feature column of a Saltelli study; rows are the study's table rows.

    Returns a list of dicts: feature, parameter, S1, S1_conf, ST, ST_conf, rows_used.
    """
    n, names = design.base_size, design.parameter_names
    by_id = {int(r["id"]): r for r in rows}
    out = []
    for feature in features:
        f = np.full(design.n_samples, math.nan)
        for k in range(design.n_samples):
            r = by_id.get(k)
            if r is not None and r.get("status") == "ok":
                v = r.get(feature)
                if isinstance(v, (int, float)) and not isinstance(v, bool):
                    f[k] = v
        fA, fB, fAB = saltelli_split(f, design.blocks, names, n)
        ok = np.isfinite(fA) & np.isfinite(fB) & np.all(np.isfinite(fAB), axis=0)
        res = sobol_indices(fA[ok], fB[ok], fAB[:, ok], n_boot=n_boot, confidence=confidence, seed=seed)
        for i, p in enumerate(names):
            out.append({"feature": feature, "parameter": p,
                        "S1": float(res["S1"][i]), "S1_conf": float(res["S1_conf"][i]),
                        "ST": float(res["ST"][i]), "ST_conf": float(res["ST_conf"][i]),
                        "rows_used": int(ok.sum())})
    return out
