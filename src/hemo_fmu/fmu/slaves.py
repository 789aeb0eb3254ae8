"""The FMUs' behaviour: thin FMI translations of TreeUnit, LeftHeart and Windkessel3.

Each FMU's slave script (written by build.py, one unique module name per FMU)
defines a class that derives *directly* from pythonfmu's ``Fmi2Slave`` and
forwards every FMI call in one line to an adapter of this module.  Two
measured facts shaped this:

* with pythonfmu 0.7.0's own FMU binary, a slave class that inherits its
  methods from a base class defined in another module instantiated once and
  the second instance segfaulted the host (the FMUs now carry this project's
  binary, native/fmi2_python, which finds such classes safely);
* the slave module holds no code: all of it lives in the package, of which
  each FMU carries and imports its own copy with the solver core's portable
  library (see build.py).

What every adapter does the same way (``UnitAdapter``):

* variables are registered on the slave with explicit getters/setters onto
  the wrapped unit; outputs are declared ``initial="exact"`` so that fmpy's
  validation finds a complete ModelStructure, parameters carry a variability;
* a failed step reaches the host as **fmi2Error** with the reason: ``do_step``
  raises ``StepFailed`` (the unit's exception, where and when), which this
  project's FMU binary turns into fmi2Error with the message logged; the binary
  then refuses further steps with fmi2Error until fmi2SetFMUstate or fmi2Reset
  (FMI 2.0's error state).  The one failure a shorter step could avoid,
  ``StepTooLongError`` (a held flow drained a compartment of the heart or the
  venous return), is logged and returned as False: **fmi2Discard**, so that a
  master may restore its state and retry with a shorter step.  Under pythonfmu's
  own wrapper (which the FMUs no longer carry, but which a user may pack them
  with, e.g. pythonfmu's builder run by hand for win64) an exception out of
  ``do_step`` is fmi2Fatal after the wrapper released the instance's references,
  so there every failed step is logged and returned as False (fmi2Discard), and
  the instance refuses further steps until a state is restored;
* FMU state = the unit's full snapshot (solver arrays included), so get/set
  state rolls back exactly; serialised as data in the checked format of
  ``state_format`` (never pickle), and a de-serialised state is only used
  when its layout is the instance's own;
* every Real variable declares its SI unit (``hemo_fmu.units``): the
  generated slave class hands the model description pythonfmu writes to
  ``UnitAdapter.model_description``, which adds the UnitDefinitions;
* a message at instantiate names the unit and the version of the code it runs
  (the FMU's own copy of this package; visible when the host instantiates with
  logging on).
"""
from __future__ import annotations

import abc
import json
import math
import sys
from pathlib import Path

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from .. import __version__
from ..cost import lumped_step_problem
from ..errors import StepTooLongError
from ..lumped.heart import HeartParameters, LeftHeart
from ..lumped.windkessel import Windkessel3, WindkesselParameters
from ..units import si_unit
from .model_description import declare_units
from .state_format import StateFormatError, check_layout, decode_state, encode_state
from .tree_unit import TreeUnit

RESOURCE_DIR = "hemo_fmu"  # folder inside the FMU's resources/
CONFIG_FILE = "unit.json"
MODEL_FILE = "model.json"  # the tree's Model.to_dict()
START_VALUES_KEY = "start_values"  # in CONFIG_FILE: {variable: value} set at instantiate

_CAUSALITY = {"input": Fmi2Causality.input, "output": Fmi2Causality.output,
              "parameter": Fmi2Causality.parameter}
_VARIABILITY = {"continuous": Fmi2Variability.continuous, "discrete": Fmi2Variability.discrete,
                "fixed": Fmi2Variability.fixed, "tunable": Fmi2Variability.tunable}


# what a host Python needs to run the FMUs (the FMU carries its own hemo_fmu code)
HOST_REQUIREMENTS = ("numpy", "scipy")
HOST_NEEDS = ("runs in the host's Python (3.11 or newer, embedded by the FMU binary) and needs "
              f"{', '.join(HOST_REQUIREMENTS)} there: pip install {' '.join(HOST_REQUIREMENTS)}; "
              "the FMU carries its own hemo_fmu code")


