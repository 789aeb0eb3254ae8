"""The bundled systems' .ssp archives in three other masters, against `hemo-fmu cosim --algorithm jacobi`.

What each master does with SSP 1.0 (measured; fmus/README.md, "Running the systems in other
masters"):

* libcosim (libcosimpy) runs the archive as it is: it applies the first parameter binding of
  each component and starts from the bound start values: equal to our Jacobi run to ~1e-11
  mmHg from the first step (the bound is 1e-6 mmHg);
* Ecos (ecospy) applies the parameter sets of the one name given to its init (every component's
  set is named ``PARAMETER_SET``) and runs Jacobi: equal to ours to ~1e-11 mmHg;
* fmpy's simulate_ssp ignores the archive's bindings (it applies a parameter set its caller
  passes: the archive's .ssv) and starts every connection at 0, so its first step differs;
  that start transient decays, and once it has, the runs agree (aortic bifurcation, 16 beats:
  below 1e-6 mmHg); the closed loop forgets it only on its slow volume-redistribution time
  and the 13-unit system costs 19 s a beat in fmpy, so there the decay is what is checked.

Compared: the tree's inlet pressure (the aortic root) after every step.  Slow: about 5 minutes.
"""
from __future__ import annotations

import ctypes
import sys
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu.cosim import run_cosim
from hemo_fmu.systems.bundled import (BUNDLED_SYSTEMS, PARAMETER_SET, build_fmus, bundled_system,
                                    write_ssp, write_ssp_archive)

MMHG = 133.322387415
H = 1.0e-3
T = 0.8
SIGNAL = ("tree", "inlet.P")
# beats each master runs: (libcosim and Ecos, fmpy).  fmpy needs 16 beats on the aortic
# bifurcation for its start transient to fall below 1e-6 mmHg; in the closed loop it decays
# on the loop's slow volume-redistribution time (3e-4 mmHg after 18 beats), and the 13-unit
# system takes 19 s a beat: there fmpy runs 8 beats / 1 beat and the decay is checked
BEATS = {"heart_aortic_bifurcation": (2, 16), "closed_loop": (2, 8), "heart_circle_of_willis": (1, 1)}
PER_BEAT = int(round(T / H))


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("host_fmus")
    for name in BUNDLED_SYSTEMS:
        build_fmus(bundled_system(name), folder)
    return folder


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("host_systems")


_OURS = {}


def _ours(fmu_dir, work, name, beats):
    """Our Jacobi run's inlet pressure after every step (cached per system and length)."""
    if (name, beats) not in _OURS:
        ssd = write_ssp(name, work / f"{name}_{beats}.ssd", fmu_dir=fmu_dir, cycles=beats, algorithm="jacobi")
        _OURS[(name, beats)] = np.asarray(run_cosim(ssd, None, progress=False)[".".join(SIGNAL)])[1:]
    return _OURS[(name, beats)]


def _archive(fmu_dir, work, name, beats):
    return write_ssp_archive(name, work / f"{name}_{beats}.ssp", fmu_dir=fmu_dir, cycles=beats,
                             algorithm="jacobi")


def _libcosim(archive, n):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(archive))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    i = ex.slave_index_from_instance_name(SIGNAL[0])
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(i)}[SIGNAL[1]]
    out = np.zeros(n)
    for k in range(n):
        assert ex.step(), f"libcosim failed at step {k}"
        out[k] = obs.last_real_values(i, [vr])[0]
    return out


def _ecos(archive, n):
    tbb = Path(sys.prefix) / "lib" / "libtbb.so.12"  # pip's tbb, which ecospy's library links
    if tbb.is_file():
        ctypes.CDLL(str(tbb), mode=ctypes.RTLD_GLOBAL)
    from ecospy import EcosSimulation

    sim = EcosSimulation(ssp_path=str(archive), step_size=H)
    sim.init(parameter_set=PARAMETER_SET)
    out = np.zeros(n)
    try:
        for k in range(n):
            sim.step()
            out[k] = sim.get_real("::".join(SIGNAL))
    finally:
        sim.terminate()
    return out


