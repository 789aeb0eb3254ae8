"""The compiled solver core (native/core, C) as the Python package calls it, through ctypes.

ctypes, not a compiled Python extension: the library has no Python C-API in it, so the
one binary serves this package, the pythonfmu FMUs and the native FMUs alike, on any
CPython version without a rebuild, and ctypes comes with Python (cffi would be one more
dependency for the same few calls).  The price, about 2 us of argument conversion per
call, is paid once per ``advance`` call, not per step.

``CoreSimulation`` keeps the C simulation of one set of arrays: the core holds pointers
to the caller's numpy arrays (the layout and the state of ``Simulation``), so they must
stay alive and in place (C order, float64 / int64) for as long as it does; it is made
anew when any of them is another object (a changed thread partition, a new layout).
"""
from __future__ import annotations

import ctypes
import sys
from pathlib import Path

import numpy as np

from .errors import HemoError

ABI = 9  # native/core/hemo_core.h: HEMO_CORE_ABI

_SUFFIX = {"win32": ".dll", "darwin": ".dylib"}.get(sys.platform, ".so")
_PREFIX = "" if sys.platform == "win32" else "lib"
# setup.py builds both: this machine's (its vector units) and any processor's (for FMUs)
LIBRARY = Path(__file__).resolve().parent / f"{_PREFIX}hemo_core{_SUFFIX}"
PORTABLE_LIBRARY = LIBRARY.with_name(f"{_PREFIX}hemo_core_portable{_SUFFIX}")

_I64, _F64 = ctypes.c_int64, ctypes.c_double
_PD, _PI = ctypes.POINTER(_F64), ctypes.POINTER(_I64)

# (field, kind): the members of hemo_arrays in native/core/hemo_core.h, in order
_SIZES = ("n_cells", "n_faces", "n_ends", "n_vessels", "n_nodes", "n_tasks", "n_waveforms",
          "n_probes", "n_field_cells", "n_groups")
_POINTERS = (
    ("A", _PD), ("Q", _PD), ("UbA", _PD), ("UbQ", _PD), ("PhiA_prev", _PD), ("PhiQ_prev", _PD),
    ("clock", _PD), ("vol", _PD), ("pstate", _PD),
    ("cp", _PD), ("fp", _PD), ("vstart", _PI), ("vn", _PI),
    ("groups", _PI), ("task_groups", _PI),
    ("ep", _PD), ("ekind", _PI), ("node_ptr", _PI), ("node_end", _PI), ("task_ptr", _PI),
    ("task_end", _PI), ("task_node", _PI),
    ("wf_kind", _PI), ("wf_ptr", _PI), ("wf_t", _PD), ("wf_v", _PD), ("wf_par", _PD),
    ("probe_cells", _PI), ("probe_weights", _PD), ("probe_par", _PD), ("field_cells", _PI),
)


class HemoArrays(ctypes.Structure):
    _fields_ = [(name, _I64) for name in _SIZES] + list(_POINTERS)


class CoreUnavailable(HemoError):
    """The compiled core is missing or does not match this package."""


_lib = None


