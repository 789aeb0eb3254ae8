"""One writer per output: the lock file ``.DIR.lock`` beside an output folder DIR.

The lock is created with O_EXCL (two processes cannot both create it) and records its
owner (pid, host, process start time).  A lock whose owner is dead (same host, pid gone or
reused) is taken over; one held by a live process, or by a process on another host, makes
the second writer refuse at once with the owner named:

    hemo-fmu: error: --out results/x: another hemo-fmu cosim (pid 1234, started
    2025-01-31 14:02:11) is writing there. Fix: wait for it, or give another --out

A takeover is said in one line (``note``, default: on stderr).  The lock sits beside DIR,
not in it, because ``run`` replaces DIR as a whole.  A process may take the same lock again
(the CLI holds it for the whole command, the library function it calls takes it too).
Every command that writes an output folder takes it through ``hemo_fmu.outputs.writing``
(``run``, ``cosim``, ``study``, ``build --all``, ``ssp --build``).
"""
from __future__ import annotations

import json
import os
import signal
import sys
import threading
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


def _started(held: dict) -> str:
    """When the holder took the lock, as a reader wants it (2025-01-31 14:02:11)."""
    since = str(held.get("since") or "?")
    return since[:19].replace("T", " ")


def holder(held) -> str:
    """``hemo-fmu cosim (pid 1234, started 2025-01-31 14:02:11)`` for a lock's content."""
    if not isinstance(held, dict):
        return "hemo-fmu (an unknown process)"
    where = "" if held.get("host") in (None, owners.host()) else f" on {held.get('host')}"
    command = str(held.get("command") or "hemo-fmu")
    if not command.startswith("hemo-fmu"):
        command = f"hemo-fmu {command}"
    return f"{command} (pid {held.get('pid')}{where}, started {_started(held)})"


def _busy(target, held, option) -> OutputError:
    return OutputError(target, f"another {holder(held)} is writing there",
                       f"wait for it, or give another {option}", option)


def _say(note, line):
    if note is None:
        print(f"hemo-fmu: note: {line}", file=sys.stderr, flush=True)
    elif note:
        note(line)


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


def held_by_other(target):
    """The content of ``target``'s lock when a live process other than this one holds it
    (else None).  Reads only."""
    path = lock_path(target)
    if _HELD.get(path) or not path.exists():
        return None
    held = _read(path)
    if held is None or owners.is_me(held) or not owners.alive(held):
        return None
    return held


def refuse_if_held(target, option="--out"):
    """Raise the "another hemo-fmu is writing there" error when a live process holds
    ``target``'s lock: a command whose own checks of ``target`` fail says this instead,
    since the other writer's half-written folder is what made them fail."""
    held = held_by_other(target)
    if held is not None:
        raise _busy(target, held, option)


def acquire(target, command: str, option="--out", note=None) -> Path:
    """Take ``target``'s lock for ``command`` (re-entrant), or raise the one-line error naming
    the live process that holds it.  A dead holder's lock is taken over, said through
    ``note(line)`` (None: on stderr; False: nothing)."""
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
            raise _busy(target, held, option)
        if _take_over(path, held) and _create(path, command):
            _HELD[path] = 1
            _say(note, f"{option + ' ' if option else ''}{target}: took over the lock of {holder(held)}, "
                 "which is no longer running")
            return path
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
def _signals_deferred():
    """A Ctrl-C or SIGTERM inside the block is acted on at its end, so that it cannot fall
    between creating the lock and holding it (the lock would be left behind).  The handlers
    are swapped, not the signal mask: a process-directed signal goes to any thread that does
    not block it (numpy's BLAS threads), whose handler still interrupts the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread gets Python's signal handlers
        return
    caught = []
    try:
        old = {s: signal.signal(s, lambda signum, frame: caught.append(signum))
               for s in (signal.SIGINT, signal.SIGTERM)}
    except (ValueError, OSError):  # no signals here (an embedding host)
        yield
        return
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)
        for s in dict.fromkeys(caught):
            signal.raise_signal(s)  # now, to the handler the process had


@contextmanager
def holding(target, command: str, option="--out", note=None):
    """Hold the lock of output ``target`` inside the block (released however it ends:
    normally, an error, Ctrl-C, SIGTERM turned into KeyboardInterrupt)."""
    path = None
    try:
        with _signals_deferred():
            path = acquire(target, command, option, note)
        yield path
    finally:
        if path is not None:
            release(path)
