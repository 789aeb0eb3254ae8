"""The cases the lumped (0D) models are held to when they move from Python to the C core.

The heart alone against a fixed aortic pressure, the heart and a systemic Windkessel in a
loop, a Windkessel with varying inflow and venous pressure, the venous return with three
inflows and a pulsed mitral draw; each over two beats at a few step sizes (below, at and
above the models' internal sub-step dt_max), plus get_state/set_state round trips, the
activation, the lumped check, and the messages of the parameter checks and failed steps.

``run_cases`` gives every case as a numpy array (messages as string arrays); ``record``
wrote tests/reference/lumped_python.npz with the Python models (before the port, at the
commit "recorded the Python lumped models' outputs before moving them to C");
tests/test_lumped_core.py runs the cases again and compares.  Only the models' public API
is used, so the same file runs on both implementations.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "tests" / "reference" / "lumped_python.npz"
from hemo_fmu.units import MMHG  # noqa: E402  (Pa per mmHg: one constant for the package and its tests)
BEATS = 2
HEART_STEPS = (1.0e-4, 5.0e-4, 1.0e-3, 2.5e-3)  # dt_max = 1e-4: 1, 5, 10, 25 sub-steps
VENOUS_STEPS = (1.0e-4, 1.0e-3, 2.5e-3)
HEART_COLUMNS = ("t", "P_lv", "V_lv", "V_mv", "V_ao", "Q_mv", "open", "P_src", "R")
WK_COLUMNS = ("t", "P_C", "P_in", "stored_volume", "V_in", "V_ven", "Q_ven")
VENOUS_COLUMNS = ("t", "P_sv", "P_la", "P_pa", "P_rv", "total_volume", "V_sv", "V_rv", "V_pa",
                  "V_pu", "V_in", "V_out", "Q_tc", "Q_pv", "Q_pul")


def _every_ms(rows, h):
    """The rows at whole milliseconds and the last one (a smaller file; drift propagates)."""
    a = np.array(rows)
    stride = max(1, int(round(1.0e-3 / h)))
    keep = np.zeros(len(a), dtype=bool)
    keep[::stride] = True
    keep[-1] = True
    return a[keep]


def _heart_row(heart):
    s = heart.state
    return [s.t, heart.P_lv, heart.V_lv, s.V_mv, s.V_ao, s.Q_mv, float(heart.open), heart.P_src,
            heart.R]


def _wk_row(wk):
    s = wk.state
    return [s.t, wk.P_C, wk.P_in, wk.stored_volume, s.V_in, s.V_ven, s.Q_ven]


def _venous_row(vr):
    s = vr.state
    return [s.t, vr.P_sv, vr.P_la, vr.P_pa, vr.P_rv, vr.total_volume, s.V_sv, s.V_rv, s.V_pa,
            s.V_pu, s.V_in, s.V_out, s.Q_tc, s.Q_pv, s.Q_pul]


def _heart_variants():
    from hemo_fmu.lumped import HeartParameters
    return {"default": HeartParameters(),
            "stiff": HeartParameters(period=0.9, E_max=3.1 * 133.322387415e6, m1=1.5, tau1=0.25,
                                     R_mv=0.01 * 133.322387415e6, V_lv0=120e-6, dt_max=2.0e-4)}


def heart_fixed_pressure(variant, h):
    """The heart against P_ao = 80 mmHg: Q_ao = max(0, (P_lv - P_ao) / R_av) at the step's start."""
    from hemo_fmu.lumped import LeftHeart
    heart = LeftHeart(_heart_variants()[variant])
    P_ao = 80.0 * MMHG
    heart.P_ao = P_ao
    rows = [_heart_row(heart)]
    for _ in range(int(round(BEATS * heart.params.period / h))):
        heart.Q_ao = max(0.0, (heart.P_lv - P_ao) / heart.R)
        heart.step(h)
        rows.append(_heart_row(heart))
    return _every_ms(rows, h)


