"""The master's algorithms on tiny FMUs, against the recursions they must reproduce exactly.

Two linear units make the harmonic oscillator x' = -w y, y' = w x (tests/support/linear_fmu.py):
each integrates its state exactly with its input held over the macro step h, so every
algorithm is a known recursion in (x_k, y_k):

* Jacobi:                x+ = x - wh y,           y+ = y + wh x
* Jacobi, zero start:    x1 = x0, y1 = y0 (both inputs 0 over the first step), then Jacobi
* Gauss-Seidel [x, y]:   x+ = x - wh y,           y+ = y + wh x+
* Gauss-Seidel [y, x]:   y+ = y + wh x,           x+ = x - wh y+
* Jacobi, extrapolated:  x+ = x - wh (3y - y-)/2, y+ = y + wh (3x - x-)/2   (from the 2nd step)
* iterated, hold "end":  x+ = x - wh y+,          y+ = y + wh x+           (implicit Euler)
* iterated, hold "mean": x+ = x - wh (y + y+)/2,  y+ = y + wh (x + x+)/2   (trapezoid)

Tolerances: 1e-12 for the explicit recursions (same floating-point operations), 1e-9 for the
iterated ones (converged to a relative 1e-12).
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hemo_fmu.cosim import (Connection, FMUFailure, Parameter, ParameterBinding, load_system,
                            run_cosim, write_ssd)
from support.linear_fmu import build_linear_fmu, oscillator_system

W = 2.0 * math.pi


@pytest.fixture(scope="session")
def linear_fmu(tmp_path_factory):
    return build_linear_fmu(tmp_path_factory.mktemp("cosim_fmus") / "linear.fmu")


def _run(linear_fmu, tmp_path, out=None, step=0.01, stop_time=1.0, **master):
    system = oscillator_system(linear_fmu, w=W, step=step, stop_time=stop_time, **master)
    path = write_ssd(system, tmp_path / "osc.ssd")
    return run_cosim(path, out, progress=False)


def _recursion(kind, h, n):
    x, y = np.empty(n + 1), np.empty(n + 1)
    x[0], y[0] = 1.0, 0.0
    wh = W * h
    for k in range(n):
        if kind == "jacobi" or (kind == "jacobi_zero" and k > 0):
            x[k + 1] = x[k] + h * (-W * y[k])
            y[k + 1] = y[k] + h * (W * x[k])
        elif kind == "jacobi_zero":  # the first step: every connected input is 0
            x[k + 1] = x[k] + h * (-W * 0.0)
            y[k + 1] = y[k] + h * (W * 0.0)
        elif kind == "gs_xy":
            x[k + 1] = x[k] + h * (-W * y[k])
            y[k + 1] = y[k] + h * (W * x[k + 1])
        elif kind == "gs_yx":
            y[k + 1] = y[k] + h * (W * x[k])
            x[k + 1] = x[k] + h * (-W * y[k + 1])
        elif kind == "extrapolated":
            uy = y[k] if k == 0 else 1.5 * y[k] - 0.5 * y[k - 1]
            ux = x[k] if k == 0 else 1.5 * x[k] - 0.5 * x[k - 1]
            x[k + 1] = x[k] + h * (-W * uy)
            y[k + 1] = y[k] + h * (W * ux)
        elif kind == "implicit":
            # [1, wh; -wh, 1] [x+, y+] = [x, y]
            d = 1.0 + wh * wh
            x[k + 1] = (x[k] - wh * y[k]) / d
            y[k + 1] = (y[k] + wh * x[k]) / d
        elif kind == "trapezoid":
            a = 0.5 * wh
            d = 1.0 + a * a
            rx, ry = x[k] - a * y[k], y[k] + a * x[k]
            x[k + 1] = (rx - a * ry) / d
            y[k + 1] = (ry + a * rx) / d
    return x, y


@pytest.mark.parametrize("kind,master,tol", [
    ("jacobi", dict(algorithm="jacobi"), 1e-12),
    ("jacobi_zero", dict(algorithm="jacobi", start_inputs="zero"), 1e-12),
    ("gs_xy", dict(algorithm="gauss-seidel", order=["x", "y"]), 1e-12),
    ("gs_yx", dict(algorithm="gauss-seidel", order=["y", "x"]), 1e-12),
    ("extrapolated", dict(algorithm="jacobi", extrapolation="linear"), 1e-12),
    ("implicit", dict(algorithm="jacobi", iterate=True, hold="end", tolerance=1e-12, max_iterations=60), 1e-9),
    ("trapezoid", dict(algorithm="jacobi", iterate=True, hold="mean", tolerance=1e-12, max_iterations=60), 1e-9),
])
def test_algorithm_is_its_recursion(kind, master, tol, linear_fmu, tmp_path):
    r = _run(linear_fmu, tmp_path, **master)
    x, y = _recursion(kind, 0.01, 100)
    assert np.allclose(r.t, np.arange(101) * 0.01, rtol=0, atol=1e-12)
    ex, ey = np.max(np.abs(r["x.x"] - x)), np.max(np.abs(r["y.x"] - y))
    assert max(ex, ey) < tol, f"{kind}: |x - recursion| = {ex:.3e}, |y - recursion| = {ey:.3e}"
    if master.get("iterate"):
        it = r.summary["iterations"]
        assert it["unconverged_steps"] == 0 and it["mean_passes_per_step"] > 2, it


def test_order_matters_and_orders_differ(linear_fmu, tmp_path):
    a = _run(linear_fmu, tmp_path, algorithm="gauss-seidel", order=["x", "y"])
    b = _run(linear_fmu, tmp_path, algorithm="gauss-seidel", order=["y", "x"])
    # the y sequences coincide (both are y+ = y + wh x with the same x), the x sequences do not
    assert np.max(np.abs(a["x.x"] - b["x.x"])) > 1e-2


def test_accuracy_orders(linear_fmu, tmp_path):
    """Against x = cos(w t): Jacobi is first order (halving h halves the error, ratio 1.9-2.1),
    linear extrapolation and the iterated trapezoid are second order (ratio 3.5-4.5)."""
    def err(h, **m):
        r = _run(linear_fmu, tmp_path, step=h, stop_time=0.5, **m)
        return float(np.max(np.abs(r["x.x"] - np.cos(W * r.t))))
    for master, lo, hi in ((dict(algorithm="jacobi"), 1.9, 2.1),
                           (dict(algorithm="jacobi", extrapolation="linear"), 3.5, 4.5),
                           (dict(algorithm="jacobi", iterate=True, tolerance=1e-12, max_iterations=60), 3.5, 4.5)):
        e1, e2 = err(0.005, **master), err(0.0025, **master)
        assert lo < e1 / e2 < hi, f"{master}: errors {e1:.3e} -> {e2:.3e}, ratio {e1 / e2:.2f}"


def test_rollback_restores_the_fmu_state(linear_fmu, tmp_path):
    """Every rejected pass is rolled back: the FMUs' own step counters equal the accepted steps."""
    system = oscillator_system(linear_fmu, w=W, step=0.01, stop_time=0.5, algorithm="jacobi", iterate=True,
                               tolerance=1e-12, max_iterations=60, record=["x.steps", "y.steps"])
    r = run_cosim(write_ssd(system, tmp_path / "osc.ssd"), None, progress=False)
    assert r.summary["iterations"]["passes"] > 3 * 50
    assert np.array_equal(r["x.steps"], np.arange(51)) and np.array_equal(r["y.steps"], np.arange(51))


