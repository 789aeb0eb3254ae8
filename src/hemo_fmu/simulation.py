"""The simulation: a network's flat state, its ports and probes, and its advance to a time.

``Simulation`` owns the flat state of a network and advances it with the
compiled solver core (native/core, through hemo_fmu.core).  Everything else (the CLI, the FMU wrapper, studies) drives
this one class, so the monolithic and the co-simulated paths are one code.  How long a run
goes and what it reports (cycles to a periodic state, RunResult) is hemo_fmu.controller's;
what a failed step means, in words, hemo_fmu.failures'.
"""
from __future__ import annotations

import numpy as np

from . import ports as P
from . import rows as K  # the rows and status codes of the core's arrays
from .errors import SimulationError
from .model import Model
from .network import build_layout
from .partition import task_groups, vessel_groups  # noqa: F401  (vessel_groups: the tests')
from .integrators import cfl_fix, cfl_problem, integrator as _integrator
from .core import CoreSimulation, pressure, vessel_volume, viscous_pressure
from .controller import RunResult, run
from .failures import core_failure
from .profiles import Linear, Profile
from .steady import SteadyStateNotConverged, initial_state_kind, steady_state

MAX_STEPS_PER_CALL = 50_000_000
# What evolves (get_state copies these and the port inputs, nothing else): the cells, the
# boundary states, AB2's last rates, the clock (rows.CLK_*), the volume through each end,
# the ports' own state (rows.S_*)
_STATE_ARRAYS = ("A", "Q", "UbA", "UbQ", "PhiA_prev", "PhiQ_prev", "clock", "vol", "pstate")


