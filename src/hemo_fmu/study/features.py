"""Summary features of a sample's last cycle at every probe, and pulse-wave velocities.

The last cycle is sampled uniformly, t_k = t_0 + k T / n for k = 0..n (the
point k = n closes the period and is dropped, so means are exact periodic
trapezoid means).  Per probe:

========================  ===========================================================
column                    meaning
========================  ===========================================================
``<probe>.P_sys_mmHg``    systolic pressure, max P over the cycle
``<probe>.P_dia_mmHg``    diastolic pressure, min P over the cycle
``<probe>.P_mean_mmHg``   mean pressure over the cycle
``<probe>.PP_mmHg``       pulse pressure, P_sys - P_dia
``<probe>.Q_mean_ml_s``   mean flow (vessel direction, proximal -> distal)
``<probe>.Q_peak_ml_s``   peak flow, max Q over the cycle
``<probe>.t_foot_s``      time of the foot of the pressure wave after the cycle start
========================  ===========================================================

The foot is found by the intersecting-tangent method (the standard of PWV
measurement, e.g. Chiu et al. 1991; Alastruey 2011 for 1D models): the
tangent at the point of steepest systolic upstroke (max dP/dt, central
differences on the periodic signal) meets the horizontal line through the
diastolic minimum that precedes it (within half a period).  Because the signal
is periodic, a foot is defined modulo T; the feet of one sample are unwrapped
against the first probe's into (t_ref - T/2, t_ref + T/2], so foot-to-foot
delays between probes are the transit times of the wave (valid while they are
below T/2).

``pwv.<name>_m_s`` = path length between two probes / (t_foot(to) - t_foot(from)).
"""
from __future__ import annotations

import math

import numpy as np

from ..units import MMHG

PROBE_FEATURES = ("P_sys_mmHg", "P_dia_mmHg", "P_mean_mmHg", "PP_mmHg", "Q_mean_ml_s",
                  "Q_peak_ml_s", "t_foot_s")
ML = 1.0e-6  # m^3 per mL


def feature_columns(probe_names, pwv=()):
    return ([f"{p}.{f}" for p in probe_names for f in PROBE_FEATURES] +
            [f"pwv.{q.name}_m_s" for q in pwv])


def foot_time(P, period):
    """Foot time in [0, T) - delta (s after the first sample) of one periodic pressure cycle.

    ``P`` holds n samples over one period (without the closing point).  Returns
    NaN when the pressure has no upstroke.
    """
    P = np.asarray(P, dtype=float)
    n = P.shape[0]
    if n < 4 or not np.all(np.isfinite(P)):
        return math.nan
    dt = period / n
    dP = (np.roll(P, -1) - np.roll(P, 1)) / (2.0 * dt)
    k = int(np.argmax(dP))
    slope = dP[k]
    if not slope > 0.0:
        return math.nan
    window = (k - np.arange(0, n // 2 + 1)) % n  # the half period before the upstroke
    p_min = float(np.min(P[window]))
    return k * dt - (P[k] - p_min) / slope


def unwrap_feet(feet, period):
    """Shift each foot by a multiple of T into (ref - T/2, ref + T/2], ref = the first finite one."""
    feet = np.asarray(feet, dtype=float).copy()
    finite = np.flatnonzero(np.isfinite(feet))
    if finite.size == 0:
        return feet
    ref = feet[finite[0]]
    d = feet[finite] - ref
    feet[finite] = ref + d - period * np.ceil((d - 0.5 * period) / period)
    return feet


def probe_features(P, Q, period):
    """Pressure and flow features of one probe (P [Pa], Q [m^3/s], n samples of one period)."""
    P = np.asarray(P, dtype=float)
    Q = np.asarray(Q, dtype=float)
    sys_, dia = float(np.max(P)) / MMHG, float(np.min(P)) / MMHG
    return {"P_sys_mmHg": sys_, "P_dia_mmHg": dia, "P_mean_mmHg": float(np.mean(P)) / MMHG,
            "PP_mmHg": sys_ - dia, "Q_mean_ml_s": float(np.mean(Q)) / ML,
            "Q_peak_ml_s": float(np.max(Q)) / ML, "t_foot_s": foot_time(P, period)}


def sample_features(times, P, Q, probe_names, pwv=(), distance=None):
    """All feature columns of one sample.

    times: (n + 1,) the last cycle including its closing point; P, Q: (n + 1, n_probes).
    ``distance(a, b)`` gives the path length [m] between two probes (for PWV pairs
    without an explicit distance).
    """
    times = np.asarray(times, dtype=float)
    period = float(times[-1] - times[0])
    n = times.shape[0] - 1
    out = {}
    feet = []
    for k, name in enumerate(probe_names):
        f = probe_features(P[:n, k], Q[:n, k], period)
        feet.append(f["t_foot_s"])
        for key, v in f.items():
            out[f"{name}.{key}"] = v
    for name, t in zip(probe_names, unwrap_feet(feet, period)):
        out[f"{name}.t_foot_s"] = float(t)
    for q in pwv:
        delay = out[f"{q.end}.t_foot_s"] - out[f"{q.start}.t_foot_s"]
        length = q.distance if q.distance is not None else distance(q.start, q.end)
        out[f"pwv.{q.name}_m_s"] = float(length / delay) if delay > 0 else math.nan
    return out
