"""Drive one FMU instance through fmpy's FMU2Slave by variable name, with its log captured.

A convenience for tests, scripts and the in-process checks; a master's hot
loop should keep value-reference buffers instead of names (``vr`` maps them).
"""
from __future__ import annotations

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy import fmi2 as _fmi2

STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


class FmuInstance:
    """One instance of an FMU file.  ``messages`` collects (status name, category, text)."""

    def __init__(self, path, instance_name="instance", logging_on=True, unzip_dir=None):
        self.path = str(path)
        self.md = read_model_description(self.path)
        self.unzip_dir = unzip_dir or extract(self.path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.messages = []

        def logger(env, name, status, category, message):
            text = message.decode("utf-8", "replace") if message else ""
            cat = category.decode("utf-8", "replace") if category else ""
            self.messages.append((STATUS[status] if 0 <= status < len(STATUS) else str(status), cat, text))

        self._callbacks = fmi2CallbackFunctions()
        self._logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_fmi2.calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_fmi2.free)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip_dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        try:
            self.fmu.instantiate(loggingOn=logging_on, callbacks=self._callbacks)
        except Exception as exc:
            log = "; ".join(f"[{m[0]}] {m[2]}" for m in self.messages) or "no message"
            raise RuntimeError(f"{self.path}: fmi2Instantiate failed: {log}") from exc

    # ------------------------------------------------------------------ lifecycle
    def initialize(self, start_time=0.0, **values):
        """setupExperiment, enter initialisation, set values by name, exit initialisation."""
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()
        return self

    def free(self):
        # fmi2FreeInstance only: fmpy's freeInstance() also unloads the shared library, which
        # later crashed the process during garbage collection (pythonfmu after a fatal)
        try:
            self.fmu.terminate()
        finally:
            self.fmu.fmi2FreeInstance(self.fmu.component)

    # ------------------------------------------------------------------ values
    def set(self, **values):
        for name, value in values.items():
            self.set_value(name, value)

    def set_value(self, name, value):
        vr = [self.vr[name]]
        if self.types[name] == "Boolean":
            self.fmu.setBoolean(vr, [bool(value)])
        else:
            self.fmu.setReal(vr, [float(value)])

    def get(self, *names):
        """One value for one name, a list for several."""
        out = self.get_list(names)
        return out[0] if len(names) == 1 else out

    def get_list(self, names):
        out = []
        for name in names:
            vr = [self.vr[name]]
            out.append(self.fmu.getBoolean(vr)[0] if self.types[name] == "Boolean"
                       else self.fmu.getReal(vr)[0])
        return out

    # ------------------------------------------------------------------ stepping
    def step(self, t, h) -> str:
        """doStep; returns the status name ("ok", "discard", "error", "fatal")."""
        try:
            self.fmu.doStep(t, h)
            return "ok"
        except FMICallException as exc:
            text = str(exc)
            for name in STATUS:
                if f"({name})" in text:
                    return name
            return text

    def errors(self):
        return [m for m in self.messages if m[0] in ("error", "fatal")]

    # ------------------------------------------------------------------ state
    def get_state(self):
        return self.fmu.getFMUstate()

    def set_state(self, state):
        self.fmu.setFMUstate(state)

    def free_state(self, state):
        self.fmu.freeFMUstate(state)

    def serialize(self, state) -> bytes:
        return self.fmu.serializeFMUstate(state)

    def deserialize(self, data: bytes):
        return self.fmu.deSerializeFMUstate(data)


__all__ = ["FmuInstance", "STATUS"]