def _fmpy(archive, name, n):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv

    params = read_ssv(str(archive), resource=f"resources/{name}.ssv")
    r = simulate_ssp(str(archive), stop_time=(n - 0.5) * H, step_size=H, parameter_set=params)
    return r


def _max_mmhg(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) / MMHG


@pytest.mark.slow
@pytest.mark.parametrize("name", list(BEATS))
def test_libcosim_and_ecos_run_the_archive_as_our_jacobi(fmu_dir, work, name):
    beats = BEATS[name][0]
    n = beats * PER_BEAT
    ours = _ours(fmu_dir, work, name, beats)
    archive = _archive(fmu_dir, work, name, beats)
    lc, ec = _libcosim(archive, n), _ecos(archive, n)
    print(f"\n{name}: max |dP| over {beats} beats: libcosim {_max_mmhg(lc, ours):.2e} mmHg, "
          f"Ecos {_max_mmhg(ec, ours):.2e} mmHg")
    assert _max_mmhg(lc, ours) < 1e-6
    assert _max_mmhg(ec, ours) < 1e-6
    assert np.max(ours) / MMHG > 60.0  # the heart ejects: a real pulse, not a flat line


def _fmpy_beat_maxima(fmu_dir, work, name, beats):
    """fmpy's run of the archive against ours: max |dP| [mmHg] in each beat."""
    n = beats * PER_BEAT
    ours = _ours(fmu_dir, work, name, beats)
    theirs = np.asarray(_fmpy(_archive(fmu_dir, work, name, beats), name, n)[".".join(SIGNAL)])
    assert len(theirs) == n
    d = np.abs(theirs - ours).reshape(beats, PER_BEAT).max(axis=1) / MMHG
    print(f"\n{name}: fmpy vs our Jacobi, max |dP| per beat [mmHg]: "
          + " ".join(f"{x:.1e}" for x in d))
    return d



@pytest.mark.slow
def test_fmpy_agrees_once_its_zero_start_has_decayed(fmu_dir, work):
    name = "heart_aortic_bifurcation"
    d = _fmpy_beat_maxima(fmu_dir, work, name, BEATS[name][1])
    assert d[0] > 1.0  # fmpy's zero start is visible in the first beat ...
    assert d[-1] < 1e-6  # ... and gone once periodic


@pytest.mark.slow
def test_fmpy_start_transient_decays_in_the_closed_loop(fmu_dir, work):
    name = "closed_loop"
    d = _fmpy_beat_maxima(fmu_dir, work, name, BEATS[name][1])
    assert d[0] > 1.0 and d[-1] < 1e-2 and d[-1] < 0.5 * d[3] and d[-1] < 1e-4 * d[0]


@pytest.mark.slow
def test_fmpy_applies_the_parameters_of_the_archive_ssv(fmu_dir, work):
    """The 13-unit system in fmpy for one beat: every Windkessel runs with its bound values (its
    capacitor starts at the bound P_C0, not at the FMU's default 0), and fmpy's start transient
    is already shrinking over the beat."""
    name = "heart_circle_of_willis"
    archive = _archive(fmu_dir, work, name, 1)
    r = _fmpy(archive, name, PER_BEAT)
    from fmpy.ssp.ssd import read_ssv

    bound = {p.name: float(p.value) for p in read_ssv(str(archive), resource=f"resources/{name}.ssv").parameters
             if p.type == "Real"}
    wks = sorted({c.split(".")[0] for c in r.dtype.names if c.startswith("wk_")})
    assert len(wks) == 11
    for wk in wks:
        assert abs(r[f"{wk}.P_C"][0] - bound[f"{wk}.P_C0"]) < 0.01 * bound[f"{wk}.P_C0"], wk
    ours = _ours(fmu_dir, work, name, 1)
    d = np.abs(np.asarray(r[".".join(SIGNAL)]) - ours) / MMHG
    assert d[-100:].max() < 0.1 * d.max()
