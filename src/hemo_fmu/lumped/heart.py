"""A left heart for co-simulation: time-varying elastance ventricle, mitral and aortic valves.

The ventricle is a time-varying elastance (Suga & Sagawa's E(t) concept)::

    P_lv = E(t) (V_lv - V0),     E(t) = E_min + (E_max - E_min) e(t mod T)

with the normalised double-Hill activation of Stergiopulos, Meister & Westerhof
(1996)::

    e(t) = [g1 / (1 + g1)] [1 / (1 + g2)] / max(...),  g1 = (t/tau1)^m1, g2 = (t/tau2)^m2

so e is 0 at t = 0 (start of contraction) and peaks at 1.

Valves
------
* mitral: an ideal diode with a resistance, fed from the left-atrial pressure
  P_la (an input, so a venous-return unit can drive it)::

      Q_mv = max(0, (P_la - P_lv) / R_mv)

  integrated implicitly inside the heart (backward Euler in V_lv on sub-steps
  of at most ``dt_max``), so it is stable for any macro step;
* aortic: not solved here.  The heart exports its Thevenin equivalent
  (``P_src`` = P_lv, ``R`` = R_av, ``open``) to the 1D tree, which solves the
  valve law together with the outgoing characteristic at every one of its own
  steps (ports.py, Thevenin law), and returns the step-mean aortic flow
  ``Q_ao`` = volume passed / macro step.  The heart then removes exactly that
  volume: V_lv(t+h) = V_lv(t) + V_mv - Q_ao h.  Volume is conserved across the
  two units to round-off.

  ``open`` is P_lv > P_ao with P_ao the aortic-root pressure (an input, the
  tree port's ``P`` output).  Left at its default 0 Pa, the valve is reported
  open whenever P_lv > 0 and the tree's one-way valve (``valve = true`` on the
  Thevenin port) does the closing; connect P_ao *and* set ``valve = true`` for
  an exact diode without backflow.

Coupling order (what the in-process reference and the FMU master do): read
the heart's Thevenin outputs at t, step the tree over [t, t+h], give the heart
the tree's step-mean inlet flow and the root pressure at t+h, step the heart.

Units: SI inside (Pa, m^3, s); defaults are written in the literature's units
(mmHg, mL) and converted once.

Where it runs: the C core (native/core/heart.c, API in native/core/hemo_lumped.h:
``hemo_heart_check``, ``hemo_heart_init``, ``hemo_heart_step``, ``hemo_heart_outputs``,
``hemo_lumped_check``) holds every formula, sub-step loop, parameter check and failure of
this model, so a native FMU runs exactly it.  The classes here are its Python face: the
dataclasses are packed into the C parameter and state arrays (hemo_fmu.lumped._core) and a
status code becomes the exception it always was, with the C message.
"""
from __future__ import annotations

import ctypes
from dataclasses import asdict, dataclass, fields

import numpy as np

from ..units import ML, MMHG, MMHG_PER_ML, MMHG_S_PER_ML
from . import _core


