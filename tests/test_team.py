"""The thread team of the threaded time loops (hemo_fmu.team): every task of every phase
runs exactly once, after every task of the phase before it, and the run ends, for any
number of members on any number of numba's threads (more members than threads: they run
one after another, and whoever arrives first leads); a task that raises ends the run
instead of leaving the others waiting.

The harness is the kernel's use of the protocol (kernel._member, _phase_with_team, _help)
with a task that checks the ordering: task (p, g) looks at every task of phase p - 1 and
counts itself.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from hemo_fmu import team as T


@pytest.fixture(autouse=True)
def _numba_core(monkeypatch):
    """These tests guard the numba kernel, the reference the C core replaced (subprocesses
    inherit the setting)."""
    monkeypatch.setenv("HEMO_FMU_CORE", "numba")


N_PHASES, N_TASKS = 3000, 4
FINISHED, CAUGHT = 7, -2  # the harness leader's status: all phases run, or one raised


@numba.njit
def _divide(a, b):
    return a / b  # numba's default (Python) error model: ZeroDivisionError for b = 0


@numba.njit
def _task(phase, g, args):
    member, ran, in_order, runs, raise_at = args
    if phase > 0:
        for h in range(ran.shape[1]):
            if ran[phase - 1, h] != 1:
                in_order[phase, g] = 0
    x = 1.0  # a microsecond of work, so that the members overlap
    for _ in range(400 + 100 * g):
        x = np.sqrt(x + 1.0)
    ran[phase, g] += 1 if x > 1.0 else 2
    runs[member] += 1
    if phase == raise_at[0] and g == raise_at[1]:
        _divide(1.0, 0.0)


@numba.njit
def _member(member, team, ran, in_order, runs, led, raise_at):
    if T.take_lead(team):
        led[member] = 1
        status = CAUGHT
        try:
            for phase in range(ran.shape[0]):
                T.lead_phase(team, phase, ran.shape[1], _task,
                             (member, ran, in_order, runs, raise_at))
            status = FINISHED
        except Exception:  # noqa: BLE001
            pass
        T.end(team, status)
    else:
        T.help_until_ended(team, _task, (member, ran, in_order, runs, raise_at))


@numba.njit(parallel=True)
def _run(n_members, team, ran, in_order, runs, led, raise_at):
    T.reset(team)
    for member in numba.prange(n_members):
        _member(member, team, ran, in_order, runs, led, raise_at)
    return team[T.STATUS]


def _team_run(n_members, numba_threads, raise_at=(-1, -1)):
    team, _ = T.allocate_team()
    ran = np.zeros((N_PHASES, N_TASKS), dtype=np.int64)
    in_order = np.ones_like(ran)
    runs = np.zeros(n_members, dtype=np.int64)
    led = np.zeros(n_members, dtype=np.int64)
    saved = numba.get_num_threads()
    numba.set_num_threads(min(numba_threads, numba.config.NUMBA_NUM_THREADS))
    try:
        status = _run(n_members, team, ran, in_order, runs, led, np.array(raise_at))
    finally:
        numba.set_num_threads(saved)
    return status, ran, in_order, runs, led


@pytest.mark.parametrize("numba_threads", [1, 2])
@pytest.mark.parametrize("n_members", [1, 2, 3, 5])
def test_every_task_runs_once_and_in_phase_order(n_members, numba_threads):
    status, ran, in_order, runs, led = _team_run(n_members, numba_threads)
    assert status == FINISHED  # the leader's status reaches the caller
    assert led.sum() == 1  # one leader
    assert np.all(ran == 1)  # no task lost, none run twice
    assert runs.sum() == N_PHASES * N_TASKS
    assert np.all(in_order == 1)  # no task started before the phase before it was done


def _raising_runs():
    """A task of phase 5 raises (on whichever member claimed it): every member leaves, the
    leader reports it, and no phase after it ran."""
    for n_members, numba_threads in ((2, 2), (3, 2), (2, 1)):
        for g in range(N_TASKS):
            status, ran, _, _, _ = _team_run(n_members, numba_threads, raise_at=(5, g))
            assert status == CAUGHT, (n_members, numba_threads, g, status)
            assert np.all(ran[:6] == 1) and np.all(ran[6:] == 0)
    print("ended")


def test_a_task_that_raises_ends_the_run_instead_of_leaving_the_team_waiting():
    # a regression would hang, not fail: run it in a process of its own, with a limit
    code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
            "import test_team; test_team._raising_runs()")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0 and "ended" in done.stdout, done.stdout + done.stderr


def test_a_late_helper_cannot_take_a_task_of_the_next_phase():
    team, _ = T.allocate_team()
    T.reset(team)
    first = T.publish(team, 1, 2)
    assert T.claim(team, first, 2) == 0 and T.claim(team, first, 2) == 1
    assert T.claim(team, first, 2) == -1  # all taken
    T.done(team)
    T.done(team)
    T.wait_all_done(team, 2)
    second = T.publish(team, 2, 3)
    assert second == first + 1
    assert T.claim(team, first, 3) == -1  # a helper still on the first phase gets nothing
    assert T.claim(team, second, 3) == 0
    assert T.next_phase(team, first) == second
    T.end(team, 0)
    assert T.next_phase(team, second) == 0  # ended, no new phase: the helper leaves


def test_every_compiled_function_of_the_solver_core_divides_without_raising():
    """numpy's error model (x/0 -> inf/NaN, caught by the health check) on every compiled
    function the time loops call that is not inlined (an inlined one takes its caller's):
    a ZeroDivisionError on a thread would end the threaded run with ERR_RAISED instead of
    the health check's message that names the cell."""
    from hemo_fmu import junctions, kernel, ports, stenosis

    checked = 0
    for module in (kernel, ports, junctions, stenosis, T):
        for name, obj in vars(module).items():
            own = obj.__module__ == module.__name__ if hasattr(obj, "__module__") else False
            if isinstance(obj, numba.core.registry.CPUDispatcher) and own:
                options = obj.targetoptions
                if options.get("inline", "never") != "always":
                    assert options.get("error_model") == "numpy", f"{module.__name__}.{name}"
                    checked += 1
    assert checked >= 40
