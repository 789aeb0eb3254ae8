"""What hemo-fmu wrote: atomic writes, the manifest of an output folder, the record of a file.

Folder manifest ``DIR/.hemo-fmu-output`` (JSON)::

    {"version": 2, "kind": "run", "state": "complete" | "writing" | "removing",
     "owner": {"pid", "host", "start"}, "written_by": "hemo-fmu X",
     "files": {"probes.csv": {"size": 1234, "sha256": "..."}, "fmu_logs/heart.log": {...}}}

A folder counts as hemo-fmu's only when its content is exactly what the manifest lists:
every file listed, with its size and hash, and nothing else (no user file, no extra folder,
no link).  While the owner writes (``state`` "writing") an entry may also be
``{"pending": true}`` (declared before it is written: any content, or absent),
``{"appending": true, "size", "sha256"}`` (a streamed file: its first ``size`` bytes hash to
``sha256``; what follows was written after the last checkpoint) or carry ``"was": [entry]``
(the content before its last rewrite, kept until the next checkpoint).  These looser forms
count only once the owner is dead: a copied or planted manifest never makes another folder
ours, because the content must still match.

Single file ``X`` (``.ssd``, ``.ssp``, ``.fmu``): the sidecar ``.X.hemo-fmu`` beside it records
its size and hash; X is replaced only while it still has them.
"""
from __future__ import annotations

import errno
import hashlib
import json
import os
import time
from pathlib import Path

from . import __version__, owner as owners
from .errors import OutputError, WriteError

MANIFEST = ".hemo-fmu-output"
# a folder written file by file for a long time (a study: one file per sample) appends one
# line per file here instead of rewriting the whole manifest each time; save() folds it in
JOURNAL = MANIFEST + ".journal"
VERSION = 2
CHUNK = 1 << 20


# ---------------------------------------------------------------------- atomic writes
def _fsync_dir(folder: Path):
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # some file systems refuse fsync on a directory; the rename still holds
        pass
    finally:
        os.close(fd)


def temp_name(path: Path, pid=None) -> Path:
    """The temporary name a write of ``path`` goes through (same folder, so rename is atomic)."""
    return path.with_name(f".{path.name}.tmp-{os.getpid() if pid is None else pid}")


def write_error(path, exc: OSError, kept="the previous file, if any, is unchanged") -> WriteError:
    """The one line for a write that the system refused (every writer of results uses it)."""
    why = {errno.ENOSPC: "the disk is full", errno.EDQUOT: "your disk quota is full",
           errno.EFBIG: "the file is too large for the file system",
           errno.EROFS: "the file system is read-only",
           errno.EACCES: "permission denied"}.get(exc.errno, exc.strerror or str(exc))
    return WriteError(path, f"cannot be written ({why}); {kept}",
                      "free space or give a place you can write to", option="")


def atomic_write(path, data: bytes | None = None, produce=None):
    """Write ``data`` (or whatever ``produce(temp_path)`` writes) to ``path`` through a
    temporary file in the same folder, fsynced, then renamed over it: a full disk or a
    kill leaves the old file intact and no truncated one."""
    path = Path(path)
    tmp = temp_name(path)
    try:
        if produce is not None:
            produce(tmp)
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        else:
            with open(tmp, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise write_error(path, exc) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)


# ---------------------------------------------------------------------- hashes
def digest(path) -> dict:
    h, size = hashlib.sha256(), 0
    with open(path, "rb") as fh:
        while chunk := fh.read(CHUNK):
            h.update(chunk)
            size += len(chunk)
    return {"size": size, "sha256": h.hexdigest()}


