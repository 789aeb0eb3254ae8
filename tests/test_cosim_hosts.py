"""The bundled systems' .ssp archives in three other masters, against `hemo-fmu cosim --algorithm jacobi`.

What each master does with SSP 1.0 (measured; fmus/README.md, "Running the systems in other
masters"):

* libcosim (libcosimpy) runs the archive as it is: it applies the first parameter binding of
  each component and starts from the bound start values: equal to our Jacobi run to ~1e-11
  mmHg from the first step (the bound is 1e-9 mmHg);
* Ecos (ecospy) applies the parameter sets of the one name given to its init (every component's
  set is named ``PARAMETER_SET``) and runs Jacobi: equal to ours to ~1e-11 mmHg; without a
  name it applies none, and the archive's FMUs start from their own (= the bound) values;
* fmpy's simulate_ssp applies none of the archive's bindings (the archive's FMUs carry the
  bound values as their own start values, so it needs no parameter set), and every connector
  starts at 0: its first step sees 0 on every connected input, then it runs Jacobi.  That is
  our master with ``start_inputs="zero"``: equal to it to ~1e-11 mmHg on every system.  The
  zero start moves no blood into or out of a system (the step-mean flows start at 0 either
  way); its transient decays, and once periodic fmpy's run is our designed Jacobi run to
  1e-6 mmHg (aortic bifurcation: in fmpy itself, 16 beats; the circle of Willis and the
  closed loop, whose transients decay over 16 and 75 beats, through our zero-start run).

Compared: the tree's inlet pressure (the aortic root) after every step.  Slow: about 2 minutes.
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

from hemo_fmu.units import MMHG  # noqa: E402  (Pa per mmHg: one constant for the package and its tests)
H = 1.0e-3
T = 0.8
SIGNAL = ("tree", "inlet.P")
# beats libcosim and Ecos run, and beats after which fmpy's zero-start transient is below
# 1e-6 mmHg (measured decay per beat after the first few: 0.52, 0.46, 0.89)
BEATS = {"heart_aortic_bifurcation": 2, "closed_loop": 2, "heart_circle_of_willis": 1}
PERIODIC_AFTER = {"heart_aortic_bifurcation": 16, "heart_circle_of_willis": 16, "closed_loop": 75}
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


def _ours(fmu_dir, work, name, beats, start_inputs="outputs"):
    """Our Jacobi run's inlet pressure after every step.  A shorter run is the first part of a
    longer one (same steps), so one run per system and start serves every length."""
    key = (name, start_inputs)
    if key not in _OURS or len(_OURS[key]) < beats * PER_BEAT:
        ssd = write_ssp(name, work / f"{name}_{start_inputs}_{beats}.ssd", fmu_dir=fmu_dir, cycles=beats,
                        algorithm="jacobi", start_inputs=start_inputs)
        _OURS[key] = np.asarray(run_cosim(ssd, None, progress=False)[".".join(SIGNAL)])[1:]
    return _OURS[key][:beats * PER_BEAT]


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


def _ecos(archive, n, parameter_set=PARAMETER_SET):
    tbb = Path(sys.prefix) / "lib" / "libtbb.so.12"  # pip's tbb, which ecospy's library links
    if tbb.is_file():
        ctypes.CDLL(str(tbb), mode=ctypes.RTLD_GLOBAL)
    from ecospy import EcosSimulation

    sim = EcosSimulation(ssp_path=str(archive), step_size=H)
    if parameter_set is None:
        sim.init()  # no set: every FMU runs with its own start values
    else:
        sim.init(parameter_set=parameter_set)
    out = np.zeros(n)
    try:
        for k in range(n):
            sim.step()
            out[k] = sim.get_real("::".join(SIGNAL))
    finally:
        sim.terminate()
    return out


def _fmpy(archive, n):
    """fmpy's simulate_ssp as a user calls it: the archive, a step and a stop time, nothing else.
    Its row at t holds the values after the step from t (our row at t + h)."""
    from fmpy.ssp.simulation import simulate_ssp

    r = simulate_ssp(str(archive), stop_time=(n - 0.5) * H, step_size=H)
    return np.asarray(r[".".join(SIGNAL)])


def _max_mmhg(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) / MMHG


def _beat_maxima(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).reshape(-1, PER_BEAT).max(axis=1) / MMHG


@pytest.mark.slow
@pytest.mark.parametrize("name", list(BEATS))
def test_libcosim_and_ecos_run_the_archive_as_our_jacobi(fmu_dir, work, name):
    beats = BEATS[name]
    n = beats * PER_BEAT
    ours = _ours(fmu_dir, work, name, beats)
    archive = _archive(fmu_dir, work, name, beats)
    lc, ec, ec_own = _libcosim(archive, n), _ecos(archive, n), _ecos(archive, n, parameter_set=None)
    print(f"\n{name}: max |dP| over {beats} beats: libcosim {_max_mmhg(lc, ours):.2e} mmHg, "
          f"Ecos {_max_mmhg(ec, ours):.2e} mmHg, Ecos without a parameter set {_max_mmhg(ec_own, ours):.2e} mmHg")
    assert _max_mmhg(lc, ours) < 1e-9
    assert _max_mmhg(ec, ours) < 1e-9
    assert _max_mmhg(ec_own, ours) < 1e-9  # the archive's FMUs start from the bound values
    assert np.max(ours) / MMHG > 60.0  # the heart ejects: a real pulse, not a flat line


@pytest.mark.slow
@pytest.mark.parametrize("name", list(BEATS))
def test_fmpy_simulate_ssp_is_our_jacobi_from_zero_inputs(fmu_dir, work, name):
    """One beat of the archive in fmpy (no parameter set passed) against our master with
    start_inputs="zero" (the bound is 1e-9 mmHg; measured ~1e-11), and against our designed
    run, from which fmpy's first beat differs visibly (its zero start)."""
    theirs = _fmpy(_archive(fmu_dir, work, name, 1), PER_BEAT)
    assert len(theirs) == PER_BEAT
    zero, designed = _ours(fmu_dir, work, name, 1, "zero"), _ours(fmu_dir, work, name, 1)
    print(f"\n{name}, beat 1: fmpy vs our zero-start Jacobi {_max_mmhg(theirs, zero):.1e} mmHg, "
          f"vs our designed Jacobi {_max_mmhg(theirs, designed):.1e} mmHg")
    assert _max_mmhg(theirs, zero) < 1e-9
    assert _max_mmhg(theirs, designed) > 1.0
    assert np.max(theirs) / MMHG > 60.0  # the Windkessels' bound values apply: a real pulse


