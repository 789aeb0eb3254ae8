"""Tiny pythonfmu FMUs for testing a master, and systems made of them.

``build_linear_fmu(out)`` builds ``HemoCosimTestLinear``: one state x with

    dx/dt = a x + b k u     (u held over the step, integrated exactly),

``enable = false`` freezes x.  Variables: parameters ``a``, ``b``, ``x0``,
``fail_at`` (a step starting at t >= fail_at >= 0 fails: the FMU logs
"forced failure at t = ..." at error status and returns an error, or, with
``fail_mode = 1``, raises, which the FMU binary reports as fmi2Error) and
``fail_mode``; inputs ``u`` (Real), ``k`` (Integer), ``enable`` (Boolean);
outputs ``x`` (Real), ``steps`` (Integer: steps taken, part of the FMU state,
so a rollback shows) and ``positive`` (Boolean: x > 0).  It can get and set
its state (every variable is the state).

Two of them, x' = -w y and y' = w x, make the harmonic oscillator
x = cos(w t), y = sin(w t) split over two units: ``oscillator_system``.
"""
from __future__ import annotations

import importlib
import sys
import tempfile
import zipfile
from pathlib import Path

from hemo_fmu.cosim.ssp import Component, Connection, Connector, MasterSettings, Parameter, ParameterBinding, System

LINEAR_MODULE = "hemo_cosim_test_linear"  # unique slave module name (pythonfmu imports by name)

_LINEAR = '''"""A linear first-order unit for testing co-simulation masters (hemo-fmu)."""
import math

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class HemoCosimTestLinear(Fmi2Slave):
    author = "hemo-fmu"
    description = "dx/dt = a x + b k u, exact over a step with the inputs held"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a = 0.0
        self.b = 1.0
        self.x0 = 0.0
        self.fail_at = -1.0
        self.fail_mode = 0
        self.u = 0.0
        self.k = 1
        self.enable = True
        self.x = 0.0
        self.steps = 0
        self.positive = False
        P, I, O = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output
        for name in ("a", "b", "x0", "fail_at"):
            self.register_variable(Real(name, causality=P, variability=Fmi2Variability.tunable))
        self.register_variable(Integer("fail_mode", causality=P, variability=Fmi2Variability.tunable))
        self.register_variable(Real("u", causality=I, variability=Fmi2Variability.continuous))
        self.register_variable(Integer("k", causality=I, variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("enable", causality=I, variability=Fmi2Variability.discrete))
        self.register_variable(Real("x", causality=O, variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact))
        self.register_variable(Integer("steps", causality=O, variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact))
        self.register_variable(Boolean("positive", causality=O, variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact))

    def enter_initialization_mode(self):
        self.x = self.x0
        self.positive = self.x > 0.0

    def exit_initialization_mode(self):
        self.x = self.x0
        self.positive = self.x > 0.0

    def do_step(self, current_time, step_size):
        if 0.0 <= self.fail_at <= current_time + 1e-12:
            message = f"forced failure at t = {current_time:.6g} s (x = {self.x:.6g})"
            if self.fail_mode == 1:
                raise RuntimeError(message)
            self.log(message, Fmi2Status.error)
            return False
        if self.enable:
            f = self.b * self.k * self.u
            if self.a == 0.0:
                self.x = self.x + step_size * f
            else:
                e = math.exp(self.a * step_size)
                self.x = e * self.x + (e - 1.0) / self.a * f
        self.steps += 1
        self.positive = self.x > 0.0
        return True
'''


def build_linear_fmu(out_path) -> Path:
    """Build the HemoCosimTestLinear FMU at ``out_path`` (state handling on)."""
    from pythonfmu import FmuBuilder

    from hemo_fmu.fmu.native import install_native_binaries

    out_path = Path(out_path).resolve()
    out_path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="hemo_cosim_test_") as tmp:
        script = Path(tmp) / f"{LINEAR_MODULE}.py"
        script.write_text(_LINEAR)
        path_before = list(sys.path)
        try:
            built = FmuBuilder.build_FMU(script, dest=out_path, canGetAndSetFMUstate=True,
                                         canSerializeFMUstate=True)
            install_native_binaries(built)
        finally:
            sys.path[:] = path_before
            sys.modules.pop(LINEAR_MODULE, None)
            importlib.invalidate_caches()
    return Path(built)


def strip_start(fmu_path, variable, out_path) -> Path:
    """A copy of an FMU whose modelDescription.xml gives ``variable`` no start value."""
    import re

    out_path = Path(out_path)
    with zipfile.ZipFile(fmu_path) as zin, zipfile.ZipFile(out_path, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode("utf-8")
                pattern = re.compile(r'(<ScalarVariable[^>]*name="%s"[^>]*>\s*<\w+)([^/>]*?)\sstart="[^"]*"'
                                     % re.escape(variable))
                text, n = pattern.subn(r"\1\2", text)
                if n != 1:
                    raise ValueError(f"no start value of {variable!r} found to strip")
                data = text.encode("utf-8")
            zout.writestr(item, data)
    return out_path


LINEAR_CONNECTORS = [Connector("u", "input", "Real"), Connector("k", "input", "Integer"),
                     Connector("enable", "input", "Boolean"), Connector("x", "output", "Real"),
                     Connector("steps", "output", "Integer"), Connector("positive", "output", "Boolean")]


def oscillator_system(fmu_source, w=2.0 * 3.141592653589793, stop_time=1.0, step=1e-2,
                      **master) -> System:
    """x' = -w y (component "x"), y' = w x (component "y"): x = cos(w t), y = sin(w t)."""
    def comp(name, b, x0):
        return Component(name=name, source=str(fmu_source), connectors=list(LINEAR_CONNECTORS),
                         bindings=[ParameterBinding([Parameter("a", "Real", 0.0), Parameter("b", "Real", b),
                                                     Parameter("x0", "Real", x0)], name=name)])
    settings = MasterSettings(step_size=step, **master)
    return System(name="oscillator", components=[comp("x", -w, 1.0), comp("y", w, 0.0)],
                  connections=[Connection("y", "x", "x", "u"), Connection("x", "x", "y", "u")],
                  start_time=0.0, stop_time=stop_time, master=settings)
