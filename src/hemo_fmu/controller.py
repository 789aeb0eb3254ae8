"""The run controller: a Simulation to a periodic state (cycles, the cycle-to-cycle verdict,
the Windkessels' slow mode taken out between cycles) or over a fixed time (chunks, the
recorded field's memory budget), and the RunResult of either.  The Simulation is the state
and its advance; this module decides how long to advance and what to report (as PyClaw's
Controller drives its Solver)."""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from . import ports as P
from . import rows as K
from .model import DISTAL
from .physics import areas_shifted, pressures as _pressures
from .steady import balanced_capacitors, steady_state
from .units import MMHG

# the quantities of a probe sample, in the order of rows.SMP_*
QUANTITIES = ("P", "Q", "A", "u", "P_elastic")
# memory budget of a recorded space-time field (run --plot): at most FIELD_ROWS time rows are
# kept, and one core call records at most FIELD_CHUNK values per quantity (2 x 8 B each),
# so the field never holds more than 2 x 8 B x cells x FIELD_ROWS + 2 x 8 B x FIELD_CHUNK
FIELD_ROWS = 2000
FIELD_CHUNK = 4_000_000

# A run from the mean state moves its capacitors between cycles only by more than this many
# periodicity tolerances: a move costs a cycle (the verdict needs two free cycles), and one
# smaller than the tolerance settles by itself (measured on cca, ibif, aortic bifurcation)
MIN_CAPACITOR_MOVE_TOLERANCES = 1.0


@dataclass
class RunResult:
    """What a run produced: the probes over the reported window and how it got there."""
    probe_names: list
    times: np.ndarray  # s
    # (n_times, n_probes, 5): P [Pa] (total: elastic + the wall's viscous part), Q [m^3/s],
    # A [m^2], u [m/s], P_elastic [Pa] (rows.SMP_*)
    samples: np.ndarray
    cycles: int
    converged: bool
    cycle_difference_mmHg: float | None
    wall_time: float
    steps: int  # time steps of the whole run
    steps_last_window: int  # time steps of the reported window (the last cycle)
    window: float  # s, duration of the reported window
    n_cells: int
    periodic: bool
    fields: dict = field(default_factory=dict)
    interrupted: bool = False  # Ctrl-C / SIGTERM: the result holds what was complete
    # (n_times, n_vessels, 5): the same quantities at every vessel's midpoint, in the model's
    # vessel order (the points the cycle-to-cycle check reads; network.png colours by them)
    vessel_samples: np.ndarray | None = None

    def probe(self, name, quantity="P"):
        k = self.probe_names.index(name)
        return self.samples[:, k, QUANTITIES.index(quantity)]



def run(sim, max_cycles=None, progress=None) -> RunResult:
    """Run the scenario: to a periodic state (cycles) or for run.end_time seconds.

    ``progress(done, total, difference_mmHg)`` is called after every cycle
    (or every 5 % of a transient run).
    """
    if sim.model.run.end_time is not None:
        return _run_transient(sim, progress)
    return _run_periodic(sim, max_cycles or sim.model.run.max_cycles, progress)