@pytest.mark.slow
def test_fmpy_reaches_our_designed_jacobi_once_periodic(fmu_dir, work):
    """The aortic bifurcation in fmpy itself: its zero-start transient decays, and in beat 16
    it is our designed Jacobi run to 1e-6 mmHg."""
    name = "heart_aortic_bifurcation"
    beats = PERIODIC_AFTER[name]
    d = _beat_maxima(_fmpy(_archive(fmu_dir, work, name, beats), beats * PER_BEAT),
                     _ours(fmu_dir, work, name, beats))
    print(f"\n{name}: fmpy vs our Jacobi, max |dP| per beat [mmHg]: " + " ".join(f"{x:.1e}" for x in d))
    assert d[0] > 1.0 and d[-1] < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("name", ["heart_circle_of_willis", "closed_loop"])
def test_the_zero_start_transient_decays_to_the_designed_run(fmu_dir, work, name):
    """fmpy's start (our zero-start run, equal to fmpy above) against the designed run: the
    difference decays every beat and is below 1e-6 mmHg once periodic.  In the closed loop the
    zero start moves no blood in or out (the step-mean flows start at 0 either way), so the
    loop returns to the same periodic state, on its slow volume-redistribution time."""
    beats = PERIODIC_AFTER[name]
    d = _beat_maxima(_ours(fmu_dir, work, name, beats, "zero"), _ours(fmu_dir, work, name, beats))
    print(f"\n{name}: zero-start vs designed, max |dP| per beat [mmHg]: " + " ".join(f"{x:.1e}" for x in d))
    assert d[0] > 1.0 and d[-1] < 1e-6
    assert np.all(d[8:] < d[7:-1])  # decaying, beat after beat


def _container(fmu_dir, work, name, beats):
    """fmu-manipulation-toolbox's fmucontainer makes one FMU of the archive (its embedded
    FMUs, our native ones, stepped in its parallel mode: Jacobi); fmpy runs it.  Its first
    row is t = 0 (ours: after the first step)."""
    import shutil
    import subprocess

    import fmpy
    tool = shutil.which("fmucontainer") or str(Path(sys.executable).parent / "fmucontainer")
    archive = _archive(fmu_dir, work, name, beats)
    done = subprocess.run([tool, "-container", f"{archive.name}:{H}", "-fmu-directory", str(work)],
                          capture_output=True, text=True, cwd=work)
    container = work / f"{archive.stem}.fmu"
    assert container.is_file(), done.stdout[-2000:] + done.stderr[-2000:]
    n = beats * PER_BEAT
    r = fmpy.simulate_fmu(str(container), stop_time=n * H, output_interval=H,
                          output=[".".join(SIGNAL)])
    return np.asarray(r[".".join(SIGNAL)])[1:n + 1]


@pytest.mark.slow
@pytest.mark.parametrize("name", list(BEATS))
def test_fmucontainer_runs_the_archive_as_our_jacobi(fmu_dir, work, name):
    """Measured: equal to our Jacobi run to the bit on every system (the bound: 1e-9 mmHg).
    fmucontainer 2.0 still warns of a "Loop of links through the embedded FMU 'tree.fmu'":
    its initialisation order is a graph of FMUs (builder.initialization_order), not of
    variables, so it does not read the model descriptions' dependencies."""
    pytest.importorskip("fmu_manipulation_toolbox", reason="fmu-manipulation-toolbox (the test extra)")
    beats = 1
    got = _container(fmu_dir, work, name, beats)
    assert _max_mmhg(got, _ours(fmu_dir, work, name, beats)) <= 1e-9