def heart_windkessel_loop(h):
    """Heart and the systemic Windkessel coupled explicitly at h, with a varying P_la."""
    from hemo_fmu.lumped import LeftHeart, Windkessel3, WindkesselParameters
    heart = LeftHeart()
    wk = Windkessel3(WindkesselParameters.systemic())
    rows = []
    for k in range(int(round(BEATS * heart.params.period / h))):
        q = max(0.0, (heart.P_lv - wk.P_C) / (heart.R + wk.R))
        heart.Q_ao = q
        heart.P_ao = wk.P_C + wk.R * q
        heart.P_la = (10.0 + 2.0 * math.sin(2.0 * math.pi * k * h / 0.8)) * MMHG
        heart.step(h)
        wk.Q = q
        wk.P_out = 4.0 * MMHG
        wk.step(h)
        rows.append(_heart_row(heart) + _wk_row(wk))
    return _every_ms(rows, h)


def windkessel_varying(h):
    """The CCA Windkessel with a pulsatile inflow, some backflow, and a varying P_out."""
    from hemo_fmu.lumped import Windkessel3, WindkesselParameters
    wk = Windkessel3(WindkesselParameters(P_C0=9000.0))
    rows = [_wk_row(wk)]
    for k in range(int(round(1.6 / h))):
        t = k * h
        wk.Q = 1.2e-5 * math.sin(2.0 * math.pi * t / 0.8) + 4e-6
        wk.P_out = 500.0 * (1.0 + math.cos(2.0 * math.pi * t))
        wk.step(h)
        rows.append(_wk_row(wk))
    return _every_ms(rows, h)


def _venous_inputs(k, h):
    t = k * h
    q = [8e-5 * (1.0 + math.sin(2.0 * math.pi * t)), 2e-5, 1.3e-5 * (1.0 + math.cos(3.0 * t))]
    q_mv = 2.5e-4 if (t % 0.8) > 0.45 else 0.0
    return q, q_mv


def venous_return(h):
    """The venous return with three inflows and a mitral draw in the heart's diastole."""
    from hemo_fmu.lumped.venous_return import VenousReturn
    vr = VenousReturn(n_inlets=3)
    rows = [_venous_row(vr)]
    for k in range(int(round(BEATS * vr.params.period / h))):
        q, q_mv = _venous_inputs(k, h)
        vr.set_inflows(q)
        vr.Q_mv = q_mv
        vr.step(h)
        rows.append(_venous_row(vr))
    return _every_ms(rows, h)


def round_trips():
    """get_state after 300 steps, 100 more, set_state, the same 100 again: both runs, per model."""
    from hemo_fmu.lumped import LeftHeart, Windkessel3, WindkesselParameters
    from hemo_fmu.lumped.venous_return import VenousReturn
    out = {}
    heart = LeftHeart()
    heart.P_ao = 75 * MMHG
    wk = Windkessel3(WindkesselParameters.systemic())
    vr = VenousReturn(n_inlets=3)
    h = 1e-3

    def drive(k):
        heart.Q_ao = max(0.0, (heart.P_lv - heart.P_ao) / heart.R)
        heart.step(h)
        wk.Q = 9e-5 * (1.0 + math.sin(k * h * 7.0))
        wk.step(h)
        q, q_mv = _venous_inputs(k, h)
        vr.set_inflows(q)
        vr.Q_mv = q_mv
        vr.step(h)
        return _heart_row(heart) + _wk_row(wk) + _venous_row(vr)

    for k in range(300):
        drive(k)
    snaps = [u.get_state() for u in (heart, wk, vr)]
    first = [drive(300 + k) for k in range(100)]
    for u, snap in zip((heart, wk, vr), snaps):
        u.set_state(snap)
    again = [drive(300 + k) for k in range(100)]
    out["round_trip_first"] = np.array(first)
    out["round_trip_again"] = np.array(again)
    return out