def library():
    """The loaded core (loaded once per process); CoreUnavailable says how to get it."""
    global _lib
    if _lib is not None:
        return _lib
    path = _find_library()
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        raise CoreUnavailable(f"{path}: cannot be loaded ({exc}). Fix: reinstall hemo-fmu "
                              "(pip install --force-reinstall .)") from None
    lib.hemo_core_abi.restype = ctypes.c_int
    if lib.hemo_core_abi() != ABI:
        raise CoreUnavailable(f"{path}: core ABI {lib.hemo_core_abi()}, this package needs "
                              f"{ABI}. Fix: reinstall hemo-fmu (pip install --force-reinstall .)")
    lib.hemo_create.restype = ctypes.c_void_p
    lib.hemo_create.argtypes = [ctypes.POINTER(HemoArrays)]
    lib.hemo_free.restype = None
    lib.hemo_free.argtypes = [ctypes.c_void_p]
    lib.hemo_threads.restype = ctypes.c_int
    lib.hemo_threads.argtypes = [ctypes.c_void_p]
    lib.hemo_advance.restype = ctypes.c_int
    lib.hemo_advance.argtypes = [ctypes.c_void_p, _F64, _F64, _F64, _I64, _I64, _F64, _F64,
                                 ctypes.c_int, _PD, _PD, _PD, _I64, _PI, _PD]
    lib.hemo_relaxed_capacitor_pressure.restype = _F64
    lib.hemo_relaxed_capacitor_pressure.argtypes = [_F64] * 6
    for name, n_args in _FORMULAS.items():
        fn = getattr(lib, f"hemo_{name}")
        fn.restype = _F64
        fn.argtypes = [_F64] * n_args
    lib.hemo_waveform_value.restype = _F64
    lib.hemo_waveform_value.argtypes = [_PI, _PI, _PD, _PD, _PD, _I64, _F64]
    lib.hemo_faces_health.restype = _F64
    lib.hemo_faces_health.argtypes = [_I64, _I64, _PD, _PD]
    lib.hemo_vessel_volume.restype = _F64
    lib.hemo_vessel_volume.argtypes = [_I64, _PD, _PD]
    lib.hemo_openbf_viscous_step.restype = None
    lib.hemo_openbf_viscous_step.argtypes = [_I64, _PD, _F64, _F64, _PD, _PD]
    _setup_layout(lib)
    _lib = lib
    return lib


def _find_library() -> Path:
    """The library beside this module or, in an FMU's copy of the package imported from
    another FMU's folder (which its host may have deleted since), in any folder the package
    now spans (its ``__path__``: the FMU's own copy, see hemo_fmu.fmu.build)."""
    package = sys.modules.get(__package__)
    folders = [LIBRARY.parent] + [Path(p) for p in getattr(package, "__path__", [])]
    for folder in folders:
        if (folder / LIBRARY.name).is_file():
            return folder / LIBRARY.name
    raise CoreUnavailable(
        f"{LIBRARY}: hemo-fmu's compiled solver core is missing. Fix: reinstall hemo-fmu "
        "from its source with a C compiler present (pip install .), which builds it")


def _pointer(array, ctype, name):
    """A pointer to the data of ``array``, which the core reads or writes in place."""
    dtype = np.float64 if ctype is _PD else np.int64
    if not (isinstance(array, np.ndarray) and array.dtype == dtype and array.flags.c_contiguous):
        raise TypeError(f"core array {name}: needs a C-ordered {np.dtype(dtype).name} array, "
                        f"got {getattr(array, 'dtype', type(array))}")
    return array.ctypes.data_as(ctype)


class CoreSimulation:
    """The core's simulation over a fixed set of numpy arrays (the names of HemoArrays)."""

    def __init__(self, arrays: dict, sizes: dict):
        self._lib = library()
        self.arrays = arrays  # kept alive: the core points into them
        fields = {name: sizes[name] for name in _SIZES}
        for name, ctype in _POINTERS:
            fields[name] = _pointer(arrays[name], ctype, name)
        self._struct = HemoArrays(**fields)
        self._handle = self._lib.hemo_create(ctypes.byref(self._struct))
        if not self._handle:
            raise MemoryError("the solver core could not allocate its scratch arrays")
        self._residual = _F64(0.0)

    def matches(self, arrays: dict) -> bool:
        """Are these the very arrays this simulation points into?"""
        return all(arrays[k] is v for k, v in self.arrays.items())

    def advance(self, t_end, sample_t0, sample_dt, n_samples, max_steps, cfl, rho, integrator,
                samples, field_A, field_Q, info) -> int:
        """hemo_advance (native/core/hemo_core.h); the status code."""
        return self._lib.hemo_advance(
            self._handle, t_end, sample_t0, sample_dt, n_samples, max_steps, cfl, rho,
            integrator, _pointer(samples, _PD, "samples"), _pointer(field_A, _PD, "field_A"),
            _pointer(field_Q, _PD, "field_Q"), field_A.shape[0], _pointer(info, _PI, "info"),
            ctypes.byref(self._residual))

    @property
    def newton_residual(self) -> float:
        """The last failed Newton solve's residual."""
        return self._residual.value

    @property
    def threads(self) -> int:
        return self._lib.hemo_threads(self._handle)

    def close(self):
        if self._handle:
            self._lib.hemo_free(self._handle)
            self._handle = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 (interpreter shutdown: the library may be gone)
            pass


