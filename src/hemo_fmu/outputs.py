"""Where hemo-fmu may write, and how it replaces a result without ever losing one.

Rule: hemo-fmu writes only into a directory it created, an empty one, or one whose content
is exactly a previous hemo-fmu result of the same kind, as its manifest ``.hemo-fmu-output``
lists it (every file, with its size and sha256, and nothing else: hemo_fmu.manifest).
Anything else (a user's file or folder in it, a changed result file, ``.``, ``~``, a
checkout, a file) is refused with a named error before any work starts; nothing is touched.
A single output file (.ssd, .ssp, .fmu) is replaced only while it is what the record
``.X.hemo-fmu`` beside it says hemo-fmu wrote.

A run result is replaced by an atomic swap: the new result is written beside DIR
(``.DIR.partial-*``), the old DIR is renamed aside (``.DIR.old-*``), the new one renamed
in, then the files the old one's manifest lists are deleted.  A run killed at any instant
leaves either the old result or the new one at DIR, and leftovers that the next run into
the same place cleans when their manifest says they are its kind and their owner is dead
(restoring the old result if the kill fell between the two renames).  One process writes
an output at a time (hemo_fmu.lock).
"""
from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from . import lock as _lock
from . import manifest as mf
from .errors import OutputError
from .lock import holding as output_lock  # noqa: F401  (the callers' one name for it)

MARKER = mf.MANIFEST
KIND_WORDS = {"run": "`hemo-fmu run` result", "cosim": "`hemo-fmu cosim` result",
              "study": "`hemo-fmu study` result"}
KEEP_FIX = ("move your files out of it, or give a new directory (hemo-fmu replaces a result "
            "only while it holds exactly the files it wrote)")


def umask_mode(mode=0o777) -> int:
    """``mode`` as the user's umask lets it be created (what os.mkdir would give)."""
    mask = os.umask(0)
    os.umask(mask)
    return mode & ~mask


def _forbidden_place(p: Path):
    """Why ``p`` may never be an output directory (None when it may)."""
    resolved = p.resolve()
    if resolved == Path.cwd().resolve():
        return "is the working directory"
    if resolved == Path.home().resolve():
        return "is your home directory"
    if resolved == Path(resolved.anchor):
        return "is the root of the file system"
    if (resolved / ".git").exists():
        return "is a git checkout"
    if Path.cwd().resolve().is_relative_to(resolved):
        return "contains the working directory"
    return None


def _check_place(p: Path, path, option):
    if str(path).strip() == "":
        raise OutputError(path, "is empty", "give a directory name", option)
    why = _forbidden_place(p)
    if why:
        raise OutputError(path, f"{why}; hemo-fmu would mix its files with yours",
                          f"give a new directory, e.g. {option} results/<name>", option)
    if p.is_symlink() or (p.exists() and not p.is_dir()):
        raise OutputError(path, "is a file or a link, not a directory", "give a directory path "
                          "(it is created), not an existing file", option)
    for parent in p.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(path, f"{parent} is a file, not a directory",
                                  "give a path whose parent folders are folders", option)
            if not os.access(parent, os.W_OK | os.X_OK):
                raise OutputError(path, f"{parent} is not writable (hemo-fmu writes the new result "
                                  "beside it, then swaps it in)", "give a directory you can write to", option)
            break


def _foreign(p: Path, path, kind, option):
    """The error for a non-empty folder that is not exactly a ``kind`` result of ours."""
    data, why = mf.ours(p)
    if data is None:
        entries = sorted(e.name for e in p.iterdir())
        if MARKER in entries:
            return OutputError(path, f"holds a {MARKER} that lists no files (written by a hemo-fmu "
                               "before version 2, or not by hemo-fmu): its files cannot be told from "
                               "yours", "delete the folder yourself if it is an old result, or give a "
                               "new directory", option)
        shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
        return OutputError(path, f"exists and holds files hemo-fmu did not write ({shown})",
                           "give a new or empty directory (hemo-fmu never deletes what it did "
                           "not write)", option)
    if data.get("kind") != kind:
        found = data.get("kind")
        return OutputError(path, f"holds a {KIND_WORDS.get(found, found)}, not a {KIND_WORDS[kind]}",
                           "give another directory for this result", option)
    return OutputError(path, why, KEEP_FIX, option) if why else None


