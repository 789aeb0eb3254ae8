"""The lumped models in the C core (native/core/hemo_lumped.h) and their Python faces.

* Drift guard: every case of tests/support/lumped_cases.py (heart against a fixed aortic
  pressure, heart + Windkessel loop, Windkessel, venous return with three inflows, two beats
  each at steps below, at and above dt_max, get/set state round trips, the activation, the
  lumped check, and the messages of the checks and failed steps) equals what the Python
  models gave before the port (tests/reference/lumped_python.npz) to the bit.  One
  exception: ``double_hill`` on an array, recorded with numpy's vectorised pow (SIMD on
  this AVX-512 machine), which differs from libm's by an ulp or so: 1e-15 relative there.
* Physics and numerics the C code must get right by itself: the Windkessel against its
  analytic solution under a piecewise-constant inflow, volume conservation of the venous
  return and the heart to round-off, the exact (math.fsum) sum of the inflows, the
  normalised activation.
* The C API as an FMU uses it: the index enums of the header against the names the core
  reports and the dataclasses, a state restored by copying its doubles, two instances
  stepping in parallel threads, the sub-step bound, and the Discard case (the state is
  unchanged and the wrapper raises StepTooLongError with the step's start time).
* One implementation: the model modules hold no numerical formula.
"""
from __future__ import annotations

import ctypes
import math
import re
import threading
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu.checks import implausible
from hemo_fmu.errors import StepTooLongError
from hemo_fmu.lumped import HeartParameters, LeftHeart, Windkessel3, WindkesselParameters
from hemo_fmu.lumped import _core
from hemo_fmu.lumped.heart import HeartState, double_hill, double_hill_peak
from hemo_fmu.lumped.venous_return import VenousReturn, VenousReturnParameters, VenousReturnState
from hemo_fmu.lumped.windkessel import WindkesselState
from support.lumped_cases import REFERENCE, run_cases

REPO = Path(__file__).resolve().parents[1]
HEADER = REPO / "native" / "core" / "hemo_lumped.h"
from hemo_fmu.units import MMHG  # noqa: E402  (Pa per mmHg: one constant for the package and its tests)
# arrays whose recording went through numpy's vectorised pow (see the module docstring)
NOT_BITWISE = {"double_hill": 1e-15}


@pytest.fixture(scope="module")
def now():
    return run_cases()


@pytest.fixture(scope="module")
def recorded():
    with np.load(REFERENCE) as data:
        return {k: data[k] for k in data.files}


def test_the_recording_covers_every_case(now, recorded):
    assert sorted(now) == sorted(recorded)
    assert len([k for k in recorded if "_h0" in k]) == 19  # trajectories: model x step size


def test_every_trajectory_is_the_python_models_to_the_bit(now, recorded):
    for name, want in recorded.items():
        if want.dtype.kind in "US" or name in NOT_BITWISE:
            continue
        got = now[name]
        assert got.shape == want.shape, name
        assert np.all(np.isfinite(want)), name
        assert got.tobytes() == want.tobytes(), (
            f"{name}: max relative difference "
            f"{np.max(np.abs(got - want) / np.maximum(np.abs(want), 1e-300)):.3g}")


def test_double_hill_is_within_an_ulp_or_two_of_numpy(now, recorded):
    for name, rtol in NOT_BITWISE.items():
        np.testing.assert_allclose(now[name], recorded[name], rtol=rtol, atol=0.0)


def test_every_message_is_the_python_wording(now, recorded):
    assert list(now["message_cases"]) == list(recorded["message_cases"])
    for case, got, want in zip(recorded["message_cases"], now["messages"], recorded["messages"]):
        assert got == want, case


def test_the_drift_guard_sees_a_difference(monkeypatch):
    """The comparison above is not vacuous: a heart a few ulps stiffer drifts."""
    import support.lumped_cases as cases
    base = cases.heart_fixed_pressure("default", 1e-3)
    stiffer = HeartParameters()
    stiffer.E_max *= 1.0 + 1e-15
    monkeypatch.setattr(cases, "_heart_variants", lambda: {"default": stiffer})
    changed = cases.heart_fixed_pressure("default", 1e-3)
    assert base.tobytes() != changed.tobytes()
    np.testing.assert_allclose(changed, base, rtol=1e-9)


# ---------------------------------------------------------------------- checks in C

@pytest.mark.parametrize("quantity,name", [("period", "period"), ("elastance", "E_max"),
                                           ("elastance", "E_min")])