def relaxed_capacitor_pressure(p_c, q_in, h, R2, C, p_out) -> float:
    """The core's exact Windkessel capacitor update (hemo_relaxed_capacitor_pressure)."""
    return library().hemo_relaxed_capacitor_pressure(p_c, q_in, h, R2, C, p_out)


# ---------------------------------------------------------------- the pointwise formulas
# The core's own functions (native/core/formulas.c), so that Python callers and tests use
# the one implementation the time loop runs.
_FORMULAS = {
    "viscous_pressure": 4, "pressure": 5, "area_from_pressure": 5, "wave_speed": 4, "area_from_invariants": 5,
    "pressure_flux": 4, "outward_flow": 4, "area_for_outward_flow": 5,
    "area_for_thevenin": 9,
}


def _formula(name):
    def call(*args):
        fn = getattr(library(), f"hemo_{name}")
        return fn(*map(float, args))
    call.__name__ = name
    call.__doc__ = f"hemo_{name} of the core (native/core/hemo_core.h)."
    return call


pressure = _formula("pressure")
viscous_pressure = _formula("viscous_pressure")
area_from_pressure = _formula("area_from_pressure")
wave_speed = _formula("wave_speed")
area_from_invariants = _formula("area_from_invariants")
pressure_flux = _formula("pressure_flux")
outward_flow = _formula("outward_flow")
area_for_outward_flow = _formula("area_for_outward_flow")
area_for_thevenin = _formula("area_for_thevenin")


def waveform_value(layout, w, t) -> float:
    """Waveform w of a layout (network.build_layout) at time t, as the core reads it."""
    arrays = [layout.wf_kind, layout.wf_ptr, layout.wf_t, layout.wf_v, layout.wf_par]
    ptrs = [_pointer(a, _PI if a.dtype == np.int64 else _PD, "waveform") for a in arrays]
    return library().hemo_waveform_value(*ptrs, int(w), float(t))


def faces_health(f0, n, lam, sub) -> float:
    """A vessel's face health (faces f0+1 .. f0+n-1 of lam, sub): its largest spectral radius,
    or -1 when a face is NaN, collapsed or supersonic."""
    return library().hemo_faces_health(int(f0), int(n), _pointer(lam, _PD, "lam"),
                                       _pointer(sub, _PD, "sub"))


def vessel_volume(A, dz) -> float:
    """The blood in the vessels [m^3], sum of A dz over the cells (hemo_vessel_volume: the
    native tree FMU computes its V_vessels with the same function)."""
    A = np.ascontiguousarray(A, dtype=np.float64)
    dz = np.ascontiguousarray(dz, dtype=np.float64)
    return library().hemo_vessel_volume(A.shape[0], _pointer(A, _PD, "A"), _pointer(dz, _PD, "dz"))


def openbf_viscous_step(Cv, dt, dz, Q) -> np.ndarray:
    """openBF's viscous operator over one vessel's cells (hemo_openbf_viscous_step): Q after
    one step of dt, for the cells' C_v [m^2/s] and cell length dz [m]."""
    Cv = np.ascontiguousarray(Cv, dtype=np.float64)
    out = np.array(Q, dtype=np.float64)
    scratch = np.zeros(2 * out.shape[0])
    library().hemo_openbf_viscous_step(out.shape[0], _pointer(Cv, _PD, "Cv"), float(dt),
                                       float(dz), _pointer(out, _PD, "Q"),
                                       _pointer(scratch, _PD, "scratch"))
    return out


