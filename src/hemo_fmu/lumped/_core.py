"""ctypes bindings of the lumped models in the C core (native/core/hemo_lumped.h).

The C functions are the one implementation of the heart, the Windkessel and the venous
return (their formulas, sub-steps, parameter checks and failures); the classes of this
package pack their dataclass parameters into the C parameter arrays, keep the C state
array, and turn a status code into the exception the package has always raised, with the
message the C code wrote.

``Tables`` name the index of every parameter and state entry as the C code does
(hemo_<model>_param_name / _state_name), checked against the dataclasses' fields when the
library is first bound, so the two can never disagree about an index.
"""
from __future__ import annotations

import ctypes
from dataclasses import fields
from operator import attrgetter

import numpy as np

from ..core import library
from ..errors import StepTooLongError

_F64, _I64, _INT = ctypes.c_double, ctypes.c_int64, ctypes.c_int
_PD = ctypes.POINTER(_F64)
_MSG, _SIZE = ctypes.c_char_p, ctypes.c_size_t

# hemo_lumped_status
OK, BAD_PARAMETER, BAD_INPUT, STEP_TOO_LONG, NON_FINITE, OVERFLOW, TOO_MANY_SUBSTEPS = range(7)
MSG_LEN = 512  # HEMO_LUMPED_MSG_LEN
ACT_N = 5  # HEMO_ACT_N: the activation cache at the end of the heart's and venous state

# (C function, restype, argtypes)
_SIGNATURES = [
    ("hemo_double_hill", _F64, [_F64] * 5),
    ("hemo_double_hill_n", None, [_I64, _PD, _F64, _F64, _F64, _F64, _PD]),
    ("hemo_double_hill_peak", _F64, [_F64] * 4),
    ("hemo_heart_check", _INT, [_PD, _MSG, _SIZE]),
    ("hemo_heart_init", _INT, [_PD, _PD, _MSG, _SIZE]),
    ("hemo_heart_step", _INT, [_PD, _PD, _F64, _F64, _F64, _I64, _MSG, _SIZE]),
    ("hemo_heart_outputs", None, [_PD, _PD, _F64, _PD]),
    ("hemo_heart_activation", _F64, [_PD, _PD, _F64]),
    ("hemo_heart_elastance", _F64, [_PD, _PD, _F64]),
    ("hemo_lumped_check", _INT, [_PD, _PD, _F64, _PD, _F64, _I64, _I64, _F64, _PD, _PD, _PD,
                                 _MSG, _SIZE]),
    ("hemo_windkessel_check", _INT, [_PD, _MSG, _SIZE]),
    ("hemo_windkessel_init", _INT, [_PD, _PD, _MSG, _SIZE]),
    ("hemo_windkessel_step", _INT, [_PD, _PD, _F64, _F64, _F64, _MSG, _SIZE]),
    ("hemo_windkessel_outputs", None, [_PD, _PD, _F64, _F64, _PD]),
    ("hemo_venous_return_check", _INT, [_PD, _MSG, _SIZE]),
    ("hemo_venous_return_initial_volumes", None, [_PD, _PD]),
    ("hemo_venous_return_init", _INT, [_PD, _PD, _MSG, _SIZE]),
    ("hemo_venous_return_step", _INT, [_PD, _PD, _PD, _I64, _F64, _F64, _I64, _MSG, _SIZE]),
    ("hemo_venous_return_outputs", None, [_PD, _PD, _PD]),
    ("hemo_venous_return_rv_pressure", _F64, [_PD, _F64, _F64]),
    ("hemo_venous_return_activation", _F64, [_PD, _PD, _F64]),
]
_MODELS = ("heart", "windkessel", "venous_return")

_lib = None
_tables = {}


class Tables:
    """The C indices of one model: ``params`` and ``state`` (names in C order),
    ``n_params``, ``n_state``, ``n_fields`` (the state entries before the cache)."""

    def __init__(self, lib, model):
        self.params = _names(getattr(lib, f"hemo_{model}_param_name"))
        self.state = _names(getattr(lib, f"hemo_{model}_state_name"))
        self.n_params, self.n_state = len(self.params), len(self.state)


def _names(fn):
    fn.restype, fn.argtypes = ctypes.c_char_p, [_INT]
    out = []
    while (name := fn(len(out))) is not None:
        out.append(name.decode())
    return tuple(out)


def lib():
    """The core library with the lumped functions' signatures declared."""
    global _lib
    if _lib is None:
        core = library()
        for name, restype, argtypes in _SIGNATURES:
            fn = getattr(core, name)
            fn.restype, fn.argtypes = restype, argtypes
        for model in _MODELS:
            _tables[model] = Tables(core, model)
        _lib = core
    return _lib


def tables(model) -> Tables:
    lib()
    return _tables[model]


def bind(model, params_cls, state_cls) -> "Binding":
    """The binding of one model's dataclasses to its C arrays (checked to agree)."""
    t = tables(model)
    names = tuple(f.name for f in fields(params_cls))
    if names != t.params:
        raise RuntimeError(f"{params_cls.__name__} fields {names} are not the C core's "
                           f"{model} parameters {t.params}: rebuild hemo-fmu")
    state_names = tuple(f.name for f in fields(state_cls))
    if state_names != t.state[:len(state_names)]:
        raise RuntimeError(f"{state_cls.__name__} fields {state_names} are not the C core's "
                           f"{model} state {t.state}: rebuild hemo-fmu")
    return Binding(t, state_names)


class Binding:
    """Packing of a model's parameters and state between its dataclasses and C arrays."""

    def __init__(self, t: Tables, state_names):
        self.n_params, self.n_state = t.n_params, t.n_state
        self.n_fields = len(state_names)
        self.ParamArray = _F64 * t.n_params
        self.StateArray = _F64 * t.n_state
        self._get_params = attrgetter(*t.params)
        self._get_state = attrgetter(*state_names)
        self.state_names = state_names

    def params(self, p):
        """The C parameter array of the dataclass ``p``."""
        return self.ParamArray(*self._get_params(p))

    def new_state(self):
        """A C state array with an empty activation cache (NaN: computed on first use)."""
        return self.StateArray(*([0.0] * self.n_state)) if self.n_state == self.n_fields else \
            self.StateArray(*([0.0] * self.n_fields + [float("nan")] * (self.n_state - self.n_fields)))

    def put_state(self, state, array):
        """The dataclass ``state`` into the first entries of the C ``array`` (the cache stays)."""
        array[:self.n_fields] = self._get_state(state)

    def take_state(self, array, state):
        """The C ``array``'s entries into the dataclass ``state``."""
        for name, value in zip(self.state_names, array[:self.n_fields]):
            setattr(state, name, value)


def message_buffer():
    return ctypes.create_string_buffer(MSG_LEN)


def raise_for(status, msg, time=None):
    """The exception of a C status (nothing for OK), with the C message."""
    if status == OK:
        return
    text = msg.value.decode("utf-8", "replace")
    if status == STEP_TOO_LONG:
        raise StepTooLongError(text, time=time)
    if status == OVERFLOW:
        raise OverflowError(text)
    raise ValueError(text)


def check(model, binding, p):
    """Run hemo_<model>_check on the dataclass ``p``: ValueError with its message."""
    msg = message_buffer()
    raise_for(getattr(lib(), f"hemo_{model}_check")(binding.params(p), msg, MSG_LEN), msg)


def double_array(values):
    """A C-contiguous float64 copy of ``values`` and a pointer to its data."""
    a = np.ascontiguousarray(values, dtype=np.float64)
    return a, a.ctypes.data_as(_PD)