def test_the_plausibility_check_is_hemo_fmu_checks_ranges(quantity, name):
    """The C copy of RANGES (lumped.c) says what hemo_fmu.checks.implausible says."""
    refused = 0
    for value in np.logspace(-12, 15, 271):
        value = float(value)
        problem = implausible(value, quantity)
        p = HeartParameters(**{name: value})
        if name == "E_min":
            p.E_max = 1e11  # the largest plausible: E_min's own check comes first
        try:
            p.check()
            message = None
        except ValueError as exc:
            message = str(exc)
        if problem:
            refused += 1
            assert message == f"heart parameter {name}: {problem}", value
        else:
            assert message is None or "plausible" not in message, (value, message)
    assert refused > 150


def test_checks_raise_value_error_with_the_c_message():
    with pytest.raises(ValueError, match=r"^heart parameter E_min = 4e\+08 Pa/m\^3 must be below"):
        LeftHeart(E_min=3.0 * 133.322e6)
    with pytest.raises(ValueError, match=r"^Windkessel parameter R2 = 0.0 must be a positive"):
        Windkessel3(R2=0.0)
    with pytest.raises(ValueError, match=r"^venous-return parameter E_sv = -1.0 must be > 0"):
        VenousReturn(VenousReturnParameters(E_sv=-1.0))
    # a parameter changed after construction is refused by the step itself (an FMU's
    # tunable parameter), and nothing moves
    heart = LeftHeart()
    before = heart.get_state()
    heart.params.tau2 = 1.2
    with pytest.raises(ValueError, match="fractions of the period"):
        heart.step(1e-3)
    assert heart.get_state()["state"] == before["state"]


# ---------------------------------------------------------------------- the Discard case

def test_a_drained_ventricle_is_step_too_long_and_leaves_the_state():
    heart = LeftHeart()
    heart.Q_ao = 1e-4
    for _ in range(50):
        heart.step(1e-3)
    before = heart.get_state()
    heart.Q_ao = 0.2
    with pytest.raises(StepTooLongError, match="drained the ventricle within the step h = 0.01 s") as exc:
        heart.step(1e-2)
    assert exc.value.time == pytest.approx(0.05)
    assert heart.get_state() == {**before, "inputs": (heart.P_la, 0.2, heart.P_ao)}
    heart.step(1e-4)  # a shorter step drains less: it succeeds
    assert heart.V_lv > 0.0


def test_a_drained_compartment_of_the_venous_return_is_step_too_long():
    vr = VenousReturn(n_inlets=2)
    before = vr.get_state()
    vr.Q_mv = 1.0
    with pytest.raises(StepTooLongError, match="pulmonary veins' volume became"):
        vr.step(1e-2)
    assert vr.get_state()["state"] == before["state"]
    vr.Q_mv = 1e306  # a volume that is not finite is no step's fault: ValueError, not Discard
    with pytest.raises(ValueError) as exc:
        vr.step(1e-3)
    assert not isinstance(exc.value, StepTooLongError)


def test_the_c_step_can_be_bounded_in_sub_steps():
    lib = _core.lib()
    b = _core.bind("heart", HeartParameters, HeartState)
    p = b.params(HeartParameters())  # dt_max = 1e-4 s
    s = b.new_state()
    msg = _core.message_buffer()
    assert lib.hemo_heart_init(p, s, msg, _core.MSG_LEN) == _core.OK
    before = list(s)
    assert lib.hemo_heart_step(p, s, 1333.0, 0.0, 2e-3, 10, msg, _core.MSG_LEN) == \
        _core.TOO_MANY_SUBSTEPS
    assert msg.value.decode().startswith("the step h = 0.002 s needs 20 sub-steps of dt_max = 0.0001 s")
    assert list(s)[:5] == before[:5]
    assert lib.hemo_heart_step(p, s, 1333.0, 0.0, 1e-3, 10, msg, _core.MSG_LEN) == _core.OK
    vb = _core.bind("venous_return", VenousReturnParameters, VenousReturnState)
    vp, vs = vb.params(VenousReturnParameters()), vb.new_state()
    assert lib.hemo_venous_return_init(vp, vs, msg, _core.MSG_LEN) == _core.OK
    q = (ctypes.c_double * 1)(1e-4)
    assert lib.hemo_venous_return_step(vp, vs, q, 1, 0.0, 5e-3, 49, msg, _core.MSG_LEN) == \
        _core.TOO_MANY_SUBSTEPS
    assert lib.hemo_venous_return_step(vp, vs, q, 1, 0.0, 5e-3, 50, msg, _core.MSG_LEN) == _core.OK


# ---------------------------------------------------------------------- physics

