"""The user cache of the bundled systems' FMUs and .ssd files: ``hemo-fmu cosim NAME`` and a
study whose base is a bundled system run from any directory, with no checkout and no
``hemo-fmu build`` first.

Layout (``hemo_fmu.paths.cache_dir()``: $HEMO_FMU_CACHE, else $XDG_CACHE_HOME/hemo-fmu,
else ~/.cache/hemo-fmu)::

    fmus/<key>/<file>.fmu        one FMU (heart.fmu, windkessel.fmu, venous_return.fmu or
    fmus/<key>/entry.json        the tree's <scenario stem>.fmu) and what it was built from
    systems/<key>/<name>.ssd     a system's .ssd; its sources are ../../fmus/<key>/<file>.fmu
    systems/<key>/entry.json

An FMU's key is the SHA-256 (first 32 hex digits) of the hemo-fmu version, the digest of the
code that builds and runs it (the package's Python files, the FMUs' C sources and shipped
binaries: an edited checkout never reuses an FMU of older code), its role and its inputs (the
tree's model as data, with its waveform tables but not the path it was read from; the venous
return's number of inlets).  A system's key adds its definition (BundledSystem), its length
in beats and its FMUs' keys.  The same key is the same content: an entry, once there, is
reused as it is, never rebuilt.

An entry is built in a staging folder beside it (``.<key>.building-<pid>-<random>``, with the
owner recorded) and renamed into place whole: a reader sees a complete entry or none; when
two processes build the same entry at once, the first rename wins and the second removes its
own staging folder and uses the winner's.  A staging folder of a killed process (its owner
dead) is removed by the next build; nothing else in the cache is ever deleted or replaced.
An entry whose files no longer match their record is refused with one line saying to remove
that folder (hemo-fmu then builds it again).  The cache may be deleted whole at any time.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import secrets
import shutil
import sys
from dataclasses import asdict
from pathlib import Path

from .. import owner as owners
from ..errors import OutputError, ScenarioError
from ..paths import cache_dir

KEY_DIGITS = 32
ENTRY = "entry.json"
CACHE_FORMAT = 1


def _say(line):
    print(f"hemo-fmu: {line}", file=sys.stderr, flush=True)


@functools.cache
def code_digest() -> str:
    """SHA-256 of the code an FMU is built from: every Python file of the package (the
    builders, the model readers, the master that reads the start values), the C sources the
    native FMUs carry and their shipped binaries."""
    from ..fmu.native_build import binaries, source_files
    package = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(package).as_posix()
        if rel.startswith(("scenarios/", "fmu/sources/")) or "__pycache__" in rel:
            continue
        h.update(rel.encode() + b"\0" + hashlib.sha256(path.read_bytes()).digest())
    for rel, data in source_files():
        h.update(b"c:" + rel.encode() + b"\0" + hashlib.sha256(data).digest())
    for platform, data in sorted(binaries().items()):
        h.update(b"bin:" + platform.encode() + b"\0" + hashlib.sha256(data).digest())
    return h.hexdigest()


def content_key(kind: str, inputs: dict, version=None, code=None) -> str:
    """The key of a cache entry: the hemo-fmu version, the code digest, the kind of entry and
    its inputs (JSON data), hashed."""
    from .. import __version__
    payload = {"format": CACHE_FORMAT, "hemo_fmu": __version__ if version is None else version,
               "code": code_digest() if code is None else code, "kind": kind, "inputs": inputs}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:KEY_DIGITS]


def model_inputs(model) -> dict:
    """A tree model as key data: everything it simulates (vessels, ports with their waveform
    tables, probes, run controls), not the path it was read from."""
    def strip(value):  # "source": where the model or a waveform table was read from
        if isinstance(value, dict):
            return {k: strip(v) for k, v in value.items() if k != "source"}
        if isinstance(value, list):
            return [strip(v) for v in value]
        return value
    return strip(model.to_dict())


def fmu_plan(bs) -> dict:
    """{role: (file name, key, inputs)} of the FMUs a bundled system needs (native FMI 2.0,
    each built with its defaults: the system binds its parameter values)."""
    from ..scenario import load_scenario
    from .bundled import fmu_files, n_windkessels, tree_scenario_path
    plan = {}
    for role, fname in fmu_files(bs).items():
        inputs = {"role": role, "file": fname, "fmi": 2, "flavour": "native"}
        if role == "tree":
            inputs["model"] = model_inputs(load_scenario(tree_scenario_path(bs)))
        elif role == "venous":
            inputs["n_inlets"] = n_windkessels(bs)
        plan[role] = (fname, content_key("fmu", inputs), inputs)
    return plan


def system_key(bs, plan: dict, cycles=None) -> str:
    definition = asdict(bs)
    definition["cycles"] = bs.cycles if cycles is None else int(cycles)
    return content_key("system", {"system": definition,
                                  "fmus": {role: key for role, (_, key, _) in sorted(plan.items())}})


# ---------------------------------------------------------------------- entries
def _entry_problem(folder: Path, file: str) -> str | None:
    """None when ``folder`` is a complete, unchanged entry holding ``file``; ``"missing"``
    when there is no entry; else what is wrong with it."""
    from ..manifest import file_is_ours
    if not folder.exists():
        return "missing"
    if not (folder / ENTRY).is_file() or not (folder / file).is_file():
        return f"is not a complete cache entry (no {ENTRY} or no {file} in it)"
    why = file_is_ours(folder / file)
    if why:
        return f"{file} {why}"
    return None


def _refuse(folder: Path, problem: str):
    raise OutputError(folder, problem, f"remove the folder {folder} (hemo-fmu builds it again on "
                      "the next run)", option="")


def _clean_dead_staging(parent: Path):
    """Remove the staging folders of builds whose process is dead (killed mid-build)."""
    if not parent.is_dir():
        return
    for tmp in parent.glob(".*.building-*"):
        try:
            owner = json.loads((tmp / "owner.json").read_text())
        except (OSError, ValueError):
            continue  # not one we can tell is ours and dead: left alone
        if not owners.alive(owner):
            shutil.rmtree(tmp, ignore_errors=True)


def _unwritable(folder, exc):
    return OutputError(folder, f"cannot be written ({exc.strerror or exc})",
                       "set HEMO_FMU_CACHE (or XDG_CACHE_HOME) to a folder you can write to",
                       option="the user cache")


def _make_dir(folder: Path):
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not os.access(folder, os.W_OK | os.X_OK):
            raise PermissionError(13, "Permission denied")
    except OSError as exc:
        raise _unwritable(folder, exc) from None


def _publish(parent: Path, key: str, file: str, produce, record: dict) -> Path:
    """Build the entry ``parent/key`` in a staging folder (``produce(folder)`` writes ``file``
    there) and rename it into place; the winner's entry when another process got there first."""
    final = parent / key
    tmp = parent / f".{key}.building-{os.getpid()}-{secrets.token_hex(4)}"
    _make_dir(parent)
    try:
        tmp.mkdir()
    except OSError as exc:
        raise _unwritable(parent, exc) from None
    _clean_dead_staging(parent)
    try:
        (tmp / "owner.json").write_text(json.dumps(owners.me()) + "\n")
        produce(tmp)
        (tmp / ENTRY).write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
        (tmp / "owner.json").unlink()
        try:
            os.rename(tmp, final)
        except OSError:
            if not final.exists():
                raise
            # another process renamed the same entry into place first: same key, same content
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)  # our own staging folder only
    problem = _entry_problem(final, file)
    if problem:
        _refuse(final, problem)
    return final / file