# the code name under which this project's FMU binary runs its Python half (native/fmi2_python)
PROJECT_BINARY_CODE = "<fmi2_python bootstrap>"


class StepFailed(RuntimeError):
    """A step of a unit failed; the message says which instance, when, and why (the unit's
    exception).  Raised out of ``do_step`` so that the FMU binary returns fmi2Error."""


def created_by_project_binary() -> bool:
    """Is the slave being constructed by this project's FMU binary?  Its Python half creates
    the slave from a function compiled under the name ``PROJECT_BINARY_CODE``; pythonfmu's
    wrapper calls the class from C++.  (The FMU carries one binary per platform: ours on
    linux64 only; pythonfmu's builder alone would pack its own.)"""
    frame = sys._getframe(1)
    while frame is not None:
        if frame.f_code.co_filename == PROJECT_BINARY_CODE:
            return True
        frame = frame.f_back
    return False


class DeserializedState(dict):
    """A state read back from bytes: checked against the instance's layout before use."""


def state_to_bytes(state, identity: str) -> bytes:
    """Serialise an FMU state (the slave's ``_fmu_state_to_bytes``); ``identity``: the FMU's."""
    return encode_state(state, identity)


def state_from_bytes(data: bytes, identity: str):
    """De-serialise an FMU state (the slave's ``_fmu_state_from_bytes``); StateFormatError with
    the reason for bytes that are not a state of the FMU ``identity``."""
    return DeserializedState(decode_state(data, identity))