def test_windkessel_is_the_analytic_solution_under_a_piecewise_constant_inflow():
    p = WindkesselParameters(R1=2e7, R2=1.2e8, C=2e-9, P_C0=3000.0)  # R2 C = 0.24 s
    wk = Windkessel3(WindkesselParameters(**vars(p)))
    rng = np.random.default_rng(7)
    P, V_ven = p.P_C0, 0.0
    for k in range(400):
        h = float(rng.choice([1e-4, 1e-3, 2e-2, 0.3]))  # down to, and above, R2 C
        q, p_out = float(rng.uniform(-2e-5, 1.5e-4)), float(rng.uniform(0.0, 800.0))
        wk.Q, wk.P_out = q, p_out
        wk.step(h)
        p_inf = p_out + p.R2 * q
        P_new = p_inf + (P - p_inf) * math.exp(-h / (p.R2 * p.C))
        V_ven += q * h - p.C * (P_new - P)
        P = P_new
        assert wk.P_C == pytest.approx(P, rel=1e-12, abs=1e-9)
        assert wk.P_in == pytest.approx(wk.P_C + p.R1 * q, rel=1e-15)
        assert wk.stored_volume == pytest.approx(p.C * (wk.P_C - p_out), rel=1e-15, abs=1e-25)
    s = wk.state
    assert s.V_ven == pytest.approx(V_ven, rel=1e-10)
    # what came in is what left plus what the capacitor holds more (exactly, to round-off)
    assert s.V_in - s.V_ven - p.C * (s.P_C - p.P_C0) == pytest.approx(0.0, abs=1e-15 * abs(s.V_in))


@pytest.mark.parametrize("h", [1e-4, 1e-3, 3.7e-3])
def test_the_venous_return_conserves_volume_to_round_off(h):
    vr = VenousReturn(n_inlets=3)
    V0 = vr.total_volume
    rng = np.random.default_rng(3)
    n = int(round(2.4 / h))
    for k in range(n):
        vr.set_inflows([float(x) for x in rng.uniform(0.0, 6e-5, 3)])
        vr.Q_mv = 2.6e-4 if (k * h) % 0.8 > 0.45 else 0.0
        vr.step(h)
    s = vr.state
    assert s.V_in > 1e-4 and s.V_out > 1e-4  # 100 mL through the unit
    balance = vr.total_volume - (V0 + s.V_in - s.V_out)
    assert abs(balance) < 4e-16 * V0 * math.sqrt(n * math.ceil(h / 1e-4)), balance
    assert s.t == pytest.approx(n * h, rel=1e-12)


def test_the_inflows_are_summed_exactly():
    vr = VenousReturn(n_inlets=3)
    q = [1.0, 1e-17, -1.0]  # a running sum gives 0
    assert (q[0] + q[1]) + q[2] == 0.0 and math.fsum(q) == 1e-17
    vr.set_inflows(q)
    vr.step(1e-3)
    assert vr.state.V_in == 1e-17 * 1e-3
    vr.set_inflows([0.1, 0.2, 0.3])  # 0.6000000000000001 summed left to right
    vr.step(1e-3)
    assert vr.state.V_in == 1e-17 * 1e-3 + 0.6 * 1e-3
    vr.set_inflows([1e308, 1e308, -1e308])
    with pytest.raises(OverflowError, match="intermediate overflow in fsum"):
        vr.step(1e-3)


def test_heart_volume_balance_with_sub_steps():
    heart = LeftHeart()
    heart.P_ao = 80 * MMHG
    for k in range(800):
        heart.Q_ao = max(0.0, (heart.P_lv - heart.P_ao) / heart.R)
        heart.P_la = (9.0 + 3.0 * math.sin(k / 40.0)) * MMHG
        heart.step(2.5e-3)  # 25 sub-steps each
    s = heart.state
    assert s.V_ao > 100e-6 and s.V_mv > 100e-6  # it pumped
    # round-off of 20000 sub-steps on volumes of 1e-4 m^3: eps V sqrt(n) = 4e-18
    assert s.V_lv - heart.params.V_lv0 == pytest.approx(s.V_mv - s.V_ao, abs=2e-17)


def test_the_activation_is_normalised_and_periodic():
    for shape in [(1.32, 27.4, 0.269, 0.452), (1.7, 12.0, 0.2, 0.6)]:
        peak = double_hill_peak(*shape)
        x = np.linspace(0.0, 1.0, 400001)
        y = double_hill(x, *shape)
        assert y.shape == x.shape and isinstance(double_hill(0.3, *shape), np.floating)
        assert peak >= y.max() and peak == pytest.approx(y.max(), rel=1e-10)
    heart = LeftHeart()
    p = heart.params
    assert heart.activation(0.0) == 0.0
    assert max(heart.activation(t) for t in np.linspace(0, p.period, 4001)) == pytest.approx(1.0, rel=1e-6)
    assert heart.activation(0.3) == heart.activation(0.3 + 2 * p.period)
    # a changed shape is a new normalisation (the cache is keyed by it)
    heart.params.m1 = 1.7
    assert max(heart.activation(t) for t in np.linspace(0, p.period, 4001)) == pytest.approx(1.0, rel=1e-6)


# ---------------------------------------------------------------------- the C API