# ---------------------------------------------------------------- the layout fill
# native/core/hemo_layout.h: a network's derived rows from its primary description
# (network.PrimaryLayout) and the parameters rho, mu, beta scales, Gamma values, area ratios.
_PRIMARY_SIZES = ("n_vessels", "n_cells", "n_stenoses", "n_probes")
_PRIMARY_POINTERS = (
    ("vstart", _PI), ("vn", _PI), ("law", _PI), ("tapered", _PI), ("visc_term", _PI),
    ("p0", _PD), ("k1", _PD), ("k2", _PD), ("k3", _PD), ("p_collapse", _PD), ("profile", _PD),
    ("dz", _PD), ("gamma_mid", _PD),
    ("cell_A0", _PD), ("cell_beta", _PD), ("cell_Gamma", _PD), ("cell_A0_15", _PD),
    ("face_A0", _PD), ("face_beta", _PD), ("face_Gamma", _PD), ("face_A0_15", _PD),
    ("sten_end", _PI), ("sten_A0", _PD), ("sten_length", _PD), ("sten_Kv", _PD), ("sten_Kt", _PD),
    ("sten_Ku", _PD),
    ("probe_vessel", _PI), ("probe_A0", _PD), ("probe_beta", _PD), ("probe_Gamma", _PD),
)
#: the arrays of hemo_primary, by name (what network.PrimaryLayout.fill_arrays gives)
PRIMARY_FIELDS = tuple(name for name, _ in _PRIMARY_POINTERS)
_MSG_LEN = 512


class HemoPrimary(ctypes.Structure):
    _fields_ = [(name, _I64) for name in _PRIMARY_SIZES] + list(_PRIMARY_POINTERS)


class HemoLayoutParams(ctypes.Structure):
    _fields_ = [("rho", _F64), ("mu", _F64), ("beta_scale", _PD), ("Gamma", _PD),
                ("area_ratio", _PD)]


class LayoutInvalid(ValueError):
    """The layout fill refused its inputs; the message is the core's one line."""


def _setup_layout(lib):
    """The layout functions' signatures."""
    c_char_p, size_t = ctypes.c_char_p, ctypes.c_size_t
    pp, pl = ctypes.POINTER(HemoPrimary), ctypes.POINTER(HemoLayoutParams)
    lib.hemo_layout_fill.restype = ctypes.c_int
    lib.hemo_layout_fill.argtypes = [pp, pl, _PD, _PD, _PD, _PD, _PD, c_char_p, size_t]
    lib.hemo_layout_probe_rows.restype = ctypes.c_int
    lib.hemo_layout_probe_rows.argtypes = [pp, pl, _I64, _PI, _PD, _PD, _PD, _PD, c_char_p, size_t]
    lib.hemo_law_parameters.restype = ctypes.c_int
    lib.hemo_law_parameters.argtypes = [_I64, _I64, _PD, _PD] + [_F64] * 6 + [_PD] * 4 + [c_char_p, size_t]
    lib.hemo_olufsen_stiffness.restype = _F64
    lib.hemo_olufsen_stiffness.argtypes = [_F64] * 4
    lib.hemo_friction_coefficient.restype = _F64
    lib.hemo_friction_coefficient.argtypes = [_F64] * 3
    lib.hemo_young_tsai_coefficients.restype = None
    lib.hemo_young_tsai_coefficients.argtypes = [_F64] * 7 + [_PD, _PD]
    lib.hemo_young_tsai_inertance.restype = _F64
    lib.hemo_young_tsai_inertance.argtypes = [_F64] * 4


def _null(ctype):
    return ctypes.cast(None, ctype)


def _opt_pointer(array, ctype, name):
    """A pointer to a non-empty array, NULL for an empty one (a count of 0)."""
    return _null(ctype) if array.size == 0 else _pointer(array, ctype, name)


def _primary_struct(primary: dict):
    """(HemoPrimary over the arrays of ``primary``, the arrays kept alive)."""
    kept = {}
    fields = {"n_vessels": primary["vn"].shape[0], "n_cells": primary["cell_A0"].shape[0],
              "n_stenoses": primary["sten_end"].shape[0],
              "n_probes": primary["probe_vessel"].shape[0]}
    for name, ctype in _PRIMARY_POINTERS:
        kept[name] = primary[name]
        fields[name] = _opt_pointer(primary[name], ctype, name)
    return HemoPrimary(**fields), kept


def _params_struct(rho, mu, beta_scale, Gamma, area_ratio):
    arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in (beta_scale, Gamma, area_ratio)]
    ptrs = [_opt_pointer(a, _PD, n) for a, n in zip(arrays, ("beta_scale", "Gamma", "area_ratio"))]
    return HemoLayoutParams(float(rho), float(mu), *ptrs), arrays


def _check(status, msg):
    if status != 0:
        raise LayoutInvalid(msg.value.decode("utf-8", "replace"))


