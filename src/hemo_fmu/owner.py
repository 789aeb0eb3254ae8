"""Which process owns something hemo-fmu wrote (a lock, a staging folder, an FMU extraction),
and whether that process is still alive.

An owner is recorded as ``{"pid", "host", "start"}``: ``start`` is the process's start time
(clock ticks since boot, /proc/<pid>/stat field 22), so that a pid reused by another process
after a kill does not count as the owner still running.
"""
from __future__ import annotations

import os
import socket


def host() -> str:
    return socket.gethostname()


def process_start(pid: int):
    """Start time of ``pid`` in clock ticks since boot (None where /proc does not say)."""
    try:
        with open(f"/proc/{int(pid)}/stat", "rb") as fh:
            stat = fh.read().decode("ascii", "replace")
    except OSError:
        return None
    # the command name (field 2) is in parentheses and may hold spaces: split after it
    fields = stat[stat.rfind(")") + 2:].split()
    try:
        return int(fields[19])
    except (IndexError, ValueError):
        return None


def me() -> dict:
    pid = os.getpid()
    return {"pid": pid, "host": host(), "start": process_start(pid)}


def alive(owner) -> bool:
    """Is the process recorded in ``owner`` still running?  An owner on another host, or one
    that cannot be read, counts as alive: hemo-fmu cannot tell, so it never takes over."""
    if not isinstance(owner, dict) or not isinstance(owner.get("pid"), int):
        return True
    if owner.get("host") != host():
        return True
    pid = owner["pid"]
    if pid <= 0:
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    recorded, now = owner.get("start"), process_start(pid)
    return recorded is None or now is None or recorded == now


def is_me(owner) -> bool:
    return isinstance(owner, dict) and owner.get("pid") == os.getpid() and owner.get("host") == host()


def describe(owner) -> str:
    if not isinstance(owner, dict):
        return "an unknown process"
    return f"pid {owner.get('pid')} on {owner.get('host')}"
