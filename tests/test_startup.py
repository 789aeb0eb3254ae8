"""Start-up: a command imports what it uses and nothing else, ``run`` loads OpenBLAS with one
thread, and a command still ends with a normal interpreter exit (hemo_fmu.cli.console).

Each test starts a fresh interpreter, the only place where "what a command imports" is
well defined; ``python -X importtime`` lists on stderr every module the real command line
imported, lazy imports inside functions included.  (No test here times anything:
benchmarks/startup.py measures the start-up time.)
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CCA = REPO / "scenarios" / "cca.toml"

# what `hemo-fmu run` of a TOML scenario never needs: the plots (only with --plot), the
# parameter studies' cluster, the FMU libraries, the co-simulation, the openBF YAML reader
NOT_FOR_RUN = ("matplotlib", "dask", "distributed", "fmpy", "pythonfmu", "hemo_fmu.plots",
               "hemo_fmu.study", "hemo_fmu.fmu", "hemo_fmu.cosim", "hemo_fmu.systems",
               "hemo_fmu.lumped", "hemo_fmu.openbf")


def _imported(*args, cwd):
    """Run ``python -X importtime -m hemo_fmu ARGS``; its exit code, stdout and the set of
    modules it imported."""
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "hemo_fmu", *args], cwd=str(cwd),
                          capture_output=True, text=True, timeout=600)
    modules = {line.rsplit("|", 1)[1].strip() for line in proc.stderr.splitlines()
               if line.startswith("import time:") and "|" in line}
    return proc.returncode, proc.stdout, modules


def _loaded(modules, name):
    return sorted(m for m in modules if m == name or m.startswith(name + "."))


def test_run_imports_nothing_for_plots_studies_fmus_or_openbf(tmp_path):
    code, out, modules = _imported("run", str(CCA), "--out", str(tmp_path / "r"), "--cycles", "1",
                                   "--quiet", cwd=tmp_path)
    assert code == 0, out
    assert (tmp_path / "r" / "probes.csv").is_file()
    assert "hemo_fmu.simulation" in modules and "hemo_fmu.core" in modules  # it ran the solver
    assert _loaded(modules, "numba") == []  # the solver is the C core: numba is not needed
    assert {name: _loaded(modules, name) for name in NOT_FOR_RUN if _loaded(modules, name)} == {}


def test_the_check_sees_an_import_made_inside_a_function(tmp_path):
    """--plot imports matplotlib inside results.write_results, at the very end of the run:
    the list the test above reads is complete up to the process's end."""
    code, out, modules = _imported("run", str(CCA), "--out", str(tmp_path / "r"), "--cycles", "1",
                                   "--quiet", "--plot", cwd=tmp_path)
    assert code == 0, out
    assert "matplotlib" in modules and "hemo_fmu.plots" in modules
    assert any((tmp_path / "r").glob("*.png"))


def _run_script(script, cwd):
    """Run a Python script in a fresh interpreter in ``cwd``; its completed process."""
    return subprocess.run([sys.executable, "-c", script], cwd=str(cwd), capture_output=True,
                          text=True, timeout=300)


def test_a_command_that_runs_no_solver_imports_no_numpy(tmp_path):
    code, out, modules = _imported("scenarios", cwd=tmp_path)
    assert code == 0 and "cca" in out
    assert _loaded(modules, "numpy") == []


def test_the_package_loads_its_api_on_first_use(tmp_path):
    script = ("import json, sys, hemo_fmu\n"
              "before = sorted(m for m in ('numpy', 'hemo_fmu.simulation') if m in sys.modules)\n"
              "from hemo_fmu import Simulation, load_model\n"
              "import hemo_fmu.simulation, hemo_fmu.load\n"
              "print(json.dumps([before, Simulation is hemo_fmu.simulation.Simulation,\n"
              "                  load_model is hemo_fmu.load.load_model, 'Simulation' in dir(hemo_fmu)]))\n"
              "hemo_fmu.no_such_name\n")
    proc = _run_script(script, tmp_path)
    assert json.loads(proc.stdout) == [[], True, True, True]
    assert "AttributeError: module 'hemo_fmu' has no attribute 'no_such_name'" in proc.stderr


def test_a_command_still_ends_with_a_normal_interpreter_exit(tmp_path):
    """console_main freezes the heap before the exit (no last full collection): the exit
    code, unflushed output, atexit handlers and a temporary directory left open (removed by
    its finalizer at exit) all still go as a normal exit has them."""
    left = tmp_path / "left.txt"
    script = ("import atexit, sys, tempfile\n"
              "from hemo_fmu.cli.console import console_main\n"
              "def main():\n"
              "    global keep\n"
              "    keep = tempfile.TemporaryDirectory()\n"
              f"    open({str(left)!r}, 'w').write(keep.name)\n"
              "    atexit.register(lambda: print('atexit ran'))\n"
              "    sys.stdout.write('not flushed; ')\n"
              "    return 3\n"
              "sys.exit(console_main(main))\n")
    proc = _run_script(script, tmp_path)
    assert proc.returncode == 3, proc.stderr
    assert proc.stdout == "not flushed; atexit ran\n"
    assert not Path(left.read_text()).exists()


def _env_after(script, tmp_path, **env):
    proc = subprocess.run([sys.executable, "-c", "import os, sys\n" + script +
                           "\nprint(os.environ.get('OPENBLAS_NUM_THREADS'))"],
                          cwd=str(tmp_path), capture_output=True, text=True, timeout=600,
                          env={k: v for k, v in {**os.environ, **env}.items() if v is not None})
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split()[-1]


def test_run_loads_openblas_with_one_thread_unless_told_otherwise(tmp_path):
    run = (f"from hemo_fmu.cli import main\n"
           f"assert main(['run', {str(CCA)!r}, '--out', {str(tmp_path / 'r')!r}, '--cycles', '1', '--quiet']) == 0")
    assert _env_after(run, tmp_path, OPENBLAS_NUM_THREADS=None) == "1"
    assert _env_after(run, tmp_path, OPENBLAS_NUM_THREADS="2") == "2"  # the user's choice stands
    # a process that loaded numpy before (a host, a test) has its BLAS already: left alone
    late = "import numpy\nfrom hemo_fmu.cli.commands import one_blas_thread\none_blas_thread()"
    assert _env_after(late, tmp_path, OPENBLAS_NUM_THREADS=None) == "None"