class UnitAdapter(abc.ABC):
    """Common FMI behaviour of the hemo-fmu units (see the module docstring).

    ``slave`` is the pythonfmu ``Fmi2Slave`` instance of the FMU's script.
    """

    description = "hemo-fmu unit"

    def __init__(self, slave):
        self.slave = slave
        slave.author = "hemo-fmu"
        slave.license = "Apache-2.0"
        slave.version = __version__
        slave.description = f"{self.description}; {HOST_NEEDS}"
        self.units = {}  # variable name -> SI unit (for the model description)
        self._failure = None
        # raise failed steps (fmi2Error) only where the binary turns that into fmi2Error
        self.raise_failed_steps = created_by_project_binary()
        self._initialized = False
        self.start_time = 0.0
        resources = Path(slave.resources) if slave.resources else None
        self.resource_dir = resources / RESOURCE_DIR if resources else None
        config = self.resource_dir / CONFIG_FILE if self.resource_dir else None
        self.config = json.loads(config.read_text()) if config and config.is_file() else {}

    def log(self, message, status=Fmi2Status.ok):
        self.slave.log(message, status)

    # ------------------------------------------------------------------ variables
    def _add(self, name, causality, variability, getter, setter=None, type="real",
             description=None, unit=None):
        cls = {"bool": Boolean, "int": Integer}.get(type, Real)
        if cls is Real:
            if unit is None:
                raise ValueError(f"variable {name!r} needs a unit (hemo_fmu.units)")
            self.units[name] = si_unit(unit)
        if setter is not None and variability == "fixed":
            setter = self._fixed_setter(name, setter)
        kwargs = dict(causality=_CAUSALITY[causality], variability=_VARIABILITY[variability],
                      description=description, getter=getter, setter=setter)
        if causality == "output":
            kwargs["initial"] = Fmi2Initial.exact
        self.slave.register_variable(cls(name, **kwargs), nested=False)

    def _add_parameter(self, name, variability, params_of, description, unit):
        """A Real parameter mirrored on the field ``name`` of the dataclass ``params_of()``."""
        self._add(name, "parameter", variability,
                  getter=lambda: getattr(params_of(), name),
                  setter=lambda v: setattr(params_of(), name, float(v)),
                  description=description, unit=unit)

    def apply_start_values(self):
        """Set the values ``unit.json`` lists under ``start_values`` ({variable: value}; written by
        ``start_values.with_start_values`` into the FMUs of an .ssp archive, so that a master
        that applies no parameter bindings starts the system as designed).  Called by each
        adapter once its variables are registered."""
        values = self.config.get(START_VALUES_KEY, {})
        settable = {v.name: v for v in self.slave.vars.values() if v.setter is not None}
        for name, value in values.items():
            if name not in settable:
                raise ValueError(f"resources/{RESOURCE_DIR}/{CONFIG_FILE}: {START_VALUES_KEY}: "
                                 f"{name!r} is not a parameter or input of this FMU. Fix: write "
                                 "start values only for its settable variables")
            settable[name].setter(value)

    def model_description(self, root):
        """pythonfmu's modelDescription.xml element with the variables' units declared."""
        return declare_units(root, self.units)

    def _fixed_setter(self, name, setter):
        """FMI forbids setting a fixed parameter after initialisation: log it, keep the value."""
        def guarded(value):
            if self._initialized:
                self.log(f"{name} is a fixed parameter: it cannot change after initialisation "
                         f"(value {value!r} ignored)", Fmi2Status.error)
                return
            setter(value)
        return guarded

    # ------------------------------------------------------------------ FMI calls
    def setup_experiment(self, start_time):
        self.start_time = float(start_time)

    def exit_initialization_mode(self):
        try:
            self.initialize()
            self._initialized = True
        except Exception as exc:  # noqa: BLE001 - report any failure to the host
            self._fail(f"initialisation failed: {type(exc).__name__}: {exc}")
            raise

    def do_step(self, current_time, step_size) -> bool:
        """True: the step is done.  A failure: StepFailed raised (fmi2Error) or, for a step a
        shorter one could complete (and under pythonfmu's wrapper), logged and False
        (fmi2Discard).  After either the instance takes no step until a state is restored."""
        if self._failure is not None:
            return self._refuse(f"{self._failure} (no step is taken until a state is restored "
                                "with fmi2SetFMUstate, or after fmi2Reset)")
        too_long = self._step_problem(step_size)
        if too_long is not None:  # refused before it starts: the state is unchanged
            return self._refuse(self._name_failure(f"step t = {current_time:.9g} s refused: {too_long}"))
        try:
            self.step(current_time, step_size)
            return True
        except Exception as exc:  # noqa: BLE001 - any failure becomes a status with the reason
            message = (f"step t = {current_time:.9g} s, h = {step_size:.6g} s failed: "
                       f"{type(exc).__name__}: {exc}")
            if isinstance(exc, StepTooLongError):
                self._fail(message + " (fmi2Discard: restore the state and retry with a "
                                     "shorter step)")
                return False
            self._failure = self._name_failure(message)
            return self._refuse(self._failure)

    def _step_problem(self, h):
        """Why a step of h must not start (hemo_fmu.cost: over MAX_STEP_SECONDS), or None."""
        try:
            h = float(h)
        except (TypeError, ValueError):
            return None  # step() names it
        return self.step_cost_problem(h) if math.isfinite(h) and h > 0.0 else None

    def step_cost_problem(self, h):
        """Per unit: why a step of h > 0 s would cost too much, or None (a unit whose step
        costs O(1), the Windkessel, keeps this)."""
        return None

    def _refuse(self, message) -> bool:
        if self.raise_failed_steps:
            raise StepFailed(message)
        self.log(message, Fmi2Status.error)
        return False

    def _name_failure(self, message):
        return f"{self.slave.modelName} instance {self.slave.instance_name!r}: {message}"

    def _fail(self, message):
        self._failure = self._name_failure(message)
        self.log(self._failure, Fmi2Status.error)

    def get_fmu_state(self):
        return {"unit": self.snapshot(), "initialized": self._initialized}

    def set_fmu_state(self, state):
        if isinstance(state, DeserializedState):
            self._check_foreign_state(state)
        self.restore(state["unit"])
        self._initialized = state["initialized"]
        self._failure = None

    def _check_foreign_state(self, state):
        """Refuse (log, then raise) a de-serialised state whose layout is not this instance's."""
        try:
            check_layout(dict(state), self.get_fmu_state())
        except StateFormatError as exc:
            message = f"fmi2SetFMUstate refused the state: {exc}"
            self.log(message, Fmi2Status.error)
            raise StateFormatError(message) from None

    # ------------------------------------------------------------------ per unit
    def initialize(self):
        """Apply what was set before/at initialisation (override)."""

    @abc.abstractmethod
    def step(self, t, h):
        """Advance the unit over [t, t + h] with its inputs held."""

    @abc.abstractmethod
    def snapshot(self):
        """Everything that evolves, for an exact rollback."""

    @abc.abstractmethod
    def restore(self, snapshot):
        """Restore a snapshot."""


