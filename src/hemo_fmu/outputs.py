"""Where hemo-fmu may write, and how it replaces a result without ever losing one.

Rule: hemo-fmu writes only into a directory it created, an empty one, or one that holds a
previous hemo-fmu result of the same kind (the marker file ``.hemo-fmu-output`` says which).
Anything else that exists (a user's folder, ``.``, ``~``, a checkout, a file) is refused
with a named error before any work starts; nothing is touched.

A run result is replaced by an atomic swap: the new result is written beside DIR
(``.DIR.partial-*``), the old DIR is renamed aside (``.DIR.old-*``), the new one renamed
in, then the old one deleted.  A run killed at any instant leaves either the old result or
the new one at DIR, and leftovers that the next run into the same place recognises by their
marker and cleans (restoring the old result if the kill fell between the two renames).
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
import zipfile
from pathlib import Path

from . import __version__
from .errors import HemoError

MARKER = ".hemo-fmu-output"

# files a result of each kind consists of: a folder holding only these (and no marker) is a
# result written by a hemo-fmu version before the marker existed
KNOWN_FILES = {
    "run": {"probes.csv", "summary.json", "probes.png", "space_time.png"},
    "cosim": {"results.csv", "summary.json", "results.png", "fmu_logs", ".summary.json.tmp"},
    "study": {"study.json", "samples", "samples.csv", "waveforms.npz", "sobol.csv", ".lock"},
    "fmus": set(),
    "ssp": set(),
}
KIND_WORDS = {"run": "`hemo-fmu run` result", "cosim": "`hemo-fmu cosim` result",
              "study": "`hemo-fmu study` result", "fmus": "folder of FMUs built by hemo-fmu",
              "ssp": "folder of .ssd files written by hemo-fmu"}


class OutputError(HemoError):
    """An output path hemo-fmu must not write to (it would destroy what it did not write)."""

    def __init__(self, path, problem, fix, option="--out"):
        self.path = str(path)
        super().__init__(f"{option} {path}: {problem}. Fix: {fix}")


def umask_mode(mode=0o777) -> int:
    """``mode`` as the user's umask lets it be created (what os.mkdir would give)."""
    mask = os.umask(0)
    os.umask(mask)
    return mode & ~mask


def _earlier_result(kind, entries) -> bool:
    """Do these file names make a ``kind`` result of a hemo-fmu from before the marker file?"""
    known = KNOWN_FILES[kind]
    if not known:
        return False
    if kind == "study":  # its --plot PNGs are named after the features
        return {"study.json", "samples"} <= entries and all(e in known or e.endswith(".png") for e in entries)
    return "summary.json" in entries and entries <= known


def _marker_kind(folder: Path):
    try:
        return json.loads((folder / MARKER).read_text()).get("kind")
    except (OSError, ValueError, AttributeError):
        return None


