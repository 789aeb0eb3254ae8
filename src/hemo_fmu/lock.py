"""One writer per output: the lock file ``.DIR.lock`` beside an output folder DIR.

The lock is created with O_EXCL (two processes cannot both create it) and records its
owner (pid, host, process start time).  A lock whose owner is dead (same host, pid gone or
reused) is taken over; one held by a live process, or by a process on another host, makes
the second writer refuse at once with the owner named.  The lock sits beside DIR, not in it,
because ``run`` replaces DIR as a whole.  A process may take the same lock again (the CLI
holds it for the whole command, the library function it calls takes it too).
"""
from __future__ import annotations

import json
import os
import time
from contextlib import contextmanager
from pathlib import Path

from . import owner as owners
from .errors import OutputError

_HELD = {}  # lock path -> how many times this process holds it
TAKEOVER_STALE_S = 30.0  # a takeover file older than this belongs to a process killed mid-takeover


def lock_path(target) -> Path:
    target = Path(target).expanduser().absolute()
    return target.with_name(f".{target.name}.lock")


def _read(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None


def _create(path: Path, command: str) -> bool:
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    except FileExistsError:
        return False
    try:
        os.write(fd, json.dumps(dict(owners.me(), command=command,
                                     since=time.strftime("%Y-%m-%dT%H:%M:%S%z"))).encode())
        os.fsync(fd)
    finally:
        os.close(fd)
    return True


def _take_over(path: Path, stale) -> bool:
    """Remove the lock ``path`` if it still holds ``stale`` (a dead owner's); one process at
    a time does this (its own O_EXCL file), so a fresh lock is never removed by mistake."""
    guard = path.with_name(path.name + ".takeover")
    if not _create(guard, "takeover"):
        held = _read(guard)
        age = time.time() - guard.stat().st_mtime if guard.exists() else 0
        if held is not None and owners.alive(held) and age < TAKEOVER_STALE_S:
            return False
        guard.unlink(missing_ok=True)
        if not _create(guard, "takeover"):
            return False
    try:
        if _read(path) == stale:
            path.unlink(missing_ok=True)
        return True
    finally:
        guard.unlink(missing_ok=True)


def acquire(target, command: str, option="--out") -> Path:
    path = lock_path(target)
    if _HELD.get(path):
        _HELD[path] += 1
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(5):
        if _create(path, command):
            _HELD[path] = 1
            return path
        held = _read(path)
        if held is None:  # being written this instant, or emptied by a crash: look again
            age = time.time() - path.stat().st_mtime if path.exists() else 0
            if age > TAKEOVER_STALE_S:
                _take_over(path, None)
            time.sleep(0.05)
            continue
        if owners.alive(held):
            raise OutputError(target, f"another hemo-fmu is writing it ({held.get('command', '?')}, "
                              f"{owners.describe(held)}, since {held.get('since', '?')})",
                              f"wait for it to end or stop it (kill {held.get('pid')}), or give another "
                              f"{option}; a lock whose process has ended is taken over", option)
        _take_over(path, held)
    raise OutputError(target, f"its lock {path} cannot be taken", f"delete {path} if no hemo-fmu "
                      "is writing there", option)


def release(path: Path):
    n = _HELD.get(path, 0)
    if n > 1:
        _HELD[path] = n - 1
        return
    _HELD.pop(path, None)
    if owners.is_me(_read(path)):
        path.unlink(missing_ok=True)


@contextmanager
def holding(target, command: str, option="--out"):
    """Hold the lock of output ``target`` inside the block (released however it ends)."""
    path = acquire(target, command, option)
    try:
        yield path
    finally:
        release(path)