def _check_time(unit_t, t, what):
    if abs(t - unit_t) > 1e-9 * max(1.0, abs(t)):
        raise ValueError(f"the step starts at t = {t:.9g} s but the {what} is at t = "
                         f"{unit_t:.9g} s. Fix: call doStep at the FMU's current time")


# ---------------------------------------------------------------------- tree
def load_tree_model(path):
    """The Model of a tree FMU's model.json, checked as a scenario is before anything is
    allocated: a file of at most MAX_INPUT_BYTES, the reader's checks (hemo_fmu.checks), the
    cells within MAX_CELLS and a wave speed an artery has.  A tampered model.json (1e9 cells
    would allocate 7 GiB in fmi2Instantiate) is refused with the reason (ScenarioError)."""
    from ..checks import check_model
    from ..cost import check_model_size, check_wave_speed
    from ..errors import ScenarioError
    from ..filetypes import check_input_file
    from ..model import Model
    source = f"resources/{RESOURCE_DIR}/{MODEL_FILE}"
    check_input_file(path, "the model.json hemo-fmu build wrote", source=source)
    try:
        model = Model.from_dict(json.loads(Path(path).read_text(encoding="utf-8")))
    except (ValueError, TypeError, KeyError, AttributeError) as exc:
        raise ScenarioError(source, "model", f"is not a model hemo-fmu wrote ({type(exc).__name__}: "
                            f"{exc})", "rebuild the FMU with hemo-fmu build") from None
    for k, v in enumerate(model.vessels):  # what a scenario's reader guarantees
        if not (isinstance(v.n_cells, int) and v.n_cells >= 2 and math.isfinite(v.length) and v.length > 0):
            raise ScenarioError(source, f"vessels[{k}]", f"length = {v.length!r} m, n_cells = "
                                f"{v.n_cells!r}: a vessel needs a positive length and at least 2 cells",
                                "rebuild the FMU with hemo-fmu build")
    check_model(source, model)
    check_model_size(model, source)
    check_wave_speed(model, source)
    return model


class TreeAdapter(UnitAdapter):
    """A network scenario (read from the FMU's resources) as an FMI 2.0 co-simulation slave."""

    def __init__(self, slave):
        super().__init__(slave)
        if self.resource_dir is None or not (self.resource_dir / MODEL_FILE).is_file():
            raise FileNotFoundError(f"tree FMU without resources/{RESOURCE_DIR}/{MODEL_FILE}")
        model = load_tree_model(self.resource_dir / MODEL_FILE)
        self.unit = TreeUnit(model)
        for var in self.unit.variables:
            setter = None if var.kind == "output" else (lambda v, n=var.name: self.unit.set(n, v))
            self._add(var.fmi_name, var.kind, var.variability,
                      getter=(lambda n=var.name: self.unit.values[n]), setter=setter,
                      type=var.type, description=var.description, unit=var.unit or None)
        ports = ", ".join(f"{p.name} ({p.mode})" for p in self.unit.ports) or "none"
        slave.description = (f"hemo-fmu {__version__}: 1D arterial tree {model.name!r} "
                             f"({self.unit.sim.layout.n_cells} cells); external ports: {ports}; "
                             f"{HOST_NEEDS}")
        slave.default_experiment = DefaultExperiment(start_time=0.0, stop_time=model.run.period,
                                                     step_size=1.0e-3)
        self.apply_start_values()
        self.log(f"{slave.description}; model from resources/{RESOURCE_DIR}/{MODEL_FILE}")

    def initialize(self):
        if self.unit.rebuild_if_needed():
            self.log("structural parameters changed: network rebuilt")
        self.unit.apply_pending()
        self.unit.set_start_time(self.start_time)

    def step(self, t, h):
        self.unit.step(t, h)

    def step_cost_problem(self, h):
        return self.unit.step_cost_problem(h)

    def snapshot(self):
        return self.unit.get_state()

    def restore(self, snapshot):
        self.unit.set_state(snapshot)