def activation():
    """double_hill on a grid, its peak for a few shapes, the heart's activation and elastance
    and the right ventricle's pressure law."""
    from hemo_fmu.lumped import HeartParameters, LeftHeart, double_hill, double_hill_peak
    from hemo_fmu.lumped.venous_return import VenousReturn, VenousReturnParameters
    p = HeartParameters()
    x = np.linspace(0.0, 1.0, 1001)
    shapes = [(p.m1, p.m2, p.tau1, p.tau2), (1.5, 20.0, 0.3, 0.5), (2.0, 35.0, 0.2, 0.4)]
    heart = LeftHeart()
    t = np.linspace(-0.3, 2.5, 2001)
    vr = VenousReturn()
    vols = np.linspace(0.0, 200e-6, 41)
    return {"double_hill": np.array([double_hill(x, *s) for s in shapes]),
            "double_hill_peak": np.array([double_hill_peak(*s) for s in shapes]),
            "heart_activation": np.array([heart.activation(v) for v in t]),
            "heart_elastance": np.array([heart.elastance(v) for v in t]),
            "rv_pressure": np.array([[vr.rv_pressure(v, e) for v in vols] for e in (0.0, 0.3, 1.0)]),
            "venous_initial_volumes": np.array(VenousReturnParameters().initial_volumes())}


def lumped_check_values():
    from hemo_fmu.lumped import lumped_check
    r = lumped_check(cycles=3, dt=2.0e-4)
    keys = sorted(r)
    return np.array([float(r[k]) for k in keys]), np.array(keys)


def _message(call):
    try:
        call()
    except Exception as exc:  # noqa: BLE001 - the type and message are what is recorded
        return f"{type(exc).__name__}: {exc}"
    return "no error"


