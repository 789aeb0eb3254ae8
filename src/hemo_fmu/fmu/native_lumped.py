"""The lumped units (heart, Windkessel, venous return) as native FMUs: their variables, with
the names, units and descriptions of the pythonfmu adapters (slaves.py,
venous_return_slave.py: one table each), and the unit file native/fmi/lumped_units.c reads.

A parameter's index is its field's position in the parameter dataclass, which is the order
of the core's HEMO_*_P_* indices (hemo_lumped.h)."""
from __future__ import annotations

import dataclasses

import numpy as np

from ..cost import MAX_STEP_SECONDS, SECONDS_PER_LUMPED_SUBSTEP
from ..lumped.heart import HeartParameters
from ..lumped.venous_return import VenousReturnParameters
from ..lumped.windkessel import WindkesselParameters
from .native_build import NativeUnit
from .native_vars import NativeVar
from .slaves import _HEART_PARAMS
from .venous_return_slave import _FIXED, _PARAMETERS

# the state and output rows of hemo_lumped.h the outputs read
HEART_STATE = {"t": 0, "V_lv": 1, "V_mv": 2, "V_ao": 3, "Q_mv": 4}
HEART_OUT = {"P_lv": 0, "E_lv": 1}
WK_STATE = {"t": 0, "P_C": 1, "V_in": 2, "V_ven": 3, "Q_ven": 4}
WK_OUT = {"P_in": 0}
VR_STATE = {"V_sv": 1, "V_rv": 2, "V_pa": 3, "V_pu": 4, "V_in": 5, "V_out": 6, "Q_tc": 7,
            "Q_pv": 8, "Q_pul": 9}
VR_OUT = {"P_sv": 0, "P_la": 1, "P_pa": 2, "P_rv": 3, "V_total": 4}

# parameter domains as FMI ranges (the C checks, hemo_*_check, stay the authority)
_POSITIVE = (0.0, None, True, False)
_NONNEGATIVE = (0.0, None, False, False)
_FRACTION = (0.0, 1.0, True, True)


def _index(cls, name):
    return [f.name for f in dataclasses.fields(cls)].index(name)


def _param(cls, params, name, variability, unit, text, rng=_POSITIVE):
    lo, hi, lo_x, hi_x = rng
    return NativeVar(name=name, causality="parameter", variability=variability, type="real",
                     unit=unit, description=text, start=float(getattr(params, name)),
                     target="param", index=_index(cls, name), min=lo, max=hi,
                     min_exclusive=lo_x, max_exclusive=hi_x)


def _out(name, target, index, unit, text, type="real", variability="continuous"):
    return NativeVar(name=name, causality="output", variability=variability, type=type,
                     unit=unit, description=text, target=target, index=index)


def _input(name, target, unit, text, start=0.0, index=-1):
    return NativeVar(name=name, causality="input", variability="continuous", type="real",
                     unit=unit, description=text, start=start, target=target, index=index)


def _sections(params, kind=None, n_inlets=0):
    """The unit's sections: its parameters as built, the step's bounds (hemo_fmu.cost: the
    CPU a sub-step costs and the limit of one step; the Windkessel's step costs the same for
    any h)."""
    values = [float(getattr(params, f.name)) for f in dataclasses.fields(params)]
    per_substep = SECONDS_PER_LUMPED_SUBSTEP[kind] if kind else 0.0
    max_substeps = int(2 * MAX_STEP_SECONDS / per_substep) if kind else 0  # a backstop
    return {"params": np.array(values),
            "controls": np.array([max_substeps, n_inlets], dtype=np.int64),
            "cost": np.array([per_substep, MAX_STEP_SECONDS])}


def heart_unit(params: HeartParameters, identifier: str) -> NativeUnit:
    ranges = {"tau1": _FRACTION, "tau2": _FRACTION, "V0": _NONNEGATIVE}
    v = [_param(HeartParameters, params, name, var, unit, text, ranges.get(name, _POSITIVE))
         for name, var, unit, text in _HEART_PARAMS]
    v += [
        _input("P_la", "heart.P_la", "Pa", "left-atrial pressure", start=params.P_la_default),
        _input("aorta.Q", "heart.Q_ao", "m3/s", "step-mean aortic flow heart -> tree over the "
               "coming step (connect the tree inlet's Q)"),
        _input("aorta.P", "heart.P_ao", "Pa", "aortic-root pressure (connect the tree inlet's P)"),
        _out("aorta.P_src", "out", HEART_OUT["P_lv"], "Pa", "Thevenin source pressure = P_lv"),
        _out("aorta.R", "param_out", _index(HeartParameters, "R_av"), "Pa.s/m3",
             "Thevenin resistance = aortic valve resistance"),
        _out("aorta.open", "open", 0, "", "aortic valve open: P_lv > aorta.P", type="bool",
             variability="discrete"),
        _out("P_lv", "out", HEART_OUT["P_lv"], "Pa", "left-ventricular pressure"),
        _out("V_lv", "state", HEART_STATE["V_lv"], "m3", "left-ventricular volume"),
        _out("E_lv", "out", HEART_OUT["E_lv"], "Pa/m3", "left-ventricular elastance"),
        _out("Q_mv", "state", HEART_STATE["Q_mv"], "m3/s", "step-mean mitral flow of the last step"),
        _out("V_mv", "state", HEART_STATE["V_mv"], "m3", "volume through the mitral valve since the start"),
        _out("V_ao", "state", HEART_STATE["V_ao"], "m3", "volume ejected into the aorta since the start"),
    ]
    _depends(v, {"aorta.open": ["aorta.P"]})
    return NativeUnit(
        identifier=identifier, kind="heart", model_name="heart",
        description="hemo-fmu left heart (time-varying elastance, double-Hill activation); "
                    "native binary: nothing needed on the host",
        variables=v, sections=_sections(params, "heart"),
        default_experiment={"startTime": 0.0, "stopTime": 10 * params.period, "stepSize": 1.0e-3},
        terminals={"aorta": ["aorta.P", "aorta.P_src", "aorta.Q", "aorta.R", "aorta.open"]},
        documentation="<p>Time-varying elastance left ventricle, double-Hill activation, "
                      "mitral valve from the left-atrial pressure, aortic valve exported as a "
                      "Thevenin source (hemo_heart_step of the core).</p>")