def test_integer_and_boolean_exchange(linear_fmu, tmp_path):
    """A (constant x = x0) feeds B's enable from A.positive and B's k from A.steps; B integrates
    u = 1 (a bound input start) with rate k: x_B(n h) = h sum(k_j), k_j = j (Jacobi) or j + 1
    (Gauss-Seidel A then B); with x0 = -1, A.positive is false and B stays at 0."""
    def system(x0, algorithm):
        s = oscillator_system(linear_fmu, step=0.01, stop_time=0.2, algorithm=algorithm, order=["x", "y"])
        s.components[0].bindings = [ParameterBinding([Parameter("b", "Real", 0.0), Parameter("x0", "Real", x0)])]
        s.components[1].bindings = [ParameterBinding([Parameter("b", "Real", 1.0), Parameter("u", "Real", 1.0)])]
        s.connections = [Connection("x", "positive", "y", "enable"), Connection("x", "steps", "y", "k")]
        s.master.record = ["y.x"]
        return run_cosim(write_ssd(s, tmp_path / f"int_{x0}_{algorithm}.ssd"), None, progress=False)
    n = 20
    j = system(1.0, "jacobi")
    g = system(1.0, "gauss-seidel")
    assert abs(j["y.x"][-1] - 0.01 * n * (n - 1) / 2) < 1e-12
    assert abs(g["y.x"][-1] - 0.01 * n * (n + 1) / 2) < 1e-12
    assert np.array_equal(j["x.steps"], np.arange(n + 1)) and np.all(j["x.positive"] == 1)
    off = system(-1.0, "jacobi")
    assert np.all(off["y.x"] == 0.0) and np.all(off["x.positive"] == 0)