@dataclass
class HeartParameters:
    """Parameters of the left heart, SI units.  Every default names its source.

    Ventricular elastance and timing (the project's lumped-check starting point,
    which gave 120/80 mmHg and 5.1 L/min):

    * ``period`` = 0.8 s (75 beats/min).
    * ``m1`` = 1.32, ``m2`` = 27.4, ``tau1`` = 0.269 T, ``tau2`` = 0.452 T: the
      double-Hill activation of Stergiopulos N, Meister J-J, Westerhof N,
      "Determinants of stroke volume and systolic and diastolic aortic
      pressure", Am J Physiol 1996;270:H2050-H2059 (the published
      coefficients).  ``tau1``/``tau2`` are stored as fractions of the period.
    * ``E_max`` = 2.6 mmHg/mL, ``E_min`` = 0.08 mmHg/mL, ``V0`` = 10 mL: the starting point.
    * ``P_la_default`` = 10 mmHg (the start value of the P_la input): calibrated
      by ``lumped_check``, deviating from the starting point's 8 mmHg.  With E_min = 0.08
      mmHg/mL the relaxed ventricle fills to at most V0 + P_la/E_min, i.e. 110 mL
      at 8 mmHg; the stroke volume is then bounded by about
      P_la/E_min - P_es/E_max = 100 - 36 = 64 mL, and the lumped check gives
      4.3 L/min with the Smith valves below, whatever the load.  10 mmHg (a
      normal mean left-atrial pressure) gives EDV 123 mL and 5.2 L/min.

    Valve resistances, from the minimal haemodynamic model of Smith BW, Chase JG,
    Nokes RI, Shaw GM, Wake G, Med Eng Phys 2004;26:131-139, as transcribed in
    Physiolibrary's HemodynamicsSmith model (github.com/TomasKulhanek/
    Physiolibrary-models, FMITest package: aorticValve R_on = 2399802.97 Pa s m^-3,
    mitralValve R_on = 2106493.72 Pa s m^-3):

    * ``R_av`` = 0.0180 mmHg s/mL (aortic valve, open);
    * ``R_mv`` = 0.0158 mmHg s/mL (mitral valve, open).

    Initial state and numerics (choices of this toolkit, not literature values):

    * ``V_lv0`` = V0 + P_la / E_min = 135 mL: the volume at which the relaxed
      ventricle is in equilibrium with the default atrial pressure, so the run
      starts at end-diastole (the activation starts at t = 0).
    * ``dt_max`` = 1e-4 s: largest internal sub-step of the mitral integration.
    """
    period: float = 0.8  # s
    E_max: float = 2.6 * MMHG_PER_ML  # Pa/m^3
    E_min: float = 0.08 * MMHG_PER_ML  # Pa/m^3
    V0: float = 10.0 * ML  # m^3
    m1: float = 1.32
    m2: float = 27.4
    tau1: float = 0.269  # fraction of the period
    tau2: float = 0.452  # fraction of the period
    R_mv: float = 0.0158 * MMHG_S_PER_ML  # Pa s m^-3
    R_av: float = 0.0180 * MMHG_S_PER_ML  # Pa s m^-3
    P_la_default: float = 10.0 * MMHG  # Pa
    V_lv0: float = 135.0 * ML  # m^3
    dt_max: float = 1.0e-4  # s

    def check(self):
        """Raise ValueError naming the first parameter outside its domain (hemo_heart_check:
        positive finite numbers, period and elastances of a plausible order of magnitude
        (hemo_fmu.checks.RANGES), dt_max >= period / 1e6, E_min < E_max, tau1 and tau2 in
        (0, 1), V0 >= 0)."""
        _core.check("heart", _binding(), self)


def double_hill(t_frac, m1, m2, tau1, tau2):
    """Un-normalised double-Hill activation at t_frac = t/T in [0, 1) (tau1, tau2 in units of T):
    hemo_double_hill of the core, elementwise."""
    x = np.asarray(t_frac, dtype=float)
    a, ptr = _core.double_array(x.ravel())
    out = np.empty_like(a)
    _core.lib().hemo_double_hill_n(a.size, ptr, float(m1), float(m2), float(tau1), float(tau2),
                                   out.ctypes.data_as(_core._PD))
    out = out.reshape(x.shape)
    return out if out.ndim else out[()]


def double_hill_peak(m1, m2, tau1, tau2):
    """Maximum of the un-normalised double-Hill over one period (grid + golden refinement:
    hemo_double_hill_peak of the core)."""
    return float(_core.lib().hemo_double_hill_peak(float(m1), float(m2), float(tau1), float(tau2)))


@dataclass
class HeartState:
    """The evolving entries of the C state (HEMO_HEART_S_*; the activation cache after them
    stays in the C array)."""
    t: float = 0.0  # s
    V_lv: float = 0.0  # m^3
    V_mv: float = 0.0  # m^3 through the mitral valve since the start
    V_ao: float = 0.0  # m^3 ejected into the aorta since the start
    Q_mv: float = 0.0  # m^3/s, step-mean mitral flow of the last step


_BINDING = None


def _binding():
    global _BINDING
    if _BINDING is None:
        _BINDING = _core.bind("heart", HeartParameters, HeartState)
    return _BINDING


# hemo_heart_out
_P_LV, _ELASTANCE, _ACTIVATION, _OPEN, _N_OUT = range(5)


