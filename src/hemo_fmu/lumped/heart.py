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
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from ..checks import implausible
from ..errors import StepTooLongError
from ..units import ML, MMHG, MMHG_PER_ML, MMHG_S_PER_ML


# The quantity of each parameter (its range: hemo_fmu.checks.RANGES): E_max = 1e300 ran to
# P_lv = -1.4e285 Pa, a period in ms or an elastance in mmHg/mL is refused by name.  (The
# valve resistances are not peripheral ones: an ideal open valve is near 0, so they are
# only required positive.)
EXPECTED = {"period": "period", "E_max": "elastance", "E_min": "elastance"}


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
        """Raise ValueError naming the first parameter outside its domain."""
        positive = ("period", "E_max", "E_min", "m1", "m2", "tau1", "tau2", "R_mv", "R_av",
                    "V_lv0", "dt_max")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"heart parameter {name} = {value!r} must be a positive finite number")
        for name, quantity in EXPECTED.items():  # orders of magnitude off: a unit slip
            problem = implausible(getattr(self, name), quantity)
            if problem:
                raise ValueError(f"heart parameter {name}: {problem}")
        if self.dt_max < self.period * 1e-6:  # 1e-300 s: a doStep that never returns
            raise ValueError(f"heart parameter dt_max = {self.dt_max:.3g} s is below period / 1e6 "
                             f"({self.period * 1e-6:.3g} s): a macro step would take millions of "
                             "internal steps; give dt_max of about 1e-4 s")
        if self.E_min >= self.E_max:
            raise ValueError(f"heart parameter E_min = {self.E_min:.4g} Pa/m^3 must be below "
                             f"E_max = {self.E_max:.4g} Pa/m^3")
        if not 0.0 < self.tau1 < 1.0 or not 0.0 < self.tau2 < 1.0:
            raise ValueError("heart parameters tau1, tau2 are fractions of the period, in (0, 1)")
        if not math.isfinite(self.V0) or self.V0 < 0.0:
            raise ValueError(f"heart parameter V0 = {self.V0!r} must be >= 0")


def double_hill(t_frac, m1, m2, tau1, tau2):
    """Un-normalised double-Hill activation at t_frac = t/T in [0, 1) (tau1, tau2 in units of T)."""
    t_frac = np.asarray(t_frac, dtype=float)
    g1 = (t_frac / tau1) ** m1
    g2 = (t_frac / tau2) ** m2
    return g1 / (1.0 + g1) / (1.0 + g2)


def double_hill_peak(m1, m2, tau1, tau2):
    """Maximum of the un-normalised double-Hill over one period (grid + golden refinement)."""
    x = np.linspace(0.0, 1.0, 20001)
    y = double_hill(x, m1, m2, tau1, tau2)
    k = int(np.argmax(y))
    lo, hi = x[max(k - 1, 0)], x[min(k + 1, len(x) - 1)]
    invphi = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(80):
        a = hi - invphi * (hi - lo)
        b = lo + invphi * (hi - lo)
        if double_hill(a, m1, m2, tau1, tau2) > double_hill(b, m1, m2, tau1, tau2):
            hi = b
        else:
            lo = a
    return float(max(y[k], double_hill(0.5 * (lo + hi), m1, m2, tau1, tau2)))


class DoubleHillActivation:
    """Normalised activation e(t) in [0, 1] of a periodic double-Hill (Stergiopulos et al.
    1996), for parameters with period, m1, m2, tau1, tau2; the peak is recomputed only
    when the shape changes."""

    def __init__(self):
        self._key = None
        self._peak = 1.0

    def __call__(self, t, p) -> float:
        key = (p.m1, p.m2, p.tau1, p.tau2)
        if key != self._key:
            self._peak = double_hill_peak(*key)
            self._key = key
        x = t / p.period
        x -= math.floor(x)
        g1 = (x / p.tau1) ** p.m1
        g2 = (x / p.tau2) ** p.m2
        return g1 / (1.0 + g1) / (1.0 + g2) / self._peak


@dataclass
class HeartState:
    t: float = 0.0  # s
    V_lv: float = 0.0  # m^3
    V_mv: float = 0.0  # m^3 through the mitral valve since the start
    V_ao: float = 0.0  # m^3 ejected into the aorta since the start
    Q_mv: float = 0.0  # m^3/s, step-mean mitral flow of the last step


