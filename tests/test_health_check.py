"""The core's per-vessel health check (faces_health, native/core/fluxes.c) on the faces' bit
patterns.

It must say exactly what the plain floating-point rule says: -1 when any interior face has a
spectral radius or a subsonic margin that is not > 0 (NaN of either sign, zero of either
sign, negative), else the largest spectral radius (+inf passes, as it passes lam > 0; the
time step then refuses it).  The rule is written here in floats, independently.
"""
from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings, strategies as st

from hemo_fmu.core import faces_health as _face_health

BAD = [math.nan, -math.nan, 0.0, -0.0, -1.0, -math.inf, -5e-324]
POSITIVE = st.floats(min_value=5e-324, max_value=1e308, allow_nan=False)


def _rule(f0, n, lam, sub):
    """The health check in floating point (the rule before the bit version)."""
    lam_max = 0.0
    for f in range(f0 + 1, f0 + n):
        if not (lam[f] > 0.0) or not (sub[f] > 0.0):
            return -1.0
        lam_max = max(lam_max, lam[f])
    return lam_max


@settings(deadline=None, max_examples=300)  # a test of numbers, not of time
@given(values=st.lists(st.tuples(POSITIVE, POSITIVE), min_size=2, max_size=40),
       where=st.integers(0, 39), bad=st.sampled_from(BAD + [math.inf, None]),
       in_sub=st.booleans(), f0=st.integers(0, 3))
def test_health_check_follows_the_floating_point_rule(values, where, bad, in_sub, f0):
    n = len(values) - 1  # faces f0 .. f0 + n; the interior ones are f0+1 .. f0+n-1
    lam = np.full(f0 + n + 2, math.nan)  # faces outside the vessel: never read
    sub = np.full(f0 + n + 2, math.nan)
    lam[f0:f0 + n + 1] = [v[0] for v in values]
    sub[f0:f0 + n + 1] = [v[1] for v in values]
    if bad is not None and n > 1:
        f = f0 + 1 + where % (n - 1)
        (sub if in_sub else lam)[f] = bad
    got = _face_health(f0, n, lam, sub)
    want = _rule(f0, n, lam, sub)
    assert got == want or (math.isnan(got) and math.isnan(want)), (got, want)


def test_a_vessel_of_one_cell_has_no_interior_face():
    lam = np.array([math.nan, math.nan])
    assert _face_health(0, 1, lam, lam.copy()) == 0.0