def _record(kind, key, inputs_summary):
    from .. import __version__
    return {"format": CACHE_FORMAT, "kind": kind, "key": key, "hemo_fmu": __version__,
            "code": code_digest(), "inputs": inputs_summary}


def _build_fmu(bs, role, fname, folder: Path):
    from ..fmu import build_fmu, build_heart, build_venous_return, build_windkessel
    from .bundled import n_windkessels, tree_scenario_path
    path = folder / fname
    if role == "tree":
        build_fmu(tree_scenario_path(bs), path)
    elif role == "heart":
        build_heart(path)
    elif role == "windkessel":
        build_windkessel(path)
    else:
        build_venous_return(path, n_inlets=n_windkessels(bs))


def cached_system(name, cycles=None, report=_say, root=None) -> Path:
    """The .ssd of the bundled system ``name`` in the user cache (``root``, default
    ``cache_dir()``), its FMUs and the .ssd built first when they are not there yet.  One
    line says which, before any is built (``report(line)``; None: silent)."""
    from .bundled import BUNDLED_SYSTEMS, bundled_system
    if name not in BUNDLED_SYSTEMS:
        raise ScenarioError(name, "system", "is not a bundled system",
                            f"give one of: {', '.join(BUNDLED_SYSTEMS)}, or the path of an .ssd")
    bs = bundled_system(name)
    root = Path(root) if root is not None else cache_dir()
    plan = fmu_plan(bs)
    skey = system_key(bs, plan, cycles)
    fmu_dirs = {role: root / "fmus" / key for role, (_, key, _) in plan.items()}
    ssd_dir = root / "systems" / skey
    todo = []
    for role, (fname, key, _) in plan.items():
        problem = _entry_problem(fmu_dirs[role], fname)
        if problem == "missing":
            todo.append(fname)
        elif problem:
            _refuse(fmu_dirs[role], problem)
    ssd_problem = _entry_problem(ssd_dir, f"{name}.ssd")
    if ssd_problem not in (None, "missing"):
        _refuse(ssd_dir, ssd_problem)
    if not todo and ssd_problem is None:
        if report:
            report(f"{name}: its {len(plan)} FMUs and .ssd from the cache, built earlier ({ssd_dir / f'{name}.ssd'})")
        return ssd_dir / f"{name}.ssd"
    for folder in (root / "fmus", root / "systems"):  # an unwritable cache: one line, before any other
        _make_dir(folder)
    if report:
        what = f"its FMUs ({', '.join(todo)}) and .ssd" if todo else "its .ssd"
        report(f"{name}: building {what} into the cache {root} (once: later runs reuse them)")
    paths = {}
    for role, (fname, key, inputs) in plan.items():
        summary = {k: v for k, v in inputs.items() if k != "model"}
        if role == "tree":
            summary["model"] = inputs["model"]["name"]
        if fname in todo:
            paths[role] = _publish(root / "fmus", key, fname,
                                   lambda folder, role=role, fname=fname: _build_fmu(bs, role, fname, folder),
                                   _record("fmu", key, summary))
        else:
            paths[role] = fmu_dirs[role] / fname
    if ssd_problem is None:
        return ssd_dir / f"{name}.ssd"

    def write(folder):
        from ..cosim.ssp import write_ssd
        from ..outputs import write_output_file
        from .bundled import PARAMETER_SET, system_with_fmu_paths
        system = system_with_fmu_paths(bs, folder, paths, cycles)
        comment = (f"{bs.name}: {bs.description}.\n"
                   f"Written by hemo-fmu into its user cache for `hemo-fmu cosim {bs.name}` (and the\n"
                   "studies on it); the FMUs are the cache entries the sources point at.  The cache\n"
                   "is rebuilt on demand: to edit the system, copy it out with\n"
                   f"`hemo-fmu scenarios --copy {bs.name} DIR` (or write it with `hemo-fmu ssp`).\n"
                   f"Every component binds one parameter set named {PARAMETER_SET!r}; connected\n"
                   "inputs start at their sources' initial values.")
        write_output_file(folder / f"{name}.ssd", "ssd",
                          produce=lambda tmp: write_ssd(system, tmp, comment=comment))

    return _publish(root / "systems", skey, f"{name}.ssd", write,
                    _record("system", skey, {"system": name, "cycles": bs.cycles if cycles is None else cycles,
                                             "fmus": {role: key for role, (_, key, _) in plan.items()}}))


