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

Where it runs: the C core (native/core/venous_return.c, API in native/core/hemo_lumped.h:
``hemo_venous_return_check``, ``hemo_venous_return_init``, ``hemo_venous_return_step``,
``hemo_venous_return_outputs``; the activation is the heart's ``hemo_double_hill``).
``VenousReturn`` is its Python face.
"""
from __future__ import annotations

import ctypes
from dataclasses import asdict, dataclass

from . import _core
from .heart import HeartParameters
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
        """Raise ValueError naming the first parameter outside its domain
        (hemo_venous_return_check: all finite, the initial pressures >= 0, the rest > 0)."""
        _core.check("venous_return", _binding(), self)

    def initial_volumes(self):
        """(V_sv, V_rv, V_pa, V_pu) [m^3] at the initial pressures (RV relaxed: e = 0)."""
        out = (ctypes.c_double * 4)()
        _core.lib().hemo_venous_return_initial_volumes(_binding().params(self), out)
        return tuple(out)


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


_BINDING = None


def _binding():
    global _BINDING
    if _BINDING is None:
        _BINDING = _core.bind("venous_return", VenousReturnParameters, VenousReturnState)
    return _BINDING


# hemo_venous_return_out
_P_SV, _P_LA, _P_PA, _P_RV, _TOTAL_VOLUME, _ACTIVATION, _N_OUT = range(7)


class VenousReturn:
    """See the module docstring.  ``Q_in`` (list, m^3/s) and ``Q_mv`` (m^3/s) are the inputs.
    The model is the C core's (hemo_venous_return_*)."""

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
        self._b = _binding()
        self._c = self._b.new_state()
        self._out = (ctypes.c_double * _N_OUT)()
        self._msg = _core.message_buffer()
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self):
        _core.raise_for(_core.lib().hemo_venous_return_init(self._b.params(self.params), self._c,
                                                            self._msg, _core.MSG_LEN), self._msg)
        self.state = VenousReturnState()
        self._b.take_state(self._c, self.state)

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
        return _core.lib().hemo_venous_return_activation(self._b.params(self.params), self._c,
                                                         float(t))

    def rv_pressure(self, V, e) -> float:
        return _core.lib().hemo_venous_return_rv_pressure(self._b.params(self.params), float(V),
                                                          float(e))

    def _outputs(self):
        self._b.put_state(self.state, self._c)
        _core.lib().hemo_venous_return_outputs(self._b.params(self.params), self._c, self._out)
        return self._out

    @property
    def t(self):
        return self.state.t

    @property
    def P_sv(self) -> float:
        return self._outputs()[_P_SV]

    @property
    def P_la(self) -> float:
        return self._outputs()[_P_LA]

    @property
    def P_pa(self) -> float:
        return self._outputs()[_P_PA]

    @property
    def P_rv(self) -> float:
        return self._outputs()[_P_RV]

    @property
    def total_volume(self) -> float:
        return self._outputs()[_TOTAL_VOLUME]

    # ------------------------------------------------------------------ stepping
    def step(self, h: float):
        """Advance over [t, t+h] with Q_in and Q_mv held (Heun on sub-steps <= dt_max:
        hemo_venous_return_step; the state is unchanged when it fails)."""
        q_in = (ctypes.c_double * len(self.Q_in))(*self.Q_in)
        self._b.put_state(self.state, self._c)
        status = _core.lib().hemo_venous_return_step(
            self._b.params(self.params), self._c, q_in, len(self.Q_in), float(self.Q_mv),
            float(h), 0, self._msg, _core.MSG_LEN)
        if status != _core.OK:
            _core.raise_for(status, self._msg, time=self.state.t)
        self._b.take_state(self._c, self.state)


__all__ = ["VenousReturn", "VenousReturnParameters", "VenousReturnState"]
