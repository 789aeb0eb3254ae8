"""Simulation.advance finds the compiled time loop once, not on every call.

numba's dispatcher matches a call's argument types through a table keyed by a fingerprint of
each argument, and a named tuple's fingerprint does not name its class: when another named
tuple of the same arrays was typed first in the process (an FMU's private copy of the kernel,
next to the installed one, in ``hemo-fmu cosim`` or a user's fmpy script), the kernel's tuples
get its type codes, no compiled loop matches, and every call types its ~60 arrays in Python
(measured: 1.3 ms a call, 30 times the solver's work in a 1 ms FMU step).  advance calls the
loop's entry point instead (kernel.entry_point, a table keyed by numba's C fingerprints and
the argument classes), so the Python typing runs once per process and argument types: counted
here, in a fresh process where such a twin is typed first.
"""
from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path
import pytest


@pytest.fixture(autouse=True)
def _numba_core(monkeypatch):
    """These tests guard the numba kernel, the reference the C core replaced (subprocesses
    inherit the setting)."""
    monkeypatch.setenv("HEMO_FMU_CORE", "numba")


CCA = Path(__file__).resolve().parents[1] / "scenarios" / "cca.toml"

_RUN = textwrap.dedent("""
    import sys
    from collections import namedtuple
    import numba
    from numba.core.dispatcher import Dispatcher
    from hemo_fmu import Simulation, load_scenario
    from hemo_fmu import kernel as K

    sim = Simulation(load_scenario(sys.argv[1]))
    # twins of the kernel's tuples (another copy's classes), typed before the kernel's
    twins = {name: namedtuple(name, cls._fields) for name, cls in
             (("State", K.State), ("Geometry", K.Geometry), ("Network", K.Network))}
    lay = sim.layout
    state = twins["State"](*(getattr(sim, k) for k in K.State._fields))
    geom = twins["Geometry"](lay.cp, lay.fp, lay.vstart, lay.vn, sim._groups, sim._task_groups)
    net = twins["Network"](lay.ep, lay.ekind, lay.node_ptr, lay.node_end, lay.task_ptr,
                           lay.task_end, lay.task_node)
    numba.njit(lambda s, g, n: s.A[0] + g.cp[0, 0] + n.ep[0, 0])(state, geom, net)

    typed = []
    typeof_pyval = Dispatcher.typeof_pyval
    Dispatcher.typeof_pyval = lambda self, val: typed.append(val) or typeof_pyval(self, val)
    sim.advance(1e-3)
    first = len(typed)
    for k in range(1, 11):
        sim.advance(k * 1e-3 + 1e-3)
    later = len(typed) - first
    other = Simulation(load_scenario(sys.argv[1]))  # same types: found in the table
    other.advance(1e-3)
    print(first, later, len(typed) - first - later, sim.steps)
""")


def test_advance_types_the_arguments_once_when_a_twin_tuple_was_typed_first():
    out = subprocess.run([sys.executable, "-c", _RUN, str(CCA)], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    first, later, other, steps = map(int, out.stdout.split())
    assert steps > 10  # the loop ran
    assert first > 0  # the first call typed its arguments in Python (the twins' type codes)...
    assert later == 0  # ...the ten calls after it typed nothing...
    assert other == 0  # ...nor did a second Simulation of the same types
