"""A team of threads that stays together for a whole call of a threaded time loop.

Each numba parallel loop (``prange``) is a fork and a join: numba's OpenMP layer costs
2.7-3.4 us per loop on this project's 2-core machine, even for an empty body, and a
threaded step runs two of them (the boundaries, then the vessels).  On the circle of
Willis, whose serial step is about 40 us, that was the difference between 1.5x and the
1.6x asked of two threads.  So the threaded time loops fork once per call instead: one
``prange`` over the team's members, in which one member (the *leader*) runs the time loop
and the others (the *helpers*) wait for it to publish a *phase* (a set of independent
tasks: the boundary groups, the vessel groups), take its tasks with the leader, and
wait for the next.  Between phases the leader alone does the serial work (time step,
port volumes, probes).

Why it cannot hang its host, whatever the thread layer does:

* The leader is whoever arrives first, not a fixed member: if the layer runs the members
  one after the other on one thread, the first runs the whole loop alone and the later
  ones find the run ended.
* Tasks are *claimed* (one compare-and-swap), then run, then counted done.  The leader
  waits only for tasks already claimed, and a claimed task is being run by a member
  that waits for nothing until it is done.  Helpers wait only for the leader, which
  waits only on claimed tasks.  No member waits on one that has not arrived.
* The kernel reports failures as status codes and is compiled not to raise (numpy's
  error model).  Should compiled code raise all the same, a member must not leave with a
  task claimed and not done, nor the leader leave without ending the run: take_tasks
  counts a task that raised as done and marks the team (RAISED), lead_phase then raises in
  the leader, and the leader's time loop catches whatever it raised and ends the run
  with an error status of its own (kernel._member: ERR_RAISED).  Measured before that
  catch: a helper's task that raised ZeroDivisionError left the leader waiting for ever
  (tests/test_team.py).

A claim names its phase (the phase's sequence number in the high bits of the claim
counter), so a helper that is late for a phase cannot take a task of the next one.
Spinning members ``pause`` (x86) and, after a while, give their core to the operating
system (``sched_yield``), for hosts that run more threads than cores.
"""
from __future__ import annotations

import platform
import sys

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

# The team's control words, each on a cache line of its own (8 int64 = 64 bytes): which
# member leads, the published phase's sequence number, kind and task count, the claim
# counter (sequence << CLAIM_BITS | next task), the tasks done, the end flag, the leader's
# status and whether a task raised
_LINE = 8
(LEADER, SEQ, KIND, N_TASKS, CLAIM, DONE, ENDED, STATUS, RAISED) = (_LINE * k for k in range(9))
TEAM_WORDS = 9 * _LINE
CLAIM_BITS = 24  # tasks per phase < 2**24; sequence numbers < 2**39
_TASK_MASK = (1 << CLAIM_BITS) - 1
# The phase's floating-point parameters (the kernel's t, dt, ...): team_par[0 .. 2]
N_PHASE_PAR = 3
# Spins (each a pause) before a waiting member starts to yield its core
_SPINS_BEFORE_YIELD = 4000


def allocate_team():
    """The control words and the phase parameters of one team (one per Simulation, so
    that no two time loops share control words)."""
    return np.zeros(TEAM_WORDS, dtype=np.int64), np.zeros(N_PHASE_PAR)


# ------------------------------------------------------------------ atomic operations
def _element(context, builder, sig, args):
    """Pointer to element args[1] of the 1-D int64 array args[0]."""
    aryty = sig.args[0]
    ary = context.make_array(aryty)(context, builder, args[0])
    return cgutils.get_item_pointer(context, builder, aryty, ary, [args[1]])


@intrinsic
def _load_acquire(typingctx, words, i):
    """words[i], read atomically: what was written before the release that wrote it is
    visible after it (and LLVM may not hoist it out of a spin loop)."""
    def codegen(context, builder, sig, args):
        return builder.load_atomic(_element(context, builder, sig, args), "acquire", 8)
    return types.int64(words, i), codegen


@intrinsic
def _store_release(typingctx, words, i, value):
    """words[i] = value, atomically, after every write before it."""
    def codegen(context, builder, sig, args):
        builder.store_atomic(args[2], _element(context, builder, sig, args), "release", 8)
        return context.get_dummy_value()
    return types.void(words, i, types.int64), codegen


@intrinsic
def _fetch_add(typingctx, words, i, value):
    """words[i] += value atomically; returns the old value."""
    def codegen(context, builder, sig, args):
        return builder.atomic_rmw("add", _element(context, builder, sig, args), args[2],
                                  "seq_cst")
    return types.int64(words, i, types.int64), codegen


@intrinsic
def _compare_exchange(typingctx, words, i, expected, new):
    """words[i] = new if it holds expected, atomically; True if it did."""
    def codegen(context, builder, sig, args):
        pair = builder.cmpxchg(_element(context, builder, sig, args), args[2], args[3],
                               "seq_cst", "seq_cst")
        return builder.extract_value(pair, 1)
    return types.boolean(words, i, types.int64, types.int64), codegen


_X86 = platform.machine().lower() in ("x86_64", "amd64", "i386", "i686", "x86")
_YIELD = "SwitchToThread" if sys.platform == "win32" else "sched_yield"