class Simulation:
    """A network's state and the means to advance it (the core's hemo_advance)."""

    def __init__(self, model: Model, record_vessel: str | None = None, parameters=None,
                 primary=None):
        """``parameters`` (network.LayoutParameters) and ``primary`` (network.PrimaryLayout),
        when given, make the layout instead of the model's own (a tree unit's rebuild)."""
        self.model = model
        self.layout = build_layout(model, parameters, primary)
        self.check_controls()
        self.probe_names = [p.name for p in model.probes]
        # the probe points: the model's probes, then each vessel's midpoint (the layout's)
        lay = self.layout
        self._pr_i, self._pr_w, self._pr_par = lay.probe_cells, lay.probe_weights, lay.probe_par
        self.record_vessel = record_vessel
        self._field_cells = (self.layout.cells_of(record_vessel) if record_vessel
                             else np.zeros(0, dtype=np.int64))
        self._info = np.zeros(4, dtype=np.int64)  # [where, status, iterations] of a failure
        self._last_fields = (np.zeros((0, 0)), np.zeros((0, 0)))
        self._core = None  # the core's simulation of these arrays (_core_simulation)
        self._newton_res = 0.0
        self.initial = initial_state_kind(model)
        self.initial_note = None  # why the run starts from rest when the default was mean
        self.reset()

    def check_controls(self):
        """Refuse an integrator, CFL number or thread count the core cannot honour."""
        ctl = self.model.run
        try:
            method = _integrator(ctl.integrator)
        except KeyError as exc:
            raise SimulationError(f"run.integrator: {exc.args[0]}") from None
        problem = cfl_problem(ctl.integrator, ctl.cfl)
        if problem:
            raise SimulationError(f"run.{problem}. Fix: {cfl_fix(ctl.integrator)}.")
        if not (isinstance(ctl.threads, int) and ctl.threads >= 1):
            raise SimulationError(f"run.threads = {ctl.threads!r}: give a positive integer")
        self._method = method
        self._threads = ctl.threads
        self._cfl = ctl.cfl
        self._groups = vessel_groups(self.layout.vn, ctl.threads)
        self._task_groups = task_groups(self.layout.task_ptr, self.layout.task_end, self._groups)

    # ------------------------------------------------------------------ state
    def reset(self):
        """The initial state ``self.initial``: "rest" (A = A0, Q = 0 everywhere, capacitors at
        their initial pressure P_C0) or "mean" (the steady state of the mean inflow)."""
        lay = self.layout
        self.A = lay.cp[K.C_A0].copy()
        self.Q = np.zeros(lay.n_cells)
        self.UbA = lay.ep[P.E_A0].copy()
        self.UbQ = np.zeros(lay.ep.shape[1])
        self.PhiA_prev = np.zeros(lay.n_cells)
        self.PhiQ_prev = np.zeros(lay.n_cells)
        self.clock = np.zeros(K.N_CLOCK)  # t, dt_prev, steps, started, Courant-1 time step
        self.vol = np.zeros(lay.ep.shape[1])
        self.pstate = np.zeros((P.N_PORT_STATE, lay.ep.shape[1]))
        for port in self.model.ports:
            e = lay.port_end[port.name]
            self.pstate[P.S_PC, e] = port.initial_capacitor_pressure
        if self.initial == "mean":
            try:
                self.steady = steady_state(self.model)
            except SteadyStateNotConverged:
                if self.model.run.initial == "mean":  # asked for: the error stands
                    raise
                # the default start: from rest instead, and say so (a loop of almost no
                # friction has loop flows the mean inflow does not fix)
                self.initial = "rest"
                self.initial_note = ("the steady mean state did not converge (a loop with "
                                     "almost no friction?): started from rest instead")
                return
            self._start_from(self.steady)

    def _start_from(self, steady):
        """Cells, boundary states and capacitors at a steady state (still at t = 0, step 0)."""
        lay = self.layout
        self.A[:] = steady.A
        self.Q[:] = steady.Q
        self.UbA[:] = steady.A_end
        self.UbQ[:] = steady.Q_end
        self.pstate[P.S_QPREV] = steady.Q_end
        for name, p_c in steady.P_C.items():
            self.pstate[P.S_PC, lay.port_end[name]] = p_c

    def get_state(self) -> dict:
        """A copy of everything that evolves (_STATE_ARRAYS) and of the port inputs set from
        outside (ports.PORT_INPUTS): restoring it makes a rerun bit-identical."""
        state = {k: getattr(self, k).copy() for k in _STATE_ARRAYS}
        state["port_inputs"] = self.layout.ep[P.PORT_INPUTS].copy()
        return state

    def set_state(self, state: dict):
        for k in _STATE_ARRAYS:
            getattr(self, k)[...] = state[k]
        self.layout.ep[P.PORT_INPUTS] = state["port_inputs"]

    @property
    def t(self) -> float:
        return float(self.clock[K.CLK_T])

    @property
    def steps(self) -> int:
        return int(self.clock[K.CLK_STEPS])

    @property
    def threads_used(self) -> int:
        """The vessel groups the core runs in parallel: run.threads, or fewer where the
        network is too small for more to pay (partition.vessel_groups)."""
        return int(self._groups.shape[0] - 1)

    # ------------------------------------------------------------------ ports
    def _end(self, port_name):
        try:
            return self.layout.port_end[port_name]
        except KeyError:
            raise SimulationError(f"no port named {port_name!r}; ports: {sorted(self.layout.port_end)}")

    def set_thevenin(self, port_name, P_src=None, R=None, open=None):
        """Set a Thevenin port's source pressure [Pa], series resistance [Pa s m^-3], valve state."""
        e = self._end(port_name)
        ep = self.layout.ep
        if P_src is not None:
            ep[P.E_PS, e] = P_src
        if R is not None:
            ep[P.E_R, e] = R
        if open is not None:
            ep[P.E_OPEN, e] = 1.0 if open else 0.0

    def set_windkessel(self, port_name, R1=None, R2=None, C=None, P_out=None):
        """Change a Windkessel port's R1, R2 [Pa s m^-3], C [m^3/Pa] or P_out [Pa] mid-run."""
        e = self._end(port_name)
        ep = self.layout.ep
        for row, value, positive in ((P.E_R, R1, False), (P.E_R2, R2, True), (P.E_C, C, True),
                                     (P.E_POUT, P_out, None)):
            if value is None:
                continue
            if not np.isfinite(value) or (positive and value <= 0) or (positive is False and value < 0):
                raise SimulationError(f"port {port_name!r}: {value!r} is not a valid Windkessel value")
            ep[row, e] = value

    def set_time(self, t0):
        """Start the clock at t0 (before the first step only: waveforms are read at t)."""
        if self.steps:
            raise SimulationError("set_time: the run has started; reset() first")
        self.clock[K.CLK_T] = float(t0)

    def probe_values(self):
        """(P, Q, A, u, P_elastic) at every probe at the current time: array (n_probes, 5)."""
        return self.advance(self.t, self.t, 1.0, 1)[0, :len(self.probe_names)]

    def set_port_value(self, port_name, value):
        """Set the flow [m^3/s] or pressure [Pa] of a flow/pressure port that has no waveform."""
        self.layout.ep[P.E_VALUE, self._end(port_name)] = value

    def port_volume(self, port_name) -> float:
        """Volume [m^3] that has passed the port since the start, in the vessel's direction."""
        return float(self.vol[self._end(port_name)])

    def port_flow(self, port_name) -> float:
        return float(self.UbQ[self._end(port_name)])

    def port_pressure(self, port_name) -> float:
        """The pressure at a port [Pa]: the port law's elastic pressure plus, on a viscous
        wall, the wall's viscous part with the boundary state's dA/dt over the last step."""
        e = self._end(port_name)
        P_e = self.port_pressure_elastic(port_name)
        term, k = self.layout.end_visc[:, e]
        if k == 0.0:
            return P_e
        return P_e + viscous_pressure(term, k, self.UbA[e], self.pstate[K.S_DADT, e])

    def port_pressure_elastic(self, port_name) -> float:
        """The elastic pressure P(A) of a port's boundary state [Pa]: what the port's law
        and the junctions couple with."""
        e = self._end(port_name)
        ep = self.layout.ep
        return float(pressure(self.UbA[e], ep[P.E_BETA, e], ep[P.E_SQRTA0, e], ep[P.E_P0, e],
                              ep[P.E_M, e]))

    def capacitor_pressure(self, port_name) -> float:
        return float(self.pstate[P.S_PC, self._end(port_name)])

    def venous_volume(self, port_name) -> float:
        """Volume [m^3] that left a Windkessel port's R2 since the start."""
        return float(self.pstate[P.S_VOUT, self._end(port_name)])

    def vessel_volume(self) -> float:
        """Blood volume [m^3] in all vessels: sum of A dz (core.vessel_volume)."""
        return vessel_volume(self.A, self.layout.cp[K.C_DZ])

    # ------------------------------------------------------------------ stepping
    def advance(self, t_end, sample_t0=0.0, sample_dt=1.0, n_samples=0):
        """Advance to t_end; return probe samples (P, Q, A, u) at sample_t0 + k sample_dt."""
        n_probe = self._pr_i.shape[0]
        samples = np.full((n_samples, n_probe, K.N_SAMPLE_VALUES), np.nan)
        nf = self._field_cells.shape[0]
        fieldA = np.zeros((n_samples if nf else 0, nf))
        fieldQ = np.zeros_like(fieldA)
        ctl = self.model.run
        if (ctl.threads, ctl.integrator, ctl.cfl) != (self._threads, self._method.name, self._cfl):
            self.check_controls()  # changed since the last call (FMU parameters, studies)
        status = self._core_simulation().advance(
            float(t_end), float(sample_t0), float(sample_dt), int(n_samples),
            MAX_STEPS_PER_CALL, float(ctl.cfl), float(self.model.blood.rho), self._method.code,
            samples, fieldA, fieldQ, self._info)
        self._newton_res = self._core.newton_residual
        if status != K.OK:
            raise core_failure(self, status, MAX_STEPS_PER_CALL)
        self._last_fields = (fieldA, fieldQ)
        return samples
    def _core_simulation(self):
        """The C core's simulation of this Simulation's arrays, made anew when one of them is
        another object than last time (a new thread partition, a new layout)."""
        lay = self.layout
        arrays = {k: getattr(self, k) for k in _STATE_ARRAYS}
        arrays.update(cp=lay.cp, fp=lay.fp, vstart=lay.vstart, vn=lay.vn, groups=self._groups,
                      task_groups=self._task_groups, ep=lay.ep, ekind=lay.ekind,
                      node_ptr=lay.node_ptr, node_end=lay.node_end, task_ptr=lay.task_ptr,
                      task_end=lay.task_end, task_node=lay.task_node, wf_kind=lay.wf_kind,
                      wf_ptr=lay.wf_ptr, wf_t=lay.wf_t, wf_v=lay.wf_v, wf_par=lay.wf_par,
                      probe_cells=self._pr_i, probe_weights=self._pr_w,
                      probe_par=self._pr_par, field_cells=self._field_cells)
        if self._core is None or not self._core.matches(arrays):
            if self._core is not None:
                self._core.close()
            sizes = dict(n_cells=lay.n_cells, n_faces=lay.fp.shape[1], n_ends=lay.ep.shape[1],
                         n_vessels=lay.vn.shape[0], n_nodes=lay.node_ptr.shape[0] - 1,
                         n_tasks=lay.task_node.shape[0], n_waveforms=lay.wf_kind.shape[0],
                         n_probes=self._pr_i.shape[0], n_field_cells=self._field_cells.shape[0],
                         n_groups=self._groups.shape[0] - 1)
            self._core = CoreSimulation(arrays, sizes)
        return self._core

    def _vessel(self, vessel_name) -> int:
        try:
            return self.layout.vessel_index[vessel_name]
        except KeyError:
            raise SimulationError(f"no vessel named {vessel_name!r}") from None

    def set_wall_viscosity(self, vessel_name, Gamma):
        """Give a vessel the Kelvin-Voigt coefficient Gamma: a number [Pa s m] (uniform;
        0 = elastic) or a Profile (profiles.py); acts from the next step on."""
        v = self._vessel(vessel_name)
        if not isinstance(Gamma, Profile):
            if not (np.isfinite(Gamma) and Gamma >= 0.0):
                raise SimulationError(f"vessel {vessel_name!r}: Gamma = {Gamma!r} must be >= 0 Pa s m")
            Gamma = Linear.uniform(Gamma) if Gamma > 0.0 else None
        vessel = self.model.vessel(vessel_name)
        vessel.Gamma = Gamma
        lay = self.layout
        lay.primary = lay.primary.with_wall(v, vessel)  # a copy: a tree unit's stays its own
        lay.params.Gamma[v] = lay.primary.gamma_mid[v]
        lay.refill()

    def set_wall_gamma(self, vessel_name, Gamma):
        """Set a vessel's Gamma parameter [Pa s m] (>= 0; 0 = elastic): its Gamma(z) of the
        layout's primary description scaled to have Gamma at its midpoint, or Gamma uniform
        if it has none (a tree unit's <vessel>.Gamma; the rows are the core's fill)."""
        v = self._vessel(vessel_name)
        if not (np.isfinite(Gamma) and Gamma >= 0.0):
            raise SimulationError(f"vessel {vessel_name!r}: Gamma = {Gamma!r} must be >= 0 Pa s m")
        self.layout.params.Gamma[v] = float(Gamma)
        self.layout.refill()

    def set_stenosis(self, name, area_ratio):
        """Change a stenosis's throat area to area_ratio x its A0 (Young-Tsai coefficients
        recomputed by the core's fill; Kv keeps the scenario's value if it gave one)."""
        st = next((s for s in self.model.stenoses if s.name == name), None)
        if st is None:
            raise SimulationError(f"no stenosis named {name!r}; stenoses: "
                                  f"{sorted(s.name for s in self.model.stenoses)}")
        if not (np.isfinite(area_ratio) and 0.0 < area_ratio <= 1.0):
            raise SimulationError(f"stenosis {name!r}: area_ratio {area_ratio!r} is outside (0, 1]")
        st.A_s = float(area_ratio) * st.A0  # the model says what the rows hold
        self.layout.params.area_ratio[self.model.stenoses.index(st)] = float(area_ratio)
        self.layout.refill()

    # ------------------------------------------------------------------ runs
    def run(self, max_cycles=None, progress=None) -> RunResult:
        """Run the scenario: to a periodic state (cycles) or for run.end_time seconds
        (hemo_fmu.controller: the cycles, the capacitor balancing, the result).

        ``progress(done, total, difference_mmHg)`` is called after every cycle
        (or every 5 % of a transient run).
        """
        return run(self, max_cycles, progress)