def check_output_dir(path, kind: str, option="--out") -> Path:
    """Refuse ``path`` as the output directory of a ``kind`` result unless hemo-fmu may
    write there (see the module docstring); returns it as a Path.  Touches nothing."""
    p = Path(path).expanduser()
    _check_place(p, path, option)
    if p.is_dir():
        if not os.access(p, os.W_OK | os.X_OK):
            raise OutputError(path, "is not writable", "give a directory you can write to", option)
        if any(p.iterdir()):
            err = _foreign(p, path, kind, option)
            if err is not None:
                raise err
    return p


@contextmanager
def writing(path, command: str, check, option="--out", note=None):
    """The one way a command becomes the writer of output ``path`` (run, cosim, study,
    build --all, ssp --build): ``check()`` (the checks of ``path`` that touch nothing),
    then the lock (hemo_fmu.lock; a second writer is refused with the other's pid, before
    anything is written), then ``check()`` again under the lock; yields what the second
    ``check()`` returns and holds the lock until the block ends, however it ends.

    When the first check fails while a live hemo-fmu holds the lock, the error is that
    other writer (its half-written folder is what the check refused), not the check's."""
    try:
        check()
    except OutputError:
        _lock.refuse_if_held(path, option)
        raise
    with output_lock(path, command, option, note=note):
        yield check()


def check_collection_dir(path, option="-o") -> Path:
    """A folder that receives named files (``build --all -o``, ``ssp --all -o``): never the
    working directory, home, a checkout or a file.  Other files in it are left alone, and
    a file of the same name is replaced only if hemo-fmu wrote it (check_output_file)."""
    p = Path(path).expanduser()
    why = _forbidden_place(p)
    if why:
        raise OutputError(path, f"{why}; hemo-fmu would mix its files with yours",
                          f"give a folder of its own, e.g. {option} fmus", option)
    if p.exists() and not p.is_dir():
        raise OutputError(path, "is a file, not a directory", "give a directory (it is created)", option)
    return p


def open_manifest(p: Path, kind: str, journal=False) -> mf.Manifest:
    """Create (or adopt, after check_output_dir) ``p`` as a ``kind`` output directory that
    this process writes into in place (``study``); its manifest keeps the files listed."""
    p = Path(p)
    p.mkdir(parents=True, exist_ok=True)
    data = mf.load(p)
    m = mf.Manifest(p, kind, files=(data or {}).get("files"), journal=journal)
    m.dirs = set((data or {}).get("dirs") or [])
    m.save()
    return m


# ---------------------------------------------------------------------- atomic replacement
def _siblings(out: Path, tag: str):
    parent = out.absolute().parent
    if not parent.is_dir():
        return []
    found = [q for q in parent.glob(f".{out.name}.{tag}-*") if q.is_dir() and not q.is_symlink()]
    return sorted(found, key=lambda q: q.stat().st_mtime)


def remove_ours(folder: Path, kind=None) -> bool:
    """Delete ``folder`` only if it is exactly a hemo-fmu output (of ``kind``) whose writer
    is done or dead, or empty; only the files its manifest lists go.  Every deletion of a
    result folder goes through here; returns whether it was removed."""
    folder = Path(folder)
    if not folder.is_dir() or folder.is_symlink():
        return False
    if not any(folder.iterdir()):
        folder.rmdir()
        return True
    data, why = mf.ours(folder, kind)
    if data is None or why:
        return False
    return mf.remove(folder, data)


def _killed_writer(out: Path, kind) -> bool:
    """Is ``out`` a ``kind`` result still being written by a process that is dead?"""
    if not out.is_dir():
        return False
    data, why = mf.ours(out, kind)
    return data is not None and why is None and data.get("state") not in ("complete", "removing")


