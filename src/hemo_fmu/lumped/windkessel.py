"""A 3-element (RCR) Windkessel for co-simulation: Thevenin outputs, step-mean flow in.

Circuit: inflow Q -> R1 -> node P_C (capacitor C to P_out) -> R2 -> P_out::

    C dP_C/dt = Q - (P_C - P_out) / R2,      P_in = P_C + R1 Q

As a co-simulation unit the Windkessel exports its Thevenin equivalent seen
from the tree (``P_src`` = P_C, ``R`` = R1) and receives the tree outlet's
step-mean flow Q (volume passed / macro step, tree -> Windkessel).  With Q and
P_out held over the step, P_C is integrated exactly::

    P_C(t+h) = P_inf + (P_C(t) - P_inf) exp(-h / (R2 C)),    P_inf = P_out + R2 Q

and the venous outflow volume is the exact balance
V_ven += Q h - C (P_C(t+h) - P_C(t)), so tree + Windkessel + venous side
conserve volume to round-off.  The step response to a constant Q is the
analytic one at any step size.

Where it runs: the C core (native/core/windkessel.c, API in native/core/hemo_lumped.h:
``hemo_windkessel_check``, ``hemo_windkessel_init``, ``hemo_windkessel_step``,
``hemo_windkessel_outputs``; the capacitor update is the tree ports' own
``relaxed_capacitor_pressure``).  ``Windkessel3`` is its Python face.
"""
from __future__ import annotations

import ctypes
from dataclasses import asdict, dataclass

from ..units import MMHG, MMHG_S_PER_ML, ML_PER_MMHG
from . import _core


@dataclass
class WindkesselParameters:
    """R1 [Pa s m^-3], R2 [Pa s m^-3], C [m^3/Pa], P_C0 [Pa] initial capacitor pressure.

    Defaults: the outlet Windkessel of the common carotid artery benchmark
    (Boileau et al., Int J Numer Meth Biomed Eng 2015;31:e02732, benchmark 2;
    the review's verification table "CCA": R1 = 3.38e8, R2 = 1.78e9 Pa s m^-3,
    C = 1.75e-10 m^3/Pa; scenarios/cca.toml).  ``P_C0`` = 0 Pa as in that
    benchmark (P_out = 0).  ``systemic()`` gives a whole-body load for the
    heart (see there).
    """
    R1: float = 3.38e8
    R2: float = 1.78e9
    C: float = 1.75e-10
    P_C0: float = 0.0

    @classmethod
    def systemic(cls) -> "WindkesselParameters":
        """Whole systemic circulation as one RCR, the load of the heart's lumped check.

        * R1 + R2 = 1.2 mmHg s/mL: total peripheral resistance R = (P_mean - P_ven)/CO
          (Westerhof, Lankhaar & Westerhof, "The arterial Windkessel", Med Biol Eng
          Comput 2009;47:131-141) for a mean pressure of 100 mmHg at 5 L/min and
          P_ven = 0; it lies in the human range 0.6-1.8 mmHg s/mL of Segers et al.
          (Am J Physiol 2002, "Relation of effective arterial elastance to arterial
          system properties").  Smith et al. 2004 use 1.0889.
        * C = 1/0.6913 = 1.4466 mL/mmHg: the aortic compliance of Smith BW et al.,
          Med Eng Phys 2004;26:131-139 (Physiolibrary HemodynamicsSmith: aorta
          elastance 92165766.4 Pa/m^3 = 0.6913 mmHg/mL); inside Segers' range
          0.5-2.0 mL/mmHg.
        * R1 = 0.05 mmHg s/mL: an assumed aortic characteristic impedance of the
          usual adult order (not fitted to a data set).
        * P_C0 = 80 mmHg: starts the loop near its diastolic pressure (choice).
        """
        R1 = 0.05 * MMHG_S_PER_ML
        return cls(R1=R1, R2=1.2 * MMHG_S_PER_ML - R1, C=1.0 / 0.6913 * ML_PER_MMHG,
                   P_C0=80.0 * MMHG)

    def check(self):
        """Raise ValueError naming the first parameter outside its domain
        (hemo_windkessel_check: R2, C positive finite, R1 >= 0, P_C0 finite)."""
        _core.check("windkessel", _binding(), self)