def _enum(name):
    body = re.search(rf"enum {name} \{{(.*?)\}};", HEADER.read_text(), re.S).group(1)
    body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
    return [e.split("=")[0].strip() for e in body.split(",") if e.strip()]


@pytest.mark.parametrize("model,prefix,params_cls,state_cls", [
    ("heart", "HEMO_HEART", HeartParameters, HeartState),
    ("windkessel", "HEMO_WK", WindkesselParameters, WindkesselState),
    ("venous_return", "HEMO_VR", VenousReturnParameters, VenousReturnState)])
def test_the_header_enums_are_the_dataclass_fields(model, prefix, params_cls, state_cls):
    t = _core.tables(model)
    params = _enum(f"hemo_{model}_param")
    assert params[-1] == f"{prefix}_N_PARAMS"
    assert params[:-1] == [f"{prefix}_P_{f.name.upper()}" for f in fields(params_cls)]
    assert t.params == tuple(f.name for f in fields(params_cls))
    state = _enum(f"hemo_{model}_state")
    n = len(fields(state_cls))
    assert state[:n] == [f"{prefix}_S_{f.name.upper()}" for f in fields(state_cls)]
    assert t.state[:n] == tuple(f.name for f in fields(state_cls))
    assert t.n_state == n + (_core.ACT_N if model != "windkessel" else 0)


def test_a_state_restored_by_copying_its_doubles_steps_the_same():
    """What an FMU's get/set FMU-state does: memcpy of the state array."""
    lib = _core.lib()
    b = _core.bind("venous_return", VenousReturnParameters, VenousReturnState)
    p, s = b.params(VenousReturnParameters()), b.new_state()
    msg = _core.message_buffer()
    assert lib.hemo_venous_return_init(p, s, msg, _core.MSG_LEN) == _core.OK
    q = (ctypes.c_double * 2)(6e-5, 2e-5)

    def run(state, n):
        for _ in range(n):
            assert lib.hemo_venous_return_step(p, state, q, 2, 1e-4, 1e-3, 0, msg, _core.MSG_LEN) == 0
        return bytes(state)

    run(s, 200)
    saved = b.StateArray()
    ctypes.memmove(saved, s, ctypes.sizeof(s))
    first = run(s, 100)
    ctypes.memmove(s, saved, ctypes.sizeof(s))
    assert run(s, 100) == first
    blank = b.StateArray()
    ctypes.memmove(blank, saved, ctypes.sizeof(saved))
    assert run(blank, 100) == first  # a fresh array with the copied doubles


def test_instances_step_in_parallel_threads_as_they_do_alone():
    """No shared mutable state in the C code: two hearts and two venous returns with
    different parameters, stepped in four threads (ctypes releases the GIL), give what they
    give one after the other."""
    def heart_run(E_max, out):
        heart = LeftHeart(E_max=E_max * MMHG * 1e6, m1=1.2 + E_max / 10)
        heart.P_ao = 80 * MMHG
        rows = []
        for _ in range(3000):
            heart.Q_ao = max(0.0, (heart.P_lv - heart.P_ao) / heart.R)
            heart.step(5e-4)
            rows.append((heart.V_lv, heart.P_lv))
        out.append(rows)

    def venous_run(period, out):
        vr = VenousReturn(period=period, n_inlets=2)
        rows = []
        for k in range(1500):
            vr.set_inflows([9e-5, 1e-5])
            vr.Q_mv = 1e-4
            vr.step(1e-3)
            rows.append((vr.P_la, vr.P_rv))
        out.append(rows)

    jobs = [(heart_run, 2.6), (heart_run, 3.3), (venous_run, 0.8), (venous_run, 0.6)]
    alone = []
    for fn, arg in jobs:
        out = []
        fn(arg, out)
        alone.append(out[0])
    outs = [[] for _ in jobs]
    threads = [threading.Thread(target=fn, args=(arg, out)) for (fn, arg), out in zip(jobs, outs)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert [o[0] for o in outs] == alone


def test_the_model_modules_hold_no_numerical_formula():
    """One implementation: the formulas are the C core's.  What remains in Python is data
    (the parameters and their sources), packing, and unit conversion of the lumped check's
    summary."""
    formula = re.compile(r"\bmath\.|[\w)\]]\s*\*\*|expm1|log1p|fsum|\bexp\(|\bpow\(|\bceil\(|\bfloor\(")
    for name in ("heart.py", "windkessel.py", "venous_return.py"):
        source = (REPO / "src" / "hemo_fmu" / "lumped" / name).read_text()
        code = re.sub(r'""".*?"""', "", source, flags=re.S)
        code = "\n".join(line.split("#")[0] for line in code.splitlines())
        assert not formula.findall(code), (name, formula.findall(code))
        assert "import math" not in code