# mode 0: do_step logs and returns False (fmi2Discard); mode 1: do_step raises, which the
# FMU binary reports as fmi2Error with the exception's message in the log
@pytest.mark.parametrize("mode,status", [(0, "discard"), (1, "error")])
def test_fmu_failure_names_component_time_and_log_and_keeps_results(mode, status, linear_fmu, tmp_path):
    system = oscillator_system(linear_fmu, step=0.01, stop_time=1.0)
    system.components[1].bindings[0].parameters += [Parameter("fail_at", "Real", 0.5),
                                                    Parameter("fail_mode", "Integer", mode)]
    out = tmp_path / "out"
    with pytest.raises(FMUFailure) as info:
        run_cosim(write_ssd(system, tmp_path / "osc.ssd"), out, progress=False)
    e = info.value
    text = str(e)
    assert e.component == "y" and abs(e.time - 0.5) < 1e-12 and e.call == "fmi2DoStep"
    assert "'y'" in text and "t = 0.5 s" in text and f"status {status}" in text
    assert "forced failure at t = 0.5" in text, text  # the FMU's own message
    assert "forced failure" in (out / "fmu_logs" / "y.log").read_text()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["status"] == "failed"
    assert summary["error"]["component"] == "y" and abs(summary["error"]["time_s"] - 0.5) < 1e-12
    table = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
    assert table.shape == (51, 3) and abs(table[-1, 0] - 0.5) < 1e-12
    header = (out / "results.csv").read_text().splitlines()[0]
    assert header == "t,x.x,y.x"


def test_outputs_summary_and_progress(linear_fmu, tmp_path):
    calls = []
    system = oscillator_system(linear_fmu, step=0.01, stop_time=1.0, output_interval=0.05, period=0.5)
    r = run_cosim(write_ssd(system, tmp_path / "osc.ssd"), tmp_path / "out", plot=True,
                  progress=lambda done, total, _: calls.append((done, total)))
    assert r.data.shape == (21, 3) and calls[-1] == (100, 100)
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["complete"] and s["steps"] == 100 and abs(s["end_time_s"] - 1.0) < 1e-12
    assert 0.0 <= s["master_own_share"] <= s["master_share"] <= 1.0
    stats = s["signal_statistics"]["x.x"]
    assert stats["max"] <= 1.01 and stats["min"] < -0.9  # over the last half period window
    assert (tmp_path / "out" / "results.png").stat().st_size > 1000


def test_same_fmu_instances_are_independent(linear_fmu, tmp_path):
    """Both oscillator units are instances of one FMU file; a third, unconnected instance with
    its own parameters does not disturb them."""
    s = oscillator_system(linear_fmu, step=0.01, stop_time=0.3, algorithm="jacobi")
    third = oscillator_system(linear_fmu).components[0]
    third.name = "z"
    third.bindings = [ParameterBinding([Parameter("b", "Real", 3.0), Parameter("u", "Real", 1.0)])]
    s.components.append(third)
    s.master.record = ["z.x"]
    r = run_cosim(write_ssd(s, tmp_path / "three.ssd"), None, progress=False)
    x, _ = _recursion("jacobi", 0.01, 30)
    assert np.max(np.abs(r["x.x"] - x)) < 1e-12
    assert abs(r["z.x"][-1] - 0.9) < 1e-12
    assert load_system(tmp_path / "three.ssd").order == ["x", "y", "z"]