@dataclass
class WindkesselState:
    t: float = 0.0
    P_C: float = 0.0  # Pa
    V_in: float = 0.0  # m^3 received since the start
    V_ven: float = 0.0  # m^3 passed to the venous side since the start
    Q_ven: float = 0.0  # m^3/s, step-mean venous outflow of the last step


_BINDING = None


def _binding():
    global _BINDING
    if _BINDING is None:
        _BINDING = _core.bind("windkessel", WindkesselParameters, WindkesselState)
    return _BINDING


_P_IN, _STORED_VOLUME, _N_OUT = range(3)  # hemo_windkessel_out


class Windkessel3:
    """RCR Windkessel.  Inputs ``Q`` [m^3/s] (step-mean inflow), ``P_out`` [Pa] (venous pressure).

    Outputs: ``P_src`` = ``P_C`` [Pa], ``R`` = R1 [Pa s m^-3], ``Q_ven`` [m^3/s]
    (step-mean venous outflow), ``V_ven`` [m^3] and ``P_in`` = P_C + R1 Q [Pa].
    The model is the C core's (hemo_windkessel_*).
    """

    def __init__(self, params: WindkesselParameters | None = None, **overrides):
        self.params = params if params is not None else WindkesselParameters()
        for key, value in overrides.items():
            if not hasattr(self.params, key):
                raise TypeError(f"unknown Windkessel parameter {key!r}")
            setattr(self.params, key, value)
        self._b = _binding()
        self._c = self._b.new_state()
        self._out = (ctypes.c_double * _N_OUT)()
        self._msg = _core.message_buffer()
        self.Q = 0.0
        self.P_out = 0.0
        self.reset()

    def reset(self):
        _core.raise_for(_core.lib().hemo_windkessel_init(self._b.params(self.params), self._c,
                                                         self._msg, _core.MSG_LEN), self._msg)
        self.state = WindkesselState()
        self._b.take_state(self._c, self.state)

    def get_state(self) -> dict:
        return {"state": asdict(self.state), "params": asdict(self.params),
                "inputs": (self.Q, self.P_out)}

    def set_state(self, snapshot: dict):
        self.state = WindkesselState(**snapshot["state"])
        self.params = WindkesselParameters(**snapshot["params"])
        self.Q, self.P_out = snapshot["inputs"]

    def _outputs(self):
        self._b.put_state(self.state, self._c)
        _core.lib().hemo_windkessel_outputs(self._b.params(self.params), self._c, float(self.Q),
                                            float(self.P_out), self._out)
        return self._out

    @property
    def t(self) -> float:
        return self.state.t

    @property
    def P_C(self) -> float:
        return self.state.P_C

    @property
    def P_src(self) -> float:
        return self.state.P_C

    @property
    def R(self) -> float:
        return self.params.R1

    @property
    def P_in(self) -> float:
        return self._outputs()[_P_IN]

    @property
    def stored_volume(self) -> float:
        """C (P_C - P_out) [m^3]: the volume the capacitor holds above its venous level."""
        return self._outputs()[_STORED_VOLUME]

    def step(self, h: float):
        """Exact update over [t, t+h] with Q and P_out held constant (hemo_windkessel_step)."""
        self._b.put_state(self.state, self._c)
        status = _core.lib().hemo_windkessel_step(self._b.params(self.params), self._c,
                                                  float(self.Q), float(self.P_out), float(h),
                                                  self._msg, _core.MSG_LEN)
        if status != _core.OK:
            _core.raise_for(status, self._msg, time=self.state.t)
        self._b.take_state(self._c, self.state)


__all__ = ["MMHG", "Windkessel3", "WindkesselParameters", "WindkesselState"]
