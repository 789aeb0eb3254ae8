"""The venous/pulmonary return unit: the model in-process and as an FMU.

* in-process: the unit's volume changes by exactly (sum Q_in - Q_mv) h (round-off, 1e-15 of
  its volume over 2000 steps); the right ventricle pumps when driven by the activation;
* the FMU (built from scratch) passes fmpy's validation, reproduces the in-process model bit
  for bit under the same inputs, rolls back exactly (get state, step, set state, step again),
  and reports a failing step as an error status with its message in the log.
"""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from hemo_fmu.lumped.venous_return import VenousReturn, VenousReturnParameters

from hemo_fmu.units import MMHG  # noqa: E402  (Pa per mmHg: one constant for the package and its tests)


@pytest.fixture(scope="module")
def venous_fmu(tmp_path_factory):
    from hemo_fmu.fmu import build_venous_return
    return build_venous_return(tmp_path_factory.mktemp("venous") / "venous_return.fmu", n_inlets=2)


def _drive(unit, n, h=1e-3):
    out = []
    for k in range(n):
        t = k * h
        unit.set_inflows([8e-5 * (1 + np.sin(2 * np.pi * t)), 2e-5])
        unit.Q_mv = 2.5e-4 if (t % 0.8) > 0.45 else 0.0
        unit.step(h)
        out.append((unit.P_sv, unit.P_la, unit.total_volume))
    return np.array(out)


def test_volume_balance_is_exact():
    u = VenousReturn(n_inlets=2)
    V0 = u.total_volume
    _drive(u, 2000)
    s = u.state
    balance = u.total_volume - (V0 + s.V_in - s.V_out)
    assert abs(balance) < 1e-15 * V0 * 2000 ** 0.5, balance
    assert s.V_in > 0 and s.V_out > 0


def test_right_ventricle_pumps_into_the_lungs():
    u = VenousReturn(n_inlets=1)
    u.set_inflows([5.0 * 1e-3 / 60])  # 5 L/min in, nothing drawn from the left atrium
    u.Q_mv = 0.0
    P_pa0 = u.P_pa
    pa, rv = [], []
    for _ in range(1600):  # two beats
        u.step(1e-3)
        pa.append(u.P_pa)
        rv.append(u.state.V_rv)
    assert max(pa) > P_pa0 + 2 * MMHG  # systolic rise in the pulmonary arteries
    assert max(rv) - min(rv) > 20e-6  # a right-ventricular stroke volume of > 20 mL
    assert u.state.Q_pul > 0


def test_parameters_are_checked():
    with pytest.raises(ValueError, match="E_sv"):
        VenousReturn(VenousReturnParameters(E_sv=-1.0))
    u = VenousReturn(n_inlets=1)
    u.Q_mv = 1.0  # 1 m^3/s drains the lungs in a step
    with pytest.raises(ValueError, match="pulmonary veins"):
        u.step(1e-2)


def test_fmu_validates(venous_fmu):
    out = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", str(venous_fmu)],
                         capture_output=True, text=True)
    assert "No problems found" in out.stdout, out.stdout + out.stderr


def test_fmu_equals_the_model_and_rolls_back_exactly(venous_fmu):
    from support.fmu_host import FmuInstance

    fmu = FmuInstance(venous_fmu, instance_name="venous")
    fmu.initialize(0.0)
    ref = VenousReturn(n_inlets=2)
    h = 1e-3
    try:
        for k in range(300):
            t = k * h
            q = [8e-5 * (1 + np.sin(2 * np.pi * t)), 2e-5]
            q_mv = 2.5e-4 if (t % 0.8) > 0.45 else 0.0
            fmu.set(Q_in_1=q[0], Q_in_2=q[1], Q_mv=q_mv)
            ref.set_inflows(q)
            ref.Q_mv = q_mv
            assert fmu.step(t, h) == "ok"
            ref.step(h)
        got = fmu.get("P_sv", "P_la", "P_rv", "V_total", "V_in", "V_out")
        want = [ref.P_sv, ref.P_la, ref.P_rv, ref.total_volume, ref.state.V_in, ref.state.V_out]
        assert got == want  # bit for bit: the FMU runs the same model
        t = 300 * h
        state = fmu.get_state()
        fmu.set(Q_mv=3e-4)
        assert fmu.step(t, h) == "ok"
        first = fmu.get("P_la", "V_total", "Q_pul")
        fmu.set_state(state)
        fmu.set(Q_mv=3e-4)
        assert fmu.step(t, h) == "ok"
        assert fmu.get("P_la", "V_total", "Q_pul") == first
        # a step that drains the lungs fails with its message in the log, the host survives
        fmu.set(Q_mv=10.0)
        assert fmu.step(t + h, 0.1) in ("discard", "error")
        # logged at the step's status (discard: a shorter step can succeed)
        assert any("volume became" in m[2] and "Q_mv = 10" in m[2] for m in fmu.messages
                   if m[0] in ("discard", "error")), fmu.messages
    finally:
        fmu.free()
