"""The Ishigami function and its analytic Sobol' indices, the usual check of a Sobol' code
(tests/test_study_sobol.py): the expected values come from the formula, not from the code
under test."""
from __future__ import annotations

import math

import numpy as np


def ishigami(x, a=7.0, b=0.1):
    """Ishigami function on [-pi, pi]^3 (Ishigami & Homma 1990), the usual check of Sobol' codes."""
    x = np.atleast_2d(x)
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices(a=7.0, b=0.1):
    """Analytic (S1, ST) of the Ishigami function for x_i ~ U(-pi, pi)."""
    pi = math.pi
    V1 = 0.5 * (1.0 + b * pi ** 4 / 5.0) ** 2
    V2 = a * a / 8.0
    V13 = b * b * pi ** 8 * (1.0 / 18.0 - 1.0 / 50.0)
    V = V1 + V2 + V13
    S1 = np.array([V1, V2, 0.0]) / V
    ST = np.array([V1 + V13, V2, V13]) / V
    return S1, ST