def digest_bytes(data: bytes) -> dict:
    return {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def _prefix_matches(path: Path, size: int, sha: str) -> bool:
    h, left = hashlib.sha256(), size
    with open(path, "rb") as fh:
        while left > 0:
            chunk = fh.read(min(CHUNK, left))
            if not chunk:
                return False
            h.update(chunk)
            left -= len(chunk)
    return h.hexdigest() == sha


def same(entry, found: dict) -> bool:
    return isinstance(entry, dict) and entry.get("size") == found["size"] and entry.get("sha256") == found["sha256"]


# ---------------------------------------------------------------------- the folder manifest
def load(folder) -> dict | None:
    """The folder's manifest, or None when it has none hemo-fmu can read (a marker of a
    version before 2 lists no files: None too)."""
    try:
        data = json.loads((Path(folder) / MANIFEST).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(data, dict) or data.get("version") != VERSION or not isinstance(data.get("files"), dict):
        return None
    for line in _journal_lines(Path(folder)):
        if line.get("removed"):
            data["files"].pop(line["rel"], None)
        else:
            data["files"][line["rel"]] = line["entry"]
    return data


def _journal_lines(folder: Path):
    try:
        text = (folder / JOURNAL).read_text()
    except (OSError, UnicodeDecodeError):
        return []
    lines = []
    for raw in text.splitlines():
        try:  # a kill during an append leaves at most one cut line: its file is not yet renamed in
            line = json.loads(raw)
        except ValueError:
            continue
        if isinstance(line, dict) and isinstance(line.get("rel"), str) and (
                line.get("removed") or isinstance(line.get("entry"), dict)):
            lines.append(line)
    return lines


class _Appender:
    """A streamed file whose size and hash are known at every byte written (no re-reading).
    A write the system refuses (disk full, EFBIG) is a WriteError naming the file; after
    one, close() only releases the file (its buffer cannot reach the disk either)."""

    KEPT = "the rows written before are kept"

    def __init__(self, path: Path):
        self.path = path
        self.failed = False
        self.fh = None
        self._do(lambda: setattr(self, "fh", open(path, "wb")))
        self.hash = hashlib.sha256()
        self.size = 0

    def _do(self, action):
        try:
            action()
        except OSError as exc:
            self.failed = True
            raise write_error(self.path, exc, self.KEPT) from None

    def write(self, text: str):
        data = text.encode()
        self._do(lambda: self.fh.write(data))
        self.hash.update(data)
        self.size += len(data)

    def flush(self):
        if self.fh is not None and not self.failed:
            self._do(self.fh.flush)

    def close(self):
        if self.fh is None:
            return
        fh, self.fh = self.fh, None
        if self.failed:
            try:
                fh.close()
            except OSError:  # the same refusal again: already reported
                pass
        else:
            self._do(fh.close)

    def entry(self, final=False) -> dict:
        if self.failed:  # what reached the disk, not what was handed to the refused writes
            return digest(self.path) if self.path.is_file() else digest_bytes(b"")
        e = {"size": self.size, "sha256": self.hash.hexdigest()}
        return e if final else dict(e, appending=True)


class Manifest:
    """The manifest of one output folder this process writes (see the module docstring)."""

    def __init__(self, folder, kind: str, files=None, journal=False):
        self.folder, self.kind = Path(folder), kind
        self.files = dict(files or {})
        self.state = "writing"
        self.appenders = {}
        self.journal = journal
        self.dirs = set()  # folders it made that may stay empty (a study's samples/)

    def _append(self, line: dict):
        with open(self.folder / JOURNAL, "a") as fh:
            fh.write(json.dumps(line) + "\n")
            fh.flush()
            os.fsync(fh.fileno())

    def data(self) -> dict:
        files = dict(self.files)
        for rel, app in self.appenders.items():
            app.flush()  # the recorded prefix must be on disk
            files[rel] = app.entry(final=app.fh is None)
        return {"version": VERSION, "kind": self.kind, "state": self.state, "owner": owners.me(),
                "written_by": f"hemo-fmu {__version__}", "saved": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "dirs": sorted(self.dirs), "files": files}

    def save(self):
        atomic_write(self.folder / MANIFEST, (json.dumps(self.data(), indent=1) + "\n").encode())
        (self.folder / JOURNAL).unlink(missing_ok=True)  # folded in (a stale one repeats it)

    def expect(self, *rels):
        """Declare files about to be written by code that writes them itself (a plot)."""
        for rel in rels:
            self.files.setdefault(rel, {"pending": True})
        self.save()

    def write(self, rel: str, data: bytes):
        """Write one whole file (atomically), recorded before it is written."""
        entry = digest_bytes(data)
        before = self.files.get(rel)
        if isinstance(before, dict) and "sha256" in before:
            entry["was"] = [{"size": before["size"], "sha256": before["sha256"]}]
        self.files[rel] = entry
        if self.journal:
            self._append({"rel": rel, "entry": entry})
        else:
            self.save()
        path = self.folder / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, data)

    def forget(self, rel: str):
        """``rel`` is about to be deleted by its writer."""
        if self.files.pop(rel, None) is not None and self.journal:
            self._append({"rel": rel, "removed": True})

    def appender(self, rel: str) -> _Appender:
        app = self.appenders[rel] = _Appender(self.folder / rel)
        self.save()
        return app

    def finish(self):
        """Record every file as it is now: the folder is complete."""
        for rel, app in list(self.appenders.items()):
            app.close()
            self.files[rel] = app.entry(final=True)
        self.appenders = {}
        for rel in list(self.files):
            path = self.folder / rel
            if path.is_file():
                e = self.files[rel]
                self.files[rel] = digest(path) if "pending" in e else {"size": e["size"], "sha256": e["sha256"]}
            else:
                del self.files[rel]
        self.state = "complete"
        self.save()


# ---------------------------------------------------------------------- is a folder ours?
def _entry_matches(path: Path, entry, loose: bool) -> bool:
    if not isinstance(entry, dict):
        return False
    if loose and entry.get("pending"):
        return True
    if entry.get("appending"):
        return loose and path.stat().st_size >= entry.get("size", -1) and _prefix_matches(
            path, entry["size"], entry.get("sha256"))
    if path.stat().st_size != entry.get("size") and not (loose and entry.get("was")):
        return False
    found = digest(path)
    return same(entry, found) or (loose and any(same(w, found) for w in entry.get("was") or []))


def _cut_short(path: Path, entry) -> bool:
    """An archive hemo-fmu wrote (a study's samples/*.npz), now shorter than recorded and no
    longer a whole zip (a zip ends with its directory): our file damaged (a copy cut short),
    holding nothing of a user's; its command writes it again instead of refusing the folder."""
    import zipfile
    return (path.suffix == ".npz" and isinstance(entry, dict)
            and path.stat().st_size < entry.get("size", -1) and not zipfile.is_zipfile(path))


def _parents(rel: str):
    parts = rel.split("/")[:-1]
    return {"/".join(parts[:k]) for k in range(1, len(parts) + 1)}


def mismatch(folder, data: dict, loose: bool) -> str | None:
    """Why ``folder`` is not exactly what the manifest ``data`` lists (None: it is).  ``loose``:
    the owner died while writing (pending, appended and just-rewritten files count)."""
    folder = Path(folder)
    listed = data["files"]
    dirs = set().union(set(), *(_parents(rel) for rel in listed)) | set(data.get("dirs") or [])
    pid = (data.get("owner") or {}).get("pid")
    temps = {str(Path(rel).parent / temp_name(Path(rel), pid).name).removeprefix("./") for rel in listed}
    temps.add(temp_name(Path(MANIFEST), pid).name)
    seen = set()
    for root, subdirs, names in os.walk(folder):
        base = Path(root).relative_to(folder)
        for name in sorted(subdirs) + sorted(names):
            rel = (base / name).as_posix()
            path = folder / rel
            if rel in (MANIFEST, JOURNAL):
                continue
            if path.is_symlink():
                return f"{rel} is a link hemo-fmu did not make"
            if path.is_dir():
                if rel not in dirs:
                    return f"{rel}/ is a folder hemo-fmu did not write"
                continue
            if rel in listed:
                seen.add(rel)
                if not (_entry_matches(path, listed[rel], loose) or _cut_short(path, listed[rel])):
                    return f"{rel} was changed after hemo-fmu wrote it"
            elif not (loose and rel in temps):
                return f"{rel} is not a file hemo-fmu wrote"
    missing = [rel for rel, e in listed.items() if rel not in seen
               and not (loose or data.get("state") == "removing")]
    if missing:
        return f"{missing[0]}, listed in its {MANIFEST}, is missing"
    return None


def ours(folder, kind=None):
    """(manifest, None) when ``folder`` is exactly a hemo-fmu output (of ``kind``) whose
    writer is done or dead; else (manifest or None, why not)."""
    data = load(folder)
    if data is None:
        return None, "has no manifest of hemo-fmu's"
    if kind is not None and data.get("kind") != kind:
        return data, f"holds a {data.get('kind')} result"
    done = data.get("state") in ("complete", "removing")
    if not done and owners.alive(data.get("owner")) and not owners.is_me(data.get("owner")):
        return data, f"is being written by hemo-fmu ({owners.describe(data.get('owner'))})"
    why = mismatch(folder, data, loose=not done)
    return data, why


def remove(folder, data: dict):
    """Delete the files ``data`` lists (checked by ``ours`` just before), then the manifest
    and the folders left empty.  Anything else stays."""
    folder = Path(folder)
    pid = (data.get("owner") or {}).get("pid")
    # a kill half-way leaves a manifest that allows its listed files to be missing
    atomic_write(folder / MANIFEST, (json.dumps(dict(data, state="removing")) + "\n").encode())
    for rel in data["files"]:
        (folder / rel).unlink(missing_ok=True)
        temp_name(folder / rel, pid).unlink(missing_ok=True)
    temp_name(folder / MANIFEST, pid).unlink(missing_ok=True)
    (folder / JOURNAL).unlink(missing_ok=True)
    (folder / MANIFEST).unlink(missing_ok=True)
    made = set().union(set(), *(_parents(rel) for rel in data["files"])) | set(data.get("dirs") or [])
    for d in sorted(made, key=len, reverse=True):
        try:
            (folder / d).rmdir()
        except OSError:
            pass
    try:
        folder.rmdir()
        return True
    except OSError:  # something appeared in it meanwhile: it stays
        return False


# ---------------------------------------------------------------------- single files
def sidecar(path) -> Path:
    path = Path(path)
    return path.with_name(f".{path.name}.hemo-fmu")


def file_record(path):
    try:
        data = json.loads(sidecar(path).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return data if isinstance(data, dict) and data.get("version") == VERSION else None


def file_is_ours(path) -> str | None:
    """None when ``path`` is absent or still exactly what hemo-fmu recorded writing; else why not."""
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        return None
    if path.is_symlink() or not path.is_file():
        return "exists and is not a file hemo-fmu wrote"
    rec = file_record(path)
    if rec is None or rec.get("file") != path.name:
        return f"exists and hemo-fmu has no record of writing it (no {sidecar(path).name} beside it)"
    found = digest(path)
    if same(rec, found) or any(same(w, found) for w in rec.get("was") or []):
        return None
    return "was changed after hemo-fmu wrote it (its size or sha256 differs from the record)"


def _write_record(path: Path, kind: str, entry: dict, was=None, staging=None):
    rec = {"version": VERSION, "file": path.name, "kind": kind, "size": entry["size"],
           "sha256": entry["sha256"], "written_by": f"hemo-fmu {__version__}",
           "written": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    if was:
        rec["was"] = was
    if staging:
        rec["staging"] = {"name": staging, "owner": owners.me()}
    atomic_write(sidecar(path), (json.dumps(rec, indent=1) + "\n").encode())


def clean_file_staging(path):
    """Remove the staging file a killed writer of ``path`` left (named in the record, its
    owner dead)."""
    rec = file_record(path)
    stage = (rec or {}).get("staging")
    if isinstance(stage, dict) and isinstance(stage.get("name"), str) and not owners.alive(stage.get("owner")):
        name = stage["name"]
        if "/" not in name and name.startswith(f".{Path(path).name}.partial-"):
            (Path(path).parent / name).unlink(missing_ok=True)


def write_file(path, kind: str, data: bytes | None = None, produce=None, source=None):
    """Write the single output file ``path`` (bytes ``data``, or ``produce(temp_path)``, or a
    copy of the finished file ``source``) atomically with its record; refused when ``path``
    exists and is not still what hemo-fmu wrote."""
    path = Path(path)
    why = file_is_ours(path)
    if why:
        raise OutputError(path, why, "give a new file name, or move that file away (hemo-fmu "
                                     "never overwrites what it did not write)", option="")
    path.parent.mkdir(parents=True, exist_ok=True)
    clean_file_staging(path)
    old = digest(path) if path.is_file() else None
    tmp = path.with_name(f".{path.name}.partial-{os.getpid()}")
    try:
        # the record names the staging file before it exists, so that a kill leaves nothing
        # the next write cannot recognise; it lists the old content until the rename
        _write_record(path, kind, old or {"size": None, "sha256": None}, staging=tmp.name)
        if source is not None:
            _copy_or_rename(Path(source), tmp)
        elif produce is not None:
            produce(tmp)
        else:
            tmp.write_bytes(data)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        new = digest(tmp)
        _write_record(path, kind, new, was=[old] if old else None, staging=tmp.name)
        os.replace(tmp, path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if old is None:  # nothing was there: no record of a file that never came
            sidecar(path).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise write_error(path, exc) from None
        raise
    _fsync_dir(path.parent)
    _write_record(path, kind, new)
    return path


def _copy_or_rename(src: Path, dest: Path):
    try:
        os.replace(src, dest)  # the same file system: a rename
    except OSError as exc:
        if exc.errno != errno.EXDEV:
            raise
        import shutil
        shutil.copyfile(src, dest)
        src.unlink(missing_ok=True)