# ---------------------------------------------------------------------- heart
_HEART_PARAMS = (
    # name, variability, unit, description
    ("period", "tunable", "s", "cardiac period T"),
    ("E_max", "tunable", "Pa/m3", "maximal (end-systolic) elastance"),
    ("E_min", "tunable", "Pa/m3", "minimal (diastolic) elastance"),
    ("V0", "tunable", "m3", "unstressed volume"),
    ("m1", "tunable", "1", "double-Hill contraction exponent"),
    ("m2", "tunable", "1", "double-Hill relaxation exponent"),
    ("tau1", "tunable", "1", "double-Hill contraction time, fraction of T"),
    ("tau2", "tunable", "1", "double-Hill relaxation time, fraction of T"),
    ("R_mv", "tunable", "Pa.s/m3", "mitral valve resistance (open)"),
    ("R_av", "tunable", "Pa.s/m3", "aortic valve resistance (open), exported as aorta.R"),
    ("dt_max", "tunable", "s", "largest internal sub-step"),
    ("V_lv0", "fixed", "m3", "initial left-ventricular volume"),
)


class HeartAdapter(UnitAdapter):
    """LeftHeart as an FMU: Thevenin outputs ``aorta.P_src``, ``aorta.R``, ``aorta.open``."""

    description = "hemo-fmu left heart (time-varying elastance, double-Hill activation)"

    def __init__(self, slave):
        super().__init__(slave)
        params = HeartParameters(**self.config.get("params", {}))
        self.heart = LeftHeart(params)
        for name, variability, unit, text in _HEART_PARAMS:
            self._add_parameter(name, variability, lambda: self.heart.params, text, unit)
        self._add("P_la", "input", "continuous", getter=lambda: self.heart.P_la,
                  setter=lambda v: setattr(self.heart, "P_la", float(v)),
                  description="left-atrial pressure", unit="Pa")
        self._add("aorta.Q", "input", "continuous", getter=lambda: self.heart.Q_ao,
                  setter=lambda v: setattr(self.heart, "Q_ao", float(v)),
                  description="step-mean aortic flow heart -> tree over the coming step "
                              "(connect the tree inlet's Q)", unit="m3/s")
        self._add("aorta.P", "input", "continuous", getter=lambda: self.heart.P_ao,
                  setter=lambda v: setattr(self.heart, "P_ao", float(v)),
                  description="aortic-root pressure (connect the tree inlet's P)", unit="Pa")
        self._add("aorta.P_src", "output", "continuous", getter=lambda: self.heart.P_lv,
                  description="Thevenin source pressure = P_lv", unit="Pa")
        self._add("aorta.R", "output", "continuous", getter=lambda: self.heart.params.R_av,
                  description="Thevenin resistance = aortic valve resistance", unit="Pa.s/m3")
        self._add("aorta.open", "output", "discrete", type="bool", getter=lambda: self.heart.open,
                  description="aortic valve open: P_lv > aorta.P")
        self._add("P_lv", "output", "continuous", getter=lambda: self.heart.P_lv,
                  description="left-ventricular pressure", unit="Pa")
        self._add("V_lv", "output", "continuous", getter=lambda: self.heart.V_lv,
                  description="left-ventricular volume", unit="m3")
        self._add("E_lv", "output", "continuous",
                  getter=lambda: self.heart.params.check() or self.heart.elastance(self.heart.t),
                  description="left-ventricular elastance", unit="Pa/m3")
        self._add("Q_mv", "output", "continuous", getter=lambda: self.heart.state.Q_mv,
                  description="step-mean mitral flow of the last step", unit="m3/s")
        self._add("V_mv", "output", "continuous", getter=lambda: self.heart.state.V_mv,
                  description="volume through the mitral valve since the start", unit="m3")
        self._add("V_ao", "output", "continuous", getter=lambda: self.heart.state.V_ao,
                  description="volume ejected into the aorta since the start", unit="m3")
        slave.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10 * params.period,
                                                     step_size=1.0e-3)
        self.apply_start_values()
        self.log(f"hemo-fmu {__version__}: left heart, period {params.period} s, "
                 f"E_max {params.E_max:.4g} Pa/m3")

    def initialize(self):
        self.heart.params.check()  # e.g. period = 0: named here, not a division by zero later
        self.heart.reset()
        self.heart.state.t = self.start_time

    def step_cost_problem(self, h):
        return lumped_step_problem("heart", h, self.heart.params.dt_max)

    def step(self, t, h):
        _check_time(self.heart.t, t, "heart")
        self.heart.params.check()
        self.heart.step(h)

    def snapshot(self):
        return self.heart.get_state()

    def restore(self, snapshot):
        self.heart.set_state(snapshot)


