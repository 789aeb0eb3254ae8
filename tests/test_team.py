"""The thread team of the threaded time loops (hemo_fmu.team): every task of every phase
runs exactly once, after every task of the phase before it, and the run ends, for any
number of members on any number of numba's threads (more members than threads: they run
one after another, and whoever arrives first leads).

The harness below is the kernel's protocol with a task that checks the ordering: task
(p, g) looks at every task of phase p - 1 and counts itself.
"""
from __future__ import annotations

import numba
import numpy as np
import pytest

from hemo_fmu import team as T


@numba.njit
def _tasks(team, seq, phase, n_tasks, member, ran, in_order, runs):
    while True:
        g = T.claim(team, seq, n_tasks)
        if g < 0:
            return
        if phase > 0:
            for h in range(n_tasks):
                if ran[phase - 1, h] != 1:
                    in_order[phase, g] = 0
        x = 1.0  # a microsecond of work, so that the members overlap
        for _ in range(400 + 100 * g):
            x = np.sqrt(x + 1.0)
        ran[phase, g] += 1 if x > 1.0 else 2
        runs[member] += 1
        T.done(team)


@numba.njit
def _member(member, team, n_phases, n_tasks, ran, in_order, runs, led):
    if T.take_lead(team):
        led[member] = 1
        for phase in range(n_phases):
            seq = T.publish(team, phase, n_tasks)
            _tasks(team, seq, phase, n_tasks, member, ran, in_order, runs)
            T.wait_all_done(team, n_tasks)
        T.end(team, 7)
    else:
        seq = 0
        while True:
            seq = T.next_phase(team, seq)
            if seq == 0:
                return
            phase, n = T.phase_kind(team)
            _tasks(team, seq, phase, n, member, ran, in_order, runs)


@numba.njit(parallel=True)
def _run(n_members, team, n_phases, n_tasks, ran, in_order, runs, led):
    T.reset(team)
    for member in numba.prange(n_members):
        _member(member, team, n_phases, n_tasks, ran, in_order, runs, led)
    return team[T.STATUS]


@pytest.mark.parametrize("numba_threads", [1, 2])
@pytest.mark.parametrize("n_members", [1, 2, 3, 5])
def test_every_task_runs_once_and_in_phase_order(n_members, numba_threads):
    n_phases, n_tasks = 3000, 4
    team, _ = T.allocate_team()
    ran = np.zeros((n_phases, n_tasks), dtype=np.int64)
    in_order = np.ones_like(ran)
    runs = np.zeros(n_members, dtype=np.int64)
    led = np.zeros(n_members, dtype=np.int64)
    saved = numba.get_num_threads()
    numba.set_num_threads(min(numba_threads, numba.config.NUMBA_NUM_THREADS))
    try:
        status = _run(n_members, team, n_phases, n_tasks, ran, in_order, runs, led)
    finally:
        numba.set_num_threads(saved)
    assert status == 7  # the leader's status reaches the caller
    assert led.sum() == 1  # one leader
    assert np.all(ran == 1)  # no task lost, none run twice
    assert runs.sum() == n_phases * n_tasks
    assert np.all(in_order == 1)  # no task started before the phase before it was done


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