def bundled_system_name(arg) -> str | None:
    """The bundled system a command-line argument names (``heart_aortic_bifurcation`` or
    ``heart_aortic_bifurcation.ssd``), when no file of that name exists here; else None."""
    from .registry import BUNDLED_SYSTEMS
    text = str(arg)
    if not text or "/" in text or os.sep in text or Path(text).exists():
        return None
    stem = text[:-len(".ssd")] if text.lower().endswith(".ssd") else text
    return stem if stem in BUNDLED_SYSTEMS else None


def resolve_system(arg, report=_say) -> Path:
    """The .ssd ``hemo-fmu cosim`` runs for ``arg``: a file as given (a user's .ssd keeps its
    own FMU paths), or a bundled system's .ssd in the user cache when ``arg`` names one."""
    from .registry import BUNDLED_SYSTEMS
    name = bundled_system_name(arg)
    if name is not None:
        return cached_system(name, report=report)
    path = Path(arg)
    text = str(arg)
    if not path.exists() and "/" not in text and os.sep not in text:
        raise ScenarioError(arg, "system", "does not exist here and is not the name of a bundled system",
                            f"give the path of an .ssd, or one of: {', '.join(BUNDLED_SYSTEMS)} "
                            "(`hemo-fmu scenarios` lists them)")
    return path


__all__ = ["cached_system", "resolve_system", "bundled_system_name", "content_key", "code_digest",
           "fmu_plan", "system_key", "model_inputs"]
