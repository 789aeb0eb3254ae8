"""The co-simulation master: FMI 2.0 co-simulation FMUs stepped on a fixed macro step.

Built on fmpy's ``FMU2Slave`` for loading and instantiating; the hot loop then
calls the FMI functions of the shared libraries directly through value-reference
and value buffers that are built once (numpy arrays whose memory the FMI calls
read and write), so a macro step costs per unit one fmi2SetReal (plus
fmi2SetBoolean / fmi2SetInteger when such inputs exist), one fmi2DoStep and one
fmi2GetReal (and the typed getters), and a few numpy takes.

Algorithms (MasterSettings): Jacobi, Gauss-Seidel in a user-set order; the connected
inputs start from their sources' outputs after initialisation, or from 0 (fmpy's
simulate_ssp does that, and ``start_inputs="zero"`` reproduces its runs); optional
linear extrapolation of the inputs whose source has not yet stepped, optional
iteration of each macro step with rollback of every FMU (fmi2GetFMUstate /
fmi2SetFMUstate) until the exchanged values agree.

A failing FMU stops the run with an FMUFailure naming the component, the time,
the call and the FMU's own log (every FMU is instantiated with logging on, and one
logger callback dispatches the messages by instance name): fmi2Error (how the
project's FMUs report a failed step, the reason in their log) or fmi2Fatal from
any call, and fmi2Discard from fmi2DoStep too (a step a shorter one could complete;
the macro step is fixed, so the master does not retry).  After fmi2Error the
instance gets no fmi2Terminate (FMI 2.0), after fmi2Fatal no call at all.
"""
from __future__ import annotations

import ctypes
import os
import shutil
import tempfile
import time as _time
from ctypes import POINTER, byref, c_double, c_int, c_uint, c_void_p
from dataclasses import dataclass, field

import numpy as np

from .errors import FMUFailure
from .validate import ValidatedSystem, check_archive

_STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}

# --------------------------------------------------------------------------- FMU logging
# fmpy's native logger proxy (which formats the variadic message) keeps ONE global target
# logger, so the master registers one logger and dispatches by instance name.
_LOG_SINKS: dict = {}
_CALLBACKS = None


def _logger(env, instance_name, status, category, message):
    name = instance_name.decode("utf-8", "replace") if instance_name else ""
    text = message.decode("utf-8", "replace") if message else ""
    sink = _LOG_SINKS.get(name)
    label = _STATUS.get(status, str(status))
    if sink is None:
        print(f"[{label}] {name}: {text}")
    else:
        sink.append((label, text))