class LeftHeart:
    """Time-varying elastance left ventricle with mitral valve; Thevenin outputs for the aorta.

    Inputs (attributes, SI): ``P_la`` [Pa] left-atrial pressure, ``Q_ao``
    [m^3/s] step-mean aortic flow of the step about to be taken (heart -> tree),
    ``P_ao`` [Pa] aortic-root pressure.  Outputs: ``P_src`` (= ``P_lv``) [Pa],
    ``R`` (= R_av) [Pa s m^-3], ``open``; ``V_lv``, ``Q_mv`` and the volume
    integrals ``V_mv``, ``V_ao`` [m^3].
    """

    def __init__(self, params: HeartParameters | None = None, **overrides):
        self.params = params if params is not None else HeartParameters()
        for key, value in overrides.items():
            if key not in {f.name for f in fields(HeartParameters)}:
                raise TypeError(f"unknown heart parameter {key!r}")
            setattr(self.params, key, value)
        self._activation = DoubleHillActivation()
        self.P_la = self.params.P_la_default
        self.Q_ao = 0.0
        self.P_ao = 0.0
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self):
        self.params.check()
        self.state = HeartState(t=0.0, V_lv=self.params.V_lv0)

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
        return self._activation(t, self.params)

    def elastance(self, t) -> float:
        """E(t) [Pa/m^3]."""
        p = self.params
        return p.E_min + (p.E_max - p.E_min) * self.activation(t)

    @property
    def t(self) -> float:
        return self.state.t

    @property
    def V_lv(self) -> float:
        return self.state.V_lv

    @property
    def P_lv(self) -> float:
        """Ventricular pressure [Pa] at the current time."""
        return self.elastance(self.state.t) * (self.state.V_lv - self.params.V0)

    @property
    def P_src(self) -> float:
        return self.P_lv

    @property
    def R(self) -> float:
        return self.params.R_av

    @property
    def open(self) -> bool:
        return self.P_lv > self.P_ao

    # ------------------------------------------------------------------ stepping
    def step(self, h: float):
        """Advance over [t, t+h]: mitral inflow (implicit), aortic outflow = Q_ao h exactly."""
        if not (h >= 0.0 and math.isfinite(h)):
            raise ValueError(f"step size h = {h!r} must be a finite number >= 0")
        if not (math.isfinite(self.Q_ao) and math.isfinite(self.P_la)):
            raise ValueError(f"non-finite input: Q_ao = {self.Q_ao!r}, P_la = {self.P_la!r}")
        if h == 0.0:
            return
        p, s = self.params, self.state
        n = max(1, int(math.ceil(h / p.dt_max - 1e-9)))
        dt = h / n
        q_out = self.Q_ao
        v = s.V_lv
        v_mv = 0.0
        t0 = s.t
        for k in range(1, n + 1):
            e = self.elastance(t0 + k * dt)
            v_star = v - dt * q_out
            # backward Euler with the valve open: v = v* + dt (P_la - e (v - V0)) / R_mv
            v_open = (v_star + dt * (self.P_la + e * p.V0) / p.R_mv) / (1.0 + dt * e / p.R_mv)
            if self.P_la - e * (v_open - p.V0) > 0.0:
                v_mv += v_open - v_star
                v = v_open
            else:
                v = v_star
        if not math.isfinite(v):
            raise ValueError(f"left-ventricular volume became {v!r} at t = {t0 + h:.6g} s "
                             f"(Q_ao = {q_out!r} m^3/s, P_la = {self.P_la!r} Pa)")
        if v <= 0.0:  # checked before the state changes: a shorter step drains less (Q_ao h)
            raise StepTooLongError(
                f"left-ventricular volume became {v * 1e6:.4g} mL at t = {t0 + h:.6g} s: "
                f"the aortic outflow Q_ao = {q_out:.4g} m^3/s drained the ventricle within the "
                f"step h = {h:.6g} s. Fix: check the coupling (Q_ao is the tree inlet's step-mean "
                "flow, m^3/s), or retry with a shorter step", time=t0)
        s.V_lv = v
        s.V_mv += v_mv
        s.V_ao += q_out * h
        s.Q_mv = v_mv / h
        s.t = t0 + h


def lumped_check(heart: LeftHeart | None = None, R1=None, R2=None, C=None, P_out=0.0,
                 cycles=30, dt=1.0e-4):
    """Heart + 3-element Windkessel run monolithically (both explicit at dt): pressures and output.

    The load defaults to ``WindkesselParameters.systemic()``.  The aortic flow
    is the diode law through the two series resistances,
    Q = max(0, (P_lv - P_C) / (R_av + R1)); aortic pressure P_ao = P_C + R1 Q.
    Returns the last cycle's systolic/diastolic/mean aortic pressure [mmHg],
    cardiac output [L/min], stroke volume, end-diastolic and end-systolic
    volumes [mL].
    """
    from .windkessel import Windkessel3, WindkesselParameters

    heart = heart or LeftHeart()
    wkp = WindkesselParameters.systemic()
    for name, value in (("R1", R1), ("R2", R2), ("C", C)):
        if value is not None:
            setattr(wkp, name, value)
    wkp.P_C0 = 80.0 * MMHG
    wk = Windkessel3(wkp)
    wk.P_out = P_out
    T = heart.params.period
    n_per = int(round(T / dt))
    P_ao = np.empty(n_per)
    V = np.empty(n_per)
    for cycle in range(cycles):
        v_ao0 = heart.state.V_ao
        for k in range(n_per):
            q = max(0.0, (heart.P_lv - wk.P_C) / (heart.R + wkp.R1))
            P_ao[k] = wk.P_C + wkp.R1 * q
            V[k] = heart.V_lv
            heart.Q_ao = q
            heart.P_ao = P_ao[k]
            heart.step(dt)
            wk.Q = q
            wk.step(dt)
        sv = heart.state.V_ao - v_ao0
    return {"systolic_mmHg": float(P_ao.max() / MMHG), "diastolic_mmHg": float(P_ao.min() / MMHG),
            "mean_mmHg": float(P_ao.mean() / MMHG), "cardiac_output_L_min": float(sv / T * 6e4),
            "stroke_volume_mL": float(sv / ML), "EDV_mL": float(V.max() / ML),
            "ESV_mL": float(V.min() / ML), "cycles": cycles, "dt": dt}
