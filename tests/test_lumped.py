"""The 0D models: heart defaults, valve timing and stroke volume, Windkessel exactness, rollback."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hemo_fmu.lumped import (HeartParameters, LeftHeart, Windkessel3, WindkesselParameters,
                             double_hill, double_hill_peak, lumped_check)
from hemo_fmu.units import ML, MMHG, MMHG_S_PER_ML


def test_heart_defaults_give_120_over_80_and_5_L_min():
    """Lumped check: heart + systemic 3-element Windkessel (WindkesselParameters.systemic:
    R1 0.05, R1 + R2 1.2 mmHg s/mL, C 1.4466 mL/mmHg), both stepped explicitly at dt = 0.2 ms,
    15 beats of 0.8 s.  Measured at dt = 0.1 ms, 30 beats: 122/82 mmHg, 5.15 L/min."""
    r = lumped_check(cycles=15, dt=2.0e-4)
    assert 115.0 < r["systolic_mmHg"] < 125.0
    assert 75.0 < r["diastolic_mmHg"] < 85.0
    assert 4.8 < r["cardiac_output_L_min"] < 5.4
    assert 45.0 < r["ESV_mL"] < r["EDV_mL"] < 130.0


def test_activation_is_normalised():
    p = HeartParameters()
    peak = double_hill_peak(p.m1, p.m2, p.tau1, p.tau2)
    x = np.linspace(0.0, 1.0, 200001)
    assert np.max(double_hill(x, p.m1, p.m2, p.tau1, p.tau2)) / peak == pytest.approx(1.0, abs=1e-9)
    heart = LeftHeart()
    assert heart.activation(0.0) == 0.0
    assert heart.elastance(0.0) == pytest.approx(p.E_min)
    assert max(heart.elastance(t) for t in np.linspace(0, p.period, 8001)) == pytest.approx(
        p.E_max, rel=1e-6)
    assert heart.elastance(0.3) == heart.elastance(0.3 + p.period)  # periodic


def test_heart_against_prescribed_aortic_pressure():
    """Constant P_ao, near-ideal valves: SV and valve timing follow from E(t) alone.

    Full filling gives EDV = V0 + P_la/E_min; the valve opens when
    E(t) (EDV - V0) = P_ao and closes at the elastance peak, leaving
    ESV = V0 + P_ao/E_max, so SV = P_la/E_min - P_ao/E_max.
    """
    p = HeartParameters(R_mv=1e-4 * MMHG_S_PER_ML, R_av=1e-3 * MMHG_S_PER_ML)
    heart = LeftHeart(p)
    P_ao = 80.0 * MMHG
    heart.P_ao = P_ao
    dt = 1.0e-5
    T = p.period
    edv = p.V0 + p.P_la_default / p.E_min
    for beat in range(3):
        opened = closed = None
        v_ao0 = heart.state.V_ao
        for k in range(int(round(T / dt))):
            q = max(0.0, (heart.P_lv - P_ao) / p.R_av)
            assert heart.open == (q > 0.0)
            if q > 0.0 and opened is None:
                opened = k * dt
            if q == 0.0 and opened is not None and closed is None:
                closed = k * dt
            heart.Q_ao = q
            heart.step(dt)
        sv = heart.state.V_ao - v_ao0
    e_open = (P_ao / (edv - p.V0) - p.E_min) / (p.E_max - p.E_min)
    t = np.linspace(0.0, 0.5 * T, 200001)
    act = np.array([heart.activation(x) for x in t[::100]])
    t_open = t[::100][np.argmax(act >= e_open)]
    t_peak = t[::100][np.argmax(act)]
    assert sv == pytest.approx(p.P_la_default / p.E_min - P_ao / p.E_max, rel=0.01)
    assert opened == pytest.approx(t_open, abs=2e-3)
    assert closed == pytest.approx(t_peak, abs=5e-3)


def test_heart_volume_balance_is_exact():
    heart = LeftHeart()
    heart.P_ao = 80 * MMHG
    rng = np.random.default_rng(1)
    for k in range(2000):
        heart.Q_ao = max(0.0, (heart.P_lv - 80 * MMHG) / heart.R) if heart.open else 0.0
        heart.step(float(rng.uniform(2e-4, 1.5e-3)))
    s = heart.state
    assert s.V_lv - heart.params.V_lv0 == pytest.approx(s.V_mv - s.V_ao, abs=1e-18)


def test_windkessel_step_response_is_analytic_at_any_step():
    p = WindkesselParameters(R1=1e7, R2=1.5e8, C=1e-8, P_C0=1000.0)
    for h in (1e-4, 1e-3, 0.05):
        wk = Windkessel3(WindkesselParameters(**vars(p)))
        wk.Q = 8e-5
        n = int(round(1.0 / h))
        for _ in range(n):
            wk.step(h)
        tau, p_inf = p.R2 * p.C, p.R2 * 8e-5
        exact = p_inf + (p.P_C0 - p_inf) * math.exp(-1.0 / tau)
        assert wk.P_C == pytest.approx(exact, rel=1e-12)
        assert wk.state.V_in == pytest.approx(wk.state.V_ven + p.C * (wk.P_C - p.P_C0), rel=1e-12)
        assert wk.P_in == pytest.approx(wk.P_C + p.R1 * 8e-5)


@pytest.mark.parametrize("model", ["heart", "windkessel"])
def test_get_set_state_is_exact(model):
    unit = LeftHeart() if model == "heart" else Windkessel3(WindkesselParameters.systemic())
    if model == "heart":
        unit.Q_ao, unit.P_ao = 1e-4, 70 * MMHG
    else:
        unit.Q = 9e-5
    for _ in range(100):
        unit.step(1e-3)
    snap = unit.get_state()
    for _ in range(50):
        unit.step(1e-3)
    first = dict(vars(unit.state))
    unit.set_state(snap)
    for _ in range(50):
        unit.step(1e-3)
    assert dict(vars(unit.state)) == first


def test_parameters_are_checked():
    with pytest.raises(ValueError, match="E_min"):
        LeftHeart(E_min=3.0 * 133.322e6)
    with pytest.raises(ValueError, match="R2"):
        Windkessel3(R2=0.0)
    with pytest.raises(TypeError, match="unknown heart parameter"):
        LeftHeart(Emax=1.0)
    heart = LeftHeart()
    with pytest.raises(ValueError, match="non-finite"):
        heart.Q_ao = float("nan")
        heart.step(1e-3)
    assert HeartParameters().V_lv0 == pytest.approx(HeartParameters().V0 + 10 * MMHG / HeartParameters().E_min)
    assert HeartParameters().R_av == pytest.approx(0.018 * MMHG_S_PER_ML)
    assert 135 * ML == pytest.approx(HeartParameters().V_lv0)