def write_marker(folder: Path, kind: str):
    (Path(folder) / MARKER).write_text(json.dumps(
        {"kind": kind, "written_by": f"hemo-fmu {__version__}",
         "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}) + "\n")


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


def check_output_dir(path, kind: str, option="--out") -> Path:
    """Refuse ``path`` as the output directory of a ``kind`` result unless hemo-fmu may
    write there (see the module docstring); returns it as a Path.  Touches nothing."""
    p = Path(path).expanduser()
    if str(path).strip() == "":
        raise OutputError(path, "is empty", "give a directory name", option)
    why = _forbidden_place(p)
    if why:
        raise OutputError(path, f"{why}; hemo-fmu would mix its files with yours",
                          f"give a new directory, e.g. {option} results/<name>", option)
    if p.exists() and not p.is_dir():
        raise OutputError(path, "is a file, not a directory", "give a directory path "
                          "(it is created), not an existing file", option)
    for parent in p.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(path, f"{parent} is a file, not a directory",
                                  "give a path whose parent folders are folders", option)
            if not os.access(parent, os.W_OK | os.X_OK) and not p.exists():
                raise OutputError(path, f"cannot create it: {parent} is not writable",
                                  "give a directory you can write to", option)
            break
    if p.is_dir():
        if not os.access(p, os.W_OK | os.X_OK):
            raise OutputError(path, "is not writable", "give a directory you can write to", option)
        found = _marker_kind(p)
        if found == kind:
            return p
        if found is not None:
            raise OutputError(path, f"holds a {KIND_WORDS.get(found, found)}, not a {KIND_WORDS[kind]}",
                              "give another directory for this result", option)
        entries = {e.name for e in p.iterdir()}
        if entries and not _earlier_result(kind, entries):
            foreign = sorted(e for e in entries if e not in KNOWN_FILES[kind]) or sorted(entries)
            shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
            raise OutputError(path, f"exists and holds files hemo-fmu did not write ({shown})",
                              "give a new or empty directory (hemo-fmu never deletes what it did "
                              "not write)", option)
    return p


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


def make_dir(p: Path, kind: str) -> Path:
    """Create (or adopt, after check_output_dir) ``p`` as a ``kind`` output directory."""
    p = Path(p)
    p.mkdir(parents=True, exist_ok=True)
    if _marker_kind(p) != kind:
        write_marker(p, kind)
    return p


# ---------------------------------------------------------------------- atomic replacement
def _siblings(out: Path, tag: str):
    parent = out.absolute().parent
    if not parent.is_dir():
        return []
    return sorted((q for q in parent.glob(f".{out.name}.{tag}-*") if q.is_dir() and _marker_kind(q)),
                  key=lambda q: q.stat().st_mtime)


def remove_ours(folder: Path, kind=None) -> bool:
    """Delete ``folder`` only if hemo-fmu wrote it: it carries the marker, or holds nothing
    but an earlier ``kind`` result (from before the marker), or nothing at all.  Every
    deletion of a result folder goes through here; returns whether it was removed."""
    folder = Path(folder)
    if not folder.is_dir():
        return False
    entries = {e.name for e in folder.iterdir()}
    if _marker_kind(folder) or not entries or (kind and _earlier_result(kind, entries)):
        shutil.rmtree(folder, ignore_errors=True)
        return True
    return False


def clean_leftovers(out, report=None) -> list:
    """Remove what a killed run left beside ``out`` (only folders carrying our marker).

    If a kill fell between renaming the old result aside and the new one in, ``out`` is
    missing: the newest old result is put back first.  Returns one line per action."""
    out = Path(out)
    lines = []
    olds = _siblings(out, "old")
    if olds and not out.exists():
        os.replace(olds[-1], out)
        lines.append(f"restored the previous result in {out} (a run was killed while replacing it)")
        olds = olds[:-1]
    for q in _siblings(out, "partial") + olds:
        remove_ours(q)
        lines.append(f"removed {q.name}, left beside {out} by a run that was stopped")
    for line in lines:
        if report:
            report(line)
    return lines


def new_partial(out: Path, kind: str) -> Path:
    """An empty folder beside ``out`` to write a new result into, marked, with umask permissions."""
    out = Path(out)
    out.absolute().parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.absolute().parent))
    os.chmod(tmp, umask_mode())  # mkdtemp makes 0700; a result is the user's normal folder
    write_marker(tmp, kind)
    return tmp


def swap_in(tmp: Path, out: Path):
    """Make the complete result ``tmp`` the result at ``out``, never losing both."""
    out = Path(out)
    old = None
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        os.replace(out, old)
    os.replace(tmp, out)
    if old is not None:
        remove_ours(old, _marker_kind(out))


# ---------------------------------------------------------------------- single output files
def is_hemo_fmu_fmu(path: Path) -> bool:
    """An FMU hemo-fmu built (it carries resources/hemo_fmu/unit.json)."""
    try:
        with zipfile.ZipFile(path) as z:
            return "resources/hemo_fmu/unit.json" in z.namelist()
    except (OSError, zipfile.BadZipFile):
        return False


SSD_SIGNATURE = "Written by hemo_fmu"


def is_hemo_fmu_ssd(path: Path) -> bool:
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            return SSD_SIGNATURE in fh.read(4096)
    except OSError:
        return False


def check_output_file(path, suffix: str, ours, option="-o") -> Path:
    """Refuse ``path`` as an output file unless it is new or a file hemo-fmu wrote (``ours``)."""
    p = Path(path).expanduser()
    if p.suffix.lower() != suffix:
        raise OutputError(path, f"does not end in {suffix}", f"give a file name ending in {suffix}", option)
    if p.is_dir():
        raise OutputError(path, "is a directory", f"give a file name ending in {suffix}", option)
    if p.exists() and not ours(p):
        raise OutputError(path, "exists and was not written by hemo-fmu",
                          "give a new file name (hemo-fmu never overwrites what it did not write)", option)
    for parent in p.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(path, f"{parent} is a file, not a directory",
                                  "give a path whose parent folders are folders", option)
            break
    return p


def atomic_move(src: Path, dest: Path):
    """Move a finished file into place (same file system: a rename; else copy then rename)."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.replace(src, dest)
    except OSError:
        tmp = dest.with_name(f".{dest.name}.partial-{os.getpid()}")
        shutil.copyfile(src, tmp)
        os.replace(tmp, dest)
        Path(src).unlink(missing_ok=True)
