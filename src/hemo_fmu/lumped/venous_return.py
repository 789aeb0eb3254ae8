"""Venous and pulmonary return: the 0D unit that closes the circulation.

It collects the venous outflow of the terminal Windkessels and delivers it,
through a right ventricle and the pulmonary circulation, to the left atrium
that the heart unit fills its ventricle from::

    Windkessels' Q_ven --> [systemic veins] --R_tc, tricuspid--> [right ventricle]
      --R_pv, pulmonary valve--> [pulmonary arteries] --R_pul--> [pulmonary veins + left atrium]
      --> Q_mv (the heart's mitral flow) --> left ventricle

Chambers are compliances P = E (V - V_d) (stressed volumes, V_d = 0 as in the
source); the right ventricle is a time-varying elastance with an exponential
end-diastolic pressure-volume relation::

    P_rv = e(t) E_es (V_rv - V_d) + (1 - e(t)) P0 (exp(lambda (V_rv - V_d)) - 1)

with e(t) the heart unit's normalised double-Hill activation (same period and
timing, so the ventricles contract together).  Valves are ideal diodes with a
resistance: Q = max(0, dP / R).

Parameters (``VenousReturnParameters``), from the minimal haemodynamic model of
Smith BW, Chase JG, Nokes RI, Shaw GM, Wake G, "Minimal haemodynamic system
model including ventricular interaction and valve dynamics", Med Eng Phys
2004;26:131-139, as transcribed in Physiolibrary's HemodynamicsSmith model
(github.com/TomasKulhanek/Physiolibrary-models, FMITest package), the source
the heart unit takes its valve resistances from:

* ``E_sv`` = 0.0059 mmHg/mL (vena cava elastance, 786602 Pa/m^3);
* ``R_tc`` = 0.0237 mmHg s/mL (tricuspid valve, 3159740.58 Pa s m^-3);
* ``E_es_rv`` = 0.585 mmHg/mL (right-ventricular end-systolic elastance,
  77993596.6 Pa/m^3), ``P0_rv`` = 0.2157 mmHg (28.757 Pa) and
  ``lambda_rv`` = 0.023 1/mL (23000 1/m^3) (right-ventricular end-diastolic
  relation);
* ``R_pv`` = 0.0055 mmHg s/mL (pulmonary valve, 733273.13 Pa s m^-3);
* ``E_pa`` = 0.369 mmHg/mL (pulmonary arteries, 49195960.96 Pa/m^3);
* ``R_pul`` = 0.1552 mmHg s/mL (pulmonary vascular resistance, 20691634.53 Pa s m^-3);
* ``E_pu`` = 0.0073 mmHg/mL (pulmonary veins with the left atrium, 973253.43 Pa/m^3).

Deviations from the source (choices of this toolkit, stated): no inertances,
no ventricular interaction (septum, pericardium), no intrathoracic pressure
(Smith: -4 mmHg on the pulmonary vessels), and the right ventricle uses the
left heart's double-Hill activation instead of Smith's Gaussian.  The initial
volumes are set from target pressures (``P_sv0`` = 4 mmHg, ``P_rv0`` = 2 mmHg
at end-diastole, ``P_pa0`` = 15 mmHg, ``P_pu0`` = 10 mmHg, the heart unit's
default left-atrial pressure), so the loop starts near its working point; the
total stressed volume they imply is what the closed loop then conserves.

Coupling (co-simulation and in-process alike): inputs are the step-mean
venous inflows ``Q_in[i]`` of the coming step (the Windkessels' ``Q_ven``) and
the heart's step-mean mitral flow ``Q_mv`` over the same step; outputs the
systemic venous pressure ``P_sv`` (the Windkessels' ``P_out``) and the
left-atrial pressure ``P_la`` (the heart's ``P_la``).  The chambers are
integrated with Heun's method on sub-steps of at most ``dt_max`` with the
inputs held; every flow moves volume from one chamber to the next, so the
unit's volume changes by exactly (sum Q_in - Q_mv) h up to round-off.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from ..errors import StepTooLongError
from .heart import DoubleHillActivation, HeartParameters
from ..units import MMHG, MMHG_PER_ML, MMHG_S_PER_ML

ML = 1.0e-6
_HP = HeartParameters()


@dataclass
class VenousReturnParameters:
    """SI units; defaults from Smith et al. 2004 (see the module docstring)."""
    E_sv: float = 0.0059 * MMHG_PER_ML  # Pa/m^3
    R_tc: float = 0.0237 * MMHG_S_PER_ML  # Pa s m^-3
    E_es_rv: float = 0.585 * MMHG_PER_ML  # Pa/m^3
    P0_rv: float = 0.2157 * MMHG  # Pa
    lambda_rv: float = 0.023 / ML  # 1/m^3
    R_pv: float = 0.0055 * MMHG_S_PER_ML  # Pa s m^-3
    E_pa: float = 0.369 * MMHG_PER_ML  # Pa/m^3
    R_pul: float = 0.1552 * MMHG_S_PER_ML  # Pa s m^-3
    E_pu: float = 0.0073 * MMHG_PER_ML  # Pa/m^3
    # activation: the heart unit's (HeartParameters defaults)
    period: float = _HP.period
    m1: float = _HP.m1
    m2: float = _HP.m2
    tau1: float = _HP.tau1
    tau2: float = _HP.tau2
    # initial state, as pressures [Pa] (volumes follow from the elastances)
    P_sv0: float = 4.0 * MMHG
    P_rv0: float = 2.0 * MMHG
    P_pa0: float = 15.0 * MMHG
    P_pu0: float = 10.0 * MMHG
    dt_max: float = 1.0e-4  # s

    def check(self):
        for f in fields(self):  # (not asdict: it deep-copies, and this runs every step)
            name, value = f.name, getattr(self, f.name)
            if not math.isfinite(value):
                raise ValueError(f"venous-return parameter {name} = {value!r} must be finite")
        for name in ("E_sv", "R_tc", "E_es_rv", "P0_rv", "lambda_rv", "R_pv", "E_pa", "R_pul", "E_pu",
                     "period", "m1", "m2", "tau1", "tau2", "dt_max"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"venous-return parameter {name} = {getattr(self, name)!r} must be > 0")
        for name in ("P_sv0", "P_rv0", "P_pa0", "P_pu0"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"venous-return parameter {name} = {getattr(self, name)!r} must be >= 0")

    def initial_volumes(self):
        """(V_sv, V_rv, V_pa, V_pu) [m^3] at the initial pressures (RV relaxed: e = 0)."""
        V_rv = math.log1p(self.P_rv0 / self.P0_rv) / self.lambda_rv
        return self.P_sv0 / self.E_sv, V_rv, self.P_pa0 / self.E_pa, self.P_pu0 / self.E_pu


@dataclass
class VenousReturnState:
    t: float = 0.0
    V_sv: float = 0.0
    V_rv: float = 0.0
    V_pa: float = 0.0
    V_pu: float = 0.0
    V_in: float = 0.0  # m^3 received from the Windkessels since the start
    V_out: float = 0.0  # m^3 given to the left ventricle (mitral) since the start
    Q_tc: float = 0.0  # step means of the last step [m^3/s]
    Q_pv: float = 0.0
    Q_pul: float = 0.0


class VenousReturn:
    """See the module docstring.  ``Q_in`` (list, m^3/s) and ``Q_mv`` (m^3/s) are the inputs."""

    def __init__(self, params: VenousReturnParameters | None = None, n_inlets=1, **overrides):
        self.params = params if params is not None else VenousReturnParameters()
        for key, value in overrides.items():
            if not hasattr(self.params, key):
                raise TypeError(f"unknown venous-return parameter {key!r}")
            setattr(self.params, key, value)
        if int(n_inlets) < 1:
            raise ValueError(f"n_inlets = {n_inlets!r} must be >= 1")
        self.Q_in = [0.0] * int(n_inlets)
        self.Q_mv = 0.0
        self._activation = DoubleHillActivation()
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self):
        self.params.check()
        V_sv, V_rv, V_pa, V_pu = self.params.initial_volumes()
        self.state = VenousReturnState(V_sv=V_sv, V_rv=V_rv, V_pa=V_pa, V_pu=V_pu)

    def get_state(self) -> dict:
        return {"state": asdict(self.state), "params": asdict(self.params),
                "inputs": (list(self.Q_in), self.Q_mv)}

    def set_state(self, snapshot: dict):
        self.state = VenousReturnState(**snapshot["state"])
        self.params = VenousReturnParameters(**snapshot["params"])
        q_in, self.Q_mv = snapshot["inputs"]
        self.Q_in = list(q_in)

    def set_inflows(self, values):
        if len(values) != len(self.Q_in):
            raise ValueError(f"{len(values)} inflows given, the unit has {len(self.Q_in)} inlets")
        self.Q_in[:] = [float(v) for v in values]

    # ------------------------------------------------------------------ laws
    def activation(self, t) -> float:
        return self._activation(t, self.params)

    def rv_pressure(self, V, e) -> float:
        p = self.params
        passive = p.P0_rv * math.expm1(min(p.lambda_rv * V, 700.0))
        return e * p.E_es_rv * V + (1.0 - e) * passive

    def _flows(self, V_sv, V_rv, V_pa, V_pu, e):
        p = self.params
        P_sv = p.E_sv * V_sv
        P_rv = self.rv_pressure(V_rv, e)
        P_pa = p.E_pa * V_pa
        P_pu = p.E_pu * V_pu
        q_tc = (P_sv - P_rv) / p.R_tc
        q_pv = (P_rv - P_pa) / p.R_pv
        return (q_tc if q_tc > 0.0 else 0.0, q_pv if q_pv > 0.0 else 0.0, (P_pa - P_pu) / p.R_pul)

    @property
    def t(self):
        return self.state.t

    @property
    def P_sv(self) -> float:
        return self.params.E_sv * self.state.V_sv

    @property
    def P_la(self) -> float:
        return self.params.E_pu * self.state.V_pu

    @property
    def P_pa(self) -> float:
        return self.params.E_pa * self.state.V_pa

    @property
    def P_rv(self) -> float:
        return self.rv_pressure(self.state.V_rv, self.activation(self.state.t))

    @property
    def total_volume(self) -> float:
        s = self.state
        return s.V_sv + s.V_rv + s.V_pa + s.V_pu

    # ------------------------------------------------------------------ stepping
    def step(self, h: float):
        """Advance over [t, t+h] with Q_in and Q_mv held (Heun on sub-steps <= dt_max)."""
        if not (h >= 0.0 and math.isfinite(h)):
            raise ValueError(f"step size h = {h!r} must be a finite number >= 0")
        q_in = math.fsum(self.Q_in)
        q_mv = self.Q_mv
        if not (math.isfinite(q_in) and math.isfinite(q_mv)):
            raise ValueError(f"non-finite input: sum Q_in = {q_in!r}, Q_mv = {q_mv!r}")
        if h == 0.0:
            return
        p, s = self.params, self.state
        n = max(1, int(math.ceil(h / p.dt_max - 1e-9)))
        dt = h / n
        V_sv, V_rv, V_pa, V_pu = s.V_sv, s.V_rv, s.V_pa, s.V_pu
        t0 = s.t
        v_tc = v_pv = v_pul = 0.0
        for k in range(n):
            ta = t0 + k * dt
            a1, b1, c1 = self._flows(V_sv, V_rv, V_pa, V_pu, self.activation(ta))
            # predictor (Euler), corrector (trapezoid): the same flows move volume between
            # neighbours in both stages, so the sum changes by (q_in - q_mv) dt exactly
            Ps = (V_sv + dt * (q_in - a1), V_rv + dt * (a1 - b1), V_pa + dt * (b1 - c1),
                  V_pu + dt * (c1 - q_mv))
            a2, b2, c2 = self._flows(*Ps, self.activation(ta + dt))
            qa, qb, qc = 0.5 * (a1 + a2), 0.5 * (b1 + b2), 0.5 * (c1 + c2)
            V_sv += dt * (q_in - qa)
            V_rv += dt * (qa - qb)
            V_pa += dt * (qb - qc)
            V_pu += dt * (qc - q_mv)
            v_tc += dt * qa
            v_pv += dt * qb
            v_pul += dt * qc
        t1 = t0 + h
        for name, v in (("systemic veins", V_sv), ("right ventricle", V_rv),
                        ("pulmonary arteries", V_pa), ("pulmonary veins", V_pu)):
            if not (math.isfinite(v) and v >= 0.0):
                # a finite negative volume: the held flows moved more than the compartment
                # holds, and a shorter step moves less; a non-finite one is no step's fault
                error = StepTooLongError if math.isfinite(v) else ValueError
                raise error(f"the {name}' volume became {v * 1e6:.4g} mL at t = {t1:.6g} s "
                            f"(sum Q_in = {q_in:.4g}, Q_mv = {q_mv:.4g} m^3/s). Fix: check the "
                            "coupling (step-mean flows in m^3/s) and the initial pressures")
        s.V_sv, s.V_rv, s.V_pa, s.V_pu = V_sv, V_rv, V_pa, V_pu
        s.V_in += q_in * h
        s.V_out += q_mv * h
        s.Q_tc, s.Q_pv, s.Q_pul = v_tc / h, v_pv / h, v_pul / h
        s.t = t1


__all__ = ["VenousReturn", "VenousReturnParameters", "VenousReturnState"]
