"""What a run will cost, estimated before it starts; absurd runs are refused with the estimate.

The estimate uses the rest state: the time step is the CFL step at rest, cfl * min(dz / c0)
(the flow makes the real step a little smaller), so the number of steps is a lower bound.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import ScenarioError
from .network import vessel_law
from .progress import count

# Beyond these a run is refused up front (they are far above every bundled scenario:
# sherwin55 has ~6e3 cells and ~1e9 cell-steps to a periodic state).
MAX_CELLS = 1_000_000  # ~25 state arrays x 8 B: 200 MB of working state
MAX_CELL_STEPS = 1.0e12  # hours of CPU at the kernel's speed
MAX_RESULT_BYTES = 2.0e9  # probe samples held in memory and written to probes.csv
# A study's samples: each is a run to periodic state (seconds to minutes), so 1e5 samples
# are already days of CPU; the design's table of values is built in memory before any runs.
MAX_SAMPLES = 100_000
# measured on this machine's shared cores for the cca scenario: wall time per cell and step
SECONDS_PER_CELL_STEP = 2.0e-8


def _bytes(n):
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def _duration(seconds):
    if seconds >= 86400:
        return f"{seconds / 86400:.3g} days"
    if seconds >= 3600:
        return f"{seconds / 3600:.3g} h"
    if seconds >= 60:
        return f"{seconds / 60:.3g} min"
    return f"{seconds:.2g} s"


def total_cells(model) -> int:
    return int(sum(v.n_cells for v in model.vessels))


def check_model_size(model, source):
    """Refuse a network whose cells would not fit a sane memory budget (before allocating)."""
    n = total_cells(model)
    if n > MAX_CELLS:
        worst = max(model.vessels, key=lambda v: v.n_cells)
        raise ScenarioError(source, "vessels", f"the network needs {n:.3g} cells ({_bytes(n * 25 * 8)} of "
                            f"working state; vessel {worst.name!r} alone {worst.n_cells:.3g}), above the "
                            f"limit of {MAX_CELLS:.0e}", "give a larger cell_size (or fewer cells)")
    return n


def rest_time_step(model):
    """(CFL time step [s] at rest, the vessel that sets it, its wave speed c0 [m/s]):
    cfl * min over vessels of dz / c0."""
    best = (math.inf, None, 0.0)
    for k, v in enumerate(model.vessels):
        z = np.linspace(0.0, v.length, 5)
        c = float(np.max(vessel_law(v, z, model.blood.rho)[3]))
        dt = model.run.cfl * (v.length / v.n_cells) / c
        if dt < best[0]:
            best = (dt, k, c)
    return best


# a wave speed above this (m/s) is no artery (aorta ~5-10 m/s); it makes the time step tiny
MAX_WAVE_SPEED = 1.0e3


def check_wave_speed(model, source):
    """(dt, k, c0) of ``rest_time_step``; refuse a wave speed no artery has (its time step
    would be tiny, every step-count estimate absurd)."""
    dt, k, c0 = rest_time_step(model)
    if not math.isfinite(c0) or c0 > MAX_WAVE_SPEED:
        raise ScenarioError(source, f"vessels[{k}]", f"vessel {model.vessels[k].name!r} has a wave speed "
                            f"c0 = {c0:.3g} m/s at rest (arteries: 3-15 m/s), so the time step would be "
                            f"{dt:.2g} s", "check E, h or beta (and their units: Pa, m, Pa/m)")
    return dt, k, c0


def check_run_cost(model, source) -> str:
    """Refuse a run beyond reason (cells x steps, bytes of samples); else its estimate as text."""
    n = check_model_size(model, source)
    ctl = model.run
    transient = ctl.end_time is not None
    duration = ctl.end_time if transient else ctl.max_cycles * ctl.period
    field = "run.end_time" if transient else "run.max_cycles"
    dt, k, c0 = check_wave_speed(model, source)
    steps = duration / dt if dt > 0 else math.inf
    work = n * steps
    seconds = work * SECONDS_PER_CELL_STEP
    if not math.isfinite(work) or work > MAX_CELL_STEPS:
        raise ScenarioError(source, field, f"the run needs about {work:.2g} cell-steps ({n} cells x "
                            f"{steps:.2g} steps of {dt:.2g} s), about {_duration(seconds)} of CPU",
                            "shorten the run, coarsen the cells, or check E/beta (a very stiff wall "
                            "makes the time step tiny)")
    window = ctl.end_time if transient else ctl.period
    n_samples = window / ctl.output_dt + 1
    n_series = len(model.probes) + len(model.vessels)  # probes and the vessel midpoints
    result_bytes = n_samples * n_series * 4 * 8
    if result_bytes > MAX_RESULT_BYTES:
        raise ScenarioError(source, "run.output_dt", f"the run would hold {n_samples:.3g} samples x "
                            f"{n_series} series = {_bytes(result_bytes)} in memory (limit "
                            f"{_bytes(MAX_RESULT_BYTES)})", "raise output_dt (or shorten the run)")
    bound = "" if transient else f"at most {count(ctl.max_cycles, 'cycle')}, "
    return (f"{count(n, 'cell')}, {bound}~{steps:.3g} steps of {dt:.2g} s; estimated "
            f"{'' if transient else 'at most '}{_duration(seconds)}")


# ---------------------------------------------------------------------- one FMU step
# An fmi2DoStep is one call the host cannot interrupt, so a step whose estimated CPU time is
# above MAX_STEP_SECONDS is refused (fmi2Error, the estimate logged) before it starts:
# fmi2DoStep(0, 1e6) on the tree or the heart ran for days.  A minute is far above any
# co-simulation step (ms) and above a whole cardiac cycle of the largest bundled tree.
MAX_STEP_SECONDS = 60.0
# measured: one internal sub-step of the lumped models (Python loops) on this machine
SECONDS_PER_LUMPED_SUBSTEP = {"heart": 1.0e-6, "venous return": 3.0e-6}


def step_problem(seconds, h, what) -> str | None:
    """Why a step of ``h`` s estimated at ``seconds`` of CPU must not start, or None."""
    if math.isfinite(seconds) and seconds <= MAX_STEP_SECONDS:
        return None
    return (f"the step h = {h:.6g} s would take about {_duration(seconds)} of CPU ({what}), above "
            f"the limit of {_duration(MAX_STEP_SECONDS)} per fmi2DoStep. Fix: take shorter "
            "communication steps")


def tree_step_problem(n_cells, h, dt) -> str | None:
    """A step of the 1D tree: n_cells x (h / dt) cell-steps, dt the CFL step at rest."""
    steps = h / dt if dt > 0 else math.inf
    return step_problem(n_cells * steps * SECONDS_PER_CELL_STEP, h,
                        f"{n_cells} cells x {steps:.3g} time steps of {dt:.2g} s")


def lumped_step_problem(kind, h, dt_max) -> str | None:
    """A step of a lumped model (heart, venous return): ceil(h / dt_max) sub-steps."""
    n = h / dt_max if dt_max > 0 else math.inf
    return step_problem(n * SECONDS_PER_LUMPED_SUBSTEP[kind], h,
                        f"{n:.3g} sub-steps of dt_max = {dt_max:.3g} s")