# ---------------------------------------------------------------------- Windkessel
class WindkesselAdapter(UnitAdapter):
    """Windkessel3 as an FMU: Thevenin outputs ``inlet.P_src`` (= P_C), ``inlet.R`` (= R1)."""

    description = "hemo-fmu 3-element (RCR) Windkessel"

    def __init__(self, slave):
        super().__init__(slave)
        params = WindkesselParameters(**self.config.get("params", {}))
        self.wk = Windkessel3(params)
        for name, variability, unit, text in (
                ("R1", "tunable", "Pa.s/m3", "proximal resistance, exported as inlet.R"),
                ("R2", "tunable", "Pa.s/m3", "peripheral resistance"),
                ("C", "tunable", "m3/Pa", "compliance"),
                ("P_C0", "fixed", "Pa", "initial capacitor pressure")):
            self._add_parameter(name, variability, lambda: self.wk.params, text, unit)
        self._add("inlet.Q", "input", "continuous", getter=lambda: self.wk.Q,
                  setter=lambda v: setattr(self.wk, "Q", float(v)),
                  description="step-mean inflow tree -> Windkessel over the coming step "
                              "(connect the tree outlet's Q)", unit="m3/s")
        self._add("P_out", "input", "continuous", getter=lambda: self.wk.P_out,
                  setter=lambda v: setattr(self.wk, "P_out", float(v)),
                  description="venous (outflow) pressure", unit="Pa")
        self._add("inlet.P_src", "output", "continuous", getter=lambda: self.wk.P_C,
                  description="Thevenin source pressure = capacitor pressure P_C", unit="Pa")
        self._add("inlet.R", "output", "continuous", getter=lambda: self.wk.params.R1,
                  description="Thevenin resistance = R1", unit="Pa.s/m3")
        self._add("P_C", "output", "continuous", getter=lambda: self.wk.P_C,
                  description="capacitor pressure", unit="Pa")
        self._add("P_in", "output", "continuous", getter=lambda: self.wk.P_in,
                  description="inlet pressure P_C + R1 Q", unit="Pa")
        self._add("Q_ven", "output", "continuous", getter=lambda: self.wk.state.Q_ven,
                  description="step-mean venous outflow of the last step", unit="m3/s")
        self._add("V_ven", "output", "continuous", getter=lambda: self.wk.state.V_ven,
                  description="volume passed to the venous side since the start", unit="m3")
        self._add("V_in", "output", "continuous", getter=lambda: self.wk.state.V_in,
                  description="volume received since the start", unit="m3")
        slave.default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1.0e-3)
        self.apply_start_values()
        self.log(f"hemo-fmu {__version__}: 3-element Windkessel R1 {params.R1:.4g}, "
                 f"R2 {params.R2:.4g} Pa s m^-3, C {params.C:.4g} m3/Pa")

    def initialize(self):
        self.wk.reset()
        self.wk.state.t = self.start_time

    def step(self, t, h):
        _check_time(self.wk.t, t, "Windkessel")
        self.wk.step(h)

    def snapshot(self):
        return self.wk.get_state()

    def restore(self, snapshot):
        self.wk.set_state(snapshot)


__all__ = ["UnitAdapter", "StepFailed", "created_by_project_binary", "TreeAdapter",
           "HeartAdapter", "WindkesselAdapter", "state_to_bytes", "state_from_bytes",
           "RESOURCE_DIR", "CONFIG_FILE", "MODEL_FILE"]