class LeftHeart:
    """Time-varying elastance left ventricle with mitral valve; Thevenin outputs for the aorta.

    Inputs (attributes, SI): ``P_la`` [Pa] left-atrial pressure, ``Q_ao``
    [m^3/s] step-mean aortic flow of the step about to be taken (heart -> tree),
    ``P_ao`` [Pa] aortic-root pressure.  Outputs: ``P_src`` (= ``P_lv``) [Pa],
    ``R`` (= R_av) [Pa s m^-3], ``open``; ``V_lv``, ``Q_mv`` and the volume
    integrals ``V_mv``, ``V_ao`` [m^3].  The model is the C core's (hemo_heart_*).
    """

    def __init__(self, params: HeartParameters | None = None, **overrides):
        self.params = params if params is not None else HeartParameters()
        for key, value in overrides.items():
            if key not in {f.name for f in fields(HeartParameters)}:
                raise TypeError(f"unknown heart parameter {key!r}")
            setattr(self.params, key, value)
        self._b = _binding()
        self._c = self._b.new_state()  # the C state (with the activation cache)
        self._out = (ctypes.c_double * _N_OUT)()
        self._msg = _core.message_buffer()
        self.P_la = self.params.P_la_default
        self.Q_ao = 0.0
        self.P_ao = 0.0
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self):
        _core.raise_for(_core.lib().hemo_heart_init(self._b.params(self.params), self._c,
                                                    self._msg, _core.MSG_LEN), self._msg)
        self.state = HeartState()
        self._b.take_state(self._c, self.state)

    def get_state(self) -> dict:
        """Everything that evolves plus the inputs and parameters (restoring it is exact)."""
        return {"state": asdict(self.state), "params": asdict(self.params),
                "inputs": (self.P_la, self.Q_ao, self.P_ao)}

    def set_state(self, snapshot: dict):
        self.state = HeartState(**snapshot["state"])
        self.params = HeartParameters(**snapshot["params"])
        self.P_la, self.Q_ao, self.P_ao = snapshot["inputs"]

    # ------------------------------------------------------------------ laws
    def activation(self, t) -> float:
        """Normalised activation e(t) in [0, 1] (periodic)."""
        return _core.lib().hemo_heart_activation(self._b.params(self.params), self._c, float(t))

    def elastance(self, t) -> float:
        """E(t) [Pa/m^3]."""
        return _core.lib().hemo_heart_elastance(self._b.params(self.params), self._c, float(t))

    def _outputs(self):
        self._b.put_state(self.state, self._c)
        _core.lib().hemo_heart_outputs(self._b.params(self.params), self._c, float(self.P_ao),
                                       self._out)
        return self._out

    @property
    def t(self) -> float:
        return self.state.t

    @property
    def V_lv(self) -> float:
        return self.state.V_lv

    @property
    def P_lv(self) -> float:
        """Ventricular pressure [Pa] at the current time."""
        return self._outputs()[_P_LV]

    @property
    def P_src(self) -> float:
        return self.P_lv

    @property
    def R(self) -> float:
        return self.params.R_av

    @property
    def open(self) -> bool:
        return self._outputs()[_OPEN] == 1.0

    # ------------------------------------------------------------------ stepping
    def step(self, h: float):
        """Advance over [t, t+h]: mitral inflow (implicit), aortic outflow = Q_ao h exactly
        (hemo_heart_step; the state is unchanged when it fails)."""
        self._b.put_state(self.state, self._c)
        status = _core.lib().hemo_heart_step(self._b.params(self.params), self._c,
                                             float(self.P_la), float(self.Q_ao), float(h), 0,
                                             self._msg, _core.MSG_LEN)
        if status != _core.OK:
            _core.raise_for(status, self._msg, time=self.state.t)
        self._b.take_state(self._c, self.state)


def lumped_check(heart: LeftHeart | None = None, R1=None, R2=None, C=None, P_out=0.0,
                 cycles=30, dt=1.0e-4):
    """Heart + 3-element Windkessel run monolithically (both explicit at dt): pressures and output.

    The load defaults to ``WindkesselParameters.systemic()``.  The aortic flow
    is the diode law through the two series resistances,
    Q = max(0, (P_lv - P_C) / (R_av + R1)); aortic pressure P_ao = P_C + R1 Q
    (hemo_lumped_check of the core).
    Returns the last cycle's systolic/diastolic/mean aortic pressure [mmHg],
    cardiac output [L/min], stroke volume, end-diastolic and end-systolic
    volumes [mL].
    """
    from .windkessel import WindkesselParameters, _binding as _wk_binding

    heart = heart or LeftHeart()
    wkp = WindkesselParameters.systemic()
    for name, value in (("R1", R1), ("R2", R2), ("C", C)):
        if value is not None:
            setattr(wkp, name, value)
    wkp.P_C0 = 80.0 * MMHG
    T = heart.params.period
    n_per = int(round(T / dt))
    P_ao = np.empty(n_per)
    V = np.empty(n_per)
    sv = ctypes.c_double(0.0)
    heart._b.put_state(heart.state, heart._c)
    status = _core.lib().hemo_lumped_check(
        heart._b.params(heart.params), heart._c, float(heart.P_la), _wk_binding().params(wkp),
        float(P_out), int(cycles), n_per, float(dt), P_ao.ctypes.data_as(_core._PD),
        V.ctypes.data_as(_core._PD), ctypes.byref(sv), heart._msg, _core.MSG_LEN)
    heart._b.take_state(heart._c, heart.state)
    _core.raise_for(status, heart._msg, time=heart.state.t)
    sv = sv.value
    return {"systolic_mmHg": float(P_ao.max() / MMHG), "diastolic_mmHg": float(P_ao.min() / MMHG),
            "mean_mmHg": float(P_ao.mean() / MMHG), "cardiac_output_L_min": float(sv / T * 6e4),
            "stroke_volume_mL": float(sv / ML), "EDV_mL": float(V.max() / ML),
            "ESV_mL": float(V.min() / ML), "cycles": cycles, "dt": dt}
