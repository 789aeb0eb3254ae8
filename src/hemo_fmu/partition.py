"""How threads share a step out: contiguous groups of vessels and of boundary tasks.

A threaded step has two parts (kernel._hancock_step): the boundary tasks (ports and
junction nodes), then the vessels.  Each part is split into one group per thread; a
thread's time is the work of its group, so the vessel groups are balanced by estimated
cost, and the boundary tasks follow the vessels.  Groups are contiguous ranges: each
thread's cells stay together in memory, and the tasks keep their serial order (the
first failure reported is the serial one).
"""
from __future__ import annotations

import numpy as np

# The fixed cost of a vessel per step (its loops' set-up, the end faces, the health check),
# in cells: the per-cell rate of sherwin55 (55 vessels of 10-400 cells) against that of one
# long vessel puts it at about 30
VESSEL_COST_CELLS = 30


def balanced_cuts(cost, n_groups) -> np.ndarray:
    """Pointers of at most n_groups contiguous, non-empty groups of items of the given
    costs: each cut is the item boundary nearest an equal share of the total."""
    n_groups = max(1, min(int(n_groups), len(cost)))
    cum = np.concatenate(([0.0], np.cumsum(cost, dtype=float)))
    targets = cum[-1] * np.arange(1, n_groups) / n_groups
    after = np.clip(np.searchsorted(cum, targets), 1, len(cost))
    before = after - 1
    nearer = np.where(targets - cum[before] < cum[after] - targets, before, after)
    cuts = np.clip(nearer, 1, len(cost) - 1)
    return np.unique(np.concatenate(([0], cuts, [len(cost)]))).astype(np.int64)


# What a threaded step costs beyond the work of its largest group, in cells: the threads
# meet twice a step (kernel.py's phases, on team.py's team).  Measured on this project's
# 2-core machine, one thread against two, the best of alternating runs: ibif (256 cells,
# best split 1:2) 1.13x faster on two in one process, 0.94x in another; the aortic
# bifurcation refined to 1,024 cells 1.31-1.33x, to 2,048 cells 1.20-1.38x; each gives
# 76-146 with numba's thread team (with its OpenMP loops per phase 280-350).  150 keeps networks the
# size of ibif on one thread, where two gain little and lose in the machine's slow
# two-thread mode.
THREAD_OVERHEAD_CELLS = 150


def vessel_groups(vn, threads, overhead=None) -> np.ndarray:
    """Split the vessels (in order) into at most ``threads`` groups of about equal cost.

    Returns group pointers: group g holds vessels groups[g] .. groups[g+1]-1.  There can be
    fewer groups than threads: small vessels share a group, and the count is the one of
    least estimated time per step (the largest group's cost, plus ``overhead`` cells,
    THREAD_OVERHEAD_CELLS by default, when there is more than one group), so a network too
    small for threads to pay runs on one.
    """
    cost = np.asarray(vn, dtype=float) + VESSEL_COST_CELLS
    overhead = THREAD_OVERHEAD_CELLS if overhead is None else overhead
    best, best_time = balanced_cuts(cost, 1), cost.sum()
    for n in range(2, int(threads) + 1):
        cuts = balanced_cuts(cost, n)
        step_time = np.add.reduceat(cost, cuts[:-1]).max() + overhead
        if step_time < best_time:
            best, best_time = cuts, step_time
    return best


def task_groups(task_ptr, task_end, groups) -> np.ndarray:
    """Split the boundary tasks (network.boundary_tasks, in the order of their first end)
    along the vessel groups: group g takes the tasks whose first end is one of its
    vessels'.  The thread that solves a boundary then advances the vessel behind it
    (their shared arrays stay in its cache; split by cost alone, two threads wrote the
    same cache lines of the boundary arrays and the threaded solve ran slower than the
    serial one on sherwin55)."""
    first_end = np.minimum.reduceat(task_end, task_ptr[:-1])
    cuts = np.searchsorted(first_end, 2 * np.asarray(groups[1:-1]))
    return np.concatenate(([0], cuts, [len(task_ptr) - 1])).astype(np.int64)