def _callbacks():
    """The callbacks struct (logger proxy re-registered, since others may have replaced it)."""
    global _CALLBACKS
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(_logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    try:
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(byref(cb))
    except Exception:  # no proxy library: messages arrive unformatted, still delivered
        pass
    _CALLBACKS = cb  # keep it (and the CFUNCTYPE objects) alive for the FMUs' lifetime
    return cb


# --------------------------------------------------------------------------- one unit
def _VALUES(ctype):
    """The argument types of fmi2Get* / fmi2Set*: instance, references, count, values."""
    return [c_void_p, POINTER(c_uint), ctypes.c_size_t, POINTER(ctype)]


def _raw(dll, name, argtypes):
    """The FMU library's function ``name`` as a function object of its own (``dll[name]``;
    ``dll.name`` is the one fmpy's wrappers type), returning the fmi2Status."""
    f = dll[name]
    f.argtypes, f.restype = argtypes, c_int
    return f


class _Unit:
    """One FMU instance and its pre-built exchange buffers."""

    def __init__(self, name, md, unzip_dir, log):
        from fmpy.fmi2 import FMU2Slave
        self.name, self.md, self.log = name, md, log
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip_dir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        # the hot loop calls the library's functions directly (fmpy's public wrappers check
        # and log every call in Python); each is a function object of its own, typed here
        dll = self.fmu.dll
        states = md.coSimulation.canGetAndSetFMUstate
        self._doStep = _raw(dll, "fmi2DoStep", [c_void_p, c_double, c_double, c_int])
        self._getReal, self._setReal = (_raw(dll, n, _VALUES(c_double)) for n in ("fmi2GetReal", "fmi2SetReal"))
        self._getInteger, self._setInteger = (_raw(dll, n, _VALUES(c_int))
                                              for n in ("fmi2GetInteger", "fmi2SetInteger"))
        self._getBoolean, self._setBoolean = (_raw(dll, n, _VALUES(c_int))
                                              for n in ("fmi2GetBoolean", "fmi2SetBoolean"))
        self._getState = _raw(dll, "fmi2GetFMUstate", [c_void_p, POINTER(c_void_p)]) if states else None
        self._setState = _raw(dll, "fmi2SetFMUstate", [c_void_p, c_void_p]) if states else None
        self._freeState = _raw(dll, "fmi2FreeFMUstate", [c_void_p, POINTER(c_void_p)]) if states else None
        self._terminate = _raw(dll, "fmi2Terminate", [c_void_p])
        self.c = None
        self.state = c_void_p()
        self.instantiated = False
        self.failed = False
        self.fatal = False  # fmi2Fatal: no further call to any instance of this FMU (FMI 2.0)
        self.times = [0.0, 0.0]  # wall time inside fmi2DoStep, inside fmi2Set*/fmi2Get*

    # ---- FMI calls with error reporting
    def check(self, status, call, t):
        if status > 1:
            self.failed = True
            self.fatal = self.fatal or status == 4
            raise FMUFailure(self.name, t, call, status, self.log)

    def instantiate(self, callbacks, t):
        _LOG_SINKS[self.name] = self.log
        try:
            self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        except Exception as exc:
            self.log.append(("error", f"(master) {exc}"))
            raise FMUFailure(self.name, t, "fmi2Instantiate", 3, self.log) from None
        self.c = self.fmu.component
        self.instantiated = True

    def call(self, method, call, t, *args):
        try:
            status = getattr(self.fmu, method)(*args)
        except Exception as exc:
            status = getattr(exc, "status", 3)
        self.check(status if isinstance(status, int) else 0, call, t)

    # ---- buffers: (vrs, values) pairs for each FMI type
    def build(self, in_real, in_int, in_bool, out_real, out_int, out_bool, y_real, y_int):
        """Value references of inputs/outputs and their buffers.

        ``in_*`` are lists of (vr, src_index); ``out_*`` are (vrs, offset) with the outputs
        written straight into the global arrays ``y_real`` (float64) / ``y_int`` (int32).
        """
        def vr_array(vrs):
            return (c_uint * len(vrs))(*vrs)

        self.in_r_vr = vr_array([v for v, _ in in_real])
        self.in_r = np.zeros(len(in_real))
        self.in_r_src = np.array([s for _, s in in_real], dtype=np.int64)
        self.in_r_ptr = self.in_r.ctypes.data_as(POINTER(c_double))
        self.in_i_vr = vr_array([v for v, _ in in_int])
        self.in_i = np.zeros(len(in_int), dtype=np.int32)
        self.in_i_src = np.array([s for _, s in in_int], dtype=np.int64)
        self.in_i_ptr = self.in_i.ctypes.data_as(POINTER(c_int))
        self.in_b_vr = vr_array([v for v, _ in in_bool])
        self.in_b = np.zeros(len(in_bool), dtype=np.int32)
        self.in_b_src = np.array([s for _, s in in_bool], dtype=np.int64)
        self.in_b_ptr = self.in_b.ctypes.data_as(POINTER(c_int))
        vrs, off = out_real
        self.out_r_vr, self.out_r_n = vr_array(vrs), len(vrs)
        self.out_r_ptr = ctypes.cast(y_real.ctypes.data + 8 * off, POINTER(c_double))
        self.out_r_slice = slice(off, off + len(vrs))
        vrs, off = out_int
        self.out_i_vr, self.out_i_n = vr_array(vrs), len(vrs)
        self.out_i_ptr = ctypes.cast(y_int.ctypes.data + 4 * off, POINTER(c_int))
        vrs, off = out_bool
        self.out_b_vr, self.out_b_n = vr_array(vrs), len(vrs)
        self.out_b_ptr = ctypes.cast(y_int.ctypes.data + 4 * off, POINTER(c_int))
        self.n_in_r, self.n_in_i, self.n_in_b = len(in_real), len(in_int), len(in_bool)
        self.forget_inputs()

    def take(self, y_real, y_int):
        """Gather this unit's inputs from the global output arrays."""
        if self.n_in_r:
            y_real.take(self.in_r_src, out=self.in_r)
        if self.n_in_i:
            y_int.take(self.in_i_src, out=self.in_i)
        if self.n_in_b:
            y_int.take(self.in_b_src, out=self.in_b)

    def forget_inputs(self):
        """The FMU's inputs may differ from what was last pushed (after a rollback)."""
        self.last_i = self.last_b = None

    def push_inputs(self, t):
        """Set the input buffers on the FMU (Integer/Boolean only when they changed)."""
        if self.n_in_r:
            w0 = _time.perf_counter()
            s = self._setReal(self.c, self.in_r_vr, self.n_in_r, self.in_r_ptr)
            self.times[1] += _time.perf_counter() - w0
            if s > 1:
                self.check(s, "fmi2SetReal", t)
        self.push_typed(t)

    def pull_outputs(self, t):
        """Read all outputs of the FMU into the output buffers."""
        if self.out_r_n:
            w0 = _time.perf_counter()
            s = self._getReal(self.c, self.out_r_vr, self.out_r_n, self.out_r_ptr)
            self.times[1] += _time.perf_counter() - w0
            if s > 1:
                self.check(s, "fmi2GetReal", t)
        self.pull_typed(t)

    def hot_step(self, y_real, y_int):
        """A closure doing take + set inputs + fmi2DoStep + get outputs, with everything it needs
        bound as local variables (the plain Jacobi/Gauss-Seidel hot path).  Wall times go to
        ``self.times`` = [inside fmi2DoStep, inside the set/get calls]."""
        pc = _time.perf_counter
        c, check, times = self.c, self.check, self.times
        do_step = self._doStep
        take_r, src_r, in_r = y_real.take, self.in_r_src, self.in_r
        set_r, vr_ir, n_ir, ptr_ir = self._setReal, self.in_r_vr, self.n_in_r, self.in_r_ptr
        get_r, vr_or, n_or, ptr_or = self._getReal, self.out_r_vr, self.out_r_n, self.out_r_ptr
        typed = bool(self.n_in_i or self.n_in_b or self.out_i_n or self.out_b_n)
        unit = self

        def step(t, h):
            if n_ir:
                take_r(src_r, out=in_r)
                w0 = pc()
                s = set_r(c, vr_ir, n_ir, ptr_ir)
                times[1] += pc() - w0
                if s > 1:
                    check(s, "fmi2SetReal", t)
            if typed:
                unit.take_typed(y_int)
                unit.push_typed(t)
            w0 = pc()
            s = do_step(c, t, h, 1)
            w1 = pc()
            times[0] += w1 - w0
            if s > 1:
                check(s, "fmi2DoStep", t)
            if n_or:
                s = get_r(c, vr_or, n_or, ptr_or)
                times[1] += pc() - w1
                if s > 1:
                    check(s, "fmi2GetReal", t + h)
            if typed:
                unit.pull_typed(t + h)
        return step

    def take_typed(self, y_int):
        if self.n_in_i:
            y_int.take(self.in_i_src, out=self.in_i)
        if self.n_in_b:
            y_int.take(self.in_b_src, out=self.in_b)

    def push_typed(self, t):
        """Set the Integer/Boolean inputs, each type only when its values changed."""
        pc, c = _time.perf_counter, self.c
        if self.n_in_i:
            b = self.in_i.tobytes()
            if b != self.last_i:
                w0 = pc()
                s = self._setInteger(c, self.in_i_vr, self.n_in_i, self.in_i_ptr)
                self.times[1] += pc() - w0
                if s > 1:
                    self.check(s, "fmi2SetInteger", t)
                self.last_i = b
        if self.n_in_b:
            b = self.in_b.tobytes()
            if b != self.last_b:
                w0 = pc()
                s = self._setBoolean(c, self.in_b_vr, self.n_in_b, self.in_b_ptr)
                self.times[1] += pc() - w0
                if s > 1:
                    self.check(s, "fmi2SetBoolean", t)
                self.last_b = b

    def pull_typed(self, t):
        pc, c = _time.perf_counter, self.c
        if self.out_i_n:
            w0 = pc()
            s = self._getInteger(c, self.out_i_vr, self.out_i_n, self.out_i_ptr)
            self.times[1] += pc() - w0
            if s > 1:
                self.check(s, "fmi2GetInteger", t)
        if self.out_b_n:
            w0 = pc()
            s = self._getBoolean(c, self.out_b_vr, self.out_b_n, self.out_b_ptr)
            self.times[1] += pc() - w0
            if s > 1:
                self.check(s, "fmi2GetBoolean", t)

    def do_step(self, t, h):
        w0 = _time.perf_counter()
        s = self._doStep(self.c, t, h, 1)
        self.times[0] += _time.perf_counter() - w0
        if s > 1:
            self.check(s, "fmi2DoStep", t)

    def save_state(self, t):
        if self.state.value is not None:
            s = self._freeState(self.c, byref(self.state))
            self.state = c_void_p()
            if s > 1:
                self.check(s, "fmi2FreeFMUstate", t)
        s = self._getState(self.c, byref(self.state))
        if s > 1:
            self.check(s, "fmi2GetFMUstate", t)

    def restore_state(self, t):
        s = self._setState(self.c, self.state)
        self.forget_inputs()
        if s > 1:
            self.check(s, "fmi2SetFMUstate", t)

    def free(self, terminate=True, fatal_models=()):
        if not self.instantiated:
            return
        if self.md.guid in fatal_models:
            # FMI 2.0: after fmi2Fatal "it is not possible to call any other function for any of
            # the FMU instances" (freeing a pythonfmu instance after one crashes the host later)
            self.instantiated = False
            _LOG_SINKS.pop(self.name, None)
            return
        try:
            if self.state.value is not None and self._freeState is not None:
                self._freeState(self.c, byref(self.state))
                self.state = c_void_p()
            if terminate and not self.failed:  # no fmi2Terminate after an error (FMI 2.0)
                self._terminate(self.c)
        except Exception:
            pass
        try:
            # fmi2FreeInstance only: the shared library stays loaded.  fmpy's freeInstance()
            # also dlclose()s it, and a pythonfmu library unloaded while the interpreter still
            # holds objects it created segfaults the process later, at a garbage collection.
            self.fmu.fmi2FreeInstance(self.c)
        except Exception:
            pass
        self.instantiated = False
        _LOG_SINKS.pop(self.name, None)


# --------------------------------------------------------------------------- the master
@dataclass
class Signal:
    """A recorded value: ``<component>.<variable>``, its FMI type, unit and buffer slot."""
    name: str
    component: str
    variable: str
    type: str  # Real | Integer | Boolean
    unit: str | None
    index: int  # into y_real (Real) or y_int (Integer/Boolean)


@dataclass
class RunStats:
    steps: int = 0
    passes: int = 0
    max_passes: int = 0
    unconverged_steps: int = 0
    wall_init: float = 0.0
    wall_loop: float = 0.0
    wall_do_step: float = 0.0
    wall_exchange: float = 0.0
    per_component: dict = field(default_factory=dict)


EXTRACTION_PREFIX = "hemo-cosim-"
EXTRACTION_OWNER = "owner.json"  # who extracted here: a dead owner's folder is removed


def extraction_dir() -> str:
    """A new folder in $TMPDIR for the FMUs' extraction, recording its owner, after removing
    the folders that killed runs left (their recorded owner dead; a folder without the
    record is not known to be ours and stays).  Master.free removes it on every exit Python
    sees."""
    import json
    from .. import owner as owners
    root = tempfile.gettempdir()
    for name in os.listdir(root):
        path = os.path.join(root, name)
        if not name.startswith(EXTRACTION_PREFIX) or os.path.islink(path) or not os.path.isdir(path):
            continue
        try:
            with open(os.path.join(path, EXTRACTION_OWNER)) as fh:
                held = json.load(fh)
        except (OSError, ValueError):
            continue
        if isinstance(held, dict) and not owners.alive(held):
            shutil.rmtree(path, ignore_errors=True)
    tmp = tempfile.mkdtemp(prefix=EXTRACTION_PREFIX)
    with open(os.path.join(tmp, EXTRACTION_OWNER), "w") as fh:
        json.dump(owners.me(), fh)
    return tmp


class Master:
    """Runs a ValidatedSystem.  ``recorder(k, t, row)`` receives every output row."""

    def __init__(self, vsys: ValidatedSystem):
        self.vsys = vsys
        self.system = vsys.system
        self.ms = self.system.master
        self.units: list = []
        self.stats = RunStats()
        self._tmp = None
        self.t = self.system.start_time
        self._build_layout()

    # ------------------------------------------------------------------ layout
    def _build_layout(self):
        vs, system = self.vsys, self.system
        order = vs.order
        self.order = order
        pos = {n: k for k, n in enumerate(order)}
        # outputs to read: every connection's start, plus the recorded extras
        wanted = {n: [] for n in order}
        for conn in system.connections:
            if conn.start_connector not in wanted[conn.start_element]:
                wanted[conn.start_element].append(conn.start_connector)
        for r in self.ms.record:
            el, _, var = r.partition(".")
            if var not in wanted[el]:
                wanted[el].append(var)
        self.signals, index = [], {}
        n_real = n_int = 0
        self._out_layout = {}
        for n in order:
            fvars = vs.variables[n]
            comp = system.component(n)
            by_type = {"Real": [], "Integer": [], "Boolean": []}
            for var in wanted[n]:
                by_type[fvars[var].type].append(var)
            lay = {}
            lay["Real"] = ([fvars[v].valueReference for v in by_type["Real"]], n_real)
            for v in by_type["Real"]:
                index[f"{n}.{v}"] = ("Real", n_real)
                self.signals.append(Signal(f"{n}.{v}", n, v, "Real", _unit(comp, fvars[v]), n_real))
                n_real += 1
            for t in ("Integer", "Boolean"):
                lay[t] = ([fvars[v].valueReference for v in by_type[t]], n_int)
                for v in by_type[t]:
                    index[f"{n}.{v}"] = (t, n_int)
                    self.signals.append(Signal(f"{n}.{v}", n, v, t, None, n_int))
                    n_int += 1
            self._out_layout[n] = lay
        self.index = index
        self.y_real = np.zeros(max(n_real, 1))
        self.y_int = np.zeros(max(n_int, 1), dtype=np.int32)
        self.n_real, self.n_int = n_real, n_int
        # inputs of every unit: (vr, source index), and which are stale / extrapolated
        self._in_layout = {}
        jacobi = self.ms.algorithm == "jacobi"
        for n in order:
            fvars = vs.variables[n]
            ins = {"Real": [], "Integer": [], "Boolean": []}
            stale = {"Real": [], "Integer": [], "Boolean": []}
            extra = []
            for conn in system.connections:
                if conn.end_element != n:
                    continue
                var = fvars[conn.end_connector]
                t, src = index[conn.start]
                k = len(ins[t])
                ins[t].append((var.valueReference, src))
                is_stale = jacobi or pos[conn.start_element] >= pos[n]
                if is_stale:
                    stale[t].append(k)
                    if t == "Real" and conn.extrapolate:
                        extra.append(k)
            self._in_layout[n] = (ins, stale, extra)

    # ------------------------------------------------------------------ setup
    def instantiate(self):
        """Load, instantiate, set the bound values, initialize and propagate the start values."""
        import fmpy
        w0 = _time.perf_counter()
        vs, system = self.vsys, self.system
        self._tmp = extraction_dir()
        unzipped = {}
        cb = _callbacks()
        t0, t1 = system.start_time, system.stop_time
        try:
            for n in self.order:
                comp = system.component(n)
                key = os.path.realpath(comp.path)
                if key not in unzipped:
                    # checked again here: the file may have changed since it was validated
                    check_archive(system.source or system.name, f"component {n!r}", comp.path)
                    unzipped[key] = fmpy.extract(str(comp.path), unzipdir=os.path.join(
                        self._tmp, f"fmu{len(unzipped)}"))
                unit = _Unit(n, vs.descriptions[n], unzipped[key], [])
                self.units.append(unit)
                unit.instantiate(cb, t0)
                unit.call("setupExperiment", "fmi2SetupExperiment", t0, None, t0, t1)
                self._apply_bindings(unit, comp, t0)
                ins, stale, extra = self._in_layout[n]
                lay = self._out_layout[n]
                unit.build(ins["Real"], ins["Integer"], ins["Boolean"], lay["Real"], lay["Integer"],
                           lay["Boolean"], self.y_real, self.y_int)
                rs = np.array(stale["Real"], dtype=np.int64)
                unit.stale_r = rs
                unit.stale_r_src = unit.in_r_src[rs] if len(rs) else np.zeros(0, dtype=np.int64)
                unit.stale_i = np.array(stale["Integer"], dtype=np.int64)
                unit.stale_b = np.array(stale["Boolean"], dtype=np.int64)
                ex = np.array(extra, dtype=np.int64)
                unit.ex = ex
                unit.ex_src = unit.in_r_src[ex] if len(ex) else np.zeros(0, dtype=np.int64)
            for unit in self.units:
                unit.call("enterInitializationMode", "fmi2EnterInitializationMode", t0)
            # initial values: propagate outputs -> inputs until nothing changes (at most once per unit)
            for _ in range(len(self.units) + 1):
                before = (self.y_real.copy(), self.y_int.copy())
                for unit in self.units:
                    unit.pull_outputs(t0)
                for unit in self.units:
                    self._take_inputs(unit)
                    unit.push_inputs(t0)
                if np.array_equal(before[0], self.y_real) and np.array_equal(before[1], self.y_int):
                    break
            for unit in self.units:
                unit.call("exitInitializationMode", "fmi2ExitInitializationMode", t0)
            for unit in self.units:
                unit.pull_outputs(t0)
        except BaseException:
            self.free()
            raise
        self.stats.wall_init = _time.perf_counter() - w0

    def _apply_bindings(self, unit, comp, t):
        fvars = self.vsys.variables[comp.name]
        for p in comp.parameter_values():
            vr = fvars[p.name].valueReference
            if p.type == "Real":
                unit.call("setReal", f"fmi2SetReal({p.name})", t, [vr], [float(p.value)])
            elif p.type == "Integer":
                unit.call("setInteger", f"fmi2SetInteger({p.name})", t, [vr], [int(p.value)])
            elif p.type == "Boolean":
                unit.call("setBoolean", f"fmi2SetBoolean({p.name})", t, [vr], [bool(p.value)])
            else:
                unit.call("setString", f"fmi2SetString({p.name})", t, [vr], [str(p.value)])

    def _take_inputs(self, unit):
        unit.take(self.y_real, self.y_int)

    # ------------------------------------------------------------------ running
    def run(self, recorder, progress=None):
        """Step from start to stop; ``recorder(t, y_real, y_int)`` after every output point."""
        ms, system = self.ms, self.system
        h = ms.step_size
        t0 = system.start_time
        n_steps = int(round((system.stop_time - t0) / h))
        every = 1 if ms.output_interval is None else int(round(ms.output_interval / h))
        y_prev = self.y_real.copy()
        y_t = self.y_real.copy()
        yi_t = self.y_int.copy()
        y_it = self.y_real.copy()
        yi_it = self.y_int.copy()
        scale = np.abs(self.y_real)
        units = self.units
        jacobi = ms.algorithm == "jacobi"
        extrapolate = ms.extrapolation == "linear"
        iterate = ms.iterate
        max_it = ms.max_iterations if iterate else 1
        rtol, atol = ms.tolerance, ms.absolute_tolerance
        mean_hold = ms.hold == "mean"
        stats = self.stats
        yr, yi = self.y_real, self.y_int
        plain = not iterate and not extrapolate
        tick = max(1, n_steps // 50)
        recorder(t0, self.y_real, self.y_int)
        if ms.start_inputs == "zero":  # the first step's inputs are 0 (as in fmpy's simulate_ssp)
            self.y_real[:] = 0.0
            self.y_int[:] = 0
        for u in units:
            u.times[0] = u.times[1] = 0.0
        hot = [u.hot_step(yr, yi) for u in units]
        w_loop = _time.perf_counter()
        have_prev = False
        try:
            for k in range(n_steps):
                t = t0 + k * h
                self.t = t
                if iterate:
                    for u in units:
                        u.save_state(t)
                if iterate or extrapolate:
                    np.copyto(y_t, self.y_real)
                    np.copyto(yi_t, self.y_int)
                passes = 0
                while True:
                    passes += 1
                    first = passes == 1
                    if plain:
                        if jacobi:
                            for u in units:
                                u.take(yr, yi)
                                u.push_inputs(t)
                            for u in units:
                                u.do_step(t, h)
                            for u in units:
                                u.pull_outputs(t + h)
                        else:
                            for step in hot:
                                step(t, h)
                    elif jacobi:
                        for u in units:
                            self._set_inputs(u, first, extrapolate and have_prev, y_prev, y_t, yi_t,
                                             y_it, yi_it, mean_hold)
                            u.push_inputs(t)
                        for u in units:
                            u.do_step(t, h)
                        for u in units:
                            u.pull_outputs(t + h)
                    else:
                        for u in units:
                            self._set_inputs(u, first, extrapolate and have_prev, y_prev, y_t, yi_t,
                                             y_it, yi_it, mean_hold)
                            u.push_inputs(t)
                            u.do_step(t, h)
                            u.pull_outputs(t + h)
                    if not iterate or passes >= max_it:
                        if iterate and not self._converged(y_t, rtol, atol, scale, mean_hold):
                            stats.unconverged_steps += 1
                        break
                    if self._converged(y_t, rtol, atol, scale, mean_hold):
                        break
                    np.copyto(y_it, self.y_real)
                    np.copyto(yi_it, self.y_int)
                    for u in units:
                        u.restore_state(t)
                stats.passes += passes
                stats.max_passes = max(stats.max_passes, passes)
                if iterate:
                    np.maximum(scale, np.abs(self.y_real), out=scale)
                if extrapolate:
                    np.copyto(y_prev, y_t)  # y(t): the older point of the next step's line
                stats.steps = k + 1
                self.t = t0 + (k + 1) * h
                if (k + 1) % every == 0 or k + 1 == n_steps:
                    recorder(self.t, self.y_real, self.y_int)
                if progress is not None and ((k + 1) % tick == 0 or k + 1 == n_steps):
                    progress(k + 1, n_steps, None)
                have_prev = True
        finally:
            stats.wall_loop = _time.perf_counter() - w_loop
            stats.wall_do_step = sum(u.times[0] for u in units)
            stats.wall_exchange = sum(u.times[1] for u in units)
            stats.per_component = {u.name: u.times[0] for u in units}
        return stats

    def _set_inputs(self, u, first, extrapolate, y_prev, y_t, yi_t, y_it, yi_it, mean_hold):
        """Fill unit u's input buffers for this pass."""
        if first:
            self._take_inputs(u)
            if extrapolate and len(u.ex):
                # mean over [t, t+h] of the line through y(t-h), y(t): y + (y - y_prev) / 2
                y = self.y_real
                u.in_r[u.ex] = 1.5 * y[u.ex_src] - 0.5 * y_prev[u.ex_src]
            return
        # a repeated pass: fresh inputs from the current outputs, stale ones from the last pass
        self._take_inputs(u)
        if len(u.stale_r):
            src = u.stale_r_src
            if mean_hold:
                u.in_r[u.stale_r] = 0.5 * (y_t[src] + y_it[src])
            else:
                u.in_r[u.stale_r] = y_it[src]
        if len(u.stale_i):
            u.in_i[u.stale_i] = yi_it[u.in_i_src[u.stale_i]]
        if len(u.stale_b):
            u.in_b[u.stale_b] = yi_it[u.in_b_src[u.stale_b]]

    def _converged(self, y_t, rtol, atol, scale, mean_hold):
        """Do the stale inputs just used agree with what their sources produced?"""
        y = self.y_real
        yi = self.y_int
        for u in self.units:
            if len(u.stale_r):
                src = u.stale_r_src
                new = 0.5 * (y_t[src] + y[src]) if mean_hold else y[src]
                used = u.in_r[u.stale_r]
                ref = np.maximum(np.abs(new), scale[src])
                if np.any(np.abs(new - used) > atol + rtol * ref):
                    return False
            if len(u.stale_i) and np.any(u.in_i[u.stale_i] != yi[u.in_i_src[u.stale_i]]):
                return False
            if len(u.stale_b) and np.any(u.in_b[u.stale_b] != yi[u.in_b_src[u.stale_b]]):
                return False
        return True

    # ------------------------------------------------------------------ teardown
    def free(self):
        fatal = {u.md.guid for u in self.units if u.fatal}
        for u in self.units:
            u.free(fatal_models=fatal)
        self.units = []
        if self._tmp:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def logs(self) -> dict:
        return {u.name: list(u.log) for u in self.units}


def _unit(comp, var):
    c = comp.connector(var.name) if comp is not None else None
    if c is not None and c.unit:
        return c.unit
    return getattr(var, "unit", None) or (var.declaredType.unit if getattr(var, "declaredType", None)
                                           is not None else None)