def windkessel_unit(params: WindkesselParameters, identifier: str) -> NativeUnit:
    cls = WindkesselParameters
    v = [_param(cls, params, "R1", "tunable", "Pa.s/m3", "proximal resistance, exported as inlet.R",
                _NONNEGATIVE),
         _param(cls, params, "R2", "tunable", "Pa.s/m3", "peripheral resistance"),
         _param(cls, params, "C", "tunable", "m3/Pa", "compliance"),
         _param(cls, params, "P_C0", "fixed", "Pa", "initial capacitor pressure",
                (None, None, False, False))]
    v += [
        _input("inlet.Q", "wk.Q", "m3/s", "step-mean inflow tree -> Windkessel over the coming "
               "step (connect the tree outlet's Q)"),
        _input("P_out", "wk.P_out", "Pa", "venous (outflow) pressure"),
        _out("inlet.P_src", "state", WK_STATE["P_C"], "Pa", "Thevenin source pressure = capacitor pressure P_C"),
        _out("inlet.R", "param_out", _index(cls, "R1"), "Pa.s/m3", "Thevenin resistance = R1"),
        _out("P_C", "state", WK_STATE["P_C"], "Pa", "capacitor pressure"),
        _out("P_in", "out", WK_OUT["P_in"], "Pa", "inlet pressure P_C + R1 Q"),
        _out("Q_ven", "state", WK_STATE["Q_ven"], "m3/s", "step-mean venous outflow of the last step"),
        _out("V_ven", "state", WK_STATE["V_ven"], "m3", "volume passed to the venous side since the start"),
        _out("V_in", "state", WK_STATE["V_in"], "m3", "volume received since the start"),
    ]
    _depends(v, {"P_in": ["inlet.Q"]})
    return NativeUnit(
        identifier=identifier, kind="windkessel", model_name="windkessel",
        description="hemo-fmu 3-element (RCR) Windkessel; native binary: nothing needed on the host",
        variables=v, sections=_sections(params),
        default_experiment={"startTime": 0.0, "stopTime": 1.0, "stepSize": 1.0e-3},
        terminals={"inlet": ["inlet.P_src", "inlet.Q", "inlet.R"]},
        documentation="<p>C dP_C/dt = Q - (P_C - P_out)/R2, integrated exactly over a step with "
                      "Q and P_out held (hemo_windkessel_step of the core).</p>")


def venous_return_unit(params: VenousReturnParameters, identifier: str, n_inlets: int) -> NativeUnit:
    cls = VenousReturnParameters
    v = [_param(cls, params, f.name, "fixed" if f.name in _FIXED else "tunable",
                *_PARAMETERS[f.name], _NONNEGATIVE if f.name in _FIXED[:4] else _POSITIVE)
         for f in dataclasses.fields(cls)]
    v += [_input(f"Q_in_{k + 1}", "vr.Q_in", "m3/s", "step-mean venous inflow of the coming step",
                 index=k) for k in range(n_inlets)]
    v.append(_input("Q_mv", "vr.Q_mv", "m3/s", "the heart's step-mean mitral flow over the coming step"))
    texts = {"P_sv": "systemic venous pressure", "P_la": "left-atrial (pulmonary venous) pressure",
             "P_rv": "right-ventricular pressure", "P_pa": "pulmonary arterial pressure",
             "V_sv": "systemic venous volume", "V_rv": "right-ventricular volume",
             "V_pa": "pulmonary arterial volume", "V_pu": "pulmonary venous volume",
             "V_total": "volume in the unit", "V_in": "volume received since the start",
             "V_out": "volume given to the left ventricle since the start",
             "Q_tc": "step-mean tricuspid flow", "Q_pv": "step-mean pulmonary-valve flow",
             "Q_pul": "step-mean pulmonary flow"}
    for name in ("P_sv", "P_la", "P_rv", "P_pa", "V_sv", "V_rv", "V_pa", "V_pu", "V_total",
                 "V_in", "V_out", "Q_tc", "Q_pv", "Q_pul"):
        unit = {"P": "Pa", "V": "m3", "Q": "m3/s"}[name[0]]
        if name in VR_OUT:
            v.append(_out(name, "out", VR_OUT[name], unit, texts[name]))
        else:
            v.append(_out(name, "state", VR_STATE[name], unit, texts[name]))
    return NativeUnit(
        identifier=identifier, kind="venous_return", model_name="venous_return",
        description=f"hemo-fmu venous and pulmonary return ({n_inlets} inlets); native binary: "
                    "nothing needed on the host",
        variables=v, sections=_sections(params, "venous return", n_inlets),
        default_experiment={"startTime": 0.0, "stopTime": 10 * params.period, "stepSize": 1.0e-3},
        documentation="<p>Systemic veins, right ventricle, pulmonary circulation: closes the "
                      "loop to the heart's left atrium (hemo_venous_return_step of the core).</p>")


def _depends(variables, table):
    """Record the inputs an output follows at once (direct feedthrough)."""
    for v in variables:
        if v.name in table:
            v.depends_on = list(table[v.name])
