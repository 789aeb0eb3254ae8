"""Vessels advanced on several threads give bit-identical results (and the CLI option works).

Each vessel's cells and faces are touched by exactly one thread, and each port and
junction node (a boundary task) is solved by exactly one thread, once per stage, so the
floating-point operations do not depend on the thread count: the states must be equal
bit for bit, not within a tolerance, for any number of members of the core's thread
team (native/core/team.c), and a failure found on a helper's thread is reported as the
serial run reports it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hemo_fmu import Simulation, SimulationError, load_scenario
from hemo_fmu import partition
from hemo_fmu.partition import task_groups, vessel_groups

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _state_after(name, threads, integrator, t_end):
    """The simulation and its samples after t_end."""
    model = load_scenario(SCENARIOS / f"{name}.toml")
    model.run.threads = threads
    model.run.integrator = integrator
    model.run.cfl = 0.9 if integrator == "hancock" else 0.25
    sim = Simulation(model)
    samples = sim.advance(t_end, 0.0, t_end / 50, 51)
    return sim, samples


def _compare_thread_counts(integrator):
    """Raise AssertionError unless 2, 3 and 4 threads (more than this machine's cores)
    reproduce 1 thread bit for bit (every network split as asked, also the one too small
    for threads to pay)."""
    saved, partition.THREAD_OVERHEAD_CELLS = partition.THREAD_OVERHEAD_CELLS, 0
    try:
        _compare_split_runs(integrator)
    finally:
        partition.THREAD_OVERHEAD_CELLS = saved


def _compare_split_runs(integrator):
    for name, t_end in (("aortic_bifurcation", 0.05), ("circle_of_willis", 0.01)):
        ref, ref_samples = _state_after(name, 1, integrator, t_end)
        for threads in (2, 3, 4):
            sim, samples = _state_after(name, threads, integrator, t_end)
            groups = min(threads, len(sim.model.vessels))  # at most a group per vessel
            assert sim._groups.shape[0] - 1 == groups and sim._core.threads == groups
            for key in ("A", "Q", "UbA", "UbQ", "vol", "pstate", "clock"):
                assert np.array_equal(getattr(sim, key), getattr(ref, key)), (name, threads, key)
            assert np.array_equal(samples, ref_samples, equal_nan=True)


@pytest.mark.parametrize("integrator", ["hancock", "ab2"])
def test_threads_give_bit_identical_results(integrator):
    _compare_thread_counts(integrator)


def _failure(threads, integrator, spoil):
    """The SimulationError of a circle of Willis run whose state ``spoil(sim)`` made bad."""
    model = load_scenario(SCENARIOS / "circle_of_willis.toml")
    model.run.threads = threads
    model.run.integrator = integrator
    model.run.cfl = 0.9 if integrator == "hancock" else 0.25
    sim = Simulation(model)
    assert sim.threads_used == threads
    spoil(sim)
    with pytest.raises(SimulationError) as raised:
        sim.advance(0.01)
    return str(raised.value), sim.t


@pytest.mark.parametrize("integrator", ["hancock", "ab2"])
def test_a_failure_on_a_helper_thread_is_reported_as_the_serial_run_reports_it(
        integrator, monkeypatch):
    monkeypatch.setattr(partition, "THREAD_OVERHEAD_CELLS", 0)  # split the circle of Willis

    def last_group_vessel(sim):  # the first vessel of the last of two groups (a helper's)
        return int(vessel_groups(sim.layout.vn, 2, overhead=0)[-2])

    def inner_cell(sim):  # found by that vessel's pass
        v = last_group_vessel(sim)
        sim.A[sim.layout.vstart[v] + sim.layout.vn[v] // 2] = np.nan

    def end_cell(sim):  # read first by the boundary task at the vessel's distal end
        v = last_group_vessel(sim)
        sim.A[sim.layout.vstart[v] + sim.layout.vn[v] - 1] = -1.0

    for spoil in (inner_cell, end_cell):
        serial = _failure(1, integrator, spoil)
        assert "vessel" in serial[0] or "junction" in serial[0] or "port" in serial[0]
        assert _failure(2, integrator, spoil) == serial, spoil.__name__


def test_vessel_groups_balance_cells_and_cover_every_vessel():
    vn = np.array([100, 5, 5, 5, 100, 5, 80, 20, 10])
    for threads in (1, 2, 3, 4, 9, 20):
        ptr = vessel_groups(vn, threads, overhead=0)
        assert ptr[0] == 0 and ptr[-1] == len(vn)
        assert np.all(np.diff(ptr) >= 1)  # no empty group
        assert len(ptr) - 1 <= min(threads, len(vn))
    cells = [vn[a:b].sum() for a, b in zip(ptr[:-1], ptr[1:])]
    ptr2 = vessel_groups(vn, 2, overhead=0)
    halves = [vn[a:b].sum() for a, b in zip(ptr2[:-1], ptr2[1:])]
    # contiguous split of 330 cells: the best possible is 205/125 or 105/225 -> within one vessel
    assert abs(halves[0] - halves[1]) <= vn.max()
    assert sum(cells) == vn.sum()


def test_threads_are_used_only_where_they_pay():
    # per step, 2 threads cost the larger group's cells plus THREAD_OVERHEAD_CELLS (150):
    # three vessels of 100 cells (best split 130 | 260 with the per-vessel cost) are faster
    # on one (390 < 260 + 150), three of 1,000 on two (3,090 > 2,060 + 150)
    assert len(vessel_groups(np.array([100, 100, 100]), 2)) - 1 == 1
    assert len(vessel_groups(np.array([1000, 1000, 1000]), 2)) - 1 == 2
    assert len(vessel_groups(np.array([1000, 1000, 1000]), 3)) - 1 == 3  # 1,030 + 150 < 2,210
    small = load_scenario(SCENARIOS / "aortic_bifurcation.toml")  # 256 cells
    small.run.threads = 2
    sim = Simulation(small)
    assert sim.threads_used == 1
    big = load_scenario(SCENARIOS / "sherwin55.toml")  # 7,340 cells
    big.run.threads = 2
    assert Simulation(big).threads_used == 2


def test_boundary_tasks_cover_every_end_once_and_follow_the_vessel_groups():
    model = load_scenario(SCENARIOS / "circle_of_willis.toml")
    lay = Simulation(model).layout
    ptr, ends, nodes = lay.task_ptr, lay.task_end, lay.task_node
    assert sorted(ends) == list(range(lay.ep.shape[1]))  # every vessel end in one task
    first = [ends[a:b].min() for a, b in zip(ptr[:-1], ptr[1:])]
    assert first == sorted(first)
    for k, node in enumerate(nodes):
        mine = list(ends[ptr[k]:ptr[k + 1]])
        if node < 0:  # a port: one end that is no junction's
            assert len(mine) == 1 and lay.ekind[mine[0]] != 0
        else:  # a node: its ends in the junction solver's order
            assert mine == list(lay.node_end[lay.node_ptr[node]:lay.node_ptr[node + 1]])
    assert (nodes >= 0).sum() == lay.node_ptr.shape[0] - 1
    for threads in (2, 3, 5):
        groups = vessel_groups(lay.vn, threads, overhead=0)
        tg = task_groups(ptr, ends, groups)
        assert tg[0] == 0 and tg[-1] == len(nodes) and len(tg) == len(groups)
        for g in range(len(groups) - 1):  # a group solves the tasks that start at its vessels
            for k in range(tg[g], tg[g + 1]):
                assert 2 * groups[g] <= first[k] < 2 * groups[g + 1]