@intrinsic
def _pause(typingctx):
    """The spin-wait hint (x86 ``pause``: it frees the core's pipeline for its sibling
    and saves power); nothing elsewhere."""
    def codegen(context, builder, sig, args):
        if _X86:
            fn = cgutils.get_or_insert_function(
                builder.module, ir.FunctionType(ir.VoidType(), []), "llvm.x86.sse2.pause")
            builder.call(fn, [])
        return context.get_dummy_value()
    return types.void(), codegen


@intrinsic
def _yield_core(typingctx):
    """Give the core to another thread (sched_yield; SwitchToThread on Windows)."""
    def codegen(context, builder, sig, args):
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.IntType(32), []), _YIELD)
        builder.call(fn, [])
        return context.get_dummy_value()
    return types.void(), codegen


@numba.njit(cache=True, inline="always")
def _wait_a_little(spins):
    """One round of a spin wait; returns the rounds so far."""
    if spins < _SPINS_BEFORE_YIELD:
        _pause()
    else:
        _yield_core()
    return spins + 1


# ------------------------------------------------------------------ the team
@numba.njit(cache=True, error_model="numpy", _nrt=False)
def reset(team):
    """Before the fork: no leader, no phase, not ended."""
    for k in range(team.shape[0]):
        team[k] = 0


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def take_lead(team):
    """True for the first member to arrive (it runs the time loop)."""
    return _compare_exchange(team, LEADER, 0, 1)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def publish(team, kind, n_tasks):
    """The leader opens a phase of n_tasks tasks of ``kind`` (whatever its tasks read is
    written before: the helpers see it once they see the phase); returns its sequence
    number."""
    seq = team[SEQ] + 1
    _store_release(team, KIND, kind)
    _store_release(team, N_TASKS, n_tasks)
    _store_release(team, DONE, 0)
    _store_release(team, CLAIM, seq << CLAIM_BITS)
    _store_release(team, SEQ, seq)  # last: a helper that sees it sees all of the above
    return seq


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def claim(team, seq, n_tasks):
    """A task of phase ``seq`` nobody has taken (then run it and call ``done``), or -1
    when all are taken or the phase is over."""
    while True:
        word = _load_acquire(team, CLAIM)
        task = word & _TASK_MASK
        if (word >> CLAIM_BITS) != seq or task >= n_tasks:
            return -1
        if _compare_exchange(team, CLAIM, word, word + 1):
            return task


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def done(team):
    """A claimed task is finished (its writes are visible to whoever sees the count)."""
    _fetch_add(team, DONE, 1)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def wait_all_done(team, n_tasks):
    """The leader waits for the phase's claimed tasks (it has claimed the rest itself)."""
    spins = 0
    while _load_acquire(team, DONE) < n_tasks:
        spins = _wait_a_little(spins)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def next_phase(team, last_seq):
    """A helper waits for a phase after ``last_seq``: its sequence number, or 0 when the
    leader has ended the run."""
    spins = 0
    while True:
        seq = _load_acquire(team, SEQ)
        if seq != last_seq:
            return seq
        if _load_acquire(team, ENDED) != 0:
            return 0
        spins = _wait_a_little(spins)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def published_phase(team):
    """The published phase's kind and task count (read after next_phase; if the leader has
    moved on since, claim refuses the stale phase's tasks)."""
    return _load_acquire(team, KIND), _load_acquire(team, N_TASKS)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def end(team, status):
    """The leader's time loop returned ``status``: the helpers may leave."""
    team[STATUS] = status
    _store_release(team, ENDED, 1)


# ------------------------------------------------------------------ the protocol
# A task is ``task(kind, g, args)``, ``args`` one tuple (numba does not inline a call
# with star arguments); the leader runs lead_phase per phase, the helpers
# help_until_ended with a task function that dispatches on ``kind``.
@numba.njit(cache=True, inline="always")
def take_tasks(team, seq, kind, n_tasks, task, args):
    """Run phase seq's tasks until none is left to claim; a task that raised still counts
    as done (and marks the team), so that nobody waits for it."""
    while True:
        g = claim(team, seq, n_tasks)
        if g < 0:
            return
        try:
            task(kind, g, args)
        except Exception:  # noqa: BLE001 (compiled code: no exception object to keep)
            _store_release(team, RAISED, 1)
        done(team)


@numba.njit(cache=True, inline="always")
def lead_phase(team, kind, n_tasks, task, args):
    """The leader's phase: publish it, take its tasks with the helpers, wait for all of
    them; raise if one raised (the leader's time loop catches it and ends the run)."""
    seq = publish(team, kind, n_tasks)
    take_tasks(team, seq, kind, n_tasks, task, args)
    wait_all_done(team, n_tasks)
    _raise_if_a_task_raised(team)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _raise_if_a_task_raised(team):
    """(A function of its own: numba's try blocks catch what a called function raises, not
    a raise statement inlined into them.)"""
    if _load_acquire(team, RAISED) != 0:
        raise RuntimeError("a task of the thread team raised")


@numba.njit(cache=True, inline="always")
def help_until_ended(team, task, args):
    """A helper: take the tasks of each phase the leader publishes until it ends the run."""
    seq = 0
    while True:
        seq = next_phase(team, seq)
        if seq == 0:
            return
        kind, n_tasks = published_phase(team)
        take_tasks(team, seq, kind, n_tasks, task, args)
