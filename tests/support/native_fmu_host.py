"""A bare FMI 2.0 host (ctypes only, no fmpy) that drives the probe FMU of
tests/test_native_fmu_crashes.py through call sequences that crashed pythonfmu 0.7.0's
wrapper.  Run as a script: ``python native_fmu_host.py SCENARIO FMU_DIR ROUNDS``; it prints
one JSON line with what it observed (statuses, values, messages) and exits normally, so
the caller sees a crash at any point, including the interpreter's exit, in the exit code.
"""
import ctypes
import itertools
import json
import sys
from pathlib import Path

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
VR_X, VR_FAIL, VR_LABEL = 0, 1, 2

LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ctypes.c_void_p), ("freeMemory", ctypes.c_void_p),
                ("stepFinished", ctypes.c_void_p), ("componentEnvironment", ctypes.c_void_p)]


class Host:
    def __init__(self, fmu_dir):
        self.fmu_dir = Path(fmu_dir)
        self.messages = []  # (instance, status, text)
        library = next((self.fmu_dir / "binaries" / "linux64").glob("*.so"))
        self.lib = ctypes.CDLL(str(library))
        self._logger = LOGGER(self._log)
        self.callbacks = Callbacks(self._logger, None, None, None, None)
        self.lib.fmi2Instantiate.restype = ctypes.c_void_p
        self.lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                             ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
        for name in ("fmi2FreeInstance", "fmi2ExitInitializationMode", "fmi2EnterInitializationMode",
                     "fmi2Terminate"):
            getattr(self.lib, name).argtypes = [ctypes.c_void_p]
        self.lib.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_double,
                                                 ctypes.c_int, ctypes.c_double]
        self.lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        for name in ("fmi2GetReal", "fmi2SetInteger", "fmi2GetString"):
            getattr(self.lib, name).argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]

    def _log(self, env, name, status, category, message):
        self.messages.append((name.decode(), status, message.decode()))

    def uri(self, form="uri"):
        resources = (self.fmu_dir / "resources").resolve()
        return {"uri": resources.as_uri(), "file:/": "file:" + resources.as_uri()[7:],
                "plain": str(resources)}[form]

    def instantiate(self, name, uri=None):
        uri = self.uri() if uri is None else uri
        handle = self.lib.fmi2Instantiate(name.encode(), 1, b"", uri.encode(), ctypes.byref(self.callbacks), 0, 1)
        return handle or None

    def initialize(self, c):
        return [self.lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), self.lib.fmi2EnterInitializationMode(c),
                self.lib.fmi2ExitInitializationMode(c)]

    def step(self, c, t, h=0.1):
        return self.lib.fmi2DoStep(c, t, h, 1)

    def x(self, c):
        vr, value = (ctypes.c_uint * 1)(VR_X), (ctypes.c_double * 1)()
        status = self.lib.fmi2GetReal(c, vr, 1, value)
        return status, value[0]

    def label(self, c):
        vr, value = (ctypes.c_uint * 1)(VR_LABEL), (ctypes.c_char_p * 1)()
        status = self.lib.fmi2GetString(c, vr, 1, value)
        return status, value[0].decode() if value[0] else None

    def set_fail(self, c, flag):
        vr, value = (ctypes.c_uint * 1)(VR_FAIL), (ctypes.c_int * 1)(flag)
        return self.lib.fmi2SetInteger(c, vr, 1, value)

    def free(self, c):
        self.lib.fmi2FreeInstance(c)


def exit_after_hosting(host, rounds):
    """Two instances step; one is freed, one is left to the process exit."""
    a, b = host.instantiate("a"), host.instantiate("b")
    statuses = host.initialize(a) + host.initialize(b)
    statuses += [host.step(c, 0.1 * k) for k in range(5) for c in (a, b)]
    values = [host.x(a)[1], host.x(b)[1]]
    host.free(a)
    return {"statuses": statuses, "x": values}


def failing_calls(host, rounds):
    """Rounds of instantiate, a step that raises, a refused step, a value read, free; every
    other round resets the instance after the error and steps again before the free."""
    seen = []
    for k in range(rounds * 3):
        c = host.instantiate("failing")
        host.initialize(c)
        statuses = [host.set_fail(c, 1), host.step(c, 0.0), host.step(c, 0.1), host.x(c)[0], host.set_fail(c, 0)]
        if k % 2:
            host.lib.fmi2Reset.argtypes = [ctypes.c_void_p]
            statuses += [host.lib.fmi2Reset(c)] + host.initialize(c) + [host.step(c, 0.0), host.x(c)[1]]
        seen.append(statuses)
        host.free(c)
    return {"statuses": seen}


def freeing_orders(host, rounds):
    """Instances freed right after instantiate, after a failed instantiate, after
    terminate, and in every order of three."""
    nulls, statuses, labels = [], [], []
    for _ in range(rounds):
        a, b = host.instantiate("fresh-a"), host.instantiate("fresh-b")
        host.free(a)
        host.free(b)
        survivor = host.instantiate("survivor")
        nulls.append([host.instantiate("fail-ctor") is None, host.instantiate("x", uri="file:///no/such/dir") is None,
                      host.instantiate("x", uri="http://example.org/r") is None])
        labels.append(host.label(survivor))
        host.free(survivor)
        a, b = host.instantiate("term-a"), host.instantiate("term-b")
        statuses.append(host.initialize(a) + host.initialize(b) + [host.step(a, 0.0), host.step(b, 0.0),
                                                                   host.lib.fmi2Terminate(a), host.lib.fmi2Terminate(b)])
        host.free(b)
        host.free(a)
        for order in itertools.permutations(range(3)):
            made = [host.instantiate(f"perm-{k}") for k in range(3)]
            for k in order:
                host.free(made[k])
    return {"nulls": nulls, "statuses": statuses, "labels": labels}


def odd_paths(host, rounds):
    """The FMU under a folder whose name needs percent-encoding, reached by three URI forms."""
    values = []
    for _ in range(rounds):
        for form in ("uri", "file:/", "plain"):
            c = host.instantiate(f"path-{form}", uri=host.uri(form))
            if c is None:
                values.append([form, None])
                continue
            host.initialize(c)
            values.append([form, host.step(c, 0.0), host.x(c)[1]])
            host.free(c)
    return {"uri": host.uri(), "values": values}


def every_sequence(host, rounds):
    """The failing calls and the freeing orders, one after the other (for memcheck)."""
    return {"fail": failing_calls(host, rounds), "free": freeing_orders(host, rounds)}


SCENARIOS = {"exit": exit_after_hosting, "fail": failing_calls, "free": freeing_orders, "path": odd_paths,
             "every": every_sequence}

if __name__ == "__main__":
    scenario, fmu_dir, rounds = sys.argv[1], sys.argv[2], int(sys.argv[3])
    host = Host(fmu_dir)
    result = SCENARIOS[scenario](host, rounds)
    result["messages"] = sorted({f"{s}|{text}" for _, s, text in host.messages})
    print(json.dumps(result))
