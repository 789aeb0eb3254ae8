"""A component whose step fails stops `hemo-fmu cosim`: exit code 1, the component, the time and
its log named, the results up to the failure kept and marked incomplete.

The system is heart -> one-vessel tree -> Windkessel (the FMUs of tests/support/fmus.py) with a
legal but absurd heart: E_max = 3e10 Pa/m^3 (225 mmHg/mL, 86 times the default) drives the
aortic root into supersonic flow in the first milliseconds (measured: at t = 9 ms; 2e10
still runs), so the tree FMU's step fails with fmi2Error after the first steps have run.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from hemo_fmu.cosim.ssp import (Component, Connection, Connector, MasterSettings, Parameter,
                                ParameterBinding, System, write_ssd)
from support.fmus import WK, fmus  # noqa: F401


def _system(fmus, folder, E_max=None):
    tree = [Connector("root.P_src", "input", "Real", "Pa"), Connector("root.R", "input", "Real", "Pa.s/m3"),
            Connector("root.open", "input", "Boolean"), Connector("root.Q", "output", "Real", "m3/s"),
            Connector("root.P", "output", "Real", "Pa"), Connector("outlet.P_src", "input", "Real", "Pa"),
            Connector("outlet.R", "input", "Real", "Pa.s/m3"), Connector("outlet.Q", "output", "Real", "m3/s"),
            Connector("mid.P", "output", "Real", "Pa")]
    heart = [Connector("aorta.P_src", "output", "Real", "Pa"), Connector("aorta.R", "output", "Real", "Pa.s/m3"),
             Connector("aorta.open", "output", "Boolean"), Connector("aorta.Q", "input", "Real", "m3/s"),
             Connector("aorta.P", "input", "Real", "Pa")]
    wk = [Connector("inlet.P_src", "output", "Real", "Pa"), Connector("inlet.R", "output", "Real", "Pa.s/m3"),
          Connector("inlet.Q", "input", "Real", "m3/s")]
    heart_params = [Parameter("E_max", "Real", E_max)] if E_max is not None else []
    links = [("heart", "aorta.P_src", "tree", "root.P_src"), ("heart", "aorta.R", "tree", "root.R"),
             ("heart", "aorta.open", "tree", "root.open"), ("tree", "root.Q", "heart", "aorta.Q"),
             ("tree", "root.P", "heart", "aorta.P"), ("wk", "inlet.P_src", "tree", "outlet.P_src"),
             ("wk", "inlet.R", "tree", "outlet.R"), ("tree", "outlet.Q", "wk", "inlet.Q")]
    rel = lambda p: os.path.relpath(p, folder)  # noqa: E731
    system = System(
        name="failing_heart",
        components=[Component("tree", rel(fmus["aorta_test"]), tree),
                    Component("heart", rel(fmus["heart"]), heart, [ParameterBinding(heart_params)]),
                    Component("wk", rel(fmus["windkessel"]), wk,
                              [ParameterBinding([Parameter(k, "Real", v) for k, v in WK.items()])])],
        connections=[Connection(*link) for link in links], stop_time=0.4,
        master=MasterSettings(step_size=1e-3, algorithm="jacobi"))
    return write_ssd(system, folder / "failing_heart.ssd")


def _cosim(ssd, out):
    return subprocess.run([sys.executable, "-m", "hemo_fmu", "cosim", str(ssd), "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=600)


def _table(out):
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    return header, np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)


def test_cosim_stops_at_a_failed_step_with_exit_1_and_keeps_the_results(fmus, tmp_path):
    out = tmp_path / "out"
    run = _cosim(_system(fmus, tmp_path, E_max=3.0e10), out)
    assert run.returncode == 1, run.stdout + run.stderr  # README: 1 = a run that failed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["status"] == "failed"
    error = summary["error"]
    assert error["component"] == "tree" and error["call"] == "fmi2DoStep"
    t_fail = error["time_s"]
    assert 0.003 < t_fail < 0.4
    reason = [line for line in error["fmu_log"] if line.startswith("[error] fmi2DoStep failed")]
    assert len(reason) == 1, error["fmu_log"]
    assert "'tree'" in reason[0] and f"t = {t_fail:.9g} s" in reason[0] and "supersonic" in reason[0]
    assert "'tree'" in run.stderr and "fmi2DoStep" in run.stderr and "status error" in run.stderr
    assert reason[0][len("[error] "):] in run.stderr  # the FMU's reason on the console
    assert reason[0][len("[error] "):] in (out / "fmu_logs" / "tree.log").read_text()
    # the results up to the failure: one row per completed step
    header, table = _table(out)
    n_done = int(round(t_fail / 1e-3))
    assert summary["steps"] == n_done and table.shape[0] == n_done + 1
    assert abs(table[-1, 0] - t_fail) < 1e-12 and np.all(np.isfinite(table))
    # the control: the default heart, everything else equal, completes (exit 0) ...
    ok = tmp_path / "ok"
    control = _cosim(_system(fmus, tmp_path), ok)
    assert control.returncode == 0, control.stdout + control.stderr
    assert json.loads((ok / "summary.json").read_text())["complete"] is True
    # ... and over the same steps the absurd heart's source pressure was the higher one
    _, reference = _table(ok)
    col = header.index("heart.aorta.P_src")
    assert np.max(table[1:, col]) > 10 * np.max(reference[1:n_done + 1, col])