def layout_fill(primary: dict, params: dict, cp, fp, ep, probe_par, end_visc):
    """hemo_layout_fill into the arrays cp, fp, ep, probe_par, end_visc (in place; see
    native/core/hemo_layout.h).  ``params``: rho, mu, beta_scale, Gamma, area_ratio.
    LayoutInvalid carries the core's message."""
    lib = library()
    p, kept = _primary_struct(primary)
    par, kept_par = _params_struct(**params)
    msg = ctypes.create_string_buffer(_MSG_LEN)
    status = lib.hemo_layout_fill(
        ctypes.byref(p), ctypes.byref(par), _pointer(cp, _PD, "cp"), _pointer(fp, _PD, "fp"),
        _pointer(ep, _PD, "ep"), _opt_pointer(probe_par, _PD, "probe_par"),
        _pointer(end_visc, _PD, "end_visc"), msg, _MSG_LEN)
    del kept, kept_par
    _check(status, msg)


def layout_probe_rows(primary: dict, params: dict, vessel, A0, beta, Gamma):
    """hemo_layout_probe_rows: the probe rows [n, N_PROBE_PAR] of the points (vessel, A0,
    beta before its scale, Gamma) of a primary description's vessels."""
    lib = library()
    p, kept = _primary_struct(primary)
    par, kept_par = _params_struct(**params)
    vessel = np.ascontiguousarray(vessel, dtype=np.int64)
    pts = [np.ascontiguousarray(a, dtype=np.float64) for a in (A0, beta, Gamma)]
    from .rows import N_PROBE_PAR
    out = np.zeros((vessel.shape[0], N_PROBE_PAR))
    msg = ctypes.create_string_buffer(_MSG_LEN)
    status = lib.hemo_layout_probe_rows(
        ctypes.byref(p), ctypes.byref(par), vessel.shape[0], _opt_pointer(vessel, _PI, "vessel"),
        *[_opt_pointer(a, _PD, "point") for a in pts], _opt_pointer(out, _PD, "probe_par"),
        msg, _MSG_LEN)
    del kept, kept_par
    _check(status, msg)
    return out


def law_parameters(law_code, A0, beta, rho, p0, k1, k2, k3, p_collapse):
    """hemo_law_parameters over flat float64 arrays A0, beta: (m, G, A0^m, c0)."""
    lib = library()
    A0 = np.ascontiguousarray(A0, dtype=np.float64)
    beta = np.ascontiguousarray(beta, dtype=np.float64)
    out = [np.empty(A0.shape[0]) for _ in range(4)]
    msg = ctypes.create_string_buffer(_MSG_LEN)
    status = lib.hemo_law_parameters(
        int(law_code), A0.shape[0], _opt_pointer(A0, _PD, "A0"), _opt_pointer(beta, _PD, "beta"),
        float(rho), float(p0), float(k1), float(k2), float(k3), float(p_collapse),
        *[_opt_pointer(a, _PD, "out") for a in out], msg, _MSG_LEN)
    _check(status, msg)
    return tuple(out)


def olufsen_stiffness(r0, k1, k2, k3) -> float:
    """hemo_olufsen_stiffness: Eh/r0 [Pa] of a lumen radius r0 [m]."""
    return library().hemo_olufsen_stiffness(float(r0), float(k1), float(k2), float(k3))


def friction_coefficient(gamma, mu, rho) -> float:
    """hemo_friction_coefficient: K_R [m^2/s]."""
    return library().hemo_friction_coefficient(float(gamma), float(mu), float(rho))


def young_tsai_coefficients(A0, A_s, length, mu, rho, Kv, Kt):
    """hemo_young_tsai_coefficients: (R_v, R_t); Kv None or NaN: Young-Tsai's default."""
    Rv, Rt = _F64(), _F64()
    library().hemo_young_tsai_coefficients(
        float(A0), float(A_s), float(length), float(mu), float(rho),
        float("nan") if Kv is None else float(Kv), float(Kt), ctypes.byref(Rv), ctypes.byref(Rt))
    return Rv.value, Rt.value


def young_tsai_inertance(A0, length, rho, Ku) -> float:
    """hemo_young_tsai_inertance: L [Pa s^2 m^-3]."""
    return library().hemo_young_tsai_inertance(float(A0), float(length),
                                                              float(rho), float(Ku))