def _run_transient(sim, progress):
    ctl = sim.model.run
    wall0, steps0 = _time.perf_counter(), sim.steps
    # samples on the output grid that lie within the run (end_time need not be on it)
    n = int(np.floor(ctl.end_time / ctl.output_dt * (1.0 + 1e-12)))
    # the recorded field is kept at most FIELD_ROWS rows (every k-th sample): a long run
    # at a fine output_dt would otherwise hold n x cells doubles (24 GB measured)
    keep = max(1, -(-(n + 1) // FIELD_ROWS))
    n_chunks = max(min(20, n + 1), -(-(n + 1) * max(1, sim._field_cells.shape[0]) // FIELD_CHUNK))
    chunks = np.array_split(np.arange(n + 1), min(n_chunks, n + 1))
    parts, fields, done_idx, interrupted = [], [], [], False
    try:
        for done, idx in enumerate(chunks, 1):
            t_end = ctl.end_time if done == len(chunks) else idx[-1] * ctl.output_dt
            part = sim.advance(t_end, idx[0] * ctl.output_dt, ctl.output_dt, len(idx))
            rows = (idx % keep) == 0
            parts.append(part)
            fields.append(tuple(f[rows] if f.shape[0] else f for f in sim._last_fields))
            done_idx.append(idx)
            if progress:
                progress(done, len(chunks), None)
    except KeyboardInterrupt:
        if not parts:
            raise
        interrupted = True
    sim._last_fields = tuple(np.vstack([f[k] for f in fields]) for k in range(2))
    idx = np.concatenate(done_idx)
    sim._field_times = idx[idx % keep == 0] * ctl.output_dt
    result = _result(sim, idx * ctl.output_dt, np.vstack(parts), 1, True, None, wall0, steps0,
                          sim.steps - steps0)
    result.interrupted = interrupted
    return result

def _run_periodic(sim, max_cycles, progress):
    ctl = sim.model.run
    wall0, steps0 = _time.perf_counter(), sim.steps
    T = ctl.period
    ns = max(2, int(round(T / ctl.output_dt)))
    prev, diff, converged, moved = None, None, False, False
    last = None  # the last complete cycle: (t0, samples, cycle, converged, diff, steps, fields)
    try:
        for cycle in range(1, max_cycles + 1):
            t0, s0 = sim.t, sim.steps
            volumes = _volumes(sim)
            samples = sim.advance(t0 + T, t0, T / ns, ns + 1)
            pressure_mmHg = samples[:ns, :, 0] / MMHG  # probes and every vessel midpoint
            if prev is not None:
                rmse = np.sqrt(np.mean((pressure_mmHg - prev) ** 2, axis=0))
                diff = float(np.max(rmse))
                # the verdict compares two cycles of free evolution: none with a correction
                # between them
                converged = diff < ctl.tolerance_mmHg and not moved
            prev = pressure_mmHg
            last = (t0, samples, cycle, converged, diff, sim.steps - s0, sim._last_fields)
            if progress:
                progress(cycle, max_cycles, diff)
            if converged:
                break
            moved = sim.initial == "mean" and _balance_capacitors(sim, volumes, T, cycle == 1)
    except KeyboardInterrupt:
        if last is None:
            raise
        t0, samples, cycle, converged, diff, steps_window, sim._last_fields = last
        result = _result(sim, t0 + np.arange(ns + 1) * (T / ns), samples, cycle, converged, diff,
                              wall0, steps0, steps_window)
        result.interrupted = True
        return result
    times = t0 + np.arange(ns + 1) * (T / ns)
    return _result(sim, times, samples, cycle, converged, diff, wall0, steps0, sim.steps - s0)

def _volumes(sim):
    """Vessel volume, and the volume in / out through R2 of every Windkessel so far [m^3]."""
    wks = [p.name for p in sim.model.ports if p.kind == "windkessel"]
    sgn = {p.name: (1.0 if p.end == DISTAL else -1.0) for p in sim.model.ports}
    return (sim.vessel_volume(), {n: sgn[n] * sim.port_volume(n) for n in wks},
            {n: sim.venous_volume(n) for n in wks})

def _balance_capacitors(sim, before, T, first) -> bool:
    """Between cycles: take the Windkessels' slow mode out (steady.balanced_capacitors),
    capacitors and vessels together, the vessels by their quasi-static response: the
    difference of the steady states with the capacitors held before and after the move.
    Returns whether it moved them."""
    v0, in0, out0 = before
    if not in0:
        return False
    v1, in1, out1 = _volumes(sim)
    now = {name: sim.capacitor_pressure(name) for name in in0}
    moved = balanced_capacitors(sim.model, sim.steady, now,
                                {n: in1[n] - in0[n] for n in in0},
                                {n: out1[n] - out0[n] for n in in0}, v1 - v0, T, first)
    threshold = MIN_CAPACITOR_MOVE_TOLERANCES * sim.model.run.tolerance_mmHg * MMHG
    if max(abs(moved[n] - now[n]) for n in now) <= threshold:
        return False
    _shift_state(sim, steady_state(sim.model, now), steady_state(sim.model, moved))
    for name, p_c in moved.items():
        sim.pstate[P.S_PC, sim.layout.port_end[name]] = p_c
    return True

def _shift_state(sim, old, new):
    """Add the difference of two steady states to the present one (pressures and flows)."""
    cp, ep = sim.layout.cp, sim.layout.ep
    sim.A[:] = areas_shifted(sim.A, new.P - old.P, cp[K.C_BETA], cp[K.C_M])
    sim.Q += new.Q - old.Q
    sim.UbA[:] = areas_shifted(sim.UbA, new.P_end - old.P_end, ep[P.E_BETA], ep[P.E_M])
    sim.UbQ += new.Q_end - old.Q_end
    sim.pstate[P.S_QPREV] += new.Q_end - old.Q_end

def _fields(sim, times):
    if not sim.record_vessel:
        return {}
    fieldA, fieldQ = sim._last_fields
    v = sim.model.vessel(sim.record_vessel)
    z = sim.layout.z_cells[sim._field_cells]
    cp = sim.layout.cp[:, sim._field_cells]
    Pf = _pressures(fieldA, cp[K.C_BETA], cp[K.C_SQRTA0], cp[K.C_P0], cp[K.C_M])
    t = getattr(sim, "_field_times", None)
    t = times[:fieldA.shape[0]] if t is None or len(t) != fieldA.shape[0] else t
    return {"vessel": v.name, "z": z, "t": t, "A": fieldA, "Q": fieldQ, "P": Pf}

def _result(sim, times, samples, cycles, converged, diff, wall0, steps0, steps_window):
    n_user = len(sim.probe_names)
    span = times[-1] - times[0] if len(times) > 1 else 0.0
    return RunResult(probe_names=sim.probe_names, times=times, samples=samples[:, :n_user],
                     cycles=cycles, converged=converged, cycle_difference_mmHg=diff,
                     wall_time=_time.perf_counter() - wall0, steps=sim.steps - steps0,
                     steps_last_window=steps_window, window=span,
                     n_cells=sim.layout.n_cells, periodic=sim.model.run.end_time is None,
                     fields=_fields(sim, times), vessel_samples=samples[:, n_user:])