def clean_leftovers(out, kind=None, report=None) -> list:
    """Remove what a killed run left beside ``out``: staging and set-aside folders whose
    manifest says they are ``kind`` results and whose owner is dead (a user's folder of the
    same name stays).  If a kill fell between renaming the old result aside and the new one
    in, ``out`` is missing: the newest complete old result is put back first; if it fell
    while a new result streamed into ``out`` (cosim), the old one is put back too and the
    partial one kept as ``out.failed``.  Returns one line per action."""
    out = Path(out)
    lines = []
    olds = [q for q in _siblings(out, "old") if mf.ours(q, kind)[1] is None]
    if olds and not out.exists():
        os.replace(olds[-1], out)
        lines.append(f"restored the previous result in {out} (a run was killed while replacing it)")
        olds = olds[:-1]
    elif olds and _killed_writer(out, kind):
        # a run that streams into ``out`` (cosim) was killed: its partial result does not
        # replace the complete one it set aside; it is kept beside it as ``out.failed``
        failed = out.with_name(out.name + ".failed")
        if not failed.exists() or remove_ours(failed, kind):
            os.replace(out, failed)
            kept = f"; the killed run's partial results are in {failed.name}"
        else:
            remove_ours(out, kind)
            kept = ""
        if not out.exists():
            os.replace(olds[-1], out)
            lines.append(f"restored the previous result in {out}: the run that was replacing it "
                         f"was killed{kept}")
            olds = olds[:-1]
    for q in _siblings(out, "partial") + olds:
        if remove_ours(q, kind):
            lines.append(f"removed {q.name}, left beside {out} by a run that was stopped")
    for line in lines:
        if report:
            report(line)
    return lines


def new_partial(out: Path, kind: str) -> mf.Manifest:
    """An empty folder beside ``out`` to write a new result into, with its manifest (owner:
    this process) and umask permissions; returns the manifest (``.folder`` is the folder)."""
    out = Path(out)
    out.absolute().parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.absolute().parent))
    os.chmod(tmp, umask_mode())  # mkdtemp makes 0700; a result is the user's normal folder
    m = mf.Manifest(tmp, kind)
    m.save()
    return m


def swap_in(new: mf.Manifest, out: Path):
    """Make the complete result ``new`` the result at ``out``, never losing both, and never
    deleting a file at ``out`` that its manifest does not list unchanged."""
    out = Path(out)
    old, data = None, None
    if out.exists():
        err = _foreign(out, out, new.kind, "--out") if any(out.iterdir()) else None
        if err is not None:  # changed while this run ran: nothing is swapped
            raise err
        data = mf.load(out)
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        os.replace(out, old)
    os.replace(new.folder, out)
    new.folder = out
    if old is not None:
        if data is None:
            old.rmdir()  # it was empty
        else:
            mf.remove(old, data)


# ---------------------------------------------------------------------- single output files
def check_output_file(path, suffix: str, option="-o") -> Path:
    """Refuse ``path`` as an output file unless it is new or still exactly the file hemo-fmu
    recorded writing there (hemo_fmu.manifest.file_is_ours).  Touches nothing."""
    p = Path(path).expanduser()
    if p.suffix.lower() != suffix:
        raise OutputError(path, f"does not end in {suffix}", f"give a file name ending in {suffix}", option)
    if p.is_dir():
        raise OutputError(path, "is a directory", f"give a file name ending in {suffix}", option)
    why = mf.file_is_ours(p)
    if why:
        raise OutputError(path, why, "give a new file name, or move that file away (hemo-fmu "
                          "never overwrites what it did not write)", option)
    for parent in p.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(path, f"{parent} is a file, not a directory",
                                  "give a path whose parent folders are folders", option)
            if not os.access(parent, os.W_OK | os.X_OK):
                raise OutputError(path, f"{parent} is not writable", "give a place you can write to", option)
            break
    return p


write_output_file = mf.write_file
