"""The venous/pulmonary return FMU: ``VenousReturn`` (hemo_fmu.lumped.venous_return) over FMI 2.0.

Built like the other units (``build.build_venous_return``; slaves.py's ``UnitAdapter`` is
reused here): a generated slave script with a module name unique to the FMU forwards
every call to ``VenousReturnAdapter``; a failed step is fmi2Error with the reason
logged (fmi2Discard when the held inflows drained a compartment within the step: a
shorter step moves less); the FMU state is the unit's full snapshot.

Variables (SI):

* inputs ``Q_in_1`` ... ``Q_in_<n>`` [m3/s]: step-mean venous inflows of the coming step
  (connect the Windkessels' ``Q_ven``; ``n`` is fixed when the FMU is built), ``Q_mv``
  [m3/s]: the heart's step-mean mitral flow over the same step (connect ``heart.Q_mv``);
* outputs ``P_sv`` [Pa] (systemic venous pressure, connect to the Windkessels' ``P_out``),
  ``P_la`` [Pa] (left-atrial = pulmonary venous pressure, connect to ``heart.P_la``),
  ``P_rv``, ``P_pa`` [Pa], ``V_sv``, ``V_rv``, ``V_pa``, ``V_pu``, ``V_total`` [m3],
  ``V_in``, ``V_out`` [m3] (volumes received / given since the start), ``Q_tc``,
  ``Q_pv``, ``Q_pul`` [m3/s] (step means of the last step);
* parameters: every field of ``VenousReturnParameters`` (the initial pressures and
  ``dt_max`` fixed, the rest tunable).

Coupling order: the heart and the Windkessels step before this unit in a
Gauss-Seidel master (their step-mean flows over [t, t+h] are this unit's inputs
over the same step), which makes the loop conserve volume to round-off.
"""
from __future__ import annotations

from dataclasses import fields

from pythonfmu.default_experiment import DefaultExperiment

from .. import __version__
from ..cost import lumped_step_problem
from ..lumped.venous_return import VenousReturn, VenousReturnParameters
from .slaves import UnitAdapter

IDENTIFIER = "HemoVenousReturn"
DEFAULT_INLETS = 2

# parameter -> (SI unit, description)
_PARAMETERS = {
    "E_sv": ("Pa/m3", "systemic venous elastance"),
    "R_tc": ("Pa.s/m3", "tricuspid valve resistance (open)"),
    "E_es_rv": ("Pa/m3", "right-ventricular end-systolic elastance"),
    "P0_rv": ("Pa", "right-ventricular end-diastolic pressure scale"),
    "lambda_rv": ("1/m3", "right-ventricular end-diastolic volume exponent"),
    "R_pv": ("Pa.s/m3", "pulmonary valve resistance (open)"),
    "E_pa": ("Pa/m3", "pulmonary arterial elastance"),
    "R_pul": ("Pa.s/m3", "pulmonary vascular resistance"),
    "E_pu": ("Pa/m3", "pulmonary venous elastance"),
    "period": ("s", "cardiac period T (right-ventricular activation)"),
    "m1": ("1", "double-Hill contraction exponent"),
    "m2": ("1", "double-Hill relaxation exponent"),
    "tau1": ("1", "double-Hill contraction time, fraction of T"),
    "tau2": ("1", "double-Hill relaxation time, fraction of T"),
    "P_sv0": ("Pa", "initial systemic venous pressure"),
    "P_rv0": ("Pa", "initial right-ventricular pressure"),
    "P_pa0": ("Pa", "initial pulmonary arterial pressure"),
    "P_pu0": ("Pa", "initial pulmonary venous pressure"),
    "dt_max": ("s", "largest internal sub-step"),
}
_FIXED = ("P_sv0", "P_rv0", "P_pa0", "P_pu0", "dt_max")


class VenousReturnAdapter(UnitAdapter):
    """VenousReturn as an FMU (see the module docstring)."""

    description = "hemo-fmu venous and pulmonary return (systemic veins, right ventricle, lungs)"

    def __init__(self, slave):
        super().__init__(slave)
        params = VenousReturnParameters(**self.config.get("params", {}))
        n = int(self.config.get("n_inlets", DEFAULT_INLETS))
        self.unit = VenousReturn(params, n_inlets=n)
        for f in fields(VenousReturnParameters):
            name = f.name
            unit, text = _PARAMETERS[name]
            self._add_parameter(name, "fixed" if name in _FIXED else "tunable",
                                lambda: self.unit.params, text, unit)
        for k in range(n):
            self._add(f"Q_in_{k + 1}", "input", "continuous",
                      getter=(lambda k_=k: self.unit.Q_in[k_]),
                      setter=(lambda v, k_=k: self.unit.Q_in.__setitem__(k_, float(v))),
                      description="step-mean venous inflow of the coming step", unit="m3/s")
        self._add("Q_mv", "input", "continuous", getter=lambda: self.unit.Q_mv,
                  setter=lambda v: setattr(self.unit, "Q_mv", float(v)),
                  description="the heart's step-mean mitral flow over the coming step", unit="m3/s")
        u = self.unit
        s = lambda: u.state  # noqa: E731
        for name, getter, text in (
                ("P_sv", lambda: u.P_sv, "systemic venous pressure [Pa]"),
                ("P_la", lambda: u.P_la, "left-atrial (pulmonary venous) pressure [Pa]"),
                ("P_rv", lambda: u.P_rv, "right-ventricular pressure [Pa]"),
                ("P_pa", lambda: u.P_pa, "pulmonary arterial pressure [Pa]"),
                ("V_sv", lambda: s().V_sv, "systemic venous volume [m3]"),
                ("V_rv", lambda: s().V_rv, "right-ventricular volume [m3]"),
                ("V_pa", lambda: s().V_pa, "pulmonary arterial volume [m3]"),
                ("V_pu", lambda: s().V_pu, "pulmonary venous volume [m3]"),
                ("V_total", lambda: u.total_volume, "volume in the unit [m3]"),
                ("V_in", lambda: s().V_in, "volume received since the start [m3]"),
                ("V_out", lambda: s().V_out, "volume given to the left ventricle since the start [m3]"),
                ("Q_tc", lambda: s().Q_tc, "step-mean tricuspid flow [m3/s]"),
                ("Q_pv", lambda: s().Q_pv, "step-mean pulmonary-valve flow [m3/s]"),
                ("Q_pul", lambda: s().Q_pul, "step-mean pulmonary flow [m3/s]")):
            text, unit = text[:-1].rsplit(" [", 1)
            self._add(name, "output", "continuous", getter=getter, description=text, unit=unit)
        slave.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10 * params.period,
                                                     step_size=1.0e-3)
        self.apply_start_values()
        self.log(f"hemo-fmu {__version__}: venous/pulmonary return with {n} inlet(s)")

    def initialize(self):
        self.unit.reset()
        self.unit.state.t = self.start_time

    def step_cost_problem(self, h):
        return lumped_step_problem("venous return", h, self.unit.params.dt_max)

    def step(self, t, h):
        if abs(t - self.unit.t) > 1e-9 * max(1.0, abs(t)):
            raise ValueError(f"the step starts at t = {t:.9g} s but the venous return is at t = "
                             f"{self.unit.t:.9g} s. Fix: call doStep at the FMU's current time")
        self.unit.params.check()
        self.unit.step(h)

    def snapshot(self):
        return self.unit.get_state()

    def restore(self, snapshot):
        self.unit.set_state(snapshot)


__all__ = ["VenousReturnAdapter", "IDENTIFIER", "DEFAULT_INLETS"]