def messages():
    """[(case, 'ExceptionType: message')] of bad parameters, bad inputs and failed steps."""
    from hemo_fmu.lumped import HeartParameters, LeftHeart, Windkessel3, WindkesselParameters
    from hemo_fmu.lumped.venous_return import VenousReturn, VenousReturnParameters
    nan, inf = float("nan"), float("inf")
    cases = []
    heart_bad = [("period", 0.0), ("period", -1.0), ("period", nan), ("period", 800.0),
                 ("period", 0.0008), ("E_max", inf), ("E_max", 2.6), ("E_max", 1e300),
                 ("E_min", 0.08), ("E_min", 3.0 * 133.322e6), ("E_min", 1e12), ("m1", 0.0),
                 ("m2", -27.4), ("tau1", 0.0), ("tau1", 1.5), ("tau2", 1.0), ("R_mv", 0.0),
                 ("R_av", -1e6), ("V_lv0", 0.0), ("dt_max", 0.0), ("dt_max", 1e-300),
                 ("dt_max", 1e-7), ("V0", -1e-6), ("V0", nan), ("V0", 0.1 + 0.2),
                 ("E_max", 1e5 * 0.3)]
    for name, value in heart_bad:
        cases.append((f"heart {name}={value!r}",
                      _message(lambda: HeartParameters(**{name: value}).check())))
    for value in (1e-3, 0.3, 1e4, 123.456, 1e15, 1e16, 1.5e-7, 2.5e-5, 7.0, -0.0, 1e22):
        cases.append((f"heart V0={value!r}", _message(lambda: HeartParameters(V0=-value).check())))
    wk_bad = [("R1", -1.0), ("R1", nan), ("R2", 0.0), ("R2", inf), ("C", -1e-10), ("C", 0.0),
              ("P_C0", nan), ("P_C0", -inf)]
    for name, value in wk_bad:
        cases.append((f"windkessel {name}={value!r}",
                      _message(lambda: WindkesselParameters(**{name: value}).check())))
    for name, value in [("E_sv", -1.0), ("R_tc", 0.0), ("lambda_rv", nan), ("period", 0.0),
                        ("tau2", -0.5), ("dt_max", inf), ("P_sv0", -1.0), ("P_pu0", -inf),
                        ("P_pa0", nan)]:
        cases.append((f"venous {name}={value!r}",
                      _message(lambda: VenousReturnParameters(**{name: value}).check())))

    def heart_step(h, **inputs):
        heart = LeftHeart()
        for k, v in inputs.items():
            setattr(heart, k, v)
        heart.step(h)
        return heart

    cases += [("heart step h=-1", _message(lambda: heart_step(-1.0))),
              ("heart step h=nan", _message(lambda: heart_step(nan))),
              ("heart step h=inf", _message(lambda: heart_step(inf))),
              ("heart step Q_ao=nan", _message(lambda: heart_step(1e-3, Q_ao=nan))),
              ("heart step P_la=inf", _message(lambda: heart_step(1e-3, P_la=-inf))),
              ("heart step drained", _message(lambda: heart_step(0.1, Q_ao=1e-2))),
              ("heart step drained short", _message(lambda: heart_step(1e-3, Q_ao=0.2))),
              ("heart step overflow", _message(lambda: heart_step(1e-3, Q_ao=1e308 * 10 / 11)))]

    def wk_step(h, **inputs):
        wk = Windkessel3()
        for k, v in inputs.items():
            setattr(wk, k, v)
        wk.step(h)

    cases += [("windkessel step h=-0.5", _message(lambda: wk_step(-0.5))),
              ("windkessel step Q=nan", _message(lambda: wk_step(1e-3, Q=nan))),
              ("windkessel step P_out=inf", _message(lambda: wk_step(1e-3, P_out=inf)))]

    def vr_step(h, q_in=(0.0,), q_mv=0.0):
        vr = VenousReturn(n_inlets=len(q_in))
        vr.set_inflows(list(q_in))
        vr.Q_mv = q_mv
        vr.step(h)

    cases += [("venous step h=-1", _message(lambda: vr_step(-1.0))),
              ("venous step Q_in=nan", _message(lambda: vr_step(1e-3, q_in=(1e-5, nan)))),
              ("venous step Q_mv=inf", _message(lambda: vr_step(1e-3, q_mv=inf))),
              ("venous step inf-inf", _message(lambda: vr_step(1e-3, q_in=(inf, -inf)))),
              ("venous step lungs drained", _message(lambda: vr_step(1e-2, q_mv=1.0))),
              ("venous step veins drained", _message(lambda: vr_step(1e-2, q_in=(-1.0, 0.3)))),
              ("venous step non-finite", _message(lambda: vr_step(1e-3, q_mv=1e306))),
              ("venous inflows count", _message(lambda: VenousReturn(n_inlets=2).set_inflows([1.0]))),
              ("venous n_inlets", _message(lambda: VenousReturn(n_inlets=0))),
              ("heart unknown", _message(lambda: LeftHeart(Emax=1.0))),
              ("windkessel unknown", _message(lambda: Windkessel3(R3=1.0))),
              ("venous unknown", _message(lambda: VenousReturn(E_xx=1.0)))]
    return cases


def run_cases() -> dict:
    """Every case: name -> array."""
    out = {}
    for variant in _heart_variants():
        for h in HEART_STEPS:
            out[f"heart_{variant}_h{h:g}"] = heart_fixed_pressure(variant, h)
    for h in HEART_STEPS:
        out[f"heart_windkessel_h{h:g}"] = heart_windkessel_loop(h)
        out[f"windkessel_h{h:g}"] = windkessel_varying(h)
    for h in VENOUS_STEPS:
        out[f"venous_h{h:g}"] = venous_return(h)
    out.update(round_trips())
    out.update(activation())
    out["lumped_check"], out["lumped_check_keys"] = lumped_check_values()
    cases = messages()
    out["message_cases"] = np.array([c for c, _ in cases])
    out["messages"] = np.array([m for _, m in cases])
    return out


def record(path=REFERENCE):
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **run_cases())


if __name__ == "__main__":
    record()
    data = np.load(REFERENCE)
    print(f"{REFERENCE.relative_to(REPO)}: {len(data.files)} arrays")
    for c, m in zip(data["message_cases"], data["messages"]):
        print(f"  {c}: {m}")
